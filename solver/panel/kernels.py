"""Numba kernels for constant-strength source and doublet quadrilaterals and vortex rings.

Normalisation (used throughout ``solver``). For a panel P with outward unit normal n,
at a field point x, with r = |x - y| and y on the panel:

* source influence  ``S(x) = -1/(4 pi) \\int_P 1/r dS``      (potential of unit sigma),
* doublet influence ``D(x) = 1/(4 pi) \\int_P n.(x - y)/r^3 dS`` = Omega/(4 pi), with Omega
  the solid angle the panel subtends, positive on the side the normal points to.

So a doublet sheet of strength mu has a potential jump phi(+n side) - phi(-n side) = mu;
``D -> +1/2`` just outside the panel centre and ``-1/2`` just inside; for a closed
surface with outward normals, ``sum_k D_k(x) = -1`` at any interior point and 0 outside.
The self term of a collocation point at a panel centroid is the interior limit ``-1/2``.
Velocities are ``+grad`` of these potentials. A doublet panel of strength mu induces the
velocity of a vortex ring of circulation mu around its edges, traversed clockwise seen
from the normal side (:func:`solver.panel.velocity.ring_velocity` takes mu and does that
internally; the velocity kernels live in :mod:`solver.panel.velocity`).

Exact near field: the doublet by the Van Oosterom-Strackee solid angle of the two triangles
(A, B, C), (A, C, D), which is exact for the (possibly non-planar) triangulated quad and
makes the closed-surface identity hold to rounding; the source by the Hess-Smith/Newman
edge formula (Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., sec. 10.4.1)
``\\int 1/r dS = sum_k delta_k L_k - z Omega`` on the panel projected onto its mean plane,
with ``L_k = asinh(s_b/rho) - asinh(s_a/rho)`` the exact edge integral of 1/r (the asinh
form avoids the cancellation of the usual log((r1 + r2 + d)/(r1 + r2 - d)) near edges).
Far field: beyond ``far_factor`` panel diameters (diameter = 2 x largest centroid-vertex
distance) a point source / point dipole at the centroid; with the default
``FAR_FACTOR = 5`` the error at the switch is below 2e-3 (source) and 5e-3 (doublet) of
the leading term A/(4 pi r^n) (tests/test_influence.py); it changes a wing's CL by < 0.1 %
against exact-everywhere assembly (AR 8, paper preset: 4.9879 vs 4.9887 per rad).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from solver.panel.quads import quad_geometry

__all__ = [
    "FAR_FACTOR",
    "PanelData",
    "influence_matrices",
    "panel_data",
    "potential",
]

# Multipole switch distance in panel diameters; measured error of the centroid
# monopole/dipole there <= 2e-3 / 5e-3 relative (test_far_field_switch_continuity).
FAR_FACTOR = 5.0
_FOUR_PI = 4.0 * np.pi
_INV_4PI = 1.0 / _FOUR_PI

# Column layout of the packed per-panel array built by panel_data().
_V = 0  # 12: raw vertices A, B, C, D
_P = 12  # 12: vertices projected on the mean plane
_E = 24  # 12: unit edge vectors of the projected quad (k -> k+1)
_L = 36  # 4: projected edge lengths
_C = 40  # 3: centroid
_N = 43  # 3: unit normal
_A = 46  # area
_R = 47  # radius (largest centroid-vertex distance)
_NCOL = 48


class PanelData:
    """Packed float64 panel array (n, 48) for the kernels, built once per geometry.

    Holds raw and mean-plane-projected vertices, unit edge vectors and lengths, centroid,
    normal, area and radius. ``rows`` is the array passed to the kernels.
    """

    def __init__(self, rows: np.ndarray) -> None:
        self.rows = np.ascontiguousarray(rows, dtype=np.float64)

    @property
    def n(self) -> int:
        """Number of panels."""
        return int(self.rows.shape[0])


def panel_data(quads: np.ndarray) -> PanelData:
    """Pack quadrilaterals ``quads`` (n, 4, 3) (counter-clockwise seen from the normal side).

    Normal, area, centroid and radius are those of
    :func:`solver.panel.quads.quad_geometry` (the normal ``(C - A) x (D - B)`` normalised,
    the area half its length). Raises ValueError on zero-area or non-finite panels.
    """
    q = np.asarray(quads, dtype=np.float64)
    if q.ndim != 3 or q.shape[1:] != (4, 3):
        raise ValueError(f"quads must have shape (n, 4, 3), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("quads contain non-finite coordinates")
    cen, n, area, rad = quad_geometry(q)
    proj = q - np.einsum("nvk,nk->nv", q - cen[:, None, :], n)[:, :, None] * n[:, None, :]
    edge = np.roll(proj, -1, axis=1) - proj
    elen = np.linalg.norm(edge, axis=2)
    eunit = np.where(elen[:, :, None] > 0, edge / np.where(elen > 0, elen, 1.0)[:, :, None], 0.0)
    rows = np.empty((q.shape[0], _NCOL))
    rows[:, _V : _V + 12] = q.reshape(-1, 12)
    rows[:, _P : _P + 12] = proj.reshape(-1, 12)
    rows[:, _E : _E + 12] = eunit.reshape(-1, 12)
    rows[:, _L : _L + 4] = elen
    rows[:, _C : _C + 3] = cen
    rows[:, _N : _N + 3] = n
    rows[:, _A] = area
    rows[:, _R] = rad
    return PanelData(rows)


@njit(cache=True)
def _tri_solid_angle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Signed solid angle of triangle (a, b, c) at p, positive on its right-hand normal side."""
    r1x, r1y, r1z = ax - px, ay - py, az - pz
    r2x, r2y, r2z = bx - px, by - py, bz - pz
    r3x, r3y, r3z = cx - px, cy - py, cz - pz
    l1 = np.sqrt(r1x * r1x + r1y * r1y + r1z * r1z)
    l2 = np.sqrt(r2x * r2x + r2y * r2y + r2z * r2z)
    l3 = np.sqrt(r3x * r3x + r3y * r3y + r3z * r3z)
    trip = (
        r1x * (r2y * r3z - r2z * r3y)
        + r1y * (r2z * r3x - r2x * r3z)
        + r1z * (r2x * r3y - r2y * r3x)
    )
    den = (
        l1 * l2 * l3
        + (r1x * r2x + r1y * r2y + r1z * r2z) * l3
        + (r1x * r3x + r1y * r3y + r1z * r3z) * l2
        + (r2x * r3x + r2y * r3y + r2z * r3z) * l1
    )
    # Van Oosterom & Strackee (1983): tan(Omega/2) = -trip/den for our orientation.
    return -2.0 * np.arctan2(trip, den)


@njit(cache=True)
def _doublet_exact(row, px, py, pz):
    ax, ay, az = row[_V], row[_V + 1], row[_V + 2]
    bx, by, bz = row[_V + 3], row[_V + 4], row[_V + 5]
    cx, cy, cz = row[_V + 6], row[_V + 7], row[_V + 8]
    dx, dy, dz = row[_V + 9], row[_V + 10], row[_V + 11]
    om = _tri_solid_angle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
    om += _tri_solid_angle(px, py, pz, ax, ay, az, cx, cy, cz, dx, dy, dz)
    return om * _INV_4PI


@njit(cache=True)
def _edge_sum(row, px, py, pz, grad):
    """sum_k delta_k L_k (grad=False) or sum_k nu_k L_k as (gx, gy, gz) (grad=True)."""
    nx, ny, nz = row[_N], row[_N + 1], row[_N + 2]
    acc = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    for k in range(4):
        d = row[_L + k]
        if d <= 0.0:
            continue
        vx = row[_P + 3 * k] - px
        vy = row[_P + 3 * k + 1] - py
        vz = row[_P + 3 * k + 2] - pz
        ex, ey, ez = row[_E + 3 * k], row[_E + 3 * k + 1], row[_E + 3 * k + 2]
        sa = vx * ex + vy * ey + vz * ez
        sb = sa + d
        cxx = vy * ez - vz * ey
        cyy = vz * ex - vx * ez
        czz = vx * ey - vy * ex
        rho = np.sqrt(cxx * cxx + cyy * cyy + czz * czz)
        if rho <= 1e-13 * d:  # on the edge line: delta_k = 0 and L_k is integrable
            continue
        lk = np.arcsinh(sb / rho) - np.arcsinh(sa / rho)
        # in-plane outward edge normal nu = e x n
        ux = ey * nz - ez * ny
        uy = ez * nx - ex * nz
        uz = ex * ny - ey * nx
        if grad:
            gx += ux * lk
            gy += uy * lk
            gz += uz * lk
        else:
            acc += (vx * ux + vy * uy + vz * uz) * lk
    return acc, gx, gy, gz


@njit(cache=True)
def _source_doublet(row, px, py, pz, far2, is_self):
    """(S, D) of one panel at one point; far2 = squared switch distance."""
    rx = px - row[_C]
    ry = py - row[_C + 1]
    rz = pz - row[_C + 2]
    r2 = rx * rx + ry * ry + rz * rz
    area = row[_A]
    nx, ny, nz = row[_N], row[_N + 1], row[_N + 2]
    if r2 > far2 and not is_self:
        r = np.sqrt(r2)
        s = -area * _INV_4PI / r
        dd = area * _INV_4PI * (nx * rx + ny * ry + nz * rz) / (r2 * r)
        return s, dd
    if is_self:
        dd = -0.5
    else:
        dd = _doublet_exact(row, px, py, pz)
    acc, _, _, _ = _edge_sum(row, px, py, pz, False)
    z = nx * rx + ny * ry + nz * rz
    s = -_INV_4PI * acc + z * dd
    if is_self:
        s = -_INV_4PI * acc
    return s, dd


@njit(parallel=True, cache=True)
def _matrices(points, rows, self_idx, far_factor, with_source):
    m = points.shape[0]
    n = rows.shape[0]
    dmat = np.empty((m, n))
    smat = np.empty((m, n) if with_source else (1, 1))
    for i in prange(m):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        si = self_idx[i]
        for k in range(n):
            far2 = (2.0 * far_factor * rows[k, _R]) ** 2
            if with_source:
                s, d = _source_doublet(rows[k], px, py, pz, far2, k == si)
                smat[i, k] = s
                dmat[i, k] = d
            else:
                rx = px - rows[k, _C]
                ry = py - rows[k, _C + 1]
                rz = pz - rows[k, _C + 2]
                r2 = rx * rx + ry * ry + rz * rz
                if k == si:
                    dmat[i, k] = -0.5
                elif r2 > far2:
                    dn = rows[k, _N] * rx + rows[k, _N + 1] * ry + rows[k, _N + 2] * rz
                    dmat[i, k] = rows[k, _A] * _INV_4PI * dn / (r2 * np.sqrt(r2))
                else:
                    dmat[i, k] = _doublet_exact(rows[k], px, py, pz)
    return dmat, smat


def _points(points: np.ndarray) -> np.ndarray:
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (m, 3), got {p.shape}")
    return p


def _self_index(self_idx, m: int) -> np.ndarray:
    if self_idx is None:
        return np.full(m, -1, dtype=np.int64)
    s = np.ascontiguousarray(self_idx, dtype=np.int64)
    if s.shape != (m,):
        raise ValueError("self_idx must have one entry per point")
    return s


def influence_matrices(
    points: np.ndarray,
    panels: PanelData,
    self_idx: np.ndarray | None = None,
    far_factor: float = FAR_FACTOR,
    with_source: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Dense doublet and source influence matrices D[i, k], S[i, k] of panels at points.

    ``self_idx[i] = k`` marks point i as the collocation point (centroid) of panel k, whose
    entries take the interior limits (D = -1/2, S = its in-plane value). ``far_factor``
    sets the multipole switch in panel diameters (``np.inf``: exact everywhere). With
    ``with_source=False`` only D is built (wake-doublet columns) and S is None.
    """
    p = _points(points)
    d, s = _matrices(
        p, panels.rows, _self_index(self_idx, p.shape[0]), float(far_factor), bool(with_source)
    )
    return d, (s if with_source else None)


@njit(parallel=True, cache=True)
def _potential(points, rows, sigma, mu, far_factor, self_idx):
    m = points.shape[0]
    n = rows.shape[0]
    out = np.empty(m)
    for i in prange(m):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        acc = 0.0
        for k in range(n):
            far2 = (2.0 * far_factor * rows[k, _R]) ** 2
            s, d = _source_doublet(rows[k], px, py, pz, far2, k == self_idx[i])
            acc += sigma[k] * s + mu[k] * d
        out[i] = acc
    return out


def potential(
    points: np.ndarray,
    panels: PanelData,
    sigma: np.ndarray | None,
    mu: np.ndarray | None,
    far_factor: float = FAR_FACTOR,
    self_idx: np.ndarray | None = None,
) -> np.ndarray:
    """Matrix-free potential sum_k (sigma_k S_k + mu_k D_k) at points (m,).

    Either strength array may be None (treated as zero). Same normalisation and far-field
    rule as :func:`influence_matrices`.
    """
    p = _points(points)
    z = np.zeros(panels.n)
    sg = z if sigma is None else np.ascontiguousarray(sigma, dtype=np.float64)
    mm = z if mu is None else np.ascontiguousarray(mu, dtype=np.float64)
    return _potential(p, panels.rows, sg, mm, float(far_factor), _self_index(self_idx, p.shape[0]))
