"""Scipy's monotone cubic (PCHIP) interpolant rebuilt for the numba boundary-layer kernels.

The node slopes are ``scipy.interpolate.PchipInterpolator``'s (Fritsch-Carlson weighted
harmonic mean, Moler's three-point end slopes), so the compiled march sees the same edge
velocity between stations as the scipy march (tests/test_boundary_layer_nb.py).
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["hermite", "pchip_slopes"]


@nb.njit(cache=True, inline="always")
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@nb.njit(cache=True, inline="always")
def _pchip_edge(h0: float, h1: float, m0: float, m1: float) -> float:
    """End slope of scipy's PchipInterpolator (Moler's three-point, shape preserving)."""
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if _sign(d) != _sign(m0):
        return 0.0
    if _sign(m0) != _sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return d


@nb.njit(cache=True)
def pchip_slopes(s: np.ndarray, u: np.ndarray, d: np.ndarray) -> None:
    """Node slopes of scipy's PchipInterpolator (Fritsch-Carlson weighted harmonic mean,
    zero at a local extremum) written into ``d``; needs n >= 3."""
    n = s.shape[0]
    for k in range(1, n - 1):
        h0, h1 = s[k] - s[k - 1], s[k + 1] - s[k]
        m0, m1 = (u[k] - u[k - 1]) / h0, (u[k + 1] - u[k]) / h1
        if m0 == 0.0 or m1 == 0.0 or _sign(m0) != _sign(m1):
            d[k] = 0.0
        else:
            w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
            d[k] = (w1 + w2) / (w1 / m0 + w2 / m1)
    h0, h1 = s[1] - s[0], s[2] - s[1]
    d[0] = _pchip_edge(h0, h1, (u[1] - u[0]) / h0, (u[2] - u[1]) / h1)
    h0, h1 = s[n - 1] - s[n - 2], s[n - 2] - s[n - 3]
    d[n - 1] = _pchip_edge(h0, h1, (u[n - 1] - u[n - 2]) / h0, (u[n - 2] - u[n - 3]) / h1)


@nb.njit(cache=True, inline="always")
def hermite(
    a: float, b: float, ua: float, ub: float, da: float, db: float, x: float
) -> tuple[float, float]:
    """Value and slope at ``x`` of the cubic Hermite piece on [a, b]."""
    hh = b - a
    t = (x - a) / hh
    t1 = 1.0 - t
    val = (1.0 + 2.0 * t) * t1 * t1 * ua + t * t1 * t1 * hh * da
    val += t * t * (3.0 - 2.0 * t) * ub + t * t * (t - 1.0) * hh * db
    der = 6.0 * t * (t - 1.0) * (ua - ub) / hh
    der += (3.0 * t * t - 4.0 * t + 1.0) * da + (3.0 * t * t - 2.0 * t) * db
    return val, der
