"""``--cluster`` on a local Dask cluster of 2 worker processes: the same bits as one process, a killed
worker retried, an interrupted driver resumed, one compilation per worker, the cases of a sweep at
once, the roll rates of a resonance map, the groups of a magnetic kind, the points of a design map,
a design gradient. The reference is always the same study run in this process (the single-process
path), never recorded outputs.

The cluster scenarios share one cluster and run in one test function: pytest-xdist's worksteal
scheduler (the suite's ``-n auto``) may split a module's tests over its workers, and each would then
start a cluster of its own. The study is that of tests/study/test_kind_alpha_max_cdf.py (same model,
horizon, step and chunk size), so that its compiled programs come from the tests' persistent cache
when that test ran first.
"""

import copy
import os
import signal
import sys
import threading
import time

import numpy as np
import pytest
import yaml

import aerostab
from aerostab import cli
from aerostab.cluster import ALLOWED_FORMS, ClusterOptionError, open_cluster, parse_cluster_option
from aerostab.compilation import usable_cores
from aerostab.montecarlo import driver

N, CHUNK = 256, 32  # 8 chunks
STUDY = {
    "name": "cluster-tiny",
    "kind": "alpha_max_cdf",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 330},
    "environment": {
        "atmosphere": {"model": "exponential", "rho0_kg_m3": 4.0e-12, "h0_km": 380, "scale_height_km": 55},
        "corotation": False,
    },
    "initial": {"alpha0_deg": 15, "rates": {"law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}}},
    "simulation": {"horizon_s": 600, "step_s": 4.0},
    "montecarlo": {"realisations": N, "seed": 5, "chunk_size": CHUNK},
    "analytic": {"law": "rayleigh", "alpha_star_deg": 30},
}
ALL_CHUNKS = {(start, min(start + CHUNK, N)) for start in range(0, N, CHUNK)}
TEST_CACHE = os.environ.get(
    "AEROSTAB_TEST_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "aerostab", "jax-tests")
)


def samples(out_dir):
    with np.load(out_dir / "samples.npz") as data:
        return {name: data[name] for name in data.files}


def assert_same_samples(got, reference, what):
    assert sorted(got) == sorted(reference), what
    for name, values in reference.items():
        assert got[name].dtype == values.dtype and got[name].shape == values.shape, (what, name)
        assert np.array_equal(got[name], values), (what, name)  # bit for bit (no NaN: no realisation fails)
        assert got[name].tobytes() == values.tobytes(), (what, name)


def run_on(cluster, out, **kwargs):
    return aerostab.run_study(copy.deepcopy(STUDY), out=out, executor=cluster, **kwargs)


def check_cli_with_an_address(cluster, reference, tmp_path, capsys):
    """(a) ``aerostab run --cluster ADDRESS``: samples.npz equal to the single-process run's."""
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(STUDY, sort_keys=False), encoding="utf-8")
    out = tmp_path / "cli"
    status = cli.main(["run", str(study), "--out", str(out), "--no-progress", "--cluster", cluster.address])
    assert status == 0, capsys.readouterr().err
    assert_same_samples(samples(out), reference, "--cluster ADDRESS")


def check_killed_worker(cluster, reference, tmp_path):
    """(b) a worker killed (SIGKILL) while it computes a chunk: the task runs again, same bits."""
    client = cluster.client
    pids = cluster.worker_pids()

    def slow_chunks():  # in each worker process: every chunk takes 0.5 s more, so one is surely running
        import time

        from aerostab.montecarlo import ensemble

        run = ensemble.run_job_chunk

        def slow(*args):
            time.sleep(0.5)
            return run(*args)

        slow.unpatched = run
        ensemble.run_job_chunk = slow

    def unpatch():
        from aerostab.montecarlo import ensemble

        ensemble.run_job_chunk = getattr(ensemble.run_job_chunk, "unpatched", ensemble.run_job_chunk)

    from aerostab.cluster.worker import running_chunks

    client.run(slow_chunks)
    outcome = {}

    def run():
        try:
            outcome["run"] = run_on(cluster, tmp_path / "killed")
        except BaseException as error:  # noqa: BLE001 - reported below
            outcome["error"] = error

    thread = threading.Thread(target=run)
    thread.start()
    killed, deadline = None, time.monotonic() + 120
    while killed is None and thread.is_alive() and time.monotonic() < deadline:
        busy = [address for address, chunks in client.run(running_chunks).items() if chunks]
        if busy:
            killed = pids[busy[0]]
            os.kill(killed, signal.SIGKILL)  # mid-task
        else:
            time.sleep(0.02)
    thread.join(timeout=300)
    assert killed is not None, "no worker was seen computing a chunk"
    assert "error" not in outcome, outcome.get("error")
    assert_same_samples(samples(outcome["run"].out_dir), reference, "a killed worker")
    client.wait_for_workers(2, timeout=120)
    assert killed not in cluster.worker_pids().values()  # its nanny started a new process
    client.run(unpatch)


def check_resume(cluster, reference, tmp_path, monkeypatch):
    """(c) the driver interrupted after two stored chunks; ``resume`` computes only the others, same bits."""
    out = tmp_path / "resumed"
    checkpoint = tmp_path / ".resumed.checkpoint" / "0"
    save_chunk, saved = driver.save_chunk, []

    def interrupt_after_two(directory, start, stop, indices, arrays):
        if len(saved) == 2:
            raise KeyboardInterrupt  # the driver stops as on Ctrl-C
        save_chunk(directory, start, stop, indices, arrays)
        saved.append((start, stop))

    with monkeypatch.context() as patch:
        patch.setattr(driver, "save_chunk", interrupt_after_two)
        with pytest.raises(KeyboardInterrupt):
            run_on(cluster, out)
    assert not out.exists()
    on_disk = {tuple(int(x) for x in p.stem.split("_")[1:]) for p in checkpoint.glob("chunk_*.npz")}
    assert on_disk == set(saved) and len(on_disk) == 2

    before = len(cluster.tasks)
    resumed = run_on(cluster, out, resume=True)
    computed = [(start, stop) for start, stop, _ in cluster.tasks[before:]]
    assert sorted(computed) == sorted(ALL_CHUNKS - on_disk)  # only the missing ones, each once
    assert_same_samples(samples(resumed.out_dir), reference, "--resume")


def check_compiles_once(cluster, tmp_path):
    """(d) in a run on warm workers no task traces or compiles (the program of that shape is kept)."""
    before = len(cluster.tasks)
    run_on(cluster, tmp_path / "warm")
    tasks = cluster.tasks[before:]
    assert len(tasks) == len(ALL_CHUNKS)
    assert {stats["devices"] for _, _, stats in tasks} == {max(1, usable_cores() // 2)}  # each its share
    by_worker = {}
    for _, _, stats in tasks:
        by_worker.setdefault(stats["pid"], []).append(stats["compile_events"])
    assert all(count == 0 for events in by_worker.values() for count in events), by_worker


def check_sweep_cases_at_once(cluster, tmp_path):
    """(e) the two cases of a sweep run on the cluster at once (a driver thread each): the bits of one process."""
    sweep = {**copy.deepcopy(STUDY), "name": "cluster-sweep", "sweep": {"orbit.altitude_km": [330, 400]}}
    reference = samples(aerostab.run_study(copy.deepcopy(sweep), out=tmp_path / "sweep-reference").out_dir)
    before = len(cluster.tasks)
    on_cluster = aerostab.run_study(copy.deepcopy(sweep), out=tmp_path / "sweep", executor=cluster)
    assert len(cluster.tasks) - before == 2 * len(ALL_CHUNKS)
    assert_same_samples(samples(on_cluster.out_dir), reference, "two cases at once")


def _resonance_map_study():
    """A short descent of studies/resonance_map.yaml: 2 roll rates × 2 chunks (those of
    tests/study/test_kind_resonance_map.py, so that its compiled programs come from the tests' cache)."""
    path = os.path.join(os.path.dirname(__file__), "..", "..", "studies", "resonance_map.yaml")
    with open(path, encoding="utf-8") as handle:
        study = yaml.safe_load(handle)
    study["simulation"] = {"horizon_s": 6000.0, "step_s": 2.0}
    study["montecarlo"] = {"realisations": 12, "seed": 3, "chunk_size": 8}
    study["initial"]["rates"]["sigma_deg_s"] = 0.6
    study["resonance_map"].update(roll_rates_deg_s=[0.1, 0.4], alpha_star_deg=60.0, window_s=1000.0)
    return study


def check_resonance_map(cluster, tmp_path):
    """(f) the roll rates of a resonance map as runs of envelope chunks on the cluster, at once: the
    per-realisation table of one process, bit for bit."""
    from aerostab.results import read_table

    table = "resonance_map_realisations.csv"
    reference = read_table(aerostab.run_study(_resonance_map_study(), out=tmp_path / "map-reference").out_dir / table)
    before = len(cluster.tasks)
    on_cluster = aerostab.run_study(_resonance_map_study(), out=tmp_path / "map", executor=cluster)
    tasks = cluster.tasks[before:]
    assert sorted((start, stop) for start, stop, _ in tasks) == [(0, 8), (8, 12), (12, 20), (20, 24)]
    got = read_table(on_cluster.out_dir / table)
    assert sorted(got) == sorted(reference)
    for name, values in reference.items():
        assert np.array_equal(got[name], values, equal_nan=values.dtype.kind == "f"), name


def _bdot_study():
    """The tiny B-dot study of tests/study/tiny_studies.py swept over the dipole limit: 2 groups (the
    sweep changes the model) × 3 realisations in chunks of 2."""
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "study"))
    from tiny_studies import TINY_BDOT

    return {**copy.deepcopy(TINY_BDOT), "name": "cluster-bdot", "sweep": {"control.bdot.max_current_A": [0.1, 0.2]}}


def check_magnetic(cluster, tmp_path):
    """(g) the chunks of the magnetic kinds' groups (DetumblingJob) on the cluster, both groups at once:
    samples.npz and the per-cycle records of one process, bit for bit."""
    from aerostab.results import read_table

    reference = aerostab.run_study(_bdot_study(), out=tmp_path / "bdot-reference")
    before = len(cluster.tasks)
    on_cluster = aerostab.run_study(_bdot_study(), out=tmp_path / "bdot", executor=cluster)
    assert sorted((start, stop) for start, stop, _ in cluster.tasks[before:]) == [(0, 2), (0, 2), (2, 3), (2, 3)]
    with np.load(reference.out_dir / "samples.npz") as expected, np.load(on_cluster.out_dir / "samples.npz") as got:
        assert sorted(got.files) == sorted(expected.files)
        for name in expected.files:
            assert np.array_equal(got[name], expected[name], equal_nan=expected[name].dtype.kind == "f"), name
    records, expected_records = (read_table(run.out_dir / "detumbling.csv") for run in (on_cluster, reference))
    for name, values in expected_records.items():
        assert np.array_equal(records[name], values, equal_nan=values.dtype.kind == "f"), name


def check_design_map(cluster):
    """(h) the points of a design's boundary map as tasks (the design problem built once per worker, on
    the worker's devices, with the driver's chunk size): the probabilities of one process, bit for bit."""
    from aerostab.study import load_study
    from aerostab.study.build import build_integrator, build_model, build_tip_off
    from aerostab.study.kinds.design_run import _boundary_map

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "study"))
    from test_kind_design_optimisation import _study

    study = _study(
        **{
            "design/variables/spacecraft.transverse_inertia_kg_m2": {"min": 0.008, "max": 0.03},
            "design/boundary_map": {"points": 2, "realisations": 128, "seed": 3},
        }
    )
    resolved = load_study(study).cases[0].study
    model, tip_off = build_model(resolved), build_tip_off(resolved.initial)
    integrator = build_integrator(resolved.simulation)
    keys = tuple(resolved.design.variables)
    lower = np.array([resolved.design.variables[key].min for key in keys])
    upper = np.array([resolved.design.variables[key].max for key in keys])
    here = _boundary_map(resolved, model, tip_off, keys, lower, upper, integrator, False)
    before = len(cluster.tasks)
    there = _boundary_map(resolved, model, tip_off, keys, lower, upper, integrator, False, cluster)
    assert len(cluster.tasks) - before == 4
    assert 0 < here["probability"].min() < 1  # informative counts
    assert there["probability"].tobytes() == here["probability"].tobytes()


def check_design_gradients(cluster):
    """(i) an evaluation of the design optimiser (values and forward-mode Jacobian) as chunk tasks, each
    worker's design problem on its own devices: the arrays of one process, bit for bit (the model, keys
    and lanes of tests/design/test_design_gradients.py)."""
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "design"))
    from test_design_gradients import KEYS, STUDY, VALUES

    from aerostab.design.problem import DesignProblem
    from aerostab.study import load_study
    from aerostab.study.build import build_integrator, build_model, build_tip_off

    study = load_study(STUDY).cases[0].study
    model, tip_off, integrator = build_model(study), build_tip_off(study.initial), build_integrator(study.simulation)
    arguments = (model, tip_off, KEYS, 7, 512, 1200.0, integrator, 256)
    here = DesignProblem(*arguments).evaluate(VALUES)
    before = len(cluster.tasks)
    there = DesignProblem(*arguments, executor=cluster).evaluate(VALUES)
    assert len(cluster.tasks) - before == 2
    assert there.cos_alpha_max.tobytes() == here.cos_alpha_max.tobytes()
    assert there.jacobian.tobytes() == here.jacobian.tobytes() and np.array_equal(there.failed, here.failed)


def test_cluster_runs_give_the_bits_of_one_process(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    reference = samples(aerostab.run_study(copy.deepcopy(STUDY), out=tmp_path / "reference").out_dir)
    assert not reference["failed"].any() and np.isfinite(reference["alpha_max_deg"]).all()
    monkeypatch.setenv("AEROSTAB_JAX_CACHE_DIR", TEST_CACHE)  # the workers inherit it: the tests' cache
    with open_cluster("local:2") as cluster:
        cluster.client.wait_for_workers(2, timeout=120)
        check_cli_with_an_address(cluster, reference, tmp_path, capsys)
        check_killed_worker(cluster, reference, tmp_path)
        check_resume(cluster, reference, tmp_path, monkeypatch)
        check_compiles_once(cluster, tmp_path)
        check_sweep_cases_at_once(cluster, tmp_path)
        check_resonance_map(cluster, tmp_path)
        check_magnetic(cluster, tmp_path)
        check_design_map(cluster)
        check_design_gradients(cluster)
    assert not cluster.started


# ------------------------------------------------------------------------------------------------
# The option itself (no cluster)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("local:2", (2, None)),
        ("local:1", (1, None)),
        ("tcp://10.0.0.5:8786", (None, "tcp://10.0.0.5:8786")),
        ("scheduler.example:8786", (None, "tcp://scheduler.example:8786")),
        ("tls://[::1]:8786", (None, "tls://[::1]:8786")),
    ],
)
def test_cluster_option_forms(text, expected):
    option = parse_cluster_option(text)
    assert (option.n_workers, option.address) == expected


@pytest.mark.parametrize("text", ["local:0", "local:x", "local", "host", "tcp://host", "host:0", "host:70000", ""])
def test_bad_cluster_option_is_refused(text):
    with pytest.raises(ClusterOptionError, match="--cluster"):
        parse_cluster_option(text)


def test_cli_bad_cluster_exits_2_naming_the_option_before_running(tmp_path, capsys):
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(STUDY, sort_keys=False), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["run", str(study), "--out", str(out), "--cluster", "local:zero"]) == 2
    err = capsys.readouterr().err
    assert "--cluster" in err and ALLOWED_FORMS in err and "'local:zero'" in err
    assert "nothing was run" in err and not out.exists()


def test_a_kind_without_chunks_runs_in_this_process_and_starts_no_cluster(tmp_path, capsys, monkeypatch):
    from aerostab.cluster import dask_executor

    def no_start(self):
        raise AssertionError("the cluster was started for a kind that sends it nothing")

    monkeypatch.setattr(dask_executor.DaskCluster, "_start", no_start)
    study = os.path.join(os.path.dirname(__file__), "..", "..", "studies", "fig5_critical_rates.yaml")
    assert cli.main(["run", study, "--out", str(tmp_path / "out"), "--cluster", "local:2"]) == 0
    assert "--cluster: the critical_rates kind ran in this process" in capsys.readouterr().err


def test_cli_unreachable_scheduler_exits_2_naming_the_option(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    from aerostab.cluster import dask_executor

    monkeypatch.setattr(dask_executor.DaskCluster, "connect_timeout_s", 1)
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(STUDY, sort_keys=False), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["run", str(study), "--out", str(out), "--no-progress", "--cluster", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "--cluster tcp://127.0.0.1:9: could not reach a Dask scheduler" in err and not out.exists()
