"""The near wake as a linear-doublet sheet: sub-rows of the shed lattice, and its Kutta strip.

The lattice of :mod:`solver.panel.wake` holds one strength ``m_i`` per panel row (row 0 the
attached Kutta strip, whose strength is the unknown of the step, rows 1 .. shed and
frozen). With ``near_wake="linear"`` the vertex rows are material: row 0 the trailing edge,
row ``j`` the trailing edge of ``j`` steps before as the wake has carried it (the newest
row stays where the trailing edge left it for its first step: convected at U over U dt;
then free or convected as the wake model says). Row ``j`` carries the doublet value
``nu_j = m_j`` shed at that step (``nu_0`` the current Kutta jump, ``nu_R = 0`` past the
last row), and each panel row is a strip whose doublet varies linearly from ``nu_j`` to
``nu_{j+1}``: a uniform vortex sheet.

Evaluation. The first ``rows`` strips are ``subrows`` + 1 constant sub-rows whose edges
(the vortex filaments) sit at the composite midpoints ``(k - 1/2) / K`` of the strip,
k = 1 .. K, each carrying ``(nu_j - nu_{j+1}) / K``: the midpoint rule of the sheet's
vorticity (far field error O(K^-2); no filament at the trailing edge, where the body's own
doublet jump meets the sheet's ``nu_0``, none at the vertex rows, where the roll-up
velocity is taken). The other one-step strips carry one filament at their midpoint, where
the vorticity shed between two steps lies (a constant row ``m_j`` between vertex rows
``j`` and ``j + 1`` puts it on the vertex row, half a step downstream: an error first
order in dt). Merged far-wake rows stay constant panels. Every operation telescopes, so
the total circulation is the Kutta jump (Kelvin).

Kutta coupling. The unknown ``m_0`` enters only strip 0 with weights ``1 - k/K`` on its
sub-rows k = 0 .. K (its ``nu_1`` part, weights ``k/K``, is evaluated with the rest of the
wake). Strip 0 ends on a material row, so it is not fixed in the body frame: its rank
``n_span`` Woodbury coupling is rebuilt every step (:func:`strip_coupling`). A strip fixed
along the chord line (the constant scheme's attached panel) misplaces every shed row
sideways by dt (v_TE + U theta): measured in a 2D section, C_T converged at order 1.1-1.3
in dt with it, 1.8 with the material strip.
"""

from __future__ import annotations

import numpy as np

from solver import validate

__all__ = [
    "NEAR_WAKES",
    "NEAR_WAKE_ROWS_MAX",
    "NEAR_WAKE_SUBROWS_MAX",
    "attached_columns",
    "strip_coupling",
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
            f"near_wake='linear' needs te_factor=1.0, got {te_factor!r}: its attached strip is "
            "the sheet shed in one step, from the trailing edge to where the trailing edge "
            "was one step before (about U dt behind), from the first step on"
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
    system, te_row: np.ndarray, far_row: np.ndarray, subrows: int
) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame influence (np, S) of the attached strip per unit ``m_0`` and per unit
    ``nu_1``.

    ``system`` a :class:`solver.panel.body.BodySystem`, ``te_row`` and ``far_row``
    (S + 1, 3) the strip's trailing-edge and far vertex rows in the body frame. The first
    matrix is the Woodbury coupling of the unknown, the second the influence of the newest
    shed strength through the same strip.
    """
    tau, c = _fractions(subrows)
    te, far = te_row, far_row
    rows = np.concatenate([te[None], te + tau[:, None, None] * (far - te), far[None]])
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
        return kutta_columns(system, te, te + [length, 0.0, 0.0], params.near_subrows)[0]
    from solver.panel.steady import steady_wake

    return system.wake_columns(steady_wake(mesh, np.array([1.0, 0.0, 0.0]), length))


def strip_coupling(swimmer, pose) -> tuple:
    """The Woodbury data, dense inverse and source solution of a
    :class:`solver.panel.stepper.Swimmer` whose attached strip runs from the trailing edge
    to the wake's vertex row 1 (the trailing edge of the step before, a material row).

    The strip is not fixed in the body frame, so its coupling is rebuilt every step
    (:meth:`solver.panel.body.BodySystem.kutta_inverse`: about 3 np^2 n_span operations).
    """
    system = swimmer.system
    rows = (swimmer.wake.grid[:2] - pose.xle) @ pose.rot  # body frame
    w = kutta_columns(system, rows[0], rows[1], swimmer.wake_params.near_subrows)[0]
    kutta, ainv = system.kutta_inverse(w, swimmer._kutta_et)
    sb = system.extra.get("source_basis")
    if sb is None:  # the sources' part of the right-hand side per onset coefficient
        sb = system.extra["source_basis"] = system.smat @ swimmer._sigma_basis
    return kutta, ainv, ainv @ sb
