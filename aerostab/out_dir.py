"""Where a run writes: ``--out`` checked before the run, written under a temporary name, renamed when complete.

Where a run writes (``--out`` of ``aerostab run``, ``out=`` of :func:`aerostab.run_study`) is
checked by :func:`check_out_dir` right after the study validated and before anything runs; a
problem is a :class:`~aerostab.study.errors.StudyError` naming ``--out`` (exit status 2 of the
CLI). aerostab never deletes what it did not write:

* a target that does not exist, or an empty folder, is written;
* an earlier results folder of aerostab's (a folder holding ``summary.json`` and a
  ``provenance.json`` with an ``aerostab_version``) is replaced only with ``overwrite``
  (``--overwrite``), or when resuming an interrupted run whose checkpoint is there, and only
  when it holds nothing but the files its ``provenance.json`` lists under ``files`` (a folder
  written before that list existed: files ending ``.json .csv .png .npz .yaml .md``, no
  subfolders);
* anything else is refused: a folder with other contents, a file, a FIFO, a symbolic link, the
  study file, the current folder (``--out .``) or one holding it, an empty name, a path under
  a file, a place that cannot be written (probed by creating and removing the temporary
  folder there), a name too long for the file system.

A run writes into ``<parent>/.<name>.partial-<pid>`` and renames it to ``<parent>/<name>`` only
when every file is there; an earlier folder is moved to ``.<name>.old-<pid>`` for the swap and
deleted file by file afterwards. A failed or interrupted run removes its partial folder (and
the parent folders it created), so a folder named like a result is always complete. A run
killed outright (SIGKILL) leaves its partial folder behind: the next run into the same place
removes the ``.<name>.partial-<pid>`` and ``.<name>.old-<pid>`` folders of processes that no
longer exist on this machine (an ``.old`` one is put back when its results folder is missing).
``.<name>.checkpoint`` beside the folder holds the checkpoints of ``--resume``.

The files inside a folder are written and read by :mod:`aerostab.results`.
"""

import dataclasses
import errno
import json
import os
import re
import shutil
import stat
import warnings
from pathlib import Path

#: The file types aerostab writes into a results folder (what an old folder without a ``files``
#: list in its provenance.json may hold to be replaced).
RESULT_FILE_SUFFIXES = (".json", ".csv", ".png", ".npz", ".yaml", ".md")

#: Longest file name when the file system does not say (Linux, macOS: 255 bytes).
_DEFAULT_NAME_MAX = 255


def partial_dir(final_dir, pid: int | None = None) -> Path:
    """``<parent>/.<name>.partial-<pid>``: where a run writes before the rename."""
    final_dir = Path(final_dir)
    return final_dir.parent / f".{final_dir.name}.partial-{os.getpid() if pid is None else pid}"


def old_dir(final_dir, pid: int | None = None) -> Path:
    """``<parent>/.<name>.old-<pid>``: an earlier results folder during its replacement."""
    final_dir = Path(final_dir)
    return final_dir.parent / f".{final_dir.name}.old-{os.getpid() if pid is None else pid}"


def checkpoint_dir(final_dir) -> Path:
    """``<parent>/.<name>.checkpoint``: the checkpoints of ``--resume``, beside the folder."""
    final_dir = Path(final_dir)
    return final_dir.parent / f".{final_dir.name}.checkpoint"


class OutChangedError(RuntimeError):
    """The target of ``--out`` changed during the run so that it may not be replaced any more.

    Raised at the end of a run; the complete results were kept under :attr:`kept`.
    """

    def __init__(self, message: str, kept: Path):
        super().__init__(message)
        self.kept = kept


def _study_error(lines):
    from aerostab.study.errors import StudyError  # here: aerostab.study imports this module

    return StudyError(lines)


# --------------------------------------------------------------------------------------------
# What is in a folder


def _provenance_record(folder: Path) -> dict | None:
    path = folder / "provenance.json"
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and "aerostab_version" in record else None


def is_results_folder(path) -> bool:
    """A results folder of aerostab's: a folder holding ``summary.json`` and a ``provenance.json``
    whose JSON has the key ``aerostab_version`` (symbolic links are not followed)."""
    path = Path(path)
    try:
        if not stat.S_ISDIR(os.lstat(path).st_mode) or not stat.S_ISREG(os.lstat(path / "summary.json").st_mode):
            return False
    except OSError:
        return False
    return _provenance_record(path) is not None


def foreign_entries(path) -> list[str] | None:
    """What a results folder holds that aerostab did not write (``None``: not a results folder).

    The files its provenance.json lists under ``files`` are aerostab's; without that list (a
    folder written before it existed) so is every plain file ending in one of
    :data:`RESULT_FILE_SUFFIXES`. Everything else — other files, folders not in the list,
    symbolic links, FIFOs — is foreign, relative paths in POSIX form.
    """
    path = Path(path)
    if not is_results_folder(path):
        return None
    listed = _provenance_record(path).get("files")
    if isinstance(listed, list) and all(isinstance(item, str) for item in listed):
        files = set(listed)
        folders = {"/".join(item.split("/")[:end]) for item in files for end in range(1, item.count("/") + 1)}
    else:
        files, folders = None, set()
    foreign = []
    for top, dirs, names in os.walk(path):
        relative_top = os.path.relpath(top, path)
        prefix = "" if relative_top == "." else Path(relative_top).as_posix() + "/"
        for name in sorted(names + dirs):
            full = os.path.join(top, name)
            relative = prefix + name
            try:
                mode = os.lstat(full).st_mode
            except OSError:  # gone meanwhile
                continue
            if stat.S_ISDIR(mode):
                if relative not in folders:
                    foreign.append(relative + "/")
                    dirs.remove(name)  # not walked: it is foreign as a whole
            elif not stat.S_ISREG(mode):
                foreign.append(relative)
            elif files is not None and relative not in files:
                foreign.append(relative)
            elif files is None and Path(name).suffix.lower() not in RESULT_FILE_SUFFIXES:
                foreign.append(relative)
    return foreign


def written_files(folder) -> list[str]:
    """Every file under ``folder``, relative POSIX paths, sorted (what provenance.json lists)."""
    folder = Path(folder)
    found = []
    for top, _dirs, names in os.walk(folder):
        for name in names:
            found.append(Path(os.path.relpath(os.path.join(top, name), folder)).as_posix())
    return sorted(found)


def _remove_results_folder(path: Path) -> bool:
    """Delete a results folder file by file (only when it holds nothing foreign); True if gone."""
    if foreign_entries(path) != []:
        return False
    try:
        for top, dirs, names in os.walk(path, topdown=False):
            for name in names:
                os.unlink(os.path.join(top, name))
            for name in dirs:
                os.rmdir(os.path.join(top, name))
        os.rmdir(path)  # fails if anything appeared meanwhile: it is left in place
    except OSError:
        return False
    return True


# --------------------------------------------------------------------------------------------
# Checking --out before a run


@dataclasses.dataclass(frozen=True)
class OutCheck:
    """What :func:`check_out_dir` found.

    Attributes:
        final_dir: the results folder, absolute.
        replaces: an earlier results folder (or an empty folder) is there and will be replaced.
        overwrite: replacing an earlier results folder is allowed (``--overwrite``, or a
            resumed run whose checkpoint is there); checked again before the rename.
        label: how messages name the target (``--out DIR``).
    """

    final_dir: Path
    replaces: bool
    overwrite: bool
    label: str


def _describe(mode: int) -> str:
    if stat.S_ISREG(mode):
        return "a file"
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a folder"


def _name_max(existing: Path) -> int:
    try:
        return int(os.pathconf(existing, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return _DEFAULT_NAME_MAX


def _first_existing(path: Path) -> Path:
    while not os.path.lexists(path) and path.parent != path:
        path = path.parent
    return path


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _os_problem(label: str, error: OSError, where: Path) -> str:
    if error.errno == errno.ENAMETOOLONG:
        return f"{label}: the name or the path is too long for the file system"
    if error.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"{label}: cannot write in {where} ({error.strerror}); choose a folder you can write to"
    if error.errno == errno.ENOTDIR:
        return f"{label}: a part of the path is not a folder"
    return f"{label}: cannot create the results folder in {where} ({error.strerror or error})"


def _probe(final: Path, label: str) -> None:
    """Create the parent folders and the partial folder, then remove what was created."""
    created = []
    folder = final.parent
    while not os.path.lexists(folder):
        created.append(folder)
        folder = folder.parent
    probe = partial_dir(final)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        if os.path.lexists(probe):  # this process's own leftover: the run starts by removing it
            _remove(probe)
        probe.mkdir()
        probe.rmdir()
    except OSError as error:
        raise _study_error([_os_problem(label, error, final.parent)]) from None
    finally:
        for folder in created:  # deepest first
            try:
                folder.rmdir()
            except OSError:
                pass


def check_out_dir(out, *, overwrite: bool = False, resume: bool = False, study_file=None, label=None) -> OutCheck:
    """Check where a run will write, before anything runs; raise StudyError naming ``--out``.

    Args:
        out: the results folder as given (``--out``).
        overwrite: allow replacing an earlier results folder of aerostab's (never anything
            else, never one holding files aerostab did not write).
        resume: the run resumes; when the checkpoint beside ``out`` exists, the interrupted
            run was allowed to write there, so an earlier results folder may be replaced as
            with ``overwrite``.
        study_file: the study file of the run (refused as a target).
        label: how messages name the target (default ``--out OUT``).

    Returns:
        an :class:`OutCheck`; nothing is left on disk (parent folders made for the probe are
        removed again).
    """
    label = label or f"--out {out}"
    if out is None or not str(out).strip():
        raise _study_error([f"--out {str(out or '')!r}: empty; give the results folder a name"])
    try:
        final = Path(os.path.abspath(os.fspath(out)))
        cwd = Path.cwd().resolve()
    except OSError as error:  # the current folder was deleted under the shell
        raise _study_error([f"{label}: the current folder cannot be read ({error.strerror})"]) from None
    if final.parent == final:
        raise _study_error([f"{label}: is the root of the file system; choose a new folder such as results/NAME"])

    existing = _first_existing(final)
    if existing != final:  # a missing folder: its first existing ancestor must be a folder
        try:
            mode = os.stat(existing).st_mode
        except OSError as error:
            raise _study_error([_os_problem(label, error, existing)]) from None
        if not stat.S_ISDIR(mode):
            raise _study_error([f"{label}: {existing} is {_describe(mode)}, not a folder; choose another place"])
    name_max = _name_max(existing if existing != final else final.parent)
    longest = len(os.fsencode(partial_dir(final, pid=4194304).name))  # the largest pid Linux gives
    size = len(os.fsencode(final.name))
    if longest > name_max:
        allowed = max(0, name_max - (longest - size))
        raise _study_error(
            [
                f"{label}: the name is too long for the file system ({size} bytes; at most {allowed}, "
                "to leave room for aerostab's temporary name .NAME.partial-PID)"
            ]
        )

    resolved = final.resolve()
    if resolved == cwd or resolved in cwd.parents:
        where = "the current folder" if resolved == cwd else "a folder holding the current folder"
        raise _study_error(
            [f"{label}: is {where}; aerostab will not replace it; choose a new folder such as results/NAME"]
        )
    if study_file is not None and _same_file(final, study_file):
        raise _study_error([f"{label}: is the study file itself; choose a folder such as results/NAME"])

    replaces = False
    allowed = bool(overwrite) or (bool(resume) and os.path.isdir(checkpoint_dir(final)))
    if os.path.lexists(final):
        mode = os.lstat(final).st_mode
        if stat.S_ISLNK(mode):
            raise _study_error(
                [f"{label}: is a symbolic link; aerostab will not replace it; give the folder it points to"]
            )
        if not stat.S_ISDIR(mode):
            raise _study_error(
                [f"{label}: exists and is {_describe(mode)}; aerostab will not replace it; choose another name"]
            )
        if os.path.ismount(final):
            raise _study_error([f"{label}: is a mount point; choose a folder inside it"])
        foreign = foreign_entries(final)
        try:
            empty = not os.listdir(final)
        except OSError as error:
            raise _study_error([_os_problem(label, error, final)]) from None
        if empty:
            replaces = True
        elif foreign is None:
            raise _study_error(
                [f"{label}: exists and is not an aerostab results folder; choose another folder or remove it yourself"]
            )
        elif foreign:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise _study_error(
                [
                    f"{label}: holds files aerostab did not write ({shown}); an earlier results folder "
                    "is replaced only when it holds nothing else, even with --overwrite; "
                    "move them out or choose another folder"
                ]
            )
        elif not allowed:
            raise _study_error(
                [
                    f"{label}: holds the results of an earlier run; "
                    "add --overwrite to replace them, or choose another folder"
                ]
            )
        else:
            replaces = True
    beside = checkpoint_dir(final)
    if os.path.lexists(beside) and not stat.S_ISDIR(os.lstat(beside).st_mode):
        raise _study_error([f"{label}: {beside.name} beside it is not a folder of checkpoints; move it out of the way"])
    _probe(final, label)
    return OutCheck(final_dir=final, replaces=replaces, overwrite=allowed, label=label)


# --------------------------------------------------------------------------------------------
# Leftovers of killed runs


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # another user's process, or no answer: keep its folder
    return True


def remove_stale_folders(final_dir) -> list[Path]:
    """Remove the ``.<name>.partial-<pid>`` and ``.<name>.old-<pid>`` folders beside ``final_dir``
    whose process no longer exists; returns what was removed or put back.

    Only folders with exactly aerostab's naming, of a pid other than this process's, are
    touched. An ``.old`` folder is an earlier results folder a killed run was replacing: when
    ``final_dir`` is missing it is renamed back, otherwise deleted file by file (and left in
    place if it holds anything aerostab did not write).
    """
    final_dir = Path(final_dir)
    pattern = re.compile(rf"\.{re.escape(final_dir.name)}\.(partial|old)-([1-9][0-9]{{0,9}})")
    try:
        names = sorted(os.listdir(final_dir.parent))
    except OSError:
        return []
    handled = []
    for name in names:
        match = pattern.fullmatch(name)
        if not match or _pid_alive(int(match.group(2))):
            continue
        path = final_dir.parent / name
        if not stat.S_ISDIR(os.lstat(path).st_mode):
            continue
        if match.group(1) == "partial":
            shutil.rmtree(path, ignore_errors=True)
            handled.append(path)
        elif not os.path.lexists(final_dir) and is_results_folder(path):
            os.rename(path, final_dir)  # the killed run had moved it aside: put it back
            handled.append(path)
        elif _remove_results_folder(path):
            handled.append(path)
    return handled


# --------------------------------------------------------------------------------------------
# Writing a results folder


class ResultsFolder:
    """Context manager: ``with ResultsFolder(final_dir, overwrite=False) as folder: write into folder.path``.

    On entry the stale partial folders of dead processes are removed
    (:func:`remove_stale_folders`) and the partial folder is created (with its missing
    parents). On a clean exit the partial folder is renamed to ``final_dir``; on any
    exception, KeyboardInterrupt included, it is deleted, and so are the parent folders it
    created.

    ``overwrite`` (``True`` or ``False``) is the rule of :func:`check_out_dir`, checked again
    just before the rename (the target may have changed during a long run): an earlier
    results folder is replaced only when allowed and holding only aerostab's files; if the
    target may not be replaced any more, the complete results are kept as
    ``<parent>/<name>.new-<pid>`` and :class:`OutChangedError` says so.
    """

    def __init__(self, final_dir, *, overwrite: bool = False, label: str | None = None):
        self.final_dir = Path(final_dir)
        self.path = partial_dir(self.final_dir)
        self.overwrite = overwrite
        self.label = label or f"--out {self.final_dir}"
        self._created: list[Path] = []

    def __enter__(self) -> "ResultsFolder":
        remove_stale_folders(self.final_dir)
        folder = self.final_dir.parent
        while not os.path.lexists(folder):
            self._created.append(folder)
            folder = folder.parent
        self.final_dir.parent.mkdir(parents=True, exist_ok=True)
        _remove(self.path)
        self.path.mkdir()
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            _remove(self.path)
            self._remove_created()
            return False
        self._finalise()
        return False

    def _remove_created(self):
        for folder in self._created:  # deepest first; only if still empty
            try:
                folder.rmdir()
            except OSError:
                break

    def _replace_problem(self) -> str | None:
        """Why ``final_dir`` may not be replaced now (None: it may)."""
        final = self.final_dir
        mode = os.lstat(final).st_mode
        if not stat.S_ISDIR(mode):
            return f"it became {_describe(mode)} during the run"
        if os.path.ismount(final):
            return "it became a mount point during the run"
        try:
            if not os.listdir(final):
                return None
        except OSError as error:
            return f"it cannot be read ({error.strerror})"
        foreign = foreign_entries(final)
        if foreign is None:
            return "a folder that is not an aerostab results folder appeared there during the run"
        if foreign:
            return f"it holds files aerostab did not write ({', '.join(foreign[:5])})"
        if not self.overwrite:
            return "an earlier results folder appeared there during the run (--overwrite replaces one)"
        return None

    def _keep(self, reason: str):
        stem = f"{self.final_dir.name}.new-{os.getpid()}"
        kept, number = self.final_dir.parent / stem, 1
        while os.path.lexists(kept):
            number += 1
            kept = self.final_dir.parent / f"{stem}-{number}"
        os.rename(self.path, kept)
        raise OutChangedError(f"{self.label}: not replaced: {reason}; the results were written to {kept}", kept)

    def _finalise(self):
        final = self.final_dir
        if not os.path.lexists(final):
            try:
                os.rename(self.path, final)
                return
            except OSError as error:
                if error.errno not in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
                    raise
        problem = self._replace_problem()
        if problem is not None:
            self._keep(problem)
        try:
            if not os.listdir(final):
                os.rename(self.path, final)  # onto an empty folder: one atomic rename
                return
        except OSError as error:
            self._keep(f"it could not be replaced ({error.strerror})")
        old = old_dir(final)
        if os.path.lexists(old):
            if not _remove_results_folder(old):
                self._keep(f"{old} is in the way")
        os.rename(final, old)
        try:
            os.rename(self.path, final)
        except BaseException:
            os.rename(old, final)
            raise
        if not _remove_results_folder(old):
            warnings.warn(f"{old}: the earlier results folder was left in place (it changed)", stacklevel=3)


def _remove(path: Path):
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.exists():
        shutil.rmtree(path)
