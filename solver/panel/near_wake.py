"""The near wake as a linear-doublet sheet: sub-rows of the shed lattice, and its Kutta columns.

The lattice of :mod:`solver.panel.wake` holds one strength ``m_i`` per panel row (row 0 the
attached Kutta panel, whose strength is the unknown of the step, rows 1 .. shed and
frozen). With the attached panel one step long (``te_factor = 1``: its far edge sits where
the fluid that left the trailing edge one step ago is), vertex row ``j`` is that fluid
point ``j`` steps later and carries the doublet value ``nu_j = m_j`` (``nu_0`` the current
Kutta jump at the trailing edge, ``nu_R = 0`` past the last row). ``near="linear"`` reads
the panel rows as strips whose doublet varies linearly from ``nu_j`` to ``nu_{j+1}``: the
first ``rows`` strips finely (below), the other one-step rows with one filament at their
midpoint, where the vorticity shed between two steps lies (a constant row ``m_j`` between
vertex rows ``j`` and ``j + 1`` puts it at the vertex row, half a step downstream: an error
first order in dt). Merged far-wake rows stay constant panels.

A linear strip is a uniform vortex sheet. It is evaluated as ``subrows`` + 1 constant
sub-rows whose edges (the vortex filaments) sit at the composite midpoints
``(k - 1/2) / K`` of the strip, k = 1 .. K, each carrying ``(nu_j - nu_{j+1}) / K``: the
midpoint rule of the sheet's vorticity (far field error O(K^-2); no filament at the
trailing edge, where the body's own doublet jump meets the sheet's ``nu_0``; none at the
material vertex rows, where the roll-up velocity is taken). Sub-row vertices are linear in
the strip's two vertex rows. Every operation telescopes, so the total circulation is the
Kutta jump as before (Kelvin).

The unknown ``m_0`` enters only the body-fixed strip 0 with weights ``1 - k/K`` on its
sub-rows k = 0 .. K, so the Kutta coupling stays a rank-``n_span`` Woodbury update built once
per U dt (:func:`kutta_columns`); the known part of strip 0 (weights ``k/K`` on ``nu_1``)
is evaluated with the rest of the wake.
"""

from __future__ import annotations

import numpy as np

from solver import validate

__all__ = [
    "NEAR_WAKES",
    "NEAR_WAKE_ROWS_MAX",
    "NEAR_WAKE_SUBROWS_MAX",
    "attached_columns",
    "check_near_wake",
    "kutta_columns",
    "nodal_values",
    "sheet",
]

#: Near-wake treatments: today's constant Kutta panel, or the linear-doublet strips above.
NEAR_WAKES = ("constant", "linear")
#: Largest number of linear strips (a strip is one step of the wake; beyond a few steps the
#: sheet is far enough from the body for the constant rows' filaments to be as good).
NEAR_WAKE_ROWS_MAX = 1000
#: Largest number of sub-row filaments per strip.
NEAR_WAKE_SUBROWS_MAX = 256


def check_near_wake(kind: str, rows: int, subrows: int, te_factor: float) -> None:
    """ValueError for an unknown near-wake name, a row or sub-row count out of range, or a
    linear near wake whose attached panel is not one step long (``te_factor`` 1)."""
    validate.one_of("near_wake", kind, NEAR_WAKES)
    validate.integer("near_wake_rows", rows, lo=1, hi=NEAR_WAKE_ROWS_MAX)
    validate.integer("near_wake_subrows", subrows, lo=1, hi=NEAR_WAKE_SUBROWS_MAX)
    if kind == "linear" and te_factor != 1.0:
        raise ValueError(
            f"near_wake='linear' needs te_factor=1.0, got {te_factor!r}: the attached strip's "
            "far edge must sit where the fluid that left the trailing edge one step ago is, "
            "so that each wake vertex row carries the Kutta jump of the step it was shed at"
        )


def _fractions(subrows: int) -> tuple[np.ndarray, np.ndarray]:
    """Filament positions ``tau`` (K,) along a strip and the sub-row weights ``c`` (K + 1,)
    of its downstream value (sub-row k has ``(1 - c_k) nu_j + c_k nu_{j+1}``)."""
    k = int(subrows)
    tau = (np.arange(1, k + 1) - 0.5) / k
    return tau, np.arange(k + 1) / k


def nodal_values(mu: np.ndarray) -> np.ndarray:
    """Doublet values (R + 1, S) at the vertex rows: ``nu_j = m_j``, zero past the last row."""
    return np.concatenate([mu, np.zeros((1, mu.shape[1]))])


def sheet(
    grid: np.ndarray, mu: np.ndarray, count: np.ndarray, rows: int, subrows: int
) -> tuple[np.ndarray, np.ndarray]:
    """The lattice as a linear-doublet sheet: vertex rows and constant strengths.

    ``grid`` (R + 1, S + 1, 3), ``mu`` (R, S) and ``count`` (R,) (steps per row) as in
    :class:`solver.panel.wake.Wake`. The first ``rows`` strips get ``subrows`` filaments
    each (``subrows + 1`` panel rows; strip 0, the attached one, is rows 0 .. subrows);
    the other one-step strips one filament at their midpoint (a lattice on the midpoints of
    the vertex rows, one panel row longer than the lattice); merged far-wake rows stay
    constant panels, continuous with the sheet at their first vertex row.
    """
    r, s = mu.shape
    one = np.nonzero(count != 1)[0]
    n_one = int(one[0]) if one.size else r  # leading one-step rows (the Kutta row first)
    m = min(int(rows), n_one)
    tau, c = _fractions(subrows)
    nu = nodal_values(mu)
    g0, g1 = grid[:m], grid[1 : m + 1]
    sub = g0[:, None] + tau[None, :, None, None] * (g1 - g0)[:, None]  # (m, K, S+1, 3)
    parts_g = [np.concatenate([g0[:, None], sub], axis=1).reshape(-1, *grid.shape[1:])]
    lin_m = nu[:m, None] + c[None, :, None] * (nu[1 : m + 1] - nu[:m])[:, None]
    parts_m = [lin_m.reshape(-1, s)]
    if n_one > m:  # one filament per step, at the strip midpoints
        parts_g += [grid[m : m + 1], 0.5 * (grid[m:n_one] + grid[m + 1 : n_one + 1])]
        parts_m.append(nu[m : n_one + 1])
    parts_g.append(grid[n_one:])
    parts_m.append(mu[n_one:])
    return np.concatenate(parts_g), np.concatenate(parts_m)


def kutta_columns(
    system, te_row: np.ndarray, length: float, subrows: int
) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame influence (np, S) of the attached strip per unit ``m_0`` and per unit
    ``nu_1``.

    ``system`` a :class:`solver.panel.body.BodySystem`, ``te_row`` (S + 1, 3) the trailing
    edge in the body frame, ``length`` the strip length along +x (U dt). The first matrix
    is the Woodbury coupling of the unknown, the second the fixed map of the newest shed
    strength into the wake potential at the collocation points.
    """
    tau, c = _fractions(subrows)
    far = te_row + np.array([float(length), 0.0, 0.0])
    rows = np.concatenate([te_row[None], te_row + tau[:, None, None] * (far - te_row), far[None]])
    quads = np.stack([rows[:-1, :-1], rows[:-1, 1:], rows[1:, 1:], rows[1:, :-1]], axis=2)
    w = system.wake_columns(quads.reshape(-1, 4, 3))
    w = w.reshape(w.shape[0], c.size, -1)  # (np, K + 1, S)
    return np.einsum("pks,k->ps", w, 1.0 - c), np.einsum("pks,k->ps", w, c)


def attached_columns(system, length: float, params) -> np.ndarray:
    """Body-frame Woodbury columns (np, S) of the unknown Kutta strength on the attached
    wake row of length ``length``, for :class:`solver.panel.wake.WakeParams` ``params``.

    Constant: one flat panel per strip along the chord line; linear: the ``m_0`` part of
    the strip of :func:`kutta_columns` (its ``nu_1`` part stays in the wake potential).
    """
    mesh = system.mesh
    if params.near_wake == "linear":
        te = mesh.vertices[mesh.te_vertices]
        return kutta_columns(system, te, length, params.near_subrows)[0]
    from solver.panel.steady import steady_wake

    return system.wake_columns(steady_wake(mesh, np.array([1.0, 0.0, 0.0]), length))
