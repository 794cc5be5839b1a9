"""The ``swimenv transfer`` subcommand: options and entry point."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents import FixedGaitAgent, ScalingOptimalAgent
from swimenv.envs.config import AR_RANGE, BEM_AMPLITUDE_MAX, FREQUENCY_MAX, LIGHTHILL_MAX, SPEED_MAX
from swimenv.envs.task import SwimmerConfig, SwimmerTask
from training.common.cli import (
    MAX_CYCLES,
    add_bem_numerics,
    add_subcommand,
    check_bem_numerics,
    float_arg,
    int_arg,
    output_dir_arg,
    seed_arg,
    timesteps_arg,
)
from training.common.io import output_lock
from training.transfer.run import AMPLITUDES, TransferSettings, run_transfer

_cycles = int_arg(1, MAX_CYCLES)
_frequency = float_arg(0, FREQUENCY_MAX, lo_open=True)

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``transfer`` subcommand (surrogate policy on the BEM) to the ``swimenv`` CLI."""
    import training.transfer as package

    p = add_subcommand(
        subparsers, "transfer",
        "surrogate-trained policy on the BEM vs the BEM's own best gait (power gap)",
        "\n\n".join(
            part for part in package.__doc__.split("\n\n") if not part.startswith("The package")
        ),
    )  # fmt: skip
    p.add_argument(
        "run_dir",
        nargs="?",
        default=None,
        help="trained run folder (its model pickles are loaded with a warning; see "
        "--trust); default: train PPO here",
    )
    p.add_argument(
        "--trust", action="store_true",
        help="RUN_DIR's pickles are yours: load them without the warning",
    )  # fmt: skip
    who = p.add_mutually_exclusive_group()
    who.add_argument(
        "--scaling-optimal",
        action="store_true",
        help="use the scaling-law optimal agent as the policy",
    )
    who.add_argument(
        "--fixed-gait",
        nargs=2,
        type=float_arg(0, FREQUENCY_MAX, lo_open=True),
        metavar=("F", "A"),
        help="use a fixed gait (f [Hz], A*) as the policy",
    )
    p.add_argument("--targets", nargs="+", type=float_arg(0, SPEED_MAX, lo_open=True),
                   default=None, help="target speeds [m/s] (reachable ones)")  # fmt: skip
    p.add_argument("--n-targets", type=int_arg(1, 100), default=3,
                   help="targets over the default range")  # fmt: skip
    p.add_argument("--amplitudes", nargs="+", default=list(AMPLITUDES),
                   type=float_arg(0, BEM_AMPLITUDE_MAX, lo_open=True),
                   help="A* grid of the BEM search")  # fmt: skip
    p.add_argument("--cruise-frequency", type=_frequency, default=1.5,
                   help="f of the BEM search")  # fmt: skip
    p.add_argument("--check-frequency", type=float_arg(0, FREQUENCY_MAX), default=1.0,
                   help="f of the invariance check run (0: skip)")  # fmt: skip
    p.add_argument("--cycles", type=_cycles, default=30, help="policy cycles per target")
    p.add_argument("--settle", type=_cycles, default=10,
                   help="settled means over the last cycles (at most --cycles)")  # fmt: skip
    p.add_argument("--tol", type=float_arg(0, 1, lo_open=True, hi_open=True), default=1e-4,
                   help="BEM cruise |C_T,net| <= tol")  # fmt: skip
    p.add_argument("--max-cycles", type=_cycles, default=40, help="BEM cruise cycle limit")
    p.add_argument(
        "--cruise-settle-cycles",
        type=int_arg(0, MAX_CYCLES),
        default=15,
        help="free cycles after the first BEM cruise, then cruise again (0: stop at the first)",
    )
    add_bem_numerics(p)
    p.add_argument("--aspect-ratio", type=float_arg(*AR_RANGE), default=2.0,
                   help=f"AR = span/chord, {AR_RANGE[0]:g} to {AR_RANGE[1]:g}")  # fmt: skip
    p.add_argument("--lighthill", type=float_arg(0, LIGHTHILL_MAX, lo_open=True), default=0.1,
                   help="Lighthill number Li")  # fmt: skip
    p.add_argument("--coefficients", default="numerical", help="scaling-law set")
    p.add_argument("--timesteps", type=timesteps_arg, default=None,
                   help="PPO budget if training here (default: ppo.yml)")  # fmt: skip
    p.add_argument("--out", type=output_dir_arg, default="runs/transfer", help="output folder")
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the PPO trained here")
    p.add_argument("--no-progress-bar", action="store_true", help="no progress bars")
    p.set_defaults(func=_main)


def check_transfer_args(args: argparse.Namespace) -> None:
    """Up-front checks of what argparse alone cannot see, before any BEM work: ``--settle``
    at most ``--cycles``, the resolution and steps pair, a given run folder exists, and
    every ``--targets`` speed is one the task can reach. Raises ValueError (or
    FileNotFoundError) naming the argument."""
    if args.settle > args.cycles:
        raise ValueError(f"--settle ({args.settle}) must be at most --cycles ({args.cycles})")
    check_bem_numerics(args.resolution, args.steps_per_cycle)
    if args.run_dir is not None and not Path(args.run_dir).is_dir():
        raise FileNotFoundError(f"{args.run_dir}: no such run folder")
    config = SwimmerConfig(
        aspect_ratio=args.aspect_ratio, lighthill=args.lighthill, coefficients=args.coefficients
    )
    lo, hi = SwimmerTask(config).reachable
    for target in args.targets or ():
        if not lo <= target <= hi:
            raise ValueError(f"--targets: {target:g} m/s is outside the cruise speeds this "
                             f"task reaches, [{lo:.4g}, {hi:.4g}] m/s")  # fmt: skip


def _main(args: argparse.Namespace) -> int:
    check_transfer_args(args)
    with output_lock(args.out, "swimenv transfer"):
        return _transfer(args)


def _transfer(args: argparse.Namespace) -> int:
    agent, label = None, None
    config = SwimmerConfig(
        aspect_ratio=args.aspect_ratio, lighthill=args.lighthill, coefficients=args.coefficients
    )
    if args.scaling_optimal:
        agent, label = ScalingOptimalAgent(config), "scaling-optimal"
    elif args.fixed_gait:
        agent = FixedGaitAgent(config, *args.fixed_gait)
        label = f"fixed-{args.fixed_gait[0]:g}-{args.fixed_gait[1]:g}"
    settings = TransferSettings(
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
        trust=args.trust,
    )
    run_transfer(settings, run_dir=args.run_dir, agent=agent, agent_label=label)
    return 0
