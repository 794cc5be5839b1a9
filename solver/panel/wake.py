"""The shed wake: a structured lattice of constant-strength doublet panels.

Layout. The wake is a grid of vertices ``grid`` (R + 1, S + 1, 3) in the *inertial* frame
(fluid at rest at infinity) and panel strengths ``mu`` (R, S), S the number of wing strips,
rows ordered newest first:

* vertex row 0 is the trailing edge, vertex row 1 the far edge of the attached (Kutta)
  panel, which is fixed in the body frame; panel row 0 is that Kutta panel, whose strength
  is the unknown ``mu_upper - mu_lower`` of the current step;
* panel rows 1 .. are shed panels with frozen strengths (Kelvin): each step the Kutta
  strength of the step just solved is shed into a new row 1.

With a linear near wake (:mod:`solver.panel.near_wake`) vertex row 1 is instead the
trailing edge of the step before (material), and the rows are evaluated as a
linear-doublet sheet (:meth:`Wake.sheet`).

A panel (i, j) has vertices (i, j), (i, j+1), (i+1, j+1), (i+1, j), so its normal points to
the upper (+y) side as the steady wake of :func:`solver.bem.steady_wake`. As vortex rings
(the velocity of a constant doublet panel) neighbouring panels share edges, so the lattice
is evaluated once per *edge* with the difference of the two strengths (half the segments
of ring-by-ring evaluation): spanwise edge (i, j)->(i, j+1) carries ``mu[i-1, j] - mu[i, j]``
and streamwise edge (i, j)->(i+1, j) carries ``mu[i, j] - mu[i, j-1]`` (zero outside).

Roll-up and lumping (:class:`WakeParams`). The newest ``free_steps`` shed rows are free:
their vertices move with the local velocity (body and wake, desingularised Biot-Savart with
a Krasny core). Older rows are frozen in shape (no Biot-Savart on them): they move
with the spanwise-mean motion of the last free row, so the free wake's jet does not run
into them. They are merged in groups of ``merge_rows`` into one panel per strip whose
strength keeps the dipole moment sum(mu A) of the rows it replaces (so the far field
changes only at the next multipole order); rows older than ``max_steps`` are dropped a
whole period at a time (so the end of the wake always carries the strength of the same
phase and does not beat against the motion). Every operation keeps the total
circulation: the spanwise filament strengths telescope to the Kutta strength whatever
the rows are (checked in tests/test_wake.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

import solver.panel.kernels
from solver import validate
from solver.numba_cache import depend_on
from solver.panel.kernels import FAR_FACTOR, _tri_solid_angle
from solver.panel.near_wake import NEAR_WAKE_ROWS_MAX, NEAR_WAKE_SUBROWS_MAX, NEAR_WAKES, sheet
from solver.panel.quads import quad_area, quad_cross

__all__ = [
    "Wake",
    "WakeParams",
    "doublet_potential",
    "lattice_segments",
    "vortex_velocity",
]

_INV_4PI = 1.0 / (4.0 * np.pi)


@dataclass(frozen=True)
class WakeParams:
    """Numerical parameters of the wake.

    ``core``: Krasny core length [m] of the desingularised Biot-Savart law (|r1 x r2|^2 +
    core^2 |r0|^2 in the denominator). ``free_steps``: number of newest shed rows that are
    advected (None: all). ``merge_rows``: frozen rows merged per lumped panel (1: no
    merging). ``max_steps``: wake age in steps beyond which rows are dropped, ``drop_chunk``
    rows at a time (None: never). ``merge_after``: age in steps from which frozen rows are
    merged (None: as soon as frozen; merging right next to the free rows perturbs them by
    collapsing each group's vorticity onto its edges). ``single``: float32 roll-up kernel
    with float64 accumulation (error ~1e-4 of the maximum velocity, tests/test_wake.py).
    ``free_steps=0``: no row is advected (the wake stays where it was shed in the inertial
    frame: convected at the swimming speed). ``near_wake``: ``"constant"`` (the lattice
    as it is) or ``"linear"`` (the first ``near_rows`` rows read as linear-doublet strips
    of ``near_subrows`` filaments each, :mod:`solver.panel.near_wake`).
    """

    core: float
    free_steps: int | None = None
    merge_rows: int = 1
    max_steps: int | None = None
    drop_chunk: int = 1
    single: bool = False
    merge_after: int | None = None
    near_wake: str = "constant"
    near_rows: int = 1
    near_subrows: int = 1

    def __post_init__(self) -> None:
        validate.non_negative("core", self.core)
        validate.optional(validate.integer, "free_steps", self.free_steps, lo=0)
        validate.one_of("near_wake", self.near_wake, NEAR_WAKES)
        validate.integer("near_rows", self.near_rows, lo=1, hi=NEAR_WAKE_ROWS_MAX)
        validate.integer("near_subrows", self.near_subrows, lo=1, hi=NEAR_WAKE_SUBROWS_MAX)
        validate.integer("merge_rows", self.merge_rows, lo=1)
        validate.integer("drop_chunk", self.drop_chunk, lo=1)
        validate.optional(validate.integer, "max_steps", self.max_steps, lo=1)


@njit(cache=True)
def _quad_solid_angle(px, py, pz, q):
    om = _tri_solid_angle(
        px, py, pz, q[0, 0], q[0, 1], q[0, 2], q[1, 0], q[1, 1], q[1, 2],
        q[2, 0], q[2, 1], q[2, 2],
    )  # fmt: skip
    om += _tri_solid_angle(
        px, py, pz, q[0, 0], q[0, 1], q[0, 2], q[2, 0], q[2, 1], q[2, 2],
        q[3, 0], q[3, 1], q[3, 2],
    )  # fmt: skip
    return om


@njit(parallel=True, cache=True, fastmath=True)
def _doublet_potential(px, py, pz, cx, cy, cz, mx, my, mz, far2, cand, quads, mu):
    """Two passes per target: the point-dipole far field of every panel, branch-free so it
    vectorizes (masked by r^2 > far2), then the exact solid angle for the near pairs, looked
    for only among the candidate panels ``cand`` (those that can be near any target)."""
    m = px.shape[0]
    n = cx.shape[0]
    out = np.zeros(m)
    for i in prange(m):
        x, y, z = px[i], py[i], pz[i]
        acc = 0.0
        for k in range(n):
            rx = x - cx[k]
            ry = y - cy[k]
            rz = z - cz[k]
            r2 = rx * rx + ry * ry + rz * rz
            t = (mx[k] * rx + my[k] * ry + mz[k] * rz) / (r2 * np.sqrt(r2))
            acc += t if r2 > far2[k] else 0.0
        for j in range(cand.shape[0]):
            k = cand[j]
            rx = x - cx[k]
            ry = y - cy[k]
            rz = z - cz[k]
            if rx * rx + ry * ry + rz * rz <= far2[k]:
                acc += mu[k] * _INV_4PI * _quad_solid_angle(x, y, z, quads[k])
        out[i] = acc
    return out


def doublet_potential(
    points: np.ndarray, quads: np.ndarray, mu: np.ndarray, far_factor: float = FAR_FACTOR
) -> np.ndarray:
    """Potential (m,) of constant doublet panels ``quads`` (n, 4, 3) at points (m, 3).

    Same normalisation as :mod:`solver.panel.kernels` (Omega/4pi, positive on the normal side),
    exact solid angle of the two triangles near a panel and the centroid point dipole beyond
    ``far_factor`` panel diameters (the same per-pair rule as before the far field was made
    branch-free: results agree to rounding). Zero-strength panels contribute nothing.
    """
    q = np.ascontiguousarray(quads, dtype=np.float64)
    p = np.ascontiguousarray(points, dtype=np.float64)
    g = np.ascontiguousarray(mu, dtype=np.float64).ravel()
    if q.shape[0] == 0 or p.shape[0] == 0:
        return np.zeros(p.shape[0])
    a, b, c, d = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    mom = (0.5 * _INV_4PI) * g[:, None] * quad_cross(q)
    # the far-field dipole sits at the vertex mean, not at the area-weighted centroid of
    # quad_geometry: the two differ on skewed rolled-up panels, and moving it would change
    # the wake potential beyond round-off (kept as measured)
    cen = 0.25 * (a + b + c + d)
    rad = np.max(np.linalg.norm(q - cen[:, None, :], axis=2), axis=1)
    sw = 2.0 * far_factor * rad
    far2 = sw**2
    # a panel can have a near target only if its switch sphere reaches the targets' box
    lo, hi = p.min(axis=0), p.max(axis=0)
    gap = np.linalg.norm(np.maximum(np.maximum(lo - cen, cen - hi), 0.0), axis=1)
    cand = np.nonzero((gap <= sw) & (g != 0.0))[0]
    return _doublet_potential(*_soa(p), *_soa(cen), *_soa(mom), far2, cand.astype(np.int64), q, g)


def _soa(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contiguous x, y, z columns (the kernels' loads then vectorize)."""
    return tuple(np.ascontiguousarray(x[:, j]) for j in range(3))


@njit(parallel=True, cache=True, fastmath=True)
def _vortex_velocity32(px, py, pz, ax, ay, az, bx, by, bz, g, core2):
    """float32 Biot-Savart (Krasny core) with float64 accumulation per target point.

    Structure-of-arrays inputs and a branch-free body (guards by max/select) so the inner
    loop vectorizes; ``g`` is the circulation already divided by 4 pi.
    """
    m = px.shape[0]
    n = ax.shape[0]
    out = np.zeros((m, 3))
    tiny = np.float32(1e-30)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    for i in prange(m):
        x, y, z = px[i], py[i], pz[i]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for k in range(n):
            r1x, r1y, r1z = x - ax[k], y - ay[k], z - az[k]
            r2x, r2y, r2z = x - bx[k], y - by[k], z - bz[k]
            r0x, r0y, r0z = r1x - r2x, r1y - r2y, r1z - r2z
            cx = r1y * r2z - r1z * r2y
            cy = r1z * r2x - r1x * r2z
            cz = r1x * r2y - r1y * r2x
            # a target on a segment end point (a wake vertex and its own edges) has
            # r1 = 0, whose term r0.r1/l1 is 0: the max keeps it 0 instead of 0/0
            i1 = one / np.sqrt(max(r1x * r1x + r1y * r1y + r1z * r1z, tiny))
            i2 = one / np.sqrt(max(r2x * r2x + r2y * r2y + r2z * r2z, tiny))
            den = cx * cx + cy * cy + cz * cz + core2 * (r0x * r0x + r0y * r0y + r0z * r0z)
            dot = (r0x * r1x + r0y * r1y + r0z * r1z) * i1 - (
                r0x * r2x + r0y * r2y + r0z * r2z
            ) * i2
            f = g[k] * dot / max(den, tiny)
            f = f if den > tiny else zero
            ux += f * cx
            uy += f * cy
            uz += f * cz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz
    return out


def vortex_velocity(
    points: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    gamma: np.ndarray,
    core: float,
    single: bool = False,
) -> np.ndarray:
    """Velocity (m, 3) of straight vortex segments (Krasny core ``core``), float64 or float32.

    ``single=False`` calls :func:`solver.panel.velocity.segment_velocity`; ``single=True`` runs
    the same law in float32 with float64 sums per target (several times the throughput).
    The float32 coordinates are taken relative to the targets' centroid (subtracted in
    float64), so their rounding scales with the wake's size, not with the distance swum.
    """
    if not single:
        from solver.panel.velocity import segment_velocity

        return segment_velocity(points, starts, ends, gamma, core)
    p = np.asarray(points, dtype=np.float64)
    if p.shape[0] == 0:
        return np.zeros((0, 3))
    f32 = np.float32
    o = p.mean(axis=0)
    pp = (p - o).astype(f32)
    a = (np.asarray(starts, dtype=np.float64) - o).astype(f32)
    b = (np.asarray(ends, dtype=np.float64) - o).astype(f32)
    g = (np.asarray(gamma, dtype=np.float64) * _INV_4PI).astype(f32)
    return _vortex_velocity32(*_soa(pp), *_soa(a), *_soa(b), g, f32(core * core))


def lattice_segments(
    grid: np.ndarray, mu: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Shared-edge vortex segments of a doublet lattice: (starts, ends, gamma, span_gamma).

    ``grid`` (R + 1, S + 1, 3), ``mu`` (R, S). Returns the segment arrays for
    :func:`vortex_velocity` and the spanwise filament strengths (R + 1, S) per vertex row
    (row 0 is the bound trailing-edge filament), used for the Kelvin bookkeeping.
    """
    r, s = mu.shape
    m_row = np.zeros((r + 2, s))
    m_row[1 : r + 1] = mu
    span_g = m_row[:-1] - m_row[1:]  # (R+1, S): mu[i-1] - mu[i]
    m_col = np.zeros((r, s + 2))
    m_col[:, 1 : s + 1] = mu
    str_g = m_col[:, 1:] - m_col[:, :-1]  # (R, S+1): mu[:, j] - mu[:, j-1]
    starts = np.concatenate([grid[:, :-1].reshape(-1, 3), grid[:-1, :].reshape(-1, 3)])
    ends = np.concatenate([grid[:, 1:].reshape(-1, 3), grid[1:, :].reshape(-1, 3)])
    gamma = np.concatenate([span_g.ravel(), str_g.ravel()])
    return starts, ends, gamma, span_g


def _quads(grid: np.ndarray) -> np.ndarray:
    return np.stack([grid[:-1, :-1], grid[:-1, 1:], grid[1:, 1:], grid[1:, :-1]], axis=2)


class Wake:
    """The shed wake of one wing (see the module docstring for the layout).

    Create with the trailing-edge and Kutta far-edge rows; :meth:`shed` adds a row each
    step, :meth:`lump` merges and drops old rows. ``count[i]`` is the number of time steps a
    panel row represents (1 for the Kutta and unmerged rows).
    """

    def __init__(self, te_row: np.ndarray, kutta_row: np.ndarray, params: WakeParams) -> None:
        self.params = params
        self.grid = np.stack([te_row, kutta_row]).astype(float)
        self.mu = np.zeros((1, te_row.shape[0] - 1))
        self.count = np.ones(1, dtype=np.int64)

    @property
    def n_rows(self) -> int:
        """Number of panel rows, the Kutta panel included."""
        return int(self.mu.shape[0])

    @property
    def n_panels(self) -> int:
        """Number of wake panels, the Kutta panel included."""
        return int(self.mu.size)

    @property
    def n_steps(self) -> int:
        """Number of time steps the shed rows represent (wake age in steps)."""
        return int(self.count[1:].sum())

    def quads(self, first_row: int = 0) -> np.ndarray:
        """Panel vertices (n, 4, 3) of panel rows ``first_row`` .. in row-major order."""
        return _quads(self.grid[first_row:]).reshape(-1, 4, 3)

    def n_free_vertex_rows(self) -> int:
        """How many vertex rows after the trailing edge are advected (the Kutta edge first)."""
        r = self.n_rows
        fs = self.params.free_steps
        return r if fs is None else (0 if fs == 0 else min(r, fs + 1))

    @property
    def linear(self) -> bool:
        """Whether the near wake is a linear-doublet sheet (``near_wake="linear"``)."""
        return self.params.near_wake == "linear"

    def sheet(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex rows and constant strengths the wake is evaluated as: the lattice itself,
        or with its near rows split into linear-doublet sub-rows (:func:`near_wake.sheet`)."""
        if not self.linear:
            return self.grid, self.mu
        p = self.params
        return sheet(self.grid, self.mu, self.count, p.near_rows, p.near_subrows)

    def shed_quads(self) -> tuple[np.ndarray, np.ndarray]:
        """Panels (n, 4, 3) and strengths (n,) of the wake less the unknown Kutta strength.

        Constant: the shed rows 1 ..; linear: the whole sheet with the part of the attached
        strip's sub-rows that is the unknown ``m_0`` taken out (what is left is the newest
        shed strength ``nu_1``'s part, :func:`solver.panel.near_wake.kutta_columns`).
        """
        if not self.linear:
            return self.quads(1), self.mu[1:]
        grid, mu = self.sheet()
        k = self.params.near_subrows
        mu = mu.copy()
        mu[: k + 1] -= (1.0 - np.arange(k + 1) / k)[:, None] * self.mu[0]
        return _quads(grid).reshape(-1, 4, 3), mu.ravel()

    def segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Shared-edge segments of the whole wake (see :func:`lattice_segments`), of the
        sub-row sheet for a linear near wake."""
        return lattice_segments(*self.sheet())

    def set_body_rows(self, te_row: np.ndarray, kutta_row: np.ndarray) -> None:
        """Place the trailing-edge and Kutta far-edge rows (inertial) for the current step
        (a linear near wake keeps its row 1: the material trailing edge of the step before)."""
        self.grid[0] = te_row
        if not self.linear:
            self.grid[1] = kutta_row

    def shed(self, displacement: np.ndarray, te_row: np.ndarray, kutta_row: np.ndarray) -> None:
        """Advect the free vertex rows by ``displacement`` and shed the Kutta strength.

        ``displacement`` (n_free, S + 1, 3) moves vertex rows 1 .. n_free (older rows move
        with the last of them); the new body rows
        are placed in front, the old Kutta strength becomes shed row 1 (frozen: Kelvin).
        """
        nf = displacement.shape[0]
        old = self.grid[1:].copy()
        if nf:  # (no free row: the wake stays where it was shed)
            old[:nf] += displacement
            # frozen rows keep their shape but move with the last free row: a frozen wake
            # left at rest would be run into by the free wake's jet and crumple
            old[nf:] += displacement[-1].mean(axis=0)
        # a linear near wake's newest row is the trailing edge it leaves (convected at U
        # over its first step), not the body-fixed far edge
        far = self.grid[0] if self.linear else kutta_row
        self.grid = np.concatenate([te_row[None], far[None], old])
        # the attached panel keeps the last Kutta strength until the next solve, so the
        # bookkeeping of bound + shed circulation holds between steps too
        self.mu = np.concatenate([self.mu[:1], self.mu])
        self.count = np.concatenate([[1], self.count])
        self.lump()

    def lump(self) -> None:
        """Merge frozen unmerged rows in groups of ``merge_rows``; drop rows past ``max_steps``."""
        p = self.params
        if p.free_steps is None:
            return
        m = p.merge_rows
        if m > 1:
            # unmerged frozen rows with both edges frozen (vertex row free_steps + 1 still
            # moves): index > free_steps + 1 with count 1, up to the first merged row
            first = max(p.free_steps, p.merge_after or 0) + 2
            merged = np.nonzero(self.count[first:] > 1)[0]
            end = first + (merged[0] if merged.size else self.count.size - first)
            if end - first >= m:
                i0, i1 = end - m, end  # the oldest m unmerged rows [i0, i1)
                area = quad_area(_quads(self.grid[i0 : i1 + 1]))
                area_m = quad_area(_quads(self.grid[[i0, i1]])[0])
                # keep the dipole moment sum(mu A) of the strip (the far field)
                mu_new = (self.mu[i0:i1] * area).sum(0) / area_m
                self.grid = np.concatenate([self.grid[: i0 + 1], self.grid[i1:]])
                self.mu = np.concatenate([self.mu[:i0], mu_new[None], self.mu[i1:]])
                self.count = np.concatenate(
                    [self.count[:i0], [self.count[i0:i1].sum()], self.count[i1:]]
                )
        if p.max_steps is not None and self.n_steps >= p.max_steps + p.drop_chunk:
            cum = np.cumsum(self.count[::-1])  # oldest first
            n_drop = int(np.searchsorted(cum, self.n_steps - p.max_steps, side="left")) + 1
            n_drop = min(n_drop, self.n_rows - 1 - (p.free_steps or 0))
            if n_drop > 0:
                self.grid = self.grid[:-n_drop]
                self.mu = self.mu[:-n_drop]
                self.count = self.count[:-n_drop]

    def circulation(self) -> np.ndarray:
        """Spanwise filament circulation per strip (S,) of all shed vorticity in the wake.

        The sum over vertex rows 1 .. R of ``mu[i-1] - mu[i]`` (the filaments the roll-up
        kernel uses, the trailing-edge row excluded). Kelvin: bound + wake = 0.
        """
        _, _, _, span_g = self.segments()
        return -span_g[1:].sum(axis=0)


# kernels here call numba functions of other files: recompile when those change
depend_on(globals(), solver.panel.kernels)
