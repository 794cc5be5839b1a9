"""Where the panel method's slow convergence in the chordwise panel count comes from ->
bem_spatial_order.json (--out).

The 2D case of ``benchmarks/bem_2d_convergence.py`` (NACA 0012 at AR 1000 with 6 strips,
half-cosine, A* 0.05, k 0.5, fixed velocity, 4 cycles, the linear near wake in the wake
convected at U, te_factor 1) converges at order 0.65 in N in C_P. Its pieces, each under N
refinement:

* ``steady``: lift, pitching moment (about the leading edge) and Kutta-Joukowski lift of
  the section at 4 deg, ours (:func:`solver.panel.steady.steady_wing`, AR 1000) against an
  independent 2D Hess-Smith panel method written here (constant sources plus one vortex,
  equal trailing-edge tangential speeds, cosine spacing, up to 1600 panels a side);
* ``kutta``: the steady section with the two Kutta conditions (the jump of mu at the
  trailing-edge centroids, or extrapolated to the trailing edge);
* ``gradient``: :meth:`PanelMesh.surface_gradient` on analytic fields sampled at the
  centroids against their exact tangential gradient (mid strip), half-cosine and cosine;
* ``unsteady``: the cycle-mean C_P split into its quasi-steady velocity part
  rho (|V_on|^2 - |Q|^2)/2 and its -rho d mu/dt part, each summed over nested chordwise
  bins (the panels of the coarsest mesh, so every bin holds the same surface at every N),
  and the first harmonic of the bound circulation of the mid strip (Kelvin: the shed
  vorticity). ``--kutta`` picks the Kutta condition of the unsteady runs.

Run: ``python benchmarks/bem_spatial_order.py [--parts steady gradient unsteady]
[--n 20 40 80] [--workers 2]`` (steady and gradient about a minute, the unsteady runs
3-6 min each on one core); parts not rerun are kept from an existing ``--out`` file.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from outputs import add_out_argument  # noqa: E402

from training.common.io import atomic_write_json  # noqa: E402

C, K, AMPLITUDE, CYCLES, STEPS = 0.1, 0.5, 0.05, 4, 200
ALPHA_DEG = 4.0
PARTS = ("steady", "kutta", "gradient", "unsteady")
#: Nested bins (x/c edges of the 20-panel half-cosine mesh's panels, grouped).
BIN_EDGES = (0, 5, 15, 18, 19, 20)


def order(values: list[float], ratio: float = 2.0) -> float | None:
    """Observed order of the last three values of a sequence refined by ``ratio``."""
    if len(values) < 3:
        return None
    d1, d2 = values[-2] - values[-3], values[-1] - values[-2]
    if d1 * d2 <= 0 or abs(d2) >= abs(d1):
        return None
    return math.log(d1 / d2) / math.log(ratio)


def hess_smith(n: int, alpha_deg: float, thickness: float = 0.12) -> tuple[float, float]:
    """Independent 2D Hess-Smith solution of a NACA 00xx section: (C_l, C_m about the LE,
    nose-up positive as ours); ``n`` cosine-spaced panels a side."""
    from solver.panel.geometry import naca00_half_thickness

    xs = 0.5 * (1 - np.cos(np.pi * np.arange(n + 1) / n))
    yt = naca00_half_thickness(xs, thickness)
    yt[0] = yt[-1] = 0.0
    X = np.concatenate([xs[::-1], xs[1:]])  # TE, lower surface, LE, upper surface, TE
    Y = np.concatenate([-yt[::-1], yt[1:]])
    xm, ym = 0.5 * (X[:-1] + X[1:]), 0.5 * (Y[:-1] + Y[1:])
    dx, dy = np.diff(X), np.diff(Y)
    length, th = np.hypot(dx, dy), np.arctan2(dy, dx)
    a = np.deg2rad(alpha_deg)
    c, s = np.cos(th)[None, :], np.sin(th)[None, :]
    xr, yr = xm[:, None] - X[None, :-1], ym[:, None] - Y[None, :-1]
    xl, yl = xr * c + yr * s, -xr * s + yr * c
    r1, r2 = np.hypot(xl, yl), np.hypot(xl - length[None, :], yl)
    beta = np.arctan2(yl, xl - length[None, :]) - np.arctan2(yl, xl)
    np.fill_diagonal(beta, np.pi)
    lr = np.log(r1 / r2)
    np.fill_diagonal(lr, 0.0)
    us, vs = lr / (2 * np.pi), beta / (2 * np.pi)  # unit source, panel frame
    glob = [(us * c - vs * s, us * s + vs * c), (vs * c + us * s, vs * s - us * c)]
    nrm = np.column_stack([-np.sin(th), np.cos(th)])
    tan = np.column_stack([np.cos(th), np.sin(th)])
    (su, sv), (vu, vv) = glob
    an, at = su * nrm[:, :1] + sv * nrm[:, 1:], su * tan[:, :1] + sv * tan[:, 1:]
    bn = (vu * nrm[:, :1] + vv * nrm[:, 1:]).sum(1)
    bt = (vu * tan[:, :1] + vv * tan[:, 1:]).sum(1)
    m = X.size - 1
    mat, rhs = np.zeros((m + 1, m + 1)), np.zeros(m + 1)
    mat[:m, :m], mat[:m, m] = an, bn
    rhs[:m] = -(np.cos(a) * nrm[:, 0] + np.sin(a) * nrm[:, 1])
    mat[m, :m], mat[m, m] = at[0] + at[-1], bt[0] + bt[-1]
    rhs[m] = -(np.cos(a) * (tan[0, 0] + tan[-1, 0]) + np.sin(a) * (tan[0, 1] + tan[-1, 1]))
    sol = np.linalg.solve(mat, rhs)
    vt = at @ sol[:m] + bt * sol[m] + np.cos(a) * tan[:, 0] + np.sin(a) * tan[:, 1]
    fx, fy = -(1 - vt**2) * length * nrm[:, 0], -(1 - vt**2) * length * nrm[:, 1]
    return float(fy.sum() * np.cos(a) - fx.sum() * np.sin(a)), float(np.sum(xm * fy - ym * fx))


def steady_part(ns: list[int]) -> dict:
    """Steady C_L, C_M (LE) and C_L,KJ of ours under N refinement, and the Hess-Smith answer."""
    from solver.panel.geometry import Resolution
    from solver.panel.steady import steady_wing

    keys = ("CL", "CM_le")
    ref = {n: dict(zip(keys, hess_smith(n, ALPHA_DEG), strict=True)) for n in (400, 800, 1600)}
    rows = []
    for n in ns:
        r = steady_wing(1000.0, ALPHA_DEG, Resolution(n, 6, 2, chordwise="half_cosine"))
        rows.append({"n_chord": n, "CL": r.CL, "CM_le": r.CM, "CL_kj": r.CL_kj})
        print("steady", rows[-1], flush=True)
    best = ref[1600]
    return {
        "alpha_deg": ALPHA_DEG,
        "independent_hess_smith_2d": ref,
        "ours_ar1000": rows,
        "order": {q: order([r[q] for r in rows]) for q in ("CL", "CM_le", "CL_kj")},
        "finest_vs_independent": {q: rows[-1][q] / best[q] - 1 for q in ("CL", "CM_le")},
        "note": "AR 1000 lowers the 2D lift slope by about 2/AR = 0.2 %",
    }


def kutta_part(ns: list[int]) -> dict:
    """Steady C_L, C_M and C_L,KJ with each Kutta condition under N refinement: the jump of
    mu at the centroids half a trailing-edge panel upstream (``panel``) against the jump
    extrapolated to the trailing edge along the last two centroids (``extrapolated``)."""
    from solver.panel.geometry import Resolution
    from solver.panel.steady import steady_wing

    out: dict = {}
    for kind in ("panel", "extrapolated"):
        rows = []
        for n in ns:
            res = Resolution(n, 6, 2, chordwise="half_cosine")
            r = steady_wing(1000.0, ALPHA_DEG, res, kutta=kind)
            rows.append({"n_chord": n, "CL": r.CL, "CM_le": r.CM, "CL_kj": r.CL_kj})
        out[kind] = {"rows": rows, "order": {q: order([r[q] for r in rows]) for q in rows[0]
                                              if q != "n_chord"}}  # fmt: skip
        print("kutta", kind, out[kind]["order"], flush=True)
    return out


def gradient_errors(n: int, spacing: str) -> dict:
    """Max and area-mean error (x c) of the surface gradient of sin(3x/c) + cos(2y/c) on the
    mid strip, at the leading edge (x < 0.05 c) and near the trailing edge (x > 0.9 c)."""
    from solver.panel.geometry import Resolution, wing_mesh

    m = wing_mesh(1000.0, Resolution(n, 6, 2, chordwise=spacing), C, 0.12)
    sl = slice(3 * 2 * n, 4 * 2 * n)
    p, nrm = m.centroids, m.normals[sl]
    g = m.surface_gradient(np.sin(3 * p[:, 0] / C) + np.cos(2 * p[:, 1] / C))[sl]
    q = p[sl]
    exact = np.column_stack(
        [3 / C * np.cos(3 * q[:, 0] / C), -2 / C * np.sin(2 * q[:, 1] / C), np.zeros(len(q))]
    )
    exact -= np.sum(exact * nrm, axis=1)[:, None] * nrm
    err = np.linalg.norm(g - exact, axis=1) * C
    x, area = q[:, 0] / C, m.areas[sl]
    return {"max": float(err.max()), "mean": float(err @ area / area.sum()),
            "leading_edge_max": float(err[x < 0.05].max()),
            "trailing_edge_max": float(err[x > 0.9].max())}  # fmt: skip


def gradient_part(ns: list[int]) -> dict:
    """Surface-gradient errors and their orders on both spacings."""
    out: dict = {"field": "sin(3x/c) + cos(2y/c)"}
    for sp in ("half_cosine", "cosine"):
        rows = [{"n_chord": n, **gradient_errors(n, sp)} for n in ns]
        keys = ("max", "mean", "leading_edge_max", "trailing_edge_max")
        orders = {k: math.log2(rows[-2][k] / rows[-1][k]) for k in keys}
        out[sp] = {"rows": rows, "order_last_pair": orders}
        print("gradient", sp, orders, flush=True)
    return out


def unsteady_point(n: int, kutta: str) -> dict:
    """One 2D run with the power split into its pieces, summed over nested chordwise bins."""
    import numba

    from solver.bem import Resolution, Swimmer
    from solver.panel.kinematics import bdf2_derivative

    numba.set_num_threads(1)
    pieces: list = []

    class Split(Swimmer):
        """The Swimmer with the loads phase's two pressure parts recorded per panel."""

        def _loads(self, pose, von, mu, nstep):
            mesh = self.mesh
            q = von - np.einsum("pk,pk->p", von, mesh.normals)[:, None] * mesh.normals
            q = q + mesh.surface_gradient(mu)
            dmu = bdf2_derivative(self._hist, self.t, mu)  # before the phase updates it
            arm = pose.rate * mesh.areas * np.einsum("pk,pk->p", mesh.normals, self._omega_cross_r)
            v2, q2 = np.einsum("pk,pk->p", von, von), np.einsum("pk,pk->p", q, q)
            qs = 0.5 * self.density * (v2 - q2)
            pieces.append((qs * arm, -self.density * dmu * arm))
            return super()._loads(pose, von, mu, nstep)

    start = time.perf_counter()
    res = Resolution(n, 6, 2, chordwise="half_cosine")
    sw = Split(1000.0, 0.0, chord=C, mode="fixed_velocity", speed=C / K, resolution=res,
               steps_per_cycle=STEPS, free_wake_cycles=1.0, thickness=0.12, te_factor=1.0,
               near_wake="linear", wake_model="convected", kutta=kutta)  # fmt: skip
    gamma: list = []
    sw.add_step_callback(lambda s, rec: gamma.append(float(s.circulation()[0][3])))
    for _ in range(CYCLES):
        st = sw.run_cycle(1.0, AMPLITUDE)
    scale = sw.density * sw.s_p * (AMPLITUDE * C) ** 2 * (C / K)  # f = 1 Hz
    qs, dm = (np.mean([p[i] for p in pieces[-STEPS:]], axis=0) / scale for i in (0, 1))
    wing = 6 * 2 * n  # strips only (the caps carry nothing at AR 1000)
    per_loop = [a[:wing].reshape(6, 2 * n).sum(0).reshape(40, n // 20).sum(1) for a in (qs, dm)]
    bins = [a[:20][::-1] + a[20:] for a in per_loop]  # LE to TE, both sides
    g1 = 2 * np.mean(np.array(gamma[-STEPS:]) * np.exp(-2j * np.pi * np.arange(STEPS) / STEPS))
    x20 = 1 - np.cos(0.5 * np.pi * np.arange(21) / 20)
    return {
        "n_chord": n, "kutta": kutta, "C_T": st.C_T, "C_P": st.C_P,
        "C_P_quasi_steady": float(qs.sum()), "C_P_dmu_dt": float(dm.sum()),
        "bins": [{"x_over_c": [float(x20[a]), float(x20[b])],
                  "quasi_steady": float(bins[0][a:b].sum()), "dmu_dt": float(bins[1][a:b].sum())}
                 for a, b in zip(BIN_EDGES[:-1], BIN_EDGES[1:], strict=True)],
        "gamma_mid_strip_first_harmonic": {"amplitude": float(abs(g1)),
                                           "phase_rad": float(np.angle(g1))},
        "wall_time": time.perf_counter() - start,
    }  # fmt: skip


def unsteady_summary(rows: list[dict]) -> dict:
    """Observed orders of C_P, its two parts, each bin's total and the circulation."""
    out = {q: order([r[q] for r in rows]) for q in ("C_T", "C_P", "C_P_quasi_steady", "C_P_dmu_dt")}
    out["bins"] = [
        order([r["bins"][b]["quasi_steady"] + r["bins"][b]["dmu_dt"] for r in rows])
        for b in range(len(BIN_EDGES) - 1)
    ]
    g = [r["gamma_mid_strip_first_harmonic"] for r in rows]
    out["gamma_amplitude"] = order([x["amplitude"] for x in g])
    out["gamma_phase"] = order([x["phase_rad"] for x in g])
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS))
    ap.add_argument("--n", nargs="+", type=int, default=[20, 40, 80],
                    help="chordwise panels of the unsteady runs (multiples of 20)")  # fmt: skip
    ap.add_argument("--kutta", choices=("extrapolated", "panel"), default="extrapolated")
    ap.add_argument("--workers", type=int, default=1)
    add_out_argument(ap, "bem_spatial_order.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Run the parts, print them and write the JSON (other parts of ``--out`` kept)."""
    args = build_parser().parse_args(argv)
    if any(n % 20 or n < 20 for n in args.n):
        raise SystemExit(f"--n must be multiples of 20 (the nested bins), got {args.n}")
    out: dict = json.loads(args.out.read_text()) if args.out.exists() else {}
    out["case"] = {"aspect_ratio": 1000.0, "amplitude": AMPLITUDE, "k": K, "cycles": CYCLES,
                   "steps_per_cycle": STEPS, "thickness": 0.12, "chordwise": "half_cosine",
                   "near_wake": "linear", "wake_model": "convected", "te_factor": 1.0}  # fmt: skip
    if "steady" in args.parts:
        out["steady"] = steady_part([20, 40, 80, 160])
    if "kutta" in args.parts:
        out["kutta_steady"] = kutta_part([20, 40, 80, 160])
    if "gradient" in args.parts:
        out["gradient"] = gradient_part([20, 40, 80, 160])
    if "unsteady" in args.parts:
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futs = [pool.submit(unsteady_point, n, args.kutta) for n in args.n]
            rows = [f.result() for f in futs]
        for r in rows:
            print("unsteady", {k: v for k, v in r.items() if k != "bins"}, flush=True)
        out.setdefault("unsteady", {})[args.kutta] = {"rows": rows, "order": unsteady_summary(rows)}
    atomic_write_json(args.out, out, indent=1)
    return out


if __name__ == "__main__":
    main()
