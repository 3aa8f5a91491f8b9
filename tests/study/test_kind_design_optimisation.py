"""Kind design_optimisation: bad requests are refused naming the key; infeasible, inverse and
sensitivity studies run through ``run_study`` and say what they found.

The optimum itself is tested against closed forms in ``tests/design`` (the planar limit, a
synthetic ensemble); here the studies are small (2048 realisations over 1200 s).
"""

import copy
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml
from recording_executor import RecordingExecutor
from study_issues import study_issues as _issues

import aerostab
from aerostab.analytic.design import allowed_sigma_rayleigh
from aerostab.study import StudyError
from aerostab.study.build import circular_flow

BASE = {
    "name": "design-small",
    "kind": "design_optimisation",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 380, "inclination_deg": 51.6},
    "environment": {"atmosphere": "gost4401-81", "corotation": False, "torques": ["aerodynamic"]},
    "initial": {"alpha0_deg": 0.0, "rates": {"law": "normal", "three_sigma_deg_s": {"x": 0, "y": 0, "z": 0.15}}},
    "simulation": {"step_s": 10.0},
    "design": {
        "variables": {"spacecraft.cp_offset_m": {"min": 0.005, "max": 0.14}},
        "requirement": {"alpha_star_deg": 20.0, "p_star": 0.9, "horizon_s": 1200.0},
        "objective": {"minimise": "spacecraft.cp_offset_m"},
        "optimiser": {"realisations": 2048, "seed": 1},
        "verification": {"realisations": 2048, "seed": 2},
    },
}


def _study(**design_changes):
    study = copy.deepcopy(BASE)
    for dotted, value in design_changes.items():
        node = study
        *parents, last = dotted.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        if value is None:
            del node[last]
        else:
            node[last] = value
    return study


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (
            {"design/variables/spacecraft.cp_offset_m": {"min": 0.1, "max": 0.01}},
            "design.variables.spacecraft.cp_offset_m.min: must be less than max = 0.01, got 0.1",
        ),
        ({"design/requirement/p_star": 1.2}, "design.requirement.p_star: must be greater than 0 and less than 1"),
        ({"design/requirement/p_star": 0}, "design.requirement.p_star: must be greater than 0 and less than 1"),
        (
            {"design/variables/spacecraft.wing_span_m": {"min": 0.1, "max": 1}},
            "design.variables.spacecraft.wing_span_m: is not a design variable of the model; allowed: ",
        ),
        (
            {"design/objective/minimise": "spacecraft.transverse_inertia_kg_m2"},
            "design.objective.minimise: names 'spacecraft.transverse_inertia_kg_m2', which is not in design.variables",
        ),
        ({"design/objective/maximise": "spacecraft.cp_offset_m"}, "design.objective: give exactly one of"),
        ({"design/verification": {"seed": 1}}, "design.verification.seed: must differ from design.optimiser.seed = 1"),
        (
            {"simulation/horizon_s": 600},
            "simulation.horizon_s: the design_optimisation kind takes the horizon from design.requirement.horizon_s",
        ),
        (
            {"design/variables/initial.rates.sigma_deg_s": {"min": 0.01, "max": 1}},
            "design.variables.initial.rates.sigma_deg_s: needs initial.rates.law rayleigh, got normal",
        ),
        (
            {"design/variables/spacecraft.cp_offset_m": {"min": 0.005, "max": 0.2}},
            "design.variables.spacecraft.cp_offset_m: the bounds reach a spacecraft with cp_offset_m: must be between",
        ),
        (
            {"design/variables/spacecraft.inertia_x_kg_m2": {"min": 0.001, "max": 0.03}},
            "design.variables.spacecraft.inertia_x_kg_m2: the bounds reach a spacecraft with inertia_kg_m2: violates "
            "the triangle inequality",
        ),
        (
            {
                "design/variables/spacecraft.inertia_y_kg_m2": {"min": 0.01, "max": 0.02},
                "design/variables/spacecraft.transverse_inertia_kg_m2": {"min": 0.01, "max": 0.02},
            },
            "design.variables.spacecraft.transverse_inertia_kg_m2: sets J_y, which spacecraft.inertia_y_kg_m2 sets too",
        ),
        ({"design/boundary_map": {"points": 5}}, "design.boundary_map.points: needs exactly 2 variables, got 1"),
        (
            {"design/variables/orbit.altitude_km": {"min": 300, "max": 2000}},
            "design.variables.orbit.altitude_km",
        ),
        (
            {"design/variables/spacecraft.cp_offset_m": {"min": 0.005, "max": 0.14, "start": 0.3}},
            "design.variables.spacecraft.cp_offset_m.start: must lie between min and max, got 0.3",
        ),
    ],
)
def test_bad_requests_name_the_key(change, expected):
    issues = _issues(_study(**change))
    assert any(issue.startswith(expected) for issue in issues), issues


def test_the_cli_refuses_a_bad_request_with_exit_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_study(**{"design/requirement/p_star": 1.5})), encoding="utf-8")
    result = subprocess.run(
        [sys.executable, "-m", "aerostab.cli", "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert "design.requirement.p_star" in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # 20 s cold: an error path of the optimiser, the feasible runs stay in CI
def test_infeasible_bounds_are_reported_not_returned(tmp_path):
    study = _study(**{"design/variables/spacecraft.cp_offset_m": {"min": 0.002, "max": 0.01}})
    run = aerostab.run_study(study, out=tmp_path / "out")
    case = run.summary["cases"][0]
    assert case["status"] == "infeasible"
    assert case["message"].startswith("infeasible: best P = ")
    assert "cp_offset_m = 0.01 (upper bound)" in case["message"]
    assert case["optimum"] is None
    assert case["best"] == {"spacecraft.cp_offset_m": 0.01}
    assert not case["verification"]["meets_requirement"]
    assert case["verification"]["probability"] < 0.9
    assert (tmp_path / "out" / "design_optimisation.png").is_file()


def test_inverse_problem_reports_the_largest_sigma_beside_bound_22(tmp_path):
    study = _study(
        **{
            "initial/rates": {"law": "rayleigh", "sigma_deg_s": 0.05},
            "design/variables": {"initial.rates.sigma_deg_s": {"min": 0.005, "max": 0.5}},
            "design/objective": {"maximise": "initial.rates.sigma_deg_s"},
        }
    )
    run = aerostab.run_study(study, out=tmp_path / "out")
    case = run.summary["cases"][0]
    assert case["status"] == "converged", case["message"]
    sigma = case["optimum"]["initial.rates.sigma_deg_s"]
    assert 0.005 < sigma < 0.5
    # the planar-law value beside it is (22) inverted for the spacecraft's own d
    q = float(circular_flow("gost4401-81", [380.0])["dynamic_pressure_Pa"][0])
    d = 0.055 * 0.3 * 0.1 / 0.012
    expected = math.degrees(float(allowed_sigma_rayleigh(d, 0.9, math.radians(20.0), 0.0, 2.2, q)))
    analytic = case["analytic_design"]
    assert analytic["bound"] == "(22)"
    assert analytic["values"]["initial.rates.sigma_deg_s"] == pytest.approx(expected, rel=1e-10)
    assert "verification" in analytic
    # 5 % more tip-off than the optimum fails (the cheaper side of a maximisation is the larger σ)
    assert case["tightness"]["values"]["initial.rates.sigma_deg_s"] == pytest.approx(1.05 * sigma)


def test_an_interrupted_study_resumes_from_its_finished_cases(tmp_path, monkeypatch):
    from aerostab.study.kinds import design_run

    study = _study(**{"design/variables/spacecraft.cp_offset_m": {"min": 0.002, "max": 0.01}})
    study["sweep"] = {"design.requirement.alpha_star_deg": [20.0, 25.0]}
    calls = []
    original = design_run.run_design_case

    def second_case_fails(case, context):
        calls.append(case.label)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(case, context)

    monkeypatch.setattr(design_run, "run_design_case", second_case_fails)
    with pytest.raises(KeyboardInterrupt):
        aerostab.run_study(study, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()
    # a changed study is refused, naming the key
    changed = copy.deepcopy(study)
    changed["design"]["optimiser"]["seed"] = 5
    with pytest.raises(StudyError, match="design.optimiser.seed"):
        aerostab.run_study(changed, out=tmp_path / "out", resume=True)
    calls.clear()

    def counted(case, context):
        calls.append(case.label)
        return original(case, context)

    monkeypatch.setattr(design_run, "run_design_case", counted)
    resumed = aerostab.run_study(study, out=tmp_path / "out", resume=True)
    assert calls == ["α* = 25°"]  # the first case came from its checkpoint
    assert [case["requirement"]["alpha_star_deg"] for case in resumed.summary["cases"]] == [20.0, 25.0]


def test_two_variables_with_a_boundary_map(tmp_path):
    """Δx and J_n together: the cheapest Δx sits at the lowest J_n (P grows with d = Δx l b/J_n), and the
    map's exact P grows with Δx and falls with J_n."""
    from aerostab.results import read_table

    study = _study(
        **{
            "design/variables/spacecraft.transverse_inertia_kg_m2": {"min": 0.008, "max": 0.03},
            "design/boundary_map": {"points": 4, "realisations": 512, "seed": 3},
        }
    )
    run = aerostab.run_study(study, out=tmp_path / "out")
    case = run.summary["cases"][0]
    assert case["status"] == "converged", case["message"]
    assert case["held"] == {"spacecraft.transverse_inertia_kg_m2": "lower"}
    assert case["optimum"]["spacecraft.transverse_inertia_kg_m2"] == pytest.approx(0.008)
    table = read_table(tmp_path / "out" / "design_boundary_map.csv")
    assert len(table["probability"]) == 16
    p = table["probability"].reshape(4, 4)  # rows: J_n, columns: Δx
    assert np.all(np.diff(p, axis=1) >= 0) and np.all(np.diff(p, axis=0) <= 0)
    assert (tmp_path / "out" / "design_optimisation.png").is_file()
    _check_the_map_against_a_plain_ensemble(study, table)


def _check_the_map_against_a_plain_ensemble(study, table):
    """The map's counts (the design problem's program, one Monte Carlo per point) against the ensemble
    engine's plain Monte Carlo of the same realisations at each point (verify_design, another compiled
    integration): equal within one realisation per point. Its points as tasks of an executor: the same bits."""
    from aerostab.design.verification import verify_design
    from aerostab.study import load_study
    from aerostab.study.build import build_integrator, build_model, build_tip_off
    from aerostab.study.kinds.design_run import _boundary_map

    resolved = load_study(study).cases[0].study
    model, tip_off = build_model(resolved), build_tip_off(resolved.initial)
    integrator = build_integrator(resolved.simulation)
    keys = tuple(resolved.design.variables)
    settings, requirement = resolved.design.boundary_map, resolved.design.requirement
    for x_value, y_value, probability in zip(table[keys[0]], table[keys[1]], table["probability"], strict=True):
        plain = verify_design(
            model,
            tip_off,
            keys,
            [x_value, y_value],
            alpha_star_deg=requirement.alpha_star_deg,
            p_star=requirement.p_star,
            horizon_s=requirement.horizon_s,
            integrator=integrator,
            realisations=settings.realisations,
            seed=settings.seed,
        )
        assert abs(probability - plain["probability"]) * settings.realisations <= 1, (x_value, y_value)
    executor = RecordingExecutor()
    bounds = [resolved.design.variables[key] for key in keys]
    lower, upper = np.array([b.min for b in bounds]), np.array([b.max for b in bounds])
    on_tasks = _boundary_map(resolved, model, tip_off, keys, lower, upper, integrator, False, executor)
    assert executor.chunks == 16  # a point per task
    np.testing.assert_array_equal(on_tasks["probability"].reshape(-1), table["probability"])
