"""Whether this process may run the BEM's parallel numba kernels (fork safety)."""

from __future__ import annotations

import os

__all__ = ["forked_openmp_problem"]

#: True in a process forked from one that had imported this module (the default start
#: method of ``gym.make_vec(..., vectorization_mode="async")`` on Linux).
_FORKED = False


def _mark_forked() -> None:
    global _FORKED
    _FORKED = True


os.register_at_fork(after_in_child=_mark_forked)


def forked_openmp_problem() -> str | None:
    """Why the BEM's parallel numba kernels cannot run in this process, or None.

    numba's ``omp`` threading layer on GNU OpenMP is not fork-safe: a process forked after
    its parent ran a parallel kernel is killed by numba at its first parallel kernel
    ("Terminating: fork() called from a process already using GNU OpenMP"), which an
    AsyncVectorEnv reports as an EOFError. The BEM env checks this at ``reset`` (inside the
    worker's error handling, so the parent gets this message instead).
    """
    if not _FORKED:
        return None
    import numba

    try:
        layer = numba.threading_layer()  # inherited from the parent; ValueError if unused
    except ValueError:
        return None
    if layer != "omp":
        return None
    from numba.np.ufunc import omppool

    if getattr(omppool, "openmp_vendor", "GNU") != "GNU":
        return None
    return (
        "the BEM's numba kernels cannot run in this process: it was forked (the default "
        "start method of vectorization_mode='async' on Linux) from a process that had "
        "already run numba's GNU OpenMP threads, which are not fork-safe. Make the async "
        "vector env before running any BEM in the parent process, or pass "
        "vector_kwargs={'context': 'forkserver'} (or 'spawn') to gym.make_vec"
    )
