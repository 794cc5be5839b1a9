"""The interface every physics backend offers to the env.

A backend owns the simulation state of a batch of ``n_envs`` swimmers and advances it one
pitching cycle at a time. The env knows nothing of panels or scaling laws: it maps actions
to gaits, asks the backend for a cycle, and turns the result into observation and reward.
A backend that cannot continue (solver blow-up) reports it per swimmer in ``failure``
instead of returning NaN. Every backend reports a cycle as the neutral
:class:`solver.cycle_result.CycleBatch`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from solver import validate
from solver.cycle_result import CycleBatch
from solver.gait import Gait

__all__ = ["Backend", "CompiledCycle", "CycleOutcome"]


@dataclass
class CycleOutcome:
    """One cycle for the batch: the physics, and a failure reason per swimmer (or None).

    ``ok`` is True when no swimmer failed (computed once, at construction).
    """

    cycle: CycleBatch
    failure: list[str | None]
    ok: bool = field(init=False)

    def __post_init__(self) -> None:
        self.ok = all(f is None for f in self.failure)


class CompiledCycle(NamedTuple):
    """What a backend with a numba cycle hands the env's fused step kernel.

    ``model`` and ``tabs`` are :meth:`solver.surrogate.model.SurrogateModel.packed`; ``speed`` is
    the backend's own state vector and ``batch`` its result buffer, both written in place
    by the kernel; :meth:`Backend.outcome` then reads the failures from ``batch``.
    ``memory`` is the wake-memory coefficients (:mod:`solver.surrogate.wake_memory`; empty for the
    quasi-steady dynamics) and ``wake`` the (n, 2) wake state the kernel advances.
    """

    model: np.ndarray
    tabs: np.ndarray
    speed: np.ndarray
    batch: CycleBatch
    memory: np.ndarray
    wake: np.ndarray


class Backend(ABC):
    """Batched swimmer simulation advanced one pitching cycle per call."""

    def __init__(self, n_envs: int) -> None:
        self.n_envs = validate.integer("n_envs", n_envs, lo=1)
        self.speed = np.zeros(self.n_envs)

    @abstractmethod
    def reset(self, speed: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Start fresh simulations at ``speed`` [m/s] for the swimmers in ``mask``."""

    @abstractmethod
    def run_cycle(
        self, frequency: np.ndarray, amplitude: np.ndarray, gaits: list[Gait] | None = None
    ) -> CycleOutcome:
        """Advance every swimmer by one cycle of the gait (f [Hz], A*), theta continuous.

        ``gaits``: one :class:`solver.gait.Gait` per swimmer for a family other than the
        sinusoid (its f and A* are ``frequency`` and ``amplitude``); None plays the sinusoid.
        A backend that cannot run a family raises ValueError naming the one it runs.
        """

    def compiled_cycle(self) -> CompiledCycle | None:
        """The backend's cycle as a numba kernel can run it, or None (the default: the env
        then calls :meth:`run_cycle`). A backend returning one also implements
        :meth:`outcome`."""
        return None

    def outcome(self) -> CycleOutcome:
        """The :class:`CycleOutcome` of the cycle a fused kernel just wrote into the batch."""
        raise NotImplementedError(f"{type(self).__name__} has no compiled cycle")
