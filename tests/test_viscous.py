"""The BEM's drag models: skin friction from the wing's boundary layer, and the rod."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from solver.bem import Swimmer
from solver.panel.friction import _stagnation, strip_loops
from solver.panel.viscous import ViscousModel, cylinder_drag_coefficient
from solver.viscous.boundary_layer import solve_surface

CHORD, RHO, NU = 0.1, 1000.0, 1.0e-6
#: A cheap mesh for the friction checks (the coarse preset, few steps).
CHEAP = {"resolution": "coarse", "steps_per_cycle": 16}


def _steady(drag_model: str, speed: float = 1.0, **kw) -> tuple[Swimmer, object]:
    """A held-speed wing pitching by a negligible amplitude: a steady wing at 0 deg."""
    sw = Swimmer(2.0, 0.1, mode="fixed_velocity", speed=speed, drag_model=drag_model, **CHEAP, **kw)
    st = sw.run_cycle(1.0, 1e-6)
    return sw, st


def test_cylinder_correlation_is_whites_and_held_at_its_ends():
    assert cylinder_drag_coefficient(1.0) == pytest.approx(11.0)
    assert cylinder_drag_coefficient(1000.0) == pytest.approx(1.1)
    assert cylinder_drag_coefficient(1e-3) == cylinder_drag_coefficient(1.0)
    assert cylinder_drag_coefficient(1e7) == cylinder_drag_coefficient(2e5)


def test_bad_drag_model_input_is_refused():
    for kw in ({"drag_model": "wet"}, {"viscosity": -1.0}, {"viscosity": float("nan")},
               {"rod_diameter": -0.01, "rod_length": 0.1}, {"rod_diameter": 0.01}):  # fmt: skip
        with pytest.raises(ValueError):
            ViscousModel(**kw)
    with pytest.raises(ValueError, match="drag_model"):
        Swimmer(2.0, 0.1, initial_speed=0.2, drag_model="wet")


def test_steady_wing_friction_is_the_span_integral_of_its_strips():
    """At 0 deg, the wing's friction drag is the sum over strips of the 2D line integral of
    the wall shear (scipy boundary layer on each strip's own edge velocity) times the strip
    width; and its coefficient lies near twice a flat plate's (Blasius, 1.328/sqrt(Re_c)),
    raised by the section's velocity overshoot."""
    sw, st = _steady("skin_friction")
    mesh, res = sw.mesh, sw.mesh.info["resolution"]
    loops = strip_loops(res.n_chord, res.n_span)
    q_b = sw.velocity  # theta ~ 0: body and inertial frames agree
    total = 0.0
    widths = np.diff(mesh.info["z_stations"])
    for j, p in enumerate(loops):
        qs = np.einsum("pk,pk->p", q_b[p], mesh.frames[p, 0])
        c = mesh.centroids[p]
        s_loop = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
        k = _stagnation(qs, res.n_chord)
        s0 = s_loop[k] + -qs[k] / (qs[k + 1] - qs[k]) * (s_loop[k + 1] - s_loop[k])
        width = widths[j]
        for idx in (np.arange(k + 1, 2 * res.n_chord), np.arange(k, -1, -1)):
            s = np.concatenate([[0.0], np.abs(s_loop[idx] - s0)])
            u = np.concatenate([[0.0], np.abs(qs[idx])])
            bl = solve_surface(s, u, NU)
            tau = 0.5 * RHO * u**2 * bl.Cf
            # x-component of the wall direction along the line: d x / d s of the centroids
            dxds = np.concatenate([[1.0], np.abs(np.gradient(c[idx, 0], s[1:]))])
            total += width * np.trapezoid(tau * dxds, s)
    assert st.friction_drag == pytest.approx(total, rel=0.05)
    c_f = st.friction_drag / (0.5 * RHO * 1.0**2 * sw.s_p)
    blasius_two_sides = 2 * 1.328 / np.sqrt(1.0 * CHORD / NU)
    assert 0.8 * blasius_two_sides < c_f < 1.6 * blasius_two_sides


def test_rod_adds_its_cylinder_drag_and_virtual_body_is_unchanged():
    _, plain = _steady("virtual_body", speed=0.3)
    _, rod = _steady("virtual_body", speed=0.3, rod_diameter=0.004, rod_length=0.05)
    re = 0.3 * 0.004 / NU
    expected = 0.5 * RHO * cylinder_drag_coefficient(re) * 0.004 * 0.05 * 0.3**2
    assert rod.rod_drag == pytest.approx(expected, rel=1e-12)
    assert rod.drag - plain.drag == pytest.approx(expected, rel=1e-9)
    assert plain.friction_drag == 0.0 and np.isnan(plain.separation_upper)
    _, both = _steady("both", speed=0.3)
    assert both.drag == pytest.approx(plain.drag + both.friction_drag, rel=1e-9)


def test_pitching_wing_reports_separation_and_friction_power():
    sw = Swimmer(2.0, 0.1, initial_speed=0.15, drag_model="skin_friction", **CHEAP)
    st = sw.run_cycle(1.5, 0.45)
    assert st.friction_drag > 0 and st.drag == pytest.approx(st.friction_drag)
    assert 0.0 <= st.separated_fraction <= 1.0
    if st.separated_fraction > 0:
        assert 0.0 < st.separation_upper < 1.2 and 0.0 < st.separation_lower < 1.2


def test_env_drag_model_info_keys():
    env = gym.make(swimenv.ENV_ID, backend="bem", drag_model="both", rod_diameter=0.004,
                   rod_length=0.05, **CHEAP)  # fmt: skip
    _, info = env.reset(seed=0)
    assert np.isnan(info["friction_drag"]) and np.isnan(info["separation_upper"])
    _, _, _, _, info = env.step(np.zeros(2))
    assert info["friction_drag"] > 0 and info["rod_drag"] > 0
    assert info["drag"] > info["friction_drag"] + info["rod_drag"]  # plus the virtual body
    plain = gym.make(swimenv.ENV_ID, backend="bem", **CHEAP)
    _, info = plain.reset(seed=0)
    assert "friction_drag" not in info
