"""What the magnetic study kinds (``bdot``, ``hysteresis``) share: their sections, checks, runs and tables.

Sections (besides the common ``spacecraft``, ``orbit``, ``environment``, ``initial``):

- ``control``: ``mode`` (``bdot`` or ``none``) and ``bdot: {gain, dt_measure_s, dt_compute_s,
  dt_control_s, dt_delay_s, max_current_A, coil_area_m2, saturation}`` — the B-dot law (24), (25)
  and its cyclogram (docs/models.md#magnetic-control). With ``mode: none`` no coils act; the cyclogram's period
  then only sets the interval of the records (:func:`aerostab.detumbling.simulate_detumbling`).
- ``magnetometer``: range, resolution, noise, bias, sample interval, the coils' field at the
  sensor and its decay (:class:`aerostab.control.Magnetometer`; defaults from the paper).
- ``rods``: the hysteresis rods that ``environment.torques: [..., hysteresis_rods]`` adds
  (:func:`aerostab.study.build.build_rods`).
- ``simulation``: ``horizon_s`` and ``output_step_s`` (the integration steps are those of
  :class:`aerostab.detumbling.DetumblingSteps`, chosen by the engine's step-size study).
- ``montecarlo``: realisations per case (default 1), seed, chunk size.
- ``detumbling``: the rate threshold of the damping time (and, for ``hysteresis``, the window
  of the settling angle and residual rate).

**Damping time.** The time after which the inertial rate ``|ω|`` stays below
``detumbling.rate_threshold_deg_s`` until the horizon (:func:`aerostab.control.metrics.damping_time_s`
on the per-cycle records), null if it does not. Default threshold 2 °/s: an order of magnitude
below the 10…90 °/s that B-dot must remove, above the noise floor that the derivative estimate
leaves at the default cyclogram (σ_B = 1500 nT), and of the order of the rate at which the
aerodynamic moment takes over (SamSat-QB50 at 330 km captures from about 1.2 °/s about a
transverse axis, ``sqrt(4|a|)`` with ``a = m0·a_nk``). **Spin-up**: ``spun_up``
(:func:`aerostab.control.metrics.spun_up`): the rate ends (or climbs) above the initial rate by the
margin documented there.

**Realisations.** Realisation ``i`` of a case draws its tip-off with
``realisation_key(seed, "tip_off", i)`` and its magnetometer noise with
``realisation_key(seed, "sensor_noise", i)`` (:mod:`aerostab.montecarlo.dispersions`), so any
realisation can be replayed alone. Cases that differ only in their ``initial`` section (the
initial rate) share a model, a controller and a cyclogram: their realisations run together in
``vmap`` chunks of ``montecarlo.chunk_size`` lanes (padded to a whole chunk, so every chunk reuses
one compiled function). With several realisations a case reports the median damping time (a
realisation that never damps counts as +∞, so the median is null when half or more never damp),
the median final rate, ``spun_up`` if any realisation spun up, and the distribution
(quantiles, the damped and spun-up fractions).

**On a cluster** (``--cluster``): a group's chunks are tasks
(:class:`~aerostab.study.kinds.magnetic.runner.DetumblingJob`), the groups run at once
(:mod:`aerostab.study.kinds.concurrent_runs`), and the records equal those of one process.

**Checkpoints** (``aerostab run … --resume``). Each finished chunk of a group is saved in the
run's checkpoint folder, ``group_<k>/chunk_<start>_<stop>.npz`` (its lanes, their case and
realisation indices, and the records), beside a ``manifest.json`` that holds the inputs the
records depend on (:func:`checkpoint_inputs`), their hash and a hash of the built model,
controller, cyclogram and initial states (:mod:`aerostab.montecarlo.checkpoints`).
A resumed run loads the finished chunks and computes only the others; a manifest that does not
match is refused (:func:`aerostab.montecarlo.checkpoints.resume_refused`: a StudyError, exit 2) naming
the dotted keys that differ. A chunk file that cannot be read (truncated, corrupt) is computed
again, with a warning that names it. Without ``--resume`` a run starts over. The missing chunks
run exactly as in an uninterrupted run (the same lanes, padding and chunk size, the latter taken
from the manifest), so a resumed run gives the same bits.

Modules: :mod:`~aerostab.study.kinds.magnetic.sections` (the sections, importable without JAX),
:mod:`~aerostab.study.kinds.magnetic.checks` (the checks of a case and its size, without JAX),
:mod:`~aerostab.study.kinds.magnetic.runner` (the chunked, checkpointed runs) and
:mod:`~aerostab.study.kinds.magnetic.tables` (the metrics, tables and summary entries).
"""
