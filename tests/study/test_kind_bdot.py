"""Kind ``bdot`` end to end (tiny runs), its schema errors, and the damping-time logic on hand-made rates."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from study_issues import study_issues as _issues

import aerostab
from aerostab.plotting.detumbling import read_detumbling
from aerostab.results import read_table
from aerostab.study import load_study
from aerostab.study.kinds.bdot import damping_table_markdown, recommended_cyclograms
from aerostab.study.kinds.magnetic.tables import damping_distribution, detumbling_metrics

STUDIES = Path(__file__).resolve().parents[2] / "studies"

#: A tiny detumbling: SamSat-QB50 at 400 km in the tilted-dipole field, 20 and 40 °/s about body z,
#: 100 s; no sensor noise, so the physics checks below are deterministic. (One cyclogram: every
#: other cyclogram is another compilation, the cost of these tests.)
STUDY = {
    "name": "test-bdot",
    "kind": "bdot",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 400, "inclination_deg": 51.6},
    "environment": {"magnetic_field": "dipole", "torques": ["aerodynamic", "gravity_gradient"]},
    "initial": {"rates": {"law": "tumbling", "frame": "inertial", "magnitude_deg_s": 20.0}},
    "control": {"bdot": {"dt_measure_s": 0.2, "dt_compute_s": 0.05, "dt_control_s": 0.25, "dt_delay_s": 0.25}},
    "magnetometer": {"sample_interval_s": 0.05, "noise_std_nT": 0.0},
    "simulation": {"horizon_s": 100.0, "output_step_s": 5.0, "max_step_s": 0.1},
    "detumbling": {"rate_threshold_deg_s": 2.0},
    "sweep": {"initial.rates.magnitude_deg_s": [20.0, 40.0]},
}

CONTRACT_CASE_KEYS = {
    "label",
    "omega0_deg_s",
    "dt_measure_s",
    "dt_control_s",
    "damping_time_s",
    "final_rate_deg_s",
    "spun_up",
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return aerostab.run_study(STUDY, out=tmp_path_factory.mktemp("bdot") / "out")


def test_summary_has_the_stable_keys(run):
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert summary["kind"] == "bdot" and summary["name"] == "test-bdot" and summary["wall_time_s"] > 0
    assert len(summary["cases"]) == 2
    for case in summary["cases"]:
        assert CONTRACT_CASE_KEYS <= set(case)
        assert case["omega0_deg_s"] in (20.0, 40.0) and case["dt_measure_s"] == 0.2
        assert case["dt_control_s"] == 0.25
        assert case["failed"] == 0 and case["realisations"] == 1
        assert isinstance(case["spun_up"], bool)
        assert case["damping_time_s"] is None  # 100 s cannot damp 20 °/s to 2 °/s
        assert case["initial_rate_deg_s"] == pytest.approx(case["omega0_deg_s"], rel=1e-9)
    assert [r["omega0_deg_s"] for r in summary["recommended"]] == [20.0, 40.0]
    assert all(r["label"] is None for r in summary["recommended"])  # nothing damps within the horizon


def test_short_holds_remove_energy(run):
    """Holds of 5-10° of rotation (0.25 s at 20 and 40 °/s) slow the tumble; the dipole respects its limit."""
    table = read_table(run.out_dir / "detumbling.csv", text_columns=())
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert "label" not in table and sorted(set(table["case_index"])) == [0.0, 1.0]  # rows keyed by the case index
    for index, case in enumerate(summary["cases"]):
        series = {name: column[table["case_index"] == index] for name, column in table.items()}
        rate, energy = series["rate_deg_s"], series["kinetic_energy_J"]
        assert series["t_s"][0] == 0.0 and series["t_s"][-1] == pytest.approx(100.0)
        # a row every 5 s of the records 0.75 s apart: this case's rows only
        np.testing.assert_array_less(np.abs(np.diff(series["t_s"]) - 5.0), 0.75 + 1e-9)
        assert rate[0] == pytest.approx(case["omega0_deg_s"], rel=1e-9)
        assert case["final_rate_deg_s"] < case["omega0_deg_s"] and not case["spun_up"]
        assert energy[-1] < energy[0]
        dipole = np.stack([series[f"dipole_{axis}_A_m2"] for axis in "xyz"])
        assert np.max(np.abs(dipole)) <= 0.2 * 0.5 * (1 + 1e-12)  # I_max · S_c per axis
        assert np.max(np.abs(dipole)) > 1e-3  # the coils did act


def test_tables_samples_and_figures(run):
    table = read_table(run.out_dir / "damping_table.csv")
    assert list(table) == [
        "omega0_deg_s",
        "dt_measure_s",
        "dt_control_s",
        "damping_time_s",
        "final_rate_deg_s",
        "spun_up",
        "recommended",
        "paper_damping_min_s",
        "paper_damping_max_s",
        "label",
    ]
    assert np.all(np.isnan(table["paper_damping_min_s"]))  # 20 and 40 °/s at (0.2 s, 0.25 s): not the paper's
    assert sorted(zip(table["omega0_deg_s"], table["dt_control_s"], strict=True)) == [(20.0, 0.25), (40.0, 0.25)]
    markdown = (run.out_dir / "damping_table.md").read_text()
    assert "| ω0 [°/s] | Δm = 0.2 s, Δctr = 0.25 s | recommended (Δm, Δctr) |" in markdown
    assert "| 20 |" in markdown and "| 40 |" in markdown
    cases = read_table(run.out_dir / "detumbling_cases.csv")
    summary = json.loads((run.out_dir / "summary.json").read_text())
    assert list(cases)[:3] == ["case_index", "label", "omega0_deg_s"]
    assert list(cases["case_index"]) == [0.0, 1.0] and list(cases["label"]) == [c["label"] for c in summary["cases"]]
    np.testing.assert_allclose(cases["final_rate_deg_s"], [c["final_rate_deg_s"] for c in summary["cases"]])
    # the figures' reader joins the two files: each case gets its own rows
    read_cases, series = read_detumbling(run.out_dir)
    assert list(read_cases["label"]) == list(cases["label"]) and len(series) == 2
    for part, case in zip(series, summary["cases"], strict=True):
        assert part["rate_deg_s"][0] == pytest.approx(case["omega0_deg_s"], rel=1e-9)
        assert part["t_s"][-1] == pytest.approx(100.0)
    with np.load(run.out_dir / "samples.npz") as samples:
        assert samples["damping_time_s"].shape == (2, 1) and samples["initial_rates_deg_s"].shape == (2, 1, 3)
        np.testing.assert_allclose(np.linalg.norm(samples["initial_rates_deg_s"][:, 0], axis=1), [20, 40])
        np.testing.assert_allclose(samples["initial_rates_deg_s"][:, 0, :2], 0.0, atol=1e-12)  # about body z
    assert (run.out_dir / "detumbling_rate.png").stat().st_size > 0
    assert (run.out_dir / "damping_table.png").stat().st_size > 0
    assert not (run.out_dir / "damping_time_distribution.png").exists()  # one realisation per case


def test_resolved_study_holds_the_new_defaults(run):
    resolved = yaml.safe_load((run.out_dir / "study.yaml").read_text())
    assert resolved["orbit"]["epoch"] == "2026-01-01"
    assert resolved["environment"]["magnetic_field"] == "dipole"
    bdot = resolved["control"]["bdot"]
    assert bdot["gain"] == 2.0e4 and bdot["dt_delay_s"] == 0.25 and bdot["max_current_A"] == 0.2
    assert bdot["coil_area_m2"] == 0.5 and resolved["control"]["mode"] == "bdot"
    magnetometer = resolved["magnetometer"]
    assert magnetometer["resolution_nT"] == 150 and magnetometer["range_uT"] == 4800
    assert magnetometer["coil_decay_time_s"] == 0.035
    assert resolved["montecarlo"]["realisations"] == 1
    assert resolved["detumbling"]["rate_threshold_deg_s"] == 2.0
    again = load_study(run.out_dir / "study.yaml")
    assert [case.label for case in again.cases] == [case.label for case in run.study.cases]


def test_monte_carlo_over_random_directions(tmp_path):
    """Several realisations: per-realisation draws from the tip_off stream, a distribution in the summary."""
    study = copy.deepcopy(STUDY)
    del study["sweep"]
    study["initial"]["rates"]["direction"] = "random"
    # the module run's cyclogram and two lanes per chunk: its compiled function serves this run too
    study["montecarlo"] = {"realisations": 5, "seed": 7, "chunk_size": 2}
    study["detumbling"]["rate_threshold_deg_s"] = 30.0  # above ω0: damped from the first record
    result = aerostab.run_study(study, out=tmp_path / "out")
    case = result.summary["cases"][0]
    assert case["realisations"] == 5 and case["damped_fraction"] == 1.0
    assert case["damping_time_s"] == 0.0 and set(case["damping_time_s_quantiles"]) == {
        "0.05",
        "0.25",
        "0.5",
        "0.75",
        "0.95",
    }
    rates = result.arrays["initial_rates_deg_s"][0]
    np.testing.assert_allclose(np.linalg.norm(rates, axis=1), 20.0, rtol=1e-12)
    directions = rates / 20.0
    assert np.min(np.linalg.norm(directions[:, None] - directions[None], axis=-1) + np.eye(5)) > 1e-3  # distinct
    # realisation i depends on (seed, i) only: the same draws come back with another chunk size
    study["montecarlo"]["chunk_size"] = 4
    again = aerostab.run_study(study, out=tmp_path / "again")
    np.testing.assert_array_equal(again.arrays["initial_rates_deg_s"], result.arrays["initial_rates_deg_s"])
    # both chunk sizes compile to 8 lanes (montecarlo.ensemble.whole_vector_lanes): the same bits
    np.testing.assert_array_equal(again.arrays["final_rate_deg_s"], result.arrays["final_rate_deg_s"])
    assert (tmp_path / "out" / "damping_time_distribution.png").exists()


# --------------------------------------------------------------------------------------------
# Schema


def _base():
    study = copy.deepcopy(STUDY)
    del study["sweep"]
    return study


def test_delay_below_the_minimum_names_the_key_and_the_range():
    assert _issues(_base(), ["control.bdot.dt_delay_s=0.1"]) == [
        "control.bdot.dt_delay_s: must be between 0.25 and 60, got 0.1"
    ]


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (
            ["environment.magnetic_field=none"],
            "environment.magnetic_field: the bdot kind needs a geomagnetic field ('dipole' or 'igrf'), got 'none'",
        ),
        (["orbit.epoch=2040-01-01"], "orbit.epoch: must be between 1900-01-01 and 2030-01-01"),
        (["orbit.epoch=1850.5"], "orbit.epoch: must be between 1900-01-01 and 2030-01-01"),
        (["control.bdot.gian=3"], "control.bdot.gian: unknown key (did you mean 'gain'?)"),
        (
            ["control.bdot.dt_measure_s=0.06"],
            "control.bdot.dt_measure_s: must be at least 2 × magnetometer.sample_interval_s = 0.1",
        ),
        (["control.bdot.max_current_A=0"], "control.bdot.max_current_A: must be greater than 0 and at most 10"),
        (["magnetometer.noise_std_nT=-1"], "magnetometer.noise_std_nT: must be between 0 and 1000000"),
        (["simulation.horizon_s=0.5"], "simulation.horizon_s: must be at least one control cycle"),
        (["detumbling.rate_threshold_deg_s=0"], "detumbling.rate_threshold_deg_s: must be greater than 0"),
        (
            ["initial.rates.axis={x: 0, y: 0, z: 0}"],
            "initial.rates.axis: must be at least 1e-6 long when direction is fixed",
        ),
        (
            ["environment.torques=[aerodynamic, residual_dipole]", "environment.magnetic_field=none"],
            "environment.magnetic_field: the torques residual_dipole need",
        ),
        (
            ["environment.residual_dipole_A_m2.x=0.01"],
            "environment.residual_dipole_A_m2: is set but does not act",
        ),
        (["rods.axes=[y, y]"], "rods.axes: must not name an axis twice"),
        (["rods.loop_model=flatley_henretty", "rods.saturate=false"], "rods.saturate: flatley_henretty"),
    ],
)
def test_schema_errors_name_the_key_path(overrides, expected):
    issues = _issues(_base(), overrides)
    assert any(issue.startswith(expected) for issue in issues), issues


def test_epoch_forms_and_rods_in_a_trajectory_study(base_study):
    for value, expected in (
        ("2026-03-20", "2026-03-20"),
        ("2026-03-20T06:30:00", "2026-03-20T06:30:00"),
        ("2026.5", 2026.5),
    ):
        study = load_study(_base(), [f"orbit.epoch={value}"])
        assert study.first.orbit.epoch == expected
    base_study["environment"]["torques"] = ["aerodynamic", "hysteresis_rods"]
    base_study["environment"]["magnetic_field"] = "dipole"
    issues = _issues(base_study)
    assert any(issue.startswith("environment.torques: 'hysteresis_rods' needs a rods section") for issue in issues)


def test_study_files_validate():
    names = ["bdot_damping_table", "bdot_wrong_cyclogram", "bdot_10_and_90", "bdot_monte_carlo", "hysteresis_rods"]
    names += ["bdot_paper_table", "bdot_calibration", "bdot_gain_calibration"]
    for name in names:
        study = load_study(STUDIES / f"{name}.yaml")
        assert study.kind.name in ("bdot", "hysteresis")
    table = load_study(STUDIES / "bdot_damping_table.yaml")
    rates = sorted({case.study.initial.rates.magnitude_deg_s for case in table.cases})
    assert rates == [10, 40, 90] and len(table.cases) == 3 * 17
    grid = {(c.study.control.bdot.dt_measure_s, c.study.control.bdot.dt_control_s) for c in table.cases}
    assert {(1.5, 1.0), (2.0, 1.5), (2.0, 2.0), (2.0, 3.0), (3.0, 4.0)} <= grid  # the paper's cyclograms
    assert all(c.study.montecarlo.realisations >= 30 and c.study.simulation.horizon_s >= 50000 for c in table.cases)
    wrong = load_study(STUDIES / "bdot_wrong_cyclogram.yaml")
    cyclograms = {
        (c.study.initial.rates.magnitude_deg_s, c.study.control.bdot.dt_measure_s, c.study.control.bdot.dt_control_s)
        for c in wrong.cases
    }
    assert {(40, 3.0, 5.0), (50, 3.0, 5.0)} <= cyclograms
    assert all(c.study.simulation.horizon_s == 16200 for c in wrong.cases)  # three orbits


# --------------------------------------------------------------------------------------------
# The damping-time and spin-up logic on hand-made rate series


def test_damping_time_on_hand_made_series():
    t = np.arange(0.0, 5400.0 + 1e-9, 10.0)
    decaying = 50.0 * np.exp(-t / 1000.0)  # below 2 °/s from 1000 ln 25 = 3218.9 s on
    dip_and_return = np.where((t > 1000) & (t < 2000), 1.0, 10.0 * np.exp(-t / 2000.0))  # back above, then below
    never = np.full_like(t, 5.0)
    growing = 20.0 + t / 270.0  # 20 → 40 °/s: spun up
    failed = decaying.copy()
    failed[100] = np.nan
    result = detumbling_metrics(t, np.stack([decaying, dip_and_return, never, growing, failed]), 2.0)
    damping = result["damping_time_s"]
    assert 3218.9 <= damping[0] <= 3218.9 + 10.0
    crossing = 2000.0 * np.log(5.0)  # 10 e^{-t/2000} = 2 after the dip
    assert crossing <= damping[1] <= crossing + 10.0
    assert np.isnan(damping[2]) and np.isnan(damping[3]) and np.isnan(damping[4])
    assert list(result["spun_up"]) == [False, False, False, True, False]
    assert list(result["failed"]) == [False, False, False, False, True]
    np.testing.assert_allclose(result["final_rate_deg_s"][:4], [decaying[-1], dip_and_return[-1], 5.0, 40.0])


def test_damping_distribution_counts_never_as_infinite():
    times = np.array([100.0, 200.0, np.nan, 300.0, np.nan])
    result = damping_distribution(times, np.zeros(5, dtype=bool))
    assert result["damped_fraction"] == pytest.approx(0.6)
    assert result["damping_time_s"] == 300.0  # the median of 100, 200, 300, ∞, ∞
    assert result["damping_time_s_quantiles"]["0.05"] == 100.0
    assert result["damping_time_s_quantiles"]["0.95"] is None
    mostly_never = damping_distribution(np.array([100.0, np.nan, np.nan]), np.zeros(3, dtype=bool))
    assert mostly_never["damping_time_s"] is None
    failed = damping_distribution(np.array([100.0, 5.0]), np.array([False, True]))
    assert failed["damping_time_s"] == 100.0 and failed["damped_fraction"] == 1.0


def _entry(label, omega0, measure, control, damping, spun_up=False):
    return dict(
        label=label,
        omega0_deg_s=omega0,
        dt_measure_s=measure,
        dt_control_s=control,
        damping_time_s=damping,
        final_rate_deg_s=1.0,
        spun_up=spun_up,
        failed=0,
        realisations=1,
    )


def test_recommendation_is_the_fastest_without_spin_up():
    entries = [
        _entry("a", 10.0, 1.0, 1.0, 900.0),
        _entry("b", 10.0, 1.0, 5.0, 600.0),
        _entry("c", 10.0, 3.0, 5.0, 300.0, spun_up=True),  # fastest to the threshold, but it spun up first
        _entry("d", 50.0, 1.0, 1.0, None),
        _entry("e", 50.0, 1.0, 5.0, None, spun_up=True),
    ]
    recommended = recommended_cyclograms(entries)
    assert recommended == [
        dict(omega0_deg_s=10.0, dt_measure_s=1.0, dt_control_s=5.0, damping_time_s=600.0, label="b"),
        dict(omega0_deg_s=50.0, dt_measure_s=None, dt_control_s=None, damping_time_s=None, label=None),
    ]
    markdown = damping_table_markdown(entries, recommended, 2.0, "5400 s")
    assert "| 10 | 900 | **600** | spin-up | 1 s, 5 s |" in markdown
    assert "| 50 | — | spin-up |  | none |" in markdown


def test_a_grid_with_many_more_cyclograms_than_rates_puts_the_cyclograms_down():
    entries = [
        _entry("a", 10.0, 0.5, 0.5, 900.0),
        _entry("b", 10.0, 1.5, 1.0, 700.0),
        _entry("c", 10.0, 3.0, 4.0, 800.0),
        _entry("c2", 10.0, 2.0, 2.0, 750.0),
        _entry("c3", 10.0, 2.0, 3.0, 760.0),
        _entry("d", 90.0, 0.5, 0.5, None),
        _entry("e", 90.0, 1.5, 1.0, 20000.0),
        _entry("f", 90.0, 3.0, 4.0, None, spun_up=True),
        _entry("f2", 90.0, 2.0, 2.0, None, spun_up=True),
    ]
    markdown = damping_table_markdown(entries, recommended_cyclograms(entries), 2.0, "50000 s")
    assert "| Δm [s] | Δctr [s] | ω0 = 10 °/s | ω0 = 90 °/s |" in markdown
    assert "| 0.5 | 0.5 | 900 | — |" in markdown
    assert "| 1.5 | 1 | **700** | **20000** |" in markdown
    assert "| 3 | 4 | 800 | spin-up |" in markdown
    assert "| 2 | 2 | 750 | spin-up |" in markdown and "| 2 | 3 | 760 |  |" in markdown  # no (90, 2, 3) case
    assert "| recommended |  | (1.5 s, 1 s) | (1.5 s, 1 s) |" in markdown


def test_a_sweep_of_the_dipole_limit_gets_the_calibration_figure(tmp_path, run):
    """Two dipole limits at one rate and cyclogram: the limit is a column (I_max · A), the figure is drawn; the
    module run (one limit per rate) has none."""
    study = copy.deepcopy(STUDY)
    study["sweep"] = {"control.bdot.max_current_A": [0.1, 0.2]}
    study["montecarlo"] = {"realisations": 2, "seed": 7, "chunk_size": 2}
    study["simulation"]["horizon_s"] = 20.0
    result = aerostab.run_study(study, out=tmp_path / "out")
    cases = read_table(tmp_path / "out" / "detumbling_cases.csv", text_columns=("label",))
    np.testing.assert_allclose(cases["dipole_limit_A_m2"], [0.1 * 0.5, 0.2 * 0.5], rtol=1e-12)  # 0.5 m² coils
    assert [c["dipole_limit_A_m2"] for c in result.summary["cases"]] == pytest.approx([0.05, 0.1])
    assert (tmp_path / "out" / "damping_calibration.png").exists()
    assert not (run.out_dir / "damping_calibration.png").exists()


def test_the_paper_s_range_only_at_its_own_cyclogram():
    from aerostab.study.kinds.bdot_paper import paper_range_s

    assert paper_range_s(dict(omega0_deg_s=90.0, dt_measure_s=1.5, dt_control_s=1.0)) == (23000.0, 47000.0)
    assert np.isnan(paper_range_s(dict(omega0_deg_s=90.0, dt_measure_s=3.0, dt_control_s=4.0))).all()
    assert np.isnan(paper_range_s(dict(omega0_deg_s=15.0, dt_measure_s=3.0, dt_control_s=4.0))).all()
    assert np.isnan(paper_range_s(dict(omega0_deg_s=None, dt_measure_s=3.0, dt_control_s=4.0))).all()
