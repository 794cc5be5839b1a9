"""Wake lattice: shared-edge Biot-Savart, doublet potential, lumping bookkeeping."""

import numpy as np

from solver.panel.kernels import panel_data, potential
from solver.panel.velocity import ring_velocity
from solver.panel.wake import Wake, WakeParams, doublet_potential, lattice_segments, vortex_velocity


def _lattice(rows=6, span=5, seed=0):
    rng = np.random.default_rng(seed)
    x = np.linspace(1.0, 2.0, rows + 1)
    z = np.linspace(-0.5, 0.5, span + 1)
    g = np.stack(np.meshgrid(x, np.zeros(1), z, indexing="ij"), axis=-1)[:, 0]
    g = g + 0.02 * rng.standard_normal(g.shape)  # rolled-up-like, non-planar
    mu = rng.standard_normal((rows, span))
    return g, mu


def _quads(g):
    return np.stack([g[:-1, :-1], g[:-1, 1:], g[1:, 1:], g[1:, :-1]], axis=2).reshape(-1, 4, 3)


def test_shared_edges_equal_ring_sum():
    # independent reference: ring-by-ring evaluation (4 segments per panel)
    g, mu = _lattice()
    pts = np.random.default_rng(1).uniform(-1, 3, (40, 3))
    a, b, gam, _ = lattice_segments(g, mu)
    v = vortex_velocity(pts, a, b, gam, core=0.01)
    ref = ring_velocity(pts, _quads(g), mu.ravel(), core=0.01)
    np.testing.assert_allclose(v, ref, atol=1e-12 * np.abs(ref).max())
    # half the segments of the ring form, up to the boundary edges
    assert a.shape[0] == (g.shape[0]) * (g.shape[1] - 1) + (g.shape[0] - 1) * g.shape[1]


def test_single_precision_rollup_error():
    g, mu = _lattice(20, 10)
    pts = _quads(g).mean(axis=1) + 0.003
    a, b, gam, _ = lattice_segments(g, mu)
    v64 = vortex_velocity(pts, a, b, gam, core=0.01)
    v32 = vortex_velocity(pts, a, b, gam, core=0.01, single=True)
    # float32 with float64 sums: error ~1e-4 of the maximum velocity
    assert np.abs(v32 - v64).max() < 5e-4 * np.abs(v64).max()


def test_doublet_potential_matches_panel_kernel():
    g, mu = _lattice()
    q = _quads(g)
    pts = np.random.default_rng(2).uniform(-1, 3, (50, 3))
    exact = potential(pts, panel_data(q), None, mu.ravel(), far_factor=np.inf)
    np.testing.assert_allclose(doublet_potential(pts, q, mu, np.inf), exact, atol=1e-13)
    # with the point-dipole far field: the switch error is a few 1e-3 of the largest term
    far = doublet_potential(pts, q, mu)
    assert np.abs(far - exact).max() < 5e-3 * np.abs(exact).max()


def _grow(wake, steps, rng):
    # the swimmer moves 0.01 per step in -x away from its wake; free rows drift a little
    s = wake.mu.shape[1]
    for _ in range(steps):
        n = wake.n_steps
        # a smooth shedding history (a pitching wing's) plus a little noise
        wake.mu[0] = 1.0 + np.cos(0.2 * n + np.arange(s)) + 0.01 * rng.standard_normal(s)
        te = wake.grid[0] - [0.01, 0.0, 0.0]
        nf = wake.n_free_vertex_rows()
        disp = np.zeros((nf, s + 1, 3))  # a smooth heave of the free rows
        disp[..., 1] = 0.001 * np.sin(0.3 * (n + np.arange(nf)))[:, None]
        wake.shed(disp, te, te + [0.004, 0, 0])


def test_lumping_keeps_circulation_and_dipole_moment():
    rng = np.random.default_rng(3)
    z = np.linspace(-0.1, 0.1, 5)
    te = np.column_stack([np.full(5, 0.1), np.zeros(5), z])
    p = WakeParams(core=0.005, free_steps=8, merge_rows=4, max_steps=40, drop_chunk=8)
    w = Wake(te, te + [0.004, 0, 0], p)
    _grow(w, 30, rng)
    # Kelvin bookkeeping: shed filaments sum to minus the attached strength
    np.testing.assert_allclose(w.circulation(), -w.mu[0], atol=1e-13)
    assert np.all(w.count[1:9] == 1) and np.any(w.count > 1)
    # merging rows of a second wake at the same state keeps the dipole moment sum mu A
    p1 = WakeParams(core=0.005, free_steps=8, merge_rows=1)
    w1 = Wake(te, te + [0.004, 0, 0], p1)
    _grow(w1, 30, np.random.default_rng(3))

    def moment(wk):
        q = wk.quads(1)
        area = 0.5 * np.linalg.norm(np.cross(q[:, 2] - q[:, 0], q[:, 3] - q[:, 1]), axis=1)
        return (wk.mu[1:].ravel() * area).sum()

    assert np.isclose(moment(w), moment(w1), rtol=1e-12)
    # far away the lumped and the unlumped wakes induce nearly the same potential
    far = np.array([[3.0, 0.5, 0.2], [-2.0, 1.0, -0.5]])
    pl = doublet_potential(far, w.quads(1), w.mu[1:])
    pu = doublet_potential(far, w1.quads(1), w1.mu[1:])
    np.testing.assert_allclose(pl, pu, rtol=1e-2)


def test_truncation_drops_whole_periods():
    rng = np.random.default_rng(4)
    te = np.column_stack([np.full(3, 0.1), np.zeros(3), [-0.1, 0, 0.1]])
    p = WakeParams(core=0.005, free_steps=4, merge_rows=2, max_steps=12, drop_chunk=4)
    w = Wake(te, te + [0.004, 0, 0], p)
    ages = []
    for _ in range(40):
        _grow(w, 1, rng)
        ages.append(w.n_steps)
        np.testing.assert_allclose(w.circulation(), -w.mu[0], atol=1e-13)
    assert max(ages) == 12 + 4 - 1 and min(ages[20:]) == 12


def test_single_precision_far_from_origin():
    # float32 coordinates are taken relative to the targets: a wake 1000 units from the
    # origin (a long swim) keeps the float32 accuracy of one at the origin
    g, mu = _lattice(20, 10)
    pts = _quads(g).mean(axis=1) + 0.003
    a, b, gam, _ = lattice_segments(g, mu)
    v64 = vortex_velocity(pts, a, b, gam, core=0.01)
    off = np.array([1000.0, 0.0, 0.0])
    v32 = vortex_velocity(pts + off, a + off, b + off, gam, core=0.01, single=True)
    assert np.abs(v32 - v64).max() < 5e-4 * np.abs(v64).max()
