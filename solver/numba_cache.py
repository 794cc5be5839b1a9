"""Numba's on-disk cache, made to notice the files a kernel inlines from.

``cache=True`` keys a compiled kernel on its own source file only: a kernel that inlines
a numba function from another file (the surrogate's kernels inline the law twins of
``solver/scaling.py`` and ``solver/nondim.py``; the env's fused step inlines the surrogate)
keeps running the old code after that other file changes. :func:`depend_on` folds the
dependencies' stamps (name, mtime, size) into the cache stamp of every kernel of a module,
so editing any of them recompiles the kernel at its next use.
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import Any

from numba.core.dispatcher import Dispatcher

__all__ = ["depend_on"]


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
