"""Validation of solver/laws/theory.py against independent derivations.

* Garrick (1936) thrust and power for a flat plate pitching about its leading edge, derived
  here from scratch: Theodorsen's lift and moment (1935) with C(kappa) from Bessel functions,
  Garrick's leading-edge suction, and the time averages of complex harmonic amplitudes.
* Helmbold's lift slope against the textbook form a0 / (sqrt(1 + (a0/(pi AR))^2) +
  a0/(pi AR)) and its slender-wing / lifting-line limits.
* The thickness-corrected lift slope against the exact Joukowski coefficient 4/(3 sqrt 3).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import j0, j1, y0, y1

from solver.laws.theory import garrick_leading_edge, helmbold_lift_slope, thick_airfoil_lift_slope


def theodorsen_bessel(kappa):
    """C(kappa) = F + iG from J0, J1, Y0, Y1 (Theodorsen 1935)."""
    J0, J1, Y0, Y1 = j0(kappa), j1(kappa), y0(kappa), y1(kappa)
    den = (J1 + Y0) ** 2 + (Y1 - J0) ** 2
    return (J1 * (J1 + Y0) + Y1 * (Y1 - J0)) / den + 1j * (-(Y1 * Y0 + J1 * J0) / den)


def garrick_reference(k, pivot=-1.0):
    """Mean thrust and power coefficients of a pitching plate from Theodorsen's theory.

    Unit chord c, b = c/2, U = 1, rho = 1, alpha = Re(alpha0 exp(i w t)) with w = 2 pi f,
    f = k U / c, pivot ``a`` in semichords (-1: leading edge). Lift L (up), moment M about
    the pivot (nose up), suction S = pi rho b s^2 with s = (sqrt2/2)(2 C Q - b alpha_dot),
    Q = U alpha + b (1/2 - a) alpha_dot. Thrust = S - L alpha, power = -M alpha_dot.
    Normalised as C_T = T/(rho c f^2 A^2), C_P = P/(rho c f^2 A^2 U) with A = 2 c alpha0.
    """
    c, b, U, rho, a = 1.0, 0.5, 1.0, 1.0, pivot
    f = k * U / c
    w = 2 * np.pi * f
    kappa = w * b / U
    alpha = 1e-3 + 0j
    alpha_d = 1j * w * alpha
    alpha_dd = -(w**2) * alpha
    C = theodorsen_bessel(kappa)
    Q = U * alpha + b * (0.5 - a) * alpha_d
    lift = np.pi * rho * b**2 * (U * alpha_d - b * a * alpha_dd) + 2 * np.pi * rho * U * b * C * Q
    moment = (
        np.pi * rho * b**2 * (-U * b * (0.5 - a) * alpha_d - b**2 * (1 / 8 + a * a) * alpha_dd)
        + 2 * np.pi * rho * U * b**2 * (a + 0.5) * C * Q
    )
    s = np.sqrt(2) / 2 * (2 * C * Q - b * alpha_d)

    def mean(x, y):
        return 0.5 * np.real(x * np.conj(y))

    thrust = np.pi * rho * b * mean(s, s) - mean(lift, alpha)
    power = -mean(moment, alpha_d)
    A = 2 * c * abs(alpha)
    return thrust / (rho * c * f**2 * A**2), power / (rho * c * f**2 * A**2 * U)


K_VALUES = [0.05, 0.1, 0.2, 0.27, 0.5, 0.8, 1.0, 1.35, 2.0, 5.0, 20.0, 100.0]


@pytest.mark.parametrize("k", K_VALUES)
def test_garrick_matches_theodorsen_derivation(k):
    c_t_ref, c_p_ref = garrick_reference(k)
    c_t, c_p = garrick_leading_edge(k)
    assert c_t == pytest.approx(c_t_ref, rel=1e-10, abs=1e-12)
    assert c_p == pytest.approx(c_p_ref, rel=1e-10)


def test_garrick_broadcasts():
    k = np.array([[0.3, 0.6], [1.0, 3.0]])
    c_t, c_p = garrick_leading_edge(k)
    assert c_t.shape == c_p.shape == (2, 2)
    for idx in np.ndindex(k.shape):
        ref = garrick_reference(k[idx])
        assert c_t[idx] == pytest.approx(ref[0], rel=1e-10)
        assert c_p[idx] == pytest.approx(ref[1], rel=1e-10)


def test_garrick_high_frequency_limits():
    c_t, c_p = garrick_leading_edge(np.array([1e4, 1e6]))
    np.testing.assert_allclose(c_t, 9 * np.pi**3 / 128, rtol=1e-4)
    np.testing.assert_allclose(c_p, 9 * np.pi**3 / 64, rtol=1e-4)
    # efficiency tends to 1/2 (Garrick)
    np.testing.assert_allclose(c_t / c_p, 0.5, rtol=1e-4)
    # the approach is monotone: the 1e6 value is closer than the 1e4 one
    assert abs(c_t[1] - 9 * np.pi**3 / 128) < abs(c_t[0] - 9 * np.pi**3 / 128)


def test_garrick_energy_balance():
    """P = T U + wake energy flux >= T U, i.e. C_P >= C_T, and C_P > 0."""
    k = np.geomspace(0.02, 200, 200)
    c_t, c_p = garrick_leading_edge(k)
    assert np.all(c_p > 0)
    assert np.all(c_p >= c_t)
    eta = c_t / c_p
    assert np.all(eta[c_t > 0] < 1)


def test_garrick_thrust_drag_crossover():
    """Leading-edge pitching makes drag at low k and thrust at high k; the crossover k_c
    found from the independent derivation (k_c = 0.2017, kappa_c = pi k_c = 0.634) is the
    root of the implementation too."""
    k_c = brentq(lambda k: garrick_reference(k)[0], 0.1, 0.4, xtol=1e-13)
    assert k_c == pytest.approx(0.20169, abs=1e-4)
    k_code = brentq(lambda k: float(garrick_leading_edge(k)[0]), 0.1, 0.4, xtol=1e-13)
    assert k_code == pytest.approx(k_c, abs=1e-10)
    assert garrick_leading_edge(0.9 * k_c)[0] < 0 < garrick_leading_edge(1.1 * k_c)[0]
    # drag grows without bound as k -> 0 (phi2 ~ -1/(2 k))
    assert garrick_leading_edge(1e-3)[0] < -1e3


@pytest.mark.parametrize("bad", [0.0, -0.5, np.nan])
def test_garrick_rejects_bad_k(bad):
    with pytest.raises(ValueError):
        garrick_leading_edge(bad)


# ---------------------------------------------------------------------------- lift slopes
def helmbold_textbook(ar, a0=2 * np.pi):
    """Anderson's form: a = a0 / (sqrt(1 + (a0/(pi AR))^2) + a0/(pi AR))."""
    r = a0 / (np.pi * ar)
    return a0 / (np.sqrt(1 + r * r) + r)


@pytest.mark.parametrize("ar", [0.5, 1.0, 2.0, 4.0, 6.0, 12.0, 1000.0])
@pytest.mark.parametrize("a0", [2 * np.pi, 6.8635])
def test_helmbold_textbook_form(ar, a0):
    assert helmbold_lift_slope(ar, a0) == pytest.approx(helmbold_textbook(ar, a0), rel=1e-13)


def test_helmbold_known_value_and_limits():
    # AR = 6, thin airfoil: 2 pi 6 / (2 + sqrt(40))
    assert helmbold_lift_slope(6.0) == pytest.approx(4.528664, rel=1e-6)
    assert helmbold_lift_slope(np.inf) == 2 * np.pi
    # slender-wing limit pi AR / 2
    assert helmbold_lift_slope(1e-6) == pytest.approx(np.pi * 1e-6 / 2, rel=1e-5)
    # large AR: elliptic lifting line a0 / (1 + a0/(pi AR)) to O(1/AR^2)
    for ar in (100.0, 1000.0):
        lifting_line = 2 * np.pi / (1 + 2 / ar)
        diff = abs(helmbold_lift_slope(ar) - lifting_line)
        assert diff < 2 * np.pi * 4 / ar**2
    # monotone in AR
    slopes = helmbold_lift_slope(np.geomspace(0.1, 1e4, 50))
    assert np.all(np.diff(slopes) > 0)


def test_helmbold_rejects_bad_ar():
    with pytest.raises(ValueError):
        helmbold_lift_slope(0.0)
    with pytest.raises(ValueError):
        helmbold_lift_slope(-1.0)


def test_thick_airfoil_slope_matches_joukowski():
    """Joukowski: C_L = 2 pi (1 + 4/(3 sqrt 3) t/c) sin(alpha) to first order in t/c."""
    for t in (0.0, 0.06, 0.12, 0.18):
        exact = 2 * np.pi * (1 + 4 / (3 * np.sqrt(3)) * t)
        assert thick_airfoil_lift_slope(t) == pytest.approx(exact, rel=1e-4)
    assert thick_airfoil_lift_slope(0.12) == pytest.approx(6.8638, abs=1e-4)
    with pytest.raises(ValueError):
        thick_airfoil_lift_slope(-0.01)
    with pytest.raises(ValueError):
        thick_airfoil_lift_slope(1.0)
