"""Figures of ``swimenv evaluate``: learning curve, speed and power traces, gait map; and
the one colour table of the agents (:data:`AGENT_COLOURS`, :func:`agent_colour`) that every
figure of the project draws an agent with.

Every figure is drawn on a plain matplotlib ``Figure`` (no pyplot state) and written
atomically (:func:`training.common.io.atomic_savefig`).
"""

from __future__ import annotations

import re
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from training.common.io import atomic_savefig
from training.common.metrics import REFERENCE

if TYPE_CHECKING:
    from training.assess.evaluate import Evaluation
from solver.laws.cruise import cruise_reduced_frequency
from solver.laws.scaling import power_coefficient
from swimenv.envs.task import SwimmerConfig

__all__ = [
    "AGENT_COLOURS",
    "agent_colour",
    "plot_gait_map",
    "plot_learning_curve",
    "plot_traces",
    "traces_figure",
]

#: One colour per agent (or policy) name, the same in every figure: the scaling law's
#: optimum and the law's own curves orange, the BEM's best gait red, learned policies by
#: algorithm (``ppo``) or by what they were trained on (``numerical``, ``bem-finetuned``).
AGENT_COLOURS: dict[str, str] = {
    REFERENCE: "tab:orange",
    "bem-best": "tab:red",
    "ppo": "tab:blue",
    "numerical": "tab:blue",
    "experimental": "tab:cyan",
    "bem+memory": "tab:olive",
    "bem-finetuned": "tab:purple",
    "sac": "tab:pink",
    "td3": "tab:brown",
    "a2c": "darkblue",
    "fixed": "tab:green",
    "random": "tab:gray",
}
#: Colours of names outside the table (``ppo-2``, ...), none of them in the table; a name
#: always gets the same one (by a checksum of the name, not by its order in a figure).
_OTHER_COLOURS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02",
                  "#a6761d", "#17becf")  # fmt: skip


def agent_colour(name: str) -> str:
    """The colour of agent ``name`` in every figure: :data:`AGENT_COLOURS`, or for a name
    outside it (a second run ``ppo-2``, a ``fixed-1.5-0.4`` label) a fixed one of
    ``_OTHER_COLOURS`` chosen by the name, so that it too is the same in every figure."""
    if name in AGENT_COLOURS:
        return AGENT_COLOURS[name]
    base = re.sub(r"-[0-9.-]+$", "", name)  # "fixed-1.5-0.4" is the fixed agent
    if base in AGENT_COLOURS and not re.fullmatch(r"[a-z0-9]+-\d+", name):
        return AGENT_COLOURS[base]
    return _OTHER_COLOURS[zlib.crc32(name.encode()) % len(_OTHER_COLOURS)]


def _figure(size, layout: str | None = None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=100, layout=layout)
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
    atomic_savefig(fig, path)
    return path


def plot_traces(evaluation: Evaluation, path: str | Path) -> Path:
    """Write :func:`traces_figure` to ``path``; returns the path."""
    path = Path(path)
    atomic_savefig(traces_figure(evaluation), path)
    return path


def traces_figure(evaluation: Evaluation) -> Any:
    """Speed and power traces per target: solid, each agent's simulated cycle means (in its
    :func:`agent_colour`); dotted, the scaling law's prediction for the gait it chose;
    dashed black, the target speed and the optimal power. The axes hold every curve (none
    is cut off); the legend sits below the panels, clear of the title."""
    from matplotlib.lines import Line2D

    n = len(evaluation.targets)
    fig = _figure((max(3.2 * n + 1.8, 6.0), 6.8), layout="constrained")
    axes = fig.subplots(2, n, squeeze=False)
    for j, target in enumerate(evaluation.targets):
        ax_u, ax_p = axes[0, j], axes[1, j]
        u_max, p_max = 1.6 * target, 0.0
        for name, trs in evaluation.traces.items():
            tr = trs[j]
            c = agent_colour(name)
            cyc = np.arange(1, tr["speed"].size + 1)
            ax_u.plot(cyc, tr["speed"], color=c, lw=1, label=name)
            ax_u.plot(cyc, tr["predicted_speed"], ":", color=c, lw=1)
            ax_p.plot(cyc, 1e3 * tr["power"], color=c, lw=1)
            ax_p.plot(cyc, 1e3 * tr["predicted_power"], ":", color=c, lw=1)
            u_max = max(u_max, _finite_max(tr["speed"], tr["predicted_speed"]))
            p_max = max(p_max, 1e3 * _finite_max(tr["power"], tr["predicted_power"]))
        ax_u.axhline(target, color="k", ls="--", lw=0.7)
        if evaluation.optimal_gaits:
            p_opt = 1e3 * evaluation.optimal_gaits[j]["power"]
            ax_p.axhline(p_opt, color="k", ls="--", lw=0.7)
            p_max = max(p_max, 3.0 * p_opt)
        ax_u.set_title(f"U_t = {target:.3f} m/s", fontsize=9)
        ax_p.set_xlabel("cycle")
        ax_u.set_ylim(0.0, 1.05 * u_max)
        if p_max > 0:
            ax_p.set_ylim(0.0, 1.05 * p_max)
    axes[0, 0].set_ylabel("U [m/s]")
    axes[1, 0].set_ylabel("P [mW]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [
        Line2D([], [], color="0.4", ls=":", lw=1),
        Line2D([], [], color="k", ls="--", lw=0.7),
    ]
    labels += ["scaling law, same gait (dotted)", "target U / optimal P (dashed)"]
    # below the panels: beside them, the legend of a narrow figure (one or two targets)
    # reached over the suptitle
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3), fontsize=7)
    fig.suptitle(
        f"speed and power per target (settled = last {evaluation.settle} cycles)\n"
        f"{_laws(evaluation.env_kwargs)}",
        fontsize=10,
    )
    return fig


def _finite_max(*arrays) -> float:
    vals = np.concatenate([np.ravel(a) for a in arrays])
    vals = vals[np.isfinite(vals)]
    return float(vals.max()) if vals.size else 0.0


def _laws(env_kwargs) -> str:
    return (
        f"{env_kwargs.get('coefficients', 'numerical')} laws, "
        f"{env_kwargs.get('backend', 'surrogate')} backend"
    )


def plot_gait_map(evaluation: Evaluation, path: str | Path, n: int = 81) -> Path:
    """Settled gaits of every agent on the (f, A*) plane over the scaling-law cruise power
    (filled log contours), with iso-speed lines through the targets and the optimum
    (``solver.laws.cruise.optimal_gait``) marked per target."""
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
        ax.plot(g["frequency"], g["amplitude"], "*", ms=14, mfc="none", mec=agent_colour(REFERENCE),
                label="scaling-law optimum" if j == 0 else None)  # fmt: skip
    markers = "osD^vP"
    for i, (name, s) in enumerate(evaluation.summary.items()):
        if name == REFERENCE:
            continue
        fr = [r["frequency"] for r in s["per_target"]]
        am = [r["amplitude"] for r in s["per_target"]]
        ax.plot(fr, am, markers[i % len(markers)], ms=6, mfc="none", mec=agent_colour(name),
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
    atomic_savefig(fig, path)
    return path
