"""Cost of one surface of the integral boundary layer: numba kernel vs the scipy version.

Run: ``python benchmarks/bench_boundary_layer.py [--calls 3000]``. Prints a table and
writes ``benchmarks/results/boundary_layer_speed.json``. The stations are the panel
centroids of the upper surface of a 2D NACA 0012 at 0 deg from the steady panel solver
(as tests/test_boundary_layer.py builds it; 20 and 106 panels a side give 20 and 100
stations to x/c = 0.99), with the default model (White's Thwaites fit, e^9 transition,
Green's lag-entrainment): 3e5 (laminar separation; and as a short bubble, transition behind
it), 3e6 (e^N transition, turbulent to the trailing edge) and 3e6 tripped at x/c = 0.05 (a
long turbulent march). ``march_surface`` is timed alone (outputs preallocated) and through
``solve_surface_nb`` (input checks and allocation); every figure is the median of single
calls after a warm-up (numba compilation excluded), scipy's of fewer calls.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba
import numpy as np
from outputs import add_out_argument

from solver.panel.edge_velocity import naca0012_edge_velocity
from solver.viscous.boundary_layer import solve_surface
from solver.viscous.boundary_layer_nb import march_surface, options_codes, solve_surface_nb
from training.common.io import atomic_write_json

CHORD = 0.1
# surfaces per BEM time step (8 strips x 2 sides) and steps per cycle of the rl preset
SURFACES_PER_STEP, STEPS_PER_CYCLE = 16, 35


def naca0012_upper(nc: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, s, U_e of the 2D NACA 0012 at 0 deg, ``nc`` panels a side (c = 0.1 m, 1 m/s)."""
    return naca0012_edge_velocity(nc, chord=CHORD)


def median_us(fun, calls: int) -> float:
    """Median wall time of one call of ``fun`` in microseconds, after 3 warm-up calls."""
    for _ in range(3):
        fun()
    times = np.empty(calls)
    for i in range(calls):
        t0 = time.perf_counter()
        fun()
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def bench_case(
    x: np.ndarray, s: np.ndarray, u: np.ndarray, re: float, trip_xc, calls: int, bubble: bool
):
    """Timings and agreement of the kernel and scipy on one surface line."""
    nu = CHORD / re
    lsep = "transition" if bubble else "stop"
    codes = options_codes("white", "e_n", 9.0, "green", lsep)
    trip = None if trip_xc is None else float(np.interp(trip_xc * CHORD, x, s))
    t = np.inf if trip is None else trip
    cf, theta, h = np.empty_like(s), np.empty_like(s), np.empty_like(s)
    state, s_tr, s_sep = march_surface(s, u, nu, t, cf, theta, h, *codes)
    bl = solve_surface(s, u, nu, trip=trip, on_laminar_separation=lsep)
    ok = np.isfinite(bl.theta) & (bl.theta > 0.0)
    kernel = median_us(lambda: march_surface(s, u, nu, t, cf, theta, h, *codes), calls)
    wrapper = median_us(
        lambda: solve_surface_nb(s, u, nu, trip, on_laminar_separation=lsep), calls // 3
    )
    scipy_us = median_us(
        lambda: solve_surface(s, u, nu, trip=trip, on_laminar_separation=lsep),
        max(5, calls // 300),
    )
    return {
        "n_stations": int(s.size),
        "re": re,
        "trip_x_over_c": trip_xc,
        "bubble": bubble,
        "state": int(state),
        "x_transition_over_c": float(np.interp(s_tr, s, x) / CHORD) if s_tr == s_tr else None,
        "x_separation_over_c": float(np.interp(s_sep, s, x) / CHORD) if s_sep == s_sep else None,
        "max_rel_theta_vs_scipy": float(np.max(np.abs(theta[ok] / bl.theta[ok] - 1.0))),
        "kernel_us": kernel,
        "wrapper_us": wrapper,
        "scipy_us": scipy_us,
        "speedup_kernel_vs_scipy": scipy_us / kernel,
        "kernel_ms_per_bem_cycle": kernel * SURFACES_PER_STEP * STEPS_PER_CYCLE / 1e3,
    }


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000, help="kernel calls per figure")
    add_out_argument(parser, "boundary_layer_speed.json")
    return parser


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark, print the table, write the JSON; returns the results."""
    args = build_parser().parse_args(argv)
    lines = [naca0012_upper(20), naca0012_upper(106)]  # 20 and 100 stations
    rows = []
    for x, s, u in lines:
        for re, trip_xc, bubble in ((3e5, None, False), (3e5, None, True), (3e6, None, False),
                                    (3e6, 0.05, False)):  # fmt: skip
            rows.append(bench_case(x, s, u, re, trip_xc, args.calls, bubble))
    print("n    Re     trip  state  kernel us  wrapper us  scipy us  speedup  |dtheta|/theta")
    for r in rows:
        trip = "-" if r["trip_x_over_c"] is None else f"{r['trip_x_over_c']:.2f}"
        trip = "bub" if r["bubble"] else trip
        print(
            f"{r['n_stations']:<4d} {r['re']:.0e}  {trip:>4s}  {r['state']:5d}  "
            f"{r['kernel_us']:9.1f}  {r['wrapper_us']:10.1f}  {r['scipy_us']:8.0f}  "
            f"{r['speedup_kernel_vs_scipy']:7.0f}  {r['max_rel_theta_vs_scipy']:.1e}"
        )
    result = {
        "machine": {
            "python": platform.python_version(),
            "numba": numba.__version__,
            "numpy": np.__version__,
            "cpu_count": os.cpu_count(),
            "load_average_at_start": list(os.getloadavg()),
            "note": "single-threaded kernel; the load average counts other jobs on the box",
        },
        "surfaces_per_bem_step": SURFACES_PER_STEP,
        "bem_steps_per_cycle": STEPS_PER_CYCLE,
        "cases": rows,
    }
    atomic_write_json(args.out, result)
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
