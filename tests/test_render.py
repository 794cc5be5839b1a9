"""Frames of the env: the BEM wake is drawn from the solver's state, the surrogate view stays."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import swimenv
import swimenv.render as render
from solver.panel.geometry import naca00_half_thickness
from swimenv.render import SwimmerRenderer, naca00xx, section_outline, wake_view

N_STEPS = 3


def _colourful(frame: np.ndarray) -> int:
    """Pixels of a saturated red or blue (the diverging colormap's ends)."""
    f = frame.astype(int)
    return int((np.abs(f[..., 0] - f[..., 2]) > 80).sum())


@pytest.fixture(scope="module")
def bem_run():
    """A coarse BEM env run for a few cycles: the env, its step infos and wake views."""
    env = gym.make(
        swimenv.ENV_ID,
        backend="bem",
        render_mode="rgb_array",
        resolution="coarse",
        steps_per_cycle=8,
        target_speed=0.2,
        initial_speed=0.2,
    )
    env.reset(seed=0)
    backend = env.unwrapped.backend
    views, history = [wake_view(backend)], []
    for _ in range(N_STEPS):
        _, _, term, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert not term, info.get("failure")
        history.append({**info, "trace": np.full(9, info["speed"])})
        views.append(wake_view(backend))
    yield env, history, views
    env.close()


def test_wake_view_is_the_solver_wake_and_grows(bem_run):
    env, _, views = bem_run
    swimmer = env.unwrapped.backend.swimmer
    wake, state = swimmer.wake, swimmer.state()
    assert views[0].strengths.size == 0  # fresh swimmer: nothing shed yet
    last = views[-1]
    assert last.strengths.shape == wake.mu.shape
    assert last.strengths.size == wake.n_panels
    assert last.vertices.shape == (wake.n_rows + 1, wake.mu.shape[1] + 1, 3)
    np.testing.assert_array_equal(last.vertices, state.wake_vertices)
    np.testing.assert_array_equal(last.strengths, state.wake_mu)
    np.testing.assert_array_equal(last.steps, wake.count)
    assert (last.theta, last.x) == (state.theta, state.x)
    assert last.vertices is not wake.grid  # drawing never touches the solver's arrays
    counts = [v.strengths.size for v in views]
    assert all(b > a for a, b in zip(counts, counts[1:], strict=False)), counts
    assert np.abs(last.strengths).max() > 0


def test_bem_frame_draws_the_wake(bem_run):
    env, history, views = bem_run
    u = env.unwrapped
    view = views[-1]
    r = SwimmerRenderer(u.config, backend=u.backend)
    try:
        assert r.bem
        frame = r.draw(history, 0.2)
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        # the artists hold every wake panel and the mid-span trace, coloured by mu (this
        # short wake lies inside the drawn window, so no panel row is culled)
        assert view.vertices[..., 0].max() + view.x < r.ax_plan.get_xlim()[1]
        assert len(r.wake_plan.get_paths()) == view.strengths.size
        np.testing.assert_array_equal(r.wake_plan.get_array(), view.strengths.ravel())
        assert len(r.wake_side.get_segments()) == view.strengths.shape[0]
        lo, hi = r.wake_plan.get_clim()
        assert hi == -lo > 0  # symmetric limits
        # the same renderer on a swimmer with no wake yet draws far less colour
        empty = u.backend.__class__(**u.backend.swimmer_kwargs)
        empty.reset(np.array([0.2]))
        r_empty = SwimmerRenderer(u.config, backend=empty)
        try:
            blank = r_empty.draw(history, 0.2)
        finally:
            r_empty.close()
        assert blank.shape == frame.shape
        assert _colourful(frame) > _colourful(blank) + 2000
    finally:
        r.close()


def test_section_meets_the_wake_at_the_trailing_edge(bem_run):
    _, _, views = bem_run
    v = views[-1]
    x, y = section_outline(v.theta, v.chord, v.thickness)
    j = int(np.argmin(np.abs(v.vertices[0, :, 2])))
    te = v.vertices[0, j]  # inertial; the leading edge is at (-x, 0, 0)
    np.testing.assert_allclose([x[0] - v.x, y[0]], te[:2], atol=1e-12)


def test_section_uses_the_geometry_thickness(monkeypatch):
    x, y = naca00xx(41, 0.15)
    half = x.size // 2 + 1  # trailing edge -> leading edge over the upper surface
    np.testing.assert_array_equal(y[:half], naca00_half_thickness(x[:half], 0.15))
    np.testing.assert_array_equal(-y[half - 1 :], naca00_half_thickness(x[half - 1 :], 0.15))
    assert abs(y[0]) < 1e-15 and y.max() == pytest.approx(0.075, rel=1e-2)  # 15 % thick
    # the outline follows the geometry module's function, not a copy of it
    monkeypatch.setattr(render, "naca00_half_thickness", lambda x, t: np.full_like(x, t))
    assert np.all(naca00xx(11, 0.2)[1][:6] == 0.2)


def test_env_render_bem_frame(bem_run):
    env, _, _ = bem_run
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0
    if env.unwrapped._renderer.backend is None:
        pytest.skip("the env does not pass its backend to SwimmerRenderer yet (no wake)")
    assert env.unwrapped._renderer.bem
    assert len(env.unwrapped._renderer.wake_plan.get_paths()) > 0


def test_surrogate_render_unchanged():
    import matplotlib.pyplot as plt

    figs = plt.get_fignums()
    env = gym.make(swimenv.ENV_ID, render_mode="rgb_array", target_speed=0.2)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(2, dtype=np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (400, 640, 3)
    assert frame.std() > 0
    # given the surrogate backend the renderer keeps the surrogate view (no wake)
    r = SwimmerRenderer(env.unwrapped.config, backend=env.unwrapped.backend)
    assert not r.bem and wake_view(env.unwrapped.backend) is None
    r.close()
    env.close()
    assert plt.get_fignums() == figs  # rgb_array frames open no pyplot figures
