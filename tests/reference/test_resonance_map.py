"""The resonance map against the closed form (19): where random tip-offs jump in the Fig. 4 descent.

SamSat-218D from 270 km, two days (``studies/resonance_map.yaml``), 24 tip-offs with a Rayleigh
transverse rate (σ = 0.05 °/s) at roll rates 0.1 and 0.4 °/s.

- 0.1 °/s is below every critical rate of (19)–(21) over the descent (their smallest, at 270 km, is
  0.386 °/s): no realisation jumps or exceeds α* = 90°.
- 0.4 °/s meets (19) at 266.9 km. The transverse tip-off moves the mean spin rate λ off ω_x, so the
  test allows the band over which a roll rate within ±10 % of 0.4 °/s meets (19): from 270 km
  (0.36 °/s is critical above it) down to 259.0 km (0.44 °/s). Most realisations (≥ 1/2) jump, and
  every jump lies in that band.
"""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

import aerostab
from aerostab.results import read_table

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def descent_map(tmp_path_factory):
    study = yaml.safe_load((REPO / "studies" / "resonance_map.yaml").read_text(encoding="utf-8"))
    study = copy.deepcopy(study)
    study["montecarlo"] = {"realisations": 24, "seed": 5}
    study["resonance_map"]["roll_rates_deg_s"] = [0.1, 0.4, 0.36, 0.44]
    return aerostab.run_study(study, out=tmp_path_factory.mktemp("map") / "out")


def _entry(run, roll):
    (case,) = run.summary["cases"]
    (entry,) = [e for e in case["roll_rates"] if e["roll_rate_deg_s"] == roll]
    return entry


def test_below_every_critical_rate_no_realisation_jumps(descent_map):
    entry = _entry(descent_map, 0.1)
    assert entry["jump_fraction"] == 0.0 and entry["exceed_fraction"] == 0.0
    assert descent_map.summary["cases"][0]["closed_form_clear_below_deg_s"] == pytest.approx(0.386, abs=0.001)


def test_at_the_critical_rate_most_realisations_jump_in_the_band_of_19(descent_map):
    (case,) = descent_map.summary["cases"]
    band_low = _entry(descent_map, 0.44)["critical_altitudes_km"]["3omega=4lambda"]
    assert _entry(descent_map, 0.36)["critical_altitudes_km"]["3omega=4lambda"] == []  # critical above 270 km
    assert band_low == [pytest.approx(259.0, abs=0.1)]
    entry = _entry(descent_map, 0.4)
    assert entry["critical_altitudes_km"]["3omega=4lambda"] == [pytest.approx(266.9, abs=0.1)]
    assert entry["jump_fraction"] >= 0.5
    table = read_table(descent_map.out_dir / "resonance_map_realisations.csv")
    jumps = table["jump_altitude_km"][(table["roll_rate_deg_s"] == 0.4) & np.isfinite(table["jump_altitude_km"])]
    assert np.all((jumps >= band_low[0]) & (jumps <= case["start_altitude_km"]))
    assert band_low[0] < entry["jump_altitude_km"]["p50"] <= case["start_altitude_km"]
