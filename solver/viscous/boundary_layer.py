"""Integral boundary layer along one surface line, driven by an edge velocity U_e(s).

Arc length ``s`` runs from the stagnation point (or a sharp leading edge) downstream; U_e is
the inviscid tangential speed there (m/s, >= 0). Laminar: Thwaites' method (White's fit of
l and H by default: Cf sqrt(Re_x) 0.9 % above Blasius); transition: the e^N envelope method
(:mod:`solver.viscous.transition`, N = 9 by default), Michel's criterion, or a forced trip;
turbulent: Green's lag-entrainment method (:mod:`solver.viscous.lag_entrainment`, default)
or Head's entrainment method with Ludwieg-Tillmann skin friction, integrated by
``scipy.integrate.solve_ivp``. Separation (laminar ``lambda <= -0.09`` or turbulent ``H >=
2.4``) ends the calculation: downstream of it ``Cf = 0`` and ``theta``, ``H`` are NaN, never
a silently continued solution; a laminar separation may instead open a short bubble
(:func:`solve_surface`). :func:`squire_young` turns the trailing-edge state of both surfaces
of a 2D section into a profile drag, :func:`friction_force` integrates the wall shear along
``s``. Turbulent separation: Cebeci & Bradshaw (1977) place it, for Head's method, at H =
1.8 to 2.4; the default is the upper end (``h_separation``, for both closures). At
transition theta is continuous and H restarts at 1.4 (Michel transitions ahead of e^9).

References: Thwaites, Aeronaut. Q. 1, 245 (1949); Cebeci & Bradshaw, *Momentum Transfer in
Boundary Layers* (1977); White, *Viscous Fluid Flow* (3rd ed. 2006); Michel, ONERA Rep.
1/1578A (1951); Head, ARC R&M 3152 (1958); Ludwieg & Tillmann, Ing.-Arch. 17 (1949), NACA
TM 1285; Squire & Young, ARC R&M 1838 (1938); Moran, *An Introduction to Theoretical and
Computational Aerodynamics* (1984), ch. 7; Horton, ARC CP 1073 (1968) for the bubble length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import PchipInterpolator

from solver.nondim import NU_WATER
from solver.viscous import transition as tr
from solver.viscous.lag_entrainment import check_closure, green_march

__all__ = [
    "LAMBDA_SEPARATION",
    "SurfaceBL",
    "entrainment",
    "friction_force",
    "head_h1",
    "head_h_of_h1",
    "ludwieg_tillmann",
    "michel_re_theta",
    "solve_surface",
    "squire_young",
    "thwaites_correlations",
    "wall_shear",
]

LAMBDA_SEPARATION = -0.09  # Thwaites' laminar separation, l(lambda) = 0
H_TRANSITION = 1.4  # turbulent H restarted at transition: the usual choice (e.g. Moran 1984)
H_SEPARATION = 2.4  # turbulent separation: upper end of the H = 1.8..2.4 of Cebeci & Bradshaw

LAMINAR, TURBULENT, SEPARATED = 0, 1, 2
CORRELATIONS, LAMINAR_SEPARATION = ("cebeci_bradshaw", "white"), ("stop", "transition")
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)


@dataclass(eq=False)
class SurfaceBL:
    """Boundary layer on one surface line (arrays at the input stations ``s``).

    ``theta`` momentum thickness (m), ``H`` shape factor, ``Cf`` local skin friction
    tau_w / (1/2 rho U_e^2), ``regime`` per station (0 laminar, 1 turbulent, 2 separated:
    there ``Cf = 0`` and ``theta``, ``H`` are NaN). ``s_transition``, ``s_separation``
    (where friction stops, laminar or turbulent, ``separation`` says which) and
    ``s_laminar_separation`` (also set when a laminar separation was bridged by forced
    transition) are None when absent. ``flags`` lists what happened in words. Where
    ``U_e = 0`` (the stagnation point) ``Cf`` is stored as 0: tau_w is zero there.
    """

    s: np.ndarray
    u_e: np.ndarray
    theta: np.ndarray
    H: np.ndarray
    Cf: np.ndarray
    regime: np.ndarray
    nu: float
    s_transition: float | None
    s_separation: float | None
    separation: str | None
    s_laminar_separation: float | None
    flags: tuple[str, ...]

    @property
    def attached(self) -> bool:
        """True when the layer reaches the last station without separating."""
        return self.s_separation is None

    @property
    def delta_star(self) -> np.ndarray:
        """Displacement thickness H theta (m), NaN downstream of separation."""
        return self.H * self.theta


# ---------------------------------------------------------------------------- checks


def _check_nu(nu: float) -> float:
    """Kinematic viscosity as a float: finite and > 0, else ValueError."""
    try:
        v = float(nu)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"viscosity nu must be a number, got {nu!r}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"viscosity nu must be finite and > 0, got {nu!r}")
    return v


def _check_line(s: np.ndarray, u_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validated float copies of ``s`` and ``u_e``: 1D, same length >= 3, finite, s strictly
    increasing from s[0] >= 0, U_e >= 0 and > 0 past the first station, else ValueError."""
    s = np.asarray(s, dtype=float)
    u = np.asarray(u_e, dtype=float)
    if s.ndim != 1 or u.shape != s.shape:
        raise ValueError(f"s and u_e must be 1D arrays of one length, got {s.shape}, {u.shape}")
    if s.size < 3:
        raise ValueError(f"need at least 3 stations, got {s.size}")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(u))):
        raise ValueError("s and u_e must be finite (no NaN or inf)")
    if np.any(np.diff(s) <= 0.0) or s[0] < 0.0:
        raise ValueError("s must start at >= 0 and increase strictly")
    if u[0] < 0.0 or np.any(u[1:] <= 0.0):
        raise ValueError("u_e must be >= 0 at the first station and > 0 downstream")
    return s, u


# ------------------------------------------------------------------- correlations


def thwaites_correlations(
    lam: np.ndarray, correlation: str = "white"
) -> tuple[np.ndarray, np.ndarray]:
    """Thwaites' shear function l(lambda) and shape factor H(lambda).

    ``"cebeci_bradshaw"``: the fits of Thwaites' table by Cebeci & Bradshaw (1977), also
    in Moran (1984): for 0 <= lambda <= 0.1, l = 0.22 + 1.57 lambda - 1.8 lambda^2 and
    H = 2.61 - 3.75 lambda + 5.24 lambda^2; for -0.1 <= lambda < 0, l = 0.22 + 1.402
    lambda + 0.018 lambda / (lambda + 0.107) and H = 2.088 + 0.0731 / (lambda + 0.14).
    ``"white"``: White (2006, sec. 4-6), l = (lambda + 0.09)^0.62 and H = 2 + 4.14 z -
    83.5 z^2 + 854 z^3 - 3337 z^4 + 4576 z^5 with z = 0.25 - lambda. lambda is clipped to
    the fitted range [-0.09, 0.1] (Cebeci-Bradshaw) or [-0.09, 0.25] (White).
    """
    lam = np.asarray(lam, dtype=float)
    if correlation == "cebeci_bradshaw":
        x = np.clip(lam, LAMBDA_SEPARATION, 0.1)
        pos = x >= 0.0
        l_pos = 0.22 + 1.57 * x - 1.8 * x**2
        h_pos = 2.61 - 3.75 * x + 5.24 * x**2
        l_neg = 0.22 + 1.402 * x + 0.018 * x / (x + 0.107)
        h_neg = 2.088 + 0.0731 / (x + 0.14)
        return np.where(pos, l_pos, l_neg), np.where(pos, h_pos, h_neg)
    if correlation == "white":
        x = np.clip(lam, LAMBDA_SEPARATION, 0.25)
        z = 0.25 - x
        h = 2.0 + 4.14 * z - 83.5 * z**2 + 854.0 * z**3 - 3337.0 * z**4 + 4576.0 * z**5
        return (x - LAMBDA_SEPARATION) ** 0.62, h
    raise ValueError(f"unknown Thwaites correlation {correlation!r}; choose from {CORRELATIONS}")


def michel_re_theta(re_x: np.ndarray) -> np.ndarray:
    """Michel's (1951) transition momentum-thickness Reynolds number.

    Transition where ``Re_theta >= 1.174 (1 + 22400 / Re_x) Re_x^0.46`` (the form quoted by
    Cebeci & Bradshaw 1977), Re_x = U_e s / nu with s from the stagnation point; fitted to
    airfoil data for 1e5 < Re_x < 4e7 (outside that range it extrapolates).
    """
    re_x = np.maximum(np.asarray(re_x, dtype=float), 1e-300)
    return 1.174 * (1.0 + 22400.0 / re_x) * re_x**0.46


def head_h1(h: np.ndarray) -> np.ndarray:
    """Head's mass-flow shape factor H1 = (delta - delta*) / theta as a function of H.

    Fits of Head's (1958) curve from Cebeci & Bradshaw (1977): H1 = 0.8234 (H - 1.1)^-1.287
    + 3.3 for H <= 1.6, H1 = 1.5501 (H - 0.6778)^-3.064 + 3.3 for H > 1.6.
    """
    h = np.asarray(h, dtype=float)
    lo = 0.8234 * np.abs(h - 1.1) ** -1.287 + 3.3
    hi = 1.5501 * np.abs(h - 0.6778) ** -3.064 + 3.3
    return np.where(h <= 1.6, lo, hi)


def head_h_of_h1(h1: np.ndarray) -> np.ndarray:
    """Inverse of :func:`head_h1` (Cebeci & Bradshaw 1977): H = 1.1 + 0.86 (H1 - 3.3)^-0.777
    for H1 >= 5.3, H = 0.6778 + 1.1538 (H1 - 3.3)^-0.326 for H1 < 5.3 (needs H1 > 3.3)."""
    d = np.maximum(np.asarray(h1, dtype=float) - 3.3, 1e-12)
    return np.where(d >= 2.0, 1.1 + 0.86 * d**-0.777, 0.6778 + 1.1538 * d**-0.326)


def entrainment(h1: np.ndarray) -> np.ndarray:
    """Head's (1958) entrainment function F(H1) = 0.0306 (H1 - 3)^-0.6169 (Cebeci &
    Bradshaw 1977 fit): d(U_e theta H1)/ds = U_e F."""
    return 0.0306 * np.maximum(np.asarray(h1, dtype=float) - 3.0, 1e-12) ** -0.6169


def ludwieg_tillmann(h: np.ndarray, re_theta: np.ndarray) -> np.ndarray:
    """Ludwieg & Tillmann (1949) turbulent skin friction Cf = 0.246 10^(-0.678 H)
    Re_theta^-0.268 (Re_theta = U_e theta / nu)."""
    return 0.246 * 10.0 ** (-0.678 * np.asarray(h)) * np.asarray(re_theta) ** -0.268


# ---------------------------------------------------------------------- laminar part


def _cumulative_u5(ue: PchipInterpolator, s: np.ndarray) -> np.ndarray:
    """int_{s0}^{s_i} U_e^5 ds at every station: 4-point Gauss-Legendre per interval on the
    monotone cubic (PCHIP) interpolant, accurate near a stagnation point where U_e ~ s."""
    a, b = s[:-1], s[1:]
    half = 0.5 * (b - a)
    pts = (0.5 * (a + b))[:, None] + half[:, None] * _GAUSS_X[None, :]
    seg = half * (np.maximum(ue(pts), 0.0) ** 5 @ _GAUSS_W)
    return np.concatenate(([0.0], np.cumsum(seg)))


def _thwaites(
    s: np.ndarray, u: np.ndarray, ue: PchipInterpolator, nu: float, correlation: str
) -> dict[str, np.ndarray]:
    """Thwaites' (1949) method at every station: theta^2 = 0.45 nu / U_e^6 int U_e^5 ds,
    lambda = theta^2 U_e' / nu, then l, H and Cf = 2 l / Re_theta. At a stagnation point
    (U_e = 0) theta^2 takes its limit 0.075 nu / U_e' (Moran 1984)."""
    du = ue.derivative()(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        th2 = 0.45 * nu * _cumulative_u5(ue, s) / u**6
    if u[0] == 0.0:
        if du[0] <= 0.0:
            raise ValueError("u_e = 0 at the first station needs dU_e/ds > 0 there")
        th2[0] = 0.075 * nu / du[0]
    elif s[0] == 0.0:
        th2[0] = 0.0  # sharp leading edge: theta = 0, Cf infinite (integrable)
    lam = th2 * du / nu
    ell, h = thwaites_correlations(lam, correlation)
    theta = np.sqrt(th2)
    with np.errstate(divide="ignore", invalid="ignore"):
        cf = np.where(u > 0.0, 2.0 * nu * ell / (u * theta), 0.0)
    return {"theta2": th2, "theta": theta, "lam": lam, "H": h, "Cf": cf}


def _first_crossing(s: np.ndarray, g: np.ndarray) -> float | None:
    """First s where g (sampled at s, g[0] < 0 expected) reaches 0, linearly interpolated;
    None if g stays negative."""
    idx = np.flatnonzero(g >= 0.0)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(s[0])
    f = -g[i - 1] / (g[i] - g[i - 1])
    return float(s[i - 1] + f * (s[i] - s[i - 1]))


# -------------------------------------------------------------------- turbulent part


def _head(
    s0: float,
    theta0: float,
    s_eval: np.ndarray,
    ue: PchipInterpolator,
    nu: float,
    h0: float,
    h_sep: float,
) -> tuple[np.ndarray, np.ndarray, float | None]:
    """Head's (1958) entrainment method from ``s0`` (theta0, H = h0) to the stations
    ``s_eval`` (> s0): d theta/ds = Cf/2 - (H + 2) theta U_e'/U_e and H1' = F/theta - H1
    (U_e'/U_e + theta'/theta), Cf Ludwieg-Tillmann. Returns theta, H (NaN past separation)
    and the separation location (H reaching ``h_sep``) or None."""
    due = ue.derivative()
    h1_sep = float(head_h1(h_sep))

    def rhs(x: float, y: np.ndarray) -> list[float]:
        th, h1 = max(y[0], 1e-300), y[1]
        u, du = float(ue(x)), float(due(x))
        h = float(head_h_of_h1(h1))
        cf = float(ludwieg_tillmann(h, u * th / nu))
        dth = 0.5 * cf - (h + 2.0) * th * du / u
        return [dth, float(entrainment(h1)) / th - h1 * (du / u + dth / th)]

    def separated(x: float, y: np.ndarray) -> float:
        return y[1] - h1_sep

    separated.terminal = True
    separated.direction = -1
    theta = np.full(s_eval.shape, np.nan)
    h = np.full(s_eval.shape, np.nan)
    if s_eval.size == 0:
        return theta, h, None
    sol = solve_ivp(
        rhs,
        (s0, float(s_eval[-1])),
        [theta0, float(head_h1(h0))],
        t_eval=s_eval,
        events=separated,
        rtol=1e-7,
        atol=[1e-6 * theta0, 1e-9],
        max_step=float(s_eval[-1] - s0) / 20.0,
    )
    if sol.status == -1:
        raise RuntimeError(f"Head integration failed: {sol.message}")
    n = len(sol.t)
    if n:
        theta[:n] = sol.y[0]
        h[:n] = head_h_of_h1(sol.y[1])
    s_sep = float(sol.t_events[0][0]) if sol.t_events[0].size else None
    return theta, h, s_sep


# ---------------------------------------------------------------------- the driver


def solve_surface(
    s: np.ndarray,
    u_e: np.ndarray,
    nu: float = NU_WATER,
    *,
    trip: float | None = None,
    free_transition: bool = True,
    transition: str = "e_n",
    n_crit: float = tr.N_CRIT,
    closure: str = "green",
    on_laminar_separation: str = "stop",
    correlation: str = "white",
    h_transition: float = H_TRANSITION,
    h_separation: float = H_SEPARATION,
) -> SurfaceBL:
    """Integral boundary layer along one surface line (see the module docstring).

    ``s`` (m) from the stagnation point, increasing; ``u_e`` (m/s) the edge speed there
    (U_e(s0) = 0 at a stagnation point, then > 0); ``nu`` (m^2/s). Laminar by Thwaites
    (``correlation`` of :func:`thwaites_correlations`) until the free ``transition``
    ("e_n" at N = ``n_crit``, "michel", or "none"; ``free_transition=False`` is "none") or
    the forced ``trip``, whichever comes first; then turbulent by ``closure`` ("green" or
    "head") with theta continuous and H restarted at ``h_transition`` (1.4) up to H =
    ``h_separation`` (2.4). Laminar separation (lambda <= -0.09) before transition ends the
    layer (``on_laminar_separation="stop"``) or, with ``"transition"``, opens a short
    bubble: no wall shear and H frozen over its laminar part (:func:`solver.viscous.
    transition.bubble_length`), so theta U_e^(H + 2) is held; transition at its end; kept
    when the turbulent layer then stays attached at least as far again (the reattachment
    check), else the layer ends at the laminar separation (``bubble_not_reattached``).
    """
    nu = _check_nu(nu)
    s, u = _check_line(s, u_e)
    if on_laminar_separation not in LAMINAR_SEPARATION:
        raise ValueError(f"on_laminar_separation: choose from {LAMINAR_SEPARATION}")
    tr.check_transition(transition)
    n_crit = tr.check_n_crit(n_crit)
    check_closure(closure)
    if trip is not None and not (np.isfinite(trip) and trip >= s[0]):
        raise ValueError(f"trip must be a finite location >= s[0], got {trip!r}")
    if not 1.1 < h_transition < h_separation:
        raise ValueError("need 1.1 < h_transition < h_separation")
    transition = transition if free_transition else "none"
    ue = PchipInterpolator(s, u)
    lam = _thwaites(s, u, ue, nu, correlation)
    flags: list[str] = []
    s_lsep = _first_crossing(s, LAMBDA_SEPARATION - lam["lam"])
    s_tr = None
    re_theta = u * lam["theta"] / nu
    if transition == "michel":
        g = re_theta - michel_re_theta(u * s / nu)
        g[u == 0.0] = -1.0
        s_tr = _first_crossing(s, g)
    elif transition == "e_n":
        n_e = tr.n_factor(s, lam["H"], lam["theta"], re_theta)
        s_tr = _first_crossing(s, n_e - n_crit)
    if s_tr is not None:
        flags.append(f"{transition}_transition")
    if trip is not None and (s_tr is None or trip < s_tr) and trip <= s[-1]:
        s_tr = float(trip)
        flags = [f for f in flags if not f.endswith("_transition")] + ["forced_transition"]
    s_sep, kind = None, None
    if s_lsep is not None and (s_tr is None or s_lsep <= s_tr):
        flags = [f for f in flags if not f.endswith("_transition")] + ["laminar_separation"]
        if on_laminar_separation == "stop":
            s_sep, kind, s_tr = s_lsep, "laminar", None
        else:
            at = {k: float(np.interp(s_lsep, s, v)) for k, v in lam.items()}
            n_s = float(np.interp(s_lsep, s, n_e)) if transition == "e_n" else None
            th_s = float(np.sqrt(max(at["theta2"], 0.0)))
            s_tr = s_lsep + tr.bubble_length(n_s, at["H"], th_s, float(ue(s_lsep)), nu, n_crit)
            flags.append("transition_in_bubble")
    else:
        s_lsep = None
    theta, h, cf = lam["theta"].copy(), lam["H"].copy(), lam["Cf"].copy()
    regime = np.full(s.shape, LAMINAR, dtype=np.int8)
    if s_tr is not None:
        if s_tr > s[0] and "michel_transition" in flags:
            re_tr = float(ue(s_tr)) * s_tr / nu
            if not 1e5 <= re_tr <= 4e7:
                flags.append("michel_out_of_range")
        bubble = "transition_in_bubble" in flags
        th_tr = float(np.sqrt(max(np.interp(s_lsep if bubble else s_tr, s, lam["theta2"]), 0)))
        if bubble:  # no wall shear, H frozen: theta U^(H + 2) constant over the laminar part
            h_b, u_b = float(np.interp(s_lsep, s, lam["H"])), float(ue(s_lsep))
            th_s, th_tr = th_tr, th_tr * (u_b / float(ue(min(s_tr, s[-1])))) ** (h_b + 2.0)
        if th_tr <= 0.0:
            raise ValueError("transition where theta = 0 (a trip at a sharp leading edge)")
        turb = s > s_tr
        if closure == "green":
            th_t, h_t, cf_t, s_tsep = green_march(
                s_tr, th_tr, s[turb], ue, nu, h_transition, h_separation
            )
        else:
            th_t, h_t, s_tsep = _head(s_tr, th_tr, s[turb], ue, nu, h_transition, h_separation)
            with np.errstate(invalid="ignore"):
                cf_t = ludwieg_tillmann(h_t, u[turb] * th_t / nu)
        if bubble and (s_tr > s[-1] or (s_tsep is not None and s_tsep - s_tr < s_tr - s_lsep)):
            # no turbulent reattachment within the bubble's own length: a long bubble
            flags = [f for f in flags if f != "transition_in_bubble"] + ["bubble_not_reattached"]
            s_sep, kind, s_tr, s_tsep = s_lsep, "laminar", None, None
        if s_tr is not None:
            theta[turb], h[turb], cf[turb] = th_t, h_t, cf_t
            regime[turb] = TURBULENT
            if bubble:
                inside = (s > s_lsep) & ~turb
                theta[inside] = th_s * (u_b / u[inside]) ** (h_b + 2.0)
                h[inside], cf[inside] = h_b, 0.0
        if s_tsep is not None:
            s_sep, kind = s_tsep, "turbulent"
            flags.append("turbulent_separation")
    if s_sep is not None:
        regime[s > s_sep] = SEPARATED
    gone = regime == SEPARATED
    theta[gone], h[gone], cf[gone] = np.nan, np.nan, 0.0
    return SurfaceBL(s=s, u_e=u, theta=theta, H=h, Cf=cf, regime=regime, nu=nu,
                     s_transition=s_tr, s_separation=s_sep, separation=kind,
                     s_laminar_separation=s_lsep, flags=tuple(flags))  # fmt: skip


# ------------------------------------------------------------------ derived results


def squire_young(
    surfaces: list[SurfaceBL] | tuple[SurfaceBL, ...], chord: float, u_inf: float
) -> float:
    """Profile drag coefficient of a 2D section by Squire & Young (1938).

    ``Cd = sum over surfaces 2 (theta_TE / c) (U_e,TE / U_inf)^((H_TE + 5) / 2)`` with the
    state at each surface's last station (the trailing edge). Needs every surface attached
    to its last station: a separated one raises ValueError (the formula has no meaning
    there). ``chord`` (m), ``u_inf`` (m/s) must be finite and > 0.
    """
    for name, v in (("chord", chord), ("u_inf", u_inf)):
        if not (np.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    cd = 0.0
    for bl in surfaces:
        if not bl.attached:
            raise ValueError(
                f"{bl.separation} separation at s = {bl.s_separation:.4g} m: Squire-Young "
                "needs a layer attached to the trailing edge"
            )
        cd += 2.0 * bl.theta[-1] / chord * (bl.u_e[-1] / u_inf) ** (0.5 * (bl.H[-1] + 5.0))
    return float(cd)


def wall_shear(bl: SurfaceBL, rho: float = 998.2) -> np.ndarray:
    """Wall shear stress tau_w = 1/2 rho U_e^2 Cf (Pa) at the stations of ``bl``, along
    +s (the local flow direction); zero downstream of separation and at a stagnation point,
    infinite at a sharp leading edge (s = 0, theta = 0). ``rho`` defaults to water at 20 C."""
    if not (np.isfinite(rho) and rho > 0.0):
        raise ValueError(f"rho must be finite and > 0, got {rho!r}")
    return 0.5 * rho * bl.u_e**2 * bl.Cf


def friction_force(bl: SurfaceBL, rho: float = 998.2) -> float:
    """Friction force per unit span (N/m) along +s: int tau_w ds over the stations of ``bl``
    by the trapezoidal rule. A singular first station (sharp leading edge, tau ~ s^-1/2)
    takes the first interval exactly for that law, int_0^s1 tau ds = 2 s1 tau(s1)."""
    tau = wall_shear(bl, rho)
    s = bl.s
    if np.isfinite(tau[0]):
        return float(np.trapezoid(tau, s))
    first = 2.0 * (s[1] - s[0]) * tau[1]
    return float(first + np.trapezoid(tau[1:], s[1:]))
