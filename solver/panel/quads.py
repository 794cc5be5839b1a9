"""The geometry of quadrilateral panels, computed in one place for the whole panel method.

A panel is four vertices (A, B, C, D), counter-clockwise seen from the side its normal
points to; a triangle is a quad with one vertex repeated. Meshes
(:mod:`solver.panel.geometry`), the kernels' packed panel data (:mod:`solver.panel.kernels`),
the wake (:mod:`solver.panel.wake`) and the steady solver all take normals, areas and
centroids from here, so every part of the solver sees the same panel.
"""

from __future__ import annotations

import numpy as np

__all__ = ["quad_area", "quad_cross", "quad_geometry"]


def quad_cross(quads: np.ndarray) -> np.ndarray:
    """``(C - A) x (D - B)`` (..., 3) of quads (..., 4, 3): twice the area times the normal.

    The one definition of a panel's normal and area in the project (exact for planar
    quads and for triangles given as quads with a repeated vertex).
    """
    q = np.asarray(quads)
    return np.cross(q[..., 2, :] - q[..., 0, :], q[..., 3, :] - q[..., 1, :])


def quad_area(quads: np.ndarray) -> np.ndarray:
    """Areas (...,) of quads (..., 4, 3): half the length of :func:`quad_cross`."""
    return 0.5 * np.linalg.norm(quad_cross(quads), axis=-1)


def quad_geometry(quads: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centroids (n, 3), unit normals (n, 3), areas (n,) and radii (n,) of quads (n, 4, 3).

    The normal is :func:`quad_cross` normalised, the area half its length, the centroid the
    area-weighted centroid of the triangles (A, B, C) and (A, C, D), the radius the largest
    centroid-vertex distance. Used by the meshes, the kernels' panel data and the wake, so
    all of them see the same panel. Raises ValueError on a zero-area panel.
    """
    q = np.asarray(quads)
    a, b, c, d = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    cross = quad_cross(q)
    norm = np.linalg.norm(cross, axis=1)
    if np.any(norm <= 0):
        raise ValueError("a panel has zero area")
    normals = cross / norm[:, None]
    areas = 0.5 * norm
    t1 = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    t2 = 0.5 * np.linalg.norm(np.cross(c - a, d - a), axis=1)
    centroids = ((a + b + c) * t1[:, None] + (a + c + d) * t2[:, None]) / (3.0 * (t1 + t2)[:, None])
    radii = np.max(np.linalg.norm(q - centroids[:, None, :], axis=2), axis=1)
    return centroids, normals, areas, radii
