"""The driver's peak memory against the ensemble size: 10⁷ realisations in under 1 GiB (issue 17, item 3).

Runs ``aerostab run studies/quickstart.yaml`` (the Fig. 3 case: SamSat-QB50 at 330 km, normal tip-off)
over a tenth of an orbit (540 s, RK4 steps of 12 s) for each ``--sizes`` realisation count, each in
a fresh process, and reads that process's peak resident memory from the kernel
(``VmHWM`` of /proc/self/status as it ends: the high-water mark of its own resident pages,
JAX and its compiled programs included). The chunks go to the checkpoint's chunk files as they
arrive and ``samples.npz`` is written window by window from them (aerostab/montecarlo/chunk_store.py),
so the memory should grow by some tens of bytes per realisation (the schedule, one case's α_max for
the statistics), not by the 145 bytes of the nine fields. Writes ``benchmarks/results/large_ensemble.md``.
Run ``python benchmarks/large_ensemble.py`` (about 5 minutes on 2 cores).
"""

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_name  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
HORIZON_S, STEP_S = 540.0, 12.0
LIMIT_BYTES = 2**30

#: What the ``aerostab`` console script runs, then the process's own peak resident memory (VmHWM,
#: /proc/self/status) on stderr's last line.
RUN_AND_REPORT_PEAK = """
import sys
from aerostab.cli import main
status = main(sys.argv[1:])
peak = [line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(f"peak_rss_kib={peak}", file=sys.stderr)
sys.exit(status)
"""


def run_size(n: int, folder: Path) -> dict:
    """One ``aerostab run`` of ``n`` realisations in its own process: wall time, peak memory, outputs."""
    out = folder / f"n{n}"
    command = [
        sys.executable,
        "-c",
        RUN_AND_REPORT_PEAK,
        "run",
        str(ROOT / "studies" / "quickstart.yaml"),
        "--out",
        str(out),
        "--no-progress",
        "--set",
        f"montecarlo.realisations={n}",
        "--set",
        f"simulation.horizon_s={HORIZON_S}",
        "--set",
        f"simulation.step_s={STEP_S}",
    ]
    started = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"aerostab run failed for n = {n}:\n{done.stderr[-3000:]}")
    peak_kib = int(done.stderr.strip().splitlines()[-1].removeprefix("peak_rss_kib="))
    summary = json.loads((out / "summary.json").read_text())
    case = summary["cases"][0]
    row = dict(
        realisations=n,
        wall_s=wall,
        peak_rss_bytes=peak_kib * 1024,
        samples_npz_bytes=(out / "samples.npz").stat().st_size,
        failed=case["failed"],
        q50_deg=case["alpha_max_deg_quantiles"]["0.5"],
        q99_deg=case["alpha_max_deg_quantiles"]["0.99"],
    )
    shutil.rmtree(out)
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10**5, 10**6, 10**7])
    parser.add_argument("--output", default=str(Path(__file__).parent / "results" / "large_ensemble.md"))
    args = parser.parse_args(argv)
    load_start = os.getloadavg()
    folder = Path(tempfile.mkdtemp(prefix="large-ensemble-"))
    rows = []
    try:
        for n in sorted(args.sizes):
            rows.append(run_size(n, folder))
            print(json.dumps(rows[-1]), flush=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    lines = [
        "# Driver memory against the ensemble size (benchmarks/large_ensemble.py)",
        "",
        f"CPU: {cpu_name()}, {os.cpu_count()} cores; Python {platform.python_version()}. Load average (1 min) "
        f"{load_start[0]:.2f} at the start, {os.getloadavg()[0]:.2f} at the end.",
        "",
        f"`aerostab run studies/quickstart.yaml` with `simulation.horizon_s={HORIZON_S:g}` (a tenth of an orbit), "
        f"`simulation.step_s={STEP_S:g}` and `montecarlo.realisations` below, each in a fresh process; peak memory "
        "is the process's own high-water mark (`VmHWM`), JAX and its compiled programs included.",
        "",
        "| realisations | wall [s] | realisation-orbits/s | peak memory [MiB] | samples.npz [MiB] | "
        "α_max median [°] | α_max 99 % [°] |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        orbits = row["realisations"] * HORIZON_S / 5400.0
        lines.append(
            f"| {row['realisations']:.0e} | {row['wall_s']:.0f} | {orbits / row['wall_s']:.0f} | "
            f"{row['peak_rss_bytes'] / 2**20:.0f} | {row['samples_npz_bytes'] / 2**20:.0f} | "
            f"{row['q50_deg']:.2f} | {row['q99_deg']:.2f} |"
        )
    if len(rows) >= 2:
        low, high = rows[0], rows[-1]
        slope = (high["peak_rss_bytes"] - low["peak_rss_bytes"]) / (high["realisations"] - low["realisations"])
        lines += ["", f"Growth between the smallest and the largest run: {slope:.0f} bytes per realisation."]
    largest = rows[-1]
    verdict = "under" if largest["peak_rss_bytes"] < LIMIT_BYTES else "OVER"
    lines += [f"At {largest['realisations']:.0e} realisations the driver's peak is {verdict} 1 GiB."]
    Path(args.output).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
