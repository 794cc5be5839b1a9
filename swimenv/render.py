"""Frames of the swimmer, with the speed and power traces of the episode so far.

Surrogate backend (no wake): side view of the pitching section over the last cycle and its
trailing-edge path, drawn with the env's gait family's stroke (the step's f, A* and
shape). BEM backend (when the renderer is given the backend): the wake sheet
the solver computed. A side view shows the trace of the wake vertex row nearest mid-span
coloured by doublet strength, with the section at its current pitch; a plan view (x-z)
shows every wake panel coloured by strength with the wing planform, and the sheet's tip
edges, whose inward curl behind the wing is the roll-up of the tip vortices.

One matplotlib figure (Agg canvas) is built once; each frame only updates artist data,
which keeps a frame at a few milliseconds (tens with a developed BEM wake).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from solver.panel.geometry import naca00_half_thickness
from solver.panel.kinematics import rotation_z
from swimenv.envs.task import SwimmerConfig

__all__ = ["SwimmerRenderer", "WakeView", "naca00xx", "section_outline", "wake_view"]

#: Phases at which the section is drawn in the side view (fractions of the last cycle).
_PHASES = np.linspace(0.0, 1.0, 9)[:-1]
#: Cycles of trailing-edge path kept in the side view.
_PATH_CYCLES = 3
#: Points per cycle of the drawn trailing-edge path.
_PATH_POINTS = 41
#: Wake window of the BEM views: chords behind the leading edge.
_WAKE_CHORDS = 12.0
#: Diverging colormap of the doublet strength (symmetric limits).
WAKE_CMAP = "RdBu_r"


def naca00xx(n: int = 61, thickness: float = 0.12) -> tuple[np.ndarray, np.ndarray]:
    """Closed outline (x/c, y/c) of the solver's symmetric NACA 00xx section, TE closed.

    The half thickness is :func:`solver.panel.geometry.naca00_half_thickness` (the
    closed-trailing-edge polynomial the panel mesh is built from), sampled at ``n``
    cosine-spaced stations; the loop runs from the trailing edge over the upper surface
    to the leading edge and back along the lower surface.
    """
    beta = np.linspace(0.0, np.pi, n)
    x = 0.5 * (1.0 - np.cos(beta))
    y = naca00_half_thickness(x, thickness)
    return np.concatenate([x[::-1], x[1:]]), np.concatenate([y[::-1], -y[1:]])


def section_outline(
    theta: float, chord: float, thickness: float = 0.12, n: int = 61
) -> tuple[np.ndarray, np.ndarray]:
    """Section outline (x, y) [m] pitched by ``theta`` about the leading edge, as the BEM.

    Uses the solver's body-to-inertial rotation :func:`solver.panel.kinematics.rotation_z`
    (positive theta lifts the trailing edge toward +y), with the leading edge at the
    origin, so the outline meets the wake the solver sheds from its trailing edge.
    """
    x, y = np.array(naca00xx(n, thickness)) * chord
    rot = rotation_z(float(theta))
    return rot[0, 0] * x + rot[0, 1] * y, rot[1, 0] * x + rot[1, 1] * y


class WakeView(NamedTuple):
    """The BEM wake and body pose one frame draws (inertial frame, SI units).

    ``vertices`` (R + 1, S + 1, 3): wake vertex rows, newest (the trailing edge) first;
    ``strengths`` (R, S): doublet strength of each wake panel (row 0 the attached Kutta
    panel); ``theta`` the pitch the wake's attached rows belong to; ``x`` the distance
    swum (leading edge at (-x, 0, 0)); ``chord``, ``span``, ``thickness`` of the wing;
    ``steps`` (R,) the time steps each panel row stands for (> 1 for the far-wake rows
    the solver lumped, whose strength carries the dipole moment of the rows they replace).
    """

    vertices: np.ndarray
    strengths: np.ndarray
    theta: float
    x: float
    chord: float
    span: float
    thickness: float
    steps: np.ndarray


def wake_view(swimmer: Any) -> WakeView | None:
    """The wake sheet and pose of a :class:`solver.bem.Swimmer` (or a BEM backend holding one).

    The one place that reads the solver's state for drawing: the read-only snapshot
    :meth:`solver.bem.Swimmer.state` (``wake_vertices``, ``wake_mu``, ``theta`` at ``t``,
    ``x``) plus the wing's dimensions from ``swimmer.mesh.info``. The snapshot has no
    per-row step count, so ``steps`` comes from the wake lattice's ``count`` when it
    matches the rows (else ones). Returns None when there is no swimmer (the surrogate);
    before the first step the wake arrays have zero rows. The arrays are the snapshot's
    copies, so drawing never touches the solver's own arrays.
    """
    swimmer = getattr(swimmer, "swimmer", swimmer)
    if (
        swimmer is None
        or not hasattr(swimmer, "mesh")
        or not callable(getattr(swimmer, "state", None))
    ):
        return None
    st = swimmer.state()
    rows = st.wake_mu.shape[0]
    count = getattr(getattr(swimmer, "wake", None), "count", None)
    if count is not None and len(count) == rows:
        steps = np.array(count, dtype=np.int64)
    else:
        steps = np.ones(rows, dtype=np.int64)
    info = swimmer.mesh.info
    return WakeView(
        st.wake_vertices,
        st.wake_mu,
        float(st.theta),
        float(st.x),
        float(info.get("chord", swimmer.chord)),
        float(info["span"]),
        float(info.get("thickness", 0.12)),
        steps,
    )


def mid_span_trace(view: WakeView) -> tuple[np.ndarray, np.ndarray]:
    """Mid-span wake trace: vertex points (R + 1, 3) and segment strengths (R,).

    The vertex column nearest z = 0 on the trailing-edge row; each segment (between
    vertex rows i and i + 1) gets the mean strength of the two wake strips beside that
    column (the one strip at a wing tip).
    """
    v, mu = view.vertices, view.strengths
    if v.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros(0)
    j = int(np.argmin(np.abs(v[0, :, 2])))
    s = mu.shape[1]
    lo, hi = max(j - 1, 0), min(j, s - 1)
    return v[:, j], 0.5 * (mu[:, lo] + mu[:, hi])


def symmetric_limit(view: WakeView) -> float:
    """Colour limit v of the wake strengths, shown on [-v, v]: the largest finite |mu|.

    Taken over the unlumped rows (one time step each) when there are any: the lumped far
    wake's strengths are several times larger (area-weighted merges of rolled-up rows)
    and would wash out the near wake, so they saturate instead (the colorbar extends).
    """
    a = np.abs(view.strengths)
    single = view.steps == 1
    if single.any() and single.size == a.shape[0]:
        a = a[single]
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size and a.max() > 0 else 1.0


class SwimmerRenderer:
    """Draws frames for :class:`swimenv.envs.pitching_swimmer.PitchingSwimmerEnv`.

    ``backend``: the env's physics backend (or a :class:`solver.bem.Swimmer`). With the
    BEM backend the frame shows the solver's wake (side and plan views); without one,
    or with the surrogate, the section and trailing-edge path of the surrogate view.
    """

    def __init__(self, config: SwimmerConfig, human: bool = False, backend: Any = None) -> None:
        self.config = config
        self.human = human
        self.backend = backend
        self.bem = config.backend == "bem" and backend is not None
        size = (8, 6.4) if self.bem else (8, 5)
        if human:  # pyplot only for a window: rgb_array frames need no GUI backend
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=size, dpi=80)
        else:
            self.fig = Figure(figsize=size, dpi=80)
            FigureCanvasAgg(self.fig)
        c = config.chord
        self.section = np.array(naca00xx())
        if self.bem:
            gs = self.fig.add_gridspec(3, 2, height_ratios=[1, 1, 1.1])
            self._build_wake_views(gs)
            row = 2
        else:
            gs = self.fig.add_gridspec(2, 2, height_ratios=[1.2, 1])
            self.ax_side = self.fig.add_subplot(gs[0, :])
            self.ax_side.set_aspect("equal")
            self.ax_side.set_xlim(-0.5 * c, 6.0 * c)
            self.ax_side.set_ylim(-1.2 * c, 1.2 * c)
            self.ax_side.set_xlabel("x [m] (swimming towards -x)")
            self.ax_side.set_title("side view: section and trailing-edge path")
            self.ghosts = [self.ax_side.plot([], [], color="0.6", lw=0.8)[0] for _ in _PHASES]
            self.body = self.ax_side.plot([], [], color="k", lw=1.5)[0]
            self.te_path = self.ax_side.plot([], [], color="tab:blue", lw=1.0)[0]
            row = 1
        self.ax_speed = self.fig.add_subplot(gs[row, 0])
        self.ax_power = self.fig.add_subplot(gs[row, 1])
        self.speed_line = self.ax_speed.plot([], [], color="tab:blue", label="U")[0]
        self.target_line = self.ax_speed.plot([], [], "k--", lw=0.8, label="target")[0]
        self.pred_line = self.ax_speed.plot([], [], color="tab:orange", lw=0.8, label="law")[0]
        self.ax_speed.set_xlabel("cycle")
        self.ax_speed.set_ylabel("U [m/s]")
        self.ax_speed.legend(loc="lower right", fontsize=7)
        self.power_line = self.ax_power.plot([], [], color="tab:red")[0]
        self.ax_power.set_xlabel("cycle")
        self.ax_power.set_ylabel("P [W]")
        self.fig.tight_layout()

    def _build_wake_views(self, gs) -> None:
        """Side and plan views of the BEM wake, sharing one symmetric colour scale."""
        c = self.config.chord
        half = 0.5 * self.config.aspect_ratio * c
        self.norm = Normalize(-1.0, 1.0)
        self.ax_side = self.fig.add_subplot(gs[0, :])
        self.ax_plan = self.fig.add_subplot(gs[1, :])
        self.ax_side.set_aspect("equal")
        self.ax_side.set_xlim(-0.5 * c, _WAKE_CHORDS * c)
        self.ax_side.set_ylim(-1.5 * c, 1.5 * c)
        self.ax_side.set_ylabel("y [m]")
        self.ax_side.set_title("side view: mid-span wake trace, coloured by mu", fontsize=9)
        self.wake_side = LineCollection([], cmap=WAKE_CMAP, norm=self.norm, lw=2.0)
        self.ax_side.add_collection(self.wake_side)
        self.body_side = Polygon(np.zeros((3, 2)), closed=True, fc="0.75", ec="k", lw=1.0)
        self.ax_side.add_patch(self.body_side)
        self.wake_plan = PolyCollection([], cmap=WAKE_CMAP, norm=self.norm, edgecolors="0.5")
        self.wake_plan.set_linewidth(0.2)
        self.ax_plan.add_collection(self.wake_plan)
        self.tips = [self.ax_plan.plot([], [], color="k", lw=1.0)[0] for _ in range(2)]
        self.body_plan = Polygon(np.zeros((3, 2)), closed=True, fc="0.75", ec="k", lw=1.0)
        self.ax_plan.add_patch(self.body_plan)
        self.ax_plan.set_xlim(-0.5 * c, _WAKE_CHORDS * c)
        self.ax_plan.set_ylim(-1.4 * half, 1.4 * half)
        if half <= 3.0 * c:  # equal axes only while the span fits beside the wake window
            self.ax_plan.set_aspect("equal")
        self.ax_plan.set_xlabel("x - x_LE [m] (swimming towards -x)")
        self.ax_plan.set_ylabel("z [m]")
        self.ax_plan.set_title("plan view: wake panels, tip edges (black)", fontsize=9)
        cax = self.ax_plan.inset_axes([1.015, 0.0, 0.015, 1.0])
        self.colorbar = self.fig.colorbar(self.wake_plan, cax=cax, extend="both")
        self.colorbar.set_label("mu [m^2/s] (both views)", fontsize=8)

    def _section_at(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        x, y = self.section * self.config.chord
        # pitch about the leading edge: rotate by -theta (nose-up positive)
        return x * np.cos(theta) + y * np.sin(theta), -x * np.sin(theta) + y * np.cos(theta)

    def draw(self, history: list[dict[str, Any]], target: float) -> np.ndarray | None:
        """Render the frame for ``history`` (one dict per cycle, with a ``trace``)."""
        if self.bem:
            self._draw_wake(wake_view(self.backend))
        elif history:
            last = history[-1]
            for line, phase in zip(self.ghosts, _PHASES, strict=True):
                line.set_data(*self._section_at(self._theta(last, phase)))
            self.body.set_data(*self._section_at(0.0))
            self.te_path.set_data(*self._te_path(history[-_PATH_CYCLES:]))
        if history:
            n = np.arange(1, len(history) + 1)
            speeds = np.array([h["speed"] for h in history])
            self.speed_line.set_data(n, speeds)
            self.target_line.set_data([0, len(history)], [target, target])
            self.pred_line.set_data(n, [h["predicted_speed"] for h in history])
            self.power_line.set_data(n, [h["power"] for h in history])
            for ax in (self.ax_speed, self.ax_power):
                ax.relim()
                ax.autoscale_view()
        self.fig.canvas.draw()
        if self.human:
            import matplotlib.pyplot as plt

            plt.pause(1e-3)
            return None
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def _draw_wake(self, view: WakeView | None) -> None:
        """Update the BEM views: x is measured from the wing's current leading edge."""
        if view is None:
            self.wake_side.set_segments([])
            self.wake_plan.set_verts([])
            return
        c = view.chord
        self.body_side.set_xy(np.column_stack(section_outline(view.theta, c, view.thickness)))
        xte, half = c * np.cos(view.theta), 0.5 * view.span
        self.body_plan.set_xy([[0.0, -half], [xte, -half], [xte, half], [0.0, half]])
        v = view.vertices.copy()
        v[..., 0] += view.x
        pts, mid = mid_span_trace(view._replace(vertices=v))
        self.wake_side.set_segments(np.stack([pts[:-1, :2], pts[1:, :2]], axis=1))
        self.wake_side.set_array(mid)
        xz = v[..., [0, 2]]
        quads = np.stack([xz[:-1, :-1], xz[:-1, 1:], xz[1:, 1:], xz[1:, :-1]], axis=2)
        # panel rows wholly past the window are not drawn (a frame then costs the same
        # however long the wake the solver keeps)
        shown = quads[..., 0].min(axis=(1, 2)) <= _WAKE_CHORDS * c
        self.wake_plan.set_verts(quads[shown].reshape(-1, 4, 2))
        self.wake_plan.set_array(view.strengths[shown].ravel())
        for line, j in zip(self.tips, (0, -1), strict=True):
            line.set_data(xz[:, j, 0], xz[:, j, 1])
        lim = symmetric_limit(view)
        self.wake_plan.set_clim(-lim, lim)  # the shared norm: side view and colorbar too

    def _theta(self, step: dict[str, Any], phase: Any) -> Any:
        """Pitch [rad] at ``phase`` (fraction of the cycle) of the gait one step played.

        The step's gait family (the env's ``gait``) with its f, A* and shape parameters
        from the step's info; the sinusoid's own expression for the sine family.
        """
        phase = np.asarray(phase, dtype=float)
        family = self.config.family
        if not family.shape:
            theta0 = np.arcsin(min(step["amplitude"] / 2.0, 1.0))
            return theta0 * np.sin(2 * np.pi * phase)
        gait = family.gait(
            step["frequency"], step["amplitude"], *(step[n] for n in family.param_names[2:])
        )
        return gait.theta(phase / gait.frequency)

    def _te_path(self, cycles: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
        """Trailing-edge path of the last cycles in a frame fixed to the fluid at rest.

        The wing moves towards -x, so the path it leaves behind trails towards +x; x is
        measured from the wing's current leading edge.
        """
        c = self.config.chord
        xs, ys, offset = [], [], 0.0
        for h in reversed(cycles):
            period = 1.0 / h["frequency"]
            t_nodes = np.linspace(0.0, period, h["trace"].size)
            t = np.linspace(0.0, period, _PATH_POINTS)
            trace = np.interp(t, t_nodes, h["trace"])
            # distance swum since the start of this cycle (trapezoid of the speed trace)
            dist = np.concatenate([[0.0], np.cumsum(0.5 * (trace[1:] + trace[:-1]) * np.diff(t))])
            theta = self._theta(h, t / period)
            xs.append(offset + (dist[-1] - dist) + c * np.cos(theta))
            ys.append(-c * np.sin(theta))
            offset += dist[-1]
        return np.concatenate(xs[::-1]), np.concatenate(ys[::-1])

    def close(self) -> None:
        """Free the figure."""
        if self.human:
            import matplotlib.pyplot as plt

            plt.close(self.fig)
        self.fig.clear()
