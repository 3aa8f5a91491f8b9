"""Ray against Dask distributed for the ensemble's chunks: start-up, per-task overhead, memory, compiled-program reuse.

    python benchmarks/cluster.py [--engines dask ray] [--repeats 2]

Writes ``benchmarks/results/cluster.md`` (and ``cluster.json``). Per engine, in this order:

1. **Start-up**: the bare engine's local cluster of 2 worker processes (one thread each) until
   both answer a task (a no-op that returns the worker's pid), best and worst of ``--repeats``.
2. **Memory per worker**: the resident set of each worker process (psutil) of the bare engine, and
   after the chunks below (JAX, aerostab and the compiled chunk loaded), and the resident set of
   the engine's other processes (Ray's raylet, GCS, agents; Dask runs its scheduler and the
   workers' nannies inside the driver).
3. **Per-task overhead** at a 4096-lane chunk of the Fig. 3 case with a tiny horizon (two RK4
   steps of 4 s: the integration is negligible), one worker with all cores: the chunks are sent
   one at a time and the driver's round trip minus the worker's own compute time is the overhead
   (serialising the job and the 4096 results, scheduling, transfer); beside it the same chunks in
   this process (:class:`aerostab.montecarlo.ensemble.InProcess`).
4. **Compiled program kept**: each task reports the JAX compile events of its worker during the
   task (:func:`aerostab.cluster.worker.compile_events`); the first task of a worker traces and
   compiles (or loads from the persistent cache), the following ones of the same shape must report 0.
5. **Throughput against worker count**: the same ensemble (``--throughput-chunks`` chunks of 4096
   over a quarter orbit) in this process (2 CPU devices, as ``aerostab run``), on 1 worker
   (2 devices) and on 2 workers (1 device each), best of ``--passes`` warm passes, in
   realisation-orbits per second; every cluster result is checked bit for bit against the
   in-process one.

The worker set-up is the CLI's own (:func:`aerostab.jax_setup.configure_jax`). The machine is shared: the
report gives the load average before and after.
"""

import argparse
import functools
import hashlib
import json
import os
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import cpu_name  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
LANES = 4096
ORBIT_S = 5400.0


def cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def fig3_job(horizon_s: float, step_s: float, chunk_size: int = LANES):
    """The Fig. 3 case (SamSat-QB50 at 330 km, 3σ = (0.5, 2.5, 2.5) °/s, RK4) as a ChunkJob."""
    from aerostab.montecarlo.ensemble import ChunkJob
    from aerostab.study import load_study
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    study = (
        load_study(
            {
                "name": "cluster-benchmark",
                "kind": "alpha_max_cdf",
                "spacecraft": {"preset": "samsat-qb50"},
                "orbit": {"altitude_km": 330},
                "initial": {
                    "alpha0_deg": 15,
                    "rates": {"law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}},
                },
                "simulation": {"horizon_s": horizon_s, "step_s": step_s},
                "montecarlo": {"realisations": chunk_size, "seed": 1, "chunk_size": chunk_size},
            }
        )
        .cases[0]
        .study
    )
    return ChunkJob(
        build_model(study),
        build_tip_off(study.initial),
        1,
        chunk_size,
        float(horizon_s),
        build_integrator(study.simulation),
    )


def chunks_of(n_chunks: int, chunk_size: int = LANES):
    from aerostab.montecarlo.ensemble import Chunk

    return [
        Chunk(k * chunk_size, (k + 1) * chunk_size, np.arange(k * chunk_size, (k + 1) * chunk_size, dtype=np.int64))
        for k in range(n_chunks)
    ]


def rss(pid: int) -> int:
    import psutil

    try:
        return int(psutil.Process(pid).memory_info().rss)
    except psutil.Error:
        return 0


def helper_rss(worker_pids) -> int:
    """Resident set of this process's descendants that are not workers (the engine's own daemons)."""
    import psutil

    total = 0
    for child in psutil.Process().children(recursive=True):
        if child.pid not in worker_pids:
            try:
                total += child.memory_info().rss
            except psutil.Error:
                pass
    return total


def worker_setup(n_workers: int):
    from aerostab.compilation import usable_cores
    from aerostab.jax_setup import configure_jax

    return functools.partial(configure_jax, cpu_devices=max(1, usable_cores() // n_workers))


# --------------------------------------------------------------------------------------------
# The two engines behind one small interface: start(n), pids(), map_chunks(job, chunks), stop()


class DaskEngine:
    name = "dask"

    def version(self):
        import distributed

        return f"distributed {distributed.__version__}"

    def start(self, n_workers: int, bare: bool = False):
        from aerostab.cluster import open_cluster

        if bare:  # no JAX set-up plugin: the engine alone, as Ray's start-up below
            import logging

            from distributed import Client, LocalCluster

            cluster = LocalCluster(
                n_workers=n_workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
            )
            self.executor = type("Bare", (), {})()
            self.executor.client = Client(cluster)
            self.executor.worker_pids = lambda: self.executor.client.run(os.getpid)
            self.executor.close = lambda: (self.executor.client.close(), cluster.close())
        else:
            self.executor = open_cluster(f"local:{n_workers}", worker_setup(n_workers))
            self.executor.__enter__()
        self.pids()  # every worker answers

    def pids(self) -> list[int]:
        return sorted(self.executor.worker_pids().values())

    def map_chunks(self, job, chunks):
        for chunk, arrays in self.executor.map_chunks(job, chunks):
            yield chunk, arrays, self.executor.tasks[-1][2]  # the stats of the chunk just received

    def stop(self):
        self.executor.close()


def _ray_pid(_):
    import os
    import time

    time.sleep(0.3)  # keeps a worker busy so that the next task goes to the other one
    return os.getpid()


class RayEngine:
    name = "ray"

    def version(self):
        import ray

        return f"ray {ray.__version__}"

    def start(self, n_workers: int, bare: bool = False):
        import ray

        from aerostab.cluster.worker import run_chunk_task

        self.n_workers = n_workers
        self.setup = worker_setup(n_workers)
        ray.init(num_cpus=n_workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
        self._pid = ray.remote(num_cpus=1)(_ray_pid)
        self._task = ray.remote(num_cpus=1, max_retries=3)(run_chunk_task)
        self.pids()

    def pids(self) -> list[int]:
        import ray

        return sorted(set(ray.get([self._pid.remote(i) for i in range(self.n_workers)])))

    def map_chunks(self, job, chunks):
        import ray

        from aerostab.cluster.worker import backend_signature

        payload = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
        token = hashlib.sha256(payload).hexdigest()
        payload_ref = ray.put(payload)
        signature = backend_signature()
        pending = [self._task.remote(self.setup, signature, token, payload_ref, chunk) for chunk in chunks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            chunk, arrays, stats = ray.get(done[0])
            yield chunk, arrays, stats

    def stop(self):
        import ray

        ray.shutdown()


ENGINES = {"dask": DaskEngine, "ray": RayEngine}


# --------------------------------------------------------------------------------------------
# Measurements


def measure_startup(engine_type, repeats: int) -> dict:
    """Start-up of the bare engine (2 workers answering a task) and the idle workers' and helpers' memory."""
    times, idle, helpers = [], [], []
    for _ in range(repeats):
        engine = engine_type()
        started = time.perf_counter()
        engine.start(2, bare=True)
        times.append(time.perf_counter() - started)
        pids = engine.pids()
        idle += [rss(pid) for pid in pids]
        helpers.append(helper_rss(set(pids)))
        engine.stop()
        time.sleep(1.0)
    return {"startup_s": times, "bare_worker_rss": idle, "bare_helper_rss": helpers}


def best_pass(engine, job, chunks, reference, passes: int):
    """The fastest of ``passes`` warm passes over ``chunks`` [s], and whether every pass gave the reference's bits."""
    walls, identical, stats = [], True, []
    for _ in range(passes):
        started = time.perf_counter()
        results = list(engine.map_chunks(job, chunks))
        walls.append(time.perf_counter() - started)
        stats += [s for _, _, s in results]
        identical &= all(
            all(np.array_equal(arrays[k], reference[chunk.start][k]) for k in arrays) for chunk, arrays, _ in results
        )
    return walls, bool(identical), stats


def in_process(job, chunks):
    from aerostab.montecarlo.ensemble import InProcess, realisation_mesh

    executor = InProcess(realisation_mesh())
    started = time.perf_counter()
    out = {chunk.start: arrays for chunk, arrays in executor.map_chunks(job, chunks)}
    return time.perf_counter() - started, out


def measure_overhead(engine_type, job, n_chunks: int) -> dict:
    """One worker (all cores): chunks one at a time; round trip minus the worker's compute time."""
    chunks = chunks_of(n_chunks + 1)
    engine = engine_type()
    engine.start(1)
    (idle_pid,) = engine.pids()
    idle_rss = rss(idle_pid)
    rounds, computes, compile_events = [], [], []
    for chunk in chunks:
        started = time.perf_counter()
        ((_, _, stats),) = list(engine.map_chunks(job, [chunk]))
        rounds.append(time.perf_counter() - started)
        computes.append(stats["compute_s"])
        compile_events.append(stats["compile_events"])
    loaded_rss = rss(idle_pid)
    engine.stop()
    # the first chunk compiles; the others measure the overhead
    overhead = [r - c for r, c in zip(rounds[1:], computes[1:], strict=True)]
    in_process_s, _ = in_process(job, chunks[:1])  # warm-up / compile here
    in_process_s, _ = in_process(job, chunks[1:])
    return {
        "round_trip_s": rounds,
        "compute_s": computes,
        "compile_events": compile_events,
        "overhead_s_median": float(np.median(overhead)),
        "overhead_s_max": float(np.max(overhead)),
        "worker_chunk_s_median": float(np.median(computes[1:])),
        "in_process_chunk_s": in_process_s / n_chunks,
        "one_worker_rss_idle": idle_rss,
        "one_worker_rss_loaded": loaded_rss,
    }


def measure_workers(engine_type, job, n_workers: int, n_chunks: int, reference, passes: int) -> dict:
    """``n_workers`` workers: warm passes (best of ``passes``), memory of each worker and of the engine's
    helpers after them, compile events per worker (first pass included)."""
    engine = engine_type()
    engine.start(n_workers)
    pids = engine.pids()
    chunks = chunks_of(n_chunks)
    first = list(engine.map_chunks(job, chunks))  # every worker compiles (or loads) here
    walls, identical, stats = best_pass(engine, job, chunks, reference, passes)
    loaded = {pid: rss(pid) for pid in pids}
    helpers = helper_rss(set(pids))
    engine.stop()
    per_worker: dict[int, list[int]] = {}
    for task in [s for _, _, s in first] + stats:
        per_worker.setdefault(task["pid"], []).append(task["compile_events"])
    return {
        "pids": pids,
        "devices": sorted({task["devices"] for task in stats}),
        "worker_chunk_s_median": float(np.median([task["compute_s"] for task in stats])),
        "rss_loaded": loaded,
        "helper_rss": helpers,
        "pass_s": walls,
        "compile_events_per_worker": {str(pid): events for pid, events in per_worker.items()},
        "bit_identical": identical,
    }


# --------------------------------------------------------------------------------------------
# Report


def mib(value) -> str:
    return f"{value / 2**20:.0f}"


def write_report(meta, results, stem: str = "cluster") -> Path:
    lines = [
        "# Cluster engines: Ray against Dask distributed",
        "",
        f"CPU: {meta['cpu']} ({meta['cores']} cores usable, avx512f {'yes' if meta['avx512f'] else 'no'}), "
        f"Python {meta['python']}, JAX {meta['jax']}; {', '.join(meta['versions'])}. "
        f"Load average (1, 5, 15 min) {meta['load_start']} at the start, {meta['load_end']} at the end "
        "(the machine is shared with other jobs: times are wall times under that load). "
        f"`python benchmarks/cluster.py {' '.join(meta['argv'])}`.",
        "",
        "Fig. 3 case (SamSat-QB50, 330 km, RK4), chunks of 4096 realisations (in the engine's default batches); "
        "the workers run the CLI's JAX set-up "
        "(one CPU device per core of their share).",
        "",
        "| | " + " | ".join(results) + " |",
        "|---|" + "---|" * len(results),
    ]

    def row(label, values):
        lines.append(f"| {label} | " + " | ".join(values) + " |")

    row(
        "start-up of a local cluster, 2 workers [s] (best / worst)",
        [f"{min(r['startup_s']):.2f} / {max(r['startup_s']):.2f}" for r in results.values()],
    )
    row(
        "per-task overhead at 4096 lanes [ms] (median / max)",
        [
            f"{1e3 * r['overhead']['overhead_s_median']:.0f} / {1e3 * r['overhead']['overhead_s_max']:.0f}"
            for r in results.values()
        ],
    )
    row(
        "tiny-horizon chunk: in the worker / in this process [ms]",
        [
            f"{1e3 * r['overhead']['worker_chunk_s_median']:.0f} / {1e3 * r['overhead']['in_process_chunk_s']:.0f}"
            for r in results.values()
        ],
    )
    row(
        "worker RSS: engine alone / after the chunks (JAX, aerostab, the compiled chunk) [MiB]",
        [
            f"{mib(np.median(r['bare_worker_rss']))} / "
            + ", ".join(mib(r["two"]["rss_loaded"][p]) for p in r["two"]["pids"])
            for r in results.values()
        ],
    )
    row(
        "engine's other processes, RSS [MiB] (2 workers)",
        [mib(r["two"]["helper_rss"]) for r in results.values()],
    )
    row(
        "compile events per task, by worker (first pass, then the warm passes)",
        [
            "; ".join(" ".join(str(e) for e in events) for events in r["two"]["compile_events_per_worker"].values())
            for r in results.values()
        ],
    )
    lines += [
        "",
        "## Throughput against worker count",
        "",
        f"{meta['throughput_chunks']} chunks of 4096 realisations over {meta['throughput_horizon_s']:.0f} s "
        f"(a quarter orbit, RK4 at {meta['throughput_step_s']:g} s), the best of {meta['passes']} warm (compiled) "
        "passes, in realisation-orbits per second (the worst pass in brackets: the machine is shared). Every "
        "cluster result equals the in-process one bit for bit (np.array_equal of every array, every pass).",
        "",
        "| engine | in this process (2 devices) | 1 worker (2 devices) | 2 workers (1 device each) | bit-identical |",
        "|---|---|---|---|---|",
    ]
    chunk_rows = []
    orbits = meta["throughput_chunks"] * LANES * meta["throughput_horizon_s"] / ORBIT_S

    def rate(walls):
        return f"{orbits / min(walls):.0f} ({orbits / max(walls):.0f})"

    for name, r in results.items():
        lines.append(
            f"| {name} | {rate(meta['in_process_s'])} | {rate(r['one']['pass_s'])} | {rate(r['two']['pass_s'])} | "
            f"{'yes' if r['one']['bit_identical'] and r['two']['bit_identical'] else 'NO'} |"
        )
        chunk_rows.append(
            f"| {name} | {r['one']['devices']} | {1e3 * r['one']['worker_chunk_s_median']:.0f} | "
            f"{r['two']['devices']} | {1e3 * r['two']['worker_chunk_s_median']:.0f} |"
        )
    lines += [
        "",
        "Inside the workers (the task's own compute time, median over the warm passes): the devices of each "
        "worker and the time of one chunk. A chunk of 4096 runs in batches of the default lanes per device "
        "(aerostab/montecarlo/lanes.py), so a worker with one device runs twice the batches of one with two.",
        "",
        "| engine | devices (1 worker) | chunk [ms] (1 worker) | devices (2 workers) | chunk [ms] (2 workers) |",
        "|---|---|---|---|---|",
        *chunk_rows,
    ]
    lines.append("")
    path = RESULTS / f"{stem}.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    (RESULTS / f"{stem}.json").write_text(json.dumps({"meta": meta, "results": results}, indent=2, default=str))
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", nargs="+", default=["dask", "ray"], choices=sorted(ENGINES))
    parser.add_argument("--repeats", type=int, default=2, help="start-ups per engine")
    parser.add_argument("--overhead-chunks", type=int, default=8)
    parser.add_argument("--throughput-chunks", type=int, default=8)
    parser.add_argument("--passes", type=int, default=3, help="warm passes per throughput measurement (best kept)")
    parser.add_argument("--stem", default="cluster", help="report name: benchmarks/results/STEM.md and .json")
    args = parser.parse_args(argv)

    from aerostab.jax_setup import configure_jax

    load_start = [round(x, 2) for x in os.getloadavg()]
    configure_jax()
    import jax

    from aerostab.compilation import usable_cores

    tiny = fig3_job(8.0, 4.0)
    step = 4.0
    horizon = ORBIT_S / 4
    work = fig3_job(horizon, step)
    chunks = chunks_of(args.throughput_chunks)
    in_process(work, chunks[:1])  # compile
    walls = []
    for _ in range(args.passes):
        wall, reference = in_process(work, chunks)
        walls.append(wall)
    results = {}
    versions = []
    for name in args.engines:
        engine_type = ENGINES[name]
        versions.append(engine_type().version())
        print(f"{name}: start-up", flush=True)
        result = measure_startup(engine_type, args.repeats)
        print(f"{name}: per-task overhead", flush=True)
        result["overhead"] = measure_overhead(engine_type, tiny, args.overhead_chunks)
        for key, n_workers in (("one", 1), ("two", 2)):
            print(f"{name}: {n_workers} worker(s)", flush=True)
            result[key] = measure_workers(engine_type, work, n_workers, args.throughput_chunks, reference, args.passes)
        results[name] = result
    meta = {
        "cpu": cpu_name(),
        "avx512f": "avx512f" in cpu_flags(),
        "cores": usable_cores(),
        "python": sys.version.split()[0],
        "jax": jax.__version__,
        "versions": versions,
        "load_start": load_start,
        "load_end": [round(x, 2) for x in os.getloadavg()],
        "argv": list(argv if argv is not None else sys.argv[1:]),
        "in_process_s": walls,
        "passes": args.passes,
        "throughput_chunks": args.throughput_chunks,
        "throughput_horizon_s": horizon,
        "throughput_step_s": step,
    }
    print(write_report(meta, results, args.stem).read_text())


if __name__ == "__main__":
    main()
