"""Atomic file writes and JSON conversion: every file ``training`` writes goes through here.

A write goes to a temporary file in the destination folder, which then replaces the
destination with :func:`os.replace` (atomic on POSIX), so a reader, or a rerun after a
crash, sees either the old file or the whole new one, never a part. The file gets the mode
an ordinary ``open(path, "w")`` would give it (``0o666`` less the umask), not the ``0o600``
of :func:`tempfile.mkstemp`. A destination that cannot take the file (read-only, full,
``ulimit -f``, a file where a folder is needed) is one :class:`OutputPathError` naming the
path and the cause, the temporary file removed.

Before a command computes anything it checks its output folder with
:func:`prepare_output_dir` and holds it with :func:`output_lock`, so a bad path fails at
once and two commands never write into one folder together.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "OutputPathError",
    "OutputLockedError",
    "atomic_path",
    "atomic_savefig",
    "atomic_savez",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "file_mode",
    "jsonable",
    "output_lock",
    "prepare_output_dir",
    "read_json",
]

#: The errors of a destination that cannot take a file: read-only or full file system,
#: ``ulimit -f``, quota, permissions, a file or a loop where a folder is needed.
OUTPUT_ERRNOS = frozenset(
    getattr(errno, name)
    for name in ("ENOSPC", "EFBIG", "EROFS", "EDQUOT", "EACCES", "EPERM", "EISDIR", "ENOTDIR",
                 "ELOOP", "ENAMETOOLONG", "EEXIST", "ENOENT")
    if hasattr(errno, name)
)  # fmt: skip
#: Bytes the writability probe of :func:`prepare_output_dir` writes (and removes): enough
#: that a full file system or a tiny ``ulimit -f`` shows before any computation.
PROBE_BYTES = 4096


class OutputPathError(OSError):
    """A result cannot be written where it was asked: the message is one line naming the
    path and the cause (the command line prints it as ``<prog>: error: <message>``)."""

    def __str__(self) -> str:
        if self.strerror:
            return str(self.strerror)
        return str(self.args[0]) if self.args else "cannot write the output"


class OutputLockedError(OutputPathError):
    """An output folder is in use by another live process (see :func:`output_lock`)."""


def _cause(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def file_mode() -> int:
    """The permission bits a new file gets from ``open(path, "w")``: ``0o666`` less the
    process umask (read from ``/proc/self/status`` where there is one, else set and
    restored at once)."""
    try:
        with open("/proc/self/status") as fh:
            umask = next(int(line.split()[1], 8) for line in fh if line.startswith("Umask:"))
    except (OSError, StopIteration, ValueError, IndexError):
        umask = os.umask(0o022)
        os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Context manager yielding a temporary path next to ``path``; on a clean exit the
    temporary file replaces ``path`` atomically, on an exception it is removed.

    The temporary file is hidden and ends in ``.tmp`` (``.<name>.<random>.tmp``), so a
    reader that globs the folder (``cases/*.json``) never sees a half-written or orphaned
    file. Writers that pick the format from the name need it given explicitly (see
    :func:`atomic_savefig`). The parent folder is created if missing. The file has the
    umask-respecting mode of :func:`file_mode` (a writer that recreates the temporary
    path gets that from the umask itself).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise _output_error(exc, path) from None
    try:
        os.fchmod(fd, file_mode())
    finally:
        os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _output_error(exc, path) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _output_error(exc: OSError, path: Path) -> OSError:
    """``exc`` as a one-line :class:`OutputPathError` naming ``path`` when it is a
    destination's fault (:data:`OUTPUT_ERRNOS`), else unchanged."""
    if isinstance(exc, OutputPathError) or exc.errno not in OUTPUT_ERRNOS:
        return exc
    return OutputPathError(exc.errno, f"cannot write {path}: {_cause(exc)}")


def _write(path: str | Path, mode: str, writer: Callable[[IO], None]) -> Path:
    with atomic_path(path) as tmp, open(tmp, mode) as fh:
        writer(fh)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then
    :func:`os.replace`); returns the path."""
    return _write(path, "w", lambda fh: fh.write(text))


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    return _write(path, "wb", lambda fh: fh.write(data))


def atomic_write_json(
    path: str | Path, obj: Any, indent: int | None = 2, sort_keys: bool = False
) -> Path:
    """Write ``jsonable(obj)`` as JSON to ``path`` atomically; returns the path.

    NumPy scalars and arrays become Python numbers and lists, non-finite floats ``null``
    (see :func:`jsonable`), so the file is strict JSON that any reader accepts.
    """
    text = json.dumps(jsonable(obj), indent=indent, sort_keys=sort_keys, allow_nan=False)
    return atomic_write_text(path, text)


def atomic_savefig(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig`` (a matplotlib Figure) to ``path`` atomically, in the format its
    suffix names (``.png`` unless ``format=`` says otherwise); returns the path."""
    kwargs.setdefault("format", Path(path).suffix.lstrip(".") or "png")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kwargs)
    return Path(path)


def atomic_savez(path: str | Path, **arrays: Any) -> Path:
    """``numpy.savez_compressed`` of ``arrays`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return Path(path)


def jsonable(obj: Any) -> Any:
    """``obj`` with every container, key and number made plain JSON.

    Dicts (keys become ``str``), lists and tuples recurse; NumPy arrays become lists and
    NumPy scalars Python scalars; non-finite floats (NaN, +-inf, also as NumPy scalars or
    array entries) become ``None`` (JSON has no NaN); anything else is returned as is.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def prepare_output_dir(path: str | Path, overwrite: bool = True) -> Path:
    """Check and create the output folder ``path`` before any computation; returns it.

    Raises :class:`OutputPathError` (one line naming the path and the cause) when ``path``
    is a file, a symbolic link to nothing, cannot be created (a file in the way, a
    read-only file system, no permission) or cannot take a file: a probe of
    :data:`PROBE_BYTES` bytes is written and removed, so a full file system or a small
    ``ulimit -f`` shows here, not after the work. ``overwrite`` True uses an existing
    folder as it is (its files are replaced one by one, atomically); False keeps a
    non-empty one and returns the first free numbered sibling ``<name>_2``, ``<name>_3``...
    """
    path = Path(path)
    if not overwrite and path.is_dir() and any(path.iterdir()):
        n = 2
        while (path.parent / f"{path.name}_{n}").exists():
            n += 1
        path = path.parent / f"{path.name}_{n}"
    if path.is_symlink() and not path.exists():
        raise OutputPathError(f"{path}: is a symbolic link to {os.readlink(path)}, which "
                              "does not exist: give a folder")  # fmt: skip
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{path}: is a file, not a folder: give a folder for the output")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = f"cannot create the folder {path}: {_cause(exc)}"
        raise OutputPathError(exc.errno, why) from None
    try:
        with tempfile.TemporaryFile(dir=path, prefix=".probe.") as fh:
            fh.write(b"\0" * PROBE_BYTES)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise OutputPathError(exc.errno, f"cannot write in {path}: {_cause(exc)}") from None
    return path


def _holder(lock: Path) -> tuple[int | None, str]:
    """(pid, host) written in ``lock`` by its holder; (None, "") when unreadable."""
    try:
        pid, _, host = lock.read_text().strip().partition(" ")
        return int(pid), host
    except (OSError, ValueError):
        return None, ""


@contextlib.contextmanager
def output_lock(folder: str | Path, what: str = "this output folder") -> Iterator[Path]:
    """Hold ``<folder>/.swimenv.lock`` while writing into ``folder``; yields the folder.

    A second writer (another process, or a second ``with`` in this one) gets
    :class:`OutputLockedError` at once, naming the folder and the holder's pid. The lock
    is an exclusive ``flock`` on the file, released by the kernel when its holder exits,
    so the lock of a killed process (a dead pid in the file) is taken over without a
    word. The file holds ``<pid> <host>`` for the message and is removed on release.
    """
    import fcntl

    folder = prepare_output_dir(folder)
    lock = folder / ".swimenv.lock"
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, file_mode())
        except OSError as exc:
            raise OutputPathError(exc.errno, f"cannot lock {folder}: {_cause(exc)}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            pid, host = _holder(lock)
            who = f"process {pid}" if pid is not None else "another process"
            if host and host != socket.gethostname():
                who += f" on {host}"
            raise OutputLockedError(
                f"{folder} is in use by {who} ({what}): wait for it to finish or give "
                "another folder"
            ) from None
        except OSError as exc:  # a file system without locks (some network mounts)
            os.close(fd)
            print(f"warning: {folder} cannot be locked ({_cause(exc)}): make sure no other "
                  "command writes into it meanwhile", file=sys.stderr)  # fmt: skip
            yield folder
            return
        # the holder before us may have removed the file after we opened it: lock anew
        try:
            same = os.fstat(fd).st_ino == os.stat(lock, follow_symlinks=False).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        yield folder
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()
        os.close(fd)


def read_json(path: str | Path) -> Any | None:
    """The JSON content of ``path``, or None when it is missing or not valid JSON."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError):
        return None
