"""Steady panel method: sphere, symmetry, rectangular-wing lift slopes, bad input."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from solver.bem import BodySystem, solve_steady, steady_wing
from solver.laws.theory import helmbold_lift_slope, thick_airfoil_lift_slope
from solver.panel.geometry import Resolution, sphere_mesh

A0_THICK = thick_airfoil_lift_slope(0.12)  # 2 pi (1 + 0.77 t/c) = 6.86 per rad


def _sphere_cp_error(n_theta):
    m = sphere_mesh(n_theta, 2 * n_theta)
    system = BodySystem.from_mesh(m)
    # Onset along the polar axis: the pole fans are stagnation points (see note in the
    # report: with cross-flow the thin pole triangles make the azimuthal difference first
    # order there, while every other ring stays second order).
    _, _, _, cp = solve_steady(system, np.array([0.0, 0.0, 1.0]))
    cos_t = m.centroids[:, 2] / np.linalg.norm(m.centroids, axis=1)
    exact = 1.0 - 2.25 * (1.0 - cos_t**2)  # 1 - 9/4 sin^2(theta)
    return float(np.max(np.abs(cp - exact)))


def test_sphere_cp_one_percent_and_converging():
    e10, e20 = _sphere_cp_error(10), _sphere_cp_error(20)
    assert e20 <= 0.01, e20  # 800 panels: measured 0.0076
    assert e20 < e10 / 3  # second order: measured ratio 3.6


@pytest.mark.slow
def test_sphere_cp_fine():
    e40 = _sphere_cp_error(40)  # 3200 panels: measured 0.0019
    assert e40 < _sphere_cp_error(20) / 3 and e40 < 0.0025


def test_zero_lift_at_zero_incidence():
    r = steady_wing(2.0, 0.0, "coarse")
    assert abs(r.CL) < 1e-10 and abs(r.CM) < 1e-10
    np.testing.assert_allclose(r.mu_wake, 0.0, atol=1e-12)


def test_cp_antisymmetric_in_alpha():
    rp = steady_wing(2.0, 5.0, "coarse")
    rm = steady_wing(2.0, -5.0, "coarse")
    m = rp.mesh
    mirror = m.centroids * np.array([1.0, -1.0, 1.0])
    _, j = cKDTree(m.centroids).query(mirror)
    assert np.all(j[j] == np.arange(m.n_panels))
    np.testing.assert_allclose(rp.cp, rm.cp[j], atol=1e-10)
    assert np.isclose(rp.CL, -rm.CL, rtol=1e-10) and rp.CL > 0
    # and spanwise symmetry
    _, k = cKDTree(m.centroids).query(m.centroids * np.array([1.0, 1.0, -1.0]))
    np.testing.assert_allclose(rp.cp, rp.cp[k], atol=1e-10)


def test_two_dimensional_limit_coarse():
    # AR = 1000: the lift slope is the 2D thick-airfoil value to within the Helmbold tip
    # loss (0.2 %) and the coarse chordwise resolution (16 panels per side).
    r = steady_wing(1000.0, 4.0, "coarse")
    slope = r.CL / np.deg2rad(4.0)
    assert abs(slope / A0_THICK - 1) < 0.015, slope
    assert abs(r.CM / r.CL - 0.25) < 0.02  # aerodynamic centre at the quarter chord


def test_paper_preset_ar2():
    r = steady_wing(2.0, 4.0, "paper")
    slope = r.CL / np.deg2rad(4.0)
    ref = float(helmbold_lift_slope(2.0, A0_THICK))
    assert abs(slope / ref - 1) < 0.03, (slope, ref)
    # Kutta-Joukowski lift of the wake circulation agrees with the pressure integral
    assert abs(r.CL_kj / r.CL - 1) < 0.03
    # induced drag ~ CL^2 / (pi AR e) with a span efficiency near one
    e = r.CL**2 / (np.pi * 2.0 * r.CDi)
    assert 0.85 < e < 1.1


def _slope(ar, nc, ns, nt=4):
    return steady_wing(ar, 4.0, Resolution(nc, ns, nt)).CL / np.deg2rad(4.0)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ar", "tol"),
    [(1.0, 0.05), (2.0, 0.05), (4.0, 0.08), (8.0, 0.08), (1000.0, 0.01)],
)
def test_lift_slope_convergence_and_reference(ar, tol):
    # Spanwise doubling (n_chord 40): the differences shrink ~2x per doubling (first
    # order in the strip width), so a Richardson step gives the converged slope;
    # chordwise doubling (n_span 20) changes it by < 1 %.
    # Reference: Helmbold with the thickness-corrected a0. Helmbold is an interpolation
    # between lifting-line and slender-wing limits; an independent thin flat-plate vortex
    # lattice (uniform spacing, extrapolated) lies 6-7 % below thin Helmbold at AR 4 and
    # 8 as well, so the measured -7 % there is the formula's, hence the 8 % bound.
    # At AR = 1000 the reference is the 2D thick-airfoil slope itself.
    s10, s20, s40 = (_slope(ar, 40, n) for n in (10, 20, 40))
    c20, c80 = _slope(ar, 20, 20), _slope(ar, 80, 20)
    assert abs(c80 / s20 - 1) < 0.01 and abs(c20 / s20 - 1) < 0.02
    d1, d2 = s20 - s10, s40 - s20
    converged = s40 + d2 if ar < 1000 else s40
    if ar < 1000:
        assert 1.3 < d1 / d2 < 3.5, (d1, d2)
    ref = float(helmbold_lift_slope(ar, A0_THICK)) if ar < 1000 else A0_THICK
    assert abs(converged / ref - 1) < tol, (converged, ref)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"aspect_ratio": 0.0, "alpha_deg": 2.0}, "aspect_ratio"),
        ({"aspect_ratio": -1.0, "alpha_deg": 2.0}, "aspect_ratio"),
        ({"aspect_ratio": 2.0, "alpha_deg": float("nan")}, "alpha_deg"),
        ({"aspect_ratio": 2.0, "alpha_deg": 2.0, "resolution": "ultra"}, "unknown resolution"),
        ({"aspect_ratio": 2.0, "alpha_deg": 2.0, "resolution": Resolution(4, 2, 1)}, None),
    ],
)
def test_bad_input(kwargs, match):
    if match is None:  # the minimum resolution is accepted
        assert np.isfinite(steady_wing(**kwargs).CL)
        return
    with pytest.raises(ValueError, match=match):
        steady_wing(**kwargs)


def test_resolution_too_small():
    with pytest.raises(ValueError, match="too small"):
        steady_wing(2.0, 2.0, Resolution(2, 4))


# ---------------------------------------------------------------------------------------
# Kutta conditions
# ---------------------------------------------------------------------------------------


def test_kutta_operator_panel_is_the_trailing_edge_jump():
    from solver.bem import kutta_operator
    from solver.panel.geometry import wing_mesh

    m = wing_mesh(2.0, "coarse")
    mu = np.random.default_rng(0).normal(size=m.n_panels)
    np.testing.assert_allclose(kutta_operator(m, "panel") @ mu, mu[m.te_upper] - mu[m.te_lower])
    with pytest.raises(ValueError, match="kutta"):
        kutta_operator(m, "implicit")


def test_kutta_operator_extrapolation_is_exact_for_linear_fields():
    # mu = a + b s on each side (s the distance from the strip's trailing-edge midpoint
    # along the last two centroids): the extrapolated jump is a_upper - a_lower exactly
    from solver.bem import kutta_operator
    from solver.panel.geometry import wing_mesh

    m = wing_mesh(2.0, Resolution(12, 6, 2, chordwise="half_cosine"))
    te = m.vertices[m.te_vertices]
    mid = 0.5 * (te[:-1] + te[1:])
    mu = np.zeros(m.n_panels)
    a_u, a_l, b_u, b_l = 0.7, -0.2, 3.0, -5.0
    for first, second, a, b in (
        (m.te_upper, m.neighbours[m.te_upper, 0], a_u, b_u),
        (m.te_lower, m.neighbours[m.te_lower, 1], a_l, b_l),
    ):
        s1 = np.linalg.norm(m.centroids[first] - mid, axis=1)
        s2 = s1 + np.linalg.norm(m.centroids[second] - m.centroids[first], axis=1)
        mu[first], mu[second] = a + b * s1, a + b * s2
    np.testing.assert_allclose(kutta_operator(m, "extrapolated") @ mu, a_u - a_l, atol=1e-12)


def test_extrapolated_kutta_removes_the_long_te_panel_error():
    # 2D limit, half-cosine spacing (trailing-edge panels ~ pi c / 2N long), against the
    # cosine mesh at N = 64 (independent discretisation of the same wing). Measured: jump
    # at the panel centroids -3.3 % / -2.5 % at N = 16 / 32 (first-order, slow);
    # extrapolated to the trailing edge +3.6 % / +1.3 % (shrinks ~3x per doubling)
    ref = steady_wing(1000.0, 4.0, Resolution(64, 6, 2)).CL
    err = {}
    for n in (16, 32):
        half = Resolution(n, 6, 2, chordwise="half_cosine")
        err["panel", n] = steady_wing(1000.0, 4.0, half, kutta="panel").CL / ref - 1
        err["extra", n] = steady_wing(1000.0, 4.0, half).CL / ref - 1  # default: extrapolated
    assert abs(err["extra", 32]) < abs(err["panel", 32]), err
    assert abs(err["extra", 32]) < 0.5 * abs(err["extra", 16]), err
    assert abs(err["panel", 32]) > 0.6 * abs(err["panel", 16]), err
    assert abs(err["extra", 32]) < 0.015, err
