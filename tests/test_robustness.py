"""Hostile input to the public API: fuzz and explicit bad-input cases.

Fast part: hypothesis fuzz of the single env, the native vector env and the SB3 adapter
over configurations (valid and invalid) and actions (valid, wrong shape, non-finite,
complex, dict, scalar). Properties: a bad input is a ValueError (or ``ResetNeeded`` for
API misuse), never another exception; every output is finite; a speed that is negative
or non-finite is always flagged (terminated with ``info["failure"]``). Slow part: a short
BEM fuzz at the corners of the action box, light and heavy swimmers, AR 1 and 1000, coarse
mesh, few steps per cycle: every step is finite and physical or a named failure. The
Numerics/Swimmer argument checks of item 8 are in tests/test_bem_unsteady.py.
"""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import swimenv
from solver import validate
from solver.laws.scaling import COEFF_MAX, NUMERICAL, ScalingCoefficients, get_coefficients
from swimenv.envs.config import BEM_DEFAULTS, TARGET_HORIZON_MAX
from swimenv.envs.pitching_swimmer import PitchingSwimmerEnv
from swimenv.envs.task import FAILURE_KEY, INFO_KEYS
from swimenv.envs.vector import PitchingSwimmerVectorEnv
from swimenv.sb3 import SwimmerVecEnv

ENV_ID = swimenv.ENV_ID
FUZZ = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)
#: Counts of the fuzz, printed by the last test (``pytest -s``) for the issue report.
COUNTS = {"examples": 0, "steps": 0, "refused": 0, "failures_flagged": 0}


# ----------------------------------------------------------------------------- strategies
def _bad_numbers():
    return st.sampled_from(
        ["1.5", True, False, None, [1.0], 1 + 0j, np.complex128(1.0), math.nan, -math.inf]
    )


def _keyword_values():
    """(keyword, value) pairs: mostly valid, a share invalid (bad types, out of range)."""
    valid = {
        "aspect_ratio": st.floats(1.0, 1000.0),
        "lighthill": st.floats(0.01, 2.0),
        "mass_ratio": st.floats(0.01, 1e4),
        "chord": st.floats(0.01, 10.0),
        "frequency_range": st.tuples(st.floats(0.1, 2.0), st.floats(2.0, 5.0)),
        "amplitude_range": st.tuples(st.floats(0.05, 0.5), st.floats(0.5, 2.0)),
        "speed_weight": st.floats(0.0, 100.0),
        "power_weight": st.floats(0.0, 100.0),
        "n_substeps": st.sampled_from([2, 4, 8]),
        "target_changes": st.integers(0, 3),
    }
    invalid = {
        "aspect_ratio": st.one_of(_bad_numbers(), st.floats(-10.0, 0.99)),
        "mass_ratio": st.one_of(_bad_numbers(), st.just(0.0), st.just(1e5)),
        "frequency_range": st.sampled_from([(2.0, 1.0), "wide", (1.0,), (0.5, "2"), None]),
        "amplitude_range": st.sampled_from([(0.2, 2.5), (0.0, 0.5), (True, 1.0)]),
        "n_substeps": st.sampled_from([3, 0, 2.0, "4", True]),
        "target_horizon": st.sampled_from([1, 10**9, 2.5, "200"]),
        "resolution": st.just("coarse"),  # BEM-only keyword on the surrogate
        "steps_per_cycle": st.just(30),
        "aspect_ratoi": st.just(2.0),  # a typo
    }
    return st.one_of(
        *(st.tuples(st.just(k), v) for k, v in valid.items()),
        *(st.tuples(st.just(k), v) for k, v in invalid.items()),
    )


def _actions(shape):
    """Valid actions of ``shape`` (any real dtype, values far outside the box) and bad ones."""
    n = int(np.prod(shape))
    real = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=n, max_size=n)
    good = st.one_of(
        real.map(lambda v: np.array(v, dtype=np.float32).reshape(shape)),
        real.map(lambda v: np.array(v, dtype=np.float64).reshape(shape)),
        real.map(lambda v: np.array(v).reshape(shape).tolist()),
    )
    bad = st.one_of(
        st.sampled_from([math.nan, math.inf]).map(lambda x: np.full(shape, x)),
        st.floats(-2, 2).map(lambda x: np.full(shape, x, dtype=complex)),  # numpy complex
        st.floats(-2, 2).map(lambda x: [complex(x, 1.0)] * n),  # Python complex
        st.floats(-2, 2),  # a scalar
        st.sampled_from([(1,), (3,), (1, 2), (n, 3), (2, n)]).map(np.zeros),
        st.just({"frequency": 0.0, "amplitude": 0.0}),
        st.sampled_from(["0.5", None, np.zeros(shape, dtype=bool), [[0.0, 0.0], [0.0]]]),
    )
    return st.one_of(good, good, bad)


def _is_good(action, shape) -> bool:
    """Whether the env must accept ``action``: real, finite numbers of exactly ``shape``."""
    if isinstance(action, dict | str) or action is None or np.isscalar(action):
        return False
    try:
        arr = np.asarray(action)
    except ValueError:
        return False
    return arr.dtype.kind in "iuf" and arr.shape == shape and bool(np.isfinite(arr).all())


def _check_single(obs, reward, terminated, info):
    """Finite outputs; a non-physical speed only with terminated and a named failure."""
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    if terminated:
        assert isinstance(info[FAILURE_KEY], str) and info[FAILURE_KEY]
        COUNTS["failures_flagged"] += 1
        return
    assert info[FAILURE_KEY] is None
    assert all(np.isfinite(info[k]) for k in INFO_KEYS)
    assert min(info["speed"], info["speed_end"], info["speed_min"]) >= 0.0


# ------------------------------------------------------------------------------ fast fuzz
@settings(FUZZ, max_examples=15)  # each valid config builds its cruise tables (~0.5 s)
@given(st.lists(_keyword_values(), max_size=4), st.integers(0, 2**31 - 1))
def test_fuzz_configs_build_or_refuse_with_value_error(pairs, seed):
    kwargs = dict(pairs)
    COUNTS["examples"] += 1
    try:
        env = gym.make(ENV_ID, **kwargs)
    except ValueError:
        COUNTS["refused"] += 1
        return
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        obs, reward, terminated, _, info = env.step(rng.uniform(-1.2, 1.2, 2))
        COUNTS["steps"] += 1
        _check_single(obs, reward, terminated, info)
        if terminated:
            break


#: Surrogate swimmers of the fuzz: light (stiff), default and heavy, from rest or not.
SWIMMERS = [
    {"mass_ratio": 0.05},
    {"mass_ratio": 1e-4, "initial_speed": 0.0},
    {"mass_ratio": 1e-3, "lighthill": 2.0, "aspect_ratio": 1000.0},
    {"mass_ratio": 1e4, "initial_speed": 0.0},
]


@FUZZ
@given(
    st.lists(_actions((2,)), min_size=1, max_size=12),
    st.integers(0, 2**31 - 1),
    st.sampled_from(SWIMMERS),
)
def test_fuzz_single_env_actions(actions, seed, swimmer):
    env = PitchingSwimmerEnv(**swimmer)
    env.reset(seed=seed)
    COUNTS["examples"] += 1
    for action in actions:
        good = _is_good(action, (2,))
        if not good:
            with pytest.raises(ValueError):
                env.step(action)
            COUNTS["refused"] += 1
            continue
        obs, reward, terminated, _, info = env.step(action)
        COUNTS["steps"] += 1
        _check_single(obs, reward, terminated, info)
        if terminated:
            env.reset()


N_VEC = 3


def _check_batch(obs, reward, terminated, info):
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
    failed = np.array([f is not None for f in info[FAILURE_KEY]])
    assert np.array_equal(failed, terminated)
    COUNTS["failures_flagged"] += int(failed.sum())
    ok = ~failed & info["_speed"]
    for key in INFO_KEYS:
        assert np.all(np.isfinite(info[key][ok])), key
    assert np.all(info["speed_min"][ok] >= 0.0) and np.all(info["speed_end"][ok] >= 0.0)


@FUZZ
@given(st.lists(_actions((N_VEC, 2)), min_size=1, max_size=10), st.integers(0, 2**31 - 1))
def test_fuzz_vector_env_actions(actions, seed):
    venv = PitchingSwimmerVectorEnv(num_envs=N_VEC, mass_ratio=0.05, max_episode_steps=4)
    venv.reset(seed=seed)
    COUNTS["examples"] += 1
    for action in actions:
        if not _is_good(action, (N_VEC, 2)):
            with pytest.raises(ValueError):
                venv.step(action)
            COUNTS["refused"] += 1
            continue
        obs, reward, terminated, _, info = venv.step(action)
        COUNTS["steps"] += N_VEC
        _check_batch(obs, reward, terminated, info)


@FUZZ
@given(st.lists(_actions((N_VEC, 2)), min_size=1, max_size=10), st.integers(0, 2**31 - 1))
def test_fuzz_sb3_adapter_actions(actions, seed):
    venv = SwimmerVecEnv(num_envs=N_VEC, mass_ratio=0.05, max_episode_steps=4)
    venv.seed(seed)
    venv.reset()
    COUNTS["examples"] += 1
    for action in actions:
        if not _is_good(action, (N_VEC, 2)):
            with pytest.raises(ValueError):
                venv.step(action)
            COUNTS["refused"] += 1
            continue
        obs, reward, dones, infos = venv.step(action)
        COUNTS["steps"] += N_VEC
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        for done, info in zip(dones, infos, strict=True):
            if info[FAILURE_KEY] is not None:
                assert done
                COUNTS["failures_flagged"] += 1
            else:
                assert all(np.isfinite(info[k]) for k in INFO_KEYS)
                assert info["speed_min"] >= 0.0


# --------------------------------------------------------------- item 6: BEM validated ranges
def test_bem_amplitude_range_is_validated_at_construction():
    with pytest.raises(ValueError, match=r"amplitude_range .*<= 1.9 with backend='bem'"):
        gym.make(ENV_ID, backend="bem", amplitude_range=(0.2, 2.0))
    gym.make(ENV_ID, backend="bem", amplitude_range=(0.2, 1.9))
    gym.make(ENV_ID, amplitude_range=(0.2, 2.0))  # the laws have no such limit


def test_bem_mass_ratio_is_validated_at_construction():
    with pytest.raises(ValueError, match=r"mass_ratio must be >= 0.1 with backend='bem'"):
        gym.make(ENV_ID, backend="bem", mass_ratio=0.01)
    gym.make(ENV_ID, backend="bem", mass_ratio=0.1)
    gym.make(ENV_ID, mass_ratio=0.01)


def test_reversed_speed_is_not_called_runaway():
    from solver.bem import SimulationError, Swimmer

    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, initial_speed=0.2)
    s.U = -0.0697
    with pytest.raises(SimulationError, match=r"swimming speed reversed \(U = -0.0697 m/s <= 0\)"):
        s._check_speed(3)
    s.U = 0.0
    with pytest.raises(SimulationError, match="reversed"):
        s._check_speed(3)


# -------------------------------------------------------------- item 7: coefficient lookup
def _write(path, **values):
    data = {f"c{i}": float(i) for i in range(1, 7)}
    data.update(values)
    path.write_text(json.dumps(data))
    return path


def test_a_path_is_a_path(tmp_path):
    _write(tmp_path / "upper.json", c1=11.0)
    _write(tmp_path / "Upper", c1=22.0)
    assert get_coefficients(str(tmp_path / "Upper")).c1 == 22.0
    assert get_coefficients(tmp_path / "Upper").c1 == 22.0
    (tmp_path / "Upper").unlink()
    with pytest.raises(ValueError, match="Upper.* does not exist"):
        get_coefficients(str(tmp_path / "Upper"))  # not the lower-case upper.json
    with pytest.raises(ValueError, match="does not exist"):
        get_coefficients(str(tmp_path / "numerical"))  # a path, not the built-in
    with pytest.raises(ValueError, match="does not exist"):
        get_coefficients("numerical.json")  # a suffix makes it a path
    # bare names are the built-ins, case-insensitive
    assert get_coefficients("Numerical") is NUMERICAL
    assert get_coefficients("bem").name == "bem"
    for bad in (5, None, ["numerical"]):
        with pytest.raises(ValueError, match="coefficients must be"):
            get_coefficients(bad)


def test_coefficient_files_are_checked_by_name(tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text('{"c1": 1.0,')
    with pytest.raises(ValueError, match=r"broken\.json.*not valid JSON"):
        get_coefficients(str(broken))
    for value in (None, [1.0], "2.0", True):
        path = _write(tmp_path / "bad.json", c3=value)
        with pytest.raises(ValueError, match=r"bad\.json.*c3 must be a real number"):
            get_coefficients(path)
    path = tmp_path / "list.json"
    path.write_text("[1, 2, 3]")
    with pytest.raises(ValueError, match=r"list\.json.*mapping"):
        get_coefficients(path)


def test_coefficient_magnitude_is_bounded(tmp_path):
    with pytest.raises(ValueError, match=r"c5.*<= 10000"):
        get_coefficients(_write(tmp_path / "huge.json", c5=1e300))
    assert get_coefficients(_write(tmp_path / "edge.json", c5=-COEFF_MAX)).c5 == -COEFF_MAX
    with pytest.raises(ValueError, match="coefficients"):
        gym.make(ENV_ID, coefficients=str(tmp_path / "huge.json"))
    with pytest.raises(ValueError, match="c2"):
        ScalingCoefficients(1.0, 2e4, 3.0, 4.0, 5.0, 6.0)


# -------------------------------------------------------------------- item 8: validation
@pytest.mark.parametrize(
    "value", ["1.5", True, np.bool_(True), 1 + 0j, np.complex128(2.0), [1.0], None, b"1"]
)
def test_finite_refuses_what_is_not_a_real_number(value):
    with pytest.raises(ValueError, match="x must be a real number"):
        validate.finite("x", value)
    with pytest.raises(ValueError, match="aspect_ratio"):
        gym.make(ENV_ID, aspect_ratio=value)


def test_finite_accepts_real_scalars():
    for value in (2, 2.5, np.float32(2.5), np.int64(2), np.array(2.5)):
        assert validate.finite("x", value) == float(value)
    assert gym.make(ENV_ID, aspect_ratio=np.float32(3.0)).unwrapped.config.aspect_ratio == 3.0


def test_target_horizon_is_bounded():
    with pytest.raises(ValueError, match=r"target_horizon .*\[2, 10000\], got 1000000000"):
        gym.make(ENV_ID, target_changes=1, target_horizon=10**9)
    env = gym.make(ENV_ID, target_changes=1, target_horizon=TARGET_HORIZON_MAX)
    env.reset(seed=0)


@pytest.mark.parametrize("key", sorted(BEM_DEFAULTS))
def test_bem_keywords_refused_on_the_surrogate(key):
    default = BEM_DEFAULTS[key]
    # steps_per_cycle None is the resolution's own (rl: 20); no rod by default
    expected = {"steps_per_cycle": 20}.get(key, default)
    value = 0.02 if default is None else default
    with pytest.raises(ValueError, match=rf"{key} apply to backend='bem' only, got {key}="):
        gym.make(ENV_ID, **{key: value})
    with pytest.raises(ValueError, match="backend='bem' only"):
        PitchingSwimmerVectorEnv(num_envs=2, **{key: value})
    # the BEM defaults: the rl preset at its own 20 steps per cycle, one thread, no rod
    config = gym.make(ENV_ID, backend="bem").unwrapped.config
    assert getattr(config, key) == expected


def test_unknown_keyword_suggests_the_close_one():
    for make in (
        lambda **kw: gym.make(ENV_ID, **kw),
        lambda **kw: PitchingSwimmerVectorEnv(num_envs=2, **kw),
        lambda **kw: SwimmerVecEnv(num_envs=2, **kw),
    ):
        with pytest.raises(ValueError, match=r"'aspect_ratoi' \(did you mean 'aspect_ratio'\?\)"):
            make(aspect_ratoi=2.0)
        with pytest.raises(ValueError, match="valid keywords: backend, aspect_ratio") as exc:
            make(zzz=1)
        assert "did you mean" not in str(exc.value) and "SwimmerConfig" not in str(exc.value)


# ----------------------------------------------------------- item 9: actions and API misuse
def test_step_before_reset_is_reset_needed():
    envs = [PitchingSwimmerEnv(), PitchingSwimmerEnv(backend="bem"), gym.make(ENV_ID)]
    for env in envs:
        with pytest.raises(ResetNeeded):
            env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before step\(\)"):
        PitchingSwimmerVectorEnv(num_envs=2).step(np.zeros((2, 2)))
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before step\(\)"):
        SwimmerVecEnv(num_envs=2).step(np.zeros((2, 2)))


BAD_SINGLE_ACTIONS = [
    (np.zeros(3), r"shape \(2,\), got shape \(3,\)"),
    (0.5, r"shape \(2,\), got shape \(\)"),
    (np.float32(0.5), r"shape \(2,\)"),
    (np.zeros(1), r"shape \(2,\), got shape \(1,\)"),
    (np.zeros((1, 2)), r"shape \(2,\), got shape \(1, 2\)"),
    ({"frequency": 0.0, "amplitude": 0.0}, r"shape \(2,\) of real numbers"),
    ([0.1 + 0.5j, 0.0], "real numbers"),
    (np.array([0.1 + 0.5j, 0.0]), "real numbers"),
    (np.array([True, False]), "real numbers"),
    ("0.1 0.2", "real numbers"),
    (None, "real numbers"),
    ([[0.0, 0.0], [0.0]], "real numbers"),
]


@pytest.mark.parametrize(("action", "word"), BAD_SINGLE_ACTIONS)
def test_single_env_refuses_bad_actions(action, word):
    for env in (PitchingSwimmerEnv(), gym.make(ENV_ID)):
        env.reset(seed=0)
        with pytest.raises(ValueError, match=word):
            env.step(action)
        env.step(np.zeros(2))  # the env is still usable


@pytest.mark.parametrize(
    ("action", "word"),
    [
        (np.zeros((3, 2)), r"shape \(2, 2\), got shape \(3, 2\)"),
        (np.zeros(4), r"shape \(2, 2\), got shape \(4,\)"),
        (np.zeros((1, 2)), r"shape \(2, 2\)"),
        (0.0, r"shape \(2, 2\)"),
        (np.zeros((2, 2), dtype=complex), "real numbers"),
        ({"a": 1}, "real numbers"),
    ],
)
def test_vector_envs_refuse_bad_actions(action, word):
    venv = PitchingSwimmerVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=word):
        venv.step(action)
    sb3 = SwimmerVecEnv(num_envs=2)
    sb3.reset()
    with pytest.raises(ValueError, match=word):
        sb3.step(action)


def test_bem_env_refuses_bad_actions_before_any_physics():
    env = PitchingSwimmerEnv(backend="bem")
    env.reset(seed=0)
    for action, word in BAD_SINGLE_ACTIONS[:4]:
        with pytest.raises(ValueError, match=word):
            env.step(action)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    assert env.backend.swimmer.step_index == 0


def test_zz_report_fuzz_counts():
    """Prints the counts of the fuzz above (run with -s)."""
    print("\nrobustness fuzz:", COUNTS)
    assert COUNTS["examples"] >= 0


# --------------------------------------------------------------------------- slow: the BEM
BEM_FAILURES = (
    "non-finite doublet strengths",
    "non-finite forces",
    "non-finite wake velocity",
    "non-finite swimming speed",
    "wake panels crossed the body",
    "swimming speed reversed",
    "runaway swimming speed",
    "non-finite cycle averages",
)
CORNERS = [(-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (1.0, -1.0)]
BEM_COUNTS = {"episodes": 0, "steps": 0, "failures_flagged": 0}


@pytest.mark.slow
@pytest.mark.parametrize("mass_ratio", [0.1, 100.0])
@pytest.mark.parametrize("aspect_ratio", [1.0, 1000.0])
def test_bem_fuzz_corner_gaits(mass_ratio, aspect_ratio):
    env = gym.make(
        ENV_ID,
        backend="bem",
        mass_ratio=mass_ratio,
        aspect_ratio=aspect_ratio,
        resolution="coarse",
        steps_per_cycle=10,
        amplitude_range=(0.2, 1.9),
    )
    rng = np.random.default_rng(int(mass_ratio * 10 + aspect_ratio))
    for episode in range(3):
        env.reset(seed=episode)
        BEM_COUNTS["episodes"] += 1
        for _ in range(8):  # abrupt jumps between corners of the action box
            action = np.array(CORNERS[rng.integers(4)], dtype=np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            BEM_COUNTS["steps"] += 1
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            if terminated:
                failure = info[FAILURE_KEY]
                assert any(name in failure for name in BEM_FAILURES), failure
                BEM_COUNTS["failures_flagged"] += 1
                print(f"\nm*={mass_ratio} AR={aspect_ratio}: {failure}")
                break
            assert info[FAILURE_KEY] is None
            assert all(np.isfinite(info[k]) for k in INFO_KEYS)
            assert min(info["speed_end"], info["speed_min"]) > 0.0
    print("\nBEM fuzz:", BEM_COUNTS)
