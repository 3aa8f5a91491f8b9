"""Detumbling throughput: B-dot realisations from 90 °/s, the study kinds' program against its baselines (issues 5, 16).

Case: ``samsat-qb50`` on a circular 400 km, 51.6° orbit (atmosphere co-rotating, GOST 4401-81),
IGRF-14 to degree 13 at epoch 2025.5 (``--field dipole`` for the tilted dipole), aerodynamic +
gravity-gradient torques, B-dot (gain 2·10⁴ A·m²·s/T, 0.1 A·m² per axis, hard clip), cyclogram
Δm = 0.1 s, Δc = 0.05 s, Δctr = 0.3 s, Δd = 0.25 s (short intervals for 90 °/s, docs/models.md#magnetic-control), the
paper's magnetometer with noise (``sensor_noise`` stream), default RK4 steps
(:class:`aerostab.detumbling.DetumblingSteps`). Each realisation starts at 90 °/s about a uniformly
random body direction (``tip_off`` stream), body x along the flow. One record per cycle (as the
study kinds record).

Three programs, side by side in one run on the same lanes:

1. *expansion, one device*: the field's Taylor expansion renewed every control cycle (IGRF once per
   cycle and realisation), the lanes vmapped on one CPU device (what the kinds ran before issue 16);
2. *expansion, sharded*: the same, the lanes sharded over one CPU device per core;
3. *table, sharded* (what the kinds run now): the field tabulated along the orbit once
   (:mod:`aerostab.environment.field_table`), the lanes sharded.

Measured per program: compile time, run time over the chunks, throughput in lane-RK4-steps/s and
realisation-orbits/s; and for the whole process the peak resident memory, and the outcome of the
last program (damping times, final rates) as a sanity check. The report names the CPU.

    python benchmarks/detumbling.py            # writes benchmarks/results/detumbling.{json,md}
    python benchmarks/detumbling.py --quick    # a few realisations over a minute: checks that it works
"""

import argparse
import json
import math
import os
import platform
import resource
import time
from datetime import UTC, datetime
from pathlib import Path

import jax

from aerostab.compilation import configure_cpu_backend

# as the CLI does (XLA's multi-output fusion, one CPU device per core)
configure_cpu_backend()
jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from machine import cpu_name  # noqa: E402

import aerostab as A  # noqa: E402
from aerostab import compilation  # noqa: E402
from aerostab.control import BdotController, Cyclogram, Magnetometer, damping_time_s, spun_up  # noqa: E402
from aerostab.detumbling import DetumblingSteps, simulate_detumbling  # noqa: E402
from aerostab.environment import CircularOrbit, Environment, magnetic_field_from_name  # noqa: E402
from aerostab.montecarlo.dispersions import realisation_keys  # noqa: E402
from aerostab.montecarlo.ensemble import lanes_per_chunk, realisation_mesh  # noqa: E402
from aerostab.study.kinds.magnetic.runner import _SIMULATE_LANES, field_tabulated  # noqa: E402

ORBIT_PERIOD_S = 5400.0
THRESHOLD_DEG_S = 1.0
SEED = 5


def build(field_name: str):
    orbit = CircularOrbit(400e3, math.radians(51.6), 0.0)
    field = magnetic_field_from_name(field_name, 2025.5)
    model = A.AttitudeModel(
        A.spacecraft_from_preset("samsat-qb50"),
        Environment(orbit, magnetic_field=field),
        (A.AerodynamicTorque(), A.GravityGradientTorque()),
    )
    cyclogram = Cyclogram(0.1, 0.05, 0.3, 0.25)
    return model, cyclogram, BdotController(2e4), Magnetometer()


def initial_states(model, n: int, rate_deg_s: float):
    """90 °/s about uniformly random body directions (normal vectors normalised), body x along the flow."""
    keys = realisation_keys(SEED, "tip_off", jnp.arange(n))
    directions = jax.vmap(lambda key: jax.random.normal(key, (3,)))(keys)
    directions = directions / jnp.linalg.norm(directions, axis=1, keepdims=True)
    rates = math.radians(rate_deg_s) * directions
    return jax.vmap(lambda rate: A.initial_state(model, 0.0, rate, rates_frame="inertial"))(rates)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realisations", type=int, default=256)
    parser.add_argument("--horizon-s", type=float, default=ORBIT_PERIOD_S)
    parser.add_argument("--chunk", type=int, default=256, help="realisations per call")
    parser.add_argument("--rate-deg-s", type=float, default=90.0)
    parser.add_argument("--field", choices=("igrf", "dipole"), default="igrf")
    parser.add_argument("--quick", action="store_true", help="4 realisations, 60 s, chunks of 2 (a smoke test)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = parser.parse_args()
    if args.quick:
        args.realisations, args.horizon_s, args.chunk = 4, 60.0, 2
    chunk = min(args.chunk, args.realisations)

    load_at_start = os.getloadavg()  # other jobs on the cores change every number below
    model, cyclogram, controller, magnetometer = build(args.field)
    period = float(cyclogram.period_s)
    steps = DetumblingSteps()
    counts = steps.counts(cyclogram)
    steps_per_cycle = (cyclogram.n_samples - 1) * counts[0] + sum(counts[1:])
    n_cycles = math.ceil(args.horizon_s / period - 1e-9)
    print(
        f"{args.realisations} realisations from {args.rate_deg_s} °/s over {args.horizon_s} s ({args.field}), "
        f"{n_cycles} cycles of {period} s, {steps_per_cycle} RK4 steps per cycle, chunks of {chunk}",
        flush=True,
    )

    y0_all = initial_states(model, args.realisations, args.rate_deg_s)
    keys_all = realisation_keys(SEED, "sensor_noise", jnp.arange(args.realisations))
    mesh = realisation_mesh()
    width = lanes_per_chunk(chunk, int(mesh.devices.size))
    horizon = float(args.horizon_s)

    def one_device(model):
        def one(y0, key):
            return simulate_detumbling(
                model, y0, horizon, cyclogram=cyclogram, magnetometer=magnetometer, controller=controller,
                key=key, steps=steps,
            )  # fmt: skip

        return jax.jit(jax.vmap(one), compiler_options=compilation.compiler_options())

    def sharded(model):
        return lambda y0, keys: _SIMULATE_LANES(
            mesh, model, y0, keys, horizon, cyclogram, magnetometer, controller, steps
        )

    table_model = field_tabulated(model, horizon, np.asarray(y0_all))
    programs = {
        "expansion, one device": one_device(model),
        "expansion, sharded": sharded(model),
        "table, sharded": sharded(table_model),
    }
    measured = {}
    for name, program in programs.items():
        chunk_times, rates, failed = [], [], []
        start = time.perf_counter()
        first_lanes = np.minimum(np.arange(width), args.realisations - 1)  # the compiled width, as every chunk
        jax.block_until_ready(program(y0_all[first_lanes], keys_all[first_lanes]).rate_deg_s)
        compile_s = time.perf_counter() - start
        for first in range(0, args.realisations, chunk):
            lanes = np.arange(first, min(first + chunk, args.realisations))
            padded = np.concatenate([lanes, np.full(width - lanes.size, lanes[-1])])
            start = time.perf_counter()
            result = program(y0_all[padded], keys_all[padded])
            rate = np.asarray(jax.block_until_ready(result.rate_deg_s))[: lanes.size]
            chunk_times.append(time.perf_counter() - start)
            rates.append(rate)
            failed.append(np.asarray(result.failed)[: lanes.size])
            times = np.asarray(result.time_s)[0]
        run_s = float(sum(chunk_times))
        measured[name] = dict(
            compile_s=compile_s - chunk_times[0],  # the first call compiled and ran one chunk's worth
            run_s=run_s,
            rk4_steps_per_s=args.realisations * n_cycles * steps_per_cycle / run_s,
            realisation_orbits_per_s=args.realisations * horizon / ORBIT_PERIOD_S / run_s,
        )
        print(f"  {name}: {run_s:.1f} s, {measured[name]['rk4_steps_per_s']:.3g} lane-RK4-steps/s", flush=True)
    rates = np.concatenate(rates)
    failed = np.concatenate(failed)
    damping = damping_time_s(times, rates, THRESHOLD_DEG_S)
    damped = np.isfinite(damping)
    baseline = measured["expansion, one device"]["rk4_steps_per_s"]
    summary = dict(
        date_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        quick=bool(args.quick),
        machine=dict(
            cpu=cpu_name(),
            avx512f="avx512f" in Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else None,
            load_average_1_5_15_min=dict(start=list(load_at_start), end=list(os.getloadavg())),
            platform=platform.platform(),
            jax=jax.__version__,
            backend=jax.default_backend(),
            devices=[str(d) for d in jax.devices()],
        ),
        case=dict(
            spacecraft="samsat-qb50",
            orbit="circular 400 km, 51.6 deg, co-rotating GOST 4401-81 atmosphere",
            field=args.field,
            torques=["aerodynamic", "gravity_gradient", "coils"],
            controller=dict(gain_A_m2_s_per_T=2e4, dipole_limit_A_m2=0.1, saturation="clip"),
            cyclogram_s=dict(measure=0.1, compute=0.05, control=0.3, delay=0.25),
            magnetometer="paper defaults with noise (sensor_noise stream)",
            rate_deg_s=args.rate_deg_s,
            horizon_s=args.horizon_s,
            realisations=args.realisations,
            chunk=chunk,
            compiled_lanes=width,
            cycles=n_cycles,
            rk4_steps_per_cycle=steps_per_cycle,
            rk4_step_counts=dict(zip(("measure_per_sample", "compute", "control", "delay"), counts, strict=True)),
            records=int(times.size),
        ),
        programs={
            name: dict(values, speed_up=values["rk4_steps_per_s"] / baseline) for name, values in measured.items()
        },
        peak_rss_MB=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        outcome_of_the_last_program=dict(
            failed=int(failed.sum()),
            damping_threshold_deg_s=THRESHOLD_DEG_S,
            damped_fraction=float(np.mean(damped)),
            damping_time_s_quantiles=(
                {p: float(np.quantile(damping[damped], float(p))) for p in ("0.05", "0.5", "0.95")}
                if damped.any()
                else None
            ),
            final_rate_deg_s_quantiles={p: float(np.quantile(rates[:, -1], float(p))) for p in ("0.05", "0.5", "0.95")},
            spun_up=int(np.sum(spun_up(rates))),
        ),
    )
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "detumbling_quick" if args.quick else "detumbling"
    (args.out / f"{stem}.json").write_text(json.dumps(summary, indent=2) + "\n")
    outcome = summary["outcome_of_the_last_program"]
    lines = [
        "# Detumbling benchmark (issues 5, 16)",
        "",
        f"{summary['date_utc']}, {summary['machine']['cpu']}, {summary['machine']['backend']} "
        f"({', '.join(summary['machine']['devices'])}), JAX {jax.__version__}"
        f"{' — quick smoke run' if args.quick else ''}. AVX-512: {summary['machine']['avx512f']}; load average "
        f"(1 min) {summary['machine']['load_average_1_5_15_min']['start'][0]:.2f} at the start, "
        f"{summary['machine']['load_average_1_5_15_min']['end'][0]:.2f} at the end (other jobs on the cores slow "
        "every program).",
        "",
        f"{args.realisations} realisations of `samsat-qb50` from {args.rate_deg_s} °/s (random directions) over "
        f"{args.horizon_s:g} s, field `{args.field}`, aerodynamic + gravity gradient + B-dot coils, cyclogram "
        f"0.1/0.05/0.3/0.25 s ({n_cycles} cycles, {steps_per_cycle} RK4 steps per cycle), noise on, chunks of "
        f"{chunk} ({width} compiled lanes).",
        "",
        "| program | compile [s] | run [s] | lane-RK4-steps/s | realisation-orbits/s | speed-up |",
        "|---|---|---|---|---|---|",
        *(
            f"| {name} | {v['compile_s']:.1f} | {v['run_s']:.1f} | {v['rk4_steps_per_s']:.3g} | "
            f"{v['realisation_orbits_per_s']:.2f} | {v['speed_up']:.1f}× |"
            for name, v in summary["programs"].items()
        ),
        "",
        f"Peak resident memory {summary['peak_rss_MB']:.0f} MB. Outcome of the last program: {outcome['failed']} "
        f"failed, {100 * outcome['damped_fraction']:.1f} % damped below {THRESHOLD_DEG_S} °/s, final rate "
        f"5/50/95 % {outcome['final_rate_deg_s_quantiles']} °/s, {outcome['spun_up']} spun up.",
        "",
    ]
    (args.out / f"{stem}.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
