"""2D convergence of the BEM against Garrick -> bem_2d_convergence.json (--out).

AR 1000 (6 strips), A* 0.05, fixed velocity at k = 0.5 (f 1 Hz, c 0.1 m), 4 cycles: the
cycle-mean C_P against Garrick's flat-plate value along several refinement paths, to find
where the panel method's slow convergence comes from:

* ``family``: panels and steps refined together (steps = 1.25 n_chord, half-cosine, 12 %
  thick, Kutta panel 0.4 U dt), the path of ``benchmarks/bem_reference.py``;
* ``cosine``: the same with cosine spacing (the panel Kutta condition);
* ``thin``: the family with a 4 % thick section;
* ``dt_converged``: each mesh at about 4x the family's steps;
* ``kutta_panel``: 40 panels at 50 steps with a shorter attached Kutta panel (0.1, 0.01 U dt).

The near-wake paths (``near_wake="linear"``: the wake's newest steps as a linear-doublet
sheet, ``te_factor`` 1; against the attached constant panel of 0.4 U dt), each in the wake
convected at U (no roll-up: the reference row C_T 1.572, C_P 4.076 of an independent 2D
solver) and the free wake (Krasny core 0.05 c; that solver's free row, core 0.02 c: C_T
1.51, C_P 3.72):

* ``convected_dt_constant`` / ``convected_dt_linear``: 40 panels, 50 to 400 steps;
* ``convected_n_linear`` / ``convected_n_constant``: 20, 40, 80 panels at 200 steps;
* ``free_dt_constant`` / ``free_dt_linear``: the free wake, 40 panels, 50 to 200 steps.

Each path's summary gives the observed order and the Richardson estimate of its last three
points (where the refinement ratio is constant). Run: ``python
benchmarks/bem_2d_convergence.py [--workers 2] [--paths NAME ...]`` (the old paths about 10
min of one core, the near-wake ones about 2 h); with ``--paths`` the other paths of an
existing ``--out`` file are kept.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from outputs import add_out_argument  # noqa: E402

from training.common.io import atomic_write_json  # noqa: E402

C, K, AMPLITUDE, CYCLES = 0.1, 0.5, 0.05, 4

LINEAR = {"near_wake": "linear"}  # te_factor 1.0 in the point
CONVECTED = {"wake_model": "convected"}

#: path -> list of (n_chord, steps per cycle, spacing, thickness, te_factor[, numerics])
PATHS: dict[str, list[tuple]] = {
    "family": [(n, s, "half_cosine", 0.12, 0.4)
               for n, s in ((16, 20), (28, 35), (40, 50), (56, 70), (80, 100))],
    "cosine": [(n, s, "cosine", 0.12, 0.4) for n, s in ((28, 35), (40, 50), (56, 70), (80, 100))],
    "thin": [(n, s, "half_cosine", 0.04, 0.4) for n, s in ((40, 50), (56, 70), (80, 100))],
    "dt_converged": [(n, s, "half_cosine", 0.12, 0.4)
                     for n, s in ((40, 100), (40, 200), (56, 140), (80, 200))],
    "kutta_panel": [(40, 50, "half_cosine", 0.12, te) for te in (0.1, 0.01)],
    "convected_dt_constant": [(40, s, "half_cosine", 0.12, 0.4, CONVECTED)
                              for s in (50, 100, 200, 400)],
    "convected_dt_linear": [(40, s, "half_cosine", 0.12, 1.0, {**CONVECTED, **LINEAR})
                            for s in (50, 100, 200, 400)],
    "convected_n_linear": [(n, 200, "half_cosine", 0.12, 1.0, {**CONVECTED, **LINEAR})
                           for n in (20, 40, 80)],
    "convected_n_constant": [(n, 200, "half_cosine", 0.12, 0.4, CONVECTED) for n in (20, 40, 80)],
    "free_dt_constant": [(40, s, "half_cosine", 0.12, 0.4) for s in (50, 100, 200)],
    "free_dt_linear": [(40, s, "half_cosine", 0.12, 1.0, LINEAR) for s in (50, 100, 200)],
}  # fmt: skip
#: The independent 2D solver's converged NACA 0012 (A* 0.05, k 0.5), per wake model.
REFERENCE = {"convected": {"C_T": 1.572, "C_P": 4.076}, "free": {"C_T": 1.51, "C_P": 3.72}}


def run_point(
    n_chord: int,
    steps: int,
    spacing: str,
    thickness: float,
    te: float,
    numerics: dict | None = None,
) -> dict:
    """One fixed-velocity 2D run: C_T, C_P and C_P against Garrick's (``numerics``: further
    :class:`solver.bem.Numerics` fields, the near wake and the wake model)."""
    import numba

    from solver.bem import Resolution, Swimmer
    from solver.laws.theory import garrick_leading_edge

    numba.set_num_threads(1)
    start = time.perf_counter()
    res = Resolution(n_chord, 6, 2, chordwise=spacing)
    sw = Swimmer(1000.0, 0.0, chord=C, mode="fixed_velocity", speed=C / K, resolution=res,
                 steps_per_cycle=steps, free_wake_cycles=1.0, thickness=thickness,
                 te_factor=te, **(numerics or {}))  # fmt: skip
    st = None
    for _ in range(CYCLES):
        prev, st = st, sw.run_cycle(1.0, AMPLITUDE)
    g_cp = float(garrick_leading_edge(K)[1])
    num = sw.numerics
    row = {"n_chord": n_chord, "steps_per_cycle": steps, "chordwise": spacing,
           "kutta": sw.kutta_condition, "thickness": thickness, "te_factor": te,
           "C_T": st.C_T, "C_P": st.C_P, "C_P_garrick": g_cp, "C_P_error": st.C_P / g_cp - 1,
           "wall_time": time.perf_counter() - start}  # fmt: skip
    if numerics:  # the near-wake paths: their numerics and how periodic the last cycle is
        row.update(near_wake=num.near_wake, wake_model=num.wake_model,
                   near_wake_rows=num.near_wake_rows, near_wake_subrows=num.near_wake_subrows,
                   C_T_last_cycle_change=st.C_T - prev.C_T,
                   C_P_last_cycle_change=st.C_P - prev.C_P)  # fmt: skip
    print(json.dumps(row), flush=True)  # progress of a long run, one line a point
    return row


def summarize(rows: list[dict]) -> dict | None:
    """Observed order and Richardson estimate of C_T and C_P from the last three points of
    a path refined by a constant ratio (in steps or in panels); None if it is not one."""
    if len(rows) < 3:
        return None
    a, b, c = rows[-3:]
    for key in ("steps_per_cycle", "n_chord"):
        r1, r2 = b[key] / a[key], c[key] / b[key]
        other = "n_chord" if key == "steps_per_cycle" else "steps_per_cycle"
        if r1 > 1 and abs(r1 - r2) < 1e-12 and a[other] == b[other] == c[other]:
            break
    else:
        return None
    out: dict = {"refined": key, "ratio": r1}
    wake = c.get("wake_model", "free")
    for q in ("C_T", "C_P"):
        d1, d2 = b[q] - a[q], c[q] - b[q]
        ok = d1 * d2 > 0 and abs(d2) < abs(d1)
        p = math.log(d1 / d2) / math.log(r1) if ok else None
        # an order below 1/2 is no asymptotic range: no extrapolation from it
        est = c[q] + d2 / (r1**p - 1) if ok and p >= 0.5 else None
        out[q] = {
            "order": p,
            "richardson": est,
            "richardson_vs_finest": None if est is None else est / c[q] - 1,
            "finest_vs_reference": c[q] / REFERENCE[wake][q] - 1,
            "richardson_vs_reference": None if est is None else est / REFERENCE[wake][q] - 1,
        }
    return out  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument(
        "--paths",
        nargs="+",
        choices=sorted(PATHS),
        default=None,
        help="run only these paths (the others of an existing --out file are kept)",
    )
    add_out_argument(ap, "bem_2d_convergence.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Run the refinement paths, print the errors and write the JSON; returns the results."""
    args = build_parser().parse_args(argv)
    names = args.paths or list(PATHS)
    jobs = [(path, point) for path in names for point in PATHS[path]]
    # longest first, so the pool ends together
    jobs.sort(key=lambda j: -(j[1][0] ** 2) * j[1][1])
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        runs: dict = {}  # a point shared by two paths runs once
        for _, point in jobs:
            key = json.dumps(point, sort_keys=True)
            if key not in runs:
                runs[key] = pool.submit(run_point, *point)
        futures = [(path, runs[json.dumps(point, sort_keys=True)]) for path, point in jobs]
        out: dict = {"case": {"aspect_ratio": 1000.0, "amplitude": AMPLITUDE, "k": K},
                     "reference_2d": REFERENCE, "paths": {}, "summary": {}}  # fmt: skip
        if args.paths and args.out.exists():  # keep the paths not rerun
            old = json.loads(args.out.read_text())
            out["paths"].update(old.get("paths", {}))
            out["summary"].update(old.get("summary", {}))
        for p in names:
            out["paths"][p] = []
        for path, fut in futures:
            out["paths"][path].append(dict(fut.result()))
    for path in names:
        rows = out["paths"][path]
        rows.sort(key=lambda r: (r["n_chord"], r["steps_per_cycle"], -r["te_factor"]))
        out["summary"][path] = summarize(rows)
        line = ", ".join(f"{r['n_chord']}/{r['steps_per_cycle']}: {r['C_P_error']:+.2%}"
                         for r in rows)  # fmt: skip
        print(f"{path:13s} {line}")
    atomic_write_json(args.out, out, indent=1)
    return out


if __name__ == "__main__":
    main()
