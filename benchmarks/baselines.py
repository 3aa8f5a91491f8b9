"""Baseline integrators for the Monte Carlo throughput benchmark (α_max over one orbit).

Each baseline integrates the spatial attitude motion of the ``samsat-qb50`` CubeSat on a
circular 330 km orbit (aerodynamic + gravity-gradient torques, fixed GOST density, no
co-rotation, no decay) for ``horizon_s`` = 5400 s and returns the maximum spatial angle of
attack α_max [deg] of every realisation. The physics is written here again, independently of
aerostab (which is used only to *read* parameters and to build the initial states), in one
scalar-style function :func:`_rhs_core` that runs as plain Python (on lists of floats, for
SciPy) and compiled by numba; heyoka gets the same equations as a symbolic expression.

State ``y`` (9,), SI units, the same layout as ``aerostab.dynamics``:
``q_BN`` (scalar first, Hamilton, body → inertial), ``ω_B`` [rad/s] (inertial rates, body
axes), altitude H [m] (constant), argument of latitude u [rad] (``du/dt = ω_orb``).

Equations: ``dq/dt = ½ q ⊗ (0, ω)``; ``J dω/dt + ω × Jω = M``;
``M = Δx c0 q_dyn A(ê) (e_x × ê) + 3 ω_orb² r̂_B × (J r̂_B)``, ``A(ê) = Σ_i |ê_i| area_i``,
``ê = dcm_NBᵀ v̂``, ``r̂_B = dcm_NBᵀ r̂``; α = arccos(ê_x), and along the motion
``dê/dt = −ω × ê − ω_orb r̂_B`` (the flow direction turns at ``dv̂/du = −r̂``).

Baselines (all return α_max in degrees):

- :func:`reference_alpha_max_deg`: SciPy DOP853 (rtol 1e-12, atol 1e-14) segment by segment
  between face crossings (``ê_i = 0``, SciPy event location, signs frozen inside a segment),
  cos α minima located as events, polished by bounded scalar minimisation on the dense output;
- :func:`scipy_dop853_alpha_max_deg`: plain ``solve_ivp(DOP853)`` across the kinks, one
  realisation after the other, cos α minima located as events on the dense output;
- :func:`numba_rk4_alpha_max_deg`: fixed-step RK4 across the kinks, ``numba.njit(parallel=True)``
  with ``prange`` over realisations, cubic Hermite refinement of cos α on steps with a minimum;
- :func:`heyoka_alpha_max_deg`: heyoka's SIMD batch Taylor integrator; face crossings as
  terminal events that flip frozen signs held in runtime parameters (``kinks="events"``, the
  default) or ``|ê_i|`` written with ``hy.select`` (``kinks="abs"``); cos α minima as
  non-terminal events evaluated on the dense output.

``python benchmarks/baselines.py`` runs a self-check: the RHS against ``aerostab.dynamics.rhs``,
every baseline's α_max error against the reference at a few settings, and their rates.
"""

import math
import time

import numba
import numpy as np
from numba.extending import register_jitable
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

HORIZON_S = 5400.0
ALTITUDE_M = 330e3
INCLINATION_DEG = 51.6
ALPHA0_DEG = 15.0
RATES_3SIGMA_DEG_S = (1.5, 2.5, 2.5)

# ---------------------------------------------------------------------------------------------
# problem definition and initial states (read from aerostab, not integrated by it)
# ---------------------------------------------------------------------------------------------


def _jax_x64():
    import jax

    jax.config.update("jax_enable_x64", True)
    return jax


def _aerostab_model():
    """The aerostab model of the benchmark case (used for parameters, initial states and the RHS check)."""
    _jax_x64()
    from aerostab.dynamics import AttitudeModel
    from aerostab.environment import CircularOrbit, Environment
    from aerostab.spacecraft import spacecraft_from_preset
    from aerostab.torques import AerodynamicTorque, GravityGradientTorque

    sc = spacecraft_from_preset("samsat-qb50")
    env = Environment(CircularOrbit(ALTITUDE_M, math.radians(INCLINATION_DEG), corotation=False))
    return AttitudeModel(sc, env, (AerodynamicTorque(), GravityGradientTorque()))


def problem():
    """Parameters of the benchmark case as plain floats / numpy arrays (SI units).

    Keys: ``inertia_kg_m2`` (3, 3), ``face_areas_m2`` (3,) (faces normal to body x, y, z),
    ``cp_offset_m`` Δx, ``drag_coefficient`` c0, ``density_kg_m3`` ρ (GOST 4401-81 at 330 km,
    fixed), ``mu_m3_s2`` μ, ``earth_radius_m`` R_E, ``altitude_m`` H, ``inclination_rad`` i,
    ``raan_rad`` Ω, ``horizon_s`` (5400 s).
    """
    _jax_x64()
    from aerostab.environment.atmosphere import load_table_atmosphere

    model = _aerostab_model()
    sc, orbit = model.spacecraft, model.environment.orbit
    return dict(
        inertia_kg_m2=np.array(sc.inertia_kg_m2, dtype=float),
        face_areas_m2=np.array(sc.face_areas_m2, dtype=float),
        cp_offset_m=float(sc.cp_offset_m),
        drag_coefficient=float(sc.drag_coefficient),
        density_kg_m3=float(load_table_atmosphere("gost4401-81").density(ALTITUDE_M)),
        mu_m3_s2=float(orbit.mu_m3_s2),
        earth_radius_m=float(orbit.earth_radius_m),
        altitude_m=float(orbit.altitude_m),
        inclination_rad=float(orbit.inclination_rad),
        raan_rad=float(orbit.raan_rad),
        horizon_s=HORIZON_S,
    )


def initial_states(n, seed=1):
    """(n, 9) numpy initial states built by aerostab: α0 = 15° in the orbit plane, tip-off rates
    relative to the orbital frame, normal per axis with 3σ = (1.5, 2.5, 2.5) °/s."""
    jax = _jax_x64()
    import jax.numpy as jnp

    from aerostab.dynamics import initial_state

    model = _aerostab_model()
    rng = np.random.default_rng(seed)
    rates = rng.normal(size=(n, 3)) * np.radians(RATES_3SIGMA_DEG_S) / 3.0
    build = jax.vmap(lambda r: initial_state(model, math.radians(ALPHA0_DEG), r))
    return np.asarray(build(jnp.asarray(rates)), dtype=float)


# packed parameter vector used by the scalar RHS (indices below)
_J, _JI, _AREA, _K_AERO, _N_ORB, _NODE, _PERP = 0, 9, 18, 21, 22, 23, 26
_N_PACKED = 29


def _orbit_axes(p):
    """Node n̂ and in-plane axis p̂ = ĥ × n̂ (inertial components)."""
    ci, si = math.cos(p["inclination_rad"]), math.sin(p["inclination_rad"])
    cO, sO = math.cos(p["raan_rad"]), math.sin(p["raan_rad"])
    node = np.array([cO, sO, 0.0])
    normal = np.array([si * sO, -si * cO, ci])
    return node, np.cross(normal, node)


def orbital_rate_rad_s(p):
    """ω_orb = sqrt(μ/(R_E+H)³) [rad/s]."""
    return math.sqrt(p["mu_m3_s2"] / (p["earth_radius_m"] + p["altitude_m"]) ** 3)


def pack(p):
    """Parameter vector (29,) for :func:`_rhs_core`: J (9, row major), J⁻¹ (9), face areas (3),
    k_aero = Δx c0 ρ V²/2 [N·m/m²], ω_orb [rad/s], n̂ (3), p̂ (3)."""
    radius = p["earth_radius_m"] + p["altitude_m"]
    speed = math.sqrt(p["mu_m3_s2"] / radius)
    J = np.asarray(p["inertia_kg_m2"], dtype=float)
    node, perp = _orbit_axes(p)
    P = np.empty(_N_PACKED)
    P[_J : _J + 9] = J.ravel()
    P[_JI : _JI + 9] = np.linalg.inv(J).ravel()
    P[_AREA : _AREA + 3] = p["face_areas_m2"]
    P[_K_AERO] = p["cp_offset_m"] * p["drag_coefficient"] * 0.5 * p["density_kg_m3"] * speed**2
    P[_N_ORB] = orbital_rate_rad_s(p)
    P[_NODE : _NODE + 3] = node
    P[_PERP : _PERP + 3] = perp
    return P


# ---------------------------------------------------------------------------------------------
# the right-hand side: one scalar source, run as Python (lists) or compiled by numba (arrays)
# ---------------------------------------------------------------------------------------------


@register_jitable
def _flow_core(y, P):
    """(ê_B, r̂_B) of the state ``y`` as six floats (q normalised first)."""
    w, x, yq, z = y[0], y[1], y[2], y[3]
    inv = 1.0 / math.sqrt(w * w + x * x + yq * yq + z * z)
    w, x, yq, z = w * inv, x * inv, yq * inv, z * inv
    # dcm_NB (body → inertial), Hamilton, scalar first
    c00 = 1.0 - 2.0 * (yq * yq + z * z)
    c01 = 2.0 * (x * yq - w * z)
    c02 = 2.0 * (x * z + w * yq)
    c10 = 2.0 * (x * yq + w * z)
    c11 = 1.0 - 2.0 * (x * x + z * z)
    c12 = 2.0 * (yq * z - w * x)
    c20 = 2.0 * (x * z - w * yq)
    c21 = 2.0 * (yq * z + w * x)
    c22 = 1.0 - 2.0 * (x * x + yq * yq)
    cu, su = math.cos(y[8]), math.sin(y[8])
    rx = cu * P[_NODE] + su * P[_PERP]
    ry = cu * P[_NODE + 1] + su * P[_PERP + 1]
    rz = cu * P[_NODE + 2] + su * P[_PERP + 2]
    vx = -su * P[_NODE] + cu * P[_PERP]
    vy = -su * P[_NODE + 1] + cu * P[_PERP + 1]
    vz = -su * P[_NODE + 2] + cu * P[_PERP + 2]
    # body components = dcm_NBᵀ · inertial components
    ex = c00 * vx + c10 * vy + c20 * vz
    ey = c01 * vx + c11 * vy + c21 * vz
    ez = c02 * vx + c12 * vy + c22 * vz
    sx = c00 * rx + c10 * ry + c20 * rz
    sy = c01 * rx + c11 * ry + c21 * rz
    sz = c02 * rx + c12 * ry + c22 * rz
    return ex, ey, ez, sx, sy, sz


@register_jitable
def _rhs_core(y, P, signs, frozen, out):
    """dy/dt into ``out`` (9). ``|ê_i|`` is ``abs(ê_i)``, or ``signs[i]·ê_i`` when ``frozen``.

    Works on Python lists (plain floats, for SciPy) and, compiled by numba, on arrays.
    """
    ex, ey, ez, sx, sy, sz = _flow_core(y, P)
    if frozen:
        ax, ay, az = signs[0] * ex, signs[1] * ey, signs[2] * ez
    else:
        ax, ay, az = abs(ex), abs(ey), abs(ez)
    k = P[_K_AERO] * (P[_AREA] * ax + P[_AREA + 1] * ay + P[_AREA + 2] * az)
    # aerodynamic: r_cp × F = Δx c0 q A (e_x × ê) = k (0, −ê_z, ê_y)
    mx, my, mz = 0.0, -k * ez, k * ey
    # gravity gradient: 3 ω_orb² r̂ × (J r̂)
    g = 3.0 * P[_N_ORB] * P[_N_ORB]
    jx = P[0] * sx + P[1] * sy + P[2] * sz
    jy = P[3] * sx + P[4] * sy + P[5] * sz
    jz = P[6] * sx + P[7] * sy + P[8] * sz
    mx += g * (sy * jz - sz * jy)
    my += g * (sz * jx - sx * jz)
    mz += g * (sx * jy - sy * jx)
    wx, wy, wz = y[4], y[5], y[6]
    hx = P[0] * wx + P[1] * wy + P[2] * wz
    hy = P[3] * wx + P[4] * wy + P[5] * wz
    hz = P[6] * wx + P[7] * wy + P[8] * wz
    bx = mx - (wy * hz - wz * hy)
    by = my - (wz * hx - wx * hz)
    bz = mz - (wx * hy - wy * hx)
    qw, qx, qy, qz = y[0], y[1], y[2], y[3]
    out[0] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[2] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[3] = 0.5 * (qw * wz + qx * wy - qy * wx)
    out[4] = P[_JI] * bx + P[_JI + 1] * by + P[_JI + 2] * bz
    out[5] = P[_JI + 3] * bx + P[_JI + 4] * by + P[_JI + 5] * bz
    out[6] = P[_JI + 6] * bx + P[_JI + 7] * by + P[_JI + 8] * bz
    out[7] = 0.0
    out[8] = P[_N_ORB]


@register_jitable
def _cos_alpha_and_rate_core(y, P):
    """cos α = ê_x [-] and d(cos α)/dt = (ω_z ê_y − ω_y ê_z) − ω_orb r̂_x [1/s]."""
    ex, ey, ez, sx, sy, sz = _flow_core(y, P)
    return ex, y[6] * ey - y[5] * ez - P[_N_ORB] * sx


@numba.njit
def _rhs_nb(y, P, signs, frozen, out):
    """Compiled entry point of :func:`_rhs_core` (arrays)."""
    _rhs_core(y, P, signs, frozen, out)


def rhs_numpy(y, p_or_packed, signs=None):
    """dy/dt (9,) at state ``y`` (9,) — plain Python/numpy evaluation, ``signs`` (3,) freezes sign(ê_i)."""
    P = pack(p_or_packed) if isinstance(p_or_packed, dict) else p_or_packed
    out = [0.0] * 9
    frozen = signs is not None
    _rhs_core(np.asarray(y, dtype=float).tolist(), list(P), list(signs) if frozen else [0.0] * 3, frozen, out)
    return np.array(out)


def alpha_deg(y, p_or_packed):
    """Spatial angle of attack α = arccos(ê_x) [deg] of the state(s) ``y`` (..., 9)."""
    P = (pack(p_or_packed) if isinstance(p_or_packed, dict) else np.asarray(p_or_packed)).tolist()
    y = np.atleast_2d(np.asarray(y, dtype=float))
    c = np.array([_cos_alpha_and_rate_core(row.tolist(), P)[0] for row in y])
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _face_signs(y, P):
    """sign(ê_i) at the start of a segment, from dê_i/dt where |ê_i| is round-off small."""
    ex, ey, ez, sx, sy, sz = _flow_core(y, P)
    w = (y[4], y[5], y[6])
    e, r = (ex, ey, ez), (sx, sy, sz)
    # dê/dt = −ω × ê − ω_orb r̂
    e_dot = (
        -(w[1] * e[2] - w[2] * e[1]) - P[_N_ORB] * r[0],
        -(w[2] * e[0] - w[0] * e[2]) - P[_N_ORB] * r[1],
        -(w[0] * e[1] - w[1] * e[0]) - P[_N_ORB] * r[2],
    )
    signs = []
    for i in range(3):
        v = e[i] if abs(e[i]) > 1e-12 else e_dot[i]
        signs.append(1.0 if v >= 0.0 else -1.0)
    return signs


# ---------------------------------------------------------------------------------------------
# SciPy: tight reference and plain DOP853
# ---------------------------------------------------------------------------------------------


def _alpha_events(P_list):
    """SciPy event on d(cos α)/dt = 0 from − to + (the minima of cos α, i.e. maxima of α)."""

    def event(_t, y):
        return _cos_alpha_and_rate_core(y.tolist(), P_list)[1]

    event.direction = 1.0
    return event


def _cos_alpha_of(sol_fn, t, P_list):
    return _cos_alpha_and_rate_core(sol_fn(t).tolist(), P_list)[0]


def reference_alpha_max_deg(y0, p, rtol=1e-12, atol=1e-14, return_details=False):
    """Tight α_max [deg] of one realisation ``y0`` (9,).

    SciPy DOP853 segment by segment: a segment ends where a face turns edge-on (terminal event
    on ``sign_i·ê_i`` crossing zero downward), and inside it the signs of ``|ê_i|`` are frozen,
    so every segment has a smooth right-hand side. Candidates for the maximum: the minima of
    cos α (non-terminal event d(cos α)/dt = 0, − to +), segment ends; the best one is polished
    by bounded scalar minimisation of cos α on the dense output of its segment (xatol 1e-10 s).
    With ``return_details`` also returns a dict (time of the maximum [s], segments, nfev).
    """
    P = pack(p)
    P_list = P.tolist()
    horizon = float(p["horizon_s"])
    y = np.asarray(y0, dtype=float).copy()
    t = 0.0
    best = (_cos_alpha_and_rate_core(y.tolist(), P_list)[0], 0.0, None)  # (cos α, time, segment dense output)
    nfev = n_segments = 0
    while t < horizon - 1e-9:
        signs = _face_signs(y.tolist(), P_list)
        out = [0.0] * 9

        def f(_t, state, signs=signs, out=out):
            _rhs_core(state.tolist(), P_list, signs, True, out)
            return out

        def face_event(i, signs=signs):
            def event(_t, state):
                return signs[i] * _flow_core(state.tolist(), P_list)[i]

            event.terminal, event.direction = True, -1.0
            return event

        events = [face_event(i) for i in range(3)] + [_alpha_events(P_list)]
        sol = solve_ivp(f, (t, horizon), y, method="DOP853", rtol=rtol, atol=atol, dense_output=True, events=events)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        if sol.t[-1] <= t:
            raise RuntimeError("reference integration stalled at a face crossing")
        nfev += sol.nfev
        n_segments += 1
        for te in sol.t_events[3]:
            c = _cos_alpha_of(sol.sol, te, P_list)
            if c < best[0]:
                best = (c, float(te), sol.sol)
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        c_end = _cos_alpha_and_rate_core(y.tolist(), P_list)[0]
        if c_end < best[0]:
            best = (c_end, t, sol.sol)
        y[0:4] /= np.linalg.norm(y[0:4])
    c_best, t_best, dense = best
    if dense is not None:
        lo, hi = max(t_best - 1.0, dense.t_min), min(t_best + 1.0, dense.t_max)
        if hi > lo:
            res = minimize_scalar(
                lambda s: _cos_alpha_of(dense, s, P_list), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
            )
            if res.fun < c_best:
                c_best, t_best = float(res.fun), float(res.x)
    alpha = math.degrees(math.acos(min(max(c_best, -1.0), 1.0)))
    if return_details:
        return alpha, dict(time_of_max_s=t_best, segments=n_segments, nfev=nfev)
    return alpha


def scipy_dop853_alpha_max_deg(y0s, p, rtol, atol=None, return_nfev=False):
    """α_max [deg] per realisation, plain ``solve_ivp(DOP853)`` across the kinks (as a typical user).

    ``y0s`` (n, 9); ``atol`` defaults to ``1e-3·rtol`` (|ω| ~ 1e-2 rad/s, |q| = 1). One
    ``solve_ivp`` per realisation with the Python-float RHS; the maxima of α are the events
    d(cos α)/dt = 0 (− to +) located by SciPy on the dense output, plus the two end points.
    """
    P_list = pack(p).tolist()
    atol = 1e-3 * rtol if atol is None else atol
    horizon = float(p["horizon_s"])
    out = [0.0] * 9
    noflags = [0.0, 0.0, 0.0]

    def f(_t, state):
        _rhs_core(state.tolist(), P_list, noflags, False, out)
        return out

    event = _alpha_events(P_list)
    alpha_max, nfev = [], []
    for y0 in np.atleast_2d(y0s):
        sol = solve_ivp(f, (0.0, horizon), y0, method="DOP853", rtol=rtol, atol=atol, events=[event])
        cands = [_cos_alpha_and_rate_core(yk.tolist(), P_list)[0] for yk in (sol.y[:, 0], sol.y[:, -1])]
        cands += [_cos_alpha_and_rate_core(ye.tolist(), P_list)[0] for ye in sol.y_events[0]]
        alpha_max.append(math.degrees(math.acos(min(max(min(cands), -1.0), 1.0))))
        nfev.append(sol.nfev)
    if return_nfev:
        return np.array(alpha_max), np.array(nfev)
    return np.array(alpha_max)


# ---------------------------------------------------------------------------------------------
# numba: fixed-step RK4, parallel over realisations
# ---------------------------------------------------------------------------------------------


@numba.njit
def _hermite_min(c0, d0, c1, d1, h):
    """Minimum over s ∈ [0, 1] of the cubic Hermite p(s) with p(0) = c0, p(1) = c1, p'(t) = d0, d1 (t = s h)."""
    m0, m1 = h * d0, h * d1
    # p(s) = a s³ + b s² + m0 s + c0
    a = 2.0 * c0 + m0 - 2.0 * c1 + m1
    b = -3.0 * c0 - 2.0 * m0 + 3.0 * c1 - m1
    best = min(c0, c1)
    # p'(s) = 3a s² + 2b s + m0
    A, B, C = 3.0 * a, 2.0 * b, m0
    if abs(A) < 1e-300:
        roots = (-C / B if B != 0.0 else -1.0, -1.0)
    else:
        disc = B * B - 4.0 * A * C
        if disc < 0.0:
            return best
        sq = math.sqrt(disc)
        qq = -0.5 * (B + (sq if B >= 0.0 else -sq))
        r1 = qq / A
        r2 = C / qq if qq != 0.0 else -1.0
        roots = (r1, r2)
    for s in roots:
        if 0.0 < s < 1.0:
            v = ((a * s + b) * s + m0) * s + c0
            if v < best:
                best = v
    return best


@numba.njit
def _rk4_one(y0, P, dt, n_steps):
    """min cos α over [0, n_steps·dt] for one realisation (RK4 across the kinks)."""
    y = y0.copy()
    k1, k2, k3, k4, tmp = np.empty(9), np.empty(9), np.empty(9), np.empty(9), np.empty(9)
    signs = np.zeros(3)
    c_prev, d_prev = _cos_alpha_and_rate_core(y, P)
    c_min = c_prev
    for _ in range(n_steps):
        _rhs_core(y, P, signs, False, k1)
        for j in range(9):
            tmp[j] = y[j] + 0.5 * dt * k1[j]
        _rhs_core(tmp, P, signs, False, k2)
        for j in range(9):
            tmp[j] = y[j] + 0.5 * dt * k2[j]
        _rhs_core(tmp, P, signs, False, k3)
        for j in range(9):
            tmp[j] = y[j] + dt * k3[j]
        _rhs_core(tmp, P, signs, False, k4)
        for j in range(9):
            y[j] += dt / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
        c, d = _cos_alpha_and_rate_core(y, P)
        if c < c_min:
            c_min = c
        if d_prev <= 0.0 < d:  # a minimum of cos α inside the step: refine on the Hermite cubic
            c_min = min(c_min, _hermite_min(c_prev, d_prev, c, d, dt))
        c_prev, d_prev = c, d
    return c_min


@numba.njit(parallel=True)
def _rk4_batch(y0s, P, dt, n_steps):
    out = np.empty(y0s.shape[0])
    for k in numba.prange(y0s.shape[0]):
        c = _rk4_one(y0s[k], P, dt, n_steps)
        out[k] = math.degrees(math.acos(min(max(c, -1.0), 1.0)))
    return out


def numba_warm_up():
    """Compile (or load from numba's cache) the RK4 kernels; returns the seconds it took."""
    t0 = time.perf_counter()
    P = np.zeros(_N_PACKED)
    P[_J] = P[_J + 4] = P[_J + 8] = P[_JI] = P[_JI + 4] = P[_JI + 8] = 1.0
    y0 = np.zeros((1, 9))
    y0[0, 0] = 1.0
    _rk4_batch(y0, P, 0.1, 1)
    return time.perf_counter() - t0


def numba_rk4_alpha_max_deg(y0s, p, dt_s):
    """α_max [deg] per realisation of ``y0s`` (n, 9), RK4 with the fixed step ``dt_s`` [s] (rounded
    so that an integer number of steps spans the horizon), parallel over realisations (numba
    ``prange``, all cores). Call :func:`numba_warm_up` first to keep compilation out of timings.
    """
    horizon = float(p["horizon_s"])
    n_steps = max(1, round(horizon / dt_s))
    y0s = np.ascontiguousarray(np.atleast_2d(y0s), dtype=float)
    return _rk4_batch(y0s, pack(p), horizon / n_steps, n_steps)


# ---------------------------------------------------------------------------------------------
# heyoka: SIMD batch Taylor integrator
# ---------------------------------------------------------------------------------------------


class HeyokaBatch:
    """A compiled heyoka ``taylor_adaptive_batch`` for the benchmark case.

    ``kinks="events"`` (default): ``|ê_i|`` is ``par[i]·ê_i``; terminal events ê_i = 0 end the step on
    a crossing and their callback sets ``par[i]`` of that lane to the new side. ``kinks="abs"``:
    ``|ê_i|`` written as ``select(ê_i > 0, ê_i, −ê_i)`` and the Taylor steps cross the kinks.
    The maxima of α are non-terminal events d(cos α)/dt = 0 (− to +) whose callback reads cos α
    from the dense output. The state integrated is (q, ω, u) (H is constant).

    heyoka caches compiled code in memory and on disk (``~/.cache/heyoka``, heyoka ≥ 7.10), so a
    second construction with the same system and tolerance takes a fraction of a second;
    ``cold_compile=True`` disables both caches for this construction to time the real JIT
    compilation. ``max_delta_t_s`` caps the step [s] (only useful with ``kinks="abs"``).

    Attributes: ``compile_s`` (construction / JIT time [s]), ``batch_size``, ``tol``;
    after :meth:`alpha_max_deg`: ``run_s`` [s], ``steps`` (steps per lane and orbit, mean,
    counting the steps cut short by face-crossing events).
    """

    def __init__(
        self, p, tol, batch_size=None, kinks="events", compact_mode=False, max_delta_t_s=None, cold_compile=False
    ):
        import heyoka as hy

        if kinks not in ("events", "abs"):
            raise ValueError(f"kinks must be 'events' or 'abs', got {kinks!r}")
        disk_cache = hy.llvm_state.get_diskcache_enabled()
        if cold_compile:  # measure the real JIT time: no hit in heyoka's in-memory or on-disk cache
            hy.llvm_state.set_diskcache_enabled(False)
            hy.llvm_state.clear_memcache()
        try:
            self._build(hy, p, tol, batch_size, kinks, compact_mode, max_delta_t_s)
        finally:
            hy.llvm_state.set_diskcache_enabled(disk_cache)

    def _build(self, hy, p, tol, batch_size, kinks, compact_mode, max_delta_t_s):
        t0 = time.perf_counter()
        self.p, self.P, self.tol, self.kinks = p, pack(p), float(tol), kinks
        P_list = self.P.tolist()
        self.max_delta_t_s = max_delta_t_s
        self.batch_size = int(batch_size or hy.recommended_simd_size())
        P = self.P
        qw, qx, qy, qz, wx, wy, wz, u = hy.make_vars("qw", "qx", "qy", "qz", "wx", "wy", "wz", "u")
        n2 = qw * qw + qx * qx + qy * qy + qz * qz  # dcm of q/|q| = (homogeneous quadratic form)/|q|²
        c00, c11, c22 = (
            qw * qw + qx * qx - qy * qy - qz * qz,
            qw * qw - qx * qx + qy * qy - qz * qz,
            (qw * qw - qx * qx - qy * qy + qz * qz),
        )
        c01, c02 = 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy)
        c10, c12 = 2.0 * (qx * qy + qw * qz), 2.0 * (qy * qz - qw * qx)
        c20, c21 = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx)
        cu, su = hy.cos(u), hy.sin(u)
        node, perp = P[_NODE : _NODE + 3], P[_PERP : _PERP + 3]
        r_N = [cu * float(node[i]) + su * float(perp[i]) for i in range(3)]
        v_N = [-su * float(node[i]) + cu * float(perp[i]) for i in range(3)]
        inv_n2 = 1.0 / n2
        col = ((c00, c10, c20), (c01, c11, c21), (c02, c12, c22))  # columns of dcm_NB
        e = [hy.sum([col[i][j] * v_N[j] for j in range(3)]) * inv_n2 for i in range(3)]
        s = [hy.sum([col[i][j] * r_N[j] for j in range(3)]) * inv_n2 for i in range(3)]
        if kinks == "events":
            absval = [hy.par[i] * e[i] for i in range(3)]
        else:
            absval = [hy.select(hy.gt(e[i], 0.0), e[i], -e[i]) for i in range(3)]
        area = hy.sum([float(P[_AREA + i]) * absval[i] for i in range(3)])
        k = float(P[_K_AERO]) * area
        J = P[_J : _J + 9].reshape(3, 3)
        Ji = P[_JI : _JI + 9].reshape(3, 3)
        g = 3.0 * float(P[_N_ORB]) ** 2

        def matvec(M, v):
            return [hy.sum([float(M[i, j]) * v[j] for j in range(3) if M[i, j] != 0.0]) for i in range(3)]

        def cross(a, b):
            return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

        w = [wx, wy, wz]
        gg = [g * c for c in cross(s, matvec(J, s))]
        torque = [gg[0], gg[1] - k * e[2], gg[2] + k * e[1]]
        gyro = cross(w, matvec(J, w))
        w_dot = matvec(Ji, [torque[i] - gyro[i] for i in range(3)])
        q_dot = [
            0.5 * (-qx * wx - qy * wy - qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx),
            0.5 * (qw * wz + qx * wy - qy * wx),
        ]
        sys = list(zip((qw, qx, qy, qz, wx, wy, wz, u), q_dot + w_dot + [hy.expression(float(P[_N_ORB]))], strict=True))
        cos_alpha_rate = wz * e[1] - wy * e[2] - float(P[_N_ORB]) * s[0]
        self._alpha = _AlphaMinimum(P_list)
        nt_events = [hy.nt_event_batch(cos_alpha_rate, self._alpha, direction=hy.event_direction.positive)]
        t_events = []
        if kinks == "events":
            t_events = [hy.t_event_batch(e[i], callback=_FaceFlip(i)) for i in range(3)]
        bs = self.batch_size
        self.ta = hy.taylor_adaptive_batch(
            sys,
            np.zeros((8, bs)),
            tol=self.tol,
            pars=np.ones((3, bs)) if kinks == "events" else None,
            t_events=t_events,
            nt_events=nt_events,
            compact_mode=compact_mode,
        )
        self.compile_s = time.perf_counter() - t0
        self.run_s = float("nan")
        self.steps = float("nan")

    def alpha_max_deg(self, y0s):
        """α_max [deg] per realisation of ``y0s`` (n, 9); sets ``run_s`` and ``steps``."""
        y0s = np.atleast_2d(np.asarray(y0s, dtype=float))
        n, bs, horizon = len(y0s), self.batch_size, float(self.p["horizon_s"])
        padded = np.concatenate([y0s, np.repeat(y0s[-1:], (-n) % bs, axis=0)])
        out = np.empty(len(padded))
        ta, P_list = self.ta, self.P.tolist()
        steps = 0
        t0 = time.perf_counter()
        for start in range(0, len(padded), bs):
            block = padded[start : start + bs]
            ta.set_time(np.zeros(bs))
            ta.state[:] = block[:, [0, 1, 2, 3, 4, 5, 6, 8]].T
            if self.kinks == "events":
                ta.pars[:] = np.array([_face_signs(row.tolist(), P_list) for row in block]).T
            ta.reset_cooldowns()
            self._alpha.c_min = np.array([_cos_alpha_and_rate_core(row.tolist(), P_list)[0] for row in block])
            if self.max_delta_t_s is None:
                ta.propagate_until(horizon)
            else:
                ta.propagate_until(horizon, max_delta_t=np.full(bs, float(self.max_delta_t_s)))
            steps += sum(int(r[3]) for r in ta.propagate_res)
            if not np.all(ta.time == horizon):
                raise RuntimeError(f"heyoka stopped early: {ta.propagate_res}")
            c_end = np.array([_cos_alpha_core8(ta.state[:, j], P_list) for j in range(bs)])
            c = np.minimum(self._alpha.c_min, c_end)
            out[start : start + bs] = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
        self.run_s = time.perf_counter() - t0
        self.steps = steps / len(padded)
        return out[:n]


class _AlphaMinimum:
    """Non-terminal-event callback: cos α at a minimum (dense output at the trigger time), kept per lane."""

    def __init__(self, P):
        self.P = P
        self.c_min = None

    def __call__(self, ta, time_s, d_sgn, batch_idx):
        times = ta.time.copy()
        times[batch_idx] = time_s
        ta.update_d_output(times)
        c = _cos_alpha_core8(ta.d_output[:, batch_idx], self.P)
        if c < self.c_min[batch_idx]:
            self.c_min[batch_idx] = c

    def __deepcopy__(self, memo):  # heyoka deep-copies callbacks: keep one shared accumulator
        return self


class _FaceFlip:
    """Terminal-event callback: face ``i`` of lane ``batch_idx`` has turned to the side ``d_sgn``."""

    def __init__(self, i):
        self.i = i

    def __call__(self, ta, d_sgn, batch_idx):
        ta.pars[self.i, batch_idx] = (
            1.0 if int(d_sgn) > 0 else (-1.0 if int(d_sgn) < 0 else -ta.pars[self.i, batch_idx])
        )
        return True  # continue the integration

    def __deepcopy__(self, memo):
        return _FaceFlip(self.i)


def _cos_alpha_core8(y8, P):
    """cos α = ê_x from heyoka's 8-state (q, ω, u): first column of dcm_NB(q/|q|) dotted with v̂(u)."""
    w, x, y, z, u = (float(v) for v in (y8[0], y8[1], y8[2], y8[3], y8[7]))
    cu, su = math.cos(u), math.sin(u)
    vx = -su * P[_NODE] + cu * P[_PERP]
    vy = -su * P[_NODE + 1] + cu * P[_PERP + 1]
    vz = -su * P[_NODE + 2] + cu * P[_PERP + 2]
    c00, c10, c20 = w * w + x * x - y * y - z * z, 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)
    return (c00 * vx + c10 * vy + c20 * vz) / (w * w + x * x + y * y + z * z)


def heyoka_alpha_max_deg(y0s, p, tol, batch_size=None, kinks="events", cold_compile=False):
    """α_max [deg] per realisation with heyoka's batch Taylor integrator (see :class:`HeyokaBatch`).

    Returns ``(alpha_max_deg (n,), compile_s, run_s)``: construction (JIT) time and integration
    time [s] separately. ``batch_size`` defaults to ``heyoka.recommended_simd_size()``.
    """
    integrator = HeyokaBatch(p, tol, batch_size, kinks, cold_compile=cold_compile)
    alpha = integrator.alpha_max_deg(y0s)
    return alpha, integrator.compile_s, integrator.run_s


# ---------------------------------------------------------------------------------------------
# self-check
# ---------------------------------------------------------------------------------------------


def check_rhs_against_aerostab(p, n=5, seed=0):
    """Largest relative difference between :func:`rhs_numpy` and ``aerostab.dynamics.rhs`` at random states."""
    jax = _jax_x64()
    import jax.numpy as jnp

    from aerostab.dynamics import rhs

    model = _aerostab_model()
    f = jax.jit(lambda y: rhs(model, 0.0, y))
    rng = np.random.default_rng(seed)
    worst = 0.0
    P = pack(p)
    for _ in range(n):
        q = rng.normal(size=4)
        y = np.concatenate([q / np.linalg.norm(q), rng.normal(size=3) * 0.03, [p["altitude_m"]], [rng.uniform(0, 6.3)]])
        mine, theirs = rhs_numpy(y, P), np.asarray(f(jnp.asarray(y)))
        worst = max(worst, float(np.max(np.abs(mine - theirs)) / np.max(np.abs(theirs))))
        ours_nb = np.empty(9)
        _rhs_nb(y, P, np.zeros(3), False, ours_nb)
        worst = max(worst, float(np.max(np.abs(ours_nb - theirs)) / np.max(np.abs(theirs))))
    return worst


def _best_seconds(fn, budget_s=6.0, max_repeats=3):
    """Wall time [s] of ``fn()``: the best of up to ``max_repeats`` runs while the total stays under ``budget_s``."""
    times = []
    while len(times) < max_repeats and (not times or sum(times) + times[-1] < budget_s):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _first_reaching(rows, limit):
    """The first (loosest, rows are ordered loosest first) setting whose error is ≤ limit."""
    ok = [setting for setting, err in rows if err <= limit]
    return ok[0] if ok else "none of those tried"


def main():
    import argparse

    parser = argparse.ArgumentParser(description="Self-check of the baselines: errors against the reference, rates.")
    parser.add_argument("--n-reference", type=int, default=4, help="realisations for the α_max errors")
    parser.add_argument("--n-numba", type=int, default=1000, help="realisations timed with numba")
    parser.add_argument("--n-heyoka", type=int, default=256, help="realisations timed with heyoka")
    parser.add_argument("--scipy-rtol", type=float, nargs="+", default=[1e-4, 1e-6, 1e-7, 1e-8, 1e-9, 1e-11])
    parser.add_argument("--numba-dt", type=float, nargs="+", default=[4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.05])
    parser.add_argument("--heyoka-tol", type=float, nargs="+", default=[1e-4, 1e-5, 1e-6, 1e-7, 1e-9, 1e-12, 1e-15])
    parser.add_argument("--heyoka-kinks", nargs="+", default=["events", "abs"], choices=["events", "abs"])
    args = parser.parse_args()

    p = problem()
    try:
        import heyoka as hy
    except ImportError:
        hy = None
    print(f"numba {numba.__version__} ({numba.get_num_threads()} threads)", end="")
    print(f", heyoka {hy.__version__} (SIMD batch {hy.recommended_simd_size()})" if hy else ", heyoka not installed")
    print(f"density at 330 km: {p['density_kg_m3']:.9e} kg/m³, ω_orb = {orbital_rate_rad_s(p):.9e} rad/s")
    print(
        f"RHS vs aerostab.dynamics.rhs at random states, max relative difference: {check_rhs_against_aerostab(p):.1e}"
    )

    n_ref = args.n_reference
    y0_all = initial_states(max(args.n_numba, args.n_heyoka, n_ref))
    y0_ref = y0_all[:n_ref]
    t0 = time.perf_counter()
    refs, details = zip(*(reference_alpha_max_deg(y, p, return_details=True) for y in y0_ref), strict=True)
    refs = np.array(refs)
    print(
        f"\nreference, {n_ref} realisations in {time.perf_counter() - t0:.1f} s: α_max = {np.round(refs, 6).tolist()} °"
    )
    print(f"  at t = {[round(d['time_of_max_s'], 1) for d in details]} s, segments {[d['segments'] for d in details]}")
    refs_13 = np.array([reference_alpha_max_deg(y, p, rtol=1e-13, atol=1e-15) for y in y0_ref])
    print(f"  own error (rtol 1e-12 vs 1e-13): {np.max(np.abs(refs - refs_13)):.1e} °")

    table, groups = [], {}  # table rows: (baseline, setting, error, rate, note)

    def record(name, setting, err, rate, note):
        table.append((name, setting, err, rate, note))
        groups.setdefault(name, []).append((setting, err))
        print(f"  {setting}: α_max error {err:.1e} °, {rate:.1f} realisation-orbits/s, {note}")

    print(f"\nSciPy DOP853 loop (Python-float RHS, atol = 1e-3 rtol), {n_ref} realisations")
    for rtol in args.scipy_rtol:
        t0 = time.perf_counter()
        a, nfev = scipy_dop853_alpha_max_deg(y0_ref, p, rtol, return_nfev=True)
        rate = n_ref / (time.perf_counter() - t0)
        record("scipy-dop853", f"rtol {rtol:g}", float(np.max(np.abs(a - refs))), rate, f"nfev {int(nfev.mean())}")

    print(f"\nnumba RK4, prange over {args.n_numba} realisations")
    print(f"  JIT compilation: {numba_warm_up():.1f} s")
    for dt in args.numba_dt:
        err = float(np.max(np.abs(numba_rk4_alpha_max_deg(y0_ref, p, dt) - refs)))
        rate = args.n_numba / _best_seconds(lambda dt=dt: numba_rk4_alpha_max_deg(y0_all[: args.n_numba], p, dt))
        record("numba-rk4", f"dt {dt:g} s", err, rate, f"{round(p['horizon_s'] / dt)} steps")

    if hy is not None:
        for kinks in args.heyoka_kinks:
            print(f"\nheyoka taylor_adaptive_batch, kinks={kinks}, {args.n_heyoka} realisations")
            for tol in args.heyoka_tol:
                integrator = HeyokaBatch(p, tol, kinks=kinks, cold_compile=True)
                err = float(np.max(np.abs(integrator.alpha_max_deg(y0_ref) - refs)))
                rate = args.n_heyoka / _best_seconds(lambda h=integrator: h.alpha_max_deg(y0_all[: args.n_heyoka]))
                note = f"compile {integrator.compile_s:.1f} s, {integrator.steps:.0f} steps"
                record(f"heyoka-{kinks}", f"tol {tol:g}", err, rate, note)

    print(f"\n| baseline | setting | α_max error [°] (max of {n_ref}) | realisation-orbits/s | note |")
    print("|---|---|---|---|---|")
    for name, setting, err, rate, note in table:
        print(f"| {name} | {setting} | {err:.1e} | {rate:.1f} | {note} |")
    print()
    for name, rows in groups.items():
        print(f"{name}: α_max error ≤ 1e-2° at {_first_reaching(rows, 1e-2)}, ≤ 1e-4° at {_first_reaching(rows, 1e-4)}")


if __name__ == "__main__":
    main()
