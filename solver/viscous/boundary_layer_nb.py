"""Numba twin of the integral boundary layer march of :mod:`solver.viscous.boundary_layer`.

:func:`march_surface` runs the same physics as :func:`solver.viscous.boundary_layer.solve_surface`
as one compiled kernel cheap enough to call for every spanwise strip, both surfaces, every
BEM time step: Thwaites' laminar method (White's or Cebeci-Bradshaw's fits), transition by
the e^N envelope (:mod:`solver.viscous.transition`), Michel's criterion or a trip, with
theta continuous and H restarted at ``H_TRANSITION``; turbulent by Green's lag-entrainment
(:mod:`solver.viscous.lag_entrainment`) or Head's entrainment method with Ludwieg-Tillmann
friction, up to ``H_SEPARATION``; a laminar separation ends the layer or opens a short
bubble. Downstream of a separation Cf = 0 and theta, H are NaN.

The edge velocity between stations is scipy's PCHIP interpolant (:mod:`solver.viscous.
pchip_nb`), so the two agree on the same stations however coarse (8-30 panel centroids a
surface; the trapezoid rule on the stations put theta 55 % off near a stagnation point).
int U^5 ds takes the same 4-point Gauss-Legendre rule per interval, lambda the interpolant's
slope at the stations, the turbulent equations a classical RK4 march with fixed substeps (at
most ``_STEP_THETA`` momentum thicknesses, ``_STEP_THETA_GREEN`` for Green, ``1 / _MIN_SUB``
of an interval) where scipy runs an adaptive RK45: < 1e-4 apart in theta (tests).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

import solver.viscous.boundary_layer
from solver.nondim import NU_WATER
from solver.numba_cache import depend_on
from solver.viscous import lag_entrainment, pchip_nb
from solver.viscous import transition as transition_mod
from solver.viscous.boundary_layer import (
    H_SEPARATION,
    H_TRANSITION,
    LAMBDA_SEPARATION,
    LAMINAR_SEPARATION,
    _check_line,
    _check_nu,
)
from solver.viscous.lag_entrainment import check_closure, green_ce_eq_nb, green_cf_nb, green_rk4
from solver.viscous.pchip_nb import hermite, pchip_slopes
from solver.viscous.transition import (
    N_CRIT,
    bubble_length_nb,
    check_n_crit,
    check_transition,
    envelope_rate_nb,
)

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
# Green's lag equation relaxes faster (behind a trip near the leading edge): 10 theta holds
# theta within 1e-4 of scipy on 20 NACA 0012 stations; 50 theta gave 1.4e-2
_STEP_THETA_GREEN = 10.0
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
    """l(lambda), H(lambda): :func:`solver.viscous.boundary_layer.thwaites_correlations`."""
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
    """Michel's transition Re_theta: :func:`solver.viscous.boundary_layer.michel_re_theta`."""
    r = max(re_x, 1e-300)
    return 1.174 * (1.0 + 22400.0 / r) * r**0.46


@nb.njit(cache=True, inline="always")
def _head_h1(h: float) -> float:
    """Head's H1(H): :func:`solver.viscous.boundary_layer.head_h1`."""
    if h <= 1.6:
        return 0.8234 * abs(h - 1.1) ** -1.287 + 3.3
    return 1.5501 * abs(h - 0.6778) ** -3.064 + 3.3


@nb.njit(cache=True, inline="always")
def _h_of_h1(h1: float) -> float:
    """Head's H(H1): :func:`solver.viscous.boundary_layer.head_h_of_h1`."""
    d = max(h1 - 3.3, 1e-12)
    # powers as exp(p log d): one exp and one log where ``**`` costs more on the hot path
    if d >= 2.0:
        return 1.1 + 0.86 * math.exp(-0.777 * math.log(d))
    return 0.6778 + 1.1538 * math.exp(-0.326 * math.log(d))


@nb.njit(cache=True, inline="always")
def _lt_cf(h: float, th: float, u: float, nu: float) -> float:
    """Ludwieg-Tillmann Cf: :func:`solver.viscous.boundary_layer.ludwieg_tillmann`."""
    return 0.246 * math.exp(-0.678 * _LN10 * h - 0.268 * math.log(u * th / nu))


@nb.njit(cache=True, inline="always")
def _head_rhs(th: float, h1: float, u: float, du: float, nu: float) -> tuple[float, float]:
    """Head's (1958) d theta/ds and d H1/ds with Ludwieg-Tillmann Cf, as ``_head`` of
    :mod:`solver.viscous.boundary_layer` (H(H1), F(H1) fits of Cebeci & Bradshaw 1977)."""
    th = max(th, 1e-300)
    h = _h_of_h1(h1)
    dth = 0.5 * _lt_cf(h, th, u, nu) - (h + 2.0) * th * du / u
    f = 0.0306 * math.exp(-0.6169 * math.log(max(h1 - 3.0, 1e-12)))
    return dth, f / th - h1 * (du / u + dth / th)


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
    u0, du0 = hermite(a, b, ua, ub, da, db, x)
    um, dum = hermite(a, b, ua, ub, da, db, x + 0.5 * dx)
    u1, du1 = hermite(a, b, ua, ub, da, db, x + dx)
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
def _green_step(x, dx, y, seg, nu):  # fmt: skip
    """One RK4 step of Green's equations from ``x`` on the Hermite piece ``seg``."""
    a, b, ua, ub, da, db = seg
    u0, d0 = hermite(a, b, ua, ub, da, db, x)
    um, dm = hermite(a, b, ua, ub, da, db, x + 0.5 * dx)
    u1, d1 = hermite(a, b, ua, ub, da, db, x + dx)
    return green_rk4(dx, y, (u0, d0, um, dm, u1, d1), nu)


@nb.njit(cache=True)
def _green_separation(x, dx, y, h_sep, seg, nu):  # fmt: skip
    """Step length in (0, dx] at which the Green step from (x, y) reaches H = h_sep:
    bisection (H rises monotonically towards separation within one short step)."""
    lo, hi = 0.0, dx
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        hm = _green_step(x, mid, y, seg, nu)[1]
        if math.isfinite(hm) and hm < h_sep:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@nb.njit(cache=True)
def _turbulent(s, u_e, d, nu, s_tr, th, ev, closure, cf, theta, h):  # fmt: skip
    """The turbulent march from ``s_tr`` (theta ``th``, H = H_TRANSITION) over the stations
    past it (from ``ev``), Head (``closure`` 0) or Green (1); returns (state, s_sep)."""
    n = s.shape[0]
    h1_sep = _head_h1(H_SEPARATION)
    h1 = _head_h1(H_TRANSITION)
    hh, ce = H_TRANSITION, 0.0
    x = s_tr
    state, s_sep = TURBULENT, np.nan
    for j in range(ev, n):
        if s[j] <= x:
            continue  # a station at the transition point keeps its laminar values
        if state != TURBULENT:
            cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
            continue
        seg = (s[j - 1], s[j], u_e[j - 1], u_e[j], d[j - 1], d[j])
        if closure == 1 and x == s_tr:
            ce = green_ce_eq_nb(
                th, hh, hermite(seg[0], seg[1], seg[2], seg[3], seg[4], seg[5], x)[0], nu
            )
        length = s[j] - x
        step = _STEP_THETA_GREEN if closure == 1 else _STEP_THETA
        dx_max = min((s[j] - s[j - 1]) / _MIN_SUB, step * th)
        m = max(1, int(math.ceil(length / dx_max)))
        dx = length / m
        for k in range(m):
            xk = x + k * dx
            if closure == 1:
                th_n, h_n, ce_n = _green_step(xk, dx, (th, hh, ce), seg, nu)
                if h_n >= H_SEPARATION or not math.isfinite(h_n):
                    s_sep = xk + _green_separation(xk, dx, (th, hh, ce), H_SEPARATION, seg, nu)
                    state = SEPARATED
                    break
            else:
                th_n, h1_n = _rk4(xk, dx, th, h1, seg, nu)
                if h1_n <= h1_sep or not math.isfinite(h1_n):
                    s_sep = xk + _locate_separation(xk, dx, th, h1, h1_sep, seg, nu)
                    state = SEPARATED
                    break
            if not math.isfinite(th_n):
                state = FAILED
                break
            if closure == 1:
                th, hh, ce = th_n, h_n, ce_n
            else:
                th, h1 = th_n, h1_n
        x = s[j]
        if state != TURBULENT:
            cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
            continue
        theta[j] = th
        if closure == 1:
            h[j], cf[j] = hh, green_cf_nb(th, hh, u_e[j], nu)[1]
        else:
            h[j] = _h_of_h1(h1)
            cf[j] = _lt_cf(h[j], th, u_e[j], nu)
    return state, s_sep


@nb.njit(cache=True)
def march_surface(
    s: np.ndarray,
    u_e: np.ndarray,
    nu: float,
    trip: float,
    cf: np.ndarray,
    theta: np.ndarray,
    h: np.ndarray,
    correlation: int = 1,
    transition: int = 1,
    n_crit: float = N_CRIT,
    closure: int = 1,
    bubble: int = 0,
) -> tuple[int, float, float]:
    """Integral boundary layer along one surface line, written in place into ``cf``,
    ``theta``, ``h`` (all (n,), like ``s`` and ``u_e``); returns (state, s_transition,
    s_separation): state 0 laminar to the end, 1 turbulent at the end, 2 separated
    (laminar lambda <= -0.09 or turbulent H >= 2.4; downstream Cf = 0, theta = H = NaN),
    3 a non-finite turbulent march; the locations are NaN when absent. ``s`` increasing
    from s[0] >= 0 (m), ``u_e`` >= 0 at s[0] and > 0 downstream (m/s), n >= 3, ``nu`` > 0
    (m^2/s), ``trip`` a forced transition location (np.inf for none; the free criterion
    applies ahead of it), ``correlation`` 0 Cebeci-Bradshaw, 1 White; ``transition`` 0
    Michel, 1 e^N at ``n_crit``, 2 none; ``closure`` 0 Head, 1 Green; ``bubble`` 1 takes a
    laminar separation as a short bubble (``on_laminar_separation="transition"`` of the
    scipy march). Input is not checked (see :func:`solve_surface_nb`).
    """
    n = s.shape[0]
    d = np.empty(n)
    pchip_slopes(s, u_e, d)
    s_tr, s_sep = np.nan, np.nan
    cum, th2, th2_prev, gs_prev, gt_prev = 0.0, 0.0, 0.0, -1.0, -1.0
    n_e, n_prev, rate_prev = 0.0, 0.0, 0.0
    ev = n  # first station of the laminar march's event interval (n: no event)
    for i in range(n):
        ui = u_e[i]
        if i > 0:
            a, b = s[i - 1], s[i]
            half, mid = 0.5 * (b - a), 0.5 * (a + b)
            acc = 0.0
            for q in range(4):
                uq = hermite(a, b, u_e[i - 1], ui, d[i - 1], d[i], mid + half * _GX[q])[0]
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
        rate = envelope_rate_nb(hl, thi, ui * thi / nu) if ui > 0.0 else 0.0
        if i > 0:
            n_e += 0.5 * (rate_prev + rate) * (s[i] - s[i - 1])
        gs = LAMBDA_SEPARATION - lam
        if transition == 1:
            gt = n_e - n_crit
        elif transition == 0:
            gt = ui * thi / nu - _michel(ui * s[i] / nu) if ui > 0.0 else -1.0
        else:
            gt = -1.0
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
        th2_prev, gs_prev, gt_prev, n_prev, rate_prev = th2, gs, gt, n_e, rate
    if ev == n:
        return ATTACHED_LAMINAR, s_tr, s_sep
    # theta^2, H, N linear between stations (as np.interp there)
    f = (
        0.0
        if ev == 0
        else ((s_tr if math.isnan(s_sep) else s_sep) - s[ev - 1]) / (s[ev] - s[ev - 1])
    )
    th_ev2 = th2 if ev == 0 else th2_prev + f * (th2 - th2_prev)
    s_lsep = np.nan
    if not math.isnan(s_sep) and bubble == 1:  # a short bubble: transition at its end
        s_lsep = s_sep
        h_s = h[ev] if ev == 0 else h[ev - 1] + f * (h[ev] - h[ev - 1])
        n_s = n_e if ev == 0 else n_prev + f * (n_e - n_prev)
        u_s = u_e[0] if ev == 0 else hermite(s[ev - 1], s[ev], u_e[ev - 1], u_e[ev],
                                              d[ev - 1], d[ev], s_sep)[0]  # fmt: skip
        th_s = math.sqrt(max(th_ev2, 0.0))
        s_tr = s_sep + bubble_length_nb(n_s, transition == 1, h_s, th_s, u_s, nu, n_crit)
        s_sep = np.nan
        if s_tr > s[n - 1]:
            s_tr, s_sep = np.nan, s_lsep
    if not math.isnan(s_sep):  # laminar separation: nothing downstream of it
        for j in range(ev, n):
            if s[j] > s_sep:
                cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
        return SEPARATED, s_tr, s_sep
    th = math.sqrt(max(th_ev2, 0.0))
    if th <= 0.0:
        raise ValueError("transition where theta = 0 (a trip at a sharp leading edge)")
    if not math.isnan(s_lsep):  # no wall shear, H frozen: theta U^(H + 2) held
        for j in range(max(ev, 1), n):
            if s[j] > s_lsep and s[j] <= s_tr:
                cf[j], theta[j], h[j] = 0.0, th * (u_s / u_e[j]) ** (h_s + 2.0), h_s
            if s[j - 1] < s_tr <= s[j]:
                u_tr = hermite(s[j - 1], s[j], u_e[j - 1], u_e[j], d[j - 1], d[j], s_tr)[0]
        th *= (u_s / u_tr) ** (h_s + 2.0)
    state, s_sep = _turbulent(s, u_e, d, nu, s_tr, th, ev, closure, cf, theta, h)
    if not math.isnan(s_lsep) and state == SEPARATED and s_sep - s_tr < s_tr - s_lsep:
        for j in range(ev, n):  # no reattachment within the bubble's length: a long bubble
            if s[j] > s_lsep:
                cf[j], theta[j], h[j] = 0.0, np.nan, np.nan
        return SEPARATED, np.nan, s_lsep
    return state, s_tr, s_sep


# --------------------------------------------------------------- the Python wrapper


def solve_surface_nb(
    s: np.ndarray,
    u_e: np.ndarray,
    nu: float = NU_WATER,
    trip: float | None = None,
    *,
    correlation: str = "white",
    transition: str = "e_n",
    n_crit: float = N_CRIT,
    closure: str = "green",
    on_laminar_separation: str = "stop",
) -> SurfaceNB:
    """Checked call of :func:`march_surface`: the same inputs, options and ValueErrors as
    :func:`solver.viscous.boundary_layer.solve_surface` (nu finite > 0; s, u_e 1D of one length
    >= 3, finite, s strictly increasing from >= 0, u_e >= 0 first and > 0 downstream;
    ``trip`` None or finite >= s[0], not at a sharp leading edge where theta = 0; the
    transition, closure and laminar-separation names; n_crit finite > 0), then new output
    arrays filled by the kernel. A non-finite turbulent march (state 3, not met on valid
    input) raises RuntimeError.
    """
    nu = _check_nu(nu)
    s, u = _check_line(s, u_e)
    codes = options_codes(correlation, transition, n_crit, closure, on_laminar_separation)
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
    state, s_tr, s_sep = march_surface(s, u, nu, t, cf, theta, h, *codes)
    if state == FAILED:
        raise RuntimeError("the turbulent march became non-finite")
    return SurfaceNB(cf, theta, h, int(state), float(s_tr), float(s_sep))


def options_codes(
    correlation: str, transition: str, n_crit: float, closure: str, on_laminar_separation: str
) -> tuple[int, int, float, int, int]:
    """The kernel's (correlation, transition, n_crit, closure, bubble) arguments from the
    option names, each checked (ValueError naming the choices)."""
    if correlation not in CORRELATION_CODES:
        raise ValueError(
            f"unknown Thwaites correlation {correlation!r}; choose from {tuple(CORRELATION_CODES)}"
        )
    if on_laminar_separation not in LAMINAR_SEPARATION:
        raise ValueError(f"on_laminar_separation: choose from {LAMINAR_SEPARATION}, got "
                         f"{on_laminar_separation!r}")  # fmt: skip
    return (CORRELATION_CODES[correlation], check_transition(transition), check_n_crit(n_crit),
            check_closure(closure), LAMINAR_SEPARATION.index(on_laminar_separation))  # fmt: skip


# the kernels inline boundary_layer.py's constants and the closures: recompile on change
depend_on(globals(), solver.viscous.boundary_layer, transition_mod, lag_entrainment, pchip_nb)
