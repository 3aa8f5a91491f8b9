"""Hysteresis rods (docs/models.md#torques) against independent references.

- loop area = dissipated energy: the closed forms of ``cycle_energy_J`` against a SciPy quadrature
  of the two branches (written here in numpy, the demagnetised one by ``brentq``), and against the
  work ``−∮ m·dB`` of a prescribed field cycle and ``V∮H dB_rod`` along the same cycle;
- the parallelogram's area ``4 μ B_r H0 V`` (derived in ``HysteresisRod.cycle_energy_J``) and the
  smoothing error ``(π²/24)(ε/Ḃ_max)²`` (derived in the module docstring);
- a body spinning in a constant inertial field: mean power ``M·ω`` = −loop energy × cycles/s,
  and a SciPy DOP853 spin-down whose kinetic-energy loss is the loop energy per turn;
- saturation, the hard-sign limit, jit/vmap, gradients against central finite differences.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, optimize

from aerostab.torques.hysteresis import (
    CUBESAT_ROD_VOLUME_M3,
    DEFAULT_SIGN_SMOOTHING_T_S,
    ROD_LOOPS,
    FlatleyHenrettyRod,
    HysteresisRod,
    HysteresisRods,
    prolate_spheroid_demagnetising_factor,
)

MU0 = 1.2566e-6  # the paper's μ0, written out: the references do not read the library's constant
B0 = 3.0e-5  # [T] a LEO field magnitude
PERIOD = 600.0  # [s] one field cycle (a slow 0.6 °/s tumble: Ḃ_max ≈ 3e-7 T/s)
APPARENT, BULK = ROD_LOOPS["hymu80_apparent"], ROD_LOOPS["hymu80_bulk"]
# demagnetising factor of a 95:1 prolate spheroid, from Osborn's integral by quadrature (test_demagnetising_factor)
N95 = 4.7066567892924984e-4

rng = np.random.default_rng(7)


# ---- numpy references of the loops ---------------------------------------------------------------------


def parallelogram_np(H, s, mu, Br, Hc, Bs=None):
    """The paper's loop: B = (μ B_r/H_c)(H − H_c s), tanh-limited at B_s."""
    linear = mu * Br / Hc * (H - Hc * s)
    return linear if Bs is None else Bs * np.tanh(linear / Bs)


def arctan_np(H_ext, s, Br, Hc, Bs, N=0.0):
    """Flatley–Henretty's loop; with N the internal field solves H_ext = H_in + N B(H_in)/μ0 (brentq)."""
    k = np.tan(np.pi * Br / (2 * Bs)) / Hc

    def B(H_in):
        return 2 * Bs / np.pi * np.arctan(k * (H_in - Hc * s))

    if N == 0.0:
        return B(H_ext)
    span = N * Bs / MU0 + 1.0
    H_in = optimize.brentq(lambda h: h + N * B(h) / MU0 - H_ext, H_ext - span, H_ext + span, xtol=1e-13, rtol=1e-15)
    return B(H_in)


def make_cases(axis=(1.0, 0.0, 0.0), **kwargs):
    """name → (rod, numpy branch B(H, s), volume × count)."""
    a = APPARENT
    return {
        "paper_unsaturated_mu2": (
            HysteresisRod(axis, relative_permeability=2.0, saturation_T=None, count=3, **kwargs),
            lambda H, s: parallelogram_np(H, s, 2.0, a.remanence_T, a.coercive_force_A_m),
            3 * CUBESAT_ROD_VOLUME_M3,
        ),
        "paper_saturated": (
            HysteresisRod.from_loop(a, axis, **kwargs),
            lambda H, s: parallelogram_np(H, s, 1.0, a.remanence_T, a.coercive_force_A_m, a.saturation_T),
            CUBESAT_ROD_VOLUME_M3,
        ),
        "flatley_henretty": (
            FlatleyHenrettyRod.from_loop(a, axis, **kwargs),
            lambda H, s: arctan_np(H, s, a.remanence_T, a.coercive_force_A_m, a.saturation_T),
            CUBESAT_ROD_VOLUME_M3,
        ),
        "flatley_henretty_bulk_demag": (
            FlatleyHenrettyRod.from_loop(BULK, axis, demagnetising_factor=N95, **kwargs),
            lambda H, s: arctan_np(H, s, BULK.remanence_T, BULK.coercive_force_A_m, BULK.saturation_T, N95),
            CUBESAT_ROD_VOLUME_M3,
        ),
    }


CASE_NAMES = list(make_cases())


def cycle_work(rod, amplitude_T, direction, n_points):
    """−∮ m·dB and V∮H dB_rod over one period of B(t) = amplitude cos(ωt)·direction (periodic trapezoid)."""
    work, loop = _cycle_work(rod, amplitude_T, jnp.asarray(direction, dtype=float), n_points)
    return float(work), float(loop)


@eqx.filter_jit
def _cycle_work(rod, amplitude_T, direction, n_points):
    omega = 2 * np.pi / PERIOD
    t = jnp.arange(n_points) * (PERIOD / n_points)

    def field(t):
        return amplitude_T * jnp.cos(omega * t) * direction, -amplitude_T * omega * jnp.sin(omega * t) * direction

    field_B, rate_B = jax.vmap(field, out_axes=1)(t)
    work = -jnp.sum(rod.dipole_B(field_B, rate_B) * rate_B) * (PERIOD / n_points)

    def induction(t):
        return rod.induction_T(*field(t))

    _, induction_rate = jax.vmap(lambda t: jax.jvp(induction, (t,), (jnp.ones(()),)))(t)
    field_strength = rod.field_strength_A_m(field_B)
    loop = rod.count * rod.volume_m3 * jnp.sum(field_strength * induction_rate) * (PERIOD / n_points)
    return work, loop


# ---- loop area = dissipated energy ---------------------------------------------------------------------


@pytest.mark.parametrize("name", CASE_NAMES)
@pytest.mark.parametrize("amplitude", [1.0e-5, 3.0e-5, 6.0e-5])
def test_cycle_energy_is_loop_area_by_quadrature(name, amplitude):
    rod, branch, volume = make_cases()[name]
    H0 = amplitude / MU0
    area, _ = integrate.quad(lambda H: branch(H, -1.0) - branch(H, 1.0), -H0, H0, epsabs=0.0, epsrel=1e-12, limit=200)
    assert area > 0
    assert float(rod.cycle_energy_J(amplitude)) == pytest.approx(volume * area, rel=1e-9)


def test_parallelogram_area_closed_form():
    """Without saturation the hard-sign loop is a parallelogram: vertical sides of height 2aH_c at H = ±H0
    (a = μB_r/H_c), so area = 2aH_c·2H0 = 4μB_rH0 per unit volume — independent of H_c."""
    for mu, count, amplitude in [(1.0, 1, 3e-5), (2.0, 3, 1e-5), (0.5, 2, 5e-5)]:
        rod = HysteresisRod([0, 0, 1], relative_permeability=mu, saturation_T=None, count=count)
        expected = 4 * mu * APPARENT.remanence_T * (amplitude / MU0) * count * CUBESAT_ROD_VOLUME_M3
        assert float(rod.cycle_energy_J(amplitude)) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("name", CASE_NAMES)
def test_work_of_the_field_over_a_cycle_is_the_loop_energy(name):
    """Rod along an oblique axis n, field cycling along u: only B·n matters, and −∮m·dB = V∮H dB_rod = loop energy."""
    axis = np.array([0.6, 0.8, 0.0])
    direction = np.array([1.0, 0.5, -0.3]) / np.linalg.norm([1.0, 0.5, -0.3])
    rod, _, _ = make_cases(axis)[name]
    amplitude_along = B0 * float(axis @ direction)
    work, loop = cycle_work(rod, B0, direction, 2**14)  # dt = 37 ms resolves the ~0.3 s switch of ε = 1e-9 T/s
    expected = float(rod.cycle_energy_J(amplitude_along))
    assert work == pytest.approx(loop, rel=1e-9)
    # the smoothed sign lowers the area by (π²/24)(ε/Ḃ_max)² ≈ 5e-6 here
    assert work < expected
    assert work == pytest.approx(expected, rel=2e-5)


def test_smoothing_error_of_the_loop_area():
    """(E_hard − E_ε)/E_hard → (π²/24)(ε/(B0ω))² for the parallelogram (module docstring), and → 0 as ε → 0."""
    omega = 2 * np.pi / PERIOD
    relative_errors = []
    for eps in [1e-8, 3e-9, 1e-9]:
        rod = HysteresisRod([1, 0, 0], saturation_T=None, sign_smoothing_T_s=eps)
        work, _ = cycle_work(rod, B0, [1.0, 0.0, 0.0], 2**14)
        hard = float(rod.cycle_energy_J(B0))
        relative_error = (hard - work) / hard
        predicted = math.pi**2 / 24 * (eps / (B0 * omega)) ** 2
        assert relative_error == pytest.approx(predicted, rel=2e-3)
        relative_errors.append(relative_error)
    assert np.all(np.diff(relative_errors) < 0)


# ---- a spinning body -----------------------------------------------------------------------------------


def spinning_field(t, rate, field_N):
    """Body spinning at `rate` about z_B in a constant inertial field: B_B = R_z(−ωt) B_N, dB_B/dt = −ω × B_B."""
    c, s = jnp.cos(rate * t), jnp.sin(rate * t)
    field_B = jnp.stack([c * field_N[0] + s * field_N[1], -s * field_N[0] + c * field_N[1], field_N[2] + 0.0 * t])
    omega_B = jnp.array([0.0, 0.0, rate])
    return field_B, -jnp.cross(omega_B, field_B, axisa=0, axisb=0, axisc=0)


@eqx.filter_jit
def _spin_power(rods, rate, field_N, n_points):
    """Power M·ω over one turn, and the largest gap between dB_B/dt = −ω × B_B and d/dt B_B(t) (jvp)."""
    t = jnp.arange(n_points) * (2 * jnp.pi / rate / n_points)
    field_B, rate_B = spinning_field(t, rate, field_N)
    _, derivative = jax.jvp(lambda t: spinning_field(t, rate, field_N)[0], (t,), (jnp.ones_like(t),))
    return rate * rods.torque_B(field_B, rate_B)[2], jnp.max(jnp.abs(rate_B - derivative))


@pytest.mark.parametrize("model", ["paper", "flatley_henretty"])
def test_mean_power_of_a_spinning_body_is_minus_loop_energy_rate(model):
    rate, field_N = 0.1, jnp.array([B0, 0.0, 2.0e-5])
    cls = HysteresisRod if model == "paper" else FlatleyHenrettyRod
    rods = HysteresisRods.along_axes(cls.from_loop(APPARENT, [1, 0, 0]), np.eye(3), rods_per_axis=2)
    power, rate_gap = _spin_power(rods, rate, field_N, 2**14)
    assert float(rate_gap) < 1e-20  # the body-frame rate is the time derivative of B_B(t)
    mean_power = float(jnp.mean(power))  # periodic trapezoid over one turn
    # rods x and y see B_τ = B0 cos ωt, −B0 sin ωt — one loop per turn each; rod z sees a constant field, no loss
    loss_per_turn = float(rods.cycle_energy_J(jnp.array([B0, B0, 0.0])))
    assert loss_per_turn == pytest.approx(2 * float(rods.rods[0].cycle_energy_J(B0)), rel=1e-14)
    assert mean_power < 0
    # smoothing error (π²/24)(ε/(B0ω))² ≈ 4e-8
    assert mean_power == pytest.approx(-loss_per_turn / (2 * np.pi / rate), rel=1e-6)


def test_spin_down_by_dop853_loses_the_loop_energy_per_turn():
    """Free spin about z_B (B_N in the x–y plane, so the rods' torque is along z): integrate dω/dθ = M_z/(Jω)
    with SciPy's DOP853 over N turns; ½J(ω0² − ω_N²) = N × (x and y rods' loop energies)."""
    inertia, rate0, turns = 2.0e-3, 0.1, 10
    rods = HysteresisRods.along_axes(FlatleyHenrettyRod.from_loop(APPARENT, [1, 0, 0]), np.eye(3)[:2])
    field_N = jnp.array([B0, 0.0, 0.0])

    @jax.jit
    def torque_z(theta, rate):
        field_B, rate_B = spinning_field(theta / rate, rate, field_N)  # B_B depends on the angle θ only
        return rods.torque_B(field_B, rate_B)[2]

    def rhs(theta, y):
        return [float(torque_z(theta, y[0])) / (inertia * y[0])]

    solution = integrate.solve_ivp(
        rhs, (0.0, 2 * np.pi * turns), [rate0], method="DOP853", rtol=1e-11, atol=1e-16, max_step=0.2
    )
    assert solution.success
    rate_end = solution.y[0, -1]
    energy_lost = 0.5 * inertia * (rate0**2 - rate_end**2)
    expected = turns * float(rods.cycle_energy_J(jnp.array([B0, B0])))
    assert rate_end < rate0
    assert energy_lost == pytest.approx(expected, rel=1e-6)


# ---- saturation and the hard-sign limit ----------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper_saturated", "flatley_henretty", "flatley_henretty_bulk_demag"])
def test_rod_induction_never_exceeds_saturation(name):
    rod, _, _ = make_cases()[name]
    saturation = float(rod.saturation_T)
    fields = rng.normal(size=(3, 2000)) * np.logspace(-7, -1, 2000)  # up to 0.1 T: far past saturation
    rates = rng.normal(size=(3, 2000)) * 1e-6
    induction = np.asarray(rod.induction_T(jnp.asarray(fields), jnp.asarray(rates)))
    assert np.all(np.abs(induction) <= saturation * (1 + 1e-14))
    assert np.max(np.abs(induction)) > 0.999 * saturation
    dipole = np.asarray(rod.dipole_B(jnp.asarray(fields), jnp.asarray(rates)))
    assert np.all(np.linalg.norm(dipole, axis=0) <= CUBESAT_ROD_VOLUME_M3 * saturation / MU0 * (1 + 1e-14))


@pytest.mark.parametrize("name", CASE_NAMES)
def test_smoothed_sign_is_the_hard_model_away_from_reversals(name):
    rod, branch, volume = make_cases([0.0, 0.6, 0.8])[name]
    axis = np.array([0.0, 0.6, 0.8])
    fields = rng.normal(size=(3, 200)) * 3e-5
    rates = rng.normal(size=(3, 200)) * 1e-6
    rates_along = axis @ rates
    keep = np.abs(rates_along) > 40 * DEFAULT_SIGN_SMOOTHING_T_S  # tanh(40) = 1 to round-off
    got = np.asarray(rod.dipole_B(jnp.asarray(fields), jnp.asarray(rates)))[:, keep]
    hard = np.array([branch(H, s) for H, s in zip(axis @ fields / MU0, np.sign(rates_along), strict=True)])[keep]
    np.testing.assert_allclose(got, volume * hard / MU0 * axis[:, None], rtol=1e-11, atol=1e-18)


def test_paper_formula_literally():
    """m = (μVB_r/(μ0H_c))(B_τ/μ0 − H_c sign Ḃ_τ) n (the paper's formula) for the unsaturated rod, hard-sign limit."""
    mu, volume, Br, Hc = 3.0, 2.0e-7, 0.01, 5.0
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    rod = HysteresisRod(axis * 7.0, volume, mu, Br, Hc, saturation_T=None)  # the axis is normalised
    for _ in range(50):
        field, rate = rng.normal(size=3) * 3e-5, rng.normal(size=3) * 1e-6
        if abs(rate @ axis) < 40 * DEFAULT_SIGN_SMOOTHING_T_S:
            continue
        expected = mu * volume * Br / (MU0 * Hc) * (field @ axis / MU0 - Hc * np.sign(rate @ axis)) * axis
        np.testing.assert_allclose(rod.dipole_B(jnp.asarray(field), jnp.asarray(rate)), expected, rtol=1e-10)


def test_loops_pass_through_coercive_force_and_remanence():
    for rod in (
        FlatleyHenrettyRod.from_loop(APPARENT, [1, 0, 0]),
        HysteresisRod.from_loop(APPARENT, [1, 0, 0], saturation_T=None),
    ):
        Hc, Br = float(rod.coercive_force_A_m), float(rod.remanence_T)
        for branch, sign in ((1.0, 1.0), (-1.0, -1.0)):
            assert float(rod.branch_induction_T(sign * Hc, branch)) == pytest.approx(0.0, abs=1e-18)
            assert float(rod.branch_induction_T(0.0, branch)) == pytest.approx(-sign * Br, rel=1e-13)


def test_demagnetising_factor():
    """Against Osborn's integral N = (m/2)∫ ds/((m²+s)^{3/2}(1+s)) for a prolate spheroid (semi-axes 1, 1, m),
    by quadrature in log s (the integrand has scales 1 and m²)."""
    for m in [1.0001, 1.001, 1.0013, 1.5, 10.0, 95.0, 400.0]:  # 1.0013: just past the series' switch

        def integrand(x, m=m):
            return np.exp(x) / ((m * m + np.exp(x)) ** 1.5 * (1.0 + np.exp(x)))

        integral, _ = integrate.quad(integrand, -40.0, 40.0 + 2 * np.log(m), epsabs=0.0, epsrel=1e-13, limit=500)
        assert float(prolate_spheroid_demagnetising_factor(m)) == pytest.approx(m / 2 * integral, rel=1e-9)
    assert float(prolate_spheroid_demagnetising_factor(1.0)) == pytest.approx(1 / 3, rel=1e-15)
    assert np.isfinite(jax.grad(prolate_spheroid_demagnetising_factor)(1.0))
    assert float(prolate_spheroid_demagnetising_factor(95.0)) == pytest.approx(N95, rel=1e-12)


def test_invalid_parameters_are_rejected():
    with pytest.raises(ValueError, match="remanence_T < saturation_T"):
        FlatleyHenrettyRod([1, 0, 0], remanence_T=0.03, saturation_T=0.025)
    with pytest.raises(ValueError, match="volume_m3"):
        HysteresisRod([1, 0, 0], volume_m3=-1.0)
    with pytest.raises(ValueError, match="axis_B"):
        HysteresisRod([1, 0])
    with pytest.raises(ValueError, match="demagnetising_factor"):
        FlatleyHenrettyRod([1, 0, 0], demagnetising_factor=1.5)


def test_rod_collection():
    rod = FlatleyHenrettyRod.from_loop(APPARENT, [1, 0, 0])
    rods = HysteresisRods.along_axes(rod, [[0, 1, 0], [0, 0, 2]], rods_per_axis=3)
    assert [r.count for r in rods.rods] == [3, 3]
    np.testing.assert_allclose(rods.rods[1].axis_B, [0, 0, 1])
    field, rate = jnp.array([1e-5, 2e-5, -3e-5]), jnp.array([1e-7, -2e-7, 3e-7])
    single = [FlatleyHenrettyRod.from_loop(APPARENT, axis) for axis in ([0, 1, 0], [0, 0, 1])]
    expected = 3 * sum(np.asarray(r.dipole_B(field, rate)) for r in single)
    np.testing.assert_allclose(rods.dipole_B(field, rate), expected, rtol=1e-14)


# ---- torque, jit, vmap, gradients -----------------------------------------------------------------------


def test_torque_is_m_cross_b_and_orthogonal_to_b():
    rods = HysteresisRods(tuple(case[0] for case in make_cases([0.3, -0.5, 0.8]).values()))
    fields, rates = rng.normal(size=(3, 50)) * 3e-5, rng.normal(size=(3, 50)) * 1e-6
    dipoles = np.asarray(jax.jit(lambda f, r: rods.dipole_B(f, r))(jnp.asarray(fields), jnp.asarray(rates))).T
    torques = np.asarray(jax.jit(lambda f, r: rods.torque_B(f, r))(jnp.asarray(fields), jnp.asarray(rates))).T
    for dipole, torque, field in zip(dipoles, torques, fields.T, strict=True):
        assert np.linalg.norm(dipole) > 0
        np.testing.assert_allclose(torque, np.cross(dipole, field), rtol=1e-12, atol=1e-25)
        assert abs(torque @ field) <= 1e-14 * np.linalg.norm(dipole) * np.linalg.norm(field) ** 2


def test_jit_and_vmap_match_the_loop():
    rods = HysteresisRods(tuple(case[0] for case in make_cases([0.3, -0.5, 0.8]).values()))
    fields, rates = rng.normal(size=(64, 3)) * 3e-5, rng.normal(size=(64, 3)) * 1e-8
    batched = jax.jit(jax.vmap(lambda f, r: rods.torque_B(f, r)))(jnp.asarray(fields), jnp.asarray(rates))
    single = jax.jit(lambda f, r: rods.torque_B(f, r))
    looped = np.stack([np.asarray(single(jnp.asarray(f), jnp.asarray(r))) for f, r in zip(fields, rates, strict=True)])
    np.testing.assert_allclose(batched, looped, rtol=1e-12, atol=1e-25)
    assert np.all(np.isfinite(batched))


def test_parameter_changes_do_not_recompile():
    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def torque(rod, field, rate):
        return rod.torque_B(field, rate)

    field, rate = jnp.array([3e-5, 1e-5, 0.0]), jnp.array([0.0, 1e-7, 0.0])
    for volume, hc in [(1e-7, 12.0), (2e-7, 10.0), (3e-7, 8.0)]:
        torque(FlatleyHenrettyRod([0, 1, 0], volume, coercive_force_A_m=hc, demagnetising_factor=N95), field, rate)


def central_difference(f, x, step):
    return (f(x + step) - f(x - step)) / (2 * step)


PARAMETERS = {
    "paper_unsaturated_mu2": ["volume_m3", "relative_permeability", "remanence_T", "coercive_force_A_m"],
    "paper_saturated": ["volume_m3", "relative_permeability", "remanence_T", "coercive_force_A_m", "saturation_T"],
    "flatley_henretty": ["volume_m3", "remanence_T", "coercive_force_A_m", "saturation_T"],
    "flatley_henretty_bulk_demag": ["remanence_T", "coercive_force_A_m", "saturation_T", "demagnetising_factor"],
}


@pytest.mark.parametrize("name", CASE_NAMES)
def test_parameter_gradients_match_central_differences(name):
    rod, _, _ = make_cases([0.6, 0.0, 0.8])[name]
    weights = jnp.array([0.3, -1.2, 0.7])
    # B·n along the rod, Ḃ·n = 0.7ε: inside the smoothed switch, so its derivatives count
    field = jnp.array([2.5e-5, 1e-5, 1.5e-5])
    rate = jnp.array([0.0, 3e-7, 0.7 * DEFAULT_SIGN_SMOOTHING_T_S / 0.8])

    @eqx.filter_jit
    def objective(rod):
        return jnp.dot(weights, rod.torque_B(field, rate)) * 1e8 + rod.cycle_energy_J(B0) * 1e7

    grads = eqx.filter_jit(eqx.filter_grad(objective))(rod)
    for parameter in PARAMETERS[name]:
        value = float(getattr(rod, parameter))

        def along(x, parameter=parameter):
            return float(objective(eqx.tree_at(lambda r, p=parameter: getattr(r, p), rod, jnp.asarray(x))))

        numeric = central_difference(along, value, 1e-5 * value)
        analytic = float(getattr(grads, parameter))
        assert np.isfinite(analytic)
        assert analytic == pytest.approx(numeric, rel=1e-6, abs=1e-9 * abs(numeric) + 1e-30), parameter


@pytest.mark.parametrize("name", CASE_NAMES)
def test_field_gradients_match_central_differences(name):
    rod, _, _ = make_cases([0.6, 0.0, 0.8])[name]
    field = jnp.array([2.5e-5, 1e-5, 1.5e-5])
    rate = jnp.array([0.0, 3e-7, 0.5 * DEFAULT_SIGN_SMOOTHING_T_S / 0.8])
    torque = jax.jit(lambda f, r: rod.torque_B(f, r))
    jacobian = jax.jit(jax.jacfwd(lambda f, r: rod.torque_B(f, r), argnums=(0, 1)))
    jac_field, jac_rate = (np.asarray(j) for j in jacobian(field, rate))
    for j in range(3):
        e = np.eye(3)[j]
        fd_field = central_difference(lambda h, e=e: np.asarray(torque(field + h * e, rate)), 0.0, 1e-10)
        fd_rate = central_difference(lambda h, e=e: np.asarray(torque(field, rate + h * e)), 0.0, 1e-13)
        np.testing.assert_allclose(jac_field[:, j], fd_field, rtol=1e-6, atol=1e-9 * np.abs(jac_field).max())
        np.testing.assert_allclose(jac_rate[:, j], fd_rate, rtol=1e-6, atol=1e-9 * np.abs(jac_rate).max())
    # finite at a zero rate and at a zero field as well
    for f, r in [(field, jnp.zeros(3)), (jnp.zeros(3), rate)]:
        assert np.all(np.isfinite(np.asarray(jacobian(f, r))))
