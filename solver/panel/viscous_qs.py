"""Quasi-simultaneous viscous-inviscid coupling for the steady 2D section check.

The direct iteration of :mod:`solver.panel.viscous_interaction` hands the boundary layer a
prescribed edge speed; at a laminar separation that problem is singular (Goldstein) and a
long bubble has no solution. Here the boundary layer (:func:`solver.viscous.two_equation.
march_interacting`: momentum, kinetic energy and shear lag, closures of Drela & Giles) is
marched with an interaction law (Veldman 1981): at each station the edge speed responds to
the station's own mass defect m = U_e delta* through the panel method's transpiration
influence, U_e,i = U_base,i + sum_{j <= i} A_ij (m_j - m_prev,j), where A = dU_e/dm is the
exact linear response of the panel solution (the blowing d(U_e delta*)/ds of :func:`solver.
panel.viscous_interaction.transpiration_sources` on every strip) and U_base the edge speed
of the previous sweep's m. Upstream stations of the same surface enter with their new
values, the station itself implicitly; the rest of A (downstream, the other surface) is
iterated: after each sweep m is under-relaxed and the edge speed recomputed from the full
panel solution, until it changes by less than ``tol`` U_inf.

Drag by Squire-Young at the last station (x/c ``x_max``), as the direct coupling, also
where a layer is still separated there (flag ``separated_at_trailing_edge``: the formula
is then an extrapolation, read it with the flags). What is
simplified: no wake layer and no wake sources (the trailing-edge defect's far-field
displacement only); the stations end at x/c ``x_max``; transition by the e^N envelope at
H_k with a split interval (XFOIL solves the split interval simultaneously).

Reference: A. E. P. Veldman, AIAA J. 19, 79 (1981); M. Drela & M. B. Giles, AIAA J. 25,
1347 (1987).
"""

from __future__ import annotations

import numpy as np

from solver.panel.steady import steady_wake
from solver.panel.velocity import body_velocity, ring_velocity
from solver.panel.viscous_interaction import (
    CoupledSection,
    InteractionNotConverged,
    SectionPanels,
    split_surfaces,
    transpiration_sources,
)
from solver.viscous.boundary_layer import LAMINAR, TURBULENT, SurfaceBL, squire_young
from solver.viscous.two_equation import IBLMarch, march_interacting, march_wake

__all__ = ["influence", "qs_section"]


def influence(p: SectionPanels) -> np.ndarray:
    """dq/dsigma (loop panels x loop panels): the signed loop edge speed's response to a
    unit transpiration source on one loop panel (every strip), cached on ``p``."""
    b = p.extra.get("dq_dsigma")
    if b is None:
        q0 = p.edge_speed()
        nl = q0.size
        b = np.empty((nl, nl))
        e = np.zeros(nl)
        for k in range(nl):
            e[k] = 1.0
            b[:, k] = p.edge_speed(e) - q0
            e[k] = 0.0
        p.extra["dq_dsigma"] = b
    return b


def _source_matrix(p: SectionPanels, s0: float, surf: list) -> np.ndarray:
    """dsigma/dm (loop panels x stations of both surfaces past the stagnation point): the
    transpiration sources are linear in the mass defect."""
    sizes = [idx.size for idx, *_ in surf]
    cols = []
    for k, n in enumerate(sizes):
        for j in range(n):
            ms = [np.zeros(sizes[0]), np.zeros(sizes[1])]
            ms[k][j] = 1.0
            cols.append(transpiration_sources(p, s0, [(surf[i][0], ms[i]) for i in (0, 1)]))
    return np.array(cols).T


def wake_drag(p: SectionPanels, sigma: np.ndarray, marches: list[IBLMarch], nu: float,
              length: float = 1.0, n: int = 40) -> float | None:  # fmt: skip
    """Profile drag from the wake: the two surfaces' last states merged at the trailing edge
    (theta and delta* summed, C_tau theta-weighted) and marched by :func:`solver.viscous.
    two_equation.march_wake` ``length`` chords down the wake centre line on the panel
    solution's speed there (with the blowing ``sigma`` per loop panel; the wake carries no
    sources), then Squire-Young at its end, where H is near 1 and U_e near U_inf."""
    r = p.result
    mesh = r.mesh
    sig = r.sigma.copy()
    nl = p.loop.size
    for j in range(p.n_span):
        sig[j * nl : (j + 1) * nl] += sigma
    mu = r.system.solve(-r.system.smat @ sig, p.kutta)
    quads = p.extra.get("wake_quads")
    if quads is None:
        span = mesh.info["span"]
        quads = p.extra["wake_quads"] = steady_wake(mesh, p.onset, 100.0 * max(span, p.chord))
    d = p.onset / np.linalg.norm(p.onset)
    te = np.array([p.chord, 0.0, float(mesh.centroids[p.loop, 2].mean())])
    xw = p.chord * np.geomspace(0.01, length, n)
    pts = te[None, :] + xw[:, None] * d[None, :]
    v = p.onset + body_velocity(pts, r.system.panels, sig, mu)
    v = v + ring_velocity(pts, quads, p.kutta.et @ mu)
    uw = v @ d
    th = [m.theta[-1] for m in marches]
    th0 = th[0] + th[1]
    ds0 = marches[0].delta_star[-1] + marches[1].delta_star[-1]
    ct0 = (th[0] * marches[0].ctau_sqrt[-1] ** 2 + th[1] * marches[1].ctau_sqrt[-1] ** 2) / th0
    u0 = 0.5 * (marches[0].u_e[-1] + marches[1].u_e[-1])
    tw, dw, _, ok = march_wake(np.r_[0.0, xw], np.r_[u0, uw], th0, ds0, np.sqrt(ct0), nu)
    if not ok:
        return None
    h_end = dw[-1] / tw[-1]
    return float(2.0 * tw[-1] / p.chord * (uw[-1] / p.speed) ** (0.5 * (h_end + 5.0)))


def _surface_bl(r: IBLMarch, nu: float) -> tuple[SurfaceBL, list[str]]:
    """The march as a :class:`SurfaceBL` (separated stretches computed, not cut) and flags."""
    flags = []
    neg = np.flatnonzero(r.Cf[1:] < 0.0) + 1
    s_lsep = None
    if neg.size:
        s_lsep = float(r.s[neg[0]])
        flags.append("laminar_separation" if not r.turbulent[neg[0]] else "turbulent_separation")
        if r.Cf[-1] < 0.0:
            flags.append("separated_at_trailing_edge")
        else:
            flags.append("reattached")
    if r.s_transition is not None:
        flags.append("e_n_transition")
        if s_lsep is not None and s_lsep <= r.s_transition and "laminar_separation" in flags:
            flags.append("transition_in_bubble")
    if r.unconverged:
        flags.append("station_not_converged")
    regime = np.where(r.turbulent, TURBULENT, LAMINAR).astype(np.int8)
    bl = SurfaceBL(s=r.s, u_e=r.u_e, theta=r.theta, H=r.H, Cf=r.Cf, regime=regime, nu=nu,
                   s_transition=r.s_transition, s_separation=None, separation=None,
                   s_laminar_separation=s_lsep, flags=tuple(flags))  # fmt: skip
    return bl, flags


def qs_section(
    p: SectionPanels,
    reynolds: float,
    *,
    relaxation: float = 0.5,
    tol: float = 1e-4,
    max_iter: int = 200,
    x_max: float = 0.99,
    n_crit: float = 9.0,
    interaction: bool = True,
) -> CoupledSection:
    """The quasi-simultaneous coupled section (module docstring) of the panels ``p`` at
    chord Reynolds number ``reynolds`` (validated by the caller); ``relaxation`` of the
    mass defect between sweeps, ``tol`` the edge-speed change / U_inf that ends them, else
    :class:`InteractionNotConverged` after ``max_iter`` sweeps. ``interaction=False`` marches
    the same layer on the prescribed U_base (A = 0: the direct iteration with this march,
    which has the same fixed point where it converges; it needs a smaller relaxation and
    fails at a laminar separation)."""
    nu = p.speed * p.chord / reynolds
    b = influence(p)
    q0 = p.edge_speed()
    q = q0
    m_loop = np.zeros(q0.size)
    residuals: list[float] = []
    history: list[tuple[float, float | None]] = []
    last = None
    for _ in range(max_iter):
        s0, surf = split_surfaces(p, q, x_max)
        d = _source_matrix(p, s0, surf)
        rows = np.concatenate([idx for idx, *_ in surf])
        sgn = np.concatenate([np.full(surf[0][0].size, 1.0), np.full(surf[1][0].size, -1.0)])
        a_full = sgn[:, None] * (b @ d)[rows, :]
        marches, bls, m_new = [], [], []
        off = 0
        for idx, _x, s, u in surf:
            n = idx.size
            blk = np.zeros((n + 1, n + 1))
            if interaction:
                blk[1:, 1:] = a_full[off : off + n, off : off + n]
            mp = np.r_[0.0, m_loop[idx]]
            r = march_interacting(s, u, blk, mp, nu, n_crit)
            marches.append(r)
            m_new.append(r.mass_defect[1:])
            off += n
        for (idx, *_), mn in zip(surf, m_new, strict=True):
            m_loop[idx] = np.maximum(m_loop[idx] + relaxation * (mn - m_loop[idx]), 0.0)
        sigma = transpiration_sources(p, s0, [(idx, m_loop[idx]) for idx, *_ in surf])
        q_new = q0 + b @ sigma
        residuals.append(float(np.max(np.abs(q_new - q))) / p.speed)
        q = q_new
        bls = [_surface_bl(r, nu)[0] for r in marches]
        (_, xu, _, _), (_, xl, _, _) = surf
        cd = squire_young(bls, p.chord, p.speed)
        xtr = [None if bl.s_transition is None else
               float(np.interp(bl.s_transition, bl.s, x)) / p.chord
               for bl, x in zip(bls, (xu, xl), strict=True)]  # fmt: skip
        last = CoupledSection(alpha_deg=p.alpha_deg, reynolds=reynolds, upper=bls[0],
                              lower=bls[1], x_upper=xu, x_lower=xl, qs=q, qs_inviscid=q0,
                              sigma=sigma, iterations=len(residuals), residuals=residuals,
                              cd=float(cd), xtr_upper=xtr[0], xtr_lower=xtr[1],
                              history=history)  # fmt: skip
        history.append((last.cd, last.xtr_upper))
        if residuals[-1] < tol:
            last.cd_wake = wake_drag(p, sigma, marches, nu)
            return last
    err = InteractionNotConverged(
        f"edge speed still changes by {residuals[-1]:.2e} U_inf after {max_iter} sweeps "
        f"(tol {tol:g}); try a smaller relaxation"
    )
    err.section = last
    raise err
