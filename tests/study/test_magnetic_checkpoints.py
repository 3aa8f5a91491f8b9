"""Checkpoints and ``--resume`` of the magnetic kinds' Monte Carlo (aerostab.study.kinds.magnetic).

An interrupted run, resumed, must give the per-realisation records of an uninterrupted run bit
for bit, computing only the chunks that were missing; a checkpoint of other inputs is refused
with the dotted key that differs (a StudyError; tests/study/test_resume_messages.py has more); the CLI
passes ``--resume`` through. Tiny runs: 4 s of
detumbling, 3 realisations per case, chunks of 2 lanes (one compiled function for every run).
"""

import copy
import json

import numpy as np
import pytest
import yaml
from tiny_studies import TINY_BDOT

from aerostab import cli
from aerostab.montecarlo import CheckpointMismatchError
from aerostab.study import StudyError, load_study
from aerostab.study.kinds.base import RunContext
from aerostab.study.kinds.magnetic import runner as magnetic
from aerostab.study.kinds.magnetic.runner import run_detumbling_cases

#: Two groups (the gain differs): cases a and b share a model (6 lanes: chunks 0-2, 2-4, 4-6; case
#: b's realisation 0 is lane 3), case c runs alone (3 lanes: chunks 0-2, 2-3). Random tip-off
#: directions and the default magnetometer noise, so both random streams matter.
STUDY = {
    "name": "test-bdot-checkpoints",
    **TINY_BDOT,
    "cases": [
        {"label": "a"},
        {"label": "b", "initial.rates.magnitude_deg_s": 40.0},
        {"label": "c", "control.bdot.gain": 4.0e4},
    ],
}

#: Chunk calls of a whole run: 3 for cases a and b, 2 for case c.
N_CHUNKS = 5

PER_REALISATION = (
    "time_s",
    "rate_deg_s",
    "alpha_deg",
    "kinetic_energy_J",
    "dipole_A_m2",
    "final_state",
    "failed",
    "initial_rates_deg_s",
    "damping_time_s",
    "spun_up",
    "final_rate_deg_s",
)


def _context(tmp_path, resume=False, folder="checkpoint"):
    return RunContext(
        out_dir=tmp_path / "out", final_dir=tmp_path / "out", checkpoint_dir=tmp_path / folder, resume=resume
    )


def _counting_runner(monkeypatch, fail_on=None):
    """Replace the chunk runner by one that counts its calls and raises on call ``fail_on``."""
    real, calls = magnetic._run_chunk, []

    def runner(*args, **kwargs):
        calls.append(len(calls) + 1)
        if len(calls) == fail_on:
            raise RuntimeError("interrupted on purpose")
        return real(*args, **kwargs)

    monkeypatch.setattr(magnetic, "_run_chunk", runner)
    return calls


def _assert_same_bits(runs, reference):
    assert [run.label for run in runs] == [run.label for run in reference]
    for run, expected in zip(runs, reference, strict=True):
        for name in PER_REALISATION:
            np.testing.assert_array_equal(getattr(run, name), getattr(expected, name), err_msg=f"{run.label}: {name}")


@pytest.fixture(scope="module")
def cases():
    return load_study(STUDY).cases


@pytest.fixture(scope="module")
def reference(cases, tmp_path_factory):
    """An uninterrupted run without checkpoints."""
    tmp_path = tmp_path_factory.mktemp("reference")
    context = RunContext(out_dir=tmp_path, final_dir=tmp_path, checkpoint_dir=None)
    return run_detumbling_cases(cases, context, "bdot")


def test_reference_is_a_real_monte_carlo(reference):
    """Sanity of what the resume test compares: distinct draws, noise and two groups."""
    assert [run.rate_deg_s.shape[0] for run in reference] == [3, 3, 3]
    a, b, c = reference
    np.testing.assert_allclose(np.linalg.norm(a.initial_rates_deg_s, axis=1), 20.0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(b.initial_rates_deg_s, axis=1), 40.0, rtol=1e-12)
    assert len({tuple(row) for row in a.initial_rates_deg_s}) == 3  # random directions
    assert not np.array_equal(a.final_state, c.final_state)  # the gain differs
    assert a.time_s[0] == 0.0 and a.time_s[-1] == pytest.approx(4.0) and not np.any(a.failed)


def test_interrupted_run_resumes_to_the_same_bits(cases, reference, tmp_path, monkeypatch):
    _counting_runner(monkeypatch, fail_on=3)
    with pytest.raises(RuntimeError, match="interrupted on purpose"):
        run_detumbling_cases(cases, _context(tmp_path), "bdot")
    folder = tmp_path / "checkpoint"
    assert sorted(p.name for p in (folder / "group_0").iterdir()) == ["chunk_0_2.npz", "chunk_2_4.npz", "manifest.json"]
    assert sorted(p.name for p in (folder / "group_1").iterdir()) == ["manifest.json"]
    with np.load(folder / "group_0" / "chunk_2_4.npz") as chunk:
        np.testing.assert_array_equal(chunk["indices"], [2, 3])  # lanes of the group
        np.testing.assert_array_equal(chunk["cases"], [0, 1])  # a's realisation 2, b's realisation 0
        np.testing.assert_array_equal(chunk["realisations"], [2, 0])
        expected = np.stack([reference[0].rate_deg_s[2], reference[1].rate_deg_s[0]])
        np.testing.assert_array_equal(chunk["rate_deg_s"], expected)
    manifest = json.loads((folder / "group_0" / "manifest.json").read_text())
    assert manifest["chunk_size"] == 2 and manifest["lanes"] == 6 and len(manifest["fingerprint"]) == 16
    assert manifest["inputs"]["cases.1.initial.rates.magnitude_deg_s"] == 40.0
    assert manifest["inputs"]["montecarlo.seed"] == 11 and "detumbling.rate_threshold_deg_s" not in manifest["inputs"]

    # resumed: the three missing chunks only (4-6 of a and b, both of c), the same bits
    calls = _counting_runner(monkeypatch)
    resumed = run_detumbling_cases(cases, _context(tmp_path, resume=True), "bdot")
    assert len(calls) == 3
    _assert_same_bits(resumed, reference)

    # everything checkpointed: nothing computed; a new damping threshold only judges the records again
    calls = _counting_runner(monkeypatch)
    judged = load_study(STUDY, ["detumbling.rate_threshold_deg_s=50"]).cases
    again = run_detumbling_cases(judged, _context(tmp_path, resume=True), "bdot")
    assert calls == []
    for run, expected in zip(again, reference, strict=True):
        np.testing.assert_array_equal(run.rate_deg_s, expected.rate_deg_s)
        np.testing.assert_array_equal(run.damping_time_s, 0.0)  # below 50 °/s from the start

    # without resume the folder starts over: the old chunks are gone before anything is computed
    _counting_runner(monkeypatch, fail_on=1)
    with pytest.raises(RuntimeError, match="interrupted on purpose"):
        run_detumbling_cases(cases, _context(tmp_path, resume=False), "bdot")
    assert sorted(p.name for p in (folder / "group_0").iterdir()) == ["manifest.json"]


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["control.bdot.gain=3e4"], "control.bdot.gain: the checkpoint was made with 20000, got 30000"),
        (["montecarlo.seed=12"], "montecarlo.seed: the checkpoint was made with 11, got 12"),
        (["montecarlo.chunk_size=3"], "--resume: the checkpoint's chunk_size is 2, this run's 3"),
        (["magnetometer.noise_std_nT=100"], "magnetometer.noise_std_nT: the checkpoint was made with 1500, got 100"),
    ],
)
def test_resume_with_other_inputs_names_what_differs(cases, tmp_path, monkeypatch, overrides, expected):
    _counting_runner(monkeypatch, fail_on=2)
    with pytest.raises(RuntimeError, match="interrupted on purpose"):
        run_detumbling_cases(cases, _context(tmp_path), "bdot")
    calls = _counting_runner(monkeypatch)
    changed = load_study(STUDY, overrides).cases
    with pytest.raises(StudyError, match="different run") as error:
        run_detumbling_cases(changed, _context(tmp_path, resume=True), "bdot")
    assert isinstance(error.value, CheckpointMismatchError)
    assert error.value.issues[1:] == [expected]
    assert calls == []  # refused before anything ran


def test_resume_with_other_cases_names_the_case(cases, tmp_path, monkeypatch):
    _counting_runner(monkeypatch, fail_on=2)
    with pytest.raises(RuntimeError, match="interrupted on purpose"):
        run_detumbling_cases(cases, _context(tmp_path), "bdot")
    study = copy.deepcopy(STUDY)
    study["cases"][1]["initial.rates.magnitude_deg_s"] = 50.0
    with pytest.raises(StudyError) as error:
        run_detumbling_cases(load_study(study).cases, _context(tmp_path, resume=True), "bdot")
    assert error.value.issues[1:] == ["cases.1.initial.rates.magnitude_deg_s: the checkpoint was made with 40, got 50"]


def test_cli_documents_resume_and_passes_it_through(tmp_path, monkeypatch, capsys):
    assert cli.main(["run", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert "--resume" in help_text and "continue an interrupted Monte Carlo run from its checkpoint" in help_text

    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(STUDY, sort_keys=False, allow_unicode=True), encoding="utf-8")
    out = tmp_path / "out"
    command = ["run", str(path), "--out", str(out), "--no-progress"]
    _counting_runner(monkeypatch, fail_on=4)
    assert cli.main(command) == 1  # the internal error of the interrupted chunk
    assert not out.exists() and (tmp_path / ".out.checkpoint" / "group_0" / "chunk_4_6.npz").exists()
    calls = _counting_runner(monkeypatch)
    assert cli.main([*command, "--resume"]) == 0
    assert len(calls) == N_CHUNKS - 3  # the two chunks of case c
    assert json.loads((out / "provenance.json").read_text())["resume"] is True
    assert not (tmp_path / ".out.checkpoint").exists()  # removed after the complete run
    with np.load(out / "samples.npz") as samples:
        assert samples["damping_time_s"].shape == (3, 3)
