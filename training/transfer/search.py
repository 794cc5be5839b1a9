"""The BEM's best gait for a target speed, from the per-amplitude cruise table.

Time-scale invariance of the self-propelled problem: at fixed A* the cruise reduced
frequency k_BEM(A*) = f c / U and the power constant P_hat(A*) = P / U^3 do not depend on
f. So the gait of amplitude A* that holds U_t has f = k_BEM(A*) U_t / c and costs
P = P_hat(A*) U_t^3; the best gait is the feasible A* of least power (k and log P_hat
interpolated by PCHIP between the table's amplitudes).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["N_FINE", "best_gait", "interpolants"]

#: Fine amplitude grid the interpolated search runs on.
N_FINE = 401


def interpolants(table: Sequence[dict[str, Any]]):
    """(k_BEM(A*), P_hat(A*)) as callables: PCHIP of k and of log P_hat over the table's
    amplitudes (constants for a one-row table)."""
    from scipy.interpolate import PchipInterpolator

    amps = np.array([r["amplitude"] for r in table])
    k = np.array([r["k_bem"] for r in table])
    logp = np.log([r["power_constant_bem"] for r in table])
    if amps.size == 1:
        return (
            lambda a: np.full_like(np.asarray(a, float), k[0]),
            lambda a: np.full_like(np.asarray(a, float), np.exp(logp[0])),
        )
    fk, fp = PchipInterpolator(amps, k), PchipInterpolator(amps, logp)
    return fk, (lambda a: np.exp(fp(a)))


def best_gait(
    table: Sequence[dict[str, Any]],
    target: float,
    frequency_range: tuple[float, float],
    chord: float = 0.1,
    interpolate: bool = True,
) -> dict[str, Any] | None:
    """The BEM's least-power gait that cruises at ``target`` [m/s], from the cruise table.

    Per amplitude the frequency that holds the target is f = k_BEM(A*) U_t / c (exact
    invariance) and the power is P = P_hat(A*) U_t^3; the feasible amplitudes are those with
    f inside ``frequency_range``. With ``interpolate`` the search runs on a fine A* grid
    between the table's amplitudes (PCHIP of k and log P_hat), else on the table itself.
    Returns None when no amplitude is feasible.
    """
    if not table:
        return None
    f_lo, f_hi = frequency_range
    amps = np.array([r["amplitude"] for r in table])
    if interpolate and amps.size > 1:
        fk, fp = interpolants(table)
        grid = np.linspace(amps.min(), amps.max(), N_FINE)
        k, p_hat = fk(grid), fp(grid)
    else:
        grid = amps
        k = np.array([r["k_bem"] for r in table])
        p_hat = np.array([r["power_constant_bem"] for r in table])
    freq = k * target / chord
    ok = (freq >= f_lo * (1 - 1e-12)) & (freq <= f_hi * (1 + 1e-12))
    if not ok.any():
        return None
    power = p_hat * target**3
    i = int(np.argmin(np.where(ok, power, np.inf)))
    bound = None
    if i == 0:
        bound = "amplitude_min (grid)"
    elif i == grid.size - 1:
        bound = "amplitude_max (grid)"
    elif not (ok[i - 1] and ok[i + 1]):
        bound = "frequency_max" if freq[i] > 0.5 * (f_lo + f_hi) else "frequency_min"
    return {
        "target": float(target),
        "amplitude": float(grid[i]),
        "frequency": float(freq[i]),
        "k": float(k[i]),
        "power": float(power[i]),
        "interpolated": bool(interpolate and amps.size > 1),
        "active_bound": bound,
    }
