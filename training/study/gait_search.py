"""The BEM's own optimum over each gait family at given target speeds (a direct search).

Inviscid forces and the quadratic virtual-body drag make the self-propelled problem free of
a time scale: playing the same stroke at frequency f instead of 1 Hz scales every velocity
by f and time by 1/f, so the periodic cruise at f is the cruise at 1 Hz with speed U = f U_1
and power P = f^3 P_1, exactly (the panel method's time step, wake and Kutta panel are fixed
fractions of the cycle and of U dt; :func:`frequency_invariance` measures it). One cruise
per stroke shape (A*, shape) at 1 Hz therefore gives the gait of every target speed U_t:
f = U_t / U_1, P = P_1 (U_t / U_1)^3. The search minimises that power over (A*, shape)
within the family's box, with f kept inside the env's frequency box by an exact penalty,
by scipy's bounded Nelder-Mead in the box's unit coordinates (:func:`search_target`).

``swimenv gait-search`` (:mod:`training.study.gait_search_run`) writes ``search.json``
under its output folder; its schema (version :data:`SCHEMA_VERSION`)::

    {"schema": 1, "what": str,
     "task": {"aspect_ratio", "lighthill", "mass_ratio", "chord", "resolution",
              "step_factor", "fine_resolution", "frequency_range": [lo, hi],
              "amplitude_range": [lo, hi], "tol", "max_evals"},
     "targets": [U_t, ...],                      # m/s, those of learn --backend bem
     "invariance": {"gait", "frequencies", "speed_ratio_error", "power_ratio_error"},
     "wall_time_s", "bem_cruises", "bem_seconds",  # this run's; all cached cruises
     "families": {name: {"param_names": ["frequency", "amplitude", *shape],
                         "targets": [row, ...]}}}   # one row per target, in order

    row = {"target": U_t, "params": [f, A*, *shape], "frequency": f, "amplitude": A*,
           "shape": [*shape], "speed": U (= f U_1, equal to U_t), "unit_speed": U_1,
           "unit_power": P_1, "power": P [W], "power_vs_sine": P / P_sine - 1,
           "evaluations": int, "feasible": bool,
           "fine": {"frequency", "unit_speed", "unit_power", "power", "power_vs_sine",
                    "f_in_box"} or null,
           "resolution_error": |power_vs_sine - fine.power_vs_sine| or null,
           "survives": bool or null}

The ``sine`` family's rows are the best sinusoid (``power_vs_sine`` 0). ``fine`` reruns the
same stroke at the finer resolution (its own U_1, so its own f for the target; null for a
row within 0.1 % of the sinusoid, which is no finding: ``survives`` false);
``survives`` is true where the difference from the sinusoid keeps its sign there and is,
at both resolutions, larger than its change between them (``resolution_error``).
``step_factor`` > 1: the ``rl`` pair with every level's steps per cycle multiplied (the
preset's 15 and 20 steps give a 5th harmonic 3-4 steps per period, and the search then
finds the time step's error).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

from solver import validate
from solver.gait import get_family
from training.common.io import atomic_write_json

__all__ = [
    "SCHEMA_VERSION",
    "BemCruise",
    "PointCache",
    "frequency_invariance",
    "search_target",
    "target_power",
]

SCHEMA_VERSION = 1
#: Weight of the exact penalty on |ln f| outside the frequency box, in ln P units: larger
#: than d ln P / d ln f (3 along f, more along A* at the box edge), so that the minimum of
#: the penalised objective lies inside the box or on its edge.
PENALTY = 20.0
#: Unit coordinates are rounded to this grid before a cruise, so that searches at
#: different targets share their evaluations through the cache.
GRID = 1e-4
#: Objective of a failed cruise (no thrust, no convergence, a simulation error).
FAILED = 1e3


@dataclass(frozen=True)
class BemCruise:
    """Self-propelled cruise of a stroke at 1 Hz on the BEM: the search's evaluation.

    ``resolution`` is a preset name (``"rl"``: the extrapolated pair; ``"paper"``, ...);
    ``step_factor`` multiplies every level's steps per cycle (a time-step check off the
    preset's validated path). Cruise to |C_T,net| <= ``tol`` within ``max_cycles``.
    """

    aspect_ratio: float = 2.0
    lighthill: float = 0.1
    mass_ratio: float = 1.0
    chord: float = 0.1
    resolution: str = "rl"
    step_factor: int = 1
    tol: float = 1e-5
    max_cycles: int = 60

    def key(self, family: str, amplitude: float, shape: Sequence[float]) -> str:
        """Cache key of one stroke under these numerics (repr of rounded floats)."""
        vals = [round(float(amplitude), 10), *(round(float(s), 10) for s in shape)]
        return json.dumps(
            [
                self.resolution,
                self.step_factor,
                self.aspect_ratio,
                self.lighthill,
                self.mass_ratio,
                self.chord,
                self.tol,
                family,
                vals,
            ]
        )

    def __call__(self, family: str, amplitude: float, shape: Sequence[float]) -> dict[str, Any]:
        """Cruise of (family, A*, shape) at f = 1 Hz: {unit_speed, unit_power, converged,
        cycles, seconds, error}. Failures are recorded, not raised (error names them)."""
        return self.cruise(family, amplitude, shape, 1.0)

    def cruise(
        self, family: str, amplitude: float, shape: Sequence[float], frequency: float
    ) -> dict[str, Any]:
        """:meth:`__call__` at ``frequency`` [Hz] (``unit_speed`` is then the speed U, not
        U/f): the start speed is the scaling law's at f, so the run is the 1 Hz run scaled."""
        from solver.bem import ExtrapolatedSwimmer, SimulationError, make_swimmer
        from solver.laws.cruise import start_speed
        from solver.panel import cycles

        gait = get_family(family).gait(frequency, amplitude, *shape)
        u0 = start_speed(self.aspect_ratio, amplitude, self.lighthill, frequency, self.chord)
        if family == "intermittent":  # mean thrust ~ f^2/duty: U ~ 1/sqrt(duty)
            u0 /= math.sqrt(shape[0])
        kw = {"mass_ratio": self.mass_ratio, "chord": self.chord, "initial_speed": u0}
        sw = make_swimmer(self.aspect_ratio, self.lighthill, resolution=self.resolution, **kw)
        if self.step_factor != 1:
            _refine_steps(sw, self.step_factor)
        t0 = time.perf_counter()
        out: dict[str, Any] = {
            "unit_speed": None,
            "unit_power": None,
            "converged": False,
            "cycles": 0,
            "error": None,
        }
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", cycles.CruiseWarning)
                run = sw.run_to_cruise if isinstance(sw, ExtrapolatedSwimmer) else None
                args = {"tol": self.tol, "max_cycles": self.max_cycles, "progress": False}
                res = run(gait=gait, **args) if run else cycles.run_to_cruise(sw, gait=gait, **args)
            out.update(
                unit_speed=res.stats.speed,
                unit_power=res.stats.power,
                converged=bool(res.converged),
                cycles=res.cycles,
            )
            if not res.converged:
                out["error"] = f"no cruise within {self.max_cycles} cycles"
        except SimulationError as exc:
            out["error"] = str(exc)
        out["seconds"] = time.perf_counter() - t0
        return out


def _refine_steps(swimmer: Any, factor: int) -> None:
    """Multiply the steps per cycle of ``swimmer`` (each level of a pair) by ``factor``."""
    levels = getattr(swimmer, "levels", (swimmer,))
    for lv in levels:
        lv.numerics = replace(lv.numerics, steps_per_cycle=lv.numerics.steps_per_cycle * factor)


class PointCache:
    """Evaluated strokes by key, kept in a JSON file rewritten atomically after each new
    point (a rerun resumes from it); ``None`` path keeps it in memory only."""

    def __init__(self, path: str | Path | None = None) -> None:
        self.path = None if path is None else Path(path)
        self.points: dict[str, dict[str, Any]] = {}
        if self.path is not None and self.path.exists():
            data = json.loads(self.path.read_text())
            if not isinstance(data, dict):
                raise ValueError(f"{self.path} is not a point cache (a JSON object)")
            self.points = data
        self.new = 0

    def get(
        self,
        evaluate: Callable,
        family: str,
        amplitude: float,
        shape: Sequence[float],
        key: str | None = None,
    ) -> dict[str, Any]:
        """The record of (family, A*, shape): cached, or ``evaluate``d and stored."""
        key = key or json.dumps([family, amplitude, list(shape)])
        if key not in self.points:
            self.points[key] = evaluate(family, amplitude, shape)
            self.new += 1
            if self.path is not None:
                atomic_write_json(self.path, self.points, indent=None)
        return self.points[key]


def target_power(
    record: dict[str, Any], target: float, frequency_range: tuple[float, float]
) -> dict[str, Any]:
    """The gait of a 1 Hz cruise ``record`` at target speed U_t: f = U_t/U_1, P = P_1 f^3,
    whether f is in the box, and the penalised objective ln P + PENALTY |ln f outside|."""
    u1, p1 = record.get("unit_speed"), record.get("unit_power")
    if record.get("error") or not u1 or u1 <= 0 or p1 is None or p1 <= 0:
        return {"frequency": None, "power": None, "feasible": False, "objective": FAILED}
    f = target / u1
    lo, hi = frequency_range
    over = max(0.0, math.log(f / hi) if hi < math.inf else 0.0, math.log(lo / f) if lo > 0 else 0.0)
    power = p1 * f**3
    return {
        "frequency": f,
        "power": power,
        "feasible": over <= 1e-12,
        "objective": math.log(power) + PENALTY * over,
    }


def search_target(
    evaluate: Callable[[str, float, Sequence[float]], dict[str, Any]],
    family: str,
    target: float,
    frequency_range: tuple[float, float] = (0.5, 2.5),
    amplitude_range: tuple[float, float] = (0.2, 0.6),
    start: Sequence[float] | None = None,
    max_evals: int = 60,
    cache: PointCache | None = None,
    key: Callable[[str, float, Sequence[float]], str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Minimise the power at speed ``target`` over (A*, shape) of ``family``.

    ``evaluate(family, A*, shape)`` returns a 1 Hz cruise record (``unit_speed``,
    ``unit_power``, ``error``; :class:`BemCruise` on the BEM, anything of that form for a
    test); f follows as U_t / U_1 (:func:`target_power`). Bounded Nelder-Mead over the unit
    coordinates of the box (A* box, the family's shape box) from ``start`` (A*, *shape;
    default: A* at the box's middle and the family's sine shape), at most ``max_evals``
    distinct evaluations. Returns the best feasible point (f inside the box) evaluated,
    with the evaluation count; ValueError for a bad family, target or box.
    """
    fam = get_family(family)
    target = validate.positive("target", target)
    f_lo, f_hi = validate.interval("frequency_range", frequency_range, 0.0, np.inf)
    low, high = fam.box((1.0, 1.0), amplitude_range)
    low, high = low[1:], high[1:]  # (A*, *shape): frequency is set by the target
    max_evals = validate.integer("max_evals", max_evals, lo=2)
    if start is None:
        start = (0.5 * (low[0] + high[0]), *fam.sine_shape)
    x0 = np.asarray(start, dtype=float)
    if x0.shape != low.shape or np.any(x0 < low) or np.any(x0 > high):
        raise ValueError(f"start {list(start)} must be (A*, *shape) inside {low} .. {high}")
    span = np.where(high > low, high - low, 1.0)
    cache = cache or PointCache()
    seen: dict[tuple, dict[str, Any]] = {}

    def params(x: np.ndarray) -> tuple[float, ...]:
        u = np.round(np.clip(x, 0.0, 1.0) / GRID) * GRID
        return tuple(float(v) for v in np.clip(low + u * span, low, high))

    def objective(x: np.ndarray) -> float:
        p = params(x)
        if p not in seen:
            if len(seen) >= max_evals:  # the budget is spent: stop the simplex here
                raise _Budget
            k = key(family, p[0], p[1:]) if key else None
            rec = cache.get(evaluate, family, p[0], p[1:], k)
            seen[p] = {**target_power(rec, target, (f_lo, f_hi)), "record": rec}
            if progress:
                g = seen[p]
                progress(
                    f"{family} U_t={target:.4g} #{len(seen)} A*={p[0]:.4f} "
                    f"shape={[round(v, 4) for v in p[1:]]} f={g['frequency']} P={g['power']}"
                )
        return seen[p]["objective"]

    u0 = (x0 - low) / span
    simplex = [u0]
    for i in range(u0.size):  # steps of a quarter box, inward from an edge
        step = np.zeros_like(u0)
        step[i] = 0.25 if u0[i] <= 0.75 else -0.25
        simplex.append(u0 + step)
    try:
        minimize(
            objective,
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * u0.size,
            options={
                "initial_simplex": np.array(simplex),
                "xatol": 2e-3,
                "fatol": 3e-4,
                "maxfev": 10 * max_evals,
            },
        )
    except _Budget:
        pass
    feasible = [(v["power"], p) for p, v in seen.items() if v["feasible"]]
    if not feasible:
        return {"family": family, "target": target, "feasible": False, "evaluations": len(seen)}
    _, best = min(feasible)
    v = seen[best]
    rec = v["record"]
    return {
        "family": family,
        "target": target,
        "feasible": True,
        "evaluations": len(seen),
        "params": [v["frequency"], *best],
        "frequency": v["frequency"],
        "amplitude": best[0],
        "shape": list(best[1:]),
        "speed": v["frequency"] * rec["unit_speed"],
        "unit_speed": rec["unit_speed"],
        "unit_power": rec["unit_power"],
        "power": v["power"],
    }


class _Budget(Exception):
    """The search's evaluation budget is spent."""


def frequency_invariance(
    evaluate_at: Callable[[float], dict[str, Any]], frequencies: Sequence[float] = (1.0, 1.7)
) -> dict[str, Any]:
    """U/f and P/f^3 of one stroke's cruise at two frequencies: their relative changes.

    ``evaluate_at(f)`` returns {speed, power} of the cruise at f (the same stroke, the same
    numerics). Exact scale invariance gives zero up to the cruise tolerance.
    """
    f1, f2 = (validate.positive("frequency", f) for f in frequencies)
    a, b = evaluate_at(f1), evaluate_at(f2)
    return {
        "frequencies": [f1, f2],
        "speed_ratio_error": (b["speed"] / f2) / (a["speed"] / f1) - 1.0,
        "power_ratio_error": (b["power"] / f2**3) / (a["power"] / f1**3) - 1.0,
        "runs": [a, b],
    }
