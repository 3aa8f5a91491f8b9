"""Kind resonance_map through run_study: envelopes against single trajectories, the fractions and their
intervals, the closed-form crossings, chunking, resume, refusals.

The physics (the 0.4 °/s tip-offs jump near where (19) is met, 0.1 °/s do not) is in the slow
``tests/reference/test_resonance_map.py``; here short descents check what the kind computes and writes.
"""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from study_issues import study_issues

import aerostab
from aerostab.montecarlo import envelopes
from aerostab.montecarlo.statistics import clopper_pearson
from aerostab.results import read_table

REPO = Path(__file__).resolve().parents[2]
STUDY = yaml.safe_load((REPO / "studies" / "resonance_map.yaml").read_text(encoding="utf-8"))


def _short(**map_options):
    study = copy.deepcopy(STUDY)
    study["simulation"] = {"horizon_s": 6000.0, "step_s": 2.0}
    study["montecarlo"] = {"realisations": 12, "seed": 3, "chunk_size": 8}
    # a large transverse tip-off: some envelopes pass α* = 60° within the short run
    study["initial"]["rates"]["sigma_deg_s"] = 0.6
    study["resonance_map"].update(roll_rates_deg_s=[0.1, 0.4], alpha_star_deg=60.0, window_s=1000.0, **map_options)
    return study


@pytest.fixture(scope="module")
def short_map(tmp_path_factory):
    return aerostab.run_study(_short(), out=tmp_path_factory.mktemp("map") / "out")


def test_each_realisation_is_the_trajectory_of_its_initial_rates(short_map):
    """The windowed ensemble against the trajectory kind (one lane, one fixed-length scan) for the same rates."""
    from aerostab.study.kinds.trajectory import run_trajectory_case
    from aerostab.study.loader import load_study

    table = read_table(short_map.out_dir / "resonance_map_realisations.csv")
    for row in (0, 13):  # realisation 0 at 0.1 °/s, realisation 1 at 0.4 °/s
        study = copy.deepcopy(STUDY)
        del study["resonance_map"], study["montecarlo"]
        study["kind"] = "trajectory"
        study["simulation"] = {"horizon_s": 6000.0, "step_s": 2.0, "output_step_s": 10.0}
        rates = {"x": float(table["roll_rate_deg_s"][row])}
        rates.update(y=float(table["initial_wy_deg_s"][row]), z=float(table["initial_wz_deg_s"][row]))
        study["initial"]["rates"] = {"law": "fixed", "frame": "orbital", "deg_s": rates}
        trajectory = run_trajectory_case(load_study(study).cases[0].study)
        assert table["envelope_max_deg"][row] == pytest.approx(trajectory["alpha_max_deg"], abs=1e-6)
        assert table["final_altitude_km"][row] == pytest.approx(trajectory["final_altitude_km"], abs=1e-9)


def test_fractions_and_intervals_are_those_of_the_realisations(short_map):
    table = read_table(short_map.out_dir / "resonance_map_realisations.csv")
    (case,) = short_map.summary["cases"]
    exceeded_any = False
    for entry in case["roll_rates"]:
        rows = table["roll_rate_deg_s"] == entry["roll_rate_deg_s"]
        assert rows.sum() == 12
        exceeded = table["envelope_max_deg"][rows] > 60.0
        exceeded_any |= bool(exceeded.any())
        assert np.array_equal(exceeded, np.isfinite(table["exceed_altitude_km"][rows]))
        assert entry["exceed_fraction"] == pytest.approx(exceeded.mean())
        assert entry["exceed_ci"] == pytest.approx(list(clopper_pearson(int(exceeded.sum()), 12)))
        jumped = np.isfinite(table["jump_altitude_km"][rows])
        assert entry["jump_fraction"] == pytest.approx(jumped.mean())
        assert entry["jump_fraction_above_clear_km"] == entry["jump_fraction"]  # clear_down_to_km: none
        # an altitude of the descent: between the end of the run and the start
        for km in table["jump_altitude_km"][rows][jumped]:
            assert case["final_altitude_km"] - 0.5 < km <= 270.0
    assert exceeded_any  # the test would pass vacuously otherwise
    # the largest clear rate: the last of the ascending rates before the first one with a jump
    ascending = sorted(case["roll_rates"], key=lambda e: e["roll_rate_deg_s"])
    clear = [
        e["roll_rate_deg_s"]
        for e in ascending[: next((i for i, e in enumerate(ascending) if e["jump_fraction"]), None)]
    ]
    assert case["largest_clear_roll_rate_deg_s"] == (clear[-1] if clear else None)
    assert (short_map.out_dir / "resonance_map.png").is_file()


def test_the_closed_form_crossings_are_those_of_the_critical_rates_kind(short_map):
    """0.4 °/s meets (19) at 266.9 km (results/fig5-critical-rates/); the band of a 6000 s run is above it."""
    (case,) = short_map.summary["cases"]
    assert case["closed_form_clear_below_deg_s"] == pytest.approx(0.386, abs=0.001)  # ω_xkr of (19) at 270 km
    for entry in case["roll_rates"]:
        assert entry["critical_altitudes_km"]["3omega=4lambda"] == []
    curves = read_table(short_map.out_dir / "resonance_map_curves.csv")
    rows = curves["relation"] == "3omega=4lambda"
    top = np.argmax(curves["altitude_km"][rows])
    assert curves["omega_xkr_deg_s"][rows][top] < 0.4  # the curve rises as H falls, towards 0.4 at 266.9 km


def test_chunking_changes_no_bit(short_map, tmp_path):
    study = _short()
    study["montecarlo"]["chunk_size"] = 12
    again = aerostab.run_study(study, out=tmp_path / "out")
    first = read_table(short_map.out_dir / "resonance_map_realisations.csv")
    second = read_table(again.out_dir / "resonance_map_realisations.csv")
    for name in ("envelope_max_deg", "jump_altitude_km", "exceed_altitude_km", "final_altitude_km"):
        np.testing.assert_array_equal(first[name], second[name])


def test_an_interrupted_map_resumes_from_its_chunks(short_map, tmp_path, monkeypatch):
    computed = []
    original = envelopes.chunk_envelopes

    def interrupted(*args, **kwargs):
        if len(computed) == 2:
            raise KeyboardInterrupt
        computed.append(args[1])
        return original(*args, **kwargs)

    monkeypatch.setattr(envelopes, "chunk_envelopes", interrupted)
    with pytest.raises(KeyboardInterrupt):
        aerostab.run_study(_short(), out=tmp_path / "out")
    monkeypatch.setattr(envelopes, "chunk_envelopes", lambda *a, **k: computed.append(a[1]) or original(*a, **k))
    resumed = aerostab.run_study(_short(), out=tmp_path / "out", resume=True)
    assert len(computed) == 4  # 2 roll rates × 2 chunks of 12 realisations: 2 before, 2 after the interruption
    first = read_table(short_map.out_dir / "resonance_map_realisations.csv")
    second = read_table(resumed.out_dir / "resonance_map_realisations.csv")
    np.testing.assert_array_equal(first["envelope_max_deg"], second["envelope_max_deg"])


@pytest.mark.parametrize(
    ("change", "key", "message"),
    [
        ({"initial": {"rates": {"law": "normal"}}}, "initial.rates.law", "needs rayleigh or uniform"),
        (
            {"initial": {"rates": {"law": "rayleigh", "sigma_deg_s": 0.05, "roll_deg_s": 0.4}}},
            "initial.rates.roll_deg_s",
            "the roll rates are resonance_map.roll_rates_deg_s",
        ),
        ({"resonance_map": {"roll_rates_deg_s": [0.1, -0.2]}}, "resonance_map.roll_rates_deg_s", "each must be in"),
        ({"resonance_map": {"window_s": 7000.0}}, "resonance_map.window_s", "must be at most simulation.horizon_s"),
    ],
)
def test_bad_maps_are_refused_naming_the_key(change, key, message):
    study = _short()
    for section, values in change.items():
        study[section] = {**study[section], **values}
    issues = study_issues(study)
    assert any(issue.startswith(f"{key}: ") and message in issue for issue in issues), issues
