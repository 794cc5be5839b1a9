"""The env's ``gait`` keyword: action width from the family, the BEM wired, bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import swimenv  # noqa: F401 - registers the env ids
from solver.gait import FAMILIES, get_family
from swimenv.envs.config import WAKE_LAG_GAITS, make_config
from swimenv.envs.pitching_swimmer import PitchingSwimmerEnv

BEM = {"backend": "bem", "resolution": "coarse", "steps_per_cycle": 8}


def test_sine_is_the_default_and_keeps_width_two():
    env = PitchingSwimmerEnv()
    assert env.config.gait == "sine" and env.action_space.shape == (2,)
    vec = gym.make_vec(
        "swimenv/PitchingSwimmer-v0", num_envs=3, vectorization_mode="vector_entry_point"
    )
    assert vec.single_action_space.shape == (2,)
    vec.close()


@pytest.mark.parametrize("name", ["shaped", "fourier", "intermittent"])
def test_bem_env_runs_each_family(name):
    fam = get_family(name)
    env = PitchingSwimmerEnv(gait=name, **BEM)
    assert env.action_space.shape == (fam.width,)
    obs, info = env.reset(seed=1)
    assert all(np.isnan(info[p]) for p in fam.param_names[2:])
    action = np.linspace(-1, 1, fam.width).astype(np.float32)
    obs, reward, terminated, _, info = env.step(action)
    assert not terminated and np.isfinite(reward)
    params = fam.to_params(action, env.config.frequency_range, env.config.amplitude_range)
    assert info["frequency"] == params[0] and info["amplitude"] == params[1]
    for p, value in zip(fam.param_names[2:], params[2:], strict=True):
        assert info[p] == value
    with pytest.raises(ValueError, match=f"shape \\({fam.width},\\)"):
        env.step(np.zeros(2))
    env.close()


@pytest.mark.parametrize(
    "name", [n if n == "shaped" else pytest.param(n, marks=pytest.mark.slow) for n in FAMILIES]
)
def test_check_env_passes_for_every_bem_family(name):
    # gymnasium's and SB3's checkers with warnings as errors (~7 s a family on 2 cores)
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(PitchingSwimmerEnv(gait=name, **BEM), skip_render_check=True)
        sb3_check_env(PitchingSwimmerEnv(gait=name, **BEM), warn=True)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            {"gait": "square"},
            r"gait must be one of \('sine', 'shaped', 'fourier', 'intermittent'\)",
        ),
        ({"gait": 2}, "gait must be one of"),
        ({"gait": None}, "gait must be one of"),
        ({"gait": ""}, "gait must be one of"),
        ({"gait": "Sine"}, "gait must be one of"),
        ({"gait": ["shaped"]}, "gait must be one of"),
        ({"gait": FAMILIES["shaped"]}, r"gait must be one of .* \(a name\)"),
    ],
)
def test_bad_gait_keyword(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PitchingSwimmerEnv(**kwargs)


@pytest.mark.parametrize("name", [n for n in FAMILIES if n not in WAKE_LAG_GAITS])
def test_wake_memory_with_a_family_is_refused_by_the_config(name):
    # refused by the keywords' validation, before any backend or kernel is built
    with pytest.raises(ValueError, match=r"dynamics='wake_lag' runs the gaits \('sine',\) only"):
        make_config({"gait": name, "dynamics": "wake_lag"})
    make_config({"gait": name})  # quasi-steady: runs


def test_a_family_a_backend_cannot_run_is_refused_naming_the_choices(monkeypatch):
    from swimenv.envs import config

    monkeypatch.setitem(config.BACKEND_GAITS, "surrogate", ("sine", "fourier"))
    msg = r"gait='shaped' is not run by backend='surrogate', which runs \('sine', 'fourier'\)"
    with pytest.raises(ValueError, match=msg + r"; use one of those, or backend='bem'"):
        make_config({"gait": "shaped"})


def test_baseline_actions_select_the_familys_sinusoid():
    from agents.baselines import gait_to_action

    sine_env = PitchingSwimmerEnv()
    ref = gait_to_action(sine_env.config, 1.5, 0.4)
    assert ref.shape == (2,)
    for name in ("shaped", "fourier", "intermittent"):
        cfg = PitchingSwimmerEnv(gait=name, **BEM).config
        action = gait_to_action(cfg, 1.5, 0.4)
        assert action.shape == (cfg.family.width,)
        np.testing.assert_array_equal(action[:2], ref)
        params = cfg.family.to_params(action, cfg.frequency_range, cfg.amplitude_range)
        np.testing.assert_allclose(params[2:], cfg.family.sine_shape, atol=1e-6)
