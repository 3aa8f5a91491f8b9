"""Lanes per device from the CPU's L2 cache (aerostab.montecarlo.lanes), on cache trees made by hand."""

import pytest

from aerostab.montecarlo.lanes import (
    FALLBACK_CACHE_LANES,
    LANE_CACHE_BYTES,
    MAX_CACHE_LANES,
    MIN_CACHE_LANES,
    batch_lanes,
    default_lanes_per_device,
    l2_cache_bytes,
    lanes_per_chunk,
    whole_vector_lanes,
)


def _cache_tree(root, caches):
    """A /sys/devices/system/cpu/cpu0/cache-like folder: one indexN per (level, type, size)."""
    for n, (level, kind, size) in enumerate(caches):
        index = root / f"index{n}"
        index.mkdir(parents=True)
        (index / "level").write_text(f"{level}\n")
        (index / "type").write_text(f"{kind}\n")
        (index / "size").write_text(f"{size}\n")
    return root


EPYC = [(1, "Data", "32K"), (1, "Instruction", "32K"), (2, "Unified", "1024K"), (3, "Unified", "32768K")]


def test_the_l2_size_is_read_whatever_its_unit(tmp_path):
    assert l2_cache_bytes(_cache_tree(tmp_path / "a", EPYC)) == 2**20
    assert l2_cache_bytes(_cache_tree(tmp_path / "b", [(2, "Unified", "2M")])) == 2 * 2**20
    assert l2_cache_bytes(_cache_tree(tmp_path / "c", [(2, "Data", "1310720")])) == 1310720
    assert l2_cache_bytes(_cache_tree(tmp_path / "d", [(1, "Data", "48K"), (3, "Unified", "8M")])) is None
    assert l2_cache_bytes(tmp_path / "missing") is None
    assert l2_cache_bytes(_cache_tree(tmp_path / "e", [(2, "Unified", "lots")])) is None


@pytest.mark.parametrize(
    ("l2", "lanes"),
    [
        ("1024K", 256),  # both EPYCs measured: 256 lanes per device was the fastest (module notes)
        ("2048K", 512),
        ("1280K", 256),  # 320 lanes, rounded down to a power of two
        ("64K", MIN_CACHE_LANES),
        ("64M", MAX_CACHE_LANES),
    ],
)
def test_lanes_per_device_are_the_l2_over_the_bytes_per_lane(tmp_path, l2, lanes):
    tree = _cache_tree(tmp_path, [(1, "Data", "32K"), (2, "Unified", l2)])
    assert default_lanes_per_device("cpu", tree) == lanes
    assert lanes & (lanes - 1) == 0 and lanes % 8 == 0  # a power of two of whole AVX-512 registers


def test_without_a_readable_cache_the_measured_optimum_and_on_a_gpu_no_limit(tmp_path):
    assert default_lanes_per_device("cpu", tmp_path / "missing") == FALLBACK_CACHE_LANES
    assert FALLBACK_CACHE_LANES * LANE_CACHE_BYTES == 2**20
    assert default_lanes_per_device("gpu", tmp_path / "missing") is None


def test_compiled_lanes_are_whole_registers_per_device():
    assert whole_vector_lanes(1) == 8 and whole_vector_lanes(8) == 8 and whole_vector_lanes(9) == 16
    assert lanes_per_chunk(512, 2) == 512 and lanes_per_chunk(9, 2) == 16 and lanes_per_chunk(20, 3) == 24


def test_batches_are_the_chunk_capped_at_the_cache_lanes_per_device():
    assert batch_lanes(4096, 2, 256) == 512  # the chunk runs as 8 batches of 256 lanes per device
    assert batch_lanes(100, 2, 256) == lanes_per_chunk(100, 2) == 112  # a small chunk is one batch
    assert batch_lanes(4096, 3, 100) == 3 * 104  # whole registers per device
    assert batch_lanes(4096, 2, None) == batch_lanes(4096, 2, 0) == 4096  # no cap (a GPU, or asked for)
