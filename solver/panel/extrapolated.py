"""Richardson-extrapolated BEM: two coarse members of one refinement family, run side by side.

The panel method converges slowly here: refining the panels and the time step together
(h = 40 / n_chord, steps per cycle = 1.25 n_chord, the attached Kutta panel 0.4 U dt) the
cruise speed and the cycle-mean power approach their limit as C h^p with p ~ 1 (the
observed order, speed 0.5-1.3, power 1.0-1.5 over the check cases of
``benchmarks/bem_reference.py``, ``benchmarks/results/bem_reference.json``): the 16 x 8
mesh at 20 steps is up to 18 % fast and 34 % over in power, the paper preset still up to
8 % and 13 %. Two cheap members of the family, run at the same gait, extrapolate toward
the converged answer: f* = f_fine + (f_fine - f_coarse) / (r^p - 1), r = h_coarse /
h_fine, with p the median effective order between the two levels and the reference (the
order that maps them onto it; it scatters from case to case, 0.97-1.54 for speed, which
is what limits the preset: within 6.3 % of the reference's speed and 4.2 % of its power
on the check cases, ``benchmarks/bench_bem_presets.py``).

:class:`ExtrapolatedSwimmer` holds the two :class:`solver.panel.stepper.Swimmer` levels.
Each is a complete simulation with its own self-propelled dynamics and wake (started at
the same speed, driven by the same gaits); only the cycle means are combined. Preset names
(:data:`EXTRAPOLATED_PRESETS`) are accepted wherever a resolution is (``resolution="rl"``):
:func:`make_swimmer` builds the right swimmer for either.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from solver import validate
from solver.gait import Gait
from solver.panel import cycles
from solver.panel.cycles import CruiseResult, CycleStats
from solver.panel.geometry import Resolution
from solver.panel.numerics import Numerics
from solver.panel.presets import DEFAULT_RESOLUTION, EXTRAPOLATED_LEVELS, table_steps
from solver.panel.state import SwimmerState
from solver.panel.stepper import SimulationError, Swimmer

__all__ = [
    "EXTRAPOLATED_PRESETS",
    "ExtrapolatedPreset",
    "ExtrapolatedSwimmer",
    "default_steps",
    "make_swimmer",
    "preset_steps",
]

#: CycleStats fields extrapolated with the speed's order (speeds, and the forces, which at
#: cruise are the drag of that speed) and with the power's; the rest are recomputed.
_SPEED_FIELDS = (
    "speed",
    "speed_min",
    "speed_max",
    "thrust",
    "drag",
    "lift",
    "friction_drag",
    "rod_drag",
)  # fmt: skip (the drag model's parts with the drag; separation points: the fine level's)
_POWER_FIELDS = ("power",)


@dataclass(frozen=True)
class ExtrapolatedPreset:
    """Two levels of one refinement family and the observed orders that combine them.

    ``coarse``/``fine``: their :class:`Numerics` (panels and steps per cycle refined by
    the same ``ratio`` = h_coarse / h_fine). ``speed_order``/``power_order``: the order p
    that maps the two levels' cycle-mean speed and power onto the reference, the median
    over the check cases (``benchmarks/results/bem_reference.json``; recomputed in
    ``tests/test_bem_extrapolated.py``).
    """

    name: str
    coarse: Numerics
    fine: Numerics
    ratio: float
    speed_order: float
    power_order: float

    def weight(self, order: float) -> float:
        """w in f* = f_fine + w (f_fine - f_coarse): 1 / (r^p - 1)."""
        return 1.0 / (self.ratio**order - 1.0)

    @property
    def steps_per_cycle(self) -> int:
        """Steps per cycle of the fine level (the one the preset is named by)."""
        return int(self.fine.steps_per_cycle)


def _level(spec: dict[str, Any], level: str) -> Numerics:
    """The :class:`Numerics` of one level of a row of the preset table."""
    n_chord, n_span, n_tip, steps = spec[level]
    res = Resolution(n_chord, n_span, n_tip, chordwise=spec["chordwise"])
    return Numerics(
        resolution=res, steps_per_cycle=steps, free_wake_cycles=spec["free_wake_cycles"]
    )


#: The presets' levels built from the one table, :data:`solver.panel.presets.EXTRAPOLATED_LEVELS`
#: (the refinement ratio is the levels' n_chord ratio: panels and steps refine together).
EXTRAPOLATED_PRESETS: dict[str, ExtrapolatedPreset] = {
    name: ExtrapolatedPreset(
        name=name,
        coarse=_level(spec, "coarse"),
        fine=_level(spec, "fine"),
        ratio=spec["fine"][0] / spec["coarse"][0],
        speed_order=spec["speed_order"],
        power_order=spec["power_order"],
    )
    for name, spec in EXTRAPOLATED_LEVELS.items()
}


def default_steps(resolution: Any, steps_per_cycle: int | None = None) -> int:
    """Steps per cycle a swimmer of ``resolution`` runs: ``steps_per_cycle`` (checked
    against an extrapolated preset by :func:`preset_steps`), or when None the table's
    (:func:`solver.panel.presets.table_steps`: rl 20, coarse 30, paper 50, a Resolution 30;
    ``resolution`` None is :data:`~solver.panel.presets.DEFAULT_RESOLUTION`). An unknown
    preset name is a ValueError naming the choices."""
    resolution = DEFAULT_RESOLUTION if resolution is None else resolution
    steps = table_steps(resolution)  # validates a name
    given = preset_steps(resolution, steps_per_cycle)
    return steps if given is None else given  # a given value as given: its caller validates it


def preset_steps(resolution: Any, steps_per_cycle: int | None) -> int | None:
    """Steps per cycle a swimmer of ``resolution`` runs, checked against its preset.

    An extrapolated preset fixes its time steps (its levels refine panels and dt together,
    and its orders were measured for exactly those): ``steps_per_cycle`` must be None or
    the preset's own, else ValueError naming the validated value. Other resolutions return
    ``steps_per_cycle`` unchanged.
    """
    preset = EXTRAPOLATED_PRESETS.get(resolution) if isinstance(resolution, str) else None
    if preset is None:
        return steps_per_cycle
    if steps_per_cycle is not None and int(steps_per_cycle) != preset.steps_per_cycle:
        raise ValueError(
            f"resolution={resolution!r} is validated at steps_per_cycle="
            f"{preset.steps_per_cycle} only (its two levels run "
            f"{preset.coarse.steps_per_cycle} and {preset.fine.steps_per_cycle} steps: panels "
            f"and time step are refined together), got steps_per_cycle={steps_per_cycle!r}; "
            "leave it unset, or use resolution='paper' or a Resolution for other time steps"
        )
    return preset.steps_per_cycle


class ExtrapolatedSwimmer:
    """Two :class:`Swimmer` levels of a preset whose cycle means are Richardson-extrapolated.

    Takes the problem arguments of :class:`Swimmer` (``aspect_ratio``, ``lighthill``,
    ``mass_ratio``, ``chord``, ``mode``, ``speed``, ``initial_speed``, ``density``,
    ``thickness``) and a preset name. :meth:`run_cycle` plays one period on both levels
    and returns the extrapolated :class:`CycleStats`; :attr:`U` is the extrapolated
    current speed; :meth:`state` and :attr:`mesh` are the fine level's (for drawing).
    """

    def __init__(self, *args: Any, preset: str = DEFAULT_RESOLUTION, **problem: Any) -> None:
        if preset not in EXTRAPOLATED_PRESETS:
            raise ValueError(
                f"unknown extrapolated preset {preset!r}; "
                f"presets are {sorted(EXTRAPOLATED_PRESETS)}"
            )
        self.preset = EXTRAPOLATED_PRESETS[preset]
        self.levels = (
            Swimmer(*args, numerics=self.preset.coarse, **problem),
            Swimmer(*args, numerics=self.preset.fine, **problem),
        )

    # -- the fine level stands for the pair where one swimmer is needed -----------------
    @property
    def fine(self) -> Swimmer:
        """The finer of the two levels."""
        return self.levels[1]

    @property
    def mesh(self):
        """The fine level's panel mesh."""
        return self.fine.mesh

    @property
    def wake(self):
        """The fine level's wake."""
        return self.fine.wake

    def state(self) -> SwimmerState:
        """The fine level's read-only snapshot (:meth:`Swimmer.state`)."""
        return self.fine.state()

    def write_vtk(self, path) -> None:
        """Write the fine level's body and wake to VTK (:meth:`Swimmer.write_vtk`)."""
        self.fine.write_vtk(path)

    def __getattr__(self, name: str) -> Any:
        # problem parameters and counters (chord, mode, lighthill, t, cycle_index, ...)
        # are the same on both levels: read them from the fine one
        if name in _SHARED:
            return getattr(self.levels[1], name)
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    @property
    def steps_per_cycle(self) -> int:
        """Steps per cycle of the fine level."""
        return self.preset.steps_per_cycle

    @property
    def U(self) -> float | None:
        """Extrapolated current swimming speed [m/s] (None before a speed is set)."""
        u_c, u_f = (lv.U for lv in self.levels)
        if u_c is None or u_f is None:
            return None
        return self._extrapolate(u_c, u_f, self.preset.speed_order)

    def shift_speed(self, du: float) -> None:
        """Jump both levels' speeds by ``du`` (see :meth:`Swimmer.shift_speed`)."""
        for lv in self.levels:
            lv.shift_speed(du)

    # -- cycles ---------------------------------------------------------------------------
    def run_cycle(
        self,
        frequency: float | None = None,
        amplitude: float | None = None,
        schedule: Callable[[float], float] | None = None,
        *,
        gait: Gait | None = None,
    ) -> CycleStats:
        """One pitching period on both levels; the extrapolated :class:`CycleStats`.

        Raises :class:`SimulationError` when either level fails, or when the extrapolated
        speed is not positive (the levels then disagree by more than the family's
        convergence allows: no cruise state of the limit can be inferred from them).
        """
        kw = {} if gait is None else {"gait": gait}  # today's call unchanged without a gait
        coarse, fine = (
            cycles.run_cycle(lv, frequency, amplitude, schedule, **kw) for lv in self.levels
        )
        stats = self.combine(coarse, fine)
        u_end = self.U
        if not (stats.speed_min > 0 and u_end is not None and u_end > 0):
            raise SimulationError(
                "extrapolated swimming speed not positive (levels "
                f"{coarse.speed:.6g} and {fine.speed:.6g} m/s)",
                self.fine.step_index,
            )
        return stats

    def run_to_cruise(
        self,
        frequency: float | None = None,
        amplitude: float | None = None,
        tol: float = cycles.CRUISE_TOL,
        max_cycles: int = cycles.CRUISE_MAX_CYCLES,
        accelerate: bool = True,
        progress: bool = True,
        *,
        gait: Gait | None = None,
    ) -> CruiseResult:
        """Each level to its own cruise (:class:`solver.panel.cycles.CruiseSearch`), combined.

        The two levels' searches advance side by side, a cycle each until each meets
        ``tol``, under one progress bar labelled with the preset and its meshes that shows
        the extrapolated speed. ``converged`` when both levels are (else a
        :class:`solver.panel.cycles.CruiseWarning` names the level and its cause);
        ``cycles`` is the larger count; ``history`` and ``speed_jumps`` pair the levels'
        cycles index by index (the shorter level's last cycle repeated, its missing jumps
        zero) and extrapolate them. ``gait`` (a :class:`solver.gait.Gait`, keyword) cruises
        both levels on that gait (:func:`solver.panel.cycles.run_to_cruise`).
        """
        max_cycles = validate.integer("max_cycles", max_cycles, lo=1)
        kw = {} if gait is None else {"gait": gait}  # today's call unchanged without a gait
        searches = [
            cycles.CruiseSearch(lv, frequency, amplitude, tol, accelerate, **kw)
            for lv in self.levels
        ]
        label = f"cruise {self.preset.name} ({' | '.join(map(cycles.mesh_label, self.levels))})"
        order = self.preset.speed_order
        with cycles.cruise_bar(label, progress) as bar:
            for _ in range(max_cycles):
                running = [s for s in searches if not s.converged]
                if not running:
                    break
                for s in running:
                    s.advance()
                c, f = (s.stats for s in searches)
                bar.update(1)
                bar.set_postfix(
                    U=f"{self._extrapolate(c.speed, f.speed, order):.5g}",
                    CTnet=f"{max(abs(c.C_T_net), abs(f.C_T_net)):.2e}",
                )
        cycles.warn_not_converged(label, searches)
        res = [s.result() for s in searches]
        n = max(r.cycles for r in res)
        hist = [
            self.combine(res[0].history[min(i, res[0].cycles - 1)],
                         res[1].history[min(i, res[1].cycles - 1)])
            for i in range(n)
        ]  # fmt: skip
        jumps = [[*r.speed_jumps, *[0.0] * (n - len(r.speed_jumps))] for r in res]
        return CruiseResult(
            converged=all(r.converged for r in res),
            cycles=n,
            stats=self.combine(res[0].stats, res[1].stats),
            history=hist,
            speed_jumps=[self._extrapolate(c, f, order) for c, f in zip(*jumps, strict=True)],
        )

    def combine(self, coarse: CycleStats, fine: CycleStats) -> CycleStats:
        """Extrapolated cycle means of one period from the two levels' :class:`CycleStats`."""
        p = self.preset
        values = {name: getattr(fine, name) for name in _STAT_FIELDS}
        for names, order in ((_SPEED_FIELDS, p.speed_order), (_POWER_FIELDS, p.power_order)):
            for name in names:
                values[name] = self._extrapolate(getattr(coarse, name), getattr(fine, name), order)
        values["wake_panels"] = coarse.wake_panels + fine.wake_panels
        return _with_derived(values, self.fine)

    def _extrapolate(self, coarse: float, fine: float, order: float) -> float:
        return fine + self.preset.weight(order) * (fine - coarse)


_STAT_FIELDS = tuple(f.name for f in dataclasses.fields(CycleStats))
#: Attributes equal on both levels, read from the fine one (and its step count).
_SHARED = frozenset(
    {"aspect_ratio", "lighthill", "mass_ratio", "chord", "density", "mode", "span", "s_p",
     "mass", "t", "theta", "cycle_index", "schedule", "step_index"}
)  # fmt: skip


def _with_derived(values: dict[str, Any], swimmer: Swimmer) -> CycleStats:
    """CycleStats from extrapolated dimensional means, the coefficients recomputed."""
    values.update(
        cycles.derived_coefficients(
            swimmer, values["frequency"], values["amplitude"], values["speed"],
            values["thrust"], values["drag"], values["power"],
        )
    )  # fmt: skip
    return CycleStats(**values)


def make_swimmer(
    *args: Any, resolution: Any = None, **kwargs: Any
) -> Swimmer | ExtrapolatedSwimmer:
    """A :class:`Swimmer`, or an :class:`ExtrapolatedSwimmer` when ``resolution`` names one.

    ``resolution`` None is the default of solver and env,
    :data:`~solver.panel.presets.DEFAULT_RESOLUTION` (the extrapolated pair ``rl``), unless
    a ``numerics=`` object is passed (it names its own mesh). For an extrapolated preset
    ``steps_per_cycle`` must be None or the preset's own (:func:`preset_steps`) and no other
    numerics keyword is accepted (the preset was validated as it is); anything else goes to
    :class:`Swimmer` unchanged (a mesh preset without ``steps_per_cycle`` runs the table's).
    """
    if resolution is None and "numerics" not in kwargs:
        resolution = DEFAULT_RESOLUTION
    if isinstance(resolution, str) and resolution in EXTRAPOLATED_PRESETS:
        preset_steps(resolution, kwargs.pop("steps_per_cycle", None))
        numerics = sorted(set(kwargs) & {f.name for f in dataclasses.fields(Numerics)})
        if numerics or "numerics" in kwargs:
            raise ValueError(
                f"resolution={resolution!r} fixes its numerics; do not pass "
                f"{', '.join(numerics) or 'numerics'}"
            )
        return ExtrapolatedSwimmer(*args, preset=resolution, **kwargs)
    if resolution is not None:
        kwargs["resolution"] = resolution
    return Swimmer(*args, **kwargs)
