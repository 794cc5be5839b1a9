"""A one-line message with an elapsed counter while numba compiles the project's kernels.

A kernel's first use on a fresh install compiles it (seconds to a minute on two busy
cores); afterwards numba's on-disk cache loads it in well under a second. Without a word
that first call looks like a hang, so numba's compile events (``numba.core.event``, which
fire only for a real compile, never for a cache load) of the project's own functions
start a notice: after ``DELAY_S`` of compiling, stderr shows

    swimenv: compiling the surrogate step kernel (first use, ~15 s; cached afterwards) 12 s

with the seconds counting on a terminal (written once, completed with the total, in a
log). :func:`compile_group` makes kernels compiled one after the other one notice (the
first BEM step compiles a dozen small ones). ``SWIMENV_COMPILE_NOTICE=0`` silences it.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from numba.core import event

__all__ = [
    "DELAY_S",
    "KERNELS",
    "compile_group",
    "describe",
    "install",
    "muted",
    "seconds_compiling",
]

#: Seconds of compiling before the notice shows (a cache load or a small helper's
#: compile never reaches it).
DELAY_S = 1.0
#: Seconds between updates of the counter on a terminal.
TICK_S = 0.25
#: What a kernel is called in the notice and about how long its first compile takes (cold
#: cache, two loaded cores, ``benchmarks/results/first_use.json``), by module and function.
KERNELS: dict[str, tuple[str, int]] = {
    "swimenv.envs.kernels._fused_serial": ("the surrogate step kernel", 10),
    "swimenv.envs.kernels._fused_parallel": ("the parallel surrogate step kernel", 20),
    "swimenv.envs.kernels.gait_kernel": ("the env's gait kernel", 2),
    "swimenv.envs.kernels.outputs_kernel": ("the env's output kernel", 3),
    "solver.surrogate.model.one_cycle": ("the surrogate's cycle integrator", 10),
    "solver.surrogate.model._cycles_serial": ("the surrogate's batch kernel", 10),
    "solver.surrogate.model._cycles_parallel": ("the surrogate's parallel batch kernel", 15),
}
#: Names of function groups by module prefix (for kernels not in KERNELS).
MODULES: dict[str, tuple[str, int]] = {
    "solver.panel.": ("the panel method's kernels", 30),
    "solver.surrogate.wake_memory": ("the wake-memory kernels", 15),
    "solver.viscous.boundary_layer": ("the boundary-layer kernels", 10),
    "solver.": ("a solver kernel", 5),
    "swimenv.": ("an env kernel", 5),
}
_ENV = "SWIMENV_COMPILE_NOTICE"


def describe(qualname: str) -> tuple[str, int] | None:
    """(name in the notice, typical first-compile seconds) of the function ``qualname``
    (``module.function``), or None for a function outside the project (numba's own)."""
    if qualname in KERNELS:
        return KERNELS[qualname]
    for prefix, entry in MODULES.items():
        if qualname.startswith(prefix):
            return entry
    return None


class _Notice(threading.Thread):
    """One notice: shown after ``DELAY_S`` of compiling, counting on a terminal, its line
    completed when the compile (or the :func:`compile_group`) ends."""

    def __init__(self, label: str, estimate: int, stream: TextIO) -> None:
        super().__init__(name="swimenv-compile-notice", daemon=True)
        self.label, self.estimate, self.stream = label, estimate, stream
        self.start_time = time.perf_counter()
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.stopped = threading.Event()
        self.shown = False

    def _head(self) -> str:
        return f"swimenv: compiling {self.label} (first use, ~{self.estimate} s; cached afterwards)"

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken stream: the notice is optional
            pass

    def run(self) -> None:
        if self.stopped.wait(DELAY_S):
            return
        self.shown = True
        self._write(self._head() + ("" if self.tty else " ..."))
        while self.tty and not self.stopped.wait(TICK_S):
            self._write(f"\r{self._head()} {time.perf_counter() - self.start_time:.0f} s")

    def finish(self) -> float:
        """End the notice (its line completed if it showed); the seconds it lasted."""
        took = time.perf_counter() - self.start_time
        self.stopped.set()
        self.join()
        if self.shown:
            head = f"\r{self._head()}" if self.tty else ""
            self._write(f"{head} done in {took:.0f} s\n")
        return took


class _State:
    """The process's notice state (compile events arrive on the compiling thread)."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.depth = 0  # nesting of project compiles (a kernel compiles its callees)
        self.group: tuple[str, int] | None = None
        self.notice: _Notice | None = None
        self.muted = 0
        self.total = 0.0  # seconds of project compiles so far (tests, benchmarks)

    def enabled(self) -> bool:
        if self.muted:
            return False
        return os.environ.get(_ENV, "1").strip().lower() not in ("0", "false", "no", "off")

    def begin(self, entry: tuple[str, int]) -> None:
        with self.lock:
            self.depth += 1
            if self.notice is None:
                label, estimate = self.group or entry
                stream = _stream() if self.enabled() else _Silent()
                self.notice = _Notice(label, estimate, stream)
                self.notice.start()

    def end(self) -> None:
        with self.lock:
            self.depth = max(self.depth - 1, 0)
            if self.depth == 0 and self.group is None:
                self.stop()

    def stop(self) -> None:
        with self.lock:
            if self.notice is not None:
                self.total += self.notice.finish()
                self.notice = None


def _stream() -> TextIO:
    """Where notices go: stderr (looked up at each notice, so a redirect takes effect)."""
    return sys.stderr


class _Silent:
    """A stream that drops what it gets (a muted notice still counts the seconds)."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


_STATE = _State()


class _Listener(event.Listener):
    """Starts and ends notices on numba's compile events of the project's functions."""

    @staticmethod
    def _entry(ev: event.Event) -> tuple[str, int] | None:
        dispatcher = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        func = getattr(dispatcher, "py_func", None)
        if func is None:
            return None
        return describe(f"{func.__module__}.{func.__qualname__}")

    def on_start(self, ev: event.Event) -> None:
        entry = self._entry(ev)
        if entry is not None:
            _STATE.begin(entry)

    def on_end(self, ev: event.Event) -> None:
        if self._entry(ev) is not None:
            _STATE.end()


_LISTENER: _Listener | None = None


def install() -> None:
    """Listen to numba's compile events (idempotent; importing this module does it)."""
    global _LISTENER
    if _LISTENER is None:
        _LISTENER = _Listener()
        event.register("numba:compile", _LISTENER)


@contextmanager
def muted() -> Iterator[None]:
    """No notices inside the block (a caller that shows its own progress)."""
    with _STATE.lock:
        _STATE.muted += 1
    try:
        yield
    finally:
        with _STATE.lock:
            _STATE.muted -= 1


@contextmanager
def compile_group(label: str, estimate: int) -> Iterator[None]:
    """Inside the block, the project's kernels compiled one after the other share one
    notice named ``label`` (about ``estimate`` s), ended with the block; nothing shows if
    nothing compiles (a warm cache). Nested groups keep the outer one."""
    with _STATE.lock:
        outer = _STATE.group
        if outer is None:
            _STATE.group = (label, int(estimate))
    try:
        yield
    finally:
        if outer is None:
            with _STATE.lock:
                _STATE.group = None
                if _STATE.depth == 0:
                    _STATE.stop()


def seconds_compiling() -> float:
    """Seconds this process has spent compiling the project's kernels (shown or muted),
    counted when each notice ends."""
    return _STATE.total


install()
