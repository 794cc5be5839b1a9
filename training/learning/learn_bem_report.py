"""Tables and figures of ``swimenv learn --backend bem`` (:mod:`training.learning.learn_bem`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from swimenv.envs.config import SwimmerConfig
from training.common.io import atomic_savefig
from training.common.tables import add_row, new_table, print_tables, styled
from training.transfer.search import best_gait

__all__ = [
    "learn_bem_table",
    "plot_gaits",
    "plot_seeds",
    "plot_traces",
    "print_learn_bem",
    "readme_rows",
    "seeds_readme_rows",
    "seeds_summary",
]


def learn_bem_table(summary: dict[str, Any]) -> Any:
    """Per policy and target: settled speed error, power gap to the BEM's best gait (and
    at equal speed), settled gait std, then the tracking segments and the verdict."""
    goals = summary["goals"]
    t = new_table(
        f"on the BEM ({summary['task']['resolution']} preset): goals |U/U_t-1| <= "
        f"{goals['speed_error']:.0%}, P/P_best-1 <= {goals['power_gap']:.0%}, steady gait",
        ("policy", "U_t [m/s]", "U/U_t-1", "P/P_best-1", "same-U gap", "f, A*",
         "std f, A*", "train [s]", "verdict"),
    )  # fmt: skip
    for name, p in summary["policies"].items():
        rows = p["per_target"]
        for i, r in enumerate(rows):
            std = r["settled_std"]
            last = i == len(rows) - 1
            add_row(
                t, name if i == 0 else "", f"{r['target']:.3f}", f"{r['speed_error']:+.2%}",
                f"{r['power_gap']:+.2%}", f"{r['power_gap_equal_speed']:+.2%}",
                f"{r['frequency']:.3f}, {r['amplitude']:.3f}",
                f"{std['frequency']:.1e}, {std['amplitude']:.1e}",
                f"{p['train_wall_time_s']:.0f}" if i == 0 else "",
                styled("[green]PASS[/green]" if p["passed"] else "[red]FAIL[/red]")
                if last else "",
            )  # fmt: skip
        for seg in (p.get("tracking") or {}).get("segments", []):
            gap = seg["power_gap"]
            add_row(
                t, "  tracking", f"{seg['target']:.3f}", f"{seg['speed_error']:+.2%}",
                f"{gap:+.2%}" if gap is not None else "-", "", "",
                f"{seg['settled_std']['frequency']:.1e}, {seg['settled_std']['amplitude']:.1e}",
                "", "",
            )  # fmt: skip
    return t


def print_learn_bem(summary: dict[str, Any]) -> None:
    """Print the table and the training-time line."""
    print_tables([learn_bem_table(summary)], 140)
    for name, p in summary["policies"].items():
        for line in p.get("failed", []):
            print(f"{name} fails {line}")
    total = summary["total_train_wall_time_s"]
    goal = summary["goals"]["train_wall_time_s"]
    print(f"training wall time {total:.0f} s (goal <= {goal:.0f} s): "
          f"{'within' if total <= goal else 'over'}")  # fmt: skip


def plot_traces(summary: dict[str, Any], path: Path) -> Path:
    """Speed/target and power per cycle on the BEM: one column per target, one line per
    policy (the BEM's best-gait power dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = summary["policies"]
    first = next(iter(policies.values()))["per_target"]
    fig, axes = plt.subplots(2, len(first), figsize=(4 * len(first), 6), squeeze=False)
    for j, row0 in enumerate(first):
        ax_u, ax_p = axes[0, j], axes[1, j]
        for i, (name, p) in enumerate(policies.items()):
            tr = p["per_target"][j]["traces"]
            n = np.arange(1, len(tr["speed"]) + 1)
            ax_u.plot(n, np.array(tr["speed"]) / row0["target"], f"C{i}-", label=name)
            ax_p.plot(n, 1e3 * np.array(tr["power"]), f"C{i}-", label=name)
        ax_u.axhline(1.0, color="k", lw=0.8)
        best = row0["bem_best"]
        if best:
            ax_p.axhline(1e3 * best["power"], color="k", ls="--", lw=0.8, label="BEM best gait")
        ax_u.set(title=f"U_t = {row0['target']:.3f} m/s", ylabel="U / U_t")
        ax_p.set(xlabel="cycle", ylabel="P [mW]")
        ax_u.legend(fontsize=7)
        ax_p.legend(fontsize=7)
    fig.suptitle("policies on the BEM (RL preset)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_gaits(summary: dict[str, Any], table: list[dict[str, Any]], path: Path) -> Path:
    """The gait map: A* against target speed of the BEM's best gait and of the law's
    optimum, with each policy's settled gait."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = next(iter(summary["policies"].values()))["per_target"]
    f_range = SwimmerConfig().frequency_range
    lo, hi = min(r["target"] for r in rows), max(r["target"] for r in rows)
    grid = np.linspace(0.9 * lo, 1.1 * hi, 40)
    fig, (ax_a, ax_f) = plt.subplots(1, 2, figsize=(10, 4))
    best = [best_gait(table, u, f_range) for u in grid] if table else []
    ok = [(u, b) for u, b in zip(grid, best, strict=False) if b]
    if ok:
        ax_a.plot([u for u, _ in ok], [b["amplitude"] for _, b in ok], "k-", label="BEM optimum")
        ax_f.plot([u for u, _ in ok], [b["frequency"] for _, b in ok], "k-", label="BEM optimum")
    law = [(r["target"], r["law_optimum"]) for r in rows if r.get("law_optimum")]
    if law:
        ax_a.plot([u for u, _ in law], [g["amplitude"] for _, g in law], "ks--", mfc="none",
                  label="law optimum")  # fmt: skip
        ax_f.plot([u for u, _ in law], [g["frequency"] for _, g in law], "ks--", mfc="none",
                  label="law optimum")  # fmt: skip
    for i, (name, p) in enumerate(summary["policies"].items()):
        u = [r["target"] for r in p["per_target"]]
        ax_a.plot(u, [r["amplitude"] for r in p["per_target"]], f"C{i}o", label=name)
        ax_f.plot(u, [r["frequency"] for r in p["per_target"]], f"C{i}o", label=name)
    ax_a.set(xlabel="target speed [m/s]", ylabel="A*", title="amplitude")
    ax_f.set(xlabel="target speed [m/s]", ylabel="f [Hz]", title="frequency")
    ax_a.legend(fontsize=7)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def readme_rows(summary: dict[str, Any]) -> list[str]:
    """The README's table rows (policy, target, settled speed error, power gap, gap at equal
    speed, settled gait std), one per policy and target, from ``learn.json``."""
    rows = []
    for name, p in summary["policies"].items():
        for r in p["per_target"]:
            std = r["settled_std"]
            rows.append(
                f"| {name} | {r['target']:.3f} | {100 * r['speed_error']:+.2f} % | "
                f"{100 * r['power_gap']:+.2f} % | {100 * r['power_gap_equal_speed']:+.2f} % | "
                f"{std['frequency']:.1e} / {std['amplitude']:.1e} |"
            )
    return rows


def seeds_summary(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Per policy over the runs ``summaries`` (``learn.json`` of one task, other seeds):
    per target the settled speed errors, power gaps and gait stds of each seed, their
    worst, per seed the verdict with the goals it failed, and ``per_seed`` (one line per
    seed: worst speed error and power gap, A* std at the top target, failed goals)."""
    seeds = [s.get("seed") for s in summaries]
    out: dict[str, Any] = {"seeds": seeds, "task": summaries[0]["task"], "policies": {}}
    for name in summaries[0]["policies"]:
        runs = [s["policies"][name] for s in summaries if name in s["policies"]]
        targets = [r["target"] for r in runs[0]["per_target"]]
        per_target = []
        for j, u_t in enumerate(targets):
            rows = [p["per_target"][j] for p in runs]
            per_target.append({
                "target": u_t,
                "speed_error": [r["speed_error"] for r in rows],
                "power_gap": [r["power_gap"] for r in rows],
                "settled_gait_std": [max(r["settled_std"].values()) for r in rows],
            })  # fmt: skip
        out["policies"][name] = {
            "per_target": per_target,
            "max_abs_speed_error": max(p["max_abs_speed_error"] for p in runs),
            "max_power_gap": max(p["max_power_gap"] for p in runs),
            "max_settled_gait_std": max(p["max_settled_gait_std"] for p in runs),
            "passed": [bool(p["passed"]) for p in runs],
            "failed": [p.get("failed", []) for p in runs],
            "train_wall_time_s": [p["train_wall_time_s"] for p in runs],
            "per_seed": [_seed_row(seed, p) for seed, p in zip(seeds, runs, strict=True)],
        }
    return out


def _seed_row(seed: Any, policy: dict[str, Any]) -> dict[str, Any]:
    """One seed's run of one policy in a line: its worst speed error and power gap, the
    settled std of A* at the top target (where the period-2 oscillation shows) and the
    names of the goals it failed."""
    top = max(policy["per_target"], key=lambda r: r["target"])
    return {
        "seed": seed,
        "max_abs_speed_error": policy["max_abs_speed_error"],
        "max_power_gap": policy["max_power_gap"],
        "top_target": top["target"],
        "top_target_amplitude_std": top["settled_std"]["amplitude"],
        "passed": bool(policy["passed"]),
        "failed_goals": [f.split(":", 1)[0] for f in policy.get("failed", [])],
    }


def seeds_readme_rows(seeds: dict[str, Any]) -> list[str]:
    """The README's seeds table rows (seed, policy, max |speed error|, max power gap,
    settled A* std at the top target, verdict), one per seed and policy, from
    ``seeds.json``; seed by seed, policies in their order."""
    rows = []
    for i, seed in enumerate(seeds["seeds"]):
        for name, pol in seeds["policies"].items():
            r = pol["per_seed"][i]
            verdict = "PASS" if r["passed"] else "FAIL: " + ", ".join(r["failed_goals"])
            rows.append(
                f"| {seed} | {name} | {100 * r['max_abs_speed_error']:.2f} % | "
                f"{100 * r['max_power_gap']:+.2f} % | {r['top_target_amplitude_std']:.1e} | "
                f"{verdict} |"
            )
    return rows


def plot_seeds(seeds: dict[str, Any], path: Path, goal: float = 0.01) -> Path:
    """Settled speed error per target and policy, one marker per seed, the goal band
    shaded: how much the result moves from seed to seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    names = list(seeds["policies"])
    for i, name in enumerate(names):
        for j, row in enumerate(seeds["policies"][name]["per_target"]):
            x = j + (i - (len(names) - 1) / 2) * 0.18
            err = 100 * np.asarray(row["speed_error"])
            ax.plot(np.full(err.size, x), err, f"C{i}o", mfc="none",
                    label=name if j == 0 else None)  # fmt: skip
    first = seeds["policies"][names[0]]["per_target"]
    ax.set_xticks(range(len(first)), [f"{r['target']:.3f}" for r in first])
    ax.axhspan(-100 * goal, 100 * goal, color="0.9", zorder=0, label="goal")
    ax.axhline(0.0, color="k", lw=0.6)
    task = seeds["task"]
    ax.set(xlabel="target speed U_t [m/s]", ylabel="settled U/U_t - 1 [%]",
           title=f"on the BEM, AR {task['aspect_ratio']:g}, Li {task['lighthill']:g}: "
           f"seeds {', '.join(str(s) for s in seeds['seeds'])}")  # fmt: skip
    ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
    return path
