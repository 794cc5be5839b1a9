"""Scaling-law backend: cycle-averaged dynamics of :class:`solver.surrogate.SurrogateModel`."""

from __future__ import annotations

import numpy as np

from solver.cycle_result import CycleBatch
from solver.surrogate import FAIL_NONFINITE, FAILURE_REASONS, SurrogateModel
from swimenv.backends.base import Backend, CompiledCycle, CycleOutcome

__all__ = ["SurrogateBackend"]

#: Failure reason of a swimmer whose cycle is not finite (also for an unknown code).
NON_FINITE = FAILURE_REASONS[FAIL_NONFINITE]


class SurrogateBackend(Backend):
    """Batched scaling-law swimmers; the state is the mean speed U of each swimmer.

    Each cycle starts at theta = 0 and ends there (whole periods of
    theta0 sin(2 pi f t)), so the pitch angle is continuous across gait changes. The
    returned :class:`~solver.cycle_result.CycleBatch` is a buffer reused by the next call:
    copy what you keep. The cycle is also offered compiled (:meth:`compiled_cycle`), for
    the env's one-kernel step.
    """

    def __init__(self, model: SurrogateModel, n_envs: int = 1) -> None:
        super().__init__(n_envs)
        self.model = model
        self._batch = CycleBatch.empty(self.n_envs, model.n_sub + 1)
        self._ok = CycleOutcome(cycle=self._batch, failure=[None] * self.n_envs)

    def reset(self, speed: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Set the speed [m/s] of the swimmers in ``mask`` (all when None)."""
        speed = np.broadcast_to(np.asarray(speed, dtype=float), (self.n_envs,))
        if mask is None:
            self.speed[:] = speed
        else:
            self.speed[mask] = speed[mask]

    def run_cycle(self, frequency: np.ndarray, amplitude: np.ndarray) -> CycleOutcome:
        """One cycle of the cycle-averaged ODE for every swimmer."""
        batch = self._batch
        if self.model.run_cycles_into(self.speed, frequency, amplitude, batch) == 0:
            self.speed[:] = batch.values[:, 0]
            return self._ok
        outcome = self.outcome()
        finite = np.array([f is None for f in outcome.failure])
        self.speed[:] = np.where(finite, batch.speed_end, self.speed)
        return outcome

    def compiled_cycle(self) -> CompiledCycle:
        """The packed model, this backend's speeds and its batch buffer (see base class)."""
        model, tabs = self.model.packed()
        return CompiledCycle(model, tabs, self.speed, self._batch)

    def outcome(self) -> CycleOutcome:
        """Failures of the batch's last cycle: a swimmer fails when a value is not finite;
        the reason is the one its failure code (``speed_trace[i, 0]``) names."""
        finite = np.isfinite(self._batch.values).all(axis=1)
        if finite.all():
            return self._ok
        codes = self._batch.speed_trace[:, 0]
        failure: list[str | None] = [
            None if ok else FAILURE_REASONS.get(int(code) if code == code else 0, NON_FINITE)
            for ok, code in zip(finite, codes, strict=True)
        ]
        return CycleOutcome(cycle=self._batch, failure=failure)
