"""Validation needs no JAX: ``aerostab --help``, ``list`` and ``validate`` answer at once.

Importing JAX costs seconds; the schema, presets and tables are plain Python and numpy
(:mod:`aerostab.lazy`). Each check runs in a fresh interpreter and asserts on the modules that
were imported, not on a time, so it cannot flake on a loaded machine; the measured times are
printed (``-s``) for the record.
"""

import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
STUDIES = sorted((REPO / "studies").glob("*.yaml"))
HEAVY = ("jax", "jaxlib", "equinox", "diffrax", "optax", "matplotlib")

PROBE = """
import sys
from aerostab.cli import main
status = main(sys.argv[1:])
heavy = sorted(name for name in sys.modules if name.split(".")[0] in {heavy!r})
print("HEAVY:" + ",".join(heavy))
sys.exit(status)
"""


def _run(*args):
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(heavy=HEAVY), *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    return done, time.perf_counter() - start


def _heavy(done) -> list[str]:
    line = next(line for line in done.stdout.splitlines() if line.startswith("HEAVY:"))
    return [name for name in line.removeprefix("HEAVY:").split(",") if name]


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


@pytest.mark.parametrize("args", [["--help"], ["list"], ["--version"]], ids=lambda a: a[0])
def test_cli_answers_without_jax(args):
    done, seconds = _run(*args)
    assert done.returncode == 0, done.stderr
    assert _heavy(done) == []
    print(f"aerostab {' '.join(args)}: {seconds:.2f} s")


@pytest.mark.parametrize("study", STUDIES, ids=lambda p: p.stem)
def test_validate_imports_no_jax(study):
    done, seconds = _run("validate", str(study))
    assert done.returncode == 0, done.stderr
    assert "valid" in done.stdout
    assert _heavy(done) == []
    print(f"aerostab validate {study.name}: {seconds:.2f} s")


def test_validate_reports_a_bad_study_without_jax(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nkind: trajectory\nspacecraft: {preset: samsat-qb50}\norbit: {altitude_km: 50}\n")
    done, _ = _run("validate", str(bad))
    assert done.returncode == 2
    assert "orbit.altitude_km" in done.stderr
    assert _heavy(done) == []
