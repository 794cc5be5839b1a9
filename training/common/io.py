"""Atomic file writes and JSON conversion: every file ``training`` writes goes through here.

A write goes to a temporary file in the destination folder, which then replaces the
destination with :func:`os.replace` (atomic on POSIX), so a reader, or a rerun after a
crash, sees either the old file or the whole new one, never a part. The file gets the mode
an ordinary ``open(path, "w")`` would give it (``0o666`` less the umask), not the ``0o600``
of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "atomic_path",
    "atomic_savefig",
    "atomic_savez",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "file_mode",
    "jsonable",
    "read_json",
]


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
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, file_mode())
    finally:
        os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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


def read_json(path: str | Path) -> Any | None:
    """The JSON content of ``path``, or None when it is missing or not valid JSON."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError):
        return None
