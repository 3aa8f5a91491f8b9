"""The command line end to end on tmp_path: run, validate, list, --set, exit status, clean failures."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerostab import cli
from aerostab.results import read_table
from aerostab.study.kinds import trajectory

REPO = Path(__file__).resolve().parents[1]
QUICKSTART = REPO / "studies" / "quickstart.yaml"
# the quick start (an alpha_max_cdf study) made small enough for a test
QUICK = [
    "--set",
    "montecarlo.realisations=32",
    "--set",
    "simulation.horizon_s=300",
    "--set",
    "simulation.step_s=4",
]

GOOD_STUDY = """\
name: cli-study
kind: trajectory
spacecraft: {preset: samsat-qb50}
orbit: {altitude_km: 330}
initial:
  alpha0_deg: 15
  rates: {law: fixed, deg_s: {x: 0.5, y: 0.8, z: 0.8}}
simulation: {horizon_s: 300}
"""


def aerostab(*args, cwd):
    """Run ``python -m aerostab.cli ARGS`` in a fresh process (shares the tests' compilation cache)."""
    cache = os.environ.get(
        "AEROSTAB_TEST_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "aerostab", "jax-tests")
    )
    env = {**os.environ, "AEROSTAB_JAX_CACHE_DIR": cache}
    return subprocess.run(
        [sys.executable, "-m", "aerostab.cli", *map(str, args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


@pytest.fixture
def good_file(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(GOOD_STUDY)
    return path


def test_run_quickstart_with_set(tmp_path):
    done = aerostab("run", QUICKSTART, *QUICK, "--set", "orbit.altitude_km=340", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "results" / "quickstart"  # default: results/<name> in the current directory
    assert sorted(p.name for p in out.iterdir()) == [
        "alpha_max_cdf.png",
        "alpha_max_cdf_cases.csv",
        "alpha_max_cdf_curves.csv",
        "provenance.json",
        "samples.npz",
        "study.yaml",
        "summary.json",
    ]
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["quickstart"]  # no checkpoint left
    assert "quickstart: wrote results/quickstart" in done.stdout

    summary = json.loads((out / "summary.json").read_text())
    assert {"name", "kind", "wall_time_s", "cases"} <= set(summary)
    assert summary["name"] == "quickstart" and summary["kind"] == "alpha_max_cdf"
    assert len(summary["cases"]) == 1  # one case, no sweep
    case = summary["cases"][0]
    assert case["realisations"] == 32 and case["failed"] == 0
    assert 0.0 <= case["ks_distance"] <= 1.0
    assert 0.0 <= case["tumbling_fraction"] <= 1.0
    quantiles = [case["alpha_max_deg_quantiles"][p] for p in ("0.5", "0.9", "0.95", "0.99")]
    assert quantiles == sorted(quantiles) and 15.0 - 1e-6 <= quantiles[0] <= 180.0

    with np.load(out / "samples.npz") as samples:
        alpha = samples["alpha_max_deg"]
    assert alpha.shape == (1, 32)
    assert np.all((alpha >= 15.0 - 1e-6) & (alpha <= 180.0))
    median = float(np.quantile(alpha[0], 0.5, method="inverted_cdf"))
    assert case["alpha_max_deg_quantiles"]["0.5"] == pytest.approx(median, abs=1e-9)
    cases = read_table(out / "alpha_max_cdf_cases.csv")
    assert len(cases["label"]) == 1
    assert cases["ks_distance"][0] == pytest.approx(case["ks_distance"])
    assert cases["tumbling_fraction"][0] == pytest.approx(case["tumbling_fraction"])

    resolved = (out / "study.yaml").read_text()
    assert "horizon_s: 300.0" in resolved and "altitude_km: 340.0" in resolved  # --set reached the run
    assert "realisations: 32" in resolved
    assert "inertia_kg_m2: [0.0033, 0.012, 0.012]" in resolved  # preset values filled in
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["command_line"][:2] == ["aerostab", "run"]
    assert provenance["overrides"] == [*(arg for arg in QUICK if arg != "--set"), "orbit.altitude_km=340"]
    assert provenance["git"] is None or len(provenance["git"]["commit"]) == 40
    assert (out / "alpha_max_cdf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_validate_good_and_bad(tmp_path, good_file):
    done = aerostab("validate", good_file, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "valid trajectory study 'cli-study', 1 case" in done.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD_STUDY.replace("altitude_km: 330", "altitude_km: -5").replace("horizon_s: 300", "horizon: 300"))
    done = aerostab("validate", bad, cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert "2 problems" in lines[0]
    assert "orbit.altitude_km: must be between 100 and 1200, got -5" in lines
    assert any(line.startswith("simulation.horizon: unknown key (did you mean 'horizon_s'?)") for line in lines)
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "good.yaml"]


def test_bad_run_exits_2_and_writes_nothing(tmp_path, good_file):
    done = aerostab("run", good_file, "--set", "spacecraft.inertia_kg_m2=[0.001, 0.002, 0.012]", cwd=tmp_path)
    assert done.returncode == 2
    assert "spacecraft.inertia_kg_m2: violates the triangle inequality" in done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.yaml"]  # no results/, no partial folder


def test_list(tmp_path):
    script = shutil.which("aerostab")  # the console script, when installed
    if script:
        done = subprocess.run([script, "list"], cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    else:
        done = aerostab("list", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "trajectory" in done.stdout and "one realisation per case" in done.stdout
    for kind in ("moment_characteristic", "torque_ratio", "design_bound", "critical_rates", "orbit_decay"):
        assert f"  {kind} " in done.stdout
    assert "samsat-qb50" in done.stdout and "samsat-218d" in done.stdout
    from typing import get_args

    from aerostab.study.schema import TorqueName

    for torque in get_args(TorqueName):  # every name a study file may use is listed
        assert f"  {torque} " in done.stdout, torque
    assert "inertia_kg_m2 [0.0033, 0.012, 0.012]" in done.stdout
    assert "cp_offset_m 0.055" in done.stdout
    assert "gost4401-81" in done.stdout and "us1976" in done.stdout


# in-process: failures inside the run ------------------------------------------------------


def _boom(*args, **kwargs):
    raise RuntimeError("simulated failure inside the run")


@pytest.mark.parametrize("where", ["simulation", "plot"])
def test_failure_inside_the_run_exits_1_and_leaves_no_folder(tmp_path, good_file, monkeypatch, capsys, where):
    if where == "simulation":
        monkeypatch.setattr(trajectory, "run_trajectory_case", _boom)
    else:  # after the tables were written into the partial folder
        monkeypatch.setattr(trajectory.TrajectoryKind, "plot", _boom)
    status = cli.main(["run", str(good_file), "--out", str(tmp_path / "out")])
    assert status == 1
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: simulated failure inside the run" in err
    assert "--traceback" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.yaml"]


def test_failure_keeps_a_previous_result(tmp_path, good_file, monkeypatch, capsys):
    out = tmp_path / "out"  # an earlier results folder, which --overwrite may replace
    out.mkdir()
    provenance = '{"aerostab_version": "0.1.0", "files": ["provenance.json", "summary.json"]}'
    (out / "provenance.json").write_text(provenance)
    (out / "summary.json").write_text("{}")
    monkeypatch.setattr(trajectory, "run_trajectory_case", _boom)
    assert cli.main(["--traceback", "run", str(good_file), "--out", str(out), "--overwrite"]) == 1
    assert "Traceback" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["provenance.json", "summary.json"]
    assert (out / "provenance.json").read_text() == provenance and (out / "summary.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.yaml", "out"]


def test_in_process_study_errors_exit_2(tmp_path, good_file, capsys):
    assert cli.main(["validate", str(good_file), "--set", "orbit.decay=maybe"]) == 2
    assert "orbit.decay: must be true or false, got 'maybe'" in capsys.readouterr().err
    assert cli.main(["run", str(tmp_path / "missing.yaml")]) == 2
    assert "no such study file" in capsys.readouterr().err
    assert cli.main(["run", str(good_file), "--set", "orbit.altitude_km"]) == 2
    assert "expected dotted.key=VALUE" in capsys.readouterr().err
    assert cli.main(["frobnicate"]) == 2  # argparse usage error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.yaml"]
