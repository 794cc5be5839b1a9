"""Two-equation integral boundary layer that can pass through a separation bubble.

Momentum and kinetic-energy integral equations in (theta, delta*, U_e), plus a shear-lag
equation in C_tau^1/2 once turbulent, with the closures of Drela & Giles (1987) as XFOIL
carries them (Drela 1989): the laminar H*(H_k), Cf(H_k, Re_theta), 2 CD / H* of the
Falkner-Skan family, extended into reversed flow; the turbulent H*(H_k, Re_theta), Swafford's
Cf, the wall, outer-layer and laminar-stress dissipation, the equilibrium C_tau of the
G-beta locus, and the lag equation. Unlike Thwaites' one-equation method (:mod:`solver.
viscous.boundary_layer`), H is an unknown, so separated laminar flow (H_k > 4, Cf < 0) and a
turbulent reattachment are states the equations admit. With U_e prescribed they still meet
Goldstein's singularity at separation; :func:`march_interacting` therefore solves each
station together with an interaction law U_e = U_base + A (m - m_prev), m = U_e delta*
(Veldman 1981: a quasi-simultaneous coupling), which makes the station problem regular.

Discretisation (as XFOIL's BLDIF, incompressible, in s rather than log s): between
stations 1 and 2, ln(theta2/theta1) + (2 + H_a) ln(U2/U1) = ds Cf/(2 theta) (mid-point and
end averages); ln(H*2/H*1) + (1 - H_a) ln(U2/U1) = ds (2CD/H* - Cf/2)/theta (upwinded by the
H_k jump); 2 delta_a ln(S2/S1) = ds [K_C (S_EQ - S) + 2 delta_a (U_q - ln(U2/U1) / ds)].
Transition: the e^N envelope at H_k as XFOIL codes it (:func:`amplification_rate`), N
integrated by the trapezoidal rule; at N = n_crit the interval is split, the turbulent
part starting from the interpolated state with C_tau^1/2 = 1.8 exp(-3.3 / (H_k - 1))
C_tau,EQ^1/2 (XFOIL's). From the stagnation point to the suction peak the layer is
Thwaites' (:mod:`solver.viscous.boundary_layer`), the two-equation march starting there.

References: M. Drela & M. B. Giles, AIAA J. 25, 1347 (1987); M. Drela, XFOIL, in Low
Reynolds Number Aerodynamics, Springer Lecture Notes in Eng. 54 (1989); A. E. P. Veldman,
New, quasi-simultaneous method to calculate interacting boundary layers, AIAA J. 19, 79
(1981).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from solver.viscous.boundary_layer import _check_line, _check_nu, _thwaites
from solver.viscous.transition import check_n_crit

__all__ = [
    "IBLMarch",
    "amplification_rate",
    "cf_laminar",
    "cf_turbulent",
    "dissipation_laminar",
    "hs_laminar",
    "hs_turbulent",
    "march_interacting",
    "march_wake",
]

GACON, GBCON, GCCON, SCCON = 6.70, 0.75, 18.0, 5.6  # XFOIL's G-beta locus and lag constants
CTRCON, CTRCEX = 1.8, 3.3  # C_tau at transition relative to equilibrium
CTCON = 0.5 / (GACON**2 * GBCON)
HDMAX = 12.0  # delta <= 12 theta
HK_MIN, HK_MIN_WAKE = 1.05, 1.00005
DGR = 0.08  # the amplification onset ramp's half width in log10 Re_theta
ALD_WAKE = 0.9  # the wake's lag constant (XFOIL's DLCON)
STIFF_THETAS = 20.0  # steps longer than this many theta are weighted towards implicit


def hs_laminar(hk: float) -> float:
    """Laminar kinetic-energy shape factor H*(H_k) (Falkner-Skan fit, Drela & Giles)."""
    if hk < 4.35:
        t = hk - 4.35
        return (
            0.0111 * t * t / (hk + 1.0)
            - 0.0278 * t**3 / (hk + 1.0)
            + 1.528
            - 0.0002 * (t * hk) ** 2
        )
    return 0.015 * (hk - 4.35) ** 2 / hk + 1.528


def cf_laminar(hk: float, rt: float) -> float:
    """Laminar skin friction Cf(H_k, Re_theta); negative past H_k ~ 4 (reversed flow)."""
    if hk < 5.5:
        return (0.0727 * (5.5 - hk) ** 3 / (hk + 1.0) - 0.07) / rt
    return (0.015 * (1.0 - 1.0 / (hk - 4.5)) ** 2 - 0.07) / rt


def dissipation_laminar(hk: float, rt: float) -> float:
    """Laminar dissipation 2 CD / H* (H_k, Re_theta)."""
    if hk < 4.0:
        return (0.00205 * (4.0 - hk) ** 5.5 + 0.207) / rt
    b = hk - 4.0
    return (-0.0016 * b * b / (1.0 + 0.02 * b * b) + 0.207) / rt


def hs_turbulent(hk: float, rt: float) -> float:
    """Turbulent kinetic-energy shape factor H*(H_k, Re_theta), attached and separated
    branches (XFOIL's correlation)."""
    ho = 3.0 + 400.0 / rt if rt > 400.0 else 4.0
    rtz = max(rt, 200.0)
    if hk < ho:
        hr = (ho - hk) / (ho - 1.0)
        return (2.0 - 1.5 - 4.0 / rtz) * hr * hr * 1.5 / (hk + 0.5) + 1.5 + 4.0 / rtz
    grt = math.log(rtz)
    d = hk - ho
    return d * d * (0.007 * grt / (d + 4.0 / grt) ** 2 + 0.015 / hk) + 1.5 + 4.0 / rtz


def cf_turbulent(hk: float, rt: float) -> float:
    """Turbulent skin friction (Swafford's fit as in XFOIL), never below the laminar value."""
    grt = max(math.log(rt), 3.0)
    cf0 = 0.3 * math.exp(max(-1.33 * hk, -20.0)) * (grt / 2.3026) ** (-1.74 - 0.31 * hk)
    return max(cf0 + 1.1e-4 * (math.tanh(4.0 - hk / 0.875) - 1.0), cf_laminar(hk, rt))


def amplification_rate(hk: float, th: float, rt: float) -> float:
    """dN/ds (1/m) of the e^N envelope as XFOIL codes it (Drela & Giles' fits in the form
    of XFOIL's default amplification routine: onset log10 Re_theta0 = 2.492 (H_k - 1)^-0.43
    + 0.7 (tanh(14 / (H_k - 1) - 9.24) + 1), switched on by a cubic ramp over +-0.08 in
    log10 Re_theta; dN/dRe_theta = 0.028 (H_k - 1) - 0.0345 exp(-(3.87 / (H_k - 1) -
    2.52)^2); theta dRe_theta/ds = -0.05 + 2.7 h - 5.5 h^2 + 3 h^3, h = 1 / (H_k - 1)). In
    a bubble (H_k 5-8) it grows 15-30 % slower than the paper's (m + 1) l / 2 form of
    :func:`solver.viscous.transition.envelope_rate`."""
    if th <= 0.0 or rt <= 0.0:
        return 0.0
    hmi = 1.0 / (hk - 1.0)
    grc = 2.492 * hmi**0.43 + 0.7 * (math.tanh(14.0 * hmi - 9.24) + 1.0)
    gr = math.log10(rt)
    if gr < grc - DGR:
        return 0.0
    rn = (gr - (grc - DGR)) / (2.0 * DGR)
    rfac = 1.0 if rn >= 1.0 else 3.0 * rn * rn - 2.0 * rn**3
    dadr = 0.028 * (hk - 1.0) - 0.0345 * math.exp(-((3.87 * hmi - 2.52) ** 2))
    af = -0.05 + 2.7 * hmi - 5.5 * hmi**2 + 3.0 * hmi**3
    return af * dadr / th * rfac


def _secondary(
    th: float, ds: float, u: float, st: float, turb: bool, nu: float, wake: bool = False
) -> tuple:
    """(H, H_k, H*, Cf, 2CD/H*, S_EQ, delta, Re_theta, U_s) at one station (the last four
    zero when laminar); ``wake``: the turbulent wake's closure (no wall, both halves)."""
    h = ds / th
    hk = max(h, HK_MIN_WAKE if wake else HK_MIN)
    rt = max(u * th / nu, 1.0)
    if wake:
        hs = hs_turbulent(hk, rt)
        us = min(0.5 * hs * (1.0 - (hk - 1.0) / (GBCON * h)), 0.99995)
        hkc = hk - 1.0
        sq = math.sqrt(CTCON * hs * (hk - 1.0) * hkc * hkc / ((1.0 - us) * h * hk * hk))
        di = st * st * (0.995 - us) * 2.0 / hs + 0.15 * (0.995 - us) ** 2 / rt * 2.0 / hs
        de = min((3.15 + 1.72 / (hk - 1.0)) * th + ds, HDMAX * th)
        return h, hk, hs, 0.0, 2.0 * di, sq, de, rt, us
    if not turb:
        di = dissipation_laminar(hk, rt)
        return h, hk, hs_laminar(hk), cf_laminar(hk, rt), di, 0.0, 0.0, rt, 0.0
    hs = hs_turbulent(hk, rt)
    cf = cf_turbulent(hk, rt)
    us = 0.5 * hs * (1.0 - (hk - 1.0) / (GBCON * h))
    if us > 0.95:
        us = 0.98
    hkc = max(hk - 1.0 - GCCON / rt, 0.01)
    sq = math.sqrt(CTCON * hs * (hk - 1.0) * hkc * hkc / ((1.0 - us) * h * hk * hk))
    # wall term (damped at very low H_k), outer layer, laminar stress; never below laminar
    hmin = 1.0 + 2.1 / math.log(rt) if rt > 1.0 + 1e-9 else 1.0 + 2.1 / 1e-9
    dfac = 0.5 + 0.5 * math.tanh((hk - 1.0) / (hmin - 1.0))
    di = cf * us / hs * dfac
    di += st * st * (0.995 - us) * 2.0 / hs
    di += 0.15 * (0.995 - us) ** 2 / rt * 2.0 / hs
    di = max(di, dissipation_laminar(hk, rt))
    de = min((3.15 + 1.72 / (hk - 1.0)) * th + ds, HDMAX * th)
    return h, hk, hs, cf, di, sq, de, rt, us


def _residual(
    z: np.ndarray, one: tuple, law: tuple, dx: float, turb: bool, nu: float, wake: bool = False
) -> np.ndarray:
    """Residuals of the station equations for the station-2 unknowns ``z`` = (theta,
    delta*, U[, S]) given the station-1 state ``one`` = (theta, delta*, U, S) and the
    interaction law ``law`` = (c, a, m_prev): U = c + a (U delta* - m_prev)."""
    th1, d1, u1, s1 = one
    th2, d2, u2 = z[0], z[1], z[2]
    s2 = z[3] if turb else 0.0
    v1 = _secondary(th1, d1, u1, s1, turb, nu, wake)
    v2 = _secondary(th2, d2, u2, s2, turb, nu, wake)
    h1, hk1, hs1, cf1, di1 = v1[:5]
    h2, hk2, hs2, cf2, di2 = v2[:5]
    ha = 0.5 * (h1 + h2)
    ulog = math.log(u2 / u1)
    tha = 0.5 * (th1 + th2)
    rta = 0.5 * (v1[7] + v2[7])
    hka = 0.5 * (hk1 + hk2)
    if wake:
        cfm = 0.0
    else:
        cfm = cf_turbulent(hka, rta) if turb else cf_laminar(hka, rta)
    cfx = 0.5 * cfm / tha + 0.25 * (cf1 / th1 + cf2 / th2)
    r_mom = math.log(th2 / th1) + (2.0 + ha) * ulog - 0.5 * dx * cfx
    hl = math.log(hk2 / hk1)
    upw = 1.0 - 0.5 * math.exp(-min(hl * hl, 15.0) * 5.0 / (hk2 * hk2))
    # a step of many theta (the stagnation region on panel-centroid stations) makes the
    # shape equation stiff: lean towards the implicit end there (no odd-even H oscillation)
    upw = max(upw, 1.0 - 0.5 * min(1.0, STIFF_THETAS * tha / dx))
    src = (1.0 - upw) * (0.5 * cf1 - di1) / th1 + upw * (0.5 * cf2 - di2) / th2
    r_en = math.log(hs2 / hs1) + (1.0 - ha) * ulog + dx * src
    c, a, mp = law
    r_int = u2 - c - a * (u2 * d2 - mp)
    if not turb:
        return np.array([r_mom, r_en, r_int])
    sq1, de1, us1 = v1[5], v1[6], v1[8]
    sq2, de2, us2 = v2[5], v2[6], v2[8]
    sa = (1.0 - upw) * s1 + upw * s2
    cqa = (1.0 - upw) * sq1 + upw * sq2
    dea, da = 0.5 * (de1 + de2), 0.5 * (d1 + d2)
    ald = ALD_WAKE if wake else 1.0
    hkc = hka - 1.0 if wake else max(hka - 1.0 - GCCON / rta, 0.01)
    hr = hkc / (GACON * ald * hka)
    uq = (0.5 * 0.5 * (cf1 + cf2) - hr * hr) / (GBCON * da)
    scc = SCCON * 1.333 / (1.0 + 0.5 * (us1 + us2))
    r_lag = (
        scc * (cqa - sa * ald) * dx - 2.0 * dea * math.log(s2 / s1) + 2.0 * dea * (uq * dx - ulog)
    )
    return np.array([r_mom, r_en, r_int, r_lag])


def _newton(z0: np.ndarray, one: tuple, law: tuple, dx: float, turb: bool, nu: float,
            wake: bool = False) -> tuple[np.ndarray, bool]:  # fmt: skip
    """Solve the station equations by Newton's method (finite-difference Jacobian, steps
    limited to 50 % of theta and delta*, 30 % of U, H_k kept >= 1.05)."""
    z = z0.copy()
    n = z.size
    scale = np.array([1.0, 1.0, 1.0, 1.0][:n])
    for _ in range(40):
        r = _residual(z, one, law, dx, turb, nu, wake)
        jac = np.empty((n, n))
        for k in range(n):
            h = 1e-7 * abs(z[k]) + 1e-14
            zp = z.copy()
            zp[k] += h
            jac[:, k] = (_residual(zp, one, law, dx, turb, nu, wake) - r) / h
        try:
            dz = -np.linalg.solve(jac, r)
        except np.linalg.LinAlgError:
            return z, False
        rel = np.abs(dz / z)
        lim = np.array([0.5, 0.5, 0.3, 0.5][:n])
        f = min(1.0, float(np.min(lim / np.maximum(rel, 1e-300))))
        z = z + f * dz
        hmin = HK_MIN_WAKE if wake else HK_MIN
        if z[1] < hmin * z[0]:
            z[1] = hmin * z[0]
        if float(np.max(rel * scale)) < 1e-9:
            return z, True
    return z, float(np.max(np.abs(r))) < 1e-6


@dataclass(eq=False)
class IBLMarch:
    """One surface's march: at the stations ``s`` (m), ``theta``, ``delta_star`` (m),
    ``u_e`` (m/s, the interacted edge speed), ``H``, ``Cf``, ``ctau_sqrt`` (0 laminar),
    ``n`` (amplification), ``turbulent`` (bool per station), ``s_transition`` (None if
    laminar to the end), ``unconverged`` (stations whose Newton solve did not converge)."""

    s: np.ndarray
    theta: np.ndarray
    delta_star: np.ndarray
    u_e: np.ndarray
    H: np.ndarray
    Cf: np.ndarray
    ctau_sqrt: np.ndarray
    n: np.ndarray
    turbulent: np.ndarray
    s_transition: float | None
    unconverged: list[int]

    @property
    def mass_defect(self) -> np.ndarray:
        """U_e delta* at the stations (m^2/s)."""
        return self.u_e * self.delta_star


def march_interacting(
    s: np.ndarray,
    u_base: np.ndarray,
    a: np.ndarray,
    m_prev: np.ndarray,
    nu: float,
    n_crit: float = 9.0,
    s_trip: float | None = None,
) -> IBLMarch:
    """March one surface from the stagnation point (``s[0] = 0``, U = 0) with the
    interaction law U_i = u_base_i + sum_{j <= i} a_ij (m_j - m_prev_j) (``a`` the
    surface's block of dU_e/dm, ``m_prev`` the mass defect u_base was computed with):
    the upstream stations of the same sweep enter with their new values, the station
    itself implicitly (quasi-simultaneous). Transition by e^N at ``n_crit`` or at the trip
    ``s_trip`` (m), whichever first. Bad input (``s``, ``u_base`` as for :func:`solver.
    viscous.boundary_layer.solve_surface`, ``a`` not (n, n), ``m_prev`` not (n,) or not
    finite, ``nu`` or ``n_crit`` not finite and > 0, ``s_trip`` not finite): ValueError."""
    s, u_base = _check_line(s, u_base)
    nu = _check_nu(nu)
    n_crit = check_n_crit(n_crit)
    n = s.size
    a = np.asarray(a, dtype=float)
    m_prev = np.asarray(m_prev, dtype=float)
    if a.shape != (n, n) or m_prev.shape != (n,):
        raise ValueError(f"a must be ({n}, {n}) and m_prev ({n},), got {a.shape}, {m_prev.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(m_prev))):
        raise ValueError("a and m_prev must be finite")
    if s_trip is not None and not np.isfinite(s_trip):
        raise ValueError(f"s_trip must be a finite location or None, got {s_trip!r}")
    th, ds, ue, st = (np.zeros(n) for _ in range(4))
    nn, cf, hh = np.zeros(n), np.zeros(n), np.full(n, np.nan)
    turb = np.zeros(n, dtype=bool)
    bad: list[int] = []
    # up to the suction peak (a favourable gradient, where Thwaites' one-equation method is
    # accurate and the stagnation region's few stations span a tenfold rise of U_e) the
    # layer is Thwaites' on U_base (White's fit), without interaction; N by the envelope
    peak = 2
    while peak + 1 < n and u_base[peak + 1] > u_base[peak]:
        peak += 1
    lam = _thwaites(s, u_base, PchipInterpolator(s, u_base), nu, "white")
    th[: peak + 1] = lam["theta"][: peak + 1]
    ds[: peak + 1] = (lam["H"] * lam["theta"])[: peak + 1]
    ue[: peak + 1] = u_base[: peak + 1]
    for i in range(1, peak + 1):
        rates = [amplification_rate(lam["H"][k], lam["theta"][k], u_base[k] * lam["theta"][k] / nu)
                 for k in (i - 1, i)]  # fmt: skip
        nn[i] = nn[i - 1] + 0.5 * (rates[0] + rates[1]) * (s[i] - s[i - 1])
    dm = np.zeros(n)
    dm[1 : peak + 1] = ue[1 : peak + 1] * ds[1 : peak + 1] - m_prev[1 : peak + 1]
    s_tr = None
    trip = np.inf if s_trip is None else float(s_trip)

    def solve(i: int, one: tuple, x1: float, is_turb: bool, guess: np.ndarray) -> np.ndarray:
        c = u_base[i] + float(a[i, :i] @ dm[:i])
        law = (c, float(a[i, i]), float(m_prev[i]))
        z, ok = _newton(guess, one, law, s[i] - x1, is_turb, nu)
        if not ok:
            bad.append(i)
        return z

    for i in range(peak + 1, n):
        one = (th[i - 1], ds[i - 1], ue[i - 1], st[i - 1])
        if not turb[i - 1]:
            z = solve(i, one, s[i - 1], False, np.array([th[i - 1], ds[i - 1], ue[i - 1]]))
            r1 = amplification_rate(
                max(ds[i - 1] / th[i - 1], HK_MIN), th[i - 1], ue[i - 1] * th[i - 1] / nu
            )
            r2 = amplification_rate(max(z[1] / z[0], HK_MIN), z[0], z[2] * z[0] / nu)
            n2 = nn[i - 1] + 0.5 * (r1 + r2) * (s[i] - s[i - 1])
            if n2 >= n_crit or s[i] >= trip:
                f = (n_crit - nn[i - 1]) / (n2 - nn[i - 1]) if n2 >= n_crit else 1.0
                if s[i] >= trip:
                    f = min(f, (trip - s[i - 1]) / (s[i] - s[i - 1]))
                f = min(max(f, 0.0), 1.0)
                s_tr = s[i - 1] + f * (s[i] - s[i - 1])
                zt = np.array(one[:3]) + f * (z - np.array(one[:3]))
                v = _secondary(zt[0], zt[1], zt[2], 0.0, True, nu)
                s0 = CTRCON * math.exp(-CTRCEX / max(v[1] - 1.0, 1e-3)) * v[5]
                onet = (zt[0], zt[1], zt[2], max(s0, 1e-5))
                if s[i] - s_tr > 1e-9 * s[i]:
                    z = solve(i, onet, s_tr, True, np.r_[z, onet[3]])
                else:
                    z = np.r_[zt, onet[3]]
                turb[i], nn[i] = True, n_crit
                st[i] = z[3]
            else:
                nn[i] = n2
        else:
            z = solve(i, one, s[i - 1], True, np.array([*one]))
            turb[i], nn[i], st[i] = True, n_crit, z[3]
        th[i], ds[i], ue[i] = z[0], z[1], z[2]
        dm[i] = ue[i] * ds[i] - m_prev[i]
    for i in range(1, n):
        v = _secondary(th[i], ds[i], ue[i], st[i], bool(turb[i]), nu)
        hh[i], cf[i] = v[0], v[3]
    return IBLMarch(s=s, theta=th, delta_star=ds, u_e=ue, H=hh, Cf=cf, ctau_sqrt=st, n=nn,
                    turbulent=turb, s_transition=s_tr, unconverged=bad)  # fmt: skip


def march_wake(
    s: np.ndarray, u: np.ndarray, theta0: float, dstar0: float, ctau_sqrt0: float, nu: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The turbulent wake from the trailing-edge state (``theta0``, ``dstar0``: both
    surfaces' sums; ``ctau_sqrt0``) at ``s[0]`` along the stations ``s`` (m) on the
    prescribed centre-line speed ``u`` (m/s), XFOIL's wake closure (no wall shear, the
    outer-layer dissipation of both halves, lag constant 0.9): theta, delta*, C_tau^1/2,
    and whether the march stayed regular (every station solved, H never 50 % above its
    start: a wake whose H grows on the prescribed speed has met the singularity a direct
    march cannot pass, as behind a bubble that closes at the trailing edge)."""
    n = s.size
    ok = True
    th, ds, st = np.zeros(n), np.zeros(n), np.zeros(n)
    th[0], ds[0], st[0] = theta0, dstar0, max(ctau_sqrt0, 1e-4)
    for i in range(1, n):
        one = (th[i - 1], ds[i - 1], u[i - 1], st[i - 1])
        law = (float(u[i]), 0.0, 0.0)  # no interaction: the speed is prescribed
        z, conv = _newton(np.array([th[i - 1], ds[i - 1], u[i], st[i - 1]]), one, law,
                          s[i] - s[i - 1], True, nu, wake=True)  # fmt: skip
        th[i], ds[i], st[i] = z[0], z[1], z[3]
        ok = ok and conv and ds[i] / th[i] < 1.5 * dstar0 / theta0
    return th, ds, st, ok
