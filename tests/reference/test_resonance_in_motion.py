"""Resonance found in the simulated motion near the critical roll rate of the closed form (19).

SamSat-218D on a decaying orbit from 270 km (GOST 4401-81, atmosphere at rest, aerodynamic and
gravity-gradient torques), α0 = 30°, a roll rate about body x relative to the orbital frame,
200000 s (about 37 orbits). The closed form (19) puts the critical roll rate 0.4 °/s at 266.9 km
(``results/fig5-critical-rates/``); 0.2 °/s meets no critical curve in this band.

- 0.4 °/s: the α envelope jumps (by more than 20° within three orbits) once, a few km below the
  altitude where the detuning of 3ω = 4λ measured in the motion crosses zero, which lies within
  1.5 km of (19)'s 266.9 km;
- 0.2 °/s: no jump down to the end of the run (259.6 km: nose-first, it decays more slowly).
"""

import numpy as np
import pytest

import aerostab
from aerostab.resonance_detection import amplitude_jumps, detunings, motion_frequencies
from aerostab.results import read_table

ORBIT_S = 5400.0


def _study(roll_deg_s):
    return {
        "name": f"resonance-{roll_deg_s}",
        "kind": "trajectory",
        "spacecraft": {"preset": "samsat-218d"},
        "orbit": {"altitude_km": 270, "inclination_deg": 51.6, "decay": True},
        "environment": {
            "atmosphere": "gost4401-81",
            "corotation": False,
            "torques": ["aerodynamic", "gravity_gradient"],
        },
        "initial": {"alpha0_deg": 30, "rates": {"law": "fixed", "frame": "orbital", "deg_s": {"x": roll_deg_s}}},
        "simulation": {"horizon_s": 200000, "step_s": 2.0, "output_step_s": 1.0},
    }


def _motion(tmp_path, roll_deg_s):
    aerostab.run_study(_study(roll_deg_s), out=tmp_path / str(roll_deg_s))
    table = read_table(tmp_path / str(roll_deg_s) / "trajectory.csv")
    frequencies = motion_frequencies(table["t_s"], np.deg2rad(table["alpha_deg"]), np.deg2rad(table["phi_deg"]))
    return table, frequencies, amplitude_jumps(frequencies, threshold_deg=20.0, window_s=3 * ORBIT_S)


@pytest.mark.slow
def test_the_critical_roll_rate_jumps_near_the_closed_form_altitude(tmp_path):
    table, frequencies, jumps = _motion(tmp_path, 0.4)
    assert len(jumps) == 1
    (jump,) = jumps
    assert jump.envelope_before_deg < 40.0 < 80.0 < jump.envelope_after_deg
    altitude = np.interp(jump.t_s, table["t_s"], table["altitude_km"])
    detuning = detunings(frequencies)["3omega=4lambda"]
    known = np.isfinite(detuning[1:]) & np.isfinite(detuning[:-1])
    first = np.flatnonzero(known & (np.sign(detuning[1:]) != np.sign(detuning[:-1])))[0]
    crossing_km = np.interp(frequencies.t_s[first], table["t_s"], table["altitude_km"])
    assert crossing_km == pytest.approx(266.9, abs=1.5)
    assert crossing_km - 5.0 < altitude < crossing_km


@pytest.mark.slow
def test_a_roll_rate_below_every_critical_curve_shows_no_jump(tmp_path):
    table, _, jumps = _motion(tmp_path, 0.2)
    assert table["altitude_km"][-1] < 262.0  # below the altitudes where 0.4 °/s resonated (267–265 km)
    assert jumps == []
