"""Output helpers: write a command's files so that a failure loses nothing already there.

An output folder is replaced all or nothing (:func:`staged_output`):

* the folder is checked before any work (:func:`check_output_dir`): an existing file, a
  dangling link, a folder that cannot be written or an unwritable parent is refused;
* files are written into a staging folder *inside* the output folder
  (``.robustjump-stage-*``), so no writable parent is needed;
* the commit holds an exclusive lock on the folder (``fcntl.flock``), so two runs into the
  same folder commit one after the other;
* the folder's manifest (``.robustjump-manifest.json``) lists the files robustjump wrote
  there and which command wrote them; a commit moves the previous files it replaces or
  supersedes aside, moves the new ones in and writes the new manifest; any failure puts
  the previous files back.  Files robustjump did not write are never touched;
* a journal (``.robustjump-commit.json``) makes a commit killed half-way recoverable: the
  next run into the folder (or :func:`recover_output`) rolls it back and removes the
  strays of killed runs.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import stat
import tempfile
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from robustjump.core import checks
from robustjump.errors import ConfigError, OutputError, shorten

__all__ = [
    "staged_output",
    "check_output_dir",
    "read_text_file",
    "read_json_file",
    "max_input_bytes",
    "recover_output",
    "read_manifest",
    "to_jsonable",
    "write_json",
    "MANIFEST",
    "WRITE_DELAY_ENV",
    "LOCK_TIMEOUT_ENV",
]

#: Largest data file read, MB (environment variable).
MAX_INPUT_ENV = "ROBUSTJUMP_MAX_INPUT_MB"
#: Deepest nesting of a JSON input.
MAX_JSON_NESTING = 64
#: Prefix of every file or folder robustjump keeps for itself in an output folder.
INTERNAL_PREFIX = ".robustjump-"
STAGE_PREFIX = ".robustjump-stage-"
BACKUP_PREFIX = ".robustjump-backup-"
#: The manifest: ``{"version": 1, "files": {name: command}}``.
MANIFEST = ".robustjump-manifest.json"
JOURNAL = ".robustjump-commit.json"
_ALIVE = ".robustjump-alive"
#: Seconds to pause before each step of a commit (a test hook for interrupted writes).
WRITE_DELAY_ENV = "ROBUSTJUMP_TEST_WRITE_DELAY"
#: Seconds to wait for another run's commit into the same folder (default 60).
LOCK_TIMEOUT_ENV = "ROBUSTJUMP_LOCK_TIMEOUT"


def _q(path: Path | str) -> str:
    return repr(shorten(str(path)))


def read_text_file(path: Any, what: str = "config file",
                   max_bytes: int | None = None) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` bytes.

    Parameters
    ----------
    path : str or PathLike
        The file.
    what : str
        What to call it in error messages.
    max_bytes : int
        Largest size read.

    Raises
    ------
    ConfigError
        If ``path`` is not a path, is empty, is not a regular file (a folder, a device, a
        pipe), cannot be read, is larger than ``max_bytes`` or is not UTF-8.
    """
    if max_bytes is None:
        max_bytes = max_input_bytes()
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"{what} must be a path, got {type(path).__name__}")
    raw_path = os.fspath(path)
    if not isinstance(raw_path, str) or not raw_path.strip():
        raise ConfigError(f"{what}: empty or non-text path")
    shown = repr(shorten(raw_path))
    try:
        fd = os.open(raw_path, os.O_RDONLY | os.O_NONBLOCK)
    except (OSError, ValueError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise ConfigError(f"cannot read {what} {shown}: {reason}") from err
    chunks: list[bytes] = []
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise ConfigError(f"cannot read {what} {shown}: it is {kind}")
        if info.st_size > max_bytes:
            raise ConfigError(f"{what} {shown} is {info.st_size} bytes (at most {max_bytes})")
        size = 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 16, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > max_bytes:
            raise ConfigError(f"{what} {shown} is larger than {max_bytes} bytes")
    except OSError as err:
        raise ConfigError(f"cannot read {what} {shown}: {err.strerror or err}") from err
    finally:
        os.close(fd)
    try:
        text = b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{what} {shown} is not UTF-8 text (byte {err.start})") from None
    return text.removeprefix("\ufeff")


def max_input_bytes() -> int:
    """Largest data file read (plans, summary.json), bytes: ``ROBUSTJUMP_MAX_INPUT_MB``
    (default 256)."""
    raw = os.environ.get(MAX_INPUT_ENV, "")
    try:
        mb = float(raw) if raw.strip() else 256.0
    except ValueError:
        mb = 256.0
    return int(max(mb, 0.001) * 2**20)


def read_json_file(path: Any, what: str = "JSON file", max_bytes: int | None = None) -> Any:
    """The parsed JSON of a bounded UTF-8 regular file (see :func:`read_text_file`).

    Raises
    ------
    ConfigError
        If the file cannot be read (see :func:`read_text_file`), is not valid JSON or is
        nested more than :data:`MAX_JSON_NESTING` levels deep.
    """
    text = read_text_file(path, what, max_bytes)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError(f"{what} is not valid JSON: {shorten(str(err), 120)}") from err
    except RecursionError:
        raise ConfigError(f"{what} is nested too deeply") from None
    todo: list[tuple[Any, int]] = [(data, 0)]
    while todo:
        value, depth = todo.pop()
        if depth > MAX_JSON_NESTING:
            raise ConfigError(f"{what} is nested more than {MAX_JSON_NESTING} levels deep")
        if isinstance(value, dict):
            todo.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list) and value and isinstance(value[0], (list, dict)):
            todo.extend((v, depth + 1) for v in value)
    return data


def check_output_dir(value: str | Path, name: str = "--out") -> Path:
    """``value`` as a path an output folder can be written at, checked before any work.

    Parameters
    ----------
    value : str or Path
        The folder; it may not exist yet.
    name : str
        What to call it in the error message.

    Returns
    -------
    Path

    Raises
    ------
    OutputError
        If the path is empty, names an existing file or a dangling link, or the folder
        (or, when it does not exist, its nearest existing parent) cannot be written.
    """
    text = os.fspath(value) if isinstance(value, (str, os.PathLike)) else None
    if not isinstance(text, str):
        raise OutputError(f"{name} must be a path, got {type(value).__name__}")
    if not text.strip():
        raise OutputError(f"{name}: empty path; name an output folder")
    if "\0" in text:
        raise OutputError(f"{name}: the path holds a NUL character")
    out = Path(text)
    try:
        if out.is_symlink() and not out.exists():
            raise OutputError(f"{name}: {_q(out)} is a dangling symbolic link")
        if out.exists():
            if not out.is_dir():
                raise OutputError(f"{name}: {_q(out)} exists and is not a folder")
            if not os.access(out, os.W_OK | os.X_OK):
                raise OutputError(f"{name}: folder {_q(out)} is not writable")
            return out
        anc = out.absolute().parent
        while not anc.exists() and anc != anc.parent:
            if anc.is_symlink():
                raise OutputError(f"{name}: {_q(anc)} is a dangling symbolic link")
            anc = anc.parent
        if not anc.is_dir():
            raise OutputError(f"{name}: {_q(anc)} is not a folder, so {_q(out)} cannot be "
                              "created")
        if not os.access(anc, os.W_OK | os.X_OK):
            raise OutputError(f"{name}: cannot create {_q(out)}: folder {_q(anc)} is not "
                              "writable")
    except OutputError:
        raise
    except OSError as err:
        raise OutputError(f"{name}: {_q(out)}: {err.strerror or err}") from err
    return out


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def _plain_name(name: Any) -> bool:
    return (isinstance(name, str) and bool(name) and name not in (".", "..")
            and "/" not in name and "\0" not in name and not name.startswith(INTERNAL_PREFIX))


def read_manifest(out_dir: str | Path) -> dict[str, str]:
    """The files robustjump wrote in ``out_dir``, name -> command (empty when none)."""
    try:
        raw = (Path(out_dir) / MANIFEST).read_bytes()[: 1 << 20]
        data = json.loads(raw.decode("utf-8"))
        files = data["files"] if isinstance(data, dict) else {}
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    if not isinstance(files, dict):
        return {}
    return {k: str(v) for k, v in files.items() if _plain_name(k)}


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f"{INTERNAL_PREFIX}tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _pause() -> None:
    raw = os.environ.get(WRITE_DELAY_ENV)
    if raw:
        try:
            delay = float(raw)
        except ValueError:
            return
        if 0.0 < delay <= 60.0:
            time.sleep(delay)


@contextmanager
def _folder_lock(out: Path) -> Iterator[None]:
    """An exclusive ``flock`` on the folder itself (waits for another run's commit)."""
    try:
        timeout = float(os.environ.get(LOCK_TIMEOUT_ENV, "60"))
    except ValueError:
        timeout = 60.0
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        deadline = time.monotonic() + max(timeout, 0.0)
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as err:
                if err.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    raise
                if time.monotonic() > deadline:
                    raise OutputError(
                        f"output folder {_q(out)} is locked by another robustjump run for "
                        f"more than {timeout:g} s ({LOCK_TIMEOUT_ENV})"
                    ) from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)


def _stage_alive(stage: Path) -> bool:
    """Whether the run owning a staging folder still runs (it holds a lock on ``.alive``)."""
    try:
        fd = os.open(stage / _ALIVE, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def recover_output(out_dir: str | Path) -> None:
    """Roll back a commit killed half-way and remove the strays of killed runs.

    Call with the folder's lock held (:func:`staged_output` does).  A commit that was cut
    short leaves its journal: every file it had moved in is removed, every previous file is
    put back and the previous manifest restored.  Staging folders of runs that no longer
    run and backup folders of finished commits are removed.
    """
    out = checks.path(out_dir, "out_dir")
    if not out.exists():
        return  # nothing was ever written there
    if not out.is_dir():
        raise OutputError(f"out_dir {shorten(str(out))!r} is not a folder")
    journal = out / JOURNAL
    if journal.exists():
        try:
            j = json.loads(journal.read_text("utf-8"))
            stage, backup = out / str(j["stage"]), out / str(j["backup"])
            new = [n for n in j["new"] if _plain_name(n)]
            old_manifest = {k: str(v) for k, v in dict(j["manifest"]).items()
                            if _plain_name(k)}
        except (OSError, ValueError, KeyError, TypeError):
            journal.unlink()
        else:
            for name in new:
                if not os.path.lexists(stage / name) and os.path.lexists(out / name):
                    _remove(out / name)  # moved in by the cut commit
            if backup.is_dir():
                for item in sorted(backup.iterdir()):
                    os.replace(item, out / item.name)
            _write_manifest(out, old_manifest)
            journal.unlink()
    for item in out.iterdir():
        if item.name.startswith(BACKUP_PREFIX) or (
            item.name.startswith(STAGE_PREFIX) and not _stage_alive(item)
        ) or item.name.startswith(f"{INTERNAL_PREFIX}tmp-"):
            _remove(item)


def _write_manifest(out: Path, files: dict[str, str]) -> None:
    if not files:
        with contextlib.suppress(FileNotFoundError):
            (out / MANIFEST).unlink()
        return
    text = json.dumps({"version": 1, "files": dict(sorted(files.items()))}, indent=2)
    _write_atomic(out / MANIFEST, text + "\n")


def _commit(out: Path, stage: Path, owner: str, supersedes: Iterable[str] | None) -> None:
    new = sorted(p.name for p in stage.iterdir() if _plain_name(p.name))
    manifest = read_manifest(out)
    superseded = {n for n, who in manifest.items()
                  if supersedes is None or who in set(supersedes)}
    backup = Path(tempfile.mkdtemp(prefix=BACKUP_PREFIX, dir=out))
    _write_atomic(out / JOURNAL, json.dumps(
        {"stage": stage.name, "backup": backup.name, "new": new, "manifest": manifest}))
    moved_in: list[str] = []
    moved_out: list[str] = []
    try:
        for name in sorted(set(new) | superseded):
            if os.path.lexists(out / name):
                _pause()
                os.replace(out / name, backup / name)
                moved_out.append(name)
        for name in new:
            _pause()
            os.replace(stage / name, out / name)
            moved_in.append(name)
        files = {n: w for n, w in manifest.items() if n not in superseded}
        files.update(dict.fromkeys(new, owner))
        _pause()
        _write_manifest(out, files)
    except BaseException as err:
        for name in moved_in:
            _remove(out / name)
        for name in moved_out:
            os.replace(backup / name, out / name)
        _write_manifest(out, manifest)
        (out / JOURNAL).unlink()
        shutil.rmtree(backup, ignore_errors=True)
        if isinstance(err, OSError):
            raise OutputError(f"cannot write the output folder {_q(out)}: "
                              f"{err.strerror or err}; the previous files are kept") from err
        raise
    (out / JOURNAL).unlink()  # the commit point
    shutil.rmtree(backup, ignore_errors=True)


@contextmanager
def staged_output(
    out_dir: str | Path, *, owner: str = "robustjump", supersedes: Iterable[str] | None = (),
    name: str = "--out",
) -> Iterator[Path]:
    """Stage a command's output files inside ``out_dir`` and commit them all or nothing.

    Yields the staging folder.  When the block finishes without error, every file and
    folder written there replaces the file of the same name in ``out_dir`` (created if
    needed), the files of earlier runs listed in the manifest under a command in
    ``supersedes`` are removed, and the manifest is updated; on any failure, ``out_dir``
    is left exactly as it was (a folder this call created is removed again).  See the
    module notes.

    Parameters
    ----------
    out_dir : str or Path
        The output folder.
    owner : str
        The command recorded in the manifest for the new files.
    supersedes : iterable of str or None
        Commands whose earlier files this run makes stale (always ``owner`` too);
        ``None`` supersedes every file robustjump wrote there.
    name : str
        What to call the folder in error messages.

    Raises
    ------
    OutputError
        If the folder cannot be used or written (the previous files are kept).
    """
    out = check_output_dir(out_dir, name)
    created: list[Path] = []
    p = out.absolute()
    while not p.exists():
        created.append(p)
        p = p.parent
    try:
        out.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-", dir=out))
        alive = os.open(stage / _ALIVE, os.O_CREAT | os.O_RDWR, 0o600)
    except OSError as err:
        raise OutputError(f"{name}: cannot write in {_q(out)}: {err.strerror or err}") from err
    sup = None if supersedes is None else {owner, *supersedes}
    try:
        fcntl.flock(alive, fcntl.LOCK_EX)
        try:
            yield stage
            with _folder_lock(out):
                recover_output(out)
                _commit(out, stage, owner, sup)
        except BaseException:
            for c in created:  # a folder this call made and nothing else wrote into
                with contextlib.suppress(OSError):
                    if c == out.absolute():
                        shutil.rmtree(stage, ignore_errors=True)
                    c.rmdir()
            raise
    finally:
        os.close(alive)
        shutil.rmtree(stage, ignore_errors=True)


def to_jsonable(obj: Any, strict: bool = True) -> Any:
    """Convert numpy arrays/scalars, tuples and objects with ``to_dict`` to JSON types.

    Parameters
    ----------
    obj : object
    strict : bool
        Replace non-finite floats by ``None`` (strict JSON); ``False`` keeps them, for
        :func:`json.dumps` to write as ``NaN``/``Infinity``.
    """
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict(), strict)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, strict) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, strict) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), strict)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if strict and (v != v or v in (float("inf"), float("-inf"))):
            return None
        return v
    return obj


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented, key-sorted JSON (deterministic bytes)."""
    checks.path(path, "path")
    Path(path).write_text(json.dumps(to_jsonable(obj), indent=2, sort_keys=True) + "\n", "utf-8")
