"""Kind bdot_synthesis through run_study on a tiny case (seconds of simulated time): the optimiser's
records, the verification against the bdot kind's own run of the same cyclogram, the tables, and bad input.

Whether the synthesised cyclogram beats the grid is the gallery study's question
(``studies/bdot_synthesis.yaml``); here a few cycles check what the kind computes and writes.
"""

import copy
import math

import numpy as np
import pytest
from study_issues import study_issues

import aerostab
from aerostab.results import read_table

TINY = {
    "name": "tiny-synthesis",
    "kind": "bdot_synthesis",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 400, "inclination_deg": 51.6},
    "environment": {"magnetic_field": "dipole", "torques": ["gravity_gradient"]},
    "initial": {"rates": {"law": "tumbling", "frame": "inertial", "magnitude_deg_s": 10.0, "direction": "random"}},
    "control": {"bdot": {"dt_measure_s": 0.3, "dt_compute_s": 0.05, "dt_control_s": 0.6, "dt_delay_s": 0.25}},
    "magnetometer": {"sample_interval_s": 0.05},
    "simulation": {"horizon_s": 12.0, "output_step_s": 2.0, "max_step_s": 0.1},
    "montecarlo": {"realisations": 3, "seed": 11},
    "bdot_synthesis": {
        "bounds": {"dt_measure_s": [0.2, 0.6], "dt_control_s": [0.3, 1.0]},
        "bands": 2,
        "realisations": 4,
        "window_s": 6.0,
        "seed": 0,
        "control_step_s": 0.1,
        "optimiser": {"iterations": 2},
        "grid_best": {"dt_measure_s": 0.5, "dt_control_s": 1.0, "damping_time_s": 5.0, "source": "made up"},
    },
}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return aerostab.run_study(TINY, out=tmp_path_factory.mktemp("synthesis") / "out")


def test_the_optimiser_runs_within_the_bounds_and_keeps_its_best(tiny):
    case = tiny.summary["cases"][0]
    history = read_table(tiny.out_dir / "synthesis_history.csv")
    assert case["iterations"] == history["iteration"].size == 2
    assert 0.2 <= case["synthesised"]["dt_measure_s"] <= 0.6
    assert 0.3 <= case["synthesised"]["dt_control_s"] <= 1.0
    assert case["synthesised"]["gain"] == pytest.approx(2.0e4)  # not a variable by default: held
    assert case["objective_best_s"] == pytest.approx(min(history["objective_s"]))
    assert case["objective_best_s"] <= case["objective_start_s"]
    # the screening: control.bdot's point, then the centres of 3 × 3 cells of the box; the descent starts at its best
    screening = case["screening"]
    assert len(screening) == 10
    assert (screening[0]["dt_measure_s"], screening[0]["dt_control_s"]) == (0.3, 0.6)
    cells = sorted({(p["dt_measure_s"], p["dt_control_s"]) for p in screening[1:]})
    np.testing.assert_allclose(
        cells, [(0.2 + 0.4 * (i + 0.5) / 3, 0.3 + 0.7 * (j + 0.5) / 3) for i in range(3) for j in range(3)]
    )
    best = min(screening, key=lambda p: p["objective_s"])
    start = (history["dt_measure_s"][0], history["dt_control_s"][0])
    assert start == pytest.approx((best["dt_measure_s"], best["dt_control_s"]), rel=1e-10)
    assert history["objective_s"][0] == pytest.approx(best["objective_s"])
    assert np.all(np.isnan(history["d_objective_d_gain"]))
    # (10 screened + 2 iterations) × 2 bands × 4 realisations × 6 s; verification 3 × 12 s; grid 17 × 30 × 50000 s
    assert case["simulated_s"] == {"optimiser": 576.0, "verification": 36.0, "grid": 17 * 30 * 50000.0}
    bands = read_table(tiny.out_dir / "synthesis_bands.csv")
    np.testing.assert_allclose(bands["low_deg_s"], [2.0, math.sqrt(20.0)])
    np.testing.assert_allclose(bands["node_deg_s"], np.sqrt(bands["low_deg_s"] * bands["high_deg_s"]))


def test_the_verification_is_the_bdot_kinds_run_of_the_synthesised_cyclogram(tiny, tmp_path):
    case = tiny.summary["cases"][0]
    bdot = copy.deepcopy({k: v for k, v in TINY.items() if k != "bdot_synthesis"})
    bdot["kind"] = "bdot"
    bdot["control"]["bdot"].update(
        dt_measure_s=case["synthesised"]["dt_measure_s"], dt_control_s=case["synthesised"]["dt_control_s"]
    )
    bdot["name"] = "tiny-bdot"
    reference = aerostab.run_study(bdot, out=tmp_path / "bdot")
    ours = read_table(tiny.out_dir / "verification.csv")
    theirs = read_table(reference.out_dir / "detumbling.csv")
    np.testing.assert_array_equal(tiny.arrays["final_rate_deg_s"], reference.arrays["final_rate_deg_s"])
    np.testing.assert_array_equal(ours["rate_q50_deg_s"], theirs["rate_q50_deg_s"])
    entry = reference.summary["cases"][0]
    verification = case["verification"]
    assert verification["realisations"] == 3 and verification["seed"] == 11
    assert verification["damping_time_s"] == entry["damping_time_s"]


def test_the_table_and_the_verdict(tiny):
    table = read_table(tiny.out_dir / "synthesis.csv")
    case = tiny.summary["cases"][0]
    low, high = case["verification"]["median_ci_s"]
    expected = "beats" if high is not None and high < 5.0 else ("worse" if low is not None and low > 5.0 else "matches")
    assert table["verdict"][0] == case["verdict"] == expected
    assert table["paper_dt_measure_s"][0] == 3.0 and table["paper_low_s"][0] == 2000.0  # the paper's row at 10 °/s
    assert "made up" in (tiny.out_dir / "synthesis.md").read_text(encoding="utf-8")
    assert (tiny.out_dir / "bdot_synthesis.png").stat().st_size > 10_000


def test_median_interval_is_the_order_statistics():
    from aerostab.study.kinds.bdot_synthesis_run import median_interval, verdict

    times = np.arange(1.0, 31.0)  # 30 realisations: the 95 % interval of the median is (x_(10), x_(21))
    assert median_interval(times, np.zeros(30, bool)) == (10.0, 21.0)
    times[25:] = np.nan  # never damped: +∞, above every finite time
    assert median_interval(times, np.zeros(30, bool)) == (10.0, 21.0)
    assert verdict((10.0, 21.0), 25.0) == "beats"
    assert verdict((10.0, 21.0), 15.0) == "matches"
    assert verdict((10.0, 21.0), 5.0) == "worse"
    assert verdict((10.0, 21.0), None) is None


@pytest.mark.parametrize(
    "change, key",
    [
        ({"bdot_synthesis": {"seed": 11}}, "bdot_synthesis.seed"),
        ({"bdot_synthesis": {"bounds": {"dt_control_s": [1.0, 0.3]}}}, "bdot_synthesis.bounds.dt_control_s"),
        ({"control": {"bdot": {"dt_measure_s": 0.9}}}, "control.bdot.dt_measure_s"),
        ({"bdot_synthesis": {"bounds": {"dt_measure_s": [0.05, 0.6]}}}, "bdot_synthesis.bounds.dt_measure_s"),
        ({"initial": {"rates": {"law": "rayleigh", "sigma_deg_s": 5.0}}}, "initial.rates.law"),
        ({"bdot_synthesis": {"variables": ["gain", "gain"]}}, "bdot_synthesis.variables"),
        ({"bdot_synthesis": {"window_s": -1.0}}, "bdot_synthesis.window_s"),
    ],
)
def test_bad_input_names_the_dotted_key(change, key):
    study = copy.deepcopy(TINY)
    for section, values in change.items():
        if section == "initial":
            study["initial"] = values
        else:
            for name, value in values.items():
                target = study[section]
                if isinstance(value, dict) and isinstance(target.get(name), dict):
                    target[name] = {**target[name], **value}
                else:
                    target[name] = value
    issues = study_issues(study)
    assert any(issue.startswith(key) or f" {key}" in issue or key in issue for issue in issues), issues
