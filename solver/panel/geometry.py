"""Closed panel meshes: the NACA 0012 rectangular wing and a validation sphere.

Conventions, kept by every solver module:

* SI units; chord ``c`` (0.1 m by default), span ``s = AR c``.
* Body frame: x chordwise, leading edge at x = 0, trailing edge at x = c, so the free
  stream seen by the swimmer (which moves in -x) is +x. **The span runs along z**, from
  -s/2 to +s/2, and the thickness (lift) direction is y. Pitching is a rotation about the
  spanwise z axis through the leading edge.
* Quadrilateral panels are stored as four vertex indices ordered counter-clockwise when
  seen from the fluid, so the outward normal is ``(C - A) x (D - B)`` normalised. A
  triangle is a quadrilateral with one vertex repeated (poles of the sphere, the leading-
  and trailing-edge columns of the tip caps); the zero-length edge contributes nothing
  to any influence integral.
* Everything is arrays (structure of arrays); nothing is a Python object per panel.

Wing layout (used by the Kutta condition and the unsteady stepper): the section is a
closed loop of ``2 n_chord`` nodes, node 0 at the trailing edge, nodes 1..n_chord-1 on the
lower surface going forward, node n_chord at the leading edge, then the upper surface
going aft. Strip ``j`` (0..n_span-1, from z = -s/2) holds panels ``j*2N .. j*2N + 2N-1``
(N = n_chord) in that loop order, so ``te_lower[j] = j*2N`` and ``te_upper[j] = j*2N+2N-1``.
The tip-cap panels follow all strips (first the cap at z = -s/2, then z = +s/2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver import validate
from solver.panel.presets import MESH_PRESETS, check_preset_name
from solver.panel.quads import quad_geometry

__all__ = [
    "RESOLUTIONS",
    "PanelMesh",
    "Resolution",
    "check_watertight",
    "naca00_half_thickness",
    "resolve_resolution",
    "sphere_mesh",
    "wing_mesh",
]

# Smallest meshes that still have interior chordwise panels on each side, two strips and
# a tip cap; below this the Kutta pairs and the one-sided difference stencils degenerate.
_MIN_CHORD, _MIN_SPAN, _MIN_TIP = 4, 2, 1
CHORDWISE_SPACINGS = ("cosine", "half_cosine")


@dataclass(frozen=True)
class Resolution:
    """Panel counts of the wing mesh.

    ``n_chord`` panels per side (upper and lower) in the chordwise direction, ``n_span``
    spanwise strips, ``n_tip`` panels across the thickness of each flat tip cap. The wing
    has ``2 n_chord n_span + 2 n_chord n_tip`` panels. ``chordwise`` is the chordwise
    spacing: ``"cosine"`` clusters at both edges, ``"half_cosine"`` at the leading edge
    only, x_i = c (1 - cos(pi i / (2 n_chord))).
    """

    n_chord: int
    n_span: int
    n_tip: int = 4
    chordwise: str = "cosine"

    def __post_init__(self) -> None:
        for name, value, low in (
            ("n_chord", self.n_chord, _MIN_CHORD),
            ("n_span", self.n_span, _MIN_SPAN),
            ("n_tip", self.n_tip, _MIN_TIP),
        ):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
                raise ValueError(f"Resolution.{name} must be an integer, got {value!r}")
            if value < low:
                raise ValueError(f"Resolution.{name} = {value} is too small (minimum {low})")
        if self.chordwise not in CHORDWISE_SPACINGS:
            raise ValueError(
                f"Resolution.chordwise must be one of {CHORDWISE_SPACINGS}, got {self.chordwise!r}"
            )

    @property
    def n_panels(self) -> int:
        """Total panel count of the closed wing."""
        return 2 * self.n_chord * self.n_span + 2 * self.n_chord * self.n_tip


#: The mesh presets as Resolutions, built from the one table
#: (:data:`solver.panel.presets.MESH_PRESETS`, where each row says what it is and how far it
#: is from the converged answer). The extrapolated ``rl`` pair is a name resolve_resolution
#: refuses: it is two meshes (:mod:`solver.panel.extrapolated`).
RESOLUTIONS: dict[str, Resolution] = {
    name: Resolution(row["n_chord"], row["n_span"], row["n_tip"], chordwise=row["chordwise"])
    for name, row in MESH_PRESETS.items()
}


def resolve_resolution(resolution: str | Resolution) -> Resolution:
    """Return a :class:`Resolution` from a preset name or a Resolution instance.

    Names are the keys of :data:`RESOLUTIONS`; anything else raises ValueError, as do
    panel counts below the minimum (checked by Resolution itself).
    """
    if isinstance(resolution, Resolution):
        return resolution
    if isinstance(resolution, str):
        try:
            return RESOLUTIONS[check_preset_name(resolution)]
        except KeyError:  # a known name that is not one mesh (an extrapolated pair)
            raise ValueError(
                f"resolution={resolution!r} is a pair of extrapolated levels, not one mesh; "
                f"the mesh presets are {sorted(RESOLUTIONS)}"
            ) from None
    raise ValueError(f"resolution must be a preset name or a Resolution, got {resolution!r}")


@dataclass(frozen=True, eq=False)
class PanelMesh:
    """A closed quadrilateral panel mesh and the geometric data the solver needs.

    Arrays: ``vertices`` (nv, 3); ``panels`` (np, 4) vertex indices, counter-clockwise
    seen from outside; ``centroids``, ``normals`` (outward, unit) (np, 3); ``areas`` (np,);
    ``frames`` (np, 3, 3) with rows (t1, t2, n), t1 along the first grid direction;
    ``radii`` (np,) largest centroid-vertex distance; ``neighbours`` (np, 4) panel indices
    [previous, next] along grid directions 1 and 2 on the same smooth patch (-1 where
    there is none: trailing edge, wing-cap edge); ``grad_index`` (np, 6) and
    ``grad_weight`` (np, 6, 3): the surface-gradient stencil, grad mu = sum_s w[:, s] mu[idx[:, s]].
    Wing meshes also carry ``te_upper``, ``te_lower`` (n_span,) trailing-edge panel pairs
    per strip, ``te_vertices`` (n_span + 1,) the trailing-edge vertex row from z = -s/2,
    ``region`` (np,) 0 lower / 1 upper / 2 tip cap, and the dimensions in ``info``.
    """

    vertices: np.ndarray
    panels: np.ndarray
    centroids: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    frames: np.ndarray
    radii: np.ndarray
    neighbours: np.ndarray
    grad_index: np.ndarray
    grad_weight: np.ndarray
    te_upper: np.ndarray | None = None
    te_lower: np.ndarray | None = None
    te_vertices: np.ndarray | None = None
    region: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def n_panels(self) -> int:
        """Number of panels."""
        return int(self.panels.shape[0])

    def surface_gradient(self, mu: np.ndarray) -> np.ndarray:
        """Tangential gradient (np, 3) of a panel-constant field ``mu`` over the surface.

        Second-order three-point differences along each grid line (one-sided at the
        trailing edge and at the wing-cap edges), combined into a vector in the panel's
        tangent plane. The trailing edge is never differenced across (mu jumps there).
        """
        mu = np.asarray(mu, dtype=float)
        return np.einsum("psk,ps->pk", self.grad_weight, mu[self.grad_index])


def naca00_half_thickness(x_over_c: np.ndarray, thickness: float = 0.12) -> np.ndarray:
    """Half thickness y_t/c of a symmetric NACA 4-digit section with a closed trailing edge.

    y_t = 5 t (0.2969 sqrt(x) - 0.1260 x - 0.3516 x^2 + 0.2843 x^3 - 0.1036 x^4); the last
    coefficient is the standard closed-trailing-edge variant of -0.1015 (Abbott & von
    Doenhoff, *Theory of Wing Sections*, sec. 6.4), so y_t(1) = 0 exactly.
    """
    x = np.asarray(x_over_c, dtype=float)
    return (
        5.0
        * thickness
        * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    )


def _panel_geometry(vertices: np.ndarray, panels: np.ndarray):
    a, b, c, d = (vertices[panels[:, i]] for i in range(4))
    centroids, normals, areas, radii = quad_geometry(vertices[panels])
    # local frame: t1 along the first grid direction (mean of the two edges), t2 = n x t1
    e1 = (c + d) - (a + b)
    e1 -= np.sum(e1 * normals, axis=1)[:, None] * normals
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(normals, e1)
    frames = np.stack([e1, e2, normals], axis=1)
    return centroids, normals, areas, frames, radii


def _lagrange_d0(s: np.ndarray) -> np.ndarray:
    """Weights (.., 3) of the derivative at s = 0 of the parabola through nodes s (.., 3)."""
    w = np.empty_like(s)
    for i in range(3):
        j, k = [m for m in range(3) if m != i]
        w[..., i] = (-s[..., j] - s[..., k]) / ((s[..., i] - s[..., j]) * (s[..., i] - s[..., k]))
    return w


def _gradient_stencil(centroids, normals, frames, neighbours):
    """Surface-gradient stencil from the grid-line neighbours (see PanelMesh)."""
    n = centroids.shape[0]
    own = np.arange(n)
    idx = np.empty((n, 6), dtype=np.int64)
    dirs = np.empty((n, 2, 3))
    wts = np.zeros((n, 2, 3))
    for g in range(2):
        prev, nxt = neighbours[:, 2 * g], neighbours[:, 2 * g + 1]
        trip = np.stack([prev, own, nxt], axis=1)
        # One-sided where a neighbour is missing: continue the line through the other one.
        nn = np.where(nxt >= 0, neighbours[np.maximum(nxt, 0), 2 * g + 1], -1)
        pp = np.where(prev >= 0, neighbours[np.maximum(prev, 0), 2 * g], -1)
        fwd = (prev < 0) & (nxt >= 0)
        bwd = (nxt < 0) & (prev >= 0)
        trip[fwd] = np.stack([own, nxt, nn], axis=1)[fwd]
        trip[bwd] = np.stack([pp, prev, own], axis=1)[bwd]
        # Only two panels on the line: a two-point difference (third node weight 0).
        two_f = fwd & (nn < 0)
        two_b = bwd & (pp < 0)
        none = (prev < 0) & (nxt < 0)
        trip[two_f, 2] = trip[two_f, 1]
        trip[two_b, 0] = trip[two_b, 1]
        trip[none] = own[none, None]
        p = centroids[trip]  # (n, 3, 3)
        h01 = np.linalg.norm(p[:, 1] - p[:, 0], axis=1)
        h12 = np.linalg.norm(p[:, 2] - p[:, 1], axis=1)
        s = np.stack([np.zeros(n), h01, h01 + h12], axis=1)
        pos = np.where(fwd, 0, np.where(bwd, 2, 1))
        s -= s[own, pos][:, None]
        ok3 = ~(two_f | two_b | none)
        w = np.zeros((n, 3))
        w[ok3] = _lagrange_d0(s[ok3])
        w[two_f, 0], w[two_f, 1] = -1.0 / h01[two_f], 1.0 / h01[two_f]
        w[two_b, 1], w[two_b, 2] = -1.0 / h12[two_b], 1.0 / h12[two_b]
        t = p[:, 2] - p[:, 0]
        t -= np.sum(t * normals, axis=1)[:, None] * normals
        tn = np.linalg.norm(t, axis=1)
        lone = tn == 0  # no neighbour on this line: any tangent direction, zero weights
        t[lone], tn[lone] = frames[lone, g], 1.0
        dirs[:, g] = t / tn[:, None]
        wts[:, g] = w
        idx[:, 3 * g : 3 * g + 3] = trip
    # g solves [t1; t2; n] g = [d1; d2; 0]: g = M[:, :, 0] d1 + M[:, :, 1] d2.
    mat = np.stack([dirs[:, 0], dirs[:, 1], normals], axis=1)
    try:
        minv = np.linalg.inv(mat)  # columns map (d1, d2, 0) to g
    except np.linalg.LinAlgError:
        # measured: Resolution(12, 6, 1) at AR 2, and n_span 4 at AR 1000
        raise ValueError(
            "degenerate panel mesh: on some panel the two surface-gradient stencil directions "
            "are parallel (seen with n_tip = 1 and with n_span = 4 at large AR); use more tip "
            "or spanwise panels"
        ) from None
    weight = np.empty((n, 6, 3))
    for g in range(2):
        weight[:, 3 * g : 3 * g + 3, :] = wts[:, g, :, None] * minv[:, None, :, g]
    return idx, weight


def _finish(vertices, panels, neighbours, **extra) -> PanelMesh:
    centroids, normals, areas, frames, radii = _panel_geometry(vertices, panels)
    gi, gw = _gradient_stencil(centroids, normals, frames, neighbours)
    return PanelMesh(
        vertices=vertices,
        panels=panels,
        centroids=centroids,
        normals=normals,
        areas=areas,
        frames=frames,
        radii=radii,
        neighbours=neighbours,
        grad_index=gi,
        grad_weight=gw,
        **extra,
    )


def _wing_stations(
    res: Resolution, chord: float, span: float, thickness: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chordwise stations x (n_chord + 1,), half thickness yt there, spanwise stations z."""
    nc, ns = res.n_chord, res.n_span
    if res.chordwise == "cosine":
        x = 0.5 * chord * (1.0 - np.cos(np.pi * np.arange(nc + 1) / nc))
    else:
        x = chord * (1.0 - np.cos(0.5 * np.pi * np.arange(nc + 1) / nc))
    x[-1] = chord
    yt = chord * naca00_half_thickness(x / chord, thickness)
    yt[0] = yt[-1] = 0.0
    z = -0.5 * span * np.cos(np.pi * np.arange(ns + 1) / ns)
    z[0], z[-1] = -0.5 * span, 0.5 * span
    return x, yt, z


def _wing_strips(x: np.ndarray, yt: np.ndarray, z: np.ndarray, nc: int):
    """Vertices (a list of one (2 nc, 3) loop per z station), the vertex ids (ns + 1, 2 nc),
    the strip panels (ns 2 nc, 4), their neighbours (ns, 2 nc, 4) and panel ids (ns, 2 nc).

    Section loop: TE, lower surface forward, LE, upper surface aft.
    """
    ns = z.size - 1
    m = 2 * nc
    k = np.arange(m)
    xi = np.where(k <= nc, nc - k, k - nc)
    sx = x[xi]
    sy = np.where(k <= nc, -yt[xi], yt[xi])
    verts = [np.column_stack([sx, sy, np.full(m, zj)]) for zj in z]
    vid = np.arange((ns + 1) * m).reshape(ns + 1, m)
    jj, pp = np.meshgrid(np.arange(ns), np.arange(m), indexing="ij")
    p1 = (pp + 1) % m
    wing = np.stack([vid[jj, pp], vid[jj + 1, pp], vid[jj + 1, p1], vid[jj, p1]], axis=-1)
    wing = wing.reshape(-1, 4)
    pid = np.arange(ns * m).reshape(ns, m)
    nb_w = np.full((ns, m, 4), -1, dtype=np.int64)
    nb_w[:, 1:, 0] = pid[:, :-1]  # previous along the loop (not across the TE)
    nb_w[:, :-1, 1] = pid[:, 1:]
    nb_w[1:, :, 2] = pid[:-1, :]  # previous strip (not across onto the cap)
    nb_w[:-1, :, 3] = pid[1:, :]
    return verts, vid, wing, nb_w, pid


def _tip_cap(
    side: int, loop: np.ndarray, x: np.ndarray, yt: np.ndarray, zj: float, nt: int, nv: int,
    base: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Flat tip cap at z = ``zj`` on the section ``loop`` of vertex ids (2 nc,).

    Grid (i along the chord 0..nc, q across the thickness 0..nt); new interior vertices
    are numbered from ``nv``, panels from ``base``. ``side`` 0 (z = -s/2) reverses the
    panel order so the normal points to -z. Returns the interior vertices, the panels
    (nc nt, 4) and their neighbours (nc nt, 4).
    """
    nc = x.size - 1
    m = 2 * nc
    ii, qq = np.meshgrid(np.arange(nc + 1), np.arange(nt + 1), indexing="ij")
    cid = np.empty((nc + 1, nt + 1), dtype=np.int64)
    cid[:, 0] = loop[nc - np.arange(nc + 1)]  # lower surface nodes at x_i
    cid[:, nt] = loop[(nc + np.arange(nc + 1)) % m]  # upper surface nodes
    cid[0, :] = loop[nc]
    cid[nc, :] = loop[0]
    inner = (ii > 0) & (ii < nc) & (qq > 0) & (qq < nt)
    n_in = int(inner.sum())
    cid[inner] = nv + np.arange(n_in)
    eta = -1.0 + 2.0 * qq[inner] / nt
    verts = np.column_stack([x[ii[inner]], eta * yt[ii[inner]], np.full(n_in, zj)])
    ci, cq = np.meshgrid(np.arange(nc), np.arange(nt), indexing="ij")
    quad = np.stack(
        [cid[ci, cq], cid[ci + 1, cq], cid[ci + 1, cq + 1], cid[ci, cq + 1]], axis=-1
    ).reshape(-1, 4)
    if side == 0:  # outward normal -z: reverse the counter-clockwise (+z) order
        quad = quad[:, ::-1]
    cpid = base + np.arange(nc * nt).reshape(nc, nt)
    nb = np.full((nc, nt, 4), -1, dtype=np.int64)
    nb[1:, :, 0] = cpid[:-1, :]
    nb[:-1, :, 1] = cpid[1:, :]
    nb[:, 1:, 2] = cpid[:, :-1]
    nb[:, :-1, 3] = cpid[:, 1:]
    return verts, quad, nb.reshape(-1, 4)


def wing_mesh(
    aspect_ratio: float,
    resolution: str | Resolution = "paper",
    chord: float = 0.1,
    thickness: float = 0.12,
) -> PanelMesh:
    """Closed rectangular NACA 00xx wing of span ``aspect_ratio * chord`` (span along z).

    Chordwise spacing ``resolution.chordwise``: cosine (clusters at the leading and
    trailing edges) or half-cosine (leading edge only), full-cosine
    spanwise spacing z_j = -(s/2) cos(pi j / n_span), which refines toward the tips (for
    AR = 1000 the tip strips are ~6 chords wide and the mid strips ~80: the lift there is
    two-dimensional, so no chord-sized panels are wasted on it), and flat tip caps
    meshed with ``n_tip`` panels across the thickness so the surface is watertight.
    See the module docstring for the panel ordering and the trailing-edge pairs.
    """
    validate.positive("aspect_ratio", aspect_ratio)
    validate.positive("chord", chord)
    validate.in_range("thickness ratio", thickness, 0.0, 1.0, hi_closed=False)
    res = resolve_resolution(resolution)
    nc, ns, nt = res.n_chord, res.n_span, res.n_tip
    span = aspect_ratio * chord
    x, yt, z = _wing_stations(res, chord, span, thickness)
    m = 2 * nc
    verts, vid, wing, nb_w, pid = _wing_strips(x, yt, z, nc)
    nw = ns * m
    nv = (ns + 1) * m
    cap_panels, cap_nb = [], []
    for side, j in ((0, 0), (1, ns)):
        cap_verts, quad, nb = _tip_cap(side, vid[j], x, yt, z[j], nt, nv, nw + side * nc * nt)
        verts.append(cap_verts)
        nv += cap_verts.shape[0]
        cap_panels.append(quad)
        cap_nb.append(nb)

    vertices = np.concatenate(verts, axis=0)
    panels = np.concatenate([wing, *cap_panels], axis=0).astype(np.int64)
    neighbours = np.concatenate([nb_w.reshape(-1, 4), *cap_nb], axis=0)
    region = np.concatenate(
        [np.where(np.arange(m) < nc, 0, 1)[None, :].repeat(ns, 0).ravel(), np.full(2 * nc * nt, 2)]
    )
    return _finish(
        vertices,
        panels,
        neighbours,
        te_upper=pid[:, m - 1].copy(),
        te_lower=pid[:, 0].copy(),
        te_vertices=vid[:, 0].copy(),
        region=region,
        info={
            "kind": "wing",
            "aspect_ratio": float(aspect_ratio),
            "chord": float(chord),
            "span": float(span),
            "thickness": float(thickness),
            "resolution": res,
            "z_stations": z,
            "x_stations": x,
        },
    )


def sphere_mesh(n_theta: int, n_phi: int, radius: float = 1.0) -> PanelMesh:
    """Latitude-longitude sphere (poles on the z axis) with triangles at the poles.

    ``n_theta`` rings of equal polar angle, ``n_phi`` (even) equal azimuth sectors. Grid
    direction 1 is the polar angle (the line continues through the pole onto the sector
    opposite, hence n_phi even), direction 2 the azimuth (periodic). Vertices lie on the
    sphere; the panels are planar isosceles trapezoids.
    """
    if n_theta < 3 or n_phi < 4 or n_phi % 2:
        raise ValueError("sphere_mesh needs n_theta >= 3 and an even n_phi >= 4")
    validate.positive("sphere radius", radius)
    th = np.pi * np.arange(1, n_theta) / n_theta
    ph = 2 * np.pi * np.arange(n_phi) / n_phi
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    ring = np.column_stack(
        [(np.sin(tt) * np.cos(pp)).ravel(), (np.sin(tt) * np.sin(pp)).ravel(), np.cos(tt).ravel()]
    )
    vertices = radius * np.concatenate([[[0, 0, 1.0]], ring, [[0, 0, -1.0]]])
    north, south = 0, vertices.shape[0] - 1

    def vid(i, k):  # vertex on polar index i (0..n_theta) and azimuth k
        k = k % n_phi
        return np.where(i == 0, north, np.where(i == n_theta, south, 1 + (i - 1) * n_phi + k))

    ii, kk = np.meshgrid(np.arange(n_theta), np.arange(n_phi), indexing="ij")
    panels = np.stack(
        [vid(ii, kk), vid(ii + 1, kk), vid(ii + 1, kk + 1), vid(ii, kk + 1)], axis=-1
    ).reshape(-1, 4)
    pid = np.arange(n_theta * n_phi).reshape(n_theta, n_phi)
    nb = np.empty((n_theta, n_phi, 4), dtype=np.int64)
    nb[1:, :, 0] = pid[:-1, :]
    nb[0, :, 0] = pid[0, (np.arange(n_phi) + n_phi // 2) % n_phi]  # through the pole
    nb[:-1, :, 1] = pid[1:, :]
    nb[-1, :, 1] = pid[-1, (np.arange(n_phi) + n_phi // 2) % n_phi]
    nb[:, :, 2] = np.roll(pid, 1, axis=1)
    nb[:, :, 3] = np.roll(pid, -1, axis=1)
    return _finish(
        vertices,
        panels.astype(np.int64),
        nb.reshape(-1, 4),
        info={"kind": "sphere", "radius": float(radius)},
    )


def check_watertight(mesh: PanelMesh) -> tuple[bool, str]:
    """Check that every non-degenerate edge is shared by exactly two panels, once each way.

    Consistent orientation means each directed edge (a, b) occurs once and (b, a) once.
    Returns (ok, message).
    """
    p = mesh.panels
    a = p.ravel()
    b = np.roll(p, -1, axis=1).ravel()
    keep = a != b
    a, b = a[keep], b[keep]
    nv = int(mesh.vertices.shape[0])
    directed = a * nv + b
    uniq, counts = np.unique(directed, return_counts=True)
    if np.any(counts != 1):
        return False, f"{int(np.sum(counts != 1))} directed edges occur more than once"
    reverse = b * nv + a
    if not np.all(np.isin(reverse, uniq)):
        return False, f"{int(np.sum(~np.isin(reverse, uniq)))} edges have no opposite twin"
    return True, f"{uniq.size // 2} edges, each shared by exactly two panels"
