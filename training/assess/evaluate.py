"""Evaluate agents against the scaling-law optimum: settled speed error and power gap.

Every agent (learned or baseline, anything with SB3's ``predict(obs)``) swims one episode
per target speed from the same seeded start, in an env made with the given env keywords
(so ``backend="bem"`` works the same way once the env accepts it). Per target the settled
speed (mean over the last ``settle`` cycles) is compared with the target, and the settled
power with that of :class:`agents.ScalingOptimalAgent` in the same env; along each agent's
own trajectory the simulated speed and power are reported next to the scaling-law cruise
prediction for the gait it chose (the check of the laws themselves under the BEM). The
tracking variant (``target_changes`` switches per episode) reports the tracking error and
the energy of each agent on the same target schedules. Plots (:mod:`training.assess.figures`):
learning curve, speed and power traces, and the settled gaits on the (f, A*) map over
scaling-law power contours. Tables give powers in mW; ``evaluation.json`` is in SI units
(m/s, W, J, m), as its ``units`` entry says. A learned agent is named by its algorithm
(``ppo``; ``ppo-2``, ... for more runs of one algorithm), its run folder is in ``runs``.

    swimenv evaluate runs/ppo/PitchingSwimmer-v0_1 --env-kwargs coefficients:experimental
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from rich.markup import escape

import swimenv
from agents import FixedGaitAgent, RandomAgent, ScalingOptimalAgent, load_agent
from training.assess.figures import plot_gait_map, plot_learning_curve, plot_traces
from training.common.cli import add_subcommand
from training.common.episode import TRACE_KEYS, Episode, EpisodeBars
from training.common.episode import run_episode as _run_episode
from training.common.io import atomic_savez, atomic_write_json, jsonable, prepare_output_dir
from training.common.metrics import (
    REFERENCE,
    law_error,
    power_gap,
    power_gap_equal_speed,
    speed_error,
)
from training.common.tables import add_row, new_table, print_tables, styled
from training.learning.run_folder import read_config
from training.learning.train import parse_key_values

__all__ = [
    "REFERENCE",
    "TRACE_KEYS",
    "UNITS",
    "Evaluation",
    "evaluate_targets",
    "evaluate_tracking",
    "plot_gait_map",
    "plot_learning_curve",
    "plot_traces",
    "print_report",
    "register",
    "report_tables",
    "run_episode",
    "run_evaluation",
]

#: Units of the numbers in ``evaluation.json``.
UNITS = {"speed": "m/s", "power": "W", "frequency": "Hz", "energy": "J", "distance": "m"}


def run_episode(
    env: gym.Env, agent: Any, seed: int, cycles: int | None = None, on_cycle=None
) -> dict:
    """One episode of ``agent`` from ``env.reset(seed=seed)``: per-cycle arrays of the info
    keys in :data:`TRACE_KEYS` plus ``reward`` (and ``failure`` when the episode ended on
    one); stops at the episode end or ``cycles``; ``on_cycle(info)`` runs after each cycle
    (see :func:`training.common.episode.run_episode`)."""
    return _as_dict(_run_episode(env, agent, seed, cycles, on_cycle=on_cycle))


def _as_dict(ep: Episode) -> dict:
    out: dict[str, Any] = {**ep.traces, "reward": ep.rewards}
    if ep.failure is not None:
        out["failure"] = ep.failure
    return out


@dataclass
class Evaluation:
    """Results of :func:`evaluate_targets` (``summary`` is JSON-ready; ``traces`` are arrays
    per agent, one dict per target)."""

    env_kwargs: dict[str, Any]
    targets: list[float]
    settle: int
    summary: dict[str, Any]
    traces: dict[str, list[dict]] = field(repr=False)
    optimal_gaits: list[dict[str, Any]] = field(default_factory=list)


def _with_reference(agents: Mapping[str, Any], env: gym.Env) -> dict[str, Any]:
    out = dict(agents)
    if REFERENCE not in out:
        out = {**out, REFERENCE: ScalingOptimalAgent(env)}
    return out


def evaluate_targets(
    agents: Mapping[str, Any],
    env_kwargs: dict[str, Any] | None = None,
    targets: list[float] | None = None,
    n_targets: int = 5,
    cycles: int = 200,
    settle: int = 50,
    seed: int = 0,
    progress: bool = False,
) -> Evaluation:
    """Run every agent on each target speed; per target the settled speed error and power
    gap against :class:`ScalingOptimalAgent` (added as ``"scaling-optimal"`` if absent).
    ``progress`` shows a bar over the episodes and one over the current episode's cycles.

    ``targets`` [m/s] default to ``n_targets`` evenly spaced over the env's default target
    range. Per agent and target: settled speed U (mean of the last ``settle`` cycles),
    ``speed_error`` U/U_t - 1, settled power P and ``power_gap`` P/P_ref - 1, the gap at
    equal speed (P/P_ref (U_ref/U)^3 - 1, since P ~ U^3 at fixed efficiency), the settled
    gait, and the scaling-law prediction for that gait (``law_speed_error`` U/U_law - 1,
    ``law_power_error`` P/P_law - 1: simulated over predicted, see
    :mod:`training.common.metrics`). Means over the targets are in ``summary[agent]``.
    """
    kwargs = dict(env_kwargs or {})
    kwargs.pop("target_speed", None)
    kwargs.pop("target_speed_range", None)
    kwargs.pop("target_changes", None)
    probe = gym.make(swimenv.ENV_ID, **kwargs)
    if targets is None:
        lo, hi = probe.unwrapped.task.target_range
        targets = np.linspace(lo, hi, n_targets).tolist()
    agents = _with_reference(agents, probe)
    reference = agents[REFERENCE]
    settle = max(1, min(settle, cycles))
    traces: dict[str, list[dict]] = {name: [] for name in agents}
    rows: dict[str, list[dict]] = {name: [] for name in agents}
    gaits = []
    bars = EpisodeBars(len(targets) * len(agents), "evaluate (targets)", progress)
    for j, target in enumerate(targets):
        env = gym.make(swimenv.ENV_ID, target_speed=float(target), **kwargs)
        if isinstance(reference, ScalingOptimalAgent):
            g = reference.gait(target)
            gaits.append({**g.__dict__, "St": float(g.St)})
        settled = {}
        for name, agent in agents.items():
            tr = _as_dict(bars.run(env, agent, seed + j, cycles, f"{name} U_t={target:.3g} m/s"))
            traces[name].append(tr)
            last = slice(-settle, None)
            settled[name] = {
                k: float(np.mean(tr[k][last]))
                for k in ("speed", "power", "frequency", "amplitude")
                + ("predicted_speed", "predicted_power")
            }
            settled[name]["return"] = float(np.sum(tr["reward"]))
            settled[name]["failure"] = tr.get("failure")
        ref = settled[REFERENCE]
        for name, s in settled.items():
            rows[name].append(
                {
                    "target": float(target),
                    "speed": s["speed"],
                    "speed_error": speed_error(s["speed"], target),
                    "power": s["power"],
                    "reference_power": ref["power"],
                    "power_gap": power_gap(s["power"], ref["power"]),
                    "power_gap_equal_speed": power_gap_equal_speed(
                        s["power"], ref["power"], s["speed"], ref["speed"]
                    ),
                    "frequency": s["frequency"],
                    "amplitude": s["amplitude"],
                    "law_speed": s["predicted_speed"],
                    "law_power": s["predicted_power"],
                    "law_speed_error": law_error(s["speed"], s["predicted_speed"]),
                    "law_power_error": law_error(s["power"], s["predicted_power"]),
                    "return": s["return"],
                    "failure": s["failure"],
                }
            )
        env.close()
    bars.close()
    summary = {}
    for name, per in rows.items():
        summary[name] = {
            "per_target": per,
            "mean_abs_speed_error": float(np.mean([abs(r["speed_error"]) for r in per])),
            "max_abs_speed_error": float(np.max([abs(r["speed_error"]) for r in per])),
            "mean_power_gap": float(np.mean([r["power_gap"] for r in per])),
            "mean_abs_power_gap": float(np.mean([abs(r["power_gap"]) for r in per])),
            "mean_power_gap_equal_speed": float(np.mean([r["power_gap_equal_speed"] for r in per])),
            "mean_abs_law_speed_error": float(np.mean([abs(r["law_speed_error"]) for r in per])),
            "mean_abs_law_power_error": float(np.mean([abs(r["law_power_error"]) for r in per])),
        }
    clean = {k: v for k, v in kwargs.items() if isinstance(v, str | int | float | bool | list)}
    return Evaluation(clean, [float(t) for t in targets], settle, summary, traces, gaits)


def evaluate_tracking(
    agents: Mapping[str, Any],
    env_kwargs: dict[str, Any] | None = None,
    target_changes: int = 3,
    episodes: int = 5,
    cycles: int = 200,
    seed: int = 1000,
    progress: bool = False,
) -> dict[str, Any]:
    """Tracking variant: the target changes ``target_changes`` times per episode (env keyword
    ``target_changes``); every agent swims the same seeded schedules.

    Per agent: mean tracking error |U/U_t - 1| over all cycles, the energy E = sum P/f [J],
    the distance sum U/f [m], the cost of transport E/distance, and the ratios to
    ``"scaling-optimal"`` (added if absent), plus the law check along the trajectory.
    ``progress`` shows a bar over the episodes and one over the current episode's cycles.
    """
    kwargs = dict(env_kwargs or {})
    for key in ("target_speed", "target_changes"):
        kwargs.pop(key, None)
    env = gym.make(swimenv.ENV_ID, target_changes=int(target_changes), **kwargs)
    agents = _with_reference(agents, env)
    out: dict[str, Any] = {"target_changes": int(target_changes), "episodes": int(episodes)}
    per_agent: dict[str, dict[str, Any]] = {}
    bars = EpisodeBars(episodes * len(agents), "evaluate (tracking)", progress)
    for name, agent in agents.items():
        err, energy, dist, law_u, law_p = [], [], [], [], []
        for ep in range(episodes):
            tr = _as_dict(bars.run(env, agent, seed + ep, cycles, f"{name} episode {ep + 1}"))
            err.append(np.mean(np.abs(speed_error(tr["speed"], tr["target_speed"]))))
            energy.append(np.sum(tr["power"] / tr["frequency"]))
            dist.append(np.sum(tr["speed"] / tr["frequency"]))
            law_u.append(np.mean(np.abs(law_error(tr["speed"], tr["predicted_speed"]))))
            law_p.append(np.mean(np.abs(law_error(tr["power"], tr["predicted_power"]))))
        per_agent[name] = {
            "tracking_error": float(np.mean(err)),
            "energy_J": float(np.mean(energy)),
            "distance_m": float(np.mean(dist)),
            "cost_of_transport_J_per_m": float(np.sum(energy) / np.sum(dist)),
            "mean_abs_law_speed_error": float(np.mean(law_u)),
            "mean_abs_law_power_error": float(np.mean(law_p)),
        }
    bars.close()
    env.close()
    ref = per_agent[REFERENCE]
    for stats in per_agent.values():
        stats["tracking_error_ratio"] = stats["tracking_error"] / ref["tracking_error"]
        stats["energy_ratio"] = stats["energy_J"] / ref["energy_J"]
        stats["cost_of_transport_ratio"] = (
            stats["cost_of_transport_J_per_m"] / ref["cost_of_transport_J_per_m"]
        )
    out["agents"] = per_agent
    return out


# ---------------------------------------------------------------------------- reporting
def report_tables(evaluation: Evaluation, tracking: dict[str, Any] | None = None, title=None):
    """The rich tables of an evaluation: per target (and the tracking table); powers in mW."""
    table = new_table(
        title
        or f"agents vs scaling-law optimum ({evaluation.env_kwargs}); settled = last "
        f"{evaluation.settle} cycles; law = scaling-law cruise of the chosen gait",
        ("agent", "U_t [m/s]", "U/U_t-1", "P [mW]", "P_opt [mW]", "P/P_opt-1",
         "same-U gap", "f [Hz]", "A*", "U/U_law-1", "P/P_law-1"),
    )  # fmt: skip
    tables = [table]
    for name, s in evaluation.summary.items():
        for r in s["per_target"]:
            add_row(
                table,
                name,
                f"{r['target']:.4f}",
                f"{r['speed_error']:+.2%}",
                f"{1e3 * r['power']:.3f}",
                f"{1e3 * r['reference_power']:.3f}",
                f"{r['power_gap']:+.2%}",
                f"{r['power_gap_equal_speed']:+.2%}",
                f"{r['frequency']:.3f}",
                f"{r['amplitude']:.3f}",
                f"{r['law_speed_error']:+.2%}",
                f"{r['law_power_error']:+.2%}",
            )
        add_row(
            table,
            styled(f"[b]{escape(name)} mean[/b]"),
            "",
            f"|{s['mean_abs_speed_error']:.2%}|",
            "",
            "",
            f"{s['mean_power_gap']:+.2%}",
            f"{s['mean_power_gap_equal_speed']:+.2%}",
            "",
            "",
            f"|{s['mean_abs_law_speed_error']:.2%}|",
            f"|{s['mean_abs_law_power_error']:.2%}|",
            end_section=True,
        )
    if tracking:
        t = new_table(
            f"tracking: {tracking['target_changes']} target changes per episode, "
            f"{tracking['episodes']} episodes (same schedules for every agent)",
            ("agent", "mean |U/U_t-1|", "vs baseline", "energy [J]", "vs baseline",
             "CoT [J/m]", "vs baseline"),
        )  # fmt: skip
        tables.append(t)
        for name, s in tracking["agents"].items():
            add_row(
                t,
                name,
                f"{s['tracking_error']:.2%}",
                f"x{s['tracking_error_ratio']:.3f}",
                f"{s['energy_J']:.4f}",
                f"x{s['energy_ratio']:.3f}",
                f"{s['cost_of_transport_J_per_m']:.5f}",
                f"x{s['cost_of_transport_ratio']:.3f}",
            )
    return tables


def print_report(evaluation: Evaluation, tracking: dict[str, Any] | None = None, title=None):
    """Print the per-target comparison (and the tracking table) with rich."""
    print_tables(report_tables(evaluation, tracking, title), 140)


def run_evaluation(
    agents: Mapping[str, Any],
    env_kwargs: dict[str, Any] | None = None,
    out_dir: str | Path = "evaluation",
    run_dir: str | Path | None = None,
    targets: list[float] | None = None,
    n_targets: int = 5,
    cycles: int = 200,
    settle: int = 50,
    tracking_changes: int = 3,
    tracking_episodes: int = 5,
    seed: int = 0,
    show: bool = True,
    agent_runs: Mapping[str, str | Path] | None = None,
    overwrite: bool = True,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Targets and tracking evaluation, table, ``evaluation.json`` and the PNGs in
    ``out_dir`` (learning curve when ``run_dir`` is given); returns the JSON dict, whose
    ``out_dir`` is the folder written. ``tracking_changes=0`` skips the tracking variant;
    ``agent_runs`` (agent name -> run folder or model file) is recorded as ``runs``.

    The folder is checked before any episode (:func:`training.common.io.prepare_output_dir`):
    ``overwrite`` False keeps an existing non-empty ``out_dir`` and writes to the first free
    ``<out_dir>_2``, ``<out_dir>_3``, ... instead. ``progress`` (default: ``show``) shows
    bars over the episodes and the cycles."""
    requested = Path(out_dir)
    out = prepare_output_dir(requested, overwrite=overwrite)
    if show and out != requested:
        print(f"{requested} holds earlier results (kept): writing to {out} (--overwrite replaces)")
    progress = show if progress is None else progress
    ev = evaluate_targets(
        agents, env_kwargs, targets, n_targets, cycles, settle, seed, progress=progress
    )
    tracking = None
    if tracking_changes > 0:
        tracking = evaluate_tracking(
            agents, env_kwargs, tracking_changes, tracking_episodes, cycles, seed + 1000,
            progress=progress,
        )  # fmt: skip
    if show:
        print_report(ev, tracking)
    figures = {
        "traces": str(plot_traces(ev, out / "traces.png")),
        "gait_map": str(plot_gait_map(ev, out / "gait_map.png")),
    }
    if run_dir is not None:
        curve = plot_learning_curve(run_dir, out / "learning_curve.png")
        if curve is not None:
            figures["learning_curve"] = str(curve)
    result = {
        "units": UNITS,
        "env_kwargs": ev.env_kwargs,
        "targets": ev.targets,
        "settle_cycles": ev.settle,
        "cycles": cycles,
        "reference": REFERENCE,
        "optimal_gaits": ev.optimal_gaits,
        "agents": ev.summary,
        "tracking": tracking,
        "figures": figures,
        "run_dir": None if run_dir is None else str(run_dir),
        "runs": {name: str(p) for name, p in (agent_runs or {}).items()},
        "out_dir": str(out),
    }
    result = jsonable(result)
    atomic_write_json(out / "evaluation.json", result)
    atomic_savez(
        out / "traces.npz",
        **{
            f"{name}__{j}__{key}": tr[key]
            for name, trs in ev.traces.items()
            for j, tr in enumerate(trs)
            for key in TRACE_KEYS
        },
    )
    if show:
        print(
            f"wrote {out}/: evaluation.json, traces.npz, {', '.join(map(_name, figures.values()))}"
        )
    return result


def register(subparsers) -> None:
    """Add the ``evaluate`` subcommand to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "evaluate",
        "run learned/baseline agents on target speeds vs the scaling-law optimum", __doc__,
    )  # fmt: skip
    p.add_argument(
        "runs",
        nargs="*",
        help="run folders or model zips (pickles: loaded with a warning, see --trust)",
    )
    p.add_argument(
        "--trust",
        action="store_true",
        help="the runs' pickles are yours: load them without the warning",
    )
    p.add_argument("--env-kwargs", nargs="+", metavar="KEY:VALUE",
                   help="env keywords (default: the first run's; e.g. backend:bem)")  # fmt: skip
    p.add_argument("--targets", nargs="+", type=float, default=None, help="target speeds [m/s]")
    p.add_argument("--n-targets", type=int, default=5, help="targets over the default range")
    p.add_argument("--cycles", type=int, default=200, help="cycles per episode")
    p.add_argument("--settle", type=int, default=50, help="cycles averaged as 'settled'")
    p.add_argument("--tracking-changes", type=int, default=3, help="0: skip tracking")
    p.add_argument("--tracking-episodes", type=int, default=5, help="episodes of tracking")
    p.add_argument("--fixed-gait", nargs=2, type=float, metavar=("F", "A"), default=None,
                   help="add a fixed-gait agent (f [Hz], A*)")  # fmt: skip
    p.add_argument("--random", action="store_true", help="add the random agent")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument(
        "--out",
        default="evaluation",
        help="output folder; one that holds results is kept and the next free "
        "numbered one (evaluation_2, ...) is written instead, unless --overwrite",
    )
    p.add_argument("--overwrite", action="store_true",
                   help="write into --out even if it holds an earlier evaluation")  # fmt: skip
    p.set_defaults(func=_main)


def _main(args) -> int:
    env_kwargs: dict[str, Any] = {}
    agents: dict[str, Any] = {}
    runs: dict[str, str] = {}
    for i, run in enumerate(args.runs):
        folder = Path(run) if Path(run).is_dir() else Path(run).parent
        if i == 0 and (folder / "config.yml").is_file():
            env_kwargs = dict(read_config(folder)["hyperparams"].get("env_kwargs") or {})
        agent = load_agent(run, trusted=args.trust)
        name = _unique(agent.name, agents)  # the algorithm: ppo, ppo-2, ...
        agents[name], runs[name] = agent, str(run)
    env_kwargs.update(parse_key_values(args.env_kwargs))
    probe = gym.make(swimenv.ENV_ID, **env_kwargs)
    if args.fixed_gait:
        agents["fixed"] = FixedGaitAgent(probe, *args.fixed_gait)
    if args.random:
        agents["random"] = RandomAgent(probe, seed=args.seed)
    run_evaluation(
        agents,
        env_kwargs,
        out_dir=args.out,
        run_dir=args.runs[0] if args.runs and Path(args.runs[0]).is_dir() else None,
        targets=args.targets,
        n_targets=args.n_targets,
        cycles=args.cycles,
        settle=args.settle,
        tracking_changes=args.tracking_changes,
        tracking_episodes=args.tracking_episodes,
        seed=args.seed,
        agent_runs=runs,
        overwrite=args.overwrite,
    )
    return 0


def _name(path: str) -> str:
    return Path(path).name


def _unique(name: str, taken: Mapping[str, Any]) -> str:
    if name not in taken and name != REFERENCE:
        return name
    n = 2
    while f"{name}-{n}" in taken:
        n += 1
    return f"{name}-{n}"
