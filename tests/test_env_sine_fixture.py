"""The sine family bit for bit: seeded 20-step episodes against values recorded before the
gait families reached the env's action and observation (``tests/data/sine_episodes.json``).

Each episode records every observation, reward, termination flag and numeric ``info`` value;
they must come back as the same float64 numbers (JSON keeps a float's repr exactly). The
BEM episodes are compared to ``BEM_RTOL``: a process that compiles the panel method's
kernels (an empty numba cache) and one that loads them from the cache differ in the last
bits from the second cycle on (measured on the recorded coarse episode: 1e-16 at cycle 2,
at most 1e-14 relative over 20 cycles; the warm-cache run is the recording bit for bit). Run
``python tests/test_env_sine_fixture.py`` to print the records (only to rebuild the file
on purpose: a change of these numbers is a change of the sine family).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

FIXTURE = Path(__file__).parent / "data" / "sine_episodes.json"
#: Relative tolerance of the BEM episodes (cold and warm numba caches differ by <= 1e-14).
BEM_RTOL = 1e-12
STEPS = 20
#: The episodes recorded: name -> (env keywords, seed, native vector env size or 0).
EPISODES = {
    "surrogate": ({}, 7, 0),
    "surrogate_wake_lag": ({"dynamics": "wake_lag", "target_changes": 2}, 11, 0),
    "vector": ({}, 5, 3),
    "bem_coarse": ({"backend": "bem", "resolution": "coarse", "steps_per_cycle": 8}, 3, 0),
    "bem_rl": ({"backend": "bem"}, 4, 0),
}


def _actions(n_envs: int) -> np.ndarray:
    """(STEPS, max(n_envs, 1), 2) float32 actions, some outside [-1, 1] (clipped)."""
    rng = np.random.default_rng(20)
    return rng.uniform(-1.2, 1.2, (STEPS, max(n_envs, 1), 2)).astype(np.float32)


def _numbers(info: dict) -> dict:
    return {k: float(v) for k, v in info.items() if isinstance(v, float | int | np.floating)}


def record(name: str) -> dict:
    """The episode ``name`` of :data:`EPISODES`: observations, rewards, flags, info."""
    import gymnasium as gym

    import swimenv

    kwargs, seed, n_envs = EPISODES[name]
    actions = _actions(n_envs)
    out: dict = {"obs": [], "reward": [], "terminated": [], "info": []}
    if n_envs:
        env = gym.make_vec(
            swimenv.ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs
        )
        obs, _ = env.reset(seed=seed)
        out["obs"].append(obs.astype(float).tolist())
        for a in actions:
            obs, reward, terminated, _, info = env.step(a)
            out["obs"].append(obs.astype(float).tolist())
            out["reward"].append(reward.astype(float).tolist())
            out["terminated"].append(terminated.tolist())
            out["info"].append(
                {
                    k: np.asarray(v, float).tolist()
                    for k, v in info.items()
                    if not k.startswith("_") and k != "failure"
                }  # fmt: skip
            )
    else:
        env = gym.make(swimenv.ENV_ID, **kwargs)
        obs, info = env.reset(seed=seed)
        out["obs"].append(obs.astype(float).tolist())
        out["info"].append(_numbers(info))
        for a in actions[:, 0]:
            obs, reward, terminated, _, info = env.step(a)
            out["obs"].append(obs.astype(float).tolist())
            out["reward"].append(float(reward))
            out["terminated"].append(bool(terminated))
            out["info"].append(_numbers(info))
    env.close()
    return out


def _same(a, b, rtol: float = 0.0) -> bool:
    """Equal as recorded: floats bit for bit (``rtol`` 0) or to ``rtol`` (NaN equal to NaN),
    containers element-wise."""
    if isinstance(a, dict):
        return (
            isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k], rtol) for k in a)
        )
    if isinstance(a, list):
        return (
            isinstance(b, list)
            and len(a) == len(b)
            and all(_same(x, y, rtol) for x, y in zip(a, b, strict=True))
        )
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return a == b or abs(a - b) <= rtol * abs(b)
    return a == b and type(a) is type(b)


@pytest.mark.parametrize(
    "name",
    [n if not n.startswith("bem") else pytest.param(n, marks=pytest.mark.slow) for n in EPISODES],
)
def test_sine_family_replays_the_recorded_episode(name):
    expected = json.loads(FIXTURE.read_text())[name]
    got = json.loads(json.dumps(record(name)))  # the same float round trip as the file
    rtol = BEM_RTOL if name.startswith("bem") else 0.0
    for key in ("obs", "reward", "terminated", "info"):
        assert _same(got[key], expected[key], rtol), f"{name}: {key} differs from the recording"


def test_the_comparison_can_fail():
    assert not _same([1.0, float("nan")], [1.0, 0.0])
    assert not _same({"a": 1.0}, {"a": np.nextafter(1.0, 2.0).item()})
    assert _same([1.0], [1.0 + 1e-13], BEM_RTOL) and not _same([1.0], [1.0 + 1e-11], BEM_RTOL)
    assert not _same([True], [1.0], BEM_RTOL)


if __name__ == "__main__":
    names = sys.argv[1:] or list(EPISODES)
    print(json.dumps({n: record(n) for n in names}))
