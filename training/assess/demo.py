"""``swimenv demo``: one episode with the scaling-optimal gait and with a fixed gait.

Prints a table (speed, power, efficiency, simulated vs scaling-law prediction; powers in
mW) and writes a PNG of the speed and power traces and ``demo.json`` (SI units: m/s, W).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import swimenv  # noqa: F401  (registers the env id)
from agents import FixedGaitAgent, ScalingOptimalAgent
from swimenv.envs.config import AMPLITUDE_MAX, AR_RANGE, FREQUENCY_MAX, LIGHTHILL_MAX, SPEED_MAX
from training.assess.figures import agent_colour
from training.common import episode as _episode
from training.common.cli import (
    MAX_CYCLES,
    add_subcommand,
    float_arg,
    int_arg,
    output_dir_arg,
    seed_arg,
)
from training.common.io import atomic_savefig, atomic_write_json, output_lock
from training.common.metrics import speed_error
from training.common.tables import add_row, new_table, print_tables

__all__ = ["EpisodeTrace", "register", "run_demo", "run_episode"]


@dataclass
class EpisodeTrace:
    """Per-cycle info of one episode, as arrays keyed like the env's info."""

    name: str
    info: dict[str, np.ndarray]
    total_reward: float

    def settled(self, key: str, last: int = 10) -> float:
        """Mean of ``key`` over the last ``last`` cycles."""
        return float(np.mean(self.info[key][-last:]))


def run_episode(env: gym.Env, agent: Any, name: str, seed: int, cycles: int) -> EpisodeTrace:
    """Run ``agent`` for ``cycles`` steps (or until the episode ends) from ``reset(seed)``;
    every float-valued info key is recorded (by :func:`training.common.episode.run_episode`).
    """
    ep = _episode.run_episode(env, agent, seed, cycles, keys=None)
    return EpisodeTrace(name, ep.traces, ep.total_reward)


def run_demo(
    out_dir: str | Path = "swimenv_demo",
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    target_speed: float | None = None,
    fixed_gait: tuple[float, float] = (1.5, 0.4),
    cycles: int = 100,
    seed: int = 0,
    coefficients: str = "numerical",
) -> dict[str, Any]:
    """Run the demo episodes, print the table, write ``traces.png`` and ``demo.json``.

    Per agent ``demo.json`` holds the settled (last 10 cycles) gait, speed ``speed``
    [m/s], power ``power`` [W] and efficiency with the scaling-law prediction for the same
    gait (``law_speed``, ``law_power``, ``law_efficiency``), the speed error U/U_t - 1 and
    the return. The episodes run ``cycles`` cycles (the env's 200-cycle limit is raised
    to it). The output folder is checked and locked (:func:`output_lock`) before any
    episode runs: a path that cannot take the files is a one-line error at once.
    """
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 1 <= cycles <= MAX_CYCLES:
        raise ValueError(f"cycles must be an integer in [1, {MAX_CYCLES}], got {cycles!r}")
    with output_lock(out_dir, "swimenv demo") as out:
        return _demo(out, aspect_ratio, lighthill, target_speed, fixed_gait, cycles, seed,
                     coefficients)  # fmt: skip


def _demo(out: Path, aspect_ratio, lighthill, target_speed, fixed_gait, cycles, seed,
          coefficients) -> dict[str, Any]:  # fmt: skip
    kwargs: dict[str, Any] = dict(
        aspect_ratio=aspect_ratio, lighthill=lighthill, coefficients=coefficients, initial_speed=0.0
    )
    probe = gym.make(swimenv.ENV_ID, **kwargs)
    if target_speed is None:
        lo, hi = probe.unwrapped.task.target_range
        target_speed = 0.5 * (lo + hi)
    kwargs["target_speed"] = target_speed
    env = gym.make(swimenv.ENV_ID, max_episode_steps=cycles, **kwargs)
    optimal = ScalingOptimalAgent(env)
    gait = optimal.gait(target_speed)
    agents = {"scaling-optimal": optimal, "fixed": FixedGaitAgent(env, *fixed_gait)}
    traces = [run_episode(env, agent, name, seed, cycles) for name, agent in agents.items()]
    ran = min(tr.info["speed"].size for tr in traces)  # the cycles the episodes really ran

    table = new_table(
        f"swimenv demo: AR={aspect_ratio}, Li={lighthill}, target {target_speed:.4g} m/s, "
        f"{ran} cycles from rest (settled = mean of last 10)",
        ("agent", "f [Hz]", "A*", "U [m/s]", "U law [m/s]", "P [mW]", "P law [mW]", "eta",
         "eta law", "U/U_target - 1", "return"),
    )  # fmt: skip
    summary = []
    for tr in traces:
        row = {
            "agent": tr.name,
            "frequency": tr.settled("frequency"),
            "amplitude": tr.settled("amplitude"),
            "speed": tr.settled("speed"),
            "law_speed": tr.settled("predicted_speed"),
            "power": tr.settled("power"),
            "law_power": tr.settled("predicted_power"),
            "efficiency": tr.settled("efficiency"),
            "law_efficiency": tr.settled("predicted_efficiency"),
            "speed_error": speed_error(tr.settled("speed"), target_speed),
            "return": tr.total_reward,
        }
        summary.append(row)
        add_row(
            table,
            tr.name,
            f"{row['frequency']:.3f}",
            f"{row['amplitude']:.3f}",
            f"{row['speed']:.4f}",
            f"{row['law_speed']:.4f}",
            f"{1e3 * row['power']:.3f}",
            f"{1e3 * row['law_power']:.3f}",
            f"{row['efficiency']:.4f}",
            f"{row['law_efficiency']:.4f}",
            f"{row['speed_error']:+.2%}",
            f"{row['return']:.1f}",
        )
    print_tables([table], 130)
    print(f"scaling-law optimum: {gait}")

    png = _plot(traces, target_speed, out / "traces.png")
    result = {
        "units": {"speed": "m/s", "power": "W", "frequency": "Hz"},
        "target_speed": target_speed,
        "cycles": ran,
        "optimal_gait": gait.__dict__,
        "episodes": summary,
    }
    atomic_write_json(out / "demo.json", result)
    print(f"wrote {png} and {out / 'demo.json'}")
    return result


def _plot(traces: list[EpisodeTrace], target: float, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 4), dpi=100)
    FigureCanvasAgg(fig)
    ax_u, ax_p = fig.subplots(1, 2)
    for tr in traces:
        n = np.arange(1, tr.info["speed"].size + 1)
        (line,) = ax_u.plot(n, tr.info["speed"], color=agent_colour(tr.name), label=tr.name)
        ax_u.plot(n, tr.info["predicted_speed"], ":", color=line.get_color())
        ax_p.plot(n, 1e3 * tr.info["power"], color=line.get_color())
        ax_p.plot(n, 1e3 * tr.info["predicted_power"], ":", color=line.get_color())
    ax_u.axhline(target, color="k", lw=0.8, ls="--", label="target")
    ax_u.set(xlabel="cycle", ylabel="cycle-mean speed U [m/s]", title="speed (dotted: law)")
    ax_p.set(xlabel="cycle", ylabel="cycle-mean power P [mW]", title="power (dotted: law)")
    ax_u.legend(fontsize=7)
    fig.tight_layout()
    atomic_savefig(fig, path)
    return path


def register(subparsers) -> None:
    """Add the ``demo`` subcommand to the ``swimenv`` CLI."""
    demo = add_subcommand(
        subparsers, "demo", "episode with the scaling-optimal gait and a fixed gait: table and PNG",
        __doc__,
    )  # fmt: skip
    demo.add_argument("--out", type=output_dir_arg, default="swimenv_demo", help="output folder")
    demo.add_argument("--aspect-ratio", type=float_arg(*AR_RANGE), default=2.0,
                      help=f"AR = span/chord, {AR_RANGE[0]:g} to {AR_RANGE[1]:g}")  # fmt: skip
    demo.add_argument("--lighthill", type=float_arg(0, LIGHTHILL_MAX, lo_open=True), default=0.1,
                      help="Lighthill number Li")  # fmt: skip
    demo.add_argument("--target-speed", type=float_arg(0, SPEED_MAX, lo_open=True), default=None,
                      help="m/s (default: mid-range)")  # fmt: skip
    demo.add_argument("--fixed-frequency", type=float_arg(0, FREQUENCY_MAX, lo_open=True),
                      default=1.5, help="fixed gait f [Hz]")  # fmt: skip
    demo.add_argument("--fixed-amplitude", type=float_arg(0, AMPLITUDE_MAX, lo_open=True),
                      default=0.4, help="fixed gait A*")  # fmt: skip
    demo.add_argument("--cycles", type=int_arg(1, MAX_CYCLES), default=100,
                      help="pitching cycles per episode")  # fmt: skip
    demo.add_argument("--seed", type=seed_arg, default=0, help="seed of the episodes")
    demo.add_argument(
        "--coefficients", default="numerical", help="scaling-law set: numerical, experimental, path"
    )
    demo.set_defaults(func=_main)


def _main(args) -> int:
    run_demo(
        out_dir=args.out,
        aspect_ratio=args.aspect_ratio,
        lighthill=args.lighthill,
        target_speed=args.target_speed,
        fixed_gait=(args.fixed_frequency, args.fixed_amplitude),
        cycles=args.cycles,
        seed=args.seed,
        coefficients=args.coefficients,
    )
    return 0
