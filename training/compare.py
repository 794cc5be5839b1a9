"""Surrogate vs BEM on the same gaits: how good are the scaling laws as a simulator?

    swimenv compare --out runs/compare --aspect-ratio 2 --lighthill 0.1

1. A grid of gaits (f, A*): the BEM swims each to cruise (|C_T,net| <= tol); the scaling-law
   cruise speed and power are predicted with every coefficient set available (NUMERICAL,
   EXPERIMENTAL and, once fitted, our own ``bem`` refit); the table gives the laws'
   errors as everywhere in the reports: simulated (BEM) over predicted (law), minus one.
2. RL-like sequences with gait changes: both backends start from the same speed and play
   the same gaits cycle by cycle; the table gives the RMS of BEM/surrogate - 1 over the
   sequence, i.e. how well the surrogate's cycle-averaged dynamics track the BEM's.
3. The compute-speed ratio: wall seconds per cycle of each backend, measured in this run.

Prints tables (powers in mW), writes ``compare.json`` (atomically; SI units: m/s, W, s)
and ``compare.png`` under ``--out``.
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver.cruise import cruise, start_speed
from solver.scaling import get_coefficients
from training.common.cli import add_subcommand
from training.common.io import atomic_savefig, atomic_write_json
from training.common.metrics import law_error
from training.common.tables import add_row, new_table, print_tables
from training.sweep import CHORD, DENSITY

__all__ = ["DEFAULT_SEQUENCES", "compare", "register"]

#: Gait sequences (f [Hz], A*, cycles) that mimic an agent changing its mind.
DEFAULT_SEQUENCES: dict[str, list[tuple[float, float, int]]] = {
    "speed-up": [(1.0, 0.3, 8), (2.0, 0.3, 8)],
    "amplitude-switch": [(1.5, 0.5, 6), (1.5, 0.2, 6), (1.5, 0.5, 6)],
}


def _coefficient_sets() -> dict[str, Any]:
    sets = {}
    for name in ("numerical", "experimental", "bem"):
        try:
            sets[name] = get_coefficients(name)
        except ValueError:
            continue  # the refit "bem" exists only after `swimenv fit --save solver/data/bem.json`
    return sets


def _grid_case(
    ar: float, li: float, f: float, a: float, bem_kwargs: dict, tol: float, max_cycles: int
) -> dict[str, Any]:
    from solver.bem import Swimmer

    swimmer = Swimmer(
        ar, li, chord=CHORD, density=DENSITY,
        initial_speed=start_speed(ar, a, li, f, CHORD), **bem_kwargs,
    )  # fmt: skip
    start = time.perf_counter()
    res = swimmer.run_to_cruise(f, a, tol=tol, max_cycles=max_cycles, progress=False)
    wall = time.perf_counter() - start
    st = res.stats
    row: dict[str, Any] = {
        "frequency": f,
        "amplitude": a,
        "converged": bool(res.converged),
        "cycles": int(res.cycles),
        "C_T_net": float(st.C_T_net),
        "bem_speed": float(st.speed),
        "bem_power": float(st.power),
        "bem_seconds_per_cycle": wall / max(res.cycles, 1),
    }
    for name, coefficients in _coefficient_sets().items():
        c = cruise(ar, a, li, coefficients)
        u, p = float(c.speed(f, CHORD)), float(c.power(f, CHORD, DENSITY))
        row[f"law_{name}_speed"], row[f"law_{name}_power"] = u, p
        row[f"law_{name}_speed_error"] = law_error(row["bem_speed"], u)
        row[f"law_{name}_power_error"] = law_error(row["bem_power"], p)
    return row


def _sequence(
    ar: float, li: float, gaits: list[tuple[float, float, int]], bem_kwargs: dict
) -> dict[str, Any]:
    from solver.surrogate import SurrogateModel
    from swimenv.backends.bem import BEMBackend
    from swimenv.backends.surrogate import SurrogateBackend

    f0, a0, _ = gaits[0]
    u0 = float(cruise(ar, a0, li).speed(f0, CHORD))
    bem = BEMBackend(aspect_ratio=ar, lighthill=li, chord=CHORD, density=DENSITY, **bem_kwargs)
    sur = SurrogateBackend(SurrogateModel(ar, li, chord=CHORD, density=DENSITY))
    # one throwaway cycle of each so the timings below exclude numba's compilation (on a
    # fresh cache it costs ~0.2 s, more than a whole coarse BEM cycle)
    for warm in (
        BEMBackend(aspect_ratio=ar, lighthill=li, chord=CHORD, density=DENSITY, **bem_kwargs),
        SurrogateBackend(SurrogateModel(ar, li, chord=CHORD, density=DENSITY)),
    ):
        warm.reset(np.array([u0]))
        warm.run_cycle(np.array([f0]), np.array([a0]))
    bem.reset(np.array([u0]))
    sur.reset(np.array([u0]))
    rows = {"bem_speed": [], "bem_power": [], "surrogate_speed": [], "surrogate_power": []}
    times = {"bem": 0.0, "surrogate": 0.0}
    for f, a, n in gaits:
        for _ in range(n):
            for name, backend in (("bem", bem), ("surrogate", sur)):
                start = time.perf_counter()
                out = backend.run_cycle(np.array([f]), np.array([a]))
                times[name] += time.perf_counter() - start
                if out.failure[0] is not None:
                    raise RuntimeError(f"{name} failed: {out.failure[0]}")
                rows[f"{name}_speed"].append(float(out.cycle.speed_mean[0]))
                rows[f"{name}_power"].append(float(out.cycle.power[0]))
    arr = {k: np.array(v) for k, v in rows.items()}
    n_cycles = arr["bem_speed"].size
    return {
        "gaits": gaits,
        **{k: v.tolist() for k, v in arr.items()},
        "speed_rms_error": float(
            np.sqrt(np.mean(law_error(arr["bem_speed"], arr["surrogate_speed"]) ** 2))
        ),
        "power_rms_error": float(
            np.sqrt(np.mean(law_error(arr["bem_power"], arr["surrogate_power"]) ** 2))
        ),
        "bem_seconds_per_cycle": times["bem"] / n_cycles,
        "surrogate_seconds_per_cycle": times["surrogate"] / n_cycles,
    }


def compare(
    out_dir: str | Path = "runs/compare",
    aspect_ratio: float = 2.0,
    lighthill: float = 0.1,
    frequencies: tuple[float, ...] = (1.0, 2.0),
    amplitudes: tuple[float, ...] = (0.2, 0.4, 0.6),
    sequences: dict[str, list[tuple[float, float, int]]] | None = None,
    resolution: str = "coarse",
    steps_per_cycle: int = 30,
    tol: float = 1e-4,
    max_cycles: int = 40,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the gait grid and the sequences on both backends; print, save and plot."""
    from tqdm.auto import tqdm

    bem_kwargs = {"resolution": resolution, "steps_per_cycle": steps_per_cycle}
    sequences = DEFAULT_SEQUENCES if sequences is None else sequences
    gaits = list(itertools.product(frequencies, amplitudes))
    bar = tqdm(total=len(gaits) + len(sequences), desc="compare", disable=not progress)
    grid_rows = []
    for f, a in gaits:
        grid_rows.append(_grid_case(aspect_ratio, lighthill, f, a, bem_kwargs, tol, max_cycles))
        bar.update()
    seq_rows = {}
    for name, seq in sequences.items():
        seq_rows[name] = _sequence(aspect_ratio, lighthill, seq, bem_kwargs)
        bar.update()
    bar.close()
    sets = [
        name for name in ("numerical", "experimental", "bem") if f"law_{name}_speed" in grid_rows[0]
    ]
    bem_spc = np.mean([r["bem_seconds_per_cycle"] for r in seq_rows.values()]) if seq_rows else None
    sur_spc = (
        np.mean([r["surrogate_seconds_per_cycle"] for r in seq_rows.values()]) if seq_rows else None
    )
    result = {
        "units": {"speed": "m/s", "power": "W", "time": "s"},
        "aspect_ratio": aspect_ratio,
        "lighthill": lighthill,
        "bem": {**bem_kwargs, "tol": tol, "max_cycles": max_cycles},
        "coefficient_sets": sets,
        "grid": grid_rows,
        "sequences": seq_rows,
        "mean_abs_error": {
            name: {
                "speed": float(np.mean([abs(r[f"law_{name}_speed_error"]) for r in grid_rows])),
                "power": float(np.mean([abs(r[f"law_{name}_power_error"]) for r in grid_rows])),
            }
            for name in sets
        },
        "seconds_per_cycle": {"bem": bem_spc, "surrogate": sur_spc},
        "bem_over_surrogate_time": (bem_spc / sur_spc) if seq_rows else None,
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "compare.json", result)
    _print(result)
    _plot(result, out / "compare.png")
    return result


def _print(result: dict[str, Any]) -> None:
    columns = ["f [Hz]", "A*", "BEM U [m/s]", "BEM P [mW]", "cycles"]
    for name in result["coefficient_sets"]:
        columns += [f"{name} dU", f"{name} dP"]
    t = new_table(f"surrogate vs BEM at cruise (AR {result['aspect_ratio']}, "
                  f"Li {result['lighthill']}; errors = BEM/law - 1)", columns)  # fmt: skip
    tables = [t]
    for r in result["grid"]:
        cells = [
            f"{r['frequency']:g}", f"{r['amplitude']:g}", f"{r['bem_speed']:.4f}",
            f"{1e3 * r['bem_power']:.3f}", f"{r['cycles']}{'' if r['converged'] else '*'}",
        ]  # fmt: skip
        for name in result["coefficient_sets"]:
            cells += [
                f"{r[f'law_{name}_speed_error']:+.1%}",
                f"{r[f'law_{name}_power_error']:+.1%}",
            ]
        add_row(t, *cells)
    if result["sequences"]:
        s = new_table("gait sequences: RMS of BEM/surrogate - 1 over the cycles",
                      ("sequence", "cycles", "speed", "power", "BEM [s/cycle]",
                       "surrogate [s/cycle]"))  # fmt: skip
        for name, r in result["sequences"].items():
            add_row(
                s, name, str(len(r["bem_speed"])), f"{r['speed_rms_error']:.2%}",
                f"{r['power_rms_error']:.2%}", f"{r['bem_seconds_per_cycle']:.3g}",
                f"{r['surrogate_seconds_per_cycle']:.2e}",
            )  # fmt: skip
        tables.append(s)
    print_tables(tables, 120)
    if result["sequences"]:
        print(f"BEM / surrogate wall time per cycle: {result['bem_over_surrogate_time']:.3g}")


def _plot(result: dict[str, Any], path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n_seq = len(result["sequences"])
    fig = Figure(figsize=(5 * (1 + n_seq), 4), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(1, 1 + n_seq))
    labels = [f"{r['frequency']:g} Hz, {r['amplitude']:g}" for r in result["grid"]]
    x = np.arange(len(labels))
    width = 0.8 / max(2 * len(result["coefficient_sets"]), 1)
    for i, name in enumerate(result["coefficient_sets"]):
        for j, q in enumerate(("speed", "power")):
            vals = [100 * r[f"law_{name}_{q}_error"] for r in result["grid"]]
            axes[0].bar(x + (2 * i + j) * width, vals, width, label=f"{name} {q}")
    axes[0].axhline(0, color="k", lw=0.8)
    axes[0].set_xticks(x + 0.4 - width / 2, labels, rotation=30, fontsize=7)
    axes[0].set(ylabel="BEM / law - 1 [%]", title="law errors per gait (simulated / law - 1)")
    axes[0].legend(fontsize=6)
    for ax, (name, r) in zip(axes[1:], result["sequences"].items(), strict=True):
        n = np.arange(1, len(r["bem_speed"]) + 1)
        ax.plot(n, r["bem_speed"], "k-", label="BEM")
        ax.plot(n, r["surrogate_speed"], "C0--", label="surrogate")
        ax.set(xlabel="cycle", ylabel="cycle-mean U [m/s]", title=name)
        ax.legend(fontsize=7)
    atomic_savefig(fig, path)
    return path


def register(subparsers) -> None:
    """Add the ``compare`` subcommand to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "compare",
        "surrogate vs BEM on the same gaits (cruise errors, sequences, speed ratio)", __doc__,
    )  # fmt: skip
    p.add_argument("--out", default="runs/compare", help="output folder")
    p.add_argument("--aspect-ratio", type=float, default=2.0, help="AR = span/chord")
    p.add_argument("--lighthill", type=float, default=0.1, help="Lighthill number Li")
    p.add_argument("--frequency", type=float, nargs="+", default=[1.0, 2.0], help="f [Hz] grid")
    p.add_argument("--amplitude", type=float, nargs="+", default=[0.2, 0.4, 0.6], help="A* grid")
    p.add_argument("--resolution", default="coarse", help="BEM mesh preset (coarse, paper)")
    p.add_argument("--steps-per-cycle", type=int, default=30, help="BEM time steps per cycle")
    p.add_argument("--tol", type=float, default=1e-4, help="cruise criterion |C_T,net| <= tol")
    p.add_argument("--max-cycles", type=int, default=40, help="BEM cruise cycle limit")
    p.add_argument("--no-sequences", action="store_true", help="grid only")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    compare(
        out_dir=args.out,
        aspect_ratio=args.aspect_ratio,
        lighthill=args.lighthill,
        frequencies=tuple(args.frequency),
        amplitudes=tuple(args.amplitude),
        sequences={} if args.no_sequences else None,
        resolution=args.resolution,
        steps_per_cycle=args.steps_per_cycle,
        tol=args.tol,
        max_cycles=args.max_cycles,
    )
    return 0
