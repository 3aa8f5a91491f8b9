"""Small-vector algebra on components: a 3-vector is a tuple ``(x, y, z)`` of arrays.

The right-hand side and the integrator step are written in this form. Under ``vmap`` every
component is then a contiguous array over the realisations, and XLA fuses the step into a few
elementwise loops. Written with ``(3,)`` arrays instead, each vector becomes an
``(n, 3)`` array whose concatenations and small reductions cut the step into many kernels and
recompute shared terms (the orbit's sin/cos, the quaternion norm) once per component — about
three times slower in ``benchmarks/montecarlo.py``. The public functions keep ``(3,)``
arrays at their boundaries (:func:`split` and :func:`stack` convert).

A direction-cosine matrix is a tuple of three row tuples, ``rows[i][j] = C[i, j]``.
"""

import jax.numpy as jnp


def split(v):
    """Components of an array whose first axis is the vector index: ``(v[0], v[1], …)``."""
    return tuple(v[i] for i in range(v.shape[0]))


def stack(components):
    """The array ``(len(components), …)`` of a tuple of components."""
    return jnp.stack(list(components))


def add(a, b):
    return tuple(x + y for x, y in zip(a, b, strict=True))


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b, strict=True))


def scale(s, a):
    return tuple(s * x for x in a)


def axpy(s, a, b):
    """``s·a + b`` componentwise."""
    return tuple(s * x + y for x, y in zip(a, b, strict=True))


def dot(a, b):
    total = a[0] * b[0]
    for x, y in zip(a[1:], b[1:], strict=True):
        total = total + x * y
    return total


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def matvec(rows, v):
    """``C @ v`` for a matrix given by rows."""
    return tuple(dot(row, v) for row in rows)


def matvec_transposed(rows, v):
    """``Cᵀ @ v`` for a matrix given by rows."""
    return tuple(sum((rows[i][j] * v[i] for i in range(1, 3)), rows[0][j] * v[0]) for j in range(3))


def matrix_rows(matrix):
    """Rows of a ``(3, 3)`` array as component tuples."""
    return tuple(split(matrix[i]) for i in range(matrix.shape[0]))


def transpose(rows):
    return tuple(tuple(rows[i][j] for i in range(3)) for j in range(3))


def inverse_rows(rows):
    """Inverse of a 3×3 matrix by the adjugate (Cramer's rule): branch-free, differentiable.

    Meant for well-conditioned matrices such as inertia tensors.
    """
    cofactors = (cross(rows[1], rows[2]), cross(rows[2], rows[0]), cross(rows[0], rows[1]))
    inverse_det = 1.0 / dot(rows[0], cofactors[0])
    # inverse = [cof0 cof1 cof2] (as columns) / det
    return tuple(tuple(cofactors[j][i] * inverse_det for j in range(3)) for i in range(3))


def dcm_NB_rows(q):
    """Rows of ``dcm_NB`` of the unit quaternion ``(w, x, y, z)`` (see :mod:`aerostab.rotations`)."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def normalise(v):
    """``v/|v|`` (one reciprocal square root)."""
    inverse = 1.0 / jnp.sqrt(dot(v, v))
    return scale(inverse, v)


def quaternion_derivative(q, omega):
    """Kinematics ``dq/dt = ½ q ⊗ (0, ω)`` [1/s] (scalar-first q, body rates ω [rad/s])."""
    w, x, y, z = q
    p, r, s = omega
    return (
        0.5 * (-x * p - y * r - z * s),
        0.5 * (w * p + y * s - z * r),
        0.5 * (w * r - x * s + z * p),
        0.5 * (w * s + x * r - y * p),
    )
