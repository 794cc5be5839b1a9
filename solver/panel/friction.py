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
   along the centroids, solved by the ``march`` kernel (laminar Thwaites, e^N or Michel
   transition, Green's or Head's turbulent closure, separation or a short bubble:
   :mod:`solver.viscous.boundary_layer`);
4. the wall shear tau = 1/2 rho U_e^2 Cf acts on each panel along the local relative flow
   direction q / |q| (spanwise flow included), times the panel area.

The tip caps carry no boundary layer (their area is < 1 % of the wing's at AR >= 1 for
the default two-panel caps; neglected, not modelled). Friction downstream of a separation
is zero (the march's rule); the separation points per strip and surface are reported.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

import solver.viscous.boundary_layer_nb
from solver.numba_cache import depend_on
from solver.viscous import lag_entrainment, pchip_nb, transition
from solver.viscous.boundary_layer_nb import march_surface

__all__ = ["FrictionLoads", "friction_loads_nb", "strip_loops"]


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


@nb.njit(cache=True)
def _stagnation(qs: np.ndarray, n_chord: int) -> int:
    """Index k of the loop with qs[k] < 0 <= qs[k + 1] nearest the leading edge (the
    leading-edge pair when there is none, e.g. at rest)."""
    k, best = n_chord - 1, np.inf
    for i in range(qs.size - 1):
        if qs[i] < 0.0 <= qs[i + 1] and abs(i - (n_chord - 0.5)) < best:
            k, best = i, abs(i - (n_chord - 0.5))
    return k


@nb.njit(cache=True)
def _surface_nb(s_loop, qs, idx, s0, nu, trip, chord, cf_out, opts):
    """Compiled boundary layer of one surface: Cf at the panels ``idx`` into ``cf_out``;
    returns the separation arc length / chord (NaN if attached). ``opts`` the kernel's
    (correlation, transition, n_crit, closure, bubble). A surface of a single panel (the
    stagnation point beside the trailing edge, at large pitch amplitudes) has no line to
    march: that panel takes Blasius' laminar Cf = 0.664 / sqrt(Re_s) at its own arc length."""
    n = idx.size
    if n == 0:
        return np.nan
    s = np.zeros(n + 1)
    u = np.zeros(n + 1)
    for i in range(n):
        # stations strictly increasing, speeds > 0 (a centroid on the stagnation point)
        s[i + 1] = max(abs(s_loop[idx[i]] - s0), s[i] + 1e-9 * chord)
        u[i + 1] = max(abs(qs[idx[i]]), 1e-12)
    if n == 1:
        cf_out[0] = 0.664 / np.sqrt(u[1] * s[1] / nu)
        return np.nan
    cf, theta, h = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    state, _, s_sep = march_surface(s, u, nu, trip, cf, theta, h, opts[0], opts[1], opts[2],
                                    opts[3], opts[4])  # fmt: skip
    for i in range(n):
        cf_out[i] = cf[i + 1]
    return s_sep / chord if state == 2 else np.nan


@nb.njit(cache=True)
def _strips_nb(centroids, t1, areas, q_b, omega_cross_r, rate, loops, density, nu, chord,
               trip, force, sep_up, sep_lo, x_stag, opts):  # fmt: skip
    n_span, n_loop = loops.shape
    n_chord = n_loop // 2
    work = 0.0
    qs = np.empty(n_loop)
    s_loop = np.empty(n_loop)
    for j in range(n_span):
        p = loops[j]
        for i in range(n_loop):
            qs[i] = (
                q_b[p[i], 0] * t1[p[i], 0] + q_b[p[i], 1] * t1[p[i], 1] + q_b[p[i], 2] * t1[p[i], 2]
            )
        s_loop[0] = 0.0
        for i in range(1, n_loop):
            d = centroids[p[i]] - centroids[p[i - 1]]
            s_loop[i] = s_loop[i - 1] + np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        k = _stagnation(qs, n_chord)
        frac = -qs[k] / (qs[k + 1] - qs[k]) if qs[k + 1] != qs[k] else 0.5
        frac = min(max(frac, 0.0), 1.0)
        s0 = s_loop[k] + frac * (s_loop[k + 1] - s_loop[k])
        ck, ck1 = centroids[p[k]], centroids[p[k + 1]]
        x_stag[j] = (ck[0] + frac * (ck1[0] - ck[0])) / chord
        for side in range(2):
            if side == 0:
                idx = np.arange(k + 1, n_loop)
            else:
                idx = np.arange(k, -1, -1)
            cf = np.empty(idx.size)
            sep = _surface_nb(s_loop, qs, idx, s0, nu, trip, chord, cf, opts)
            if side == 0:
                sep_up[j] = sep
            else:
                sep_lo[j] = sep
            for i in range(idx.size):
                pid = p[idx[i]]
                q = q_b[pid]
                speed = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
                if speed <= 0.0 or cf[i] == 0.0:
                    continue
                scale = 0.5 * density * qs[idx[i]] ** 2 * cf[i] * areas[pid] / speed
                for c in range(3):
                    force[c] += scale * q[c]
                    work -= rate * scale * q[c] * omega_cross_r[pid, c]
    return work


def friction_loads_nb(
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
    trip: float = np.inf,
    options: tuple = (1, 1, 9.0, 1, 0),
) -> FrictionLoads:
    """Friction force and power on the wing from the boundary layer of every strip, all
    strips in one numba call (a Python loop over them cost ~100 us per strip, 75 % of an
    rl-preset step).

    ``centroids``, ``t1`` (loop tangents), ``areas`` of the mesh panels (body frame), ``q_b``
    the surface velocity relative to the body (body frame) of this step, ``omega_cross_r``
    per unit pitch rate and the pitch ``rate`` [rad/s]; ``loops`` from :func:`strip_loops`;
    ``trip`` a forced transition arc length (inf: none), ``options`` the boundary layer's
    (correlation, transition, n_crit, closure, bubble) codes
    (:func:`solver.viscous.boundary_layer_nb.options_codes`; default White, e^9, Green, no bubble).
    """
    n_span = loops.shape[0]
    force = np.zeros(3)
    sep_up, sep_lo, x_stag = (np.full(n_span, np.nan) for _ in range(3))
    work = _strips_nb(np.ascontiguousarray(centroids), np.ascontiguousarray(t1), areas,
                      np.ascontiguousarray(q_b), omega_cross_r, float(rate), loops,
                      float(density), float(nu), float(chord), float(trip), force, sep_up,
                      sep_lo, x_stag, (int(options[0]), int(options[1]), float(options[2]),
                                       int(options[3]), int(options[4])))  # fmt: skip
    return FrictionLoads(force, work, sep_up, sep_lo, x_stag)


# the kernels inline the boundary-layer march and its closures: recompile when they change
depend_on(globals(), solver.viscous.boundary_layer_nb, lag_entrainment, pchip_nb, transition)
