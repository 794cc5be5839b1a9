"""Unsteady self-propelled BEM: Kelvin, steady limit, Garrick, invariance, failures, VTK."""

import math
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from solver.bem import Numerics, SimulationError, Swimmer, steady_wing
from solver.laws.cruise import start_speed
from solver.laws.theory import garrick_leading_edge
from solver.panel.geometry import Resolution
from solver.panel.kinematics import CallablePitch, SinusoidalPitch

C = 0.1  # chord [m]


def test_kelvin_bound_plus_wake_circulation_vanishes():
    # short free wake and wake age so that freezing, merging and dropping all happen
    s = Swimmer(
        2.0, 0.0, resolution="coarse", steps_per_cycle=16, mode="fixed_velocity",
        speed=0.1, free_wake_cycles=0.5, wake_cycles=2.0, merge_rows=4,
    )  # fmt: skip
    worst = 0.0
    s.run_cycle(1.0, 0.4)
    for _ in range(3 * 16):
        s.step()
        bound, wake = s.circulation()
        worst = max(worst, np.abs(bound + wake).max() / np.abs(bound).max())
    assert np.any(s.wake.count > 1) and s.wake.n_steps < 32 + 16
    assert worst < 1e-12, worst


def test_steady_limit_matches_steady_solver():
    # constant pitch: after ~8 chords of travel the unsteady lift and induced drag approach
    # the steady panel solution (independent code path: steady Bernoulli, straight wake)
    alpha = np.deg2rad(4.0)
    u = 0.1
    s = Swimmer(2.0, 0.0, resolution="coarse", steps_per_cycle=50, mode="fixed_velocity", speed=u,
                wake_cycles=None, free_wake_cycles=None)  # fmt: skip
    s.set_schedule(CallablePitch(lambda t: alpha, lambda t: 0.0), dt=C / (5 * u))
    for _ in range(40):
        rec = s.step()
    ref = steady_wing(2.0, -4.0, "coarse")
    q = 0.5 * 1000.0 * u * u * 2.0 * C * C
    cl = rec["lift"] / q
    # pitching the body by +alpha in +x flow is the body at -alpha: lift toward -y; the
    # 3D Wagner transient of AR 2 is within ~1 % after 8 chords
    assert abs(cl / ref.CL - 1) < 0.02, (cl, ref.CL)
    # thrust = -(induced + spurious discretisation drag), pressure-integrated both ways
    assert abs(-rec["thrust"] / q / ref.CDi_pressure - 1) < 0.1


def test_garrick_two_dimensional_point():
    # AR 1000, small amplitude, k = 1: thrust against Garrick after removing the steady
    # discretisation drag of the closed thick body (x 1/(2 St^2)); power is raised by the
    # thickness (the thick-section lift slope is 1 + 0.77 t/c = 9 % above the flat plate)
    k, a, f = 1.0, 0.1, 1.0
    s = Swimmer(1000.0, 0.0, resolution="coarse", steps_per_cycle=32, mode="fixed_velocity",
                speed=f * C / k, free_wake_cycles=1.0)  # fmt: skip
    for _ in range(3):
        st = s.run_cycle(f, a)
    cd0 = steady_wing(1000.0, 0.0, "coarse").CDi_pressure
    ct = st.C_T + cd0 / (2 * st.St**2)
    ct_g, cp_g = garrick_leading_edge(k)
    assert abs(ct / ct_g - 1) < 0.05, (ct, ct_g)
    assert 1.0 < st.C_P / cp_g < 1.15, (st.C_P, cp_g)
    assert 0 < st.efficiency < 1


def test_self_propelled_invariance_per_cycle():
    # time scales with 1/f: the whole discrete trajectory at 2 Hz is the 1 Hz one with
    # speeds doubled (the surrogate start, U dt, the core length are all consistent)
    out = []
    for f in (1.0, 2.0):
        u0 = start_speed(2.0, 0.4, 0.1, f, C)
        s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=16, initial_speed=u0)
        out.append([s.run_cycle(f, 0.4) for _ in range(2)])
    for a, b in zip(*out, strict=True):
        assert abs(b.speed / a.speed - 2) < 1e-9
        assert abs(b.C_T / a.C_T - 1) < 1e-8 and abs(b.C_P / a.C_P - 1) < 1e-8


def test_failures_raise_simulation_error():
    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=16, initial_speed=0.1)
    s.set_schedule(CallablePitch(lambda t: np.nan if t > 0.1 else 0.0, lambda t: 0.0), 0.02)
    with pytest.raises(SimulationError, match="non-finite") as e:
        for _ in range(20):
            s.step()
    assert e.value.step == 6
    # a nearly massless swimmer started far below cruise is pushed backwards: a reversed
    # speed is named as such, not as a runaway
    s = Swimmer(2.0, 0.1, mass_ratio=1e-4, resolution="coarse", steps_per_cycle=16,
                initial_speed=1e-3)  # fmt: skip
    with pytest.raises(SimulationError, match=r"swimming speed reversed \(U = -.* m/s <= 0\)"):
        s.run_cycle(1.0, 0.4)
    # a speed far above the cycle's reference speed is a runaway
    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=16, initial_speed=0.1)
    s.start_cycle(SinusoidalPitch.from_amplitude(0.4, 1.0), 1 / 16, reference_speed=1e-3)
    with pytest.raises(SimulationError, match="runaway swimming speed U = 0.1"):
        s.step()


def test_bad_arguments():
    with pytest.raises(ValueError, match="mode"):
        Swimmer(2.0, 0.1, mode="tethered")
    with pytest.raises(ValueError, match="speed"):
        Swimmer(2.0, 0.1, mode="fixed_velocity")
    with pytest.raises(ValueError, match="amplitude"):
        Swimmer(2.0, 0.1, resolution="coarse").run_cycle(1.0, 2.5)


def test_self_propelled_needs_an_initial_speed():
    # the panel method does not pick a start speed itself (that is the scaling law's job)
    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8)
    with pytest.raises(ValueError, match="initial_speed"):
        s.run_cycle(1.0, 0.4)
    with pytest.raises(ValueError, match="initial_speed"):
        s.run_to_cruise(1.0, 0.4, progress=False)


def test_numerics_dataclass_and_keywords_agree():
    num = Numerics(resolution="coarse", steps_per_cycle=8, free_wake_cycles=1.0)
    a = Swimmer(2.0, 0.1, numerics=num, initial_speed=0.2)
    b = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, free_wake_cycles=1.0,
                initial_speed=0.2)  # fmt: skip
    assert a.numerics == b.numerics and a.steps_per_cycle == 8
    assert a.run_cycle(1.0, 0.4) == b.run_cycle(1.0, 0.4)
    # keywords override the fields of numerics=
    assert Swimmer(2.0, 0.1, numerics=num, steps_per_cycle=12).numerics.steps_per_cycle == 12
    for kwargs, word in (
        ({"steps_per_cycle": 3}, "steps_per_cycle"),
        ({"kutta": "implicit"}, "kutta"),
        ({"te_factor": 0.0}, "te_factor"),
        ({"merge_rows": 0}, "merge_rows"),
        ({"resolution": "ultra"}, "unknown resolution"),
    ):
        with pytest.raises(ValueError, match=word):
            Numerics(**kwargs)
    with pytest.raises(TypeError):
        Swimmer(2.0, 0.1, no_such_numerics=1)


# bad numerics and problem parameters are ValueErrors naming them
@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"far_factor": math.nan}, "far_factor"),
        ({"far_factor": -1.0}, "far_factor"),
        ({"far_factor": 0.0}, "far_factor"),
        ({"far_factor": 1.9}, r"far_factor must lie in \[2"),
        ({"far_factor": "3"}, "far_factor must be a real number"),
        ({"far_factor": None}, "far_factor"),
        ({"far_factor": [3.0]}, "far_factor"),
        ({"wake_far_factor": math.nan}, "wake_far_factor"),
        ({"wake_far_factor": 0.0}, "wake_far_factor"),
        ({"wake_far_factor": 1.4}, r"wake_far_factor must lie in \[1.5"),
        ({"free_wake_cycles": 0.0}, "free_wake_cycles"),
        ({"free_wake_cycles": -1.0}, "free_wake_cycles"),
        ({"free_wake_cycles": math.inf}, "free_wake_cycles"),
        ({"free_wake_cycles": "2"}, "free_wake_cycles"),
        ({"wake_cycles": 0.0}, "wake_cycles"),
        ({"wake_cycles": -3.0}, "wake_cycles"),
        ({"wake_cycles": 1e6}, "wake_cycles"),
        ({"merge_rows": 2.5}, "merge_rows"),
        ({"merge_rows": "2"}, "merge_rows"),
        ({"single_precision": "no"}, "single_precision"),
        ({"single_precision": 1}, "single_precision"),
        ({"te_factor": None}, "te_factor"),
        ({"core": [0.1]}, "core"),
    ],
)
def test_numerics_refuse_bad_values(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Numerics(**kwargs)
    with pytest.raises(ValueError, match=word):  # before any mesh is built
        Swimmer(2.0, 0.1, resolution="coarse", **kwargs)


def test_numerics_accept_the_smallest_accurate_switches():
    num = Numerics(resolution="coarse", far_factor=2.0, wake_far_factor=1.5,
                   single_precision=np.bool_(False))  # fmt: skip
    assert num.single_precision is False


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"aspect_ratio": "2"}, "aspect_ratio must be a real number"),
        ({"lighthill": None}, "lighthill must be a real number"),
        ({"mass_ratio": [1.0]}, "mass_ratio must be a real number"),
        ({"chord": True}, "chord must be a real number"),
        ({"thickness": "a"}, "thickness must be a real number"),
        ({"thickness": 1.5}, "thickness"),
        ({"initial_speed": "0.2"}, "initial_speed must be a real number"),
    ],
)
def test_swimmer_problem_parameters_refuse_non_numbers(kwargs, word):
    args = {"aspect_ratio": 2.0, "lighthill": 0.1, **kwargs}
    with pytest.raises(ValueError, match=word):
        Swimmer(resolution="coarse", steps_per_cycle=8, **args)


def test_state_view_and_step_callbacks():
    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, initial_speed=0.2)
    n_span = s.mesh.te_upper.size
    st = s.state()
    assert st.wake_vertices.shape == (0, n_span + 1, 3) and st.wake_mu.shape == (0, n_span)
    assert st.wake_quads().shape == (0, 4, 3) and st.U == 0.2
    seen = []

    def record(swimmer, rec):
        seen.append((swimmer.step_index, rec["step"]))

    s.add_step_callback(record)
    s.run_cycle(1.0, 0.4)
    assert seen == [(i + 1, i) for i in range(8)]
    st = s.state()
    rows = s.wake.n_rows
    assert st.wake_vertices.shape == (rows + 1, n_span + 1, 3)
    assert st.wake_mu.shape == (rows, n_span)
    np.testing.assert_array_equal(st.wake_vertices, s.wake.grid)
    np.testing.assert_array_equal(st.wake_mu, s.wake.mu)
    np.testing.assert_array_equal(st.wake_quads(), s.wake.quads())
    assert st.body_vertices.shape == s.mesh.vertices.shape and st.panels.shape[1] == 4
    assert st.t == s.t and st.x == s.x and st.U == s.U and st.step_index == 8
    np.testing.assert_array_equal(st.mu, s.mu)
    with pytest.raises(ValueError):
        st.wake_mu[0, 0] = 1.0  # a read-only copy
    s.remove_step_callback(record)
    s.step()
    assert len(seen) == 8


def test_vtk_output(tmp_path):
    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8,
                initial_speed=start_speed(2.0, 0.4, 0.1, 1.0, C))  # fmt: skip
    s.start_vtk_series(tmp_path / "series", every=2)
    s.run_cycle(1.0, 0.4)
    s.write_vtk(tmp_path / "state.vtu")
    m = meshio.read(tmp_path / "state.vtu")
    nb, nw = s.mesh.n_panels, s.wake.n_panels
    # meshio may join the two quad blocks on reading: the "part" field tells them apart
    part = np.concatenate(m.cell_data["part"])
    mu = np.concatenate(m.cell_data["mu"])
    assert (part == 0).sum() == nb and (part == 1).sum() == nw
    np.testing.assert_allclose(mu[part == 0], s.mu)
    np.testing.assert_allclose(mu[part == 1], s.wake.mu.ravel())
    np.testing.assert_allclose(np.concatenate(m.cell_data["Cp"])[part == 0], s.cp)
    assert np.concatenate(m.cell_data["velocity"]).shape == (nb + nw, 3)
    files = ET.parse(tmp_path / "series" / "swimmer.pvd").getroot().findall(".//DataSet")
    assert len(files) == 4
    for f in files:
        assert (tmp_path / "series" / f.get("file")).exists()


# ---------------------------------------------------------------------------------------
# slow physics checks
# ---------------------------------------------------------------------------------------


def _fixed(ar, k, a, res="coarse", n=32, cycles=3, **kw):
    f = 1.0
    s = Swimmer(ar, 0.0, resolution=res, steps_per_cycle=n, mode="fixed_velocity",
                speed=f * C / k, **kw)  # fmt: skip
    for _ in range(cycles):
        st = s.run_cycle(f, a)
    return st


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.25, 0.5, 0.75, 1.0, 1.35])
def test_garrick_table(k):
    # 2D limit: AR 1000, A* 0.05, 40 cosine-spaced panels per side (6 strips suffice for
    # the 2D section; cosine spacing keeps the closed body's steady drag at 2e-5), 128
    # steps per cycle. Measured at k 0.25/0.5/0.75/1/1.35: C_P -1.6 to
    # +0.4 % of Garrick; C_T -13.0/-5.4/-6.3/-7.6/-9.4 %. The 12 % thick section swims
    # below the flat plate's thrust (t/c 0.06 gives +0.9 % at k 1, but 40 panels do not
    # resolve its sharper nose: C_P +6 % there). 64 steps gave C_T -3.3 % at k 0.25: the
    # time step matters most at low k (U dt = c / (k n)). The coarse RL preset is far off
    # at low k (+80 % at k 0.25): 16 panels per side over-predict the leading-edge suction
    # (steady pressure thrust 4.7e-3 at 4 deg, 14 % of the suction), which Garrick's small
    # C_T there cannot absorb.
    res = Resolution(40, 6, 2)
    st = _fixed(1000.0, k, 0.05, res=res, n=128, free_wake_cycles=1.0, cycles=4)
    # the closed body's steady discretisation drag, x 1/(2 St^2)
    cd0 = steady_wing(1000.0, 0.0, res).CDi_pressure
    ct = st.C_T + cd0 / (2 * st.St**2)
    ct_g, cp_g = garrick_leading_edge(k)
    assert -0.15 < ct / ct_g - 1 < 0.0, (k, ct, ct_g)
    assert abs(st.C_P / cp_g - 1) < 0.03, (k, st.C_P, cp_g)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="coarse RL preset (cosine, 16 x 10): halving dt -5.0 % thrust (-2.0 % power), "
    "384 -> 784 panels -5.7 % thrust (-1.4 % power); the convergence target holds at the "
    "paper preset (test_convergence_paper_preset)",
)
def test_convergence_coarse_preset():
    base = _fixed(2.0, 0.5, 0.4, n=24, cycles=4)
    fine_t = _fixed(2.0, 0.5, 0.4, n=48, cycles=4)
    fine_p = _fixed(2.0, 0.5, 0.4, res=Resolution(22, 14, 3), n=24, cycles=4)
    for other in (fine_t, fine_p):
        assert abs(other.thrust / base.thrust - 1) < 0.02, (base.thrust, other.thrust)
        assert abs(other.power / base.power - 1) < 0.02, (base.power, other.power)


@pytest.mark.slow
def test_convergence_paper_preset():
    # AR 2, A* 0.4, k 0.5 (near the paper case's cruise), paper preset (40 x 20 per side,
    # half-cosine, extrapolated Kutta), 50 steps: halving dt and doubling the panels
    # (56 x 28) change mean thrust and power by < 2 % (measured -1.8 / -1.9 % thrust,
    # +0.5 / -1.8 % power; 80 x 40 is another -1.8 % in thrust: slow but steady)
    base = _fixed(2.0, 0.5, 0.4, res="paper", n=50, cycles=4)
    fine_t = _fixed(2.0, 0.5, 0.4, res="paper", n=100, cycles=4)
    fine_p = _fixed(2.0, 0.5, 0.4, res=Resolution(56, 28, 4, "half_cosine"), n=50, cycles=4)
    for other in (fine_t, fine_p):
        assert abs(other.thrust / base.thrust - 1) < 0.02, (base.thrust, other.thrust)
        assert abs(other.power / base.power - 1) < 0.02, (base.power, other.power)


@pytest.mark.slow
def test_lumping_changes_forces_below_one_percent():
    # 12 periods (the lumped wake is then frozen, merged and truncated) against the
    # whole wake free
    lumped = _fixed(2.0, 1.0, 0.4, n=24, cycles=12, wake_cycles=6.0)
    free = _fixed(2.0, 1.0, 0.4, n=24, cycles=12, free_wake_cycles=None)
    assert abs(lumped.thrust / free.thrust - 1) < 0.01
    assert abs(lumped.power / free.power - 1) < 0.01


@pytest.mark.slow
def test_cruise_speed_doubles_with_frequency():
    r1, r2 = (
        Swimmer(
            2.0, 0.1, resolution="coarse", steps_per_cycle=50,
            initial_speed=start_speed(2.0, 0.4, 0.1, f, C),
        ).run_to_cruise(f, 0.4, progress=False)
        for f in (1.0, 2.0)
    )  # fmt: skip
    assert r1.converged and r2.converged
    assert abs(abs(r1.stats.C_T_net) - 0) <= 1e-5
    assert abs(r2.stats.speed / r1.stats.speed - 2) < 0.01  # 0.5 % of 2


def test_cruise_does_not_depend_on_the_gaits_played_before():
    """The Kutta panel is resized to te_factor U dt at each cycle start, so a gait settles
    to the same cruise whatever came before (before this, 4 cycles at A* = 0.45 left the
    panel 1.8x too long and the A* = 0.2 cruise came out 5.7 % faster, 17.7 % more power)."""
    fresh = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=16,
                    initial_speed=start_speed(2.0, 0.2, 0.1, 1.5, C))  # fmt: skip
    ref = fresh.run_to_cruise(1.5, 0.2, tol=1e-5, max_cycles=60, progress=False)
    other = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=16,
                    initial_speed=start_speed(2.0, 0.45, 0.1, 1.5, C))  # fmt: skip
    for _ in range(4):
        other.run_cycle(1.5, 0.45)
    after = other.run_to_cruise(1.5, 0.2, tol=1e-5, max_cycles=60, progress=False)
    assert ref.converged and after.converged
    # residual difference: the wakes' memory of the transient (measured 6e-4, 1.9e-3)
    assert after.stats.speed == pytest.approx(ref.stats.speed, rel=3e-3)
    assert after.stats.power == pytest.approx(ref.stats.power, rel=6e-3)


def test_matvec_kernel_matches_numpy():
    from solver.bem import matvec

    rng = np.random.default_rng(1)
    a = rng.normal(size=(37, 53))
    x = rng.normal(size=53)
    np.testing.assert_allclose(matvec(a, x), a @ x, rtol=1e-12, atol=1e-12)
