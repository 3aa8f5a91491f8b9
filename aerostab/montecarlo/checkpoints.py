"""Checkpoint folders of the chunked runners: the Monte Carlo ensemble, the magnetic kinds, the design cases.

A folder holds ``manifest.json`` (what the run is: the runner's own entries, a hash of the model,
and, by dotted key, the study values its results depend on) beside one
``chunk_<start>_<stop>.npz`` per finished chunk (positions in the runner's order; the file holds
the indices it covers with the results). Every file is written to a temporary name and then
``os.replace``-d (:func:`write_atomically`), so a file that exists is complete.

A resumed run (``aerostab run --resume``) checks the manifest (:func:`prepare_checkpoints`, or
:func:`check_resumable` for every case before any runs) and is refused with one line per study key
or manifest entry that differs (:func:`resume_refused`: a :class:`CheckpointMismatchError` that is
also a :class:`~aerostab.study.StudyError`, so the CLI exits 2 and keeps the folder) instead of
mixing results. A chunk file that cannot be read is only a cache: :func:`load_finished_chunks`
warns and has it computed again, which gives the same bits. Without ``--resume`` a folder starts
over: its chunk files are removed.
"""

import functools
import hashlib
import json
import os
import re
import warnings
import zipfile
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

MANIFEST = "manifest.json"
_CHUNK_FILE = re.compile(r"^chunk_(\d+)_(\d+)\.npz$")
_START_OVER = "remove it, or run without --resume to start over"


class CheckpointMismatchError(RuntimeError):
    """A checkpoint folder holds chunks of a different run (seed, size, chunking or model).

    Raised as the error of :func:`resume_refused`, which is also a
    :class:`~aerostab.study.StudyError` (``aerostab run --resume`` exits 2 listing what differs).
    """


class UnreadableChunkError(CheckpointMismatchError):
    """A chunk file cannot be read (truncated, corrupt): :func:`load_finished_chunks` has it computed again."""


@functools.cache
def _resume_refused_type() -> type:
    # made on first use: aerostab.study, where StudyError lives, is above this module
    from aerostab.study.errors import StudyError

    class ResumeRefusedError(StudyError, CheckpointMismatchError):
        """A checkpoint that ``--resume`` cannot continue: a CheckpointMismatchError and a StudyError."""

    ResumeRefusedError.__module__ = __name__
    return ResumeRefusedError


def resume_refused(issues: list[str]) -> CheckpointMismatchError:
    """The error that refuses to resume from a checkpoint: ``issues``, one line per problem."""
    return _resume_refused_type()(issues)


def _shown(value) -> str:
    from aerostab.study.errors import format_value  # see _resume_refused_type

    return "nothing" if value is _MISSING else format_value(value)


_MISSING = object()


# --------------------------------------------------------------------------------------------
# Files


def write_atomically(path: Path, content: bytes | Callable) -> None:
    """Write ``content`` (bytes, or a function that writes into the open binary file) to ``path``
    through a temporary file and ``os.replace``: the file that exists is complete."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as handle:
            if callable(content):
                content(handle)
            else:
                handle.write(content)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def model_fingerprint(*trees) -> str:
    """SHA-256 of pytrees: their structure (classes, static fields) and every array leaf's bytes."""
    import equinox as eqx
    import jax

    digest = hashlib.sha256()
    for tree in trees:
        leaves, treedef = jax.tree_util.tree_flatten(tree)
        digest.update(str(treedef).encode())
        for leaf in leaves:
            if eqx.is_array(leaf) or isinstance(leaf, np.generic):
                array = np.asarray(leaf)
                digest.update(f"{array.dtype}{array.shape}".encode())
                digest.update(np.ascontiguousarray(array).tobytes())
            else:
                digest.update(repr(leaf).encode())
    return digest.hexdigest()


def inputs_fingerprint(inputs: Mapping) -> str:
    """Short hash (16 hex digits) of study values by dotted key (:func:`dotted_inputs`)."""
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]


def chunk_path(directory: Path, start: int, stop: int) -> Path:
    """``directory/chunk_<start>_<stop>.npz``: the checkpoint of positions ``start … stop − 1``."""
    return Path(directory) / f"chunk_{start}_{stop}.npz"


def save_chunk(directory: Path, start: int, stop: int, indices: np.ndarray, arrays: dict[str, np.ndarray]) -> None:
    """Write a finished chunk: its ``indices`` and ``arrays``."""
    write_atomically(chunk_path(directory, start, stop), lambda handle: np.savez(handle, indices=indices, **arrays))


def load_chunk(path: Path, indices: np.ndarray, shapes: dict[str, tuple]) -> dict[str, np.ndarray]:
    """The arrays ``shapes`` names from a chunk file, checked: the chunk must hold ``indices``.

    ``shapes`` maps each array name to its expected shape (``None`` for a length not known in
    advance). Raises :class:`UnreadableChunkError` for an unreadable file, :func:`resume_refused`
    for a foreign one.
    """
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("not an .npz archive")
        with data:
            arrays = {name: data[name] for name in shapes}
            saved_indices = data["indices"]
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile, zlib.error) as error:
        message = f"checkpoint {path} is unreadable or incomplete ({type(error).__name__}: {error})"
        raise UnreadableChunkError(message) from error
    if not np.array_equal(saved_indices, indices):
        raise resume_refused(
            [f"--resume: checkpoint {path} holds other realisations than this run's schedule; {_START_OVER}"]
        )
    for name, shape in shapes.items():
        actual = arrays[name].shape
        fits = len(actual) == len(shape) and all(w is None or g == w for g, w in zip(actual, shape, strict=True))
        if not fits:
            expected = tuple("any" if want is None else want for want in shape)
            raise resume_refused(
                [f"--resume: checkpoint {path}: {name} has shape {actual}, expected {expected}; {_START_OVER}"]
            )
    return arrays


def finished_chunks(directory: Path | None, bounds, resume: bool) -> tuple[list, list]:
    """``(done, todo)``: the ``(start, stop)`` of ``bounds`` whose chunk file exists (only with
    ``resume`` and a folder), and the others, in order."""
    done, todo = [], []
    for start, stop in bounds:
        if resume and directory is not None and chunk_path(directory, start, stop).exists():
            done.append((start, stop))
        else:
            todo.append((start, stop))
    return done, todo


def load_finished_chunks(directory: Path, done, load: Callable) -> tuple[dict, list]:
    """``({(start, stop): arrays}, redo)``: the finished chunks ``done``, read by ``load(path, start, stop)``.

    A chunk file that cannot be read (:class:`UnreadableChunkError`) is named in a
    :class:`RuntimeWarning` and its ``(start, stop)`` is in ``redo``, for the caller to compute
    again as an uninterrupted run does (the new file replaces the bad one).
    """
    parts, redo = {}, []
    for start, stop in done:
        try:
            parts[(start, stop)] = load(chunk_path(directory, start, stop), start, stop)
        except UnreadableChunkError as error:
            warnings.warn(f"{error}; computing that chunk again", RuntimeWarning, stacklevel=2)
            redo.append((start, stop))
    return parts, redo


# --------------------------------------------------------------------------------------------
# Manifests


def dotted_inputs(mapping: Mapping, prefix: str = "") -> dict:
    """A nested mapping by dotted key, in JSON values (as a manifest reads back): ``{"orbit.altitude_km": 330.0}``."""
    flat = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping) and value:
            flat.update(dotted_inputs(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return json.loads(json.dumps(flat))


def _input_differences(saved_inputs: dict, inputs: dict) -> tuple[list[str], list[tuple]]:
    """Lines ``key: the checkpoint was made with A, got B`` for the dotted keys whose values differ, and the pairs."""
    lines, pairs = [], []
    for key in {**dict.fromkeys(inputs), **dict.fromkeys(saved_inputs)}:  # this run's keys first
        mine, theirs = inputs.get(key, _MISSING), saved_inputs.get(key, _MISSING)
        if mine != theirs:
            lines.append(f"{key}: the checkpoint was made with {_shown(theirs)}, got {_shown(mine)}")
            pairs.append((theirs, mine))
    return lines, pairs


def manifest_differences(saved: dict, manifest: dict) -> list[str]:
    """One line per difference between a checkpoint's manifest (``saved``) and this run's.

    With ``inputs`` on both sides and different ``fingerprint`` hashes, first each dotted key whose
    value differs (``orbit.altitude_km: the checkpoint was made with 400, got 380``); then the other
    entries that differ (``--resume: the checkpoint's seed is 11, this run's 12``), leaving out
    those an input's difference explains (the same two values) and, when inputs differ, the hashes.
    """
    lines: list[str] = []
    explained = []
    inputs, saved_inputs = manifest.get("inputs"), saved.get("inputs")
    if (
        isinstance(inputs, dict)
        and isinstance(saved_inputs, dict)
        and saved.get("fingerprint") != manifest.get("fingerprint")
    ):
        lines, explained = _input_differences(saved_inputs, inputs)
    inputs_differ = bool(lines)
    for key in {**dict.fromkeys(manifest), **dict.fromkeys(saved)}:
        mine, theirs = manifest.get(key, _MISSING), saved.get(key, _MISSING)
        if key == "inputs" or mine == theirs or (theirs, mine) in explained:
            continue
        if inputs_differ and key in ("fingerprint", "model_fingerprint"):
            continue
        if key == "model_fingerprint":
            lines.append(
                "--resume: the checkpoint was made with another model, dispersion or integrator (its model_fingerprint "
                "differs): by another version of aerostab or of its data"
            )
        else:
            lines.append(f"--resume: the checkpoint's {key} is {_shown(theirs)}, this run's {_shown(mine)}")
    return lines


def _different_run(directory: Path, lines: list[str]) -> CheckpointMismatchError:
    head = (
        f"--resume: the checkpoints in {directory} belong to a different run; resume with the same study "
        "and options, or run without --resume to start over"
    )
    return resume_refused([head, *lines])


def check_resumable(directory: Path, study_values: Mapping) -> None:
    """Refuse at once (:func:`resume_refused`) to resume from ``directory`` with other study values.

    For a study of several cases, each with its own folder: called for every case before any runs,
    so that a changed later case is reported before an earlier one is computed. Only the saved
    ``inputs`` are compared; a folder without a manifest, or a manifest without inputs, passes.
    """
    try:
        saved = json.loads((Path(directory) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    saved_inputs = saved.get("inputs") if isinstance(saved, dict) else None
    if not isinstance(saved_inputs, dict):
        return
    lines, _ = _input_differences(saved_inputs, dotted_inputs(study_values))
    if lines:
        raise _different_run(directory, lines)


def prepare_checkpoints(directory: Path, manifest: dict, resume: bool, chunk_size: int | None) -> dict:
    """Check or (re)start a checkpoint folder; returns the manifest in force.

    With ``resume`` and a ``manifest.json`` in ``directory``: the saved manifest must match
    ``manifest`` (JSON-able; a ``chunk_size`` of the saved one is adopted when the caller did not
    choose one, ``chunk_size=None``), else :func:`resume_refused` lists what differs
    (:func:`manifest_differences`). Otherwise the folder starts over: its chunk files are removed
    and ``manifest`` is written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / MANIFEST
    if resume and path.exists():
        try:
            saved = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(saved, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as error:
            message = (
                f"--resume: {path} is unreadable ({error}); run without --resume (or remove {directory}) to start over"
            )
            raise resume_refused([message]) from error
        saved_chunk = saved.get("chunk_size")
        if chunk_size is None and isinstance(saved_chunk, int) and saved_chunk > 0:
            # resume with the chunking the checkpoints were made with
            manifest = {**manifest, "chunk_size": saved_chunk}
        differences = manifest_differences(saved, manifest)
        if differences:
            raise _different_run(directory, differences)
        return manifest
    for stale in directory.iterdir():
        if _CHUNK_FILE.match(stale.name):
            stale.unlink()
    write_atomically(path, (json.dumps(manifest, indent=2) + "\n").encode())
    return manifest
