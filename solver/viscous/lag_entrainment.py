"""Green's lag-entrainment method for the turbulent part of the integral boundary layer.

Green, Weeks & Brooman (1973), incompressible and planar, with lambda = 1 (no secondary
strain): three ODEs along s in theta, H and the entrainment coefficient C_E,

* momentum: d theta/ds = Cf/2 - (H + 2) theta U_e'/U_e;
* entrainment: theta dH1/ds = C_E - H1 (Cf/2 - (H + 1) theta U_e'/U_e), with H1 = 3.15 +
  1.72 / (H - 1) - 0.01 (H - 1)^2, so dH/dH1 = -(H - 1)^2 / (1.72 + 0.02 (H - 1)^3);
* lag: theta dC_E/ds = F [2.8 / (H + H1) (C_tau,EQ0^1/2 - C_tau^1/2) + (theta U_e'/U_e)_EQ
  - theta U_e'/U_e], with F = (0.02 C_E + C_E^2 + 0.8 Cf0 / 3) / (0.01 + C_E), C_tau =
  0.024 C_E + 1.2 C_E^2 + 0.32 Cf0, (theta U_e'/U_e)_EQ = 1.25 / H (Cf/2 - ((H - 1) /
  (6.432 H))^2), C_E,EQ = H1 (Cf/2 - (H + 1) (theta U_e'/U_e)_EQ) and C_tau,EQ0 = C_tau(C_E,EQ);

closed by the flat-plate friction law Cf0 = 0.01013 / (log10 Re_theta - 1.02) - 0.00075,
H0 = 1 / (1 - 6.55 (Cf0 / 2)^1/2) and Cf = Cf0 (0.9 / (H / H0 - 0.4) - 0.5). On a flat
plate the layer relaxes to H ~ H0, so Cf follows the flat-plate line that Head's method
with Ludwieg-Tillmann misses by 7-10 % (tests/test_transition.py). The march starts at
transition with theta continuous, H = ``h0`` and C_E at its equilibrium value. C_E is
held >= 0 and Re_theta >= ``RE_THETA_MIN`` inside the closure (the friction law diverges
at Re_theta = 10^1.02; it is fitted for Re_theta > ~300).

:func:`green_rhs` is plain Python (the scipy march integrates it adaptively);
:func:`green_rhs_nb` is the same function compiled for the numba kernel, which steps it
by :func:`green_rk4`.

Reference: J. E. Green, D. J. Weeks & J. W. F. Brooman, Prediction of turbulent boundary
layers and wakes in compressible flow by a lag-entrainment method, ARC R&M 3791 (1973).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["CLOSURES", "RE_THETA_MIN", "check_closure", "green_march", "green_rhs"]

#: Turbulent closures, in the kernel's code order (0, 1).
CLOSURES = ("head", "green")
#: Lower bound of Re_theta inside Green's friction law (its pole lies at 10^1.02).
RE_THETA_MIN = 100.0


def check_closure(name: str) -> int:
    """Code of the turbulent closure ``name`` (its index in :data:`CLOSURES`), else
    ValueError naming the choices."""
    if not isinstance(name, str) or name not in CLOSURES:
        raise ValueError(f"unknown turbulent closure {name!r}; choose from {CLOSURES}")
    return CLOSURES.index(name)


def green_cf(th: float, h: float, u: float, nu: float) -> tuple[float, float]:
    """(Cf0, Cf) of Green's closure at theta ``th`` (m), shape factor ``h``, U_e ``u``."""
    rt = max(u * th / nu, RE_THETA_MIN)
    cf0 = 0.01013 / (math.log10(rt) - 1.02) - 0.00075
    h0 = 1.0 / (1.0 - 6.55 * math.sqrt(0.5 * cf0))
    return cf0, cf0 * (0.9 / (h / h0 - 0.4) - 0.5)


def _ce_eq(h: float, cf: float) -> float:
    """C_E,EQ from H and Cf (the arithmetic shared by the Python and compiled closures)."""
    h1 = 3.15 + 1.72 / (h - 1.0) - 0.01 * (h - 1.0) ** 2
    g_eq = 1.25 / h * (0.5 * cf - ((h - 1.0) / (6.432 * h)) ** 2)
    return max(h1 * (0.5 * cf - (h + 1.0) * g_eq), 0.0)


def _rates(
    th: float, h: float, ce: float, u: float, du: float, cf0: float, cf: float
) -> tuple[float, float, float]:
    """d theta/ds, dH/ds, dC_E/ds from the state and the closure's (Cf0, Cf) (the
    arithmetic shared by the Python and compiled right-hand sides)."""
    g = th * du / u
    hm = h - 1.0
    h1 = 3.15 + 1.72 / hm - 0.01 * hm * hm
    dth = 0.5 * cf - (h + 2.0) * g
    dh = (ce - h1 * (0.5 * cf - (h + 1.0) * g)) / th * (-hm * hm / (1.72 + 0.02 * hm**3))
    g_eq = 1.25 / h * (0.5 * cf - (hm / (6.432 * h)) ** 2)
    ce_eq = max(h1 * (0.5 * cf - (h + 1.0) * g_eq), 0.0)
    ct_eq = 0.024 * ce_eq + 1.2 * ce_eq * ce_eq + 0.32 * cf0
    ct = 0.024 * ce + 1.2 * ce * ce + 0.32 * cf0
    f = (0.02 * ce + ce * ce + 0.8 * cf0 / 3.0) / (0.01 + ce)
    dce = f * (2.8 / (h + h1) * (math.sqrt(ct_eq) - math.sqrt(ct)) + g_eq - g) / th
    return dth, dh, dce


def green_ce_eq(th: float, h: float, u: float, nu: float) -> float:
    """Equilibrium entrainment coefficient C_E,EQ (>= 0): the march's starting value."""
    _, cf = green_cf(th, h, u, nu)
    return _ce_eq(h, cf)


def green_rhs(
    th: float, h: float, ce: float, u: float, du: float, nu: float
) -> tuple[float, float, float]:
    """d theta/ds, dH/ds, dC_E/ds of the lag-entrainment equations (module docstring)."""
    th = max(th, 1e-300)
    ce = max(ce, 0.0)
    cf0, cf = green_cf(th, h, u, nu)
    return _rates(th, h, ce, u, du, cf0, cf)


green_cf_nb = nb.njit(cache=True, inline="always")(green_cf)
_ce_eq_nb = nb.njit(cache=True, inline="always")(_ce_eq)
_rates_nb = nb.njit(cache=True, inline="always")(_rates)


@nb.njit(cache=True)
def green_ce_eq_nb(th: float, h: float, u: float, nu: float) -> float:
    """Compiled :func:`green_ce_eq` (the same expressions)."""
    _, cf = green_cf_nb(th, h, u, nu)
    return _ce_eq_nb(h, cf)


@nb.njit(cache=True, inline="always")
def green_rhs_nb(
    th: float, h: float, ce: float, u: float, du: float, nu: float
) -> tuple[float, float, float]:
    """Compiled :func:`green_rhs` (the same expressions)."""
    th = max(th, 1e-300)
    ce = max(ce, 0.0)
    cf0, cf = green_cf_nb(th, h, u, nu)
    return _rates_nb(th, h, ce, u, du, cf0, cf)


@nb.njit(cache=True)
def green_rk4(
    dx: float,
    y: tuple[float, float, float],
    uv: tuple[float, float, float, float, float, float],
    nu: float,
) -> tuple[float, float, float]:
    """One classical RK4 step of length ``dx`` from the state ``y`` = (theta, H, C_E), with
    ``uv`` = (U, U') at the step's start, middle and end."""
    th, h, ce = y
    u0, d0, um, dm, u1, d1 = uv
    a1, a2, a3 = green_rhs_nb(th, h, ce, u0, d0, nu)
    hx = 0.5 * dx
    b1, b2, b3 = green_rhs_nb(th + hx * a1, h + hx * a2, ce + hx * a3, um, dm, nu)
    c1, c2, c3 = green_rhs_nb(th + hx * b1, h + hx * b2, ce + hx * b3, um, dm, nu)
    e1, e2, e3 = green_rhs_nb(th + dx * c1, h + dx * c2, ce + dx * c3, u1, d1, nu)
    w = dx / 6.0
    return (
        th + w * (a1 + 2.0 * b1 + 2.0 * c1 + e1),
        h + w * (a2 + 2.0 * b2 + 2.0 * c2 + e2),
        max(ce + w * (a3 + 2.0 * b3 + 2.0 * c3 + e3), 0.0),
    )


def green_march(
    s0: float,
    theta0: float,
    s_eval: np.ndarray,
    ue,
    nu: float,
    h0: float,
    h_sep: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float | None]:
    """Green's equations from ``s0`` (theta0, H = h0, C_E = C_E,EQ) to the stations
    ``s_eval`` (> s0) on the interpolant ``ue`` (scipy ``PchipInterpolator``) by scipy's
    adaptive RK45: theta, H, Cf (NaN past separation) and the separation location (H
    reaching ``h_sep``) or None."""
    due = ue.derivative()

    def rhs(x: float, y: np.ndarray) -> list[float]:
        return list(green_rhs(y[0], y[1], y[2], float(ue(x)), float(due(x)), nu))

    def separated(x: float, y: np.ndarray) -> float:
        return y[1] - h_sep

    separated.terminal = True
    separated.direction = 1
    theta, h, cf = (np.full(s_eval.shape, np.nan) for _ in range(3))
    if s_eval.size == 0:
        return theta, h, cf, None
    ce0 = green_ce_eq(theta0, h0, float(ue(s0)), nu)
    sol = solve_ivp(rhs, (s0, float(s_eval[-1])), [theta0, h0, ce0], t_eval=s_eval,
                    events=separated, rtol=1e-8, atol=[1e-7 * theta0, 1e-9, 1e-10],
                    max_step=float(s_eval[-1] - s0) / 20.0)  # fmt: skip
    if sol.status == -1:
        raise RuntimeError(f"lag-entrainment integration failed: {sol.message}")
    n = len(sol.t)
    theta[:n], h[:n] = sol.y[0], sol.y[1]
    u = ue(sol.t)
    cf[:n] = [green_cf(t, hh, uu, nu)[1] for t, hh, uu in zip(sol.y[0], sol.y[1], u, strict=True)]
    s_sep = float(sol.t_events[0][0]) if sol.t_events[0].size else None
    return theta, h, cf, s_sep
