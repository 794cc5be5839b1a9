"""Transition by the e^N envelope method (Drela & Giles 1987), for the laminar march.

The envelope of the Tollmien-Schlichting amplification of the Falkner-Skan profiles,
as Drela & Giles (1987) fitted it in the shape factor H and Re_theta = U_e theta / nu:

* onset: no amplification below log10 Re_theta0 = (1.415 / (H - 1) - 0.489)
  tanh(20 / (H - 1) - 12.9) + 3.295 / (H - 1) + 0.44;
* slope: dN/dRe_theta = 0.01 sqrt((2.4 H - 3.7 + 2.5 tanh(1.5 H - 4.65))^2 + 0.25);
* growth of Re_theta along s from the Falkner-Skan relations, theta dRe_theta/ds =
  (m + 1) l / 2 with l = (6.54 H - 14.07) / H^2 and m = (0.058 (H - 4)^2 / (H - 1) -
  0.068) / l, evaluated as (0.058 (H - 4)^2 / (H - 1) - 0.068 + l) / 2 (no pole at l = 0);

so dN/ds = dN/dRe_theta (m + 1) l / (2 theta) past the onset, integrated along the laminar
march by the trapezoidal rule between stations (as XFOIL's station-to-station N update),
with transition where N reaches ``n_crit`` (9: a quiet free stream, the customary
default; 4-8 for a noisier tunnel). The growth factor is held >= 0: below H ~ 2.15 (a
strong favourable gradient, near a stagnation point) the fit turns negative, where the
onset Re_theta0 > 4e4 keeps N from growing anyway. Michel's criterion (the flat-plate
correlation kept as an option) and "none" (laminar until a trip or a separation) are the
other choices of :data:`TRANSITIONS`.

Reference: M. Drela & M. B. Giles, Viscous-inviscid analysis of transonic and low Reynolds
number airfoils, AIAA J. 25 (10), 1347-1355 (1987).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "BUBBLE_RE_LENGTH",
    "N_CRIT",
    "bubble_length",
    "TRANSITIONS",
    "check_n_crit",
    "check_transition",
    "critical_re_theta",
    "envelope_rate",
    "envelope_rate_nb",
    "n_factor",
]

#: Transition criteria of the laminar march, in the kernel's code order (0, 1, 2).
TRANSITIONS = ("michel", "e_n", "none")
#: The customary critical amplification exponent (a quiet free stream, XFOIL's default).
N_CRIT = 9.0
#: A short bubble's laminar part, Re_l = U_e,sep l / nu (Horton 1968, ARC CP 1073).
BUBBLE_RE_LENGTH = 4.0e4


def check_transition(name: str) -> int:
    """Code of the transition criterion ``name`` (its index in :data:`TRANSITIONS`), else
    ValueError naming the choices."""
    if not isinstance(name, str) or name not in TRANSITIONS:
        raise ValueError(f"unknown transition {name!r}; choose from {TRANSITIONS}")
    return TRANSITIONS.index(name)


def check_n_crit(n_crit: float) -> float:
    """``n_crit`` as a float: finite and > 0, else ValueError."""
    try:
        v = float(n_crit)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"n_crit must be a number > 0, got {n_crit!r}") from exc
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"n_crit must be finite and > 0 (9: a quiet free stream), got {n_crit!r}")
    return v


def critical_re_theta(h: np.ndarray) -> np.ndarray:
    """Drela & Giles' onset Re_theta0(H) of the envelope's amplification (module docstring)."""
    u = 1.0 / (np.asarray(h, dtype=float) - 1.0)
    return 10.0 ** ((1.415 * u - 0.489) * np.tanh(20.0 * u - 12.9) + 3.295 * u + 0.44)


def envelope_rate(h: np.ndarray, theta: np.ndarray, re_theta: np.ndarray) -> np.ndarray:
    """dN/ds (1/m) of the envelope at shape factor ``h``, momentum thickness ``theta`` (m)
    and ``re_theta``: zero below the onset Re_theta0(H) and where theta = 0."""
    h = np.asarray(h, dtype=float)
    th = np.asarray(theta, dtype=float)
    rt = np.asarray(re_theta, dtype=float)
    slope = 0.01 * np.sqrt((2.4 * h - 3.7 + 2.5 * np.tanh(1.5 * h - 4.65)) ** 2 + 0.25)
    ell = (6.54 * h - 14.07) / h**2
    growth = np.maximum(0.5 * (0.058 * (h - 4.0) ** 2 / (h - 1.0) - 0.068 + ell), 0.0)
    on = (rt > critical_re_theta(h)) & (th > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(on, slope * growth / th, 0.0)


def n_factor(s: np.ndarray, h: np.ndarray, theta: np.ndarray, re_theta: np.ndarray) -> np.ndarray:
    """N at the stations ``s``: the trapezoidal integral of :func:`envelope_rate` from s[0]."""
    rate = envelope_rate(h, theta, re_theta)
    return np.concatenate(([0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(s))))


@nb.njit(cache=True)
def envelope_rate_nb(h: float, theta: float, re_theta: float) -> float:
    """Compiled scalar :func:`envelope_rate` (the kernel's, same formulas)."""
    if theta <= 0.0:
        return 0.0
    u = 1.0 / (h - 1.0)
    lg0 = (1.415 * u - 0.489) * math.tanh(20.0 * u - 12.9) + 3.295 * u + 0.44
    if re_theta <= 0.0 or math.log10(re_theta) <= lg0:
        return 0.0
    b = 2.4 * h - 3.7 + 2.5 * math.tanh(1.5 * h - 4.65)
    ell = (6.54 * h - 14.07) / (h * h)
    growth = max(0.5 * (0.058 * (h - 4.0) ** 2 / (h - 1.0) - 0.068 + ell), 0.0)
    return 0.01 * math.sqrt(b * b + 0.25) * growth / theta


def bubble_length(
    n_sep: float | None, h_sep: float, theta_sep: float, u_sep: float, nu: float, n_crit: float
) -> float:
    """Length (m) of a short bubble's laminar part behind a laminar separation with shape
    factor ``h_sep``, momentum thickness ``theta_sep`` (m) and edge speed ``u_sep`` (m/s):
    with the e^N criterion (``n_sep`` the N reached there), the distance over which the
    separation state's envelope rate (H, theta frozen on the bubble's pressure plateau)
    brings N to ``n_crit``; otherwise (``n_sep`` None, or a zero rate) Horton's laminar
    length BUBBLE_RE_LENGTH nu / U_e,sep."""
    if n_sep is not None:
        rate = float(envelope_rate(h_sep, theta_sep, u_sep * theta_sep / nu))
        if rate > 0.0:
            return max(n_crit - n_sep, 0.0) / rate
    return BUBBLE_RE_LENGTH * nu / u_sep


@nb.njit(cache=True)
def bubble_length_nb(
    n_sep: float, use_n: bool, h_sep: float, theta_sep: float, u_sep: float, nu: float,
    n_crit: float,
) -> float:  # fmt: skip
    """Compiled :func:`bubble_length` (``use_n`` False for a criterion without N)."""
    if use_n:
        rate = envelope_rate_nb(h_sep, theta_sep, u_sep * theta_sep / nu)
        if rate > 0.0:
            return max(n_crit - n_sep, 0.0) / rate
    return BUBBLE_RE_LENGTH * nu / u_sep
