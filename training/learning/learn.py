"""``swimenv learn``: the main job. Train PPO on the surrogate, evaluate, print the comparison.

For each scaling-law coefficient set (numerical and experimental by default) PPO learns on
the native batched surrogate (AR 2, Li 0.1; hyperparameters from
``training/hyperparams/ppo.yml``), then the learned policy and the scaling-law optimal
agent swim 5 target speeds and the tracking variant. The tables give per target the
settled speed error and the power gap to the optimum; the summary checks the benchmark
targets (|speed error| <= 2 %, power gap <= 5 %, averaged over the targets) and writes
``<out>/learn.json`` with the per-set ``evaluation.json`` and figures in ``<out>/<set>/``.
Each set's training run folder (``runs/ppo/PitchingSwimmer-v0_<n>``) is printed when it
starts and listed in the summary table and in ``learn.json`` (``run_dir``).

``--gait FAMILY`` (:mod:`solver.gait`) has the policy play that family (its action carries
the shape parameters too; the run folder's ``config.yml`` and ``train.json`` name it). With
``--backend bem`` and a family other than the sinusoid the job is
:mod:`training.learning.learn_gait`: trained on the surrogate, fine-tuned on the BEM, and
evaluated there against the best sinusoid and the family's direct-search optimum.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path
from typing import Any

from agents import LearnedAgent
from solver.gait import FAMILIES
from swimenv.envs.config import AR_RANGE, LIGHTHILL_MAX, SwimmerConfig
from swimenv.envs.task import SwimmerTask
from training.assess.evaluate import REFERENCE, run_evaluation
from training.common.cli import (
    MAX_CYCLES,
    add_subcommand,
    float_arg,
    int_arg,
    output_dir_arg,
    seed_arg,
    timesteps_arg,
)
from training.common.io import atomic_write_json, output_lock
from training.common.tables import add_row, new_table, print_tables, styled

__all__ = ["SPEED_TOLERANCE", "POWER_TOLERANCE", "register", "run_learn", "summary_table"]

#: Benchmark targets: mean |settled speed error| and mean power gap to the optimum.
SPEED_TOLERANCE = 0.02
POWER_TOLERANCE = 0.05


def run_learn(
    coefficient_sets: tuple[str, ...] = ("numerical", "experimental"),
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    timesteps: int | None = None,
    out_dir: str | Path = "swimenv_learn",
    runs_root: str | Path = "runs",
    seed: int = 0,
    n_targets: int = 5,
    tracking_changes: int = 3,
    progress_bar: bool = True,
    hyperparams: dict[str, Any] | None = None,
    eval_freq: int = 100_000,
    save_freq: int = 100_000,
    show: bool = True,
    gait: str = "sine",
) -> dict[str, Any]:
    """Train and evaluate one PPO policy per coefficient set; returns (and writes) the summary.

    ``timesteps`` overrides ``ppo.yml``'s budget; ``hyperparams`` overrides other entries
    (e.g. ``{"n_envs": 8}`` for a smoke run). ``gait`` names the gait family the policy
    plays (:mod:`solver.gait`; the sine family, the default, leaves the env keywords as they
    always were, so its runs are reused and compared as before). Training wall time is
    measured around ``model.learn`` only.
    """
    from training.learning.learn_gait import gait_kwargs
    from training.learning.train import train

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {}
    for coefficients in coefficient_sets:
        env_kwargs = {
            "aspect_ratio": aspect_ratio,
            "lighthill": lighthill,
            "coefficients": coefficients,
            **gait_kwargs(gait),
        }
        if show:
            print(f"== PPO on the surrogate, {coefficients} scaling laws (AR {aspect_ratio}, Li "
                  f"{lighthill}) ==")  # fmt: skip
        tr = train(
            "ppo",
            env_kwargs=env_kwargs,
            hyperparams=hyperparams,
            n_timesteps=timesteps,
            runs_root=runs_root,
            seed=seed,
            progress_bar=progress_bar,
            eval_freq=eval_freq,
            save_freq=save_freq,
        )
        if show:
            print(f"{coefficients}: run folder {tr.run_dir}")
        # the run was made by this process: its model pickles are trusted
        from stable_baselines3 import PPO

        from agents.learned import load_vec_normalize

        model = PPO.load(tr.model_path, device="cpu")
        norm = None
        if tr.vecnormalize_path is not None:
            norm = load_vec_normalize(tr.vecnormalize_path)
        agent = LearnedAgent.from_vec_normalize(model, norm, name="ppo")
        ev = run_evaluation(
            {"ppo": agent},
            env_kwargs,
            out_dir=out / coefficients,
            run_dir=tr.run_dir,
            n_targets=n_targets,
            tracking_changes=tracking_changes,
            seed=seed,
            show=show,
        )
        s = ev["agents"]["ppo"]
        tracking = ev["tracking"]["agents"] if ev["tracking"] else None
        results[coefficients] = {
            "run_dir": str(tr.run_dir),
            "timesteps": tr.timesteps,
            "train_wall_time_s": tr.wall_time,
            "train_cpu_time_s": tr.cpu_time,
            "mean_abs_speed_error": s["mean_abs_speed_error"],
            "max_abs_speed_error": s["max_abs_speed_error"],
            "mean_power_gap": s["mean_power_gap"],
            "mean_abs_power_gap": s["mean_abs_power_gap"],
            "mean_power_gap_equal_speed": s["mean_power_gap_equal_speed"],
            "per_target": s["per_target"],
            "tracking": tracking,
            "passed": bool(
                s["mean_abs_speed_error"] <= SPEED_TOLERANCE
                and s["mean_power_gap"] <= POWER_TOLERANCE
            ),
            "evaluation": str(out / coefficients / "evaluation.json"),
        }
    summary = {
        "task": {
            "aspect_ratio": aspect_ratio,
            "lighthill": lighthill,
            "backend": "surrogate",
            "gait": gait,
        },
        "targets": {"speed": SPEED_TOLERANCE, "power": POWER_TOLERANCE},
        "reference": REFERENCE,
        "results": results,
        "total_train_wall_time_s": sum(r["train_wall_time_s"] for r in results.values()),
        "total_train_cpu_time_s": sum(r["train_cpu_time_s"] for r in results.values()),
        "machine": {
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
        },
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    atomic_write_json(out / "learn.json", summary)
    if show:
        print_tables([summary_table(results)], 140)
        print(f"wrote {out / 'learn.json'}")
    return summary


def summary_table(results: dict[str, Any]) -> Any:
    """The rich table of :func:`run_learn`'s ``results``: per coefficient set its run
    folder, steps, training time, speed error, power gaps, tracking and benchmark verdict."""
    table = new_table(
        "PPO vs the scaling-law optimum (means over the targets; benchmark: "
        f"|U/U_t-1| <= {SPEED_TOLERANCE:.0%}, P/P_opt-1 <= {POWER_TOLERANCE:.0%})",
        ("laws", "run folder", "steps", "train wall/CPU [s]", "|U/U_t-1|", "P/P_opt-1",
         "same-U gap", "tracking err vs opt", "energy vs opt", "benchmark"),
    )  # fmt: skip
    table.columns[1].overflow = "fold"  # the whole run folder, wrapped if need be
    for coefficients, r in results.items():
        t = r["tracking"]["ppo"] if r["tracking"] else None
        add_row(
            table,
            coefficients,
            r["run_dir"],
            f"{r['timesteps']}",
            f"{r['train_wall_time_s']:.0f} / {r['train_cpu_time_s']:.0f}",
            f"{r['mean_abs_speed_error']:.2%}",
            f"{r['mean_power_gap']:+.2%}",
            f"{r['mean_power_gap_equal_speed']:+.2%}",
            f"x{t['tracking_error_ratio']:.2f}" if t else "-",
            f"x{t['energy_ratio']:.3f}" if t else "-",
            styled("[green]PASS[/green]" if r["passed"] else "[red]FAIL[/red]"),
        )
    return table


def register(subparsers) -> None:
    """Add the ``learn`` subcommand (the README's main job) to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "learn",
        "main job: train PPO on the surrogate, evaluate vs the scaling-law optimum", __doc__,
    )  # fmt: skip
    p.add_argument("--coefficients", nargs="+", default=["numerical", "experimental"],
                   help="scaling-law sets, one PPO run each")  # fmt: skip
    p.add_argument("--aspect-ratio", type=float_arg(*AR_RANGE), default=2.0,
                   help=f"AR = span/chord, {AR_RANGE[0]:g} to {AR_RANGE[1]:g}")  # fmt: skip
    p.add_argument("--lighthill", type=float_arg(0, LIGHTHILL_MAX, lo_open=True), default=0.1,
                   help="Lighthill number Li")  # fmt: skip
    p.add_argument("--timesteps", type=timesteps_arg, default=None,
                   help="PPO budget (default: ppo.yml n_timesteps)")  # fmt: skip
    p.add_argument("--n-envs", type=int_arg(1, 4096), default=None,
                   help="parallel envs, 1 to 4096 (default: ppo.yml)")  # fmt: skip
    p.add_argument("--n-targets", type=int_arg(1, 100), default=None,
                   help="evaluation target speeds (default: 5; 3 with --backend bem)")  # fmt: skip
    p.add_argument("--tracking-changes", type=int_arg(0, 100), default=3,
                   help="0: skip tracking")  # fmt: skip
    p.add_argument(
        "--out", type=output_dir_arg, default="swimenv_learn", help="evaluation output folder"
    )
    p.add_argument(
        "--runs", type=output_dir_arg, default="runs", help="root of the training run folders"
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (0 to 2^32-1)")
    p.add_argument(
        "--gait", choices=tuple(FAMILIES), default="sine",
        help="gait family the policy plays (solver.gait); with --backend bem and a family "
        "other than sine: trained on the surrogate, fine-tuned and evaluated on the BEM "
        "against the best sinusoid and the family's direct-search optimum "
        "(training.learning.learn_gait)",
    )  # fmt: skip
    p.add_argument(
        "--search", default=None, metavar="JSON",
        help="with --gait and --backend bem: the direct-search optimum of the family "
        "(default: the project's benchmarks/results/gait_search/search.json, if present)",
    )  # fmt: skip
    p.add_argument("--no-resolution-check", action="store_true",
                   help="with --gait and --backend bem: skip the rl-vs-paper level check "
                   "of each power difference")  # fmt: skip
    p.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    bem = p.add_argument_group("--backend bem: policies that reach the BEM's optimum")
    bem.add_argument(
        "--backend",
        choices=("surrogate", "bem"),
        default="surrogate",
        help="bem: train (a) numerical, (b) bem+memory on the surrogate, (c) (b) "
        "fine-tuned on the BEM; evaluate all three on the BEM (training.learning.learn_bem)",
    )
    bem.add_argument(
        "--finetune-timesteps",
        type=timesteps_arg,
        default=None,
        help="BEM fine-tuning budget (default: ppo_bem.yml n_timesteps)",
    )
    bem.add_argument(
        "--n-bem-envs",
        type=int_arg(1, 256),
        default=None,
        help="BEM swimmers in parallel (default: ppo_bem.yml n_envs)",
    )
    bem.add_argument(
        "--vec-env",
        default="auto",
        choices=("auto", "subproc", "dummy", "dask"),
        help="how the BEM swimmers run (auto: one process each)",
    )
    bem.add_argument("--scheduler", default=None, help="dask scheduler ADDRESS (--vec-env dask)")
    bem.add_argument(
        "--cycles", type=int_arg(10, MAX_CYCLES, "the settled means are over the last 10"),
        default=30, help="BEM cycles per evaluation target",
    )  # fmt: skip
    p.set_defaults(func=_main)  # fmt: skip


def check_learn_args(args) -> None:
    """Up-front checks of what argparse alone cannot see, before any training: every
    coefficient set with the AR and Li makes a valid env task, and with ``--backend bem``
    the wake memory covers the AR; a gait family other than sine must be one the surrogate
    runs (its policies are trained there first). Raises ValueError naming the argument."""
    from training.learning.learn_gait import check_gait_task

    gait = getattr(args, "gait", "sine")
    sets = ("numerical", "bem") if args.backend == "bem" else tuple(args.coefficients)
    for coefficients in sets:
        config = SwimmerConfig(aspect_ratio=args.aspect_ratio, lighthill=args.lighthill,
                               coefficients=coefficients)  # fmt: skip
        SwimmerTask(config)
    if gait != "sine":
        check_gait_task(gait, args.aspect_ratio, args.lighthill, args.backend,
                        tuple(args.coefficients), getattr(args, "search", None))  # fmt: skip
    if args.backend == "bem":
        from solver.surrogate.wake_memory import load_wake_memory

        load_wake_memory(args.aspect_ratio)


def _main(args) -> int:
    check_learn_args(args)
    with output_lock(args.out, "swimenv learn"):
        return _learn(args)


def _learn(args) -> int:
    hp = {"n_envs": args.n_envs} if args.n_envs else None
    if args.backend == "bem" and args.gait != "sine":
        from training.learning.learn_gait import run_learn_gait

        run_learn_gait(
            args.gait, args.aspect_ratio, args.lighthill, out_dir=args.out,
            runs_root=args.runs, seed=args.seed, surrogate_timesteps=args.timesteps,
            finetune_timesteps=args.finetune_timesteps, n_bem_envs=args.n_bem_envs,
            vec_env=args.vec_env, scheduler=args.scheduler, cycles=args.cycles,
            n_targets=args.n_targets or 3, progress=not args.no_progress_bar,
            hyperparams=hp, search=args.search,
            resolution_check=not args.no_resolution_check,
        )  # fmt: skip
        return 0
    if args.backend == "bem":
        from training.learning.learn_bem import run_learn_bem

        run_learn_bem(
            args.aspect_ratio, args.lighthill, out_dir=args.out, runs_root=args.runs,
            seed=args.seed, surrogate_timesteps=args.timesteps,
            finetune_timesteps=args.finetune_timesteps, n_bem_envs=args.n_bem_envs,
            vec_env=args.vec_env, scheduler=args.scheduler,
            cycles=args.cycles, tracking=args.tracking_changes > 0,
            n_targets=args.n_targets or 3,
            progress=not args.no_progress_bar, hyperparams=hp,
        )  # fmt: skip
        return 0
    run_learn(
        tuple(args.coefficients),
        args.aspect_ratio,
        args.lighthill,
        timesteps=args.timesteps,
        out_dir=args.out,
        runs_root=args.runs,
        seed=args.seed,
        n_targets=args.n_targets or 5,
        tracking_changes=args.tracking_changes,
        progress_bar=not args.no_progress_bar,
        hyperparams=hp,
        gait=args.gait,
    )
    return 0
