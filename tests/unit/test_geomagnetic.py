"""Geomagnetic field models (docs/models.md#orbit-and-atmosphere): tilted dipole and IGRF, in the inertial frame N.

Independent references: ppigrf 2.1.0 (``igrf_gc``, its own numpy evaluation of the same
IGRF-14 file), scipy's associated Legendre functions, a numpy closed-form dipole, Meeus's
worked GMST examples, central finite differences, and Maxwell's equations in vacuum
(∇·B = 0 and ∇×B = 0: the Jacobian of B is symmetric and traceless).
"""

import datetime as dt
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import ppigrf
import pytest
from scipy.special import lpmv

from aerostab.environment import geomagnetic as gm

OMEGA_EARTH = 7.292115e-5  # rad/s, the default of aerostab.constants (IERS 2010), written out
A_REF_KM = 6371.2


def rotation_EN(theta):
    """``r_E = R3(θ) r_N`` written out independently of the module."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def spherical_to_cartesian_E(b_r, b_theta, b_phi, colatitude_rad, longitude_rad):
    """ppigrf's (radial, south, east) components → Earth-fixed Cartesian, numpy."""
    st, ct = np.sin(colatitude_rad), np.cos(colatitude_rad)
    sp, cp = np.sin(longitude_rad), np.cos(longitude_rad)
    return np.stack(
        [
            b_r * st * cp + b_theta * ct * cp - b_phi * sp,
            b_r * st * sp + b_theta * ct * sp + b_phi * cp,
            b_r * ct - b_theta * st,
        ]
    )


def sample_points(seed, count):
    """Geocentric points, altitudes 200–1000 km, uniform on the sphere plus eight near the poles."""
    rng = np.random.default_rng(seed)
    radius_km = A_REF_KM + rng.uniform(200.0, 1000.0, count)
    colatitude_deg = np.degrees(np.arccos(rng.uniform(-1.0, 1.0, count)))
    colatitude_deg[:8] = [1e-4, 0.01, 0.1, 1.0, 179.0, 179.9, 179.99, 179.9999]
    longitude_deg = rng.uniform(-180.0, 180.0, count)
    th, ph = np.radians(colatitude_deg), np.radians(longitude_deg)
    r_E = radius_km * 1e3 * np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
    return radius_km, colatitude_deg, longitude_deg, r_E


def ppigrf_B_E_nT(radius_km, colatitude_deg, longitude_deg, date):
    b_r, b_theta, b_phi = (b[0] for b in ppigrf.igrf_gc(radius_km, colatitude_deg, longitude_deg, date))
    return spherical_to_cartesian_E(b_r, b_theta, b_phi, np.radians(colatitude_deg), np.radians(longitude_deg))


POINTS = 64  # every batched evaluation is padded to this size: one compilation per model type


def _pad(rows):
    rows = jnp.asarray(rows)
    return jnp.concatenate([rows, jnp.repeat(rows[-1:], POINTS - rows.shape[0], axis=0)])


@eqx.filter_jit
@eqx.debug.assert_max_traces(max_traces=3)  # IGRF degree 13, IGRF degree 1, dipole
def _field_E_nT(field, t_s, r_E):
    return jnp.stack(field.field_components_E(t_s, (r_E[0], r_E[1], r_E[2]))) / 1e-9


def field_E_nT(field, t_s, r_E):
    """B_E [nT] (3, n) at points r_E (3, n), n ≤ POINTS; fields are arguments (any date, one compile)."""
    return np.asarray(_field_E_nT(field, jnp.asarray(t_s, dtype=float), _pad(np.asarray(r_E).T).T))[:, : r_E.shape[1]]


@eqx.filter_jit
@eqx.debug.assert_max_traces(max_traces=2)  # IGRF degree 13, dipole
def _field_N_many(field, t_s, r_N):
    return jax.vmap(field)(t_s, r_N)


def field_N_many(field, t_s, r_N):
    """B_N [T] (n, 3), vmapped over times t_s (n,) and points r_N (n, 3)."""
    n = len(t_s)
    return np.asarray(_field_N_many(field, _pad(jnp.asarray(t_s, dtype=float)), _pad(r_N)))[:n]


# ---------------------------------------------------------------------------------------------
# time and frames


def test_gmst_known_values():
    """IAU 1982 GMST against J2000.0 and Meeus (1998) examples 12.a and 12.b."""
    assert math.degrees(gm.greenwich_mean_sidereal_angle_rad(dt.datetime(2000, 1, 1, 12))) == pytest.approx(
        280.46061837, abs=1e-9
    )
    # 1987 April 10, 0h UT: 13h10m46.3668s; 19h21m UT: 8h34m57.0896s (Meeus, pp. 88-89)
    cases = [(dt.datetime(1987, 4, 10), (13, 10, 46.3668)), (dt.datetime(1987, 4, 10, 19, 21), (8, 34, 57.0896))]
    for moment, (hours, minutes, seconds) in cases:
        expected_deg = 15.0 * (hours + minutes / 60.0 + seconds / 3600.0)
        got = math.degrees(gm.greenwich_mean_sidereal_angle_rad(moment))
        assert got == pytest.approx(expected_deg, abs=2e-6)  # 0.0001 s of time
    # ω_E (IERS) is the sidereal rate the GMST formula implies, to 2e-7 relative
    day = gm.greenwich_mean_sidereal_angle_rad(dt.datetime(2024, 3, 2)) - gm.greenwich_mean_sidereal_angle_rad(
        dt.datetime(2024, 3, 1)
    )
    assert (day % (2 * math.pi)) + 2 * math.pi == pytest.approx(OMEGA_EARTH * 86400.0, rel=2e-7)


def test_epoch_conversions():
    """Decimal years as ppigrf reads them; dates, ISO strings and aware datetimes as UTC."""
    for year in (1965.0, 2000.5, 2024.99, 2025.0, 2028.37):
        expected = ppigrf.ppigrf.yearfrac_to_datetime(np.array([year]))[0]
        assert abs((gm.decimal_year_to_datetime(year) - expected).total_seconds()) < 1e-3
        assert gm.datetime_to_decimal_year(gm.decimal_year_to_datetime(year)) == pytest.approx(year, abs=1e-12)
    moment = dt.datetime(2026, 7, 1, 3, 4, 5)
    assert gm.epoch_datetime("2026-07-01T03:04:05") == moment
    assert gm.epoch_datetime(moment.replace(tzinfo=dt.timezone(dt.timedelta(hours=2)))) == moment - dt.timedelta(
        hours=2
    )
    assert gm.epoch_datetime(dt.date(2026, 7, 1)) == dt.datetime(2026, 7, 1)
    with pytest.raises(TypeError):
        gm.epoch_datetime([2025])


def test_earth_fixed_frame_turns_at_sidereal_rate_in_N():
    """An equatorial Earth-fixed dipole along E's x axis, seen from N's z axis: B_N ∝ −x̂_E(t),
    so its azimuth traces θ(t) = θ_G0 + ω_E t, starting at the epoch's GMST."""
    epoch = dt.datetime(2025, 3, 20, 9, 30)
    gmst0 = gm.greenwich_mean_sidereal_angle_rad(epoch)
    probe = gm.TiltedDipole(np.array([1e22, 0.0, 0.0]), gmst0, OMEGA_EARTH)
    times = np.array([0.0, 1000.0, 21541.0, 86164.0905, 3.3e6])
    b_N = np.asarray(field_N_many(probe, jnp.asarray(times), jnp.tile(jnp.array([0.0, 0.0, 7.0e6]), (5, 1))))
    for t, b in zip(times, b_N, strict=True):
        theta = gmst0 + OMEGA_EARTH * t
        np.testing.assert_allclose(b / np.linalg.norm(b), [-math.cos(theta), -math.sin(theta), 0.0], atol=1e-13)
    np.testing.assert_allclose(float(probe.earth_rotation_angle_rad(0.0)), gmst0, rtol=0, atol=0)


# ---------------------------------------------------------------------------------------------
# tilted dipole


def dipole_numpy_N(moment_E, gmst0, t, r_N):
    """B_N [T] = R3(θ)ᵀ (μ0/4π)(3 r̂(m·r̂) − m)/r³ at R3(θ) r_N (numpy, written out)."""
    rot = rotation_EN(gmst0 + OMEGA_EARTH * t)
    r_E = rot @ r_N
    r = np.linalg.norm(r_E)
    r_hat = r_E / r
    return rot.T @ (1e-7 * (3.0 * r_hat * (moment_E @ r_hat) - moment_E) / r**3)


def test_dipole_against_numpy_closed_form():
    rng = np.random.default_rng(7)
    epoch = 2025.4
    dipole = gm.TiltedDipole.from_igrf(epoch)
    g, h, _, _ = gm.igrf_coefficients(epoch, 1)
    moment_E = 4 * np.pi * (A_REF_KM * 1e3) ** 3 / (4 * np.pi * 1e-7) * 1e-9 * np.array([g[1, 1], h[1, 1], g[1, 0]])
    np.testing.assert_allclose(np.asarray(dipole.moment_E_Am2), moment_E, rtol=1e-14)
    assert 7.5e22 < np.linalg.norm(moment_E) < 7.9e22  # the Earth's dipole moment, A·m²
    r_N = rng.normal(size=(40, 3))
    r_N *= rng.uniform(6571e3, 7371e3, (40, 1)) / np.linalg.norm(r_N, axis=1, keepdims=True)
    times = rng.uniform(0.0, 3e6, 40)
    got = np.asarray(field_N_many(dipole, jnp.asarray(times), jnp.asarray(r_N)))
    gmst0 = gm.greenwich_mean_sidereal_angle_rad(epoch)
    expected = np.stack([dipole_numpy_N(moment_E, gmst0, t, r) for t, r in zip(times, r_N, strict=True)])
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-20)


def test_dipole_surface_magnitudes_and_northward_equator():
    """|B| on r = a: B0 ≈ 30 μT on the magnetic equator, 2 B0 ≈ 60 μT at the magnetic poles;
    at the geographic equator the field points north (+z)."""
    dipole = gm.TiltedDipole.from_igrf(2025.0)
    a = A_REF_KM * 1e3
    axis_E = np.asarray(dipole.moment_E_Am2) / np.linalg.norm(dipole.moment_E_Am2)
    equatorial = np.cross(axis_E, [0.0, 0.0, 1.0])
    equatorial /= np.linalg.norm(equatorial)
    points = jnp.asarray(a * np.stack([equatorial, axis_E, -axis_E]).T)
    b = np.linalg.norm(np.asarray(field_E_nT(dipole, 0.0, points)), axis=0) * 1e-3  # μT
    assert 29.0 < b[0] < 31.0 and b[1:] == pytest.approx(2 * b[0], rel=1e-12)
    longitudes = np.radians(np.arange(0.0, 360.0, 30.0))
    equator = a * np.stack([np.cos(longitudes), np.sin(longitudes), 0 * longitudes])
    assert np.all(np.asarray(field_E_nT(dipole, 0.0, jnp.asarray(equator)))[2] > 25e3)  # nT, northward
    # user-given pole: same field as the IGRF dipole when given its moment and pole
    colatitude, longitude = np.arccos(-axis_E[2]), np.arctan2(-axis_E[1], -axis_E[0])
    same = gm.TiltedDipole.from_pole(2025.0, float(np.linalg.norm(dipole.moment_E_Am2)), colatitude, longitude)
    np.testing.assert_allclose(np.asarray(same.moment_E_Am2), np.asarray(dipole.moment_E_Am2), rtol=1e-12)
    assert math.degrees(colatitude) == pytest.approx(9.2, abs=0.3)  # north geomagnetic pole ≈ 80.8° N
    with pytest.raises(ValueError, match="positive"):
        gm.TiltedDipole.from_pole(2025.0, -1.0, 0.1, 0.2)


def test_dipole_is_degree_one_igrf():
    for epoch in (1970.3, 2025.0, 2029.5):
        _, _, _, r_E = sample_points(3, 20)
        dipole = field_E_nT(gm.TiltedDipole.from_igrf(epoch), 0.0, jnp.asarray(r_E))
        degree_one = field_E_nT(gm.IGRF(epoch, max_degree=1), 0.0, jnp.asarray(r_E))
        np.testing.assert_allclose(np.asarray(degree_one), np.asarray(dipole), rtol=1e-12, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# IGRF


def test_schmidt_legendre_against_scipy():
    """P_n^m Schmidt = sqrt((2 − δ_m0)(n−m)!/(n+m)!) (−1)^m lpmv(m, n, u) (scipy has the Condon–Shortley phase)."""
    u = np.array([-1.0, -0.999999, -0.7, 0.0, 0.31, 0.9999, 1.0])
    step = 1e-6
    inner = u[1:-1]
    q_all, dq_all = (
        np.asarray(a) for a in gm.schmidt_legendre_factored(np.concatenate([u, inner + step, inner - step]), 13)
    )
    q, dq = q_all[: u.size], dq_all[: u.size]
    qp, qm = q_all[u.size : u.size + inner.size], q_all[u.size + inner.size :]
    sin_theta = np.sqrt(1.0 - u**2)
    for n in range(14):
        for m in range(n + 1):
            norm = math.sqrt((2.0 - (m == 0)) * math.factorial(n - m) / math.factorial(n + m))
            expected = norm * (-1) ** m * lpmv(m, n, u)
            np.testing.assert_allclose(sin_theta**m * q[:, n, m], expected, rtol=1e-11, atol=1e-14)
    # dQ/du against central differences of Q
    np.testing.assert_allclose(dq[1:-1], (qp - qm) / (2 * step), rtol=1e-7, atol=1e-7)


DATES = [
    dt.datetime(1965, 8, 3, 17, 0),  # degree 10 era (DGRF)
    dt.datetime(2003, 2, 11, 4, 30),
    dt.datetime(2019, 12, 31, 23, 0),
    dt.datetime(2025, 1, 1),  # an epoch of the file itself
    dt.datetime(2026, 6, 21, 12, 0),  # predictive (secular variation) era
    dt.datetime(2029, 11, 5, 8, 15),
]


def test_igrf_matches_ppigrf():
    """B_E against ppigrf.igrf_gc at 60 points (200–1000 km, all latitudes including within
    1e-4° of both poles, all longitudes) for six dates 1965–2029: max |ΔB| ≈ 7e-11 nT
    (measured; round-off only), required < 1 nT."""
    radius_km, colatitude_deg, longitude_deg, r_E = sample_points(11, 60)
    worst = 0.0
    for date in DATES:
        field = gm.IGRF(date)
        got = np.asarray(field_E_nT(field, 0.0, jnp.asarray(r_E)))
        expected = ppigrf_B_E_nT(radius_km, colatitude_deg, longitude_deg, date)
        assert np.all(np.abs(expected) < 6e4) and np.max(np.linalg.norm(expected, axis=0)) > 3e4
        worst = max(worst, float(np.max(np.abs(got - expected))))
    assert worst < 1.0, f"max |ΔB| = {worst} nT"
    assert worst < 1e-6  # what it is in fact: the same formulas, summed in another order


def test_igrf_secular_variation_over_a_run():
    """A field built at the epoch, evaluated t seconds later, equals ppigrf at epoch + t
    (same 5-year interval); and the field does change over that time (the test can fail)."""
    radius_km, colatitude_deg, longitude_deg, r_E = sample_points(5, 50)
    epoch = dt.datetime(2026, 2, 1)
    later = dt.timedelta(days=400, hours=5)
    field = gm.IGRF(epoch)
    got = np.asarray(field_E_nT(field, later.total_seconds(), jnp.asarray(r_E)))
    expected = ppigrf_B_E_nT(radius_km, colatitude_deg, longitude_deg, epoch + later)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    at_epoch = np.asarray(field_E_nT(field, 0.0, jnp.asarray(r_E)))
    assert np.max(np.abs(at_epoch - expected)) > 50.0  # nT of secular change in 13 months


def test_igrf_in_inertial_frame():
    """B_N(t, r_N) = R3(θ)ᵀ B_E^ppigrf(epoch + t, R3(θ) r_N), θ = GMST(epoch) + ω_E t."""
    radius_km, colatitude_deg, longitude_deg, r_E = sample_points(9, 50)
    epoch = dt.datetime(2025, 10, 9, 6, 0)
    field = gm.magnetic_field_from_name("igrf", epoch)
    gmst0 = gm.greenwich_mean_sidereal_angle_rad(epoch)
    times = np.linspace(0.0, 2.0e5, 50)
    rotations = [rotation_EN(gmst0 + OMEGA_EARTH * t) for t in times]
    r_N = np.stack([rot.T @ r for rot, r in zip(rotations, r_E.T, strict=True)])
    got = field_N_many(field, times, r_N) / 1e-9
    dates = [epoch + dt.timedelta(seconds=t) for t in times]
    all_pairs = ppigrf.igrf_gc(radius_km, colatitude_deg, longitude_deg, dates)  # (dates, points)
    b_r, b_theta, b_phi = (np.diagonal(b) for b in all_pairs)
    b_E = spherical_to_cartesian_E(b_r, b_theta, b_phi, np.radians(colatitude_deg), np.radians(longitude_deg))
    expected = np.stack([rot.T @ b for rot, b in zip(rotations, b_E.T, strict=True)])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)


# ---------------------------------------------------------------------------------------------
# autodiff, vmap, compile once


@eqx.filter_jit
def jacobians(field, t_s, r_N):
    """Per point (vmapped): ∂B_N/∂r_N (3, 3) [T/m] and ∂B_N/∂t (3,) [T/s] by forward mode, and
    the reverse-mode gradient of |B|² w.r.t. r_N (3,) [T²/m]."""
    jac_t, jac_r = jax.vmap(jax.jacfwd(field, argnums=(0, 1)))(t_s, r_N)
    grad = jax.vmap(jax.grad(lambda t, r: jnp.sum(field(t, r) ** 2), argnums=1))(t_s, r_N)
    return jac_r, jac_t, grad


def test_gradients_finite_at_poles_and_match_finite_differences():
    """Forward-mode Jacobians against central differences (h = 2 m, 2 s), reverse mode against
    forward mode, and Maxwell (symmetric, traceless Jacobian), on the rotation axis exactly and
    near it (the pole-safe formulation: no NaN, no loss of accuracy)."""
    field = gm.IGRF(2024.6)
    r = 6371e3 + 500e3
    r_N = jnp.array(
        [
            [0.0, 0.0, r],
            [0.0, 0.0, -r],
            [1e-3, -2e-3, r],  # a few mm off the axis
            [r * math.sin(1e-5), 0.0, r * math.cos(1e-5)],
            [4.1e6, -3.0e6, 4.2e6],
        ]
    )
    times = jnp.array([0.0, 10.0, 1e5, 2e6, 3e7])
    jac_r, jac_t, grad = (np.asarray(a) for a in jacobians(field, times, r_N))
    assert np.all(np.isfinite(jac_r)) and np.all(np.isfinite(jac_t)) and np.all(np.isfinite(grad))
    b = field_N_many(field, times, r_N)
    np.testing.assert_allclose(grad, 2 * np.einsum("nij,ni->nj", jac_r, b), rtol=1e-10, atol=0)
    # central differences, all in one batch: per point ±h_r along x, y, z, then ±h_t in time
    h_r, h_t = 2.0, 2.0
    offsets_r = np.concatenate([np.eye(3) * h_r, -np.eye(3) * h_r, np.zeros((2, 3))])
    offsets_t = np.array([0.0] * 6 + [h_t, -h_t])
    points = np.asarray(r_N)[:, None, :] + offsets_r
    stamps = np.asarray(times)[:, None] + offsets_t
    b_fd = field_N_many(field, stamps.ravel(), points.reshape(-1, 3)).reshape(5, 8, 3)
    for i in range(r_N.shape[0]):
        fd_r = (b_fd[i, :3] - b_fd[i, 3:6]).T / (2 * h_r)
        scale = np.abs(jac_r[i]).max()
        np.testing.assert_allclose(jac_r[i], fd_r, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(jac_r[i], jac_r[i].T, rtol=0, atol=1e-12 * scale)  # ∇×B = 0
        assert abs(np.trace(jac_r[i])) < 1e-12 * scale  # ∇·B = 0
        scale_t = np.abs(jac_t[i]).max()
        np.testing.assert_allclose(jac_t[i], (b_fd[i, 6] - b_fd[i, 7]) / (2 * h_t), rtol=0, atol=1e-6 * scale_t)


def test_one_trace_for_all_dates_and_values():
    """Fields of any date (degree 13) reuse one compiled evaluation (compile once)."""
    r_N = sample_points(1, 16)[3].T
    field_N_many(gm.IGRF(1990.2), np.zeros(16), r_N)
    traces = eqx.debug.get_num_traces(_field_N_many)
    for epoch in (2010.7, dt.date(2027, 1, 5), "2029-12-31T23:59:59"):
        b = field_N_many(gm.IGRF(epoch), np.linspace(0.0, 1e4, 16), r_N)
        assert b.shape == (16, 3) and np.all(np.isfinite(b))
    assert eqx.debug.get_num_traces(_field_N_many) == traces


def test_factory_and_errors():
    assert isinstance(gm.magnetic_field_from_name("dipole", 2025.0), gm.TiltedDipole)
    igrf = gm.magnetic_field_from_name("igrf", "2025-06-01T00:00:00", max_degree=8)
    assert isinstance(igrf, gm.IGRF) and igrf.max_degree == 8 and igrf.epoch_utc == "2025-06-01T00:00:00"
    with pytest.raises(ValueError, match="allowed: dipole, igrf"):
        gm.magnetic_field_from_name("wmm", 2025.0)
    with pytest.raises(ValueError, match="outside the coefficient range"):
        gm.IGRF(2031.0)
    with pytest.raises(ValueError, match="outside the coefficient range"):
        gm.TiltedDipole.from_igrf(1899.5)
    with pytest.raises(ValueError, match="max_degree"):
        gm.IGRF(2025.0, max_degree=14)
    with pytest.raises(ValueError, match="shape"):
        gm.TiltedDipole(np.zeros(2))
