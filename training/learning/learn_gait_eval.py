"""The BEM side of ``swimenv learn --gait`` (:mod:`training.learning.learn_gait`).

* :func:`gait_episode`: a policy playing a gait family on the BEM at one target, its settled
  speed, power and gait (shape parameters included) and its power at equal speed; cached.
* :func:`sine_reference`: the best sinusoid on the BEM at each target (one cruise per A*,
  the time-scale invariance, as ``swimenv transfer``).
* :func:`load_search`: the BEM's own optimum over the family at each target, from the
  direct search's results file.
* :func:`target_strokes`: the compared strokes (learned, best sinusoid, optimum) swum at
  U_t on the rl preset and the paper level (one 1 Hz cruise each, the time-scale
  invariance: the direct search's own evaluation, :func:`stroke_power`).
* :func:`compare_target`: one target's comparison row (differences, their resolution
  errors, findings).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

import swimenv
from solver.gait import Gait, get_family
from training.common.cases import episode_record, episode_record_problems, read_cache_record
from training.common.episode import TRACE_KEYS, run_episode
from training.common.io import atomic_write_json, jsonable, read_json
from training.learning.learn_bem import PROJECT_ROOT
from training.transfer.study import cache_key

__all__ = [
    "CHECK_LEVELS",
    "DEFAULT_SEARCH",
    "compare_target",
    "family_gait",
    "gait_episode",
    "is_finding",
    "load_search",
    "sine_reference",
    "stroke_power",
    "target_strokes",
]

#: The direct search's results (the BEM's optimum over each family at the learn targets).
DEFAULT_SEARCH = PROJECT_ROOT / "benchmarks" / "results" / "gait_search" / "search.json"
#: The BEM levels of the resolution check: the preset the agents swim on, and a finer one.
CHECK_LEVELS = ("rl", "paper")
#: The comparisons of one target: (key, gait a, gait b) of the power ratio P_a / P_b - 1.
COMPARISONS = (
    ("learned_vs_sine", "learned", "sine"),
    ("learned_vs_optimum", "learned", "optimum"),
    ("optimum_vs_sine", "optimum", "sine"),
)


def gait_episode(
    agent: Any,
    target: float,
    env_kwargs: dict[str, Any],
    gait: str,
    cycles: int,
    settle: int,
    label: str,
    cache_dir: Path | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """``agent`` on ``gym.make(ENV_ID, target_speed=U_t, initial_speed=U_t, **env_kwargs)``
    for ``cycles`` cycles: traces of speed, power and the gait (f, A*, shape), their means
    and standard deviations over the last ``settle`` cycles, the speed error, the power at
    equal speed P (U_t/U)^3 and the settled gait with its frequency scaled to U_t
    (``gait_at_target``: the time-scale invariance). Cached under ``cache_dir`` by inputs."""
    import gymnasium as gym

    family = get_family(gait)
    keys = (*TRACE_KEYS, *family.param_names[2:])
    inputs = jsonable(
        {
            "what": "gait episode",
            "target": float(target),
            "cycles": int(cycles),
            "settle": int(settle),
            "label": label,
            **env_kwargs,
        }
    )
    path = None if cache_dir is None else Path(cache_dir) / f"{cache_key('gaitep', **inputs)}.json"
    rec = read_cache_record(path, inputs, episode_record_problems) if path else None
    if rec is None:
        start = time.perf_counter()
        env = gym.make(
            swimenv.ENV_ID, target_speed=float(target), initial_speed=float(target), **env_kwargs
        )
        if progress:
            print(f"  policy on the BEM at U_t = {target:.3f} m/s ({cycles} cycles)")
        ep = run_episode(env, agent, seed=0, cycles=cycles, keys=keys)
        env.close()
        rec = episode_record(inputs, target, ep, settle, time.perf_counter() - start)
        if path is not None:
            atomic_write_json(path, rec)
    st = rec["settled"]
    n = max(1, min(settle, len(rec["traces"]["speed"])))
    std = {k: float(np.std(rec["traces"][k][-n:])) for k in family.param_names}
    shape = [st[k] for k in family.param_names[2:]]
    scale = float(target) / st["speed"]
    return {
        "target": float(target),
        "speed": st["speed"],
        "speed_error": rec["speed_error"],
        "power": st["power"],
        "power_equal_speed": st["power"] * scale**3,
        "gait": {"frequency": st["frequency"], "amplitude": st["amplitude"], "shape": shape},
        "gait_at_target": {
            "frequency": st["frequency"] * scale,
            "amplitude": st["amplitude"],
            "shape": shape,
        },
        "settled_std": std,
        "steady": bool(max(std.values()) <= 5e-3),
        "failure": rec["failure"],
        "traces": rec["traces"],
    }


def family_gait(gait: str, params: dict[str, Any]) -> Gait:
    """The :class:`Gait` of family ``gait`` with ``params`` (frequency, amplitude, shape)."""
    return get_family(gait).gait(params["frequency"], params["amplitude"], *params["shape"])


def sine_reference(
    config: Any, targets: list[float], cache_dir: Path, progress: bool = False
) -> tuple[list[dict], list[dict | None]]:
    """(the BEM's cruise table of the sinusoid, its best gait per target) on the rl preset:
    one self-propelled cruise per A* of the transfer study's grid at 1.5 Hz, the best
    gait by the time-scale invariance (:func:`training.transfer.search.best_gait`)."""
    from solver.bem import default_steps
    from training.transfer.run import AMPLITUDES
    from training.transfer.search import best_gait
    from training.transfer.study import bem_cruise, cruise_table

    swimmer = {
        "aspect_ratio": config.aspect_ratio,
        "lighthill": config.lighthill,
        "mass_ratio": config.mass_ratio,
        "chord": config.chord,
        "density": config.density,
        "resolution": "rl",
        "steps_per_cycle": default_steps("rl", None),
    }
    records = [bem_cruise(a, 1.5, swimmer, 1e-4, 40, cache_dir, progress, 15) for a in AMPLITUDES]
    table = cruise_table(records, config)
    best = [best_gait(table, t, config.frequency_range, config.chord) for t in targets]
    return table, best


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and np.isfinite(x)


def load_search(
    path: str | Path,
    gait: str,
    aspect_ratio: float,
    lighthill: float,
    targets: list[float] | None = None,
    required: bool = False,
) -> dict | None:
    """The direct search's optimum of family ``gait`` at (AR, Li) on the rl preset, from its
    ``search.json`` (:mod:`training.study.gait_search` gives the schema): {"method",
    "fine_resolution", "per_target": one entry per ``targets`` (None where the search has no
    such target, matched to 1e-6 relative, or found no feasible stroke), each {"target",
    "power", "frequency", "amplitude", "shape", "fine_power", "search_sine_power"}}. A
    missing file, another task or no such family is None (``required``: ValueError saying
    which)."""
    path = Path(path)
    data = read_json(path) if path.is_file() else None

    def missing(why: str) -> None:
        if required:
            raise ValueError(f"--search {path}: {why}")
        return None

    if not isinstance(data, dict) or not isinstance(data.get("families"), dict):
        return missing("no such file, or not a gait search's results (no 'families')")
    task = data.get("task") if isinstance(data.get("task"), dict) else {}
    if not (
        _close(task.get("aspect_ratio"), aspect_ratio)
        and _close(task.get("lighthill"), lighthill)
        and task.get("resolution", "rl") == "rl"
    ):
        return missing(
            f"a search at AR {task.get('aspect_ratio')}, Li {task.get('lighthill')}"
            f", {task.get('resolution')!r}, not AR {aspect_ratio:g}, Li "
            f"{lighthill:g} on the rl preset"
        )
    fam = data["families"].get(gait)
    if not isinstance(fam, dict):
        return missing(f"no {gait} family (it holds {sorted(data['families'])})")

    def rows(name: str) -> list[dict]:
        got = (data["families"].get(name) or {}).get("targets") or []
        return [
            r
            for r in got
            if isinstance(r, dict)
            and _number(r.get("target"))
            and _number(r.get("power"))
            and r["power"] > 0
            and r.get("feasible", True)
        ]

    found, sines = rows(gait), rows("sine")
    per_target = []
    for t in targets if targets is not None else [r["target"] for r in found]:
        r = next((r for r in found if _close(r["target"], t)), None)
        s = next((r for r in sines if _close(r["target"], t)), None)
        fine = (r or {}).get("fine") if isinstance((r or {}).get("fine"), dict) else {}
        per_target.append(
            None
            if r is None
            else {
                "target": float(t),
                "power": float(r["power"]),
                "frequency": float(r["frequency"]),
                "amplitude": float(r["amplitude"]),
                "shape": [float(v) for v in r.get("shape", [])],
                "fine_power": fine.get("power") if _number(fine.get("power")) else None,
                "search_sine_power": float(s["power"]) if s else None,
            }
        )
    return {
        "method": data.get("what"),
        "fine_resolution": task.get("fine_resolution"),
        "per_target": per_target,
    }


def _close(a: Any, b: float, rel: float = 1e-6) -> bool:
    return _number(a) and abs(float(a) - b) <= rel * max(abs(b), 1e-12)


def stroke_power(
    family: str,
    amplitude: float,
    shape: list[float],
    target: float,
    config: Any,
    level: str,
    cache: Any,
) -> dict[str, Any]:
    """The power [W] of the stroke (family, A*, shape) swum at ``target`` on the BEM at
    ``level``: one self-propelled 1 Hz cruise (:class:`training.study.gait_search.BemCruise`,
    the direct search's own evaluation, kept in ``cache``, a ``PointCache``), then f = U_t/U_1
    and P = P_1 f^3 (:func:`training.study.gait_search.target_power`)."""
    from training.study.gait_search import BemCruise, target_power

    ev = BemCruise(
        aspect_ratio=config.aspect_ratio,
        lighthill=config.lighthill,
        mass_ratio=config.mass_ratio,
        chord=config.chord,
        resolution=level,
    )
    rec = cache.get(
        ev,
        family,
        float(amplitude),
        [float(v) for v in shape],
        key=ev.key(family, amplitude, shape),
    )
    got = target_power(rec, float(target), tuple(config.frequency_range))
    return {
        "frequency": got["frequency"],
        "power": got["power"],
        "f_in_box": bool(got["feasible"]),
        "converged": bool(rec.get("converged")),
        "error": rec.get("error"),
    }


def target_strokes(
    learned: dict[str, Any],
    sine: dict[str, Any] | None,
    optimum: dict[str, Any] | None,
    gait: str,
    config: Any,
    target: float,
    levels: tuple[str, ...],
    cache: Any,
    progress: bool = False,
) -> dict:
    """The strokes compared at one target, each swum at U_t on every ``levels`` preset
    (:func:`stroke_power`): the learned one (its settled A* and shape), the best sinusoid's
    and the optimum's; {name: {"family", "amplitude", "shape", level: {...}}}."""
    strokes = {
        "learned": (
            gait,
            learned["gait_at_target"]["amplitude"],
            learned["gait_at_target"]["shape"],
        )
    }
    if sine is not None:
        strokes["sine"] = ("sine", sine["amplitude"], [])
    if optimum is not None:
        strokes["optimum"] = (gait, optimum["amplitude"], optimum["shape"])
    out = {}
    for name, (fam, amp, shape) in strokes.items():
        out[name] = {"family": fam, "amplitude": amp, "shape": list(shape)}
        for level in levels:
            # the search's own cruises of its optimum, where it ran them on this level
            known = (
                optimum.get({"rl": "power", "paper": "fine_power"}.get(level, ""))
                if (name == "optimum")
                else None
            )
            if known is not None:
                f = optimum["frequency"] if level == "rl" else None
                out[name][level] = {
                    "frequency": f,
                    "power": known,
                    "f_in_box": True,
                    "converged": True,
                    "error": None,
                    "from": "search",
                }
                continue
            if progress:
                print(
                    f"  {name} stroke {fam} A* {amp:.4f} {list(shape)} at U_t = {target:.3f}"
                    f" m/s, {level}"
                )
            out[name][level] = stroke_power(fam, amp, shape, target, config, level, cache)
    return out


def is_finding(coarse: float, fine: float) -> bool:
    """Whether a power difference holds under resolution: the rl and the paper level give it
    the same sign, and each exceeds the gap between them (|d_rl - d_paper|), so that neither
    level's value is mostly resolution error."""
    gap = abs(coarse - fine)
    return bool(coarse * fine > 0 and min(abs(coarse), abs(fine)) > gap)


def compare_target(
    target: float,
    learned: dict[str, Any],
    sine: dict[str, Any] | None,
    optimum: dict[str, Any] | None,
    strokes: dict[str, Any],
) -> dict:
    """One target's row: the powers at equal speed (the rl preset's cruise of each stroke at
    U_t) of the learned stroke, the best sinusoid and the optimum; each difference
    P_a/P_b - 1; when the strokes ran on the paper level too, that level's difference and
    the resolution error (P_a/P_b)_rl / (P_a/P_b)_paper - 1; and whether it is a finding:
    both levels agree on its sign and each level's difference exceeds the change between
    them in size (:func:`is_finding`)."""

    def power(name: str, level: str) -> float | None:
        run = (strokes.get(name) or {}).get(level)
        return run["power"] if run and run["power"] and not run["error"] else None

    diffs, fine, errs, finding = {}, {}, {}, {}
    for key, a, b in COMPARISONS:
        pa, pb = power(a, "rl"), power(b, "rl")
        if pa is None or pb is None:
            continue
        diffs[key] = pa / pb - 1.0
        fa, fb = power(a, CHECK_LEVELS[1]), power(b, CHECK_LEVELS[1])
        fine[key] = None if fa is None or fb is None else fa / fb - 1.0
        errs[key] = None if fine[key] is None else (1.0 + diffs[key]) / (1.0 + fine[key]) - 1.0
        finding[key] = None if fine[key] is None else is_finding(diffs[key], fine[key])
    return {
        "target": float(target),
        "learned": {
            k: learned[k]
            for k in (
                "speed",
                "speed_error",
                "power_equal_speed",
                "gait_at_target",
                "settled_std",
                "steady",
                "failure",
            )
        },
        "sine": None
        if sine is None
        else {k: sine.get(k) for k in ("frequency", "amplitude", "power", "active_bound")},
        "optimum": optimum,
        "power": {name: power(name, "rl") for name in ("learned", "sine", "optimum")},
        "difference": diffs,
        "difference_paper": fine,
        "resolution_error": errs,
        "finding": finding,
        "strokes": strokes,
    }
