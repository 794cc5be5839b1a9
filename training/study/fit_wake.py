"""Identify the surrogate's wake memory from BEM gait-switch responses.

    swimenv fit-wake --aspect-ratio 1 2 4 10 --save solver/data/wake_memory.json

For each aspect ratio the BEM (``--resolution``, default the RL preset) holds the speed
fixed (``--speeds``, m/s) and plays a designed sequence of gaits (:data:`DESIGN`: steps up
and down in f and A* across the env's action box, each held ``--cycles`` cycles, from a
fresh wake). A fixed speed isolates the aerodynamic memory from the swimmer's inertia.
The model of :mod:`solver.surrogate.wake_memory` is then fitted to the cycle means in two stages.
First, linear least squares on the held-speed runs:

* per segment (one held gait) the steady thrust and power are unknowns of the fit (one
  indicator column each), so the memory terms explain only what changes within a segment;
* the rows are weighted by the load scale rho S_p max(V, w, V_prev)^2 (times f c for the
  power), the larger of the new and the old gait's, so that a switch to a much weaker gait
  is not given a huge relative weight;
* for each decay rate on a grid the rest is linear least squares; per channel (thrust,
  power) the decay rate with the least residual wins.

Second, an output-error refinement on one self-propelled run per AR through the same
design (Li 0.1, m* 1, from the law cruise of the first gait): starting from the linear fit,
``scipy.optimize.least_squares`` moves all coefficients so that the surrogate with memory
(``coefficients="bem"``) reproduces the BEM's cycle-mean speed and power cycle by cycle.
The held-speed fit alone leaves 30-65 % of the thrust transient unexplained and, at
AR 4-10, made the free swimmer's speed worse than no memory at all; the refinement fits
what the env observes. Validated on the ``swimenv compare`` sequences, which the fit
never sees.

Writes ``wake_responses.json`` (the BEM runs) and ``wake_fit.json`` (coefficients and
residuals per AR) under ``--out``, atomically; ``--save PATH`` writes the coefficient file
:func:`solver.surrogate.wake_memory.load_wake_memory` reads; ``--responses FILE`` refits saved runs
without running the BEM.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver.surrogate.model import SurrogateModel
from solver.surrogate.wake_memory import MEMORY_FIELDS, WakeMemory, regressors
from swimenv.backends.surrogate import SurrogateBackend
from swimenv.envs.config import AR_RANGE, SPEED_MAX
from training.common.cli import (
    add_bem_numerics,
    add_subcommand,
    check_bem_numerics,
    float_arg,
    int_arg,
    output_dir_arg,
)
from training.common.io import (
    OutputPathError,
    atomic_write_json,
    output_lock,
    prepare_output_dir,
    read_json,
)
from training.study.sweep import CHORD, DENSITY

__all__ = [
    "DESIGN",
    "fit_memory",
    "fit_wake",
    "refine_memory",
    "register",
    "run_response",
    "simulate",
    "synthetic_response",
]

#: The gait sequence (f [Hz], A*) of an identification run: up and down steps in f, A* and
#: both, spanning the env's default action box (f 0.5-2.5 Hz, A* 0.2-0.6).
DESIGN: tuple[tuple[float, float], ...] = (
    (1.5, 0.5),
    (1.5, 0.2),
    (1.5, 0.5),
    (1.0, 0.3),
    (2.0, 0.3),
    (2.5, 0.6),
    (0.5, 0.4),
    (2.0, 0.2),
    (1.0, 0.6),
)
#: Lighthill number of the self-propelled runs (the compare sequences' and the env's default).
LIGHTHILL = 0.1
#: Held speeds [m/s] of the runs: k = f c / U spans 0.2-2 over the design.
DEFAULT_SPEEDS = (0.12, 0.25)
#: Cycles per held gait: the memory has decayed to < 1 % of its first-cycle value by then.
DEFAULT_CYCLES = 6
#: Output-error refinement: weight of the power's relative error beside the speed's (the
#: power's first cycle after a switch jumps by tens of percent, and the speed is what the
#: policy tracks), the residual of a failed cycle, the bounds and the evaluation budget.
POWER_WEIGHT = 0.5
FAILED_RESIDUAL = 10.0
BETA_MAX = 10.0  # exp(-10 / k): the memory is gone within the cycle
COEFF_BOUND = 50.0
MAX_EVALUATIONS = 400
#: Decay rates tried (per chord of wake travel).
BETA_GRID = np.round(np.arange(0.05, 6.0001, 0.05), 2)


def run_response(
    aspect_ratio: float,
    speed: float,
    cycles: int = DEFAULT_CYCLES,
    design: tuple[tuple[float, float], ...] = DESIGN,
    self_propelled: bool = False,
    **bem_kwargs: Any,
) -> dict[str, Any]:
    """One BEM run through ``design`` from a fresh wake, at the held ``speed`` [m/s] or
    (``self_propelled``) swimming freely from it (Li = 0.1, m* = 1): per cycle the gait,
    mean speed, thrust [N] and power [W], and the segment index of every cycle."""
    from solver.bem import make_swimmer

    if self_propelled:
        mode = {"mode": "self_propelled", "initial_speed": speed}
    else:  # (the lighthill number plays no part at a held speed)
        mode = {"mode": "fixed_velocity", "speed": speed}
    swimmer = make_swimmer(
        aspect_ratio, LIGHTHILL, chord=CHORD, density=DENSITY, **mode, **bem_kwargs
    )
    rows: dict[str, list] = {k: [] for k in ("frequency", "amplitude", "speed", "thrust")}
    rows.update(power=[], segment=[])
    start = time.perf_counter()
    for s, (f, a) in enumerate(design):
        for _ in range(cycles):
            st = swimmer.run_cycle(f, a)
            for key, value in (("frequency", f), ("amplitude", a), ("speed", st.speed)):
                rows[key].append(value)
            rows["thrust"].append(st.thrust)
            rows["power"].append(st.power)
            rows["segment"].append(s)
    return {
        "aspect_ratio": aspect_ratio,
        "self_propelled": self_propelled,
        "lighthill": LIGHTHILL,
        "held_speed": speed,
        "seconds": time.perf_counter() - start,
        **rows,
    }


def _columns(run: dict[str, Any], beta: float) -> dict[str, np.ndarray]:
    """The model's variables of one run at decay rate ``beta``, with the load scales of
    thrust and power and the row weights (module docstring)."""
    reg = regressors(run["frequency"], run["amplitude"], run["speed"], CHORD, beta)
    v = reg["velocity"]
    v_prev = np.concatenate([[v[0]], v[:-1]])
    s_p = run["aspect_ratio"] * CHORD**2
    f = np.asarray(run["frequency"], dtype=float)
    big = np.maximum(np.maximum(v, np.abs(reg["wake"])), v_prev)
    return {
        **reg,
        "scale_t": DENSITY * s_p * v * v,
        "scale_p": DENSITY * s_p * v * v * f * CHORD,
        "weight_t": 1.0 / (DENSITY * s_p * big * big),
        "weight_p": 1.0 / (DENSITY * s_p * big * big * f * CHORD),
    }


def _thrust_terms(c: dict[str, np.ndarray]) -> np.ndarray:
    x, ik = c["x"], c["inv_k"]
    return np.column_stack([x, x * x, x * ik, x * x * ik])  # a1..a4


def _power_terms(c: dict[str, np.ndarray]) -> np.ndarray:
    x, xi, xf, ik = c["x"], c["xi"], c["xi_f"], c["inv_k"]
    return np.column_stack([xi, xi * xi, xf, xi * xf, x * ik, x * x * ik])  # b1..b6


#: (quantity, load scale, row weight, terms) of the two fitted channels.
_CHANNELS = {
    "thrust": ("thrust", "scale_t", "weight_t", _thrust_terms),
    "power": ("power", "scale_p", "weight_p", _power_terms),
}


def _solve(
    runs: list[dict[str, Any]], beta: float, channel: str
) -> tuple[np.ndarray, float, float]:
    """Weighted least squares of one channel at one beta, the steady value of every
    segment a free unknown: (coefficients, residual, residual without memory terms)."""
    quantity, scale, weight, terms = _CHANNELS[channel]
    blocks, targets, weights, segments = [], [], [], []
    n_seg = 0
    for run in runs:
        c = _columns(run, beta)
        blocks.append(terms(c) * (c[scale] * c[weight])[:, None])
        targets.append(np.asarray(run[quantity], dtype=float) * c[weight])
        weights.append(c[weight])
        segments.append(np.asarray(run["segment"]) + n_seg)
        n_seg = int(segments[-1].max()) + 1
    seg = np.concatenate(segments)
    indicator = np.zeros((seg.size, n_seg))
    indicator[np.arange(seg.size), seg] = np.concatenate(weights)
    memory = np.vstack(blocks)
    target = np.concatenate(targets)
    design = np.column_stack([memory, indicator])
    coef = np.linalg.lstsq(design, target, rcond=None)[0]
    steady = np.linalg.lstsq(indicator, target, rcond=None)[0]
    rms = float(np.sqrt(np.mean((design @ coef - target) ** 2)))
    rms0 = float(np.sqrt(np.mean((indicator @ steady - target) ** 2)))
    return coef[: memory.shape[1]], rms, rms0


def fit_memory(runs: list[dict[str, Any]], grid: np.ndarray = BETA_GRID) -> dict[str, Any]:
    """The wake-memory coefficients of one AR fitted to its ``runs`` (:func:`run_response`
    records): per channel the beta of the grid with the least residual, and its linear
    coefficients; ``{"coefficients": {beta_t, a1, ...}, "residuals": ...}``."""
    values: dict[str, float] = {}
    residuals: dict[str, float] = {}
    for channel, (beta_key, names) in {
        "thrust": ("beta_t", ("a1", "a2", "a3", "a4")),
        "power": ("beta_p", ("b1", "b2", "b3", "b4", "b5", "b6")),
    }.items():
        fits = [(_solve(runs, float(beta), channel), float(beta)) for beta in grid]
        (coef, rms, rms0), beta = min(fits, key=lambda item: item[0][1])
        values[beta_key] = beta
        values.update(zip(names, map(float, coef), strict=True))
        residuals[channel], residuals[f"{channel}_no_memory"] = rms, rms0
    return {"coefficients": {k: values[k] for k in MEMORY_FIELDS}, "residuals": residuals}


def synthetic_response(
    memory: WakeMemory, speed: float, steady: np.ndarray, cycles: int = DEFAULT_CYCLES
) -> dict[str, Any]:
    """A fixed-velocity response the model itself would give: per design segment the
    steady (thrust, power) ``steady[s]`` plus the memory excess (for testing the fit)."""
    n = len(DESIGN) * cycles
    run = {
        "aspect_ratio": memory.aspect_ratio,
        "frequency": np.repeat([g[0] for g in DESIGN], cycles),
        "amplitude": np.repeat([g[1] for g in DESIGN], cycles),
        "speed": np.full(n, float(speed)),
        "segment": np.repeat(np.arange(len(DESIGN)), cycles),
    }
    c_t, c_p = _columns(run, memory.beta_t), _columns(run, memory.beta_p)
    a = np.array([memory.a1, memory.a2, memory.a3, memory.a4])
    b = np.array([memory.b1, memory.b2, memory.b3, memory.b4, memory.b5, memory.b6])
    steady = np.asarray(steady, dtype=float)
    return {
        **run,
        "thrust": steady[run["segment"], 0] + c_t["scale_t"] * (_thrust_terms(c_t) @ a),
        "power": steady[run["segment"], 1] + c_p["scale_p"] * (_power_terms(c_p) @ b),
    }


def simulate(memory: WakeMemory | None, run: dict[str, Any], coefficients: str = "bem") -> dict:
    """The surrogate (``coefficients`` set, the run's AR and Li, m* = 1) with ``memory``
    playing a self-propelled run's gaits from its start speed: per cycle mean U and P."""
    ar = float(run["aspect_ratio"])
    model = SurrogateModel(ar, run.get("lighthill", LIGHTHILL), chord=CHORD, density=DENSITY,
                           coeffs=coefficients)  # fmt: skip
    backend = SurrogateBackend(model, 1, memory=memory)
    backend.reset(np.array([float(run["held_speed"])]))
    speed, power = [], []
    for f, a in zip(run["frequency"], run["amplitude"], strict=True):
        cycle = backend.run_cycle(np.array([f]), np.array([a])).cycle
        speed.append(cycle.speed_mean[0])
        power.append(cycle.power[0])
    return {"speed": np.array(speed), "power": np.array(power)}


def _output_error(theta: np.ndarray, runs: list[dict[str, Any]]) -> np.ndarray:
    out = []
    for run in runs:
        sim = simulate(WakeMemory(float(run["aspect_ratio"]), *theta), run)
        out.append(sim["speed"] / np.asarray(run["speed"]) - 1.0)
        out.append(POWER_WEIGHT * (sim["power"] / np.asarray(run["power"]) - 1.0))
    r = np.concatenate(out)
    return np.where(np.isfinite(r), r, FAILED_RESIDUAL)  # a failed cycle: far off, not NaN


def refine_memory(start: dict[str, float], runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Output-error refinement: from the linear fit ``start``, the coefficients that make
    the surrogate's cycle-mean speed and power follow self-propelled BEM ``runs`` (relative
    errors, power weighted by ``POWER_WEIGHT``; scipy ``least_squares``, decay rates in
    [0, BETA_MAX])."""
    from scipy.optimize import least_squares

    theta0 = np.array([start[k] for k in MEMORY_FIELDS])
    lo = np.full(theta0.size, -COEFF_BOUND)
    hi = np.full(theta0.size, COEFF_BOUND)
    for k in ("beta_t", "beta_p"):
        j = MEMORY_FIELDS.index(k)
        lo[j], hi[j] = 0.0, BETA_MAX
    theta0 = np.clip(theta0, lo, hi)
    rms = lambda r: float(np.sqrt(np.mean(r**2)))  # noqa: E731
    before = {"no_memory": rms(_output_error(np.zeros(theta0.size), runs)),
              "linear": rms(_output_error(theta0, runs))}  # fmt: skip
    sol = least_squares(_output_error, theta0, bounds=(lo, hi), args=(runs,), diff_step=1e-3,
                        max_nfev=MAX_EVALUATIONS)  # fmt: skip
    values = dict(zip(MEMORY_FIELDS, map(float, sol.x), strict=True))
    return {"coefficients": values, "output_rms": {**before, "refined": rms(sol.fun)},
            "evaluations": int(sol.nfev)}  # fmt: skip


def fit_wake(
    aspect_ratios: list[float],
    out: Path,
    speeds: tuple[float, ...] = DEFAULT_SPEEDS,
    cycles: int = DEFAULT_CYCLES,
    bem_kwargs: dict[str, Any] | None = None,
    responses: Path | None = None,
    save: Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or read) the responses, fit every AR, write the results; returns the fit.

    The inputs (ARs in the env's range, positive speeds, ``cycles`` >= 3, the BEM numerics,
    a readable ``responses`` file) and the output paths are checked, and ``out`` locked,
    before the first BEM cycle."""
    bem_kwargs = dict(bem_kwargs or {"resolution": "rl"})
    record = None
    if responses is not None:
        if not Path(responses).is_file():
            raise FileNotFoundError(f"{responses}: no such responses file")
        record = read_json(responses)
        if not isinstance(record, dict) or "runs" not in record:
            raise ValueError(f"{responses}: not a wake_responses.json of `swimenv fit-wake`")
    else:
        check_wake_inputs(aspect_ratios, speeds, cycles)
        check_bem_numerics(bem_kwargs.get("resolution", "rl"), bem_kwargs.get("steps_per_cycle"))
    if save is not None:
        if Path(save).is_dir():
            raise OutputPathError(f"{save}: is a folder: give the coefficient file's path")
        prepare_output_dir(Path(save).parent)
    with output_lock(out, "swimenv fit-wake"):
        return _fit_wake(aspect_ratios, Path(out), speeds, cycles, bem_kwargs, record, save,
                         progress)  # fmt: skip


def check_wake_inputs(aspect_ratios: list[float], speeds: tuple[float, ...], cycles: int) -> None:
    """ValueError naming the input and its range unless every AR lies in the env's range,
    every held speed is positive and ``cycles`` is an integer >= 3."""
    lo, hi = AR_RANGE
    if not aspect_ratios or not all(np.isfinite(a) and lo <= a <= hi for a in aspect_ratios):
        raise ValueError(f"aspect ratios must lie in [{lo:g}, {hi:g}], got {aspect_ratios}")
    if not speeds or not all(np.isfinite(u) and 0 < u <= SPEED_MAX for u in speeds):
        raise ValueError(f"--speeds must lie in (0, {SPEED_MAX:g}] m/s, got {list(speeds)}")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 3:
        raise ValueError(f"--cycles must be >= 3 (a segment needs a settled end), got {cycles}")


def _fit_wake(aspect_ratios, out: Path, speeds, cycles, bem_kwargs, record, save, progress):
    from tqdm.auto import tqdm

    if record is not None:
        runs = record["runs"]
        bem_kwargs = record.get("bem", bem_kwargs)
    else:
        from solver.laws.cruise import cruise

        jobs = [(ar, u, False) for ar in aspect_ratios for u in speeds]
        for ar in aspect_ratios:  # one free swimmer per AR, from the law cruise of gait 1
            f0, a0 = DESIGN[0]
            jobs.append((ar, float(cruise(ar, a0, LIGHTHILL).speed(f0, CHORD)), True))
        runs = []
        for ar, u, free in tqdm(jobs, desc="BEM gait-switch runs", disable=not progress):
            runs.append(run_response(ar, u, cycles, self_propelled=free, **bem_kwargs))
        record = {"bem": bem_kwargs, "design": DESIGN, "cycles": cycles, "runs": runs}
        atomic_write_json(Path(out) / "wake_responses.json", record)
    fits = {}
    for ar in sorted({float(r["aspect_ratio"]) for r in runs}):
        mine = [r for r in runs if float(r["aspect_ratio"]) == ar]
        held = [r for r in mine if not r.get("self_propelled")]
        free = [r for r in mine if r.get("self_propelled")]
        fit = fit_memory(held)
        if free:
            refined = refine_memory(fit["coefficients"], free)
            fit = {"linear": fit["coefficients"], **fit, **refined}
        fits[f"{ar:g}"] = fit
    result = {
        "source": f"swimenv fit-wake: BEM runs ({bem_kwargs}) through {len(DESIGN)} gaits x "
        f"{record.get('cycles', cycles)} cycles: linear fit at held speeds "
        f"{sorted({r['held_speed'] for r in runs if not r.get('self_propelled')})} m/s, "
        "refined on a self-propelled run (Li 0.1, m* 1) by output error",
        "command": "swimenv fit-wake --aspect-ratio "
        + " ".join(fits)
        + " --save solver/data/wake_memory.json",
        "model": "solver.surrogate.wake_memory",
        "aspect_ratios": {ar: fit["coefficients"] for ar, fit in fits.items()},
        "residuals": {ar: fit["residuals"] for ar, fit in fits.items()},
        "output_rms": {ar: fit.get("output_rms") for ar, fit in fits.items()},
        "linear": {ar: fit.get("linear") for ar, fit in fits.items()},
    }
    atomic_write_json(Path(out) / "wake_fit.json", result)
    if save is not None:
        atomic_write_json(save, result)
    return result


def _print(result: dict[str, Any]) -> None:
    print(f"{'AR':>5} " + " ".join(f"{k:>8}" for k in MEMORY_FIELDS) + "   thrust/power rms")
    for ar, coefs in result["aspect_ratios"].items():
        res, out = result["residuals"][ar], (result.get("output_rms") or {}).get(ar)
        free = f"   free swimmer RMS {out['no_memory']:.3f} -> {out['refined']:.3f}" if out else ""
        print(
            f"{ar:>5} "
            + " ".join(f"{coefs[k]:8.4f}" for k in MEMORY_FIELDS)
            + f"   {res['thrust'] / res['thrust_no_memory']:.2f} / "
            + f"{res['power'] / res['power_no_memory']:.2f} of no-memory"
            + free
        )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``swimenv fit-wake``."""
    p = add_subcommand(subparsers, "fit-wake", "identify the surrogate's wake memory", __doc__)
    p.add_argument("--aspect-ratio", type=float_arg(*AR_RANGE), nargs="+",
                   default=[1.0, 2.0, 4.0, 10.0],
                   help=f"ARs to identify, {AR_RANGE[0]:g} to {AR_RANGE[1]:g}")  # fmt: skip
    p.add_argument("--speeds", type=float_arg(0, SPEED_MAX, lo_open=True), nargs="+",
                   default=list(DEFAULT_SPEEDS), help="held speeds [m/s]")  # fmt: skip
    p.add_argument("--cycles", type=int_arg(3, 1000, "a segment needs a settled end"),
                   default=DEFAULT_CYCLES, help="cycles per held gait")  # fmt: skip
    add_bem_numerics(p)
    p.add_argument("--out", type=lambda text: Path(output_dir_arg(text)),
                   default=Path("runs/fit_wake"), help="output folder")  # fmt: skip
    p.add_argument("--responses", type=Path, default=None, help="refit saved BEM runs")
    p.add_argument("--save", type=Path, default=None, help="write the coefficient file here")
    p.add_argument("--no-progress-bar", action="store_true")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    bem = {"resolution": args.resolution}
    if args.steps_per_cycle is not None:
        bem["steps_per_cycle"] = args.steps_per_cycle
    result = fit_wake(
        args.aspect_ratio, args.out, tuple(args.speeds), args.cycles, bem, args.responses,
        args.save, progress=not args.no_progress_bar,
    )  # fmt: skip
    _print(result)
    return 0
