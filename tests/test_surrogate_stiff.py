"""The surrogate's error-controlled integrator on stiff and extreme cases.

Light swimmers (small m*) relax within a small fraction of a cycle: the fixed RK4 it
replaced reported negative speeds there without a failure. References: a fixed RK4 with
2^16 steps per cycle on the model's own compiled forces (stable and converged at these
stiffnesses), and the env's contract that an impossible speed is never reported without
``terminated`` and an ``info["failure"]`` reason.
"""

from __future__ import annotations

import gymnasium as gym
import numba as nb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import swimenv  # noqa: F401  (registers the env ids)
from solver.surrogate.model import (
    FAIL_REVERSED,
    FAILURE_REASONS,
    TOL,
    SurrogateModel,
    _net_force,
    _power,
)
from swimenv.backends.surrogate import SurrogateBackend

#: Steps per cycle of the reference RK4 (h |dF/dU| / M < 0.2 in every case below).
N_REF = 2**16


@nb.njit(cache=True)
def _rk4_reference(u0, f, a, n, p, c, psi, gtab, w_max):
    """Fixed RK4, n steps over one period; Simpson means of U, T, D, P on the nodes."""
    h = 1.0 / (f * n)
    inv_m = 1.0 / p[4]
    u = u0
    sums = np.zeros(4)
    for j in range(n + 1):
        t, d = _net_force(u, f, a, p, c, psi, w_max)
        w = 1.0 if (j == 0 or j == n) else (4.0 if j % 2 == 1 else 2.0)
        sums += w * np.array([u, t, d, _power(u, f, a, p, c, gtab)])
        if j == n:
            break
        k1 = (t - d) * inv_m
        t2, d2 = _net_force(u + 0.5 * h * k1, f, a, p, c, psi, w_max)
        k2 = (t2 - d2) * inv_m
        t3, d3 = _net_force(u + 0.5 * h * k2, f, a, p, c, psi, w_max)
        k3 = (t3 - d3) * inv_m
        t4, d4 = _net_force(u + h * k3, f, a, p, c, psi, w_max)
        k4 = (t4 - d4) * inv_m
        u += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
    return u, sums / (3.0 * n)


def reference(model: SurrogateModel, u0: float, f: float, a: float, n: int = N_REF):
    """(end speed, [mean U, T, D, P]) of one cycle by the fine fixed-step RK4."""
    return _rk4_reference(u0, f, a, n, model._p, model._c, model._psi, model._gtab, model._w_max)


def one(model: SurrogateModel, u0: float, f: float, a: float):
    return model.run_cycles(np.array([u0]), np.array([f]), np.array([a]))


@pytest.mark.parametrize("n_sub", [4, 8, 64])
def test_stiff_start_from_rest_converges_to_fine_reference(n_sub):
    """m* = 1e-3 from rest: the cycle (end speed and means) within 10 TOL of RK4, 2^16
    steps, and no worse at the env's n_sub = 4 than at 64."""
    model = SurrogateModel(2.0, 0.1, mass_ratio=1e-3, n_sub=n_sub)
    for f, a in ((1.0, 0.3), (2.5, 0.6), (0.5, 0.2)):
        out = one(model, 0.0, f, a)
        u_end, means = reference(model, 0.0, f, a)
        assert out.speed_end[0] == pytest.approx(u_end, rel=10 * TOL)
        got = [out.speed_mean[0], out.thrust[0], out.drag[0], out.power[0]]
        np.testing.assert_allclose(got, means, rtol=10 * TOL)
        assert 0.0 == out.speed_min[0] <= out.speed_max[0] == pytest.approx(u_end, rel=TOL)


def test_default_env_case_at_least_as_accurate_as_old_rk4():
    """m* = 1, U_0 around cruise, the env's n_sub = 4: within 1e-6 of the reference (the
    old fixed RK4 scheme was 8e-8 on the end speed, 1e-6 on the drag mean)."""
    model = SurrogateModel(2.0, 0.1, n_sub=4)
    for u0, f, a in ((0.05, 1.0, 0.3), (0.3, 2.5, 0.6), (0.02, 0.5, 0.2), (0.0, 1.5, 0.4)):
        out = one(model, u0, f, a)
        u_end, means = reference(model, u0, f, a, n=4096)
        assert out.speed_end[0] == pytest.approx(u_end, rel=1e-7)
        got = [out.speed_mean[0], out.thrust[0], out.drag[0], out.power[0]]
        np.testing.assert_allclose(got, means, rtol=1e-6)


def test_issue_reproduction_light_swimmer_from_rest():
    """m* = 0.01 from rest, zero action: the old scheme reported -1.44 m/s (n_substeps 64:
    +0.276). Now a valid speed, the same for both n_substeps and the fine reference."""
    speeds = []
    for n_sub in (4, 64):
        env = gym.make(
            "swimenv/PitchingSwimmer-v0", mass_ratio=0.01, initial_speed=0.0, n_substeps=n_sub
        )
        env.reset(seed=0)
        _, _, terminated, _, info = env.step(np.zeros(2))
        assert not terminated and info["failure"] is None
        speeds.append(info["speed"])
        model = env.unwrapped.backend.model
    u_end, means = reference(model, 0.0, 1.5, 0.4)  # action 0: the middle of the box
    assert speeds[0] == pytest.approx(means[0], rel=1e-5)
    assert speeds[1] == pytest.approx(means[0], rel=1e-5)
    assert speeds[0] > 0.0


def test_issue_reproduction_extreme_light_swimmer():
    """AR 1, Li 1e-6, m* 1e-4 from rest, action [1, -1]: the old scheme gave -866, -354,
    -745 m/s without a failure. Now every step is physical and matches the reference."""
    env = gym.make(
        "swimenv/PitchingSwimmer-v0",
        aspect_ratio=1.0,
        lighthill=1e-6,
        mass_ratio=1e-4,
        initial_speed=0.0,
    )
    env.reset(seed=0)
    model = env.unwrapped.backend.model
    u = 0.0
    for _ in range(3):
        _, _, terminated, _, info = env.step(np.array([1.0, -1.0]))
        assert not terminated and info["failure"] is None
        u_end, means = reference(model, u, 2.5, 0.2)
        assert info["speed_end"] == pytest.approx(u_end, rel=1e-5)
        assert info["speed"] == pytest.approx(means[0], rel=1e-5)
        assert info["speed_min"] >= 0.0
        u = info["speed_end"]


def test_negative_thrust_at_rest_is_reported_as_reversal():
    """Experimental coefficients, AR 1, A* 2: the thrust law is negative at every speed
    (phi2 is largest at k = inf), so the swimmer stops and would reverse: a failure with
    the reason, not a negative speed."""
    model = SurrogateModel(1.0, 0.1, coeffs="experimental", n_sub=4)
    out = model.run_cycles(np.array([0.0, 0.2, 0.2]), np.full(3, 1.0), np.array([2.0, 2.0, 0.4]))
    assert np.isnan(out.values[0]).all() and out.speed_trace[0, 0] == FAIL_REVERSED
    assert np.isnan(out.values[1]).all() and out.speed_trace[1, 0] == FAIL_REVERSED
    assert np.isfinite(out.values[2]).all() and out.speed_end[2] > 0.0
    # the backend names it (the env itself refuses such a box: it needs a cruise for every
    # gait, and a cruise implies thrust at rest > 0)
    backend = SurrogateBackend(model, 2)
    backend.reset(np.array([0.0, 0.0]))
    outcome = backend.run_cycle(np.full(2, 1.0), np.array([2.0, 0.4]))
    assert outcome.failure == [FAILURE_REASONS[FAIL_REVERSED], None]
    assert "speed reversed" in outcome.failure[0]
    assert backend.speed[0] == 0.0 and backend.speed[1] > 0.0


@settings(max_examples=60, deadline=None)
@given(
    log_m=st.floats(-4.0, 4.0),
    log_li=st.floats(-6.0, float(np.log10(2.0))),
    log_ar=st.floats(0.0, 3.0),
    start=st.floats(0.0, 2.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_fuzz_never_reports_an_impossible_speed(log_m, log_li, log_ar, start, seed):
    """Over the config box, U_0 in [0, 2 U_target] and random actions (40 steps): every
    reported speed is finite and >= 0, or the step terminated with a failure string."""
    env = gym.make(
        "swimenv/PitchingSwimmer-v0",
        mass_ratio=10.0**log_m,
        lighthill=10.0**log_li,
        aspect_ratio=10.0**log_ar,
    )
    env.reset(seed=seed)
    sw = env.unwrapped
    sw.backend.reset(np.array([start * float(sw._target[0])]))
    rng = np.random.default_rng(seed)
    for _ in range(40):
        _, reward, terminated, _, info = env.step(rng.uniform(-1.0, 1.0, 2))
        speeds = [info[k] for k in ("speed", "speed_end", "speed_min", "speed_max")]
        if terminated:
            assert isinstance(info["failure"], str) and info["failure"]
            break
        assert info["failure"] is None and np.isfinite(reward)
        assert all(np.isfinite(v) and v >= 0.0 for v in speeds), speeds
