"""The env on the BEM backend: same spaces and info, persistence, failures end episodes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from solver.bem import SimulationError
from swimenv.envs.task import INFO_KEYS

FAST = dict(backend="bem", resolution="coarse", steps_per_cycle=12, target_speed=0.2)


def test_bem_env_steps_share_spaces_and_info_with_surrogate():
    env = gym.make(swimenv.ENV_ID, **FAST)
    sur = gym.make(swimenv.ENV_ID, target_speed=0.2)
    assert env.observation_space == sur.observation_space
    assert env.action_space == sur.action_space
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    swimmer = env.unwrapped.backend.swimmer
    for action in ([0.0, 0.0], [1.0, -1.0]):
        obs, reward, terminated, truncated, info = env.step(np.array(action, dtype=np.float32))
        assert not terminated and np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert set(INFO_KEYS) <= set(info)
        assert info["predicted_speed"] > 0 and info["speed"] > 0
    # the simulation persists across steps: same swimmer, wake growing, time advancing
    assert env.unwrapped.backend.swimmer is swimmer
    assert swimmer.cycle_index == 2 and swimmer.wake.n_panels > 0
    env.reset(seed=1)
    assert env.unwrapped.backend.swimmer is not swimmer  # fresh simulation on reset


def test_bem_solver_failure_terminates_with_reason(monkeypatch):
    env = gym.make(swimenv.ENV_ID, **FAST)
    env.reset(seed=0)

    def explode(*args, **kwargs):
        raise SimulationError("non-finite doublet strengths", 7)

    monkeypatch.setattr(env.unwrapped.backend.swimmer, "run_cycle", explode)
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert terminated and not truncated
    assert "non-finite doublet strengths at step 7" in info["failure"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"resolution": "ultra"}, "resolution"),
        ({"steps_per_cycle": 3}, "steps_per_cycle"),
        ({"initial_speed": 0.0}, "initial_speed"),
        ({"bem_threads": 0}, "bem_threads"),
        ({"bem_threads": 1.5}, "bem_threads"),
        ({"bem_threads": True}, "bem_threads"),
    ],
)
def test_bem_keywords_validated(kwargs, word):
    with pytest.raises(ValueError, match=word):
        gym.make(swimenv.ENV_ID, **{**FAST, **kwargs})


def test_native_vector_env_refuses_bem():
    with pytest.raises(ValueError, match="surrogate only") as err:
        gym.make_vec(swimenv.ENV_ID, num_envs=2, backend="bem")
    # points to the processes (fast on several cores), with 'sync' as the one-process choice
    assert "vectorization_mode='async'" in str(err.value) and "'sync'" in str(err.value)


VEC = dict(backend="bem", resolution="coarse", steps_per_cycle=8, target_speed=0.2)
VEC_SEEDS = [1, 2]
VEC_ACTIONS = np.array(
    [[[0.2, -0.3], [-0.5, 0.5]], [[1.0, 1.0], [-1.0, 0.0]], [[0.0, 0.0], [0.3, -1.0]]],
    dtype=np.float32,
)  # (steps, envs, 2)


def _single_env_trajectories():
    """Observations (steps + 1, envs, 6) and rewards (steps, envs) of one gym.make env each."""
    obs, rewards = [], []
    for i, seed in enumerate(VEC_SEEDS):
        env = gym.make(swimenv.ENV_ID, **VEC)
        o, _ = env.reset(seed=seed)
        obs.append([o])
        rewards.append([])
        for step in VEC_ACTIONS:
            o, r, terminated, _, _ = env.step(step[i])
            assert not terminated
            obs[-1].append(o)
            rewards[-1].append(r)
        env.close()
    return np.swapaxes(np.array(obs), 0, 1), np.array(rewards).T


def _vector_trajectories(venv):
    o, _ = venv.reset(seed=VEC_SEEDS)
    obs, rewards = [o], []
    for step in VEC_ACTIONS:
        o, r, terminated, _, _ = venv.step(step)
        assert not terminated.any()
        obs.append(o)
        rewards.append(r)
    venv.close()
    return np.array(obs), np.array(rewards)


def test_sync_and_async_vector_bem_envs_match_single_envs():
    """gym.make_vec with backend='bem': the same trajectories as one gym.make env per seed.

    Async with a forkserver: this test process may have run the BEM's GNU OpenMP threads
    already (the default fork is covered in a fresh process below)."""
    obs, rewards = _single_env_trajectories()
    sync = gym.make_vec(swimenv.ENV_ID, num_envs=2, vectorization_mode="sync", **VEC)
    workers = gym.make_vec(
        swimenv.ENV_ID,
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": "forkserver"},
        **VEC,
    )
    for venv in (sync, workers):
        v_obs, v_rewards = _vector_trajectories(venv)
        np.testing.assert_array_equal(v_obs, obs)
        # float64 rewards agree to the last bits only: seen in CI, 7e-16 relative on 2 of 6
        # (the reductions of the BLAS and SIMD kernels depend on array alignment, which
        # differs between processes and allocations); observations are float32 and equal
        np.testing.assert_allclose(v_rewards, rewards, rtol=1e-12, atol=0)
    assert obs[-1, 0, 0] != obs[-1, 1, 0]  # the two envs really differ


def _make_bem_env(seed: int):
    """A picklable env factory for SB3's SubprocVecEnv (one BEM env per worker process)."""

    def make():
        env = gym.make(swimenv.ENV_ID, **VEC)
        env.reset(seed=seed)
        return env

    return make


def test_sb3_subproc_vec_env_runs_bem_envs_like_single_envs():
    """Stable-Baselines3's SubprocVecEnv (forkserver workers) steps BEM envs to the same
    trajectories as one gym.make env per seed (SB3 seeds the workers through ``seed``)."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    obs, rewards = _single_env_trajectories()
    venv = SubprocVecEnv([_make_bem_env(s) for s in VEC_SEEDS], start_method="forkserver")
    try:
        venv.seed(VEC_SEEDS[0])  # SB3 gives worker i the seed + i: VEC_SEEDS = [1, 2]
        got_obs, got_rewards = [venv.reset()], []
        for step in VEC_ACTIONS:
            o, r, done, _ = venv.step(step)
            assert not done.any()
            got_obs.append(o)
            got_rewards.append(r)
    finally:
        venv.close()
    np.testing.assert_array_equal(np.array(got_obs), obs)
    # SB3 hands rewards on as float32
    np.testing.assert_allclose(np.array(got_rewards), rewards, rtol=1e-6)


_FORK_SCRIPT = """
import json, sys
import numpy as np, gymnasium as gym
import swimenv
from tests.test_env_bem import VEC, _vector_trajectories

# the default start method (fork on Linux), from a process that has run no BEM yet
venv = gym.make_vec(swimenv.ENV_ID, num_envs=2, vectorization_mode="async", **VEC)
obs, rewards = _vector_trajectories(venv)
# after a BEM step here (numba's OpenMP threads started), a forked worker cannot run it
env = gym.make(swimenv.ENV_ID, **VEC)
env.reset(seed=0)
env.step(np.zeros(2, dtype=np.float32))
import numba
error = None
if numba.threading_layer() == "omp":
    venv = gym.make_vec(swimenv.ENV_ID, num_envs=2, vectorization_mode="async", **VEC)
    try:
        venv.reset(seed=0)
    except RuntimeError as exc:
        error = str(exc)
    venv.close()
else:
    error = "skip"
json.dump({"obs": obs.tolist(), "rewards": rewards.tolist(), "error": error}, sys.stdout)
"""


def test_async_bem_envs_with_the_default_fork_in_a_fresh_process():
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    run = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _FORK_SCRIPT],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    obs, rewards = _single_env_trajectories()
    np.testing.assert_array_equal(np.array(got["obs"], dtype=np.float32), obs)
    np.testing.assert_allclose(np.array(got["rewards"]), rewards, rtol=1e-12, atol=0)
    if got["error"] != "skip":  # numba on GNU OpenMP: a clear error, not a killed worker
        assert "forkserver" in got["error"] and "GNU OpenMP" in got["error"]


def test_bem_threads_do_not_change_the_physics():
    # the kernels' thread count only reorders float sums (float32 roll-up: ~1e-6)
    out = []
    for threads in (1, 2):
        env = gym.make(swimenv.ENV_ID, bem_threads=threads, **FAST)
        env.reset(seed=3)
        _, _, _, _, info = env.step(np.array([0.2, -0.3], dtype=np.float32))
        out.append((info["speed"], info["power"]))
        env.close()
    np.testing.assert_allclose(out[0], out[1], rtol=1e-5)


def test_bem_backend_always_passes_the_start_speed(monkeypatch):
    """No path leaves the panel method to pick a start speed: reset passes U_0 explicitly,
    and a cycle before any reset is a reported failure, not a default start."""
    import solver.bem
    from swimenv.backends.bem import BEMBackend

    made = []

    class Recorder:
        def __init__(self, **kwargs):
            made.append(kwargs)
            self.U = kwargs["initial_speed"]

    backend = BEMBackend(aspect_ratio=2.0, lighthill=0.1, resolution="coarse", steps_per_cycle=12)
    out = backend.run_cycle(np.array([1.0]), np.array([0.4]))  # never reset
    assert not out.ok and "not reset" in out.failure[0] and backend.swimmer is None
    monkeypatch.setattr(solver.bem, "make_swimmer", Recorder)
    backend.reset(np.array([0.17]))
    assert made == [
        dict(
            mode="self_propelled",
            initial_speed=0.17,
            aspect_ratio=2.0,
            lighthill=0.1,
            resolution="coarse",
            steps_per_cycle=12,
        )
    ]
    with pytest.raises(ValueError, match="initial_speed"):
        BEMBackend(aspect_ratio=2.0, lighthill=0.1, initial_speed=0.2)
    with pytest.raises(ValueError, match="bem_threads"):
        BEMBackend(aspect_ratio=2.0, lighthill=0.1, bem_threads=0)
    # the env's start speed is the swimmer's
    env = gym.make(swimenv.ENV_ID, **FAST)
    _, info = env.reset(seed=4)
    assert made[-1]["initial_speed"] == info["speed"] > 0
    assert env.unwrapped.backend.bem_threads == 1
    assert env.unwrapped.backend.compiled_cycle() is None
