"""Gait families in the env: the last gait's shape in the observation, the shape box
(``shape_range``) and its bad input, baselines and renders of a family."""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import swimenv
from agents import FixedGaitAgent, RandomAgent, ScalingOptimalAgent, gait_to_action
from solver.gait import FAMILIES, get_family
from swimenv.envs.config import BACKEND_GAITS, make_config
from swimenv.envs.pitching_swimmer import PitchingSwimmerEnv
from swimenv.envs.task import N_OBS, OBS_NAMES, SwimmerTask
from swimenv.envs.vector import PitchingSwimmerVectorEnv
from swimenv.render import SwimmerRenderer

BEM = {"backend": "bem", "resolution": "coarse", "steps_per_cycle": 8}
SHAPED = [n for n in FAMILIES if FAMILIES[n].shape]


def _kwargs(name: str) -> dict:
    """The cheapest backend that runs family ``name``: the surrogate where it can."""
    return {"gait": name} if name in BACKEND_GAITS["surrogate"] else {"gait": name, **BEM}


def test_sine_observation_is_todays_six_entries():
    task = PitchingSwimmerEnv().task
    assert task.obs_names == OBS_NAMES and task.n_obs == N_OBS == 6 and task.width == 2
    assert task.obs_low.shape == task.obs_high.shape == (6,)


@pytest.mark.parametrize("name", SHAPED)
def test_shape_of_the_last_gait_follows_todays_entries(name):
    fam = get_family(name)
    env = PitchingSwimmerEnv(**_kwargs(name))
    names = (*OBS_NAMES, *fam.param_names[2:])
    assert env.obs_names == env.task.obs_names == names
    assert env.observation_space.shape == (len(names),) == (4 + fam.width,)
    np.testing.assert_array_equal(env.observation_space.low[N_OBS:], -1.0)
    np.testing.assert_array_equal(env.observation_space.high[N_OBS:], 1.0)
    # the bounds of today's entries do not depend on the family
    sine = PitchingSwimmerEnv(**{k: v for k, v in _kwargs(name).items() if k != "gait"})
    np.testing.assert_array_equal(env.observation_space.low[:N_OBS], sine.observation_space.low)
    np.testing.assert_array_equal(env.observation_space.high[:N_OBS], sine.observation_space.high)
    obs, _ = env.reset(seed=2)
    assert obs.shape == (len(names),) and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[4:], 0.0)  # the centre gait, shape included
    # a shape component beyond the box is clipped, and observed as the clipped action
    action = np.array([0.3, -0.4, *np.linspace(1.7, -0.6, fam.width - 2)], np.float32)
    obs, reward, terminated, _, info = env.step(action)
    assert not terminated and np.isfinite(reward) and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[N_OBS:], np.clip(action[2:], -1, 1))
    np.testing.assert_array_equal(obs[4:6], np.clip(action[:2], -1, 1))
    decoded = env.task.decode_observation(obs)
    for p in fam.param_names[2:]:
        assert math.isclose(decoded[p], info[p], rel_tol=1e-6, abs_tol=1e-7)
    assert math.isclose(decoded["frequency"], info["frequency"], rel_tol=1e-6)
    with pytest.raises(ValueError, match=f"an observation has {len(names)} entries"):
        env.task.decode_observation(obs[:N_OBS])
    env.close()


def test_shape_range_sets_the_box_actions_span():
    env = PitchingSwimmerEnv(gait="intermittent", shape_range={"duty": (0.5, 0.8)}, **BEM)
    fam = env.config.family
    assert env.config.shape_range == {"duty": (0.5, 0.8)} and fam.shape[0].box == (0.5, 0.8)
    low, high = fam.box(env.config.frequency_range, env.config.amplitude_range)
    assert (low[2], high[2]) == (0.5, 0.8)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 0.0, -1.0], np.float32))
    assert info["duty"] == 0.5
    obs, _, _, _, info = env.step(np.array([0.0, 0.0, 3.0], np.float32))
    assert info["duty"] == 0.8 and obs[N_OBS] == 1.0
    assert env.task.decode_observation(obs)["duty"] == 0.8
    # a fixed shape: every action plays it; parameters left out keep the family's box
    fixed = make_config({"gait": "fourier", "shape_range": {"b5": (0.1, 0.1)}, **BEM})
    assert fixed.shape_range == {"b3": (-0.5, 0.5), "b5": (0.1, 0.1)}
    params = fixed.family.to_params([0, 0, 0.2, -0.7], (0.5, 2.5), (0.2, 0.6))
    assert params[3] == 0.1 and params[2] == pytest.approx(0.1)
    # the limits themselves are accepted, a duty cycle up to 1 and as small as wished
    for box in ({"duty": (1e-6, 1.0)}, {"duty": (1.0, 1.0)}):
        assert make_config({"gait": "intermittent", "shape_range": box, **BEM}).shape_range == box
    assert make_config({"gait": "shaped", "shape_range": {"shape": (0, 20)}, **BEM})
    assert make_config({"gait": "sine", "shape_range": {}}).shape_range == {}
    # the module's families are untouched by an env's box
    assert get_family("intermittent").shape[0].box == (0.25, 1.0)


#: (gait, shape_range, what the message must say): every bad shape box tried.
BAD_SHAPE_RANGES = [
    ("intermittent", {"duty": (0.0, 1.0)}, r"duty limits \(0, 1\]"),
    ("intermittent", {"duty": (0.5, 1.5)}, r"duty limits \(0, 1\]"),
    ("intermittent", {"duty": (-0.1, 0.5)}, r"duty limits \(0, 1\]"),
    ("intermittent", {"duty": (0.8, 0.5)}, "low <= high"),
    ("intermittent", {"duty": (float("nan"), 1.0)}, r"duty limits \(0, 1\]"),
    ("intermittent", {"duty": (0.5, float("inf"))}, r"duty limits \(0, 1\]"),
    ("intermittent", {"duty": (True, 1.0)}, "pair of real numbers"),
    ("intermittent", {"duty": (1j, 1.0)}, "pair of real numbers"),
    ("intermittent", {"duty": ("0.5", 1.0)}, "pair of real numbers"),
    ("intermittent", {"duty": "0.5"}, r"pair \(low, high\)"),
    ("intermittent", {"duty": "ab"}, "pair of real numbers"),
    ("intermittent", {"duty": 0.5}, r"pair \(low, high\)"),
    ("intermittent", {"duty": (0.5,)}, r"pair \(low, high\)"),
    ("intermittent", {"duty": (0.2, 0.5, 0.9)}, r"pair \(low, high\)"),
    ("intermittent", {"duty": None}, r"pair \(low, high\)"),
    ("intermittent", {"S": (0.5, 1.0)}, r"shape parameters are \('duty',\), got 'S'"),
    ("intermittent", [("duty", (0.5, 1.0))], r"dict of \(low, high\) pairs"),
    ("intermittent", (0.5, 1.0), r"dict of \(low, high\) pairs"),
    ("shaped", {"shape": (0.0, 25.0)}, r"shape limits \[0, 20\]"),
    ("shaped", {"shape": (-1.0, 2.0)}, r"shape limits \[0, 20\]"),
    ("shaped", {"duty": (0.5, 1.0)}, r"shape parameters are \('shape',\)"),
    ("fourier", {"b3": (-0.6, 0.0)}, r"b3 limits \[-0.5, 0.5\]"),
    ("fourier", {"b3": (0.0, 0.1), "b7": (0.0, 0.1)}, r"\('b3', 'b5'\), got 'b7'"),
    ("sine", {"duty": (0.5, 1.0)}, r"no shape parameters \(the families with some: \('shaped'"),
]


@pytest.mark.parametrize(("gait", "box", "match"), BAD_SHAPE_RANGES)
def test_bad_shape_range_is_refused_at_construction(gait, box, match):
    with pytest.raises(ValueError, match=match) as err:
        PitchingSwimmerEnv(gait=gait, shape_range=box, **BEM)
    assert "shape_range" in str(err.value)


@pytest.mark.parametrize("name", SHAPED)
def test_a_shape_the_actions_cannot_leave_the_box(name):
    """Every action, in or far beyond [-1, 1], selects shape parameters inside the box."""
    cfg = make_config({"gait": name, **BEM})
    fam = cfg.family
    actions = np.random.default_rng(0).uniform(-5, 5, (400, fam.width))
    params = fam.to_params(actions, cfg.frequency_range, cfg.amplitude_range)
    low, high = fam.box(cfg.frequency_range, cfg.amplitude_range)
    assert np.all(params >= low) and np.all(params <= high)
    for row in params[:20]:
        fam.gait(*row)  # every one a valid gait


@pytest.mark.parametrize("name", SHAPED)
def test_baselines_act_in_the_familys_width(name):
    env = PitchingSwimmerEnv(**_kwargs(name))
    fam = env.config.family
    obs, _ = env.reset(seed=0)
    rnd = RandomAgent(env, seed=3)
    action, _ = rnd.predict(obs)
    assert action.shape == (fam.width,) and env.action_space.contains(action)
    opt, _ = ScalingOptimalAgent(env).predict(obs)
    assert opt.shape == (fam.width,)
    params = fam.to_params(opt, env.config.frequency_range, env.config.amplitude_range)
    np.testing.assert_allclose(params[2:], fam.sine_shape, atol=1e-6)
    shape = tuple(0.5 * (lo + hi) for lo, hi in (p.box for p in fam.shape))
    fixed = FixedGaitAgent(env, 1.5, 0.4, shape)
    np.testing.assert_allclose(fixed.shape, shape, atol=1e-6)
    out, _ = fixed.predict(np.stack([obs, obs]))
    assert out.shape == (2, fam.width)
    np.testing.assert_allclose(out[0, 2:], 0.0, atol=1e-7)  # the box's centre
    with pytest.raises(ValueError, match="outside this env's"):
        FixedGaitAgent(env, 1.5, 0.4, tuple(p.box[1] + 1.0 for p in fam.shape))
    with pytest.raises(ValueError, match="takes shape parameters"):
        gait_to_action(env.config, 1.5, 0.4, (0.1,) * (len(fam.shape) + 1))
    with pytest.raises(ValueError, match="shape must be a sequence"):
        gait_to_action(env.config, 1.5, 0.4, 0.3)
    with pytest.raises(ValueError, match="outside this env's"):
        gait_to_action(env.config, 1.5, 0.4, (float("nan"),) * len(fam.shape))


def test_random_agent_keeps_the_sine_familys_stream():
    """Width from the family: the sine family's actions are the old (2,) draws."""
    env = PitchingSwimmerEnv()
    env.reset(seed=5)
    got, _ = RandomAgent(env, seed=1).predict(np.zeros(6))
    expected = np.random.default_rng([1, 5]).uniform(-1.0, 1.0, 2).astype(np.float32)
    np.testing.assert_array_equal(got, expected)


def test_a_box_that_excludes_the_sinusoid_says_so():
    cfg = make_config({"gait": "shaped", "shape_range": {"shape": (2.0, 4.0)}, **BEM})
    with pytest.raises(ValueError, match=re.escape("excludes the sinusoid; pass shape")):
        gait_to_action(cfg, 1.5, 0.4)
    assert gait_to_action(cfg, 1.5, 0.4, (3.0,))[2] == 0.0


@pytest.mark.parametrize("name", SHAPED)
def test_render_draws_the_familys_stroke(name):
    fam = get_family(name)
    cfg = make_config({"gait": name, **BEM})
    renderer = SwimmerRenderer(cfg)  # no backend: the section view, drawn from the gait
    shape = tuple(p.box[1] for p in fam.shape)
    step = {
        "frequency": 1.3,
        "amplitude": 0.5,
        **dict(zip(fam.param_names[2:], shape, strict=True)),
    }
    phase = np.linspace(0, 1, 33)
    expected = fam.gait(1.3, 0.5, *shape).theta(phase / 1.3)
    np.testing.assert_allclose(renderer._theta(step, phase), expected, rtol=0, atol=1e-15)
    trace = {**step, "speed": 0.2, "predicted_speed": 0.2, "power": 0.01, "trace": np.full(9, 0.2)}
    frame = renderer.draw([trace, trace], 0.2)
    assert frame.ndim == 3 and frame.shape[2] == 3
    renderer.close()
    sine = SwimmerRenderer(make_config({}))
    theta0 = np.arcsin(0.25)
    np.testing.assert_array_equal(sine._theta(step, phase), theta0 * np.sin(2 * np.pi * phase))
    sine.close()


@pytest.mark.parametrize("name", [n for n in BACKEND_GAITS["surrogate"] if FAMILIES[n].shape])
def test_the_surrogates_compiled_step_observes_the_shape(name):
    """The fused step (the family's compiled kernel) observes the clipped shape actions
    and reports the shape parameters in info, as the generic path does."""
    env = PitchingSwimmerEnv(gait=name)
    fam, cfg = env.config.family, env.config
    env.reset(seed=0)
    for action in (np.full(fam.width, 0.9, np.float32), np.linspace(-2, 2, fam.width)):
        obs, *_, info = env.step(action)
        np.testing.assert_array_equal(obs[N_OBS:], np.clip(action[2:], -1, 1).astype(np.float32))
        params = fam.to_params(action, cfg.frequency_range, cfg.amplitude_range)
        assert [info[p] for p in fam.param_names] == params.tolist()


@pytest.mark.parametrize("name", list(BACKEND_GAITS["surrogate"]))
def test_check_env_passes_for_every_surrogate_family(name):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(gym.make(swimenv.ENV_ID, gait=name).unwrapped)
        sb3_check_env(gym.make(swimenv.ENV_ID, gait=name).unwrapped, warn=True)


def test_task_buffers_have_the_familys_width():
    for name, fam in FAMILIES.items():
        cfg = make_config(_kwargs(name))
        task = SwimmerTask(cfg)
        assert task.gait_buffer(3).shape == (3, fam.width)
        assert task.obs_buffer(3).shape == (3, 4 + fam.width)
        assert task.obs_buffer(3).dtype == np.float32


def test_action_box_keeps_its_earlier_import_path():
    """Saved VecNormalize files name the action space's class by its earlier home."""
    from agents.learned import VECNORMALIZE_CLASSES
    from swimenv.envs import pitching_swimmer, spaces

    assert pitching_swimmer.ActionBox is spaces.ActionBox
    assert ("swimenv.envs.pitching_swimmer", "ActionBox") in VECNORMALIZE_CLASSES
    assert ("swimenv.envs.spaces", "ActionBox") in VECNORMALIZE_CLASSES


@pytest.mark.parametrize("name", list(BACKEND_GAITS["surrogate"]))
def test_sb3_adapter_takes_the_familys_width(name):
    from swimenv.sb3 import SwimmerVecEnv

    width = get_family(name).width
    venv = SwimmerVecEnv(num_envs=3, gait=name)
    assert venv.action_space.shape == (width,) and venv.observation_space.shape == (4 + width,)
    obs = venv.reset()
    assert obs.shape == (3, 4 + width)
    actions = np.tile(np.linspace(-1.5, 1.5, width, dtype=np.float32), (3, 1))
    obs, reward, done, infos = venv.step(actions)
    assert obs.shape == (3, 4 + width) and np.all(np.isfinite(reward)) and len(infos) == 3
    np.testing.assert_array_equal(obs[:, 4:], np.clip(actions, -1, 1))
    cfg = venv.venv.config
    params = cfg.family.to_params(actions, cfg.frequency_range, cfg.amplitude_range)
    for info, row in zip(infos, params, strict=True):
        assert [info[p] for p in cfg.family.param_names] == row.tolist()
    with pytest.raises(ValueError, match=f"shape \\(3, {width}\\)"):
        venv.step_async(np.zeros((3, width + 1)))
    venv.close()


@pytest.mark.parametrize("name", [n for n in BACKEND_GAITS["surrogate"] if FAMILIES[n].shape])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_native_vector_env_reports_the_shape_like_the_single_env(name, mode):
    """Same seeds, same actions: the vector env's info holds the single env's shape
    entries (NaN at reset, with their masks), and its observations are the single env's."""
    n, seeds = 3, [1, 2, 3]
    venv = PitchingSwimmerVectorEnv(num_envs=n, autoreset_mode=mode, gait=name)
    fam = get_family(name)
    obs, info = venv.reset(seed=seeds)
    for p in fam.param_names[2:]:
        assert np.all(np.isnan(info[p])) and info["_" + p].all()
    singles = [gym.make(swimenv.ENV_ID, gait=name).unwrapped for _ in range(n)]
    for env, seed in zip(singles, seeds, strict=True):
        env.reset(seed=seed)
    actions = np.random.default_rng(9).uniform(-1.3, 1.3, (4, n, fam.width)).astype(np.float32)
    for a in actions:
        obs, reward, *_, info = venv.step(a)
        for i, env in enumerate(singles):
            o, r, *_, single = env.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert reward[i] == r
            for p in fam.param_names:
                assert info[p][i] == single[p] and info["_" + p][i]
    venv.close()


@pytest.mark.parametrize("name", SHAPED)
def test_shape_parameters_are_the_gait_maps_own_numbers(name):
    """The env's fast shape maps (one row in Python floats, a batch in numpy) give the
    family's action map bit for bit, inside and beyond [-1, 1] and with a narrowed box."""
    fam = get_family(name)
    first = fam.shape[0]
    narrow = {first.name: (first.box[0] + 0.1, first.box[1] - 0.05)}
    for box in (None, narrow):
        cfg = make_config({"gait": name, "shape_range": box})
        task = SwimmerTask(cfg)
        actions = np.random.default_rng(4).uniform(-1.5, 1.5, (64, fam.width))
        actions = actions.astype(np.float32).astype(np.float64)
        expected = cfg.family.to_params(actions, cfg.frequency_range, cfg.amplitude_range)[:, 2:]
        np.testing.assert_array_equal(task.shape_params(actions), expected)
        for row, want in zip(actions, expected, strict=True):
            assert task.shape_row(row) == want.tolist()
            assert task.shape_row(row.astype(np.float32)) == want.tolist()


@pytest.mark.parametrize(
    ("name", "box", "match"),
    [
        ("shaped", {"shape": (0.0, 10.0)}, r"shape in \[0, 4\]"),
        ("intermittent", {"duty": (0.1, 1.0)}, r"duty in \[0.25, 1\]"),
    ],
)
def test_surrogate_refuses_a_shape_box_beyond_its_fit(name, box, match):
    make_config({"gait": name, "shape_range": box, **BEM})  # the BEM runs it
    with pytest.raises(ValueError, match=match + r" \(the box its laws were fitted on\)"):
        PitchingSwimmerEnv(gait=name, shape_range=box)
    with pytest.raises(ValueError, match=match):
        gym.make_vec(swimenv.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                     gait=name, shape_range=box)  # fmt: skip
