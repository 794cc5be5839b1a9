"""The normalisations of the paper, written once (with numba twins for the kernels).

Symbols as in Ayancik et al.: chord ``c``, span ``s``, planform ``S_p = s c``, peak-to-peak
trailing-edge amplitude ``A = A* c``, frequency ``f``, mean speed ``U``, density ``rho``,
Lighthill number ``Li``. Body drag ``D = 1/2 rho Li S_p U^2`` (the virtual body of the
self-propelled problem); thrust coefficient ``C_T = T / (rho S_p f^2 A^2)``, power
coefficient ``C_P = P / (rho S_p f^2 A^2 U)``; net thrust ``C_T,net = (T - D) /
(1/2 rho S_p U^2)``; mass ratio ``m* = m / (rho S_p c)``. The ``*_nb`` functions are the
same formulas compiled by numba for use inside kernels (tested equal to the Python ones).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: a scalar or a numpy array (the formulas broadcast)
Real = float | np.ndarray

__all__ = [
    "NU_WATER",
    "body_drag",
    "body_drag_nb",
    "dynamic_pressure_force",
    "mass_from_ratio",
    "net_thrust_coefficient",
    "planform_area",
    "power_scale",
    "thrust_scale",
    "thrust_scale_nb",
]

NU_WATER = 1.0e-6  # m^2/s, water at 20 C


def planform_area(aspect_ratio: Real, chord: Real) -> Real:
    """``S_p = s c = AR c^2`` [m^2]."""
    return aspect_ratio * chord * chord


def body_drag(density: Real, lighthill: Real, planform: Real, speed: Real) -> Real:
    """Virtual-body drag ``D = 1/2 rho Li S_p U |U|`` [N] (signed: opposes the motion)."""
    return 0.5 * density * lighthill * planform * speed * abs(speed)


def dynamic_pressure_force(density: Real, planform: Real, speed: Real) -> Real:
    """``1/2 rho S_p U^2`` [N]: the scale of ``C_T,net`` and of the dynamic-pressure forms."""
    return 0.5 * density * planform * speed * speed


def thrust_scale(density: Real, planform: Real, frequency: Real, amplitude: Real) -> Real:
    """``rho S_p (f A)^2`` [N], the added-mass force scale of ``C_T`` (A in metres)."""
    return density * planform * (frequency * amplitude) ** 2


def power_scale(
    density: Real, planform: Real, frequency: Real, amplitude: Real, speed: Real
) -> Real:
    """``rho S_p (f A)^2 U`` [W], the scale of ``C_P`` (A in metres)."""
    return thrust_scale(density, planform, frequency, amplitude) * speed


def net_thrust_coefficient(
    thrust: Real, drag: Real, density: Real, planform: Real, speed: Real
) -> Real:
    """``C_T,net = (T - D) / (1/2 rho S_p U^2)``: zero at cruise (paper's |C_T,net| <= 1e-5)."""
    return (thrust - drag) / dynamic_pressure_force(density, planform, speed)


def mass_from_ratio(mass_ratio: Real, density: Real, planform: Real, chord: Real) -> Real:
    """Swimmer mass ``m = m* rho S_p c`` [kg]."""
    return mass_ratio * density * planform * chord


#: numba twins of the formulas above, for use inside njit kernels (same source, compiled)
body_drag_nb = njit(cache=True, inline="always")(body_drag)
thrust_scale_nb = njit(cache=True, inline="always")(thrust_scale)
