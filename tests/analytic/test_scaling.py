"""Scaling relations, the moment ratio map (paper Fig. 2) and orbit decay (docs/models.md#analytic-laws).

- the aerodynamic/gravity-gradient ratio against a brute-force maximisation of the engine's box
  torque (AerodynamicTorque) over an (α, φ) grid, refined by Nelder–Mead, and of the engine's
  GravityGradientTorque over directions of the radius — independent of the closed form;
- decay: the RK4 scan against SciPy DOP853 on the same ODE with an independent numpy reading of
  the GOST table; the lifetime quadrature against DOP853 with a terminal event; an exponential
  atmosphere against the closed form t = H_s (1 − e^{−Δh/H_s})/(σ ρ0 v), which brackets the exact
  time between v = sqrt(μ(R_E + h)) at the two ends.
"""

from importlib import resources

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

import aerostab as A
from aerostab import analytic as an
from aerostab.constants import EARTH_MU_M3_S2, EARTH_RADIUS_M
from aerostab.environment import EnvironmentSample, ExponentialAtmosphere
from aerostab.torques import projected_area_m2

Q_PA, ORBITAL_RATE = 3.0e-4, 1.16e-3


def env_sample(flow_B, radius_B):
    flow_B = jnp.asarray(flow_B)
    return EnvironmentSample(
        dcm_BN=jnp.eye(3),
        flow_direction_B=flow_B,
        radius_unit_B=jnp.asarray(radius_B),
        dynamic_pressure_Pa=jnp.asarray(Q_PA),
        density_kg_m3=jnp.asarray(1e-11),
        speed_rel_m_s=jnp.asarray(7700.0),
        orbital_rate_rad_s=jnp.asarray(ORBITAL_RATE),
        position_N=jnp.zeros(3),
        velocity_N=jnp.zeros(3),
        face_signs=jnp.sign(flow_B),
    )


def direction(alpha, phi):
    return jnp.stack([jnp.cos(alpha), jnp.sin(alpha) * jnp.sin(phi), jnp.sin(alpha) * jnp.cos(phi)], axis=-1)


@pytest.mark.parametrize("preset", ["samsat-qb50", "samsat-218d"])
def test_moment_ratio_against_brute_force(preset):
    sc = A.spacecraft_from_preset(preset)
    aero = jax.jit(
        jax.vmap(lambda e: jnp.linalg.norm(A.AerodynamicTorque()(0.0, None, env_sample(e, [0.0, 1.0, 0.0]), sc)))
    )
    gravity = jax.jit(
        jax.vmap(lambda r: jnp.linalg.norm(A.GravityGradientTorque()(0.0, None, env_sample([1.0, 0.0, 0.0], r), sc)))
    )
    alpha, phi = np.meshgrid(np.linspace(0, np.pi, 721), np.linspace(-np.pi, np.pi, 721), indexing="ij")
    grid = direction(jnp.asarray(alpha.ravel()), jnp.asarray(phi.ravel()))
    best = {}
    for name, fn in (("aero", aero), ("gravity", gravity)):
        values = np.asarray(fn(grid))
        start = np.array([alpha.ravel()[np.argmax(values)], phi.ravel()[np.argmax(values)]])
        refined = minimize(
            lambda v, fn=fn: -float(fn(direction(v[0], v[1])[None])[0]),
            start,
            method="Nelder-Mead",
            options={"xatol": 1e-10, "fatol": 1e-22, "maxiter": 2000},
        )
        best[name] = max(-refined.fun, values.max())
    inertia = np.diag(np.asarray(sc.inertia_kg_m2))
    args = (sc.cp_offset_m, sc.size_m, inertia[0], inertia[1], sc.drag_coefficient, Q_PA, ORBITAL_RATE)
    assert float(an.max_aerodynamic_moment(*args[:2], args[4], Q_PA)) == pytest.approx(best["aero"], rel=1e-9)
    assert float(an.max_gravity_gradient_moment(inertia[0], inertia[1], ORBITAL_RATE)) == pytest.approx(
        best["gravity"], rel=1e-9
    )
    assert float(an.max_aero_to_max_gravity_ratio(*args)) == pytest.approx(best["aero"] / best["gravity"], rel=2e-9)
    # the boundary margin gives ratio 1
    boundary = float(an.margin_boundary(sc.size_m, inertia[0], inertia[1], sc.drag_coefficient, Q_PA, ORBITAL_RATE))
    at_boundary = an.max_aero_to_max_gravity_ratio(boundary * 0.3, *args[1:])
    assert float(at_boundary) == pytest.approx(1.0, rel=1e-14)


def test_averaged_moment_maximum():
    """moment="averaged": the maximum over α of (2) on a dense grid."""
    alpha = np.linspace(0, np.pi, 2_000_001)
    m0 = float(an.moment_coefficient_m0(0.055, 2.2, 0.01, 0.012, Q_PA))
    grid_max = np.max(np.abs(np.asarray(an.moment_averaged(alpha, m0, 3.0)))) * 0.012
    closed = float(an.max_aerodynamic_moment(0.055, [0.3, 0.1, 0.1], 2.2, Q_PA, moment="averaged"))
    assert closed == pytest.approx(grid_max, rel=1e-11)
    with pytest.raises(ValueError, match="moment must be"):
        an.max_aerodynamic_moment(0.055, [0.3, 0.1, 0.1], 2.2, Q_PA, moment="mean")


def test_projected_area_against_engine_and_spec_form():
    sc = A.Spacecraft((0.3, 0.1, 0.12), 2.0, (0.0033, 0.012, 0.013), 0.05)
    rng = np.random.default_rng(2)
    alpha, phi = rng.uniform(0, np.pi, 500), rng.uniform(-np.pi, np.pi, 500)
    engine = jax.vmap(lambda e: projected_area_m2(sc, e))(direction(jnp.asarray(alpha), jnp.asarray(phi)))
    np.testing.assert_allclose(an.projected_area(sc.size_m, alpha, phi), engine, rtol=1e-14)
    square = np.asarray(an.projected_area([0.3, 0.1, 0.1], alpha, phi))
    spec = 0.01 * (np.abs(np.cos(alpha)) + 3.0 * np.sin(alpha) * (np.abs(np.sin(phi)) + np.abs(np.cos(phi))))
    np.testing.assert_allclose(square, spec, rtol=1e-14)
    # mean over the sphere (uniform directions): a quarter of the surface
    u = rng.normal(size=(400_000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    mc = np.mean(np.abs(u) @ np.array([0.1 * 0.12, 0.3 * 0.12, 0.3 * 0.1]))
    assert float(an.mean_projected_area(sc.size_m)) == pytest.approx(mc, rel=3e-3)
    assert float(an.ballistic_coefficient(2.2, 0.035, 2.0)) == pytest.approx(0.0385, rel=1e-14)


def test_similar_satellite_scaling():
    size, mass, inertia, dx = np.array([0.1, 0.1, 0.1]), 1.3, np.array([0.002, 0.002, 0.002]), 0.01
    for factor, gamma in ((10.0, 1.0), (4.0, 0.5)):
        big = an.scale_spacecraft_parameters(size, mass, inertia, dx, factor, density_ratio=gamma)
        np.testing.assert_allclose(big.size_m, size * factor, rtol=1e-15)
        assert float(big.mass_kg) == pytest.approx(mass * factor**3 * gamma, rel=1e-15)
        # ballistic coefficient (any common attitude) and m0 of small over large
        sigma_small = an.ballistic_coefficient(2.2, an.projected_area(size, 0.3, 0.2), mass)
        sigma_big = an.ballistic_coefficient(2.2, an.projected_area(big.size_m, 0.3, 0.2), big.mass_kg)
        assert float(sigma_small / sigma_big) == pytest.approx(float(an.ballistic_coefficient_ratio(factor, gamma)))
        m0_small = an.moment_coefficient_m0(dx, 2.2, size[1] * size[2], inertia[1], Q_PA)
        m0_big = an.moment_coefficient_m0(
            big.cp_offset_m, 2.2, big.size_m[1] * big.size_m[2], big.inertia_kg_m2[1], Q_PA
        )
        assert float(m0_small / m0_big) == pytest.approx(float(an.angular_acceleration_ratio(factor, gamma)))
        # the moment ratio of the larger satellite is N² γ times smaller: its boundary Δx̄ is N² γ larger
        ratio_small = an.max_aero_to_max_gravity_ratio(dx, size, 0.0012, inertia[1], 2.2, Q_PA, ORBITAL_RATE)
        ratio_big = an.max_aero_to_max_gravity_ratio(
            big.cp_offset_m, big.size_m, 0.0012 * factor**5 * gamma, big.inertia_kg_m2[1], 2.2, Q_PA, ORBITAL_RATE
        )
        assert float(ratio_small / ratio_big) == pytest.approx(factor**2 * gamma, rel=1e-13)


# --- orbit decay ------------------------------------------------------------------------------


def gost_density_numpy():
    text = resources.files("aerostab.data").joinpath("gost4401_81_density.csv").read_text()
    rows = [r for r in text.splitlines() if r and not r.startswith("#")]
    header = rows[0].split(",")
    data = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    h_km, rho = data[:, header.index("altitude_km")], data[:, header.index("density_kg_m3")]
    return lambda h: np.exp(np.interp(h / 1e3, h_km, np.log(rho)))


SIGMA_3U = 2.2 * float(an.mean_projected_area([0.3, 0.1, 0.1])) / 2.0  # tumbling 3U, 2 kg [m²/kg]


def reference_decay(h0, sigma, density, t_end, t_eval=None, stop_at=None):
    def rhs(t, h):
        return [-sigma * density(h[0]) * np.sqrt(EARTH_MU_M3_S2 * (EARTH_RADIUS_M + h[0]))]

    events = None
    if stop_at is not None:

        def events(t, h):
            return h[0] - stop_at

        events.terminal = True
    return solve_ivp(rhs, (0, t_end), [h0], method="DOP853", rtol=1e-12, atol=1e-6, t_eval=t_eval, events=events)


def test_integrate_decay_against_dop853():
    atmosphere = A.load_table_atmosphere("gost4401-81")
    duration = 400 * 86400.0  # (a tumbling 2 kg 3U re-enters after ≈ 510 days in this atmosphere)
    t, h = an.integrate_decay(486e3, SIGMA_3U, atmosphere, duration, 86400.0)
    reference = reference_decay(486e3, SIGMA_3U, gost_density_numpy(), duration, t_eval=np.asarray(t))
    assert 486e3 - float(h[-1]) > 20e3  # tens of km lost: a real test
    np.testing.assert_allclose(h, reference.y[0], rtol=0, atol=0.05)  # metres; measured 3e-3 m over 85 km of decay
    np.testing.assert_allclose(t[1] - t[0], 86400.0)


def test_integrate_decay_marks_reentry_with_nan():
    atmosphere = ExponentialAtmosphere(jnp.asarray(1e-9), jnp.asarray(150e3), jnp.asarray(25e3), min_altitude_m=80e3)
    t, h = an.integrate_decay(160e3, 0.05, atmosphere, 40 * 86400.0, 3600.0)
    h = np.asarray(h)
    dead = np.isnan(h)
    assert dead.any() and not dead[0] and np.all(dead[np.argmax(dead) :])
    assert np.nanmin(h) >= 100e3


def test_lifetime_against_dop853_event():
    atmosphere = A.load_table_atmosphere("gost4401-81")
    life = float(an.lifetime(330e3, SIGMA_3U, atmosphere, 150e3))
    reference = reference_decay(330e3, SIGMA_3U, gost_density_numpy(), 10 * 365 * 86400.0, stop_at=150e3)
    assert reference.t_events[0].size == 1
    assert life == pytest.approx(reference.t_events[0][0], rel=1e-6)


def test_lifetime_exponential_closed_form_bracket():
    rho0, h0, scale = 3e-11, 300e3, 45e3
    atmosphere = ExponentialAtmosphere(jnp.asarray(rho0), jnp.asarray(h0), jnp.asarray(scale))
    h_end = 200e3
    life = float(an.lifetime(h0, SIGMA_3U, atmosphere, h_end))

    def closed_form(v):  # a ≈ const: t = ∫ e^{(h−h0)/Hs} dh / (σ ρ0 v)
        return scale * (1 - np.exp(-(h0 - h_end) / scale)) / (SIGMA_3U * rho0 * v)

    v_top, v_bottom = (
        np.sqrt(EARTH_MU_M3_S2 * (EARTH_RADIUS_M + h0)),
        np.sqrt(EARTH_MU_M3_S2 * (EARTH_RADIUS_M + h_end)),
    )
    assert closed_form(v_top) < life < closed_form(v_bottom)
    assert life == pytest.approx(closed_form(v_top), rel=(h0 - h_end) / (2 * EARTH_RADIUS_M))
    # and integrate_decay reaches h_end at that time (RK4, 400 steps of ≈ 1.7 h)
    t, h = an.integrate_decay(h0, SIGMA_3U, atmosphere, life, life / 400)
    assert float(t[-1]) == pytest.approx(life, rel=1e-14)
    assert float(h[-1]) == pytest.approx(h_end, abs=0.5)


def test_lifetime_gradient():
    atmosphere = A.load_table_atmosphere("gost4401-81")
    grad = float(jax.grad(lambda s: an.lifetime(330e3, s, atmosphere, 150e3))(SIGMA_3U))
    life = float(an.lifetime(330e3, SIGMA_3U, atmosphere, 150e3))
    assert grad == pytest.approx(-life / SIGMA_3U, rel=1e-12)  # T ∝ 1/σ_x
