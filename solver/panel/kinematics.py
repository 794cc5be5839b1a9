"""Pitch schedules theta(t), the body <-> inertial frame maps, and time derivatives.

Frames (the conventions of solver/panel/geometry.py): the body frame has the leading edge at
the origin, the chord along +x and the span along z; the wing pitches about the z axis
through the leading edge. The inertial frame is fixed to the fluid at rest at infinity;
the swimmer moves in -x, so its leading edge is at ``X_le = (-x_b, 0, 0)`` with ``x_b``
the distance swum. A body point r is at ``X = X_le + R(theta) r`` with R the rotation
by theta about +z (positive theta lifts the trailing edge toward +y).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from solver import validate

__all__ = [
    "CallablePitch",
    "PitchSchedule",
    "SinusoidalPitch",
    "amplitude_to_theta0",
    "bdf2_derivative",
    "rotation_z",
]


def amplitude_to_theta0(amplitude: float) -> float:
    """Pitch amplitude theta0 = asin(A*/2) [rad] of a peak-to-peak TE amplitude A* = A/c.

    The trailing edge of a chord-c wing pitching about its leading edge sweeps
    2 c sin(theta0) peak to peak, so A* must lie in (0, 2).
    """
    a = validate.in_range("amplitude A*", amplitude, 0.0, 2.0, hi_closed=False)
    return float(np.arcsin(0.5 * a))


def rotation_z(theta: float) -> np.ndarray:
    """Rotation matrix (3, 3) by ``theta`` about +z (body -> inertial components)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class PitchSchedule:
    """A pitch schedule: ``theta(t)`` [rad] and its rate ``rate(t)`` [rad/s].

    Subclasses implement both; times are absolute simulation times in seconds.
    """

    def theta(self, t: float) -> float:  # pragma: no cover - interface
        """Pitch angle at time t."""
        raise NotImplementedError

    def rate(self, t: float) -> float:  # pragma: no cover - interface
        """Pitch rate d theta/dt at time t."""
        raise NotImplementedError


@dataclass(frozen=True)
class SinusoidalPitch(PitchSchedule):
    """theta(t) = theta0 sin(2 pi f (t - t_start)): zero at ``t_start``, rising."""

    theta0: float
    frequency: float
    t_start: float = 0.0

    def __post_init__(self) -> None:
        validate.positive("frequency", self.frequency)
        validate.in_range("theta0", self.theta0, -np.pi / 2, np.pi / 2, hi_closed=False)

    @classmethod
    def from_amplitude(
        cls, amplitude: float, frequency: float, t_start: float = 0.0
    ) -> SinusoidalPitch:
        """The sinusoid of peak-to-peak trailing-edge amplitude A* (theta0 = asin(A*/2))."""
        return cls(amplitude_to_theta0(amplitude), float(frequency), float(t_start))

    def theta(self, t: float) -> float:
        """Pitch angle at time t."""
        return self.theta0 * np.sin(2 * np.pi * self.frequency * (t - self.t_start))

    def rate(self, t: float) -> float:
        """Pitch rate at time t."""
        w = 2 * np.pi * self.frequency
        return self.theta0 * w * np.cos(w * (t - self.t_start))


class CallablePitch(PitchSchedule):
    """Any pitch schedule given as a callable ``theta(t)`` (and optionally its rate).

    Without ``rate`` the derivative is a central difference with step ``h`` [s]
    (error O(h^2) times the third derivative: 1e-6 s is far below any time step used).
    """

    def __init__(
        self,
        theta: Callable[[float], float],
        rate: Callable[[float], float] | None = None,
        h: float = 1e-6,
    ) -> None:
        if not callable(theta):
            raise ValueError("theta must be callable")
        self._theta = theta
        self._rate = rate
        self._h = float(h)

    def theta(self, t: float) -> float:
        """Pitch angle at time t."""
        return float(self._theta(t))

    def rate(self, t: float) -> float:
        """Pitch rate at time t (given or central difference)."""
        if self._rate is not None:
            return float(self._rate(t))
        h = self._h
        return float(self._theta(t + h) - self._theta(t - h)) / (2 * h)


def bdf2_derivative(history: list, t: float, value: np.ndarray) -> np.ndarray:
    """Time derivative at ``t`` of a sampled quantity from its last samples ``history``.

    ``history`` holds up to two earlier ``(t_i, value_i)`` pairs, oldest first: none gives
    zero, one the backward difference (BDF1), two the variable-step BDF2 formula (second
    order). Used for d mu/dt at fixed body points in the unsteady Bernoulli equation.
    """
    if not history:
        return np.zeros_like(value)
    if len(history) == 1:
        return (value - history[-1][1]) / (t - history[-1][0])
    (t2, m2), (t1, m1) = history[-2], history[-1]
    h1, h2 = t - t1, t1 - t2
    return (
        (2 * h1 + h2) / (h1 * (h1 + h2)) * value
        - (h1 + h2) / (h1 * h2) * m1
        + h1 / (h2 * (h1 + h2)) * m2
    )
