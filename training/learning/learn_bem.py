"""``swimenv learn --backend bem``: policies that reach the BEM's own optimum.

Four policies for the same task (AR 2, Li 0.1 by default), each swum on the BEM at the RL
preset at ``--n-targets`` target speeds and on a tracking schedule:

(a) ``numerical``: PPO on the quasi-steady surrogate with the paper's numerical scaling
    laws (``training/hyperparams/ppo.yml``), carried to the BEM unchanged (zero-shot);
(b) ``bem+memory``: PPO on the surrogate with our BEM refit of the laws
    (``coefficients="bem"``) and the BEM's wake memory (``dynamics="wake_lag"``);
(c) ``bem-finetuned``: (b) trained further on the BEM itself, from its checkpoint and
    VecNormalize statistics (``training/hyperparams/ppo_bem.yml``: BEM swimmers in
    ``--n-bem-envs`` processes, or dask actors with ``--vec-env dask``), i.e.
    ``swimenv-train --init-from RUN_b --conf-file ppo_bem.yml``;
(d) ``bem-calibrated``: (c) shown a target speed corrected by the factor measured on the
    BEM at four calibration speeds around the targets (more where it changes fast), its
    actions low-passed
    (:mod:`training.learning.learn_bem_calibrate`): the speed bias that the short fine-tune leaves
    at
    an AR or Li it was not tuned on, and the period-2 gait it can fall into.

Each policy swims in the env it was trained in (its own scaling-law coefficients set the
observation scales), at the same targets. The run is reproducible on one machine: one BLAS
and one torch thread in every process (:func:`training.learning.learn_bem_stages.pinned_threads`;
the seed fixes the rest); across machines the last bits of the BEM differ, so its
robustness is reported over seeds (``benchmarks/learn_bem_seeds.py``). A rerun reuses the
complete stages under ``runs_root`` and resumes an interrupted fine-tune from its newest
checkpoint (written four times within its budget); a bad BEM cache record is set aside
with a warning and computed again.

Per policy and target (:func:`training.transfer.run_transfer`: the BEM's best gait from
one cruise per A* and the time-scale invariance): the settled speed error, the power gap
to the BEM's best gait (and at equal speed), and the settled gait's standard deviation in
f and A* over the last ``settle`` cycles (a period-2 oscillation shows there). The tracking
schedule (the middle target, then the highest, then the lowest, ``cycles`` cycles each, in
one episode) gives per segment the settled speed error and the gap to the BEM's best gait.
Goals: settled |speed error| <= 1 %, power gap <= 2 % at every target, a steady settled
gait (std of f [Hz] and A* <= 5e-3: no period-2 oscillation), all training within 30 min
wall on 2 cores; the verdict names each goal a policy misses.

Writes ``<out>/learn.json`` (atomic), ``<out>/learn_traces.png`` (speed and power on the
BEM per policy and target) and ``<out>/learn_gaits.png`` (the gait map: the BEM's optimum
next to the law's, and each policy's settled gait); the BEM evaluation and its cache under
``<out>/bem_eval``. Paths in the results are relative to the working directory.
"""

from __future__ import annotations

import os
import platform
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import swimenv
from swimenv.envs.task import SwimmerConfig, SwimmerTask
from training.common.episode import run_episode
from training.common.io import atomic_write_json
from training.learning.hyperparameters import HYPERPARAMS_DIR, load_hyperparams
from training.learning.learn_bem_calibrate import TargetCorrectedAgent, calibration_speeds
from training.learning.learn_bem_calibrate import calibrate as measure_factors
from training.learning.learn_bem_report import plot_gaits, plot_traces, print_learn_bem
from training.learning.learn_bem_stages import check_cache, pinned_threads
from training.transfer import run_transfer
from training.transfer.policy import env_kwargs, load_policy
from training.transfer.search import best_gait

__all__ = ["FINETUNE_CONF", "GOALS", "POLICIES", "run_learn_bem", "verdict"]

#: The four policies, in the table's order.
POLICIES = ("numerical", "bem+memory", "bem-finetuned", "bem-calibrated")
#: Hyperparameters of the fine-tuning on the BEM.
FINETUNE_CONF = HYPERPARAMS_DIR / "ppo_bem.yml"
#: The project root, against which the configuration file is named in the results.
PROJECT_ROOT = HYPERPARAMS_DIR.parents[1]
#: The goals: |settled speed error|, power gap to the BEM's best gait, std of the settled
#: f [Hz] and A* (a period-2 oscillation shows there), training wall time.
GOALS = {"speed_error": 0.01, "power_gap": 0.02, "settled_gait_std": 5e-3,
         "train_wall_time_s": 1800.0}  # fmt: skip
#: Checkpoints the fine-tune writes within its budget (so that a rerun resumes it).
FINETUNE_CHECKPOINTS = 4
#: Weight of the previous action in the calibrated policy's low-pass (no period-2 gait).
SMOOTHING = 0.5


def relative(path: str | Path) -> str:
    """``path`` relative to the working directory when it lies inside it, else as given:
    what the results store (no machine's absolute paths)."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def _entry(conf_file: Path | None, hyperparams: dict | None, env_kwargs: dict,
           timesteps: int | None) -> dict[str, Any]:  # fmt: skip
    """The resolved hyperparameter entry a new run stores (as ``new_run`` builds it),
    through YAML as ``config.yml`` holds it."""
    entry = load_hyperparams("ppo", swimenv.ENV_ID, conf_file)
    entry.update(hyperparams or {})
    entry["env_kwargs"] = {**(entry.get("env_kwargs") or {}), **env_kwargs}
    if timesteps is not None:
        entry["n_timesteps"] = int(timesteps)
    return yaml.safe_load(yaml.safe_dump(entry, sort_keys=False))


def _settled_std(traces: dict[str, list], settle: int) -> dict[str, float]:
    return {k: float(np.std(traces[k][-settle:])) for k in ("frequency", "amplitude")}


def _evaluate(name: str, agent: Any, label: str, out: Path, task: dict[str, Any],
              eval_kw: dict) -> dict:  # fmt: skip
    """``agent`` on the BEM at the targets (run_transfer, shared cache)."""
    check_cache(out / "cache")
    summary = run_transfer(agent=agent, agent_label=label, out_dir=out, show=False, **task,
                           **eval_kw)  # fmt: skip
    for suffix in ("json", "png"):  # one evaluation folder, one file per policy
        src = out / f"transfer.{suffix}"
        if src.exists():
            shutil.move(src, out / f"transfer_{name.replace('+', '_')}.{suffix}")
    rows = []
    for t in summary["targets"]:
        pol = t["policy"]
        rows.append({
            "target": t["target"],
            "speed": pol["speed"],
            "speed_error": pol["speed_error"],
            "power": pol["power"],
            "power_gap": t["power_gap"],
            "power_gap_equal_speed": t["power_gap_equal_speed"],
            "frequency": pol["frequency"],
            "amplitude": pol["amplitude"],
            "settled_std": _settled_std(pol["traces"], eval_kw["settle"]),
            "bem_best": t["bem_best"],
            "law_optimum": t["law_optimum"],
            "traces": pol["traces"],
            "failure": pol["failure"],
        })  # fmt: skip
    return {"per_target": rows, "cruise_table": summary.get("fidelity", []), "label": label}


def _tracking(agent: Any, task: dict[str, Any], table: list, schedule: list[float],
              cycles: int, settle: int, seed: int) -> dict[str, Any]:  # fmt: skip
    """One tracking episode on the BEM: the targets of ``schedule`` in turn, ``cycles``
    cycles each (:meth:`PitchingSwimmerEnv.set_target_speed`), from U_0 = the first; per
    segment the settled speed error, the power gap to the BEM's best gait at that target
    and the settled gait's std."""
    import gymnasium as gym

    env = gym.make(swimenv.ENV_ID, backend="bem", target_speed=schedule[0],
                   initial_speed=schedule[0], **task)  # fmt: skip
    keys = ("speed", "target_speed", "power", "frequency", "amplitude")
    ep = run_episode(env, agent, seed=seed, cycles=cycles * len(schedule), keys=keys,
                     targets={n * cycles: u for n, u in enumerate(schedule)})  # fmt: skip
    env.close()
    rows = {k: v.tolist() for k, v in ep.traces.items()}
    segments = []
    for n, u_t in enumerate(schedule):
        if len(rows["speed"]) < (n + 1) * cycles:
            break  # the episode ended on a failure in this segment
        s = slice((n + 1) * cycles - settle, (n + 1) * cycles)
        best = best_gait(table, u_t, task["frequency_range"]) if table else None
        p = float(np.mean(rows["power"][s]))
        segments.append({
            "target": u_t, "cycles": cycles,
            "speed_error": float(np.mean(rows["speed"][s])) / u_t - 1.0,
            "power_gap": p / best["power"] - 1.0 if best else None,
            "settled_std": {k: float(np.std(rows[k][s])) for k in ("frequency", "amplitude")},
        })  # fmt: skip
    speed, target = np.array(rows["speed"]), np.array(rows["target_speed"])
    return {
        "schedule": list(schedule),
        "segments": segments,
        "tracking_error": float(np.mean(np.abs(speed / target - 1.0))),
        "failure": ep.failure,
        "traces": rows,
    }


def verdict(rows: list[dict[str, Any]], goals: dict[str, float] = GOALS) -> dict[str, Any]:
    """The worst settled speed error, power gap and gait std over the targets of one policy,
    whether it passes, and ``failed``: one line per goal it misses, naming the goal, the
    worst value, its target and the bound (a failed episode fails every goal)."""
    failed = []
    if any(r.get("failure") for r in rows):
        bad = [f"{r['target']:.3f}" for r in rows if r.get("failure")]
        failed.append(f"episode failed at U_t {', '.join(bad)} m/s")
    err = [abs(r["speed_error"]) for r in rows]
    gap = [r["power_gap"] for r in rows]
    std = [max(r["settled_std"].values()) for r in rows]
    for key, values, fmt, what in (
        ("speed_error", err, "{:.2%}", "|U/U_t-1|"),
        ("power_gap", gap, "{:+.2%}", "P/P_best-1"),
        ("settled_gait_std", std, "{:.1e}", "settled std of f, A*"),
    ):
        i = int(np.nanargmax(values)) if np.any(np.isfinite(values)) else 0
        worst = values[i]
        if not np.isfinite(worst) or worst > goals[key]:
            failed.append(f"{key}: {what} {fmt.format(worst)} at U_t {rows[i]['target']:.3f} "
                          f"m/s > {fmt.format(goals[key])}")  # fmt: skip
    return {
        "max_abs_speed_error": float(max(err)),
        "max_power_gap": float(max(gap)),
        "max_settled_gait_std": float(max(std)),
        "passed": not failed,
        "failed": failed,
    }


def _stages(base, runs, seed, progress, surrogate_timesteps, finetune_timesteps, n_bem_envs,
            vec_env, scheduler, hyperparams, finetune=True) -> dict[str, Any]:  # fmt: skip
    """Train (or reuse, or resume) (a), (b) and (c) (not with ``finetune=False``):
    {name: (TrainResult, how)}."""
    from training.learning.learn_bem_stages import train_stage

    sur = {"eval_freq": 0, "save_freq": 0, "hyperparams": hyperparams, "progress_bar": progress,
           "trust": True}  # fmt: skip
    trained = {}
    for name, label, extra in (
        ("numerical", "a", {"coefficients": "numerical"}),
        ("bem+memory", "b", {"coefficients": "bem", "dynamics": "wake_lag"}),
    ):
        kwargs = {**base, **extra}
        entry = _entry(None, hyperparams, kwargs, surrogate_timesteps)
        trained[name] = train_stage(label, runs, seed, entry, {
            "env_kwargs": kwargs, "n_timesteps": surrogate_timesteps, **sur})  # fmt: skip
    ft_hp = {"n_envs": n_bem_envs} if n_bem_envs else None
    kwargs = {**base, "coefficients": "bem"}
    entry = _entry(FINETUNE_CONF, ft_hp, kwargs, finetune_timesteps)
    if not finetune:
        return _report_stages(trained)
    budget, n_envs = int(entry["n_timesteps"]), int(entry.get("n_envs", 1))
    trained["bem-finetuned"] = train_stage("c", runs, seed, entry, {
        "env_kwargs": kwargs, "n_timesteps": finetune_timesteps, "conf_file": FINETUNE_CONF,
        "hyperparams": ft_hp, "init_from": trained["bem+memory"][0].run_dir, "trust": True,
        "vec_env": vec_env, "scheduler": scheduler, "eval_freq": 0, "progress_bar": progress,
        # checkpoints within the budget, so that an interrupted fine-tune resumes
        "save_freq": max(budget // FINETUNE_CHECKPOINTS, n_envs),
    })  # fmt: skip
    return _report_stages(trained)


def _report_stages(trained: dict[str, Any]) -> dict[str, Any]:
    for name, (res, how) in trained.items():
        print(f"({name}) {how}: {res.timesteps} steps, {res.wall_time:.0f} s: {res.run_dir}")
    return trained


def run_learn_bem(
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    out_dir: str | Path = "swimenv_learn_bem",
    runs_root: str | Path = "runs",
    seed: int = 0,
    surrogate_timesteps: int | None = None,
    finetune_timesteps: int | None = None,
    n_bem_envs: int | None = None,
    vec_env: str = "auto",
    scheduler: str | None = None,
    n_targets: int = 3,
    cycles: int = 30,
    settle: int = 10,
    tracking: bool = True,
    progress: bool = True,
    hyperparams: dict[str, Any] | None = None,
    calibrate: bool = True,
    finetune: bool = True,
) -> dict[str, Any]:
    """Train (a), (b), (c), calibrate (d), evaluate them on the BEM, write ``learn.json``
        and the figures (module docstring); returns the summary. ``surrogate_timesteps`` and
        ``finetune_timesteps`` override the YAML budgets, ``hyperparams`` the surrogate runs'
        other entries (e.g. ``{"n_envs": 16}`` for a smoke run); ``calibrate=False`` leaves
        (d) out; ``finetune=False`` leaves (c) out and calibrates (b) instead
    (``bem+memory-calibrated``: the calibration alone, without BEM training). One BLAS and one
    torch thread throughout (reproducible on one machine)."""
    with pinned_threads():
        return _run(aspect_ratio, lighthill, Path(out_dir), Path(runs_root), seed,
                    surrogate_timesteps, finetune_timesteps, n_bem_envs, vec_env, scheduler,
                    n_targets, cycles, settle, tracking, progress, hyperparams,
                    calibrate, finetune)  # fmt: skip


def _bem_kwargs(base: dict[str, Any], coefficients: str) -> tuple[dict[str, Any], float]:
    """(keywords of the BEM env a policy of ``coefficients`` swims in, its speed scale)."""
    from solver.bem import default_steps

    config = SwimmerConfig(**base, coefficients=coefficients)
    kw = env_kwargs(
        config, backend="bem", resolution="rl", steps_per_cycle=default_steps("rl", None)
    )
    return kw, SwimmerTask(config).speed_scale


def _run(aspect_ratio, lighthill, out, runs, seed, surrogate_timesteps, finetune_timesteps,
         n_bem_envs, vec_env, scheduler, n_targets, cycles, settle, tracking, progress,
         hyperparams, calibrate, finetune) -> dict[str, Any]:  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    base = {"aspect_ratio": aspect_ratio, "lighthill": lighthill}
    trained = _stages(base, runs, seed, progress, surrogate_timesteps, finetune_timesteps,
                      n_bem_envs, vec_env, scheduler, hyperparams, finetune)  # fmt: skip
    # the calibrated policy and the one it corrects
    calibrated, source = ("bem-calibrated", "bem-finetuned") if finetune else (
        "bem+memory-calibrated", "bem+memory")  # fmt: skip
    names = [n for n in POLICIES[:3] if n in trained] + [calibrated] * bool(calibrate)
    coefficients = {n: "numerical" if n == "numerical" else "bem" for n in names}
    # the targets of the numerical laws' env for every policy (comparable rows)
    targets = np.linspace(*SwimmerTask(SwimmerConfig(**base)).target_range, n_targets).tolist()
    task = {**base, "resolution": "rl"}
    eval_kw = {"targets": targets, "cycles": cycles, "settle": settle, "progress": progress,
               "seed": seed}  # fmt: skip
    agents: dict[str, tuple[Any, str]] = {}
    for name in trained:
        run_dir = trained[name][0].run_dir
        agent, label = load_policy(run_dir, trusted=True)  # trained by this process
        zip_path = run_dir / "model.zip"
        agents[name] = (agent, label.replace(str(zip_path.resolve()), relative(zip_path)))
    policies: dict[str, Any] = {}
    t_eval = time.perf_counter()
    calibration = None
    if calibrate:
        agent, label = agents[source]
        kw, scale = _bem_kwargs(base, "bem")
        reachable = SwimmerTask(SwimmerConfig(**base, coefficients="bem")).reachable
        speeds = calibration_speeds(targets, reachable)
        t_cal = time.perf_counter()
        calibration = measure_factors(agent, label, kw, scale, speeds, cycles, settle,
                                      cache_dir=out / "bem_eval" / "cache",
                                      progress=progress, smoothing=SMOOTHING,
                                      targets=targets)  # fmt: skip
        calibration["wall_time_s"] = time.perf_counter() - t_cal  # BEM cycles, not training
        fixed = TargetCorrectedAgent(agent, calibration["speeds"], calibration["factors"], scale,
                                     SMOOTHING)  # fmt: skip
        factors = ",".join(f"{c:.6f}" for c in calibration["factors"])
        agents[calibrated] = (fixed, f"{label}|calibrated {factors}|smoothing {SMOOTHING:g}")
    for name in names:
        agent, label = agents[name]
        ev = _evaluate(name, agent, label, out / "bem_eval",
                       {**task, "coefficients": coefficients[name]}, eval_kw)  # fmt: skip
        res = trained[source if name == calibrated else name][0]
        ev["run_dir"] = relative(res.run_dir)
        ev["timesteps"] = res.timesteps
        ev["train_wall_time_s"] = res.wall_time if name != calibrated else 0.0
        ev.update(verdict(ev["per_target"]))
        policies[name] = ev
    if calibration is not None:
        policies[calibrated]["calibration"] = {**calibration, "policy": source}
    table = _cruise_rows(policies["numerical"]["cruise_table"])
    if tracking:
        f_range = SwimmerConfig().frequency_range
        schedule = [targets[len(targets) // 2], targets[-1], targets[0]]  # up, then down
        for name, p in policies.items():
            kw = {**base, "coefficients": coefficients[name], "frequency_range": f_range}
            p["tracking"] = _tracking(agents[name][0], kw, table, schedule, cycles, settle,
                                      seed + 1000)  # fmt: skip
    train_wall = sum(p["train_wall_time_s"] for p in policies.values())
    summary = {
        "task": {**task, "backend": "bem"},
        "seed": seed,
        "goals": GOALS,
        "policies": policies,
        "total_train_wall_time_s": train_wall,
        "train_within_goal": bool(train_wall <= GOALS["train_wall_time_s"]),
        "stages": {name: how for name, (_, how) in trained.items()},
        "evaluation_wall_time_s": time.perf_counter() - t_eval,
        "finetune_conf": str(FINETUNE_CONF.relative_to(PROJECT_ROOT)),
        "threads": {"blas": 1, "torch": 1},
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform()},
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    atomic_write_json(out / "learn.json", summary)
    plot_traces(summary, out / "learn_traces.png")
    plot_gaits(summary, table, out / "learn_gaits.png")
    print_learn_bem(summary)
    print(f"wrote {out / 'learn.json'}")
    return summary


def _cruise_rows(fidelity: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The cruise table rows best_gait reads (k_bem and P/U^3 per A*)."""
    return [
        {"amplitude": r["amplitude"], "k_bem": r["k_bem"],
         "power_constant_bem": r["power_constant_bem"]}
        for r in fidelity
    ]  # fmt: skip
