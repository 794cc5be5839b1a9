"""``swimenv learn --backend bem``: policies that reach the BEM's own optimum.

Three policies for the same task (AR 2, Li 0.1 by default), each swum on the BEM at the RL
preset at ``--n-targets`` target speeds and on a tracking schedule:

(a) ``numerical``: PPO on the quasi-steady surrogate with the paper's numerical scaling
    laws (``training/hyperparams/ppo.yml``), carried to the BEM unchanged (zero-shot);
(b) ``bem+memory``: PPO on the surrogate with our BEM refit of the laws
    (``coefficients="bem"``) and the BEM's wake memory (``dynamics="wake_lag"``);
(c) ``bem-finetuned``: (b) trained further on the BEM itself, from its checkpoint and
    VecNormalize statistics (``training/hyperparams/ppo_bem.yml``: BEM swimmers in
    ``--n-bem-envs`` processes, or dask actors with ``--vec-env dask``), i.e.
    ``swimenv-train --init-from RUN_b --conf-file ppo_bem.yml``.

Per policy and target (:func:`training.transfer.run_transfer`: the BEM's best gait from
one cruise per A* and the time-scale invariance): the settled speed error, the power gap
to the BEM's best gait (and at equal speed), and the settled gait's standard deviation in
f and A* over the last ``settle`` cycles (a period-2 oscillation shows there). The tracking
schedule (the middle target, then the highest, then the lowest, ``cycles`` cycles each, in
one episode) gives per segment the settled speed error and the gap to the BEM's best gait.
Goals (issue 11): settled |speed error| <= 1 %, power gap <= 2 % at every target, no
period-2 oscillation, all training within 30 min wall on 2 cores.

Writes ``<out>/learn.json`` (atomic), ``<out>/learn_traces.png`` (speed and power on the
BEM per policy and target) and ``<out>/learn_gaits.png`` (the gait map: the BEM's optimum
next to the law's, and each policy's settled gait); the BEM evaluation and its cache under
``<out>/bem_eval``.
"""

from __future__ import annotations

import os
import platform
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from training.common.io import atomic_write_json
from training.hyperparameters import HYPERPARAMS_DIR

__all__ = ["FINETUNE_CONF", "GOALS", "POLICIES", "run_learn_bem"]

#: The three policies, in the table's order.
POLICIES = ("numerical", "bem+memory", "bem-finetuned")
#: Hyperparameters of the fine-tuning on the BEM.
FINETUNE_CONF = HYPERPARAMS_DIR / "ppo_bem.yml"
#: Issue 11's goals: |settled speed error|, power gap to the BEM's best gait, training wall.
GOALS = {"speed_error": 0.01, "power_gap": 0.02, "train_wall_time_s": 1800.0}


def _train(label: str, env_kwargs: dict[str, Any], runs_root: Path, seed: int, progress: bool,
           timesteps: int | None = None, **kw: Any):  # fmt: skip
    from training.train import train

    print(f"== ({label}) PPO: {env_kwargs} ==")
    res = train("ppo", env_kwargs=env_kwargs, n_timesteps=timesteps, runs_root=runs_root,
                seed=seed, progress_bar=progress, **kw)  # fmt: skip
    print(f"({label}) {res.timesteps} steps in {res.wall_time:.0f} s: {res.run_dir}")
    return res


def _settled_std(traces: dict[str, list], settle: int) -> dict[str, float]:
    return {k: float(np.std(traces[k][-settle:])) for k in ("frequency", "amplitude")}


def _evaluate(name: str, run_dir: Path, out: Path, task: dict[str, Any], eval_kw: dict) -> dict:
    """The policy of ``run_dir`` on the BEM at the targets (run_transfer, shared cache)."""
    from training.transfer import run_transfer
    from training.transfer.policy import load_policy

    agent, label = load_policy(run_dir, trusted=True)  # trained by this process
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


def _tracking(run_dir: Path, task: dict[str, Any], table: list, schedule: list[float],
              cycles: int, settle: int, seed: int) -> dict[str, Any]:  # fmt: skip
    """One tracking episode on the BEM: the targets of ``schedule`` in turn, ``cycles``
    cycles each (:meth:`PitchingSwimmerEnv.set_target_speed`), from U_0 = the first; per
    segment the settled speed error, the power gap to the BEM's best gait at that target
    and the settled gait's std."""
    import gymnasium as gym

    import swimenv
    from training.common.episode import run_episode
    from training.transfer.policy import load_policy
    from training.transfer.search import best_gait

    agent, _ = load_policy(run_dir, trusted=True)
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


def _verdict(rows: list[dict[str, Any]]) -> dict[str, Any]:
    err = [abs(r["speed_error"]) for r in rows]
    gap = [r["power_gap"] for r in rows]
    std = [max(r["settled_std"].values()) for r in rows]
    return {
        "max_abs_speed_error": float(max(err)),
        "max_power_gap": float(max(gap)),
        "max_settled_gait_std": float(max(std)),
        "passed": bool(max(err) <= GOALS["speed_error"] and max(gap) <= GOALS["power_gap"]),
    }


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
) -> dict[str, Any]:
    """Train (a), (b), (c), evaluate them on the BEM, write ``learn.json`` and the figures
    (module docstring); returns the summary. ``surrogate_timesteps`` and
    ``finetune_timesteps`` override the YAML budgets, ``hyperparams`` the surrogate runs'
    other entries (e.g. ``{"n_envs": 16}`` for a smoke run)."""
    from training.learn_bem_report import plot_gaits, plot_traces, print_learn_bem

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = Path(runs_root)
    base = {"aspect_ratio": aspect_ratio, "lighthill": lighthill}
    sur = {"eval_freq": 0, "save_freq": 0, "hyperparams": hyperparams}
    trained = {
        "numerical": _train("a", {**base, "coefficients": "numerical"}, runs, seed, progress,
                            surrogate_timesteps, **sur),
        "bem+memory": _train("b", {**base, "coefficients": "bem", "dynamics": "wake_lag"}, runs,
                             seed, progress, surrogate_timesteps, **sur),
    }  # fmt: skip
    ft_hp = {"n_envs": n_bem_envs} if n_bem_envs else None
    trained["bem-finetuned"] = _train(
        "c", {**base, "coefficients": "bem"}, runs, seed, progress, finetune_timesteps,
        conf_file=FINETUNE_CONF, hyperparams=ft_hp, init_from=trained["bem+memory"].run_dir,
        trust=True, vec_env=vec_env, scheduler=scheduler, eval_freq=0,
    )  # fmt: skip
    task = {**base, "resolution": "rl"}
    eval_kw = {"n_targets": n_targets, "cycles": cycles, "settle": settle, "progress": progress,
               "seed": seed}  # fmt: skip
    policies: dict[str, Any] = {}
    t_eval = time.perf_counter()
    for name in POLICIES:
        res = trained[name]
        ev = _evaluate(name, res.run_dir, out / "bem_eval", task, eval_kw)
        ev["run_dir"] = str(res.run_dir)
        ev["timesteps"] = res.timesteps
        ev["train_wall_time_s"] = res.wall_time
        ev.update(_verdict(ev["per_target"]))
        policies[name] = ev
    table = _cruise_rows(policies["numerical"]["cruise_table"])
    if tracking:
        from swimenv.envs.config import SwimmerConfig

        kw = {**base, "frequency_range": SwimmerConfig().frequency_range}
        targets = sorted(r["target"] for r in policies["numerical"]["per_target"])
        schedule = [targets[len(targets) // 2], targets[-1], targets[0]]  # up, then down
        for name in POLICIES:
            policies[name]["tracking"] = _tracking(
                trained[name].run_dir, kw, table, schedule, cycles, settle, seed + 1000
            )
    train_wall = sum(p["train_wall_time_s"] for p in policies.values())
    summary = {
        "task": {**task, "backend": "bem"},
        "goals": GOALS,
        "policies": policies,
        "total_train_wall_time_s": train_wall,
        "train_within_goal": bool(train_wall <= GOALS["train_wall_time_s"]),
        "evaluation_wall_time_s": time.perf_counter() - t_eval,
        "finetune_conf": str(FINETUNE_CONF),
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
