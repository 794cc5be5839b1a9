"""The command-line options of ``swimenv-train`` and ``swimenv train`` (shared)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import swimenv
from agents.learned import ALGOS
from solver.gait import FAMILIES, get_family
from training.common.cli import MAX_TIMESTEPS, int_arg, output_dir_arg, seed_arg, threads_arg
from training.common.cli import timesteps_arg as _budget
from training.learning.hyperparameters import hyperparam_item, key_value_item
from training.learning.vec_envs import VEC_ENVS

#: A frequency in env steps: 0 (off) up to the largest budget.
_frequency = int_arg(0, MAX_TIMESTEPS, "0 turns it off")

__all__ = ["add_train_arguments", "check_resume_gait", "gait_of"]


def gait_of(entry: dict[str, Any]) -> str:
    """The gait family a run's resolved hyperparameter entry plays (its ``env_kwargs``'
    ``gait``; the env's default, the sinusoid, when it names none)."""
    kwargs = entry.get("env_kwargs") or {}
    return get_family(kwargs.get("gait", "sine")).name if isinstance(kwargs, dict) else "sine"


def check_resume_gait(run_dir: str | Path, gait: Any) -> None:
    """Before ``--resume RUN_DIR`` with a gait family given (``--gait`` or ``--env-kwargs
    gait:...``): ValueError unless it is the family the run was trained with (its policy's
    action has that family's width; a resumed run keeps its stored env keywords)."""
    from training.learning.run_folder import read_config

    given = get_family(gait)
    stored = get_family(gait_of(read_config(run_dir)["hyperparams"]))
    if given.name != stored.name:
        raise ValueError(
            f"--resume {run_dir}: that run plays the {stored.name!r} gait family "
            f"({stored.width} action components {stored.param_names}), not {given.name!r} "
            f"({given.width}): resume it without --gait, or start a new run with --gait "
            f"{given.name}"
        )


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """The training options (shared by ``swimenv-train`` and ``swimenv train``)."""
    parser.add_argument("--algo", default="ppo", choices=tuple(ALGOS), help="SB3 algorithm")
    parser.add_argument("--env", default=swimenv.ENV_ID, help="env id")
    parser.add_argument(
        "--env-kwargs", nargs="+", metavar="KEY:VALUE", type=key_value_item,
        help="env keywords (override YAML)",
    )  # fmt: skip
    parser.add_argument(
        "--gait", choices=tuple(FAMILIES), default=None,
        help="gait family the policy plays (solver.gait; the env's gait keyword, default "
        "sine); with --resume it must be the run's own",
    )  # fmt: skip
    parser.add_argument(
        "--hyperparams", nargs="+", metavar="KEY:VALUE", type=hyperparam_item,
        help="override YAML hyperparameters (known keys only, values in range)",
    )  # fmt: skip
    parser.add_argument(
        "-n", "--n-timesteps", type=_budget, default=None,
        help=f"budget, 1 to {MAX_TIMESTEPS:.0e} env steps (default: the YAML's)",
    )  # fmt: skip
    parser.add_argument(
        "--conf-file", default=None, help="YAML file (default: hyperparams/<algo>.yml)"
    )
    parser.add_argument(
        "--runs", type=output_dir_arg, default="runs", help="root of the run folders"
    )
    parser.add_argument("--seed", type=seed_arg, default=0, help="random seed (0 to 2^32-1)")
    again = "; with --resume: the run's stored value"
    parser.add_argument(
        "--eval-freq",
        type=_frequency,
        default=None,
        help=f"env steps; 0: off (default: 100000{again})",
    )
    parser.add_argument(
        "--eval-episodes",
        type=int_arg(1, 10_000),
        default=None,
        help=f"episodes per evaluation (default: 8{again})",
    )
    parser.add_argument(
        "--save-freq",
        type=_frequency,
        default=None,
        help=f"checkpoint every N env steps; 0: off (default: 100000{again})",
    )
    parser.add_argument(
        "--resume",
        default=None,
        metavar="RUN_DIR",
        help="continue a run from its newest complete checkpoint, with the "
        "settings stored in its config.yml",
    )
    parser.add_argument(
        "--trust",
        action="store_true",
        help="the run folder's pickles are yours: --resume without the warning",
    )
    parser.add_argument(
        "--torch-threads",
        "--threads",
        dest="torch_threads",
        type=threads_arg,
        default=None,
        help=f"torch threads, 1 to max(8, cores) (default: 1{again})",
    )
    parser.add_argument(
        "--init-from",
        default=None,
        metavar="RUN_DIR",
        help="start from this run's policy and VecNormalize statistics (fine-tuning, e.g. "
        "--init-from runs/ppo/PitchingSwimmer-v0_1 --env-kwargs backend:bem)",
    )
    parser.add_argument(
        "--vec-env",
        default=None,
        choices=VEC_ENVS,
        help="how BEM swimmers run: subproc (one process each, the default for the BEM), "
        "dummy (in this process), dask (actors on a dask cluster)",
    )
    parser.add_argument(
        "--scheduler", default=None, help="dask scheduler ADDRESS for --vec-env dask"
    )
    parser.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    parser.add_argument("-v", "--verbose", type=int_arg(0, 2), default=None,
                        help=f"SB3 verbosity (default: 0{again})")  # fmt: skip
