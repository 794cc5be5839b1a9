"""The body's linear algebra: influence matrices factored once, the Kutta operator, Woodbury.

Formulation (Katz & Plotkin, *Low-Speed Aerodynamics*, secs. 9.4, 12.2). With phi the
perturbation potential outside the closed body and the internal perturbation potential
set to zero, Green's identity gives, at every collocation point (panel centroid, interior
limit), ``sum_k D_ik mu_k + sum_w Dw_iw mu_w = -sum_k S_ik sigma_k`` with the influence
coefficients of :mod:`solver.panel.kernels`, ``mu = phi`` on the surface and
``sigma = -n . V_onset`` (the no-flux condition; ``V_onset`` the velocity of the fluid at
infinity relative to the panel, in the body frame). Explicit Morino Kutta condition: the
wake strip attached to trailing-edge strip j has ``mu_w = mu_upper - mu_lower`` (its normal
points to the upper side).

Rigid-body fact used for the time stepper: in the body frame the body-on-body matrices D and
S never change, so :class:`BodySystem` builds and LU-factors D once per geometry; the Kutta
coupling ``W E^T`` (rank = number of strips) enters through the Woodbury identity, so a new
attached-wake geometry never refactors D.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from numba import njit, prange

from solver import validate
from solver.panel.geometry import PanelMesh
from solver.panel.kernels import FAR_FACTOR, PanelData, influence_matrices, panel_data

__all__ = [
    "KUTTA_CONDITIONS",
    "BodySystem",
    "KuttaCoupling",
    "default_kutta",
    "kutta_operator",
    "matvec",
    "mesh_quads",
]


@njit(parallel=True, cache=True, fastmath=True)
def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``a @ x`` for a dense (m, n) matrix, on numba's threads.

    The per-step products of the stepper go through this instead of BLAS: OpenBLAS's own
    threads and numba's OpenMP workers spin against each other on 2 cores (measured: the
    free-wake benchmark took 15.0 s with both pools at 2 threads, 8.2 s with BLAS on one).
    """
    m, n = a.shape
    out = np.empty(m)
    for i in prange(m):
        acc = 0.0
        for j in range(n):
            acc += a[i, j] * x[j]
        out[i] = acc
    return out


def mesh_quads(mesh: PanelMesh) -> np.ndarray:
    """Vertex coordinates (np, 4, 3) of every panel of ``mesh``."""
    return mesh.vertices[mesh.panels]


#: Kutta conditions: ``"panel"`` takes mu_upper - mu_lower of the two trailing-edge panels
#: (Morino, as Katz & Plotkin sec. 12.2); ``"extrapolated"`` extrapolates mu on each side
#: linearly to the trailing edge from the two last panels of the side, which removes the
#: O(h_TE dmu/ds) error of evaluating the jump half a panel upstream.
KUTTA_CONDITIONS = ("panel", "extrapolated")


def kutta_operator(mesh: PanelMesh, kind: str | None = None) -> np.ndarray:
    """Kutta operator E^T (n_span, n_panels): the trailing-edge jump of mu per strip.

    ``E^T mu`` is the strength of each strip's attached wake panel. ``"panel"`` gives
    mu[te_upper] - mu[te_lower]; ``"extrapolated"`` gives mu_u(TE) - mu_l(TE), each side's
    value extrapolated to the trailing-edge midpoint of the strip along the surface line
    through the last two panel centroids of that side. None: :func:`default_kutta`.
    """
    kind = default_kutta(mesh) if kind is None else kind
    validate.one_of("kutta", kind, KUTTA_CONDITIONS)
    up, lo = mesh.te_upper, mesh.te_lower
    m = up.size
    et = np.zeros((m, mesh.n_panels))
    rows = np.arange(m)
    if kind == "panel":
        et[rows, up] = 1.0
        et[rows, lo] = -1.0
        return et
    te = mesh.vertices[mesh.te_vertices]
    te_mid = 0.5 * (te[:-1] + te[1:])
    # second panels: previous along the loop for the upper side, next for the lower side
    for sign, first, second in (
        (1.0, up, mesh.neighbours[up, 0]),
        (-1.0, lo, mesh.neighbours[lo, 1]),
    ):
        s1 = np.linalg.norm(mesh.centroids[first] - te_mid, axis=1)
        s2 = s1 + np.linalg.norm(mesh.centroids[second] - mesh.centroids[first], axis=1)
        et[rows, first] += sign * s2 / (s2 - s1)
        et[rows, second] -= sign * s1 / (s2 - s1)
    return et


def default_kutta(mesh: PanelMesh) -> str:
    """The Kutta condition a wing mesh is meant for: ``"extrapolated"`` with half-cosine
    chordwise spacing (long trailing-edge panels: the jump half a panel upstream is a
    first-order error there), ``"panel"`` with cosine spacing (trailing-edge panels of
    O(1/n^2) chord)."""
    res = mesh.info.get("resolution")
    return "extrapolated" if getattr(res, "chordwise", "") == "half_cosine" else "panel"


@dataclass(eq=False)
class KuttaCoupling:
    """Woodbury data for ``(D + W E^T) mu = b`` with a fixed wake-doublet block W.

    ``W`` (n, m) are the doublet influences of the m attached wake panels at the
    collocation points, ``E^T`` (m, n) the Kutta operator (:func:`kutta_operator`: the
    trailing-edge jump mu_upper - mu_lower of each strip); ``Z = D^-1 W`` and the LU of
    the m x m capacitance matrix ``I + E^T Z`` are kept.
    """

    et: np.ndarray
    z: np.ndarray
    cap_lu: tuple


@dataclass(eq=False)
class BodySystem:
    """Body-frame influence matrices of a rigid closed mesh, factored once.

    ``dmat`` (doublet, self terms -1/2) and ``smat`` (source) of all panels at all
    collocation points, ``lu`` = scipy.linalg.lu_factor(dmat). Build with
    :meth:`from_mesh`; reuse for every time step of a rigid body.
    """

    mesh: PanelMesh
    panels: PanelData
    dmat: np.ndarray
    smat: np.ndarray
    lu: tuple
    far_factor: float = FAR_FACTOR
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_mesh(cls, mesh: PanelMesh, far_factor: float = FAR_FACTOR) -> BodySystem:
        """Assemble D and S at the panel centroids and LU-factor D (the only O(n^3) step)."""
        pdat = panel_data(mesh_quads(mesh))
        d, s = influence_matrices(
            mesh.centroids, pdat, self_idx=np.arange(mesh.n_panels), far_factor=far_factor
        )
        lu = sla.lu_factor(d, overwrite_a=False, check_finite=False)
        return cls(mesh=mesh, panels=pdat, dmat=d, smat=s, lu=lu, far_factor=far_factor)

    def sources(self, onset: np.ndarray) -> np.ndarray:
        """Source strengths sigma = -n . V_onset; ``onset`` is (3,) or per panel (np, 3)."""
        v = np.broadcast_to(np.asarray(onset, dtype=float), self.mesh.normals.shape)
        return -np.einsum("pk,pk->p", self.mesh.normals, v)

    def wake_columns(self, wake_quads: np.ndarray) -> np.ndarray:
        """Doublet influences (np, m) of wake panels at the body collocation points."""
        d, _ = influence_matrices(
            self.mesh.centroids,
            panel_data(wake_quads),
            far_factor=self.far_factor,
            with_source=False,
        )
        return d

    def kutta(self, w: np.ndarray, et: np.ndarray) -> KuttaCoupling:
        """Prepare the Woodbury solve for attached wake columns ``w`` (np, m) and the
        Kutta operator ``et`` (m, np) of :func:`kutta_operator`."""
        z = sla.lu_solve(self.lu, w, check_finite=False)
        cap = np.eye(w.shape[1]) + et @ z
        return KuttaCoupling(et=et, z=z, cap_lu=sla.lu_factor(cap))

    def inverse(self) -> np.ndarray:
        """Dense D^-1 (np, np), computed from the LU once and kept in ``extra["dinv"]``."""
        dinv = self.extra.get("dinv")
        if dinv is None:
            n = self.mesh.n_panels
            dinv = self.extra["dinv"] = sla.lu_solve(self.lu, np.eye(n), check_finite=False)
        return dinv

    def kutta_inverse(self, w: np.ndarray, et: np.ndarray) -> tuple[KuttaCoupling, np.ndarray]:
        """The Woodbury data of :meth:`kutta` and the dense ``(D + W E^T)^-1`` (np, np).

        Built from :meth:`inverse` by the Woodbury identity without refactoring D: one
        matrix-vector product per time step then replaces the LU back-substitution and the
        capacitance solve.
        """
        k = self.kutta(w, et)
        dinv = self.inverse()
        et_dinv = k.et @ dinv
        return k, dinv - k.z @ sla.lu_solve(k.cap_lu, et_dinv, check_finite=False)

    def solve(self, rhs: np.ndarray, kutta: KuttaCoupling | None = None) -> np.ndarray:
        """Doublet strengths mu from ``D mu (+ W (mu_u - mu_l)) = rhs`` without refactoring."""
        y = sla.lu_solve(self.lu, rhs, check_finite=False)
        if kutta is None:
            return y
        t = sla.lu_solve(kutta.cap_lu, kutta.et @ y, check_finite=False)
        return y - kutta.z @ t
