"""The numbers every report compares, each defined once, with one sign convention.

Every ratio-minus-one here puts the *measured* quantity over its *reference*:

- :func:`law_error`: simulated over the scaling-law prediction, ``X_sim / X_law - 1``
  (positive: the simulation swims faster / needs more power than the law says). The
  report keys ``law_speed_error`` and ``law_power_error`` (and every ``law_*_error``)
  hold this number wherever they appear (``evaluate``, ``learn``, ``transfer``,
  ``compare``).
- :func:`speed_error`: settled speed over the target, ``U / U_t - 1``.
- :func:`power_gap`: power over the reference agent's (or the BEM best gait's),
  ``P / P_ref - 1``; :func:`power_gap_equal_speed` first scales P to the reference speed
  (``P ~ U^3`` at fixed efficiency).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "REFERENCE",
    "law_error",
    "power_gap",
    "power_gap_equal_speed",
    "ratio_error",
    "settled_means",
    "speed_error",
]


#: Name of the reference agent (:class:`agents.ScalingOptimalAgent`) that power gaps of
#: ``evaluate`` and ``learn`` are measured against.
REFERENCE = "scaling-optimal"


def ratio_error(value: Any, reference: Any) -> Any:
    """``value / reference - 1`` (floats, NumPy scalars or arrays): the relative error of
    ``value`` against ``reference``."""
    return value / reference - 1.0


def law_error(simulated: Any, predicted: Any) -> Any:
    """Scaling-law error of a simulated quantity: ``simulated / predicted - 1``.

    The one convention of every ``law_*_error`` in the reports: simulated (surrogate or
    BEM run) over the scaling-law prediction for the same gait (or speed), minus one.
    """
    return ratio_error(simulated, predicted)


def speed_error(speed: Any, target: Any) -> Any:
    """Speed error against the target: ``U / U_t - 1``."""
    return ratio_error(speed, target)


def power_gap(power: Any, reference_power: Any) -> Any:
    """Power gap to a reference: ``P / P_ref - 1``."""
    return ratio_error(power, reference_power)


def power_gap_equal_speed(
    power: float, reference_power: float, speed: float, reference_speed: float
) -> float:
    """Power gap at equal speed: ``P / P_ref (U_ref/U)^3 - 1`` (``P ~ U^3`` at fixed eta)."""
    return power / reference_power * (reference_speed / speed) ** 3 - 1.0


def settled_means(
    traces: dict[str, Sequence[float]], settle: int, keys: Sequence[str] | None = None
) -> dict[str, float]:
    """Mean of each trace over its last ``settle`` entries (at least one, at most all)."""
    out = {}
    for k in keys if keys is not None else list(traces):
        v = np.asarray(traces[k], dtype=float)
        if v.size:
            n = max(1, min(int(settle), v.size))
            out[k] = float(np.mean(v[-n:]))
    return out
