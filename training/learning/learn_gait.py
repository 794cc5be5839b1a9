"""``swimenv learn --gait FAMILY --backend bem``: agents that search a gait family on the BEM.

Two policies for one task (AR 2, Li 0.1 by default) and one gait family of
:mod:`solver.gait` (the action carries f, A* and the family's shape parameters):

(s) ``surrogate``: PPO on the surrogate playing the family (the BEM refit of the laws,
    quasi-steady: the wake memory is fitted on sinusoids only), carried to the BEM
    unchanged;
(f) ``bem-finetuned``: (s) trained further on the BEM at the rl preset, playing the same
    family (``training/hyperparams/ppo_bem.yml``), from its checkpoint and VecNormalize
    statistics.

Each swims the BEM at ``n_targets`` target speeds (those of ``learn --backend bem``) for
``cycles`` cycles from U_0 = U_t; its settled speed, power and gait (f, A*, shape) are the
means over the last ``settle`` cycles, and its power at equal speed is P (U_t/U)^3: at a
fixed shape the self-propelled problem is invariant under a change of time scale (U ~ f,
P ~ f^3), exactly for a steady gait. Per target it is compared with

(i) the best sinusoid on the BEM: one cruise per A* and the same invariance
    (:func:`training.transfer.search.best_gait`, as ``swimenv transfer`` finds it);
(ii) the BEM's own optimum over the family, found by a direct search over the gait
     parameters (:func:`training.learning.learn_gait_eval.load_search`; the
     project's ``benchmarks/results/gait_search/search.json`` by default, not compared when
     there is none).

Beside each power difference stands the BEM's resolution error on that comparison: the
gaits compared run at U_t at a fixed speed on the rl preset and on the finer paper level,
and the error of "a against b" is (P_a/P_b)_rl / (P_a/P_b)_paper - 1. A difference is a
finding only where both levels give it the same sign and each exceeds the gap between them
(:func:`training.learning.learn_gait_eval.is_finding`). Whether a non-sinusoidal gait beats
the sinusoid is the result either way.

Writes ``<out>/learn_gait.json`` (atomic) and ``<out>/learn_gait_strokes.png`` (theta over
the phase of the learned strokes next to the best sinusoid and the optimum, per target);
the BEM runs are cached under ``<out>/bem_eval/cache`` and the training runs under
``runs_root`` are reused by a rerun (:func:`training.learning.learn_bem_stages.train_stage`).
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver.gait import get_family
from swimenv.envs.task import SwimmerConfig, SwimmerTask
from training.common.io import atomic_write_json
from training.learning.learn_bem import FINETUNE_CONF, PROJECT_ROOT, _entry, relative
from training.learning.learn_bem_stages import check_cache, pinned_threads, train_stage
from training.learning.learn_gait_eval import (
    CHECK_LEVELS,
    DEFAULT_SEARCH,
    compare_target,
    gait_episode,
    load_search,
    sine_reference,
    target_strokes,
)
from training.learning.learn_gait_report import plot_strokes, print_learn_gait
from training.study.gait_search import PointCache

__all__ = [
    "POLICIES",
    "SURROGATE_STAGE",
    "check_gait_task",
    "gait_kwargs",
    "run_learn_gait",
]

#: The two policies, in the table's order.
POLICIES = ("surrogate", "bem-finetuned")
#: The surrogate stage's env keywords besides the task and the family: the BEM refit of the
#: laws, quasi-steady (the wake memory of ``dynamics="wake_lag"`` is fitted on sinusoids only,
#: so the surrogate refuses it for another family).
SURROGATE_STAGE = {"coefficients": "bem"}


def gait_kwargs(gait: str) -> dict[str, str]:
    """The env keywords that select the family ``gait``: none for the sinusoid (the env's
    default, so that a sine run's stored configuration is what it always was, and its
    runs are reused), else ``{"gait": name}``. ValueError naming the families otherwise."""
    family = get_family(gait)
    return {} if family.name == "sine" else {"gait": family.name}


def check_gait_task(
    gait: str,
    aspect_ratio: float,
    lighthill: float,
    backend: str = "bem",
    coefficients: tuple[str, ...] = ("numerical",),
    search: str | Path | None = None,
) -> None:
    """Up-front checks of ``learn --gait``, before any training: the family is known, the
    envs every stage plays it in accept it (on ``backend="bem"``: the surrogate stage and
    the BEM; else the surrogate with each coefficient set), and a ``search`` file given
    explicitly exists and holds the family. ValueError naming the problem."""
    kw = gait_kwargs(gait)
    base = {"aspect_ratio": aspect_ratio, "lighthill": lighthill, **kw}
    if backend == "bem":
        SwimmerTask(SwimmerConfig(**base, **SURROGATE_STAGE))
        SwimmerConfig(**base, backend="bem", coefficients="bem")
        if search is not None:
            load_search(search, gait, aspect_ratio, lighthill, required=True)
    else:
        for c in coefficients:
            SwimmerTask(SwimmerConfig(**base, coefficients=c))


def _stages(
    gait,
    base,
    runs,
    seed,
    progress,
    surrogate_timesteps,
    finetune_timesteps,
    n_bem_envs,
    vec_env,
    scheduler,
    hyperparams,
    finetune,
) -> dict[str, Any]:
    """Train (or reuse, or resume) (s) and (f): {name: (TrainResult, how)}."""
    fam = gait_kwargs(gait)
    sur = {
        "eval_freq": 0,
        "save_freq": 0,
        "hyperparams": hyperparams,
        "progress_bar": progress,
        "trust": True,
    }
    kwargs = {**base, **SURROGATE_STAGE, **fam}
    entry = _entry(None, hyperparams, kwargs, surrogate_timesteps)
    trained = {
        "surrogate": train_stage(
            "s",
            runs,
            seed,
            entry,
            {"env_kwargs": kwargs, "n_timesteps": surrogate_timesteps, **sur},
        )
    }
    if not finetune:
        return trained
    ft_hp = {"n_envs": n_bem_envs} if n_bem_envs else None
    kwargs = {**base, "coefficients": "bem", **fam}
    entry = _entry(FINETUNE_CONF, ft_hp, kwargs, finetune_timesteps)
    budget, n_envs = int(entry["n_timesteps"]), int(entry.get("n_envs", 1))
    trained["bem-finetuned"] = train_stage(
        "f",
        runs,
        seed,
        entry,
        {
            "env_kwargs": kwargs,
            "n_timesteps": finetune_timesteps,
            "conf_file": FINETUNE_CONF,
            "hyperparams": ft_hp,
            "init_from": trained["surrogate"][0].run_dir,
            "trust": True,
            "vec_env": vec_env,
            "scheduler": scheduler,
            "eval_freq": 0,
            "progress_bar": progress,
            "save_freq": max(budget // 4, n_envs),  # an interrupted fine-tune resumes
        },
    )
    return trained


def _bem_env_kwargs(base: dict[str, Any], coefficients: str, gait: str) -> dict[str, Any]:
    """Keywords of the BEM env (rl preset) a policy of ``coefficients`` swims ``gait`` in."""
    from solver.bem import default_steps
    from training.transfer.policy import env_kwargs

    config = SwimmerConfig(**base, coefficients=coefficients)
    return env_kwargs(
        config,
        backend="bem",
        resolution="rl",
        steps_per_cycle=default_steps("rl", None),
        **gait_kwargs(gait),
    )


def run_learn_gait(
    gait: str = "shaped",
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    out_dir: str | Path = "swimenv_learn_gait",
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
    progress: bool = True,
    hyperparams: dict[str, Any] | None = None,
    search: str | Path | None = None,
    resolution_check: bool = True,
    finetune: bool = True,
) -> dict[str, Any]:
    """Train (s) and (f) playing ``gait``, evaluate them on the BEM against the best sinusoid
    and the family's direct-search optimum, write ``learn_gait.json`` and the stroke figure
    (module docstring); returns the summary. ``surrogate_timesteps`` and
    ``finetune_timesteps`` override the YAML budgets, ``hyperparams`` the surrogate run's
    other entries; ``search`` names the direct-search results (None: the project's, if
    present); ``resolution_check`` swims each compared stroke at U_t on the paper level
    too (one cruise each); ``finetune=False`` leaves (f) out. One BLAS and one torch thread
    throughout (reproducible on one machine)."""
    check_gait_task(gait, aspect_ratio, lighthill, "bem", search=search)
    with pinned_threads():
        return _run(
            get_family(gait).name,
            aspect_ratio,
            lighthill,
            Path(out_dir),
            Path(runs_root),
            seed,
            surrogate_timesteps,
            finetune_timesteps,
            n_bem_envs,
            vec_env,
            scheduler,
            n_targets,
            cycles,
            settle,
            progress,
            hyperparams,
            search,
            resolution_check,
            finetune,
        )


def _run(
    gait,
    aspect_ratio,
    lighthill,
    out,
    runs,
    seed,
    surrogate_timesteps,
    finetune_timesteps,
    n_bem_envs,
    vec_env,
    scheduler,
    n_targets,
    cycles,
    settle,
    progress,
    hyperparams,
    search,
    do_check,
    finetune,
) -> dict[str, Any]:
    from training.transfer.policy import load_policy

    out.mkdir(parents=True, exist_ok=True)
    cache = out / "bem_eval" / "cache"
    check_cache(cache)
    base = {"aspect_ratio": aspect_ratio, "lighthill": lighthill}
    trained = _stages(
        gait,
        base,
        runs,
        seed,
        progress,
        surrogate_timesteps,
        finetune_timesteps,
        n_bem_envs,
        vec_env,
        scheduler,
        hyperparams,
        finetune,
    )
    for name, (res, how) in trained.items():
        print(f"({name}) {how}: {res.timesteps} steps, {res.wall_time:.0f} s: {res.run_dir}")
    config = SwimmerConfig(**base)
    targets = np.linspace(*SwimmerTask(config).target_range, n_targets).tolist()
    t_eval = time.perf_counter()
    table, sine_best = sine_reference(config, targets, cache, progress=False)
    search_path = DEFAULT_SEARCH if search is None else Path(search)
    optimum = load_search(search_path, gait, aspect_ratio, lighthill, targets=targets)
    kw = _bem_env_kwargs(base, "bem", gait)
    policies: dict[str, Any] = {}
    for name, (res, _) in trained.items():
        agent, label = load_policy(res.run_dir, trusted=True)  # trained by this process
        zip_path = res.run_dir / "model.zip"
        label = label.replace(str(zip_path.resolve()), relative(zip_path))
        if progress:
            print(f"({name}) on the BEM")
        rows = [
            gait_episode(agent, t, kw, gait, cycles, settle, label, cache, progress)
            for t in targets
        ]
        policies[name] = {
            "run_dir": relative(res.run_dir),
            "timesteps": res.timesteps,
            "train_wall_time_s": res.wall_time,
            "per_target": rows,
        }
    learned = policies["bem-finetuned" if "bem-finetuned" in policies else "surrogate"]
    points = PointCache(out / "bem_eval" / "points.json")
    levels = CHECK_LEVELS if do_check else CHECK_LEVELS[:1]
    comparisons = []
    for i, t in enumerate(targets):
        row = learned["per_target"][i]
        opt = optimum["per_target"][i] if optimum else None
        strokes = target_strokes(row, sine_best[i], opt, gait, config, t, levels, points, progress)
        comparisons.append(compare_target(t, row, sine_best[i], opt, strokes))
    summary = {
        "task": {**base, "backend": "bem", "resolution": "rl", "gait": gait},
        "seed": seed,
        "policies": policies,
        "learned": "bem-finetuned" if finetune else "surrogate",
        "sine_cruise_table": table,
        "optimum_source": relative(search_path) if optimum else None,
        "optimum_method": optimum.get("method") if optimum else None,
        "comparisons": comparisons,
        "levels": list(levels),
        "total_train_wall_time_s": sum(p["train_wall_time_s"] for p in policies.values()),
        "stages": {name: how for name, (_, how) in trained.items()},
        "evaluation_wall_time_s": time.perf_counter() - t_eval,
        "finetune_conf": str(FINETUNE_CONF.relative_to(PROJECT_ROOT)),
        "threads": {"blas": 1, "torch": 1},
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform()},
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    atomic_write_json(out / "learn_gait.json", summary)
    plot_strokes(summary, out / "learn_gait_strokes.png")
    print_learn_gait(summary)
    print(f"wrote {out / 'learn_gait.json'}")
    return summary
