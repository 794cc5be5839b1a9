"""Hostile input for the wing's boundary layer: large pitch amplitudes and degenerate
surfaces end as a flagged failure or a bounded friction, never an exception out of step."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import swimenv  # noqa: F401  (registers the env)
from solver.panel.friction import _surface_nb

#: the kernel's default options (White, e^9, Green, no bubble) and with the bubble
OPTIONS = [(1, 1, 9.0, 1, 0), (1, 1, 9.0, 1, 1), (0, 0, 9.0, 0, 0)]


@pytest.mark.parametrize("opts", OPTIONS)
def test_one_and_zero_panel_surfaces(opts):
    # the stagnation point beside the trailing edge leaves one panel (or none) on a side:
    # formerly an out-of-range PCHIP (a ZeroDivisionError in the kernel); now Blasius on the
    # one panel, nothing on none
    s_loop = np.array([0.0, 0.01, 0.02, 0.03])
    qs = np.array([-0.5, -0.2, 0.1, 0.3])
    cf = np.full(1, np.nan)
    sep = _surface_nb(s_loop, qs, np.array([3]), 0.025, 1e-6, np.inf, 0.1, cf, opts)
    assert math.isnan(sep) and cf[0] == pytest.approx(0.664 / np.sqrt(0.3 * 0.005 / 1e-6))
    empty = np.empty(0)
    assert math.isnan(_surface_nb(s_loop, qs, np.array([], dtype=np.int64), 0.025, 1e-6,
                                  np.inf, 0.1, empty, opts))  # fmt: skip
    # repeated stations and a zero speed at a centroid: finite friction, no exception
    cf = np.full(3, np.nan)
    qs2 = np.array([-0.1, 0.0, 0.4, 0.5, 0.6])
    s2 = np.array([0.0, 0.01, 0.01, 0.03, 0.05])
    _surface_nb(s2, qs2, np.array([2, 3, 4]), 0.01, 1e-6, np.inf, 0.1, cf, opts)
    assert np.all(np.isfinite(cf)) and np.all(cf >= 0.0)


#: (f [Hz], A*) at and near the corners of an action box reaching A* 1.9
GAITS = [(0.5, 1.9), (2.5, 1.9), (2.5, 1.5), (2.5, 1.0), (1.5, 1.9), (2.5, 0.2)]


@pytest.mark.slow
@pytest.mark.parametrize("resolution", ["rl", "coarse"])
@pytest.mark.parametrize("laminar_separation", ["stop", "bubble"])
@pytest.mark.parametrize("gait", GAITS, ids=str)
def test_large_amplitude_step_is_a_flagged_failure_or_finite(resolution, laminar_separation, gait):
    # skin friction, amplitude_range (0.2, 1.9): one step at f 2.5 Hz, A* 1.9 let a
    # ZeroDivisionError escape env.step (the stagnation point beside the trailing edge left
    # a one-panel surface); now every gait is a flagged failure (at rl the speed reverses
    # at A* 1.9, f >= 1.5 Hz) or finite friction (24 cases, measured)
    f, a = gait
    env = gym.make("swimenv/PitchingSwimmer-v0", backend="bem", drag_model="skin_friction",
                   amplitude_range=(0.2, 1.9), frequency_range=(0.5, 2.5),
                   resolution=resolution, laminar_separation=laminar_separation)  # fmt: skip
    env.reset(seed=0)
    action = np.array([(f - 0.5) - 1.0, 2.0 * (a - 0.2) / 1.7 - 1.0], dtype=np.float32)
    _, reward, terminated, _, info = env.step(action)
    assert np.isfinite(reward)
    if info.get("failure"):
        assert terminated and "BEM solver failure" in info["failure"]
    else:
        assert np.isfinite(info["friction_drag"]) and info["friction_drag"] > 0.0
        assert 0.0 <= info["separated_fraction"] <= 1.0
    env.close()


#: env keywords of the boundary layer with hostile values: each a ValueError naming the choice
BAD_ENV_KWARGS = [
    {"n_crit": 0.0}, {"n_crit": -9.0}, {"n_crit": float("nan")}, {"n_crit": float("inf")},
    {"n_crit": "nine"}, {"transition": "e9"}, {"transition": ""}, {"transition": 1},
    {"turbulent_closure": "k-omega"}, {"turbulent_closure": "Green"},
    {"laminar_separation": "reattach"}, {"laminar_separation": True},
]  # fmt: skip


@pytest.mark.parametrize("kw", BAD_ENV_KWARGS, ids=lambda k: repr(k)[:40])
def test_bad_boundary_layer_env_keywords(kw):
    from swimenv.envs.config import SwimmerConfig

    key = next(iter(kw))
    with pytest.raises(ValueError, match=key.split("_")[-1]):
        SwimmerConfig(backend="bem", drag_model="skin_friction", **kw)
    with pytest.raises(ValueError, match="backend='bem' only"):  # the surrogate has none
        SwimmerConfig(**kw)
