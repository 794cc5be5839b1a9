"""Skin friction on the wing: the integral boundary layer of every spanwise strip, each step.

The seed's viscous model (Ayancik et al. 2019, appendix A): "a boundary layer solver ...
uses the outer potential flow to calculate the skin friction drag using a von Karman
momentum integral approach". Per strip of the wing mesh (the section loop of ``2 n_chord``
panels, lower trailing edge -> leading edge -> upper trailing edge, see
:mod:`solver.panel.geometry`):

1. the edge velocity is the BEM's tangential surface velocity relative to the body, along
   the loop direction t1 at the panel centroids (``q . t1``: < 0 where the flow runs aft on
   the lower surface, > 0 on the upper);
2. the stagnation point is where it changes sign near the leading edge (it moves with the
   pitch: found each step, linearly interpolated between the two centroids);
3. each surface is one boundary-layer line from there to the trailing edge, arc length
   along the centroids, solved by the ``march`` kernel (laminar Thwaites, Michel
   transition, Head turbulent, separation: :mod:`solver.boundary_layer`);
4. the wall shear tau = 1/2 rho U_e^2 Cf acts on each panel along the local relative flow
   direction q / |q| (spanwise flow included), times the panel area.

The tip caps carry no boundary layer (their area is < 1 % of the wing's at AR >= 1 for
the default two-panel caps; neglected, not modelled). Friction downstream of a separation
is zero (the march's rule); the separation points per strip and surface are reported.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

__all__ = ["FrictionLoads", "friction_loads", "strip_loops"]


class FrictionLoads(NamedTuple):
    """Friction on the wing at one step: ``force_b`` (3,) on the body [N], body frame;
    ``power`` [W] the pitching motion delivers against it; per strip (n_span,) the
    separation arc length from the stagnation point as a fraction of the chord on the
    ``upper`` and ``lower`` surface (NaN: attached to the trailing edge), and the
    stagnation point's chordwise position x/c (body frame)."""

    force_b: np.ndarray
    power: float
    separation_upper: np.ndarray
    separation_lower: np.ndarray
    stagnation_x: np.ndarray


def strip_loops(n_chord: int, n_span: int) -> np.ndarray:
    """(n_span, 2 n_chord) panel ids of every strip's section loop (the mesh's layout)."""
    return np.arange(n_span * 2 * n_chord).reshape(n_span, 2 * n_chord)


def _stagnation(qs: np.ndarray, n_chord: int) -> int:
    """Index k of the loop with qs[k] < 0 <= qs[k + 1] nearest the leading edge."""
    cross = np.flatnonzero((qs[:-1] < 0.0) & (qs[1:] >= 0.0))
    if cross.size == 0:  # no crossing (e.g. at rest): the leading-edge pair
        return n_chord - 1
    return int(cross[np.argmin(np.abs(cross - (n_chord - 0.5)))])


def _surface(s_loop, qs, idx, s0, nu, trip, march, chord):
    """Cf at the panels ``idx`` of one surface (stations from the stagnation point at arc
    length ``s0``), and the separation arc length / chord (NaN if attached)."""
    s = np.abs(s_loop[idx] - s0)
    u = np.abs(qs[idx])
    n = idx.size
    cf, theta, h = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    state, _, s_sep = march(np.concatenate([[0.0], s]), np.concatenate([[0.0], u]), nu, trip,
                            cf, theta, h)  # fmt: skip
    return cf[1:], (s_sep / chord if state == 2 else np.nan)


def friction_loads(
    centroids: np.ndarray,
    t1: np.ndarray,
    areas: np.ndarray,
    q_b: np.ndarray,
    omega_cross_r: np.ndarray,
    rate: float,
    loops: np.ndarray,
    density: float,
    nu: float,
    chord: float,
    march: Callable,
    trip: float = np.inf,
) -> FrictionLoads:
    """Friction force and power on the wing from the boundary layer of every strip.

    ``centroids``, ``t1`` (loop tangents), ``areas`` of the mesh panels (body frame), ``q_b``
    the surface velocity relative to the body (body frame) of this step, ``omega_cross_r``
    per unit pitch rate and the pitch ``rate`` [rad/s]; ``loops`` from :func:`strip_loops`;
    ``march`` the boundary-layer kernel ``march(s, u_e, nu, trip, cf, theta, h) -> (state,
    s_transition, s_separation)`` (:mod:`solver.boundary_layer_nb`).
    """
    n_span, n_loop = loops.shape
    n_chord = n_loop // 2
    force = np.zeros(3)
    work = 0.0
    sep_up, sep_lo, x_stag = (np.full(n_span, np.nan) for _ in range(3))
    for j in range(n_span):
        p = loops[j]
        qs = np.einsum("pk,pk->p", q_b[p], t1[p])
        c = centroids[p]
        s_loop = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
        k = _stagnation(qs, n_chord)
        frac = -qs[k] / (qs[k + 1] - qs[k]) if qs[k + 1] != qs[k] else 0.5
        frac = min(max(frac, 0.0), 1.0)
        s0 = s_loop[k] + frac * (s_loop[k + 1] - s_loop[k])
        x_stag[j] = (c[k, 0] + frac * (c[k + 1, 0] - c[k, 0])) / chord
        upper, lower = np.arange(k + 1, n_loop), np.arange(k, -1, -1)
        cf_u, sep_up[j] = _surface(s_loop, qs, upper, s0, nu, trip, march, chord)
        cf_l, sep_lo[j] = _surface(s_loop, qs, lower, s0, nu, trip, march, chord)
        for idx, cf in ((upper, cf_u), (lower, cf_l)):
            panels = p[idx]
            q = q_b[panels]
            speed = np.linalg.norm(q, axis=1)
            tau = 0.5 * density * np.abs(qs[idx]) ** 2 * cf
            direction = q / np.where(speed > 0.0, speed, 1.0)[:, None]
            f = (tau * areas[panels])[:, None] * direction  # on the body, along the flow
            force += f.sum(axis=0)
            work -= rate * float(np.einsum("pk,pk->", f, omega_cross_r[panels]))
    return FrictionLoads(force, work, sep_up, sep_lo, x_stag)
