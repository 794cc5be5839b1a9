"""Whole pitching periods of a :class:`solver.panel.stepper.Swimmer` and the cruise search.

:func:`run_cycle` plays one period of a gait (f, A*) and returns its :class:`CycleStats`
(cycle means, normalised as in :mod:`solver.nondim`); :func:`run_to_cruise` repeats
self-propelled cycles until the mean net thrust vanishes (the paper's |C_T,net| <= 1e-5),
optionally correcting the speed between cycles by a Newton step on C_T,net(U).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from solver import validate
from solver.gait import Gait
from solver.nondim import (
    dynamic_pressure_force,
    net_thrust_coefficient,
    power_scale,
    thrust_scale,
)
from solver.panel.kinematics import CallablePitch, SinusoidalPitch

if TYPE_CHECKING:
    from solver.panel.stepper import Swimmer

__all__ = [
    "CRUISE_MAX_CYCLES",
    "CRUISE_TOL",
    "CruiseSearch",
    "CruiseWarning",
    "MAX_SPEED_JUMP",
    "SECANT_MIN_SPEED_CHANGE",
    "SECANT_SLOPE_BOUNDS",
    "CruiseResult",
    "CycleStats",
    "cycle_stats",
    "derived_coefficients",
    "diagnose",
    "mesh_label",
    "model_slope",
    "newton_jump",
    "run_cycle",
    "run_to_cruise",
]

#: Newton step of the cruise search: the secant slope dC_T,net/dU of the last two cycles
#: replaces the model slope -2 (C_T,net + C_D)/U (C_D the cycle's own drag coefficient,
#: see :func:`model_slope`) only when it lies between these multiples of it (both slopes
#: are negative). Outside, the secant is dominated by the start-up transient (the wake
#: still remembers the previous speed) and the model is safer.
SECANT_SLOPE_BOUNDS = (0.5, 4.0)
#: The secant needs the two cycles' mean speeds to differ by more than this fraction of U:
#: a smaller difference is transient noise, and dividing by it gives a meaningless slope.
SECANT_MIN_SPEED_CHANGE = 1e-4
#: Largest speed jump between two cycles, as a fraction of U: far from cruise a full Newton
#: step can overshoot (into a negative speed, or a runaway the next cycle cannot recover).
MAX_SPEED_JUMP = 0.2
#: Cruise criterion |C_T,net| <= CRUISE_TOL (the paper's) and the cycle limit of
#: run_to_cruise: the defaults of every swimmer's run_to_cruise.
CRUISE_TOL, CRUISE_MAX_CYCLES = 1e-5, 60


@dataclass(frozen=True)
class CycleStats:
    """Cycle averages of one pitching period.

    Dimensional: ``speed`` (mean U), ``speed_min``, ``speed_max`` [m/s], ``thrust``,
    ``drag`` (mean D = 1/2 rho Li S_p U^2), ``lift`` [N], ``power`` [W]; ``efficiency`` =
    T U / P. Coefficients (S_p = s c, A = A* c): ``C_T`` = T/(rho S_p f^2 A^2), ``C_P`` =
    P/(rho S_p f^2 A^2 U), ``C_T_net`` = (T - D)/(1/2 rho S_p U^2), ``k`` = f c/U, ``St`` =
    f A/U. ``cycle`` is the cycle's index, ``n_steps`` its time steps, ``wake_panels`` the
    wake size at its end.
    """

    cycle: int
    frequency: float
    amplitude: float
    n_steps: int
    speed: float
    speed_min: float
    speed_max: float
    thrust: float
    drag: float
    power: float
    efficiency: float
    k: float
    St: float
    C_T: float
    C_P: float
    C_T_net: float
    lift: float
    wake_panels: int
    friction_drag: float = 0.0
    rod_drag: float = 0.0
    separation_upper: float = float("nan")
    separation_lower: float = float("nan")
    separated_fraction: float = 0.0

    def to_dict(self) -> dict:
        """Plain-dict view (for JSON result files)."""
        return dict(self.__dict__)


@dataclass
class CruiseResult:
    """Outcome of :func:`run_to_cruise`: the last cycle and the history.

    ``converged`` (|C_T,net| <= tol at the last cycle), ``cycles`` run, ``stats`` of the
    last cycle, ``history`` of every cycle and ``speed_jumps`` [m/s] applied after each
    (0.0 where none).
    """

    converged: bool
    cycles: int
    stats: CycleStats
    history: list[CycleStats] = field(default_factory=list)
    speed_jumps: list[float] = field(default_factory=list)


def _require_speed(swimmer: Swimmer) -> None:
    """ValueError unless the swimmer has a speed to start from (the caller's choice)."""
    if swimmer.U is None:
        raise ValueError(
            "the self-propelled swimmer has no speed: pass initial_speed= to Swimmer, e.g. "
            "solver.laws.cruise.start_speed(aspect_ratio, amplitude, lighthill, frequency, chord) "
            "(the scaling law's cruise speed, which shortens the transient)"
        )


def run_cycle(
    swimmer: Swimmer,
    frequency: float | None = None,
    amplitude: float | None = None,
    schedule: Callable[[float], float] | None = None,
    *,
    gait: Gait | None = None,
) -> CycleStats:
    """Run one whole pitching period of ``swimmer`` and return its :class:`CycleStats`.

    The period starts at the current time with theta = 0 (theta stays continuous from
    cycle to cycle whatever the gait); the default schedule is theta0 sin(2 pi f t'),
    theta0 = asin(A*/2), t' the time since the cycle start. ``schedule`` may be any
    callable theta(t') of period 1/f (A* is then only the normalising amplitude; the rate
    is its central difference). ``gait`` (a :class:`solver.gait.Gait`) plays that gait
    with its analytic rate; f and A* are then the gait's (given ones must equal them), and
    the sine family runs the default schedule itself, bit for bit. The swimmer needs a
    speed: ``initial_speed`` (self-propelled; ValueError without it) or ``speed`` (fixed
    velocity).
    """
    if gait is not None:
        frequency, amplitude = _gait_pair(gait, frequency, amplitude, schedule)
    f = validate.positive("frequency", frequency)
    a = validate.in_range("amplitude A*", amplitude, 0.0, 2.0, hi_closed=False)
    _require_speed(swimmer)
    t0 = swimmer.t
    # runaway scale: the larger of the start speed and the peak trailing-edge speed
    te_speed = 2 * np.pi * f * a * swimmer.chord
    if schedule is None and (gait is None or gait.family == "sine"):
        sched = SinusoidalPitch.from_amplitude(a, f, t0)
    elif gait is not None:
        sched = CallablePitch(
            lambda t, t0=t0: gait.theta(t - t0), lambda t, t0=t0: gait.rate(t - t0)
        )
        # a stroke may pitch faster than the sinusoid of its (f, A*): scale by its peak rate
        peak = np.max(np.abs(gait.rate(np.linspace(0.0, 1.0 / f, 257))))
        te_speed *= max(1.0, peak / (2 * np.pi * f * gait.theta0))
    else:
        sched = CallablePitch(lambda t, t0=t0: schedule(t - t0))
    n = swimmer.steps_per_cycle
    swimmer.start_cycle(sched, 1.0 / (f * n), max(swimmer.U, te_speed))
    recs = [swimmer.step() for _ in range(n)]
    swimmer.cycle_index += 1
    return cycle_stats(swimmer, recs, f, a)


def _gait_pair(
    gait: Gait, frequency: float | None, amplitude: float | None, schedule: object
) -> tuple[float, float]:
    """(f, A*) of ``gait``; ValueError for a schedule beside it or a different f or A*."""
    if not isinstance(gait, Gait):
        raise ValueError(f"gait must be a solver.gait.Gait (see get_family), got {gait!r}")
    if schedule is not None:
        raise ValueError("give a gait or a schedule, not both")
    for name, given, own in (("frequency", frequency, gait.frequency),
                             ("amplitude", amplitude, gait.amplitude)):  # fmt: skip
        if given is not None and given != own:
            raise ValueError(f"{name} {given!r} differs from the gait's {own!r}: omit it")
    return gait.frequency, gait.amplitude


def cycle_stats(
    swimmer: Swimmer, records: list[dict], frequency: float, amplitude: float
) -> CycleStats:
    """Means of the step ``records`` of one period at gait (f, A*) as :class:`CycleStats`.

    ``swimmer`` gives the cycle index, the dimensions (chord, density, planform S_p) and
    the wake size; the coefficients are normalised by :mod:`solver.nondim`.
    """
    f, a = frequency, amplitude
    u = np.array([r["speed"] for r in records])
    thrust = float(np.mean([r["thrust"] for r in records]))
    drag = float(np.mean([r["drag"] for r in records]))
    power = float(np.mean([r["power"] for r in records]))
    lift = float(np.mean([r["lift"] for r in records]))
    um = float(u.mean())
    return CycleStats(
        cycle=swimmer.cycle_index,
        frequency=f,
        amplitude=a,
        n_steps=len(records),
        speed=um,
        speed_min=float(u.min()),
        speed_max=float(u.max()),
        thrust=thrust,
        drag=drag,
        power=power,
        lift=lift,
        wake_panels=swimmer.wake.n_panels,
        **derived_coefficients(swimmer, f, a, um, thrust, drag, power),
        **_viscous_means(records),
    )


def derived_coefficients(
    swimmer: Swimmer, f: float, a: float, u: float, thrust: float, drag: float, power: float
) -> dict[str, float]:
    """The CycleStats fields derived from the dimensional means: efficiency T U / P, k, St,
    C_T, C_P and C_T,net (S_p, rho and c of ``swimmer``; :mod:`solver.nondim` scales)."""
    amp = a * swimmer.chord
    rho, s_p = swimmer.density, swimmer.s_p
    return {
        "efficiency": thrust * u / power if power != 0 else float("nan"),
        "k": f * swimmer.chord / u,
        "St": f * amp / u,
        "C_T": thrust / thrust_scale(rho, s_p, f, amp),
        "C_P": power / power_scale(rho, s_p, f, amp, u),
        "C_T_net": net_thrust_coefficient(thrust, drag, rho, s_p, u),
    }


def _viscous_means(records: list[dict]) -> dict[str, float]:
    """Cycle means of the drag model's step entries (those present)."""
    out = {}
    for key in ("friction_drag", "rod_drag", "separated_fraction"):
        if key in records[0]:
            out[key] = float(np.mean([r[key] for r in records]))
    for key in ("separation_upper", "separation_lower"):
        values = np.array([r.get(key, np.nan) for r in records])
        if np.isfinite(values).any():
            out[key] = float(np.nanmean(values))
    return out


class CruiseWarning(RuntimeWarning):
    """A cruise search stopped at ``max_cycles`` without meeting its tolerance."""


def model_slope(swimmer: Swimmer, st: CycleStats) -> float:
    """Model dC_T,net/dU after cycle ``st``: -2 (C_T,net + C_D)/U = -2 T / (1/2 rho S_p U^3).

    The model holds the cycle's mean thrust T fixed and lets its mean drag D (whatever
    the swimmer's drag model: virtual body, the wing's friction, a rod) scale as U^2, so
    C_D = D / (1/2 rho S_p U^2) is the cycle's own and not assumed to be Li. Real drags
    grow as U^1.5-2 (laminar friction to form drag), so the model's slope is at most a
    third too steep near cruise: its step falls short, never overshoots for the drag's
    sake. Zero or positive (no thrust) means no Newton step exists.
    """
    q = dynamic_pressure_force(swimmer.density, swimmer.s_p, st.speed)
    return -2.0 * st.thrust / (q * st.speed)


def newton_jump(swimmer: Swimmer, st: CycleStats, previous: CycleStats) -> float:
    """Speed correction [m/s] toward C_T,net = 0 after cycle ``st`` (clipped).

    The slope is :func:`model_slope`, or the secant of the last two cycles where it lies
    within :data:`SECANT_SLOPE_BOUNDS` of it; no step (0.0) when the mean thrust is not
    positive (C_T,net then has no root the slope points to), and the step is limited to
    :data:`MAX_SPEED_JUMP` of U.
    """
    slope = model_slope(swimmer, st)
    if not slope < 0.0:
        return 0.0
    du_hist = st.speed - previous.speed
    if abs(du_hist) > SECANT_MIN_SPEED_CHANGE * st.speed:
        sec = (st.C_T_net - previous.C_T_net) / du_hist
        lo, hi = SECANT_SLOPE_BOUNDS
        if lo * slope > sec > hi * slope:  # both negative
            slope = sec
    du = -st.C_T_net / slope
    return float(np.clip(du, -MAX_SPEED_JUMP * st.speed, MAX_SPEED_JUMP * st.speed))


class CruiseSearch:
    """One self-propelled cruise search of ``swimmer`` at gait (f, A*), a cycle at a time.

    ``gait`` (a :class:`solver.gait.Gait`, keyword) plays that gait's cycles instead; f and
    A* are then the gait's (given ones must equal them: ValueError otherwise).

    :meth:`advance` plays one cycle and, unless it met ``tol``, corrects the speed by
    :func:`newton_jump` (with ``accelerate``, from the second cycle on). :func:`run_to_cruise`
    drives one search; :class:`solver.panel.extrapolated.ExtrapolatedSwimmer` drives its
    two levels' searches side by side under one progress bar.
    """

    def __init__(
        self,
        swimmer: Swimmer,
        frequency: float | None = None,
        amplitude: float | None = None,
        tol: float = CRUISE_TOL,
        accelerate: bool = True,
        *,
        gait: Gait | None = None,
    ) -> None:
        if gait is not None:  # validated before any cycle: a Gait, and f, A* its own
            frequency, amplitude = _gait_pair(gait, frequency, amplitude, None)
        elif frequency is None or amplitude is None:
            raise ValueError("run_to_cruise needs a frequency and an amplitude, or gait=")
        if swimmer.mode != "self_propelled":
            raise ValueError("run_to_cruise needs mode='self_propelled'")
        _require_speed(swimmer)
        self.swimmer, self.frequency, self.amplitude = swimmer, frequency, amplitude
        self.gait = gait
        self.tol = validate.positive("tol", tol)
        self.accelerate = bool(accelerate)
        self.history: list[CycleStats] = []
        self.jumps: list[float] = []
        self.converged = False

    @property
    def stats(self) -> CycleStats | None:
        """The last cycle's :class:`CycleStats` (None before the first)."""
        return self.history[-1] if self.history else None

    def advance(self) -> CycleStats:
        """Play one cycle; jump the speed toward cruise unless this cycle met ``tol``."""
        if self.gait is None:  # today's call, unchanged
            st = run_cycle(self.swimmer, self.frequency, self.amplitude)
        else:
            st = run_cycle(self.swimmer, gait=self.gait)
        self.history.append(st)
        if abs(st.C_T_net) <= self.tol:
            self.converged = True
            return st
        du = 0.0
        if self.accelerate and len(self.history) >= 2:
            du = newton_jump(self.swimmer, st, self.history[-2])
            if du != 0.0:
                self.swimmer.shift_speed(du)
        self.jumps.append(du)
        return st

    def result(self) -> CruiseResult:
        """The :class:`CruiseResult` so far."""
        return CruiseResult(self.converged, len(self.history), self.stats, self.history,
                            self.jumps)  # fmt: skip

    def diagnosis(self) -> str:
        """Why the search has not met ``tol`` (one clause, for the warning)."""
        return diagnose(self.history, self.jumps)


#: Cycles of the recent trend :func:`diagnose` reads.
_TREND_CYCLES = 5


def diagnose(history: Sequence[CycleStats], jumps: Sequence[float]) -> str:
    """The cause of an unfinished cruise search, read from its cycles and speed jumps."""
    st = history[-1]
    if st.thrust <= 0.0:
        return (
            f"the gait's mean thrust is not positive (T = {st.thrust:.4g} N): it has no "
            "cruise at a positive speed"
        )
    k = min(_TREND_CYCLES, len(jumps))
    recent = [(j, h.speed) for j, h in zip(jumps[-k:], history[-k:], strict=True)]
    limit = [abs(j) >= (1 - 1e-9) * MAX_SPEED_JUMP * u for j, u in recent]
    if k >= 3 and all(limit) and len({np.sign(j) for j, _ in recent}) == 1:
        return (
            f"the speed ran away: the last {k} speed jumps all hit the step limit "
            f"({MAX_SPEED_JUMP:.0%} of U) the same way, U {history[-k].speed:.4g} -> "
            f"{st.speed:.4g} m/s"
        )
    net = [h.C_T_net for h in history[-_TREND_CYCLES:]]
    flips = sum(a * b < 0 for a, b in zip(net, net[1:], strict=False))
    if len(net) >= 3 and flips >= len(net) - 1:
        return "C_T,net changes sign every cycle: the speed oscillates about the cruise"
    if len(net) >= 2 and abs(net[-1]) < abs(net[0]):
        return (
            f"|C_T,net| is still falling ({abs(net[0]):.2e} -> {abs(net[-1]):.2e} over the "
            f"last {len(net)} cycles): more cycles (max_cycles) may reach the tolerance"
        )
    return f"|C_T,net| does not fall ({', '.join(f'{v:.2e}' for v in net)} in the last cycles)"


def warn_not_converged(label: str, searches: Sequence[CruiseSearch]) -> None:
    """Emit a :class:`CruiseWarning` naming each unconverged search's state and cause."""
    parts = [
        f"{name}: |C_T,net| = {abs(s.stats.C_T_net):.3g} > tol {s.tol:.3g} at U = "
        f"{s.stats.speed:.5g} m/s after {len(s.history)} cycles; {s.diagnosis()}"
        for name, s in ((mesh_label(s.swimmer), s) for s in searches)
        if not s.converged and s.stats is not None
    ]
    if parts:
        warnings.warn(
            f"{label} did not converge (result.converged is False, its last cycle is no "
            f"cruise): {'; '.join(parts)}",
            CruiseWarning,
            stacklevel=3,
        )


def mesh_label(swimmer: Swimmer) -> str:
    """The swimmer's panel mesh as ``"n_chord x n_span"`` (labels of bars and warnings)."""
    res = swimmer.numerics.resolution
    return f"{res.n_chord}x{res.n_span}"


def cruise_bar(label: str, progress: bool):
    """The tqdm bar of one cruise search: no total (the cycle count is not known ahead)."""
    from tqdm.auto import tqdm  # an optional display dependency, loaded only to show a bar

    return tqdm(total=None, disable=not progress, desc=label, leave=False, unit="cycle")


def run_to_cruise(
    swimmer: Swimmer,
    frequency: float | None = None,
    amplitude: float | None = None,
    tol: float = CRUISE_TOL,
    max_cycles: int = CRUISE_MAX_CYCLES,
    accelerate: bool = True,
    progress: bool = True,
    *,
    gait: Gait | None = None,
) -> CruiseResult:
    """Self-propelled cycles until the cycle-mean |C_T,net| <= ``tol`` (paper's criterion).

    Starts from the swimmer's current speed (``initial_speed`` for a fresh one: ValueError
    without it). With ``accelerate`` the mean speed is corrected between cycles by a Newton
    step on C_T,net(U) (:func:`newton_jump`: the slope of the swimmer's own drag, or the
    secant of the last two cycles when it is resolved), applied without an impulse
    (``Swimmer.shift_speed``); a cycle that meets ``tol`` is always a plain cycle of the
    paper's dynamics, so the stopping state is a true cruise state. A search that ends at
    ``max_cycles`` returns ``converged=False`` and emits a :class:`CruiseWarning` naming
    the cause. ``progress`` shows a tqdm bar labelled with the mesh. ``gait`` (a
    :class:`solver.gait.Gait`, keyword) cruises on that gait's cycles (:func:`run_cycle`'s
    ``gait=``); f and A* may then be omitted. Every argument is checked before a cycle.
    """
    max_cycles = validate.integer("max_cycles", max_cycles, lo=1)
    search = CruiseSearch(swimmer, frequency, amplitude, tol, accelerate, gait=gait)
    label = f"cruise ({mesh_label(swimmer)})"
    with cruise_bar(label, progress) as bar:
        while len(search.history) < max_cycles and not search.converged:
            st = search.advance()
            bar.update(1)
            bar.set_postfix(U=f"{st.speed:.5g}", CTnet=f"{st.C_T_net:.2e}")
    warn_not_converged(label, [search])
    return search.result()
