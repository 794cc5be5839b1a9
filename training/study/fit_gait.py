"""Identify what the theory of the gait families' laws does not fix, from BEM runs.

    swimenv fit-gait --runs runs/fit_gait/samples.json --save solver/data/gait_coefficients.json

For each family (shaped, fourier, intermittent) and aspect ratio (``--aspect-ratio``) a
seeded design of gaits (:func:`training.study.gait_samples.design`: shape, A* 0.2-0.6 and
k = f c / U 0.3-1.5 drawn at random; ``--n-fit`` fitted and ``--n-held`` held out) is run on
the BEM (``--resolution``, the RL preset by default) at a fixed speed for ``--cycles``
cycles, each beside the sinusoid of the same (f, A*, U). The settled (last) cycle means
give the BEM's ratio of each stroke to its sinusoid; the target of the fit is the
surrogate's sinusoid times that ratio, so the fit identifies the stroke's effect and leaves
the sinusoid's law as it is. Thrust and power of :mod:`solver.laws.gait_laws` are linear
in the factors of a family (:data:`solver.laws.gait_laws.EPS_NAMES`): one weighted
least-squares solve per family and law (relative residuals), over all aspect ratios.

The held-out gaits then measure the surrogate against the BEM two ways: the ratio to the
sinusoid (the stroke's effect, what this fit owns) and the absolute cycle means with the
``bem`` coefficients (which add the sinusoid's own law error at that condition, also
reported). ``--runs`` keeps the BEM samples (resumable: runs already stored are reused);
``--save`` writes the shipped coefficient file; ``--report`` the fit and validation JSON.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver.gait import get_family
from solver.laws.gait_laws import EPS_NAMES, N_EPS, POWER_EPS, THRUST_EPS, family_pack
from solver.surrogate.gait_cycle import fixed_speed_means
from solver.surrogate.model import SurrogateModel
from training.common.cli import add_subcommand, float_arg, int_arg
from training.common.io import atomic_write_json, read_json
from training.study.gait_samples import CHORD, FAMILIES, design, run_samples

__all__ = ["evaluate", "fit_family", "fit_gait", "predict", "register"]

#: The coefficient set the fit and the validation use for the sinusoid's law: the one fitted
#: to the RL preset's cruises.
COEFFS = "bem"
#: Families whose factors are fitted to the default rl preset. Its two levels (15 and 20
#: steps a cycle) leave the Fourier stroke's 5th harmonic 3-4 steps a period, and land the
#: burst's rate jumps on or between time steps: on those families rl and the paper level
#: differ by up to +76 % in thrust and -50 % in power (ratios to the sinusoid), and rl's
#: intermittent power jumps 48-fold between duties 0.3494 and 0.35
#: (benchmarks/results/gait_surrogate.json). Fitting them would fit the preset's error: they
#: keep the theory (factors 0) unless ``--fit-all`` (or another ``--resolution``).
FIT_ON_RL = ("shaped",)
#: Default aspect ratios, fitted together.
ASPECT_RATIOS = (1.0, 2.0, 4.0, 10.0)


def _model(aspect_ratio: float) -> SurrogateModel:
    # lighthill and mass do not enter fixed-speed means: any valid values
    return SurrogateModel(aspect_ratio, 0.1, chord=CHORD, coeffs=COEFFS)


def predict(row: dict[str, Any], corrections: dict[str, np.ndarray]) -> tuple[float, ...]:
    """Surrogate (thrust, power) of the row's stroke and (thrust, power) of its sinusoid
    at the row's fixed speed, with factors ``corrections``."""
    fam = get_family(row["family"])
    model = _model(row["aspect_ratio"])
    gait = fam.gait(row["frequency"], row["amplitude"], *row["shape"])
    sine = get_family("sine").gait(row["frequency"], row["amplitude"])
    t, p = fixed_speed_means(model, gait, row["speed"], family_pack(fam, corrections))
    ts, ps = fixed_speed_means(model, sine, row["speed"])
    return t, p, ts, ps


def _design_columns(row: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(thrust, power) of the row's stroke at eps = 0 and per unit factor: (1 + N_EPS,)
    each (both laws are linear in the factors)."""
    family = row["family"]
    base = predict(row, {family: np.zeros(N_EPS)})
    thrust, power = [base[0]], [base[1]]
    for j in range(N_EPS):
        unit = np.zeros(N_EPS)
        unit[j] = 1.0
        t, p, _, _ = predict(row, {family: unit})
        thrust.append(t - base[0])
        power.append(p - base[1])
    return np.array(thrust), np.array(power)


def _targets(row: dict[str, Any]) -> tuple[float, float]:
    """The surrogate's sinusoid times the BEM's stroke-to-sinusoid ratio (settled cycle)."""
    _, _, ts, ps = predict(row, {})
    rt = row["thrust"][-1] / row["sine_thrust"][-1]
    rp = row["power"][-1] / row["sine_power"][-1]
    return ts * rt, ps * rp


def fit_family(rows: list[dict[str, Any]]) -> np.ndarray:
    """The factors (EPS_NAMES) of one family from its fit rows: relative least squares
    per law (a factor with no column, e.g. the burst's eps7..eps9, stays 0)."""
    if len(rows) < 3:
        raise ValueError(f"fit-gait: a family needs at least 3 fit rows, got {len(rows)}")
    cols = [_design_columns(r) for r in rows]
    targets = np.array([_targets(r) for r in rows])
    eps = np.zeros(N_EPS)
    for law, sl in ((0, list(THRUST_EPS)), (1, list(POWER_EPS))):
        base = np.array([c[law][0] for c in cols])
        design_m = np.array([c[law][1:][sl] for c in cols])
        y = targets[:, law]
        w = 1.0 / np.abs(y)
        sol, *_ = np.linalg.lstsq(design_m * w[:, None], (y - base) * w, rcond=None)
        eps[sl] = sol
    return eps


def evaluate(rows: list[dict[str, Any]], corrections: dict[str, np.ndarray]) -> list[dict]:
    """Per row: the surrogate's and the BEM's ratio to the sinusoid and absolute means,
    and their relative errors (fractions)."""
    out = []
    for r in rows:
        t, p, ts, ps = predict(r, corrections)
        bt, bp = r["thrust"][-1], r["power"][-1]
        bts, bps = r["sine_thrust"][-1], r["sine_power"][-1]
        out.append(
            {
                "family": r["family"],
                "aspect_ratio": r["aspect_ratio"],
                "split": r["split"],
                "shape": r["shape"],
                "amplitude": r["amplitude"],
                "k": r["k"],
                "bem_thrust_ratio": bt / bts,
                "bem_power_ratio": bp / bps,
                "thrust_ratio_error": (t / ts) / (bt / bts) - 1.0,
                "power_ratio_error": (p / ps) / (bp / bps) - 1.0,
                "thrust_error": t / bt - 1.0,
                "power_error": p / bp - 1.0,
                "sine_thrust_error": ts / bts - 1.0,
                "sine_power_error": ps / bps - 1.0,
                "settling_thrust": abs(r["thrust"][-1] / r["thrust"][-2] - 1.0),
                "settling_power": abs(r["power"][-1] / r["power"][-2] - 1.0),
            }
        )
    return out


def summary(evaluated: list[dict], split: str = "held_out") -> dict[str, Any]:
    """Largest |error| per family and AR over the rows of ``split``."""
    keys = ("thrust_ratio_error", "power_ratio_error", "thrust_error", "power_error",
            "sine_thrust_error", "sine_power_error")  # fmt: skip
    out: dict[str, Any] = {}
    for r in evaluated:
        if r["split"] != split:
            continue
        fam = out.setdefault(r["family"], {})
        cell = fam.setdefault(f"{r['aspect_ratio']:g}", {k: 0.0 for k in keys} | {"n": 0})
        cell["n"] += 1
        for k in keys:
            cell[k] = max(cell[k], abs(r[k]))
    return out


def fit_gait(
    aspect_ratios: tuple[float, ...],
    runs: Path,
    n_fit: int,
    n_held: int,
    cycles: int,
    resolution: str = "rl",
    save: Path | None = None,
    report: Path | None = None,
    run_bem: bool = True,
    fit_all: bool = False,
) -> dict[str, Any]:
    """Run the missing BEM samples (unless ``run_bem`` is False), fit every family, and
    write the coefficient file (``save``) and the fit report (``report``).

    The shipped factors are the fit's for the families of :data:`FIT_ON_RL` (all with
    ``fit_all`` or another ``resolution``), zeros (the theory) for the others; the report
    gives the held-out errors of both variants."""
    rows = [r for ar in aspect_ratios for fam in FAMILIES for r in design(fam, ar, n_fit, n_held)]
    t0 = time.perf_counter()
    if run_bem:
        samples = run_samples(rows, runs, cycles, resolution)
    else:
        samples = read_json(runs)
    wanted = {float(a) for a in aspect_ratios}
    failed = [s for s in samples if "failed" in s and s["aspect_ratio"] in wanted]
    samples = [s for s in samples if s["aspect_ratio"] in wanted and "failed" not in s]
    fitted = {}
    for fam in FAMILIES:
        fit_rows = [s for s in samples if s["family"] == fam and s["split"] == "fit"]
        fitted[fam] = fit_family(fit_rows)
    chosen = FAMILIES if (fit_all or resolution != "rl") else FIT_ON_RL
    corrections = {f: (fitted[f] if f in chosen else np.zeros(N_EPS)) for f in FAMILIES}
    evaluated = evaluate(samples, corrections)
    theory = evaluate(samples, {f: np.zeros(N_EPS) for f in FAMILIES})
    all_fitted = evaluate(samples, fitted)
    result = {
        "what": "fitted factors of the gait families' laws (solver.laws.gait_laws)",
        "coefficients": COEFFS,
        "resolution": resolution,
        "cycles": cycles,
        "aspect_ratios": list(aspect_ratios),
        "n_fit": n_fit,
        "n_held_out": n_held,
        "families": {
            fam: {
                "fitted": fam in chosen,
                "eps": dict(zip(EPS_NAMES, map(float, eps), strict=True)),
                "eps_fitted": dict(zip(EPS_NAMES, map(float, fitted[fam]), strict=True)),
            }
            for fam, eps in corrections.items()
        },
        "failed_samples": [
            {
                k: s[k]
                for k in ("family", "aspect_ratio", "split", "shape", "amplitude", "k", "failed")
            }
            for s in failed
        ],  # fmt: skip
        "held_out_max_error": summary(evaluated),
        "fit_max_error": summary(evaluated, "fit"),
        "held_out_max_error_theory": summary(theory),
        "held_out_max_error_all_fitted": summary(all_fitted),
        "seconds": time.perf_counter() - t0,
    }
    if save is not None:
        atomic_write_json(save, {k: result[k] for k in ("what", "coefficients", "resolution",
                                 "aspect_ratios", "families", "held_out_max_error")})  # fmt: skip
    if report is not None:
        atomic_write_json(report, {**result, "rows": evaluated})
    return result


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``swimenv fit-gait``."""
    p = add_subcommand(subparsers, "fit-gait", "fit the gait families' surrogate laws", __doc__)
    p.add_argument("--aspect-ratio", type=float_arg(0.5, 20.0), nargs="+",
                   default=list(ASPECT_RATIOS), help="ARs, fitted together")  # fmt: skip
    p.add_argument("--n-fit", type=int_arg(3, 1000), default=16, help="fit gaits a family/AR")
    p.add_argument("--n-held", type=int_arg(0, 1000), default=8, help="held-out gaits")
    p.add_argument("--cycles", type=int_arg(2, 100, "the last cycle is compared with the one "
                   "before"), default=6, help="BEM cycles per run (the last is used)")  # fmt: skip
    p.add_argument("--resolution", default="rl", help="BEM preset (default rl)")
    p.add_argument("--runs", type=Path, default=Path("runs/fit_gait/samples.json"),
                   help="BEM samples file (created, or resumed)")  # fmt: skip
    p.add_argument("--no-bem", action="store_true", help="refit the stored samples only")
    p.add_argument("--fit-all", action="store_true",
                   help="ship the fit of every family (default: FIT_ON_RL only on rl)")  # fmt: skip
    p.add_argument("--save", type=Path, default=None, help="write the coefficient file here")
    p.add_argument("--report", type=Path, default=None, help="write the fit report here")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    result = fit_gait(
        tuple(args.aspect_ratio), args.runs, args.n_fit, args.n_held, args.cycles,
        args.resolution, args.save, args.report, run_bem=not args.no_bem, fit_all=args.fit_all,
    )  # fmt: skip
    for fam, entry in result["families"].items():
        eps = " ".join(f"{k} {v:+.3f}" for k, v in entry["eps"].items())
        print(f"{fam:12s} ({'fitted' if entry['fitted'] else 'theory'}) {eps}")
        for ar, cell in result["held_out_max_error"].get(fam, {}).items():
            tr, pr = 100 * cell["thrust_ratio_error"], 100 * cell["power_ratio_error"]
            ta, pa = 100 * cell["thrust_error"], 100 * cell["power_error"]
            print(f"  AR {ar:>4s} held-out max |error|: ratio to the sinusoid T {tr:.1f} % "
                  f"P {pr:.1f} %; absolute T {ta:.1f} % P {pa:.1f} %")  # fmt: skip
    return 0
