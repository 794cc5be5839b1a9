"""Tables and figure of ``swimenv transfer``: per target, per amplitude, the invariance check.

Powers are printed in mW (``transfer.json`` holds W); law errors are simulated (BEM) over
predicted (law), minus one, as in every report.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from swimenv.envs.task import SwimmerConfig
from training.assess.figures import AGENT_COLOURS, agent_colour
from training.common.io import atomic_savefig
from training.common.tables import add_row, new_table, print_tables
from training.transfer.search import interpolants
from training.transfer.study import law_cruise

__all__ = ["plot_transfer", "policy_name", "print_transfer", "transfer_figure"]


def print_transfer(summary: dict[str, Any]) -> None:
    """Print the per-target and the per-amplitude tables of a :func:`run_transfer` summary."""
    t = new_table(
        "Surrogate-trained policy on the BEM vs the BEM's own best gait",
        ("U_t [m/s]", "U/U_t-1", "policy f, A*", "P policy [mW]", "BEM best f, A*",
         "P BEM best [mW]", "gap", "gap same U", "law opt f, A*", "P law [mW]",
         "P_best/P_law-1", "law A* in BEM: P/P_best-1"),
    )  # fmt: skip
    for r in summary["targets"]:
        p, b, g = r["policy"], r["bem_best"], r["law_optimum"]
        add_row(
            t,
            f"{r['target']:.3f}",
            f"{p['speed_error']:+.2%}",
            f"{p['frequency']:.2f}, {p['amplitude']:.3f}"
            + (
                ""
                if p["steady_gait"]
                else " (A* {:.2f}-{:.2f})".format(*p["amplitude_range_settled"])
            ),
            f"{1e3 * p['power']:.2f}",
            f"{b['frequency']:.2f}, {b['amplitude']:.3f}" if b else "-",
            f"{1e3 * b['power']:.2f}" if b else "-",
            f"{r['power_gap']:+.1%}",
            f"{r['power_gap_equal_speed']:+.1%}",
            f"{g['frequency']:.2f}, {g['amplitude']:.3f}",
            f"{1e3 * g['power']:.2f}",
            f"{r['law_optimum_power_error']:+.1%}",
            "-" if r["law_amplitude_cost"] is None else f"{r['law_amplitude_cost']:+.1%}",
        )
    f = new_table(
        "Scaling law vs BEM per amplitude (cruise at fixed A*; errors = BEM/law - 1)",
        ("A*", "k BEM", "k law", "eta BEM", "eta law", "U err (same gait)",
         "P err (same gait)", "P err (same U)", "cycles", "|C_T,net|", "re-cruise dU, dP/U^3"),
    )  # fmt: skip
    for r in summary["fidelity"]:
        add_row(
            f,
            f"{r['amplitude']:.2f}",
            f"{r['k_bem']:.4f}",
            f"{r['k_law']:.4f}",
            f"{r['eta_bem']:.4f}",
            f"{r['eta_law']:.4f}",
            f"{r['law_speed_error']:+.1%}",
            f"{r['law_power_error_same_gait']:+.1%}",
            f"{r['law_power_error_same_speed']:+.1%}",
            f"{r['cycles']}{'' if r['converged'] else ' (not conv.)'}",
            f"{abs(r['C_T_net']):.1e}",
            "-"
            if r["resettle_speed_drift"] is None
            else f"{r['resettle_speed_drift']:+.2%}, {r['resettle_power_constant_drift']:+.2%}",
        )
    print_tables([t, f], 140)
    c = summary["invariance_check"]
    if c:
        print(
            f"invariance check at A* = {c['amplitude']:g}: f {c['frequencies'][0]:g} -> "
            f"{c['frequencies'][1]:g} Hz, speed ratio / frequency ratio - 1 = "
            f"{c['speed_ratio_error']:+.2e}, power ratio / frequency ratio^3 - 1 = "
            f"{c['power_ratio_error']:+.2e}"
        )


def policy_name(summary: dict[str, Any]) -> str:
    """A short name of the policy a transfer summary evaluated: its algorithm and run
    folder, or its label without the content hashes (``ppo/PitchingSwimmer-v0_3`` of
    ``.../runs/learn_bem/ppo/PitchingSwimmer-v0_3/model.zip:<hash>:<hash>``)."""
    policy = summary.get("policy") or {}
    if policy.get("run_dir"):  # its algorithm and run folder: ppo/PitchingSwimmer-v0_1
        return "/".join(Path(policy["run_dir"]).parts[-2:])
    label = str(policy.get("label") or "policy")
    path = label.split(":", 1)[0] if ":" in label else label
    parts = Path(path).parts
    if len(parts) > 1:  # a model file: its algorithm and run folder say which one
        parts = parts[:-1] if parts[-1].endswith(".zip") else parts
        return "/".join(parts[-2:])
    return label


def plot_transfer(
    summary: dict[str, Any], target: float, path: str | Path, policy: str | None = None
) -> Path:
    """Write :func:`transfer_figure` to ``path`` (PNG); returns the path."""
    path = Path(path)
    atomic_savefig(transfer_figure(summary, target, policy), path, dpi=110)
    return path


def transfer_figure(summary: dict[str, Any], target: float, policy: str | None = None) -> Any:
    """Cruise power vs A* at ``target`` for the law and the BEM, gaits marked; k(A*).

    Left: P(A*) = (P/U^3)(A*) U_t^3 of both models (solid where the frequency that holds the
    target is inside the bounds, dotted outside), the BEM grid points, the law optimum, the
    BEM best and the policy's settled gait on the BEM. Right: k(A*) of both. The title
    names the policy (``policy``, default :func:`policy_name`) and the BEM preset; the law
    and the BEM are drawn in the colours of the scaling-optimal agent and the BEM's best
    gait (:data:`training.assess.figures.AGENT_COLOURS`).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    task = summary["task"]
    config = SwimmerConfig(
        aspect_ratio=task["aspect_ratio"],
        lighthill=task["lighthill"],
        coefficients=task["coefficients"],
    )
    table = summary["fidelity"]
    row = min(summary["targets"], key=lambda r: abs(r["target"] - target))
    f_lo, f_hi = config.frequency_range
    amps = np.array([r["amplitude"] for r in table])
    grid = np.linspace(
        min(config.amplitude_range[0], amps.min()), max(config.amplitude_range[1], amps.max()), 201
    )
    law = [law_cruise(config, a) for a in grid]
    k_law = np.array([v["k"] for v in law])
    p_law = np.array([v["power_constant"] for v in law]) * target**3
    fk, fp = interpolants(table)
    fine = np.linspace(amps.min(), amps.max(), 201)
    k_bem, p_bem = fk(fine), fp(fine) * target**3
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax, ax2 = fig.subplots(1, 2)
    law_c, bem_c = agent_colour("scaling-optimal"), agent_colour("bem-best")

    def draw(x, k, p, color, name):
        ok = (k * target / config.chord >= f_lo) & (k * target / config.chord <= f_hi)
        ax.plot(x, np.where(ok, p, np.nan) * 1e3, color=color, label=f"{name} (f in bounds)")
        ax.plot(x, np.where(ok, np.nan, p) * 1e3, color=color, ls=":", lw=1)

    draw(grid, k_law, p_law, law_c, "scaling law")
    draw(fine, k_bem, p_bem, bem_c, "BEM (PCHIP)")
    ax.plot(amps, [r["power_constant_bem"] * target**3 * 1e3 for r in table], "o", color=bem_c)
    g, b, p = row["law_optimum"], row["bem_best"], row["policy"]
    ax.plot(g["amplitude"], g["power"] * 1e3, "*", ms=14, color=law_c, label="law optimum")
    if b:
        ax.plot(b["amplitude"], b["power"] * 1e3, "*", ms=14, color=bem_c, label="BEM best")
    ax.plot(
        p["amplitude"],
        p["power"] * 1e3,
        "D",
        color=agent_colour(policy) if policy in AGENT_COLOURS else "k",
        label=f"policy on BEM (U/U_t-1 {p['speed_error']:+.1%})",
    )
    ax.set_xlabel("A*")
    ax.set_ylabel("cruise power at U_t [mW]")
    ax.set_title(
        f"power to cruise at U_t = {target:.3f} m/s (AR {config.aspect_ratio:g}, "
        f"Li {config.lighthill:g})"
    )
    ax.legend(fontsize=8)
    ax2.plot(grid, k_law, color=law_c, label="k law")
    ax2.plot(fine, k_bem, color=bem_c, label="k BEM")
    ax2.plot(amps, [r["k_bem"] for r in table], "o", color=bem_c)
    ax2.set_xlabel("A*")
    ax2.set_ylabel("cruise reduced frequency k = f c / U")
    ax2.legend(fontsize=8)
    fig.suptitle(
        f"policy {policy or policy_name(summary)} on the BEM ({task.get('resolution', 'default')} "
        f"preset, {task.get('coefficients', 'numerical')} laws)",
        fontsize=10,
    )
    return fig
