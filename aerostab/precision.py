"""float64 is required everywhere: the CLI and the tests enable it first; the library checks it (``docs/models.md``)."""

import jax
import jax.numpy as jnp


class PrecisionError(RuntimeError):
    pass


def enable_x64() -> None:
    """Turn on 64-bit floats in JAX. Call before creating any array (the CLI and tests do)."""
    jax.config.update("jax_enable_x64", True)


def require_x64() -> None:
    """Raise a clear error when JAX runs in 32-bit mode."""
    if jnp.zeros(()).dtype != jnp.float64:
        raise PrecisionError(
            "aerostab needs 64-bit floats: call aerostab.enable_x64() (or set JAX_ENABLE_X64=1) "
            "before building spacecraft or environment objects."
        )
