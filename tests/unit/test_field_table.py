"""The field tabulated along the orbit against the field model itself, and the B-dot loop run on it.

References: IGRF-14 (``aerostab.environment.geomagnetic``, itself tested against ppigrf) evaluated
along the orbit, and its rate by a JVP; the detumbling loop with IGRF evaluated at every
Runge–Kutta stage (``field_per_stage=True``, no approximation of the field).
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import aerostab as A
from aerostab import components
from aerostab.control import BdotController, Cyclogram, Magnetometer
from aerostab.detumbling import simulate_detumbling
from aerostab.environment import CircularOrbit, Environment, magnetic_field_from_name
from aerostab.environment.field_table import field_table_along_orbit
from aerostab.environment.orbit import magnetic_field_and_rate_components_N
from aerostab.study.kinds.magnetic.runner import field_tabulated

ORBIT = CircularOrbit(400e3, math.radians(51.6), 0.0)
ENVIRONMENT = Environment(ORBIT, magnetic_field=magnetic_field_from_name("igrf", 2026.0))
U0 = 0.3


@eqx.filter_jit
def _model_along_orbit(times):
    rate = ORBIT.orbital_rate(ORBIT.altitude_m)

    def at(t):
        r_hat, radius, v_hat, speed = ORBIT.position_velocity_components_N(ORBIT.altitude_m, U0 + rate * t)
        position, velocity = components.scale(radius, r_hat), components.scale(speed, v_hat)
        b, b_rate = magnetic_field_and_rate_components_N(ENVIRONMENT.magnetic_field, t, position, velocity)
        return jnp.stack(b), jnp.stack(b_rate)

    return jax.vmap(at)(times)


@eqx.filter_jit
def _table_along_orbit(table, times):
    b, rate = jax.vmap(lambda t: jax.jvp(table.components_N_of_time, (t,), (1.0,)))(times)
    return jnp.stack(b, axis=1), jnp.stack(rate, axis=1)


def _relative(a, b):
    return np.linalg.norm(np.asarray(a - b), axis=1) / np.linalg.norm(np.asarray(b), axis=1)


def test_the_table_interpolates_igrf_along_the_orbit_to_its_stated_error():
    # 300 random times and, last, 60 nodes of the 10 s table: one evaluation of the model
    times = jnp.asarray(np.concatenate([np.random.default_rng(1).uniform(0.0, 5400.0, 300), np.arange(60) * 90.0]))
    b_model, rate_model = _model_along_orbit(times)
    errors = {}
    for step in (10.0, 5.0):
        b_table, rate_table = _table_along_orbit(field_table_along_orbit(ENVIRONMENT, 5400.0, step, U0), times)
        errors[step] = (_relative(b_table, b_model), _relative(rate_table, rate_model))
    field_10, rate_10 = (np.max(e[:300]) for e in errors[10.0])
    field_5, rate_5 = (np.max(e[:300]) for e in errors[5.0])
    assert field_10 < 1e-8 and rate_10 < 1e-6  # the module's 2.5e-9 and 3e-7, with margin
    # cubic Hermite: the value's error falls as h⁴ (16× per halving), the rate's as h³ (8×)
    assert 10.0 < field_10 / field_5 < 24.0
    assert 5.0 < rate_10 / rate_5 < 12.0
    assert np.max(errors[10.0][0][300:]) < 1e-14  # at the nodes the table is the model


def test_the_b_dot_loop_on_the_table_follows_the_loop_on_igrf():
    """400 cycles (280 s) from 86 °/s, ideal sensor (no noise or quantisation, so that the comparison is
    smooth): |ω| and α on the table against IGRF at every stage. Allowed: 1e-8 of the change of |ω| the
    coils make (4× the table's relative field error) and 1e-5° in α."""
    model = A.AttitudeModel(
        A.spacecraft_from_preset("samsat-qb50"), ENVIRONMENT, (A.AerodynamicTorque(), A.GravityGradientTorque())
    )
    horizon = 280.0
    y0 = A.initial_state(model, 0.0, (math.radians(50.0), 0.0, math.radians(70.0)), rates_frame="inertial")
    tabulated = field_tabulated(model, horizon, np.asarray(y0)[None, :])
    assert tabulated is not model

    cyclogram, magnetometer, controller = Cyclogram(0.1, 0.05, 0.3, 0.25), Magnetometer(), BdotController(2e4)

    def run(model, per_stage):
        loop = eqx.filter_jit(simulate_detumbling)
        return loop(
            model,
            y0,
            horizon,
            cyclogram=cyclogram,
            magnetometer=magnetometer,
            controller=controller,
            field_per_stage=per_stage,
        )

    reference, table = run(model, True), run(tabulated, False)
    change = abs(float(reference.rate_deg_s[-1] - reference.rate_deg_s[0]))
    assert change > 1.0  # the coils do act
    assert np.max(np.abs(np.asarray(table.rate_deg_s - reference.rate_deg_s))) < 1e-8 * change
    assert np.max(np.abs(np.asarray(table.alpha_deg - reference.alpha_deg))) < 1e-5


def test_no_table_where_lanes_do_not_share_the_orbit():
    decaying = CircularOrbit(400e3, math.radians(51.6), 0.0, decay=True)
    for orbit, u0 in ((decaying, [0.0, 0.0]), (ORBIT, [0.0, 0.1])):
        model = A.AttitudeModel(
            A.spacecraft_from_preset("samsat-qb50"),
            Environment(orbit, magnetic_field=ENVIRONMENT.magnetic_field),
            (A.GravityGradientTorque(),),
        )
        y0 = np.zeros((2, 9))
        y0[:, 8] = u0
        assert field_tabulated(model, 100.0, y0) is model
    with pytest.raises(ValueError, match="decaying orbit"):
        field_table_along_orbit(Environment(decaying, magnetic_field=ENVIRONMENT.magnetic_field), 100.0)
