"""Near wake as a linear-doublet sheet: sub-row sheet, Kutta columns, Kelvin, the old scheme
kept bit for bit, the convected wake, convergence in dt, bad input."""

import numpy as np
import pytest
from scipy import integrate

from solver.bem import Numerics, Swimmer, make_swimmer
from solver.panel.body import BodySystem
from solver.panel.geometry import Resolution, wing_mesh
from solver.panel.near_wake import kutta_columns, sheet
from solver.panel.steady import steady_wake
from solver.panel.wake import WakeParams, doublet_potential

C = 0.1  # chord [m]
RES = Resolution(10, 4, 2)
LINEAR = {"near_wake": "linear", "te_factor": 1.0}


def _records(sw, steps, f=1.0, a=0.3):
    from solver.panel.kinematics import SinusoidalPitch

    sw.start_cycle(SinusoidalPitch.from_amplitude(a, f), 1.0 / (f * sw.steps_per_cycle), 1.0)
    return [sw.step() for _ in range(steps)]


def test_constant_near_wake_is_the_default_bit_for_bit():
    # near_wake="constant" (whatever its sub-row parameters) and wake_model="free" are the
    # scheme as it was: every step record and the wake identical to the last bit
    kw = dict(chord=C, mode="fixed_velocity", speed=0.2, resolution=RES, steps_per_cycle=12,
              free_wake_cycles=0.5, wake_cycles=1.0)  # fmt: skip
    a = Swimmer(2.0, 0.0, **kw)
    b = Swimmer(2.0, 0.0, **kw, near_wake="constant", near_wake_rows=7, near_wake_subrows=3,
                wake_model="free")  # fmt: skip
    ra, rb = _records(a, 30), _records(b, 30)
    assert ra == rb
    assert np.array_equal(a.wake.grid, b.wake.grid) and np.array_equal(a.wake.mu, b.wake.mu)
    assert a.wake.sheet()[0] is a.wake.grid  # the constant lattice is evaluated as it is


def _strip_potential(p, nu0, nu1, length, width):
    """Independent reference: the doublet integral (1/4 pi) int nu(x) y/|r|^3 dA over a flat
    strip y = 0, 0 < x < 2 length (linear nu0 -> nu1 on the first half, then nu1 to the
    midpoint of the second, then 0), |z| < width / 2."""

    def f(z, x, nu):
        r = np.array([p[0] - x, p[1], p[2] - z])
        return nu(x) * p[1] / np.linalg.norm(r) ** 3 / (4 * np.pi)

    def lin(x):
        return nu0 + (nu1 - nu0) * x / length

    h = width / 2
    kw = dict(epsabs=1e-12, epsrel=1e-10)
    a = integrate.dblquad(f, 0.0, length, -h, h, args=(lin,), **kw)[0]
    b = integrate.dblquad(f, length, 1.5 * length, -h, h, args=(lambda x: nu1,), **kw)[0]
    return a + b


def test_sub_row_sheet_converges_to_the_linear_doublet_integral():
    length, width, nu0, nu1 = 0.4, 2.0, 1.0, 0.3
    x = np.array([0.0, length, 2 * length])
    z = np.linspace(-width / 2, width / 2, 2)
    grid = np.stack(np.meshgrid(x, [0.0], z, indexing="ij"), axis=-1)[:, 0]  # (3, 2, 3)
    mu = np.array([[nu0], [nu1]])
    pts = np.array([[0.1, 0.15, 0.2], [0.35, -0.1, 0.0], [0.6, 0.3, -0.4]])
    ref = np.array([_strip_potential(p, nu0, nu1, length, width) for p in pts])
    err = []
    for k in (1, 2, 4, 8, 16, 32):
        g, m = sheet(grid, mu, np.ones(2, dtype=int), rows=1, subrows=k)
        assert g.shape[0] == m.shape[0] + 1 == (k + 1) + 2 + 1
        assert m[0, 0] == nu0  # no filament at the trailing edge
        q = np.stack([g[:-1, :-1], g[:-1, 1:], g[1:, 1:], g[1:, :-1]], axis=2).reshape(-1, 4, 3)
        err.append(np.abs(doublet_potential(pts, q, m.ravel(), far_factor=1e6) - ref).max())
    err = np.array(err) / np.abs(ref).max()
    # the midpoint rule of the sheet's vorticity: second order in the sub-row count
    assert np.all(err[1:] < err[:-1])
    assert np.all(err[2:] / err[1:-1] < 0.3), err
    assert err[-1] < 2e-4, err


def test_kutta_columns_tile_the_attached_panel():
    # the m_0 and nu_1 parts of the attached strip add up to one constant panel, and the
    # m_0 part is the trapezoid-weighted half of it in the sub-row limit
    mesh = wing_mesh(1000.0, Resolution(8, 2, 2), C, 0.12)
    system = BodySystem.from_mesh(mesh)
    te = mesh.vertices[mesh.te_vertices]
    full = system.wake_columns(steady_wake(mesh, np.array([1.0, 0.0, 0.0]), 0.01))
    far = te + [0.01, 0.0, 0.0]
    for k in (1, 4):
        w0, w1 = kutta_columns(system, te, far, k)
        np.testing.assert_allclose(w0 + w1, full, atol=1e-12 * np.abs(full).max())
    w0, _ = kutta_columns(system, te, far, 64)
    w0f, _ = kutta_columns(system, te, far, 128)
    np.testing.assert_allclose(w0, w0f, atol=2e-4 * np.abs(full).max())


@pytest.mark.parametrize("model", ["free", "convected"])
def test_linear_near_wake_keeps_kelvin(model):
    # short free wake and wake age so that freezing, merging and dropping all happen
    s = Swimmer(2.0, 0.0, chord=C, resolution=RES, steps_per_cycle=16, mode="fixed_velocity",
                speed=0.1, free_wake_cycles=0.5, wake_cycles=2.0, merge_rows=4,
                wake_model=model, **LINEAR)  # fmt: skip
    worst = 0.0
    s.run_cycle(1.0, 0.4)
    for _ in range(3 * 16):
        s.step()
        bound, wake = s.circulation()
        worst = max(worst, np.abs(bound + wake).max() / np.abs(bound).max())
        g, m = s.wake.sheet()
        assert np.array_equal(m[0], s.wake.mu[0])  # continuous with the body's jump
    assert np.any(s.wake.count > 1)
    assert worst < 1e-12, worst


def test_convected_wake_stays_where_it_was_shed():
    s = Swimmer(2.0, 0.0, chord=C, resolution=RES, steps_per_cycle=16, mode="fixed_velocity",
                speed=0.1, wake_model="convected", **LINEAR)  # fmt: skip
    assert s.wake_params.free_steps == 0
    s.run_cycle(1.0, 0.4)
    before = s.wake.grid.copy()
    s.step()
    # every shed vertex row is where it was (inertial frame); the trailing edge of the step
    # before is the attached strip's far edge, a new trailing edge is put in front
    np.testing.assert_array_equal(s.wake.grid[1:], before)
    assert not np.array_equal(s.wake.grid[0], before[0])


def _dt_sequence(steps, **kw):
    out = []
    for n in steps:
        s = Swimmer(1000.0, 0.0, chord=C, resolution=Resolution(12, 2, 2), steps_per_cycle=n,
                    mode="fixed_velocity", speed=C / 0.5, free_wake_cycles=1.0,
                    wake_model="convected", **kw)  # fmt: skip
        for _ in range(3):
            st = s.run_cycle(1.0, 0.05)
        out.append((st.C_T, st.C_P))
    return np.array(out)


def _clean_order(seq, ratio):
    """Whether both C_T and C_P converge monotonically with steps shrinking by ``ratio``."""
    d = np.diff(seq, axis=0)
    return bool(np.all(d[0] * d[1] > 0) and np.all(np.abs(d[1] / d[0]) < ratio))


def test_linear_near_wake_converges_in_dt_where_the_constant_panel_does_not():
    # the 2D section (AR 1000, NACA 0012, A* 0.05, k 0.5, convected wake) at 12 panels a
    # side, 24 / 48 / 96 steps per cycle. Measured: linear C_T 0.5819, 0.5384, 0.5260
    # and C_P 5.2462, 5.1643, 5.1444 (differences shrink 3.5 and 4.1 times: order 1.8 and
    # 2.0); the constant 0.4 U dt panel C_T 0.5761, 0.5251, 0.5162, C_P 5.1434, 5.0893,
    # 5.1005 (C_P turns back: no order), and 5.1156 at 192 steps
    lin = _dt_sequence((24, 48, 96), **LINEAR)
    const = _dt_sequence((24, 48, 96))
    assert _clean_order(lin, 1 / 3), lin  # observed order > 1.58 in both
    assert not _clean_order(const, 1 / 3), const


def test_linear_near_wake_keeps_the_frequency_invariance():
    from solver.laws.cruise import start_speed

    out = []
    for f in (1.0, 2.0):
        u0 = start_speed(2.0, 0.4, 0.1, f, C)
        s = Swimmer(2.0, 0.1, chord=C, resolution=RES, steps_per_cycle=16, initial_speed=u0,
                    **LINEAR)  # fmt: skip
        out.append([s.run_cycle(f, 0.4) for _ in range(2)])
    for a, b in zip(*out, strict=True):
        assert abs(b.speed / a.speed - 2) < 1e-9
        assert abs(b.C_T / a.C_T - 1) < 1e-8 and abs(b.C_P / a.C_P - 1) < 1e-8


def test_make_swimmer_passes_the_near_wake():
    s = make_swimmer(2.0, 0.1, resolution=RES, steps_per_cycle=16, initial_speed=0.1,
                     wake_model="convected", near_wake_subrows=2, **LINEAR)  # fmt: skip
    assert isinstance(s, Swimmer)
    p = s.wake_params
    assert (p.near_wake, p.near_subrows, p.free_steps) == ("linear", 2, 0)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"near_wake": "quadratic"}, r"near_wake must be one of \('constant', 'linear'\)"),
        ({"near_wake": None}, "near_wake must be one of"),
        ({"near_wake": ["linear"]}, "near_wake must be one of"),
        ({"near_wake": "linear"}, "near_wake='linear' needs te_factor=1.0, got 0.4"),
        ({"near_wake": "linear", "te_factor": 0.999}, "needs te_factor=1.0"),
        ({"near_wake_subrows": 0}, r"near_wake_subrows must be an integer in \[1, 256\]"),
        ({"near_wake_subrows": 2.5}, "near_wake_subrows must be an integer"),
        ({"near_wake_subrows": 10**6}, "near_wake_subrows"),
        ({"near_wake_rows": 0}, r"near_wake_rows must be an integer in \[1, 1000\]"),
        ({"near_wake_rows": "4"}, "near_wake_rows must be an integer"),
        ({"near_wake_rows": True}, "near_wake_rows must be an integer"),
        ({"wake_model": "prescribed"}, r"wake_model must be one of \('free', 'convected'\)"),
        ({"wake_model": None}, "wake_model"),
    ],
)
def test_bad_near_wake_input(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Numerics(resolution=RES, steps_per_cycle=16, **kwargs)
    with pytest.raises(ValueError, match=word):
        Swimmer(2.0, 0.1, chord=C, resolution=RES, steps_per_cycle=16, initial_speed=0.1,
                **kwargs)  # fmt: skip


def test_bad_wake_params():
    for kwargs, word in [
        ({"near_wake": "cubic"}, "near_wake must be one of"),
        ({"near_subrows": 0}, "near_subrows"),
        ({"near_rows": -1}, "near_rows"),
        ({"free_steps": -1}, "free_steps"),
    ]:
        with pytest.raises(ValueError, match=word):
            WakeParams(core=0.005, **kwargs)
