"""The Gymnasium env: API conformance, validation, seeding, physics consistency, vector twin."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode
from hypothesis import given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import swimenv
from agents import FixedGaitAgent, ScalingOptimalAgent, gait_to_action
from solver.laws.cruise import cruise, optimal_gait
from solver.surrogate.model import PARALLEL_MIN_BATCH
from swimenv.envs.task import INFO_KEYS
from swimenv.sb3 import SwimmerVecEnv

ENV_ID = swimenv.ENV_ID


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def test_registered_with_time_limit():
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == swimenv.MAX_EPISODE_STEPS
    assert spec.vector_entry_point is not None
    env = make(aspect_ratio=4.0)
    assert env.spec.kwargs["aspect_ratio"] == 4.0  # keywords are stored in the spec


def test_gymnasium_check_env():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        gym_check_env(make().unwrapped)
        gym_check_env(make(target_changes=3, mass_ratio=0.05).unwrapped)


def test_sb3_check_env():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(make().unwrapped, warn=True)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"aspect_ratio": 0.0}, "aspect_ratio"),
        ({"aspect_ratio": float("nan")}, "aspect_ratio"),
        ({"aspect_ratio": 5000.0}, "aspect_ratio"),
        ({"lighthill": -0.1}, "lighthill"),
        ({"mass_ratio": 0.0}, "mass_ratio"),
        ({"chord": -1.0}, "chord"),
        ({"density": float("inf")}, "density"),
        ({"frequency_range": (2.0, 1.0)}, "frequency_range"),
        ({"amplitude_range": (0.2, 2.5)}, "amplitude_range"),
        ({"amplitude_range": "wide"}, "amplitude_range"),
        ({"target_speed": 50.0}, "target_speed"),
        ({"target_speed_range": (0.0001, 0.2)}, "target_speed_range"),
        ({"target_speed": 0.2, "target_speed_range": (0.1, 0.2)}, "not both"),
        ({"coefficients": "no-such-set"}, "coefficients"),
        ({"backend": "cfd"}, "backend"),
        ({"n_substeps": 3}, "n_substeps"),
        ({"speed_weight": -1.0}, "speed_weight"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"not_a_keyword": 1}, "not_a_keyword"),
    ],
)
def test_bad_keywords_raise_clear_errors(kwargs, word):
    with pytest.raises(ValueError, match=word):
        make(**kwargs)


def test_nan_action_raises_and_out_of_box_is_clipped():
    env = make(target_speed=0.2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    env.reset(seed=0)
    _, _, _, _, clipped = env.step(np.array([5.0, -7.0], dtype=np.float32))
    env.reset(seed=0)
    _, _, _, _, edge = env.step(np.array([1.0, -1.0], dtype=np.float32))
    assert clipped == edge
    assert clipped["frequency"] == pytest.approx(2.5)
    assert clipped["amplitude"] == pytest.approx(0.2)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, *_ = env.step(a)
        out.extend([obs, np.array([reward])])
    return np.concatenate(out)


def test_seeding_determinism():
    actions = np.random.default_rng(1).uniform(-1, 1, (20, 2)).astype(np.float32)
    a = rollout(make(), 7, actions)
    b = rollout(make(), 7, actions)
    c = rollout(make(), 8, actions)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-1e6, 1e6, allow_nan=False), st.floats(-1e6, 1e6, allow_nan=False)),
        min_size=1,
        max_size=40,
    ),
    st.integers(0, 2**31 - 1),
)
def test_fuzz_actions_never_give_nan(actions, seed):
    env = make(mass_ratio=0.05)  # light swimmer: the stiffest dynamics in the range
    obs, _ = env.reset(seed=seed)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(np.array(a, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert all(np.isfinite(info[k]) for k in INFO_KEYS)
        assert info["speed"] >= 0.0
        assert not terminated


def test_extreme_gait_corners_stay_finite():
    env = make(aspect_ratio=1000.0, lighthill=0.05, initial_speed=0.0)
    env.reset(seed=0)
    for a in [(-1, -1), (1, 1), (-1, 1), (1, -1)] * 10:
        obs, reward, *_ = env.step(np.array(a, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def test_fixed_gait_relaxes_to_scaling_law_cruise():
    env = make(aspect_ratio=2.0, lighthill=0.1, initial_speed=0.0, target_speed=0.2)
    agent = FixedGaitAgent(env, frequency=1.0, amplitude=0.4)
    obs, _ = env.reset(seed=0)
    for _ in range(150):
        obs, _, _, _, info = env.step(agent.predict(obs)[0])
    expected = cruise(2.0, 0.4, 0.1)
    assert info["speed"] == pytest.approx(expected.speed(1.0, 0.1), rel=1e-6)
    assert info["predicted_speed"] == pytest.approx(expected.speed(1.0, 0.1), rel=1e-6)
    assert info["power"] == pytest.approx(expected.power(1.0, 0.1), rel=1e-5)
    assert info["k"] == pytest.approx(expected.k, rel=1e-6)
    assert info["C_T"] == pytest.approx(expected.C_T, rel=1e-5)
    assert info["C_P"] == pytest.approx(expected.C_P, rel=1e-5)
    # at cruise thrust balances drag and eta = T U / P = C_T / C_P
    assert info["thrust"] == pytest.approx(info["drag"], rel=1e-5)
    assert info["efficiency"] == pytest.approx(expected.efficiency, rel=1e-5)


def test_speed_has_inertia():
    """A heavier swimmer approaches cruise more slowly (M dU/dt = T - D)."""
    speeds = {}
    for m in (1.0, 4.0):
        env = make(mass_ratio=m, initial_speed=0.0, target_speed=0.2)
        env.reset(seed=0)
        _, _, _, _, info = env.step(gait_to_action(env.unwrapped.config, 1.0, 0.4))
        speeds[m] = info["speed_end"]
    assert 0 < speeds[4.0] < speeds[1.0]


def steady_reward(task, frequency, amplitude, target):
    """The env's reward at the scaling-law cruise of gait (f, A*)."""
    cfg = task.config
    k = np.interp(amplitude, task.amps, task.st_cruise) / amplitude
    u = frequency * cfg.chord / k
    c_p = np.interp(amplitude, task.amps, task.cp_cruise)
    power = cfg.density * task.planform_area * (frequency * amplitude * cfg.chord) ** 2 * u * c_p
    useful = 0.5 * cfg.density * cfg.lighthill * task.planform_area * target**3
    return -cfg.speed_weight * np.abs(u / target - 1) - cfg.power_weight * power / useful


@pytest.mark.parametrize("coefficients", ["numerical", "experimental"])
@pytest.mark.parametrize("target", [0.15, 0.3])
def test_reward_optimum_is_the_scaling_optimal_gait(coefficients, target):
    """At steady state the reward peaks at optimal_gait: on the target-speed family the
    reward is -w_P/eta, and leaving the family in frequency costs more than it saves."""
    env = make(coefficients=coefficients, target_speed=target, initial_speed=target)
    task = env.unwrapped.task
    best = optimal_gait(target, 2.0, 0.1, 0.1, ((0.5, 2.5), (0.2, 0.6)), coefficients)
    amps = np.linspace(0.2, 0.6, 2001)
    freqs = np.interp(amps, task.amps, task.st_cruise) / amps * target / 0.1
    ok = (freqs >= 0.5) & (freqs <= 2.5)
    family = np.where(ok, steady_reward(task, freqs, amps, target), -np.inf)
    assert amps[np.argmax(family)] == pytest.approx(best.amplitude, abs=2e-4)
    r_best = steady_reward(task, best.frequency, best.amplitude, target)
    assert family.max() <= r_best + 1e-6  # tables good to ~5e-7
    for df in (-0.01, 0.01):
        f = min(max(best.frequency * (1 + df), 0.5), 2.5)
        for da in (-0.01, 0.0, 0.01):
            a = min(max(best.amplitude + da, 0.2), 0.6)
            if abs(f - best.frequency) > 1e-9 or abs(a - best.amplitude) > 1e-9:
                assert steady_reward(task, f, a, target) < r_best
    # the env's own reward for the optimal gait at cruise is that maximum
    env.reset(seed=0)
    for _ in range(100):
        _, r, *_ = env.step(gait_to_action(env.unwrapped.config, best.frequency, best.amplitude))
    assert r == pytest.approx(r_best, abs=1e-5)


def test_scaling_optimal_agent_holds_target_with_least_power():
    env = make(target_speed=0.15, initial_speed=0.05)
    agent = ScalingOptimalAgent(env)
    obs, _ = env.reset(seed=0)
    for _ in range(120):
        obs, _, _, _, info = env.step(agent.predict(obs)[0])
    assert info["speed"] == pytest.approx(0.15, rel=1e-4)
    assert info["power"] == pytest.approx(agent.gait(0.15).power, rel=1e-3)


def test_render_rgb_array():
    env = make(render_mode="rgb_array", target_speed=0.2)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(2, dtype=np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something is drawn
    env.close()


# ------------------------------------------------------------------------------ vector env
def test_vector_env_matches_single_env():
    """Each sub-env of the batch follows the same dynamics as a single env."""
    n = 5
    venv = gym.make_vec(ENV_ID, num_envs=n, target_speed=0.2, initial_speed=0.1)
    env = make(target_speed=0.2, initial_speed=0.1)
    venv.reset(seed=0)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (10, n, 2)).astype(np.float32)
    for batch in actions:
        vobs, vrew, *_ = venv.step(batch)
    for i in range(n):
        env.reset(seed=0)
        for batch in actions:
            obs, rew, *_ = env.step(batch[i])
        np.testing.assert_allclose(vobs[i], obs, rtol=1e-6)
        assert vrew[i] == pytest.approx(rew, rel=1e-9)


def test_vector_env_parallel_batch_equals_serial():
    """A batch big enough for the multi-threaded kernel gives the single-env numbers."""
    n = PARALLEL_MIN_BATCH + 16  # big enough for the multi-threaded kernel
    actions = np.random.default_rng(3).uniform(-1, 1, (n, 2))
    venv = gym.make_vec(ENV_ID, num_envs=n, target_speed=0.2, initial_speed=0.1)
    venv.reset(seed=0)
    batch_obs = venv.step(actions)[0]
    single = make(target_speed=0.2, initial_speed=0.1)
    for i in range(n):
        single.reset(seed=0)
        np.testing.assert_allclose(batch_obs[i], single.step(actions[i])[0], rtol=1e-6)


def test_vector_env_next_step_autoreset_and_truncation():
    venv = gym.make_vec(ENV_ID, num_envs=3, max_episode_steps=4)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    venv.reset(seed=0)
    a = np.zeros((3, 2), dtype=np.float32)
    for _ in range(3):
        _, _, term, trunc, _ = venv.step(a)
        assert not trunc.any() and not term.any()
    _, _, _, trunc, _ = venv.step(a)
    assert trunc.all()
    obs, reward, term, trunc, info = venv.step(a)  # the reset step
    assert not trunc.any() and np.all(reward == 0.0) and not info["_speed"].any()
    assert np.all(obs[:, 2:] == 0.0)  # fresh episodes: no power/thrust yet, centre gait


def test_vector_env_same_step_autoreset():
    venv = swimenv.envs.vector.PitchingSwimmerVectorEnv(
        num_envs=2, max_episode_steps=2, autoreset_mode="SameStep"
    )
    venv.reset(seed=0)
    a = np.zeros((2, 2))
    venv.step(a)
    obs, _, _, trunc, info = venv.step(a)
    assert trunc.all() and info["_final_obs"].all()
    assert np.all(obs[:, 2:] == 0.0) and not np.all(info["final_obs"][:, 2:] == 0.0)


def test_vector_env_spaces():
    venv = gym.make_vec(ENV_ID, num_envs=4)
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    obs, *_ = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)


def test_sb3_vec_env_adapter():
    from stable_baselines3.common.vec_env import VecNormalize

    venv = SwimmerVecEnv(num_envs=4, max_episode_steps=3)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (4, 6)
    for _ in range(3):
        obs, rew, dones, infos = venv.step(np.zeros((4, 2)))
    assert dones.all()
    assert all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == (6,) for i in infos)
    assert np.all(obs[:, 2:] == 0.0)  # already reset
    norm = VecNormalize(venv)
    norm.reset()
    norm.step(np.zeros((4, 2)))
