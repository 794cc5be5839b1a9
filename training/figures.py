"""Evaluate agents against the scaling-law optimum: settled speed error and power gap.

Every agent (learned or baseline, anything with SB3's ``predict(obs)``) swims one episode
per target speed from the same seeded start, in an env made with the given env keywords
(so ``backend="bem"`` works the same way once the env accepts it). Per target the settled
speed (mean over the last ``settle`` cycles) is compared with the target, and the settled
power with that of :class:`agents.ScalingOptimalAgent` in the same env; along each agent's
own trajectory the simulated speed and power are reported next to the scaling-law cruise
prediction for the gait it chose (the check of the laws themselves under the BEM). The
tracking variant (``target_changes`` switches per episode) reports the tracking error and
the energy of each agent on the same target schedules. Plots: learning curve, speed and
power traces, and the settled gaits on the (f, A*) map over scaling-law power contours.

    swimenv evaluate runs/ppo/PitchingSwimmer-v0_1 --env-kwargs coefficients:experimental
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import swimenv
from agents import ScalingOptimalAgent

__all__ = [
    "REFERENCE",
    "Evaluation",
    "evaluate_targets",
    "evaluate_tracking",
    "plot_gait_map",
    "plot_learning_curve",
    "plot_traces",
    "print_report",
    "register",
    "run_episode",
    "run_evaluation",
]

#: Name of the reference agent every evaluation includes.
REFERENCE = "scaling-optimal"
TRACE_KEYS = ("speed", "target_speed", "power", "frequency", "amplitude", "predicted_speed",
              "predicted_power")  # fmt: skip


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def run_episode(env: gym.Env, agent: Any, seed: int, cycles: int | None = None) -> dict:
    """One episode of ``agent`` from ``env.reset(seed=seed)``: per-cycle arrays of the info
    keys in :data:`TRACE_KEYS` plus ``reward``; stops at the episode end or ``cycles``."""
    obs, _ = env.reset(seed=seed)
    rows: dict[str, list[float]] = {k: [] for k in (*TRACE_KEYS, "reward")}
    n = 0
    while cycles is None or n < cycles:
        action, _ = agent.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        for k in TRACE_KEYS:
            rows[k].append(float(info[k]))
        rows["reward"].append(float(reward))
        n += 1
        if terminated or truncated:
            if "failure" in info:
                rows["failure"] = info["failure"]  # type: ignore[assignment]
            break
    return {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in rows.items()}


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
) -> Evaluation:
    """Run every agent on each target speed; per target the settled speed error and power
    gap against :class:`ScalingOptimalAgent` (added as ``"scaling-optimal"`` if absent).

    ``targets`` [m/s] default to ``n_targets`` evenly spaced over the env's default target
    range. Per agent and target: settled speed U (mean of the last ``settle`` cycles),
    ``speed_error`` U/U_t - 1, settled power P and ``power_gap`` P/P_ref - 1, the gap at
    equal speed (P/P_ref (U_ref/U)^3 - 1, since P ~ U^3 at fixed efficiency), the settled
    gait, and the scaling-law prediction for that gait (``law_speed_error`` U/U_law - 1,
    ``law_power_error`` P/P_law - 1). Means over the targets are in ``summary[agent]``.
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
    for j, target in enumerate(targets):
        env = gym.make(swimenv.ENV_ID, target_speed=float(target), **kwargs)
        if isinstance(reference, ScalingOptimalAgent):
            g = reference.gait(target)
            gaits.append({**g.__dict__, "St": float(g.St)})
        settled = {}
        for name, agent in agents.items():
            tr = run_episode(env, agent, seed + j, cycles)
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
                    "speed_error": s["speed"] / target - 1.0,
                    "power": s["power"],
                    "reference_power": ref["power"],
                    "power_gap": s["power"] / ref["power"] - 1.0,
                    "power_gap_equal_speed": s["power"]
                    / ref["power"]
                    * (ref["speed"] / s["speed"]) ** 3
                    - 1.0,
                    "frequency": s["frequency"],
                    "amplitude": s["amplitude"],
                    "law_speed": s["predicted_speed"],
                    "law_power": s["predicted_power"],
                    "law_speed_error": s["speed"] / s["predicted_speed"] - 1.0,
                    "law_power_error": s["power"] / s["predicted_power"] - 1.0,
                    "return": s["return"],
                    "failure": s["failure"],
                }
            )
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
) -> dict[str, Any]:
    """Tracking variant: the target changes ``target_changes`` times per episode (env keyword
    ``target_changes``); every agent swims the same seeded schedules.

    Per agent: mean tracking error |U/U_t - 1| over all cycles, the energy E = sum P/f [J],
    the distance sum U/f [m], the cost of transport E/distance, and the ratios to
    ``"scaling-optimal"`` (added if absent), plus the law check along the trajectory.
    """
    kwargs = dict(env_kwargs or {})
    for key in ("target_speed", "target_changes"):
        kwargs.pop(key, None)
    env = gym.make(swimenv.ENV_ID, target_changes=int(target_changes), **kwargs)
    agents = _with_reference(agents, env)
    out: dict[str, Any] = {"target_changes": int(target_changes), "episodes": int(episodes)}
    per_agent: dict[str, dict[str, Any]] = {}
    for name, agent in agents.items():
        err, energy, dist, law_u, law_p = [], [], [], [], []
        for ep in range(episodes):
            tr = run_episode(env, agent, seed + ep, cycles)
            err.append(np.mean(np.abs(tr["speed"] / tr["target_speed"] - 1.0)))
            energy.append(np.sum(tr["power"] / tr["frequency"]))
            dist.append(np.sum(tr["speed"] / tr["frequency"]))
            law_u.append(np.mean(np.abs(tr["speed"] / tr["predicted_speed"] - 1.0)))
            law_p.append(np.mean(np.abs(tr["power"] / tr["predicted_power"] - 1.0)))
        per_agent[name] = {
            "tracking_error": float(np.mean(err)),
            "energy_J": float(np.mean(energy)),
            "distance_m": float(np.mean(dist)),
            "cost_of_transport_J_per_m": float(np.sum(energy) / np.sum(dist)),
            "mean_abs_law_speed_error": float(np.mean(law_u)),
            "mean_abs_law_power_error": float(np.mean(law_p)),
        }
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
def print_report(evaluation: Evaluation, tracking: dict[str, Any] | None = None, title=None):
    """Print the per-target comparison (and the tracking table) with rich."""
    from rich.console import Console
    from rich.table import Table

    console = Console(width=max(Console().width, 140))
    table = Table(
        title=title
        or f"agents vs scaling-law optimum ({evaluation.env_kwargs}); settled = last "
        f"{evaluation.settle} cycles; law = scaling-law cruise of the chosen gait"
    )
    for col in ("agent", "U_t [m/s]", "U/U_t-1", "P [mW]", "P_opt [mW]", "P/P_opt-1",
                "same-U gap", "f [Hz]", "A*", "U/U_law-1", "P/P_law-1"):  # fmt: skip
        table.add_column(col, justify="right")
    for name, s in evaluation.summary.items():
        for r in s["per_target"]:
            table.add_row(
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
        table.add_row(
            f"[b]{name} mean[/b]",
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
    console.print(table)
    if tracking:
        t = Table(
            title=f"tracking: {tracking['target_changes']} target changes per episode, "
            f"{tracking['episodes']} episodes (same schedules for every agent)"
        )
        for col in ("agent", "mean |U/U_t-1|", "vs baseline", "energy [J]", "vs baseline",
                    "CoT [J/m]", "vs baseline"):  # fmt: skip
            t.add_column(col, justify="right")
        for name, s in tracking["agents"].items():
            t.add_row(
                name,
                f"{s['tracking_error']:.2%}",
                f"x{s['tracking_error_ratio']:.3f}",
                f"{s['energy_J']:.4f}",
                f"x{s['energy_ratio']:.3f}",
                f"{s['cost_of_transport_J_per_m']:.5f}",
                f"x{s['cost_of_transport_ratio']:.3f}",
            )
        console.print(t)


def _figure(size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=100)
    FigureCanvasAgg(fig)
    return fig


def plot_learning_curve(run_dir: str | Path, path: str | Path) -> Path | None:
    """Learning curve of a run: training episode returns (``monitor.csv``, rolling mean)
    and the EvalCallback's deterministic returns (``evaluations.npz``); None if neither."""
    run_dir, path = Path(run_dir), Path(path)
    fig = _figure((6, 4))
    ax = fig.subplots()
    drawn = False
    mon = run_dir / "monitor.csv"
    if mon.is_file() and len(mon.read_text().splitlines()) > 2:
        data = np.genfromtxt(mon, delimiter=",", skip_header=2)
        data = np.atleast_2d(data)
        if data.size and data.shape[1] >= 2 and len(data) > 0:
            rewards, lengths = data[:, 0], data[:, 1]
            steps = np.cumsum(lengths)
            w = max(1, len(rewards) // 50)
            smooth = np.convolve(rewards, np.ones(w) / w, mode="valid")
            ax.plot(steps[w - 1 :], smooth, label=f"training episodes (mean of {w})")
            drawn = True
    ev = run_dir / "evaluations.npz"
    if ev.is_file():
        data = np.load(ev)
        mean, std = data["results"].mean(axis=1), data["results"].std(axis=1)
        ax.errorbar(data["timesteps"], mean, yerr=std, fmt="o-", ms=3, label="eval (deterministic)")
        drawn = True
    if not drawn:
        return None
    ax.set(xlabel="env steps (cycles)", ylabel="episode return", title=f"learning: {run_dir.name}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    return path


def plot_traces(evaluation: Evaluation, path: str | Path) -> Path:
    """Speed and power traces per target (solid: simulated; dotted: scaling law for the
    chosen gait; dashed black: target and optimal power)."""
    path = Path(path)
    n = len(evaluation.targets)
    fig = _figure((3.2 * n, 6))
    axes = fig.subplots(2, n, squeeze=False)
    colors = {}
    for j, target in enumerate(evaluation.targets):
        ax_u, ax_p = axes[0, j], axes[1, j]
        for i, (name, trs) in enumerate(evaluation.traces.items()):
            tr = trs[j]
            c = colors.setdefault(name, f"C{i}")
            cyc = np.arange(1, tr["speed"].size + 1)
            ax_u.plot(cyc, tr["speed"], color=c, lw=1, label=name)
            ax_u.plot(cyc, tr["predicted_speed"], ":", color=c, lw=1)
            ax_p.plot(cyc, 1e3 * tr["power"], color=c, lw=1)
            ax_p.plot(cyc, 1e3 * tr["predicted_power"], ":", color=c, lw=1)
        ax_u.axhline(target, color="k", ls="--", lw=0.7)
        if evaluation.optimal_gaits:
            ax_p.axhline(1e3 * evaluation.optimal_gaits[j]["power"], color="k", ls="--", lw=0.7)
        ax_u.set_title(f"U_t = {target:.3f} m/s", fontsize=9)
        ax_p.set_xlabel("cycle")
        ax_u.set_ylim(0.0, 1.6 * target)
        if evaluation.optimal_gaits:
            ax_p.set_ylim(0.0, 3.0e3 * evaluation.optimal_gaits[j]["power"])
    axes[0, 0].set_ylabel("U [m/s]")
    axes[1, 0].set_ylabel("P [mW]")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    return path


def plot_gait_map(evaluation: Evaluation, path: str | Path, n: int = 81) -> Path:
    """Settled gaits of every agent on the (f, A*) plane over the scaling-law cruise power
    (filled log contours), with iso-speed lines through the targets and the optimum
    (``solver.cruise.optimal_gait``) marked per target."""
    from solver.cruise import cruise_reduced_frequency
    from solver.scaling import power_coefficient
    from swimenv.envs.task import SwimmerConfig

    path = Path(path)
    kw = {
        k: v
        for k, v in evaluation.env_kwargs.items()
        if k in SwimmerConfig.__dataclass_fields__ and k != "backend"
    }
    cfg = SwimmerConfig(**kw)
    (f_lo, f_hi), (a_lo, a_hi) = cfg.frequency_range, cfg.amplitude_range
    f = np.linspace(f_lo, f_hi, n)
    a = np.linspace(a_lo, a_hi, n)
    k = np.asarray(cruise_reduced_frequency(cfg.aspect_ratio, a, cfg.lighthill, cfg.coeffs))
    cp = np.asarray(power_coefficient(k, k * a, cfg.aspect_ratio, cfg.coeffs))
    F, A = np.meshgrid(f, a)
    U = F * cfg.chord / k[:, None]
    s_p = cfg.aspect_ratio * cfg.chord**2
    P = cfg.density * s_p * (F * A * cfg.chord) ** 2 * U * cp[:, None]
    fig = _figure((7, 5))
    ax = fig.subplots()
    cs = ax.contourf(F, A, np.log10(1e3 * P), levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="log10 cruise power P [mW] (scaling law)")
    ax.contour(F, A, U, levels=sorted(evaluation.targets), colors="w", linestyles="--",
               linewidths=0.8)  # fmt: skip
    for j, g in enumerate(evaluation.optimal_gaits):
        ax.plot(g["frequency"], g["amplitude"], "*", ms=14, mfc="none", mec="r",
                label="scaling-law optimum" if j == 0 else None)  # fmt: skip
    markers = "osD^vP"
    for i, (name, s) in enumerate(evaluation.summary.items()):
        if name == REFERENCE:
            continue
        fr = [r["frequency"] for r in s["per_target"]]
        am = [r["amplitude"] for r in s["per_target"]]
        ax.plot(fr, am, markers[i % len(markers)], ms=6, mfc="none", mec=f"C{i + 1}",
                mew=1.5, label=f"{name} (settled)")  # fmt: skip
    ax.set(
        xlabel="frequency f [Hz]",
        ylabel="amplitude A*",
        title=f"gaits over law power (dashed: cruise at the targets), {cfg.coeffs.name}",
        xlim=(f_lo - 0.02 * (f_hi - f_lo), f_hi + 0.02 * (f_hi - f_lo)),
        ylim=(a_lo - 0.02 * (a_hi - a_lo), a_hi + 0.02 * (a_hi - a_lo)),
    )
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    return path


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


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
) -> dict[str, Any]:
    """Targets and tracking evaluation, table, ``evaluation.json`` and the PNGs in
    ``out_dir`` (learning curve when ``run_dir`` is given); returns the JSON dict.
    ``tracking_changes=0`` skips the tracking variant."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ev = evaluate_targets(agents, env_kwargs, targets, n_targets, cycles, settle, seed)
    tracking = None
    if tracking_changes > 0:
        tracking = evaluate_tracking(
            agents, env_kwargs, tracking_changes, tracking_episodes, cycles, seed + 1000
        )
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
    }
    result = _jsonable(result)
    _atomic_write(out / "evaluation.json", json.dumps(result, indent=2))
    np.savez_compressed(
        out / "traces.npz",
        **{
            f"{name}__{j}__{key}": tr[key]
            for name, trs in ev.traces.items()
            for j, tr in enumerate(trs)
            for key in TRACE_KEYS
        },
    )
    if show:
        print(f"wrote {out / 'evaluation.json'} and {', '.join(figures.values())}")
    return result


def register(subparsers) -> None:
    """Add the ``evaluate`` subcommand to the ``swimenv`` CLI."""
    p = subparsers.add_parser(
        "evaluate",
        help="run learned/baseline agents on target speeds vs the scaling-law optimum",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("runs", nargs="*", help="run folders or model zips (trusted files only)")
    p.add_argument("--env-kwargs", nargs="+", metavar="KEY:VALUE",
                   help="env keywords (default: the first run's; e.g. backend:bem)")  # fmt: skip
    p.add_argument("--targets", nargs="+", type=float, default=None, help="target speeds [m/s]")
    p.add_argument("--n-targets", type=int, default=5)
    p.add_argument("--cycles", type=int, default=200)
    p.add_argument("--settle", type=int, default=50, help="cycles averaged as 'settled'")
    p.add_argument("--tracking-changes", type=int, default=3, help="0: skip tracking")
    p.add_argument("--tracking-episodes", type=int, default=5)
    p.add_argument("--fixed-gait", nargs=2, type=float, metavar=("F", "A"), default=None)
    p.add_argument("--random", action="store_true", help="add the random agent")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="evaluation", help="output folder")
    p.set_defaults(func=_main)


def _main(args) -> int:
    from agents import FixedGaitAgent, RandomAgent, load_agent
    from training.train import parse_key_values

    env_kwargs: dict[str, Any] = {}
    agents: dict[str, Any] = {}
    for i, run in enumerate(args.runs):
        folder = Path(run) if Path(run).is_dir() else Path(run).parent
        cfg_file = folder / "config.yml"
        if i == 0 and cfg_file.is_file():
            cfg = yaml.safe_load(cfg_file.read_text())
            env_kwargs = dict(cfg["hyperparams"].get("env_kwargs") or {})
        name = Path(run).name if Path(run).is_dir() else Path(run).stem
        agents[name] = load_agent(run)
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
    )
    return 0
