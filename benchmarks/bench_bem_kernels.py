"""Benchmark of the steady-BEM kernels: body-matrix assembly, LU, kernel throughput.

Run: ``python benchmarks/bench_bem_kernels.py``. Prints a table and writes
``bem_kernels.json`` (in ``benchmarks/results/local/`` unless ``--out`` says otherwise).
Every timing is the median of repeated runs after a warm-up (numba compilation
excluded); DGEMM is measured in the same run so kernel
throughput can be compared with the machine's dense floating-point rate.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numba
import numpy as np
import scipy.linalg as sla
from outputs import add_out_argument

from solver.bem import BodySystem, mesh_quads
from solver.panel.geometry import resolve_resolution, wing_mesh
from solver.panel.kernels import influence_matrices, panel_data
from solver.panel.velocity import ring_velocity


def _median_time(fun, repeats: int) -> float:
    fun()  # warm-up (compilation, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def dgemm_gflops(n: int = 2000, repeats: int = 5) -> float:
    """Measured float64 matrix-multiply rate (2 n^3 flops per product)."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    t = _median_time(lambda: a @ b, repeats)
    return 2 * n**3 / t / 1e9


def bench_preset(name: str, aspect_ratio: float = 2.0, repeats: int = 5) -> dict:
    """Assembly (D and S), LU and the whole BodySystem build for one resolution preset."""
    mesh = wing_mesh(aspect_ratio, name)
    n = mesh.n_panels
    pdat = panel_data(mesh_quads(mesh))
    idx = np.arange(n)
    t_asm = _median_time(lambda: influence_matrices(mesh.centroids, pdat, self_idx=idx), repeats)
    t_exact = _median_time(
        lambda: influence_matrices(mesh.centroids, pdat, self_idx=idx, far_factor=np.inf),
        max(2, repeats // 2),
    )
    t_far = _median_time(
        lambda: influence_matrices(mesh.centroids, pdat, self_idx=idx, far_factor=0.0),
        repeats,
    )
    d, _ = influence_matrices(mesh.centroids, pdat, self_idx=idx)
    t_lu = _median_time(lambda: sla.lu_factor(d, check_finite=False), repeats)
    t_total = _median_time(lambda: BodySystem.from_mesh(mesh), repeats)
    rhs = np.ones(n)
    lu = sla.lu_factor(d)
    t_solve = _median_time(lambda: sla.lu_solve(lu, rhs, check_finite=False), 20)
    pairs = n * n
    return {
        "preset": name,
        "resolution": vars(resolve_resolution(name)),
        "aspect_ratio": aspect_ratio,
        "n_panels": n,
        "assembly_s": t_asm,
        "lu_s": t_lu,
        "assembly_plus_lu_s": t_asm + t_lu,
        "body_system_build_s": t_total,
        "lu_solve_one_rhs_s": t_solve,
        "pairs_per_s_mixed": pairs / t_asm,
        "pairs_per_s_exact": pairs / t_exact,
        "pairs_per_s_far_field": pairs / t_far,
    }


def bench_biot_savart(n_points: int = 4000, n_rings: int = 4000, repeats: int = 5) -> float:
    """Vortex-ring velocity throughput in segment interactions per second."""
    rng = np.random.default_rng(1)
    base = rng.uniform(-1, 1, size=(n_rings, 1, 3))
    quads = base + 0.05 * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    pts = rng.uniform(-1, 1, size=(n_points, 3))
    mu = rng.normal(size=n_rings)
    t = _median_time(lambda: ring_velocity(pts, quads, mu, core=0.01), repeats)
    return 4 * n_points * n_rings / t


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_out_argument(ap, "bem_kernels.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Run all benchmarks, print a summary and write the JSON result file."""
    args = build_parser().parse_args(argv)
    gf = dgemm_gflops()
    presets = [bench_preset("coarse", repeats=20), bench_preset("paper")]
    bs = bench_biot_savart()
    for p in presets:
        # influences per second relative to the dense flop rate: how many DGEMM flops
        # one exact/mixed panel influence costs on this machine
        p["dgemm_flops_per_pair_mixed"] = gf * 1e9 / p["pairs_per_s_mixed"]
        p["dgemm_flops_per_pair_exact"] = gf * 1e9 / p["pairs_per_s_exact"]
        p["pairs_per_s_over_dgemm_flops_mixed"] = p["pairs_per_s_mixed"] / (gf * 1e9)
    result = {
        "machine": {
            "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "numba": numba.__version__,
        },
        "dgemm_gflops": gf,
        "presets": presets,
        "biot_savart_segments_per_s": bs,
        "biot_savart_over_dgemm_flops": bs / (gf * 1e9),
        "target": "paper assembly + LU < 0.5 s on 2 cores",
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"DGEMM {gf:.1f} GFLOP/s; Biot-Savart {bs / 1e6:.0f} M segment interactions/s")
    for p in presets:
        print(
            f"{p['preset']:>6}: n={p['n_panels']:5d}  assembly {p['assembly_s'] * 1e3:7.1f} ms"
            f"  LU {p['lu_s'] * 1e3:7.1f} ms  total {p['assembly_plus_lu_s'] * 1e3:7.1f} ms"
            f"  | {p['pairs_per_s_mixed'] / 1e6:6.1f} M pairs/s mixed,"
            f" {p['pairs_per_s_exact'] / 1e6:5.1f} M exact,"
            f" {p['pairs_per_s_far_field'] / 1e6:6.1f} M far"
            f"  | {p['dgemm_flops_per_pair_mixed']:.0f} DGEMM flops per pair"
        )
    return result


if __name__ == "__main__":
    main()
