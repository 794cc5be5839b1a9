"""The result of one pitching cycle for a batch of swimmers, whatever computed it.

Both physics backends of the env (the scaling-law surrogate in ``solver.surrogate.model`` and the
panel method behind ``swimenv.backends.bem``) report a cycle as a :class:`CycleBatch`, so
neither needs the other's module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CYCLE_FIELDS", "CycleBatch"]

#: Columns of :attr:`CycleBatch.values`.
CYCLE_FIELDS = ("speed_end", "speed_mean", "speed_min", "speed_max", "thrust", "drag", "power")


@dataclass
class CycleBatch:
    """Results of one pitching cycle for a batch of swimmers.

    ``values`` has shape (n, 7), columns :data:`CYCLE_FIELDS` (SI units: m/s, N, W; means
    are over the cycle); ``speed_trace`` has shape (n, n_trace), U at evenly spaced times
    of the cycle (its first and last nodes are the cycle's ends). The named properties are
    column views. A swimmer whose cycle failed has a NaN ``values`` row; a backend may
    then keep a failure code in its ``speed_trace[i, 0]`` (the surrogate does:
    ``solver.surrogate.model.FAILURE_REASONS``).
    """

    values: np.ndarray
    speed_trace: np.ndarray

    @classmethod
    def empty(cls, n: int, n_trace: int) -> CycleBatch:
        """An uninitialised batch of ``n`` swimmers with ``n_trace`` speed nodes each."""
        return cls(np.empty((n, len(CYCLE_FIELDS))), np.empty((n, n_trace)))

    speed_end = property(lambda self: self.values[:, 0])
    speed_mean = property(lambda self: self.values[:, 1])
    speed_min = property(lambda self: self.values[:, 2])
    speed_max = property(lambda self: self.values[:, 3])
    thrust = property(lambda self: self.values[:, 4])
    drag = property(lambda self: self.values[:, 5])
    power = property(lambda self: self.values[:, 6])
