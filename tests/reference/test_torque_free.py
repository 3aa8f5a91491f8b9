"""Torque-free rigid body (``torques=()``): conservation laws, convergence order against SciPy
DOP853, and the closed-form solution of the axisymmetric top (docs/models.md#equations-of-motion)."""

import equinox as eqx
import numpy as np
import pytest
from independent_reference import SpatialReference, dcm_NB_from_engine, rotation_about, state_from_engine

import aerostab as A
from aerostab.environment import CircularOrbit, Environment

simulate = eqx.filter_jit(A.simulate)

ASYMMETRIC_INERTIA = (0.01, 0.02, 0.025)
AXISYMMETRIC_INERTIA = (0.0033, 0.012, 0.012)  # samsat-qb50: J_x, J_n
CONSERVATION_HORIZON_S = 1.0e4
CONSERVATION_STEP_S = 0.1
ORDER_HORIZON_S = 300.0
ORDER_STEPS_S = (0.8, 0.4, 0.2)

#: inertial body rates [rad/s]: a generic tumble, and a spin near the intermediate axis
#: (J_y = 0.02 lies between 0.01 and 0.025), which flips over periodically.
CASES = {
    "generic": np.deg2rad([3.0, -1.0, 2.0]),
    "intermediate-axis": np.deg2rad([0.05, 5.0, 0.08]),
}


def torque_free_model(inertia):
    spacecraft = A.Spacecraft((0.3, 0.1, 0.1), 2.0, inertia, 0.0)
    return A.AttitudeModel(spacecraft, Environment(CircularOrbit(400e3, corotation=False)), ())


def initial(model, rates_B):
    # a generic attitude: α0 and a plane angle, rates given in inertial space
    return A.initial_state(
        model, 0.7, rates_B, rates_frame="inertial", plane_angle_rad=1.1, argument_of_latitude_rad=0.3
    )


def history(model, y0, horizon_s, step_s):
    result = simulate(model, y0, horizon_s, A.Integrator(step_s=step_s), keep_history=True)
    t = np.asarray(result.history_t_s)
    keep = np.concatenate([[True], np.diff(t) > 0])
    return t[keep], np.asarray(result.history_state)[keep]


@pytest.fixture(scope="module")
def long_runs():
    """One 10⁴ s run per case at the small step (shared by the conservation and order tests)."""
    out = {}
    for name, rates in CASES.items():
        model = torque_free_model(ASYMMETRIC_INERTIA)
        y0 = initial(model, rates)
        out[name] = (model, y0) + history(model, y0, CONSERVATION_HORIZON_S, CONSERVATION_STEP_S)
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_invariants_are_conserved(long_runs, case):
    """½ωᵀJω, |Jω| and the inertial angular momentum C_NB·Jω are constant to 1e-9 over 10⁴ s."""
    _, _, t, y = long_runs[case]
    assert t[-1] == pytest.approx(CONSERVATION_HORIZON_S, abs=1e-9)
    J = np.diag(ASYMMETRIC_INERTIA)
    w = y[:, 4:7]
    energy = 0.5 * np.einsum("ni,ij,nj->n", w, J, w)
    h_B = w @ J
    h_N = np.einsum("nij,nj->ni", dcm_NB_from_engine(y[:, 0:4]), h_B)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-9
    assert np.max(np.abs(np.linalg.norm(h_B, axis=1) / np.linalg.norm(h_B[0]) - 1.0)) < 1e-9
    assert np.max(np.linalg.norm(h_N - h_N[0], axis=1)) / np.linalg.norm(h_N[0]) < 1e-9
    assert np.max(np.abs(np.linalg.norm(y[:, 0:4], axis=1) - 1.0)) < 1e-12
    if case == "intermediate-axis":  # the motion really is the tumbling flip, not a quiet spin
        assert w[:, 1].min() < -0.9 * w[0, 1]


def errors_against_dop853(model, y0, t, y):
    """max |Δω| / |ω0| and max attitude error ‖ΔC_NB‖_F/√2 (≈ angle [rad]) on the step points."""
    sc = model.spacecraft
    reference = SpatialReference(
        size_m=sc.size_m,
        inertia=sc.inertia_kg_m2,
        cp_offset_m=0.0,
        drag_coefficient=2.2,
        altitude_m=400e3,
        inclination_rad=0.0,
        raan_rad=0.0,
        corotation=False,
        aerodynamic=False,
        gravity_gradient=False,
    )
    solution = reference.solve(state_from_engine(y0), ORDER_HORIZON_S, rtol=1e-13, atol=1e-15)
    x_ref = solution.sol(t).T
    rate_error = np.max(np.linalg.norm(y[:, 4:7] - x_ref[:, 9:12], axis=1)) / np.linalg.norm(y0[4:7])
    C = dcm_NB_from_engine(y[:, 0:4])
    attitude_error = np.max(np.linalg.norm(C - x_ref[:, 0:9].reshape(-1, 3, 3), axis=(1, 2))) / np.sqrt(2.0)
    return rate_error, attitude_error


@pytest.mark.parametrize("case", list(CASES))
def test_fourth_order_convergence(long_runs, case):
    """Errors against DOP853 (rtol 1e-13, numpy Euler + rotation-matrix kinematics) fall as h⁴."""
    model, y0 = long_runs[case][:2]
    errors = []
    for step in ORDER_STEPS_S:
        t, y = history(model, y0, ORDER_HORIZON_S, step)
        errors.append(errors_against_dop853(model, y0, t, y))
    errors = np.array(errors)  # [step, (rate, attitude)]
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(errors[-1] > 1e-12), errors  # still well above the reference's own error
    assert np.all((orders > 3.5) & (orders < 4.5)), orders


def test_axisymmetric_closed_form():
    """J_y = J_z = J_n: ω_x constant, ω_y + iω_z turning at ν = (J_x − J_n)/J_n·ω_x, and
    C_NB(t) = R_Ĥ(|H| t/J_n) · C_NB(0) · R_x(ω_x (1 − J_x/J_n) t)."""
    Jx, Jn, _ = AXISYMMETRIC_INERTIA
    model = torque_free_model(AXISYMMETRIC_INERTIA)
    y0 = initial(model, np.deg2rad([6.0, 2.5, -1.5]))
    # 300 s: about 2.5 turns of precession and 5 of spin; the step is small enough that the
    # RK4 error (~1e-10 here) leaves the closed form's 1e-9 check meaningful
    t, y = history(model, y0, ORDER_HORIZON_S, 0.05)
    wx0, wy0, wz0 = np.asarray(y0[4:7])
    # Euler: J_n dω_y/dt = (J_n − J_x) ω_x ω_z, J_n dω_z/dt = −(J_n − J_x) ω_x ω_y
    #   ⇒ d(ω_y + iω_z)/dt = i (J_x − J_n)/J_n ω_x (ω_y + iω_z)
    nu = (Jx - Jn) / Jn * wx0
    transverse = (wy0 + 1j * wz0) * np.exp(1j * nu * t)
    w = y[:, 4:7]
    scale = np.linalg.norm(y0[4:7])
    assert np.max(np.abs(w[:, 0] - wx0)) < 1e-12 * scale
    assert np.max(np.abs(w[:, 1] + 1j * w[:, 2] - transverse)) < 1e-9 * scale

    C0 = dcm_NB_from_engine(y0[0:4])
    h_N = C0 @ (np.diag(AXISYMMETRIC_INERTIA) @ np.array([wx0, wy0, wz0]))
    h = np.linalg.norm(h_N)
    spin = wx0 * (1.0 - Jx / Jn)
    C = dcm_NB_from_engine(y[:, 0:4])
    sample = slice(None, None, 20)  # every second
    expected = np.array(
        [rotation_about(h_N, h * tk / Jn) @ C0 @ rotation_about([1, 0, 0], spin * tk) for tk in t[sample]]
    )
    assert np.max(np.linalg.norm(C[sample] - expected, axis=(1, 2))) / np.sqrt(2.0) < 1e-9
