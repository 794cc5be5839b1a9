"""NACA 0012 profile drag and transition with the viscous-inviscid interaction, against
NeuralFoil, beside the same march on the inviscid edge speed.

Run: ``python benchmarks/bl_interaction.py --out benchmarks/results/bl_interaction.json``
(the committed reference; the default writes beside it). Prints the table and the JSON.
The section (c = 0.1 m, 64 panels a side, the mid strip of an aspect-ratio-1000 wing of
the steady panel solver) at 0 and 4 deg, chord Reynolds numbers 1e5-3e6; Cd by
Squire-Young; coupled by transpiration (:func:`solver.panel.viscous_interaction.
coupled_section`, tolerance 1e-4 U_inf on the edge speed) with one relaxation setting for
every case, by the direct iteration (the default march: e^9, Green, short bubbles) and by
the quasi-simultaneous coupling (the two-equation layer with the interaction law, also at
48, 96 and 128 panels a side). Reference: NeuralFoil 0.3.3
(``results/neuralfoil_naca0012_bl.json``, run outside the project). Also, for the direct
coupling, the coupled and the inviscid upper edge speed against NeuralFoil's viscous one
(max and rms difference over x/c 0.1-0.95) and the adverse gradient dU_e/dx over x/c
0.48-0.61 (where the diagnosis found ours 29 % steeper).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from outputs import add_out_argument

from solver.panel.viscous_interaction import (
    InteractionNotConverged,
    coupled_section,
    section_panels,
    split_surfaces,
)
from training.common.io import atomic_write_json

RESULTS = Path(__file__).parent / "results"
CHORD = 0.1  # m, section_panels' default
SETTINGS = {"coupling": "direct", "relaxation": 0.1, "anderson": 10, "max_iter": 200,
            "tol": 1e-4}  # fmt: skip
QS_SETTINGS = {"coupling": "quasi_simultaneous", "relaxation": 0.5, "max_iter": 200,
               "tol": 1e-4}  # the defaults  # fmt: skip
QS_CASES = ((0.0, 1e5), (0.0, 3e5), (0.0, 1e6), (0.0, 3e6), (4.0, 1e5), (4.0, 3e5),
            (4.0, 1e6), (4.0, 3e6))  # fmt: skip
QS_GRIDS = (48, 96, 128)
QS_GRID_CASES = ((0.0, 1e5), (0.0, 3e5), (0.0, 1e6), (0.0, 3e6), (4.0, 1e6))
SENSITIVITY = {"relax_thetas 10": ({"relax_thetas": 10.0}, 64),
               "relax_thetas 40": ({"relax_thetas": 40.0}, 64),
               "48 panels a side": ({}, 48), "96 panels a side": ({}, 96),
               "128 panels a side": ({}, 128)}  # fmt: skip


def _speed_rows(p, r, case: dict) -> dict:
    """Upper edge speed, coupled and inviscid, against NeuralFoil's at its x points."""
    xs = np.asarray(case["__x"])
    u_nf = np.asarray(case["upper"]["ue/vinf"])
    m = (xs > 0.1) & (xs < 0.95)
    g_nf = (np.interp(0.61, xs, u_nf) - np.interp(0.48, xs, u_nf)) / 0.13
    out = {}
    for name, q in (("coupled", r.qs), ("inviscid", r.qs_inviscid)):
        _, ((_, x, _, uu), _) = split_surfaces(p, q)
        u = np.interp(xs, x[1:] / p.chord, uu[1:])
        out[f"{name}_ue_max_diff"] = float(np.max(np.abs(u[m] - u_nf[m])))
        out[f"{name}_ue_rms_diff"] = float(np.sqrt(np.mean((u[m] - u_nf[m]) ** 2)))
        g = (np.interp(0.61, xs, u) - np.interp(0.48, xs, u)) / 0.13
        out[f"{name}_gradient_over_neuralfoil"] = float(g / g_nf)
    return out


def run_case(p, case: dict) -> dict:
    """Inviscid and coupled figures of one NeuralFoil case."""
    re, cd_nf, xtr_nf = case["reynolds"], case["cd"], case["xtr_upper"]
    row = {"alpha_deg": case["alpha_deg"], "re": re, "cd_neuralfoil": cd_nf,
           "xtr_neuralfoil": xtr_nf}  # fmt: skip
    t0 = time.perf_counter()
    for name, coupled in (("inviscid", False), ("coupled", True)):
        try:
            r = coupled_section(case["alpha_deg"], re, panels=p, coupled=coupled, **SETTINGS)
            row[f"{name}_converged"] = True
        except InteractionNotConverged as e:
            r = e.section
            row[f"{name}_converged"] = False
            tail = r.history[-20:]
            cds = [c for c, _ in tail if np.isfinite(c)]
            xts = [x for _, x in tail if x is not None]
            if cds:
                row[f"{name}_last20_cd_error_range"] = [min(cds) / cd_nf - 1, max(cds) / cd_nf - 1]
            if xts:
                row[f"{name}_last20_xtr_range"] = [min(xts), max(xts)]
        row[f"{name}_iterations"] = r.iterations
        if r.residuals:
            row[f"{name}_residual"] = r.residuals[-1]
        row[f"{name}_flags_upper"] = list(r.upper.flags)
        row[f"{name}_flags_lower"] = list(r.lower.flags)
        row[f"{name}_cd_error"] = float(r.cd / cd_nf - 1.0) if np.isfinite(r.cd) else None
        row[f"{name}_xtr_upper"] = r.xtr_upper
        row[f"{name}_xtr_error"] = None if r.xtr_upper is None else r.xtr_upper - xtr_nf
    row["seconds_loaded_box"] = time.perf_counter() - t0
    row.update(_speed_rows(p, r, case))
    return row


def qs_row(p, case: dict) -> dict:
    """Quasi-simultaneous figures of one NeuralFoil case on the panels ``p``."""
    re, cd_nf, xtr_nf = case["reynolds"], case["cd"], case["xtr_upper"]
    t0 = time.perf_counter()
    try:
        r = coupled_section(case["alpha_deg"], re, panels=p, **QS_SETTINGS)
        ok = True
    except InteractionNotConverged as e:
        r, ok = e.section, False
    row = {"alpha_deg": case["alpha_deg"], "re": re, "n_chord": p.n_chord,
           "cd_neuralfoil": cd_nf, "xtr_neuralfoil": xtr_nf, "converged": ok,
           "iterations": r.iterations, "residual": r.residuals[-1], "cd": r.cd,
           "cd_error": float(r.cd / cd_nf - 1.0) if np.isfinite(r.cd) else None,
           "cd_wake": r.cd_wake,
           "cd_wake_error": None if r.cd_wake is None else r.cd_wake / cd_nf - 1.0,
           "xtr_upper": r.xtr_upper, "xtr_lower": r.xtr_lower,
           "xtr_error": None if r.xtr_upper is None else r.xtr_upper - xtr_nf,
           "flags_upper": list(r.upper.flags), "flags_lower": list(r.lower.flags),
           "h_te_upper": float(r.upper.H[-1]), "h_te_lower": float(r.lower.H[-1]),
           "cd_last5_spread": float(np.ptp([c for c, _ in r.history[-5:]])),
           "seconds_loaded_box": time.perf_counter() - t0}  # fmt: skip
    if r.upper.s_laminar_separation is not None:
        row["x_separation_upper"] = float(
            np.interp(r.upper.s_laminar_separation, r.upper.s, r.x_upper) / CHORD
        )
    return row


def build_parser():
    """The command line: ``--out``."""
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_out_argument(parser, "bl_interaction.json")
    return parser


def main(argv: list[str] | None = None) -> None:
    """Print the table and write the JSON."""
    args = build_parser().parse_args(argv)
    ref = json.loads((RESULTS / "neuralfoil_naca0012_bl.json").read_text())
    rows = []
    for alpha in (0.0, 4.0):
        p = section_panels(alpha)
        for case in (c for c in ref["cases"] if c["alpha_deg"] == alpha):
            row = run_case(p, {**case, "__x": ref["x_over_c"]})
            rows.append(row)
            print("  ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                            for k, v in row.items()), flush=True)  # fmt: skip
    sens = []
    for label, (kw, nc) in SENSITIVITY.items():
        for alpha, re in ((0.0, 1e6), (0.0, 3e6), (4.0, 1e6)):
            case = next(c for c in ref["cases"] if (c["alpha_deg"], c["reynolds"]) == (alpha, re))
            r = coupled_section(alpha, re, panels=section_panels(alpha, nc), **SETTINGS, **kw)
            sens.append({"variant": label, "alpha_deg": alpha, "re": re,
                         "iterations": r.iterations, "cd_error": r.cd / case["cd"] - 1.0,
                         "xtr_error": r.xtr_upper - case["xtr_upper"],
                         "xtr_laminar_separation": float(np.interp(
                             r.upper.s_laminar_separation, r.upper.s, r.x_upper)) / CHORD
                         if r.upper.s_laminar_separation is not None else None})  # fmt: skip
            print(sens[-1], flush=True)
    find = {(c["alpha_deg"], c["reynolds"]): c for c in ref["cases"]}
    qs_rows, qs_grid = [], []
    for alpha in (0.0, 4.0):
        p = section_panels(alpha)
        for key in (k for k in QS_CASES if k[0] == alpha):
            qs_rows.append(qs_row(p, find[key]))
            print("qs", qs_rows[-1], flush=True)
    for nc in QS_GRIDS:
        for alpha in (0.0, 4.0):
            p = section_panels(alpha, nc)
            for key in (k for k in QS_GRID_CASES if k[0] == alpha):
                qs_grid.append(qs_row(p, find[key]))
                print("qs grid", qs_grid[-1], flush=True)
    out = {"settings": SETTINGS, "sensitivity": sens, "reference": ref["source"], "cases": rows,
           "quasi_simultaneous": {"settings": QS_SETTINGS, "n_chord": 64, "cases": qs_rows,
                                  "grid": qs_grid},
           "note": "cases/sensitivity: the direct coupling (Thwaites/Green march); "
                   "quasi_simultaneous: the two-equation layer with the interaction law. "
                   "Cd = Squire-Young of both surfaces at x/c 0.99; x_tr upper surface x/c; "
                   "seconds on a loaded shared 2-core box"}  # fmt: skip
    atomic_write_json(args.out, out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
