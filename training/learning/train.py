"""Train Stable-Baselines3 agents (PPO, SAC, TD3) on the pitching swimmer.

Hyperparameters come from ``training/hyperparams/<algo>.yml`` keyed by env id, in the
rl-baselines3-zoo layout (``n_envs``, ``n_timesteps``, ``policy``, ``normalize``,
``env_kwargs``, ``policy_kwargs``, ``lin_<x>`` schedules, ``noise_type``/``noise_std``; the
rest goes to the algorithm), so ``python -m rl_zoo3.train --gym-packages swimenv --env
swimenv/PitchingSwimmer-v0 --conf-file training/hyperparams/ppo.yml`` reads the same file
(:mod:`training.learning.hyperparameters`; string values are parsed as data, never evaluated).
Here the swimmer runs as the native batched :class:`swimenv.sb3.SwimmerVecEnv` (no Python
loop over envs) under ``VecNormalize`` and ``VecMonitor``, with an ``EvalCallback``, a
``CheckpointCallback`` (model + VecNormalize statistics), TensorBoard logs and a progress
bar. Each run writes ``runs/<algo>/<env>_<n>/`` (:mod:`training.learning.run_folder`):
``config.yml`` (the resolved configuration), ``model.zip`` + ``vecnormalize.pkl`` (final),
``best_model.zip`` + ``best_vecnormalize.pkl``, ``evaluations.npz``, ``monitor.csv``,
``checkpoints/``, ``tb/`` and ``train.json`` (timesteps, wall time); ``config.yml`` also
stores the run's settings (evaluation and checkpoint frequencies, threads, ...).
``--resume RUN_DIR`` continues from the run's newest complete checkpoint (each checkpoint
is a model zip + VecNormalize pickle written atomically, the zip last; a torn or
incomplete newer one is skipped with a message) up to its ``n_timesteps``, with its stored
settings, appending to ``evaluations.npz`` and ``monitor.csv`` (:mod:`training.learning.callbacks`).
Loading a run folder's pickles warns (``--trust`` to silence it); VecNormalize statistics
go through a restricted unpickler (:func:`agents.learned.load_vec_normalize`). The rest of
a run folder is input too: a dask scheduler address stored in it is never contacted unless
``--scheduler`` gives it again, only the project's env ids are accepted from its
``config.yml``, and a folder holding a symbolic link is refused
(:mod:`training.learning.run_folder`).
``--init-from RUN_DIR`` is checked against the new run (algorithm, normalisation,
``net_arch``) before its folder is made; its start is kept as ``checkpoints/rl_model_0_
steps.zip``, so that ``--resume`` of an interrupted fine-tune continues from the fine-tune,
never from a fresh network. A new run whose setup fails (a bad ``--init-from``, rejected
env keywords) leaves no folder behind.

    swimenv-train --algo ppo --env-kwargs coefficients:experimental -n 500000
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import swimenv
from agents.learned import ALGOS as ALGORITHMS
from agents.learned import algo_class, load_vec_normalize, warn_untrusted
from training.cli import run_command
from training.common.cli import HelpFormatter, add_subcommand, plain
from training.learning.hyperparameters import (
    HYPERPARAMS_DIR,
    RUN_KEYS,
    load_hyperparams,
    parse_data_expr,
    parse_key_values,
    split_hyperparams,
)
from training.learning.run_folder import (
    RunFolder,
    checkpoints,
    discard_run,
    latest_checkpoint,
    new_run,
    resolve_entry,
    resume_run,
    save_model_files,
    update_settings,
    write_summary,
)
from training.learning.train_args import add_train_arguments, check_resume_gait
from training.learning.vec_envs import check_init_from, init_model, make_env, make_eval_env

__all__ = [
    "ALGOS",
    "DEFAULT_SETTINGS",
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


# ------------------------------------------------------------------- phases of train()
#: The run settings besides the hyperparameters, with their defaults: stored in
#: ``config.yml`` (``settings``) and reused by ``--resume`` unless given again.
DEFAULT_SETTINGS: dict[str, Any] = {
    "eval_freq": 100_000,
    "n_eval_episodes": 8,
    "save_freq": 100_000,
    "torch_threads": 1,
    "progress_bar": True,
    "verbose": 0,
    "vec_env": "auto",
    "scheduler": None,
}


def _prepare_run(algo, env_id, env_kwargs, hyperparams, n_timesteps, runs_root, seed, resume,
                 conf_file, given: dict[str, Any], init_from=None,
                 ) -> tuple[RunFolder, dict[str, Any]]:  # fmt: skip
    """The run folder and its settings: the given ones over the stored ones (resume) over
    :data:`DEFAULT_SETTINGS` (a stored scheduler only when given again); explicit changes
    on resume are stored for the next one. ``init_from`` is checked against the new run's
    entry before its folder is made."""
    if resume is None:
        options = {**DEFAULT_SETTINGS, **given}
        stored = {**options, "conf_file": None if conf_file is None else str(conf_file),
                  "runs_root": str(runs_root)}  # fmt: skip
        if init_from is not None:  # checked before the folder exists: no orphan on a mismatch
            entry = resolve_entry(algo, env_id, env_kwargs, hyperparams, n_timesteps, conf_file)
            algo_kwargs, settings = split_hyperparams(entry)
            check_init_from(init_from, algo.lower(), settings["normalize"],
                            algo_kwargs.get("policy_kwargs"))  # fmt: skip
            stored["init_from"] = str(init_from)
        run = new_run(algo, env_id, env_kwargs, hyperparams, n_timesteps, runs_root, seed,
                      conf_file, settings=stored)  # fmt: skip
        return run, options
    run = resume_run(resume, n_timesteps)
    stored = run.settings
    if not stored:
        print(f"swimenv-train: {run.run_dir / 'config.yml'} stores no settings (an older run): "
              "defaults where not given", file=sys.stderr)  # fmt: skip
    options = {**DEFAULT_SETTINGS, **{k: stored[k] for k in DEFAULT_SETTINGS if k in stored},
               **given}  # fmt: skip
    cores = os.cpu_count() or 1
    if options["torch_threads"] > cores:  # stored on a larger machine (or by someone else)
        print(f"swimenv-train: torch_threads {options['torch_threads']} lowered to this "
              f"machine's {cores} cores", file=sys.stderr)  # fmt: skip
        options["torch_threads"] = cores
    if "scheduler" not in given:
        # an address in a run folder is whoever wrote it's: a scheduler there could run code
        # in this process, so it is contacted only when the user gives it again (as --trust)
        options["scheduler"] = None
        if stored.get("scheduler"):
            where = ("a LocalCluster instead" if options["vec_env"] == "dask"
                     else "it is not needed here")  # fmt: skip
            print(f"swimenv-train: {run.run_dir / 'config.yml'} stores the dask scheduler "
                  f"{stored['scheduler']!r}; it is not contacted ({where}): a stored address "
                  "is used only when --scheduler gives it again", file=sys.stderr)  # fmt: skip
    changed = {k: v for k, v in given.items() if stored.get(k) != v}
    if changed:
        update_settings(run, changed)
    return run, options


def _build_envs(run: RunFolder, settings: dict[str, Any], opts: dict[str, Any]):
    """(training env, evaluation env or None when evaluation is off)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from training.learning.callbacks import monitor

    env_kwargs, n_envs = settings["env_kwargs"], settings["n_envs"]
    vec = {"vec_env": opts["vec_env"], "scheduler": opts["scheduler"]}
    venv = monitor(make_env(run.env_id, n_envs, env_kwargs, run.seed, **vec),
                   run.run_dir / "monitor.csv", run.resumed)  # fmt: skip
    if opts["eval_freq"] <= 0:
        return venv, None
    try:  # BEM swimmers evaluate in this process (make_eval_env): no extra processes
        eval_env = make_eval_env(run.env_id, opts["n_eval_episodes"], env_kwargs,
                                 run.seed + 1, **vec)  # fmt: skip
    except BaseException:
        venv.close()
        raise
    eval_env = VecMonitor(eval_env)
    if settings["normalize"] is not None:
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
    return venv, eval_env


def _restore(run: RunFolder, venv, normalize: dict | None, trust: bool):
    """(model, env, timesteps) of the newest complete checkpoint of a resumed run, trying
    older ones when a file is missing or unreadable (saying so); None when there is none.
    Raises ValueError when checkpoints exist but none can be loaded."""
    found = checkpoints(run.run_dir)
    if not found:
        return None
    if not trust:
        warn_untrusted(run.run_dir / "checkpoints", stacklevel=4)
    cls, problems = algo_class(run.algo), []
    for zip_path, norm_path, steps in found:
        try:
            env = venv
            if normalize is not None:
                if norm_path is None:
                    raise FileNotFoundError("its VecNormalize statistics are missing")
                env = load_vec_normalize(norm_path, venv)
                env.training = True
            model = cls.load(
                zip_path, env=env, device="cpu", tensorboard_log=str(run.run_dir / "tb")
            )
        except Exception as exc:  # a torn or missing file of a killed run: try the older pair
            problems.append(f"{zip_path.name}: {type(exc).__name__}: {' '.join(str(exc).split())}")
            continue
        if problems:
            skipped = "; ".join(problems)
            print(f"swimenv-train: skipped incomplete checkpoints ({skipped}); resuming "
                  f"from {zip_path.name}, the newest complete one", file=sys.stderr)  # fmt: skip
        buffer = zip_path.parent / f"rl_model_replay_buffer_{steps}_steps.pkl"
        if buffer.is_file() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(buffer)
        return model, env, steps
    raise ValueError(f"{run.run_dir}: no checkpoint can be loaded ({'; '.join(problems)})")


def _build_model(run: RunFolder, venv, algo_kwargs, normalize, verbose: int, trust: bool,
                 init_from: str | Path | None = None):  # fmt: skip
    """(model, training env, resumed-from timesteps or None)."""
    from stable_baselines3.common.vec_env import VecNormalize

    restored = _restore(run, venv, normalize, trust) if run.resumed else None
    if restored is not None:
        return restored
    if run.resumed and run.settings.get("init_from"):
        # a fine-tune's start is its checkpoint 0: without it, starting over would train a
        # fresh network under the fine-tune's name
        raise ValueError(
            f"{run.run_dir}: a run started --init-from {run.settings['init_from']} with no "
            "checkpoint to resume from: start it again with --init-from"
        )
    if run.resumed:
        print(f"swimenv-train: no checkpoint in {run.run_dir}, starting over", file=sys.stderr)
    cls = algo_class(run.algo)
    tb = str(run.run_dir / "tb")
    if init_from is not None:
        from training.learning.callbacks import save_checkpoint

        model, venv = init_model(cls, init_from, venv, normalize, algo_kwargs, tb, run.seed,
                                 verbose, trust)  # fmt: skip
        # the start of the fine-tune, so that --resume before the first checkpoint keeps it
        save_checkpoint(model, run.run_dir / "checkpoints", 0, replay=False)
        return model, venv, None
    if normalize is not None:
        venv = VecNormalize(venv, **normalize)
    model = cls(
        env=venv, seed=run.seed, device="cpu", tensorboard_log=tb, verbose=verbose, **algo_kwargs
    )
    return model, venv, None


def _callbacks(run: RunFolder, eval_env, n_envs: int, eval_freq, n_eval_episodes, save_freq,
               resumed_from: int | None):  # fmt: skip
    from training.learning.callbacks import AtomicCheckpoint, ContinuedEval

    callbacks: list = []
    if save_freq > 0:
        period = max(save_freq // n_envs, 1) * n_envs
        callbacks.append(
            AtomicCheckpoint(run.run_dir / "checkpoints", period, replay=run.algo != "ppo")
        )
    if eval_freq > 0:
        callbacks.append(
            ContinuedEval(
                eval_env,
                run.run_dir,
                (resumed_from or 0) if run.resumed else None,
                n_eval_episodes=n_eval_episodes,
                eval_freq=max(eval_freq // n_envs, 1),
                deterministic=True,
                verbose=0,
            )
        )
    return callbacks


def _learn(model, remaining: int, callbacks: list, progress_bar: bool, fresh: bool):
    from stable_baselines3.common.callbacks import CallbackList

    from training.learning.callbacks import progress_bar

    start, cpu_start = time.perf_counter(), time.process_time()
    if remaining:
        if progress_bar:
            callbacks = [*callbacks, progress_bar(planned_timesteps(model, remaining))]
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
    eval_freq: int | None = None,
    n_eval_episodes: int | None = None,
    save_freq: int | None = None,
    progress_bar: bool | None = None,
    resume: str | Path | None = None,
    conf_file: str | Path | None = None,
    torch_threads: int | None = None,
    verbose: int | None = None,
    trust: bool = False,
    init_from: str | Path | None = None,
    vec_env: str | None = None,
    scheduler: str | None = None,
) -> TrainResult:
    """Train ``algo`` on ``env_id`` and write the run folder (see the module docstring).

    ``env_kwargs`` and ``hyperparams`` update the YAML entry (``env_kwargs`` key by key);
    ``n_timesteps`` overrides its budget. ``eval_freq``/``save_freq`` are in total env steps
    (0 turns the callback off); these and the other settings left None take the
    :data:`DEFAULT_SETTINGS` (100000 for both frequencies) and are stored in
    ``config.yml``. ``resume`` names an existing run folder: its config and stored
    settings are reused (settings given here replace them, and are stored), and training
    continues from the newest complete checkpoint (an incomplete newer one is skipped
    with a message) up to ``n_timesteps``, continuing ``evaluations.npz`` and
    ``monitor.csv``. Loading its pickles warns unless ``trust``. ``init_from`` names a run
    folder whose policy and VecNormalize statistics start this run (fine-tuning, e.g. on
    the BEM: :func:`training.learning.vec_envs.init_model`); ``vec_env`` and ``scheduler`` choose
    how BEM swimmers run (:func:`training.learning.vec_envs.make_env`). The phases: prepare the
    run folder, split the hyperparameters, build the envs and the model (from the
    checkpoint when resuming), the callbacks, learn, save.
    """
    import torch

    given = {k: v for k, v in dict(
        eval_freq=eval_freq, n_eval_episodes=n_eval_episodes, save_freq=save_freq,
        torch_threads=torch_threads, progress_bar=progress_bar, verbose=verbose,
        vec_env=vec_env, scheduler=scheduler,
    ).items() if v is not None}  # fmt: skip
    if init_from is not None and resume is not None:
        raise ValueError("give --init-from (a new run) or --resume (the same run), not both")
    if resume is not None and "gait" in (env_kwargs or {}):  # the policy's width is the run's
        check_resume_gait(resume, env_kwargs["gait"])
    run, opts = _prepare_run(algo, env_id, env_kwargs, hyperparams, n_timesteps, runs_root,
                             seed, resume, conf_file, given, init_from)  # fmt: skip
    venv = eval_env = None
    try:  # a new run whose setup fails leaves no folder (nor processes) behind
        torch.set_num_threads(max(1, int(opts["torch_threads"])))
        algo_kwargs, settings = split_hyperparams(run.entry)
        total = settings["n_timesteps"]
        if total <= 0:
            raise ValueError("n_timesteps must be positive (YAML entry or -n)")
        venv, eval_env = _build_envs(run, settings, opts)
        model, venv, resumed_from = _build_model(run, venv, algo_kwargs, settings["normalize"],
                                                 opts["verbose"], trust, init_from)  # fmt: skip
    except BaseException:
        for env in (venv, eval_env):
            if env is not None:
                env.close()
        discard_run(run)
        raise
    done = resumed_from or 0
    callbacks = _callbacks(run, eval_env, settings["n_envs"], opts["eval_freq"],
                           opts["n_eval_episodes"], opts["save_freq"], resumed_from)  # fmt: skip
    wall, cpu = _learn(model, max(total - done, 0), callbacks, opts["progress_bar"],
                       resumed_from is None)  # fmt: skip
    model_path, norm_path = save_model_files(model, run.run_dir, settings["normalize"] is not None)
    write_summary(run, model.num_timesteps, wall, cpu, resumed_from, torch.get_num_threads())
    venv.close()
    if eval_env is not None:
        eval_env.close()
    return TrainResult(
        run.run_dir, model_path, norm_path, int(model.num_timesteps), wall, run.config, cpu
    )


# ------------------------------------------------------------------------------ CLI
def _run(args: argparse.Namespace) -> int:
    env_kwargs = parse_key_values(args.env_kwargs)
    if getattr(args, "gait", None) is not None:
        env_kwargs = {**(env_kwargs or {}), "gait": args.gait}
    result = train(
        algo=args.algo,
        env_id=args.env,
        env_kwargs=env_kwargs,
        hyperparams=parse_key_values(args.hyperparams),
        n_timesteps=args.n_timesteps,
        runs_root=args.runs,
        seed=args.seed,
        eval_freq=args.eval_freq,
        n_eval_episodes=args.eval_episodes,
        save_freq=args.save_freq,
        progress_bar=False if args.no_progress_bar else None,
        resume=args.resume,
        conf_file=args.conf_file,
        torch_threads=args.torch_threads,
        verbose=args.verbose,
        trust=args.trust,
        init_from=args.init_from,
        vec_env=args.vec_env,
        scheduler=args.scheduler,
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
    args = build_train_parser().parse_args(argv)
    return run_command("swimenv-train", _run, args)


if __name__ == "__main__":
    sys.exit(main())
