"""Constant-strength source/doublet panel method (internal Dirichlet, Morino Kutta).

Formulation (Katz & Plotkin, *Low-Speed Aerodynamics*, secs. 9.4, 12.2). With phi the
perturbation potential outside the closed body and the internal perturbation potential
set to zero, Green's identity gives, at every collocation point (panel centroid, interior
limit), ``sum_k D_ik mu_k + sum_w Dw_iw mu_w = -sum_k S_ik sigma_k`` with the influence
coefficients of :mod:`solver.panel.kernels`, ``mu = phi`` on the surface and
``sigma = -n . V_onset`` (the no-flux condition; ``V_onset`` the velocity of the fluid at
infinity relative to the panel, in the body frame). Explicit Morino Kutta condition: the
wake strip attached to trailing-edge strip j has ``mu_w = mu_upper - mu_lower`` (its normal
points to the upper side). The tangential perturbation velocity is the surface gradient of
mu, and ``Cp = 1 - |V_t|^2 / U^2`` (steady Bernoulli).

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

from solver.panel.geometry import PanelMesh, Resolution, resolve_resolution, wing_mesh
from solver.panel.kernels import (
    FAR_FACTOR,
    PanelData,
    influence_matrices,
    panel_data,
    ring_velocity,
)

__all__ = [
    "KUTTA_CONDITIONS",
    "BodySystem",
    "CruiseResult",
    "CycleStats",
    "KuttaCoupling",
    "SimulationError",
    "Swimmer",
    "SteadyResult",
    "default_kutta",
    "kutta_operator",
    "pressure_forces",
    "solve_steady",
    "steady_wake",
    "steady_wing",
    "surface_velocity",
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
    if kind not in KUTTA_CONDITIONS:
        raise ValueError(f"kutta must be one of {KUTTA_CONDITIONS}, got {kind!r}")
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

    def solve(self, rhs: np.ndarray, kutta: KuttaCoupling | None = None) -> np.ndarray:
        """Doublet strengths mu from ``D mu (+ W (mu_u - mu_l)) = rhs`` without refactoring."""
        y = sla.lu_solve(self.lu, rhs, check_finite=False)
        if kutta is None:
            return y
        t = sla.lu_solve(kutta.cap_lu, kutta.et @ y, check_finite=False)
        return y - kutta.z @ t


def steady_wake(mesh: PanelMesh, direction: np.ndarray, length: float) -> np.ndarray:
    """One flat wake panel per strip, from the trailing edge along ``direction`` (np, 4, 3).

    Vertex order (te_j, te_j+1, far_j+1, far_j) puts the normal on the upper (+y) side, so
    the Morino strength is mu_upper - mu_lower.
    """
    if mesh.te_vertices is None:
        raise ValueError("mesh has no trailing edge")
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    te = mesh.vertices[mesh.te_vertices]
    far = te + length * d
    return np.stack([te[:-1], te[1:], far[1:], far[:-1]], axis=1)


def surface_velocity(mesh: PanelMesh, mu: np.ndarray, onset: np.ndarray) -> np.ndarray:
    """Total tangential velocity (np, 3) at the panel centroids.

    ``V = V_onset - (V_onset . n) n + grad_s mu`` (internal Dirichlet with zero inner
    perturbation potential: mu is the outer perturbation potential, and the normal total
    velocity vanishes by the no-flux condition).
    """
    v = np.broadcast_to(np.asarray(onset, dtype=float), mesh.normals.shape)
    vt = v - np.einsum("pk,pk->p", v, mesh.normals)[:, None] * mesh.normals
    return vt + mesh.surface_gradient(mu)


def pressure_forces(
    mesh: PanelMesh, cp: np.ndarray, ref_point: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Force and moment coefficients (per dynamic pressure) from a panel Cp array.

    Returns ``F/q = -sum Cp A n`` and ``M/q = sum (x_c - ref) x F_k/q`` (ref: origin, the
    leading edge at mid-span for the wing). Divide by S_ref (and a length) for coefficients.
    """
    fk = -(cp * mesh.areas)[:, None] * mesh.normals
    ref = np.zeros(3) if ref_point is None else np.asarray(ref_point, dtype=float)
    m = np.cross(mesh.centroids - ref, fk).sum(axis=0)
    return fk.sum(axis=0), m


@dataclass(eq=False)
class SteadyResult:
    """Steady wing solution.

    ``CL`` (pressure lift / (q S_p), S_p = s c), ``CDi`` (Trefftz-plane induced drag),
    ``CDi_pressure`` (pressure-integrated drag, near-field: less accurate), ``CL_kj``
    (Kutta-Joukowski lift of the wake circulation, a consistency check), ``CM`` (pitching
    moment about the leading edge, about +z, / (q S_p c)), ``cp``, ``mu``, ``sigma`` per
    panel, ``mu_wake`` per strip, the ``mesh`` and the ``system``.
    """

    aspect_ratio: float
    alpha_deg: float
    CL: float
    CDi: float
    CDi_pressure: float
    CL_kj: float
    CM: float
    cp: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray
    mu_wake: np.ndarray
    mesh: PanelMesh
    system: BodySystem


def solve_steady(
    system: BodySystem,
    onset: np.ndarray,
    wake_quads: np.ndarray | None = None,
    kutta: str | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Steady solution for a uniform ``onset`` velocity (3,): (mu, sigma, mu_wake, cp).

    Without ``wake_quads`` the body is non-lifting (sphere); otherwise each wake panel is
    tied to its strip's trailing-edge pair by the Kutta condition ``kutta`` (see
    :func:`kutta_operator`; None: the mesh's :func:`default_kutta`).
    """
    onset = np.asarray(onset, dtype=float)
    u2 = float(onset @ onset)
    if not np.isfinite(u2) or u2 <= 0:
        raise ValueError("onset velocity must be finite and non-zero")
    mesh = system.mesh
    sigma = system.sources(onset)
    rhs = -system.smat @ sigma
    mu_w = None
    if wake_quads is None:
        mu = system.solve(rhs)
    else:
        et = kutta_operator(mesh, kutta)
        k = system.kutta(system.wake_columns(wake_quads), et)
        mu = system.solve(rhs, k)
        mu_w = et @ mu
    v = surface_velocity(mesh, mu, onset)
    cp = 1.0 - np.einsum("pk,pk->p", v, v) / u2
    return mu, sigma, mu_w, cp


def _check_finite_angle(alpha_deg: float) -> float:
    a = float(alpha_deg)
    if not np.isfinite(a):
        raise ValueError(f"alpha_deg must be finite, got {alpha_deg!r}")
    if abs(a) >= 90:
        raise ValueError(f"alpha_deg must lie in (-90, 90) for a steady attached wake, got {a}")
    return a


def steady_wing(
    aspect_ratio: float,
    alpha_deg: float,
    resolution: str | Resolution = "paper",
    chord: float = 0.1,
    thickness: float = 0.12,
    speed: float = 1.0,
    wake_length: float | None = None,
    far_factor: float = FAR_FACTOR,
    kutta: str | None = None,
) -> SteadyResult:
    """Steady flow past a rectangular NACA 00xx wing at incidence ``alpha_deg``.

    The free stream in the body frame is ``speed (cos a, sin a, 0)`` (positive alpha lifts
    toward +y); the wake is one flat panel per strip from the trailing edge along the free
    stream, ``wake_length`` long (default 100 max(span, chord): its starting edge then
    changes CL by < 1e-4). Returns a :class:`SteadyResult`; forces are pressure integrals
    over the closed surface, CDi by the Trefftz plane (velocity at the wake midpoints).
    ``kutta`` selects the Kutta condition (:func:`kutta_operator`; default
    :func:`default_kutta`).
    """
    a = _check_finite_angle(alpha_deg)
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be positive and finite, got {speed!r}")
    res = resolve_resolution(resolution)
    mesh = wing_mesh(aspect_ratio, res, chord=chord, thickness=thickness)
    span = mesh.info["span"]
    if wake_length is None:
        wake_length = 100.0 * max(span, chord)
    if not (np.isfinite(wake_length) and wake_length > 0):
        raise ValueError("wake_length must be positive")
    system = BodySystem.from_mesh(mesh, far_factor=far_factor)
    ar = np.deg2rad(a)
    onset = speed * np.array([np.cos(ar), np.sin(ar), 0.0])
    wake = steady_wake(mesh, onset, wake_length)
    mu, sigma, mu_w, cp = solve_steady(system, onset, wake, kutta)
    s_ref = span * chord
    f, m = pressure_forces(mesh, cp)
    lift_dir = np.array([-np.sin(ar), np.cos(ar), 0.0])
    drag_dir = onset / speed
    cl = float(f @ lift_dir) / s_ref
    cd_p = float(f @ drag_dir) / s_ref
    cm = float(m[2]) / (s_ref * chord)
    # Trefftz plane: normal velocity of the wake sheet at mid-length (far from both ends,
    # so it is the 2D cross-flow of the trailing vortices); D = -(rho/2) sum mu_w v_n dz.
    mid = wake.mean(axis=1)
    wn = np.cross(wake[:, 2] - wake[:, 0], wake[:, 3] - wake[:, 1])
    wn /= np.linalg.norm(wn, axis=1)[:, None]
    vn = np.einsum("pk,pk->p", ring_velocity(mid, wake, mu_w), wn)
    dz = np.diff(mesh.vertices[mesh.te_vertices][:, 2])
    q = 0.5 * speed**2  # per unit density
    cdi = float(-0.5 * np.sum(mu_w * vn * dz)) / (q * s_ref)
    cl_kj = float(speed * np.sum(mu_w * dz)) / (q * s_ref)
    return SteadyResult(
        aspect_ratio=float(aspect_ratio),
        alpha_deg=a,
        CL=cl,
        CDi=cdi,
        CDi_pressure=cd_p,
        CL_kj=cl_kj,
        CM=cm,
        cp=cp,
        mu=mu,
        sigma=sigma,
        mu_wake=mu_w,
        mesh=mesh,
        system=system,
    )


# ---------------------------------------------------------------------------------------
# Unsteady self-propelled stepper (issue 4)
# ---------------------------------------------------------------------------------------

#: Attached (Kutta) panel length in units of U dt (Katz & Plotkin sec. 13.8 use 0.2-0.3,
#: the Moored-group BEM 0.4): long enough to keep the first shed row off the trailing edge.
TE_PANEL_FACTOR = 0.4
#: Krasny core of the wake roll-up in chords (documented parameter ``core`` of Swimmer).
CORE_CHORDS = 0.05
#: Rebuild the Kutta coupling when U dt drifts outside this factor of the panel's design.
_KUTTA_DRIFT = 2.0
#: At the start of every cycle the Kutta panel is resized to te_factor U dt when it is off
#: by more than this fraction. Without it the panel kept the length of the first cycle, so
#: the state a gait settles to depended on the gaits played before it (found in the BEM
#: transfer study: the same gait cruised 2.9 % faster after a cycle at another frequency).
#: A rebuild costs one rank-n_span Woodbury update, a few ms per cycle.
KUTTA_CYCLE_TOL = 0.01
#: Multipole switch (panel diameters) for wake-on-body potentials and body-on-wake source
#: velocities: the wake panels are long and wide, and the roll-up needs less accuracy than
#: the body matrix; 3 diameters changed mean thrust and power by < 0.1 % against 5 (AR 2,
#: coarse, measured in the issue-4 note) and halves the step time.
WAKE_FAR_FACTOR = 3.0
#: Runaway detector: speed above this many times max(cycle-start speed, peak TE speed).
RUNAWAY_FACTOR = 10.0


class SimulationError(RuntimeError):
    """The unsteady BEM hit a failure (non-finite values, wake through the body, runaway).

    ``cause`` names the failure and ``step`` the time-step index where it was detected.
    """

    def __init__(self, cause: str, step: int) -> None:
        super().__init__(f"{cause} at step {step}")
        self.cause = cause
        self.step = step


@dataclass(frozen=True)
class CycleStats:
    """Cycle averages of one pitching period (DESIGN.md section 2 normalisation).

    Dimensional: ``speed`` (mean U), ``speed_min``, ``speed_max`` [m/s], ``thrust``,
    ``drag`` (mean D = 1/2 rho Li S_p U^2) [N], ``power`` [W]; ``efficiency`` = T U / P.
    Coefficients: ``C_T`` = T/(rho S_p f^2 A^2), ``C_P`` = P/(rho S_p f^2 A^2 U),
    ``C_T_net`` = (T - D)/(1/2 rho S_p U^2), ``k`` = f c/U, ``St`` = f A/U.
    """

    cycle: int
    frequency: float
    amplitude: float
    n_steps: int
    speed: float
    speed_min: float
    speed_max: float
    thrust: float
    drag: float
    power: float
    efficiency: float
    k: float
    St: float
    C_T: float
    C_P: float
    C_T_net: float
    lift: float
    wake_panels: int

    def to_dict(self) -> dict:
        """Plain-dict view (for JSON result files)."""
        return dict(self.__dict__)


@dataclass
class CruiseResult:
    """Outcome of :meth:`Swimmer.run_to_cruise`: the last cycle and the history."""

    converged: bool
    cycles: int
    stats: CycleStats
    history: list
    speed_jumps: list


def _body_edges(mesh: PanelMesh):
    """Unique mesh edges (start, end vertex ids) and the sparse map mu -> edge circulation.

    Each panel is a vortex ring of circulation mu traversed vertex e+1 -> e (the
    :func:`solver.panel.kernels.ring_velocity` convention); a shared edge carries the
    difference of its two panels' strengths, so the body needs half the segments.
    """
    import scipy.sparse as sp

    pan = mesh.panels
    a = pan[:, [1, 2, 3, 0]].ravel()  # e+1
    b = pan.ravel()  # e
    pid = np.repeat(np.arange(mesh.n_panels), 4)
    keep = a != b  # degenerate edges of triangles given as quads
    a, b, pid = a[keep], b[keep], pid[keep]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    sign = np.where(a == lo, 1.0, -1.0)
    key = lo * (mesh.vertices.shape[0] + 1) + hi
    uniq, inv = np.unique(key, return_inverse=True)
    emat = sp.csr_matrix((sign, (inv, pid)), shape=(uniq.size, mesh.n_panels))
    nv1 = mesh.vertices.shape[0] + 1
    return uniq // nv1, uniq % nv1, emat


class Swimmer:
    """Unsteady 3D BEM of a rigid NACA 00xx rectangular wing pitching about its leading edge.

    The body-frame matrices are built and LU-factored once (:class:`BodySystem`); the
    attached Kutta panel is fixed in the body frame (length ``te_factor U dt`` along the
    chord line), so its coupling is a rank-``n_span`` Woodbury update reused every step and
    rebuilt only when U dt drifts by more than a factor 2. Per step: sources from the
    kinematic onset, wake potential at the collocation points, one LU back-substitution,
    unsteady Bernoulli pressure (BDF2 d mu/dt at fixed body points), forces, the free-wake
    roll-up (Krasny core ``core`` [m], default 0.05 c) and shedding with far-wake lumping
    (the newest ``free_wake_cycles`` periods free, older rows frozen and merged
    ``merge_rows`` at a time, rows older than ``wake_cycles`` periods dropped; None keeps
    the whole wake free). ``single_precision`` runs the roll-up Biot-Savart in float32
    (float64 sums); ``wake_far_factor`` is the multipole switch of the wake couplings.
    ``kutta`` is the Kutta condition of :func:`kutta_operator` (default: ``"extrapolated"``
    for half-cosine chordwise spacing, whose trailing-edge panels are long, else
    ``"panel"``).
    ``mode="self_propelled"`` integrates U^{n+1} = U^n + F_x^n dt/M,
    x^{n+1} = x^n + (U^{n+1} + U^n) dt/2 with M = m* rho S_p c and F_x = thrust - drag,
    D = 1/2 rho Li S_p U^2; ``mode="fixed_velocity"`` holds U = ``speed``. The swimmer
    moves in -x; thrust is the pressure force on -x; power is the rate of work of the
    pressure on the fluid by the pitching motion, sum_k (p_k - p_inf) A_k n_k . (omega x r_k).
    """

    def __init__(
        self,
        aspect_ratio: float,
        lighthill: float,
        mass_ratio: float = 1.0,
        chord: float = 0.1,
        resolution: str | Resolution = "coarse",
        steps_per_cycle: int = 50,
        mode: str = "self_propelled",
        speed: float | None = None,
        initial_speed: float | None = None,
        density: float = 1000.0,
        thickness: float = 0.12,
        core: float | None = None,
        free_wake_cycles: float | None = 2.0,
        wake_cycles: float | None = 10.0,
        merge_rows: int | None = None,
        single_precision: bool = True,
        te_factor: float = TE_PANEL_FACTOR,
        far_factor: float = FAR_FACTOR,
        wake_far_factor: float = WAKE_FAR_FACTOR,
        kutta: str | None = None,
    ) -> None:
        from solver.panel.wake import WakeParams

        if mode not in ("self_propelled", "fixed_velocity"):
            raise ValueError(f"mode must be 'self_propelled' or 'fixed_velocity', got {mode!r}")
        for name, v, low in (
            ("aspect_ratio", aspect_ratio, 0.0),
            ("mass_ratio", mass_ratio, 0.0),
            ("chord", chord, 0.0),
            ("density", density, 0.0),
            ("te_factor", te_factor, 0.0),
        ):
            if not (np.isfinite(v) and v > low):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if not (np.isfinite(lighthill) and lighthill >= 0):
            raise ValueError(f"lighthill must be non-negative, got {lighthill!r}")
        if not (isinstance(steps_per_cycle, (int, np.integer)) and steps_per_cycle >= 4):
            raise ValueError(f"steps_per_cycle must be an integer >= 4, got {steps_per_cycle!r}")
        if mode == "fixed_velocity":
            if speed is None or not (np.isfinite(speed) and speed > 0):
                raise ValueError("fixed_velocity mode needs a positive speed")
        for name, v in (("speed", speed), ("initial_speed", initial_speed)):
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")
        self.aspect_ratio = float(aspect_ratio)
        self.lighthill = float(lighthill)
        self.mass_ratio = float(mass_ratio)
        self.chord = float(chord)
        self.density = float(density)
        self.mode = mode
        self.n_steps_cycle = int(steps_per_cycle)
        self.te_factor = float(te_factor)
        self.mesh = wing_mesh(aspect_ratio, resolve_resolution(resolution), chord, thickness)
        self.system = BodySystem.from_mesh(self.mesh, far_factor=far_factor)
        kutta = default_kutta(self.mesh) if kutta is None else kutta
        self.kutta_condition = kutta
        self._kutta_et = kutta_operator(self.mesh, kutta)
        self.span = self.mesh.info["span"]
        self.s_p = self.span * self.chord
        self.mass = self.mass_ratio * self.density * self.s_p * self.chord
        n = self.steps_per_cycle = int(steps_per_cycle)
        if merge_rows is None:
            # the largest divisor of the period not above a quarter of it: merged groups
            # then tile whole periods (drops stay phase-aligned)
            merge_rows = max(d for d in range(1, n // 4 + 1) if n % d == 0)
        if free_wake_cycles is None:
            free, max_steps = None, None
        else:
            free = max(1, int(round(free_wake_cycles * n)))
            max_steps = None if wake_cycles is None else max(int(round(wake_cycles * n)), free)
        self.wake_params = WakeParams(
            core=CORE_CHORDS * self.chord if core is None else float(core),
            free_steps=free,
            merge_rows=int(merge_rows) if free is not None else 1,
            max_steps=max_steps,
            drop_chunk=n,
            single=bool(single_precision),
            # one unmerged frozen period between the free and the merged wake: merging
            # right behind the free rows changed mean thrust by 1.5 % (AR 2, k = 1)
            merge_after=None if free is None else free + n,
        )
        self.far_factor = float(far_factor)
        self.wake_far_factor = float(wake_far_factor)
        self._edge_a, self._edge_b, self._edge_map = _body_edges(self.mesh)
        self._edge_pa = self.mesh.vertices[self._edge_a]
        self._edge_pb = self.mesh.vertices[self._edge_b]
        self._te_b = self.mesh.vertices[self.mesh.te_vertices]
        self._omega_cross_r = np.column_stack(
            [-self.mesh.centroids[:, 1], self.mesh.centroids[:, 0], np.zeros(self.mesh.n_panels)]
        )  # omega x r per unit pitch rate (omega along +z)
        nrm = self.mesh.normals
        self._sigma_basis = np.column_stack(
            [nrm, np.einsum("pk,pk->p", nrm, self._omega_cross_r)]
        )  # sigma = -n . V_onset = B (-U rot[0], omega)
        self._ainv = None
        self._src_solution = None
        self.speed_fixed = None if speed is None else float(speed)
        self.U = float(speed) if mode == "fixed_velocity" else initial_speed
        self.x = 0.0
        self.t = 0.0
        self.step_index = 0
        self.cycle_index = 0
        self.dt: float | None = None
        self.schedule = None
        self._frequency = None
        self._amplitude = None
        self._kutta = None
        self._te_len = None
        self._hist: list = []  # (t, mu) of the last two steps, for d mu / dt
        self.wake = None
        self.mu = np.zeros(self.mesh.n_panels)
        self.sigma = np.zeros(self.mesh.n_panels)
        self.cp = np.zeros(self.mesh.n_panels)
        self.velocity = np.zeros((self.mesh.n_panels, 3))
        self.theta = 0.0
        self.last = {}
        self._vtk_series = None

    # -- set-up -------------------------------------------------------------------------
    def set_schedule(self, schedule, dt: float) -> None:
        """Use pitch ``schedule`` (a :class:`solver.panel.kinematics.PitchSchedule`) with step dt.

        For arbitrary schedules driven by :meth:`step`; :meth:`run_cycle` sets its own.
        """
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive, got {dt!r}")
        self.schedule = schedule
        self.dt = float(dt)

    def _ensure_kutta(self) -> None:
        """(Re)build the Woodbury Kutta coupling when U dt left the design range."""
        target = self.te_factor * self.U * self.dt
        if self._kutta is not None and 1 / _KUTTA_DRIFT < target / self._te_len < _KUTTA_DRIFT:
            return
        self._te_len = target
        quads = steady_wake(self.mesh, np.array([1.0, 0.0, 0.0]), target)
        w = self.system.wake_columns(quads)
        k = self._kutta = self.system.kutta(w, self._kutta_et)
        # dense (D + W E^T)^-1 by Woodbury from D^-1 (built once per body): one gemv per
        # step replaces the LU back-substitution, the capacitance solve and S sigma
        dinv = self.system.extra.get("dinv")
        if dinv is None:
            n = self.mesh.n_panels
            dinv = self.system.extra["dinv"] = sla.lu_solve(
                self.system.lu, np.eye(n), check_finite=False
            )
        et_dinv = k.et @ dinv
        self._ainv = dinv - k.z @ sla.lu_solve(k.cap_lu, et_dinv, check_finite=False)
        self._src_solution = self._ainv @ (self.system.smat @ self._sigma_basis)

    def _body_rows(self, theta: float, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Trailing-edge and Kutta far-edge vertex rows in the inertial frame."""
        from solver.panel.kinematics import rotation_z

        rot = rotation_z(theta)
        xle = np.array([-x, 0.0, 0.0])
        te = xle + self._te_b @ rot.T
        far = te + self._te_len * rot[:, 0]
        return te, far

    # -- one time step ------------------------------------------------------------------
    def step(self) -> dict:
        """Advance one time step; returns the step record (t, theta, U, thrust, drag, power...).

        Solves the body at the current time, computes pressures and forces, rolls up and
        sheds the wake, then integrates the swimming speed. Raises :class:`SimulationError`
        on non-finite values, wake vertices inside the body or a runaway speed.
        """
        from solver.panel.kinematics import rotation_z
        from solver.panel.wake import Wake, doublet_potential, vortex_velocity

        if self.schedule is None or self.dt is None:
            raise RuntimeError("no pitch schedule: call run_cycle or set_schedule first")
        if self.U is None:
            raise RuntimeError("no speed: pass initial_speed or use run_cycle/run_to_cruise")
        self._ensure_kutta()
        mesh, sysm, wp = self.mesh, self.system, self.wake_params
        t, dt, U, n = self.t, self.dt, self.U, self.step_index
        th = float(self.schedule.theta(t))
        om = float(self.schedule.rate(t))
        rot = rotation_z(th)
        xle = np.array([-self.x, 0.0, 0.0])
        if self.wake is None:
            te, far = self._body_rows(th, self.x)
            self.wake = Wake(te, far, wp)
        else:
            self.wake.set_body_rows(*self._body_rows(th, self.x))
        wake = self.wake

        # kinematic onset (fluid relative to the panel, body components)
        von = (U * rot[0])[None, :] - om * self._omega_cross_r
        # sigma = B c with B = [n_x, n_y, n_z, n.(omega x r)] (body frame, fixed), so the
        # source part of the solution is the precomputed (D + W E^T)^-1 S B times c
        coef = np.array([-U * rot[0, 0], -U * rot[0, 1], -U * rot[0, 2], om])
        sigma = self._sigma_basis @ coef
        mu = -matvec(self._src_solution, coef)
        if wake.n_rows > 1:
            cen_i = xle + mesh.centroids @ rot.T
            wpot = doublet_potential(cen_i, wake.quads(1), wake.mu[1:], self.wake_far_factor)
            mu -= matvec(self._ainv, wpot)
        if not np.all(np.isfinite(mu)):
            raise SimulationError("non-finite doublet strengths", n)
        wake.mu[0] = matvec(self._kutta_et, mu)

        # unsteady Bernoulli at fixed body points: p - p_inf = rho (|V_on|^2/2 - |Q|^2/2
        # - d mu/dt), Q the total velocity relative to the body (tangential)
        q = von - np.einsum("pk,pk->p", von, mesh.normals)[:, None] * mesh.normals
        q += mesh.surface_gradient(mu)
        dmu = self._dmu_dt(t, mu)
        dp = self.density * (
            0.5 * np.einsum("pk,pk->p", von, von) - 0.5 * np.einsum("pk,pk->p", q, q) - dmu
        )
        fa = dp * mesh.areas
        force_b = -(fa @ mesh.normals)  # on the body
        force = rot @ force_b
        thrust = -float(force[0])
        lift = float(force[1])
        power = om * float(fa @ np.einsum("pk,pk->p", mesh.normals, self._omega_cross_r))
        drag = 0.5 * self.density * self.lighthill * self.s_p * U * U
        if not (np.isfinite(thrust) and np.isfinite(power)):
            raise SimulationError("non-finite forces", n)
        self.mu, self.sigma, self.theta = mu, sigma, th
        self.cp = dp / (0.5 * self.density * U * U)
        self.velocity = q @ rot.T  # relative to the body, inertial components

        # wake roll-up: free vertex rows (the Kutta far edge first) move with the local
        # perturbation velocity (fluid at rest at infinity in the inertial frame)
        nf = wake.n_free_vertex_rows()
        pts = wake.grid[1 : 1 + nf].reshape(-1, 3)
        pb = (pts - xle) @ rot  # body-frame coordinates
        self._check_wake_inside(pb, n)
        from solver.panel.kernels import body_velocity

        # body sources and doublets in one pass; beyond wake_far_factor panel diameters
        # a point source + point dipole per panel (the ring's far field)
        v_b = body_velocity(pb, sysm.panels, sigma, mu, self.wake_far_factor, wp.core)
        a, b, g, _ = wake.segments()
        v = v_b @ rot.T + vortex_velocity(pts, a, b, g, wp.core, wp.single)
        if not np.all(np.isfinite(v)):
            raise SimulationError("non-finite wake velocity", n)

        # body dynamics (paper eqs. 4.1-4.2) and shedding at the new body position
        if self.mode == "self_propelled":
            u_new = U + (thrust - drag) / self.mass * dt
        else:
            u_new = U
        x_new = self.x + 0.5 * (u_new + U) * dt
        t_new = t + dt
        te, far = self._body_rows(float(self.schedule.theta(t_new)), x_new)
        wake.shed((v * dt).reshape(nf, -1, 3), te, far)
        rec = {
            "step": n,
            "t": t,
            "theta": th,
            "speed": U,
            "x": self.x,
            "thrust": thrust,
            "drag": drag,
            "power": power,
            "lift": lift,
        }
        self.last = rec
        self.U, self.x, self.t = u_new, x_new, t_new
        self.step_index += 1
        self._check_speed(n)
        if self._vtk_series is not None:
            self._vtk_series.write(self)
        return rec

    def _dmu_dt(self, t: float, mu: np.ndarray) -> np.ndarray:
        """BDF2 (variable step) time derivative of mu at fixed body points; BDF1 at start."""
        h = self._hist
        if not h:
            d = np.zeros_like(mu)
        elif len(h) == 1:
            d = (mu - h[-1][1]) / (t - h[-1][0])
        else:
            (t2, m2), (t1, m1) = h[-2], h[-1]
            h1, h2 = t - t1, t1 - t2
            d = (
                (2 * h1 + h2) / (h1 * (h1 + h2)) * mu
                - (h1 + h2) / (h1 * h2) * m1
                + h1 / (h2 * (h1 + h2)) * m2
            )
        self._hist = [*h[-1:], (t, mu)]
        return d

    def _check_wake_inside(self, pb: np.ndarray, n: int) -> None:
        from solver.panel.geometry import naca00_half_thickness

        c = self.chord
        box = (pb[:, 0] > 0) & (pb[:, 0] < c) & (np.abs(pb[:, 2]) < 0.5 * self.span)
        if np.any(box):
            xb = pb[box, 0] / c
            yt = c * naca00_half_thickness(xb, self.mesh.info["thickness"])
            if np.any(np.abs(pb[box, 1]) < yt):
                raise SimulationError("wake panels crossed the body", n)

    def _check_speed(self, n: int) -> None:
        u = self.U
        if not np.isfinite(u):
            raise SimulationError("non-finite swimming speed", n)
        ref = max(self._cycle_ref_speed, 1e-300)
        if u <= 0 or u > RUNAWAY_FACTOR * ref:
            raise SimulationError(f"runaway swimming speed U = {u:.6g} m/s", n)

    _cycle_ref_speed = np.inf

    # -- cycles ---------------------------------------------------------------------------
    def _start_speed(self, frequency: float, amplitude: float) -> float:
        if self.U is not None:
            return self.U
        from solver.cruise import cruise

        c = cruise(self.aspect_ratio, amplitude, max(self.lighthill, 1e-6))
        return float(c.speed(frequency, self.chord))

    def run_cycle(self, frequency: float, amplitude: float, schedule=None) -> CycleStats:
        """Run one whole pitching period and return its :class:`CycleStats`.

        The period starts at the current time with theta = 0 (theta stays continuous from
        cycle to cycle whatever the gait); the default schedule is theta0 sin(2 pi f t'),
        theta0 = asin(A*/2), t' the time since the cycle start. ``schedule`` may be any
        callable theta(t') of period 1/f (A* is then only the normalising amplitude).
        A fresh self-propelled swimmer without ``initial_speed`` starts at the surrogate's
        cruise speed (paper's numerical coefficients).
        """
        from solver.panel.kinematics import CallablePitch, SinusoidalPitch

        f = float(frequency)
        a = float(amplitude)
        if not (np.isfinite(f) and f > 0):
            raise ValueError(f"frequency must be positive, got {frequency!r}")
        if not (np.isfinite(a) and 0 < a < 2):
            raise ValueError(f"amplitude A* must lie in (0, 2), got {amplitude!r}")
        self.U = self._start_speed(f, a)
        t0 = self.t
        if schedule is None:
            sched = SinusoidalPitch.from_amplitude(a, f, t0)
        else:
            sched = CallablePitch(lambda t, t0=t0: schedule(t - t0))
        self.set_schedule(sched, 1.0 / (f * self.n_steps_cycle))
        if self._te_len is not None:
            design = self.te_factor * self.U * self.dt
            if abs(design / self._te_len - 1.0) > KUTTA_CYCLE_TOL:
                self._kutta = None  # rebuilt by _ensure_kutta at the first step
        self._frequency, self._amplitude = f, a
        self._cycle_ref_speed = max(self.U, 2 * np.pi * f * a * self.chord)
        recs = [self.step() for _ in range(self.n_steps_cycle)]
        self.cycle_index += 1
        return self._stats(recs, f, a)

    def _stats(self, recs: list, f: float, a: float) -> CycleStats:
        u = np.array([r["speed"] for r in recs])
        thrust = float(np.mean([r["thrust"] for r in recs]))
        drag = float(np.mean([r["drag"] for r in recs]))
        power = float(np.mean([r["power"] for r in recs]))
        lift = float(np.mean([r["lift"] for r in recs]))
        um = float(u.mean())
        amp = a * self.chord
        norm = self.density * self.s_p * (f * amp) ** 2
        return CycleStats(
            cycle=self.cycle_index,
            frequency=f,
            amplitude=a,
            n_steps=len(recs),
            speed=um,
            speed_min=float(u.min()),
            speed_max=float(u.max()),
            thrust=thrust,
            drag=drag,
            power=power,
            efficiency=thrust * um / power if power != 0 else float("nan"),
            k=f * self.chord / um,
            St=f * amp / um,
            C_T=thrust / norm,
            C_P=power / (norm * um),
            C_T_net=(thrust - drag) / (0.5 * self.density * self.s_p * um * um),
            lift=lift,
            wake_panels=self.wake.n_panels,
        )

    def _shift_speed(self, du: float) -> None:
        """Jump U by du between cycles without an added-mass impulse.

        The mu history used by d mu/dt is shifted by the linear response of the body to the
        onset change at each stored time, so the next steps see no spurious d mu/dt.
        """
        from solver.panel.kinematics import rotation_z

        new_hist = []
        for t, m in self._hist:
            rot = rotation_z(float(self.schedule.theta(t)))
            dsig = -du * (self.mesh.normals @ rot[0])
            new_hist.append((t, m + self.system.solve(-(self.system.smat @ dsig), self._kutta)))
        self._hist = new_hist
        self.U += du

    def run_to_cruise(
        self,
        frequency: float,
        amplitude: float,
        tol: float = 1e-5,
        max_cycles: int = 60,
        accelerate: bool = True,
        progress: bool = True,
    ) -> CruiseResult:
        """Self-propelled cycles until the cycle-mean |C_T,net| <= ``tol`` (paper's criterion).

        Starts from the surrogate's cruise speed (numerical coefficients) unless the swimmer
        already moves. With ``accelerate`` the mean speed is corrected between cycles by a
        Newton step on C_T,net(U) (slope from the last two cycles when they are resolved,
        else the drag-model slope -2 (C_T,net + Li)/U), applied without an impulse
        (:meth:`_shift_speed`); a cycle that meets ``tol`` is always a plain cycle of the
        paper's dynamics, so the stopping state is a true cruise state. Shows a tqdm bar.
        """
        if self.mode != "self_propelled":
            raise ValueError("run_to_cruise needs mode='self_propelled'")
        from tqdm.auto import tqdm

        hist, jumps = [], []
        bar = tqdm(total=max_cycles, disable=not progress, desc="cruise", leave=False)
        st = None
        converged = False
        try:
            for _ in range(max_cycles):
                st = self.run_cycle(frequency, amplitude)
                hist.append(st)
                bar.update(1)
                bar.set_postfix(U=f"{st.speed:.5g}", CTnet=f"{st.C_T_net:.2e}")
                if abs(st.C_T_net) <= tol:
                    converged = True
                    break
                if accelerate and len(hist) >= 2:
                    slope = -2.0 * (st.C_T_net + self.lighthill) / st.speed
                    p = hist[-2]
                    du_hist = st.speed - p.speed
                    if abs(du_hist) > 1e-4 * st.speed:
                        sec = (st.C_T_net - p.C_T_net) / du_hist
                        if 0.5 * slope > sec > 4.0 * slope:  # both negative
                            slope = sec
                    du = -st.C_T_net / slope
                    du = float(np.clip(du, -0.2 * st.speed, 0.2 * st.speed))
                    self._shift_speed(du)
                    jumps.append(du)
                else:
                    jumps.append(0.0)
        finally:
            bar.close()
        return CruiseResult(converged, len(hist), st, hist, jumps)

    # -- diagnostics and output ---------------------------------------------------------
    def circulation(self) -> tuple[np.ndarray, np.ndarray]:
        """Bound (mu_upper - mu_lower at the TE) and shed wake circulation per strip.

        Kelvin's theorem for the whole flow: their sum vanishes for every strip.
        """
        bound = self._kutta_et @ self.mu
        if self.wake is None:
            return bound, np.zeros_like(bound)
        return bound, self.wake.circulation()

    def write_vtk(self, path) -> None:
        """Write the body (mu, Cp, velocity) and wake (mu) of the current state to VTK."""
        from solver.panel.io import write_swimmer_vtk

        write_swimmer_vtk(self, path)

    def start_vtk_series(self, directory, every: int = 1, prefix: str = "swimmer") -> None:
        """Write a VTK file every ``every`` steps into ``directory`` plus a ParaView .pvd."""
        from solver.panel.io import VTKSeries

        self._vtk_series = VTKSeries(directory, every=every, prefix=prefix)

    def stop_vtk_series(self) -> None:
        """Stop writing the per-step series (the .pvd stays valid)."""
        self._vtk_series = None
