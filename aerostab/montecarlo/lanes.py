"""How many lanes (realisations) a device integrates at once: whole vector registers, and as many as
the CPU's L2 cache holds (``benchmarks/chunk_sweep.py``).

**Cache.** A chunk's lanes step together, so each step sweeps the whole batch's working set; once
it outgrows the core's L2 cache every step streams from L3. Measured by ``benchmarks/chunk_sweep.py``
(Fig. 3 case, one orbit, h = 12 s, realisation-orbits/s):

- AMD EPYC with AVX-512, 1 MiB L2 per core, 2 cores (``benchmarks/results/chunk_sweep.md``): 512
  lanes (256 per device) is the fastest chunk for RK4 (26288/s) and Tsit5 (13777/s); 4096 gives 94 %
  and 70 % of that, 8192 gives 82 % and 28 %;
- AMD EPYC without AVX-512, 1 MiB L2 per core, 2 cores (issue 17): Tsit5 5874/s at 512 lanes against
  3651/s at 4096, RK4 10426/s against 9034/s.

Both optima are 256 lanes per device = 1 MiB of L2 over :data:`LANE_CACHE_BYTES` = 4 KiB per lane, so
the default is derived from the L2 size the machine reports, not from either machine:
:func:`default_lanes_per_device`. It caps the *batch* (:func:`batch_lanes`), not the chunk: a chunk
of 4096 realisations runs as batches of 256 lanes per device one after the other, so checkpoint
files, progress steps and cluster tasks stay few while each batch fits the cache. Results do not
depend on it (realisation i draws from its own key, and every lane runs whole-register code,
:data:`LANE_MULTIPLE`).
"""

from pathlib import Path

#: Lanes per device are a multiple of this: XLA's CPU loops run the lanes that do not fill a
#: vector register (up to 8 float64 with AVX-512) as scalar code, whose rounding differs from the
#: vector code's (measured: 1 ulp of the final state, e.g. for the 9th lane of a 9-lane batch).
#: With whole registers only, every lane runs the same instructions wherever it sits.
LANE_MULTIPLE = 8

#: L2 cache per lane of the fastest chunks measured [bytes] (module notes).
LANE_CACHE_BYTES = 4096

#: Bounds of the derived lanes per device, and the value where the L2 size cannot be read (the
#: optimum of both machines measured).
MIN_CACHE_LANES, MAX_CACHE_LANES, FALLBACK_CACHE_LANES = 64, 2048, 256

#: Where Linux describes the caches of the first CPU.
CPU_CACHE_DIR = Path("/sys/devices/system/cpu/cpu0/cache")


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


def _size_bytes(text: str) -> int | None:
    """``"1024K"``, ``"2M"`` or ``"524288"`` as bytes (None if unreadable)."""
    text = text.strip().upper()
    scale = {"K": 2**10, "M": 2**20, "G": 2**30}.get(text[-1:], 1)
    digits = text[:-1] if text[-1:] in "KMG" else text
    return int(digits) * scale if digits.isdigit() else None


def l2_cache_bytes(cache_dir: Path = CPU_CACHE_DIR) -> int | None:
    """The L2 (unified or data) cache size of the first CPU [bytes], or None where it cannot be read."""
    for index in sorted(Path(cache_dir).glob("index*")):
        try:
            if (index / "level").read_text().strip() != "2":
                continue
            if (index / "type").read_text().strip() not in ("Unified", "Data"):
                continue
            return _size_bytes((index / "size").read_text())
        except OSError:
            continue
    return None


def default_lanes_per_device(backend: str = "cpu", cache_dir: Path = CPU_CACHE_DIR) -> int | None:
    """Lanes per device of a chunk by default: on the CPU, its L2 size over :data:`LANE_CACHE_BYTES`,
    rounded down to a power of two in [:data:`MIN_CACHE_LANES`, :data:`MAX_CACHE_LANES`]
    (:data:`FALLBACK_CACHE_LANES` where the size cannot be read); elsewhere (a GPU) ``None``: no
    limit from a cache, wide batches pay."""
    if backend != "cpu":
        return None
    size = l2_cache_bytes(cache_dir)
    if not size:
        return FALLBACK_CACHE_LANES
    lanes = max(1, size // LANE_CACHE_BYTES)
    power = 1 << (lanes.bit_length() - 1)
    return int(min(MAX_CACHE_LANES, max(MIN_CACHE_LANES, power)))
