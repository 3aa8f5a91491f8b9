"""The lane rules of the ensemble's batches (aerostab.montecarlo.lanes)."""

from aerostab.montecarlo.lanes import (
    CPU_LANES_PER_DEVICE,
    batch_lanes,
    default_lanes_per_device,
    lanes_per_chunk,
    whole_vector_lanes,
)


def test_the_default_batch_is_the_measured_width_on_a_cpu_and_uncapped_on_a_gpu():
    assert default_lanes_per_device("cpu") == CPU_LANES_PER_DEVICE == whole_vector_lanes(CPU_LANES_PER_DEVICE)
    assert default_lanes_per_device("gpu") is None and default_lanes_per_device("cuda") is None
    assert batch_lanes(4096, 2, default_lanes_per_device("gpu")) == 4096


def test_compiled_lanes_are_whole_registers_per_device():
    assert whole_vector_lanes(1) == 8 and whole_vector_lanes(8) == 8 and whole_vector_lanes(9) == 16
    assert lanes_per_chunk(512, 2) == 512 and lanes_per_chunk(9, 2) == 16 and lanes_per_chunk(20, 3) == 24


def test_batches_are_the_chunk_capped_at_the_cache_lanes_per_device():
    assert batch_lanes(4096, 2, 256) == 512  # the chunk runs as 8 batches of 256 lanes per device
    assert batch_lanes(100, 2, 256) == lanes_per_chunk(100, 2) == 112  # a small chunk is one batch
    assert batch_lanes(4096, 3, 100) == 3 * 104  # whole registers per device
    assert batch_lanes(4096, 2, None) == batch_lanes(4096, 2, 0) == 4096  # no cap (a GPU, or asked for)
