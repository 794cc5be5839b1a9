"""Surrogate vs BEM on the same gaits, per aspect ratio: how good are the scaling laws?

    swimenv compare --out runs/compare --aspect-ratio 1 2 4 10 --lighthill 0.1

For every aspect ratio (``--aspect-ratio``, default AR 1, 2, 4 and 10):

1. A grid of gaits (f, A*): the BEM swims each to cruise (|C_T,net| <= tol); the scaling-law
   cruise speed and power are predicted with every coefficient set available
   (``numerical``, ``experimental`` and our own ``bem`` refit, ``solver/data/bem.json``);
   the errors are, as everywhere in the reports, simulated (BEM) over predicted (law),
   minus one (:func:`training.common.metrics.law_error`).
2. RL-like sequences with gait changes: the BEM and one surrogate per coefficient set start
   from the same speed (the NUMERICAL cruise of the first gait) and play the same gaits
   cycle by cycle; the error is the RMS of BEM/surrogate - 1 over the cycles, i.e. how well
   the surrogate's cycle-averaged dynamics track the BEM's.
3. The compute-speed ratio: wall seconds per cycle of each backend, measured in this run.

The BEM runs once per (AR, gait) and once per (AR, sequence); every coefficient set is
compared against that same BEM run.

``compare.json`` (written atomically; SI units: m/s, W, s)::

    {"units", "law_error_convention", "lighthill", "bem": {resolution, steps_per_cycle,
     tol, max_cycles}, "coefficient_sets": [...], "sequence_sets": [...],
     "aspect_ratios": {"1": BLOCK, "2": BLOCK, ...}}      # keys f"{AR:g}"

where each BLOCK has the keys of the former single-AR file, plus the per-set summaries:

- ``aspect_ratio``; ``grid``: one row per gait (``frequency``, ``amplitude``,
  ``converged``, ``cycles``, ``C_T_net``, ``bem_speed``, ``bem_power``,
  ``bem_seconds_per_cycle`` and per set ``law_<set>_speed``, ``law_<set>_power``,
  ``law_<set>_speed_error``, ``law_<set>_power_error``);
- ``sequences``: per sequence ``gaits``, ``bem_speed``, ``bem_power`` (per cycle),
  ``bem_seconds_per_cycle``, ``surrogates``: per set ``surrogate_speed``,
  ``surrogate_power``, ``speed_rms_error``, ``power_rms_error``,
  ``surrogate_seconds_per_cycle``; the unprefixed ``surrogate_*`` and ``*_rms_error`` keys
  of a sequence are the NUMERICAL surrogate's (the env's default), as before; the
  sequences' sets (``sequence_sets``) add ``bem+memory``: the bem refit with the wake
  memory of :mod:`solver.surrogate.wake_memory` (``dynamics="wake_lag"`` of the env);
- ``mean_abs_error`` and ``max_abs_error``: per set ``{"speed", "power"}`` over the grid;
  ``sequence_rms_error``: per set ``{"speed", "power"}``, the RMS over all cycles of all
  sequences;
- ``seconds_per_cycle`` ``{"bem", "surrogate"}`` and ``bem_over_surrogate_time``.

:func:`training.study.compare_report.aspect_ratio_blocks` reads this layout and the former
single-AR one (top-level ``aspect_ratio``, ``grid``, ...). Prints tables (powers in mW) and
draws ``compare.png`` (one row of panels per AR) under ``--out``
(:mod:`training.study.compare_report`).
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solver.laws.cruise import cruise, start_speed
from solver.laws.scaling import get_coefficients
from solver.surrogate.model import SurrogateModel
from solver.surrogate.wake_memory import load_wake_memory
from swimenv.backends.bem import BEMBackend
from swimenv.backends.surrogate import SurrogateBackend
from swimenv.envs.config import AR_RANGE, BEM_AMPLITUDE_MAX, FREQUENCY_MAX, LIGHTHILL_MAX
from training.common.cli import (
    MAX_CYCLES,
    add_bem_numerics,
    add_subcommand,
    check_bem_numerics,
    float_arg,
    int_arg,
    output_dir_arg,
)
from training.common.io import atomic_write_json, output_lock
from training.common.metrics import law_error
from training.study.compare_report import (
    DEFAULT_SET,
    ar_key,
    aspect_ratio_block,
    aspect_ratio_blocks,
    plot_result,
    print_result,
)
from training.study.sweep import CHORD, DENSITY

__all__ = [
    "DEFAULT_ASPECT_RATIOS",
    "DEFAULT_SEQUENCES",
    "aspect_ratio_block",
    "aspect_ratio_blocks",
    "compare",
    "register",
]

#: The sequences' surrogate with the bem refit and the wake memory of solver.surrogate.wake_memory.
MEMORY_SET = "bem+memory"
#: Aspect ratios compared by default: AR 1, 2, 4 and 10.
DEFAULT_ASPECT_RATIOS: tuple[float, ...] = (1.0, 2.0, 4.0, 10.0)

#: Gait sequences (f [Hz], A*, cycles) that mimic an agent changing its mind.
DEFAULT_SEQUENCES: dict[str, list[tuple[float, float, int]]] = {
    "speed-up": [(1.0, 0.3, 8), (2.0, 0.3, 8)],
    "amplitude-switch": [(1.5, 0.5, 6), (1.5, 0.2, 6), (1.5, 0.5, 6)],
}


# ------------------------------------------------------------------------- running
@dataclass(frozen=True)
class _Run:
    """What every case of one ``compare`` call shares."""

    lighthill: float
    bem_kwargs: dict[str, Any]  # resolution, steps_per_cycle
    tol: float
    max_cycles: int
    sets: dict[str, Any]  # coefficient set name -> ScalingCoefficients
    # surrogates of the sequences: name -> (coefficients, with wake memory?)
    sequence_sets: dict[str, tuple[Any, bool]]


def _coefficient_sets() -> dict[str, Any]:
    sets = {}
    for name in ("numerical", "experimental", "bem"):
        try:
            sets[name] = get_coefficients(name)
        except ValueError:
            continue  # the refit "bem" exists only after `swimenv fit --save solver/data/bem.json`
    return sets


def _bem_cruise(run: _Run, ar: float, f: float, a: float) -> dict[str, Any]:
    """The BEM swum to cruise at one gait: the grid row without the law columns."""
    from solver.bem import make_swimmer

    li = run.lighthill
    swimmer = make_swimmer(
        ar, li, chord=CHORD, density=DENSITY,
        initial_speed=start_speed(ar, a, li, f, CHORD), **run.bem_kwargs,
    )  # fmt: skip
    start = time.perf_counter()
    res = swimmer.run_to_cruise(f, a, tol=run.tol, max_cycles=run.max_cycles, progress=False)
    wall = time.perf_counter() - start
    st = res.stats
    return {
        "frequency": f,
        "amplitude": a,
        "converged": bool(res.converged),
        "cycles": int(res.cycles),
        "C_T_net": float(st.C_T_net),
        "bem_speed": float(st.speed),
        "bem_power": float(st.power),
        "bem_seconds_per_cycle": wall / max(res.cycles, 1),
    }


def _law_columns(run: _Run, ar: float, row: dict[str, Any]) -> None:
    """Add each set's law cruise speed and power, and their errors, to a grid row."""
    f, a = row["frequency"], row["amplitude"]
    for name, coefficients in run.sets.items():
        c = cruise(ar, a, run.lighthill, coefficients)
        u, p = float(c.speed(f, CHORD)), float(c.power(f, CHORD, DENSITY))
        row[f"law_{name}_speed"], row[f"law_{name}_power"] = u, p
        row[f"law_{name}_speed_error"] = law_error(row["bem_speed"], u)
        row[f"law_{name}_power_error"] = law_error(row["bem_power"], p)


def _play(backend: Any, u0: float, gaits: list[tuple[float, float, int]], name: str) -> dict:
    """Play the gaits cycle by cycle from speed ``u0``: per-cycle speed and power, wall time."""
    backend.reset(np.array([u0]))
    speed, power, seconds = [], [], 0.0
    for f, a, n in gaits:
        for _ in range(n):
            start = time.perf_counter()
            out = backend.run_cycle(np.array([f]), np.array([a]))
            seconds += time.perf_counter() - start
            if out.failure[0] is not None:
                raise RuntimeError(f"{name} failed: {out.failure[0]}")
            speed.append(float(out.cycle.speed_mean[0]))
            power.append(float(out.cycle.power[0]))
    return {"speed": speed, "power": power, "seconds_per_cycle": seconds / max(len(speed), 1)}


def _rms_error(simulated: list[float], predicted: list[float]) -> float:
    return float(np.sqrt(np.mean(law_error(np.array(simulated), np.array(predicted)) ** 2)))


def _bem_backend(run: _Run, ar: float) -> Any:
    return BEMBackend(
        aspect_ratio=ar, lighthill=run.lighthill, chord=CHORD, density=DENSITY, **run.bem_kwargs
    )


def _sequence_sets(sets: dict[str, Any]) -> dict[str, tuple[Any, bool]]:
    """Every coefficient set quasi-steady, and the ``bem`` refit with wake memory too
    (``bem+memory``, :mod:`solver.surrogate.wake_memory`) when both exist."""
    from solver.surrogate.wake_memory import DATA_FILE

    out = {name: (coefficients, False) for name, coefficients in sets.items()}
    if "bem" in sets and DATA_FILE.exists():
        out[MEMORY_SET] = (sets["bem"], True)
    return out


def _surrogate_backend(run: _Run, ar: float, coefficients: Any, memory: bool = False) -> Any:
    model = SurrogateModel(ar, run.lighthill, chord=CHORD, density=DENSITY, coeffs=coefficients)
    return SurrogateBackend(model, memory=load_wake_memory(ar) if memory else None)


def _sequence_start(run: _Run, ar: float, gaits: list[tuple[float, float, int]]) -> float:
    """The common start speed: the NUMERICAL law cruise of the first gait."""
    f0, a0, _ = gaits[0]
    return float(cruise(ar, a0, run.lighthill).speed(f0, CHORD))


def _warm_up(run: _Run, ar: float, gaits: list[tuple[float, float, int]]) -> None:
    """One throwaway cycle of each backend, so the timings exclude numba's compilation
    (on a fresh cache ~0.2 s, more than a whole coarse BEM cycle)."""
    u0, first = _sequence_start(run, ar, gaits), [(gaits[0][0], gaits[0][1], 1)]
    _play(_bem_backend(run, ar), u0, first, "bem warm-up")
    for coefficients, memory in run.sequence_sets.values():
        _play(_surrogate_backend(run, ar, coefficients, memory), u0, first, "surrogate warm-up")


def _sequence(run: _Run, ar: float, gaits: list[tuple[float, float, int]]) -> dict[str, Any]:
    """One BEM run of the sequence, and one surrogate run per coefficient set."""
    u0 = _sequence_start(run, ar, gaits)
    bem = _play(_bem_backend(run, ar), u0, gaits, "bem")
    surrogates = {}
    for name, (coefficients, memory) in run.sequence_sets.items():
        backend = _surrogate_backend(run, ar, coefficients, memory)
        sur = _play(backend, u0, gaits, f"surrogate ({name})")
        surrogates[name] = {
            "surrogate_speed": sur["speed"],
            "surrogate_power": sur["power"],
            "speed_rms_error": _rms_error(bem["speed"], sur["speed"]),
            "power_rms_error": _rms_error(bem["power"], sur["power"]),
            "surrogate_seconds_per_cycle": sur["seconds_per_cycle"],
        }
    return {
        "gaits": gaits,
        "bem_speed": bem["speed"],
        "bem_power": bem["power"],
        "bem_seconds_per_cycle": bem["seconds_per_cycle"],
        **surrogates.get(DEFAULT_SET, {}),
        "surrogates": surrogates,
    }


# ------------------------------------------------------------------------- summaries
def _grid_errors(grid: list[dict], sets: list[str], reduce: Any) -> dict[str, dict[str, float]]:
    return {
        name: {
            q: float(reduce([abs(r[f"law_{name}_{q}_error"]) for r in grid]))
            for q in ("speed", "power")
        }
        for name in sets
    }


def _sequence_errors(sequences: dict[str, dict], sets: list[str]) -> dict[str, dict[str, float]]:
    """Per set, the RMS of BEM/surrogate - 1 over all cycles of all sequences."""
    if not sequences:
        return {}
    out = {}
    for name in sets:
        out[name] = {
            q: _rms_error(
                sum((s[f"bem_{q}"] for s in sequences.values()), []),
                sum((s["surrogates"][name][f"surrogate_{q}"] for s in sequences.values()), []),
            )
            for q in ("speed", "power")
        }
    return out


def _timings(sequences: dict[str, dict]) -> dict[str, Any]:
    if not sequences:
        return {"seconds_per_cycle": {"bem": None, "surrogate": None},
                "bem_over_surrogate_time": None}  # fmt: skip
    bem = float(np.mean([s["bem_seconds_per_cycle"] for s in sequences.values()]))
    sur = float(np.mean([s["surrogate_seconds_per_cycle"] for s in sequences.values()]))
    return {
        "seconds_per_cycle": {"bem": bem, "surrogate": sur},
        "bem_over_surrogate_time": bem / sur,
    }


def _grid(run: _Run, ar: float, gaits: list[tuple[float, float]], bar: Any) -> list[dict]:
    """The BEM cruise of every gait, with every set's law prediction and error."""
    rows = []
    for f, a in gaits:
        row = _bem_cruise(run, ar, f, a)
        _law_columns(run, ar, row)
        rows.append(row)
        bar.update()
    return rows


def _sequences(run: _Run, ar: float, sequences: dict[str, list], bar: Any) -> dict[str, dict]:
    """Every gait sequence on the BEM and on each set's surrogate."""
    if sequences:
        _warm_up(run, ar, next(iter(sequences.values())))
    rows = {}
    for name, gaits in sequences.items():
        rows[name] = _sequence(run, ar, gaits)
        bar.update()
    return rows


def _aspect_ratio_block(
    run: _Run, ar: float, gaits: list[tuple[float, float]], sequences: dict, bar: Any
) -> dict[str, Any]:
    """The grid and the sequences at one aspect ratio, with their summaries."""
    grid = _grid(run, ar, gaits, bar)
    seq_rows = _sequences(run, ar, sequences, bar)
    names = list(run.sets)
    return {
        "aspect_ratio": ar,
        "grid": grid,
        "sequences": seq_rows,
        "mean_abs_error": _grid_errors(grid, names, np.mean),
        "max_abs_error": _grid_errors(grid, names, np.max),
        "sequence_rms_error": _sequence_errors(seq_rows, list(run.sequence_sets)),
        **_timings(seq_rows),
    }


def compare(
    out_dir: str | Path = "runs/compare",
    aspect_ratios: tuple[float, ...] = DEFAULT_ASPECT_RATIOS,
    lighthill: float = 0.1,
    frequencies: tuple[float, ...] = (1.0, 2.0),
    amplitudes: tuple[float, ...] = (0.2, 0.4, 0.6),
    sequences: dict[str, list[tuple[float, float, int]]] | None = None,
    resolution: str = "rl",
    steps_per_cycle: int | None = None,
    tol: float = 1e-4,
    max_cycles: int = 40,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the gait grid and the sequences on both backends per AR; print, save and plot."""
    from tqdm.auto import tqdm

    from solver.bem import default_steps

    steps = default_steps(resolution, steps_per_cycle)  # None: the resolution's own
    bem_kwargs = {"resolution": resolution, "steps_per_cycle": steps}
    sets = _coefficient_sets()
    run = _Run(lighthill, bem_kwargs, tol, max_cycles, sets, _sequence_sets(sets))
    sequences = DEFAULT_SEQUENCES if sequences is None else sequences
    gaits = list(itertools.product(frequencies, amplitudes))
    aspect_ratios = list(dict.fromkeys(float(ar) for ar in aspect_ratios))  # once each
    bar = tqdm(total=len(aspect_ratios) * (len(gaits) + len(sequences)), desc="compare",
               disable=not progress)  # fmt: skip
    blocks = {ar_key(ar): _aspect_ratio_block(run, ar, gaits, sequences, bar)
              for ar in aspect_ratios}  # fmt: skip
    bar.close()
    result = {
        "units": {"speed": "m/s", "power": "W", "time": "s"},
        "law_error_convention": "simulated / predicted - 1 (grid: BEM over law; "
        "sequences: BEM over surrogate)",
        "lighthill": lighthill,
        "bem": {**bem_kwargs, "tol": tol, "max_cycles": max_cycles},
        "coefficient_sets": list(run.sets),
        "sequence_sets": list(run.sequence_sets),
        "aspect_ratios": blocks,
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "compare.json", result)
    print_result(result)
    plot_result(result, out / "compare.png")
    return result


# ------------------------------------------------------------------------- CLI
def register(subparsers) -> None:
    """Add the ``compare`` subcommand to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "compare",
        "surrogate vs BEM on the same gaits (cruise errors, sequences, speed ratio)", __doc__,
    )  # fmt: skip
    p.add_argument("--out", type=output_dir_arg, default="runs/compare", help="output folder")
    p.add_argument("--aspect-ratio", type=float_arg(*AR_RANGE), nargs="+",
                   default=list(DEFAULT_ASPECT_RATIOS),
                   help="AR = span/chord, one or more")  # fmt: skip
    p.add_argument("--lighthill", type=float_arg(0, LIGHTHILL_MAX, lo_open=True), default=0.1,
                   help="Lighthill number Li")  # fmt: skip
    p.add_argument("--frequency", type=float_arg(0, FREQUENCY_MAX, lo_open=True), nargs="+",
                   default=[1.0, 2.0], help="f [Hz] grid")  # fmt: skip
    p.add_argument("--amplitude", type=float_arg(0, BEM_AMPLITUDE_MAX, lo_open=True),
                   nargs="+", default=[0.2, 0.4, 0.6], help="A* grid")  # fmt: skip
    add_bem_numerics(p)
    p.add_argument("--tol", type=float_arg(0, 1, lo_open=True, hi_open=True), default=1e-4,
                   help="cruise criterion |C_T,net| <= tol")  # fmt: skip
    p.add_argument("--max-cycles", type=int_arg(1, MAX_CYCLES), default=40,
                   help="BEM cruise cycle limit")  # fmt: skip
    p.add_argument("--no-sequences", action="store_true", help="grid only")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    check_bem_numerics(args.resolution, args.steps_per_cycle)  # before any BEM cycle
    with output_lock(args.out, "swimenv compare"):
        return _compare(args)


def _compare(args: argparse.Namespace) -> int:
    compare(
        out_dir=args.out,
        aspect_ratios=tuple(args.aspect_ratio),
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
