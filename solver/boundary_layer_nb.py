"""Numba twin of the integral boundary layer march of :mod:`solver.boundary_layer`.

:func:`march_surface` runs the same physics as :func:`solver.boundary_layer.solve_surface`
(with its defaults: Michel's free transition or a forced trip, whichever comes first, and
the layer stopped at a laminar separation) as one compiled kernel cheap enough to call for
every spanwise strip, both surfaces, every BEM time step. Laminar: Thwaites' method with
the Cebeci-Bradshaw (or White) fits of l(lambda), H(lambda); transition by Michel's
criterion or at ``trip`` with theta continuous and H restarted at ``H_TRANSITION``;
turbulent: Head's entrainment equations with Ludwieg-Tillmann skin friction, up to
``H_SEPARATION``. Downstream of a separation Cf = 0 and theta, H are NaN.

The edge velocity between stations is the scipy version's: the monotone cubic (PCHIP)
interpolant of the station values, rebuilt here with scipy's slope formulas, so the two
agree on the same stations however coarse (8-30 panel centroids a surface) instead of
differing by a discretisation (the trapezoid rule on the stations, tried on the 20-panel
NACA 0012, put theta 55 % off scipy's at the second station past the stagnation point, 0.3 %
downstream). int U^5 ds takes the same 4-point Gauss-Legendre rule per
interval, lambda the interpolant's slope at the stations, and Head's equations a
classical RK4 march on the interpolant with fixed substeps (at most ``_STEP_THETA``
momentum thicknesses and ``1 / _MIN_SUB`` of a station interval each) where scipy runs
an adaptive RK45 at rtol 1e-7: they agree to < 1e-4 in theta
(tests/test_boundary_layer_nb.py, benchmarks/bench_boundary_layer.py).
Left out: the ``on_laminar_separation="transition"`` (short-bubble) option and
``free_transition=False`` with a trip (here Michel still applies ahead of the trip).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

import solver.boundary_layer
from solver.boundary_layer import (
    H_SEPARATION,
    H_TRANSITION,
    LAMBDA_SEPARATION,
    NU_WATER,
    _check_line,
    _check_nu,
)
from solver.numba_cache import depend_on

__all__ = [
    "ATTACHED_LAMINAR",
    "FAILED",
    "SEPARATED",
    "TURBULENT",
    "SurfaceNB",
    "march_surface",
    "solve_surface_nb",
]

ATTACHED_LAMINAR, TURBULENT, SEPARATED = 0, 1, 2
FAILED = 3  # the turbulent march produced a non-finite state (not seen on valid input)
CORRELATION_CODES = {"cebeci_bradshaw": 0, "white": 1}
_GX = tuple(float(v) for v in np.polynomial.legendre.leggauss(4)[0])
_GW = tuple(float(v) for v in np.polynomial.legendre.leggauss(4)[1])
# RK4 substeps: at most this many momentum thicknesses and at least _MIN_SUB per station
# interval (the cubic U_e of coarse stations). Measured against a 0.5-theta, 200-per-
# interval reference: 3e-5 in theta, 5e-7 in turbulent separation; 100 theta gave 1.3e-4.
_STEP_THETA = 50.0
_MIN_SUB = 2
_LN10 = math.log(10.0)


class SurfaceNB(NamedTuple):
    """What :func:`solve_surface_nb` returns: ``cf``, ``theta`` (m), ``h`` at the stations
    (``cf = 0``, ``theta = h = NaN`` downstream of separation), ``state`` (0 laminar to
    the end, 1 turbulent at the end, 2 separated), ``s_transition`` and ``s_separation``
    (m, NaN when absent: a twin of the kernel's return, not of SurfaceBL's None)."""

    cf: np.ndarray
    theta: np.ndarray
    h: np.ndarray
    state: int
    s_transition: float
    s_separation: float


# --------------------------------------------------- correlations (boundary_layer.py)


@nb.njit(cache=True, inline="always")
def _thwaites_lh(lam: float, correlation: int) -> tuple[float, float]:
    """l(lambda), H(lambda): :func:`solver.boundary_layer.thwaites_correlations`."""
    if correlation == 1:
        x = min(max(lam, LAMBDA_SEPARATION), 0.25)
        z = 0.25 - x
        h = 2.0 + z * (4.14 + z * (-83.5 + z * (854.0 + z * (-3337.0 + z * 4576.0))))
        return (x - LAMBDA_SEPARATION) ** 0.62, h
    x = min(max(lam, LAMBDA_SEPARATION), 0.1)
    if x >= 0.0:
        return 0.22 + 1.57 * x - 1.8 * x * x, 2.61 - 3.75 * x + 5.24 * x * x
    return 0.22 + 1.402 * x + 0.018 * x / (x + 0.107), 2.088 + 0.0731 / (x + 0.14)


@nb.njit(cache=True, inline="always")
def _michel(re_x: float) -> float:
    """Michel's transition Re_theta: :func:`solver.boundary_layer.michel_re_theta`."""
    r = max(re_x, 1e-300)
    return 1.174 * (1.0 + 22400.0 / r) * r**0.46


@nb.njit(cache=True, inline="always")
def _head_h1(h: float) -> float:
    """Head's H1(H): :func:`solver.boundary_layer.head_h1`."""
    if h <= 1.6:
        return 0.8234 * abs(h - 1.1) ** -1.287 + 3.3
    return 1.5501 * abs(h - 0.6778) ** -3.064 + 3.3


@nb.njit(cache=True, inline="always")
def _h_of_h1(h1: float) -> float:
    """Head's H(H1): :func:`solver.boundary_layer.head_h_of_h1`."""
    d = max(h1 - 3.3, 1e-12)
    # powers as exp(p log d): one exp and one log where ``**`` costs more on the hot path
    if d >= 2.0:
        return 1.1 + 0.86 * math.exp(-0.777 * math.log(d))
    return 0.6778 + 1.1538 * math.exp(-0.326 * math.log(d))


@nb.njit(cache=True, inline="always")
def _lt_cf(h: float, th: float, u: float, nu: float) -> float:
    """Ludwieg-Tillmann Cf: :func:`solver.boundary_layer.ludwieg_tillmann`."""
    return 0.246 * math.exp(-0.678 * _LN10 * h - 0.268 * math.log(u * th / nu))


@nb.njit(cache=True, inline="always")
def _head_rhs(th: float, h1: float, u: float, du: float, nu: float) -> tuple[float, float]:
    """Head's (1958) d theta/ds and d H1/ds with Ludwieg-Tillmann Cf, as ``_head`` of
    :mod:`solver.boundary_layer` (H(H1), F(H1) fits of Cebeci & Bradshaw 1977)."""
    th = max(th, 1e-300)
    h = _h_of_h1(h1)
    dth = 0.5 * _lt_cf(h, th, u, nu) - (h + 2.0) * th * du / u
    f = 0.0306 * math.exp(-0.6169 * math.log(max(h1 - 3.0, 1e-12)))
    return dth, f / th - h1 * (du / u + dth / th)


# ------------------------------------------------------------- the PCHIP interpolant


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
def _pchip_slopes(s: np.ndarray, u: np.ndarray, d: np.ndarray) -> None:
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
def _hermite(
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


@nb.njit(cache=True)
def _rk4(
    x: float,
    dx: float,
    th: float,
    h1: float,
    seg: tuple[float, float, float, float, float, float],
    nu: float,
) -> tuple[float, float]:
    """One classical RK4 step of Head's equations from ``x`` on the Hermite piece ``seg``."""
    a, b, ua, ub, da, db = seg
    u0, du0 = _hermite(a, b, ua, ub, da, db, x)
    um, dum = _hermite(a, b, ua, ub, da, db, x + 0.5 * dx)
    u1, du1 = _hermite(a, b, ua, ub, da, db, x + dx)
    k1t, k1h = _head_rhs(th, h1, u0, du0, nu)
    k2t, k2h = _head_rhs(th + 0.5 * dx * k1t, h1 + 0.5 * dx * k1h, um, dum, nu)
    k3t, k3h = _head_rhs(th + 0.5 * dx * k2t, h1 + 0.5 * dx * k2h, um, dum, nu)
    k4t, k4h = _head_rhs(th + dx * k3t, h1 + dx * k3h, u1, du1, nu)
    return (
        th + dx / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t),
        h1 + dx / 6.0 * (k1h + 2.0 * k2h + 2.0 * k3h + k4h),
    )


@nb.njit(cache=True)
def _locate_separation(
    x: float,
    dx: float,
    th: float,
    h1: float,
    h1_sep: float,
    seg: tuple[float, float, float, float, float, float],
    nu: float,
) -> float:
    """Step length in (0, dx] at which the RK4 step from (x, th, h1) reaches H1 = h1_sep
    (H = H_SEPARATION; H1 falls as H rises): Illinois regula falsi, after bisecting while
    the step's end is non-finite (H1 past its 3.3 asymptote inside the step)."""
    lo, flo = 0.0, h1 - h1_sep
    hi = dx
    fhi = _rk4(x, hi, th, h1, seg, nu)[1] - h1_sep
    for _ in range(60):  # a non-finite end: the crossing lies in an earlier part of the step
        if math.isfinite(fhi):
            break
        mid = 0.5 * (lo + hi)
        fm = _rk4(x, mid, th, h1, seg, nu)[1] - h1_sep
        if math.isfinite(fm) and fm > 0.0:
            lo, flo = mid, fm
        else:
            hi, fhi = mid, fm
    if not math.isfinite(fhi):
        return hi
    side = 0
    for _ in range(60):
        c = lo - flo * (hi - lo) / (fhi - flo)
        fc = _rk4(x, c, th, h1, seg, nu)[1] - h1_sep
        if abs(fc) < 1e-10 or hi - lo < 1e-13 * dx:
            return c
        if fc > 0.0:
            lo, flo = c, fc
            if side == 1:
                fhi *= 0.5  # Illinois: stop the stale end from freezing the bracket
            side = 1
        else:
            hi, fhi = c, fc
            if side == -1:
                flo *= 0.5
            side = -1
    return lo - flo * (hi - lo) / (fhi - flo)


@nb.njit(cache=True)
def march_surface(
    s: np.ndarray,
    u_e: np.ndarray,
    nu: float,
    trip: float,
    cf: np.ndarray,
    theta: np.ndarray,
    h: np.ndarray,
    correlation: int = 0,
) -> tuple[int, float, float]:
    """Integral boundary layer along one surface line, written in place into ``cf``,
    ``theta``, ``h`` (all (n,), like ``s`` and ``u_e``); returns (state, s_transition,
    s_separation): state 0 laminar to the end, 1 turbulent at the end, 2 separated
    (laminar lambda <= -0.09 or turbulent H >= 2.4; downstream Cf = 0, theta = H = NaN),
    3 a non-finite turbulent march; the locations are NaN when absent. ``s`` increasing
    from s[0] >= 0 (m), ``u_e`` >= 0 at s[0] and > 0 downstream (m/s), n >= 3, ``nu`` > 0
    (m^2/s), ``trip`` a forced transition location (np.inf for none; Michel's criterion
    applies ahead of it), ``correlation`` 0 Cebeci-Bradshaw, 1 White. Input is not
    checked (see :func:`solve_surface_nb`); the physics is the module docstring's.
    """
    n = s.shape[0]
    d = np.empty(n)
    _pchip_slopes(s, u_e, d)
    s_tr, s_sep = np.nan, np.nan
    cum, th2, th2_prev, gs_prev, gt_prev = 0.0, 0.0, 0.0, -1.0, -1.0
    ev = n  # first station of the laminar march's event interval (n: no event)
    for i in range(n):
        ui = u_e[i]
        if i > 0:
            a, b = s[i - 1], s[i]
            half, mid = 0.5 * (b - a), 0.5 * (a + b)
            acc = 0.0
            for q in range(4):
                uq = _hermite(a, b, u_e[i - 1], ui, d[i - 1], d[i], mid + half * _GX[q])[0]
                uq = max(uq, 0.0)
                acc += _GW[q] * uq * uq * uq * uq * uq
            cum += half * acc
            th2 = 0.45 * nu * cum / ui**6
        elif ui == 0.0:
            # stagnation limit theta^2 = 0.075 nu / U' (Moran 1984); where PCHIP's end
            # slope is clipped to 0 (scipy raises there) take the first chord's slope
            slope = d[0] if d[0] > 0.0 else (u_e[1] - u_e[0]) / (s[1] - s[0])
            th2 = 0.075 * nu / slope
        else:
            th2 = 0.0  # a sharp leading edge (or s[0] taken as the origin of the layer)
        lam = th2 * d[i] / nu
        ell, hl = _thwaites_lh(lam, correlation)
        thi = math.sqrt(th2)
        theta[i], h[i] = thi, hl
        if ui <= 0.0:
            cf[i] = 0.0
        elif thi == 0.0:
            cf[i] = np.inf  # tau ~ s^-1/2 at a sharp leading edge, as scipy's version
        else:
            cf[i] = 2.0 * nu * ell / (ui * thi)
        gs = LAMBDA_SEPARATION - lam
        gt = ui * thi / nu - _michel(ui * s[i] / nu) if ui > 0.0 else -1.0
        x_sep, x_tr = np.inf, np.inf
        if gs >= 0.0:
            x_sep = s[0] if i == 0 else s[i - 1] - gs_prev / (gs - gs_prev) * (s[i] - s[i - 1])
        if gt >= 0.0:
            x_tr = s[0] if i == 0 else s[i - 1] - gt_prev / (gt - gt_prev) * (s[i] - s[i - 1])
        if trip <= s[i] and trip < x_tr:
            x_tr = trip
        if x_sep < np.inf or x_tr < np.inf:
            ev = i
            if x_sep <= x_tr:
                s_sep = x_sep
            else:
                s_tr = x_tr
            break
        th2_prev, gs_prev, gt_prev = th2, gs, gt
    if ev == n:
        return ATTACHED_LAMINAR, s_tr, s_sep
    if not math.isnan(s_sep):  # laminar separation: nothing downstream of it
        for j in range(ev, n):
            if s[j] > s_sep:
                cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
        return SEPARATED, s_tr, s_sep
    # transition: theta continuous (theta^2 linear between stations, as np.interp there)
    if ev == 0:
        th_tr2 = th2
    else:
        f = (s_tr - s[ev - 1]) / (s[ev] - s[ev - 1])
        th_tr2 = th2_prev + f * (th2 - th2_prev)
    th = math.sqrt(max(th_tr2, 0.0))
    if th <= 0.0:
        raise ValueError("transition where theta = 0 (a trip at a sharp leading edge)")
    h1 = _head_h1(H_TRANSITION)
    h1_sep = _head_h1(H_SEPARATION)
    x = s_tr
    state = TURBULENT
    for j in range(ev, n):
        if s[j] <= x:
            continue  # a station at the transition point keeps its laminar values
        if state != TURBULENT:
            cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
            continue
        seg = (s[j - 1], s[j], u_e[j - 1], u_e[j], d[j - 1], d[j])
        length = s[j] - x
        dx_max = min((s[j] - s[j - 1]) / _MIN_SUB, _STEP_THETA * th)
        m = max(1, int(math.ceil(length / dx_max)))
        dx = length / m
        for k in range(m):
            xk = x + k * dx
            th_n, h1_n = _rk4(xk, dx, th, h1, seg, nu)
            if h1_n <= h1_sep or not math.isfinite(h1_n):
                s_sep = xk + _locate_separation(xk, dx, th, h1, h1_sep, seg, nu)
                state = SEPARATED
                break
            if not math.isfinite(th_n):
                state = FAILED
                break
            th, h1 = th_n, h1_n
        x = s[j]
        if state != TURBULENT:
            cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
            continue
        hj = _h_of_h1(h1)
        theta[j], h[j] = th, hj
        cf[j] = _lt_cf(hj, th, u_e[j], nu)
    return state, s_tr, s_sep


# --------------------------------------------------------------- the Python wrapper


def solve_surface_nb(
    s: np.ndarray,
    u_e: np.ndarray,
    nu: float = NU_WATER,
    trip: float | None = None,
    *,
    correlation: str = "cebeci_bradshaw",
) -> SurfaceNB:
    """Checked call of :func:`march_surface`: the same inputs and ValueErrors as
    :func:`solver.boundary_layer.solve_surface` (nu finite > 0; s, u_e 1D of one length
    >= 3, finite, s strictly increasing from >= 0, u_e >= 0 first and > 0 downstream;
    ``trip`` None or finite >= s[0], not at a sharp leading edge where theta = 0), then
    new output arrays filled by the kernel. A non-finite turbulent march (state 3, not
    met on valid input) raises RuntimeError.
    """
    nu = _check_nu(nu)
    s, u = _check_line(s, u_e)
    if correlation not in CORRELATION_CODES:
        raise ValueError(
            f"unknown Thwaites correlation {correlation!r}; choose from {tuple(CORRELATION_CODES)}"
        )
    if trip is None:
        t = np.inf
    else:
        try:
            t = float(trip)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"trip must be a number or None, got {trip!r}") from exc
        if not (np.isfinite(t) and t >= s[0]):
            raise ValueError(f"trip must be a finite location >= s[0], got {trip!r}")
        if t == s[0] and u[0] > 0.0:
            raise ValueError("transition where theta = 0 (a trip at a sharp leading edge)")
    cf, theta, h = np.empty_like(s), np.empty_like(s), np.empty_like(s)
    state, s_tr, s_sep = march_surface(s, u, nu, t, cf, theta, h, CORRELATION_CODES[correlation])
    if state == FAILED:
        raise RuntimeError("the turbulent march became non-finite (Head's equations)")
    return SurfaceNB(cf, theta, h, int(state), float(s_tr), float(s_sep))


# the kernels inline the constants of solver/boundary_layer.py: recompile when it changes
depend_on(globals(), solver.boundary_layer)
