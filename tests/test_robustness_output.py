"""Robustness of what the user sees: seeded baselines, tables in a terminal, progress,
output folders that keep earlier results, benchmark reruns beside the committed results,
and figures that say what they show."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from agents import RandomAgent


# ------------------------------------------------------------------ RandomAgent seeding
def _episode_return(env, agent, seed=1, cycles=12) -> float:
    obs, _ = env.reset(seed=seed)
    total = 0.0
    for _ in range(cycles):
        action, _ = agent.predict(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        if terminated or truncated:
            break
    return total


def test_random_agent_follows_the_env_seed():
    env = gym.make(swimenv.ENV_ID)
    agent = RandomAgent(env)
    returns = [_episode_return(env, agent) for _ in range(3)]
    assert returns[0] == returns[1] == returns[2]
    # another env seed, or another agent seed, is another stream
    assert _episode_return(env, agent, seed=2) != returns[0]
    assert _episode_return(env, RandomAgent(env, seed=5)) != returns[0]
    # a fresh agent on a fresh env reproduces the first return
    env2 = gym.make(swimenv.ENV_ID)
    assert _episode_return(env2, RandomAgent(env2)) == returns[0]


def test_random_agent_in_the_episode_runner_follows_the_episode_env():
    from training.common.episode import run_episode

    probe = gym.make(swimenv.ENV_ID)
    agent = RandomAgent(probe, seed=3)  # made with another env, as evaluate does
    env = gym.make(swimenv.ENV_ID)
    totals = [run_episode(env, agent, seed=1, cycles=10).total_reward for _ in range(3)]
    assert totals[0] == totals[1] == totals[2]


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_random_agent_rejects_a_bad_seed(seed):
    with pytest.raises(ValueError, match="non-negative integer"):
        RandomAgent(gym.make(swimenv.ENV_ID), seed=seed)


def test_random_agent_unseeded_reset_continues_the_stream():
    env = gym.make(swimenv.ENV_ID)
    agent = RandomAgent(env)
    obs, _ = env.reset(seed=1)
    a1 = agent.predict(obs)[0]
    obs, _ = env.reset()
    a2 = agent.predict(obs)[0]
    assert not np.array_equal(a1, a2)
