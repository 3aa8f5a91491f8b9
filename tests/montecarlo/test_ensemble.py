"""Chunked, sharded, checkpointed Monte Carlo runner (docs/models.md#monte-carlo-conventions): the
same bits whatever the chunk size, device count or interruptions, one compilation for all chunks,
failures reported, and an independent check against a plain loop of :func:`aerostab.simulate.simulate`."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import aerostab as A
from aerostab.environment import CircularOrbit, Environment
from aerostab.montecarlo import ensemble
from aerostab.montecarlo.checkpoints import CheckpointMismatchError
from aerostab.montecarlo.chunk_store import FIELDS
from aerostab.montecarlo.dispersions import AngleDispersion, NormalRates, TipOff, realisation_key
from aerostab.montecarlo.driver import run_ensemble, run_ensemble_stored
from aerostab.montecarlo.ensemble import (
    BYTES_PER_REALISATION,
    choose_chunk_size,
    run_realisations,
)
from aerostab.simulate import Integrator, simulate

SEED = 7
N = 24
HORIZON_S = 300.0
INTEGRATOR = Integrator(step_s=2.0)


def build():
    """samsat-qb50 at 330 km (aerodynamic + gravity-gradient torques), Fig.-3-like tip-off, random plane."""
    orbit = CircularOrbit(330e3, np.deg2rad(51.6), 0.4, corotation=False)
    model = A.AttitudeModel(
        A.spacecraft_from_preset("samsat-qb50"),
        Environment(orbit),
        (A.AerodynamicTorque(), A.GravityGradientTorque()),
    )
    tip_off = TipOff(NormalRates(np.deg2rad([2.5, 2.5, 2.5])), AngleDispersion(np.deg2rad(15.0), plane="random"))
    return model, tip_off


def run(n=N, **options):
    model, tip_off = build()
    return run_ensemble(model, tip_off, SEED, n, HORIZON_S, INTEGRATOR, progress=False, **options)


def assert_same_bits(result, reference, rows=None):
    reference_arrays = reference.arrays() if hasattr(reference, "arrays") else reference
    arrays = result.arrays() if hasattr(result, "arrays") else result
    for name, values in arrays.items():
        expected = reference_arrays[name] if rows is None else reference_arrays[name][rows]
        np.testing.assert_array_equal(values, expected, err_msg=name, strict=True)


@pytest.fixture(scope="module")
def reference():
    """All 24 realisations in one chunk of 24 lanes."""
    return run(chunk_size=24)


def test_reference_run_is_sane(reference):
    assert reference.n_realisations == N and reference.n_failed == 0 and reference.chunk_size == 24
    assert np.all((reference.alpha_max_rad >= np.deg2rad(15.0) - 1e-9) & (reference.alpha_max_rad <= np.pi))
    assert np.all((reference.alpha_max_time_s >= 0.0) & (reference.alpha_max_time_s <= HORIZON_S))
    assert reference.final_state.shape == (N, 9) and reference.initial_rates_rad_s.shape == (N, 3)
    assert np.ptp(reference.plane_angle_rad) > 1.0 and np.all(reference.crossings > 0)
    assert len(np.unique(reference.initial_rates_rad_s[:, 0])) == N  # every realisation its own draw


@pytest.mark.parametrize("chunk_size", [4, 7, 9, 13])
def test_same_bits_whatever_the_chunk_size(reference, chunk_size):
    result = run(chunk_size=chunk_size)
    assert len(result.computed_chunks) == -(-N // chunk_size)
    assert_same_bits(result, reference)


def test_five_chunks_compile_once(reference, monkeypatch):
    draw = eqx.debug.assert_max_traces(ensemble._draw_initial_states, max_traces=1)
    integrate = eqx.debug.assert_max_traces(ensemble._integrate_sharded, max_traces=1)
    monkeypatch.setattr(ensemble, "_draw_initial_states_jit", eqx.filter_jit(draw))
    monkeypatch.setattr(ensemble, "_integrate_sharded_jit", eqx.filter_jit(integrate))
    result = run(n=18, chunk_size=4)  # 4 + 4 + 4 + 4 + 2 (padded to 4 lanes)
    assert result.computed_chunks == ((0, 4), (4, 8), (8, 12), (12, 16), (16, 18))
    assert eqx.debug.get_num_traces(draw) == eqx.debug.get_num_traces(integrate) == 1
    assert_same_bits(result, reference, rows=slice(0, 18))


def test_realisation_replayed_alone(reference):
    model, tip_off = build()
    alone = run_realisations(model, tip_off, SEED, [13], HORIZON_S, INTEGRATOR, chunk_size=4)
    assert_same_bits(alone, reference, rows=[13])


def test_against_a_plain_loop_of_simulate(reference):
    """Independent of the engine: keys, draws, initial states and runs one by one, unbatched."""
    model, tip_off = build()
    simulate_one = eqx.filter_jit(simulate)
    for index in range(16):
        alpha0, plane, rates = tip_off.sample(realisation_key(SEED, "tip_off", index))
        y0 = A.initial_state(model, alpha0, rates, rates_frame="orbital", plane_angle_rad=plane)
        result = simulate_one(model, y0, HORIZON_S, INTEGRATOR)
        np.testing.assert_array_equal(np.asarray(rates), reference.initial_rates_rad_s[index])
        assert float(plane) == reference.plane_angle_rad[index] and float(alpha0) == reference.alpha0_rad[index]
        np.testing.assert_allclose(float(result.alpha_max_rad), reference.alpha_max_rad[index], rtol=0, atol=1e-12)
        np.testing.assert_allclose(float(result.alpha_max_time_s), reference.alpha_max_time_s[index], atol=1e-8)
        np.testing.assert_allclose(np.asarray(result.final_state), reference.final_state[index], rtol=0, atol=1e-12)
        assert int(result.crossings) == reference.crossings[index]


def test_failed_realisations_are_counted_and_kept():
    """A non-finite tip-off rate (injected past the dispersion's checks) fails every realisation."""
    model, tip_off = build()
    broken = eqx.tree_at(lambda t: t.rates.three_sigma_rad_s, tip_off, jnp.array([np.nan, 0.04, 0.04]))
    with pytest.warns(RuntimeWarning, match="8 of 8 realisations failed"):
        result = run_ensemble(model, broken, SEED, 8, HORIZON_S, INTEGRATOR, chunk_size=4, progress=False)
    assert result.n_failed == 8 and result.failed.shape == (8,) and np.all(result.failed)
    assert np.all(np.isnan(result.alpha_max_rad)) and np.all(np.isnan(result.initial_rates_rad_s[:, 0]))
    np.testing.assert_array_equal(result.failed_indices, np.arange(8))


def test_interrupted_run_resumes_without_redoing_chunks(reference, tmp_path):
    checkpoints = tmp_path / "chunks"
    finished = []

    def interrupt_after_two(start, stop):
        finished.append((start, stop))
        if len(finished) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(n=18, chunk_size=4, checkpoint_dir=checkpoints, fingerprint="study-a", on_chunk=interrupt_after_two)
    assert sorted(p.name for p in checkpoints.iterdir()) == ["chunk_0_4.npz", "chunk_4_8.npz", "manifest.json"]
    manifest = json.loads((checkpoints / "manifest.json").read_text())
    assert (manifest["seed"], manifest["n_realisations"], manifest["chunk_size"]) == (SEED, 18, 4)

    # a different run must not be mixed in: seed, size, chunking or fingerprint differ
    for changes in ({"n": 20}, {"fingerprint": "study-b"}, {"chunk_size": 6}):
        options = dict(n=18, chunk_size=4, fingerprint="study-a") | changes
        with pytest.raises(CheckpointMismatchError, match="different run"):
            run(checkpoint_dir=checkpoints, resume=True, **options)
    model, tip_off = build()
    with pytest.raises(CheckpointMismatchError, match="seed"):
        run_ensemble(model, tip_off, SEED + 1, 18, HORIZON_S, INTEGRATOR, chunk_size=4, progress=False,
                     checkpoint_dir=checkpoints, resume=True, fingerprint="study-a")  # fmt: skip

    # resume (chunk size taken from the manifest): only the three missing chunks are computed
    resumed = run(n=18, checkpoint_dir=checkpoints, resume=True, fingerprint="study-a")
    assert resumed.loaded_chunks == ((0, 4), (4, 8))
    assert resumed.computed_chunks == ((8, 12), (12, 16), (16, 18))
    assert_same_bits(resumed, reference, rows=slice(0, 18))
    again = run(n=18, checkpoint_dir=checkpoints, resume=True, fingerprint="study-a")
    assert again.computed_chunks == () and len(again.loaded_chunks) == 5
    assert_same_bits(again, reference, rows=slice(0, 18))

    # without resume the folder starts over
    fresh = run(n=8, chunk_size=4, checkpoint_dir=checkpoints, fingerprint="study-c")
    assert fresh.loaded_chunks == () and sorted(p.name for p in checkpoints.iterdir()) == [
        "chunk_0_4.npz",
        "chunk_4_8.npz",
        "manifest.json",
    ]


def test_schedule_groups_realisations_of_similar_tip_off_rate(reference, monkeypatch):
    """Chunks hold realisations sorted by |ω0| (within windows); the order is a permutation."""
    _, tip_off = build()
    rate = np.linalg.norm(reference.initial_rates_rad_s, axis=1)
    order = ensemble.schedule(tip_off, SEED, N, 4)
    assert sorted(order.tolist()) == list(range(N))
    assert np.all(np.diff(rate[order]) >= 0.0)
    monkeypatch.setattr(ensemble, "SCHEDULE_WINDOW", 8)
    windowed = ensemble.schedule(tip_off, SEED, N, 4)
    for start in range(0, N, 8):
        window = windowed[start : start + 8]
        assert sorted(window.tolist()) == list(range(start, min(start + 8, N)))
        assert np.all(np.diff(rate[window]) >= 0.0)


def test_checkpoint_of_other_realisations_is_refused(tmp_path):
    checkpoints = tmp_path / "chunks"
    run(n=8, chunk_size=4, checkpoint_dir=checkpoints, fingerprint="study-a")
    path = checkpoints / "chunk_0_4.npz"
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["indices"] = arrays["indices"][::-1]
    np.savez(path, **arrays)
    with pytest.raises(CheckpointMismatchError, match="other realisations"):
        run(n=8, chunk_size=4, checkpoint_dir=checkpoints, resume=True, fingerprint="study-a")


def test_chunk_size_from_memory_budget():
    per = BYTES_PER_REALISATION
    assert choose_chunk_size(10_000, 1, 100 * per) == 100
    assert choose_chunk_size(10_000, 4, 101 * per) == 404  # per-device budget, multiple of 4
    assert choose_chunk_size(10_000, 3, 10 * per, max_chunk_size=20) == 18
    assert choose_chunk_size(10, 4, 2**30) == 12  # never beyond the ensemble (rounded up to devices)
    assert choose_chunk_size(10_000, 2, 1) == 2  # at least one realisation per device
    assert choose_chunk_size(10**6, 4) == ensemble.DEFAULT_MAX_CHUNK_SIZE  # the cache bounds the batches instead
    with pytest.raises(ValueError):
        choose_chunk_size(0, 1)


TWO_DEVICE_SCRIPT = """
import sys
import numpy as np
from aerostab.compilation import configure_cpu_backend
configure_cpu_backend(2)  # as the CLI does on a 2-core machine (the fusion flag is inherited)
import jax
sys.path.insert(0, {here!r})
import test_ensemble as t
assert len(jax.local_devices()) == 2, jax.local_devices()
result = t.run(chunk_size=8)  # 8 lanes: 4 on each device
assert result.n_devices == 2
reference = np.load({reference!r})
t.assert_same_bits(result, dict(reference))
print("two devices: same bits")
"""


def test_same_bits_on_two_devices(reference, tmp_path):
    reference_file = tmp_path / "one_device.npz"
    np.savez(reference_file, **reference.arrays())
    script = TWO_DEVICE_SCRIPT.format(here=str(Path(__file__).parent), reference=str(reference_file))
    env = dict(os.environ, JAX_ENABLE_X64="1")
    env.pop("JAX_NUM_CPU_DEVICES", None)
    cache_dir = jax.config.jax_compilation_cache_dir
    if cache_dir:
        env.update(JAX_COMPILATION_CACHE_DIR=cache_dir, JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0.5")
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script)], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "same bits" in done.stdout


# --------------------------------------------------------------------------------------------
# The stored run: the same chunks kept only in the chunk files (montecarlo/chunk_store.py)


def run_stored(directory, n=N, **options):
    model, tip_off = build()
    return run_ensemble_stored(
        model, tip_off, SEED, n, HORIZON_S, INTEGRATOR, checkpoint_dir=directory, progress=False, **options
    )


def test_stored_run_reads_back_the_in_memory_bits(reference, tmp_path, monkeypatch):
    """Windows of 8 (three of them, the last short of nothing; chunks of 4 and 5 lanes) read back in
    realisation order equal the one-chunk run held in memory, field by field and window by window."""
    monkeypatch.setattr(ensemble, "SCHEDULE_WINDOW", 8)
    for chunk_size, windows in ((4, [0, 8, 16]), (5, [0, 5, 10, 15, 20])):
        store = run_stored(tmp_path / str(chunk_size), chunk_size=chunk_size)
        assert store.window == 8 // chunk_size * chunk_size and store.n_failed == 0
        assert len(list((tmp_path / str(chunk_size)).glob("chunk_*.npz"))) == len(store.bounds) == -(-N // chunk_size)
        for name in FIELDS:
            np.testing.assert_array_equal(store.field(name), getattr(reference, name), err_msg=name, strict=True)
        seen = [first for first, _ in store.windows("alpha_max_rad")]
        assert seen == windows
        for first, rows in store.windows("final_state"):
            np.testing.assert_array_equal(rows, reference.final_state[first : first + len(rows)], strict=True)


def test_stored_run_resumes_from_its_chunk_files(reference, tmp_path):
    stored = []

    def interrupt_after_two(start, stop):
        stored.append((start, stop))
        if len(stored) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_stored(tmp_path, chunk_size=4, on_chunk=interrupt_after_two, fingerprint="a")
    store = run_stored(tmp_path, chunk_size=4, resume=True, fingerprint="a")
    assert sorted(store.loaded_chunks) == sorted(stored) and len(store.computed_chunks) == N // 4 - 2
    for name in FIELDS:
        np.testing.assert_array_equal(store.field(name), getattr(reference, name), err_msg=name, strict=True)


def test_stored_run_needs_a_folder():
    with pytest.raises(ValueError, match="checkpoint_dir"):
        run_stored(None)


def test_a_chunk_wider_than_its_batch_runs_in_batches_of_one_program(reference, monkeypatch):
    """One chunk of 24 in batches of 8 lanes per device (the cache's cap): three calls of one compiled
    program (the last not padded), the bits of the one-batch run."""
    batches = []
    run_batch = ensemble._run_batch

    def counted(placed, indices, lanes, *args):
        batches.append((len(indices), lanes))
        return run_batch(placed, indices, lanes, *args)

    monkeypatch.setattr(ensemble, "_run_batch", counted)
    result = run(chunk_size=24, lanes_per_device=8)
    devices = result.n_devices
    assert result.computed_chunks == ((0, 24),)
    assert {lanes for _, lanes in batches} == {8 * devices}
    assert sum(count for count, _ in batches) == 24 and len(batches) == -(-24 // (8 * devices))
    assert_same_bits(result, reference)
