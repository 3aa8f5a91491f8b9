"""Resonance found in the simulated motion near the critical roll rate of the closed form (19).

SamSat-218D on a decaying orbit from 270 km (GOST 4401-81, atmosphere at rest, aerodynamic and
gravity-gradient torques), α0 = 30°, a roll rate about body x relative to the orbital frame,
200000 s (about 37 orbits). The closed form (19) puts the critical roll rate 0.4 °/s at 266.9 km
(``results/fig5-critical-rates/``); 0.2 °/s meets no critical curve in this band.

- 0.4 °/s: the α envelope jumps (by more than 20° within three orbits) once, a few km below the
  altitude where the detuning of 3ω = 4λ measured in the motion crosses zero, which lies within
  1.5 km of (19)'s 266.9 km;
- 0.2 °/s: no jump down to the end of the run (259.6 km: nose-first, it decays more slowly).

Controls (issue 15, item 5), at 0.4 °/s:

- the moment averaged over the spin angle, (2) (torque ``aerodynamic_averaged``), has no
  φ-dependent part to excite (17): no jump over the same descent, although its 3ω = 4λ detuning
  crosses zero there too;
- the jump altitude at RK4 steps of 2 s and 0.5 s agrees within the altitude lost over one α period
  at the jump (about 0.015 km, 1/20 of the 0.32 km lost per orbit there): the envelope is sampled
  once per period, so that is the resolution of the jump's altitude; the step moves it far less
  (measured 5e-8 km).
"""

import numpy as np
import pytest

import aerostab
from aerostab.resonance_detection import amplitude_jumps, detunings, motion_frequencies
from aerostab.results import read_table

ORBIT_S = 5400.0
BOX = ("aerodynamic", "gravity_gradient")
AVERAGED = ("aerodynamic_averaged", "gravity_gradient")


def _study(roll_deg_s, step_s=2.0, torques=BOX):
    return {
        "name": "resonance",
        "kind": "trajectory",
        "spacecraft": {"preset": "samsat-218d"},
        "orbit": {"altitude_km": 270, "inclination_deg": 51.6, "decay": True},
        "environment": {
            "atmosphere": "gost4401-81",
            "corotation": False,
            "torques": list(torques),
        },
        "initial": {"alpha0_deg": 30, "rates": {"law": "fixed", "frame": "orbital", "deg_s": {"x": roll_deg_s}}},
        "simulation": {"horizon_s": 200000, "step_s": step_s, "output_step_s": min(step_s, 1.0)},
    }


def _motion(out, roll_deg_s, step_s=2.0, torques=BOX):
    aerostab.run_study(_study(roll_deg_s, step_s, torques), out=out)
    table = read_table(out / "trajectory.csv")
    frequencies = motion_frequencies(table["t_s"], np.deg2rad(table["alpha_deg"]), np.deg2rad(table["phi_deg"]))
    return table, frequencies, amplitude_jumps(frequencies, threshold_deg=20.0, window_s=3 * ORBIT_S)


@pytest.fixture(scope="module")
def motion(tmp_path_factory):
    """``motion(roll_deg_s, step_s=2.0, torques=BOX)`` → (table, frequencies, jumps), each descent run once."""
    runs = {}

    def run(roll_deg_s, step_s=2.0, torques=BOX):
        key = (roll_deg_s, step_s, torques)
        if key not in runs:
            runs[key] = _motion(tmp_path_factory.mktemp("resonance"), roll_deg_s, step_s, torques)
        return runs[key]

    return run


def _jump_altitude_km(table, jump):
    return float(np.interp(jump.t_s, table["t_s"], table["altitude_km"]))


@pytest.mark.slow
def test_the_critical_roll_rate_jumps_near_the_closed_form_altitude(motion):
    table, frequencies, jumps = motion(0.4)
    assert len(jumps) == 1
    (jump,) = jumps
    assert jump.envelope_before_deg < 40.0 < 80.0 < jump.envelope_after_deg
    altitude = _jump_altitude_km(table, jump)
    detuning = detunings(frequencies)["3omega=4lambda"]
    known = np.isfinite(detuning[1:]) & np.isfinite(detuning[:-1])
    first = np.flatnonzero(known & (np.sign(detuning[1:]) != np.sign(detuning[:-1])))[0]
    crossing_km = np.interp(frequencies.t_s[first], table["t_s"], table["altitude_km"])
    assert crossing_km == pytest.approx(266.9, abs=1.5)
    assert crossing_km - 5.0 < altitude < crossing_km


@pytest.mark.slow
def test_a_roll_rate_below_every_critical_curve_shows_no_jump(motion):
    table, _, jumps = motion(0.2)
    assert table["altitude_km"][-1] < 262.0  # below the altitudes where 0.4 °/s resonated (267–265 km)
    assert jumps == []


@pytest.mark.slow
def test_the_moment_averaged_over_the_spin_angle_shows_no_jump(motion):
    box_table, _, box_jumps = motion(0.4)
    table, frequencies, jumps = motion(0.4, torques=AVERAGED)
    assert len(box_jumps) == 1
    assert table["altitude_km"][-1] < _jump_altitude_km(box_table, box_jumps[0]) - 2.0  # the same descent
    detuning = detunings(frequencies)["3omega=4lambda"]
    known = np.isfinite(detuning)
    assert detuning[known].min() < 0.0 < detuning[known].max()  # the relation is met on the way
    assert jumps == []
    assert np.nanmax(table["alpha_deg"]) < 35.0  # the envelope stays at α0 = 30°


@pytest.mark.slow
def test_the_jump_altitude_converges_with_the_step(motion):
    altitudes, resolution_km = {}, None
    for step_s in (2.0, 0.5):
        table, frequencies, jumps = motion(0.4, step_s=step_s)
        assert len(jumps) == 1
        altitudes[step_s] = _jump_altitude_km(table, jumps[0])
        if step_s == 2.0:
            # the envelope is sampled once per α period: the altitude lost over the period that ends at the jump
            k = int(np.flatnonzero(frequencies.t_s == jumps[0].t_s)[0])
            previous = np.interp(frequencies.t_s[k - 1], table["t_s"], table["altitude_km"])
            resolution_km = float(previous - altitudes[step_s])
    assert 0.005 < resolution_km < 0.05  # 1/20 of the 0.32 km lost per orbit at the jump
    assert altitudes[0.5] == pytest.approx(altitudes[2.0], abs=resolution_km)
