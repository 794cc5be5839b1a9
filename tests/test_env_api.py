"""The env's API contract: finite observation bounds the physics honours, the same info keys
on every step and at reset, the fused step kernel equal to the generic backend path, and the
backend interface (no private reach-through)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import swimenv
from swimenv.backends.base import CycleOutcome
from swimenv.backends.surrogate import NON_FINITE, SurrogateBackend
from swimenv.envs.task import (
    FAILURE_KEY,
    INFO_KEYS,
    N_OBS,
    OBS_INDEX,
    OBS_NAMES,
    RESET_INFO_KEYS,
)
from swimenv.envs.vector import PitchingSwimmerVectorEnv
from swimenv.sb3 import SwimmerVecEnv

ENV_ID = swimenv.ENV_ID
ALL_KEYS = {*INFO_KEYS, FAILURE_KEY}


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def test_observation_layout_is_named_once():
    env = make()
    assert env.observation_space.shape == (N_OBS,) == (len(OBS_NAMES),)
    assert [OBS_INDEX[n] for n in OBS_NAMES] == list(range(N_OBS))
    space = env.observation_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    assert space.is_bounded("both")
    assert np.all(space.low <= 0.0) and np.all(space.high > 0.0)  # 0 (a failure's obs) inside


def unclipped(task, info):
    """The physical observation columns as the env computes them, before clipping."""
    return {
        "speed": np.float32(info["speed_end"] / task.speed_scale),
        "power": np.float32(info["power"] / task.power_scale),
        "thrust": np.float32(info["thrust"] / task.drag_scale),
    }


@settings(max_examples=25, deadline=None)
@given(
    aspect_ratio=st.floats(1.0, 12.0),
    lighthill=st.floats(0.03, 0.3),
    mass_ratio=st.floats(0.05, 5.0),
    coefficients=st.sampled_from(["numerical", "experimental"]),
    ratio_hi=st.floats(0.0, 3.0),
    actions=st.lists(
        st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)), min_size=1, max_size=30
    ),
    seed=st.integers(0, 2**31 - 1),
)
def test_fuzz_observation_stays_inside_its_space_unclipped(
    aspect_ratio, lighthill, mass_ratio, coefficients, ratio_hi, actions, seed
):
    """The surrogate's observations lie in the space without the clip ever acting."""
    kwargs = dict(
        aspect_ratio=aspect_ratio,
        lighthill=lighthill,
        mass_ratio=mass_ratio,
        coefficients=coefficients,
        initial_speed_ratio=(0.0, ratio_hi),
    )
    try:
        env = make(**kwargs)
    except ValueError:  # no cruise for this coefficient set and amplitude range
        assume(False)
    space, task = env.observation_space, env.unwrapped.task
    obs, _ = env.reset(seed=seed)
    assert space.contains(obs)
    for a in actions:
        obs, reward, terminated, _, info = env.step(np.array(a, dtype=np.float32))
        assert not terminated and np.isfinite(reward)
        assert space.contains(obs), (obs, space)
        for name, value in unclipped(task, info).items():
            assert obs[OBS_INDEX[name]] == value, name  # the clip did not act


def test_info_keys_on_every_step_and_at_reset():
    env = make(target_changes=2, target_horizon=5)
    obs, info = env.reset(seed=0)
    assert set(info) == ALL_KEYS and info[FAILURE_KEY] is None
    for key in INFO_KEYS:
        assert np.isnan(info[key]) == (key not in RESET_INFO_KEYS), key
    assert info["speed"] == pytest.approx(obs[0] * env.unwrapped.task.speed_scale, rel=1e-6)
    for _ in range(8):
        _, reward, _, truncated, info = env.step(env.action_space.sample())
        assert set(info) == ALL_KEYS and info[FAILURE_KEY] is None
        assert all(isinstance(info[k], float) for k in INFO_KEYS)
        assert type(reward) is float


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_info_keys_on_every_step_and_at_reset(mode):
    n = 4
    venv = PitchingSwimmerVectorEnv(num_envs=n, max_episode_steps=3, autoreset_mode=mode)
    _, info = venv.reset(seed=0)
    for step in range(7):
        assert ALL_KEYS <= set(info), step
        assert all(info["_" + k].shape == (n,) for k in ALL_KEYS)
        assert info[FAILURE_KEY].dtype == object and all(f is None for f in info[FAILURE_KEY])
        _, reward, *_, info = venv.step(np.zeros((n, 2)))
        assert reward.flags.c_contiguous and reward.dtype == np.float64


def test_sb3_infos_carry_failure_none():
    venv = SwimmerVecEnv(num_envs=3, max_episode_steps=5)
    venv.reset()
    _, _, _, infos = venv.step(np.zeros((3, 2)))
    assert all(set(i) >= ALL_KEYS and i[FAILURE_KEY] is None for i in infos)


class GenericSurrogate(SurrogateBackend):
    """The surrogate without its compiled cycle: the env falls back to ``run_cycle``."""

    def compiled_cycle(self):
        return None


@pytest.mark.parametrize("kwargs", [{}, {"target_changes": 4, "mass_ratio": 0.05}])
def test_fused_step_equals_generic_backend_path(kwargs):
    fused = make(**kwargs).unwrapped
    generic = make(**kwargs).unwrapped
    generic.backend = GenericSurrogate(generic.backend.model, 1)
    generic._kernel = None
    actions = np.random.default_rng(5).uniform(-1.2, 1.2, (60, 2)).astype(np.float32)
    for env in (fused, generic):
        env.reset(seed=11)
    for a in actions:
        out_f, out_g = fused.step(a), generic.step(a)
        np.testing.assert_array_equal(out_f[0], out_g[0])
        assert out_f[1:4] == out_g[1:4]
        assert out_f[4] == out_g[4]


def test_action_forms_all_accepted_alike():
    """Lists, tuples, float32 or float64, any layout: the step sees the same numbers.

    Only the action space's shape (2,) is accepted: (1, 2), (1,), (3,) and scalars are a
    ValueError naming the shape (tests/test_robustness.py), not broadcast."""
    env = make(target_speed=0.2)
    forms = (
        [0.3, -0.5],
        (0.3, -0.5),
        np.array([0.3, -0.5]),
        np.array([3, -5], dtype=np.int64),
        np.array([0.3, -0.5], dtype=np.float32),
        np.array([0.3, 9.0, -0.5])[::2],  # not contiguous
    )
    for action in forms:
        env.reset(seed=0)
        got = env.step(action)[4]
        env.reset(seed=0)
        expected = env.step(np.asarray(action).astype(np.float64).reshape(-1))[4]
        assert got == expected, action
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.inf, 0.0]))


def test_decode_observation_gives_the_physical_values():
    env = make()
    task = env.unwrapped.task
    env.reset(seed=3)
    obs, _, _, _, info = env.step(np.array([0.25, -0.5], dtype=np.float32))
    decoded = task.decode_observation(obs)
    for name in ("speed_end", "target_speed", "power", "thrust", "frequency", "amplitude"):
        key = "speed" if name == "speed_end" else name
        assert decoded[key] == pytest.approx(info[name], rel=1e-6), name


def test_surrogate_failure_terminates_with_reason_and_all_keys():
    env = make(target_speed=0.2)
    env.reset(seed=0)
    env.unwrapped.backend.speed[:] = np.nan  # a blown-up state
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert terminated and not truncated and reward == -10.0
    assert info[FAILURE_KEY] == NON_FINITE and set(info) == ALL_KEYS
    assert env.observation_space.contains(obs)


def test_vector_failure_marks_only_the_failed_sub_env():
    venv = PitchingSwimmerVectorEnv(num_envs=3)
    venv.reset(seed=0)
    venv.backend.speed[1] = np.nan
    obs, reward, terminated, _, info = venv.step(np.zeros((3, 2)))
    assert terminated.tolist() == [False, True, False]
    assert info[FAILURE_KEY].tolist() == [None, NON_FINITE, None]
    assert reward[1] == -10.0 and np.all(np.isfinite(obs))


def test_backend_interface_reports_ok_publicly():
    backend = SurrogateBackend(make().unwrapped.backend.model, 2)
    backend.reset(np.array([0.1, 0.2]))
    out = backend.run_cycle(np.array([1.0, 1.0]), np.array([0.4, 0.4]))
    assert isinstance(out, CycleOutcome) and out.ok and out.failure == [None, None]
    backend.speed[0] = np.nan
    out = backend.run_cycle(np.array([1.0, 1.0]), np.array([0.4, 0.4]))
    assert not out.ok and out.failure == [NON_FINITE, None]
    assert not hasattr(backend, "name") and not hasattr(backend, "_no_failure")


def test_serial_and_threaded_kernels_agree_bitwise():
    """The vector env may switch kernels with the load: they must give the same numbers."""
    from solver.surrogate.model import PARALLEL_MIN_BATCH
    from swimenv.envs import kernels

    n = PARALLEL_MIN_BATCH + 8
    actions = np.random.default_rng(2).uniform(-1.1, 1.1, (6, n, 2))
    outs = []
    for which in (0, 1):
        venv = PitchingSwimmerVectorEnv(num_envs=n, target_changes=2)
        venv._kernel = kernels.KernelChooser(n).kernels[which]
        venv.reset(seed=1)
        outs.append([venv.step(a)[:2] for a in actions])
    for (obs_s, rew_s), (obs_p, rew_p) in zip(*outs, strict=True):
        np.testing.assert_array_equal(obs_s, obs_p)
        np.testing.assert_array_equal(rew_s, rew_p)
    chooser = kernels.KernelChooser(n)
    venv = PitchingSwimmerVectorEnv(num_envs=n)
    venv._kernel = chooser
    venv.reset(seed=0)
    for a in actions[:3]:
        venv.step(a)
    assert chooser.calls == 3 and min(chooser.mean) > 0.0


def test_kernel_caches_depend_on_the_files_they_inline():
    """Editing solver/surrogate/model.py (or the laws) must recompile the env's fused kernels."""
    from swimenv.envs import kernels

    stamp = kernels._fused_serial._cache._cache_file._source_stamp
    files = {name for name, _, _ in stamp[1]}
    assert {"model.py", "scaling.py", "nondim.py"} <= files
