"""Results files: JSON, YAML, CSV and npz writers and readers, and provenance.

Every folder holds ``summary.json``, ``study.yaml`` (the study as resolved),
``provenance.json`` (versions, git commit, devices, seeds, timings, command line, the files
written), CSV tables and PNG figures. The readers here (:func:`read_table`, :func:`read_json`)
are what :mod:`aerostab.plotting` uses: figures are made from saved files only. Where the
folder goes, and what may be replaced there, is :mod:`aerostab.out_dir`.
"""

import csv
import datetime
import importlib.metadata
import json
import math
import os
import platform
import subprocess
import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

# --------------------------------------------------------------------------------------------
# Writers and readers


def jsonable(value):
    """Numpy scalars/arrays → Python; NaN and ±inf → None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(key): jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path, value) -> Path:
    path = Path(path)
    path.write_text(json.dumps(jsonable(value), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def read_json(path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


class _ResultsDumper(yaml.SafeDumper):
    """Block mappings, flow-style lists of scalars (``[0.3, 0.1, 0.1]``), literal multi-line text."""


def _represent_list(dumper, value):
    flow = all(not isinstance(item, dict | list) for item in value) or all(
        isinstance(item, list) and all(not isinstance(x, dict | list) for x in item) for item in value
    )
    return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow and bool(value))


def _represent_str(dumper, value):
    style = "|" if "\n" in value else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_ResultsDumper.add_representer(list, _represent_list)
_ResultsDumper.add_representer(str, _represent_str)


def write_yaml(path, mapping, header: str = "") -> Path:
    """Write a mapping as YAML (readable by ``yaml.safe_load``), with ``header`` as # comments."""
    path = Path(path)
    options = dict(sort_keys=False, allow_unicode=True, default_flow_style=False, width=100)
    text = yaml.dump(jsonable(mapping), Dumper=_ResultsDumper, **options)
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    path.write_text(comment + text, encoding="utf-8")
    return path


class StreamedArray(NamedTuple):
    """An array of ``samples.npz`` written block by block (:func:`write_npz`): its ``shape``, ``dtype``
    and ``blocks()``, an iterable of C-ordered pieces whose sizes add up to the array's (e.g. rows)."""

    shape: tuple
    dtype: np.dtype
    blocks: Callable[[], Iterable[np.ndarray]]


def write_npz(path, arrays: Mapping) -> Path:
    """``numpy.savez(path, **arrays)``, where a value may also be a :class:`StreamedArray`.

    numpy writes each array of an ``.npz`` whole from memory; a :class:`StreamedArray` is written
    as its blocks come (the same uncompressed zip64 members, ``name.npy`` with a format 2.0 header),
    so an array of 10⁷ rows read from a chunk store never sits in memory. ``numpy.load`` reads
    both the same way.
    """
    import zipfile

    path = Path(path)
    with zipfile.ZipFile(path, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as archive:
        for name, value in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                if not isinstance(value, StreamedArray):
                    np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
                    continue
                dtype, shape = np.dtype(value.dtype), tuple(int(k) for k in value.shape)
                header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": shape}
                np.lib.format.write_array_header_2_0(member, header)
                written = 0
                for block in value.blocks():
                    data = np.ascontiguousarray(block, dtype=dtype)
                    member.write(data.tobytes())
                    written += data.size
                if written != math.prod(shape):
                    raise ValueError(
                        f"{path.name}: {name} has {written} values in its blocks, its shape {shape} "
                        f"needs {math.prod(shape)}"
                    )
    return path


class SavedArrays(Mapping):
    """The arrays ``names`` of the ``.npz`` file at ``path``, each read when asked for (``StudyRun.arrays``
    of a kind whose samples may be too large to hold: the file must exist by then)."""

    def __init__(self, path, names: Iterable[str]):
        self.path, self.names = Path(path), tuple(names)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(name)
        with np.load(self.path, allow_pickle=False) as data:
            return data[name]

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def _format_cell(value) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return "nan" if not math.isfinite(value) else f"{float(value):.12g}"
    return str(value)


def write_table(path, columns: dict) -> Path:
    """Write equal-length 1-D columns as CSV (header = the keys, in order; floats to 12 digits)."""
    path = Path(path)
    names = list(columns)
    data = [np.asarray(columns[name]) for name in names]
    lengths = {len(column) for column in data}
    if len(lengths) > 1:
        raise ValueError(f"columns of {path.name} differ in length: {dict(zip(names, map(len, data), strict=True))}")
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for row in zip(*(column.tolist() for column in data), strict=True):
            writer.writerow([_format_cell(cell) for cell in row])
    return path


def read_table(path, text_columns=("label", "case")) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_table`: numeric columns as float arrays, others as str.

    ``text_columns`` are always read as strings (a label may look like a number).
    """
    with Path(path).open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]
    columns = {}
    for index, name in enumerate(header):
        cells = [row[index] for row in body]
        if name in text_columns:
            columns[name] = np.array(cells, dtype=str)
            continue
        if cells and all(cell in ("true", "false") for cell in cells):
            columns[name] = np.array([cell == "true" for cell in cells])
            continue
        try:
            columns[name] = np.array([float(cell) for cell in cells], dtype=float)
        except ValueError:
            columns[name] = np.array(cells, dtype=str)
    return columns


# --------------------------------------------------------------------------------------------
# Provenance


def _run_git(args, cwd) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_state(package_dir=None) -> dict | None:
    """Commit and dirty flag of the git work tree holding the aerostab sources (None if none).

    ``dirty`` is true when the package sources (``aerostab/``, ``pyproject.toml``) differ
    from the commit, untracked files included.
    """
    package_dir = Path(package_dir or Path(__file__).resolve().parent)
    top = _run_git(["rev-parse", "--show-toplevel"], package_dir)
    if not top:
        return None
    commit = _run_git(["rev-parse", "HEAD"], top)
    relative = os.path.relpath(package_dir, top)
    status = _run_git(["status", "--porcelain", "--", relative, "pyproject.toml"], top)
    return {"commit": commit, "dirty": None if status is None else bool(status), "work_tree": top}


def _version(distribution: str) -> str | None:
    """The installed version of ``distribution``, from its metadata (None if it is not installed)."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def provenance(
    *,
    start_time_utc: datetime.datetime,
    wall_time_s: float,
    seeds,
    command_line,
    study_source=None,
    overrides=(),
    extra=None,
) -> dict:
    """Everything needed to say how a result was made (``extra`` is merged in last)."""
    import jax

    try:
        devices = [str(device) for device in jax.devices()]
    except RuntimeError as error:  # pragma: no cover - no backend at all
        devices = [f"unavailable: {error}"]
    record = {
        "aerostab_version": _version("aerostab"),
        "git": git_state(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "versions": {
            name: _version(name)
            for name in ("jax", "jaxlib", "equinox", "diffrax", "optax", "numpy", "scipy", "pydantic", "matplotlib")
        },
        "jax_backend": jax.default_backend(),
        "jax_devices": devices,
        "jax_enable_x64": bool(jax.config.jax_enable_x64),
        # XLA's fusion settings change results by round-off (aerostab.compilation)
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "seeds": seeds,
        "start_time_utc": start_time_utc.astimezone(datetime.UTC).isoformat(timespec="seconds"),
        "wall_time_s": wall_time_s,
        "command_line": list(command_line) if command_line is not None else None,
        "study_file": None if study_source is None else str(study_source),
        "overrides": list(overrides),
        "cwd": os.getcwd(),
    }
    if extra:
        record.update(extra)
    return record
