"""``--out`` never destroys a user's files: refusals before the run (exit 2 naming --out),
--overwrite of an earlier results folder only, stale partial folders of dead processes, and a
CLI that answers --help, list and validate without importing JAX.

Most refusals run in-process (``cli.main``) with the trajectory kind's simulation replaced by a
function that fails: a refusal must come before any simulation, so those tests cost no JAX time
and would exit 1, not 2, if the check came too late. File contents are compared byte for byte.
"""

import errno
import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aerostab import cli
from aerostab.out_dir import check_out_dir, foreign_entries, remove_stale_folders
from aerostab.study.errors import StudyError
from aerostab.study.kinds import trajectory

REPO = Path(__file__).resolve().parents[1]

STUDY = """\
name: out-study
kind: trajectory
spacecraft: {preset: samsat-qb50}
orbit: {altitude_km: 330}
initial:
  alpha0_deg: 15
  rates: {law: fixed, deg_s: {x: 0.5, y: 0.8, z: 0.8}}
simulation: {horizon_s: 120}
"""

USER_BYTES = b"t_s,value\n0,1\n\x00\xffnot aerostab's\n"


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "my.yaml"
    path.write_text(STUDY)
    return path


@pytest.fixture
def no_simulation(monkeypatch):
    """Any simulation fails loudly: a refusal must come before it (exit 2, not 1)."""

    def _must_not_run(*args, **kwargs):
        raise AssertionError("the simulation ran although --out should have been refused first")

    monkeypatch.setattr(trajectory, "run_trajectory_case", _must_not_run)


def snapshot(root: Path) -> dict:
    """Every entry under ``root``: relative path → file bytes, or the kind of a non-file."""
    entries = {}
    for top, dirs, names in os.walk(root):
        for name in dirs + names:
            full = Path(top) / name
            mode = os.lstat(full).st_mode
            key = full.relative_to(root).as_posix()
            if stat.S_ISREG(mode):
                entries[key] = full.read_bytes()
            elif stat.S_ISLNK(mode):
                entries[key] = ("link", os.readlink(full))
            else:
                entries[key] = ("dir" if stat.S_ISDIR(mode) else "other", stat.S_IFMT(mode))
    return entries


def refused(argv, capsys) -> str:
    """Run ``cli.main(argv)``, require exit status 2, return stderr (which names --out)."""
    status = cli.main(argv)
    err = capsys.readouterr().err
    assert status == 2, err
    assert "nothing was run" in err and "--out" in err, err
    assert "internal error" not in err and "Traceback" not in err
    return err


def fake_results(folder: Path, *, listed=True, extra=()) -> Path:
    """A results folder as aerostab writes one (provenance.json with aerostab_version)."""
    folder.mkdir(parents=True)
    files = ["provenance.json", "summary.json", "trajectory.csv"]
    record = {"aerostab_version": "0.1.0", **({"files": files} if listed else {})}
    (folder / "provenance.json").write_text(json.dumps(record))
    (folder / "summary.json").write_text('{"name": "old"}')
    (folder / "trajectory.csv").write_text("t_s\nold\n")
    for name in extra:
        (folder / name).write_bytes(USER_BYTES)
    return folder


def dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    try:
        os.kill(process.pid, 0)
    except ProcessLookupError:
        return process.pid
    pytest.skip("the pid of an exited process was reused at once")


# refusals before the run ----------------------------------------------------------------


def test_existing_folder_with_unrelated_files_is_untouched(tmp_path, study_file, capsys, no_simulation):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "data.csv").write_bytes(USER_BYTES)
    (sub / "summary.json").write_bytes(b"{}")  # looks a little like a result, but no provenance
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", str(sub)], capsys)
    assert f"--out {sub}: exists and is not an aerostab results folder" in err
    assert (sub / "data.csv").read_bytes() == USER_BYTES
    assert snapshot(tmp_path) == before  # no partial folder either
    refused(["run", str(study_file), "--out", str(sub), "--overwrite"], capsys)  # --overwrite does not help
    assert snapshot(tmp_path) == before


def test_existing_regular_file_is_untouched(tmp_path, study_file, capsys, no_simulation):
    notes = tmp_path / "notes.txt"
    notes.write_bytes(USER_BYTES)
    before = snapshot(tmp_path)
    for extra in ([], ["--overwrite"]):
        err = refused(["run", str(study_file), "--out", str(notes), *extra], capsys)
        assert "exists and is a file" in err
    assert notes.read_bytes() == USER_BYTES
    assert snapshot(tmp_path) == before


def test_the_study_file_itself_is_untouched(tmp_path, study_file, capsys, no_simulation, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    err = refused(["run", "my.yaml", "--out", "my.yaml", "--overwrite"], capsys)
    assert "--out my.yaml: is the study file itself" in err
    assert study_file.read_text() == STUDY
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("target", [".", "..", "./", "../here"])
def test_current_folder_and_its_parents_are_refused(tmp_path, study_file, capsys, no_simulation, monkeypatch, target):
    here = tmp_path / "here"
    here.mkdir()
    (here / "data.csv").write_bytes(USER_BYTES)
    monkeypatch.chdir(here)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", target, "--overwrite"], capsys)
    assert "the current folder" in err
    assert snapshot(tmp_path) == before


def test_empty_out_is_refused(tmp_path, study_file, capsys, no_simulation, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", ""], capsys)
    assert "--out '': empty" in err
    assert snapshot(tmp_path) == before


def test_path_under_a_regular_file_is_refused(tmp_path, study_file, capsys, no_simulation):
    notes = tmp_path / "notes.txt"
    notes.write_bytes(USER_BYTES)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", str(notes / "deeper" / "out")], capsys)
    assert f"{notes} is a file, not a folder" in err
    assert snapshot(tmp_path) == before


def test_too_long_a_name_is_refused(tmp_path, study_file, capsys, no_simulation):
    before = snapshot(tmp_path)
    for size in (250, 300):  # 250: fits alone, not with the temporary name; 300: too long anyway
        err = refused(["run", str(study_file), "--out", str(tmp_path / ("a" * size))], capsys)
        assert "too long for the file system" in err
    assert snapshot(tmp_path) == before


def test_too_long_a_path_is_refused(tmp_path, study_file, capsys, no_simulation):
    deep = tmp_path.joinpath(*(["d" * 200] * 25), "out")  # 5000 bytes: over PATH_MAX (ENAMETOOLONG)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", str(deep)], capsys)
    assert "too long for the file system" in err
    assert snapshot(tmp_path) == before  # the parents made for the probe were removed again


def test_fifo_and_symbolic_link_are_refused(tmp_path, study_file, capsys, no_simulation):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    target = fake_results(tmp_path / "real")
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    before = snapshot(tmp_path)
    assert "exists and is a FIFO" in refused(["run", str(study_file), "--out", str(fifo)], capsys)
    err = refused(["run", str(study_file), "--out", str(link), "--overwrite"], capsys)
    assert "is a symbolic link" in err
    assert snapshot(tmp_path) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through chmod 555 (see the emulated test below)")
def test_read_only_place_is_refused(tmp_path, study_file, capsys, no_simulation):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        err = refused(["run", str(study_file), "--out", str(locked / "out")], capsys)
    finally:
        locked.chmod(0o755)
    assert "cannot write in" in err
    assert list(locked.iterdir()) == []


@pytest.mark.parametrize("code", [errno.EACCES, errno.EROFS])
def test_read_only_place_is_refused_emulated(tmp_path, study_file, capsys, no_simulation, monkeypatch, code):
    """What a user without write permission (EACCES) or on a read-only file system (EROFS) gets:
    emulated by making the probe's mkdir fail, because the tests run as root, whom chmod does
    not stop."""
    real_mkdir = os.mkdir

    def mkdir(path, *args, **kwargs):
        if ".partial-" in os.fspath(path):
            raise OSError(code, os.strerror(code), os.fspath(path))
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "mkdir", mkdir)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", str(tmp_path / "new" / "out")], capsys)
    assert f"cannot write in {tmp_path / 'new'} ({os.strerror(code)})" in err
    assert snapshot(tmp_path) == before  # tmp_path/new, made for the probe, is gone again


def test_the_default_out_names_itself(tmp_path, study_file, capsys, no_simulation, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "out-study").write_bytes(USER_BYTES)
    err = refused(["run", str(study_file)], capsys)
    assert "--out results/out-study (the default): exists and is a file" in err
    assert (tmp_path / "results" / "out-study").read_bytes() == USER_BYTES


# earlier results folders ----------------------------------------------------------------


def test_second_run_is_refused_without_overwrite_and_replaces_with_it(tmp_path, study_file, capsys, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()  # an empty folder is written into
    assert cli.main(["run", str(study_file), "--out", str(out)]) == 0
    first = snapshot(out)
    record = json.loads((out / "provenance.json").read_text())
    assert record["files"] == sorted(first) and "summary.json" in first and "trajectory.csv" in first
    assert foreign_entries(out) == []
    (out / "trajectory.csv").write_bytes(b"marker of the first run\n")  # still aerostab's file
    first = snapshot(out)
    capsys.readouterr()

    with monkeypatch.context() as patch:
        patch.setattr(trajectory, "run_trajectory_case", lambda *a, **k: pytest.fail("ran although refused"))
        err = refused(["run", str(study_file), "--out", str(out)], capsys)
    assert f"--out {out}: holds the results of an earlier run; add --overwrite" in err
    assert snapshot(out) == first  # byte for byte

    assert cli.main(["run", str(study_file), "--out", str(out), "--overwrite"]) == 0
    second = snapshot(out)
    assert sorted(second) == sorted(first)
    assert second["trajectory.csv"] != b"marker of the first run\n"  # the old content is gone only now
    assert json.loads(second["provenance.json"])["overwrite"] is True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.yaml", "out"]  # no .old or .partial left


@pytest.mark.parametrize(
    ("listed", "extra", "shown"),
    [
        (True, ["mine.txt"], "mine.txt"),
        (True, ["notes.csv"], "notes.csv"),  # a type aerostab writes, but not in the files list
        (False, ["mine.txt"], "mine.txt"),  # an old folder without the list: only aerostab's types
    ],
)
def test_user_file_in_an_old_results_folder_survives_overwrite(
    tmp_path, study_file, capsys, no_simulation, listed, extra, shown
):
    out = fake_results(tmp_path / "out", listed=listed, extra=extra)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", str(out), "--overwrite"], capsys)
    assert f"holds files aerostab did not write ({shown})" in err
    assert "even with --overwrite" in err
    assert (out / extra[0]).read_bytes() == USER_BYTES
    assert snapshot(tmp_path) == before


def test_subfolder_in_an_old_results_folder_survives_overwrite(tmp_path, study_file, capsys, no_simulation):
    out = fake_results(tmp_path / "out", listed=False)
    (out / "figures").mkdir()
    (out / "figures" / "mine.png").write_bytes(USER_BYTES)
    before = snapshot(tmp_path)
    err = refused(["run", str(study_file), "--out", str(out), "--overwrite"], capsys)
    assert "holds files aerostab did not write (figures/)" in err
    assert snapshot(tmp_path) == before


def test_gallery_folders_are_results_folders_without_foreign_files():
    folders = sorted(path for path in (REPO / "results").iterdir() if path.is_dir())
    assert folders
    for folder in folders:
        assert foreign_entries(folder) == [], folder


def test_resume_with_its_checkpoint_may_replace_the_earlier_folder(tmp_path):
    out = fake_results(tmp_path / "out")
    with pytest.raises(StudyError, match="add --overwrite"):
        check_out_dir(out, resume=True)  # no checkpoint: resuming is a fresh run
    (tmp_path / ".out.checkpoint").mkdir()  # what the interrupted run left
    check = check_out_dir(out, resume=True)
    assert check.replaces and check.overwrite and check.final_dir == out
    (out / "mine.txt").write_bytes(USER_BYTES)
    with pytest.raises(StudyError, match=r"did not write \(mine.txt\)"):
        check_out_dir(out, resume=True)  # never what aerostab did not write


def test_checkpoint_beside_that_is_not_a_folder_is_refused(tmp_path):
    (tmp_path / ".out.checkpoint").write_bytes(USER_BYTES)
    with pytest.raises(StudyError, match="--out .*out: .out.checkpoint beside it is not a folder"):
        check_out_dir(tmp_path / "out")
    assert (tmp_path / ".out.checkpoint").read_bytes() == USER_BYTES


def test_target_appearing_during_the_run_is_not_replaced(tmp_path, study_file, capsys, monkeypatch):
    out = tmp_path / "out"
    real_run_case = trajectory.run_trajectory_case

    def user_creates_the_folder_meanwhile(*args, **kwargs):
        out.mkdir(exist_ok=True)
        (out / "data.csv").write_bytes(USER_BYTES)
        return real_run_case(*args, **kwargs)

    monkeypatch.setattr(trajectory, "run_trajectory_case", user_creates_the_folder_meanwhile)
    assert cli.main(["run", str(study_file), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    kept = tmp_path / f"out.new-{os.getpid()}"
    assert f"--out {out}: not replaced" in err and str(kept) in err and "internal error" not in err
    assert snapshot(out) == {"data.csv": USER_BYTES}
    assert (kept / "summary.json").exists()  # the results of the run are not lost
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.yaml", "out", kept.name]


def test_failed_run_removes_the_parent_folders_it_made(tmp_path, study_file, capsys, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("simulated failure inside the run")

    monkeypatch.setattr(trajectory, "run_trajectory_case", boom)
    assert cli.main(["run", str(study_file), "--out", str(tmp_path / "a" / "b" / "out")]) == 1
    assert "simulated failure" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.yaml"]


# partial folders of killed runs ---------------------------------------------------------


def test_stale_partial_folders_of_dead_processes_are_removed(tmp_path, study_file, capsys):
    dead, alive = dead_pid(), os.getppid()
    stale = [tmp_path / f".out.partial-{dead}", tmp_path / f".out.old-{dead}"]
    kept = [
        tmp_path / f".out.partial-{alive}",  # a live process (pytest's parent)
        tmp_path / ".out.partial-abc",  # not aerostab's naming
        tmp_path / f".out.partial-{dead}.bak",
        tmp_path / f".other.partial-{dead}",  # another results folder's
    ]
    for folder in stale + kept:
        folder.mkdir()
        (folder / "trajectory.csv").write_bytes(USER_BYTES)
    (stale[1] / "provenance.json").write_text('{"aerostab_version": "0.1.0"}')
    (stale[1] / "summary.json").write_text("{}")
    (tmp_path / "out").mkdir()  # the .old folder is not put back over an existing folder
    kept_before = {folder.name: snapshot(folder) for folder in kept}

    assert cli.main(["run", str(study_file), "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    assert not any(os.path.lexists(folder) for folder in stale)
    assert {folder.name: snapshot(folder) for folder in kept} == kept_before
    assert (tmp_path / "out" / "summary.json").exists()


def test_partial_folder_of_a_killed_run_is_removed_by_the_next_run(tmp_path, study_file, capsys):
    study_file.write_text(STUDY.replace("horizon_s: 120", "horizon_s: 54000"))  # long enough to be caught
    out = tmp_path / "out"
    env = {**os.environ, "AEROSTAB_JAX_CACHE_DIR": ""}
    command = [sys.executable, "-m", "aerostab.cli", "run", str(study_file), "--out", str(out), "--no-progress"]
    process = subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    partial = tmp_path / f".out.partial-{process.pid}"
    try:
        deadline, seen = time.monotonic() + 240, 0
        while seen < 2 and process.poll() is None and time.monotonic() < deadline:
            seen = seen + 1 if partial.exists() else 0  # twice in a row: the run's folder, not the probe
            time.sleep(0.1)
    finally:
        process.kill()  # SIGKILL: no clean-up can run
        process.wait()
    if not partial.exists():
        pytest.skip(f"the run ended before its partial folder was seen (status {process.returncode})")
    assert not out.exists()

    study_file.write_text(STUDY)
    assert cli.main(["run", str(study_file), "--out", str(out)]) == 0
    capsys.readouterr()
    assert not partial.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.yaml", "out"]


def test_stale_old_folder_is_put_back_when_its_results_folder_is_missing(tmp_path):
    dead = dead_pid()
    old = fake_results(tmp_path / f".out.old-{dead}")
    before = snapshot(old)
    assert remove_stale_folders(tmp_path / "out") == [old]
    assert snapshot(tmp_path / "out") == before and not old.exists()


def test_stale_old_folder_with_user_files_is_left(tmp_path):
    dead = dead_pid()
    (tmp_path / "out").mkdir()
    old = fake_results(tmp_path / f".out.old-{dead}", extra=["mine.txt"])
    before = snapshot(old)
    assert remove_stale_folders(tmp_path / "out") == []
    assert snapshot(old) == before


# a light CLI ----------------------------------------------------------------------------

# tests/test_lazy_imports.py: --help, list, validate and a refused run import no JAX


def test_version_is_read_without_importing_the_package(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("aerostab ")
    assert cli.package_version()
