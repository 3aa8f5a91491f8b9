"""Quaternion and direction-cosine algebra, and numerically safe helpers.

Convention (Hamilton, scalar first): the attitude quaternion ``q_BN = (w, x, y, z)`` rotates
vectors from body to inertial components, ``v_N = q ⊗ v_B ⊗ q*``. Hence
``dcm_NB = dcm_from_quaternion(q)`` and ``v_B = dcm_NB.T @ v_N``. With body rates
``omega_B`` the kinematics are ``dq/dt = ½ q ⊗ (0, omega_B)``.
"""

import jax.numpy as jnp

from aerostab import components


def quaternion_multiply(p, q):
    """Hamilton product ``p ⊗ q`` of scalar-first quaternions (shape (..., 4))."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quaternion_conjugate(q):
    return q * jnp.array([1.0, -1.0, -1.0, -1.0])


def quaternion_derivative(q_BN, omega_B):
    """Kinematics ``dq/dt = ½ q ⊗ (0, ω_B)`` [1/s] for body rates ω_B [rad/s] (arrays (4,), (3,))."""
    return components.stack(components.quaternion_derivative(components.split(q_BN), components.split(omega_B)))


def dcm_from_quaternion(q):
    """Direction cosine matrix ``dcm_NB`` (columns: body axes in inertial components) of a unit q."""
    return jnp.stack([components.stack(row) for row in components.dcm_NB_rows(components.split(q))])


def quaternion_from_dcm(dcm_NB):
    """Inverse of :func:`dcm_from_quaternion` (Shepperd's method, branch-free, w ≥ 0).

    Not used inside integrated or differentiated code; meant for initial conditions.
    """
    m = dcm_NB
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = jnp.array(
        [
            [1 + trace, m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]],
            [m[2, 1] - m[1, 2], 1 + 2 * m[0, 0] - trace, m[0, 1] + m[1, 0], m[0, 2] + m[2, 0]],
            [m[0, 2] - m[2, 0], m[0, 1] + m[1, 0], 1 + 2 * m[1, 1] - trace, m[1, 2] + m[2, 1]],
            [m[1, 0] - m[0, 1], m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], 1 + 2 * m[2, 2] - trace],
        ]
    )
    diag = jnp.array([trace, m[0, 0], m[1, 1], m[2, 2]])
    best = candidates[jnp.argmax(diag)]
    q = best / jnp.linalg.norm(best)
    return q * jnp.where(q[0] < 0, -1.0, 1.0)


def quaternion_from_axis_angle(axis, angle_rad):
    axis = jnp.asarray(axis, dtype=float)
    axis = axis / jnp.linalg.norm(axis)
    half = 0.5 * angle_rad
    return jnp.concatenate([jnp.array([jnp.cos(half)]), jnp.sin(half) * axis])


def normalise(q):
    return q / jnp.linalg.norm(q)


def safe_norm(v, axis=-1, eps=1e-300):
    """Euclidean norm whose gradient is finite (zero) at v = 0."""
    sq = jnp.sum(v * v, axis=axis)
    positive = sq > eps
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, sq, 1.0)), 0.0)


def safe_arccos(x):
    """``arccos`` clipped to [-1, 1] so that round-off near 0 and π gives no NaN."""
    return jnp.arccos(jnp.clip(x, -1.0, 1.0))
