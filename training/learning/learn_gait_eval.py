"""The BEM side of ``swimenv learn --gait`` (:mod:`training.learning.learn_gait`).

* :func:`gait_episode`: a policy playing a gait family on the BEM at one target, its settled
  speed, power and gait (shape parameters included) and its power at equal speed; cached.
* :func:`sine_reference`: the best sinusoid on the BEM at each target (one cruise per A*,
  the time-scale invariance, as ``swimenv transfer``).
* :func:`load_search`: the BEM's own optimum over the family at each target, from the
  direct search's results file.
* :func:`resolution_check`: the compared gaits at U_t, fixed speed, on the rl preset and
  the paper level; the error of each power ratio.
* :func:`compare_target`: one target's comparison row (differences, errors, findings).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

import swimenv
from solver.gait import Gait, get_family
from training.common.cases import episode_record_problems, read_cache_record
from training.common.episode import TRACE_KEYS, run_episode
from training.common.io import atomic_write_json, jsonable, read_json
from training.common.metrics import settled_means, speed_error
from training.learning.learn_bem import PROJECT_ROOT
from training.transfer.study import cache_key

__all__ = [
    "CHECK_LEVELS",
    "DEFAULT_SEARCH",
    "compare_target",
    "family_gait",
    "gait_episode",
    "load_search",
    "resolution_check",
    "sine_reference",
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
    inputs = jsonable({"what": "gait episode", "target": float(target), "cycles": int(cycles),
                       "settle": int(settle), "label": label, **env_kwargs})  # fmt: skip
    path = None if cache_dir is None else Path(cache_dir) / f"{cache_key('gaitep', **inputs)}.json"
    rec = read_cache_record(path, inputs, episode_record_problems) if path else None
    if rec is None:
        start = time.perf_counter()
        env = gym.make(swimenv.ENV_ID, target_speed=float(target), initial_speed=float(target),
                       **env_kwargs)  # fmt: skip
        if progress:
            print(f"  {label.split('|')[0][-40:]} at U_t = {target:.3f} m/s ({cycles} cycles)")
        ep = run_episode(env, agent, seed=0, cycles=cycles, keys=keys)
        env.close()
        rows = {k: v.tolist() for k, v in ep.traces.items()}
        settled = settled_means(rows, settle)
        rec = {
            "inputs": inputs,
            "target": float(target),
            "traces": rows,
            "settled": settled,
            "speed_error": speed_error(settled["speed"], target),
            "failure": ep.failure,
            "wall_time_s": time.perf_counter() - start,
        }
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
        },  # fmt: skip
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

    swimmer = {"aspect_ratio": config.aspect_ratio, "lighthill": config.lighthill,
               "mass_ratio": config.mass_ratio, "chord": config.chord,
               "density": config.density, "resolution": "rl",
               "steps_per_cycle": default_steps("rl", None)}  # fmt: skip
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
    """The direct search's optimum of family ``gait`` at (AR, Li): {"method", "per_target":
    one entry per ``targets`` (None where the search has no such target: matched to 1e-6
    relative), each {"target", "power", "frequency", "amplitude", "shape"}}. A missing file
    or one without the case is None (``required``: ValueError saying what is missing)."""
    path = Path(path)
    data = read_json(path) if path.is_file() else None

    def missing(why: str) -> None:
        if required:
            raise ValueError(f"--search {path}: {why}")
        return None

    if not isinstance(data, dict):
        return missing("no such file, or not a JSON mapping")
    cases = [c for c in data.get("cases", []) if isinstance(c, dict)
             and c.get("family") == gait and _close(c.get("aspect_ratio"), aspect_ratio)
             and _close(c.get("lighthill"), lighthill)]  # fmt: skip
    if not cases:
        return missing(f"no case of the {gait} family at AR {aspect_ratio:g}, Li {lighthill:g}")
    case = cases[0]
    found = [r for r in case.get("targets", []) if isinstance(r, dict) and _number(r.get("target"))
             and _number(r.get("power")) and r["power"] > 0]  # fmt: skip
    per_target = []
    for t in targets if targets is not None else [r["target"] for r in found]:
        r = next((r for r in found if _close(r["target"], t)), None)
        per_target.append(None if r is None else {
            "target": float(t), "power": float(r["power"]),
            "frequency": float(r["frequency"]), "amplitude": float(r["amplitude"]),
            "shape": [float(v) for v in r.get("shape", [])],
        })  # fmt: skip
    return {"method": data.get("method"), "per_target": per_target}


def _close(a: Any, b: float, rel: float = 1e-6) -> bool:
    return _number(a) and abs(float(a) - b) <= rel * max(abs(b), 1e-12)


def _fixed_power(
    gait: Gait, level: str, base: dict[str, Any], speed: float, cycles: int, cache_dir: Path | None
) -> dict[str, float]:
    """Last-cycle mean thrust [N] and power [W] of ``gait`` at a fixed ``speed`` on the BEM
    at ``level`` (from rest in a fresh wake, ``cycles`` cycles); cached."""
    from solver.bem import make_swimmer

    inputs = jsonable({"what": "fixed-speed cycle", "family": gait.family,
                       "params": list(gait.params), "level": level, "speed": float(speed),
                       "cycles": int(cycles), **base})  # fmt: skip
    path = None if cache_dir is None else Path(cache_dir) / f"{cache_key('fixed', **inputs)}.json"

    def problems(rec: Any) -> list[str]:
        ok = isinstance(rec, dict) and all(_number(rec.get(k)) for k in ("thrust", "power"))
        return [] if ok else ["no finite thrust and power"]

    rec = read_cache_record(path, inputs, problems) if path else None
    if rec is None:
        s = make_swimmer(base["aspect_ratio"], base["lighthill"], resolution=level,
                         mode="fixed_velocity", speed=float(speed))  # fmt: skip
        for _ in range(cycles):
            st = s.run_cycle(gait=gait)
        rec = {"inputs": inputs, "thrust": float(st.thrust), "power": float(st.power)}
        if path is not None:
            atomic_write_json(path, rec)
    return {"thrust": rec["thrust"], "power": rec["power"]}


def resolution_check(
    learned: dict[str, Any],
    sine: dict[str, Any] | None,
    optimum: dict[str, Any] | None,
    gait: str,
    base: dict[str, Any],
    target: float,
    cycles: int = 6,
    cache_dir: Path | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """The compared gaits (the learned one scaled to U_t, the best sinusoid, the optimum)
    at the fixed speed U_t on each of :data:`CHECK_LEVELS`; per comparison a vs b the
    resolution error (P_a/P_b)_rl / (P_a/P_b)_paper - 1 of its power ratio."""
    gaits: dict[str, Gait] = {"learned": family_gait(gait, learned["gait_at_target"])}
    if sine is not None:
        gaits["sine"] = get_family("sine").gait(sine["frequency"], sine["amplitude"])
    if optimum is not None:
        gaits["optimum"] = family_gait(gait, optimum)
    runs = {}
    for name, g in gaits.items():
        if progress:
            print(f"  resolution check at U_t = {target:.3f} m/s: {name} {g.params}")
        runs[name] = {level: _fixed_power(g, level, base, target, cycles, cache_dir)
                      for level in CHECK_LEVELS}  # fmt: skip
    errors = {}
    for key, a, b in COMPARISONS:
        if a in runs and b in runs:
            rl = runs[a]["rl"]["power"] / runs[b]["rl"]["power"]
            fine = runs[a]["paper"]["power"] / runs[b]["paper"]["power"]
            errors[key] = rl / fine - 1.0
    return {
        "gaits": {
            n: {"family": g.family, "params": list(g.params), **runs[n]} for n, g in gaits.items()
        },  # fmt: skip
        "errors": errors,
    }


def compare_target(
    target: float,
    learned: dict[str, Any],
    sine: dict[str, Any] | None,
    optimum: dict[str, Any] | None,
    check: dict[str, Any] | None,
) -> dict:
    """One target's row: the powers at equal speed of the learned gait, the best sinusoid and
    the optimum, each difference P_a/P_b - 1, its resolution error, and whether it is a
    finding (|difference| > |error|; None without the check)."""
    power = {"learned": learned["power_equal_speed"],
             "sine": sine["power"] if sine else None,
             "optimum": optimum["power"] if optimum else None}  # fmt: skip
    diffs, errs, finding = {}, {}, {}
    for key, a, b in COMPARISONS:
        if power[a] is None or power[b] is None:
            continue
        diffs[key] = power[a] / power[b] - 1.0
        err = (check or {}).get("errors", {}).get(key)
        errs[key] = err
        finding[key] = None if err is None else bool(abs(diffs[key]) > abs(err))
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
        },  # fmt: skip
        "sine": None
        if sine is None
        else {k: sine.get(k) for k in ("frequency", "amplitude", "power", "active_bound")},
        "optimum": optimum,
        "power": power,
        "difference": diffs,
        "resolution_error": errs,
        "finding": finding,
        "check": check,
    }
