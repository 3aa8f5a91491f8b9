"""What a study asks of the machine, estimated before anything runs: work, memory, table rows.

Every key of a study can be valid on its own while the whole is beyond any machine: 10⁹
realisations over a year of simulated time, a 1e-4 s step over a month, a 10⁵ × 10⁵ grid. Such
a study must be refused at once with the estimate, not started to hang or run out of memory.
Each kind estimates its own size (:meth:`aerostab.study.kinds.StudyKind.size_estimate`):

- **work**, in lane-steps: integration steps summed over every realisation of every case
  (padding to whole chunks included). The engine does some 10⁶-10⁷ lane-steps per second on
  CPU core (``benchmarks/``), so :data:`WORK_LIMIT_LANE_STEPS` is hours to days of CPU time;
- **memory** that the run keeps: samples, records, kept steps [bytes];
- **table rows** written to CSV.

Beyond :data:`WORK_LIMIT_LANE_STEPS`, :data:`TABLE_ROWS_LIMIT` or half of this machine's memory a
study runs only with the top-level key ``confirm_large_run: true``; beyond all of the machine's
memory it is refused whatever it says. The messages give the estimate and the keys that drive it.
"""

import dataclasses
import math
import os

#: Lane-steps beyond which a study needs ``confirm_large_run: true`` (hours to days of CPU time).
WORK_LIMIT_LANE_STEPS = 1e11

#: CSV rows (all tables together) beyond which a study needs ``confirm_large_run: true`` (about 1 GB of text).
TABLE_ROWS_LIMIT = 1e7

#: Name of the top-level key that confirms a large run.
CONFIRM_KEY = "confirm_large_run"


@dataclasses.dataclass
class SizeEstimate:
    """A study's size: ``lane_steps``, ``memory_bytes`` kept by the run, ``table_rows`` written.

    ``drivers``: the dotted keys that set each figure (named in the messages).
    """

    lane_steps: float = 0.0
    memory_bytes: float = 0.0
    table_rows: float = 0.0
    drivers: dict[str, str] = dataclasses.field(default_factory=dict)

    def __add__(self, other: "SizeEstimate") -> "SizeEstimate":
        return SizeEstimate(
            self.lane_steps + other.lane_steps,
            self.memory_bytes + other.memory_bytes,
            self.table_rows + other.table_rows,
            {**self.drivers, **other.drivers},
        )


def machine_memory_bytes() -> float:
    """Physical memory of this machine [bytes] (inf where the system does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return math.inf


def padded(count: int, chunk: int | None) -> int:
    """``count`` rounded up to whole chunks of ``chunk`` (the ensembles pad the last chunk)."""
    if chunk is None or chunk <= 0:
        return int(count)
    return -(-int(count) // int(chunk)) * int(chunk)


def _bytes_text(value: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if value >= size:
            return f"{value / size:.3g} {unit}"
    return f"{value:.3g} bytes"


def size_issues(estimate: SizeEstimate, confirmed: bool, memory_bytes: float | None = None) -> list[tuple[str, str]]:
    """(key, message) pairs for a study whose ``estimate`` exceeds the limits (module docstring)."""
    memory = machine_memory_bytes() if memory_bytes is None else memory_bytes
    issues = []
    hint = f"set {CONFIRM_KEY}: true at the top of the study to run it anyway"

    def key(name: str) -> str:
        return estimate.drivers.get(name, CONFIRM_KEY)

    if estimate.memory_bytes > memory:
        issues.append(
            (
                key("memory"),
                f"the run would keep about {_bytes_text(estimate.memory_bytes)} in memory, more than this machine's "
                f"{_bytes_text(memory)}; make the study smaller (fewer realisations, cases or records)",
            )
        )
    elif estimate.memory_bytes > memory / 2 and not confirmed:
        issues.append(
            (
                key("memory"),
                f"the run would keep about {_bytes_text(estimate.memory_bytes)} in memory, more than half of this "
                f"machine's {_bytes_text(memory)}; {hint}",
            )
        )
    if estimate.lane_steps > WORK_LIMIT_LANE_STEPS and not confirmed:
        issues.append(
            (
                key("work"),
                f"the run would take about {estimate.lane_steps:.3g} integration steps (realisations × steps, all "
                f"cases), more than {WORK_LIMIT_LANE_STEPS:.0e}: hours to days of CPU time; {hint}",
            )
        )
    if estimate.table_rows > TABLE_ROWS_LIMIT and not confirmed:
        issues.append(
            (
                key("rows"),
                f"the run would write about {estimate.table_rows:.3g} table rows, more than {TABLE_ROWS_LIMIT:.0e}; "
                f"{hint}",
            )
        )
    return issues
