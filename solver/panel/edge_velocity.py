"""The NACA 0012 test case of the boundary layer: its edge velocity from the steady
panel solver (:mod:`solver.panel.steady`). It lives beside the panel method, so
the boundary-layer march (:mod:`solver.viscous`) imports nothing from the panel
method; its tests and benchmark build the test case from here."""

from __future__ import annotations

import numpy as np

from solver.panel.geometry import Resolution
from solver.panel.steady import steady_wing, surface_velocity

__all__ = [
    "naca0012_edge_velocity",
]


def naca0012_edge_velocity(
    n_chord: int, chord: float = 0.1, speed: float = 1.0, x_max: float = 0.99
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, s, U_e of the upper surface of a 2D NACA 0012 at zero incidence, from the
    stagnation point to x/c = ``x_max``: the project's steady panel solver (AR 1000, strip
    3, ``n_chord`` cosine-spaced panels a side; the centroids are the stations). At 64
    panels it matches Abbott & von Doenhoff's tabulated v/V (1.188 at x/c 0.1, 1.108 at
    0.5, 0.978 at 0.9) to 0.5 %. The stations stop short of the trailing edge: the inviscid
    closed trailing edge is a stagnation point the viscous flow never sees."""
    r = steady_wing(1000.0, 0.0, Resolution(n_chord, 6, 2, "cosine"), chord=chord, speed=speed)
    v = surface_velocity(r.mesh, r.mu, np.array([speed, 0.0, 0.0]))
    idx = np.arange(3 * 2 * n_chord + n_chord, 4 * 2 * n_chord)  # strip 3 upper, LE to TE
    pts = np.vstack([[0.0, 0.0], r.mesh.centroids[idx, :2]])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    u = np.r_[0.0, np.linalg.norm(v[idx], axis=1)]
    keep = pts[:, 0] <= x_max * chord
    return pts[keep, 0], s[keep], u[keep]
