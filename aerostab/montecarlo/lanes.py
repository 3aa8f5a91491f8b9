"""How many lanes (realisations) a device integrates at once: whole vector registers, and the batch
width measured fastest (``benchmarks/chunk_sweep.py``).

**Batch width.** A batch's lanes step together, each step sweeping the whole batch's working set,
and the batch runs as long as its busiest lane. Measured by ``benchmarks/chunk_sweep.py`` (Fig. 3
case, one orbit, h = 12 s, realisation-orbits/s, each chunk one batch, 2 CPU devices):

- AMD EPYC with AVX-512, 1 MiB L2 per core (``benchmarks/results/chunk_sweep_epyc_avx512.md``): 256
  lanes per device is the fastest for RK4 (26288/s) and Tsit5 (13777/s); 2048 per device gives 94 %
  and 70 % of that;
- AMD EPYC without AVX-512, 1 MiB L2 per core (issue 17): Tsit5 5874/s at 256 per device against
  3651/s at 2048, RK4 10426/s against 9034/s;
- AMD EPYC without AVX-512, 512 KiB L2 per core (``benchmarks/results/chunk_sweep.md``, the best of
  3 round-robin rounds): 256 per device gives RK4 10646/s and Tsit5 6117/s in one batch, 11002/s
  and 7130/s as the default's 4096-chunks in batches of 256 per device (96 % and 100 % of the best
  configuration); 128 per device gives 8052/s and 5498/s.

An earlier default took the width from the L2 size (L2 / 4 KiB per lane), which fitted the first two
machines; the third, with half their L2, runs fastest at the same 256 lanes, not at the 128 that
rule gave (71 % and 77 % of the best). The default is therefore the measured
:data:`CPU_LANES_PER_DEVICE` on every CPU. It caps the *batch* (:func:`batch_lanes`), not the chunk:
a chunk of 4096 realisations runs as batches of 256 lanes per device one after the other, so
checkpoint files, progress steps and cluster tasks stay few. Results do not depend on it
(realisation i draws from its own key, and every lane runs whole-register code, :data:`LANE_MULTIPLE`).
"""

#: Lanes per device are a multiple of this: XLA's CPU loops run the lanes that do not fill a
#: vector register (up to 8 float64 with AVX-512) as scalar code, whose rounding differs from the
#: vector code's (measured: 1 ulp of the final state, e.g. for the 9th lane of a 9-lane batch).
#: With whole registers only, every lane runs the same instructions wherever it sits.
LANE_MULTIPLE = 8

#: Lanes per device of a batch on a CPU: the fastest measured on three CPUs (module notes).
CPU_LANES_PER_DEVICE = 256


def whole_vector_lanes(lanes: int) -> int:
    """``lanes`` rounded up to a multiple of :data:`LANE_MULTIPLE`: the batch width to compile for
    one device (the padding lanes repeat a realisation and are dropped)."""
    return -(-int(lanes) // LANE_MULTIPLE) * LANE_MULTIPLE


def lanes_per_chunk(chunk_size: int, n_devices: int) -> int:
    """Lanes of the compiled batch: :func:`whole_vector_lanes` of each device's share of the chunk."""
    return whole_vector_lanes(-(-chunk_size // n_devices)) * n_devices


def batch_lanes(chunk_size: int, n_devices: int, lanes_per_device: int | None) -> int:
    """Lanes of the compiled batch in which a chunk of ``chunk_size`` runs on ``n_devices``: the chunk's
    :func:`lanes_per_chunk`, capped at ``lanes_per_device`` per device (``None`` or 0: no cap). A chunk
    wider than its batch runs as several batches of the same program one after the other, so the
    chunk (the unit of checkpoints, progress and cluster tasks) can be larger than what a device's
    cache holds at once."""
    lanes = lanes_per_chunk(chunk_size, n_devices)
    if lanes_per_device:
        lanes = min(lanes, whole_vector_lanes(lanes_per_device) * int(n_devices))
    return lanes


def default_lanes_per_device(backend: str = "cpu") -> int | None:
    """Lanes per device of a batch by default: :data:`CPU_LANES_PER_DEVICE` on the CPU; elsewhere (a GPU)
    ``None``: no cap, wide batches pay."""
    return CPU_LANES_PER_DEVICE if backend == "cpu" else None
