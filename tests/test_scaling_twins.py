"""The laws are written once: the numba twins in solver/laws/scaling.py equal the numpy laws, and
the surrogate's kernels and the cruise scan evaluate them (no third copy of a formula)."""

from __future__ import annotations

import inspect

import numba as nb
import numpy as np
import pytest

import solver.laws.cruise
import solver.surrogate.integrator
import solver.surrogate.model
from solver.laws.scaling import (
    EXPERIMENTAL,
    NUMERICAL,
    gamma,
    phi2,
    power_coefficient,
    power_law_x,
    power_law_x_nb,
    thrust_coefficient,
    thrust_law,
    thrust_law_nb,
)

K = np.geomspace(0.05, 20.0, 41)
AMPLITUDES = np.linspace(0.1, 1.2, 12)
ASPECT_RATIOS = np.array([1.0, 1.5, 2.0, 4.0, 8.0, 100.0, 1000.0])


def ratios(ar):
    return ar / (ar + 1.0), (ar + 1.0) / (ar + 2.0), (ar + 1.0) / ar


@nb.njit
def thrust_grid_nb(phi, amps, ars, c):
    out = np.empty((phi.size, amps.size, ars.size))
    for i in range(phi.size):
        for j in range(amps.size):
            for m in range(ars.size):
                ar = ars[m]
                am, circ, inv_am = ar / (ar + 1.0), (ar + 1.0) / (ar + 2.0), (ar + 1.0) / ar
                out[i, j, m] = thrust_law_nb(phi[i], amps[j], am, circ, inv_am, c[0], c[1], c[2])
    return out


@nb.njit
def power_grid_nb(x, amps, g, ars, c):
    out = np.empty((x.size, amps.size, ars.size))
    for i in range(x.size):
        for j in range(amps.size):
            for m in range(ars.size):
                ar = ars[m]
                am, circ = ar / (ar + 1.0), (ar + 1.0) / (ar + 2.0)
                out[i, j, m] = power_law_x_nb(x[i], amps[j], g[i, j, m], am, circ, c[3], c[4], c[5])
    return out


@pytest.mark.parametrize("coeffs", [NUMERICAL, EXPERIMENTAL])
def test_thrust_twin_equals_numpy_law_on_a_grid(coeffs):
    k, a, ar = np.meshgrid(K, AMPLITUDES, ASPECT_RATIOS, indexing="ij")
    exact = thrust_coefficient(k, a, ar, coeffs)
    twin = thrust_grid_nb(phi2(K), AMPLITUDES, ASPECT_RATIOS, coeffs.as_array())
    np.testing.assert_allclose(twin, exact, rtol=1e-13, atol=1e-14)
    # the numpy form of the shared source is the law itself, bit for bit
    am, circ, inv_am = ratios(ar)
    same = thrust_law(phi2(k), a, am, circ, inv_am, coeffs.c1, coeffs.c2, coeffs.c3)
    np.testing.assert_array_equal(same, exact)


@pytest.mark.parametrize("coeffs", [NUMERICAL, EXPERIMENTAL])
def test_power_twin_equals_numpy_law_on_a_grid(coeffs):
    k, a, ar = np.meshgrid(K, AMPLITUDES, ASPECT_RATIOS, indexing="ij")
    st = k * a
    x = 1.0 / k
    g = gamma(k, st, ar)
    exact = x * power_coefficient(k, st, ar, coeffs)  # x C_P
    twin = power_grid_nb(1.0 / K, AMPLITUDES, g, ASPECT_RATIOS, coeffs.as_array())
    np.testing.assert_allclose(twin, exact, rtol=1e-12, atol=1e-14)
    am, circ, _ = ratios(ar)
    np.testing.assert_allclose(
        power_law_x(x, a, g, am, circ, coeffs.c4, coeffs.c5, coeffs.c6), exact, rtol=1e-13
    )


def test_power_law_x_is_finite_at_rest():
    """At U = 0 (x = 0) the x-form has the finite limit the surrogate integrates from."""
    value = power_law_x(0.0, 0.4, 1.0, 2 / 3, 3 / 4, NUMERICAL.c4, NUMERICAL.c5, NUMERICAL.c6)
    assert np.isfinite(value) and value > 0


def test_no_other_copy_of_the_laws():
    """The cruise scan and the surrogate kernels call the shared laws, not their own copy."""
    cruise_src = inspect.getsource(solver.laws.cruise)
    surrogate_src = inspect.getsource(solver.surrogate.model)
    ode_src = inspect.getsource(solver.surrogate.integrator)  # the surrogate's forces live here
    assert "thrust_law(" in cruise_src
    assert "thrust_law_nb(" in ode_src and "power_law_x_nb(" in ode_src
    for src in (cruise_src, surrogate_src, ode_src):
        assert "c.c2 * phi2" not in src and "c[1] * p[_CIRC]" not in src
        assert "c[4] * gks" not in src
