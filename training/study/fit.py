"""Refit the scaling-law constants c1..c6 to a sweep and draw the paper's figures.

    swimenv fit --sweep runs/study --name bem --save solver/data/bem.json

Reads the finished cases of a sweep (``training/study/sweep.py``), fits
``solver.laws.scaling.fit_coefficients`` at each 3D-correction level (added mass only; plus the
circulatory correction; plus the elliptic vortex-ring factor), saves the full-level set as a
coefficient set the env loads by name (``coefficients="bem"`` when saved to
``solver/data/bem.json``), and writes ``study.json`` and PNGs under ``--out``:
C_T and C_P against k coloured by AR (the paper's Fig. 6), C_T,dyn* and C_P,dyn* against their
scaling predictions with the slope-one line and +/-5 % bands (Fig. 9), and the edge-on view of
the C_T*(phi2*, phi3*) and C_P*(phi5*, phi6*) planes (Appendix C).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver.laws.scaling import (
    CORRECTION_LEVELS,
    NUMERICAL,
    ScalingCoefficients,
    fit_coefficients,
    scaling_terms,
)
from training.common.cases import scan_cases
from training.common.cli import add_subcommand, output_dir_arg
from training.common.io import (
    OutputPathError,
    atomic_savefig,
    atomic_write_json,
    atomic_write_text,
    output_lock,
    prepare_output_dir,
)
from training.common.tables import add_row, new_table, print_tables

__all__ = ["fit_sweep", "register"]


def _arrays(records: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    keys = ("k", "St", "aspect_ratio", "C_T", "C_P", "amplitude", "wall_time")
    return {key: np.array([float(r[key]) for r in records]) for key in keys}


def fit_sweep(
    sweep_dir: str | Path,
    out_dir: str | Path | None = None,
    name: str = "bem",
    save: str | Path | None = None,
    plots: bool = True,
) -> dict[str, Any]:
    """Fit c1..c6 to the sweep's cruise records, write ``study.json`` and the figures.

    Case files are read with :func:`training.common.cases.read_case`: a file that is not a
    valid record is skipped, named on stderr, and counted (``skipped_files``). Returns the
    study summary: fitted set vs NUMERICAL, collapse per correction level (max
    and RMS deviation in the dynamic-pressure form, as fractions of full scale), the share
    of the added-mass-only deviation each further correction removes, cruise k and St
    ranges, and the sweep's total wall time. The sweep folder, the set's name and every
    output path are checked (and the output folder locked) before anything is read.
    """
    if not Path(sweep_dir).is_dir():
        raise NotADirectoryError(f"{sweep_dir}: no such sweep folder (give the --out of a sweep)")
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
        raise ValueError(f"name must be letters, digits, '_', '.', '-' (a file name), got {name!r}")
    if save is not None:
        if Path(save).is_dir():
            raise OutputPathError(f"{save}: is a folder: give the coefficient file's path")
        prepare_output_dir(Path(save).parent)
    out = Path(out_dir) if out_dir is not None else Path(sweep_dir)
    with output_lock(out, "swimenv fit"):
        return _fit(sweep_dir, out, name, save, plots)


def _fit(sweep_dir, out: Path, name: str, save, plots: bool) -> dict[str, Any]:
    valid, bad = scan_cases(sweep_dir)
    for _, why in bad:
        print(f"fit: skipped {why}", file=sys.stderr)
    if bad:
        n_files = len(valid) + len(bad)
        print(f"fit: skipped {len(bad)} of {n_files} case files (not valid records)",
              file=sys.stderr)  # fmt: skip
    records = [r for r in valid if r["status"] == "ok"]
    if len(records) < 6:
        raise ValueError(f"{sweep_dir}: only {len(records)} finished cases; need at least 6")
    data = _arrays(records)
    solver = sorted({r["solver"] for r in records})
    resolution = sorted({str(r["resolution"]) for r in records})
    source = f"fit to {len(records)} cruise cases of {sweep_dir} (solver {solver}, {resolution})"
    fits = {
        level: fit_coefficients(data, name=name, source=source, level=level)
        for level in CORRECTION_LEVELS
    }
    fitted, report = fits["full"]
    base = fits["added_mass"][1]
    shares = {}
    for label, attr in (("thrust", "thrust_max_dev"), ("power", "power_max_dev")):
        d0 = getattr(base, attr)
        d1 = getattr(fits["circulatory"][1], attr)
        d2 = getattr(fits["full"][1], attr)
        shares[label] = {
            "added_mass_only_max_dev": d0,
            "removed_by_circulatory": (d0 - d1) / d0 if d0 > 0 else 0.0,
            "removed_by_elliptic": (d1 - d2) / d0 if d0 > 0 else 0.0,
        }
    study = {
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "sweep": str(sweep_dir),
        "n_cases": len(records),
        "n_failed": len(valid) - len(records),
        "skipped_files": [str(path) for path, _ in bad],
        "solver": solver,
        "resolution": resolution,
        "coefficients": fitted.to_dict(),
        "paper_numerical": NUMERICAL.to_dict(),
        "collapse": {level: rep.to_dict() for level, (_, rep) in fits.items()},
        "correction_shares": shares,
        "k_range": [float(data["k"].min()), float(data["k"].max())],
        "St_range": [float(data["St"].min()), float(data["St"].max())],
        "paper_k_range": [0.27, 1.35],
        "paper_St_range": [0.1, 0.32],
        "total_wall_time_s": float(data["wall_time"].sum()),
    }
    atomic_write_json(out / "study.json", study, indent=1, sort_keys=True)
    # the set's own file format (ScalingCoefficients.save), through the atomic writer
    text = json.dumps(fitted.to_dict(), indent=2) + "\n"
    atomic_write_text(out / f"{name}.json", text)
    if save is not None:
        atomic_write_text(save, text)
    if plots:
        what = f"{len(records)} BEM cases, {'/'.join(resolution)} preset"
        study["figures"] = [str(p) for p in _figures(data, fitted, out, what)]
    _print(study, fitted)
    return study


def _print(study: dict[str, Any], fitted: ScalingCoefficients) -> None:
    table = new_table(
        f"scaling-law refit to {study['n_cases']} cases ({study['solver']})",
        ["set", *(f"c{i}" for i in range(1, 7))], first_left=True,
    )  # fmt: skip
    add_row(table, "fit", *(f"{v:.4g}" for v in fitted.thrust + fitted.power))
    add_row(table, "paper NUMERICAL", *(f"{v:.4g}" for v in NUMERICAL.thrust + NUMERICAL.power))
    col = new_table(
        "collapse (dynamic-pressure form, fraction of full scale)",
        ("level", "thrust max", "thrust rms", "power max", "power rms"),
    )
    for level, rep in study["collapse"].items():
        add_row(
            col,
            level,
            f"{rep['thrust_max_dev']:.2%}",
            f"{rep['thrust_rms_dev']:.2%}",
            f"{rep['power_max_dev']:.2%}",
            f"{rep['power_rms_dev']:.2%}",
        )
    print_tables([table, col], 80)
    print(
        f"cruise k {study['k_range'][0]:.3f}-{study['k_range'][1]:.3f} (paper 0.27-1.35), "
        f"St {study['St_range'][0]:.3f}-{study['St_range'][1]:.3f} (paper 0.1-0.32)"
    )


def _figures(
    data: dict[str, np.ndarray], fitted: ScalingCoefficients, out: Path, what: str = ""
) -> list[Path]:
    """The study's three figures in ``out``, each titled with ``what`` (cases, preset)."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    ar = data["aspect_ratio"]
    norm = LogNorm(vmin=ar.min(), vmax=max(ar.max(), ar.min() * 1.01))
    cmap = colormaps["viridis"]
    terms = scaling_terms(data["k"], data["St"], ar)
    inv_am = (ar + 1) / ar
    ct_star, cp_star = data["C_T"] * inv_am, data["C_P"] * inv_am
    dyn = 2 * data["St"] ** 2
    ct_pred = fitted.c1 + fitted.c2 * terms["phi2"] + fitted.c3 * terms["phi3"]
    cp_pred = fitted.c4 + fitted.c5 * terms["phi5"] + fitted.c6 * terms["phi6"]
    paths = []

    def new(ncols: int):
        fig = Figure(figsize=(5 * ncols, 4.2), dpi=110, layout="constrained")
        FigureCanvasAgg(fig)
        return fig, fig.subplots(1, ncols)

    fig, (a1, a2) = new(2)
    for ax, y, label in ((a1, data["C_T"], "C_T"), (a2, data["C_P"], "C_P")):
        sc = ax.scatter(data["k"], y, c=ar, cmap=cmap, norm=norm, s=18, edgecolors="k", lw=0.3)
        ax.set(xlabel="k = f c / U", ylabel=label)
    fig.colorbar(sc, ax=(a1, a2), label="AR")
    fig.suptitle(f"cruise thrust and power coefficients vs reduced frequency ({what})")
    paths.append(out / "coefficients_vs_k.png")
    atomic_savefig(fig, paths[-1])

    fig, (a1, a2) = new(2)
    for ax, meas, pred, label in (
        (a1, dyn * ct_star, dyn * ct_pred, "C_T,dyn*"),
        (a2, dyn * cp_star, dyn * cp_pred, "C_P,dyn*"),
    ):
        sc = ax.scatter(pred, meas, c=ar, cmap=cmap, norm=norm, s=18, edgecolors="k", lw=0.3)
        lim = np.array([0, 1.05 * max(pred.max(), meas.max())])
        ax.plot(lim, lim, "k-", lw=1)
        full = np.abs(pred).max()
        for sign in (-1, 1):
            ax.plot(lim, lim + sign * 0.05 * full, "k--", lw=0.6)
        ax.set(xlabel=f"scaling prediction of {label}", ylabel=label, xlim=lim, ylim=lim)
    fig.colorbar(sc, ax=(a1, a2), label="AR")
    fig.suptitle(f"collapse: slope-one line and +/-5 % of full scale ({what})")
    paths.append(out / "collapse_dynamic.png")
    atomic_savefig(fig, paths[-1])

    # Appendix C: each law is a plane; seen edge-on, residual from the plane vs position along it
    fig, (a1, a2) = new(2)
    for ax, y, pred, label in (
        (a1, ct_star, ct_pred, "C_T* - plane(phi2*, phi3*)"),
        (a2, cp_star, cp_pred, "C_P* - plane(phi5*, phi6*)"),
    ):
        sc = ax.scatter(pred, y - pred, c=ar, cmap=cmap, norm=norm, s=18, edgecolors="k", lw=0.3)
        ax.axhline(0, color="k", lw=1)
        for sign in (-1, 1):
            ax.axhline(sign * 0.05 * np.abs(pred).max(), color="k", ls="--", lw=0.6)
        ax.set(xlabel="position in the plane (fitted value)", ylabel=label)
    fig.colorbar(sc, ax=(a1, a2), label="AR")
    fig.suptitle(f"edge-on view of the thrust and power planes, Appendix C ({what})")
    paths.append(out / "planes_edge_on.png")
    atomic_savefig(fig, paths[-1])
    return paths


def register(subparsers) -> None:
    """Add the ``fit`` subcommand to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "fit",
        "refit c1..c6 to a sweep, report the collapse, draw the paper's figures", __doc__,
    )  # fmt: skip
    p.add_argument("--sweep", required=True, help="sweep output folder (with cases/)")
    p.add_argument(
        "--out",
        type=output_dir_arg,
        default=None,
        help="folder for study.json and PNGs (default: sweep)",
    )
    p.add_argument("--name", default="bem", help="name of the fitted coefficient set")
    p.add_argument(
        "--save", default=None, help="also save the set here (e.g. solver/data/bem.json)"
    )
    p.add_argument("--no-plots", action="store_true", help="no figures")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    fit_sweep(args.sweep, args.out, args.name, args.save, plots=not args.no_plots)
    return 0


if __name__ == "__main__":
    from training.cli import run_command

    parser = argparse.ArgumentParser(prog="python -m training.study.fit")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(["fit", *sys.argv[1:]])
    sys.exit(run_command("python -m training.study.fit", args.func, args))
