"""Envelopes of a long ensemble: the largest α over each window of a multi-day run, lane by lane
(the resonance map, ``docs/models.md#resonances``).

A resonance shows in a descent as a jump of the swing of α (:mod:`aerostab.resonance_detection`).
Over days and thousands of realisations nothing of the motion is kept but, per realisation and
window of ``window_s``, the maximum of α over the motion in that window (the integrator's own
maximum, a Hermite polynomial on every step, :func:`aerostab.simulate.simulate`) and the altitude
at the window's end: ``n_windows × 16`` bytes per realisation, whatever the step.

The windows are the iterations of one ``lax.scan``; each integrates ``[k·window_s, (k+1)·window_s]``
in a ``while_loop`` until every lane of the batch has reached its end (``Integrator.until_horizon``,
as the ensemble), from the state the window before ended in. A lane whose state turned non-finite
(e.g. a decay below the atmosphere table) restarts the following windows from its initial state, so
that it cannot stall the batch; its windows from the failure on are NaN and it is flagged ``failed``.

Realisations are drawn as the ensemble draws them (:mod:`aerostab.montecarlo.dispersions`:
realisation ``i`` depends only on the seed, the stream and ``i``) and integrated in batches of whole
vector registers sharded over the devices (:func:`aerostab.montecarlo.ensemble.shard_lanes`), so a
realisation's envelope does not depend on the chunk or batch it ran in.

:class:`EnvelopeJob` is such a run as a :class:`~aerostab.montecarlo.ensemble.ChunkJob`: any chunk
executor (in process, ``--cluster``) runs its chunks as it runs the ensemble's.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from aerostab import compilation
from aerostab.montecarlo.ensemble import ChunkJob, initial_lanes, shard_lanes
from aerostab.simulate import Integrator, simulate

#: Bytes kept per realisation and window (α max and the altitude, float64).
WINDOW_BYTES = 16


def _windowed_envelopes(model, y0, window_s: float, n_windows: int, integrator: Integrator):
    """Per lane: α max over each window [rad], the altitude at each window's end [m], failed (module notes)."""
    stepping = dataclasses.replace(integrator, until_horizon=True)

    def one(y_start):
        def window(carry, k):
            y, failed = carry
            failed = failed | ~jnp.all(jnp.isfinite(y))
            y = jnp.where(failed, y_start, y)  # a failed lane must not stall the batch's while_loop
            result = simulate(model, y, window_s, stepping, t0_s=k * window_s)
            failed = failed | result.failed
            nan = jnp.full((), jnp.nan)
            out = (jnp.where(failed, nan, result.alpha_max_rad), jnp.where(failed, nan, result.final_state[7]))
            return (result.final_state, failed), out

        init = (y_start, jnp.zeros((), dtype=bool) | jnp.isnan(y_start[0]))
        (_, failed), (alpha_max, altitude) = jax.lax.scan(window, init, jnp.arange(n_windows, dtype=float))
        return dict(alpha_max_rad=alpha_max, altitude_m=altitude, failed=failed)

    return jax.vmap(one)(y0)


def _windowed_sharded(mesh, model, y0, window_s, n_windows, integrator):
    return shard_lanes(
        mesh, model, y0, lambda model, y0: _windowed_envelopes(model, y0, window_s, n_windows, integrator)
    )


_windowed_sharded_jit = compilation.filter_jit(_windowed_sharded)


def chunk_envelopes(placed, indices, lanes: int, window_s: float, n_windows: int, integrator: Integrator) -> dict:
    """The envelopes of realisations ``indices`` (at most ``lanes``) of a placed run
    (:func:`aerostab.montecarlo.ensemble.place`): numpy arrays, padding dropped.

    Returns ``alpha_max_rad (n, n_windows)``, ``altitude_m (n, n_windows)``, ``failed (n,)`` and the
    drawn ``initial_rates_rad_s (n, 3)``.
    """
    count = len(indices)
    y0, rates, _, _ = initial_lanes(placed, np.asarray(indices, dtype=np.int64), lanes)
    out = _windowed_sharded_jit(placed.mesh, placed.model, y0, float(window_s), int(n_windows), integrator)
    out = jax.device_get(dict(out, initial_rates_rad_s=rates))
    return {name: np.asarray(values)[:count] for name, values in out.items()}


@dataclasses.dataclass(frozen=True, eq=False)
class EnvelopeJob(ChunkJob):
    """The envelopes of a run as chunks (picklable, for the executors): ``n_windows`` windows of
    ``window_s`` [s] each, ``horizon_s`` their sum. A chunk runs in batches of ``lanes`` (the
    executor's :func:`~aerostab.montecarlo.ensemble.job_batch_lanes`), one compiled program for all."""

    window_s: float = dataclasses.field(kw_only=True)
    n_windows: int = dataclasses.field(kw_only=True)

    def output_fields(self) -> dict[str, tuple[tuple, type]]:
        windows = (int(self.n_windows),)
        return {
            "alpha_max_rad": (windows, np.float64),
            "altitude_m": (windows, np.float64),
            "failed": ((), np.bool_),
            "initial_rates_rad_s": ((3,), np.float64),
        }

    def run_chunk(self, placed, indices, lanes: int) -> dict[str, np.ndarray]:
        indices = np.asarray(indices, dtype=np.int64)
        parts = [
            chunk_envelopes(placed, indices[k : k + lanes], lanes, self.window_s, self.n_windows, self.integrator)
            for k in range(0, len(indices), lanes)
        ]
        return parts[0] if len(parts) == 1 else {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
