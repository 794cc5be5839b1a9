"""The numba boundary layer march (solver/viscous/boundary_layer_nb.py) against the scipy version.

Tolerances: each test asserts the accuracy band (1 % Blasius, 1 % Howarth separation,
2 % turbulent Cf, 3 % trailing-edge theta) and, tighter, the twin agreement measured when
the kernel was written (the laminar part is the same arithmetic: ~1e-15; Head's equations
by fixed-step RK4 against scipy's adaptive RK45 at rtol 1e-7: < 1e-4), so a drift of the
kernel away from the scipy physics fails long before it reaches the issue's bands.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from solver.viscous.boundary_layer import solve_surface
from solver.viscous.boundary_layer_nb import (
    ATTACHED_LAMINAR,
    SEPARATED,
    TURBULENT,
    march_surface,
    solve_surface_nb,
)
from solver.viscous.pchip_nb import pchip_slopes as _pchip_slopes

NU = 1.0e-6
#: The first model (Michel transition, Head): its regression values are kept
FIRST_MODEL = {"transition": "michel", "closure": "head", "correlation": "cebeci_bradshaw"}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest relative difference where b is finite and non-zero."""
    m = np.isfinite(b) & (b != 0.0)
    return float(np.max(np.abs(a[m] / b[m] - 1.0)))


def _same_layer(nb, bl, rtol: float) -> None:
    """Kernel result ``nb`` equals scipy's SurfaceBL ``bl``: states, locations, arrays."""
    assert np.array_equal(np.isnan(nb.theta), np.isnan(bl.theta))
    assert np.array_equal(nb.cf == 0.0, bl.Cf == 0.0)
    assert _rel(nb.theta, bl.theta) < rtol and _rel(nb.h, bl.H) < rtol
    assert _rel(nb.cf, bl.Cf) < 2.0 * rtol
    for got, want in ((nb.s_transition, bl.s_transition), (nb.s_separation, bl.s_separation)):
        assert np.isnan(got) if want is None else abs(got / want - 1.0) < rtol


def test_pchip_slopes_are_scipys():
    rng = np.random.default_rng(3)
    for n in (3, 4, 9, 40):
        s = np.cumsum(rng.uniform(0.1, 2.0, n))
        u = rng.uniform(0.0, 2.0, n)
        d = np.empty(n)
        _pchip_slopes(s, u, d)
        assert np.allclose(d, PchipInterpolator(s, u).derivative()(s), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("n", [21, 201])
def test_blasius_flat_plate(n):
    # Blasius: Cf sqrt(Re_x) = 0.664. Thwaites with the Cebeci-Bradshaw l(0) = 0.22 gives
    # 0.44 / sqrt(0.45) = 0.6559 (-1.2 %, the method's own error, see
    # tests/test_boundary_layer.py); with White's fit 0.6700 (+0.9 %): the 1 % band of
    # accuracy is met with correlation="white", and both are scipy's numbers to 1e-12.
    s = np.linspace(0.0, 1.0, n)
    u = np.ones_like(s)
    for corr, own, tol in (("cebeci_bradshaw", 0.44 / np.sqrt(0.45), 0.013), ("white", None, 0.01)):
        nb = solve_surface_nb(s, u, NU, correlation=corr)
        bl = solve_surface(s, u, NU, correlation=corr)
        val = nb.cf[1:] * np.sqrt(s[1:] / NU)
        assert abs(val[-1] / 0.664 - 1.0) < tol
        if own is not None:
            assert np.allclose(val, own, rtol=1e-6)
        assert np.allclose(nb.cf, bl.Cf, rtol=1e-12) and np.allclose(nb.theta, bl.theta)
        assert nb.state == ATTACHED_LAMINAR and np.isnan(nb.s_transition)
        assert np.isinf(nb.cf[0])  # tau ~ s^-1/2 at the sharp leading edge, as scipy's


@pytest.mark.parametrize("n", [25, 1201])
def test_howarth_retarded_flow(n):
    # U_e = 1 - x/8: Thwaites separates at x = 8 (1 - 2.2^(-1/6)) = 0.985 (exact 0.959)
    x = np.linspace(0.0, 1.2, n)
    u = 1.0 - x / 8.0
    nb = solve_surface_nb(x, u, 1.0e-5)
    bl = solve_surface(x, u, 1.0e-5)
    assert nb.state == SEPARATED and np.isnan(nb.s_transition)
    assert abs(nb.s_separation / bl.s_separation - 1.0) < 0.01
    assert abs(nb.s_separation / bl.s_separation - 1.0) < 1e-12
    past = x > nb.s_separation
    assert past.any() and np.all(nb.cf[past] == 0.0)
    assert np.all(np.isnan(nb.theta[past])) and np.all(np.isnan(nb.h[past]))
    _same_layer(nb, bl, 1e-12)


@pytest.mark.parametrize("coarse", [False, True])
def test_turbulent_flat_plate(coarse):
    # tripped at Re_x = 3e4, Head + Ludwieg-Tillmann to Re_x = 1e7
    s = np.r_[0.0, np.geomspace(1e-5, 10.0, 24 if coarse else 600)]
    u = np.ones_like(s)
    nb = solve_surface_nb(s, u, NU, trip=0.03, **FIRST_MODEL)
    bl = solve_surface(s, u, NU, trip=0.03, **FIRST_MODEL)
    assert nb.state == TURBULENT and nb.s_transition == 0.03
    m = (s / NU >= 1e6) & (s / NU <= 1e7)
    assert m.sum() >= 3
    err = _rel(nb.cf[m], bl.Cf[m])
    assert err < 0.02 and err < 1e-4  # measured 1e-7 (600 stations), 1e-5 (24)
    _same_layer(nb, bl, 5e-5)


def _naca0012_upper(nc: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, s, U_e of the 2D NACA 0012 at 0 deg, ``nc`` panels a side (c = 0.1 m, 1 m/s)."""
    from solver.panel.edge_velocity import naca0012_edge_velocity

    return naca0012_edge_velocity(nc)


@pytest.fixture(scope="module")
def naca0012_lines():
    # 20 stations (20 panels a side: the coarse BEM case) and 188 (200 panels a side)
    return {n: _naca0012_upper(nc) for n, nc in ((20, 20), (188, 200))}


@pytest.mark.parametrize("n", [20, 188])
def test_naca0012_free_transition(naca0012_lines, n):
    x, s, u = naca0012_lines[n]
    assert s.size == n
    for re in (1e5, 3e5, 1e6, 3e6):
        nu = 0.1 / re
        nb = solve_surface_nb(s, u, nu, **FIRST_MODEL)
        bl = solve_surface(s, u, nu, **FIRST_MODEL)
        if re < 5e5:  # Thwaites separates (x/c 0.61) before Michel transitions
            assert nb.state == SEPARATED and bl.separation == "laminar"
            assert abs(np.interp(nb.s_separation, s, x) / 0.1 - 0.613) < 0.01
            _same_layer(nb, bl, 1e-12)
        else:
            assert nb.state == TURBULENT and bl.attached
            assert abs(nb.theta[-1] / bl.theta[-1] - 1.0) < 0.03
            assert abs(nb.theta[-1] / bl.theta[-1] - 1.0) < 1e-4  # measured <= 3e-5
            _same_layer(nb, bl, 2e-4)


def test_tripped(naca0012_lines):
    # Re 3e5 tripped at x/c = 0.3, ahead of the laminar separation at 0.61: attached
    for n in (20, 188):
        x, s, u = naca0012_lines[n]
        trip = float(np.interp(0.03, x, s))
        nb = solve_surface_nb(s, u, 0.1 / 3e5, trip=trip, **FIRST_MODEL)
        bl = solve_surface(s, u, 0.1 / 3e5, trip=trip, **FIRST_MODEL)
        assert nb.state == TURBULENT and nb.s_transition == trip and bl.attached
        assert abs(nb.theta[-1] / bl.theta[-1] - 1.0) < 1e-4
        _same_layer(nb, bl, 2e-4)
        # a trip behind the last station changes nothing; one on a station keeps its values
        late = solve_surface_nb(s, u, 0.1 / 3e5, trip=s[-1] * 1.5, **FIRST_MODEL)
        assert late.state == SEPARATED and np.isnan(late.s_transition)
        k = n // 3
        on = solve_surface_nb(s, u, 0.1 / 3e5, trip=float(s[k]), **FIRST_MODEL)
        free = solve_surface_nb(s, u, 0.1 / 3e5, **FIRST_MODEL)
        assert on.s_transition == s[k] and on.theta[k] == free.theta[k]
        _same_layer(on, solve_surface(s, u, 0.1 / 3e5, trip=float(s[k]), **FIRST_MODEL), 2e-4)


@pytest.mark.parametrize("n", [21, 301])
def test_turbulent_separation(n):
    # U_e = 1 - x/4 tripped at x = 0.05: Head reaches H = 2.4 at x = 1.85
    x = np.linspace(0.0, 3.0, n)
    u = 1.0 - x / 4.0
    nb = solve_surface_nb(x, u, NU, trip=0.05, **FIRST_MODEL)
    bl = solve_surface(x, u, NU, trip=0.05, **FIRST_MODEL)
    assert nb.state == SEPARATED and bl.separation == "turbulent"
    assert abs(nb.s_separation / bl.s_separation - 1.0) < 0.01
    assert abs(nb.s_separation / bl.s_separation - 1.0) < 1e-5  # measured 5e-7
    past = x > nb.s_separation
    assert past.any() and np.all(nb.cf[past] == 0.0) and np.all(np.isnan(nb.theta[past]))
    assert np.all(np.isfinite(nb.theta[~past]))
    _same_layer(nb, bl, 1e-4)


def test_start_variants():
    # Hiemenz U = a s: theta^2 = 0.075 nu / a everywhere; a stagnation point and a sharp
    # edge at s[0] > 0; the kernel called directly writes the same arrays
    s = np.linspace(0.0, 0.01, 51)
    nb = solve_surface_nb(s, 20.0 * s, NU)
    assert np.allclose(nb.theta, np.sqrt(0.075 * NU / 20.0), rtol=1e-6) and nb.cf[0] == 0.0
    for s0, u0 in ((0.002, 0.0), (0.002, 1.0)):
        s = np.linspace(s0, 0.5, 30)
        u = np.r_[u0, 1.0 + 0.2 * s[1:]]
        nb = solve_surface_nb(s, u, NU)
        _same_layer(nb, solve_surface(s, u, NU), 1e-12)
        out = np.empty((3, s.size))
        state, s_tr, s_sep = march_surface(s, u, NU, np.inf, out[0], out[1], out[2])
        assert (state, np.isnan(s_tr), np.isnan(s_sep)) == (nb.state, True, True)
        assert np.array_equal(out, np.array([nb.cf, nb.theta, nb.h]))
    # scipy refuses a stagnation point whose PCHIP end slope is clipped to 0; the kernel
    # takes the first chord's slope there instead (finite theta, no exception in a loop)
    s = np.array([0.0, 0.01, 0.02, 0.03, 0.05])
    nb = solve_surface_nb(s, np.array([0.0, 0.1, 0.6, 0.7, 0.8]), NU)
    assert np.isclose(nb.theta[0], np.sqrt(0.075 * NU / 10.0)) and np.all(np.isfinite(nb.theta))


# the bad-viscosity and bad-array cases run on both solvers in tests/test_boundary_layer.py


def test_bad_first_speed():
    """A negative edge speed at the first station (the stagnation point's own): refused."""
    with pytest.raises(ValueError):
        solve_surface_nb(np.array([0.0, 0.1, 0.2, 0.3]), np.array([-1.0, 1.0, 1.0, 1.0]), NU)


def test_bad_options():
    s = np.linspace(0.0, 1.0, 11)
    u = np.ones_like(s)
    for trip in (np.nan, np.inf, -0.1, "x", 0.0):  # 0.0: theta = 0 at a sharp leading edge
        with pytest.raises(ValueError):
            solve_surface_nb(s, u, NU, trip=trip)
    with pytest.raises(ValueError):
        solve_surface_nb(s, u, NU, correlation="nope")
    with pytest.raises(ValueError, match="theta = 0"):  # the kernel's own guard
        march_surface(s, u, NU, 0.0, np.empty(11), np.empty(11), np.empty(11))
