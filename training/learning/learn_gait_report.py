"""Table and figure of ``swimenv learn --gait`` (:mod:`training.learning.learn_gait`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from training.common.io import atomic_savefig
from training.common.tables import add_row, new_table, print_tables
from training.learning.learn_gait_eval import COMPARISONS, family_gait

__all__ = ["learn_gait_table", "plot_strokes", "print_learn_gait"]

#: Phases at which the strokes are drawn (one cycle).
PHASES = np.linspace(0.0, 1.0, 401)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:+.1%}"


def _gait_text(g: dict[str, Any] | None) -> str:
    if g is None:
        return "-"
    shape = ", ".join(f"{v:.2f}" for v in g.get("shape", []))
    return f"{g['frequency']:.2f} Hz, {g['amplitude']:.3f}" + (f", {shape}" if shape else "")


def learn_gait_table(summary: dict[str, Any]) -> Any:
    """Per target: the learned gait and its speed error, the powers at equal speed of it,
    the best sinusoid and the family's optimum [mW], each difference with the BEM's
    resolution error on it (rl vs paper level), a finding marked (:func:`is_finding`)."""
    gait = summary["task"]["gait"]
    t = new_table(
        f"{gait} gaits on the BEM ({summary['task']['resolution']} preset), power [mW] at equal "
        "speed; (err) = rl vs paper level on that ratio; * = a finding (same sign on both levels, "
        "each beyond their gap)",
        (
            "U_t [m/s]",
            "learned f, A*, shape",
            "U/U_t-1",
            "P learned",
            "P sine",
            "P optimum",
            "learned vs sine",
            "learned vs opt",
            "opt vs sine",
        ),
    )
    for c in summary["comparisons"]:
        cells = []
        for key, _, _ in COMPARISONS:
            d = c["difference"].get(key)
            e = c["resolution_error"].get(key)
            mark = "*" if c["finding"].get(key) else ""
            cells.append("-" if d is None else f"{d:+.1%}{mark} ({_pct(e)})")
        p = c["power"]
        g = dict(c["learned"]["gait_at_target"])
        cruise = (c.get("strokes") or {}).get("learned", {}).get("rl") or {}
        if cruise.get("frequency"):  # the stroke's own f at U_t (its cruise)
            g["frequency"] = cruise["frequency"]
        add_row(
            t,
            f"{c['target']:.3f}",
            _gait_text(g) + ("" if cruise.get("f_in_box", True) else " (f out of box)"),
            f"{c['learned']['speed_error']:+.2%}",
            *(
                f"{1e3 * p[k]:.2f}" if p[k] is not None else "-"
                for k in ("learned", "sine", "optimum")
            ),
            *cells,
        )
    return t


def print_learn_gait(summary: dict[str, Any]) -> None:
    """Print :func:`learn_gait_table` (and the stages)."""
    print_tables([learn_gait_table(summary)], 160)


def plot_strokes(summary: dict[str, Any], path: str | Path) -> Path:
    """theta [deg] over one cycle's phase at each target: the learned strokes (the
    fine-tuned policy's, solid; the surrogate policy's, dashed) next to the best sinusoid
    on the BEM and the family's optimum; the legend gives each stroke's power at U_t on the
    BEM (the learned one's from its own cruise, as in the table)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gait = summary["task"]["gait"]
    comps = summary["comparisons"]
    fig, axes = plt.subplots(1, len(comps), figsize=(4.2 * len(comps), 3.6), squeeze=False)
    for i, (ax, c) in enumerate(zip(axes[0], comps, strict=True)):
        for name, style in (
            ("surrogate", dict(color="0.55", ls="--", lw=1.2)),
            ("bem-finetuned", dict(color="C0", lw=2.0)),
        ):
            pol = summary["policies"].get(name)
            if pol is None:
                continue
            g = family_gait(gait, pol["per_target"][i]["gait_at_target"])
            text = f"{name} A* {g.amplitude:.3f}" + "".join(f", {v:.2f}" for v in g.shape)
            if name == summary.get("learned") and c["power"]["learned"] is not None:
                text += f": {1e3 * c['power']['learned']:.1f} mW"
            ax.plot(PHASES, np.degrees(g.theta(PHASES / g.frequency)), **style, label=text)
        if c["sine"] is not None:
            s = family_gait("sine", {**c["sine"], "shape": []})
            ax.plot(
                PHASES,
                np.degrees(s.theta(PHASES / s.frequency)),
                color="k",
                lw=1.2,
                label=f"best sine {_gait_text({**c['sine'], 'shape': []})}: "
                f"{1e3 * c['sine']['power']:.1f} mW",
            )
        if c["optimum"] is not None:
            o = family_gait(gait, c["optimum"])
            ax.plot(
                PHASES,
                np.degrees(o.theta(PHASES / o.frequency)),
                color="C3",
                ls=":",
                lw=2.0,
                label=f"optimum {_gait_text(c['optimum'])}: {1e3 * c['optimum']['power']:.1f} mW",
            )
        ax.axhline(0.0, color="0.85", lw=0.8)
        ax.set_title(f"U_t = {c['target']:.3f} m/s")
        ax.set_xlabel("phase t f")
        if i == 0:
            ax.set_ylabel("pitch theta [deg]")
        ax.legend(fontsize=6.5, loc="lower left")
    fig.suptitle(
        f"{gait} strokes learned on the BEM ({summary['task']['resolution']} preset, "
        f"AR {summary['task']['aspect_ratio']:g}, Li {summary['task']['lighthill']:g})",
        fontsize=10,
    )
    fig.tight_layout()
    out = atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
    return out
