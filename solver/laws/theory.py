"""Classical linear theory used as independent references for the solvers.

* Garrick (1936): thrust and power of a 2D flat plate pitching about its leading edge with
  small amplitude, in the normalisation of Ayancik et al. (C_T = T/(rho S_p f^2 A^2),
  C_P = P/(rho S_p f^2 A^2 U), A = 2 c theta0 the peak-to-peak trailing-edge amplitude).
* Helmbold's lifting-line slope of a finite wing, and the thickness correction of the 2D
  lift slope, used to check the steady panel method.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from solver.laws.scaling import phi2, theodorsen

__all__ = [
    "garrick_leading_edge",
    "helmbold_lift_slope",
    "thick_airfoil_lift_slope",
]


def garrick_leading_edge(k: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Garrick's small-amplitude thrust and power coefficients for leading-edge pitching.

    With kappa = pi k the Theodorsen reduced frequency (based on the half chord),
    C_T = 3 pi^3/32 + (pi^3/8) phi2(k) and C_P = (3 pi^3/32)(1 + F) + (pi^3/16) G/kappa
    (Garrick 1936, NACA Report 567, with the paper's normalisation C_T = T/(rho S_p f^2 A^2),
    A = 2 c theta0; F, G the real and imaginary parts of Theodorsen's C(kappa)).
    The limits k -> infinity are C_T -> 9 pi^3/128 and C_P -> 9 pi^3/64.
    Broadcasts over ``k``; ``k`` must be positive (inf gives the limit).
    """
    k = np.asarray(k, dtype=float)
    if np.any(~(k > 0)):
        raise ValueError("garrick_leading_edge: reduced frequency k must be positive")
    kappa = np.pi * k
    F, G = theodorsen(kappa)
    c_t = 3 * np.pi**3 / 32 + (np.pi**3 / 8) * phi2(k)
    c_p = (3 * np.pi**3 / 32) * (1 + F) + (np.pi**3 / 16) * G / kappa
    return c_t, c_p


def helmbold_lift_slope(aspect_ratio: ArrayLike, a0: float = 2 * np.pi) -> np.ndarray:
    """Helmbold's lift-curve slope dC_L/dalpha (per radian) of a straight wing.

    a = a0 AR / (a0/pi + sqrt((a0/pi)^2 + AR^2)) (Helmbold 1942; Anderson, *Fundamentals of
    Aerodynamics*, sec. 5.3.2). With the thin-airfoil a0 = 2 pi it is
    2 pi AR / (2 + sqrt(AR^2 + 4)); it tends to a0 as AR -> infinity and to pi AR / 2 as
    AR -> 0 (slender-wing limit). Pass a thickness-corrected a0 for thick sections.
    """
    ar = np.asarray(aspect_ratio, dtype=float)
    if np.any(~(ar > 0)):
        raise ValueError("helmbold_lift_slope: aspect_ratio must be positive")
    r = a0 / np.pi
    with np.errstate(invalid="ignore"):
        slope = a0 * ar / (r + np.sqrt(r * r + ar * ar))
    return np.where(np.isinf(ar), a0, slope)


def thick_airfoil_lift_slope(thickness_ratio: float = 0.12) -> float:
    """Inviscid 2D lift slope of a symmetric airfoil of relative thickness t/c.

    Potential-flow lift slope of a Joukowski-like section, 2 pi (1 + 0.77 t/c)
    (Abbott & von Doenhoff, *Theory of Wing Sections*, sec. 4.3 / Katz & Plotkin eq. 6.82:
    thickness raises the inviscid slope by about 0.77 t/c); for NACA 0012 this gives
    2 pi * 1.092 = 6.86 per radian.
    """
    if not 0 <= thickness_ratio < 1:
        raise ValueError("thick_airfoil_lift_slope: thickness_ratio must lie in [0, 1)")
    return 2 * np.pi * (1 + 0.77 * thickness_ratio)
