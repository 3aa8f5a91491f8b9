"""Monte Carlo throughput: the aerostab engine against SciPy, numba and heyoka, side by side (issue 4).

Reference problem (the Fig. 3 case with a fixed density, one orbit): ``samsat-qb50`` on a
circular 330 km orbit (GOST 4401-81 density at 330 km, no decay, atmosphere at rest),
aerodynamic + gravity-gradient torques, α0 = 15° in the orbit plane, tip-off rates relative to
the orbital frame, normal per axis with 3σ = (1.5, 2.5, 2.5) °/s, horizon 5400 s.

One run measures, on the same machine and in the same process:

1. accuracy — α_max of ``--reference`` realisations from every method against the tight
   SciPy DOP853 reference of ``benchmarks/baselines.py`` (rtol 1e-12, segments between face
   crossings; its own error ≈ 2e-9°); per method the settings that reach α_max error ≤ 1e-4°
   and ≤ 1e-2° are picked from a sweep (the engine's step for each of its two tableaus, RK4 and
   Tsit5; both are timed and the faster is the engine's number);
2. speed at those settings, in realisation-orbits per second: the engine through its real
   path (:func:`aerostab.montecarlo.run_ensemble`: sampling, chunks, reductions) for 10³,
   10⁴, 10⁵ realisations, compile time separately; numba RK4 (``prange``, all cores) on
   ``--baseline-n`` realisations; heyoka's batch Taylor integrator on ``--heyoka-n``; the SciPy
   loop on ``--scipy-n``;
3. peak resident memory of a 10⁶-realisation engine run (in a subprocess, horizon
   ``--memory-horizon-s``: the engine's memory does not depend on the horizon — it keeps
   running reductions only);
4. the fraction of this CPU's peak double-precision FLOP rate the engine reaches (XLA's cost
   analysis of the compiled chunk over its run time; the peak is cores × clock × 32 flops per
   cycle for AVX-512 with two FMA units, or 16 with AVX2, from ``/proc/cpuinfo``).

    python benchmarks/montecarlo.py            # writes benchmarks/results/montecarlo.{json,md}
    python benchmarks/montecarlo.py --quick    # smaller counts, a few minutes
    NPROC=1 python benchmarks/montecarlo.py    # XLA's CPU thread pool limited to one thread

The engine runs as ``aerostab run`` does (:func:`aerostab.compilation.configure_cpu_backend`:
XLA's multi-output fusion, one CPU device per core; ``JAX_NUM_CPU_DEVICES=1`` gives one device).

On a machine with a GPU the engine rows run there (same code), and a 10⁶-realisation run is timed.
"""

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import jax

from aerostab.compilation import configure_cpu_backend

# as the CLI does: XLA's multi-output fusion and one CPU device per core (before any JAX operation)
configure_cpu_backend()
jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import baselines  # noqa: E402
from machine import cpu_name  # noqa: E402

import aerostab  # noqa: E402
import aerostab.dynamics  # noqa: E402
from aerostab import compilation  # noqa: E402
from aerostab.montecarlo import driver, ensemble  # noqa: E402
from aerostab.montecarlo.dispersions import AngleDispersion, NormalRates, TipOff  # noqa: E402
from aerostab.simulate import Integrator, simulate  # noqa: E402

HORIZON_S = baselines.HORIZON_S
TARGETS_DEG = (1e-4, 1e-2)
#: Engine steps swept per Runge–Kutta method (``Integrator.method``).
ENGINE_STEPS_S = {
    "rk4": (2.0, 3.0, 3.5, 4.0, 8.0, 12.0, 14.0),
    "tsit5": (8.0, 10.0, 12.0, 14.0, 16.0, 20.0, 25.0, 30.0, 35.0),
}
ENGINE_LABELS = {"rk4": "aerostab (RK4 landing on crossings)", "tsit5": "aerostab (Tsit5 landing on crossings)"}
NUMBA_STEPS_S = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0)
HEYOKA_TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
SCIPY_RTOLS = (1e-5, 1e-6, 1e-7, 1e-8)


def tip_off():
    return TipOff(
        NormalRates(np.radians(baselines.RATES_3SIGMA_DEG_S)), AngleDispersion(math.radians(baselines.ALPHA0_DEG))
    )


def pick(rows, target):
    """The cheapest setting of a sweep whose error is within the target (rows sorted cheap → dear)."""
    for row in rows:
        if row["alpha_max_error_deg"] <= target:
            return row
    return None


# ---------------------------------------------------------------------------------------------
# accuracy sweeps


def engine_errors(model, y0, reference_deg, method):
    rows = []
    for h in sorted(ENGINE_STEPS_S[method], reverse=True):
        integrator = Integrator(h, method=method, until_horizon=True)
        run = compilation.filter_jit(
            jax.vmap(lambda y, integrator=integrator: simulate(model, y, HORIZON_S, integrator))
        )
        result = run(jnp.asarray(y0))
        error = float(np.max(np.abs(np.degrees(np.asarray(result.alpha_max_rad)) - reference_deg)))
        rows.append(dict(setting=h, alpha_max_error_deg=error, method=method))
        print(f"  engine {method} h = {h} s: {error:.2e} deg", flush=True)
    return rows


def baseline_errors(name, settings, alpha_of, reference_deg):
    rows = []
    for setting in settings:
        error = float(np.max(np.abs(alpha_of(setting) - reference_deg)))
        rows.append(dict(setting=setting, alpha_max_error_deg=error))
        print(f"  {name} {setting:g}: {error:.2e} deg", flush=True)
    return rows


# ---------------------------------------------------------------------------------------------
# speed


def engine_speed(model, h, n_values, method):
    """Realisation-orbits/s of run_ensemble at step h for each n (chunk size as the engine chooses it).

    Each n first runs one chunk of its lane count, so compilation stays out of the timed run;
    the compile time is that first call minus a second one-chunk call.
    """
    integrator = Integrator(h, method=method)
    devices = len(jax.local_devices())
    rows, compiled_lanes = [], set()
    for n in n_values:
        lanes = ensemble.choose_chunk_size(n, devices)
        first_compile = lanes not in compiled_lanes
        compiled_lanes.add(lanes)
        chunk_times = []
        for seed in (1, 2):
            t0 = time.perf_counter()
            driver.run_ensemble(
                model, tip_off(), seed, lanes, HORIZON_S, integrator, chunk_size=lanes, progress=False
            )
            chunk_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        result = driver.run_ensemble(model, tip_off(), 3, n, HORIZON_S, integrator, chunk_size=lanes, progress=False)
        seconds = time.perf_counter() - t0
        rows.append(
            dict(
                n=n,
                chunk_size=lanes,
                seconds=seconds,
                realisation_orbits_per_s=n * (HORIZON_S / 5400.0) / seconds,
                compile_s=chunk_times[0] - chunk_times[1] if first_compile else None,  # None: same program as above
                failed=result.n_failed,
                unlocated_crossings=int(np.sum(result.unlocated_crossings)),
                # steps the lanes need (full steps + landings); lanes idling in a chunk do not count
                flop_per_s=engine_flops_per_lane_step(model, integrator)
                * float(np.mean(math.ceil(HORIZON_S / h) + result.crossings))
                * n
                / seconds,
            )
        )
        print(f"  engine {method} h = {h} s n = {n}: {rows[-1]['realisation_orbits_per_s']:.0f}/s")
    return dict(method=method, step_s=h, compile_s=rows[0]["compile_s"], runs=rows)


def _flops(fn, *args):
    analysis = jax.jit(fn).lower(*args).compile().cost_analysis()
    analysis = analysis[0] if isinstance(analysis, list) else analysis
    return float(analysis["flops"])


def engine_flops_per_lane_step(model, integrator, lanes=256):
    """Floating-point operations of one integrator step of one realisation, as XLA's cost analysis counts
    them (every elementwise arithmetic operation, selects included). The analysis counts a loop body
    once: the chunk's while loop holds one step, whose stage scan holds one right-hand side, so a step
    is the chunk's count plus the other scanned stages' right-hand sides (2 for RK4, 4 for Tsit5),
    counted on their own."""
    scanned_stages = {"rk4": 3, "tsit5": 5}[integrator.method]
    dynamic, static = eqx.partition((model, tip_off()), eqx.is_array)

    def chunk(dynamic, seed, indices):
        m, t = eqx.combine(dynamic, static)
        y0, *_ = ensemble._draw_initial_states(m, t, seed, indices)  # a chunk's two programs, in one
        return ensemble._integrate(m, y0, HORIZON_S, integrator)

    def right_hand_sides(dynamic, states):
        m, _ = eqx.combine(dynamic, static)
        return jax.vmap(lambda y: aerostab.dynamics.rhs(m, 0.0, y, jnp.ones(3)))(states)

    step = _flops(chunk, dynamic, np.int64(1), jnp.arange(lanes))
    rhs = _flops(right_hand_sides, dynamic, jnp.tile(jnp.asarray(baselines.initial_states(1)), (lanes, 1)))
    return (step + (scanned_stages - 1) * rhs) / lanes


def cpu_peak_flop_per_s():
    """cores × clock × flops/cycle (32 with AVX-512 and two FMA units, 16 with AVX2), from /proc/cpuinfo."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None, "unknown CPU"
    mhz = [float(line.split(":")[1]) for line in info.splitlines() if line.startswith("cpu MHz")]
    flags = next((line for line in info.splitlines() if line.startswith("flags")), "")
    per_cycle = 32 if "avx512f" in flags else 16 if "avx2" in flags else 8
    cores = os.cpu_count() or 1
    clock = max(mhz) * 1e6 if mhz else float("nan")
    return cores * clock * per_cycle, f"{cores} cores × {clock / 1e9:.2f} GHz × {per_cycle} flop/cycle"


def timed(fn, *args, repeats=2):
    best = float("inf")
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return out, best


def numba_speed(p, dt, n):
    y0 = baselines.initial_states(n, seed=5)
    compile_s = baselines.numba_warm_up()
    _, seconds = timed(baselines.numba_rk4_alpha_max_deg, y0, p, dt)
    return dict(setting=dt, n=n, seconds=seconds, realisation_orbits_per_s=n / seconds, compile_s=compile_s)


def heyoka_speed(p, tol, n):
    y0 = baselines.initial_states(n, seed=5)
    _, compile_s, run_s = baselines.heyoka_alpha_max_deg(y0, p, tol, cold_compile=True)
    _, _, run_s2 = baselines.heyoka_alpha_max_deg(y0, p, tol)
    seconds = min(run_s, run_s2)
    return dict(setting=tol, n=n, seconds=seconds, realisation_orbits_per_s=n / seconds, compile_s=compile_s)


def scipy_speed(p, rtol, n):
    y0 = baselines.initial_states(n, seed=5)
    _, seconds = timed(baselines.scipy_dop853_alpha_max_deg, y0, p, rtol, repeats=1)
    return dict(setting=rtol, n=n, seconds=seconds, realisation_orbits_per_s=n / seconds, compile_s=0.0)


# ---------------------------------------------------------------------------------------------
# memory of a 10⁶ run (subprocess: its own peak RSS)

_MEMORY_SCRIPT = """
import json, math, resource, sys, time
import jax
from aerostab.compilation import configure_cpu_backend
configure_cpu_backend()
jax.config.update("jax_enable_x64", True)
sys.path.insert(0, {bench!r})
import numpy as np
import montecarlo as M
from aerostab.montecarlo import driver
from aerostab.simulate import Integrator
def peak_rss_bytes():
    # VmHWM: the high-water mark of this program's own memory. (ru_maxrss is kept across the
    # fork and exec that started it, so it reports at least the parent's size at the fork.)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
model = M.baselines._aerostab_model()
t0 = time.perf_counter()
result = driver.run_ensemble(model, M.tip_off(), 1, {n}, {horizon}, Integrator({h}, method={method!r}),
                               progress=False)
seconds = time.perf_counter() - t0
print(json.dumps(dict(n={n}, horizon_s={horizon}, seconds=seconds, failed=int(result.n_failed),
      chunk_size=int(max(b - a for a, b in result.computed_chunks)),
      peak_rss_bytes=peak_rss_bytes())))
"""


def memory_of_large_run(n, horizon_s, h, method):
    script = _MEMORY_SCRIPT.format(
        bench=str(Path(__file__).resolve().parent), n=n, horizon=horizon_s, h=h, method=method
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------
# report


def _vector_width() -> str:
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    return "AVX-512" if "avx512f" in flags else "AVX2, no AVX-512" if "avx2" in flags else platform.machine()


def _seconds(value):
    return "(compiled above)" if value is None else f"{value:.1f}"


def markdown(report):
    meta = report["meta"]
    lines = [
        f"Monte Carlo benchmark, {meta['date']}, {meta['machine']} (JAX {meta['jax']}, engine on {meta['devices']}, "
        f"XLA CPU threads {meta.get('xla_cpu_threads', 'default')}, XLA_FLAGS `{meta.get('xla_flags', '')}`; "
        f"numba {meta['numba']}, heyoka {meta['heyoka']}).",
        f"Problem: {meta['problem']}. α_max errors: max over {meta['n_reference']} realisations against SciPy "
        "DOP853 rtol 1e-12 between face crossings.",
        "",
        "| target α_max error | method | setting | α_max error [°] | realisations timed | realisation-orbits/s "
        "| compile [s] | engine speed-up |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for level in report["levels"]:
        engines = level["engines"]
        engine_rate = max((row["realisation_orbits_per_s"] for row in engines), default=float("nan"))
        for row in [*engines, *level["baselines"]]:
            ratio = engine_rate / row["realisation_orbits_per_s"]
            lines.append(
                f"| ≤ {level['target_deg']:g}° | {row['method']} | {row['setting']} | {row['alpha_max_error_deg']:.1e} "
                f"| {row['n']} | {row['realisation_orbits_per_s']:.0f} | {row['compile_s']:.1f} "
                f"| {'—' if row['method'].startswith('aerostab') else f'{ratio:.1f}×'} |"
            )
        for missing in level["not_reached"]:
            lines.append(f"| ≤ {level['target_deg']:g}° | {missing} | no setting of the sweep reaches it | | | | | |")
    lines += ["", "Speed-ups are against the faster engine row of each level.", ""]
    lines += ["Engine throughput by realisation count (run_ensemble, compile excluded):", ""]
    lines += [
        "| method | step [s] | realisations | chunk | realisation-orbits/s | compile [s] | FLOP rate (XLA count) |"
    ]
    lines += ["|---|---|---|---|---|---|---|"]
    for run in report["engine_runs"]:
        for r in run["runs"]:
            share = r["flop_per_s"] / meta["peak_flop_per_s"] if meta["peak_flop_per_s"] else float("nan")
            lines.append(
                f"| {run['method']} | {run['step_s']} | {r['n']} | {r['chunk_size']} "
                f"| {r['realisation_orbits_per_s']:.0f} | {_seconds(r['compile_s'])} "
                f"| {r['flop_per_s'] / 1e9:.1f} GFLOP/s = {100 * share:.1f} % of peak |"
            )
    memory = report.get("memory")
    if memory:
        lines += [
            "",
            f"10⁶ realisations ({memory.get('method', 'rk4')}, h = {memory.get('step_s', '?')} s, horizon "
            f"{memory['horizon_s']:.0f} s, chunks of {memory['chunk_size']}): peak resident "
            f"memory {memory['peak_rss_bytes'] / 2**30:.2f} GiB, {memory['seconds']:.0f} s.",
        ]
    lines += ["", f"Peak FLOP rate assumed: {meta['peak_note']}."]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="smaller counts (a few minutes)")
    parser.add_argument("--reference", type=int, default=8, help="realisations with a tight reference")
    parser.add_argument("--baseline-n", type=int, default=1000, help="realisations timed for numba")
    parser.add_argument("--heyoka-n", type=int, default=256, help="realisations timed for heyoka")
    parser.add_argument("--scipy-n", type=int, default=4, help="realisations timed for SciPy")
    parser.add_argument("--memory-n", type=int, default=1_000_000)
    parser.add_argument("--memory-horizon-s", type=float, default=60.0)
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = parser.parse_args()
    n_values = (1000, 10_000) if args.quick else (1000, 10_000, 100_000)
    if args.quick:
        args.memory_n = 100_000

    import heyoka
    import numba

    p = baselines.problem()
    model = baselines._aerostab_model()
    y0 = baselines.initial_states(args.reference, seed=1)
    print("reference (SciPy DOP853 rtol 1e-12, segments between crossings) ...", flush=True)
    reference = np.array([baselines.reference_alpha_max_deg(y, p) for y in y0])

    print("accuracy sweeps", flush=True)
    sweeps = dict(
        engine={method: engine_errors(model, y0, reference, method) for method in ENGINE_STEPS_S},
        numba=baseline_errors(
            "numba",
            sorted(NUMBA_STEPS_S, reverse=True),
            lambda dt: baselines.numba_rk4_alpha_max_deg(y0, p, dt),
            reference,
        ),
        heyoka=baseline_errors(
            "heyoka",
            sorted(HEYOKA_TOLS, reverse=True),
            lambda tol: baselines.heyoka_alpha_max_deg(y0, p, tol)[0],
            reference,
        ),
        scipy=baseline_errors(
            "scipy",
            sorted(SCIPY_RTOLS, reverse=True),
            lambda rtol: baselines.scipy_dop853_alpha_max_deg(y0[: min(4, len(y0))], p, rtol),
            reference[: min(4, len(y0))],
        ),
    )

    levels, engine_runs = [], []
    for target in TARGETS_DEG:
        level = dict(target_deg=target, engines=[], baselines=[], not_reached=[])
        for method, rows in sweeps["engine"].items():
            chosen = pick(rows, target)
            if chosen is None:
                level["not_reached"].append(ENGINE_LABELS[method])
                continue
            engine_runs.append(engine_speed(model, chosen["setting"], n_values, method))
            default = engine_runs[-1]
            best = max(default["runs"], key=lambda r: r["n"])
            level["engines"].append(
                dict(
                    method=ENGINE_LABELS[method],
                    integrator_method=method,
                    setting=f"h = {chosen['setting']} s",
                    step_s=chosen["setting"],
                    alpha_max_error_deg=chosen["alpha_max_error_deg"],
                    n=best["n"],
                    realisation_orbits_per_s=best["realisation_orbits_per_s"],
                    compile_s=default["compile_s"],
                )
            )
        for name, speed, n, label in (
            ("numba", numba_speed, args.baseline_n, "numba RK4 prange (dt)"),
            ("heyoka", heyoka_speed, args.heyoka_n, "heyoka batch Taylor (tol)"),
            ("scipy", scipy_speed, args.scipy_n, "SciPy DOP853 loop (rtol)"),
        ):
            chosen = pick(sweeps[name], target)
            if chosen is None:
                level["not_reached"].append(label)
                continue
            row = speed(p, chosen["setting"], n)
            print(f"  {label} {chosen['setting']:g}: {row['realisation_orbits_per_s']:.1f}/s", flush=True)
            level["baselines"].append(
                dict(
                    row,
                    method=label,
                    setting=f"{chosen['setting']:g}",
                    alpha_max_error_deg=chosen["alpha_max_error_deg"],
                )
            )
        levels.append(level)

    memory = None
    tight = next((level for level in levels if level["target_deg"] == min(TARGETS_DEG)), None)
    if tight is not None and tight["engines"]:
        fastest = max(tight["engines"], key=lambda row: row["realisation_orbits_per_s"])
        print(f"memory: {args.memory_n} realisations ...", flush=True)
        memory = memory_of_large_run(
            args.memory_n, args.memory_horizon_s, fastest["step_s"], fastest["integrator_method"]
        )
        memory["method"] = fastest["integrator_method"]
        memory["step_s"] = fastest["step_s"]

    peak, peak_note = cpu_peak_flop_per_s()
    report = dict(
        meta=dict(
            date=datetime.now(UTC).strftime("%Y-%m-%d"),
            machine=f"{cpu_name()} ({_vector_width()}), {os.cpu_count()} cores",
            jax=jax.__version__,
            numba=numba.__version__,
            heyoka=heyoka.__version__,
            devices=", ".join(str(d) for d in jax.local_devices()),
            # XLA's CPU thread pool: NPROC, read when JAX's CPU client starts (docs/integrator.md)
            xla_cpu_threads=os.environ.get("NPROC", "default"),
            xla_flags=os.environ.get("XLA_FLAGS", ""),
            aerostab=aerostab.__version__,
            problem=(
                "samsat-qb50, 330 km, fixed GOST density, atmosphere at rest, α0 = 15°, normal tip-off "
                "3σ = (1.5, 2.5, 2.5) °/s relative to the orbital frame, aero + gravity gradient, one orbit (5400 s)"
            ),
            n_reference=args.reference,
            peak_flop_per_s=peak,
            peak_note=peak_note,
            max_rss_bytes_this_process=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        ),
        reference_alpha_max_deg=reference.tolist(),
        sweeps=sweeps,
        levels=levels,
        engine_runs=engine_runs,
        memory=memory,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "montecarlo.json").write_text(json.dumps(report, indent=2))
    (out / "montecarlo.md").write_text(markdown(report))
    print(markdown(report))


if __name__ == "__main__":
    main()
