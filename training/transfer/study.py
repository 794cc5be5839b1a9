"""``swimenv transfer``: a surrogate-trained policy on the BEM, next to the BEM's own best gait.

The policy (a trained run folder, or a PPO trained here on the surrogate with the project's
hyperparameters, or any agent with ``predict(obs)``) swims each target speed in
``gym.make(ENV_ID, backend="bem", resolution=..., target_speed=U_t, initial_speed=U_t)``
for ``cycles`` cycles; its settled speed and power are the means over the last ``settle``
cycles, next to the scaling-law prediction for the gait it chose (``info["predicted_*"]``).

The BEM's own best gait comes from a small search that uses the exact time-scale
invariance of the self-propelled problem: with the mesh, m*, Li and the steps per cycle
fixed, scaling f by lambda scales the whole solution (U by lambda, forces by lambda^2,
power by lambda^3). So one BEM run to cruise per amplitude, at any frequency, gives the
cruise reduced frequency k_BEM(A*) = f c / U and the power constant P_hat(A*) = P / U^3
(equivalently the efficiency eta = D U / P). For a target U_t the gait of amplitude A*
needs f = k_BEM(A*) U_t / c, feasible if inside ``frequency_range``, and costs
P = P_hat(A*) U_t^3; the best gait is the feasible A* of least power, with k and
log P_hat interpolated (PCHIP) between the grid amplitudes (the grid-only best is reported
too). One extra run at another frequency checks the invariance (speed ratio = frequency
ratio, power ratio = its cube). Every BEM cruise and every policy episode is cached as its
own JSON file under ``<out>/cache``, so a rerun skips the finished ones.

    swimenv transfer runs/ppo/PitchingSwimmer-v0_1 --out runs/transfer
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import swimenv

__all__ = [
    "AMPLITUDES",
    "best_gait",
    "bem_cruise",
    "cruise_table",
    "invariance_check",
    "plot_transfer",
    "policy_episode",
    "register",
    "run_transfer",
]

#: Default amplitude grid of the BEM search (the env's default amplitude range, step 0.1).
AMPLITUDES = (0.2, 0.3, 0.4, 0.5, 0.6)
#: Fine amplitude grid the interpolated search runs on.
N_FINE = 401


def _write_json(path: Path, obj: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(_jsonable(obj), indent=2))
    os.replace(tmp, path)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def _read_json(path: Path) -> Any | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _key(prefix: str, **fields: Any) -> str:
    text = json.dumps(_jsonable(fields), sort_keys=True)
    return f"{prefix}_{hashlib.sha1(text.encode()).hexdigest()[:16]}"


# ------------------------------------------------------------------------- the BEM search
def bem_cruise(
    amplitude: float,
    frequency: float,
    swimmer_kwargs: dict[str, Any],
    tol: float = 1e-4,
    max_cycles: int = 40,
    cache_dir: str | Path | None = None,
    progress: bool = True,
    settle_cycles: int = 15,
) -> dict[str, Any]:
    """One self-propelled BEM run to cruise at (f, A*), cached as its own JSON file.

    ``swimmer_kwargs`` go to :class:`solver.bem.Swimmer` (aspect_ratio, lighthill,
    mass_ratio, chord, density, resolution, steps_per_cycle). The record holds the last
    cycle's statistics (speed, power, thrust, drag, efficiency, C_T_net, ...), the derived
    ``k`` = f c / U and ``power_constant`` = P / U^3, ``converged``, ``cycles`` and the wall
    time. With ``settle_cycles`` > 0 the swimmer, once at cruise, swims that many more free
    cycles and is brought to cruise again (the reported state; the drift from the first
    cruise is in ``first_cruise``). With ``cache_dir`` a record already on disk for the same
    inputs is returned as is.
    """
    from solver.bem import SimulationError, Swimmer

    inputs = {
        "amplitude": float(amplitude),
        "frequency": float(frequency),
        "tol": float(tol),
        "max_cycles": int(max_cycles),
        "settle_cycles": int(settle_cycles),
        **swimmer_kwargs,
    }
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{_key('cruise', **inputs)}.json"
        cached = _read_json(path)
        if cached is not None and cached.get("inputs") == _jsonable(inputs):
            return {**cached, "cached": True}
    start = time.perf_counter()
    rec: dict[str, Any] = {
        "inputs": inputs,
        "amplitude": float(amplitude),
        "frequency": float(frequency),
    }
    try:
        swimmer = Swimmer(mode="self_propelled", **swimmer_kwargs)
        res = swimmer.run_to_cruise(
            frequency, amplitude, tol=tol, max_cycles=max_cycles, progress=progress
        )
        cycles = int(res.cycles)
        if res.converged and settle_cycles > 0:
            # the first cruise comes within a few (Newton-accelerated) cycles, while the
            # starting vortex is still a few chords behind: swim on freely, then cruise again
            first = res.stats
            for _ in range(settle_cycles):
                swimmer.run_cycle(frequency, amplitude)
            res = swimmer.run_to_cruise(
                frequency, amplitude, tol=tol, max_cycles=max_cycles, progress=progress
            )
            cycles += settle_cycles + int(res.cycles)
            rec["first_cruise"] = {
                "cycles": int(cycles - settle_cycles - res.cycles),
                "speed": float(first.speed),
                "power": float(first.power),
                "speed_drift": float(res.stats.speed / first.speed - 1.0),
                "power_constant_drift": float(
                    (res.stats.power / res.stats.speed**3) / (first.power / first.speed**3) - 1.0
                ),
            }
        st = res.stats
        rec.update(
            status="ok",
            converged=bool(res.converged),
            cycles=cycles,
            stats=st.to_dict(),
            speed=float(st.speed),
            power=float(st.power),
            thrust=float(st.thrust),
            drag=float(st.drag),
            efficiency=float(st.efficiency),
            C_T_net=float(st.C_T_net),
            k=float(frequency) * float(swimmer_kwargs.get("chord", 0.1)) / float(st.speed),
            power_constant=float(st.power) / float(st.speed) ** 3,
        )
    except SimulationError as exc:
        rec.update(status="failed", converged=False, error=str(exc))
    rec["wall_time_s"] = time.perf_counter() - start
    if path is not None:
        _write_json(path, rec)
    return {**rec, "cached": False}


def invariance_check(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Compare two cruise records of one A* at two frequencies (time-scale invariance).

    Returns the frequency ratio, the speed ratio, ``speed_ratio_error`` =
    (U_b/U_a)/(f_b/f_a) - 1, ``power_ratio_error`` = (P_b/P_a)/(f_b/f_a)^3 - 1 and the
    difference of k and efficiency; all vanish (to rounding) when the invariance holds.
    """
    fr = b["frequency"] / a["frequency"]
    ur = b["speed"] / a["speed"]
    pr = b["power"] / a["power"]
    return {
        "amplitude": a["amplitude"],
        "frequencies": [a["frequency"], b["frequency"]],
        "speeds": [a["speed"], b["speed"]],
        "powers": [a["power"], b["power"]],
        "cycles": [a.get("cycles"), b.get("cycles")],
        "frequency_ratio": fr,
        "speed_ratio": ur,
        "speed_ratio_error": ur / fr - 1.0,
        "power_ratio_error": pr / fr**3 - 1.0,
        "k_difference": b["k"] - a["k"],
        "efficiency_difference": b["efficiency"] - a["efficiency"],
    }


def _law(config, amplitude: float) -> dict[str, float]:
    from solver.cruise import cruise

    c = cruise(config.aspect_ratio, amplitude, config.lighthill, config.coeffs)
    s_p = config.aspect_ratio * config.chord**2
    # P = rho S_p f^2 A^2 U C_P with f = k U / c: P / U^3 = rho S_p k^2 A*^2 C_P
    p_hat = config.density * s_p * (c.k * amplitude) ** 2 * c.C_P
    return {"k": float(c.k), "efficiency": float(c.efficiency), "power_constant": float(p_hat)}


def cruise_table(records: Sequence[dict[str, Any]], config) -> list[dict[str, Any]]:
    """Per grid amplitude: the BEM's k and efficiency next to the scaling law's.

    ``config`` is the env's :class:`swimenv.envs.task.SwimmerConfig`. Per A*: ``k_bem``,
    ``k_law``, ``eta_bem``, ``eta_law``, the power constants P/U^3 of both, and the law's
    errors against the BEM: ``law_speed_error`` = U_law/U_BEM - 1 at the same gait
    (= k_BEM/k_law - 1), ``law_power_error_same_gait`` = P_law/P_BEM - 1 at the same gait
    and ``law_power_error_same_speed`` = P_law/P_BEM - 1 at the same speed.
    """
    rows = []
    for r in records:
        if r.get("status") != "ok":
            continue
        a = r["amplitude"]
        law = _law(config, a)
        ratio_k = r["k"] / law["k"]  # U_law / U_BEM at one frequency
        same_speed = law["power_constant"] / r["power_constant"]
        rows.append(
            {
                "amplitude": a,
                "frequency": r["frequency"],
                "converged": r["converged"],
                "cycles": r["cycles"],
                "C_T_net": r["C_T_net"],
                "resettle_speed_drift": r.get("first_cruise", {}).get("speed_drift"),
                "resettle_power_constant_drift": r.get("first_cruise", {}).get(
                    "power_constant_drift"
                ),
                "k_bem": r["k"],
                "k_law": law["k"],
                "eta_bem": r["efficiency"],
                "eta_law": law["efficiency"],
                "power_constant_bem": r["power_constant"],
                "power_constant_law": law["power_constant"],
                "law_speed_error": ratio_k - 1.0,
                "law_power_error_same_gait": same_speed * ratio_k**3 - 1.0,
                "law_power_error_same_speed": same_speed - 1.0,
            }
        )
    return sorted(rows, key=lambda row: row["amplitude"])


def _interpolants(table: Sequence[dict[str, Any]]):
    from scipy.interpolate import PchipInterpolator

    amps = np.array([r["amplitude"] for r in table])
    k = np.array([r["k_bem"] for r in table])
    logp = np.log([r["power_constant_bem"] for r in table])
    if amps.size == 1:
        return (
            lambda a: np.full_like(np.asarray(a, float), k[0]),
            lambda a: np.full_like(np.asarray(a, float), np.exp(logp[0])),
        )
    fk, fp = PchipInterpolator(amps, k), PchipInterpolator(amps, logp)
    return fk, (lambda a: np.exp(fp(a)))


def best_gait(
    table: Sequence[dict[str, Any]],
    target: float,
    frequency_range: tuple[float, float],
    chord: float = 0.1,
    interpolate: bool = True,
) -> dict[str, Any] | None:
    """The BEM's least-power gait that cruises at ``target`` [m/s], from the cruise table.

    Per amplitude the frequency that holds the target is f = k_BEM(A*) U_t / c (exact
    invariance) and the power is P = P_hat(A*) U_t^3; the feasible amplitudes are those with
    f inside ``frequency_range``. With ``interpolate`` the search runs on a fine A* grid
    between the table's amplitudes (PCHIP of k and log P_hat), else on the table itself.
    Returns None when no amplitude is feasible.
    """
    if not table:
        return None
    f_lo, f_hi = frequency_range
    amps = np.array([r["amplitude"] for r in table])
    if interpolate and amps.size > 1:
        fk, fp = _interpolants(table)
        grid = np.linspace(amps.min(), amps.max(), N_FINE)
        k, p_hat = fk(grid), fp(grid)
    else:
        grid = amps
        k = np.array([r["k_bem"] for r in table])
        p_hat = np.array([r["power_constant_bem"] for r in table])
    freq = k * target / chord
    ok = (freq >= f_lo * (1 - 1e-12)) & (freq <= f_hi * (1 + 1e-12))
    if not ok.any():
        return None
    power = p_hat * target**3
    i = int(np.argmin(np.where(ok, power, np.inf)))
    bound = None
    if i == 0:
        bound = "amplitude_min (grid)"
    elif i == grid.size - 1:
        bound = "amplitude_max (grid)"
    elif not (ok[i - 1] and ok[i + 1]):
        bound = "frequency_max" if freq[i] > 0.5 * (f_lo + f_hi) else "frequency_min"
    return {
        "target": float(target),
        "amplitude": float(grid[i]),
        "frequency": float(freq[i]),
        "k": float(k[i]),
        "power": float(power[i]),
        "interpolated": bool(interpolate and amps.size > 1),
        "active_bound": bound,
    }


# ------------------------------------------------------------------------- the policy
def _env_kwargs(config, **extra: Any) -> dict[str, Any]:
    return {
        "aspect_ratio": config.aspect_ratio,
        "lighthill": config.lighthill,
        "mass_ratio": config.mass_ratio,
        "chord": config.chord,
        "density": config.density,
        "coefficients": config.coefficients
        if isinstance(config.coefficients, str)
        else config.coeffs,
        "frequency_range": config.frequency_range,
        "amplitude_range": config.amplitude_range,
        **extra,
    }


def policy_episode(
    agent: Any,
    target: float,
    env_kwargs: dict[str, Any],
    cycles: int = 30,
    settle: int = 10,
    label: str | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run ``agent`` at ``target`` for ``cycles`` cycles from U_0 = U_t; settled means.

    The env is ``gym.make(ENV_ID, target_speed=target, initial_speed=target, **env_kwargs)``.
    Returns the per-cycle traces (speed, power, frequency, amplitude, predicted speed and
    power) and their means over the last ``settle`` cycles with the speed error U/U_t - 1;
    with ``cache_dir`` and a ``label`` naming the policy the result is cached on disk.
    """
    import gymnasium as gym

    from training.evaluate import TRACE_KEYS

    inputs = {
        "target": float(target),
        "cycles": int(cycles),
        "settle": int(settle),
        "label": label,
        **env_kwargs,
    }
    path = None
    if cache_dir is not None and label is not None:
        path = Path(cache_dir) / f"{_key('episode', **inputs)}.json"
        cached = _read_json(path)
        if cached is not None and cached.get("inputs") == _jsonable(inputs):
            return {**cached, "cached": True}
    from tqdm.auto import tqdm

    start = time.perf_counter()
    env = gym.make(
        swimenv.ENV_ID, target_speed=float(target), initial_speed=float(target), **env_kwargs
    )
    obs, _ = env.reset(seed=0)
    rows: dict[str, list[float]] = {k: [] for k in TRACE_KEYS}
    failure = None
    with tqdm(
        total=cycles, disable=not progress, desc=f"policy U_t={target:.3g}", leave=False
    ) as bar:
        for _ in range(cycles):
            action, _ = agent.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            for k in TRACE_KEYS:
                rows[k].append(float(info[k]))
            bar.update(1)
            bar.set_postfix(
                U=f"{info['speed']:.4g}", f=f"{info['frequency']:.3g}", A=f"{info['amplitude']:.3g}"
            )
            if terminated or truncated:
                failure = info.get("failure")
                break
    env.close()
    n = max(1, min(settle, len(rows["speed"])))
    settled = {k: float(np.mean(v[-n:])) for k, v in rows.items() if v}
    rec = {
        "inputs": inputs,
        "target": float(target),
        "traces": rows,
        "settled": settled,
        "speed_error": settled["speed"] / target - 1.0,
        "failure": failure,
        "wall_time_s": time.perf_counter() - start,
    }
    if path is not None:
        _write_json(path, rec)
    return {**rec, "cached": False}


def _file_digest(path: Path) -> str:
    return hashlib.sha1(path.read_bytes()).hexdigest()[:16]


def _load_policy(run_dir: str | Path) -> tuple[Any, str]:
    from agents import load_agent
    from agents.learned import find_model

    zip_path, norm = find_model(run_dir)
    label = f"{zip_path.resolve()}:{_file_digest(zip_path)}"
    if norm is not None:
        label += f":{_file_digest(norm)}"
    return load_agent(run_dir, trusted=True), label


def _train_policy(
    env_kwargs: dict[str, Any], out: Path, timesteps: int | None, seed: int, progress: bool
) -> Path:
    from training.train import train

    res = train(
        "ppo",
        env_kwargs=env_kwargs,
        n_timesteps=timesteps,
        runs_root=out / "train",
        seed=seed,
        progress_bar=progress,
    )
    return res.run_dir


# ------------------------------------------------------------------------- the whole study
def run_transfer(
    run_dir: str | Path | None = None,
    agent: Any = None,
    agent_label: str | None = None,
    targets: Sequence[float] | None = None,
    n_targets: int = 3,
    amplitudes: Sequence[float] = AMPLITUDES,
    cruise_frequency: float = 1.5,
    check_frequency: float | None = 1.0,
    check_amplitude: float | None = None,
    cycles: int = 30,
    settle: int = 10,
    tol: float = 1e-4,
    max_cycles: int = 40,
    cruise_settle_cycles: int = 15,
    resolution: str = "coarse",
    steps_per_cycle: int | None = None,
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    coefficients: str = "numerical",
    out_dir: str | Path = "runs/transfer",
    train_timesteps: int | None = None,
    seed: int = 0,
    plot: bool = True,
    progress: bool = True,
    show: bool = True,
) -> dict[str, Any]:
    """The transfer study: the policy on the BEM at each target, vs the BEM's own best gait.

    The policy is ``agent`` (anything with ``predict(obs)``; ``agent_label`` names it for
    the episode cache), else the run folder ``run_dir`` (loaded as trusted), else a PPO
    trained here on the surrogate with ``training/hyperparams/ppo.yml`` (``train_timesteps``
    overrides its budget); each BEM cruise swims ``cruise_settle_cycles`` more free cycles
    and cruises again (see :func:`bem_cruise`). Targets default to ``n_targets`` evenly
    spaced over the env's default target range; ``steps_per_cycle`` defaults to the env's.
    Writes
    ``<out>/transfer.json`` (atomic) and ``<out>/transfer.png``; returns the summary.
    """
    from tqdm.auto import tqdm

    from agents import ScalingOptimalAgent
    from swimenv.envs.task import SwimmerConfig, SwimmerTask

    t_start = time.perf_counter()
    out = Path(out_dir)
    cache = out / "cache"
    out.mkdir(parents=True, exist_ok=True)
    base = {"aspect_ratio": aspect_ratio, "lighthill": lighthill, "coefficients": coefficients}
    config = SwimmerConfig(**base)
    if steps_per_cycle is None:
        steps_per_cycle = config.steps_per_cycle
    task = SwimmerTask(config)
    if targets is None:
        targets = np.linspace(*task.target_range, n_targets).tolist()
    targets = [float(t) for t in targets]
    trained = None
    if agent is None:
        if run_dir is None:
            if show:
                print("no policy given: training PPO on the surrogate (ppo.yml)")
            run_dir = trained = _train_policy(base, out, train_timesteps, seed, progress)
        agent, agent_label = _load_policy(run_dir)
    label = agent_label or getattr(agent, "name", type(agent).__name__)
    swimmer_kwargs = {
        "aspect_ratio": config.aspect_ratio,
        "lighthill": config.lighthill,
        "mass_ratio": config.mass_ratio,
        "chord": config.chord,
        "density": config.density,
        "resolution": resolution,
        "steps_per_cycle": int(steps_per_cycle),
    }
    amplitudes = sorted(float(a) for a in amplitudes)
    if check_amplitude is None:
        check_amplitude = amplitudes[len(amplitudes) // 2]
    do_check = check_frequency is not None and check_frequency != cruise_frequency
    n_units = len(amplitudes) + int(do_check) + len(targets)
    bem_kwargs = _env_kwargs(
        config, backend="bem", resolution=resolution, steps_per_cycle=int(steps_per_cycle)
    )
    records, check, episodes, sur_episodes = [], None, [], []

    def cruise_at(a: float, f: float) -> dict[str, Any]:
        return bem_cruise(
            a,
            f,
            swimmer_kwargs,
            tol,
            max_cycles,
            cache,
            progress,
            cruise_settle_cycles,
        )

    with tqdm(total=n_units, desc="transfer", disable=not progress) as bar:
        for a in amplitudes:
            bar.set_postfix_str(f"BEM cruise A*={a:g} f={cruise_frequency:g}")
            rec = cruise_at(a, cruise_frequency)
            records.append(rec)
            bar.update(1)
        if do_check:
            bar.set_postfix_str(f"invariance check A*={check_amplitude:g} f={check_frequency:g}")
            other = cruise_at(check_amplitude, check_frequency)
            bar.update(1)
            same = next((r for r in records if r["amplitude"] == check_amplitude), None)
            if same is None:
                same = cruise_at(check_amplitude, cruise_frequency)
            if same.get("status") == "ok" and other.get("status") == "ok":
                check = invariance_check(same, other)
        for t in targets:
            bar.set_postfix_str(f"policy on the BEM at U_t={t:.3g}")
            episodes.append(
                policy_episode(agent, t, bem_kwargs, cycles, settle, label, cache, progress)
            )
            # the same policy on the surrogate (cheap): where it was trained
            sur_episodes.append(policy_episode(agent, t, _env_kwargs(config), cycles, settle))
            bar.update(1)
    table = cruise_table(records, config)
    reference = ScalingOptimalAgent(config)
    per_target = []
    for t, ep, sur in zip(targets, episodes, sur_episodes, strict=True):
        best = best_gait(table, t, config.frequency_range, config.chord)
        best_grid = best_gait(table, t, config.frequency_range, config.chord, interpolate=False)
        g = reference.gait(t)
        s = ep["settled"]
        p_best = best["power"] if best else float("nan")
        law_a_in_bem = None
        if len(table) >= 1:
            fk, fp = _interpolants(table)
            f_need = float(fk(g.amplitude)) * t / config.chord
            law_a_in_bem = {
                "amplitude": float(g.amplitude),
                "frequency": f_need,
                "feasible": bool(config.frequency_range[0] <= f_need <= config.frequency_range[1]),
                "power": float(fp(g.amplitude)) * t**3,
            }
        # is the policy's settled gait steady, and does the search table predict its cruise?
        n = max(1, min(settle, len(ep["traces"]["speed"])))
        f_tr = np.asarray(ep["traces"]["frequency"][-n:])
        a_tr = np.asarray(ep["traces"]["amplitude"][-n:])
        steady = bool(np.ptp(f_tr) <= 1e-3 * f_tr.mean() and np.ptp(a_tr) <= 1e-3 * a_tr.mean())
        table_check = None
        if table and steady:
            fk, fp = _interpolants(table)
            u_pred = s["frequency"] * config.chord / float(fk(s["amplitude"]))
            p_pred = float(fp(s["amplitude"])) * u_pred**3
            table_check = {
                "speed": u_pred,
                "power": p_pred,
                "speed_error": s["speed"] / u_pred - 1.0,
                "power_error": s["power"] / p_pred - 1.0,
            }
        per_target.append(
            {
                "target": t,
                "policy": {
                    "speed": s["speed"],
                    "speed_error": ep["speed_error"],
                    "power": s["power"],
                    "power_equal_speed": s["power"] * (t / s["speed"]) ** 3,
                    "frequency": s["frequency"],
                    "amplitude": s["amplitude"],
                    "law_speed": s["predicted_speed"],
                    "law_power": s["predicted_power"],
                    "law_speed_error": s["predicted_speed"] / s["speed"] - 1.0,
                    "law_power_error": s["predicted_power"] / s["power"] - 1.0,
                    "steady_gait": steady,
                    "frequency_range_settled": [float(f_tr.min()), float(f_tr.max())],
                    "amplitude_range_settled": [float(a_tr.min()), float(a_tr.max())],
                    "search_table_check": table_check,
                    "failure": ep["failure"],
                    "cycles": len(ep["traces"]["speed"]),
                    "wall_time_s": ep["wall_time_s"],
                    "traces": ep["traces"],
                },
                "policy_on_surrogate": {
                    k: sur["settled"][k] for k in ("speed", "power", "frequency", "amplitude")
                }
                | {"speed_error": sur["speed_error"]},
                "bem_best": best,
                "bem_best_grid_only": best_grid,
                "power_gap": s["power"] / p_best - 1.0,
                "power_gap_equal_speed": s["power"] * (t / s["speed"]) ** 3 / p_best - 1.0,
                "law_optimum": {**g.__dict__, "St": float(g.St)},
                "law_optimum_amplitude_in_bem": law_a_in_bem,
                "law_optimum_power_error": g.power / p_best - 1.0,
                "law_amplitude_cost": (law_a_in_bem["power"] / p_best - 1.0)
                if law_a_in_bem
                else None,
            }
        )
    summary = {
        "task": {
            **base,
            "backend": "bem",
            "resolution": resolution,
            "steps_per_cycle": int(steps_per_cycle),
            "mass_ratio": config.mass_ratio,
            "frequency_range": list(config.frequency_range),
        },
        "policy": {
            "label": label,
            "run_dir": str(run_dir) if run_dir else None,
            "trained_here": trained is not None,
            "cycles": cycles,
            "settle": settle,
            "initial_speed": "target",
        },
        "search": {
            "method": "one BEM run to cruise per A* at one frequency (time-scale invariance: "
            "U ~ f at fixed A*); f = k_BEM(A*) U_t / c, P = (P/U^3)(A*) U_t^3; PCHIP "
            f"interpolation of k and log(P/U^3) over A* on {N_FINE} points",
            "amplitudes": amplitudes,
            "cruise_frequency": cruise_frequency,
            "tol": tol,
            "max_cycles": max_cycles,
            "settle_cycles": cruise_settle_cycles,
            "all_converged": all(r.get("converged") for r in records),
        },
        "invariance_check": check,
        "fidelity": table,
        "targets": per_target,
        "means": _means(per_target),
        "bem_cruise_runs": [
            {k: v for k, v in r.items() if k not in ("stats", "inputs")} for r in records
        ],
        "bem_wall_time_s": sum(r["wall_time_s"] for r in records)
        + (other["wall_time_s"] if do_check else 0.0),
        "policy_wall_time_s": sum(e["wall_time_s"] for e in episodes),
        "wall_time_s": time.perf_counter() - t_start,
        "cpu_count": os.cpu_count(),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    _write_json(out / "transfer.json", summary)
    if plot and table:
        mid = per_target[len(per_target) // 2]
        summary["figure"] = str(plot_transfer(summary, mid["target"], out / "transfer.png"))
    if show:
        print_transfer(summary)
        print(f"wrote {out / 'transfer.json'}")
    return summary


def _means(per_target: list[dict[str, Any]]) -> dict[str, float]:
    def mean(key, fn=lambda v: v):
        vals = [fn(r[key]) for r in per_target if r[key] is not None]
        return float(np.mean(vals)) if vals else float("nan")

    return {
        "mean_abs_speed_error": float(
            np.mean([abs(r["policy"]["speed_error"]) for r in per_target])
        ),
        "mean_power_gap": mean("power_gap"),
        "mean_power_gap_equal_speed": mean("power_gap_equal_speed"),
        "mean_law_optimum_power_error": mean("law_optimum_power_error"),
    }


def print_transfer(summary: dict[str, Any]) -> None:
    """Print the per-target and the per-amplitude tables of a :func:`run_transfer` summary."""
    from rich.console import Console
    from rich.table import Table

    console = Console(width=max(Console().width, 140))
    t = Table(title="Surrogate-trained policy on the BEM vs the BEM's own best gait")
    for col in (
        "U_t (m/s)",
        "U/U_t-1",
        "policy f, A*",
        "P policy (mW)",
        "BEM best f, A*",
        "P BEM best (mW)",
        "gap",
        "gap same U",
        "law opt f, A*",
        "P law (mW)",
        "law P/P_best-1",
        "law A* in BEM: P/P_best-1",
    ):
        t.add_column(col, justify="right")
    for r in summary["targets"]:
        p, b, g = r["policy"], r["bem_best"], r["law_optimum"]
        t.add_row(
            f"{r['target']:.3f}",
            f"{p['speed_error']:+.2%}",
            f"{p['frequency']:.2f}, {p['amplitude']:.3f}"
            + (
                ""
                if p["steady_gait"]
                else " (A* {:.2f}-{:.2f})".format(*p["amplitude_range_settled"])
            ),
            f"{1e3 * p['power']:.2f}",
            f"{b['frequency']:.2f}, {b['amplitude']:.3f}" if b else "-",
            f"{1e3 * b['power']:.2f}" if b else "-",
            f"{r['power_gap']:+.1%}",
            f"{r['power_gap_equal_speed']:+.1%}",
            f"{g['frequency']:.2f}, {g['amplitude']:.3f}",
            f"{1e3 * g['power']:.2f}",
            f"{r['law_optimum_power_error']:+.1%}",
            "-" if r["law_amplitude_cost"] is None else f"{r['law_amplitude_cost']:+.1%}",
        )
    console.print(t)
    f = Table(title="Scaling law vs BEM per amplitude (cruise at fixed A*)")
    for col in (
        "A*",
        "k BEM",
        "k law",
        "eta BEM",
        "eta law",
        "law U err (same gait)",
        "law P err (same gait)",
        "law P err (same U)",
        "cycles",
        "|C_T,net|",
        "re-cruise dU, dP/U^3",
    ):
        f.add_column(col, justify="right")
    for r in summary["fidelity"]:
        f.add_row(
            f"{r['amplitude']:.2f}",
            f"{r['k_bem']:.4f}",
            f"{r['k_law']:.4f}",
            f"{r['eta_bem']:.4f}",
            f"{r['eta_law']:.4f}",
            f"{r['law_speed_error']:+.1%}",
            f"{r['law_power_error_same_gait']:+.1%}",
            f"{r['law_power_error_same_speed']:+.1%}",
            f"{r['cycles']}{'' if r['converged'] else ' (not conv.)'}",
            f"{abs(r['C_T_net']):.1e}",
            "-"
            if r["resettle_speed_drift"] is None
            else f"{r['resettle_speed_drift']:+.2%}, {r['resettle_power_constant_drift']:+.2%}",
        )
    console.print(f)
    c = summary["invariance_check"]
    if c:
        console.print(
            f"invariance check at A* = {c['amplitude']:g}: f {c['frequencies'][0]:g} -> "
            f"{c['frequencies'][1]:g} Hz, speed ratio / frequency ratio - 1 = "
            f"{c['speed_ratio_error']:+.2e}, power ratio / frequency ratio^3 - 1 = "
            f"{c['power_ratio_error']:+.2e}"
        )


def plot_transfer(summary: dict[str, Any], target: float, path: str | Path) -> Path:
    """PNG: cruise power vs A* at ``target`` for the law and the BEM, gaits marked; k(A*).

    Left: P(A*) = (P/U^3)(A*) U_t^3 of both models (solid where the frequency that holds the
    target is inside the bounds, dotted outside), the BEM grid points, the law optimum, the
    BEM best and the policy's settled gait on the BEM. Right: k(A*) of both.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from swimenv.envs.task import SwimmerConfig

    task = summary["task"]
    config = SwimmerConfig(
        aspect_ratio=task["aspect_ratio"],
        lighthill=task["lighthill"],
        coefficients=task["coefficients"],
    )
    table = summary["fidelity"]
    row = min(summary["targets"], key=lambda r: abs(r["target"] - target))
    f_lo, f_hi = config.frequency_range
    amps = np.array([r["amplitude"] for r in table])
    grid = np.linspace(
        min(config.amplitude_range[0], amps.min()), max(config.amplitude_range[1], amps.max()), 201
    )
    law = [_law(config, a) for a in grid]
    k_law = np.array([v["k"] for v in law])
    p_law = np.array([v["power_constant"] for v in law]) * target**3
    fk, fp = _interpolants(table)
    fine = np.linspace(amps.min(), amps.max(), 201)
    k_bem, p_bem = fk(fine), fp(fine) * target**3
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)

    def draw(x, k, p, color, name):
        ok = (k * target / config.chord >= f_lo) & (k * target / config.chord <= f_hi)
        ax.plot(x, np.where(ok, p, np.nan) * 1e3, color=color, label=f"{name} (f in bounds)")
        ax.plot(x, np.where(ok, np.nan, p) * 1e3, color=color, ls=":", lw=1)

    draw(grid, k_law, p_law, "C0", "scaling law")
    draw(fine, k_bem, p_bem, "C3", "BEM (PCHIP)")
    ax.plot(amps, [r["power_constant_bem"] * target**3 * 1e3 for r in table], "o", color="C3")
    g, b, p = row["law_optimum"], row["bem_best"], row["policy"]
    ax.plot(g["amplitude"], g["power"] * 1e3, "*", ms=14, color="C0", label="law optimum")
    if b:
        ax.plot(b["amplitude"], b["power"] * 1e3, "*", ms=14, color="C3", label="BEM best")
    ax.plot(
        p["amplitude"],
        p["power"] * 1e3,
        "D",
        color="k",
        label=f"policy on BEM (U/U_t-1 {p['speed_error']:+.1%})",
    )
    ax.set_xlabel("A*")
    ax.set_ylabel("cruise power at U_t [mW]")
    ax.set_title(
        f"power to cruise at U_t = {target:.3f} m/s (AR {config.aspect_ratio:g}, "
        f"Li {config.lighthill:g})"
    )
    ax.legend(fontsize=8)
    ax2.plot(grid, k_law, color="C0", label="k law")
    ax2.plot(fine, k_bem, color="C3", label="k BEM")
    ax2.plot(amps, [r["k_bem"] for r in table], "o", color="C3")
    ax2.set_xlabel("A*")
    ax2.set_ylabel("cruise reduced frequency k = f c / U")
    ax2.legend(fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------- CLI
def register(subparsers) -> None:
    """Add the ``transfer`` subcommand (surrogate policy on the BEM) to the ``swimenv`` CLI."""
    p = subparsers.add_parser(
        "transfer",
        help="surrogate-trained policy on the BEM vs the BEM's own best gait (power gap)",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "run_dir",
        nargs="?",
        default=None,
        help="trained run folder (trusted pickles); default: train PPO here",
    )
    who = p.add_mutually_exclusive_group()
    who.add_argument(
        "--scaling-optimal",
        action="store_true",
        help="use the scaling-law optimal agent as the policy",
    )
    who.add_argument(
        "--fixed-gait",
        nargs=2,
        type=float,
        metavar=("F", "A"),
        help="use a fixed gait (f [Hz], A*) as the policy",
    )
    p.add_argument("--targets", nargs="+", type=float, default=None, help="target speeds [m/s]")
    p.add_argument("--n-targets", type=int, default=3, help="targets over the default range")
    p.add_argument("--amplitudes", nargs="+", type=float, default=list(AMPLITUDES))
    p.add_argument("--cruise-frequency", type=float, default=1.5, help="f of the BEM search")
    p.add_argument(
        "--check-frequency", type=float, default=1.0, help="f of the invariance check run (0: skip)"
    )
    p.add_argument("--cycles", type=int, default=30, help="policy cycles per target")
    p.add_argument("--settle", type=int, default=10, help="settled means over the last cycles")
    p.add_argument("--tol", type=float, default=1e-4, help="BEM cruise |C_T,net| <= tol")
    p.add_argument("--max-cycles", type=int, default=40, help="BEM cruise cycle limit")
    p.add_argument(
        "--cruise-settle-cycles",
        type=int,
        default=15,
        help="free cycles after the first BEM cruise, then cruise again (0: stop at the first)",
    )
    p.add_argument("--resolution", default="coarse")
    p.add_argument("--steps-per-cycle", type=int, default=None, help="default: the env's")
    p.add_argument("--aspect-ratio", type=float, default=2.0)
    p.add_argument("--lighthill", type=float, default=0.1)
    p.add_argument("--coefficients", default="numerical")
    p.add_argument("--timesteps", type=int, default=None, help="PPO budget if training here")
    p.add_argument("--out", default="runs/transfer")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-progress-bar", action="store_true")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from agents import FixedGaitAgent, ScalingOptimalAgent
    from swimenv.envs.task import SwimmerConfig

    agent, label = None, None
    config = SwimmerConfig(
        aspect_ratio=args.aspect_ratio, lighthill=args.lighthill, coefficients=args.coefficients
    )
    if args.scaling_optimal:
        agent, label = ScalingOptimalAgent(config), "scaling-optimal"
    elif args.fixed_gait:
        agent = FixedGaitAgent(config, *args.fixed_gait)
        label = f"fixed-{args.fixed_gait[0]:g}-{args.fixed_gait[1]:g}"
    run_transfer(
        run_dir=args.run_dir,
        agent=agent,
        agent_label=label,
        targets=args.targets,
        n_targets=args.n_targets,
        amplitudes=args.amplitudes,
        cruise_frequency=args.cruise_frequency,
        check_frequency=args.check_frequency or None,
        cycles=args.cycles,
        settle=args.settle,
        tol=args.tol,
        max_cycles=args.max_cycles,
        cruise_settle_cycles=args.cruise_settle_cycles,
        resolution=args.resolution,
        steps_per_cycle=args.steps_per_cycle,
        aspect_ratio=args.aspect_ratio,
        lighthill=args.lighthill,
        coefficients=args.coefficients,
        out_dir=args.out,
        train_timesteps=args.timesteps,
        seed=args.seed,
        progress=not args.no_progress_bar,
    )
    return 0
