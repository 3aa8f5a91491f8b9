"""How fast the light commands answer: ``aerostab --help``, ``list`` and ``validate`` of every gallery study.

Target (issue 12): under one second each, in a fresh process, on the machine at hand. Each command
runs ``REPEATS`` times as a new ``python -m aerostab.cli`` process; the table gives the median and
the worst wall time. As the baseline, in the same run, the same interpreter start-up with the
imports the CLI used to pay before it answered: ``import jax`` and ``configure_jax()``.

    python benchmarks/cli_latency.py      # writes benchmarks/results/cli_latency.md
"""

import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

from machine import cpu_name  # benchmarks/machine.py (a script's folder is on sys.path)

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results" / "cli_latency.md"
REPEATS = 5
TARGET_S = 1.0


def wall_times(args: list[str]) -> list[float]:
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, check=False)
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    commands = [
        ("aerostab --help", ["-m", "aerostab.cli", "--help"]),
        ("aerostab list", ["-m", "aerostab.cli", "list"]),
    ]
    for study in sorted((REPO / "studies").glob("*.yaml")):
        commands.append((f"aerostab validate studies/{study.name}", ["-m", "aerostab.cli", "validate", str(study)]))
    baselines = [
        ("python -c pass (interpreter start-up)", ["-c", "pass"]),
        (
            "import jax; configure_jax() (what the CLI paid first, before)",
            ["-c", "from aerostab.jax_setup import configure_jax; configure_jax()"],
        ),
    ]
    rows = []
    for label, args in commands + baselines:
        times = wall_times(args)
        rows.append((label, statistics.median(times), max(times)))
        print(f"{label}: median {rows[-1][1]:.2f} s, worst {rows[-1][2]:.2f} s", flush=True)
    worst = max(worst for label, _, worst in rows[: len(commands)])
    lines = [
        "# CLI latency",
        "",
        f"CPU: {cpu_name()} ({platform.machine()}), Python {platform.python_version()}; "
        f"{REPEATS} fresh processes per command; `python benchmarks/cli_latency.py`.",
        "",
        "| command | median [s] | worst [s] |",
        "|---|---|---|",
        *(f"| {label} | {median:.2f} | {slowest:.2f} |" for label, median, slowest in rows),
        "",
        f"Worst of the light commands: {worst:.2f} s against the {TARGET_S:.0f} s target "
        f"({'met' if worst < TARGET_S else 'NOT met'}).",
        "",
    ]
    RESULTS.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {RESULTS.relative_to(REPO)}")


if __name__ == "__main__":
    main()
