"""Numerical parameters of the unsteady panel method, kept apart from the physics.

:class:`Numerics` gathers what a :class:`solver.panel.stepper.Swimmer` needs beyond the
problem itself (wing, fluid, gait): panel counts, time step, wake model and kernel switches,
validated once, and turns them into the wake's :class:`solver.panel.wake.WakeParams`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver import validate
from solver.panel.body import KUTTA_CONDITIONS
from solver.panel.geometry import Resolution, resolve_resolution
from solver.panel.kernels import FAR_FACTOR
from solver.panel.near_wake import check_near_wake
from solver.panel.presets import DEFAULT_RESOLUTION, EXTRAPOLATED_LEVELS, MESH_PRESETS, table_steps
from solver.panel.wake import WakeParams

__all__ = [
    "CORE_CHORDS",
    "FAR_FACTOR_MIN",
    "MIN_STEPS_PER_CYCLE",
    "TE_FACTOR_MAX",
    "TE_PANEL_FACTOR",
    "WAKE_CYCLES_MAX",
    "WAKE_FAR_FACTOR",
    "WAKE_FAR_FACTOR_MIN",
    "WAKE_MODELS",
    "Numerics",
]

#: Attached (Kutta) panel length in units of U dt (Katz & Plotkin sec. 13.8 use 0.2-0.3,
#: the Moored-group BEM 0.4): long enough to keep the first shed row off the trailing edge.
TE_PANEL_FACTOR = 0.4
#: Largest te_factor: the attached panel is the sheet shed during one step, which the flow
#: carries about U dt, and every shed row sits the panel's length behind the trailing edge.
#: Longer, the wing no longer feels its newest wake (the near wake is pushed downstream
#: and the lift deficit it causes fades toward the quasi-steady loads). Measured (AR 2,
#: 12 x 6 half-cosine, 20 steps, fixed U = 0.25 m/s, f = 1 Hz, A* = 0.4, third cycle):
#: thrust 0.0396 / 0.0488 / 0.0632 N at te_factor 0.1 / 0.4 / 0.99, then 0.0722 at 1.5,
#: 0.0888 at 3 and 0.123 N (2.5 times the default's) at 1e6.
TE_FACTOR_MAX = 1.0
#: Krasny core of the wake roll-up in chords (the default of ``Numerics.core``).
CORE_CHORDS = 0.05
#: Multipole switch (panel diameters) for wake-on-body potentials and body-on-wake source
#: velocities: the wake panels are long and wide, and the roll-up needs less accuracy than
#: the body matrix; 3 diameters changed mean thrust and power by < 0.1 % against 5 (AR 2,
#: coarse preset) and halves the step time.
WAKE_FAR_FACTOR = 3.0
#: Smallest number of steps per pitching period (BDF2 and the wake lumping need a few).
MIN_STEPS_PER_CYCLE = 4
#: Smallest multipole switches (panel diameters) :class:`Numerics` accepts. Measured (AR 2,
#: coarse, 20 steps per cycle, fixed U = 0.25 m/s, f = 1 Hz, A* = 0.4, second cycle) against
#: the defaults (thrust 0.04809 N, power 0.03123 W): far_factor 3 / 2 / 1.5 / 1 / 0.5 moved
#: the thrust by 0.1 / 0.8 / 1.7 / 10 / 3 % (power 0.1 / 0.7 / 1.7 / 14 / 20 %), and
#: wake_far_factor 2 / 1.5 / 1 / 0.5 by 0.2 / 0.6 / 3.2 / 5.3 %: below these minima the
#: point-multipole far field is used where it is off by more than 1 % (far_factor = 0:
#: everything far field, thrust -0.0156 N instead of 0.0533 N in the issue's case).
FAR_FACTOR_MIN = 2.0
WAKE_FAR_FACTOR_MIN = 1.5
#: Largest free_wake_cycles / wake_cycles [periods]: a wake this long already holds
#: steps_per_cycle x 1000 rows, far past where the far-wake lumping stops mattering.
WAKE_CYCLES_MAX = 1000.0
#: Wake models: rolled up by the local velocity, or convected at the swimming speed.
WAKE_MODELS = ("free", "convected")


def _refuse_extrapolated(resolution: object) -> None:
    """ValueError naming :func:`make_swimmer` for an extrapolated preset's name: it is a
    pair of levels, not the one mesh a :class:`Numerics` (and a Swimmer) holds."""
    if not isinstance(resolution, str):
        return  # a Resolution (the presets' own levels are built that way, at import)
    if resolution in EXTRAPOLATED_LEVELS:
        raise ValueError(
            f"resolution={resolution!r} is a pair of extrapolated levels, not one mesh: build "
            f"it with solver.bem.make_swimmer(..., resolution={resolution!r}) (an "
            "ExtrapolatedSwimmer)"
        )


@dataclass(frozen=True)
class Numerics:
    """Numerical parameters of a :class:`Swimmer` (the physics lives on the Swimmer).

    ``resolution``: panel counts, a mesh preset of :data:`solver.panel.presets.MESH_PRESETS`
    or a :class:`Resolution` (stored resolved); required, since one Swimmer is one mesh:
    the default numerics of solver and env, the extrapolated pair ``rl``, is built by
    :func:`solver.bem.make_swimmer`. ``steps_per_cycle``: time steps per pitching period
    (>= 4; None: the preset's own from the table, coarse 30, paper 50, a Resolution 30).
    ``core``: Krasny core [m] of the wake roll-up (None: ``CORE_CHORDS`` chords). Far-wake
    lumping: the newest ``free_wake_cycles`` periods are free, older rows frozen and merged
    ``merge_rows`` at a time (None: the largest divisor of the period up to a quarter of
    it), rows older than
    ``wake_cycles`` periods dropped (``free_wake_cycles=None`` keeps the whole wake free,
    ``wake_cycles=None`` never drops). ``single_precision``: float32 roll-up Biot-Savart
    with float64 sums. ``te_factor``: attached Kutta panel length in U dt, in (0, 1] (see
    ``TE_FACTOR_MAX``). ``far_factor``: multipole switch of the body matrix (>= 2),
    ``wake_far_factor`` of the wake couplings (>= 1.5; panel diameters, see
    ``FAR_FACTOR_MIN``). ``kutta``: the Kutta condition of
    :func:`solver.panel.body.kutta_operator` (None: ``"extrapolated"`` for half-cosine
    chordwise spacing, else ``"panel"``). ``free_wake_cycles`` may not exceed
    ``wake_cycles``. ``near_wake``: ``"constant"`` (the attached constant-doublet Kutta
    panel) or ``"linear"`` (the newest ``near_wake_rows`` wake steps as linear-doublet strips
    of ``near_wake_subrows`` filaments each; needs ``te_factor=1``:
    :mod:`solver.panel.near_wake`). ``wake_model``: ``"free"`` (roll-up as above) or
    ``"convected"`` (no roll-up: the wake stays where it was shed, convected at U).
    """

    resolution: str | Resolution | None = None
    steps_per_cycle: int | None = None
    core: float | None = None
    free_wake_cycles: float | None = 2.0
    wake_cycles: float | None = 10.0
    merge_rows: int | None = None
    single_precision: bool = True
    te_factor: float = TE_PANEL_FACTOR
    far_factor: float = FAR_FACTOR
    wake_far_factor: float = WAKE_FAR_FACTOR
    kutta: str | None = None
    near_wake: str = "constant"
    near_wake_rows: int = 4
    near_wake_subrows: int = 4
    wake_model: str = "free"

    def __post_init__(self) -> None:
        _refuse_extrapolated(self.resolution)
        validate.optional(validate.integer, "steps_per_cycle", self.steps_per_cycle,
                          lo=MIN_STEPS_PER_CYCLE)  # fmt: skip
        validate.optional(validate.non_negative, "core", self.core)
        for name in ("free_wake_cycles", "wake_cycles"):
            validate.optional(validate.in_range, name, getattr(self, name), 0.0, WAKE_CYCLES_MAX)
        validate.optional(validate.integer, "merge_rows", self.merge_rows, lo=1)
        te = validate.positive("te_factor", self.te_factor)
        if te > TE_FACTOR_MAX:
            raise ValueError(
                f"te_factor must lie in (0, {TE_FACTOR_MAX:g}], got {self.te_factor!r}: the "
                "attached Kutta panel is the wake sheet shed during one step, which the flow "
                "carries about U dt; a longer panel pushes the near wake away from the "
                "trailing edge and inflates the thrust toward the quasi-steady value"
            )
        if (
            self.free_wake_cycles is not None
            and self.wake_cycles is not None
            and self.free_wake_cycles > self.wake_cycles
        ):
            raise ValueError(
                f"free_wake_cycles = {self.free_wake_cycles!r} exceeds wake_cycles = "
                f"{self.wake_cycles!r}: rows older than wake_cycles periods are dropped, so "
                "the free wake cannot be longer; raise wake_cycles (or None: never drop)"
            )
        validate.in_range("far_factor", self.far_factor, FAR_FACTOR_MIN, lo_closed=True)
        validate.in_range(
            "wake_far_factor", self.wake_far_factor, WAKE_FAR_FACTOR_MIN, lo_closed=True
        )
        validate.optional(validate.one_of, "kutta", self.kutta, KUTTA_CONDITIONS)
        check_near_wake(self.near_wake, self.near_wake_rows, self.near_wake_subrows,
                        self.te_factor)  # fmt: skip
        validate.one_of("wake_model", self.wake_model, WAKE_MODELS)
        if not isinstance(self.single_precision, bool | np.bool_):
            raise ValueError(
                f"single_precision must be True or False, got {self.single_precision!r}"
            )
        object.__setattr__(self, "single_precision", bool(self.single_precision))
        # the mesh last, so that a bad value of another field is named whatever the mesh
        if self.resolution is None:
            raise ValueError(
                "Numerics needs a resolution (a Swimmer simulates one mesh): one of the mesh "
                f"presets {sorted(MESH_PRESETS)} or a Resolution; the default of the solver "
                f"and the env, the extrapolated pair {DEFAULT_RESOLUTION!r}, is built by "
                "solver.bem.make_swimmer(...) without a resolution"
            )
        steps = table_steps(self.resolution) if self.steps_per_cycle is None else None
        object.__setattr__(self, "resolution", resolve_resolution(self.resolution))
        if steps is not None:  # the table's steps of that preset (or of a custom mesh)
            object.__setattr__(self, "steps_per_cycle", steps)

    def wake_params(self, chord: float) -> WakeParams:
        """The :class:`WakeParams` of these numerics for a wing of ``chord`` [m]."""
        n = int(self.steps_per_cycle)
        merge_rows = self.merge_rows
        if merge_rows is None:
            # the largest divisor of the period not above a quarter of it: merged groups
            # then tile whole periods (drops stay phase-aligned)
            merge_rows = max(d for d in range(1, n // 4 + 1) if n % d == 0)
        if self.wake_model == "convected":
            free = 0
            max_steps = None if self.wake_cycles is None else max(round(self.wake_cycles * n), 1)
        elif self.free_wake_cycles is None:
            free, max_steps = None, None
        else:
            free = max(1, int(round(self.free_wake_cycles * n)))
            max_steps = (
                None if self.wake_cycles is None else max(int(round(self.wake_cycles * n)), free)
            )
        return WakeParams(
            core=CORE_CHORDS * chord if self.core is None else float(self.core),
            free_steps=free,
            merge_rows=int(merge_rows) if free is not None else 1,
            max_steps=max_steps,
            drop_chunk=n,
            single=self.single_precision,
            # one unmerged frozen period between the free and the merged wake: merging
            # right behind the free rows changed mean thrust by 1.5 % (AR 2, k = 1)
            merge_after=None if free is None else free + n,
            near_wake=self.near_wake,
            near_rows=self.near_wake_rows,
            near_subrows=self.near_wake_subrows,
        )
