"""Small helpers for the invariant checks of models (``__check_init__``).

Every model checks its invariants when it is built, so that a wrong value fails at once.
"""

import jax
import jax.numpy as jnp
import numpy as np


def as_float_array(value):
    """``value`` as a float64 JAX array (a model's continuous parameter)."""
    return jnp.asarray(value, dtype=float)


def concrete_or_none(value):
    """``value`` as a numpy array, or ``None`` while it is traced or is ``None`` (then invariants are not checked)."""
    if value is None:
        return None
    try:
        return np.asarray(value)
    except jax.errors.TracerArrayConversionError:
        return None
