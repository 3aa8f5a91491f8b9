"""``--resume`` refusals name the study's keys (a StudyError, exit 2), and a damaged chunk file is
computed again with the same bits.

Both chunked runners: the Monte Carlo ensemble (:func:`aerostab.montecarlo.driver.run_ensemble`,
kind ``alpha_max_cdf``) and the magnetic kinds (``bdot``). Tiny runs: 6 realisations over 60 s in
chunks of 2 (3 chunks), one compiled program for every run of a test module.
"""

import json

import numpy as np
import pytest
import yaml
from tiny_studies import TINY_BDOT

import aerostab as A
from aerostab import cli
from aerostab.environment import CircularOrbit, Environment
from aerostab.montecarlo import driver, ensemble
from aerostab.montecarlo.checkpoints import CheckpointMismatchError
from aerostab.montecarlo.dispersions import AngleDispersion, NormalRates, TipOff
from aerostab.montecarlo.driver import run_ensemble
from aerostab.simulate import Integrator
from aerostab.study import StudyError, load_study
from aerostab.study.kinds.base import RunContext
from aerostab.study.kinds.magnetic import runner as magnetic
from aerostab.study.kinds.magnetic.runner import run_detumbling_cases

SEED = 3
N = 6
CHUNK = 2
HORIZON_S = 60.0
INTEGRATOR = Integrator(step_s=2.0)

#: The study's values as a runner passes them (``fingerprint=study.model_dump(mode="json")``).
STUDY_VALUES = {
    "orbit": {"altitude_km": 330.0, "inclination_deg": 51.6},
    "montecarlo": {"realisations": N, "seed": SEED, "chunk_size": CHUNK},
    "environment": {"torques": ["aerodynamic", "gravity_gradient"]},
}


def _model():
    orbit = CircularOrbit(330e3, np.deg2rad(51.6), 0.4, corotation=False)
    model = A.AttitudeModel(
        A.spacecraft_from_preset("samsat-qb50"), Environment(orbit), (A.AerodynamicTorque(), A.GravityGradientTorque())
    )
    tip_off = TipOff(NormalRates(np.deg2rad([2.5, 2.5, 2.5])), AngleDispersion(np.deg2rad(15.0), plane="random"))
    return model, tip_off


def _run(checkpoints, fingerprint=STUDY_VALUES, **options):
    model, tip_off = _model()
    return run_ensemble(
        model,
        tip_off,
        SEED,
        N,
        HORIZON_S,
        INTEGRATOR,
        chunk_size=CHUNK,
        checkpoint_dir=checkpoints,
        fingerprint=fingerprint,
        progress=False,
        **options,
    )


def _interrupted(checkpoints, fingerprint=STUDY_VALUES, after=1):
    """A run stopped after ``after`` chunks (its checkpoint folder stays)."""

    def stop(start, stop):
        if stop >= after * CHUNK:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(checkpoints, fingerprint, on_chunk=stop)


def _changed(**sections):
    values = json.loads(json.dumps(STUDY_VALUES))
    for section, changes in sections.items():
        values[section] = {**values.get(section, {}), **changes}
    return values


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("reference") / "chunks")


# --------------------------------------------------------------------------------------------
# The ensemble


def test_the_manifest_keeps_the_study_by_dotted_key(tmp_path):
    _interrupted(tmp_path / "chunks")
    manifest = json.loads((tmp_path / "chunks" / "manifest.json").read_text())
    assert manifest["inputs"] == {
        "orbit.altitude_km": 330.0,
        "orbit.inclination_deg": 51.6,
        "montecarlo.realisations": N,
        "montecarlo.seed": SEED,
        "montecarlo.chunk_size": CHUNK,
        "environment.torques": ["aerodynamic", "gravity_gradient"],
    }
    assert len(manifest["fingerprint"]) == 16 and manifest["fingerprint"] != manifest["model_fingerprint"]


@pytest.mark.parametrize(
    ("sections", "expected"),
    [
        (dict(orbit={"altitude_km": 380.0}), ["orbit.altitude_km: the checkpoint was made with 330, got 380"]),
        (
            dict(orbit={"altitude_km": 380.0, "inclination_deg": 97.0}),
            [
                "orbit.altitude_km: the checkpoint was made with 330, got 380",
                "orbit.inclination_deg: the checkpoint was made with 51.6, got 97",
            ],
        ),
        (
            dict(environment={"torques": ["aerodynamic"]}),
            ["environment.torques: the checkpoint was made with [aerodynamic, gravity_gradient], got [aerodynamic]"],
        ),
        (dict(analytic={"law": "rayleigh"}), ["analytic.law: the checkpoint was made with nothing, got 'rayleigh'"]),
    ],
)
def test_a_changed_study_is_refused_naming_its_keys(tmp_path, sections, expected):
    _interrupted(tmp_path / "chunks")
    with pytest.raises(StudyError) as error:
        _run(tmp_path / "chunks", _changed(**sections), resume=True)
    assert isinstance(error.value, CheckpointMismatchError)  # what the library's callers catch
    head, *lines = error.value.issues
    assert head == (
        f"--resume: the checkpoints in {tmp_path / 'chunks'} belong to a different run; resume with the same study "
        "and options, or run without --resume to start over"
    )
    assert lines == expected  # the keys only: not the hashes, not the seed of the manifest
    assert "fingerprint" not in str(error.value)


def test_manifest_entries_that_no_study_key_explains(tmp_path):
    _interrupted(tmp_path / "chunks")
    # the seed of the run differs from the study's: named as the manifest's entry, with the key
    model, tip_off = _model()
    with pytest.raises(StudyError) as error:
        run_ensemble(model, tip_off, SEED + 1, N, HORIZON_S, INTEGRATOR, chunk_size=CHUNK, progress=False,
                     checkpoint_dir=tmp_path / "chunks", resume=True,
                     fingerprint=_changed(montecarlo={"seed": SEED + 1}))  # fmt: skip
    assert error.value.issues[1:] == [f"montecarlo.seed: the checkpoint was made with {SEED}, got {SEED + 1}"]
    # the same study, another model: the model fingerprint is named (another version of the code)
    with pytest.raises(StudyError) as error:
        run_ensemble(model, tip_off, SEED, N, HORIZON_S / 2, INTEGRATOR, chunk_size=CHUNK, progress=False,
                     checkpoint_dir=tmp_path / "chunks", resume=True, fingerprint=STUDY_VALUES)  # fmt: skip
    assert len(error.value.issues) == 2
    assert error.value.issues[1].startswith("--resume: the checkpoint was made with another model")
    # a string fingerprint (no values stored): the strings are named
    _interrupted(tmp_path / "other", fingerprint="study-a")
    with pytest.raises(StudyError) as error:
        _run(tmp_path / "other", "study-b", resume=True)
    assert error.value.issues[1:] == ["--resume: the checkpoint's fingerprint is 'study-a', this run's 'study-b'"]


def test_an_unreadable_manifest_is_named(tmp_path):
    _interrupted(tmp_path / "chunks")
    manifest = tmp_path / "chunks" / "manifest.json"
    manifest.write_text('{"seed": ', encoding="utf-8")
    with pytest.raises(StudyError) as error:
        _run(tmp_path / "chunks", resume=True)
    [line] = error.value.issues
    assert line.startswith(f"--resume: {manifest} is unreadable (") and line.endswith(
        f"run without --resume (or remove {tmp_path / 'chunks'}) to start over"
    )


@pytest.mark.parametrize(
    "damage",
    [
        lambda path: path.write_bytes(path.read_bytes()[: path.stat().st_size // 2]),  # truncated
        lambda path: path.write_bytes(b""),
        lambda path: path.write_bytes(b"not a zip file at all"),
        lambda path: path.write_bytes(path.read_bytes()[:-200] + bytes(200)),  # zeroed tail: directory gone
        lambda path: path.write_bytes(path.read_bytes().replace(b"NUMPY", b"NUMPX", 1)),  # a member's header
    ],
    ids=["truncated", "empty", "garbage", "zeroed-tail", "bad-member"],
)
def test_a_damaged_chunk_is_computed_again_with_the_same_bits(tmp_path, reference, damage):
    checkpoints = tmp_path / "chunks"
    _interrupted(checkpoints, after=2)
    bad = checkpoints / "chunk_0_2.npz"
    damage(bad)
    with pytest.warns(RuntimeWarning, match=f"checkpoint {bad} is unreadable or incomplete") as record:
        resumed = _run(checkpoints, resume=True)
    assert any("computing that chunk again" in str(w.message) for w in record)
    assert resumed.loaded_chunks == ((2, 4),) and resumed.computed_chunks == ((0, 2), (4, 6))
    for name, values in resumed.arrays().items():
        np.testing.assert_array_equal(values, reference.arrays()[name], err_msg=name, strict=True)
    with np.load(bad) as data:  # written again, whole
        assert data["indices"].shape == (CHUNK,)


def test_a_chunk_of_other_realisations_is_refused_naming_the_file(tmp_path):
    checkpoints = tmp_path / "chunks"
    _interrupted(checkpoints)
    path = checkpoints / "chunk_0_2.npz"
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["indices"] = arrays["indices"][::-1]
    np.savez(path, **arrays)
    with pytest.raises(StudyError) as error:
        _run(checkpoints, resume=True)
    assert error.value.issues == [
        f"--resume: checkpoint {path} holds other realisations than this run's schedule; remove it, or run without "
        "--resume to start over"
    ]


# --------------------------------------------------------------------------------------------
# Through the CLI: kind alpha_max_cdf (ensemble) and kind bdot (magnetic)

ALPHA_STUDY = {
    "name": "test-resume-alpha",
    "kind": "alpha_max_cdf",
    "spacecraft": {"preset": "samsat-qb50"},
    "orbit": {"altitude_km": 330, "inclination_deg": 51.6},
    "environment": {"corotation": False, "torques": ["aerodynamic", "gravity_gradient"]},
    "initial": {
        "alpha0_deg": 15,
        "rates": {"frame": "orbital", "law": "normal", "three_sigma_deg_s": {"x": 0.5, "y": 2.5, "z": 2.5}},
    },
    "simulation": {"horizon_s": HORIZON_S, "step_s": 2.0},
    "montecarlo": {"realisations": N, "seed": SEED, "chunk_size": CHUNK},
    "analytic": {"law": "rayleigh"},
}


#: The chunk runners, unpatched (a test patches them once per run).
_RUN_LANES, _RUN_CHUNK = ensemble._run_lanes, magnetic._run_chunk


def _interrupt_ensemble(monkeypatch, after=1):
    """Count the ensemble's chunks; raise on the chunk after the first ``after``."""
    real, calls = _RUN_LANES, []

    def run_lanes(*args, **kwargs):
        calls.append(1)
        if len(calls) > after:
            raise RuntimeError("interrupted on purpose")
        return real(*args, **kwargs)

    monkeypatch.setattr(ensemble, "_run_lanes", run_lanes)
    return calls


def _cli_study(tmp_path, study):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False), encoding="utf-8")
    return ["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]


def test_cli_resume_of_a_changed_alpha_max_cdf_study_exits_2(tmp_path, monkeypatch, capsys):
    command = _cli_study(tmp_path, ALPHA_STUDY)
    _interrupt_ensemble(monkeypatch)
    assert cli.main(command) == 1  # the internal error of the interrupted chunk
    checkpoint = tmp_path / ".out.checkpoint" / "0"
    assert (checkpoint / "chunk_0_2.npz").exists()
    capsys.readouterr()
    calls = _interrupt_ensemble(monkeypatch, after=99)
    assert cli.main([*command, "--resume", "--set", "orbit.altitude_km=380"]) == 2
    err = capsys.readouterr().err
    assert "orbit.altitude_km: the checkpoint was made with 330, got 380" in err
    assert "internal error" not in err and calls == []
    assert not (tmp_path / "out").exists() and (checkpoint / "chunk_0_2.npz").exists()  # the checkpoint is kept


def test_cli_names_every_key_that_differs_then_resumes(tmp_path, monkeypatch, capsys):
    """The kind passes its study's values as the fingerprint; the manifest stores them by dotted key."""
    command = _cli_study(tmp_path, ALPHA_STUDY)
    _interrupt_ensemble(monkeypatch)
    assert cli.main(command) == 1
    capsys.readouterr()
    _interrupt_ensemble(monkeypatch, after=99)
    assert (
        cli.main([*command, "--resume", "--set", "orbit.altitude_km=380", "--set", "analytic.alpha_star_deg=20"]) == 2
    )
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("aerostab: ") and lines[0].endswith("3 problems in the study; nothing was run:")
    assert lines[2:] == [
        "orbit.altitude_km: the checkpoint was made with 330, got 380",
        "analytic.alpha_star_deg: the checkpoint was made with 30, got 20",
    ]
    # resumed as it was: the missing chunks are computed, the run completes
    calls = _interrupt_ensemble(monkeypatch, after=99)
    assert cli.main([*command, "--resume"]) == 0
    assert len(calls) == 2 and (tmp_path / "out" / "summary.json").exists()


def test_cli_checks_every_case_before_any_runs(tmp_path, monkeypatch, capsys):
    """A changed later case is refused before the earlier, unchanged one is even loaded."""
    study = {**ALPHA_STUDY, "cases": [{"label": "low"}, {"label": "high", "orbit.altitude_km": 400}]}
    command = _cli_study(tmp_path, study)
    _interrupt_ensemble(monkeypatch, after=N // CHUNK + 1)  # case "low" done, one chunk of "high"
    assert cli.main(command) == 1
    assert (tmp_path / ".out.checkpoint" / "1" / "chunk_0_2.npz").exists()
    capsys.readouterr()
    study["cases"][1]["orbit.altitude_km"] = 450
    command = _cli_study(tmp_path, study)
    loaded = []
    monkeypatch.setattr(driver, "_load_chunk", lambda *args: loaded.append(args))
    calls = _interrupt_ensemble(monkeypatch, after=99)
    assert cli.main([*command, "--resume"]) == 2
    err = capsys.readouterr().err
    assert "orbit.altitude_km: the checkpoint was made with 400, got 450" in err
    assert f"{tmp_path / '.out.checkpoint' / '1'}" in err
    assert calls == [] and loaded == []


BDOT_STUDY = {"name": "test-resume-bdot", **TINY_BDOT}


def _interrupt_magnetic(monkeypatch, after=1):
    real, calls = _RUN_CHUNK, []

    def runner(*args, **kwargs):
        calls.append(1)
        if len(calls) > after:
            raise RuntimeError("interrupted on purpose")
        return real(*args, **kwargs)

    monkeypatch.setattr(magnetic, "_run_chunk", runner)
    return calls


def test_cli_resume_of_a_changed_bdot_study_names_the_keys(tmp_path, monkeypatch, capsys):
    command = _cli_study(tmp_path, BDOT_STUDY)
    _interrupt_magnetic(monkeypatch)
    assert cli.main(command) == 1
    capsys.readouterr()
    calls = _interrupt_magnetic(monkeypatch, after=99)
    assert cli.main([*command, "--resume", "--set", "control.bdot.gain=3e4"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[1] == (
        f"--resume: the checkpoints in {tmp_path / '.out.checkpoint' / 'group_0'} belong to a different run; "
        "resume with the same study and options, or run without --resume to start over"
    )
    assert lines[2:] == ["control.bdot.gain: the checkpoint was made with 20000, got 30000"] and calls == []


def test_a_damaged_magnetic_chunk_is_computed_again_with_the_same_bits(tmp_path, monkeypatch):
    cases = load_study(BDOT_STUDY).cases
    reference = run_detumbling_cases(
        cases, RunContext(out_dir=tmp_path, final_dir=tmp_path, checkpoint_dir=None), "bdot"
    )
    context = RunContext(out_dir=tmp_path, final_dir=tmp_path, checkpoint_dir=tmp_path / "checkpoint", resume=False)
    _interrupt_magnetic(monkeypatch)
    with pytest.raises(RuntimeError, match="interrupted on purpose"):
        run_detumbling_cases(cases, context, "bdot")
    bad = tmp_path / "checkpoint" / "group_0" / "chunk_0_2.npz"
    bad.write_bytes(bad.read_bytes()[:100])
    calls = _interrupt_magnetic(monkeypatch, after=99)
    context = RunContext(out_dir=tmp_path, final_dir=tmp_path, checkpoint_dir=tmp_path / "checkpoint", resume=True)
    with pytest.warns(RuntimeWarning, match=f"checkpoint {bad} is unreadable or incomplete"):
        resumed = run_detumbling_cases(cases, context, "bdot")
    assert len(calls) == 2  # the damaged chunk and the missing one
    for run, expected in zip(resumed, reference, strict=True):
        for name in ("rate_deg_s", "alpha_deg", "kinetic_energy_J", "final_state", "failed", "damping_time_s"):
            np.testing.assert_array_equal(getattr(run, name), getattr(expected, name), err_msg=name)
