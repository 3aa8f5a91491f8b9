"""The engine's α_max sample against an independent Monte Carlo written here in numpy (issue 4).

Independent in every part: tip-off rates from numpy's generator (not JAX keys), the initial
attitude built from the frame description (body x on the flow, z on the orbit normal, then α0
about z), the attitude as a rotation matrix ``C_NB`` integrated by ``dC/dt = C [ω×]``, the
torques and Euler's equations written again, classic RK4 with a small fixed step across the
kinks (dt = 0.5 s: its α_max error, ~1e-4°, is far below the spread of the sample) and α_max
the largest α at the steps. The two samples must agree in distribution: the two-sample
Kolmogorov–Smirnov distance stays below its 1 % critical value (0.081 for 800 + 800).

What it can see (measured when it was written): a 25 % error in the spread of the tip-off
rates gives D = 0.21; a 15 % change of Δx (D = 0.03) or α0 = 0 instead of 15° (D = 0.07) stay
inside the sampling noise at this size — per-realisation physics is checked against SciPy
DOP853 in ``test_spatial_vs_scipy.py``; this test checks the Monte Carlo machinery end to end
(sampling laws, the frame of the rates, the initial attitude, the running maximum).
"""

import math

import numpy as np
import scipy.stats

import aerostab as A
from aerostab.environment import CircularOrbit, Environment
from aerostab.montecarlo.dispersions import AngleDispersion, NormalRates, TipOff
from aerostab.montecarlo.driver import run_ensemble
from aerostab.simulate import Integrator
from tests.reference.independent_reference import EARTH_RADIUS_M, MU_M3_S2, gost_density

N = 800
HORIZON_S = 900.0
ALTITUDE_M = 300e3
INCLINATION_RAD = math.radians(51.6)
ALPHA0_RAD = math.radians(15.0)
THREE_SIGMA_RAD_S = np.radians([0.5, 1.0, 1.0])


def reference_alpha_max_rad(n, seed, dt=0.5):
    """Vectorised numpy RK4 over n realisations; returns α_max [rad] of each."""
    sc = A.spacecraft_from_preset("samsat-qb50")
    lx, ly, lz = (float(v) for v in np.asarray(sc.size_m))
    areas = np.array([ly * lz, lx * lz, lx * ly])
    J = np.asarray(sc.inertia_kg_m2, dtype=float)
    J_inv = np.linalg.inv(J)
    dx, c0 = float(sc.cp_offset_m), float(sc.drag_coefficient)
    radius = EARTH_RADIUS_M + ALTITUDE_M
    speed = math.sqrt(MU_M3_S2 / radius)
    n_orb = math.sqrt(MU_M3_S2 / radius**3)
    q_dyn = 0.5 * gost_density(ALTITUDE_M) * speed**2
    node = np.array([1.0, 0.0, 0.0])  # RAAN 0
    normal = np.array([0.0, -math.sin(INCLINATION_RAD), math.cos(INCLINATION_RAD)])
    perp = np.cross(normal, node)

    def frame(u):  # unit radius and unit velocity (= flow, atmosphere at rest), inertial, (n, 3)
        cu, su = np.cos(u)[:, None], np.sin(u)[:, None]
        return cu * node + su * perp, -su * node + cu * perp

    def rhs(C, w, u):
        r_N, v_N = frame(u)
        e = np.einsum("nji,nj->ni", C, v_N)  # C_NBᵀ v̂
        s = np.einsum("nji,nj->ni", C, r_N)
        area = np.abs(e) @ areas
        torque = (dx * c0 * q_dyn * area)[:, None] * np.cross([1.0, 0.0, 0.0], e)
        torque += 3.0 * n_orb**2 * np.cross(s, s @ J.T)
        w_dot = (torque - np.cross(w, w @ J.T)) @ J_inv.T
        w_skew = np.zeros((len(w), 3, 3))
        w_skew[:, 0, 1], w_skew[:, 0, 2], w_skew[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
        w_skew[:, 1, 0], w_skew[:, 2, 0], w_skew[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
        return C @ w_skew, w_dot, e[:, 0]

    rng = np.random.default_rng(seed)
    rates_rel = rng.normal(size=(n, 3)) * THREE_SIGMA_RAD_S / 3.0
    u = np.zeros(n)
    r_N, v_N = frame(u)
    base = np.stack([v_N, np.cross(normal, v_N), np.broadcast_to(normal, (n, 3))], axis=2)  # columns x, y, z
    ca, sa = math.cos(ALPHA0_RAD), math.sin(ALPHA0_RAD)
    C = base @ np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    # rates relative to the orbital frame, which turns at n_orb about the orbit normal
    w = rates_rel + n_orb * np.einsum("nji,j->ni", C, normal)
    cos_alpha_min = np.einsum("nji,nj->ni", C, v_N)[:, 0]
    t = 0.0
    for _ in range(round(HORIZON_S / dt)):
        k1 = rhs(C, w, u)
        k2 = rhs(C + 0.5 * dt * k1[0], w + 0.5 * dt * k1[1], u + 0.5 * dt * n_orb)
        k3 = rhs(C + 0.5 * dt * k2[0], w + 0.5 * dt * k2[1], u + 0.5 * dt * n_orb)
        k4 = rhs(C + dt * k3[0], w + dt * k3[1], u + dt * n_orb)
        C = C + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        w = w + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        u, t = u + dt * n_orb, t + dt
        C = 1.5 * C - 0.5 * C @ np.swapaxes(C, 1, 2) @ C  # one Newton step back onto the rotation group
        cos_alpha_min = np.minimum(cos_alpha_min, np.einsum("nji,nj->ni", C, frame(u)[1])[:, 0])
    return np.arccos(np.clip(cos_alpha_min, -1.0, 1.0))


def test_alpha_max_sample_agrees_in_distribution_with_an_independent_monte_carlo():
    model = A.AttitudeModel(
        A.spacecraft_from_preset("samsat-qb50"),
        Environment(CircularOrbit(ALTITUDE_M, INCLINATION_RAD, corotation=False)),
        (A.AerodynamicTorque(), A.GravityGradientTorque()),
    )
    tip_off = TipOff(NormalRates(THREE_SIGMA_RAD_S), AngleDispersion(ALPHA0_RAD))
    engine = run_ensemble(model, tip_off, 3, N, HORIZON_S, Integrator(step_s=2.0), progress=False)
    assert engine.n_failed == 0
    reference = reference_alpha_max_rad(N, seed=11)
    result = scipy.stats.ks_2samp(engine.alpha_max_rad, reference)
    critical = 1.628 * math.sqrt(2.0 / N)  # two-sample KS, 1 % level
    assert result.statistic < critical, (result.statistic, critical, result.pvalue)
    # the sample is not degenerate: α_max spreads over tens of degrees, so the test has power
    assert np.ptp(reference) > math.radians(20.0)
