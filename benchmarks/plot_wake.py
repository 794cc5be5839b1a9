"""Picture of the 3D wake the BEM sheds: the README's wake figure.

Run: ``python benchmarks/plot_wake.py`` (about 15-30 s on two busy cores). Runs the
self-propelled BEM (AR 2, Li 0.1, coarse mesh, 30 steps per cycle, A* = 0.4, f = 1 Hz,
started at the scaling-law cruise speed) for a few cycles and writes
``benchmarks/results/local/wake.png`` (``--out benchmarks/results/wake.png`` regenerates the
README's figure): the wake sheet in 3D coloured by doublet strength with the
wing, the mid-span side view, the plan view and a view from behind of the near wake,
where the sheet's edges roll up into the tip vortices. The drawing reads the solver
through :func:`swimenv.render.wake_view`, the same adapter the env's frames use.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402
from outputs import add_out_argument  # noqa: E402

from solver.bem import Swimmer  # noqa: E402
from solver.laws.cruise import start_speed  # noqa: E402
from swimenv.render import (  # noqa: E402
    WAKE_CMAP,
    WakeView,
    mid_span_trace,
    section_outline,
    symmetric_limit,
    wake_view,
)

CASE = {"aspect_ratio": 2.0, "lighthill": 0.1, "amplitude": 0.4, "frequency": 1.0, "chord": 0.1}
#: Ages (in cycles) of the wake vertex rows shown in the view from behind.
BEHIND_AGES = (0.25, 0.5, 0.75, 1.0, 1.5)


def run_case(
    cycles: int = 5, steps_per_cycle: int = 30, progress: bool = False
) -> tuple[Swimmer, float, float]:
    """Run the BEM case for ``cycles`` periods (``progress``: a bar over the cycles, the
    first of which also compiles the kernels); returns the swimmer, U0 and the wall time."""
    from tqdm.auto import tqdm

    c = CASE
    u0 = start_speed(c["aspect_ratio"], c["amplitude"], c["lighthill"], c["frequency"], c["chord"])
    sw = Swimmer(
        c["aspect_ratio"],
        c["lighthill"],
        chord=c["chord"],
        resolution="coarse",
        steps_per_cycle=steps_per_cycle,
        initial_speed=u0,
    )
    t0 = time.perf_counter()
    for _ in tqdm(range(cycles), desc="BEM wake", unit="cycle", disable=not progress):
        sw.run_cycle(c["frequency"], c["amplitude"])
    return sw, u0, time.perf_counter() - t0


def _quads(v: np.ndarray) -> np.ndarray:
    """Panel corners (R, S, 4, k) of a vertex lattice (R + 1, S + 1, k)."""
    return np.stack([v[:-1, :-1], v[:-1, 1:], v[1:, 1:], v[1:, :-1]], axis=2)


def draw_3d(ax, sw: Swimmer, view: WakeView, norm: Normalize, cmap) -> None:
    """Wake sheet (faces coloured by mu) and wing in 3D; x from the leading edge, y up."""
    v = view.vertices.copy()
    v[..., 0] += view.x
    xyz = v[..., [0, 2, 1]]  # plot axes: x streamwise, z span (depth), y up
    faces = _quads(xyz).reshape(-1, 4, 3)
    wake = Poly3DCollection(
        faces,
        facecolors=cmap(norm(view.strengths.ravel())),
        edgecolors="0.35",
        linewidths=0.15,
        alpha=0.8,
        zorder=1,
    )
    ax.add_collection3d(wake)
    # the sheet's tip edges, where the tip vortices roll up, drawn over the sheet: the
    # near tip (z = -s/2, facing the viewer) solid, the far one dashed
    ax.plot(*xyz[:, 0].T, color="k", lw=1.8, zorder=3)
    ax.plot(*xyz[:, -1].T, color="k", lw=0.9, ls="--", alpha=0.7, zorder=3)
    st = sw.state()  # the body at the same pose as the wake's attached rows
    body = (st.body_vertices + np.array([st.x, 0.0, 0.0]))[:, [0, 2, 1]]
    wing = Poly3DCollection(
        body[st.panels], facecolors="0.7", edgecolors="0.3", linewidths=0.2, zorder=2
    )
    ax.add_collection3d(wing)
    lo, hi = xyz.reshape(-1, 3).min(0), xyz.reshape(-1, 3).max(0)
    lo, hi = np.minimum(lo, body.min(0)), np.maximum(hi, body.max(0))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo, zoom=1.15)  # true proportions
    ax.set_yticks([-0.1, 0.0, 0.1])
    ax.set_zticks([-0.1, 0.0, 0.1])
    ax.tick_params(labelsize=7, pad=0)
    ax.set_xlabel("x - x_LE [m]", fontsize=8, labelpad=8)
    ax.set_ylabel("z [m]", fontsize=8)
    ax.set_zlabel("y [m]", fontsize=8)
    ax.view_init(elev=28, azim=-52)


def draw_side(ax, view: WakeView, norm: Normalize, cmap) -> None:
    """Mid-span wake trace coloured by mu, with the section at its pitch (true scale)."""
    pts, mid = mid_span_trace(view)
    pts = pts + np.array([view.x, 0.0, 0.0])
    lc = LineCollection(np.stack([pts[:-1, :2], pts[1:, :2]], axis=1), cmap=cmap, norm=norm)
    lc.set_array(mid)
    lc.set_linewidth(2.0)
    ax.add_collection(lc)
    ax.fill(*section_outline(view.theta, view.chord, view.thickness), fc="0.7", ec="k", lw=0.8)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x - x_LE [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("side view: mid-span wake trace, coloured by mu", fontsize=10)


def draw_plan(ax, view: WakeView, norm: Normalize, cmap) -> None:
    """Wake panels in plan (x-z) coloured by mu, tip edges in black, wing planform."""
    v = view.vertices[..., [0, 2]] + np.array([view.x, 0.0])
    pc = PolyCollection(_quads(v).reshape(-1, 4, 2), cmap=cmap, norm=norm, edgecolors="0.4")
    pc.set_array(view.strengths.ravel())
    pc.set_linewidth(0.2)
    ax.add_collection(pc)
    for j in (0, -1):
        ax.plot(v[:, j, 0], v[:, j, 1], color="k", lw=1.0)
    xte, half = view.chord * np.cos(view.theta), 0.5 * view.span
    ax.fill([0, xte, xte, 0], [-half, -half, half, half], fc="0.7", ec="k", lw=0.8)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x - x_LE [m]")
    ax.set_ylabel("z [m]")
    ax.set_title("plan view: wake panels; the tip edges (black) curl inward", fontsize=10)


def draw_behind(ax, view: WakeView, steps_per_cycle: int) -> None:
    """Spanwise cuts (z-y) of wake vertex rows at a few ages over the half span z > 0.

    Each cut is one vertex row (one shedding instant) seen from behind; its outer end is
    the sheet's tip edge, which moves inboard and curls over as the tip vortex rolls up.
    """
    v = view.vertices
    half = 0.5 * view.span
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, len(BEHIND_AGES)))
    for age, col in zip(BEHIND_AGES, colours, strict=True):
        i = int(round(age * steps_per_cycle)) + 1  # vertex row 1 is the Kutta far edge
        if i < v.shape[0]:
            ax.plot(v[i, :, 2], v[i, :, 1], "-o", color=col, ms=3, lw=1.4, label=f"{age:g} T")
    ax.axvline(half, color="0.5", lw=0.8, ls=":")
    ax.set_xlim(-0.05 * half, 1.15 * half)
    ax.set_ylim(-0.8 * half, 0.8 * half)
    ax.set_aspect("equal")
    ax.set_xlabel("z [m] (wing tip dotted)")
    ax.set_ylabel("y [m]")
    ax.yaxis.set_label_position("right")  # clear of the 3D view's labels on the left
    ax.yaxis.tick_right()
    ax.legend(title="wake age", fontsize=8, title_fontsize=8, loc="lower left")
    ax.set_title("from behind: vertex rows over the half span", fontsize=10)


def plot(sw: Swimmer, u0: float, cycles: int, out: Path) -> Path:
    """Draw the figure of the swimmer's current wake and write it atomically to ``out``."""
    view = wake_view(sw)
    lim = symmetric_limit(view)
    norm, cmap = Normalize(-lim, lim), plt.get_cmap(WAKE_CMAP)
    fig = plt.figure(figsize=(12, 12), dpi=110, layout="constrained")
    gs = fig.add_gridspec(3, 2, height_ratios=[2.2, 1, 1], width_ratios=[2.1, 1])
    ax3 = fig.add_subplot(gs[0, 0], projection="3d", computed_zorder=False)
    draw_3d(ax3, sw, view, norm, cmap)
    ax3.set_title(
        "wake sheet coloured by mu, wing grey; tip edges black (far tip dashed); true scale",
        fontsize=10,
    )
    ax_side, ax_plan = fig.add_subplot(gs[1, :]), fig.add_subplot(gs[2, :])
    draw_side(ax_side, view, norm, cmap)
    draw_plan(ax_plan, view, norm, cmap)
    draw_behind(fig.add_subplot(gs[0, 1]), view, sw.steps_per_cycle)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=[ax_side, ax_plan], extend="both", fraction=0.03, pad=0.01)
    cb.set_label("doublet strength mu [m^2/s], all views (lumped far wake saturates)")
    c = CASE
    res = sw.mesh.info["resolution"]
    fig.suptitle(
        f"BEM wake, self-propelled: AR {c['aspect_ratio']:g}, Li {c['lighthill']:g}, "
        f"A* {c['amplitude']:g}, f {c['frequency']:g} Hz, c {c['chord']:g} m; coarse mesh "
        f"({res.n_chord} x {res.n_span} per side), {sw.steps_per_cycle} steps/cycle; after "
        f"{cycles} cycles (U0 {u0:.3f} -> U {sw.U:.3f} m/s)",
        fontsize=11,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=out.parent)
    os.close(fd)
    try:
        fig.savefig(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it owner-only
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line of this script."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=5)
    ap.add_argument("--steps-per-cycle", type=int, default=30)
    add_out_argument(ap, "wake.png", what="figure")
    return ap


def main(argv: list[str] | None = None) -> None:
    """Command line: run the case and write the figure."""
    args = build_parser().parse_args(argv)
    sw, u0, wall = run_case(args.cycles, args.steps_per_cycle, progress=True)
    out = plot(sw, u0, args.cycles, args.out)
    print(f"{args.cycles} cycles in {wall:.1f} s; wrote {out}")


if __name__ == "__main__":
    main()
