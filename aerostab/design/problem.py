"""α_max of a fixed set of tip-off realisations as a function of the design, with its Jacobian.

The design problem fixes everything but the design variables (:mod:`aerostab.design.variables`):
the model, the tip-off law, the seed and the realisations ``0 … n−1``. Realisation ``i`` draws
its uniform and normal numbers from ``key_i`` (:func:`aerostab.montecarlo.realisation_key`) at
every design, so the same realisations are reused across iterations (common random numbers):
a change of the estimate between two designs is the change of the design, not of the sample.
A tip-off scale σ enters the draw itself (``r = σ·sqrt(−2 ln U)``), so it is differentiated
like any other value.

What is returned per realisation is ``cos α_max`` (:attr:`aerostab.simulate.SimulationResult.min_cos_alpha`),
continuous and piecewise smooth in the design: the Hermite minimum of ``cos α`` over the motion,
whose derivative is the derivative of ``cos α`` at the time of the maximum (the minimum's own
time shift contributes nothing to first order), plus the shifts of the face-crossing step ends.

Gradients by forward mode. With k ≤ 8 variables, ``jax.jvp`` along each of the k unit tangents
(``vmap``-ed) runs through the ``while_loop`` of the fast ensemble, needs no history and costs the
primal once plus k tangents. Reverse mode would need the fixed-length scan and its history,
``n_steps × 9`` words per lane and tangent-free. Measured in ``benchmarks/design.py`` (the worked
example, 2 variables, a 512-lane chunk over 5400 s, 2-core Xeon): forward 0.09 s per gradient
and 0.4 MiB of compiled temporaries, reverse 0.57 s and 484 MiB, growing with the horizon (266 MiB
at 2700 s). Forward mode is what the optimiser uses.

Chunks: the realisations run in :func:`aerostab.montecarlo.ensemble.schedule`'s order (sorted by
tip-off rate) in chunks of one fixed lane count, sharded over the local devices as the ensemble
is (``shard_map``, one loop per device); one compiled program serves every design and chunk. With
an ``executor`` (``--cluster``) each chunk of an evaluation is a task (:class:`DesignChunkJob`): the
same values bit for bit, the same Jacobian where the workers have the driver's device count (else
within 5e-13, so the optimiser's path may differ in its 16th digit).
"""

import dataclasses
import functools
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from aerostab import compilation
from aerostab.design.variables import INERTIA_AXES, VARIABLES
from aerostab.dynamics import AttitudeModel, initial_state
from aerostab.montecarlo.dispersions import RayleighRates, TipOff, UniformRates, realisation_key
from aerostab.montecarlo.ensemble import (
    REALISATION_AXIS,
    Chunk,
    choose_chunk_size,
    realisation_mesh,
    schedule,
    whole_vector_lanes,
)
from aerostab.precision import require_x64
from aerostab.simulate import Integrator, simulate

#: Default lanes per chunk of a design evaluation (forward mode carries k tangents per lane).
DEFAULT_CHUNK_SIZE = 2048


def apply_design(model: AttitudeModel, tip_off: TipOff, keys: tuple[str, ...], values_si):
    """``(model, tip_off)`` with the design variables ``keys`` set to ``values_si`` (SI units).

    Traceable: ``values_si`` may be a tracer, so derivatives flow into the model's leaves.
    """
    for index, key in enumerate(keys):
        value = values_si[index]
        if key == "spacecraft.cp_offset_m":
            model = eqx.tree_at(lambda m: m.spacecraft.cp_offset_m, model, jnp.asarray(value, dtype=float))
        elif key in INERTIA_AXES:
            inertia = model.spacecraft.inertia_kg_m2
            for axis in INERTIA_AXES[key]:
                inertia = inertia.at[axis, axis].set(value)
            model = eqx.tree_at(lambda m: m.spacecraft.inertia_kg_m2, model, inertia)
        elif key == "orbit.altitude_km":
            model = eqx.tree_at(lambda m: m.environment.orbit.altitude_m, model, jnp.asarray(value, dtype=float))
        elif key == "initial.rates.sigma_deg_s":
            if not isinstance(tip_off.rates, RayleighRates):
                raise ValueError(f"{key} needs a Rayleigh tip-off, got {type(tip_off.rates).__name__}")
            tip_off = eqx.tree_at(lambda t: t.rates.sigma_rad_s, tip_off, jnp.asarray(value, dtype=float))
        elif key == "initial.rates.max_deg_s":
            if not isinstance(tip_off.rates, UniformRates):
                raise ValueError(f"{key} needs a uniform tip-off, got {type(tip_off.rates).__name__}")
            tip_off = eqx.tree_at(lambda t: t.rates.max_rad_s, tip_off, jnp.asarray(value, dtype=float))
        else:
            raise ValueError(f"unknown design variable {key!r}; known: {', '.join(VARIABLES)}")
    return model, tip_off


def _lane(model, tip_off, seed, index, values_si, keys, horizon_s, integrator):
    """``cos α_max`` and ``failed`` of realisation ``index`` at the design ``values_si``."""
    designed, tip = apply_design(model, tip_off, keys, values_si)
    alpha0, plane_angle, rates = tip.sample(realisation_key(seed, "tip_off", index))
    y0 = initial_state(designed, alpha0, rates, rates_frame=tip.frame, plane_angle_rad=plane_angle)
    result = simulate(designed, y0, horizon_s, integrator)
    return result.min_cos_alpha, result.failed | ~jnp.isfinite(result.min_cos_alpha)


def _chunk(model, tip_off, seed, indices, values_si, keys, horizon_s, integrator, jacobian):
    """A chunk's ``(cos α_max (lanes,), d cos α_max/dθ (lanes, k) or None, failed (lanes,))``."""

    def one(index):
        def value(theta):
            c, failed = _lane(model, tip_off, seed, index, theta, keys, horizon_s, integrator)
            return c, failed

        if not jacobian:
            c, failed = value(values_si)
            return c, None, failed

        def along(tangent):
            c, dc, failed = jax.jvp(value, (values_si,), (tangent,), has_aux=True)
            return c, dc, failed

        basis = jnp.eye(len(keys), dtype=float)
        c, dc, failed = jax.vmap(along, out_axes=(None, 0, None))(basis)
        return c, dc, failed

    return jax.vmap(one)(indices)


def _chunk_sharded(mesh, model, tip_off, seed, indices, values_si, keys, horizon_s, integrator, jacobian):
    dynamic, static = eqx.partition((model, tip_off), eqx.is_array)

    def local(dynamic, seed, indices, values_si):
        model, tip_off = eqx.combine(dynamic, static)
        return _chunk(model, tip_off, seed, indices, values_si, keys, horizon_s, integrator, jacobian)

    lanes, replicated = PartitionSpec(REALISATION_AXIS), PartitionSpec()
    out_specs = (lanes, lanes if jacobian else None, lanes)
    return jax.shard_map(
        local,
        mesh=mesh,
        in_specs=(replicated, replicated, lanes, replicated),
        out_specs=out_specs,
        check_vma=False,
    )(dynamic, seed, indices, values_si)


_chunk_sharded_jit = compilation.filter_jit(_chunk_sharded)


@dataclasses.dataclass
class Evaluation:
    """Per-realisation results at one design (row ``i`` = realisation ``i``).

    Attributes:
        values: the design, in the study's units (one per variable).
        cos_alpha_max: ``cos α_max`` (NaN where failed).
        jacobian: ``∂ cos α_max/∂θ`` (n, k) per unit of the study's units, or None.
        failed: the state became non-finite.
        wall_time_s: time of the evaluation.
    """

    values: np.ndarray
    cos_alpha_max: np.ndarray
    jacobian: np.ndarray | None
    failed: np.ndarray
    wall_time_s: float


@dataclasses.dataclass(eq=False)
class DesignProblem:
    """A model, a tip-off law and n realisations whose α_max is evaluated at designs ``θ``.

    Attributes:
        model, tip_off: the model and the tip-off law at the study's values (the other values).
        keys: the design variables' dotted keys (:data:`aerostab.design.variables.VARIABLES`).
        seed, n_realisations: the common random numbers.
        horizon_s: the horizon over which α_max is taken [s].
        integrator: the step settings (its ``until_horizon`` is forced on).
        chunk_size: lanes per compiled chunk.
    """

    model: AttitudeModel
    tip_off: TipOff
    keys: tuple[str, ...]
    seed: int
    n_realisations: int
    horizon_s: float
    integrator: Integrator = Integrator()
    chunk_size: int | None = None
    realisation_orbits_simulated: float = 0.0
    #: Where the chunks of an evaluation run (``--cluster``: a chunk executor, each chunk a
    #: :class:`DesignChunkJob` task); ``None``: in this process. The same values either way; the same
    #: Jacobian where the executor's workers have this process's device count (:class:`DesignChunkJob`).
    executor: object = None

    def __post_init__(self):
        require_x64()
        self.keys = tuple(self.keys)
        self.integrator = dataclasses.replace(self.integrator, until_horizon=True)
        self._mesh = realisation_mesh()
        n_devices = self._mesh.devices.size
        chunk = self.chunk_size or min(DEFAULT_CHUNK_SIZE, choose_chunk_size(self.n_realisations, n_devices))
        self.chunk_size = max(n_devices, chunk // n_devices * n_devices)
        self._lanes = whole_vector_lanes(-(-self.chunk_size // n_devices)) * n_devices
        self._to_si = np.array([VARIABLES[key].to_si for key in self.keys])
        orbit = self.model.environment.orbit
        radius = float(orbit.earth_radius_m) + float(orbit.altitude_m)
        self.orbit_period_s = 2.0 * np.pi * np.sqrt(radius**3 / float(orbit.mu_m3_s2))
        replicated = NamedSharding(self._mesh, PartitionSpec())
        dynamic, static = eqx.partition((self.model, self.tip_off), eqx.is_array)
        self._placed = eqx.combine(jax.device_put(dynamic, replicated), static)

    def __reduce__(self):
        """Pickled as its constructor's arguments at the resolved chunk size: an executor's worker rebuilds it
        on its own devices (its mesh, placed arrays and executor stay behind)."""
        arguments = (self.model, self.tip_off, self.keys, self.seed, self.n_realisations, self.horizon_s)
        return (DesignProblem, (*arguments, self.integrator, self.chunk_size))

    @functools.cached_property
    def _order(self) -> np.ndarray:
        """The realisations in :func:`~aerostab.montecarlo.ensemble.schedule`'s order (computed on first use:
        a worker's problem gets its chunks' indices and never needs it)."""
        return schedule(self.tip_off, self.seed, self.n_realisations, self.chunk_size)

    @functools.cached_property
    def _seed(self):
        return jax.device_put(np.asarray(self.seed, dtype=np.int64), NamedSharding(self._mesh, PartitionSpec()))

    def evaluate(self, values, *, jacobian: bool = True) -> Evaluation:
        """``cos α_max`` of every realisation at the design ``values`` (study units), with its Jacobian;
        the chunks in this process, or as tasks of :attr:`executor`."""
        start = time.perf_counter()
        values = np.asarray(values, dtype=float).reshape(len(self.keys))
        n, k = self.n_realisations, len(self.keys)
        cos_alpha = np.empty(n)
        failed = np.empty(n, dtype=bool)
        jac = np.empty((n, k)) if jacobian else None
        chunks = [
            Chunk(a, min(a + self.chunk_size, n), self._order[a : a + self.chunk_size])
            for a in range(0, n, self.chunk_size)
        ]
        if self.executor is None:
            parts = ((chunk, self.chunk_outputs(values, chunk.indices, jacobian)) for chunk in chunks)
        else:
            parts = self.executor.map_chunks(DesignChunkJob(self, values, jacobian), chunks)
        for chunk, part in parts:
            cos_alpha[chunk.indices] = part["cos_alpha_max"]
            failed[chunk.indices] = part["failed"]
            if jacobian:
                jac[chunk.indices] = part["jacobian"]
        self.realisation_orbits_simulated += n * float(self.horizon_s) / self.orbit_period_s
        return Evaluation(values, cos_alpha, jac, failed, time.perf_counter() - start)

    def chunk_outputs(self, values, indices, jacobian: bool) -> dict[str, np.ndarray]:
        """One chunk: ``cos_alpha_max``, ``failed`` and (with ``jacobian``) ``jacobian`` [per study unit] of
        realisations ``indices`` (at most :attr:`chunk_size`) at the design ``values``, on this process's mesh."""
        values_si = jax.device_put(
            np.asarray(values, dtype=float) * self._to_si, NamedSharding(self._mesh, PartitionSpec())
        )
        model, tip_off = self._placed
        count = len(indices)
        padded = np.concatenate([indices, np.full(self._lanes - count, indices[-1], dtype=np.asarray(indices).dtype)])
        c, dc, bad = _chunk_sharded_jit(
            self._mesh,
            model,
            tip_off,
            self._seed,
            jax.device_put(padded, NamedSharding(self._mesh, PartitionSpec(REALISATION_AXIS))),
            values_si,
            self.keys,
            float(self.horizon_s),
            self.integrator,
            jacobian,
        )
        out = {"cos_alpha_max": np.asarray(c)[:count], "failed": np.asarray(bad)[:count]}
        if jacobian:
            out["jacobian"] = np.asarray(dc)[:count] * self._to_si  # per unit of the study's units
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class DesignChunkJob:
    """One evaluation of a :class:`DesignProblem` as chunk tasks (picklable: the problem travels as its
    constructor's arguments at the driver's chunk size, :meth:`DesignProblem.__reduce__`, and a worker
    rebuilds it on its own devices). Each chunk is :meth:`DesignProblem.chunk_outputs`. ``cos α_max``
    is the driver's bit for bit whatever the worker's device count; the Jacobian is when the worker
    has the driver's device count, and otherwise differs in the last bits (measured: at most 4.5e-13,
    in 4173 of 10⁴ lanes of the worked example, 1 against 2 CPU devices): XLA partitions the tangent
    arithmetic of the ``shard_map`` differently, as it did the ensemble's draw."""

    problem: DesignProblem
    values: np.ndarray
    jacobian: bool

    @property
    def chunk_size(self) -> int:
        return int(self.problem.chunk_size)

    def place(self, mesh) -> DesignProblem:
        return self.problem

    def batch_lanes(self, n_devices: int) -> int:
        return self.chunk_size

    def output_fields(self) -> dict[str, tuple[tuple, type]]:
        fields = {"cos_alpha_max": ((), np.float64), "failed": ((), np.bool_)}
        if self.jacobian:
            fields["jacobian"] = ((len(self.problem.keys),), np.float64)
        return fields

    def run_chunk(self, problem: DesignProblem, indices, lanes: int) -> dict[str, np.ndarray]:
        return problem.chunk_outputs(self.values, np.asarray(indices, dtype=np.int64), self.jacobian)
