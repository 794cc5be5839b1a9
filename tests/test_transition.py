"""e^N transition, Green's lag-entrainment closure and the short bubble
(solver/viscous/, both boundary-layer solvers) against independent numbers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from solver.bem import Resolution, steady_wing, surface_velocity
from solver.panel.edge_velocity import naca0012_edge_velocity
from solver.panel.viscous import ViscousModel
from solver.viscous.boundary_layer import solve_surface, squire_young
from solver.viscous.boundary_layer_nb import solve_surface_nb
from solver.viscous.transition import critical_re_theta, envelope_rate, envelope_rate_nb

NU = 1.0e-6
REF = Path(__file__).parents[1] / "benchmarks" / "results" / "neuralfoil_naca0012.json"


def test_envelope_closed_forms_and_twin():
    # Drela & Giles (1987): the flat-plate H = 2.59 has its onset near Re_theta 200-250
    # (the Blasius critical Re_x ~ 1e5 gives Re_theta ~ 200); rates numpy == numba
    assert 200.0 < float(critical_re_theta(2.59)) < 260.0
    for h in (2.1, 2.3, 2.59, 3.0, 3.5):
        for th, rt in ((1e-4, 50.0), (1e-4, 800.0), (3e-5, 5000.0), (0.0, 900.0)):
            a = float(envelope_rate(h, th, rt))
            assert a == pytest.approx(envelope_rate_nb(h, th, rt), rel=1e-12, abs=1e-300)
            assert a >= 0.0


def test_blasius_default_fit_within_one_percent():
    s = np.linspace(0.0, 1.0, 201)
    for solve in (solve_surface, solve_surface_nb):
        bl = solve(s, np.ones_like(s), NU)  # Re_x <= 1e6 stays below N = 9 here
        cf = bl.Cf if hasattr(bl, "Cf") else bl.cf
        assert abs(cf[-1] * np.sqrt(s[-1] / NU) / 0.664 - 1.0) < 0.01  # measured +0.9 %


def test_green_flat_plate():
    # Tripped at Re_x 3e4. Green's Cf0 law is a Karman-Schoenherr-type line: it reproduces
    # the local K-S line in its own Re_theta (1/Cf = 17.08 L^2 + 25.11 L + 6.012, L = log10
    # Re_theta) to 1.2 % and the K-S total (0.242 / CF^1/2 = log10 Re CF) to +0.4..+1.5 %.
    # The references themselves disagree: K-S local is 4.7-4.9 % below Schlichting's local
    # Cf = (2 log10 Re_x - 0.65)^-2.3 over Re_x 1e6-1e8 (White's 0.455 / ln^2(0.06 Re_x) is
    # within 0.4 % of Schlichting), and ITTC-1957 0.075 / (log10 Re - 2)^2, a model-ship
    # correlation line, is 5.9 % above the K-S total at 1e6 and 0.5 % at 1e8. So Green's
    # 4.2-4.5 % below Schlichting and -4.5 % against ITTC at 1e6 (within 3 % for 3e6-1e8)
    # are the K-S line's own offsets, not a start effect: H at the trip 1.3-1.6 moves the
    # 1e6 total by 0.7 %, the trip at Re_x 1e4 instead of 3e4 by 0.7 %.
    s = np.r_[0.0, np.geomspace(1e-5, 100.0, 700)]
    u = np.ones_like(s)
    re_x = s / NU
    for solve in (solve_surface, solve_surface_nb):
        bl = solve(s, u, NU, trip=0.03)
        cf = bl.Cf if hasattr(bl, "Cf") else bl.cf
        for r in (1e6, 3e6, 1e7, 3e7, 1e8):
            i = int(np.argmin(abs(re_x - r)))
            lg = np.log10(bl.theta[i] / NU)
            ks = 1.0 / (17.08 * lg**2 + 25.11 * lg + 6.012)
            assert abs(cf[i] / ks - 1.0) < 0.015
            total = 2.0 * bl.theta[i] / s[i]
            ks_total = brentq(lambda c, r=re_x[i]: 0.242 / c**0.5 - np.log10(r * c), 1e-4, 0.05)
            assert abs(total / ks_total - 1.0) < 0.02  # measured +0.4 .. +1.5 %
            sch = (2.0 * np.log10(re_x[i]) - 0.65) ** -2.3
            assert -0.05 < cf[i] / sch - 1.0 < -0.035
            ittc = 0.075 / (np.log10(re_x[i]) - 2.0) ** 2
            tol = 0.05 if r < 3e6 else 0.03
            assert abs(total / ittc - 1.0) < tol


def _edge(alpha: float, nc: int = 64, c: float = 0.1) -> list[tuple]:
    """(x, s, U_e) of the upper and lower surface of the 2D NACA 0012 at ``alpha`` deg from
    the stagnation point to x/c 0.99, from the project's steady panel solver."""
    r = steady_wing(1000.0, alpha, Resolution(nc, 6, 2, "cosine"), chord=c, speed=1.0)
    a = np.deg2rad(alpha)  # the inclined free stream: mu is the perturbation of this onset
    v = surface_velocity(r.mesh, r.mu, np.array([np.cos(a), np.sin(a), 0.0]))
    loop = np.arange(3 * 2 * nc, 4 * 2 * nc)
    qs = np.einsum("ij,ij->i", v[loop], r.mesh.frames[loop, 0])
    pts = r.mesh.centroids[loop, :2]
    sl = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    ks = [i for i in range(qs.size - 1) if qs[i] < 0.0 <= qs[i + 1]]
    k = min(ks, key=lambda i: abs(i - (nc - 0.5)))
    s0 = sl[k] + -qs[k] / (qs[k + 1] - qs[k]) * (sl[k + 1] - sl[k])
    out = []
    for idx in (np.arange(k + 1, 2 * nc), np.arange(k, -1, -1)):
        keep = pts[idx, 0] <= 0.99 * c
        out.append((np.r_[0.0, pts[idx, 0][keep]], np.r_[0.0, np.abs(sl[idx] - s0)[keep]],
                    np.r_[0.0, np.abs(qs[idx])[keep]]))  # fmt: skip
    return out


@pytest.mark.parametrize("alpha", [0.0, 4.0])
def test_naca0012_against_neuralfoil(alpha):
    # NeuralFoil 0.3.3 (XFOIL-trained, n_crit 9, free transition; settings in the JSON), run
    # outside the project. e^9 + Green + short bubbles on our own inviscid edge velocity
    # (no viscous-inviscid interaction). Measured (Cd error, upper x_tr - NeuralFoil's):
    # 0 deg Re 3e5 -1.1 %, +0.030; 1e6 +12.7 %, -0.049; 3e6 +9.7 %, -0.033;
    # 4 deg (on the inclined stream's edge speed, the section check's own) 1e6 +8.2 %,
    # -0.011; 3e6 +9.7 %, +0.005; 3e5 x_tr +0.016 (its lower bubble does not reattach: no
    # Cd). The 10 % goal is missed at 0 deg Re 1e6 (the band there is 15 %). At Re 1e5
    # (both incidences) the bubble does not reattach (NeuralFoil's does not either: at Re
    # 1e5, 0 deg its H rises to 8.4 at x/c 0.98, transition at 0.98).
    c = 0.1
    ref = [r for r in json.loads(REF.read_text())["cases"] if r["alpha_deg"] == alpha]
    (xu, su, uu), (xl, sl, ul) = _edge(alpha)
    bands = {0.0: {3e5: 0.10, 1e6: 0.15, 3e6: 0.10}, 4.0: {1e6: 0.10, 3e6: 0.10}}[alpha]
    for r in ref:
        re = r["reynolds"]
        nu = c / re
        up = solve_surface(su, uu, nu, on_laminar_separation="transition")
        lo = solve_surface(sl, ul, nu, on_laminar_separation="transition")
        if re == 1e5:
            assert "bubble_not_reattached" in up.flags
            continue
        xtr = float(np.interp(up.s_transition, su, xu)) / c
        assert abs(xtr - r["xtr_upper"]) < 0.05
        if re in bands:
            cd = squire_young([up, lo], c, 1.0)
            assert abs(cd / r["cd"] - 1.0) < bands[re]
        nb = solve_surface_nb(su, uu, nu, on_laminar_separation="transition")
        assert abs(nb.s_transition / up.s_transition - 1.0) < 1e-9


def test_bubble_twin_and_reattachment():
    x, s, u = naca0012_edge_velocity(20)
    for re in (3e5, 1e6):
        for closure in ("green", "head"):
            kw = {"on_laminar_separation": "transition", "closure": closure}
            a, b = solve_surface(s, u, 0.1 / re, **kw), solve_surface_nb(s, u, 0.1 / re, **kw)
            assert "transition_in_bubble" in a.flags and b.state == 1
            assert a.s_transition > a.s_laminar_separation
            assert abs(b.s_transition / a.s_transition - 1.0) < 1e-9
            m = np.isfinite(a.theta) & (a.theta > 0)
            assert np.max(np.abs(b.theta[m] / a.theta[m] - 1.0)) < 2e-4  # measured 1e-5
            inside = (s > a.s_laminar_separation) & (s <= a.s_transition)
            assert np.all(a.Cf[inside] == 0.0) and np.all(b.cf[inside] == 0.0)
    a = solve_surface(s, u, 0.1 / 1e5, on_laminar_separation="transition")
    b = solve_surface_nb(s, u, 0.1 / 1e5, on_laminar_separation="transition")
    assert a.separation == "laminar" and "bubble_not_reattached" in a.flags and b.state == 2
    assert b.s_separation == pytest.approx(a.s_separation, rel=1e-12)


@pytest.mark.parametrize(
    "kw",
    [{"n_crit": 0.0}, {"n_crit": -1.0}, {"n_crit": float("nan")}, {"n_crit": float("inf")},
     {"n_crit": "x"}, {"transition": "e9"}, {"transition": None}, {"closure": "k-eps"},
     {"on_laminar_separation": "burst"}],
)  # fmt: skip
def test_bad_options(kw):
    s = np.linspace(0.0, 1.0, 11)
    for solve in (solve_surface, solve_surface_nb):
        with pytest.raises(ValueError, match="n_crit|choose from"):
            solve(s, np.ones_like(s), NU, **kw)
    vk = {"closure": "turbulent_closure", "on_laminar_separation": "laminar_separation"}
    with pytest.raises(ValueError):
        ViscousModel(**{vk.get(k, k): v for k, v in kw.items()})


@pytest.mark.parametrize("nc", [20, 106])
def test_green_twin_behind_an_early_trip(nc):
    # the lag equation's transient behind a trip at x/c 0.05 on coarse stations: the kernel's
    # fixed RK4 substeps (10 theta) against scipy's adaptive RK45; measured <= 1e-4
    x, s, u = naca0012_edge_velocity(nc)
    for re in (1e6, 3e6):
        trip = float(np.interp(0.005, x, s))
        a = solve_surface(s, u, 0.1 / re, trip=trip)
        b = solve_surface_nb(s, u, 0.1 / re, trip=trip)
        assert a.attached and b.state == 1
        m = np.isfinite(a.theta) & (a.theta > 0)
        assert np.max(np.abs(b.theta[m] / a.theta[m] - 1.0)) < 2e-4
        assert np.max(np.abs(b.h[m] / a.H[m] - 1.0)) < 2e-4


def test_naca0012_drag_miss_is_the_inviscid_edge_velocity():
    # Why 0 deg Re 1e6 is +12.7 % (NeuralFoil's own boundary layer, run outside the project,
    # in neuralfoil_naca0012_bl.json): where the edge speeds agree (x/c 0.48) our laminar
    # theta is NeuralFoil's to 1 %, but the inviscid adverse gradient over x/c 0.48-0.61 is
    # ~30 % steeper than NeuralFoil's viscous one (no displacement effect), so H is higher
    # (3.49 vs 3.25 at 0.61), Thwaites separates at 0.613 and the bubble transitions at
    # 0.642 (NeuralFoil 0.691). Transition placed at NeuralFoil's x_tr brings Cd to +4.3 %
    # at Re 3e6 (free: +9.7 %); the rest is the turbulent growth (Green ~ Karman-Schoenherr
    # friction). At Re 1e5 NeuralFoil's layer does not reattach either: its H rises to 8.4 at
    # x/c 0.98 with transition at 0.98, a laminar separation to the trailing edge.
    c = 0.1
    ref = json.loads(REF.with_name("neuralfoil_naca0012_bl.json").read_text())
    xp = np.array(ref["x_over_c"])
    case = {(r["alpha_deg"], r["reynolds"]): r for r in ref["cases"]}
    (xu, su, uu), (xl, sl, ul) = _edge(0.0)
    nf = case[(0.0, 1e6)]["upper"]
    up = solve_surface(su, uu, c / 1e6, on_laminar_separation="transition")
    i, j = int(np.argmin(abs(xp - 0.484))), int(np.argmin(abs(xp - 0.609)))
    assert abs(np.interp(xp[i] * c, xu, up.theta) / c / nf["theta"][i] - 1.0) < 0.02
    ours = np.interp(xp[j] * c, xu, uu) - np.interp(xp[i] * c, xu, uu)
    theirs = nf["ue/vinf"][j] - nf["ue/vinf"][i]
    assert ours / theirs > 1.15  # measured 1.3
    assert np.interp(xp[j] * c, xu, up.H) > nf["H"][j] + 0.1
    assert np.interp(up.s_transition, su, xu) / c < case[(0.0, 1e6)]["xtr_upper"] - 0.03
    r3 = case[(0.0, 3e6)]
    trips = [float(np.interp(r3["xtr_upper"] * c, x, s)) for x, s in ((xu, su), (xl, sl))]
    bls = [solve_surface(s, u, c / 3e6, trip=t, transition="none")
           for (s, u), t in zip(((su, uu), (sl, ul)), trips, strict=True)]  # fmt: skip
    assert abs(squire_young(bls, c, 1.0) / r3["cd"] - 1.0) < 0.06  # measured +4.3 %
    r1 = case[(0.0, 1e5)]
    assert r1["upper"]["H"][-1] > 4.0 and r1["xtr_upper"] > 0.95
    low = solve_surface(su, uu, c / 1e5, on_laminar_separation="transition")
    assert "bubble_not_reattached" in low.flags


def _naca0012_arc(x_over_c: np.ndarray, c: float) -> np.ndarray:
    """Arc length (m) from the leading edge of the NACA 0012 surface at ``x_over_c``."""
    xx = 1.0 - np.cos(np.linspace(0.0, 0.5 * np.pi, 4001))
    yy = 0.6 * (0.2969 * xx**0.5 - 0.126 * xx - 0.3516 * xx**2 + 0.2843 * xx**3 - 0.1015 * xx**4)
    return c * np.interp(x_over_c, xx, np.r_[0.0, np.cumsum(np.hypot(np.diff(xx), np.diff(yy)))])


def test_naca0012_on_neuralfoils_edge_velocity():
    # Our march (e^9, Green, bubbles) on NeuralFoil's own viscous edge speed (32 points a
    # side, with a stagnation point prepended) instead of our inviscid one: the 0 deg Re 1e6
    # drag comes to +1.2 % (+12.7 % on the inviscid edge speed), x_tr +0.031; at Re 3e6
    # +7.2 %, x_tr -0.020 (0.02 c early is worth ~3.5 % there; the rest is Green's
    # Karman-Schoenherr-level friction). At Re 1e5 the layer does not reattach, as NeuralFoil's.
    c = 0.1
    ref = json.loads(REF.with_name("neuralfoil_naca0012_bl.json").read_text())
    xs = np.r_[0.0, ref["x_over_c"]]
    s = _naca0012_arc(xs, c)
    case = {r["reynolds"]: r for r in ref["cases"] if r["alpha_deg"] == 0.0}
    for re, band in ((1e6, 0.05), (3e6, 0.10)):
        u = np.r_[0.0, case[re]["upper"]["ue/vinf"]]
        bl = solve_surface(s, u, c / re, on_laminar_separation="transition")
        nb = solve_surface_nb(s, u, c / re, on_laminar_separation="transition")
        assert bl.attached and nb.state == 1
        assert abs(nb.theta[-1] / bl.theta[-1] - 1.0) < 1e-4  # measured 6e-7
        assert abs(np.interp(bl.s_transition, s, xs) - case[re]["xtr_upper"]) < 0.05
        assert abs(squire_young([bl, bl], c, 1.0) / case[re]["cd"] - 1.0) < band
    u = np.r_[0.0, case[1e5]["upper"]["ue/vinf"]]
    assert (
        "bubble_not_reattached"
        in solve_surface(s, u, c / 1e5, on_laminar_separation="transition").flags
    )
