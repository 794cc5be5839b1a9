"""DaskVecEnv: sub-envs in dask actors step like in-process envs and survive worker deaths."""

from __future__ import annotations

import os
import signal
import sys
import time

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from solver.gait import get_family
from swimenv import dask_vec
from swimenv.dask_vec import DaskVecEnv, local_cluster, make_dask_vec_env
from swimenv.envs.task import INFO_KEYS

distributed = pytest.importorskip("distributed")

# the cheap BEM settings of tests/test_env_bem.py
BEM = dict(backend="bem", resolution="coarse", steps_per_cycle=8, target_speed=0.2)
SURROGATE = dict(target_speed=0.2)
SEED = 1  # sub-env i is reset with SEED + i


@pytest.fixture(scope="module")
def client():
    """Two single-threaded worker processes shared by the tests (restarted if killed)."""
    cluster = local_cluster(2)
    with distributed.Client(cluster, direct_to_workers=True) as c:
        yield c
    cluster.close()


def _actions(steps: int, n: int, width: int = 2) -> np.ndarray:
    return np.random.default_rng(7).uniform(-1, 1, (steps, n, width)).astype(np.float32)


def _in_process(kwargs: dict, actions: np.ndarray, max_steps: int):
    """What SB3's same-step autoreset gives for one gym.make env per sub-env: observations
    (steps + 1, n, 6), rewards, dones, speed and power (steps, n), terminal observations."""
    n = actions.shape[1]
    obs, rewards, dones, speed, power, final = [], [], [], [], [], {}
    for i in range(n):
        env = gym.make(swimenv.ENV_ID, max_episode_steps=max_steps, **kwargs)
        o, _ = env.reset(seed=SEED + i)
        rows = [o]
        for t, action in enumerate(actions[:, i]):
            o, r, terminated, truncated, info = env.step(action)
            assert info["failure"] is None
            dones.append(terminated or truncated)
            rewards.append(r)
            speed.append(info["speed"])
            power.append(info["power"])
            if dones[-1]:
                final[t, i] = o
                o, _ = env.reset()
            rows.append(o)
        obs.append(rows)
        env.close()
    shape = (n, len(actions))
    return (
        np.swapaxes(np.array(obs), 0, 1),
        *(np.array(x).reshape(shape).T for x in (rewards, dones, speed, power)),
        final,
    )


def _numba_cache_misses():
    """A function for workers: how many kernels of the project's modules they compiled
    instead of loading them from numba's on-disk cache. Made here so that it is pickled
    by value: by reference, a worker would import this module (and SB3 with it)."""

    def misses() -> int:
        from numba.core.dispatcher import Dispatcher

        count = 0
        for name, module in list(sys.modules.items()):
            if name.split(".")[0] in ("solver", "swimenv"):
                for obj in list(vars(module).values()):
                    if isinstance(obj, Dispatcher):
                        count += sum(obj.stats.cache_misses.values())
        return count

    return misses


@pytest.mark.parametrize(
    ("kwargs", "steps", "max_steps"),
    [(BEM, 3, 2), (SURROGATE, 7, 3), ({**BEM, "gait": "fourier"}, 3, 2)],
    ids=["bem", "surrogate", "bem_fourier"],
)
def test_trajectories_match_in_process_envs(client, kwargs, steps, max_steps):
    """Same seeds, same actions: the actors' observations, rewards, dones and infos are
    those of in-process envs, across a same-step autoreset (time limit ``max_steps``); the
    action width and the observation are the gait family's."""
    width = get_family(kwargs.get("gait", "sine")).width
    actions = _actions(steps, 2, width)
    obs, rewards, dones, speed, power, final = _in_process(kwargs, actions, max_steps)
    assert dones.any() and obs[-1, 0, 0] != obs[-1, 1, 0]  # autoresets; the envs differ
    venv = DaskVecEnv(2, client=client, max_episode_steps=max_steps, **kwargs)
    try:
        assert venv.action_space.shape == (width,)
        assert venv.observation_space.shape == (4 + width,) == obs.shape[2:]
        shape_names = get_family(kwargs.get("gait", "sine")).param_names[2:]
        assert venv.info_keys == (*INFO_KEYS, *shape_names)
        with pytest.raises(ValueError, match=f"shape \\(2, {width}\\)"):
            venv.step_async(np.zeros((2, width + 1)))
        assert venv.seed(SEED) == [SEED, SEED + 1]
        got = [venv.reset()]
        for t, action in enumerate(actions):
            o, r, d, infos = venv.step(action)
            got.append(o)
            assert r.dtype == np.float32 and d.dtype == bool
            np.testing.assert_array_equal(d, dones[t])
            # float32 rewards as in SB3; the float64 physics agree to the last bits (see
            # test_env_bem: reductions depend on array alignment, which differs by process)
            np.testing.assert_allclose(r, rewards[t], rtol=1e-6)
            got_speed = [info["speed"] for info in infos]
            got_power = [info["power"] for info in infos]
            np.testing.assert_allclose(got_speed, speed[t], rtol=1e-12, atol=0)
            np.testing.assert_allclose(got_power, power[t], rtol=1e-12, atol=0)
            for i, info in enumerate(infos):
                assert info["failure"] is None and isinstance(info["speed"], float)
                assert all(np.isfinite(info[name]) for name in shape_names)
                if d[i]:
                    np.testing.assert_array_equal(info["terminal_observation"], final[t, i])
                    assert info["TimeLimit.truncated"] is True
                else:
                    assert "terminal_observation" not in info
        np.testing.assert_array_equal(np.array(got), obs)
        # only the first actor's worker may compile (a cold cache); the others load it
        misses = client.run(_numba_cache_misses())
        assert sum(m > 0 for m in misses.values()) <= 1, misses
    finally:
        venv.close()
    assert client.status == "running"  # a given client stays open


def test_sub_envs_spread_over_workers_without_sb3_and_with_one_numba_thread(client):
    venv = DaskVecEnv(2, client=client, **SURROGATE)
    try:
        assert sorted(venv.addresses) == sorted(client.scheduler_info(n_workers=-1)["workers"])
        assert venv.worker_numba_threads == 1 and venv.failure_reward == -10.0
        # (a lambda: a bound os.environ.get would carry this process's environment along)
        threads = client.run(lambda: os.environ.get("NUMBA_NUM_THREADS"))
        assert set(threads.values()) == {"1"}
        # the actor class travels by value: workers import neither this module nor torch
        imported = client.run(lambda: {"stable_baselines3", "swimenv.dask_vec"} & set(sys.modules))
        assert all(not names for names in imported.values()), imported
        with pytest.raises(gym.error.ResetNeeded):
            venv.step(np.zeros((2, 2), np.float32))
        venv.reset()
        with pytest.raises(ValueError, match="finite") as err:  # the env's error, with origin
            venv.step(np.full((2, 2), np.nan, np.float32))
        assert "sub-env 0 on dask worker" in err.value.__notes__[0]
        with pytest.raises(ValueError, match="shape"):
            venv.step_async(np.zeros((3, 2)))
        assert venv.get_attr("render_mode") == [None, None]
        assert venv.get_attr("spec", indices=1)[0].max_episode_steps == swimenv.MAX_EPISODE_STEPS
        venv.set_attr("note", "x", indices=[0])
        assert venv.get_attr("note", indices=0) == ["x"]
        obs = venv.env_method("reset", seed=5, indices=[1])[0][0]
        reference = gym.make(swimenv.ENV_ID, **SURROGATE).reset(seed=5)[0]
        np.testing.assert_array_equal(obs, reference)
        assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [True, True]
        assert venv.env_is_wrapped(gym.wrappers.RecordVideo) == [False, False]
    finally:
        venv.close()


def _wait_until_gone(pid: int, timeout: float = 20.0) -> None:
    """Until process ``pid`` is dead (reaped, or a zombie its nanny has yet to reap)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return
        except FileNotFoundError:
            return
        time.sleep(0.02)
    raise AssertionError(f"worker process {pid} still alive after SIGKILL")


def test_a_killed_worker_ends_its_episode_and_training_goes_on(client, monkeypatch):
    # waits check the actor every 5 ms instead of every second: steps outlast a check
    monkeypatch.setattr(dask_vec, "_POLL_S", 0.005)
    venv = DaskVecEnv(2, client=client, **BEM)
    try:
        venv.seed(SEED)
        venv.reset()
        actions = _actions(6, 2)
        for action in actions[:2]:
            last_obs, _, dones, step_infos = venv.step(action)
            assert not dones.any(), [info["failure"] for info in step_infos]
        dead = venv.addresses[0]
        pid = client.run(os.getpid)[dead]
        os.kill(pid, signal.SIGKILL)
        _wait_until_gone(pid)
        obs, rewards, dones, infos = venv.step(actions[2])
        assert dones.tolist() == [True, False], [info["failure"] for info in infos]
        assert rewards[0] == -10.0  # the env's failure reward, -speed_weight
        failure = infos[0]["failure"]
        assert failure.startswith(f"dask worker {dead} died: ") and len(failure) > 40
        np.testing.assert_array_equal(infos[0]["terminal_observation"], last_obs[0])
        assert infos[0]["TimeLimit.truncated"] is False and np.isnan(infos[0]["power"])
        assert infos[1]["failure"] is None and np.isfinite(infos[1]["power"])
        assert venv.worker_failures == [f"sub-env 0: {failure}"]
        # the replacement runs on a live worker: the restarted one, not beside sub-env 1
        assert dead not in venv.addresses and venv.addresses[0] != venv.addresses[1]
        assert venv.observation_space.contains(obs[0]) and obs[0][4] == obs[0][5] == 0
        for action in actions[3:]:
            obs, rewards, dones, infos = venv.step(action)
            assert not dones.any() and all(info["failure"] is None for info in infos)
            assert np.isfinite(rewards).all()
    finally:
        venv.close()


def test_short_ppo_training_runs_on_it(client):
    from stable_baselines3 import PPO

    venv = DaskVecEnv(2, client=client, max_episode_steps=5, **SURROGATE)
    try:
        model = PPO("MlpPolicy", venv, n_steps=8, batch_size=16, n_epochs=1, device="cpu", seed=0)
        model.learn(total_timesteps=16)
        assert model.num_timesteps >= 16
    finally:
        venv.close()


def test_own_local_cluster_and_seed_through_the_factory():
    """The default path: its own LocalCluster (closed with the env) and the seed given."""
    venv = make_dask_vec_env(1, seed=3, **SURROGATE)
    try:
        assert venv.cluster is not None and len(venv.cluster.workers) == 1
        reference = gym.make(swimenv.ENV_ID, **SURROGATE).reset(seed=3)[0]
        np.testing.assert_array_equal(venv.reset()[0], reference)
    finally:
        venv.close()
    assert venv.client.status == "closed" and venv.cluster.status.name == "closed"


@pytest.mark.parametrize("num_envs", [0, -1, True, 1.5])
def test_bad_num_envs(num_envs):
    with pytest.raises(ValueError, match="num_envs"):
        DaskVecEnv(num_envs)


def test_scheduler_that_does_not_answer():
    start = time.monotonic()
    with pytest.raises(ConnectionError) as err:
        DaskVecEnv(1, scheduler="tcp://127.0.0.1:1", connect_timeout=1)
    message = str(err.value)
    assert "tcp://127.0.0.1:1" in message and "dask scheduler" in message
    assert "LocalCluster" in message and time.monotonic() - start < 30
    with pytest.raises(ValueError, match="not both"):
        DaskVecEnv(1, scheduler="tcp://127.0.0.1:1", client=object())


def test_bad_env_keywords_raise_the_envs_error(client):
    with pytest.raises(ValueError, match="resolution"):
        DaskVecEnv(1, client=client, **{**BEM, "resolution": "ultra"})
