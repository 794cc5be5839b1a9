"""Quasi-simultaneous viscous-inviscid coupling (solver/panel/viscous_qs.py) and its
two-equation boundary layer (solver/viscous/two_equation.py): closures against Blasius and
the flat-plate lines, the interaction law against the panel method itself, agreement with
the direct iteration where nothing separates, the Re 1e5 bubble, and NACA 0012 against
NeuralFoil 0.3.3 (benchmarks/results/neuralfoil_naca0012_bl.json, run outside the project;
n_crit 9)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver.panel.viscous_interaction import (
    InteractionNotConverged,
    coupled_section,
    section_panels,
    split_surfaces,
    transpiration_sources,
)
from solver.panel.viscous_qs import _source_matrix, influence, qs_section
from solver.viscous.two_equation import cf_laminar, hs_laminar, march_interacting

REF = Path(__file__).parents[1] / "benchmarks" / "results" / "neuralfoil_naca0012_bl.json"
NU = 1.0e-6


def _nf(alpha: float, re: float) -> dict:
    cases = json.loads(REF.read_text())["cases"]
    return next(c for c in cases if (c["alpha_deg"], c["reynolds"]) == (alpha, re))


@pytest.fixture(scope="module")
def panels0():
    return section_panels(0.0)


def _flat(s: np.ndarray, **kw):
    n = s.size
    return march_interacting(s, np.ones(n), np.zeros((n, n)), np.zeros(n), NU, **kw)


def test_laminar_closure_and_march_on_blasius():
    # Falkner-Skan fits at the Blasius profile (H 2.59: H* 1.5725, Cf Re_theta 0.441)
    assert hs_laminar(2.59) == pytest.approx(1.5725, rel=0.005)
    assert cf_laminar(2.59, 1.0) == pytest.approx(0.441, rel=0.03)  # the fit: 0.429
    s = np.r_[0.0, np.geomspace(1e-4, 1.0, 300)]
    r = _flat(s, n_crit=1e9)  # no transition
    m = s > 1e-3
    blasius = 0.664 * np.sqrt(NU * s[m])
    assert np.max(np.abs(r.theta[m] / blasius - 1.0)) < 0.006  # measured +0.3 %
    assert np.all(np.abs(r.H[m] - 2.59) < 0.03)  # measured 2.568
    assert not r.turbulent.any() and r.s_transition is None


def test_turbulent_flat_plate_is_swaffords_level():
    # tripped at Re_x 3e4: Swafford's Cf (XFOIL's) lies 6-10 % below Schlichting's local
    # Cf over Re_x 1e6-1e8 (Green's closure of the direct march: 4.2-4.5 %), the total
    # 12 % below ITTC-1957 at 1e6 and 3 % at 1e8; H relaxes to 1.28-1.41
    s = np.r_[0.0, np.geomspace(1e-5, 100.0, 700)]
    r = _flat(s, s_trip=0.03)
    assert r.s_transition == pytest.approx(0.03) and not r.unconverged
    for re_x, lo, hi in ((1e6, -0.11, -0.08), (1e7, -0.09, -0.06), (1e8, -0.075, -0.045)):
        i = int(np.argmin(np.abs(s / NU - re_x)))
        sch = (2.0 * np.log10(s[i] / NU) - 0.65) ** -2.3
        assert lo < r.Cf[i] / sch - 1.0 < hi
        assert 1.25 < r.H[i] < 1.45


def test_interaction_law_is_the_panel_response(panels0):
    # A = dU_e/dm assembled from the cached unit responses reproduces the panel solution
    # with the blowing of an arbitrary mass defect (linearity, to rounding), and its
    # diagonal is positive (a local thickening speeds the flow over it: the sign that
    # regularises separation)
    p = panels0
    b = influence(p)
    q0 = p.edge_speed()
    s0, surf = split_surfaces(p, q0)
    d = _source_matrix(p, s0, surf)
    rng = np.random.default_rng(3)
    ms = [1e-4 * rng.random(idx.size) for idx, *_ in surf]
    direct = p.edge_speed(transpiration_sources(p, s0, [(surf[k][0], ms[k]) for k in (0, 1)]))
    assert np.allclose(q0 + b @ (d @ np.concatenate(ms)), direct, rtol=0, atol=1e-12)
    rows = np.concatenate([idx for idx, *_ in surf])
    a = (b @ d)[rows, :]
    n = surf[0][0].size
    diag = np.diag(a)[2 : n - 2]  # upper surface (U = +q), away from its ends
    assert np.all(diag > 0.0)


def test_couplings_agree_where_nothing_separates(panels0):
    # 0 deg Re 3e6: transition by e^9 ahead of any laminar separation. The direct iteration
    # on the same two-equation march (interaction=False) reaches nearly the quasi-simultaneous
    # fixed point: Cd 0.22 % higher, x_tr 0.0012 c earlier (measured, both converged to
    # 1e-7 U_inf). The difference is the transition station's laminar trial: with the law,
    # its U_e answers the laminar delta* before the interval is split, so N there is taken
    # at a slightly different U_e (5 % of a station interval). The public coupling="direct"
    # (Thwaites + Green) differs by its closures, not the coupling: Cd 11.8 % higher
    # (Green's Karman-Schoenherr-level friction against Swafford's)
    qs = qs_section(panels0, 3e6, tol=1e-6)
    dr = qs_section(panels0, 3e6, relaxation=0.2, tol=1e-6, interaction=False)
    for r in (qs, dr):
        assert r.upper.flags == ("e_n_transition",) and r.lower.flags == ("e_n_transition",)
    assert dr.cd == pytest.approx(qs.cd, rel=5e-3)
    assert abs(dr.xtr_upper - qs.xtr_upper) < 3e-3
    green = coupled_section(0.0, 3e6, panels=panels0, coupling="direct")
    assert green.cd / qs.cd - 1.0 == pytest.approx(0.118, abs=0.02)


def test_bubble_reattaches_at_re_3e5(panels0):
    # 0 deg Re 3e5: laminar separation at x/c 0.70, reversed flow to 0.845, transition in
    # the bubble at 0.852 (NeuralFoil 0.853), turbulent reattachment at 0.86; behind it H
    # falls from 3.5 to 1.7 at the trailing edge with Cf > 0 (a real reattachment)
    r = coupled_section(0.0, 3e5, panels=panels0)
    up, x = r.upper, r.x_upper / 0.1
    for flag in ("laminar_separation", "transition_in_bubble", "reattached"):
        assert flag in up.flags
    back = x[up.Cf < 0.0]
    assert 0.65 < back.min() < 0.75 and back.max() < r.xtr_upper < back.max() + 0.03
    assert np.nanmax(up.H) > 4.0
    after = x > back.max()
    assert np.all(up.Cf[after] > 0.0) and 1.6 < up.H[-1] < 1.9


def test_bubble_at_re_1e5_stays_open_to_the_trailing_edge(panels0):
    # 0 deg Re 1e5, where the direct coupling's layer cannot pass the laminar separation:
    # computed through it. Separation at x/c ~0.58, H up to 9.6 in the bubble (NeuralFoil's
    # H 8.4 at 0.98), transition in it at 0.91 (NeuralFoil 0.977: 0.067 c early), then the
    # turbulent layer reattaching but not before the last station (x/c 0.988: Cf -1e-4,
    # H down to 4.5), as NeuralFoil's bubble is still open there. Cd by Squire-Young from
    # that separated state (an extrapolation, no regular wake march behind it): -7.2 %
    r = coupled_section(0.0, 1e5, panels=panels0)
    up, x = r.upper, r.x_upper / 0.1
    assert r.residuals[-1] < 1e-4 and r.cd_wake is None
    for flag in ("laminar_separation", "transition_in_bubble", "separated_at_trailing_edge"):
        assert flag in up.flags and flag in r.lower.flags
    x_sep = float(np.interp(up.s_laminar_separation, up.s, x))
    assert 0.5 < x_sep < 0.65 and 0.88 < r.xtr_upper < 0.93
    back = up.Cf < 0.0
    assert np.ptp(x[back]) > 0.35  # a long reversed-flow stretch, computed
    assert np.nanmax(up.H) > 8.0
    late = x > r.xtr_upper + 0.01
    assert np.all(np.diff(up.H[late]) < 0.0) and np.all(np.diff(up.Cf[late]) > 0.0)
    assert up.H[-1] < 0.5 * np.nanmax(up.H) and -2e-4 < up.Cf[-1] < 0.0
    assert np.isfinite(r.cd)
    assert r.cd / _nf(0.0, 1e5)["cd"] - 1.0 == pytest.approx(-0.072, abs=0.01)


#: (alpha, Re) -> measured (Cd error, upper x_tr - NeuralFoil's), 64 panels a side, the
#: defaults (``python benchmarks/bl_interaction.py``, bl_interaction.json
#: quasi_simultaneous), held to 0.5 % and 0.005 c; every one within the 10 % / 0.05 c
#: goals (0 deg Re 1e5: test_bubble_at_re_1e5_stays_open_to_the_trailing_edge).
MEASURED = {
    (0.0, 3e5): (-0.021, -0.001),
    (0.0, 1e6): (-0.024, -0.004),
    (0.0, 3e6): (-0.017, -0.023),
    (4.0, 3e5): (-0.060, -0.028),
    (4.0, 1e6): (-0.001, -0.018),
    (4.0, 3e6): (-0.001, -0.008),
}


@pytest.mark.parametrize(
    "alpha, re",
    [pytest.param(*k, marks=[] if k == (0.0, 1e6) else [pytest.mark.slow]) for k in MEASURED],
)
def test_naca0012_quasi_simultaneous_against_neuralfoil(alpha, re, panels0):
    case = _nf(alpha, re)
    p = panels0 if alpha == 0.0 else section_panels(alpha)
    r = coupled_section(alpha, re, panels=p)
    cd_err, xtr_err = r.cd / case["cd"] - 1.0, r.xtr_upper - case["xtr_upper"]
    assert cd_err == pytest.approx(MEASURED[alpha, re][0], abs=0.005)
    assert xtr_err == pytest.approx(MEASURED[alpha, re][1], abs=0.005)
    assert abs(cd_err) < 0.10 and abs(xtr_err) < 0.05


@pytest.mark.slow
def test_no_second_solution_at_96_panels():
    # the direct coupling settles on a long bubble at 96 panels a side (0 deg Re 1e6: Cd
    # -10.1 %, x_tr +0.110); the quasi-simultaneous one stays on the 64-panel solution
    r96 = coupled_section(0.0, 1e6, panels=section_panels(0.0, 96))
    case = _nf(0.0, 1e6)
    assert abs(r96.cd / case["cd"] - 1.0) < 0.03
    assert abs(r96.xtr_upper - case["xtr_upper"]) < 0.03


@pytest.mark.parametrize(
    "kw",
    [{"coupling": "simultaneous"}, {"coupling": None}, {"coupling": 1},
     {"closure": "head"}, {"on_laminar_separation": "transition"}, {"n_crit": 0.0},
     {"n_crit": float("nan")}, {"n_crit": -2.0}, {"relaxation": 0.0}, {"relaxation": 2.0},
     {"tol": -1.0}, {"max_iter": 0}, {"reynolds": -1e5}, {"x_max": 0.2}],
)  # fmt: skip
def test_bad_input(kw, panels0):
    args = {"reynolds": 1e6, **kw}
    with pytest.raises(ValueError):
        coupled_section(0.0, args.pop("reynolds"), panels=panels0, **args)


@pytest.mark.parametrize(
    "kw",
    [{"nu": 0.0}, {"nu": float("nan")}, {"n_crit": -1.0}, {"s_trip": float("inf")},
     {"a": np.zeros((3, 3))}, {"m_prev": np.full(11, np.nan)},
     {"u_base": np.r_[0.0, -np.ones(10)]}, {"s": np.linspace(1.0, 0.0, 11)}],
)  # fmt: skip
def test_march_bad_input(kw):
    args = {"s": np.linspace(0.0, 0.1, 11), "u_base": np.r_[0.0, np.ones(10)],
            "a": np.zeros((11, 11)), "m_prev": np.zeros(11), "nu": NU, **kw}  # fmt: skip
    with pytest.raises(ValueError):
        march_interacting(**args)


def test_refuses_to_stop_early(panels0):
    with pytest.raises(InteractionNotConverged, match="sweeps") as err:
        coupled_section(0.0, 3e6, panels=panels0, max_iter=2)
    assert err.value.section is not None and err.value.section.iterations == 2
