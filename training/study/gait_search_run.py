"""``swimenv gait-search``: the BEM's optimum stroke of each gait family, and burst-and-coast.

    swimenv gait-search --out benchmarks/results/gait_search

(1) For each family (sine, shaped, fourier, intermittent) and each target speed of
``swimenv learn --backend bem`` (AR 2, Li 0.1 by default) a direct search
(:mod:`training.study.gait_search`: one 1 Hz cruise per stroke, f = U_t / U_1) finds the
stroke of least power at that speed on the ``rl`` preset; the best sinusoid first, from
which each family's search starts (its sine limit is in every family, so no family can end
above it). The optima and the best sinusoid are rerun at ``--fine-resolution`` (default the
``paper`` preset): a family's power difference from the best sinusoid counts only where it
is larger than its change between the two resolutions. ``search.json`` and
``strokes.png`` (theta(phase) of each optimum beside the best sinusoid).

(2) Burst-and-coast (:mod:`training.study.gait_burst`): ``burst_coast.json`` and
``burst_coast.png``. Every cruise is cached in ``points.json`` of the output folder: an
interrupted run resumes where it stopped.

Measured at AR 2, Li 0.1: on the ``rl`` preset the search finds the preset's time-step
error, not a better stroke (its 15 and 20 steps per cycle resolve a 5th harmonic by 3-4
steps): the optima of ``shaped`` and ``fourier`` are 18-86 % below the best sinusoid there
and 6-15 % above it at the ``paper`` preset. With ``--step-factor 4`` the shaped and
intermittent optima are the sinusoid and the fourier ones 4-14 % below it (paper: +9, +4,
-5 %): no difference beyond the resolution error.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver import validate
from solver.gait import FAMILIES, get_family
from training.common.cli import add_subcommand, float_arg, int_arg, output_dir_arg
from training.common.io import atomic_savefig, atomic_write_json, output_lock
from training.study.gait_search import (
    SCHEMA_VERSION,
    BemCruise,
    PointCache,
    frequency_invariance,
    search_target,
    target_power,
)

__all__ = ["default_targets", "register", "run_search"]

FINE_RESOLUTIONS = ("paper", "coarse", "none")
#: Power differences below this are the cruise tolerance's (|C_T,net| 1e-5: ~1e-4 in P at
#: equal speed) and the search's stopping tolerance (3e-4 in ln P), not a finding.
NOISE = 1e-3


def default_targets(aspect_ratio: float, lighthill: float, n: int = 3) -> list[float]:
    """The evaluation targets of ``swimenv learn --backend bem`` [m/s]: ``n`` speeds evenly
    over the env's target range at (AR, Li)."""
    from swimenv.envs.config import SwimmerConfig
    from swimenv.envs.task import SwimmerTask

    task = SwimmerTask(SwimmerConfig(aspect_ratio=aspect_ratio, lighthill=lighthill))
    return np.linspace(*task.target_range, n).tolist()


def _log(text: str) -> None:
    print(text, flush=True)


def run_search(
    out: str | Path,
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    families: tuple[str, ...] = tuple(FAMILIES),
    targets: list[float] | None = None,
    max_evals: int = 60,
    fine_resolution: str = "paper",
    tol: float = 1e-5,
    progress: bool = True,
    step_factor: int = 1,
) -> dict[str, Any]:
    """Search every family at every target, rerun the optima finer, write ``search.json``
    (rewritten after each family) and ``strokes.png`` under ``out``; returns the summary.
    ``step_factor`` > 1 searches on the ``rl`` pair with every level's steps per cycle
    multiplied (a resolved time step for strokes with fast harmonics; off the preset's
    validated path). ValueError for an unknown family or fine resolution, before any
    cruise."""
    fams = [get_family(f).name for f in families]
    step_factor = validate.integer("step_factor", step_factor, lo=1, hi=16)
    if fine_resolution not in FINE_RESOLUTIONS:
        raise ValueError(
            f"fine_resolution must be one of {FINE_RESOLUTIONS}, got {fine_resolution!r}"
        )
    from swimenv.envs.config import SwimmerConfig

    cfg = SwimmerConfig(aspect_ratio=aspect_ratio, lighthill=lighthill)
    f_box, a_box = cfg.frequency_range, cfg.amplitude_range
    targets = default_targets(aspect_ratio, lighthill) if targets is None else list(targets)
    out = Path(out)
    with output_lock(out, "gait-search"):
        cache = PointCache(out / "points.json")
        bem = BemCruise(
            aspect_ratio, lighthill, cfg.mass_ratio, cfg.chord, tol=tol, step_factor=step_factor
        )
        fine = None if fine_resolution == "none" else replace_resolution(bem, fine_resolution)
        log = _log if progress else None
        summary: dict[str, Any] = {
            "schema": SCHEMA_VERSION,
            "what": "power at equal speed of each gait family's optimum stroke on the BEM "
            "against the best sinusoid (self-propelled cruise, U ~ f at a fixed stroke)",
            "task": {
                "aspect_ratio": aspect_ratio,
                "lighthill": lighthill,
                "mass_ratio": cfg.mass_ratio,
                "chord": cfg.chord,
                "resolution": "rl",
                "step_factor": step_factor,
                "fine_resolution": fine_resolution,
                "frequency_range": list(f_box),
                "amplitude_range": list(a_box),
                "tol": tol,
                "max_evals": max_evals,
            },
            "targets": targets,
            "invariance": _invariance(bem, cache),
            "families": {},
        }
        t0 = time.perf_counter()
        order = ["sine", *[f for f in fams if f != "sine"]]
        sine_rows: list[dict[str, Any]] = []
        for fam in order:
            rows = []
            for i, u_t in enumerate(targets):
                start = None
                if fam != "sine":
                    start = (sine_rows[i]["amplitude"], *get_family(fam).sine_shape)
                row = search_target(
                    bem, fam, u_t, f_box, a_box, start, max_evals, cache, bem.key, log
                )
                rows.append(row)
            if fam == "sine":
                sine_rows = rows
            for row, s in zip(rows, sine_rows, strict=True):
                _compare(row, s, bem, fine, cache, f_box)
            if fam in fams:
                summary["families"][fam] = {
                    "param_names": list(get_family(fam).param_names),
                    "targets": rows,
                }
            summary["wall_time_s"] = time.perf_counter() - t0
            summary["bem_cruises"] = len(cache.points)
            # the cruises' own wall time, summed (a resumed run's wall time is only its own)
            summary["bem_seconds"] = sum(r.get("seconds", 0.0) for r in cache.points.values())
            atomic_write_json(out / "search.json", summary)
        plot_strokes(summary, out / "strokes.png")
    return summary


def replace_resolution(bem: BemCruise, resolution: str) -> BemCruise:
    """``bem`` at another resolution (the same problem and tolerance)."""
    from dataclasses import replace

    return replace(bem, resolution=resolution, step_factor=1)


def _invariance(bem: BemCruise, cache: PointCache) -> dict[str, Any]:
    """U ~ f and P ~ f^3 checked on one sinusoid (A* 0.4) at 1 and 1.7 Hz on ``bem`` (not
    a power of 2, by which the run would scale exactly in binary)."""

    def at(f: float) -> dict[str, Any]:
        key = bem.key("sine", 0.4, ()) + f"@{f}"
        rec = cache.get(lambda fam, a, s: bem.cruise(fam, a, s, f), "sine", 0.4, (), key)
        return {
            "frequency": f,
            "speed": rec["unit_speed"],
            "power": rec["unit_power"],
            "cycles": rec["cycles"],
        }

    return {"gait": {"family": "sine", "amplitude": 0.4}, **frequency_invariance(at)}


def _compare(
    row: dict[str, Any],
    sine: dict[str, Any],
    bem: BemCruise,
    fine: BemCruise | None,
    cache: PointCache,
    f_box: tuple[float, float],
) -> None:
    """Fill the row's power_vs_sine and, at the fine resolution, its rerun and verdict (a
    row within :data:`NOISE` of the sinusoid is no finding and is not rerun)."""
    row.update(fine=None, resolution_error=None, survives=None)
    if not (row.get("feasible") and sine.get("feasible")):
        row["power_vs_sine"] = None
        return
    row["power_vs_sine"] = row["power"] / sine["power"] - 1.0
    if abs(row["power_vs_sine"]) <= NOISE:
        row["survives"] = False
        if row is not sine:  # the best sinusoid itself keeps its rerun (the reference)
            return
    if fine is None:
        return
    u_t = row["target"]
    got = []
    for r in (row, sine):
        rec = cache.get(
            fine,
            r["family"],
            r["amplitude"],
            r["shape"],
            fine.key(r["family"], r["amplitude"], r["shape"]),
        )
        got.append((rec, target_power(rec, u_t, (0.0, math.inf))))
    (rec, tp), (_, tps) = got
    if tp["power"] is None or tps["power"] is None:
        row["fine"] = {"error": rec.get("error") or "the sinusoid's rerun failed"}
        return
    f = tp["frequency"]
    vs = tp["power"] / tps["power"] - 1.0
    row["fine"] = {
        "frequency": f,
        "unit_speed": rec["unit_speed"],
        "unit_power": rec["unit_power"],
        "power": tp["power"],
        "power_vs_sine": vs,
        "f_in_box": bool(f_box[0] <= f <= f_box[1]),
    }
    err = abs(row["power_vs_sine"] - vs)
    row["resolution_error"] = err
    if row is sine:
        return
    d = row["power_vs_sine"]
    # a finding only if both resolutions agree on its sign and both exceed their gap (and
    # the cruise tolerance's and the search's own noise)
    big = min(abs(d), abs(vs)) > max(err, NOISE)
    row["survives"] = bool(big and np.sign(d) == np.sign(vs))


def plot_strokes(summary: dict[str, Any], path: str | Path) -> Path:
    """theta(phase) of each family's optimum at each target beside the best sinusoid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fams = [f for f in summary["families"] if f != "sine"] or ["sine"]
    sine = summary["families"].get("sine", {"targets": []})["targets"]
    fig, axes = plt.subplots(1, len(fams), figsize=(4.6 * len(fams), 3.6), squeeze=False)
    task = summary["task"]
    fig.suptitle(
        f"least-power strokes at AR {task['aspect_ratio']:g}, Li {task['lighthill']:g}"
        f" on rl, steps x{task.get('step_factor', 1)}; P: power vs the best sinusoid",
        fontsize=9,
    )
    phase = np.linspace(0.0, 1.0, 401)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, fam in zip(axes[0], fams, strict=True):
        for i, row in enumerate(summary["families"][fam]["targets"]):
            c = colors[i % len(colors)]
            if row.get("feasible"):
                g = get_family(fam).gait(1.0, row["amplitude"], *row["shape"])
                d = row.get("power_vs_sine")
                lab = f"U {row['target']:.3f}: f {row['frequency']:.2f}" + (
                    "" if d is None else f", P {100 * d:+.1f} %"
                )
                fv = (row.get("fine") or {}).get("power_vs_sine")
                if fv is not None:  # the same comparison at the finer resolution
                    lab += f" ({summary['task']['fine_resolution']} {100 * fv:+.1f} %)"
                ax.plot(phase, np.degrees(g.theta(phase)), color=c, label=lab)
            if i < len(sine) and sine[i].get("feasible") and fam != "sine":
                gs = get_family("sine").gait(1.0, sine[i]["amplitude"])
                ax.plot(phase, np.degrees(gs.theta(phase)), color=c, ls="--", lw=0.9)
        ax.set(title=f"{fam} (dashed: best sinusoid)", xlabel="phase f t", ylabel="theta [deg]")
        ax.axhline(0.0, color="0.7", lw=0.5)
        ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
    return Path(path)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``swimenv gait-search``."""
    p = add_subcommand(
        subparsers, "gait-search", "the BEM's optimum stroke per gait family", __doc__
    )
    p.add_argument(
        "--out",
        type=lambda t: Path(output_dir_arg(t)),
        default=Path("benchmarks/results/gait_search"),
        help="output folder",
    )
    p.add_argument("--aspect-ratio", type=float_arg(0.5, 10.0), default=2.0)
    p.add_argument("--lighthill", type=float_arg(0.0, 1.0, lo_open=True), default=0.1)
    p.add_argument("--families", nargs="+", choices=tuple(FAMILIES), default=list(FAMILIES))
    p.add_argument(
        "--max-evals",
        type=int_arg(2, 1000),
        default=60,
        help="distinct BEM cruises per family and target",
    )
    p.add_argument(
        "--fine-resolution",
        choices=FINE_RESOLUTIONS,
        default="paper",
        help="reruns the optima at this resolution (none: skip)",
    )
    p.add_argument(
        "--tol",
        type=float_arg(0.0, 1e-2, lo_open=True),
        default=1e-5,
        help="cruise tolerance on |C_T,net|",
    )
    p.add_argument(
        "--step-factor",
        type=int_arg(1, 16),
        default=1,
        help="search with the rl levels' steps per cycle multiplied by this",
    )
    p.add_argument("--skip-search", action="store_true", help="burst-and-coast only")
    p.add_argument("--skip-burst", action="store_true", help="the family search only")
    p.add_argument(
        "--burst-lighthills",
        type=float_arg(0.0, 1.0, lo_open=True),
        nargs="+",
        default=[0.05, 0.1, 0.2, 0.4],
    )
    p.add_argument(
        "--duties",
        type=float_arg(0.0, 1.0, lo_open=True),
        nargs="+",
        default=[0.25, 0.5, 0.75, 1.0],
    )
    p.add_argument("--burst-amplitude", type=float_arg(0.2, 0.6), default=0.4)
    p.add_argument(
        "--burst-step-factor",
        type=int_arg(1, 16),
        default=1,
        help="the burst table with the rl levels' steps multiplied by this",
    )
    p.add_argument(
        "--burst-check-factor",
        type=int_arg(2, 16),
        default=4,
        help="its time-step check: steps multiplied by this again",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    if not args.skip_search:
        s = run_search(
            args.out,
            args.aspect_ratio,
            args.lighthill,
            tuple(args.families),
            None,
            args.max_evals,
            args.fine_resolution,
            args.tol,
            not args.quiet,
            args.step_factor,
        )
        for fam, d in s["families"].items():
            for r in d["targets"]:
                print(
                    f"{fam:12s} U_t {r['target']:.4f}  P/P_sine-1 {r.get('power_vs_sine')}  "
                    f"resolution error {r.get('resolution_error')}  survives {r.get('survives')}"
                )
    if not args.skip_burst:
        from training.study.gait_burst import run_burst_coast

        run_burst_coast(
            args.out,
            args.aspect_ratio,
            tuple(args.burst_lighthills),
            tuple(args.duties),
            args.burst_amplitude,
            args.tol,
            not args.quiet,
            args.burst_check_factor,
            base_factor=args.burst_step_factor,
        )
    return 0
