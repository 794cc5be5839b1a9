"""Validation of solver/surrogate/model.py: cycle-averaged dynamics M dU/dt = T(U) - D(U).

References: the exact scaling functions of solver.laws.scaling (checked in test_scaling.py
against Bessel functions and Biot-Savart quadrature), the cruise root of solver.laws.cruise
(checked in test_cruise.py), scipy's DOP853 integrator on the exact ODE, and the exact
time-scale invariance of the self-propelled problem (U proportional to f).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp

from solver.laws.cruise import cruise
from solver.laws.scaling import EXPERIMENTAL, NUMERICAL, power_coefficient, thrust_coefficient
from solver.surrogate.model import PARALLEL_MIN_BATCH, SurrogateModel, _net_force, _power

CHORD, RHO = 0.1, 1000.0


def exact_thrust(U, f, A, AR, coeffs=NUMERICAL):
    s_p = AR * CHORD**2
    return RHO * s_p * (f * A * CHORD) ** 2 * thrust_coefficient(f * CHORD / U, A, AR, coeffs)


def exact_power(U, f, A, AR, coeffs=NUMERICAL):
    s_p = AR * CHORD**2
    k = f * CHORD / U
    return RHO * s_p * (f * A * CHORD) ** 2 * U * power_coefficient(k, k * A, AR, coeffs)


def run_to_steady(model, f, A, u0=None, n_cycles=600):
    u = np.zeros_like(f) if u0 is None else u0
    for _ in range(n_cycles):
        out = model.run_cycles(u, f, A)
        u = out.speed_end
    return out


@pytest.mark.parametrize(
    ("AR", "Li", "coeffs"),
    [(1.0, 0.05, NUMERICAL), (4.0, 0.1, NUMERICAL), (1000.0, 0.15, NUMERICAL),
     (2.0, 0.1, EXPERIMENTAL)],
)  # fmt: skip
def test_steady_state_is_scaling_cruise(AR, Li, coeffs):
    model = SurrogateModel(AR, Li, coeffs=coeffs)
    f = np.array([1.0, 2.0, 0.5, 2.5])
    A = np.array([0.2, 0.4, 0.6, 0.3])
    out = run_to_steady(model, f, A)
    for i in range(f.size):
        cr = cruise(AR, A[i], Li, coeffs)
        U = cr.speed(f[i])
        assert out.speed_end[i] == pytest.approx(U, rel=1e-6)
        assert out.speed_mean[i] == pytest.approx(U, rel=1e-6)
        assert out.speed_max[i] - out.speed_min[i] < 1e-10 * U  # steady: no drift left
        assert out.power[i] == pytest.approx(cr.power(f[i]), rel=1e-6)
        assert out.thrust[i] == pytest.approx(out.drag[i], rel=1e-9)
        assert out.drag[i] == pytest.approx(model.drag(U), rel=3e-6)


def test_tables_against_exact_laws():
    """Tabulated thrust and power within 1e-6 of full scale for k in [0.1, 10].

    Measured: thrust ~5e-7 of the largest |T| of the sample (the error grows as k falls,
    where phi2 ~ -1/(2k) is rebuilt from a bounded table), power ~5e-9.
    """
    rng = np.random.default_rng(42)
    n = 1500
    for AR in (1.0, 4.0, 1000.0):
        model = SurrogateModel(AR, 0.1)
        k = np.exp(rng.uniform(np.log(0.1), np.log(10.0), n))
        f = rng.uniform(0.5, 2.5, n)
        A = rng.uniform(0.2, 0.6, n)
        U = f * CHORD / k
        p, c, psi, gtab, w_max = model._p, model._c, model._psi, model._gtab, model._w_max
        T = np.array([_net_force(U[i], f[i], A[i], p, c, psi, w_max)[0] for i in range(n)])
        D = np.array([_net_force(U[i], f[i], A[i], p, c, psi, w_max)[1] for i in range(n)])
        P = np.array([_power(U[i], f[i], A[i], p, c, gtab) for i in range(n)])
        T_ex = exact_thrust(U, f, A, AR)
        P_ex = exact_power(U, f, A, AR)
        assert np.max(np.abs(T - T_ex)) < 1e-6 * np.max(np.abs(T_ex))
        assert np.max(np.abs(P - P_ex)) < 1e-6 * np.max(np.abs(P_ex))
        np.testing.assert_allclose(D, model.drag(U), rtol=1e-13)
        # in the paper's cruise range the thrust is accurate pointwise where it is not small
        paper = (k > 0.27) & (k < 1.35) & (np.abs(T_ex) > 0.1 * np.max(np.abs(T_ex)))
        np.testing.assert_allclose(T[paper], T_ex[paper], rtol=1e-6)
        np.testing.assert_allclose(P, P_ex, rtol=1e-6)


def test_tables_at_rest_are_the_k_infinity_limit():
    AR = 3.0
    model = SurrogateModel(AR, 0.1)
    f, A = 1.5, 0.4
    p, c = model._p, model._c
    T0, D0 = _net_force(0.0, f, A, p, c, model._psi, model._w_max)
    assert D0 == 0.0
    assert T0 == pytest.approx(exact_thrust(1e-9, f, A, AR), rel=1e-6)
    s_p = AR * CHORD**2
    assert T0 == pytest.approx(RHO * s_p * (f * A * CHORD) ** 2 * float(
        thrust_coefficient(np.inf, A, AR)), rel=1e-9)  # fmt: skip
    P0 = _power(0.0, f, A, p, c, model._gtab)
    assert np.isfinite(P0) and P0 > 0
    assert P0 == pytest.approx(exact_power(1e-7, f, A, AR), rel=1e-5)


@pytest.mark.parametrize(("f", "A", "u0"), [(1.0, 0.3, 0.0), (2.0, 0.5, 0.1), (0.5, 0.2, 0.3)])
def test_one_cycle_against_dop853(f, A, u0):
    """One transient cycle against scipy's DOP853 on the exact ODE (rtol 1e-12)."""
    AR, Li = 2.0, 0.1
    s_p = AR * CHORD**2
    mass = RHO * s_p * CHORD

    thrust_at_rest = RHO * s_p * (f * A * CHORD) ** 2 * float(thrust_coefficient(np.inf, A, AR))

    def rhs(_t, y):
        u = y[0]
        thrust = exact_thrust(u, f, A, AR) if u > 0 else thrust_at_rest
        return [(thrust - 0.5 * RHO * Li * s_p * u * abs(u)) / mass]

    sol = solve_ivp(rhs, (0, 1 / f), [u0], method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)  # fmt: skip
    ref_end = sol.y[0, -1]
    model = SurrogateModel(AR, Li, n_sub=64)
    out = model.run_cycles(np.array([u0]), np.array([f]), np.array([A]))
    t = np.linspace(0, 1 / f, 65)
    np.testing.assert_allclose(out.speed_trace[0], sol.sol(t)[0], rtol=0, atol=1e-8 * ref_end)
    assert out.speed_end[0] == pytest.approx(ref_end, rel=1e-8)
    # the cycle mean is the integrator's own quadrature: against the reference's, finely
    t_fine = np.linspace(0, 1 / f, 4097)
    ref_mean = simpson(sol.sol(t_fine)[0], x=t_fine) * f
    assert out.speed_mean[0] == pytest.approx(ref_mean, rel=1e-8)
    assert out.speed_trace[0, 0] == u0 and out.speed_trace[0, -1] == out.speed_end[0]
    assert out.speed_min[0] == out.speed_trace[0].min()
    assert out.speed_max[0] == out.speed_trace[0].max()


def test_convergence_in_n_sub():
    """The default n_sub = 8 is within 1e-6 of n_sub = 64; 4 vs 64 within 1e-5 (the old
    fixed-RK4 scheme's figures; the error-controlled one does better, test_surrogate_stiff)."""
    f = np.array([1.0, 1.0, 2.0, 0.5])
    A = np.array([0.2, 0.6, 0.4, 0.3])
    u0 = np.array([0.0, 0.0, 0.2, 0.3])
    outs = {n: SurrogateModel(2.0, 0.1, n_sub=n).run_cycles(u0, f, A) for n in (4, 8, 64)}
    for n, tol in ((4, 1e-5), (8, 1e-6)):
        np.testing.assert_allclose(outs[n].speed_end, outs[64].speed_end, rtol=tol)
        np.testing.assert_allclose(outs[n].speed_mean, outs[64].speed_mean, rtol=tol)
        np.testing.assert_allclose(outs[n].power, outs[64].power, rtol=10 * tol)
    assert outs[8].speed_trace.shape == (4, 9)


def test_speed_proportional_to_frequency():
    """Time scales with 1/f: from rest, after the same number of cycles at f and 2 f the
    speeds are in ratio 2 and the powers in ratio 8 (exactly: powers of two are exact)."""
    model = SurrogateModel(2.0, 0.1)
    A = np.array([0.2, 0.35, 0.6])
    f1 = np.array([0.75, 1.0, 1.25])
    u1 = np.zeros(3)
    u2 = np.zeros(3)
    for _ in range(7):
        o1 = model.run_cycles(u1, f1, A)
        o2 = model.run_cycles(u2, 2 * f1, A)
        u1, u2 = o1.speed_end, o2.speed_end
    np.testing.assert_allclose(u2, 2 * u1, rtol=1e-14)
    np.testing.assert_allclose(o2.speed_mean, 2 * o1.speed_mean, rtol=1e-14)
    np.testing.assert_allclose(o2.power, 8 * o1.power, rtol=1e-14)
    np.testing.assert_allclose(o2.thrust, 4 * o1.thrust, rtol=1e-14)
    # and not a trivial identity: a factor 3 is invariant too, to rounding
    o3 = model.run_cycles(np.zeros(3), 3 * f1, A)
    o1 = model.run_cycles(np.zeros(3), f1, A)
    np.testing.assert_allclose(o3.speed_end, 3 * o1.speed_end, rtol=1e-12)
    # still accelerating after 7 cycles (the transient is what is being compared)
    u_cruise = np.array([cruise(2.0, a, 0.1).speed(f) for a, f in zip(A, f1, strict=True)])
    assert np.all(u1 < 0.99 * u_cruise)


def test_batch_parallel_equals_serial():
    rng = np.random.default_rng(7)
    n = max(PARALLEL_MIN_BATCH, 64) + 16
    u = rng.uniform(0.0, 0.5, n)
    f = rng.uniform(0.5, 2.5, n)
    A = rng.uniform(0.2, 0.6, n)
    model = SurrogateModel(1.5, 0.1)
    batch = model.run_cycles(u, f, A)
    singles = [model.run_cycles(u[i : i + 1], f[i : i + 1], A[i : i + 1]) for i in range(n)]
    for name in ("speed_end", "speed_mean", "speed_min", "speed_max", "thrust", "drag", "power"):
        serial = np.array([getattr(s, name)[0] for s in singles])
        np.testing.assert_allclose(getattr(batch, name), serial, rtol=1e-13, atol=0)
    np.testing.assert_allclose(batch.speed_trace, np.vstack([s.speed_trace for s in singles]),
                               rtol=1e-13)  # fmt: skip
    assert batch.speed_end.shape == (n,) and batch.speed_trace.shape == (n, 9)


@pytest.mark.parametrize(
    "kwargs",
    [dict(n_sub=3), dict(n_sub=0), dict(n_sub=7), dict(aspect_ratio=-1.0),
     dict(aspect_ratio=0.0), dict(aspect_ratio=np.inf), dict(lighthill=0.0),
     dict(lighthill=np.nan), dict(mass_ratio=-1.0), dict(chord=0.0), dict(density=-1.0)],
)  # fmt: skip
def test_validation_errors(kwargs):
    params = dict(aspect_ratio=2.0, lighthill=0.1)
    params.update(kwargs)
    with pytest.raises(ValueError):
        SurrogateModel(**params)


def test_unknown_coefficients_rejected():
    with pytest.raises(ValueError):
        SurrogateModel(2.0, 0.1, coeffs="no-such-set")
