"""Command line: ``aerostab run|validate|list``.

Exit status: 0 done; 2 the study file or an option is wrong (every problem on stderr, one
``dotted.key: what is wrong, got VALUE`` line each, nothing run or written) — ``--out``
included: a target that aerostab may not write or replace is refused before anything runs,
with a line naming ``--out``; 1 an internal failure (a short message; ``--traceback`` shows
the Python traceback), or a ``--out`` target that changed during the run so that it could not
be replaced (the results are then kept beside it, the message says where); 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM) — in both cases the partial results folder is removed.

Where results go (:mod:`aerostab.out_dir`): ``--out DIR`` (default ``results/<name>`` in the
current directory) must not exist yet, or be an empty folder or an earlier results folder of
aerostab's; such a folder is replaced only with ``--overwrite``, and never when it holds files
that aerostab did not write. ``--resume`` continues from ``.<name>.checkpoint`` beside the
folder and, when that checkpoint exists, may replace an earlier results folder as
``--overwrite`` does.

The arguments are parsed before anything heavy is imported: ``--help``, ``--version``,
``list`` and ``validate`` never configure JAX. For ``run`` only, once the study validated and
``--out`` passed its checks (so that a refusal costs no JAX start-up), the CLI turns on 64-bit
floats, XLA's multi-output fusion and one CPU device per core
(:func:`aerostab.compilation.configure_cpu_backend`; a device count or ``XLA_FLAGS`` set by the
caller is kept), and JAX's persistent compilation cache, so that running a study again does
not pay its compile time again. The cache directory is ``$AEROSTAB_JAX_CACHE_DIR`` (default
``~/.cache/aerostab/jax``; set it to an empty string to turn the cache off); a cache that the
calling process already configured is left alone. With ``--cluster jax`` every process of the job
first joins it and configures JAX, before the study's checks (:mod:`aerostab.cluster.multihost`):
process 0 then runs the study, the others compute its chunks and write nothing.
"""

import argparse
import contextlib
import os
import signal
import sys
import traceback

from aerostab.jax_setup import configure_jax

#: The version shown when the package metadata cannot be read (a source tree not installed).
FALLBACK_VERSION = "0.1.0"


def package_version() -> str:
    """The installed version of aerostab, read from its metadata (the package is not imported)."""
    import importlib.metadata

    try:
        return importlib.metadata.version("aerostab")
    except importlib.metadata.PackageNotFoundError:
        return FALLBACK_VERSION


def build_parser() -> argparse.ArgumentParser:
    __version__ = package_version()
    parser = argparse.ArgumentParser(
        prog="aerostab",
        description="Attitude dynamics studies of aerodynamically stabilised CubeSats.",
        epilog="Exit status: 0 done, 2 bad study file or option, 1 internal failure.",
    )
    parser.add_argument("--version", action="version", version=f"aerostab {__version__}")
    parser.add_argument("--traceback", action="store_true", help="show the full traceback of an internal failure")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    set_help = "override a key of the file before validation (VALUE is YAML; repeatable)"
    run = commands.add_parser("run", help="run a study and write its results folder")
    run.add_argument("study", metavar="STUDY.yaml")
    run.add_argument(
        "--out",
        metavar="DIR",
        help="results folder (default: results/<name>/ in the current directory); must be new, empty, "
        "or an earlier results folder of aerostab's (see --overwrite)",
    )
    run.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an earlier results folder at --out (never a folder holding files aerostab did not write)",
    )
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="dotted.key=VALUE", help=set_help)
    run.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted Monte Carlo run from its checkpoint (.<name>.checkpoint beside --out; "
        "with that checkpoint there, an earlier results folder is replaced as with --overwrite)",
    )
    run.add_argument(
        "--cluster",
        metavar="ADDRESS|local:N|jax",
        help="run the Monte Carlo chunks (alpha_max_cdf, design verification) on several processes: "
        "local:N starts N Dask worker processes here (shut down at the end), ADDRESS (tcp://HOST:PORT) uses a "
        "running Dask scheduler's workers (both need aerostab[cluster]); jax: multi-host JAX, every process of "
        "the job runs this same command (srun, or JAX_COORDINATOR_ADDRESS, AEROSTAB_NUM_PROCESSES, "
        "AEROSTAB_PROCESS_ID), process 0 writes the results, the others compute chunks and write nothing; same "
        "results, bit for bit (docs/cluster.md)",
    )
    progress = run.add_mutually_exclusive_group()
    progress.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    progress.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")

    validate = commands.add_parser("validate", help="check a study file without running it")
    validate.add_argument("study", metavar="STUDY.yaml")
    validate.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="dotted.key=VALUE", help=set_help
    )

    commands.add_parser("list", help="list the study kinds, spacecraft presets, atmospheres and torques")
    return parser


class Terminated(BaseException):
    """SIGTERM during a run (raised in the main thread so that the partial folder is removed)."""


def _print_study_error(error, stream) -> None:
    count = len(error.issues)
    where = f"{error.source}: " if error.source else ""
    what = (
        "with the options" if error.issues and all(line.startswith("--") for line in error.issues) else "in the study"
    )
    print(f"aerostab: {where}{count} problem{'s' if count != 1 else ''} {what}; nothing was run:", file=stream)
    for line in error.issues:
        print(line, file=stream)


def _format_scalar(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value) if isinstance(value, str) else str(value)


def _open_cluster(text):
    """The executor of ``--cluster`` (started on first use), or None; a bad value is an option error (exit 2)."""
    if text is None:
        return contextlib.nullcontext()
    from aerostab.cluster import ClusterOptionError, open_cluster
    from aerostab.study.errors import StudyError

    try:
        return open_cluster(text)
    except ClusterOptionError as error:
        raise StudyError([str(error)]) from None


def _command_run(args, argv) -> int:
    from aerostab.cluster.options import ClusterConnectionError, ClusterOptionError
    from aerostab.study import run_study
    from aerostab.study.errors import StudyError

    cluster = _open_cluster(args.cluster)
    previous = signal.getsignal(signal.SIGTERM)

    def _terminate(signum, frame):  # unwind, so that the partial results folder is removed
        raise Terminated(signum)

    if previous in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _terminate)
    try:
        with cluster as executor:  # a local cluster is shut down at the end, on an error or Ctrl-C too
            before_run = configure_jax  # once the study and --out passed: a refusal costs no JAX start-up
            if multihost := executor is not None and executor.option.multihost:
                # --cluster jax: every process joins the job and configures JAX first (the workers would
                # otherwise wait for a process 0 that refused the study); leaving the block stops the workers
                executor.start()
                before_run = None
                if not executor.is_driver:
                    return executor.serve()  # computes chunks until process 0 is done; writes nothing
            run = run_study(
                args.study,
                out=args.out,
                overrides=args.overrides,
                resume=args.resume,
                overwrite=args.overwrite,
                progress=args.progress,
                command_line=["aerostab", *argv],
                before_run=before_run,
                executor=executor,
            )
            if executor is not None and not executor.started:
                print(
                    f"aerostab: --cluster: the {run.summary['kind']} kind ran in this process "
                    "(the chunks of alpha_max_cdf, design_optimisation, resonance_map, bdot, hysteresis and of "
                    "bdot_synthesis's verification run on a cluster)",
                    file=sys.stderr,
                )
            elif multihost:
                print(executor.describe(), file=sys.stderr)
    except ClusterConnectionError as error:  # --cluster unreachable, no Dask, a JAX job not joined: an option error
        raise StudyError([str(error)]) from error
    except ClusterOptionError as error:  # --cluster jax: a bad AEROSTAB_* variable
        raise StudyError([str(error)]) from None
    finally:
        if previous in (signal.SIG_DFL, None):
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
    headline = ", ".join(
        f"{key} = {_format_scalar(value)}"
        for key, value in run.summary.items()
        if key not in ("name", "kind", "wall_time_s") and isinstance(value, int | float | str) and value is not None
    )
    shown = os.path.relpath(run.out_dir) if run.out_dir.is_relative_to(os.getcwd()) else run.out_dir
    print(f"{run.summary['name']}: wrote {shown} in {run.summary['wall_time_s']:.1f} s")
    if headline:
        print(headline)
    return 0


def _command_validate(args) -> int:
    from aerostab.study import load_study

    study = load_study(args.study, args.overrides)
    count = len(study.cases)
    print(f"{args.study}: valid {study.kind.name} study {study.name!r}, {count} case{'s' if count != 1 else ''}")
    return 0


def _command_list() -> int:
    from aerostab.environment.names import ATMOSPHERE_TABLES, EXPONENTIAL_ALTITUDE_RANGE_M, table_altitude_range_m
    from aerostab.spacecraft_values import PRESET_NOTES, PRESETS
    from aerostab.study import KINDS
    from aerostab.study.errors import format_value
    from aerostab.torques.names import MAGNETIC_TORQUE_NAMES, TORQUE_NAMES

    def rows(items):
        width = max(len(name) for name, _ in items) + 2
        for name, text in items:
            lines = text.splitlines() or [""]
            print(f"  {name:<{width}}{lines[0]}")
            for line in lines[1:]:
                print(f"  {'':<{width}}{line}")

    print("Study kinds:")
    rows([(name, kind.description) for name, kind in KINDS.items()])
    print("\nSpacecraft presets (spacecraft.preset):")
    preset_rows = []
    for name, values in PRESETS.items():
        text = ", ".join(f"{key} {format_value(list(v) if isinstance(v, tuple) else v)}" for key, v in values.items())
        preset_rows.append((name, text + ("\n" + PRESET_NOTES[name] if name in PRESET_NOTES else "")))
    rows(preset_rows)
    print("\nAtmospheres (environment.atmosphere):")
    atmosphere_rows = []
    for index, name in enumerate(ATMOSPHERE_TABLES):
        low, high = table_altitude_range_m(name)
        atmosphere_rows.append((name, f"table, {low / 1e3:g}-{high / 1e3:g} km" + (" (default)" if index == 0 else "")))
    low, high = EXPONENTIAL_ALTITUDE_RANGE_M
    atmosphere_rows.append(
        ("exponential", f"{{model: exponential, rho0_kg_m3, h0_km, scale_height_km}}, {low / 1e3:g}-{high / 1e3:g} km")
    )
    rows(atmosphere_rows)
    print("\nTorques (environment.torques):")
    rows([*TORQUE_NAMES.items(), *MAGNETIC_TORQUE_NAMES.items()])
    return 0


def main(argv=None) -> int:
    """Entry point of the ``aerostab`` console script; returns the exit status.

    Parses first: only ``run`` configures (and imports) JAX, once its study and ``--out`` passed
    their checks.
    """
    from_command_line = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # argparse: usage errors exit 2, --help/--version exit 0
        return int(exit_.code or 0)

    from aerostab.out_dir import OutChangedError
    from aerostab.study.errors import StudyError

    try:
        if args.command == "run":
            return _command_run(args, argv)
        if args.command == "validate":
            return _command_validate(args)
        return _command_list()
    except StudyError as error:
        _print_study_error(error, sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated) as stop:
        terminated = isinstance(stop, Terminated)
        print(
            f"aerostab: {'terminated' if terminated else 'interrupted'}; no results folder was written", file=sys.stderr
        )
        status = 128 + (stop.args[0] if terminated else signal.SIGINT)
        if from_command_line:
            # leave at once: JAX's compiler threads may still be busy, and interpreter
            # shutdown under them can crash (seen with jaxlib 0.10 on CPU)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(status)
        return status
    except OutChangedError as error:
        print(f"aerostab: {error}", file=sys.stderr)
        return 1
    except Exception as error:  # noqa: BLE001 - the CLI's last line of defence
        print(f"aerostab: internal error: {type(error).__name__}: {error}", file=sys.stderr)
        if args.traceback:
            traceback.print_exc(file=sys.stderr)
        else:
            print(
                "(no results folder was written; run again with `aerostab --traceback ...` for the traceback)",
                file=sys.stderr,
            )
        return 1


if __name__ == "__main__":
    sys.exit(main())
