"""The harmonic table of the gait laws: Theodorsen's term at k, 3 k and 5 k on one grid.

A stroke's circulatory thrust term is a weighted sum of phi2 at its harmonics' n k
(:mod:`solver.laws.gait_laws`). The weights are fixed for a cycle, and linear
interpolation commutes with them: with phi2(n k) tabulated for n = 1, 3, 5 on the nodes
of the surrogate's psi table, the sum over those harmonics is one index and one blend of
the weighted nodes per right-hand-side evaluation, instead of one lookup per harmonic.
Every stroke the surrogate runs with harmonic groups is odd (no even harmonics), so its
groups 1 and 2 are exactly n = 3 and 5 (checked when a family is packed).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from solver.laws.scaling import phi2
from solver.surrogate.integrator import HARMONIC_NODES

__all__ = ["HARMONICS", "harmonic_table", "harmonic_table_error"]

#: Harmonic numbers of the harmonic table's columns: the fundamental and the groups 1, 2
#: of every odd stroke (the Fourier family's b3, b5; the shaped stroke's n = 3 and 5).
HARMONICS = (1, 3, 5)


def _phi2_of_x(n: int, x: np.ndarray) -> np.ndarray:
    """phi2(n / x), with x = 0 as k = infinity."""
    with np.errstate(divide="ignore"):
        return phi2(np.where(x > 0, n / np.where(x > 0, x, 1.0), np.inf))


@cache
def harmonic_table() -> np.ndarray:
    """phi2(n k) / (1 + x^2) for n = 1, 3, 5 (:data:`HARMONICS`) on ``HARMONIC_NODES``
    nodes of w = x / (1 + x) (x = 1/k) over the surrogate's psi range, interleaved
    (node-major), flat.

    The nodes refine the psi table's by an integer factor and column 1 is psi's own linear
    interpolant on them, so the sinusoid's term reads the same as from psi; columns 3 and
    5 are Theodorsen's term at 3 k and 5 k evaluated directly, not psi read at x/3 and
    x/5: the circulatory term of the harmonics 1, 3, 5 is then one index and one blend of
    the weighted nodes per evaluation (linear interpolation commutes with the cycle's
    fixed weights). :func:`harmonic_table_error` measures its interpolation error."""
    from solver.surrogate.model import TABLE_SIZE, _tables

    if (HARMONIC_NODES - 1) % (TABLE_SIZE - 1):
        raise RuntimeError(f"{HARMONIC_NODES} harmonic nodes do not refine psi's {TABLE_SIZE}")
    psi, _, w_max = _tables()
    w = np.linspace(0.0, w_max, HARMONIC_NODES)
    x = w / (1.0 - w)
    out = np.empty((HARMONIC_NODES, len(HARMONICS)))
    out[:, 0] = np.interp(w, np.linspace(0.0, w_max, TABLE_SIZE), psi)
    for j, n in enumerate(HARMONICS[1:], start=1):
        out[:, j] = _phi2_of_x(n, x) / (1.0 + x * x)
    return out.reshape(-1)


def harmonic_table_error(samples: int = 400001) -> dict[str, float]:
    """Largest |interpolated - exact| phi2(n k) over x in [0, X_MAX] for each harmonic of
    the harmonic table, beside the same for psi read at x/n (the unfolded path), relative
    to max(1, |phi2|): {"n=3": ..., "n=3 unfolded": ..., ...}."""
    from solver.surrogate.model import _tables

    psi, _, w_max = _tables()
    table = harmonic_table().reshape(-1, len(HARMONICS))
    nodes = np.linspace(0.0, w_max, table.shape[0])
    psi_nodes = np.linspace(0.0, w_max, psi.size)
    w = np.linspace(0.0, w_max, samples)
    x = w / (1.0 - w)
    out = {}
    for j, n in enumerate(HARMONICS):
        exact = _phi2_of_x(n, x)
        scale = np.maximum(1.0, np.abs(exact))
        folded = np.interp(w, nodes, table[:, j]) * (1.0 + x * x)
        xs = x / n
        unfolded = np.interp(xs / (1.0 + xs), psi_nodes, psi) * (1.0 + xs * xs)
        out[f"n={n}"] = float(np.max(np.abs(folded - exact) / scale))
        out[f"n={n} unfolded"] = float(np.max(np.abs(unfolded - exact) / scale))
    return out
