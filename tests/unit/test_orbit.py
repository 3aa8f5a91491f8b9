"""Circular orbit and orbital frame (docs/models.md#orbit-and-atmosphere; frames in the docstring of
environment/orbit.py)."""

import jax
import numpy as np
import pytest

from aerostab.environment import CircularOrbit, Environment, sample_environment

MU, RE, WE = 3.986004418e14, 6371.0e3, 7.292115e-5  # docs/models.md values, written out


def orbits():
    for corotation in (False, True):
        yield CircularOrbit(330e3, np.deg2rad(51.6), 0.4, corotation=corotation)
    yield CircularOrbit(500e3, np.deg2rad(97.4), -2.0, corotation=True)  # retrograde, sun-synchronous-like


def test_rate_and_speed_formulas():
    orbit = CircularOrbit(330e3)
    for h in (200e3, 330e3, 800e3):
        radius = RE + h
        assert float(orbit.orbital_rate(h)) == pytest.approx(np.sqrt(MU / radius**3), rel=1e-15)
        assert float(orbit.speed(h)) == pytest.approx(np.sqrt(MU / radius), rel=1e-15)
        assert float(orbit.speed(h)) == pytest.approx(float(orbit.orbital_rate(h)) * radius, rel=1e-14)
    # a 330 km orbit takes about 91 minutes
    assert 2 * np.pi / float(orbit.orbital_rate(330e3)) == pytest.approx(5470.0, abs=20.0)


@pytest.mark.parametrize("orbit", list(orbits()), ids=["i51.6", "i51.6-corot", "i97.4-corot"])
def test_position_velocity_geometry(orbit):
    inc, raan = float(orbit.inclination_rad), float(orbit.raan_rad)
    normal = np.array([np.sin(inc) * np.sin(raan), -np.sin(inc) * np.cos(raan), np.cos(inc)])
    node = np.array([np.cos(raan), np.sin(raan), 0.0])
    h = float(orbit.altitude_m)
    for u in np.linspace(0.0, 2 * np.pi, 7):
        r, v = (np.asarray(a) for a in orbit.position_velocity_N(h, u))
        assert np.linalg.norm(r) == pytest.approx(RE + h, rel=1e-15)
        assert np.linalg.norm(v) == pytest.approx(np.sqrt(MU / (RE + h)), rel=1e-15)
        assert abs(r @ v) < 1e-9 * np.linalg.norm(r) * np.linalg.norm(v)
        np.testing.assert_allclose(np.cross(r, v) / np.linalg.norm(np.cross(r, v)), normal, atol=1e-15)
    r0, v0 = (np.asarray(a) for a in orbit.position_velocity_N(h, 0.0))
    np.testing.assert_allclose(r0 / np.linalg.norm(r0), node, atol=1e-15)  # u = 0 at the ascending node
    assert v0[2] > 0
    assert np.degrees(np.arccos(normal[2])) == pytest.approx(np.degrees(inc))


@pytest.mark.parametrize("orbit", list(orbits()), ids=["i51.6", "i51.6-corot", "i97.4-corot"])
def test_orbital_frame(orbit):
    h = float(orbit.altitude_m)
    for u in (0.0, 1.0, 2.5, 4.0):
        C = np.asarray(orbit.dcm_NO(h, u))
        np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-15)
        assert np.linalg.det(C) == pytest.approx(1.0, abs=1e-15)
        r, v = (np.asarray(a) for a in orbit.position_velocity_N(h, u))
        v_rel = v - np.cross([0.0, 0.0, WE], r) if orbit.corotation else v
        np.testing.assert_allclose(C[:, 0], v_rel / np.linalg.norm(v_rel), atol=1e-15)  # axis 1: relative velocity
        np.testing.assert_allclose(C[:, 1], r / np.linalg.norm(r), atol=1e-15)  # axis 2: zenith
        np.testing.assert_allclose(np.asarray(orbit.relative_velocity_N(r, v)), v_rel, rtol=1e-15, atol=1e-9)
        assert abs(v_rel @ r) < 1e-12 * np.linalg.norm(v_rel) * np.linalg.norm(r)  # still normal to r


@pytest.mark.parametrize("orbit", list(orbits()), ids=["i51.6", "i51.6-corot", "i97.4-corot"])
def test_orbital_frame_rate_against_finite_difference(orbit):
    """[ω×] = (dC_NO/dt) C_NOᵀ with dC/dt = (dC/du)·ω_orb, dC/du by central differences."""
    h = float(orbit.altitude_m)
    n = float(orbit.orbital_rate(h))
    for u in (0.3, 2.0, 5.0):
        du = 1e-5
        dC = (np.asarray(orbit.dcm_NO(h, u + du)) - np.asarray(orbit.dcm_NO(h, u - du))) / (2 * du) * n
        W = dC @ np.asarray(orbit.dcm_NO(h, u)).T
        fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        omega = np.asarray(orbit.orbital_frame_rate_N(h, u))
        np.testing.assert_allclose(omega, fd, rtol=0, atol=1e-9 * n)
        r, v = (np.asarray(a) for a in orbit.position_velocity_N(h, u))
        normal = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
        if not orbit.corotation:  # the frame turns uniformly about the orbit normal
            np.testing.assert_allclose(omega, n * normal, atol=1e-15)
        else:  # co-rotation tilts the flow axis by ~ω_E r/V ≈ 0.06 rad, which wobbles the frame
            assert 0 < np.linalg.norm(omega - n * normal) < 0.1 * n


def test_environment_sample_flow_and_pressure():
    orbit = CircularOrbit(330e3, np.deg2rad(51.6), 0.4, corotation=True)
    env = Environment(orbit)
    dcm_BN = np.asarray(jax.numpy.eye(3))
    sample = sample_environment(env, dcm_BN, 330e3, 1.2)
    r, v = (np.asarray(a) for a in orbit.position_velocity_N(330e3, 1.2))
    v_rel = v - np.cross([0.0, 0.0, WE], r)
    np.testing.assert_allclose(sample.flow_direction_B, v_rel / np.linalg.norm(v_rel), atol=1e-15)
    rho = float(env.atmosphere.density(330e3))
    assert float(sample.dynamic_pressure_Pa) == pytest.approx(0.5 * rho * (v_rel @ v_rel), rel=1e-14)
    assert float(sample.speed_rel_m_s) == pytest.approx(np.linalg.norm(v_rel), rel=1e-15)
    # co-rotation slows the flow at 51.6° by up to ω_E·r ≈ 0.5 km/s
    assert 0 < np.linalg.norm(v) - np.linalg.norm(v_rel) < WE * (RE + 330e3)
