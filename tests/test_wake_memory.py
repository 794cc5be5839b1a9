"""The surrogate's wake memory (solver.surrogate.wake_memory, dynamics="wake_lag") and its fit."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import solver.surrogate.wake_memory as wm
from solver.surrogate.integrator import net_force
from solver.surrogate.model import SurrogateModel
from solver.surrogate.wake_memory import MEMORY_FIELDS, WakeMemory, load_wake_memory
from swimenv.backends.surrogate import SurrogateBackend
from swimenv.envs.pitching_swimmer import PitchingSwimmerEnv
from swimenv.envs.vector import PitchingSwimmerVectorEnv
from training.study.fit_wake import DESIGN, fit_memory, synthetic_response

#: Coefficients of the magnitude the BEM gives at AR 2 (a stand-in, not the shipped file).
KNOWN = WakeMemory(
    2.0, 1.15, 0.22, -0.002, -0.067, -0.015, 0.75, 1.37, -0.08, -0.39, -0.57, -0.14, -0.11
)


def _write(path, blocks):
    path.write_text(json.dumps({"source": "test", "aspect_ratios": blocks}))
    return path


@pytest.fixture
def zero_file(tmp_path, monkeypatch):
    """A coefficient file of zeros at AR 1-10, made the default."""
    zero = {k: 0.0 for k in MEMORY_FIELDS}
    path = _write(tmp_path / "zero.json", {"1": zero, "10": zero})
    monkeypatch.setattr(wm, "DATA_FILE", path)
    return path


@pytest.fixture
def known_file(tmp_path, monkeypatch):
    block = {k: getattr(KNOWN, k) for k in MEMORY_FIELDS}
    path = _write(tmp_path / "known.json", {"1": block, "4": block})
    monkeypatch.setattr(wm, "DATA_FILE", path)
    return path


def _actions(rng, n, steps):
    return rng.uniform(-1, 1, size=(steps, n, 2))


def _trajectory(env, actions):
    obs, _ = env.reset(seed=3)
    out = [obs]
    for a in actions:
        obs, reward, term, trunc, info = env.step(a)
        out += [obs, reward, info["power"], info["thrust"], info["speed"]]
    return out


def test_zero_memory_is_the_quasi_steady_surrogate_bit_for_bit(zero_file):
    actions = _actions(np.random.default_rng(0), 6, 12)
    kw = dict(num_envs=6, max_episode_steps=5)  # resets inside the run
    ref = _trajectory(PitchingSwimmerVectorEnv(**kw), actions)
    lag = _trajectory(PitchingSwimmerVectorEnv(dynamics="wake_lag", **kw), actions)
    for a, b in zip(ref, lag, strict=True):
        np.testing.assert_array_equal(a, b)


def test_single_env_fused_step_equals_the_backend_cycle(known_file):
    """The env's one-kernel step and SurrogateBackend.run_cycle run the same memory."""
    env = PitchingSwimmerEnv(dynamics="wake_lag", initial_speed=0.2)
    env.reset(seed=0)
    model = SurrogateModel(2.0, 0.1, coeffs="numerical", n_sub=4)  # the env's n_substeps
    backend = SurrogateBackend(model, 1, memory=load_wake_memory(2.0))
    backend.reset(np.array([0.2]))
    for g in ([0.0, 0.5], [1.0, -1.0], [-1.0, 1.0], [0.3, 0.3]):
        _, _, _, _, info = env.step(np.array(g))
        out = backend.run_cycle(np.array([info["frequency"]]), np.array([info["amplitude"]]))
        assert out.cycle.power[0] == info["power"]
        assert out.cycle.speed_mean[0] == info["speed"]


def test_memory_transient_follows_a_switch_and_dies_out(known_file):
    """A step up in A*: the first cycle carries the excess power and thrust, which decay
    with the wake's memory; a reset starts a fresh wake again."""
    model = SurrogateModel(2.0, 0.1, coeffs="bem")
    lag = SurrogateBackend(model, 1, memory=load_wake_memory(2.0))
    qs = SurrogateBackend(model, 1)
    excess = []
    for backend in (lag, qs):
        backend.reset(np.array([0.2]))
    for f, a in [(1.5, 0.2)] * 8 + [(1.5, 0.5)] * 8:
        p = [b.run_cycle(np.array([f]), np.array([a])).cycle.power[0] for b in (lag, qs)]
        excess.append(p[0] - p[1])
    first = excess[8]
    assert first > 0 and abs(excess[7]) < 0.02 * first  # settled before, jump after
    assert abs(excess[-1]) < 0.1 * first  # and gone again
    lag.reset(np.array([0.2]))
    np.testing.assert_array_equal(lag.wake, wm.fresh_wake(1))


def test_half_kicks_match_a_constant_extra_force():
    """The thrust excess as two half impulses gives the cycle-mean and end speed of the
    ODE with that constant force added (solve_ivp), to a small fraction of the kick."""
    model = SurrogateModel(2.0, 0.1, mass_ratio=1.0, coeffs="bem")
    memory = WakeMemory(2.0, 0.0, 0.3, *[0.0] * 10)  # a fresh wake, x = 1: dT = 0.3 rho S_p V^2
    backend = SurrogateBackend(model, 1, memory=memory)
    u0, f, a = 0.15, 1.5, 0.4
    backend.reset(np.array([u0]))
    out = backend.run_cycle(np.array([f]), np.array([a])).cycle
    v = f * a * model.chord
    d_t = model.density * model.planform_area * v * v * 0.3
    p, c, psi, w_max = model._p, model._c, model._psi, model._w_max

    def rhs(t, y):
        t_u, d_u = net_force(y[0], f, a, p, c, psi, w_max)
        return [(t_u + d_t - d_u) / model.mass, y[0]]

    sol = solve_ivp(rhs, (0, 1 / f), [u0, 0.0], rtol=1e-10, atol=1e-12)
    kick = d_t / (f * model.mass)
    assert abs(out.speed_end[0] - sol.y[0, -1]) < 0.05 * kick
    assert abs(out.speed_mean[0] - sol.y[1, -1] * f) < 0.05 * kick


def test_identification_recovers_known_coefficients():
    rng = np.random.default_rng(1)
    runs = [
        synthetic_response(KNOWN, u, rng.uniform(0.005, 0.1, size=(len(DESIGN), 2)))
        for u in (0.12, 0.25)
    ]
    fit = fit_memory(runs)["coefficients"]
    for key in MEMORY_FIELDS:
        assert fit[key] == pytest.approx(getattr(KNOWN, key), abs=1e-9)


def test_shipped_coefficients_cover_the_compared_aspect_ratios():
    for ar in (1.0, 2.0, 3.0, 4.0, 10.0):
        memory = load_wake_memory(ar)
        assert memory.beta_t > 0 and memory.beta_p > 0  # the memory fades
        assert memory.b1 > 0  # a step up in V costs power in its first cycle
    low, mid, high = (load_wake_memory(ar).b1 for ar in (2.0, 2.8, 4.0))
    assert min(low, high) <= mid <= max(low, high)  # log-AR interpolation


def test_bad_input_names_the_fix(tmp_path, zero_file):
    with pytest.raises(ValueError, match="dynamics"):
        PitchingSwimmerEnv(dynamics="wake")
    with pytest.raises(ValueError, match="BEM carries its own"):
        PitchingSwimmerEnv(backend="bem", dynamics="wake_lag")
    with pytest.raises(ValueError, match=r"missing for AR = 50.*fit-wake"):
        PitchingSwimmerEnv(dynamics="wake_lag", aspect_ratio=50.0)
    with pytest.raises(ValueError, match="not found.*fit-wake"):
        load_wake_memory(2.0, tmp_path / "none.json")
    bad = _write(tmp_path / "bad.json", {"2": {"beta": 1.0}})
    with pytest.raises(ValueError, match="AR 2"):
        load_wake_memory(2.0, bad)
    with pytest.raises(ValueError, match="finite"):
        WakeMemory(2.0, float("nan"), *[0.0] * 11)


def test_output_error_refinement_fits_a_free_swimmer():
    """Stage 2 of the fit: from a perturbed start, the refinement makes the surrogate
    follow a self-propelled response that the model itself produced."""
    from training.study.fit_wake import LIGHTHILL, refine_memory, simulate

    cycles = 4
    run = {
        "aspect_ratio": 2.0,
        "lighthill": LIGHTHILL,
        "held_speed": 0.3,
        "frequency": list(np.repeat([g[0] for g in DESIGN], cycles)),
        "amplitude": list(np.repeat([g[1] for g in DESIGN], cycles)),
    }
    run.update(simulate(KNOWN, run))
    start = {k: getattr(KNOWN, k) * 1.3 for k in MEMORY_FIELDS}
    fit = refine_memory(start, [run])
    assert fit["output_rms"]["linear"] > 1e-3  # the start is visibly off
    assert fit["output_rms"]["refined"] < 1e-6
