"""Viscous-inviscid interaction for the steady 2D section check: the transpiration model.

The boundary layer displaces the outer flow by its displacement thickness delta* = H theta.
Instead of thickening the body, the classical transpiration (blowing) model keeps the body
and blows through the wall at v_n = d(U_e delta*)/ds (Lighthill 1958), which, in the
source-doublet panel method of :mod:`solver.panel.steady`, is an extra panel source strength
added to sigma = -n . V_onset (sigma is the jump of the normal velocity across the wall, the
inner potential is held at zero, so the tangential speed is still V_t + grad mu). The mass
defect m = U_e delta* of the march of :func:`solver.viscous.boundary_layer.solve_surface` on each
surface (upper and lower from the stagnation point) gives, per panel, the flux difference
(m_out - m_in) / ds, conservative, so the panels emit the whole trailing-edge defect.

Two couplings (:func:`coupled_section`'s ``coupling``): ``"quasi_simultaneous"`` (the
default, :mod:`solver.panel.viscous_qs`: a two-equation layer marched with an interaction
law, which computes a bubble through reattachment) and ``"direct"``, this module's own.
Direct iteration: a fixed point on m (U_e -> march -> m -> sources -> U_e), damped
(0.1) and Anderson-mixed (depth 10), until the edge speed changes by less than ``tol``
U_inf between sweeps; otherwise :class:`InteractionNotConverged`. With a laminar bubble the
fixed point need not be unique (NACA 0012 at Re 1e6 with 96 panels a side settles on a long
bubble, with 48, 64, 80 and 128 on a short one): read the flags with the drag.
What is simplified, against XFOIL's full Newton coupling:
the wake carries no sources (its delta* is not marched: the body's sources leave a far-field
displacement of the trailing-edge defect, so the wake's relaxation of H toward 1 and its
effect on the aft pressure are neglected); the stations stop at x/c ``x_max`` (0.99), the
last panels carry the defect reached there unchanged (no blowing); downstream of a
separation (turbulent, or a laminar bubble that does not reattach) m is held at its value
at separation (no blowing there, no inverse mode): such a case is reported, not repaired.
Inside a short bubble the march's own model (H frozen, theta U_e^(H+2) held) gives delta*;
no cap on H was needed. The section is the mid strip of an aspect-ratio-1000 wing of the
steady panel solver (as :func:`solver.panel.edge_velocity.naca0012_edge_velocity`), with the same
sources on every strip.

References: Lighthill, J. Fluid Mech. 4, 383 (1958); Drela & Giles, AIAA J. 25, 1347 (1987);
Cebeci & Cousteix, *Modeling and Computation of Boundary-Layer Flows* (2005), ch. 10.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver import validate
from solver.panel.body import kutta_operator
from solver.panel.geometry import Resolution
from solver.panel.steady import steady_wake, steady_wing, surface_velocity
from solver.viscous.boundary_layer import SurfaceBL, solve_surface, squire_young
from solver.viscous.transition import N_CRIT, check_n_crit

__all__ = [
    "COUPLINGS",
    "CoupledSection",
    "InteractionNotConverged",
    "SectionPanels",
    "coupled_section",
    "section_panels",
    "split_surfaces",
    "transpiration_sources",
]


#: Viscous-inviscid couplings of :func:`coupled_section`.
COUPLINGS = ("quasi_simultaneous", "direct")
#: Length, in momentum thicknesses at transition, over which the displacement thickness's
#: drop at the march's H restart is spread for the blowing (see :func:`_mass_defect`).
RELAX_THETAS = 20.0
H_RESTART = 1.4  # the march's turbulent H at transition (solve_surface's h_transition)


class InteractionNotConverged(RuntimeError):
    """The viscous-inviscid iteration did not reach its tolerance; ``section`` holds the
    :class:`CoupledSection` of the last sweep (not a solution: for reporting the spread)."""

    section: CoupledSection | None = None


@dataclass(eq=False)
class SectionPanels:
    """The steady panel system of a 2D section, factored once, and its mid-strip loop.

    ``loop`` are the panel indices of the mid strip from the lower trailing edge round the
    leading edge to the upper one, ``pts`` their centroids (x, y), ``sl`` the arc length
    along that loop (m), ``tangent`` the loop direction at each panel.
    """

    chord: float
    speed: float
    alpha_deg: float
    n_chord: int
    onset: np.ndarray
    result: object  # solver.panel.steady.SteadyResult
    kutta: object  # solver.panel.body.KuttaCoupling
    loop: np.ndarray
    pts: np.ndarray
    sl: np.ndarray
    tangent: np.ndarray
    n_span: int = 6
    extra: dict = field(default_factory=dict)

    def edge_speed(self, sigma_loop: np.ndarray | None = None) -> np.ndarray:
        """Signed tangential speed along the loop direction at the loop panels (m/s), with
        the transpiration sources ``sigma_loop`` (per loop panel, m/s; None: inviscid) on
        every strip of the wing."""
        r = self.result
        sigma = r.sigma.copy()
        if sigma_loop is not None:
            nl = self.loop.size
            for j in range(self.n_span):
                sigma[j * nl : (j + 1) * nl] += sigma_loop
        mu = r.system.solve(-r.system.smat @ sigma, self.kutta)
        v = surface_velocity(r.mesh, mu, self.onset)
        return np.einsum("ij,ij->i", v[self.loop], self.tangent)


def section_panels(
    alpha_deg: float, n_chord: int = 64, chord: float = 0.1, speed: float = 1.0
) -> SectionPanels:
    """Build and factor the steady panel system of the 2D NACA 0012 at ``alpha_deg`` (the
    mid strip of an aspect-ratio-1000 wing, ``n_chord`` cosine-spaced panels a side, as
    :func:`solver.panel.edge_velocity.naca0012_edge_velocity`)."""
    a = validate.in_range("alpha_deg", alpha_deg, -20.0, 20.0)
    r = steady_wing(1000.0, a, Resolution(n_chord, 6, 2, "cosine"), chord=chord, speed=speed)
    mesh = r.mesh
    onset = speed * np.array([np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a)), 0.0])
    span = mesh.info["span"]
    wake = steady_wake(mesh, onset, 100.0 * max(span, chord))
    kutta = r.system.kutta(r.system.wake_columns(wake), kutta_operator(mesh, None))
    nl = 2 * n_chord
    loop = np.arange(3 * nl, 4 * nl)
    pts = mesh.centroids[loop, :2]
    sl = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    return SectionPanels(chord=chord, speed=speed, alpha_deg=a, n_chord=n_chord, onset=onset,
                         result=r, kutta=kutta, loop=loop, pts=pts, sl=sl,
                         tangent=mesh.frames[loop, 0])  # fmt: skip


def _stagnation(p: SectionPanels, qs: np.ndarray) -> tuple[int, float]:
    """(k, s0): the sign change of ``qs`` nearest the leading edge, between loop panels k
    and k + 1, at loop arc ``s0`` (linear interpolation)."""
    ks = [i for i in range(qs.size - 1) if qs[i] < 0.0 <= qs[i + 1]]
    if not ks:
        raise InteractionNotConverged("no stagnation point on the section loop")
    k = min(ks, key=lambda i: abs(i - (p.n_chord - 0.5)))
    s0 = p.sl[k] + -qs[k] / (qs[k + 1] - qs[k]) * (p.sl[k + 1] - p.sl[k])
    return k, float(s0)


def split_surfaces(
    p: SectionPanels, qs: np.ndarray, x_max: float = 0.99
) -> tuple[float, list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]]:
    """Stagnation arc ``s0`` and, for the upper then the lower surface, (loop indices, x,
    s, U_e) from the stagnation point (a first station s = 0, U_e = 0) to x/c ``x_max``."""
    k, s0 = _stagnation(p, qs)
    out = []
    for idx in (np.arange(k + 1, 2 * p.n_chord), np.arange(k, -1, -1)):
        idx = idx[p.pts[idx, 0] <= x_max * p.chord]
        out.append((idx, np.r_[0.0, p.pts[idx, 0]], np.r_[0.0, np.abs(p.sl[idx] - s0)],
                    np.r_[0.0, np.abs(qs[idx])]))  # fmt: skip
    return s0, out


def _mass_defect(bl: SurfaceBL, relax_thetas: float = RELAX_THETAS) -> np.ndarray:
    """U_e delta* at the stations of ``bl``, held at its last finite value downstream of a
    separation (no blowing there). The march restarts H at 1.4 at transition with theta
    continuous, so its delta* drops by a factor ~2 there (from a bubble's frozen H ~3.5:
    ~2.5); a real layer's delta* is continuous and its H falls over tens of theta. Blowing
    the step would put a point sink at transition that itself separates the laminar layer
    ahead of it, so the step is spread: delta* + (jump) exp(-(s - s_tr) / (k theta_tr)),
    k = ``relax_thetas``."""
    d = bl.H * bl.theta
    if bl.s_transition is not None and bl.s_transition < bl.s[-1]:
        turb = np.flatnonzero(bl.regime == 1)
        if turb.size and turb[0] > 0:
            # anchored at s_tr itself, so the blowing moves continuously with transition
            i = turb[0]
            th_tr, h_lam = bl.theta[i - 1], bl.H[i - 1]  # the laminar (or bubble) side
            jump = (h_lam - H_RESTART) * th_tr
            if np.isfinite(jump) and jump > 0.0:
                ds = bl.s[turb] - bl.s_transition
                d[turb] += jump * np.exp(-ds / (relax_thetas * th_tr))
    m = bl.u_e * d
    m[0] = 0.0  # the stagnation point: U_e = 0
    bad = ~np.isfinite(m)
    if bad.any():
        first = int(np.argmax(bad))
        m[first:] = m[first - 1] if first > 0 else 0.0
    return m


def transpiration_sources(
    p: SectionPanels, s0: float, surfaces: list[tuple[np.ndarray, np.ndarray]]
) -> np.ndarray:
    """Blowing velocity d(U_e delta*)/ds per loop panel (m/s) as the flux difference of
    F = sign(sl - s0) m across each panel; ``surfaces`` holds (loop indices, m at those
    panels) for the upper and the lower surface. Panels beyond the last station carry the
    defect reached there (zero blowing); the panel holding the stagnation point gets the
    defect leaving it on both sides."""
    f = np.zeros(p.sl.size)
    for sign, (idx, m) in zip((1.0, -1.0), surfaces, strict=True):
        f[idx] = sign * m
        if idx.size:  # panels past x_max: the last value, no blowing
            rest = np.arange(idx[-1] + 1, p.sl.size) if sign > 0 else np.arange(0, idx[-1])
            f[rest] = sign * m[-1]
    nodes = np.r_[p.sl, s0]
    order = np.argsort(nodes)
    nodes, fv = nodes[order], np.r_[f, 0.0][order]
    edges = np.r_[p.sl[0] - 0.5 * (p.sl[1] - p.sl[0]), 0.5 * (p.sl[1:] + p.sl[:-1]),
                  p.sl[-1] + 0.5 * (p.sl[-1] - p.sl[-2])]  # fmt: skip
    fe = np.interp(edges, nodes, fv)
    return np.diff(fe) / np.diff(edges)


@dataclass(eq=False)
class CoupledSection:
    """A converged (or inviscid, ``iterations = 0``) section: the boundary layers ``upper``
    and ``lower`` and their station x (m) ``x_upper``, ``x_lower``; ``qs`` the signed loop
    edge speed, ``qs_inviscid`` without transpiration, ``sigma`` the blowing per loop panel;
    ``residuals`` max |delta U_e| / U_inf per sweep; ``cd`` Squire-Young (NaN when a
    surface separates), ``xtr_upper``, ``xtr_lower`` transition x/c (None if none);
    ``history`` (cd, xtr_upper) after each sweep; ``cd_wake`` (quasi-simultaneous coupling
    only, else None) the drag from the wake marched one chord (:func:`solver.panel.
    viscous_qs.wake_drag`)."""

    alpha_deg: float
    reynolds: float
    upper: SurfaceBL
    lower: SurfaceBL
    x_upper: np.ndarray
    x_lower: np.ndarray
    qs: np.ndarray
    qs_inviscid: np.ndarray
    sigma: np.ndarray
    iterations: int
    residuals: list[float]
    cd: float
    xtr_upper: float | None
    xtr_lower: float | None
    history: list[tuple[float, float | None]] = field(default_factory=list)
    cd_wake: float | None = None


class _Anderson:
    """Anderson mixing (Walker & Ni 2011, type II) of the fixed point m = G(m) with damping
    ``w`` and ``depth`` past residuals (0: plain under-relaxation m + w (G(m) - m)). The
    direct coupling's sweep map is oscillatory near a laminar separation (its gain exceeds
    one there), which plain relaxation only slowly damps; the mixed step is clipped at
    m >= 0 (a mass defect is never negative)."""

    def __init__(self, w: float, depth: int) -> None:
        self.w, self.depth, self.xs, self.fs = w, depth, [], []

    def step(self, m: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The next iterate from the current ``m`` and its image ``g`` = G(m)."""
        f = g - m
        nxt = m + self.w * f
        if self.depth and self.xs:
            dx = np.array([m - x for x in self.xs]).T
            df = np.array([f - y for y in self.fs]).T
            gamma = np.linalg.lstsq(df, f, rcond=None)[0]
            nxt = nxt - (dx + self.w * df) @ gamma
        self.xs, self.fs = ([*self.xs, m])[-self.depth :], ([*self.fs, f])[-self.depth :]
        return np.maximum(nxt, 0.0)


def _xtr(bl: SurfaceBL, x: np.ndarray, chord: float) -> float | None:
    """Transition x/c of ``bl`` (stations at ``x``) or None."""
    if bl.s_transition is None:
        return None
    return float(np.interp(bl.s_transition, bl.s, x)) / chord


def coupled_section(
    alpha_deg: float,
    reynolds: float,
    *,
    coupled: bool = True,
    coupling: str = "quasi_simultaneous",
    panels: SectionPanels | None = None,
    relaxation: float | None = None,
    tol: float = 1e-4,
    max_iter: int = 200,
    x_max: float = 0.99,
    relax_thetas: float = RELAX_THETAS,
    anderson: int = 10,
    **bl_options: object,
) -> CoupledSection:
    """Boundary layers of the 2D NACA 0012 at ``alpha_deg`` and chord Reynolds number
    ``reynolds`` on the transpiration-coupled edge velocity (``coupled=False``: the
    inviscid one: the Thwaites march of :func:`solver.viscous.boundary_layer.solve_surface`,
    once). ``coupling`` one of :data:`COUPLINGS`: ``"quasi_simultaneous"`` (default; the
    two-equation layer marched with the interaction law of :mod:`solver.panel.viscous_qs`,
    which computes separation bubbles through reattachment; its only boundary-layer option
    is ``n_crit``) or ``"direct"`` (this module's fixed point on the Thwaites/Green march,
    ``bl_options`` going to ``solve_surface``, default short bubbles
    ``on_laminar_separation="transition"``; ``anderson`` and ``relax_thetas`` apply to it
    alone). ``panels`` reuses a :func:`section_panels` system (its incidence wins);
    ``relaxation`` (0, 1] under-relaxes the mass defect between sweeps (None: 0.5
    quasi-simultaneous, 0.1 direct), ``tol`` the edge-speed change / U_inf that ends them,
    ``max_iter`` sweeps at most (else :class:`InteractionNotConverged`)."""
    if not isinstance(coupling, str) or coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling {coupling!r}; choose from {COUPLINGS}")
    qs = coupled and coupling == "quasi_simultaneous"
    if qs and set(bl_options) - {"n_crit"}:
        raise ValueError(
            f"the quasi-simultaneous coupling takes n_crit alone of the boundary-layer "
            f"options, got {sorted(bl_options)}; use coupling='direct' for the others"
        )
    re = validate.in_range("reynolds", reynolds, 1e3, 1e9)
    if relaxation is None:
        relaxation = 0.5 if qs else 0.1
    w = validate.in_range("relaxation", relaxation, 0.0, 1.0, lo_closed=False)
    tol = validate.positive("tol", tol)
    if not isinstance(max_iter, (int, np.integer)) or isinstance(max_iter, bool) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    x_max = validate.in_range("x_max", x_max, 0.5, 1.0)
    relax_thetas = validate.positive("relax_thetas", relax_thetas)
    if not isinstance(anderson, (int, np.integer)) or isinstance(anderson, bool) or anderson < 0:
        raise ValueError(
            f"anderson must be an integer >= 0 (0: plain relaxation), got {anderson!r}"
        )
    n_crit = check_n_crit(bl_options.get("n_crit", N_CRIT))
    p = panels if panels is not None else section_panels(alpha_deg)
    if qs:
        from solver.panel.viscous_qs import qs_section  # it imports this module

        return qs_section(p, re, relaxation=w, tol=tol, max_iter=int(max_iter), x_max=x_max,
                          n_crit=n_crit)  # fmt: skip
    nu = p.speed * p.chord / re
    opts = {"on_laminar_separation": "transition", **bl_options}
    qs0 = p.edge_speed()

    def march(qs: np.ndarray) -> tuple[float, list, list[SurfaceBL]]:
        s0, surf = split_surfaces(p, qs, x_max)
        return s0, surf, [solve_surface(s, u, nu, **opts) for _, _, s, u in surf]

    def result() -> CoupledSection:
        (_, xu, _, _), (_, xl, _, _) = surf
        up, lo = bls
        cd = squire_young([up, lo], p.chord, p.speed) if up.attached and lo.attached else np.nan
        return CoupledSection(alpha_deg=p.alpha_deg, reynolds=re, upper=up, lower=lo,
                              x_upper=xu, x_lower=xl, qs=qs, qs_inviscid=qs0, sigma=sigma,
                              iterations=len(residuals), residuals=residuals, cd=float(cd),
                              xtr_upper=_xtr(up, xu, p.chord), xtr_lower=_xtr(lo, xl, p.chord),
                              history=history)  # fmt: skip

    s0, surf, bls = march(qs0)
    qs, sigma, residuals, history = qs0, np.zeros_like(qs0), [], []
    if coupled:
        m = None  # mass defect per loop panel, relaxed between sweeps
        mixer = _Anderson(w, anderson)
        for _ in range(max_iter):
            new = np.zeros_like(qs0)
            for (idx, _, _, _), bl in zip(surf, bls, strict=True):
                new[idx] = _mass_defect(bl, relax_thetas)[1:]
            m = new if m is None else mixer.step(m, new)
            sigma = transpiration_sources(p, s0, [(idx, m[idx]) for idx, *_ in surf])
            q_new = p.edge_speed(sigma)
            residuals.append(float(np.max(np.abs(q_new - qs))) / p.speed)
            qs = q_new
            s0, surf, bls = march(qs)
            last = result()
            history.append((last.cd, last.xtr_upper))
            if residuals[-1] < tol:
                break
        else:
            err = InteractionNotConverged(
                f"edge speed still changes by {residuals[-1]:.2e} U_inf after {max_iter} "
                f"sweeps (tol {tol:g}); try a smaller relaxation"
            )
            err.section = last  # the last sweep, for a report of the spread
            raise err
    return result()
