"""Validation needs no JAX: ``aerostab --help``, ``list`` and ``validate`` answer at once.

Importing JAX costs seconds; the schema, presets and tables are plain Python and numpy
(:mod:`aerostab.lazy`). Each check runs in a fresh interpreter and asserts on the modules that
were imported, not on a time, so it cannot flake on a loaded machine; the measured times are
printed (``-s``) for the record.
"""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
STUDIES = sorted((REPO / "studies").glob("*.yaml"))
HEAVY = ("jax", "jaxlib", "equinox", "diffrax", "optax", "matplotlib")

PROBE = """
import sys, time
from aerostab.cli import main
for args in {commands!r}:
    start = time.perf_counter()
    status = main(args)
    print(f"STATUS:{{status}}:{{time.perf_counter() - start:.3f}}:{{' '.join(args)}}", file=sys.stderr)
heavy = sorted(name for name in sys.modules if name.split(".")[0] in {heavy!r})
print("HEAVY:" + ",".join(heavy), file=sys.stderr)
"""


def _run(*commands):
    """Run CLI commands in one fresh interpreter: their exit statuses, and the heavy modules imported."""
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(commands=[list(c) for c in commands], heavy=HEAVY)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    lines = done.stderr.splitlines()
    statuses = [int(line.split(":")[1]) for line in lines if line.startswith("STATUS:")]
    for line in lines:
        if line.startswith("STATUS:"):
            print(line)  # the in-process time of each command (-s), for the record
    heavy = next(line for line in lines if line.startswith("HEAVY:")).removeprefix("HEAVY:")
    return done, statuses, [name for name in heavy.split(",") if name]


def test_import_aerostab_imports_no_jax():
    code = f"import sys, aerostab; print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r}))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"


def test_public_names_still_resolve():
    import aerostab

    assert callable(aerostab.simulate) and aerostab.Spacecraft.__name__ == "Spacecraft"
    assert set(aerostab.__all__) <= set(dir(aerostab))
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        aerostab.nonexistent  # noqa: B018


def test_exported_name_wins_over_its_submodule():
    """``aerostab.simulate`` is the function even once the module ``aerostab.simulate`` is imported."""
    code = "import aerostab.study.build, aerostab; print(callable(aerostab.simulate), type(aerostab.simulate).__name__)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.split() == ["True", "function"]


def test_list_and_validate_every_gallery_study_without_jax(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nkind: trajectory\nspacecraft: {preset: samsat-qb50}\norbit: {altitude_km: 50}\n")
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    commands = [
        ["list"],
        *(["validate", str(study)] for study in STUDIES),
        ["validate", str(bad)],
        ["run", str(STUDIES[0]), "--out", str(notes)],  # a refusal costs no JAX start-up
    ]
    done, statuses, heavy = _run(*commands)
    assert statuses == [0] * (1 + len(STUDIES)) + [2, 2], done.stderr
    assert "orbit.altitude_km" in done.stderr and f"--out {notes}" in done.stderr
    assert notes.read_text() == "mine"
    assert heavy == []


def test_help_and_version_without_jax():
    done, statuses, heavy = _run(["--help"], ["--version"], ["run", "--help"])
    assert statuses == [0, 0, 0], done.stderr
    assert "usage: aerostab" in done.stdout and "aerostab 0.1.0" in done.stdout
    assert heavy == []
