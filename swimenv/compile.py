"""Compile every numba kernel of a documented use ahead of time, with a progress bar.

A fresh install compiles each kernel at its first use (numba's on-disk cache keeps it
afterwards, and a notice says so while it lasts: ``solver.compile_notice``).
:func:`compile_kernels` (the ``swimenv compile`` command) does it all at once: it runs
the smallest real call of each kernel family, so the signatures compiled are exactly the
ones the envs use. On a warm cache it only loads them (about a second).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

import swimenv
from solver import compile_notice
from solver.surrogate.model import PARALLEL_MIN_BATCH, SurrogateModel

__all__ = ["TARGETS", "compile_kernels"]


def _single_env() -> None:
    import gymnasium as gym

    env = gym.make(swimenv.ENV_ID)  # its construction compiles the float32/64 steps
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.step(np.zeros(2))


def _vector_env() -> None:
    import gymnasium as gym

    env = gym.make_vec(swimenv.ENV_ID, num_envs=PARALLEL_MIN_BATCH)
    env.reset(seed=0)
    for _ in range(2):  # the first two steps run the threaded and the serial kernel
        env.step(env.action_space.sample())


def _surrogate_batch() -> None:
    model = SurrogateModel(2.0, 0.1)
    for n in (1, PARALLEL_MIN_BATCH):
        model.run_cycles(np.full(n, 0.2), np.full(n, 1.0), np.full(n, 0.4))


def _bem() -> None:
    import gymnasium as gym

    env = gym.make(swimenv.ENV_ID, backend="bem", resolution="coarse", steps_per_cycle=8)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()


#: What ``swimenv compile`` compiles: (name, what runs it, BEM?) in order.
TARGETS: tuple[tuple[str, Callable[[], None], bool], ...] = (
    ("single env step", _single_env, False),
    ("vector env step (serial and threaded)", _vector_env, False),
    ("surrogate batch kernels", _surrogate_batch, False),
    ("panel method (BEM) step", _bem, True),
)


def compile_kernels(bem: bool = True, progress: bool = True) -> list[tuple[str, float]]:
    """Compile (or load from numba's cache) the kernels of every target in ``TARGETS``,
    the BEM's only if ``bem``; returns (name, seconds) per target. ``progress`` shows a
    bar with the target in hand and the time spent (on stderr); the per-kernel notices
    stay muted meanwhile."""
    chosen: Sequence[tuple[str, Callable[[], None], bool]] = [t for t in TARGETS if bem or not t[2]]
    timings: list[tuple[str, float]] = []
    with compile_notice.muted():
        if not progress:
            for name, run, _ in chosen:
                start = time.perf_counter()
                run()
                timings.append((name, time.perf_counter() - start))
            return timings
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            SpinnerColumn,
            TextColumn,
            TimeElapsedColumn,
        )

        columns = (
            SpinnerColumn(),
            TextColumn("swimenv compile: {task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
        )
        with Progress(*columns, console=Console(stderr=True)) as bar:
            task = bar.add_task(chosen[0][0], total=len(chosen))
            for name, run, _ in chosen:
                bar.update(task, description=name)
                start = time.perf_counter()
                run()
                timings.append((name, time.perf_counter() - start))
                bar.advance(task)
            bar.update(task, description="done")
    return timings
