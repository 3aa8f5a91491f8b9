"""An independent numpy model of the spatial motion, for checking the JAX engine against SciPy.

Nothing here calls aerostab's physics: the orbit geometry, the flow, the GOST density, the
torques and Euler's equations are written again from docs/models.md and the frame description in
the docstring of ``aerostab/environment/orbit.py``, with a *different* attitude
representation (the rotation matrix ``C_NB``, integrated as ``dC/dt = C [ω×]``) so that a
quaternion-convention mistake in the engine cannot cancel out. The constants are those of
docs/models.md#orbit-and-atmosphere, written literally.
"""

import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

MU_M3_S2 = 3.986004418e14  # docs/models.md#orbit-and-atmosphere
EARTH_RADIUS_M = 6371.0e3  # the paper's R3
EARTH_ROTATION_RAD_S = 7.292115e-5
GOST_CSV = Path(__file__).resolve().parents[2] / "aerostab" / "data" / "gost4401_81_density.csv"


def read_density_table(path=GOST_CSV):
    """(altitude [m], density [kg/m³]) read from the CSV with numpy alone."""
    lines = [line for line in Path(path).read_text().splitlines() if line and not line.startswith("#")]
    header = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    return data[:, header.index("altitude_km")] * 1e3, data[:, header.index("density_kg_m3")]


_ALT_M, _RHO = read_density_table()
_LOG_RHO = np.log(_RHO)


def gost_density(altitude_m):
    """Log-linear interpolation between the two neighbouring table nodes."""
    i = int(np.searchsorted(_ALT_M, altitude_m, side="right") - 1)
    i = min(max(i, 0), len(_ALT_M) - 2)
    w = (altitude_m - _ALT_M[i]) / (_ALT_M[i + 1] - _ALT_M[i])
    return float(np.exp((1 - w) * _LOG_RHO[i] + w * _LOG_RHO[i + 1]))


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class SpatialReference:
    """Right-hand side of the attitude motion on a circular orbit, state ``[C_NB (9), ω_B (3), u]``."""

    def __init__(
        self,
        *,
        size_m,
        inertia,
        cp_offset_m,
        drag_coefficient,
        altitude_m,
        inclination_rad,
        raan_rad,
        corotation,
        aerodynamic=True,
        gravity_gradient=True,
    ):
        self.l, self.by, self.bz = (float(s) for s in size_m)
        self.J = np.asarray(inertia, dtype=float)
        self.J_inv = np.linalg.inv(self.J)
        self.dx = float(cp_offset_m)
        self.c0 = float(drag_coefficient)
        self.radius = EARTH_RADIUS_M + float(altitude_m)
        self.speed = np.sqrt(MU_M3_S2 / self.radius)
        self.n_orb = np.sqrt(MU_M3_S2 / self.radius**3)
        self.rho = gost_density(float(altitude_m))
        ci, si = np.cos(inclination_rad), np.sin(inclination_rad)
        cO, sO = np.cos(raan_rad), np.sin(raan_rad)
        self.node = np.array([cO, sO, 0.0])
        self.normal = np.array([si * sO, -si * cO, ci])
        self.perp = np.cross(self.normal, self.node)
        self.corotation = corotation
        self._J, self._J_inv = self.J.tolist(), self.J_inv.tolist()
        self._node, self._perp = self.node.tolist(), self.perp.tolist()
        self.aerodynamic = aerodynamic
        self.frozen_signs = None
        self.gravity_gradient = gravity_gradient

    def position_velocity(self, u):
        r = self.radius * (np.cos(u) * self.node + np.sin(u) * self.perp)
        v = self.speed * (-np.sin(u) * self.node + np.cos(u) * self.perp)
        return r, v

    def relative_velocity(self, u):
        r, v = self.position_velocity(u)
        if self.corotation:
            v = v - np.cross([0.0, 0.0, EARTH_ROTATION_RAD_S], r)
        return r, v

    def flow_and_radius_B(self, x):
        C = x[:9].reshape(3, 3)
        r, v_rel = self.relative_velocity(x[12])
        return C.T @ (v_rel / np.linalg.norm(v_rel)), C.T @ (r / np.linalg.norm(r)), np.linalg.norm(v_rel)

    def torque(self, x):
        e, r_hat, speed_rel = self.flow_and_radius_B(x)
        total = np.zeros(3)
        if self.aerodynamic:
            q = 0.5 * self.rho * speed_rel**2
            area = self.by * self.bz * abs(e[0]) + self.l * self.bz * abs(e[1]) + self.l * self.by * abs(e[2])
            # r_cp × F with r_cp = −Δx e_x and F = −c0 q A ê
            total += self.dx * self.c0 * q * area * np.cross([1.0, 0.0, 0.0], e)
        if self.gravity_gradient:
            total += 3.0 * self.n_orb**2 * np.cross(r_hat, self.J @ r_hat)
        return total

    def __call__(self, t, x):
        """dx/dt, written with plain floats (SciPy calls it ~10⁴-10⁵ times; numpy's small-array
        overhead would dominate). Same equations as :meth:`torque`, which is kept as the readable
        version and checked against this one in the tests."""
        c00, c01, c02, c10, c11, c12, c20, c21, c22, wx, wy, wz, u = x
        cu, su = math.cos(u), math.sin(u)
        n0, n1, n2 = self._node
        p0, p1, p2 = self._perp
        rx, ry, rz = (cu * n0 + su * p0), (cu * n1 + su * p1), (cu * n2 + su * p2)  # unit radius, N
        vx, vy, vz = (
            self.speed * (-su * n0 + cu * p0),
            self.speed * (-su * n1 + cu * p1),
            self.speed * (-su * n2 + cu * p2),
        )
        if self.corotation:  # v − ω_E ẑ × r
            vx, vy = vx + EARTH_ROTATION_RAD_S * self.radius * ry, vy - EARTH_ROTATION_RAD_S * self.radius * rx
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        vx, vy, vz = vx / speed, vy / speed, vz / speed
        # body components = C_NBᵀ · (inertial components)
        ex, ey, ez = (
            (c00 * vx + c10 * vy + c20 * vz),
            (c01 * vx + c11 * vy + c21 * vz),
            (c02 * vx + c12 * vy + c22 * vz),
        )
        sx, sy, sz = (
            (c00 * rx + c10 * ry + c20 * rz),
            (c01 * rx + c11 * ry + c21 * rz),
            (c02 * rx + c12 * ry + c22 * rz),
        )
        mx = my = mz = 0.0
        if self.aerodynamic:
            if self.frozen_signs is None:
                ax, ay, az = abs(ex), abs(ey), abs(ez)
            else:  # |ê_i| on the branch of the current segment (see solve_piecewise)
                ax, ay, az = self.frozen_signs[0] * ex, self.frozen_signs[1] * ey, self.frozen_signs[2] * ez
            area = self.by * self.bz * ax + self.l * self.bz * ay + self.l * self.by * az
            k = self.dx * self.c0 * 0.5 * self.rho * speed * speed * area
            my, mz = -k * ez, k * ey  # k · (e_x × ê)
        J = self._J
        if self.gravity_gradient:
            g = 3.0 * self.n_orb**2
            jx = J[0][0] * sx + J[0][1] * sy + J[0][2] * sz
            jy = J[1][0] * sx + J[1][1] * sy + J[1][2] * sz
            jz = J[2][0] * sx + J[2][1] * sy + J[2][2] * sz
            mx, my, mz = mx + g * (sy * jz - sz * jy), my + g * (sz * jx - sx * jz), mz + g * (sx * jy - sy * jx)
        hx = J[0][0] * wx + J[0][1] * wy + J[0][2] * wz
        hy = J[1][0] * wx + J[1][1] * wy + J[1][2] * wz
        hz = J[2][0] * wx + J[2][1] * wy + J[2][2] * wz
        bx, by, bz = mx - (wy * hz - wz * hy), my - (wz * hx - wx * hz), mz - (wx * hy - wy * hx)
        Ji = self._J_inv
        return [
            # C [ω×]
            c01 * wz - c02 * wy,
            c02 * wx - c00 * wz,
            c00 * wy - c01 * wx,
            c11 * wz - c12 * wy,
            c12 * wx - c10 * wz,
            c10 * wy - c11 * wx,
            c21 * wz - c22 * wy,
            c22 * wx - c20 * wz,
            c20 * wy - c21 * wx,
            Ji[0][0] * bx + Ji[0][1] * by + Ji[0][2] * bz,
            Ji[1][0] * bx + Ji[1][1] * by + Ji[1][2] * bz,
            Ji[2][0] * bx + Ji[2][1] * by + Ji[2][2] * bz,
            self.n_orb,
        ]

    def rhs_numpy(self, t, x):
        """The same right-hand side with numpy vectors (readable form)."""
        C = x[:9].reshape(3, 3)
        w = x[9:12]
        w_dot = self.J_inv @ (self.torque(x) - np.cross(w, self.J @ w))
        return np.concatenate([(C @ skew(w)).ravel(), w_dot, [self.n_orb]])

    def alpha(self, x):
        """Spatial angle of attack [rad] from states of shape (..., 13)."""
        x = np.atleast_2d(x)
        out = np.empty(len(x))
        for k, xk in enumerate(x):
            e = self.flow_and_radius_B(xk)[0]
            out[k] = np.arccos(np.clip(e[0] / np.linalg.norm(e), -1.0, 1.0))
        return out

    def solve(self, x0, horizon_s, rtol=1e-11, atol=1e-13):
        """Plain DOP853 across the kinks of |ê_i| (the step-size control has to absorb them)."""
        self.frozen_signs = None
        return solve_ivp(self, (0.0, horizon_s), x0, method="DOP853", rtol=rtol, atol=atol, dense_output=True)

    def solve_piecewise(self, x0, horizon_s, rtol=1e-12, atol=1e-14):
        """DOP853 segment by segment: each segment ends where a face turns edge-on (ê_i = 0,
        located by SciPy's event finder) and integrates a smooth right-hand side (signs of ê_i
        frozen), so the kinks cost no accuracy. Returns a :class:`PiecewiseSolution`."""
        x = np.asarray(x0, dtype=float)
        t = 0.0
        segments = []
        while t < horizon_s:
            e = self.flow_and_radius_B(x)[0]
            if self.aerodynamic:
                # the side each face is on: from ê_i, or from dê_i/dt when ê_i is (nearly) zero
                x_dot = np.asarray(self(t, x))
                e_ahead = self.flow_and_radius_B(x + 1e-3 * x_dot)[0]
                signs = np.where(np.abs(e) > 1e-12, np.sign(e), np.sign(e_ahead))
            else:
                signs = np.sign(e)
            self.frozen_signs = tuple(float(v) for v in signs)

            def crossing(i, sign):
                def event(t, state):
                    return self.flow_and_radius_B(state)[0][i]

                event.terminal = True
                event.direction = -sign  # leave the current side only
                return event

            events = [crossing(i, signs[i]) for i in range(3)] if self.aerodynamic else None
            sol = solve_ivp(
                self, (t, horizon_s), x, method="DOP853", rtol=rtol, atol=atol, dense_output=True, events=events
            )
            if sol.status < 0:
                raise RuntimeError(sol.message)
            segments.append((t, sol.t[-1], sol.sol))
            t, x = sol.t[-1], sol.y[:, -1]
        self.frozen_signs = None
        return PiecewiseSolution(segments)


class PiecewiseSolution:
    """Dense output over consecutive segments."""

    def __init__(self, segments):
        self.segments = segments
        self.breaks = np.array([seg[1] for seg in segments])

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(self.breaks, t, side="left"), 0, len(self.segments) - 1)
        out = np.empty((len(t), 13))
        for j in np.unique(k):
            out[k == j] = self.segments[j][2](t[k == j]).T
        return out


def dcm_NB_from_engine(q_BN):
    """Engine quaternions (..., 4), scalar first, → rotation matrices C_NB (..., 3, 3) via SciPy."""
    q = np.asarray(q_BN)
    return Rotation.from_quat(np.stack([q[..., 1], q[..., 2], q[..., 3], q[..., 0]], axis=-1)).as_matrix()


def rotation_about(axis, angle_rad):
    """Active rotation by ``angle_rad`` about the unit vector ``axis`` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = skew(a)
    return np.eye(3) + np.sin(angle_rad) * K + (1.0 - np.cos(angle_rad)) * (K @ K)


def state_from_engine(y):
    """Engine state (q_BN scalar first, ω_B, H, u) → reference state, via SciPy's rotation (scalar last)."""
    y = np.asarray(y)
    C_NB = dcm_NB_from_engine(y[0:4])
    return np.concatenate([C_NB.ravel(), y[4:7], [y[8]]])
