"""Running a study: validate everything, check where it writes, run the kind, write a complete results folder.

:func:`run_study` is what ``aerostab run`` does, callable from Python. Before the kind runs
(before any JAX work), the study is validated and its results folder checked
(:func:`aerostab.out_dir.check_out_dir`): aerostab never replaces a folder it did not write,
and replaces an earlier results folder only with ``overwrite=True`` (``--overwrite``).
"""

import dataclasses
import datetime
import shutil
import sys
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from aerostab.out_dir import ResultsFolder, check_out_dir, checkpoint_dir, written_files
from aerostab.results import provenance, write_json, write_npz, write_table, write_yaml
from aerostab.study.kinds import RunContext
from aerostab.study.loader import ResolvedStudy, load_study
from aerostab.study.paper import differences as paper_differences

STUDY_YAML_HEADER = """\
The study as it was run: every default filled in, --set overrides applied.
The sections are those of the first case; `cases` lists each case with what differs from it.
Running this file again gives the same cases."""


@dataclasses.dataclass
class StudyRun:
    """What :func:`run_study` returns.

    Attributes:
        summary: the contents of summary.json.
        arrays: numpy arrays of the run (for ``trajectory``: ``case_labels`` and, per column
            of trajectory.csv, an array ``[n_cases, n_points]``, NaN-padded where cases differ
            in length; ``alpha_max_deg``, ``alpha_max_time_s`` per case).
        out_dir: the results folder (absolute path).
        study: the resolved study (its cases, each a validated model).
    """

    summary: dict[str, Any]
    arrays: dict[str, np.ndarray]
    out_dir: Path
    study: ResolvedStudy


def default_out_dir(name: str) -> Path:
    """``results/<name>`` relative to the current directory (the CLI's default too)."""
    return Path("results") / name


def run_study(
    path_or_mapping,
    out=None,
    overrides: Iterable[str] = (),
    resume: bool = False,
    *,
    overwrite: bool = False,
    progress: bool | None = None,
    command_line=None,
    before_run=None,
    executor=None,
) -> StudyRun:
    """Validate and run a study; write its results folder; return summary, arrays and folder.

    Args:
        path_or_mapping: a study YAML file, or a mapping with the same content.
        out: results folder; ``None`` → ``results/<name>`` relative to the current directory,
            for a file and for a mapping alike (exactly what ``aerostab run`` does). It must
            not exist, be an empty folder, or be an earlier results folder of aerostab's
            (replaced only with ``overwrite``); anything else is refused before the run.
        overrides: ``--set`` strings ``"dotted.key=VALUE"`` (VALUE parsed as YAML).
        resume: continue an interrupted run from its checkpoint ``.<name>.checkpoint`` beside
            the folder (kinds that checkpoint). When that checkpoint exists, the run may
            replace an earlier results folder as with ``overwrite`` (the interrupted run was
            allowed to write there).
        overwrite: replace an earlier results folder of aerostab's at ``out`` (``--overwrite``);
            never a folder holding files that aerostab did not write.
        progress: tqdm progress bars on stderr; ``None`` shows them only on a terminal.
        command_line: recorded in provenance.json (the CLI passes its argv).
        before_run: called without arguments once the study and ``out`` passed their checks,
            before JAX is imported (the CLI configures JAX there, so that a refusal costs no
            JAX start-up).
        executor: where the Monte Carlo chunks run (``--cluster``, :func:`aerostab.cluster.open_cluster`);
            ``None``: in this process. The results are the same bits either way.

    Raises:
        StudyError: the study, an option or ``out`` is wrong (nothing has been run or written).
        PrecisionError: JAX is in 32-bit mode (call :func:`aerostab.enable_x64` first).
        OutChangedError: ``out`` changed during the run so that it may not be replaced; the
            results were kept beside it (the error says where).
    """
    start_utc = datetime.datetime.now(datetime.UTC)
    start = time.perf_counter()
    overrides = tuple(overrides)
    study = load_study(path_or_mapping, overrides)
    if out is None:
        target, label = default_out_dir(study.name), f"--out {default_out_dir(study.name)} (the default)"
    else:
        target, label = out, None
    check = check_out_dir(target, overwrite=overwrite, resume=resume, study_file=study.source, label=label)
    if before_run is not None:
        before_run()
    from aerostab.precision import require_x64  # imports JAX

    require_x64()
    final_dir = check.final_dir
    checkpoints = checkpoint_dir(final_dir)
    with ResultsFolder(final_dir, overwrite=check.overwrite, label=check.label) as folder:
        context = RunContext(
            out_dir=folder.path,
            final_dir=final_dir,
            checkpoint_dir=checkpoints,
            resume=resume,
            progress=progress,
            executor=executor,
        )
        outputs = study.kind.run(study.cases, context)
        for file_name, columns in outputs.tables.items():
            write_table(folder.path / file_name, columns)
        for file_name, arrays in outputs.npz.items():
            write_npz(folder.path / file_name, arrays)  # a StreamedArray is written as it is read
        write_yaml(folder.path / "study.yaml", study.resolved_mapping(), header=STUDY_YAML_HEADER)
        kind_summary = dict(outputs.summary)
        if not overrides and (compared := paper_differences(study.name, kind_summary)):
            kind_summary["differences_from_paper"] = compared  # a gallery study as written: the paper's numbers
        # the summary is there for the figures too (written again below with the whole wall time)
        summary = {"name": study.name, "kind": study.kind.name, "wall_time_s": time.perf_counter() - start}
        write_json(folder.path / "summary.json", {**summary, **kind_summary})
        study.kind.plot(folder.path)
        wall_time_s = time.perf_counter() - start
        summary = {"name": study.name, "kind": study.kind.name, "wall_time_s": wall_time_s, **kind_summary}
        seeds = outputs.seeds or {
            case.label: case.study.montecarlo.seed for case in study.cases if hasattr(case.study, "montecarlo")
        }
        write_json(
            folder.path / "provenance.json",
            provenance(
                start_time_utc=start_utc,
                wall_time_s=wall_time_s,
                seeds=seeds,
                command_line=command_line if command_line is not None else ["python", *sys.argv],
                study_source=study.source,
                overrides=overrides,
                extra={
                    "entry": "cli" if command_line is not None else "python",
                    "resume": resume,
                    "overwrite": bool(overwrite),
                    # what aerostab wrote: a later --overwrite deletes these and refuses anything else
                    "files": sorted({*written_files(folder.path), "provenance.json", "summary.json"}),
                },
            ),
        )
        write_json(folder.path / "summary.json", summary)
    if checkpoints.is_dir() and not checkpoints.is_symlink():
        shutil.rmtree(checkpoints, ignore_errors=True)
    return StudyRun(summary=summary, arrays=outputs.arrays, out_dir=final_dir, study=study)


def validate_study(path_or_mapping, overrides: Iterable[str] = ()) -> ResolvedStudy:
    """Check a study without running it (raises StudyError listing every problem)."""
    if isinstance(path_or_mapping, Mapping | str | Path):
        return load_study(path_or_mapping, overrides)
    raise TypeError(f"expected a path or a mapping, got {type(path_or_mapping).__name__}")
