"""Viscous-inviscid interaction (solver/panel/viscous_interaction.py): the transpiration model's
limits, its equivalence with a thickened body, the direct iteration, and NACA 0012 against
NeuralFoil 0.3.3 (benchmarks/results/neuralfoil_naca0012_bl.json, run outside the project)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver.bem import Resolution, steady_wing
from solver.panel.edge_velocity import naca0012_edge_velocity
from solver.panel.viscous_interaction import (
    InteractionNotConverged,
    coupled_section,
    section_panels,
    split_surfaces,
    transpiration_sources,
)

REF = Path(__file__).parents[1] / "benchmarks" / "results" / "neuralfoil_naca0012_bl.json"


@pytest.fixture(scope="module")
def panels0():
    return section_panels(0.0)


def test_zero_displacement_is_the_inviscid_solution(panels0):
    p = panels0
    q0 = p.edge_speed()
    assert np.array_equal(p.edge_speed(np.zeros_like(q0)), q0)
    s0, surf = split_surfaces(p, q0)
    zero = transpiration_sources(p, s0, [(idx, np.zeros(idx.size)) for idx, *_ in surf])
    assert np.all(zero == 0.0)
    # the same edge speed as the check's own builder (different code path), to rounding
    x, s, u = naca0012_edge_velocity(64)
    _, xu, su, uu = surf[0]
    assert np.allclose(uu[1:], u[1:], rtol=0, atol=1e-12)
    # delta* -> 0: the coupled edge speed tends to the inviscid one linearly
    dq = []
    for scale in (1e-6, 1e-8):
        sig = transpiration_sources(p, s0, [(idx, scale * np.abs(q0[idx])) for idx, *_ in surf])
        dq.append(np.max(np.abs(p.edge_speed(sig) - q0)))
    assert dq[1] < 1e-5 and dq[0] / dq[1] == pytest.approx(100.0, rel=1e-3)  # 3.5e-6 at 1e-8 m


def test_transpiration_equals_thickening():
    # Lighthill's equivalence, checked against an independent body: blowing d(U_e dn)/ds on
    # the NACA 0012, dn the normal gap to the NACA 0013, reproduces the 0013's change of
    # edge speed where the wall is nearly flat. Measured max |error| / max |change| 0.028
    # over x/c 0.5-0.95 (32 and 64 panels a side); ahead of x/c 0.5 the blown wall's speed
    # exceeds the thick body's by the curvature term kappa dn U_e (the speed falls off a
    # convex wall), 0.16 of the change at x/c 0.2-0.5 and 0.5 near the nose.
    nc, c = 32, 0.1
    p = section_panels(0.0, nc)
    q0 = p.edge_speed()
    r13 = steady_wing(1000.0, 0.0, Resolution(nc, 6, 2, "cosine"), chord=c, thickness=0.13)
    from solver.panel.steady import surface_velocity

    v13 = surface_velocity(r13.mesh, r13.mu, p.onset)
    q13 = np.einsum("ij,ij->i", v13[p.loop], r13.mesh.frames[p.loop, 0])
    x = p.pts[:, 0] / c
    poly = 0.2969 * np.sqrt(x) - 0.126 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1015 * x**4
    dn = 5.0 * 0.01 * poly * c * np.abs(p.result.mesh.normals[p.loop, 1])
    s0, surf = split_surfaces(p, q0)
    sig = transpiration_sources(p, s0, [(idx, np.abs(q0[idx]) * dn[idx]) for idx, *_ in surf])
    qt = p.edge_speed(sig)
    for idx, *_ in surf:
        d13 = (np.abs(q13) - np.abs(q0))[idx]
        dt = (np.abs(qt) - np.abs(q0))[idx]
        m = (x[idx] > 0.5) & (x[idx] < 0.95)
        assert np.max(np.abs(dt[m] - d13[m])) < 0.05 * np.max(np.abs(d13))


def test_iteration_converges_and_refuses_to_stop_early(panels0):
    r = coupled_section(0.0, 3e6, panels=panels0, coupling="direct")
    assert r.residuals[-1] < 1e-4 and r.iterations >= 3
    assert r.upper.attached and np.isfinite(r.cd)
    inv = coupled_section(0.0, 3e6, panels=panels0, coupled=False)
    assert inv.iterations == 0 and np.array_equal(inv.qs, inv.qs_inviscid)
    with pytest.raises(InteractionNotConverged, match="sweeps"):
        coupled_section(0.0, 3e6, panels=panels0, coupling="direct", max_iter=2)


@pytest.mark.parametrize(
    "kw",
    [{"relaxation": 0.0}, {"relaxation": 1.5}, {"relaxation": float("nan")}, {"tol": 0.0},
     {"tol": -1e-4}, {"max_iter": 0}, {"max_iter": 2.5}, {"anderson": -1}, {"reynolds": 0.0},
     {"reynolds": float("inf")}, {"relax_thetas": 0.0}, {"x_max": 1.5}],
)  # fmt: skip
def test_bad_input(kw, panels0):
    args = {"reynolds": 1e6, **kw}
    with pytest.raises(ValueError):
        coupled_section(0.0, args.pop("reynolds"), panels=panels0, coupling="direct", **args)


#: (alpha, Re) -> measured coupled (Cd error, upper x_tr - NeuralFoil's), 64 panels a side,
#: default settings (``python benchmarks/bl_interaction.py``, bl_interaction.json). On the
#: inviscid edge speed the same march gives (-1.1 %, +0.030), (+12.7 %, -0.049), (+9.7 %,
#: -0.034), (+8.2 %, -0.011), (+9.7 %, +0.005). Held to 1 % and 0.01 c (the iteration's
#: 1e-4 U_inf leaves < 0.5 %); the 10 % / 0.05 c goals asserted where met with margin.
MEASURED = {
    (0.0, 3e5): (-0.062, 0.082),  # the long bubble (x/c 0.63-0.93): x_tr misses the goal
    (0.0, 1e6): (0.024, 0.004),
    (0.0, 3e6): (0.099, -0.039),  # Green's K-S-level friction: +7.2 % on NeuralFoil's U_e
    (4.0, 1e6): (0.012, 0.028),
    (4.0, 3e6): (0.060, 0.006),
}
GOALS_MET = {(0.0, 1e6), (4.0, 1e6), (4.0, 3e6)}


@pytest.mark.parametrize(
    "alpha, re",
    [pytest.param(*k, marks=[] if k == (0.0, 1e6) else [pytest.mark.slow]) for k in MEASURED],
)
def test_naca0012_coupled_against_neuralfoil(alpha, re, panels0):
    case = next(
        r for r in json.loads(REF.read_text())["cases"]
        if r["alpha_deg"] == alpha and r["reynolds"] == re
    )  # fmt: skip
    p = panels0 if alpha == 0.0 else section_panels(alpha)
    r = coupled_section(alpha, re, panels=p, coupling="direct")
    cd_err, xtr_err = r.cd / case["cd"] - 1.0, r.xtr_upper - case["xtr_upper"]
    assert cd_err == pytest.approx(MEASURED[alpha, re][0], abs=0.01)
    assert xtr_err == pytest.approx(MEASURED[alpha, re][1], abs=0.01)
    assert r.upper.attached and r.lower.attached
    if (alpha, re) in GOALS_MET:
        assert abs(cd_err) < 0.10 and abs(xtr_err) < 0.05


def test_re_1e5_bubble_still_long_with_the_direct_coupling(panels0):
    # at Re 1e5 the directly coupled bubble does not reattach on either surface (Thwaites'
    # march cannot pass the separation): no drag figure, reported as such; the
    # quasi-simultaneous coupling computes it (test_viscous_interaction_qs.py)
    r = coupled_section(0.0, 1e5, panels=panels0, coupling="direct")
    assert "bubble_not_reattached" in r.upper.flags and np.isnan(r.cd)
