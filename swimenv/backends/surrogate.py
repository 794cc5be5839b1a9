"""Scaling-law backend: cycle-averaged dynamics of :class:`solver.surrogate.model.SurrogateModel`,
optionally with the BEM's wake memory (:mod:`solver.surrogate.wake_memory`)."""

from __future__ import annotations

import numpy as np

from solver.cycle_result import CycleBatch
from solver.gait import Gait
from solver.laws.gait_laws import family_pack
from solver.surrogate.gait_cycle import run_gait_cycles
from solver.surrogate.model import FAIL_NONFINITE, FAILURE_REASONS, SurrogateModel
from solver.surrogate.wake_memory import WakeMemory, fresh_wake, run_cycles_memory_into
from swimenv.backends.base import Backend, CompiledCycle, CycleOutcome

__all__ = ["SurrogateBackend"]

#: Failure reason of a swimmer whose cycle is not finite (also for an unknown code).
NON_FINITE = FAILURE_REASONS[FAIL_NONFINITE]


class SurrogateBackend(Backend):
    """Batched scaling-law swimmers; the state is the mean speed U of each swimmer.

    Each cycle starts at theta = 0 and ends there (whole periods of
    theta0 sin(2 pi f t), or of a gait family's stroke), so the pitch angle is continuous
    across gait changes. The
    returned :class:`~solver.cycle_result.CycleBatch` is a buffer reused by the next call:
    copy what you keep. The cycle is also offered compiled (:meth:`compiled_cycle`), for
    the env's one-kernel step.

    ``memory`` (a :class:`solver.surrogate.wake_memory.WakeMemory`) adds the thrust and power
    transient after gait changes that the BEM's wake carries (``dynamics="wake_lag"`` of
    the env); None (default) is the quasi-steady law. The wake state (``self.wake``, one
    row per swimmer) starts fresh at every reset, like a new BEM swimmer's wake.
    """

    def __init__(
        self, model: SurrogateModel, n_envs: int = 1, memory: WakeMemory | None = None
    ) -> None:
        super().__init__(n_envs)
        self.model = model
        self.memory = memory
        self._mem = np.zeros(0) if memory is None else memory.as_array()
        self.wake = fresh_wake(self.n_envs)
        self._batch = CycleBatch.empty(self.n_envs, model.n_sub + 1)
        self._ok = CycleOutcome(cycle=self._batch, failure=[None] * self.n_envs)
        self._pack: np.ndarray | None = None  # the last family's packed tables
        self._pack_family = ""

    def reset(self, speed: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Set the speed [m/s] of the swimmers in ``mask`` (all when None)."""
        speed = np.broadcast_to(np.asarray(speed, dtype=float), (self.n_envs,))
        if mask is None:
            self.speed[:] = speed
            self.wake[:] = fresh_wake(self.n_envs)
        else:
            self.speed[mask] = speed[mask]
            self.wake[mask] = fresh_wake(1)

    def run_cycle(
        self, frequency: np.ndarray, amplitude: np.ndarray, gaits: list[Gait] | None = None
    ) -> CycleOutcome:
        """One cycle of the cycle-averaged ODE for every swimmer.

        ``gaits`` (one :class:`~solver.gait.Gait` per swimmer, one family) selects a
        non-sinusoidal stroke (:mod:`solver.surrogate.gait_cycle`); None is the sinusoid
        of (``frequency``, ``amplitude``), today's path. The wake memory follows the
        sinusoid only: with ``memory`` and a family other than the sinusoid, ValueError.
        """
        batch = self._batch
        if gaits is not None and any(g.family != "sine" for g in gaits):
            return self._run_family(gaits)
        if self.memory is None:
            bad = self.model.run_cycles_into(self.speed, frequency, amplitude, batch)
        else:
            model, tabs = self.model.packed()
            u0 = np.ascontiguousarray(self.speed, dtype=np.float64)
            f = np.ascontiguousarray(frequency, dtype=np.float64).reshape(-1)
            a = np.ascontiguousarray(amplitude, dtype=np.float64).reshape(-1)
            bad = run_cycles_memory_into(model, tabs, self._mem, self.wake, u0, f, a, batch)
        if bad == 0:
            self.speed[:] = batch.values[:, 0]
            return self._ok
        outcome = self.outcome()
        finite = np.array([f is None for f in outcome.failure])
        self.speed[:] = np.where(finite, batch.speed_end, self.speed)
        return outcome

    def _run_family(self, gaits: list[Gait]) -> CycleOutcome:
        """One cycle of a gait family's swimmers (the shape's box checked first)."""
        families = {g.family for g in gaits}
        if len(families) != 1 or len(gaits) != self.n_envs:
            raise ValueError(
                f"gaits: one per swimmer ({self.n_envs}) of one family, got {len(gaits)} "
                f"of {sorted(families)}"
            )
        (family,) = families
        if self.memory is not None:
            raise ValueError(
                f"dynamics='wake_lag' (the wake memory) is fitted on sinusoids only; the "
                f"{family} gait runs with dynamics='quasi_steady'"
            )
        if self._pack is None or self._pack_family != family:
            self._pack, self._pack_family = family_pack(family), family
        f = np.array([g.frequency for g in gaits])
        a = np.array([g.amplitude for g in gaits])
        shape = np.array([g.shape for g in gaits])
        _, bad = run_gait_cycles(self.model, family, self.speed, f, a, shape, self._batch,
                                 self._pack)  # fmt: skip
        if bad == 0:
            self.speed[:] = self._batch.values[:, 0]
            return self._ok
        outcome = self.outcome()
        finite = np.array([f is None for f in outcome.failure])
        self.speed[:] = np.where(finite, self._batch.speed_end, self.speed)
        return outcome

    def compiled_cycle(self) -> CompiledCycle:
        """The packed model, this backend's speeds and its batch buffer (see base class)."""
        model, tabs = self.model.packed()
        return CompiledCycle(model, tabs, self.speed, self._batch, self._mem, self.wake)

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
