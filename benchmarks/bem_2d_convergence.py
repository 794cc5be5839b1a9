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

Run: ``python benchmarks/bem_2d_convergence.py [--workers 2]`` (about 10 min of one core).
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from outputs import add_out_argument  # noqa: E402

from training.common.io import atomic_write_json  # noqa: E402

C, K, AMPLITUDE, CYCLES = 0.1, 0.5, 0.05, 4

#: path -> list of (n_chord, steps per cycle, spacing, thickness, te_factor)
PATHS: dict[str, list[tuple]] = {
    "family": [(n, s, "half_cosine", 0.12, 0.4)
               for n, s in ((16, 20), (28, 35), (40, 50), (56, 70), (80, 100))],
    "cosine": [(n, s, "cosine", 0.12, 0.4) for n, s in ((28, 35), (40, 50), (56, 70), (80, 100))],
    "thin": [(n, s, "half_cosine", 0.04, 0.4) for n, s in ((40, 50), (56, 70), (80, 100))],
    "dt_converged": [(n, s, "half_cosine", 0.12, 0.4)
                     for n, s in ((40, 100), (40, 200), (56, 140), (80, 200))],
    "kutta_panel": [(40, 50, "half_cosine", 0.12, te) for te in (0.1, 0.01)],
}  # fmt: skip


def run_point(n_chord: int, steps: int, spacing: str, thickness: float, te: float) -> dict:
    """One fixed-velocity 2D run: C_T, C_P and C_P against Garrick's."""
    import numba

    from solver.bem import Resolution, Swimmer
    from solver.laws.theory import garrick_leading_edge

    numba.set_num_threads(1)
    start = time.perf_counter()
    res = Resolution(n_chord, 6, 2, chordwise=spacing)
    sw = Swimmer(1000.0, 0.0, chord=C, mode="fixed_velocity", speed=C / K, resolution=res,
                 steps_per_cycle=steps, free_wake_cycles=1.0, thickness=thickness,
                 te_factor=te)  # fmt: skip
    for _ in range(CYCLES):
        st = sw.run_cycle(1.0, AMPLITUDE)
    g_cp = float(garrick_leading_edge(K)[1])
    return {"n_chord": n_chord, "steps_per_cycle": steps, "chordwise": spacing,
            "kutta": sw.kutta_condition, "thickness": thickness, "te_factor": te,
            "C_T": st.C_T, "C_P": st.C_P, "C_P_garrick": g_cp, "C_P_error": st.C_P / g_cp - 1,
            "wall_time": time.perf_counter() - start}  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=1)
    add_out_argument(ap, "bem_2d_convergence.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Run the refinement paths, print the errors and write the JSON; returns the results."""
    args = build_parser().parse_args(argv)
    jobs = [(path, point) for path, points in PATHS.items() for point in points]
    # longest first, so the pool ends together
    jobs.sort(key=lambda j: -(j[1][0] ** 2) * j[1][1])
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [(path, pool.submit(run_point, *point)) for path, point in jobs]
        out: dict = {"case": {"aspect_ratio": 1000.0, "amplitude": AMPLITUDE, "k": K},
                     "paths": {p: [] for p in PATHS}}  # fmt: skip
        for path, fut in futures:
            out["paths"][path].append(fut.result())
    for path, rows in out["paths"].items():
        rows.sort(key=lambda r: (r["n_chord"], r["steps_per_cycle"], -r["te_factor"]))
        line = ", ".join(f"{r['n_chord']}/{r['steps_per_cycle']}: {r['C_P_error']:+.2%}"
                         for r in rows)  # fmt: skip
        print(f"{path:13s} {line}")
    atomic_write_json(args.out, out, indent=1)
    return out


if __name__ == "__main__":
    main()
