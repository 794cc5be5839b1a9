"""Steady panel solutions: a flat wake behind the trailing edge and a uniform onset flow.

The body system of :mod:`solver.panel.body` with one flat wake panel per strip tied to the
trailing edge by the Kutta condition; the tangential perturbation velocity is the surface
gradient of mu, and ``Cp = 1 - |V_t|^2 / U^2`` (steady Bernoulli). :func:`steady_wing` is
the whole calculation for a rectangular NACA 00xx wing at incidence (lift, Trefftz-plane
induced drag, pitching moment); the unsteady stepper uses :func:`steady_wake` for its
attached Kutta panel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver import validate
from solver.panel.body import BodySystem, kutta_operator
from solver.panel.geometry import (
    PanelMesh,
    Resolution,
    resolve_resolution,
    wing_mesh,
)
from solver.panel.kernels import FAR_FACTOR
from solver.panel.quads import quad_geometry
from solver.panel.velocity import ring_velocity

__all__ = [
    "SteadyResult",
    "pressure_forces",
    "solve_steady",
    "steady_wake",
    "steady_wing",
    "surface_velocity",
]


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


def _trefftz(
    mesh: PanelMesh, wake: np.ndarray, mu_w: np.ndarray, speed: float, s_ref: float
) -> tuple[float, float]:
    """Trefftz-plane induced drag and Kutta-Joukowski lift coefficients of a flat wake.

    The normal velocity of the wake sheet at mid-length (far from both ends, so it is the
    2D cross-flow of the trailing vortices); D = -(rho/2) sum mu_w v_n dz, L = rho U sum
    mu_w dz, both per q S_ref.
    """
    mid = wake.mean(axis=1)
    wn = quad_geometry(wake)[1]
    vn = np.einsum("pk,pk->p", ring_velocity(mid, wake, mu_w), wn)
    dz = np.diff(mesh.vertices[mesh.te_vertices][:, 2])
    q = 0.5 * speed**2  # per unit density
    cdi = float(-0.5 * np.sum(mu_w * vn * dz)) / (q * s_ref)
    cl_kj = float(speed * np.sum(mu_w * dz)) / (q * s_ref)
    return cdi, cl_kj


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
    # a steady attached wake along the free stream needs |alpha| < 90 deg
    a = validate.in_range("alpha_deg", alpha_deg, -90.0, 90.0, hi_closed=False)
    speed = validate.positive("speed", speed)
    res = resolve_resolution(resolution)
    mesh = wing_mesh(aspect_ratio, res, chord=chord, thickness=thickness)
    span = mesh.info["span"]
    if wake_length is None:
        wake_length = 100.0 * max(span, chord)  # its far edge then changes CL by < 1e-4
    wake_length = validate.positive("wake_length", wake_length)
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
    cdi, cl_kj = _trefftz(mesh, wake, mu_w, speed, s_ref)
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
