"""Numba's on-disk cache, made to notice the files a kernel inlines from.

``cache=True`` keys a compiled kernel on its own source file only: a kernel that inlines
a numba function from another file (the surrogate's kernels inline the law twins of
``solver/laws/scaling.py`` and ``solver/nondim.py``; the env's fused step inlines the surrogate)
keeps running the old code after that other file changes. :func:`depend_on` folds the
dependencies' stamps (name, mtime, size) into the cache stamp of every kernel of a module,
so editing any of them recompiles the kernel at its next use.

Importing this module also makes sure the kernels have somewhere to cache: numba refuses
to decorate a ``cache=True`` function ("cannot cache function ...: no locator available")
when neither the package's ``__pycache__`` folders nor the user's cache folder can be
written (a read-only install run by a user without a home cache). :func:`ensure_cache_dir`
then points numba at a temporary folder, with a one-line warning. ``solver/__init__.py``
imports it first, before any kernel is decorated.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Any

from numba.core import config as _config
from numba.core.dispatcher import Dispatcher

__all__ = ["depend_on", "ensure_cache_dir"]

#: The project's packages whose modules hold ``cache=True`` kernels (their subpackages too).
_PACKAGES = ("solver", "swimenv")


def _writable(folder: Path) -> bool:
    """Whether numba could cache in ``folder``: created if missing, and a file fits (the
    test numba's own locators make)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _user_cache_dir() -> Path:
    from numba.misc.appdirs import AppDirs

    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def ensure_cache_dir() -> str | None:
    """Give numba a writable cache folder when it would have none; returns the folder it
    falls back to, or None when numba's own choice works.

    Numba caches a kernel in ``NUMBA_CACHE_DIR`` when set, else beside its source
    (``__pycache__``), else in the user's cache folder. When none of these can be written
    for the project's packages, ``NUMBA_CACHE_DIR`` is set (for this process and the
    workers it starts) to a new temporary folder, and one line says so on stderr: the
    compiled kernels then last for this session only. If not even a temporary folder can
    be made, caching is turned off (each process compiles its kernels again).
    """
    if _config.CACHE_DIR and _writable(Path(_config.CACHE_DIR)):
        return None
    root = Path(__file__).resolve().parent.parent
    folders = [
        init.parent / "__pycache__"
        for package in _PACKAGES
        for init in (root / package).rglob("__init__.py")
    ]
    if all(_writable(folder) for folder in folders) or _writable(_user_cache_dir()):
        return None
    try:
        fallback = tempfile.mkdtemp(prefix="swimenv-numba-cache-")
    except OSError:
        fallback = None
    if fallback is None:
        Dispatcher.enable_caching = lambda self: None  # every kernel compiles in memory
        print("swimenv: warning: no writable folder for numba's cache (the install, the "
              "user's cache folder and the temporary folder are read-only): kernels are "
              "compiled anew in every process", file=sys.stderr)  # fmt: skip
        return None
    os.environ["NUMBA_CACHE_DIR"] = _config.CACHE_DIR = fallback
    print(f"swimenv: warning: the install and the user's cache folder are read-only: numba "
          f"caches compiled kernels in {fallback} for this session (set NUMBA_CACHE_DIR to "
          "a writable folder to keep them)", file=sys.stderr)  # fmt: skip
    return fallback


def _stamp(module: ModuleType) -> tuple[str, float, int]:
    path = module.__file__
    st = os.stat(path)
    return os.path.basename(path), st.st_mtime, st.st_size


def depend_on(namespace: dict[str, Any], *dependencies: ModuleType) -> int:
    """Make the cached kernels of module ``namespace`` (its ``globals()``) stale whenever
    one of ``dependencies`` changes on disk; returns how many kernels it covered.

    It extends the stamp numba compares when it loads a cache index (a private detail of
    ``numba.core.caching``); if a numba release moves it, kernels are cached as before.
    """
    extra = tuple(_stamp(module) for module in dependencies)
    covered = 0
    for obj in list(namespace.values()):
        if not isinstance(obj, Dispatcher) or obj.py_func.__module__ != namespace["__name__"]:
            continue
        cache_file = getattr(getattr(obj, "_cache", None), "_cache_file", None)
        if cache_file is not None and hasattr(cache_file, "_source_stamp"):
            cache_file._source_stamp = (cache_file._source_stamp, extra)
            covered += 1
    return covered


ensure_cache_dir()
