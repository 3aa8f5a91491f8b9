"""Bad numbers never crash validation; physically absurd values and studies beyond the machine are refused.

Each case names the dotted key it must be reported under. The size estimates are checked
against the counts worked out by hand from the study (realisations × steps, rows of a grid).
"""

import copy
import math
from pathlib import Path

import pytest

from aerostab import cli
from aerostab.study import KINDS, StudyError, limits, load_study
from aerostab.study.loader import read_study_file

STUDIES = Path(__file__).resolve().parents[2] / "studies"


def study(name: str) -> dict:
    return read_study_file(STUDIES / f"{name}.yaml")


def with_value(mapping: dict, dotted: str, value) -> dict:
    result = copy.deepcopy(mapping)
    node = result
    *parents, last = dotted.split(".")
    for key in parents:
        node = node.setdefault(key, {})
    node[last] = value
    return result


def issues_of(mapping: dict) -> list[str]:
    with pytest.raises(StudyError) as error:
        load_study(mapping)
    return error.value.issues


# ---------------------------------------------------------------------------------------------
# The confirmed crash: a critical_rates study without its `critical` section


def test_critical_rates_without_its_section_and_a_stray_key(tmp_path, capsys):
    path = tmp_path / "cr.yaml"
    path.write_text("name: cr\nkind: critical_rates\nspacecraft: {preset: samsat-qb50}\naltitudes_km: [270]\n")
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "altitudes_km: unknown key" in err and "internal error" not in err


def test_critical_rates_defaults_validate():
    mapping = {"name": "cr", "kind": "critical_rates", "spacecraft": {"preset": "samsat-qb50"}}
    resolved = load_study(mapping)
    grid = resolved.first.critical.altitudes_km
    assert (grid.min, grid.max, grid.step) == (200.0, 300.0, 1.0)


@pytest.mark.parametrize("source", sorted(p.stem for p in STUDIES.glob("*.yaml")))
def test_switching_a_gallery_study_to_critical_rates_is_an_error_not_a_crash(source, capsys, tmp_path):
    import yaml

    mapping = study(source)
    mapping["kind"] = "critical_rates"
    path = tmp_path / "switched.yaml"
    path.write_text(yaml.safe_dump(mapping))
    status = cli.main(["validate", str(path)])
    out, err = capsys.readouterr()
    assert status in (0, 2) and "internal error" not in err


def test_every_default_is_validated():
    """A default that the schema would not accept from a file is a bug (it crashed critical_rates)."""
    for kind in KINDS.values():
        for name, field in kind.study_model.model_fields.items():
            if field.is_required() or field.default is None and field.default_factory is None:
                continue
            default = field.get_default(call_default_factory=True)
            if default is None or not hasattr(default, "model_dump"):
                continue
            again = type(default).model_validate(default.model_dump())
            assert again == default, f"{kind.name}.{name}"
            for key in type(default).model_fields:
                assert type(getattr(again, key)) is type(getattr(default, key)), f"{kind.name}.{name}.{key}"


# ---------------------------------------------------------------------------------------------
# Numbers beyond float or C long


HUGE = 10**400


@pytest.mark.parametrize(
    "dotted, value, key",
    [
        ("spacecraft.size_m", [HUGE, 0.1, 0.1], "spacecraft.size_m"),
        ("spacecraft.inertia_kg_m2", [HUGE, 0.01, 0.01], "spacecraft.inertia_kg_m2"),
        ("spacecraft.mass_kg", HUGE, "spacecraft.mass_kg"),
        ("orbit.epoch", HUGE, "orbit.epoch"),
        ("orbit.epoch", 1e30, "orbit.epoch"),
        ("orbit.altitude_km", HUGE, "orbit.altitude_km"),
        ("montecarlo.seed", 2**63, "montecarlo.seed"),
        ("montecarlo.realisations", HUGE, "montecarlo.realisations"),
        ("montecarlo.realisations", 10**12, "montecarlo.realisations"),
        ("montecarlo.chunk_size", 10**12, "montecarlo.chunk_size"),
    ],
)
def test_numbers_beyond_float_or_c_long(dotted, value, key):
    issues = issues_of(with_value(study("quickstart"), dotted, value))
    assert any(line.startswith(f"{key}:") for line in issues), issues


def test_largest_seed_is_accepted():
    load_study(with_value(study("quickstart"), "montecarlo.seed", 2**63 - 1))


@pytest.mark.parametrize("grid", [[200, 300, 5e-324], {"min": 200, "max": 300, "step": 5e-324}, [200, HUGE, 1]])
def test_grid_whose_count_is_infinite_or_astronomic(grid):
    issues = issues_of(with_value(study("fig5_critical_rates"), "critical.altitudes_km", grid))
    assert any(line.startswith("critical.altitudes_km") for line in issues), issues


# ---------------------------------------------------------------------------------------------
# Physically absurd values


@pytest.mark.parametrize(
    "dotted, value",
    [
        ("orbit.mu_m3_s2", 1e300),
        ("orbit.earth_radius_km", 1e-300),
        ("spacecraft.mass_kg", 1e-300),
        ("spacecraft.drag_coefficient", 1e300),
        ("initial.rates.three_sigma_deg_s.x", 1e30),
        ("simulation.horizon_s", 1e12),
        ("simulation.step_s", 1e-12),
        ("simulation.output_step_s", 1e-12),
    ],
)
def test_physically_absurd_values_are_refused(dotted, value):
    issues = issues_of(with_value(study("quickstart"), dotted, value))
    assert any(line.startswith(f"{dotted}: must be") for line in issues), issues


def test_absurd_exponential_atmosphere():
    atmosphere = {"model": "exponential", "rho0_kg_m3": 1e300, "h0_km": 300, "scale_height_km": 1e-300}
    issues = issues_of(with_value(study("quickstart"), "environment.atmosphere", atmosphere))
    keys = {line.split(":")[0] for line in issues}
    assert {"environment.atmosphere.rho0_kg_m3", "environment.atmosphere.scale_height_km"} <= keys, issues


def test_absurd_fixed_rates_in_a_trajectory():
    issues = issues_of(with_value(study("trajectory_samsat_qb50"), "initial.rates.deg_s.y", 1e30))
    assert any(line.startswith("initial.rates.deg_s.y: must be between -1000 and 1000") for line in issues), issues


# ---------------------------------------------------------------------------------------------
# Sizes that validate would pass and the run would die on


def test_quickstart_estimate_is_realisations_times_steps():
    resolved = load_study(study("quickstart"))
    case = resolved.first
    estimate = resolved.kind.size_estimate(resolved.cases)
    steps = math.ceil(case.simulation.horizon_s / case.simulation.step_s)
    assert estimate.lane_steps == case.montecarlo.realisations * steps == 1000 * 2700


def test_too_much_work_needs_confirmation():
    mapping = with_value(study("quickstart"), "montecarlo.realisations", 10**7)
    mapping = with_value(mapping, "simulation.step_s", 0.01)  # 10⁷ × 540 000 = 5.4e12 lane-steps
    issues = issues_of(mapping)
    assert any(line.startswith("montecarlo.realisations:") and "5.4e+12" in line for line in issues), issues
    assert any("confirm_large_run: true" in line for line in issues)
    mapping["confirm_large_run"] = True
    load_study(mapping)  # confirmed: it validates (and is not run here)


def test_more_memory_than_the_machine_is_refused_even_when_confirmed(monkeypatch):
    monkeypatch.setattr(limits, "machine_memory_bytes", lambda: 16 * 2**30)
    mapping = with_value(study("quickstart"), "montecarlo.realisations", 10**9)
    mapping["confirm_large_run"] = True
    issues = issues_of(mapping)
    assert any("more than this machine's 16 GiB" in line for line in issues), issues


def test_thirty_day_bdot_monte_carlo_of_a_million_is_refused():
    mapping = with_value(study("bdot_monte_carlo"), "simulation.horizon_s", 30 * 86400.0)
    mapping = with_value(mapping, "montecarlo.realisations", 10**6)
    issues = issues_of(mapping)
    assert any(line.startswith("montecarlo.realisations:") and "in memory" in line for line in issues), issues


def test_moment_table_of_a_billion_rows_needs_confirmation():
    mapping = with_value(study("moment_characteristic"), "moment.alpha_points", 100_001)
    mapping = with_value(mapping, "moment.k_s", [1.0 + i / 1000 for i in range(10_000)])
    issues = issues_of(mapping)
    assert any(line.startswith("moment.k_s:") and "1e+09 table rows" in line for line in issues), issues


def test_size_issues_against_hand_figures():
    estimate = limits.SizeEstimate(lane_steps=2e11, memory_bytes=10 * 2**30, table_rows=5, drivers={})
    issues = limits.size_issues(estimate, confirmed=False, memory_bytes=16 * 2**30)
    assert [key for key, _ in issues] == ["confirm_large_run", "confirm_large_run"]
    assert "10 GiB" in issues[0][1] and "2e+11" in issues[1][1]
    assert limits.size_issues(estimate, confirmed=True, memory_bytes=16 * 2**30) == []
    assert limits.size_issues(limits.SizeEstimate(), confirmed=False) == []


def test_chunk_constants_mirror_the_engines():
    from aerostab.montecarlo import ensemble
    from aerostab.study.kinds import alpha_max_cdf

    assert alpha_max_cdf.CHUNK_BYTES_PER_LANE == ensemble.BYTES_PER_REALISATION
    assert alpha_max_cdf.DEFAULT_CHUNK_LANES == ensemble.DEFAULT_MAX_CHUNK_SIZE


# ---------------------------------------------------------------------------------------------
# A wrong value that every case overrides


def test_wrong_base_value_is_reported_although_every_case_overrides_it():
    mapping = with_value(study("trajectory_samsat_qb50"), "simulation.horizon_s", -5)
    mapping["sweep"] = {"simulation.horizon_s": [100, 200]}
    (issue,) = issues_of(mapping)
    assert issue.startswith("simulation.horizon_s: must be greater than 0") and "the cases override it" in issue
    mapping["simulation"]["horizon_s"] = 300
    assert len(load_study(mapping).cases) == 2


def test_base_may_leave_out_what_every_case_gives():
    mapping = study("trajectory_samsat_qb50")
    del mapping["orbit"]
    mapping["cases"] = [
        {"label": "low", "orbit": {"altitude_km": 300}},
        {"label": "high", "orbit": {"altitude_km": 400}},
    ]
    assert [case.label for case in load_study(mapping).cases] == ["low", "high"]


# ---------------------------------------------------------------------------------------------
# More absurd values the fuzz found accepted


@pytest.mark.parametrize(
    "source, dotted, value, key",
    [
        ("quickstart", "spacecraft.inertia_kg_m2", [1e300] * 3, "spacecraft.inertia_kg_m2"),
        ("quickstart", "spacecraft.inertia_kg_m2", [1e-300] * 3, "spacecraft.inertia_kg_m2"),
        ("quickstart", "spacecraft.drag_coefficient", 1e-300, "spacecraft.drag_coefficient"),
        ("bdot_monte_carlo", "magnetometer.bias_nT.x", 1e300, "magnetometer.bias_nT.x"),
        ("bdot_monte_carlo", "magnetometer.sample_interval_s", 1e-300, "magnetometer.sample_interval_s"),
        ("bdot_monte_carlo", "magnetometer.resolution_nT", 1e-300, "magnetometer.resolution_nT"),
        ("bdot_monte_carlo", "control.bdot.dt_compute_s", 1e-300, "control.bdot.dt_compute_s"),
        ("bdot_monte_carlo", "simulation.output_step_s", 1e-300, "simulation.output_step_s"),
        ("moment_characteristic", "moment.k_s", [1e300], "moment.k_s[0]"),
        ("fig2_torque_ratio", "map.density_ratio", 1e300, "map.density_ratio"),
        ("fig5_critical_rates", "critical.reference_roll_rate_deg_s", 1e300, "critical.reference_roll_rate_deg_s"),
        ("fig1_orbit_decay", "decay.step_days", 1e-300, "decay.step_days"),
    ],
)
def test_more_absurd_values_are_refused(source, dotted, value, key):
    issues = issues_of(with_value(study(source), dotted, value))
    assert any(line.startswith(f"{key}:") for line in issues), issues


def test_inertia_beyond_what_the_mass_can_have_in_the_box():
    """J <= m·D²: SamSat-QB50's 2 kg in 0.3 × 0.1 × 0.1 m can have at most 2·0.11 = 0.22 kg·m²."""
    from aerostab.spacecraft_values import SpacecraftError, check_spacecraft_values

    check_spacecraft_values([0.3, 0.1, 0.1], 2.0, [0.11, 0.22, 0.22], 0.05)  # at the bound
    with pytest.raises(SpacecraftError, match=r"exceed m·D² = 0\.22 kg·m²"):
        check_spacecraft_values([0.3, 0.1, 0.1], 2.0, [0.12, 0.23, 0.23], 0.05)


def test_tumbling_axis_too_short_to_normalise():
    mapping = study("bdot_10_and_90")
    mapping["initial"]["rates"] = {"law": "tumbling", "magnitude_deg_s": 10, "axis": {"x": 1e-300, "y": 0, "z": 0}}
    assert any(line.startswith("initial.rates.axis: must be at least 1e-6 long") for line in issues_of(mapping))


def test_every_problem_is_one_line_and_odd_keys_are_quoted(tmp_path, capsys):
    path = tmp_path / "odd.yaml"
    path.write_text("name: x\nkind: trajectory\n'': 1\norbit: {'': 1, altitude_km: 330}\n? 'two\n\n  lines'\n: 1\n")
    assert cli.main(["validate", str(path), "--set", "orbit.altitude_km.deep=a\nb"]) == 2
    lines = capsys.readouterr().err.splitlines()
    count = int(lines[0].split(": ")[-1].split()[0])
    assert len(lines) == 1 + count, lines
    issues = issues_of({"name": "x", "kind": "trajectory", "": 1, "orbit": {"": 1, "altitude_km": 330}})
    assert any(line.startswith("'': unknown key") for line in issues) and any(
        line.startswith("orbit.'': unknown key") for line in issues
    )
