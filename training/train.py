"""Train Stable-Baselines3 agents (PPO, SAC, TD3) on the pitching swimmer.

Hyperparameters come from ``training/hyperparams/<algo>.yml`` keyed by env id, in the
rl-baselines3-zoo layout (``n_envs``, ``n_timesteps``, ``policy``, ``normalize``,
``env_kwargs``, ``policy_kwargs``, ``lin_<x>`` schedules, ``noise_type``/``noise_std``; the
rest goes to the algorithm), so ``python -m rl_zoo3.train --gym-packages swimenv --env
swimenv/PitchingSwimmer-v0 --conf-file training/hyperparams/ppo.yml`` reads the same file
(:mod:`training.hyperparameters`; string values are parsed as data, never evaluated).
Here the swimmer runs as the native batched :class:`swimenv.sb3.SwimmerVecEnv` (no Python
loop over envs) under ``VecNormalize`` and ``VecMonitor``, with an ``EvalCallback``, a
``CheckpointCallback`` (model + VecNormalize statistics), TensorBoard logs and a progress
bar. Each run writes ``runs/<algo>/<env>_<n>/`` (:mod:`training.run_folder`):
``config.yml`` (the resolved configuration), ``model.zip`` + ``vecnormalize.pkl`` (final),
``best_model.zip`` + ``best_vecnormalize.pkl``, ``evaluations.npz``, ``monitor.csv``,
``checkpoints/``, ``tb/`` and ``train.json`` (timesteps, wall time). ``--resume RUN_DIR``
continues from the run's last checkpoint up to its ``n_timesteps``.

    swimenv-train --algo ppo --env-kwargs coefficients:experimental -n 500000
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import swimenv
from agents.learned import ALGOS as ALGORITHMS
from agents.learned import algo_class
from training.common.cli import HelpFormatter, add_subcommand, plain
from training.hyperparameters import (
    HYPERPARAMS_DIR,
    RUN_KEYS,
    load_hyperparams,
    parse_data_expr,
    parse_key_values,
    split_hyperparams,
)
from training.run_folder import (
    RunFolder,
    latest_checkpoint,
    new_run,
    resume_run,
    save_model_files,
    write_summary,
)

__all__ = [
    "ALGOS",
    "HYPERPARAMS_DIR",
    "RUN_KEYS",
    "TrainResult",
    "add_train_arguments",
    "build_train_parser",
    "latest_checkpoint",
    "load_hyperparams",
    "main",
    "make_env",
    "parse_data_expr",
    "parse_key_values",
    "planned_timesteps",
    "register",
    "split_hyperparams",
    "train",
]

#: Names of the algorithms (the registry is :data:`agents.learned.ALGOS`).
ALGOS = tuple(ALGORITHMS)


def make_env(env_id: str, n_envs: int, env_kwargs: dict[str, Any], seed: int | None = None):
    """SB3 VecEnv of ``n_envs`` copies: the native batched swimmer for swimenv's id, SB3's
    ``make_vec_env`` (a DummyVecEnv of ``gym.make``) for any other id."""
    if env_id == swimenv.ENV_ID:
        from swimenv.sb3 import SwimmerVecEnv

        venv = SwimmerVecEnv(num_envs=n_envs, **env_kwargs)
        venv.seed(seed)
        return venv
    from stable_baselines3.common.env_util import make_vec_env

    return make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)


@dataclass
class TrainResult:
    """Where a run's files are and how long it took."""

    run_dir: Path
    model_path: Path
    vecnormalize_path: Path | None
    timesteps: int
    wall_time: float
    config: dict[str, Any]
    cpu_time: float = 0.0


def planned_timesteps(model: Any, remaining: int) -> int:
    """The env steps ``model.learn(remaining)`` actually runs.

    SB3 collects whole chunks: an on-policy rollout is ``n_steps * n_envs`` steps (PPO at
    64 x 64 runs 503,808 steps for a budget of 500,000), an off-policy collection
    ``train_freq * n_envs`` when ``train_freq`` counts steps. Episode-counted
    ``train_freq`` is unpredictable: then ``remaining`` itself.
    """
    if remaining <= 0:
        return 0
    n_envs = int(getattr(model, "n_envs", 1) or 1)
    chunk = None
    if getattr(model, "n_steps", None):
        chunk = int(model.n_steps) * n_envs
    else:
        freq = getattr(model, "train_freq", None)
        unit = getattr(getattr(freq, "unit", None), "value", None)
        if freq is not None and unit == "step":
            chunk = int(freq.frequency) * n_envs
    if not chunk:
        return int(remaining)
    return int(math.ceil(remaining / chunk) * chunk)


def _progress_callback(total: int):
    """A progress bar over ``total`` env steps that never counts past its total."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ProgressBar(BaseCallback):
        def _on_training_start(self) -> None:
            import warnings

            from tqdm import TqdmExperimentalWarning
            from tqdm.rich import tqdm

            warnings.filterwarnings("ignore", category=TqdmExperimentalWarning)

            self.pbar = tqdm(total=total)

        def _on_step(self) -> bool:
            self.pbar.update(min(self.training_env.num_envs, total - self.pbar.n))
            return True

        def _on_training_end(self) -> None:
            self.pbar.refresh()
            self.pbar.close()

    return ProgressBar()


# ------------------------------------------------------------------- phases of train()
def _prepare_run(
    algo, env_id, env_kwargs, hyperparams, n_timesteps, runs_root, seed, resume, conf_file
) -> RunFolder:
    if resume is not None:
        return resume_run(resume, n_timesteps)
    return new_run(
        algo, env_id, env_kwargs, hyperparams, n_timesteps, runs_root, seed, conf_file
    )  # fmt: skip


def _build_envs(run: RunFolder, settings: dict[str, Any], n_eval_episodes: int, checkpoint):
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    env_kwargs, n_envs = settings["env_kwargs"], settings["n_envs"]
    venv = VecMonitor(
        make_env(run.env_id, n_envs, env_kwargs, run.seed), str(run.run_dir / "monitor.csv")
    )
    eval_env = VecMonitor(make_env(run.env_id, min(n_eval_episodes, 8), env_kwargs, run.seed + 1))
    if settings["normalize"] is not None:
        if checkpoint is not None and checkpoint[1] is not None:
            venv = VecNormalize.load(str(checkpoint[1]), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, **settings["normalize"])
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
    return venv, eval_env


def _build_model(run: RunFolder, venv, algo_kwargs, checkpoint, verbose: int):
    cls = algo_class(run.algo)
    tb = str(run.run_dir / "tb")
    if checkpoint is not None:
        model = cls.load(checkpoint[0], env=venv, device="cpu", tensorboard_log=tb)
        buffer = checkpoint[0].parent / f"rl_model_replay_buffer_{checkpoint[2]}_steps.pkl"
        if buffer.is_file() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(buffer)
        return model
    if run.resumed:
        print(f"swimenv-train: no checkpoint in {run.run_dir}, starting over", file=sys.stderr)
    return cls(
        env=venv, seed=run.seed, device="cpu", tensorboard_log=tb, verbose=verbose, **algo_kwargs
    )


def _callbacks(run: RunFolder, eval_env, n_envs: int, eval_freq, n_eval_episodes, save_freq):
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CheckpointCallback,
        EvalCallback,
    )

    run_dir = run.run_dir

    class _SaveNormOnBest(BaseCallback):
        def _on_step(self) -> bool:
            norm = self.model.get_vec_normalize_env()
            if norm is not None:
                norm.save(str(run_dir / "best_vecnormalize.pkl"))
            return True

    callbacks: list[BaseCallback] = []
    if save_freq > 0:
        callbacks.append(
            CheckpointCallback(
                max(save_freq // n_envs, 1),
                str(run_dir / "checkpoints"),
                name_prefix="rl_model",
                save_vecnormalize=True,
                save_replay_buffer=run.algo != "ppo",
            )
        )
    if eval_freq > 0:
        callbacks.append(
            EvalCallback(
                eval_env,
                callback_on_new_best=_SaveNormOnBest(),
                n_eval_episodes=n_eval_episodes,
                eval_freq=max(eval_freq // n_envs, 1),
                log_path=str(run_dir),
                best_model_save_path=str(run_dir),
                deterministic=True,
                verbose=0,
            )
        )
    return callbacks


def _learn(model, remaining: int, callbacks: list, progress_bar: bool, fresh: bool):
    from stable_baselines3.common.callbacks import CallbackList

    start, cpu_start = time.perf_counter(), time.process_time()
    if remaining:
        if progress_bar:
            callbacks = [*callbacks, _progress_callback(planned_timesteps(model, remaining))]
        model.learn(
            remaining,
            callback=CallbackList(callbacks),
            progress_bar=False,
            reset_num_timesteps=fresh,
            tb_log_name="run",
        )
    return time.perf_counter() - start, time.process_time() - cpu_start


def train(
    algo: str = "ppo",
    env_id: str = swimenv.ENV_ID,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
    n_timesteps: int | None = None,
    runs_root: str | Path = "runs",
    seed: int = 0,
    eval_freq: int = 100_000,
    n_eval_episodes: int = 8,
    save_freq: int = 100_000,
    progress_bar: bool = True,
    resume: str | Path | None = None,
    conf_file: str | Path | None = None,
    torch_threads: int = 1,
    verbose: int = 0,
) -> TrainResult:
    """Train ``algo`` on ``env_id`` and write the run folder (see the module docstring).

    ``env_kwargs`` and ``hyperparams`` update the YAML entry (``env_kwargs`` key by key);
    ``n_timesteps`` overrides its budget. ``eval_freq``/``save_freq`` are in total env steps
    (0 turns the callback off). ``resume`` names an existing run folder: its config is
    reused and training continues from the last checkpoint up to ``n_timesteps``. The
    phases: prepare the run folder, split the hyperparameters, build the envs and the
    model (from the checkpoint when resuming), the callbacks, learn, save.
    """
    import torch

    torch.set_num_threads(max(1, int(torch_threads)))
    run = _prepare_run(
        algo, env_id, env_kwargs, hyperparams, n_timesteps, runs_root, seed, resume, conf_file
    )
    algo_kwargs, settings = split_hyperparams(run.entry)
    total = settings["n_timesteps"]
    if total <= 0:
        raise ValueError("n_timesteps must be positive (YAML entry or -n)")
    checkpoint = latest_checkpoint(run.run_dir) if run.resumed else None
    venv, eval_env = _build_envs(run, settings, n_eval_episodes, checkpoint)
    model = _build_model(run, venv, algo_kwargs, checkpoint, verbose)
    done = checkpoint[2] if checkpoint is not None else 0
    callbacks = _callbacks(run, eval_env, settings["n_envs"], eval_freq, n_eval_episodes,
                           save_freq)  # fmt: skip
    wall, cpu = _learn(model, max(total - done, 0), callbacks, progress_bar, checkpoint is None)
    model_path, norm_path = save_model_files(model, run.run_dir, settings["normalize"] is not None)
    write_summary(run, model.num_timesteps, wall, cpu, done if checkpoint is not None else None,
                  torch.get_num_threads())  # fmt: skip
    venv.close()
    eval_env.close()
    return TrainResult(
        run.run_dir, model_path, norm_path, int(model.num_timesteps), wall, run.config, cpu
    )


# ------------------------------------------------------------------------------ CLI
def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """The training options (shared by ``swimenv-train`` and ``swimenv train``)."""
    parser.add_argument("--algo", default="ppo", choices=ALGOS, help="SB3 algorithm")
    parser.add_argument("--env", default=swimenv.ENV_ID, help="env id")
    parser.add_argument(
        "--env-kwargs", nargs="+", metavar="KEY:VALUE", help="env keywords (override YAML)"
    )
    parser.add_argument(
        "--hyperparams", nargs="+", metavar="KEY:VALUE", help="override YAML hyperparameters"
    )
    parser.add_argument(
        "-n", "--n-timesteps", type=int, default=None, help="budget (default: the YAML's)"
    )
    parser.add_argument(
        "--conf-file", default=None, help="YAML file (default: hyperparams/<algo>.yml)"
    )
    parser.add_argument("--runs", default="runs", help="root of the run folders")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--eval-freq", type=int, default=100_000, help="env steps; 0: off")
    parser.add_argument("--eval-episodes", type=int, default=8, help="episodes per evaluation")
    parser.add_argument("--save-freq", type=int, default=100_000, help="env steps; 0: off")
    parser.add_argument("--resume", default=None, metavar="RUN_DIR", help="continue a run")
    parser.add_argument(
        "--torch-threads", "--threads", dest="torch_threads", type=int, default=1,
        help="torch threads",
    )  # fmt: skip
    parser.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    parser.add_argument("-v", "--verbose", type=int, default=0, help="SB3 verbosity")


def _run(args: argparse.Namespace) -> int:
    result = train(
        algo=args.algo,
        env_id=args.env,
        env_kwargs=parse_key_values(args.env_kwargs),
        hyperparams=parse_key_values(args.hyperparams),
        n_timesteps=args.n_timesteps,
        runs_root=args.runs,
        seed=args.seed,
        eval_freq=args.eval_freq,
        n_eval_episodes=args.eval_episodes,
        save_freq=args.save_freq,
        progress_bar=not args.no_progress_bar,
        resume=args.resume,
        conf_file=args.conf_file,
        torch_threads=args.torch_threads,
        verbose=args.verbose,
    )
    print(
        f"trained {result.timesteps} steps in {result.wall_time:.1f} s: {result.model_path}"
        + (f" + {result.vecnormalize_path.name}" if result.vecnormalize_path else "")
    )
    return 0


def register(subparsers) -> None:
    """Add the ``train`` subcommand to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "train",
        "train PPO/SAC/TD3 (hyperparams/<algo>.yml); writes runs/<algo>/<env>_<n>/",
        __doc__.split("\n\n")[0],
    )  # fmt: skip
    add_train_arguments(p)
    p.set_defaults(func=_run)


def build_train_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``swimenv-train`` console script."""
    parser = argparse.ArgumentParser(
        prog="swimenv-train",
        description=plain(__doc__.split("\n\n")[0]),
        formatter_class=HelpFormatter,
    )
    add_train_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``swimenv-train`` console script."""
    from training.cli import run_command

    args = build_train_parser().parse_args(argv)
    return run_command("swimenv-train", _run, args)


if __name__ == "__main__":
    sys.exit(main())
