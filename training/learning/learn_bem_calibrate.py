"""The target-speed calibration of a policy on the BEM (``swimenv learn --backend bem``).

A policy trained on the surrogate (and fine-tuned on the BEM within a small budget) settles
a little off its target on the BEM, by a fraction that varies smoothly with the target and
the task (AR, Li). The calibration measures it on the BEM and removes it: at a few
calibration speeds U_c spanning the evaluation targets (none of them an evaluation target)
the policy swims from U_0 = U_c while it is shown the target c U_c, and c is updated from
the settled speed (c <- c U_c / U, then secant steps) until the BEM settles within
``tol`` of U_c or the episodes run out. :class:`TargetCorrectedAgent` is then the policy
shown the target U_t c(U_t), c interpolated between the calibration speeds (held constant
beyond them): the gait search stays the policy's, only the speed it aims at moves.

Where c changes fast (at AR 6 it jumps from 1.000 to 1.093 across the top interval, where
the gait's frequency sits at its bound and only the amplitude is left to add speed),
interpolating between two far neighbours is a guess. The calibration is therefore adaptive:
an interval whose factors differ by more than ``refine_step`` gets a point inside it
(geometric midpoint, moved off any evaluation target), and the interval counts as resolved
once the interpolation between its ends predicts the new point's measured c within
``refine_tol``; otherwise both halves are examined again, up to ``max_points`` speeds in
all. Calibration and evaluation stay separate: every calibration episode swims at a
calibration speed at least ``avoid`` (relative) away from each evaluation target, and the
evaluation's episodes (at the targets, with the final factor table) are never used to set c.

Its gait feedback, learnt on the surrogate, can turn into a period-2 oscillation on the BEM
at the fastest targets (A* alternating 0.37 / 0.47 at 0.508 m/s, AR 2), seed by seed. The
agent therefore applies a one-pole low-pass to the policy's actions, a_n = (1 - s) pi(o_n)
+ s a_(n-1) with ``smoothing`` s (0.5 in ``learn``: the alternating component's loop gain
falls to a third, a constant action passes unchanged), and the calibration is measured with
it in place.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from swimenv.envs.task import OBS_INDEX

__all__ = ["TargetCorrectedAgent", "calibrate", "calibration_speeds", "inner_speed"]


class TargetCorrectedAgent:
    """``agent`` shown the target U_t c(U_t) instead of U_t, its actions low-passed.

    ``speeds`` [m/s] (increasing) and ``factors`` tabulate c; ``speed_scale`` [m/s] is the
    env's observation scale of speeds (``env.unwrapped.task.speed_scale``), so that the
    target column of the observation is read in m/s; ``smoothing`` in [0, 1) is the weight
    of the previous action (0: none; the filter restarts at each reset). Anything else is
    the agent's.
    """

    def __init__(self, agent: Any, speeds, factors, speed_scale: float,
                 smoothing: float = 0.0) -> None:  # fmt: skip
        self.agent = agent
        self.speeds = np.asarray(speeds, dtype=np.float64)
        self.factors = np.asarray(factors, dtype=np.float64)
        if self.speeds.shape != self.factors.shape or self.speeds.size == 0:
            raise ValueError("speeds and factors must be non-empty and of one length")
        if np.any(np.diff(self.speeds) <= 0) or not np.all(np.isfinite(self.factors)):
            raise ValueError("speeds must increase and factors be finite")
        if not speed_scale > 0:
            raise ValueError(f"speed_scale must be positive, got {speed_scale!r}")
        if not 0.0 <= smoothing < 1.0:
            raise ValueError(f"smoothing must lie in [0, 1), got {smoothing!r}")
        self.speed_scale = float(speed_scale)
        self.smoothing = float(smoothing)
        self.column = OBS_INDEX["target_speed"]
        self._last: np.ndarray | None = None

    def on_reset(self, env: Any) -> None:
        """A new episode: the filter forgets the last action (and the agent is told)."""
        self._last = None
        if callable(getattr(self.agent, "on_reset", None)):
            self.agent.on_reset(env)

    def factor(self, target: float | np.ndarray) -> np.ndarray:
        """c at the target speed(s) [m/s]."""
        return np.interp(target, self.speeds, self.factors)

    def predict(self, obs: np.ndarray, *args: Any, **kwargs: Any):
        """The agent's action for ``obs`` with its target column multiplied by c, low-passed
        with the previous action."""
        shown = np.array(obs, dtype=np.float32, copy=True)
        target = shown[..., self.column].astype(np.float64) * self.speed_scale
        shown[..., self.column] = (shown[..., self.column] * self.factor(target)).astype(np.float32)
        action, state = self.agent.predict(shown, *args, **kwargs)
        if self.smoothing > 0.0:
            action = np.asarray(action, dtype=np.float64)
            if self._last is not None and self._last.shape == action.shape:
                action = (1.0 - self.smoothing) * action + self.smoothing * self._last
            self._last = action
        return action, state

    def __getattr__(self, name: str) -> Any:  # on_reset, name, ...: the agent's own
        if name == "agent":
            raise AttributeError(name)
        return getattr(self.agent, name)


def calibration_speeds(targets, reachable: tuple[float, float], n: int = 4) -> list[float]:
    """``n`` speeds evenly spaced in log from 0.9 x the lowest to 1.08 x the highest of
    ``targets`` (inside the ``reachable`` cruise speeds): around the evaluation targets,
    none of them one of them for three targets."""
    lo = max(0.9 * min(targets), reachable[0] * 1.02)
    hi = min(1.08 * max(targets), reachable[1] * 0.98)
    return np.geomspace(lo, hi, n).tolist()


def _measure(agent, label, bem_kwargs, speed_scale, u_c, cycles, settle, tol, max_episodes,
             cache_dir, progress, smoothing) -> dict[str, Any]:  # fmt: skip
    """c at one calibration speed ``u_c``: c <- c U_c / U, then secant steps on the settled
    speed error, until it is within ``tol`` or ``max_episodes`` episodes are spent."""
    from training.transfer import policy  # looked up at call time: tests stand in a BEM

    tried: list[tuple[float, float]] = []
    c = 1.0
    for _ in range(max_episodes):
        shown = TargetCorrectedAgent(agent, [u_c], [c], speed_scale, smoothing)
        tag = f"{label}|target x{c:.6f}" + (f"|smoothing {smoothing:g}" if smoothing else "")
        ep = policy.policy_episode(shown, u_c, bem_kwargs, cycles, settle, tag, cache_dir,
                                   progress)  # fmt: skip
        err = ep["speed_error"]
        if ep["failure"] is not None or not np.isfinite(err):
            break
        tried.append((c, float(err)))
        if abs(err) <= tol:
            break
        if len(tried) >= 2 and tried[-1][1] != tried[-2][1]:  # secant on err(c)
            (c1, e1), (c2, e2) = tried[-2], tried[-1]
            c = c2 - e2 * (c2 - c1) / (e2 - e1)
        else:  # the settled speed follows the shown target in proportion
            c = c / (1.0 + err)
        c = float(np.clip(c, 0.8, 1.25))  # a bias of a few per cent, never more
    if not tried:
        c = 1.0
    elif abs(tried[-1][1]) <= tol:
        c = tried[-1][0]
    print(f"calibration at U_c={u_c:.4f} m/s: c = {c:.4f} "
          f"({', '.join(f'{e:+.2%}' for _, e in tried)})")  # fmt: skip
    return {"speed": float(u_c), "factor": c,
            "episodes": [{"factor": a, "speed_error": e} for a, e in tried]}  # fmt: skip


def inner_speed(lo: float, hi: float, targets, avoid: float = 0.02) -> float | None:
    """A calibration speed inside (``lo``, ``hi``) [m/s]: the geometric midpoint, or the
    point at 0.35 / 0.65 of the interval in log, whichever first lies at least ``avoid``
    (relative) from every evaluation target; None if none does or the interval is narrower
    than 2 ``avoid`` (a point there would add little and sit next to a neighbour)."""
    if not hi > lo > 0 or hi / lo < 1.0 + 2.0 * avoid:
        return None
    for frac in (0.5, 0.35, 0.65):
        u = lo * (hi / lo) ** frac
        if all(abs(u / t - 1.0) >= avoid for t in targets):
            return float(u)
    return None


def calibrate(
    agent: Any,
    label: str,
    bem_kwargs: dict[str, Any],
    speed_scale: float,
    speeds: list[float],
    cycles: int = 30,
    settle: int = 10,
    tol: float = 0.0025,
    max_episodes: int = 3,
    cache_dir: str | Path | None = None,
    progress: bool = False,
    smoothing: float = 0.0,
    targets: list[float] | None = None,
    refine_step: float = 0.02,
    refine_tol: float = 0.005,
    max_points: int = 8,
) -> dict[str, Any]:
    """Measure c at each calibration speed on the BEM, then refine where it changes fast
    (module docstring).

    ``bem_kwargs`` are the BEM env's keywords (the policy's own task); each episode is
    cached under ``cache_dir`` with ``label``, c and ``smoothing`` in its label. ``targets``
    are the evaluation targets that added points keep away from (none: no refinement).
    Returns ``speeds`` (increasing), ``factors``, ``smoothing``, per speed the episodes'
    (c, settled speed error) in ``points``, and per added point its predicted and measured
    c in ``refinements``.
    """
    if not (refine_step > 0 and refine_tol > 0):
        raise ValueError("refine_step and refine_tol must be positive")
    if max_points < len(speeds):
        raise ValueError(f"max_points must be >= the {len(speeds)} initial speeds")
    args = (cycles, settle, tol, max_episodes, cache_dir, progress, smoothing)
    points = [_measure(agent, label, bem_kwargs, speed_scale, u, *args) for u in speeds]
    refinements: list[dict[str, float]] = []
    resolved: set[tuple[float, float]] = set()
    while targets is not None and len(points) < max_points:
        points.sort(key=lambda p: p["speed"])
        todo = None
        for a, b in zip(points[:-1], points[1:], strict=True):
            key = (a["speed"], b["speed"])
            if key in resolved or abs(b["factor"] - a["factor"]) <= refine_step:
                continue
            u = inner_speed(a["speed"], b["speed"], targets)
            if u is None:
                resolved.add(key)
                continue
            todo = (a, b, u)
            break
        if todo is None:
            break
        a, b, u = todo
        predicted = float(np.interp(u, [a["speed"], b["speed"]], [a["factor"], b["factor"]]))
        new = _measure(agent, label, bem_kwargs, speed_scale, u, *args)
        points.append(new)
        refinements.append({"speed": u, "predicted": predicted, "factor": new["factor"]})
        if abs(new["factor"] - predicted) <= refine_tol:  # interpolation holds here
            resolved.update({(a["speed"], u), (u, b["speed"])})
    points.sort(key=lambda p: p["speed"])
    return {"speeds": [p["speed"] for p in points], "factors": [p["factor"] for p in points],
            "points": points, "refinements": refinements, "tol": tol, "cycles": cycles,
            "settle": settle, "smoothing": smoothing, "refine_step": refine_step,
            "refine_tol": refine_tol, "max_points": max_points}  # fmt: skip
