"""Spatial order of the panel method's pieces on the half-cosine NACA 0012 section.

The unsteady 2D power converges slowly in the chordwise panel count (order 0.65 from 20 to
80 panels, ``benchmarks/results/bem_spatial_order.json``); these tests pin the pieces that
were measured to be clean, so a regression in them is not mistaken for that slow term: the
surface gradient is second order on an analytic field sampled at the centroids (at the
stretched leading-edge panels and at the one-sided trailing-edge stencil too), and the steady
lift and moment converge at about second order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.panel.geometry import Resolution, wing_mesh

C = 0.1


def _gradient_error(n: int, spacing: str) -> tuple[float, float]:
    """Max error (x c) of the surface gradient of sin(3x/c) + cos(2y/c) on the mid strip,
    over the whole strip and over x > 0.9 c (one-sided stencil at the trailing edge)."""
    m = wing_mesh(1000.0, Resolution(n, 6, 2, chordwise=spacing), C, 0.12)
    sl = slice(3 * 2 * n, 4 * 2 * n)
    p = m.centroids
    g = m.surface_gradient(np.sin(3 * p[:, 0] / C) + np.cos(2 * p[:, 1] / C))[sl]
    q, nrm = p[sl], m.normals[sl]
    exact = np.column_stack(
        [3 / C * np.cos(3 * q[:, 0] / C), -2 / C * np.sin(2 * q[:, 1] / C), np.zeros(len(q))]
    )
    exact -= np.sum(exact * nrm, axis=1)[:, None] * nrm
    err = np.linalg.norm(g - exact, axis=1) * C
    return float(err.max()), float(err[q[:, 0] > 0.9 * C].max())


@pytest.mark.parametrize("spacing", ["half_cosine", "cosine"])
def test_surface_gradient_is_second_order_on_an_analytic_field(spacing: str) -> None:
    # measured 40 -> 80 panels: half-cosine 1.94 (max, at the leading edge) / 1.97 (TE),
    # cosine 1.93 / 1.92; a first-order stencil would give about 1
    (e40, t40), (e80, t80) = (_gradient_error(n, spacing) for n in (40, 80))
    assert math.log2(e40 / e80) > 1.8
    assert math.log2(t40 / t80) > 1.8


@pytest.mark.slow
def test_steady_section_lift_and_moment_converge_at_second_order() -> None:
    from solver.panel.steady import steady_wing

    # measured (AR 1000, 4 deg): C_L 0.48957 / 0.48219 / 0.48033, C_M 0.12741 / 0.12535 /
    # 0.12481 at 20 / 40 / 80 panels: orders 1.99 and 1.95
    rows = [
        steady_wing(1000.0, 4.0, Resolution(n, 6, 2, chordwise="half_cosine")) for n in (20, 40, 80)
    ]
    for q in ("CL", "CM"):
        v = [getattr(r, q) for r in rows]
        assert math.log2((v[1] - v[0]) / (v[2] - v[1])) > 1.7
