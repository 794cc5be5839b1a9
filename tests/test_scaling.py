"""Validation of solver/laws/scaling.py (the 3D scaling laws of Ayancik et al. 2019).

References used here, none of them taken from the implementation:
* Theodorsen's C(kappa) from J0, J1, Y0, Y1 and tabulated values (Bisplinghoff, Ashley &
  Halfman, *Aeroelasticity*, table 5-1; Fung, *Theory of Aeroelasticity*).
* Garrick's thrust law, derived independently in tests/test_theory.py, fixes the argument
  pi k of phi2 and the sign of the c2 phi2* term.
* gamma from direct quadrature of the vector Biot-Savart law of the paper's Appendix B.
* The 2D law and its 3D factors written out from the paper's table 2 (consistent signs).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import ellipe, j0, j1, y0, y1

from solver.laws.scaling import (
    EXPERIMENTAL,
    NUMERICAL,
    ScalingCoefficients,
    fit_coefficients,
    gamma,
    get_coefficients,
    phi2,
    power_coefficient,
    scaling_terms,
    theodorsen,
    thrust_coefficient,
)
from solver.laws.theory import garrick_leading_edge

PAPER_AR = (1.0, 1.5, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 1000.0)
PAPER_AMP = (0.2, 0.3, 0.4, 0.5, 0.6)


# ------------------------------------------------------------------- reference functions
def theodorsen_bessel(kappa):
    kappa = np.asarray(kappa, dtype=float)
    J0, J1, Y0, Y1 = j0(kappa), j1(kappa), y0(kappa), y1(kappa)
    den = (J1 + Y0) ** 2 + (Y1 - J0) ** 2
    return (J1 * (J1 + Y0) + Y1 * (Y1 - J0)) / den, -(Y1 * Y0 + J1 * J0) / den


def phi2_ref(k, kappa_of_k=np.pi):
    """Paper eq. (3.1) with F, G at kappa = pi k (written in terms of k, as printed)."""
    k = np.asarray(k, dtype=float)
    F, G = theodorsen_bessel(kappa_of_k * k)
    pk = np.pi * k
    return -(1.5 * F + F / pk**2 - G / (2 * pk) - (F**2 + G**2) * (1 / pk**2 + 9 / 4))


def biot_savart_gamma(k, St, AR, chord=0.1, f=1.0, vector=False):
    """|V| at the centre of a planar half-ellipse vortex over Gamma/(2 pi |r_s|).

    The ring spans the trailing edge (semi-axis a = s/2 along z) and reaches r_s =
    U/(4f) i + A/2 j (semi-axis b = |r_s| along e = r_s/|r_s|); the mid-span trailing
    edge is its centre. V = Gamma/(4 pi) int dl x (x0 - x(t)) / |x0 - x(t)|^3, x0 = 0.
    """
    U = f * chord / k
    A = St * U / f
    a = AR * chord / 2
    rs = np.array([U / (4 * f), A / 2, 0.0])
    b = float(np.linalg.norm(rs))
    ex, ey = rs[0] / b, rs[1] / b

    def integrand(t, comp):
        ct, stt = np.cos(t), np.sin(t)
        # x(t) = a cos t z + b sin t e ; dl = (-a sin t z + b cos t e) dt
        x = (b * stt * ex, b * stt * ey, a * ct)
        dl = (b * ct * ex, b * ct * ey, -a * stt)
        r = (-x[0], -x[1], -x[2])
        cross = (
            dl[1] * r[2] - dl[2] * r[1],
            dl[2] * r[0] - dl[0] * r[2],
            dl[0] * r[1] - dl[1] * r[0],
        )
        return cross[comp] / (x[0] ** 2 + x[1] ** 2 + x[2] ** 2) ** 1.5

    scale = 1.0 / b  # order of the result, for the absolute tolerance
    V = np.array(
        [
            quad(
                integrand,
                0.0,
                np.pi,
                args=(i,),
                points=[np.pi / 2],
                limit=400,
                epsabs=1e-13 * scale,
                epsrel=1e-11,
            )[0]
            for i in range(3)
        ]
    ) / (4 * np.pi)
    ratio = float(np.linalg.norm(V) / (1.0 / (2 * np.pi * b)))
    if vector:
        return ratio, V, rs
    return ratio


def paper_ellipse_integral(k, St, AR):
    """Paper eq. (B4): (1/2) int_0^pi sqrt(q^2 sin^2 + cos^2)/q dbeta (in units of 2D)."""
    k_star = k / (1 + 4 * St**2)
    q = AR * np.sqrt(4 * k * k_star)  # (s/2)/|r_s|
    val = quad(
        lambda bb: np.sqrt(q * q * np.sin(bb) ** 2 + np.cos(bb) ** 2),
        0,
        np.pi,
        limit=200,
        epsrel=1e-12,
    )[0]
    return 0.5 * val / q


def law_ref(k, St, AR, c):
    """C_T and C_P from the paper's table 2 with the consistent signs (C_T* = c1 + c2 phi2*
    + c3 phi3*, phi3* = -A* (AR+1)/AR)."""
    A = St / k
    k_star = k / (1 + 4 * St**2)
    if np.isinf(AR):
        am, circ, inv_am, g = 1.0, 1.0, 1.0, 1.0
    else:
        am, circ, inv_am = AR / (AR + 1), (AR + 1) / (AR + 2), (AR + 1) / AR
        g = paper_ellipse_integral(k, St, AR)
    ct_star = c.c1 + c.c2 * phi2_ref(k) * circ + c.c3 * (-A * inv_am)
    phi5 = St**2 / k * (g * k_star / (1 + g * k_star)) * circ
    phi6 = St**2 * k_star * g * circ
    cp_star = c.c4 + c.c5 * phi5 + c.c6 * phi6
    return ct_star * am, cp_star * am


# ---------------------------------------------------------------------------- Theodorsen
def test_theodorsen_matches_bessel_definition():
    kappa = np.concatenate([np.geomspace(1e-4, 1e3, 300), [0.27 * np.pi, 1.35 * np.pi]])
    F, G = theodorsen(kappa)
    F_ref, G_ref = theodorsen_bessel(kappa)
    np.testing.assert_allclose(F, F_ref, rtol=1e-12, atol=1e-14)
    # |G| ~ 1/(8 kappa): the Bessel form loses ~1e-14 absolute to cancellation at large kappa
    np.testing.assert_allclose(G, G_ref, rtol=1e-11, atol=1e-13)


# Bisplinghoff, Ashley & Halfman table 5-1 (3 decimals) and the 4-decimal values of Fung
TABLE_3DP = [
    (0.2, 0.728, -0.189),
    (0.3, 0.665, -0.179),
    (0.4, 0.625, -0.165),
    (0.6, 0.579, -0.138),
    (0.8, 0.554, -0.116),
    (1.5, 0.521, -0.074),
    (2.0, 0.513, -0.058),
    (4.0, 0.504, -0.030),
    (10.0, 0.501, -0.012),
]
TABLE_4DP = [(0.1, 0.8319, -0.1723), (0.5, 0.5979, -0.1507), (1.0, 0.5394, -0.1003)]


@pytest.mark.parametrize(("kappa", "F_tab", "G_tab"), TABLE_3DP)
def test_theodorsen_table_3dp(kappa, F_tab, G_tab):
    F, G = theodorsen(kappa)
    assert abs(F - F_tab) <= 6e-4
    assert abs(G - G_tab) <= 6e-4


@pytest.mark.parametrize(("kappa", "F_tab", "G_tab"), TABLE_4DP)
def test_theodorsen_table_4dp(kappa, F_tab, G_tab):
    F, G = theodorsen(kappa)
    assert abs(F - F_tab) <= 6e-5
    assert abs(G - G_tab) <= 6e-5


def test_theodorsen_limits_and_bounds():
    F, G = theodorsen(np.array([0.0, np.inf]))
    np.testing.assert_array_equal(F, [1.0, 0.5])
    np.testing.assert_array_equal(G, [0.0, 0.0])
    # continuous at both ends
    F, G = theodorsen(np.array([1e-9, 1e7]))
    assert F[0] == pytest.approx(1.0, abs=1e-6) and abs(G[0]) < 1e-6
    assert F[1] == pytest.approx(0.5, abs=1e-6) and abs(G[1]) < 1e-6
    # 1/2 < F <= 1, G <= 0, F monotone decreasing
    kappa = np.geomspace(1e-3, 1e3, 500)
    F, G = theodorsen(kappa)
    assert np.all((F > 0.5) & (F <= 1.0)) and np.all(G < 0)
    assert np.all(np.diff(F) < 0)
    with pytest.raises(ValueError):
        theodorsen(-0.1)
    with pytest.raises(ValueError):
        theodorsen(np.nan)


# --------------------------------------------------------------------------------- phi2
def test_phi2_uses_kappa_pi_k():
    k = np.geomspace(0.05, 50, 200)
    np.testing.assert_allclose(phi2(k), phi2_ref(k), rtol=1e-11, atol=1e-13)
    # the trap: Theodorsen evaluated at k instead of pi k is far off in the paper's range
    k_paper = np.linspace(0.27, 1.35, 20)
    wrong = phi2_ref(k_paper, kappa_of_k=1.0)
    assert np.min(np.abs(phi2(k_paper) - wrong)) > 1e-2


def test_phi2_reproduces_garrick():
    """Garrick (independent derivation in test_theory) is c1 = 3 pi^3/32, c2 = pi^3/8,
    c3 = 0 of the 2D thrust law: this fixes kappa = pi k and the + sign of c2 phi2."""
    k = np.geomspace(0.1, 100, 60)
    garrick = ScalingCoefficients(3 * np.pi**3 / 32, np.pi**3 / 8, 0.0, 0, 0, 0)
    c_t = thrust_coefficient(k, 0.3, np.inf, garrick)
    np.testing.assert_allclose(c_t, garrick_leading_edge(k)[0], rtol=1e-12, atol=1e-12)


def test_phi2_limits():
    assert phi2(np.inf) == pytest.approx(-3 / 16, abs=1e-15)
    assert phi2(1e6) == pytest.approx(-3 / 16, abs=1e-6)
    # low frequency: phi2 -> -inf like -1/(2 k) (F - F^2 - G^2 ~ kappa pi/2 ... )
    assert phi2(1e-3) < -100
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError):
            phi2(bad)


# --------------------------------------------------------------------------------- gamma
gamma_inputs = dict(
    k=st.floats(0.27, 1.35),
    St=st.floats(0.1, 0.32),
    AR=st.floats(1.0, 1000.0),
)


@settings(max_examples=30, deadline=None)
@given(**gamma_inputs)
def test_gamma_equals_biot_savart_quadrature(k, St, AR):
    ratio, V, rs = biot_savart_gamma(k, St, AR, vector=True)
    assert float(gamma(k, St, AR)) == pytest.approx(ratio, rel=1e-9)
    # the induced velocity is normal to r_s and to the span (paper, end of appendix B)
    assert abs(V @ rs) <= 1e-9 * np.linalg.norm(V) * np.linalg.norm(rs)
    assert abs(V[2]) <= 1e-9 * np.linalg.norm(V)


@pytest.mark.parametrize(
    ("k", "St", "AR"),
    [(0.27, 0.1, 1.0), (0.27, 0.32, 1.0), (1.35, 0.32, 1000.0), (0.5, 0.2, 4.0), (0.1, 0.3, 0.5)],
)
def test_gamma_quadrature_corners(k, St, AR):
    """Corners of the paper's range, plus a q < 1 case (ring longer than wide)."""
    assert float(gamma(k, St, AR)) == pytest.approx(biot_savart_gamma(k, St, AR), rel=1e-9)
    assert float(gamma(k, St, AR)) == pytest.approx(paper_ellipse_integral(k, St, AR), rel=1e-9)


@settings(max_examples=40, deadline=None)
@given(**gamma_inputs)
def test_gamma_paper_terms_equal_and_bounds(k, St, AR):
    k_star = k / (1 + 4 * St**2)
    q = AR * np.sqrt(4 * k * k_star)
    m1_sq, m2_sq = 1 - q * q, 1 - 1 / (q * q)
    term1 = ellipe(m1_sq) / q  # E(m1)/(AR sqrt(4 k k*)), imaginary modulus m1 for q > 1
    term2 = ellipe(m2_sq)
    assert term1 == pytest.approx(term2, rel=1e-12)
    g = float(gamma(k, St, AR))
    assert g == pytest.approx(0.5 * (term1 + term2), rel=1e-12)
    assert g >= 1.0
    # decreasing in AR towards 1
    assert float(gamma(k, St, 2 * AR)) <= g
    assert float(gamma(k, St, 1e6 * AR)) - 1.0 < 1e-6


def test_gamma_limits():
    k, St = np.linspace(0.27, 1.35, 7), 0.2
    np.testing.assert_array_equal(gamma(k, St, np.inf), 1.0)
    g = gamma(k, St, np.array([1.0, 10.0, 1000.0, 1e8])[:, None])
    assert np.all(np.diff(g, axis=0) < 0)
    assert np.all(g[-1] - 1 < 1e-12)
    # a circular ring (q = 1) gives pi/2 exactly
    St = 0.25
    k = np.sqrt((1 + 4 * St**2) / 4)  # AR = 1: q = sqrt(4 k^2/(1 + 4 St^2)) = 1
    assert float(gamma(k, St, 1.0)) == pytest.approx(np.pi / 2, rel=1e-14)
    with pytest.raises(ValueError):
        gamma(0.5, 0.2, 0.0)
    with pytest.raises(ValueError):
        gamma(0.0, 0.2, 2.0)


# -------------------------------------------------------------------------- coefficients
def test_published_coefficients():
    assert NUMERICAL.as_array().tolist() == [2.83, 3.214, 0.5904, 5.033, 17.34, 6.645]
    assert EXPERIMENTAL.as_array().tolist() == [3.908, 10.9, 0.9746, 7.024, -64.31, 75.97]
    assert NUMERICAL.thrust == (2.83, 3.214, 0.5904)
    assert EXPERIMENTAL.power == (7.024, -64.31, 75.97)
    assert get_coefficients("numerical") is NUMERICAL
    assert get_coefficients("EXPERIMENTAL") is EXPERIMENTAL
    assert get_coefficients(NUMERICAL) is NUMERICAL


def test_coefficients_json_round_trip(tmp_path):
    c = ScalingCoefficients(1.5, -2.25, 0.125, 4.0, 1e-3, -7.5, name="mine", source="a test")
    path = c.save(tmp_path / "sub" / "mine.json")
    assert path.is_file()
    data = json.loads(path.read_text())
    assert data["c2"] == -2.25 and data["name"] == "mine"
    assert ScalingCoefficients.load(path) == c
    assert get_coefficients(path) == c
    assert get_coefficients(str(path)) == c
    # no temporary files left behind by the atomic write
    assert sorted(p.name for p in path.parent.iterdir()) == ["mine.json"]


def test_coefficients_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown coefficient set"):
        get_coefficients("no-such-set")
    with pytest.raises(ValueError):
        get_coefficients(tmp_path / "missing.json")
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError):
            ScalingCoefficients(1.0, 2.0, bad, 4.0, 5.0, 6.0)
    with pytest.raises(ValueError, match="missing"):
        ScalingCoefficients.from_dict({"c1": 1.0, "c2": 2.0})
    bad_file = tmp_path / "nan.json"
    bad_file.write_text(json.dumps(dict(c1=1, c2=2, c3=3, c4=4, c5=float("nan"), c6=6)))
    with pytest.raises(ValueError):
        ScalingCoefficients.load(bad_file)


# ------------------------------------------------------------------- thrust and power laws
@pytest.mark.parametrize("coeffs", [NUMERICAL, EXPERIMENTAL])
@pytest.mark.parametrize("AR", [1.0, 2.0, 6.0, 1000.0, np.inf])
def test_laws_match_paper_table(coeffs, AR):
    for k in (0.27, 0.6, 1.35):
        for A in (0.2, 0.45, 0.6):
            St = k * A
            ct_ref, cp_ref = law_ref(k, St, AR, coeffs)
            assert float(thrust_coefficient(k, A, AR, coeffs)) == pytest.approx(ct_ref, rel=1e-10)
            assert float(power_coefficient(k, St, AR, coeffs)) == pytest.approx(cp_ref, rel=1e-9)


def test_sign_convention_of_starred_terms():
    k, A, AR = 0.7, 0.4, 3.0
    St = k * A
    t = scaling_terms(k, St, AR)
    assert t["phi3"] == pytest.approx(-A * (AR + 1) / AR, rel=1e-15)
    assert t["phi2"] == pytest.approx(phi2_ref(k) * (AR + 1) / (AR + 2), rel=1e-11)
    c = NUMERICAL
    ct_star = thrust_coefficient(k, A, AR, c) * (AR + 1) / AR
    assert ct_star == pytest.approx(c.c1 + c.c2 * t["phi2"] + c.c3 * t["phi3"], rel=1e-13)
    # the printed "c1 - c2 phi2* - c3 phi3*" is a different (wrong) number
    assert abs(ct_star - (c.c1 - c.c2 * t["phi2"] - c.c3 * t["phi3"])) > 0.5
    cp_star = power_coefficient(k, St, AR, c) * (AR + 1) / AR
    assert cp_star == pytest.approx(c.c4 + c.c5 * t["phi5"] + c.c6 * t["phi6"], rel=1e-13)
    # correction levels: added-mass only / circulatory have gamma = 1 and the factors
    am = scaling_terms(k, St, AR, level="added_mass")
    circ = scaling_terms(k, St, AR, level="circulatory")
    assert am["phi2"] == pytest.approx(phi2_ref(k) * (AR + 1) / AR, rel=1e-11)
    kst = k / (1 + 4 * St**2)
    assert circ["phi6"] == pytest.approx(St**2 * kst * (AR + 1) / (AR + 2), rel=1e-13)
    assert t["phi6"] / circ["phi6"] == pytest.approx(float(gamma(k, St, AR)), rel=1e-13)
    with pytest.raises(ValueError):
        scaling_terms(k, St, AR, level="none")


def test_2d_limit_and_large_ar():
    k = np.linspace(0.27, 1.35, 9)
    A = 0.35
    St = k * A
    c = NUMERICAL
    ct_2d = c.c1 + c.c2 * phi2_ref(k) - c.c3 * A
    kst = k / (1 + 4 * St**2)
    cp_2d = c.c4 + c.c5 * St**2 / k * kst / (1 + kst) + c.c6 * St**2 * kst
    np.testing.assert_allclose(thrust_coefficient(k, A, np.inf), ct_2d, rtol=1e-11)
    np.testing.assert_allclose(power_coefficient(k, St, np.inf), cp_2d, rtol=1e-12)
    # AR = 1000 is within O(1/AR) of 2D, and AR = 1e6 a thousand times closer
    d3 = np.abs(thrust_coefficient(k, A, 1e3) - ct_2d)
    d6 = np.abs(thrust_coefficient(k, A, 1e6) - ct_2d)
    assert np.all(d3 < 5e-3 * np.abs(ct_2d).max()) and np.all(d3 > 0)
    np.testing.assert_allclose(d6 / d3, 1e-3, rtol=2e-2)
    p3 = np.abs(power_coefficient(k, St, 1e3) - cp_2d)
    assert np.all(p3 < 5e-3 * cp_2d.max())


def test_laws_broadcast():
    k = np.array([0.3, 0.6, 0.9])[:, None]  # (3, 1)
    A = np.array([0.2, 0.3, 0.4, 0.5])[None, :]  # (1, 4)
    AR = np.array([1.0, np.inf])[:, None, None]  # (2, 1, 1)
    ct = thrust_coefficient(k, A, AR)
    cp = power_coefficient(k, k * A, AR)
    assert ct.shape == cp.shape == (2, 3, 4)
    for i, j, m in np.ndindex(ct.shape):
        ref = law_ref(k[j, 0], k[j, 0] * A[0, m], AR[i, 0, 0], NUMERICAL)
        assert ct[i, j, m] == pytest.approx(ref[0], rel=1e-10)
        assert cp[i, j, m] == pytest.approx(ref[1], rel=1e-9)
    assert np.ndim(thrust_coefficient(0.5, 0.3, 2.0)) == 0


@pytest.mark.parametrize(
    ("k", "A", "AR"), [(0.0, 0.3, 2.0), (-0.5, 0.3, 2.0), (0.5, 0.3, 0.0), (0.5, 0.3, -1.0)]
)
def test_laws_reject_bad_input(k, A, AR):
    with pytest.raises(ValueError):
        thrust_coefficient(k, A, AR)
    with pytest.raises(ValueError):
        power_coefficient(k, 0.1, AR)


def test_thrust_rejects_bad_amplitude_and_nan():
    with pytest.raises(ValueError):
        thrust_coefficient(0.5, 0.0, 2.0)
    with pytest.raises(ValueError):
        thrust_coefficient(np.nan, 0.3, 2.0)
    with pytest.raises(ValueError):
        power_coefficient(0.5, 0.1, np.nan)


# ---------------------------------------------------------------------------------- fitting
def paper_records(coeffs, noise=0.0, seed=0):
    """Synthetic records over the paper's grid, computed with the reference law."""
    rng = np.random.default_rng(seed)
    rows = []
    for AR in PAPER_AR:
        for A in PAPER_AMP:
            for k in np.linspace(0.27, 1.35, 6):
                ct, cp = law_ref(k, k * A, AR, coeffs)
                if noise:
                    ct *= 1 + rng.uniform(-noise, noise)
                    cp *= 1 + rng.uniform(-noise, noise)
                rows.append(dict(k=k, St=k * A, aspect_ratio=AR, C_T=ct, C_P=cp))
    return rows


@pytest.mark.parametrize("coeffs", [NUMERICAL, EXPERIMENTAL])
def test_fit_recovers_coefficients(coeffs):
    rows = paper_records(coeffs)
    fitted, report = fit_coefficients(rows, name="synthetic", source="test")
    np.testing.assert_allclose(fitted.as_array(), coeffs.as_array(), rtol=1e-8, atol=1e-9)
    assert fitted.name == "synthetic" and fitted.source == "test"
    assert report.n == len(rows) == 270
    for dev in (report.thrust_max_dev, report.power_max_dev, report.thrust_max_rel):
        assert dev < 1e-9
    assert report.power_max_rel < 1e-9
    assert report.r2_thrust == pytest.approx(1.0, abs=1e-12)
    assert report.r2_power == pytest.approx(1.0, abs=1e-12)
    # the same data as a mapping of arrays
    cols = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    fitted2, report2 = fit_coefficients(cols)
    np.testing.assert_allclose(fitted2.as_array(), fitted.as_array(), rtol=1e-12, atol=1e-12)
    assert report2.to_dict()["n"] == 270


def test_fit_with_noise():
    rows = paper_records(NUMERICAL, noise=0.03, seed=1)
    fitted, report = fit_coefficients(rows)
    # multiplicative +/-3 % noise: deviations of that order, not more, not zero
    assert 3e-3 < report.thrust_max_dev < 0.06
    assert 3e-3 < report.power_max_dev < 0.06
    assert report.thrust_max_rel < 0.1 and report.power_max_rel < 0.1
    assert report.r2_thrust > 0.98 and report.r2_power > 0.98
    np.testing.assert_allclose(fitted.as_array(), NUMERICAL.as_array(), rtol=0.15)


def test_fit_correction_level():
    """Data made with gamma: a fit without it still collapses thrust (no gamma there)
    but not power."""
    rows = paper_records(NUMERICAL)
    fitted, report = fit_coefficients(rows, level="circulatory")
    assert report.level == "circulatory"
    assert report.thrust_max_dev < 1e-9
    assert report.power_max_dev > 1e-3
    np.testing.assert_allclose(fitted.thrust, NUMERICAL.thrust, rtol=1e-8)


def test_fit_rejects_bad_records():
    rows = paper_records(NUMERICAL)
    with pytest.raises(ValueError):
        fit_coefficients(rows[:2])
    with pytest.raises(ValueError):
        fit_coefficients([])
    bad = [dict(r) for r in rows[:10]]
    bad[3]["C_T"] = np.nan
    with pytest.raises(ValueError):
        fit_coefficients(bad)
    with pytest.raises(KeyError):
        fit_coefficients([{"k": 1.0}] * 5)
