"""The public read-only view of a swimmer's state (for output, rendering and analysis).

:class:`SwimmerState` is what :meth:`solver.panel.stepper.Swimmer.state` returns: copies
of the body and wake geometry and strengths in the inertial frame, so readers (VTK output
in :mod:`solver.panel.io`, the environment's renderer) never touch the stepper's internals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.panel.wake import _quads

__all__ = ["SwimmerState"]


def _copy(a: np.ndarray) -> np.ndarray:
    """A float64 copy of ``a`` that cannot be written to."""
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class SwimmerState:
    """Read-only snapshot of a :class:`Swimmer` (:meth:`Swimmer.state`), inertial frame.

    Time and motion: ``t`` [s], ``step_index``, ``theta`` [rad] the pitch at ``t``, ``x``
    [m] the distance swum (the leading edge at mid-span is at (-x, 0, 0)), ``U`` [m/s] the
    swimming speed (None before a speed is set). Body: ``body_vertices`` (nv, 3) at pitch
    ``theta`` and position ``x``; ``panels`` (np, 4) vertex indices into it (counter-
    clockwise seen from the fluid); per panel (np,): ``mu`` doublet strength [m^2/s],
    ``sigma`` source strength [m/s], ``cp`` pressure coefficient (p - p_inf)/(1/2 rho U^2),
    and ``velocity`` (np, 3) the total fluid velocity relative to the body [m/s]; these four
    are from the last solve (made at ``t - dt``: the step that moved the body to ``t``).
    Wake: ``wake_vertices`` (R + 1, n_span + 1, 3) the vertex grid, rows newest first (row
    0 the trailing edge, row 1 the far edge of the attached Kutta panel), columns from the
    tip at z = -s/2; ``wake_mu`` (R, n_span) doublet strength of panel (i, j), whose
    vertices are grid (i, j), (i, j+1), (i+1, j+1), (i+1, j) (row 0 the Kutta panel, its
    strength the last solve's trailing-edge jump). Before the first step R = 0 (shapes
    (0, n_span + 1, 3) and (0, n_span)). All arrays are copies, marked read-only.
    """

    t: float
    step_index: int
    theta: float
    x: float
    U: float | None
    body_vertices: np.ndarray
    panels: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray
    cp: np.ndarray
    velocity: np.ndarray
    wake_vertices: np.ndarray
    wake_mu: np.ndarray

    @classmethod
    def capture(cls, **fields: Any) -> SwimmerState:
        """A snapshot of ``fields``: arrays copied (float, int for ``panels``), read-only."""
        arrays = {k: _copy(v) for k, v in fields.items() if isinstance(v, np.ndarray)}
        panels = np.array(fields["panels"], dtype=np.int64, copy=True)
        panels.setflags(write=False)
        return cls(**{**fields, **arrays, "panels": panels})

    def wake_quads(self) -> np.ndarray:
        """Wake panel vertices (R n_span, 4, 3), row-major like ``wake_mu.ravel()``."""
        if self.wake_mu.shape[0] == 0:
            return np.zeros((0, 4, 3))
        return _quads(self.wake_vertices).reshape(-1, 4, 3)
