"""Numba kernels for velocities: panel sources and doublets (vortex rings) and segments.

Same normalisation as :mod:`solver.panel.kernels` (velocities are ``+grad`` of its
potentials): a doublet panel of strength mu induces the velocity of a vortex ring of
circulation mu around its edges, traversed clockwise seen from the normal side
(:func:`ring_velocity` takes mu and does that internally). Vortex segments use the
Biot-Savart law desingularised with a Krasny core (``core``: |r1 x r2|^2 + core^2 |r0|^2 in
the denominator). Beyond ``far_factor`` panel diameters a panel is a point source / point
dipole at its centroid, as for the potentials.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

import solver.panel.kernels
from solver import validate
from solver.numba_cache import depend_on
from solver.panel.kernels import (
    _A,
    _C,
    _INV_4PI,
    _N,
    _R,
    _V,
    FAR_FACTOR,
    PanelData,
    _doublet_exact,
    _edge_sum,
    _points,
)

__all__ = [
    "body_velocity",
    "ring_velocity",
    "segment_velocity",
    "source_velocity",
]


@njit(parallel=True, cache=True)
def _source_velocity(points, rows, sigma, far_factor):
    m = points.shape[0]
    n = rows.shape[0]
    out = np.zeros((m, 3))
    for i in prange(m):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for k in range(n):
            rx = px - rows[k, _C]
            ry = py - rows[k, _C + 1]
            rz = pz - rows[k, _C + 2]
            r2 = rx * rx + ry * ry + rz * rz
            far2 = (2.0 * far_factor * rows[k, _R]) ** 2
            if r2 > far2:
                f = sigma[k] * rows[k, _A] * _INV_4PI / (r2 * np.sqrt(r2))
                ux += f * rx
                uy += f * ry
                uz += f * rz
            else:
                d = _doublet_exact(rows[k], px, py, pz)
                _, gx, gy, gz = _edge_sum(rows[k], px, py, pz, True)
                ux += sigma[k] * (_INV_4PI * gx + d * rows[k, _N])
                uy += sigma[k] * (_INV_4PI * gy + d * rows[k, _N + 1])
                uz += sigma[k] * (_INV_4PI * gz + d * rows[k, _N + 2])
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz
    return out


def source_velocity(
    points: np.ndarray, panels: PanelData, sigma: np.ndarray, far_factor: float = FAR_FACTOR
) -> np.ndarray:
    """Velocity (m, 3) induced by constant-strength source panels at points off the panels.

    grad S = (1/4 pi) sum_k nu_k L_k + D n exactly (nu_k the in-plane outward edge normals),
    a point source beyond the far-field switch. Singular on panel edges (log).
    """
    p = _points(points)
    return _source_velocity(
        p, panels.rows, np.ascontiguousarray(sigma, dtype=np.float64), float(far_factor)
    )


@njit(parallel=True, cache=True, fastmath=True)
def _body_velocity(px, py, pz, cx, cy, cz, qs, mx, my, mz, far2, rows, sigma, mu, core2):
    """Two passes per target: a branch-free (vectorizing) far field of every panel masked
    by r^2 > far2 that also counts the near pairs, then, only for targets that have near
    pairs, the exact source gradient and the cored vortex ring of those pairs."""
    m = px.shape[0]
    n = cx.shape[0]
    out = np.zeros((m, 3))
    for i in prange(m):
        x, y, z = px[i], py[i], pz[i]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        near = 0
        for k in range(n):
            rx = x - cx[k]
            ry = y - cy[k]
            rz = z - cz[k]
            r2 = rx * rx + ry * ry + rz * rz
            ir2 = 1.0 / r2
            ir3 = ir2 / np.sqrt(r2)
            mr = 3.0 * (mx[k] * rx + my[k] * ry + mz[k] * rz) * ir2
            # point source q r / r^3 plus point dipole (m - 3 (m.r) r / r^2) / r^3
            fx = ((qs[k] - mr) * rx + mx[k]) * ir3
            fy = ((qs[k] - mr) * ry + my[k]) * ir3
            fz = ((qs[k] - mr) * rz + mz[k]) * ir3
            far = r2 > far2[k]
            ux += fx if far else 0.0
            uy += fy if far else 0.0
            uz += fz if far else 0.0
            near += 0 if far else 1
        if near > 0:
            for k in range(n):
                rx = x - cx[k]
                ry = y - cy[k]
                rz = z - cz[k]
                if rx * rx + ry * ry + rz * rz > far2[k]:
                    continue
                row = rows[k]
                d = _doublet_exact(row, x, y, z)
                _, gx, gy, gz = _edge_sum(row, x, y, z, True)
                sg = sigma[k]
                ux += sg * (_INV_4PI * gx + d * row[_N])
                uy += sg * (_INV_4PI * gy + d * row[_N + 1])
                uz += sg * (_INV_4PI * gz + d * row[_N + 2])
                for e in range(4):
                    f = (e + 1) % 4  # clockwise seen from the normal side: e+1 -> e
                    vx, vy, vz = _segment(
                        x, y, z,
                        row[_V + 3 * f], row[_V + 3 * f + 1], row[_V + 3 * f + 2],
                        row[_V + 3 * e], row[_V + 3 * e + 1], row[_V + 3 * e + 2],
                        mu[k], core2,
                    )  # fmt: skip
                    ux += vx
                    uy += vy
                    uz += vz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz
    return out


def body_velocity(
    points: np.ndarray,
    panels: PanelData,
    sigma: np.ndarray,
    mu: np.ndarray,
    far_factor: float = FAR_FACTOR,
    core: float = 0.0,
) -> np.ndarray:
    """Velocity (m, 3) of source (sigma) and doublet (mu) panels at points off the panels.

    Within ``far_factor`` panel diameters of a panel: the exact source gradient (as
    :func:`source_velocity`) and the doublet as its vortex ring with Krasny core ``core``
    (as :func:`ring_velocity`); beyond: a point source plus a point dipole at the centroid
    in one evaluation (the ring's far field; the core's effect there is O(core^2/r^2)).
    The body's velocity at the wake in one pass instead of two kernels.
    """
    p = _points(points)
    r = panels.rows
    sg = np.ascontiguousarray(sigma, dtype=np.float64)
    mm = np.ascontiguousarray(mu, dtype=np.float64)
    cen = r[:, _C : _C + 3]
    w = r[:, _A] * _INV_4PI
    mom = (w * mm)[:, None] * r[:, _N : _N + 3]
    far2 = (2.0 * float(far_factor) * r[:, _R]) ** 2
    c = [np.ascontiguousarray(cen[:, j]) for j in range(3)]
    mv = [np.ascontiguousarray(mom[:, j]) for j in range(3)]
    pc = [np.ascontiguousarray(p[:, j]) for j in range(3)]
    return _body_velocity(*pc, *c, w * sg, *mv, far2, r, sg, mm, float(core) ** 2)


@njit(cache=True, fastmath=True)
def _segment(px, py, pz, ax, ay, az, bx, by, bz, gam, core2):
    """Biot-Savart velocity of a straight segment a->b of circulation gam (Krasny core)."""
    r1x, r1y, r1z = px - ax, py - ay, pz - az
    r2x, r2y, r2z = px - bx, py - by, pz - bz
    r0x, r0y, r0z = bx - ax, by - ay, bz - az
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    l1 = np.sqrt(r1x * r1x + r1y * r1y + r1z * r1z)
    l2 = np.sqrt(r2x * r2x + r2y * r2y + r2z * r2z)
    r0sq = r0x * r0x + r0y * r0y + r0z * r0z
    den = cx * cx + cy * cy + cz * cz + core2 * r0sq
    # Singular kernel on the segment's line (core2 = 0): no self-induction.
    if den <= 1e-24 * r0sq * r0sq or l1 == 0.0 or l2 == 0.0:
        return 0.0, 0.0, 0.0
    dot = (r0x * r1x + r0y * r1y + r0z * r1z) / l1 - (r0x * r2x + r0y * r2y + r0z * r2z) / l2
    f = gam * _INV_4PI * dot / den
    return f * cx, f * cy, f * cz


@njit(parallel=True, cache=True, fastmath=True)
def _segments_at(points, a, b, gam, core2):
    m = points.shape[0]
    n = a.shape[0]
    out = np.zeros((m, 3))
    for i in prange(m):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for k in range(n):
            vx, vy, vz = _segment(
                px, py, pz, a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2], gam[k], core2
            )
            ux += vx
            uy += vy
            uz += vz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz
    return out


def segment_velocity(
    points: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    gamma: np.ndarray,
    core: float = 0.0,
) -> np.ndarray:
    """Velocity (m, 3) of straight vortex segments start->end with circulations gamma.

    Desingularised Biot-Savart: |r1 x r2|^2 is replaced by |r1 x r2|^2 + core^2 |r0|^2
    (``core`` a length; Krasny 1986 style, the form commonly used for vortex-lattice
    wakes). ``core = 0`` is the singular law with zero self-induction on the segment line.
    """
    p = _points(points)
    a = _points(starts)
    b = _points(ends)
    g = np.ascontiguousarray(gamma, dtype=np.float64)
    if not (a.shape == b.shape and g.shape == (a.shape[0],)):
        raise ValueError("starts, ends and gamma must describe the same segments")
    validate.non_negative("core", core)
    return _segments_at(p, a, b, g, float(core) ** 2)


@njit(parallel=True, cache=True, fastmath=True)
def _rings_at(points, quads, mu, core2):
    m = points.shape[0]
    n = quads.shape[0]
    out = np.zeros((m, 3))
    for i in prange(m):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for k in range(n):
            g = mu[k]
            for e in range(4):
                # clockwise seen from the normal side: vertex e+1 -> e
                f = (e + 1) % 4
                vx, vy, vz = _segment(
                    px, py, pz,
                    quads[k, f, 0], quads[k, f, 1], quads[k, f, 2],
                    quads[k, e, 0], quads[k, e, 1], quads[k, e, 2],
                    g, core2,
                )  # fmt: skip
                ux += vx
                uy += vy
                uz += vz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz
    return out


def ring_velocity(
    points: np.ndarray, quads: np.ndarray, mu: np.ndarray, core: float = 0.0
) -> np.ndarray:
    """Velocity (m, 3) induced by doublet panels ``quads`` (n, 4, 3) of strengths ``mu``.

    Each constant-strength doublet panel is the vortex ring of circulation mu along its
    edges (clockwise seen from the normal side, i.e. the velocity is grad of mu D);
    exact for non-planar panels. ``core`` as in :func:`segment_velocity`.
    """
    p = _points(points)
    q = np.ascontiguousarray(quads, dtype=np.float64)
    g = np.ascontiguousarray(mu, dtype=np.float64)
    if q.ndim != 3 or q.shape[1:] != (4, 3) or g.shape != (q.shape[0],):
        raise ValueError("quads must be (n, 4, 3) and mu (n,)")
    validate.non_negative("core", core)
    return _rings_at(p, q, g, float(core) ** 2)


# kernels here call numba functions of other files: recompile when those change
depend_on(globals(), solver.panel.kernels)
