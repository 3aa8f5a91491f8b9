"""Monte Carlo throughput against the chunk size on the CPU at hand (issue 17, item 5: measure first).

The engine's default chunk size (:func:`aerostab.montecarlo.ensemble.choose_chunk_size`: a memory
budget per device, capped at :data:`~aerostab.montecarlo.ensemble.DEFAULT_MAX_CHUNK_SIZE` = 4096)
was tuned on an AVX-512 Xeon. On an AMD EPYC without AVX-512 it lost 1.6× for Tsit5 (5874
realisation-orbits/s at 512 lanes against 3651 at 4096). This sweep measures, on this machine and in
one run, the Fig. 3 benchmark case of ``benchmarks/montecarlo.py`` (``samsat-qb50`` at 330 km, fixed
density, one orbit) through :func:`aerostab.montecarlo.run_ensemble`, for RK4 and Tsit5 at h = 12 s,
over chunk sizes 128 … 8192 at the same number of realisations (each chunk one batch), and the
engine's defaults (chunks of 4096 in batches of 256 lanes per device), reporting the
default's throughput against the best. The report names the CPU, its vector width, its cache sizes and the load average.

    python benchmarks/chunk_sweep.py              # writes benchmarks/results/chunk_sweep.{json,md}
    python benchmarks/chunk_sweep.py --quick      # fewer realisations and sizes: checks that it works
"""

import argparse
import json
import os
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import jax

from aerostab.compilation import configure_cpu_backend

# as the CLI does: XLA's multi-output fusion and one CPU device per core (before any JAX operation)
configure_cpu_backend()
jax.config.update("jax_enable_x64", True)

import math  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_name  # noqa: E402

from aerostab.dynamics import AttitudeModel  # noqa: E402
from aerostab.environment import CircularOrbit, Environment  # noqa: E402
from aerostab.montecarlo import driver, ensemble  # noqa: E402
from aerostab.montecarlo.dispersions import AngleDispersion, NormalRates, TipOff  # noqa: E402
from aerostab.simulate import Integrator  # noqa: E402
from aerostab.spacecraft import spacecraft_from_preset  # noqa: E402
from aerostab.torques import AerodynamicTorque, GravityGradientTorque  # noqa: E402

#: The case of benchmarks/baselines.py (imported from there it would need numba): 330 km, 51.6°, one
#: orbit, α0 = 15°, normal tip-off rates with 3σ = (1.5, 2.5, 2.5) °/s.
HORIZON_S = 5400.0

CHUNK_SIZES = (128, 256, 512, 1024, 2048, 4096, 8192)
METHODS = ("rk4", "tsit5")
STEP_S = 12.0


def benchmark_model() -> AttitudeModel:
    """``samsat-qb50`` at 330 km, 51.6°, atmosphere at rest, aerodynamic and gravity-gradient torques."""
    orbit = CircularOrbit(330e3, math.radians(51.6), corotation=False)
    torques = (AerodynamicTorque(), GravityGradientTorque())
    return AttitudeModel(spacecraft_from_preset("samsat-qb50"), Environment(orbit), torques)


def tip_off() -> TipOff:
    return TipOff(NormalRates(np.radians((1.5, 2.5, 2.5))), AngleDispersion(math.radians(15.0)))


def cache_sizes() -> dict[str, str]:
    """The CPU's cache sizes as sysfs gives them for cpu0 (level and type → size), empty elsewhere."""
    sizes = {}
    for index in sorted(Path("/sys/devices/system/cpu/cpu0/cache").glob("index*")):
        try:
            level = (index / "level").read_text().strip()
            kind = (index / "type").read_text().strip()
            sizes[f"L{level} {kind}"] = (index / "size").read_text().strip()
        except OSError:
            continue
    return sizes


def vector_width() -> str:
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    return "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "other"


def throughput(model, method: str, chunk: int, n: int, lanes_per_device: int | None = 0) -> float:
    """Realisation-orbits/s of ``n`` realisations in chunks of ``chunk`` (compiled by a first chunk, untimed);
    ``lanes_per_device`` 0: each chunk in one batch (the sweep), None: the engine's default batches."""
    integrator = Integrator(STEP_S, method=method)
    options = dict(chunk_size=chunk, progress=False, lanes_per_device=lanes_per_device)
    driver.run_ensemble(model, tip_off(), 1, chunk, HORIZON_S, integrator, **options)
    t0 = time.perf_counter()
    driver.run_ensemble(model, tip_off(), 2, n, HORIZON_S, integrator, **options)
    return n * (HORIZON_S / 5400.0) / (time.perf_counter() - t0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realisations", type=int, default=16384)
    parser.add_argument("--quick", action="store_true", help="2048 realisations, three sizes")
    parser.add_argument("--rounds", type=int, default=3, help="round-robin passes; each configuration's best is kept")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = parser.parse_args()
    sizes = (256, 1024, 4096) if args.quick else CHUNK_SIZES
    n = 2048 if args.quick else args.realisations
    load_at_start = os.getloadavg()
    model = benchmark_model()
    devices = len(jax.local_devices())
    default = ensemble.choose_chunk_size(n, devices)
    default_batch = ensemble.batch_lanes(default, devices, ensemble.default_lanes_per_device())
    # Round-robin over the configurations, --rounds times, keeping each one's best: the VM's speed
    # drifts by up to 2× over minutes (same program, measured 7164 and 14736/s in one sweep), so a
    # configuration measured once, in its own minute, can be compared with another only by chance.
    configurations = [(chunk, 0, False) for chunk in sorted(sizes)] + [(default, None, True)]
    measured = {}
    for round_index in range(args.rounds):
        for method in METHODS:
            for chunk, lanes_per_device, is_default in configurations:
                rate = throughput(model, method, chunk, n, lanes_per_device)
                measured.setdefault((method, chunk, is_default), []).append(rate)
                what = f"default (chunk {default} in batches of {default_batch})" if is_default else f"chunk {chunk}"
                print(f"  round {round_index + 1} {method} {what}: {rate:.0f} realisation-orbits/s", flush=True)
    rows = [
        dict(
            method=method,
            chunk_size=chunk,
            default=is_default,
            realisation_orbits_per_s=max(rates),
            all_rounds=rates,
        )
        for (method, chunk, is_default), rates in measured.items()
    ]
    best = {m: max(r["realisation_orbits_per_s"] for r in rows if r["method"] == m) for m in METHODS}
    summary = dict(
        date_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        quick=bool(args.quick),
        machine=dict(
            cpu=cpu_name(),
            vector_width=vector_width(),
            caches=cache_sizes(),
            platform=platform.platform(),
            jax=jax.__version__,
            devices=[str(d) for d in jax.devices()],
            load_average_1_5_15_min=dict(start=list(load_at_start), end=list(os.getloadavg())),
        ),
        case=dict(
            step_s=STEP_S, horizon_s=HORIZON_S, realisations=n, default_chunk_size=default, default_batch=default_batch
        ),
        runs=rows,
        default_against_best={
            m: next(r["realisation_orbits_per_s"] for r in rows if r["method"] == m and r["default"]) / best[m]
            for m in METHODS
        },
    )
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "chunk_sweep_quick" if args.quick else "chunk_sweep"
    (args.out / f"{stem}.json").write_text(json.dumps(summary, indent=2) + "\n")
    machine = summary["machine"]
    caches = ", ".join(f"{k} {v}" for k, v in machine["caches"].items())
    lines = [
        "# Monte Carlo throughput against the chunk size (issue 17, item 5)",
        "",
        f"{summary['date_utc']}, {machine['cpu']} ({machine['vector_width']}; {caches}), "
        f"{', '.join(machine['devices'])}, JAX {jax.__version__}; load average (1 min) "
        f"{machine['load_average_1_5_15_min']['start'][0]:.2f} at the start, "
        f"{machine['load_average_1_5_15_min']['end'][0]:.2f} at the end.",
        "",
        f"The Fig. 3 benchmark case (benchmarks/montecarlo.py), {n} realisations over one orbit, h = {STEP_S:g} s, "
        f"through run_ensemble, each chunk in one batch, and last the engine's defaults: chunks of {default} "
        f"(choose_chunk_size) run in batches of {default_batch} lanes (default_lanes_per_device). Realisation-orbits "
        f"per second, the best of {args.rounds} round-robin rounds over all the configurations:",
        "",
        "| chunk size | " + " | ".join(METHODS) + " |",
        "|---|" + "---|" * len(METHODS),
    ]
    for chunk, is_default in [(c, False) for c in sorted(sizes)] + [(default, True)]:
        cells = []
        for m in METHODS:
            rate = next(
                r["realisation_orbits_per_s"]
                for r in rows
                if r["method"] == m and r["chunk_size"] == chunk and r["default"] == is_default
            )
            text = f"{rate:.0f}"
            cells.append(f"**{text}**" if rate == best[m] else text)
        label = f"default: {chunk} in batches of {default_batch}" if is_default else str(chunk)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Default against the best of the sweep: "
        + ", ".join(f"{m} {100 * v:.0f} %" for m, v in summary["default_against_best"].items())
        + ".",
        "",
    ]
    (args.out / f"{stem}.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
