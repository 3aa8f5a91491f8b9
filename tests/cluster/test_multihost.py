"""``--cluster jax`` (multi-host JAX): two processes of ``aerostab run`` on a loopback coordinator give
the bits of one process, the worker writes nothing, an error in the worker stops the run; the
option, the environment and the rows of a round in isolation. The reference is always the same
study run in this process (the single-process path), never recorded outputs.

The two processes run the tiny study of test_cluster.py (256 realisations, 8 chunks), each in a
folder of its own with the same ``--out out``, so that anything the worker wrote would show.
"""

import copy
import os
import socket
import subprocess
import sys

import numpy as np
import pytest
import yaml
from test_cluster import STUDY, TEST_CACHE, assert_same_samples, samples

import aerostab
from aerostab import cli
from aerostab.cluster import (
    ALLOWED_FORMS,
    ClusterConnectionError,
    ClusterOptionError,
    multihost,
    multihost_rows,
    parse_cluster_option,
)
from aerostab.montecarlo.ensemble import FIELDS, ChunkJob
from aerostab.montecarlo.envelopes import EnvelopeJob
from aerostab.simulate import Integrator

#: Variables of a launcher (SLURM, Open MPI) or a coordinator that the test processes must not inherit.
FOREIGN = (
    "SLURM_",
    "OMPI_",
    "PMI_",
    "PMIX_",
    "JAX_COORDINATOR",
    "JAX_LOCAL_DEVICE_IDS",
    "AEROSTAB_NUM_",
    "AEROSTAB_PROCESS_",
)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def clean_environment(**extra) -> dict:
    env = {key: value for key, value in os.environ.items() if not key.startswith(FOREIGN)}
    return {**env, "AEROSTAB_JAX_CACHE_DIR": TEST_CACHE, **extra}


def study_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(STUDY, sort_keys=False), encoding="utf-8")
    return path


def launch(tmp_path, extra_by_process=({}, {})):
    """``aerostab run tiny.yaml --cluster jax --out out`` in process folders ``process0``, ``process1``."""
    study, port = study_file(tmp_path), free_port()
    processes = []
    for index, extra in enumerate(extra_by_process):
        folder = tmp_path / f"process{index}"
        folder.mkdir()
        env = clean_environment(
            JAX_COORDINATOR_ADDRESS=f"127.0.0.1:{port}",
            AEROSTAB_NUM_PROCESSES=str(len(extra_by_process)),
            AEROSTAB_PROCESS_ID=str(index),
            AEROSTAB_JAX_INIT_TIMEOUT_S="120",
            **extra,
        )
        command = [sys.executable, "-m", "aerostab.cli", "run", str(study), "--out", "out", "--no-progress"]
        processes.append(
            subprocess.Popen(
                [*command, "--cluster", "jax"],
                cwd=folder,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
        )
    return processes


def finish(processes, timeout_s=300):
    """``(status, stdout, stderr)`` of each process; all are killed if one outlives ``timeout_s``."""
    try:
        return [(process.wait(timeout=timeout_s), *process.communicate()) for process in processes]
    except subprocess.TimeoutExpired:
        for process in processes:
            process.kill()
        outputs = [process.communicate() for process in processes]
        pytest.fail(f"--cluster jax: the processes did not finish in {timeout_s} s: {outputs}")


def test_two_processes_give_the_bits_of_one_and_the_worker_writes_nothing(tmp_path):
    processes = launch(tmp_path)
    reference = samples(aerostab.run_study(copy.deepcopy(STUDY), out=tmp_path / "reference").out_dir)  # meanwhile
    (status0, out0, err0), (status1, out1, err1) = finish(processes)
    assert (status0, status1) == (0, 0), (err0, err1)
    assert_same_samples(samples(tmp_path / "process0" / "out"), reference, "--cluster jax, 2 processes")
    assert sorted(os.listdir(tmp_path / "process0")) == ["out"]  # the checkpoints were removed
    assert os.listdir(tmp_path / "process1") == []  # the worker wrote nothing, not even its --out
    assert "cluster-tiny: wrote out" in out0 and "wrote" not in out1
    # each process computed half of the chunks, and compiled nothing after its first
    assert "8 chunks in 1 run (process 0: 4, process 1: 4)" in err0, err0
    assert "compile events after each process's first chunk: 0" in err0, err0
    assert "process 1 of 2" in err1 and "computed 4 chunks" in err1, err1


@pytest.mark.slow  # 9 s of two JAX processes; the 2-process bit identity and the set-up errors stay in CI
def test_an_error_in_the_worker_stops_the_run_on_every_process(tmp_path):
    # another XLA configuration on process 1 (this flag's value is XLA's default: only the text differs)
    flags = f"{os.environ.get('XLA_FLAGS', '')} --xla_cpu_enable_fast_math=false".strip()
    (status0, _, err0), (status1, _, err1) = finish(launch(tmp_path, ({}, {"XLA_FLAGS": flags})))
    assert status0 == 1, err0
    assert "--cluster jax: process 1: RuntimeError: this worker's JAX configuration differs" in err0, err0
    assert "XLA_FLAGS" in err0 and "no results folder was written" in err0
    assert status1 == 0, err1
    assert not (tmp_path / "process0" / "out").exists() and os.listdir(tmp_path / "process1") == []


def test_no_coordinator_in_the_environment_exits_2_naming_the_option(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "aerostab.cli", "run", str(study_file(tmp_path)), "--out", "out", "--cluster", "jax"],
        cwd=tmp_path,
        env=clean_environment(),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert "--cluster jax: the environment does not say how to join the job" in done.stderr
    assert "JAX_COORDINATOR_ADDRESS" in done.stderr and "nothing was run" in done.stderr
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------------------
# What is checked before JAX is touched (in this process: cli.main exits 2 before any JAX call)


def run_cli_with(tmp_path, monkeypatch, capsys, **env):
    for key in [key for key in os.environ if key.startswith(FOREIGN)]:
        monkeypatch.delenv(key)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    status = cli.main(["run", str(study_file(tmp_path)), "--out", str(tmp_path / "out"), "--cluster", "jax"])
    err = capsys.readouterr().err
    assert status == 2 and "nothing was run" in err and not (tmp_path / "out").exists(), err
    return err


def test_half_the_process_variables_exit_2(tmp_path, monkeypatch, capsys):
    err = run_cli_with(tmp_path, monkeypatch, capsys, AEROSTAB_NUM_PROCESSES="2")
    assert "--cluster jax: AEROSTAB_NUM_PROCESSES is set but AEROSTAB_PROCESS_ID is not" in err


def test_a_worker_without_a_coordinator_exits_2(tmp_path, monkeypatch, capsys):
    err = run_cli_with(
        tmp_path,
        monkeypatch,
        capsys,
        JAX_COORDINATOR_ADDRESS=f"127.0.0.1:{free_port()}",  # nobody listens there
        AEROSTAB_NUM_PROCESSES="2",
        AEROSTAB_PROCESS_ID="1",
        AEROSTAB_JAX_INIT_TIMEOUT_S="1",
    )
    assert "--cluster jax: process 1 found no coordinator at JAX_COORDINATOR_ADDRESS=127.0.0.1:" in err


def test_process_0_on_a_port_in_use_exits_2(tmp_path, monkeypatch, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        err = run_cli_with(
            tmp_path,
            monkeypatch,
            capsys,
            JAX_COORDINATOR_ADDRESS=f"127.0.0.1:{port}",
            AEROSTAB_NUM_PROCESSES="2",
            AEROSTAB_PROCESS_ID="0",
        )
    assert f"--cluster jax: process 0 cannot listen on port {port}" in err


# ------------------------------------------------------------------------------------------------
# The option, the environment, the devices, the rows (no processes)


def test_jax_is_a_form_of_the_option_beside_the_others():
    option = parse_cluster_option(" jax ")
    assert option.multihost and not option.is_local and option.address is None
    assert not parse_cluster_option("local:2").multihost and not parse_cluster_option("host:8786").multihost
    assert "jax (multi-host JAX" in ALLOWED_FORMS
    for text in ("jax:", "JAX", "jax:0"):
        with pytest.raises(ClusterOptionError, match="--cluster"):
            parse_cluster_option(text)


@pytest.mark.parametrize(
    ("env", "expected"),
    [
        ({}, {"initialization_timeout": 300}),
        (
            {"AEROSTAB_NUM_PROCESSES": "4", "AEROSTAB_PROCESS_ID": "3", "AEROSTAB_JAX_INIT_TIMEOUT_S": "20"},
            {"initialization_timeout": 20, "num_processes": 4, "process_id": 3},
        ),
    ],
)
def test_distributed_parameters(env, expected):
    assert multihost.distributed_parameters(env) == expected


@pytest.mark.parametrize(
    ("env", "named"),
    [
        ({"AEROSTAB_PROCESS_ID": "0"}, "AEROSTAB_NUM_PROCESSES"),
        ({"AEROSTAB_NUM_PROCESSES": "2", "AEROSTAB_PROCESS_ID": "2"}, "must be below"),
        ({"AEROSTAB_NUM_PROCESSES": "two", "AEROSTAB_PROCESS_ID": "0"}, "AEROSTAB_NUM_PROCESSES must be an integer"),
        ({"AEROSTAB_NUM_PROCESSES": "2", "AEROSTAB_PROCESS_ID": "-1"}, "AEROSTAB_PROCESS_ID must be an integer >= 0"),
        ({"AEROSTAB_JAX_INIT_TIMEOUT_S": "0"}, "AEROSTAB_JAX_INIT_TIMEOUT_S must be an integer >= 1"),
    ],
)
def test_bad_distributed_parameters_name_the_variable(env, named):
    with pytest.raises(ClusterOptionError, match="--cluster jax") as error:
        multihost.distributed_parameters(env)
    assert named in str(error.value)


def test_cpu_devices_per_process_share_the_cores_of_a_host_and_match_across_hosts():
    assert multihost.cpu_devices_per_process([("vm|a", 2), ("vm|a", 2)]) == 1  # the loopback test
    assert multihost.cpu_devices_per_process([("n1|a", 16), ("n2|a", 16)]) == 16  # one process per host
    assert multihost.cpu_devices_per_process([("n1|a", 16), ("n1|a", 16), ("n2|a", 16)]) == 8
    assert multihost.cpu_devices_per_process([("n1|a", 8), ("n1|b", 8)]) == 8  # bound to their own cores
    assert multihost.cpu_devices_per_process([("n1|a", 1), ("n1|a", 1), ("n1|a", 1)]) == 1


def test_slurm_gpus_per_task_takes_every_gpu_the_task_sees():
    slurm = {"SLURM_GPUS_PER_TASK": "2", "CUDA_VISIBLE_DEVICES": "2,3"}
    assert multihost.slurm_gpu_ids(slurm) == [0, 1]
    assert multihost.slurm_gpu_ids({"CUDA_VISIBLE_DEVICES": "0,1"}) is None  # JAX's own choice
    assert multihost.slurm_gpu_ids({**slurm, "JAX_LOCAL_DEVICE_IDS": "1"}) is None  # the user's


def test_check_coordinator_refuses_a_bad_address():
    with pytest.raises(ClusterConnectionError, match="--cluster jax: JAX_COORDINATOR_ADDRESS must be HOST:PORT"):
        multihost.check_coordinator("127.0.0.1", 1, 1)
    multihost.check_coordinator(None, 1, 1)  # JAX detects it: nothing to check


def test_a_round_row_carries_the_bits_of_a_chunk():
    rng = np.random.default_rng(3)
    count, chunk_size = 5, 8  # a short last chunk
    layout = multihost_rows.layout_of(ChunkJob(None, None, 0, chunk_size, 1.0, Integrator()))
    assert layout == (chunk_size, tuple((name, shape, np.dtype(dtype).str) for name, (shape, dtype) in FIELDS.items()))
    arrays = {}
    for name, (shape, dtype) in FIELDS.items():
        if np.dtype(dtype) == np.bool_:
            arrays[name] = rng.random((count, *shape)) < 0.5
        elif np.dtype(dtype).kind == "f":
            values = rng.standard_normal((count, *shape))
            values.reshape(-1)[0] = np.nan  # NaN payload bits pass unchanged
            arrays[name] = values
        else:
            arrays[name] = rng.integers(-(2**40), 2**40, (count, *shape), dtype=dtype)
    row = multihost_rows.pack(multihost_rows.DONE, layout, arrays, count=count, compute_s=1.25, compile_events=3)
    assert row.dtype == np.uint8 and row.size == multihost_rows.row_bytes(layout)
    header, got, text = multihost_rows.unpack(row, layout)
    assert header == {"status": multihost_rows.DONE, "count": count, "compute_s": 1.25, "compile_events": 3}
    assert text == "" and sorted(got) == sorted(FIELDS)
    for name, values in arrays.items():
        assert got[name].dtype == values.dtype and got[name].tobytes() == values.tobytes(), name

    failed = multihost_rows.pack(multihost_rows.FAILED, layout, text="process 1: ValueError: bad é")
    assert multihost_rows.unpack(failed, layout)[1:] == (None, "process 1: ValueError: bad é")
    assert multihost_rows.unpack(multihost_rows.pack(multihost_rows.IDLE, layout), layout)[1:] == (None, "")

    envelopes = EnvelopeJob(None, None, 0, chunk_size, 1.0, Integrator(), window_s=0.5, n_windows=2)
    envelope_layout = multihost_rows.layout_of(envelopes)
    assert dict((name, shape) for name, shape, _ in envelope_layout[1])["alpha_max_rad"] == (2,)
    # per realisation: α max and altitude per window (2 × 2 float64), failed (1 byte), the rates (3 float64)
    per_realisation = 4 * 8 + 1 + 3 * 8
    assert multihost_rows.row_bytes(envelope_layout) == 8 * multihost_rows.HEADER_WORDS + chunk_size * per_realisation
