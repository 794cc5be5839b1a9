"""Where the boundary layer's drag misses come from: the flat-plate reference lines, Green's
closure against them, and NACA 0012 on our inviscid edge speed against NeuralFoil's own.

Run: ``python benchmarks/bl_drag_diagnosis.py``. Prints the tables and writes
``benchmarks/results/bl_drag_diagnosis.json``. Flat plate (U = 1 m/s, nu = 1e-6, tripped
at Re_x 3e4 unless stated): the local laws of Schlichting, (2 log10 Re_x - 0.65)^-2.3, White,
0.455 / ln^2(0.06 Re_x), and Karman-Schoenherr (its total 0.242 / CF^1/2 = log10(Re CF),
differentiated), the totals of ITTC-1957, 0.075 / (log10 Re - 2)^2, and Karman-Schoenherr;
Green's plate against each, how much the start (H at the trip, the trip's Re_x) moves it,
and the totals of a line scaled uniformly from Schlichting's (the joint 3 % goals). NACA
0012 at 0 deg (c = 0.1 m, 64 panels a side, upper surface, Cd = 2 x Squire-Young of it):
the default march (e^9, Green, short bubbles) on our inviscid edge speed and on
NeuralFoil 0.3.3's viscous one (``results/neuralfoil_naca0012_bl.json``, run outside the
project), and at Re 3e6 tripped at NeuralFoil's transition. The same march on the
displacement-coupled edge speed: ``benchmarks/bl_interaction.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from outputs import add_out_argument
from scipy.integrate import solve_ivp
from scipy.interpolate import interp1d
from scipy.optimize import brentq

from solver.panel.edge_velocity import naca0012_edge_velocity
from solver.viscous.boundary_layer import solve_surface, squire_young
from training.common.io import atomic_write_json

RESULTS = Path(__file__).parent / "results"
NU, CHORD, RE_X = 1.0e-6, 0.1, (1e6, 3e6, 1e7, 3e7, 1e8)


def schlichting(r: float) -> float:
    """Schlichting's local turbulent flat-plate Cf at Re_x ``r``."""
    return (2.0 * np.log10(r) - 0.65) ** -2.3


def ittc(r: float) -> float:
    """ITTC-1957 line (a total friction coefficient) at Re ``r``."""
    return 0.075 / (np.log10(r) - 2.0) ** 2


def ks_total(r: float) -> float:
    """Karman-Schoenherr total CF at Re ``r`` (0.242 / CF^1/2 = log10(Re CF))."""
    return brentq(lambda c: 0.242 / c**0.5 - np.log10(r * c), 1e-4, 0.05)


def ks_local(r: float) -> float:
    """Local Cf of Karman-Schoenherr, d(Re CF)/dRe at Re_x ``r`` (central difference)."""
    h = 1e-4
    return (ks_total(r * (1 + h)) * r * (1 + h) - ks_total(r * (1 - h)) * r * (1 - h)) / (2 * h * r)


def references() -> list[dict]:
    """The reference lines and their ratios at the Reynolds numbers RE_X."""
    rows = []
    for r in RE_X:
        white = 0.455 / np.log(0.06 * r) ** 2
        rows.append({"re": r, "white_over_schlichting": white / schlichting(r) - 1.0,
                     "ks_local_over_schlichting": ks_local(r) / schlichting(r) - 1.0,
                     "ks_total_over_ittc": ks_total(r) / ittc(r) - 1.0})  # fmt: skip
    return rows


def green_plate(trip_re: float = 3e4, h0: float = 1.4) -> list[dict]:
    """Green's flat plate against the references at RE_X (trip at Re_x ``trip_re``)."""
    s = np.r_[0.0, np.geomspace(1e-5, 100.0, 700)]
    bl = solve_surface(s, np.ones_like(s), NU, trip=trip_re * NU, h_transition=h0)
    rows = []
    for r in RE_X:
        i = int(np.argmin(abs(s / NU - r)))
        rx, total = s[i] / NU, 2.0 * bl.theta[i] / s[i]
        lg = np.log10(bl.theta[i] / NU)
        ks_rt = 1.0 / (17.08 * lg**2 + 25.11 * lg + 6.012)
        rows.append({"re": r, "cf_over_schlichting": bl.Cf[i] / schlichting(rx) - 1.0,
                     "cf_over_ks_at_re_theta": bl.Cf[i] / ks_rt - 1.0,
                     "total_over_ittc": total / ittc(rx) - 1.0,
                     "total_over_ks_total": total / ks_total(rx) - 1.0})  # fmt: skip
    return rows


def scaled_schlichting_totals(offset: float, trip_re: float = 3e4) -> list[float]:
    """Total / ITTC - 1 at RE_X of a plate whose turbulent Cf is (1 + ``offset``) x
    Schlichting's at its equivalent Re_x (laminar Blasius theta at the trip)."""
    rx = np.geomspace(1e3, 1e9, 4000)
    rt = np.r_[0.0, np.cumsum(0.25 * np.diff(rx) * (schlichting(rx[1:]) + schlichting(rx[:-1])))]
    rx_of_rt = interp1d(rt, rx)

    def rhs(x: float, y: np.ndarray) -> list[float]:
        return [(1.0 + offset) * 0.5 * schlichting(float(rx_of_rt(y[0] / (1.0 + offset))))]

    sol = solve_ivp(rhs, (trip_re, RE_X[-1]), [0.664 * trip_re**0.5], t_eval=RE_X, rtol=1e-8)
    return [2.0 * y / x / ittc(x) - 1.0 for x, y in zip(sol.t, sol.y[0], strict=True)]


def naca_arc(x_over_c: np.ndarray) -> np.ndarray:
    """Arc length (m) from the leading edge of the NACA 0012 surface at ``x_over_c``."""
    xx = 1.0 - np.cos(np.linspace(0.0, 0.5 * np.pi, 4001))
    yy = 0.6 * (0.2969 * xx**0.5 - 0.126 * xx - 0.3516 * xx**2 + 0.2843 * xx**3 - 0.1015 * xx**4)
    arc = np.r_[0.0, np.cumsum(np.hypot(np.diff(xx), np.diff(yy)))]
    return CHORD * np.interp(x_over_c, xx, arc)


def naca(ref: dict) -> list[dict]:
    """NACA 0012, 0 deg: Cd error and x_tr on our inviscid and on NeuralFoil's edge speed."""
    x, s, u = naca0012_edge_velocity(64, chord=CHORD)
    xs = np.r_[0.0, ref["x_over_c"]]
    s_nf = naca_arc(xs)
    kw = {"on_laminar_separation": "transition"}
    rows = []
    for case in (c for c in ref["cases"] if c["alpha_deg"] == 0.0):
        re, nu = case["reynolds"], CHORD / case["reynolds"]
        row = {"re": re, "cd_neuralfoil": case["cd"], "xtr_neuralfoil": case["xtr_upper"]}
        u_nf = np.r_[0.0, case["upper"]["ue/vinf"]]
        for name, (ss, uu, xx) in (
            ("inviscid", (s, u, x / CHORD)),
            ("neuralfoil_ue", (s_nf, u_nf, xs)),
        ):
            bl = solve_surface(ss, uu, nu, **kw)
            row[f"{name}_flags"] = list(bl.flags)
            if bl.attached:
                row[f"{name}_cd_error"] = 2.0 * squire_young([bl], CHORD, 1.0) / case["cd"] - 1.0
                row[f"{name}_xtr"] = float(np.interp(bl.s_transition, ss, xx))
        if re == 3e6:
            trip = float(np.interp(case["xtr_upper"] * CHORD, x, s))
            bl = solve_surface(s, u, nu, trip=trip, transition="none")
            row["inviscid_tripped_at_nf_xtr_cd_error"] = (
                2.0 * squire_young([bl], CHORD, 1.0) / case["cd"] - 1.0
            )
        rows.append(row)
    return rows


def build_parser():
    """The command line: ``--out``."""
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_out_argument(parser, "bl_drag_diagnosis.json")
    return parser


def main(argv: list[str] | None = None) -> None:
    """Print the tables and write the JSON."""
    args = build_parser().parse_args(argv)
    out = {"references": references(), "green_plate": green_plate(),
           "green_plate_h0_1.6": green_plate(h0=1.6), "green_plate_trip_1e4": green_plate(1e4),
           "scaled_schlichting_total_over_ittc": {f"{e:+.3f}": scaled_schlichting_totals(e)
                                                  for e in (-0.048, -0.03, -0.014, 0.0)},
           "naca0012_0deg": naca(json.loads((RESULTS / "neuralfoil_naca0012_bl.json").read_text())),
           "re_x": list(RE_X)}  # fmt: skip
    for key in ("references", "green_plate", "green_plate_h0_1.6", "green_plate_trip_1e4"):
        print(key)
        for row in out[key]:
            print(
                "  "
                + "  ".join(f"{k} {v:+.4f}" if k != "re" else f"Re {v:.0e}" for k, v in row.items())
            )
    print("uniformly scaled Schlichting line, total / ITTC - 1 at", list(RE_X))
    for k, v in out["scaled_schlichting_total_over_ittc"].items():
        print(f"  offset {k}: " + " ".join(f"{t:+.4f}" for t in v))
    print("NACA 0012, 0 deg")
    for row in out["naca0012_0deg"]:
        print("  " + "  ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                               for k, v in row.items()))  # fmt: skip
    atomic_write_json(args.out, out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
