"""Unsteady 3D boundary-element backend: one :class:`solver.bem.Swimmer` per env.

The simulation persists across env steps: the wake, the speed and the pitch phase carry
over, and each step runs one whole pitching period at the new gait (theta = 0 at every
cycle boundary, so theta is continuous). ``reset`` builds a fresh swimmer at the given
speed, passed explicitly: no path leaves the panel method to pick a start speed. A
solver failure (``SimulationError``: non-finite values, wake through the body,
reversed speed U <= 0, runaway speed) is reported as the step's ``failure`` and the
swimmer is discarded.
"""

from __future__ import annotations

import numba
import numpy as np

from solver import validate
from solver.cycle_result import CycleBatch
from solver.gait import Gait
from swimenv.backends.base import Backend, CycleOutcome

__all__ = ["BEMBackend", "VISCOUS_INFO"]

#: The drag model's cycle means added to the env's info with a viscous ``drag_model``
#: (:class:`solver.panel.cycles.CycleStats` fields; NaN at reset and after a failure).
VISCOUS_INFO = (
    "friction_drag", "rod_drag", "separation_upper", "separation_lower", "separated_fraction",
)  # fmt: skip


class BEMBackend(Backend):
    """A single self-propelled BEM swimmer behind the backend interface.

    ``swimmer_kwargs`` go to :func:`solver.bem.make_swimmer` (a :class:`solver.bem.Swimmer`,
    or the Richardson-extrapolated pair of ``resolution="rl"``, the default when none is
    given: aspect_ratio, lighthill, mass_ratio, chord, density, resolution,
    steps_per_cycle, ...) except ``mode`` and
    ``initial_speed``, which the backend sets (self-propelled, started at the speed given
    to :meth:`reset`). The solver's numba kernels run on ``bem_threads`` threads during a
    cycle (default 1: measured at the
    coarse preset, 30 steps per cycle, 2 cores, 4.3 cycles/s on one thread and 6.8 on two
    when the cores are idle, but 1.75 on two beside one busy process, since a parallel
    region then waits for its descheduled worker; run several env processes for
    parallelism on a shared machine). None leaves numba's setting alone.
    """

    def __init__(self, n_envs: int = 1, bem_threads: int | None = 1, **swimmer_kwargs) -> None:
        if n_envs != 1:
            raise ValueError(
                "the BEM backend simulates one swimmer per env: use gym.make (or a "
                "Sync/AsyncVectorEnv of single envs), not the native vector env"
            )
        super().__init__(1)
        for key in ("mode", "initial_speed"):
            if key in swimmer_kwargs:
                raise ValueError(
                    f"BEMBackend sets {key!r} itself (self-propelled, started at the speed "
                    "given to reset); do not pass it"
                )
        self.swimmer_kwargs = dict(swimmer_kwargs)
        self.bem_threads = validate.optional(validate.integer, "bem_threads", bem_threads, lo=1)
        from solver.bem import default_steps

        kw = self.swimmer_kwargs
        steps, numerics = kw.get("steps_per_cycle"), kw.get("numerics")
        if numerics is not None and kw.get("resolution") is None:  # it names its own mesh
            steps = numerics.steps_per_cycle if steps is None else steps
        else:  # the one preset table's (resolution None: make_swimmer's default, the env's)
            steps = default_steps(kw.get("resolution"), steps)
        self.steps_per_cycle = int(steps)
        self.swimmer = None
        self._dead: str | None = None
        viscous = self.swimmer_kwargs.get("drag_model", "virtual_body") != "virtual_body"
        self._viscous = dict.fromkeys(VISCOUS_INFO, float("nan")) if viscous else {}
        self._batch = CycleBatch.empty(1, self.steps_per_cycle + 1)

    def reset(self, speed: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Start a fresh swimmer (new wake) moving at ``speed`` [m/s] (> 0)."""
        from solver.bem import make_swimmer

        u0 = float(np.asarray(speed, dtype=float).reshape(-1)[0])
        if not (np.isfinite(u0) and u0 > 0):
            raise ValueError(f"the BEM swimmer needs a positive initial speed, got {u0!r}")
        # the start speed is always passed: the panel method is never left to choose one
        self.swimmer = make_swimmer(mode="self_propelled", initial_speed=u0, **self.swimmer_kwargs)
        self.speed[:] = u0
        self._dead = None
        self._viscous = dict.fromkeys(self._viscous, float("nan"))

    def extra_info(self) -> dict[str, float]:
        """The drag model's entries of the last cycle (:data:`VISCOUS_INFO`; empty for the
        virtual body), NaN before the first cycle."""
        return dict(self._viscous)

    def run_cycle(
        self, frequency: np.ndarray, amplitude: np.ndarray, gaits: list[Gait] | None = None
    ) -> CycleOutcome:
        """One pitching period of the BEM at gait (f, A*), or of ``gaits[0]`` (any family)."""
        from solver.bem import SimulationError

        batch = self._batch
        if self.swimmer is None or self._dead is not None or self.swimmer.U is None:
            batch.values[:] = np.nan
            return CycleOutcome(batch, [self._dead or "the BEM swimmer was not reset"])
        u_start = float(self.speed[0])
        previous = numba.get_num_threads()
        if self.bem_threads is not None:
            numba.set_num_threads(min(self.bem_threads, numba.config.NUMBA_NUM_THREADS))
        try:
            if gaits is None:
                stats = self.swimmer.run_cycle(float(frequency[0]), float(amplitude[0]))
            else:
                stats = self.swimmer.run_cycle(gait=gaits[0])
        except SimulationError as exc:
            self._dead = f"BEM solver failure: {exc}"
            batch.values[:] = np.nan
            return CycleOutcome(batch, [self._dead])
        finally:
            numba.set_num_threads(previous)
        u_end = float(self.swimmer.U)
        self._viscous = {k: float(getattr(stats, k)) for k in self._viscous}
        batch.values[0] = (
            u_end,
            stats.speed,
            stats.speed_min,
            stats.speed_max,
            stats.thrust,
            stats.drag,
            stats.power,
        )
        # the stepper keeps no per-step speed history; for drawing the path a linear
        # ramp between the cycle's end speeds is enough (the speed varies by ~1 % per cycle)
        batch.speed_trace[0] = np.linspace(u_start, u_end, batch.speed_trace.shape[1])
        self.speed[:] = u_end
        if not np.isfinite(batch.values).all():
            self._dead = "BEM solver returned non-finite cycle averages"
            return CycleOutcome(batch, [self._dead])
        return CycleOutcome(batch, [None])
