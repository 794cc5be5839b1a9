"""Validation of solver/laws/cruise.py: self-propelled cruise on the scaling laws.

The thrust-drag balance is checked with a reference thrust law written here from the
paper (Theodorsen from Bessel functions at kappa = pi k), and the least-power gait against
a brute-force search over a dense (f, A*) grid with an independently solved cruise k(A*).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from scipy.special import j0, j1, y0, y1

from solver.laws.cruise import cruise, cruise_reduced_frequency, optimal_gait, speed_range
from solver.laws.scaling import (
    EXPERIMENTAL,
    NUMERICAL,
    ScalingCoefficients,
    power_coefficient,
    thrust_coefficient,
)

PAPER_AR = (1.0, 1.5, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 1000.0)
PAPER_AMP = (0.2, 0.3, 0.4, 0.5, 0.6)
PAPER_LI = (0.05, 0.1, 0.15)
CHORD = 0.1
RHO = 1000.0


def phi2_ref(k):
    kappa = np.pi * np.asarray(k, dtype=float)
    J0, J1, Y0, Y1 = j0(kappa), j1(kappa), y0(kappa), y1(kappa)
    den = (J1 + Y0) ** 2 + (Y1 - J0) ** 2
    F = (J1 * (J1 + Y0) + Y1 * (Y1 - J0)) / den
    G = -(Y1 * Y0 + J1 * J0) / den
    return -(1.5 * F + F / kappa**2 - G / (2 * kappa) - (F**2 + G**2) * (1 / kappa**2 + 9 / 4))


def thrust_ref(k, A, AR, c):
    """C_T = [c1 + c2 phi2 (AR+1)/(AR+2) - c3 A* (AR+1)/AR] AR/(AR+1)."""
    if np.isinf(AR):
        return c.c1 + c.c2 * phi2_ref(k) - c.c3 * A
    return (c.c1 + c.c2 * phi2_ref(k) * (AR + 1) / (AR + 2) - c.c3 * A * (AR + 1) / AR) * (
        AR / (AR + 1)
    )


def residual_ref(k, A, AR, Li, c=NUMERICAL):
    """Net streamwise force over 1/2 rho S_p U^2: 2 St^2 C_T - Li."""
    return 2 * (k * A) ** 2 * thrust_ref(k, A, AR, c) - Li


def k_ref(A, AR, Li, c=NUMERICAL):
    """Largest root of the residual (the one reached accelerating from rest, k = inf)."""
    ks = np.geomspace(1e-2, 1e2, 801)
    res = residual_ref(ks, A, AR, Li, c)
    assert res[-1] > 0
    j = np.nonzero(res < 0)[0][-1]
    return brentq(lambda k: residual_ref(k, A, AR, Li, c), ks[j], ks[j + 1], xtol=1e-15)


# ------------------------------------------------------------------------------- cruise
def test_paper_grid_cruise():
    """All 135 cases of the paper's grid cruise inside its reported 0.27 <= k <= 1.35.

    Found: k from 0.2774 (AR=1000, A*=0.6, Li=0.05) to 1.3167 (AR=1, A*=0.2, Li=0.15);
    St from 0.115 to 0.313.
    """
    ks, sts = [], []
    for AR in PAPER_AR:
        for A in PAPER_AMP:
            for Li in PAPER_LI:
                cr = cruise(AR, A, Li)
                assert abs(residual_ref(cr.k, A, AR, Li)) < 1e-10
                assert cr.k == pytest.approx(k_ref(A, AR, Li), rel=1e-11)
                ks.append(cr.k)
                sts.append(cr.St)
    ks, sts = np.array(ks), np.array(sts)
    assert ks.size == 135
    assert 0.27 <= ks.min() and ks.max() <= 1.35
    assert ks.min() == pytest.approx(0.2774, abs=1e-4)
    assert ks.max() == pytest.approx(1.3167, abs=1e-4)
    assert 0.1 <= sts.min() and sts.max() <= 0.32


def test_cruise_state_is_consistent():
    AR, A, Li = 2.0, 0.4, 0.1
    cr = cruise(AR, A, Li)
    assert cr.St == pytest.approx(cr.k * A, rel=1e-15)
    assert cr.k_star == pytest.approx(cr.k / (1 + 4 * cr.St**2), rel=1e-15)
    assert cr.C_T == pytest.approx(Li / (2 * cr.St**2), rel=1e-10)
    assert cr.C_P == pytest.approx(float(power_coefficient(cr.k, cr.St, AR)), rel=1e-14)
    assert cr.efficiency == pytest.approx(cr.C_T / cr.C_P, rel=1e-15)
    assert 0 < cr.efficiency < 1
    assert cr.gamma > 1
    assert cr.coefficients == "numerical"


@pytest.mark.parametrize("f", [0.5, 1.0, 2.0, 2.5])
def test_cruise_dimensional_balance_and_speed(f):
    """At U = f c / k the dimensional thrust equals the body drag; U is proportional to f."""
    AR, A, Li = 4.0, 0.3, 0.1
    cr = cruise(AR, A, Li)
    U = cr.speed(f)
    assert U == pytest.approx(f * CHORD / cr.k, rel=1e-15)
    assert cr.speed(2 * f) == 2 * U
    s_p = AR * CHORD**2
    thrust = RHO * s_p * (f * A * CHORD) ** 2 * thrust_ref(f * CHORD / U, A, AR, NUMERICAL)
    drag = 0.5 * RHO * Li * s_p * U**2
    assert thrust == pytest.approx(drag, rel=1e-10)
    power = RHO * s_p * (f * A * CHORD) ** 2 * U * cr.C_P
    assert cr.power(f) == pytest.approx(power, rel=1e-14)
    # P = D U / eta
    assert cr.power(f) == pytest.approx(drag * U / cr.efficiency, rel=1e-9)


def test_cruise_takes_root_reached_from_rest():
    """Above the cruise k (slower swimming) net thrust is positive all the way to rest."""
    for AR, A, Li in [(1.0, 0.2, 0.15), (1000.0, 0.6, 0.05), (6.0, 0.4, 0.1)]:
        k = float(cruise_reduced_frequency(AR, A, Li))
        above = np.geomspace(k * (1 + 1e-9), 1e3, 3000)
        assert np.all(residual_ref(above, A, AR, Li) > 0)
        assert residual_ref(k * 0.99, A, AR, Li) < 0


def test_cruise_vectorised_and_2d_limit():
    amps = np.array([[0.2, 0.3], [0.5, 0.6]])
    ks = cruise_reduced_frequency(2.0, amps, 0.1)
    assert ks.shape == (2, 2)
    for idx in np.ndindex(amps.shape):
        assert ks[idx] == pytest.approx(k_ref(amps[idx], 2.0, 0.1), rel=1e-11)
    for A in PAPER_AMP:
        k_inf = cruise(np.inf, A, 0.1).k
        assert k_inf == pytest.approx(k_ref(A, np.inf, 0.1), rel=1e-11)
        k_1000 = cruise(1000.0, A, 0.1).k
        assert 0 < abs(k_1000 / k_inf - 1) < 3e-3


def test_no_cruise_raises():
    """c1 < 0 large enough: thrust negative at every k, no balance with drag."""
    never = ScalingCoefficients(-5.0, 3.214, 0.5904, 5.033, 17.34, 6.645, name="never")
    ks = np.geomspace(1e-3, 1e3, 200)
    assert np.all(thrust_ref(ks, 0.3, 2.0, never) < 0)
    with pytest.raises(ValueError, match="no cruise"):
        cruise(2.0, 0.3, 0.1, never)
    with pytest.raises(ValueError):
        cruise_reduced_frequency(2.0, [0.2, 0.3], 0.1, never)


@pytest.mark.parametrize(
    ("AR", "A", "Li"),
    [(0.0, 0.3, 0.1), (-1.0, 0.3, 0.1), (2.0, 0.0, 0.1), (2.0, 2.5, 0.1), (2.0, 0.3, 0.0),
     (2.0, 0.3, np.nan), (2.0, 0.3, -0.1)],
)  # fmt: skip
def test_cruise_rejects_bad_input(AR, A, Li):
    with pytest.raises(ValueError):
        cruise(AR, A, Li)


@settings(max_examples=40, deadline=None)
@given(
    A=st.floats(0.2, 0.6),
    Li=st.floats(0.05, 0.15),
    AR=st.floats(1.0, 1000.0),
    coeffs=st.sampled_from([NUMERICAL, EXPERIMENTAL]),
)
def test_cruise_property(A, Li, AR, coeffs):
    cr = cruise(AR, A, Li, coeffs)
    assert abs(residual_ref(cr.k, A, AR, Li, coeffs)) < 1e-10
    assert 0.1 < cr.k < 3.0
    assert 0 < cr.efficiency < 1
    # the paper: higher Lighthill number, slower swimmer (larger k)
    assert cruise(AR, A, 1.2 * Li, coeffs).k > cr.k


# --------------------------------------------------------------------------- optimal gait
BOUNDS = ((0.5, 2.5), (0.2, 0.6))


def brute_force(target, AR, Li, coeffs, bounds=BOUNDS, n_f=4001, n_a=401, tol=2.5e-4):
    """Best efficiency over grid points (f, A*) whose cruise speed is within tol of target.

    Returns the best grid efficiency and two margins: ``slack``, what relaxing the speed by
    ``tol`` can buy (tol times the largest |d eta / d ln k| along the cruise family), and
    ``step``, the largest change of eta between neighbouring grid amplitudes.
    """
    (f_lo, f_hi), (a_lo, a_hi) = bounds
    amps = np.linspace(a_lo, a_hi, n_a)
    ks = np.array([k_ref(a, AR, Li, coeffs) for a in amps])
    eta = thrust_coefficient(ks, amps, AR, coeffs) / power_coefficient(ks, ks * amps, AR, coeffs)
    freqs = np.geomspace(f_lo, f_hi, n_f)
    speed = freqs[None, :] * CHORD / ks[:, None]  # (n_a, n_f)
    ok = np.abs(speed / target - 1) <= tol
    assert ok.any()
    best = float(np.max(np.where(ok, eta[:, None], -np.inf)))
    slack = 1.5 * tol * float(np.max(np.abs(np.diff(eta) / np.diff(np.log(ks)))))
    step = float(np.max(np.abs(np.diff(eta))))
    return best, slack, step, amps, eta


def check_gait(gait, target, AR, Li, coeffs, bounds=BOUNDS):
    (f_lo, f_hi), (a_lo, a_hi) = bounds
    assert f_lo - 1e-9 <= gait.frequency <= f_hi + 1e-9
    assert a_lo - 1e-12 <= gait.amplitude <= a_hi + 1e-12
    cr = cruise(AR, gait.amplitude, Li, coeffs)
    assert cr.speed(gait.frequency) == pytest.approx(target, rel=1e-9)
    assert gait.speed == target
    assert gait.k == pytest.approx(k_ref(gait.amplitude, AR, Li, coeffs), rel=1e-10)
    assert gait.St == pytest.approx(gait.k * gait.amplitude, rel=1e-14)
    assert gait.efficiency == pytest.approx(cr.efficiency, rel=1e-10)
    s_p = AR * CHORD**2
    power = RHO * s_p * (gait.frequency * gait.amplitude * CHORD) ** 2 * target * cr.C_P
    assert gait.power == pytest.approx(power, rel=1e-8)
    best, slack, step, _, _ = brute_force(target, AR, Li, coeffs, bounds)
    # the optimiser is not beaten by the grid, and the grid comes within resolution of it
    assert gait.efficiency >= best - slack - 1e-9
    assert gait.efficiency <= best + slack + step
    return best


@pytest.mark.parametrize(
    ("AR", "Li", "frac", "label"),
    [
        (1.0, 0.05, 0.25, "amplitude_min"),
        (2.0, 0.15, 0.2, "amplitude_min"),
        (1000.0, 0.1, 0.3, "amplitude_min"),
        (1.0, 0.05, 0.6, "frequency_max"),
        (4.0, 0.1, 0.8, "frequency_max"),
        (1000.0, 0.15, 0.95, "frequency_max"),
    ],
)
def test_optimal_gait_numerical(AR, Li, frac, label):
    lo, hi = speed_range(AR, Li)
    target = lo + frac * (hi - lo)
    gait = optimal_gait(target, AR, Li)
    check_gait(gait, target, AR, Li, NUMERICAL)
    assert gait.active_bound == label
    if label == "amplitude_min":
        assert gait.amplitude == 0.2
    else:
        assert gait.frequency == pytest.approx(2.5, rel=1e-9)


@pytest.mark.parametrize(
    ("AR", "Li", "frac", "label"),
    [
        (2.0, 0.05, 0.3, "amplitude_min"),
        (1000.0, 0.1, 0.8, "frequency_max"),
        (1.0, 0.15, 0.2, None),  # interior maximum of eta(A*) with the experimental set
        (2.0, 0.15, 0.2, None),
    ],
)
def test_optimal_gait_experimental(AR, Li, frac, label):
    lo, hi = speed_range(AR, Li, coeffs=EXPERIMENTAL)
    target = lo + frac * (hi - lo)
    gait = optimal_gait(target, AR, Li, coeffs=EXPERIMENTAL)
    check_gait(gait, target, AR, Li, EXPERIMENTAL)
    assert gait.active_bound == label
    if label is None:
        # interior: eta(A*) has its maximum there on the independent scan
        _, _, _, amps, eta = brute_force(target, AR, Li, EXPERIMENTAL)
        i = int(np.argmax(eta))
        assert 0 < i < amps.size - 1
        assert gait.amplitude == pytest.approx(amps[i], abs=2e-3)
        assert gait.efficiency >= eta.max() - 1e-10


@pytest.mark.parametrize(
    ("target", "bounds", "label"),
    [
        (0.05, ((0.5, 2.5), (0.1, 0.21)), "amplitude_max"),
        (0.035, ((0.5, 2.5), (0.1, 0.21)), "frequency_min"),
        (0.0375, BOUNDS, "frequency_min"),
    ],
)
def test_optimal_gait_other_bounds(target, bounds, label):
    """With the experimental set at AR = 1, Li = 0.15 eta(A*) peaks at A* ~ 0.2126: below
    it the top amplitude, or at low speed the bottom frequency, is the active bound."""
    AR, Li = 1.0, 0.15
    gait = optimal_gait(target, AR, Li, bounds=bounds, coeffs=EXPERIMENTAL)
    check_gait(gait, target, AR, Li, EXPERIMENTAL, bounds=bounds)
    assert gait.active_bound == label
    if label == "amplitude_max":
        assert gait.amplitude == bounds[1][1]
    else:
        assert gait.frequency == pytest.approx(bounds[0][0], rel=1e-9)


def test_speed_range_against_reference():
    AR, Li = 2.0, 0.1
    lo, hi = speed_range(AR, Li)
    amps = np.linspace(0.2, 0.6, 81)
    ks = np.array([k_ref(a, AR, Li) for a in amps])
    assert lo == pytest.approx(0.5 * CHORD / ks.max(), rel=1e-6)
    assert hi == pytest.approx(2.5 * CHORD / ks.min(), rel=1e-6)
    # just inside: reachable (at the corner gaits); just outside: not
    g = optimal_gait(hi * (1 - 1e-6), AR, Li)
    assert g.frequency == pytest.approx(2.5, rel=1e-5) and g.amplitude > 0.59
    optimal_gait(lo * (1 + 1e-6), AR, Li)
    for target in (hi * 1.01, lo * 0.99, 10.0):
        with pytest.raises(ValueError, match="reachable"):
            optimal_gait(target, AR, Li)


def test_optimal_gait_custom_bounds_and_errors():
    AR, Li = 4.0, 0.1
    bounds = ((0.8, 1.2), (0.3, 0.5))
    lo, hi = speed_range(AR, Li, bounds=bounds)
    target = 0.5 * (lo + hi)
    gait = optimal_gait(target, AR, Li, bounds=bounds)
    check_gait(gait, target, AR, Li, NUMERICAL, bounds=bounds)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError):
            optimal_gait(bad, AR, Li)
    for bad_bounds in (((2.0, 1.0), (0.2, 0.6)), ((0.5, 2.5), (0.0, 0.6)), (1, 2)):
        with pytest.raises(ValueError):
            optimal_gait(target, AR, Li, bounds=bad_bounds)
