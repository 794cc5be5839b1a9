"""Agents' API: baselines and learned policies share SB3's ``predict(obs)``."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from agents import (
    FixedGaitAgent,
    LearnedAgent,
    RandomAgent,
    ScalingOptimalAgent,
    gait_to_action,
    load_agent,
)
from agents.learned import find_model
from solver.laws.cruise import optimal_gait


@pytest.fixture(scope="module")
def env():
    return gym.make(swimenv.ENV_ID, target_speed=0.3)


def _agents(env):
    return [ScalingOptimalAgent(env), FixedGaitAgent(env, 1.5, 0.4), RandomAgent(env, seed=1)]


def test_predict_single_and_batch_shapes(env):
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs, obs])
    for agent in _agents(env):
        action, state = agent.predict(obs, deterministic=True)
        assert action.shape == (2,) and state is None
        assert env.action_space.contains(action.astype(np.float32))
        actions, _ = agent.predict(batch)
        assert actions.shape == (3, 2)
        assert np.all(np.abs(actions) <= 1.0)


def test_scaling_optimal_agent_plays_optimal_gait(env):
    obs, _ = env.reset(seed=0)
    agent = ScalingOptimalAgent(env)
    cfg = env.unwrapped.config
    g = optimal_gait(0.3, cfg.aspect_ratio, cfg.lighthill, cfg.chord,
                     (cfg.frequency_range, cfg.amplitude_range), cfg.coeffs)  # fmt: skip
    action, _ = agent.predict(obs)
    np.testing.assert_allclose(action, gait_to_action(cfg, g.frequency, g.amplitude), atol=1e-5)
    _, _, _, _, info = env.step(action)
    assert info["frequency"] == pytest.approx(g.frequency, rel=1e-5)
    assert info["amplitude"] == pytest.approx(g.amplitude, rel=1e-5)


def test_fixed_gait_bounds_and_random_seeding(env):
    with pytest.raises(ValueError, match="outside"):
        FixedGaitAgent(env, 3.0, 0.4)
    obs, _ = env.reset(seed=0)
    a = [RandomAgent(env, seed=7).predict(obs)[0] for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    with pytest.raises(ValueError):
        ScalingOptimalAgent(object())


class _EchoModel:
    """A stand-in policy: returns its (normalised) input's first two entries."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.asarray(obs)[..., :2] * 10.0, state


def test_learned_agent_normalises_like_vecnormalize():
    from stable_baselines3.common.vec_env import VecNormalize

    from swimenv.sb3 import SwimmerVecEnv

    venv = VecNormalize(SwimmerVecEnv(num_envs=4), clip_obs=5.0)
    venv.seed(0)
    venv.reset()
    for _ in range(5):
        venv.step(np.random.default_rng(0).uniform(-1, 1, (4, 2)))
    raw = venv.get_original_obs()
    agent = LearnedAgent.from_vec_normalize(_EchoModel(), venv)
    np.testing.assert_allclose(agent.normalize(raw), venv.normalize_obs(raw), rtol=1e-6)
    action, _ = agent.predict(raw)
    assert np.all(np.abs(action) <= 1.0)  # clipped onto the action box
    plain = LearnedAgent(_EchoModel())
    np.testing.assert_allclose(plain.normalize(raw[0]), raw[0])


def test_load_agent_warns_and_round_trips(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from swimenv.sb3 import SwimmerVecEnv

    venv = VecNormalize(SwimmerVecEnv(num_envs=2))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(32)
    model.save(tmp_path / "model.zip")
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    with pytest.warns(UserWarning, match="pickle"):
        agent = load_agent(tmp_path, algo="ppo")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_agent(tmp_path / "model.zip", algo="ppo", trusted=True)
    obs = venv.get_original_obs()
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    got, _ = agent.predict(obs)
    np.testing.assert_allclose(got, np.clip(expected, -1, 1), atol=1e-6)
    with pytest.raises(ValueError, match="algo"):
        load_agent(tmp_path, algo="dqn", trusted=True)
    with pytest.raises(FileNotFoundError):
        find_model(tmp_path / "missing")


def test_find_model_pairs_checkpoints_with_their_statistics(tmp_path):
    ck = tmp_path / "checkpoints"
    ck.mkdir()
    (ck / "rl_model_100_steps.zip").write_bytes(b"")
    (ck / "rl_model_vecnormalize_100_steps.pkl").write_bytes(b"")
    z, n = find_model(ck / "rl_model_100_steps.zip")
    assert n == ck / "rl_model_vecnormalize_100_steps.pkl"
    (tmp_path / "best_model.zip").write_bytes(b"")
    (tmp_path / "best_vecnormalize.pkl").write_bytes(b"")
    z, n = find_model(tmp_path)
    assert z.name == "best_model.zip" and n.name == "best_vecnormalize.pkl"
