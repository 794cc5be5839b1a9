"""Panel kernels against brute-force quadrature and exact identities."""

import numpy as np
import pytest

from solver.panel.geometry import sphere_mesh, wing_mesh
from solver.panel.kernels import FAR_FACTOR, influence_matrices, panel_data, potential
from solver.panel.velocity import body_velocity, ring_velocity, segment_velocity, source_velocity

_RNG = np.random.default_rng(1234)
_ROT = np.linalg.qr(_RNG.normal(size=(3, 3)))[0]
_ROT = _ROT * np.sign(np.linalg.det(_ROT))
_SHIFT = np.array([0.3, -0.2, 0.5])
# A skewed planar quadrilateral (unit-ish size) in a random orientation.
_LOCAL = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.2, 0.8, 0], [0.1, 1.0, 0]])
QUAD = _LOCAL @ _ROT.T + _SHIFT
NORMAL = _ROT[:, 2]


def _to_world(p_local):
    return np.asarray(p_local, float) @ _ROT.T + _SHIFT


def _gauss(quadv, point, ng=300):
    """Brute-force tensor Gauss-Legendre over the bilinear map of the quad."""
    g, w = np.polynomial.legendre.leggauss(ng)
    u, v = np.meshgrid((g + 1) / 2, (g + 1) / 2, indexing="ij")
    ww = np.outer(w, w) / 4
    a, b, c, d = quadv
    x = (
        ((1 - u) * (1 - v))[..., None] * a
        + (u * (1 - v))[..., None] * b
        + (u * v)[..., None] * c
        + ((1 - u) * v)[..., None] * d
    )
    xu = (1 - v)[..., None] * (b - a) + v[..., None] * (c - d)
    xv = (1 - u)[..., None] * (d - a) + u[..., None] * (c - b)
    jac = np.linalg.norm(np.cross(xu, xv), axis=-1)
    nrm = np.cross(xu, xv) / jac[..., None]
    r = point - x
    rn = np.linalg.norm(r, axis=-1)
    s = -np.sum(ww * jac / rn) / (4 * np.pi)
    dd = np.sum(ww * jac * np.einsum("...k,...k->...", r, nrm) / rn**3) / (4 * np.pi)
    return s, dd


@pytest.mark.parametrize(
    "p_local",
    [
        [0.5, 0.4, 0.3],  # near, above
        [0.5, 0.4, -0.08],  # near, below (inside side)
        [2.5, 0.4, 0.0],  # on the panel plane, outside the panel
        [1.3, -0.4, 0.15],  # near a corner
        [3.0, 4.0, 2.0],  # intermediate
        [30.0, -20.0, 25.0],  # far (exact branch)
    ],
)
def test_quad_kernels_match_quadrature(p_local):
    p = _to_world(p_local)
    d, s = influence_matrices(p[None], panel_data(QUAD[None]), far_factor=np.inf)
    s_ref, d_ref = _gauss(QUAD, p)
    scale = 1.0 / (4 * np.pi * max(np.linalg.norm(p - QUAD.mean(0)), 1.0))
    # Quadrature converges spectrally at these distances (300^2 nodes): agreement to
    # ~1e-10 of the local magnitude tests the closed forms, not the quadrature.
    assert abs(s[0, 0] - s_ref) < 1e-9 * scale
    assert abs(d[0, 0] - d_ref) < 1e-9 * scale + 1e-12


def test_triangle_as_degenerate_quad():
    tri = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.3, 0.9, 0], [0.0, 0, 0]])
    p = np.array([0.4, 0.3, 0.2])
    d, s = influence_matrices(p[None], panel_data(tri[None]), far_factor=np.inf)
    s_ref, d_ref = _gauss(np.array([tri[0], tri[1], tri[2], tri[2]]), p, ng=400)
    assert abs(s[0, 0] - s_ref) < 1e-9 and abs(d[0, 0] - d_ref) < 1e-9


def test_self_terms_are_interior_limits():
    pd = panel_data(QUAD[None])
    c = pd.rows[0, 40:43]
    d, s = influence_matrices(c[None], pd, self_idx=np.array([0]))
    assert d[0, 0] == -0.5
    eps = 1e-7
    d_in, s_in = influence_matrices((c - eps * NORMAL)[None], pd, far_factor=np.inf)
    d_out, _ = influence_matrices((c + eps * NORMAL)[None], pd, far_factor=np.inf)
    assert abs(d_in[0, 0] + 0.5) < 1e-6 and abs(d_out[0, 0] - 0.5) < 1e-6
    assert abs(s_in[0, 0] - s[0, 0]) < 1e-6


def test_far_field_switch_continuity():
    # Across the switch distance the multipole and exact values must join to the
    # documented bounds (point source 2e-3, point dipole 5e-3 of the leading term's size
    # at FAR_FACTOR diameters; measured max 1e-3 and 4.1e-3 over random directions).
    pd = panel_data(QUAD[None])
    c, rad = pd.rows[0, 40:43], pd.rows[0, 47]
    dirs = _RNG.normal(size=(50, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    r = 2 * FAR_FACTOR * rad
    pin, pout = c + dirs * r * (1 - 1e-9), c + dirs * r * (1 + 1e-9)
    d_in, s_in = influence_matrices(pin, pd)
    d_out, s_out = influence_matrices(pout, pd)
    area = pd.rows[0, 46]
    scale_s = area / (4 * np.pi * r)
    scale_d = area / (4 * np.pi * r**2)
    assert np.max(np.abs(s_in - s_out)) < 2e-3 * scale_s
    assert np.max(np.abs(d_in - d_out)) < 5e-3 * scale_d
    # and the far branch is within the same bound of the exact value further out
    d_ex, s_ex = influence_matrices(c + 2 * dirs * r, pd, far_factor=np.inf)
    d_ff, s_ff = influence_matrices(c + 2 * dirs * r, pd)
    assert np.max(np.abs(s_ex - s_ff)) < 1e-3 * scale_s / 2


def _fd_grad(fun, p, h=1e-5):
    g = np.zeros((len(p), 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        g[:, k] = (fun(p + e) - fun(p - e)) / (2 * h)
    return g


@pytest.mark.parametrize("planar", [True, False])
def test_vortex_ring_is_gradient_of_doublet_potential(planar):
    quadv = QUAD.copy()
    if not planar:
        quadv[2] += 0.3 * NORMAL  # twist one corner out of plane
    pd = panel_data(quadv[None])
    pts = _to_world(_RNG.uniform([-1, -1, -1], [2, 2, 1], size=(20, 3)))
    pts = pts[np.abs((pts - _SHIFT) @ NORMAL) > 0.05]
    mu = np.array([0.7])
    v = ring_velocity(pts, quadv[None], mu)
    g = _fd_grad(lambda p: potential(p, pd, None, mu, far_factor=np.inf), pts)
    np.testing.assert_allclose(v, g, atol=1e-7)


def test_source_velocity_is_gradient_of_source_potential():
    pd = panel_data(QUAD[None])
    pts = _to_world(_RNG.uniform([-1, -1, -1], [2, 2, 1], size=(20, 3)))
    sig = np.array([1.3])
    for ff in (np.inf, FAR_FACTOR):
        v = source_velocity(pts, pd, sig, far_factor=ff)
        g = _fd_grad(lambda p, ff=ff: potential(p, pd, sig, None, far_factor=ff), pts)
        np.testing.assert_allclose(v, g, atol=1e-7)


@pytest.mark.parametrize("mesh", [wing_mesh(2.0, "coarse"), sphere_mesh(8, 16)])
def test_closed_surface_identity(mesh):
    pd = panel_data(mesh.vertices[mesh.panels])
    # interior points: collocation points pushed slightly inward, and the matrix rows
    inner = mesh.centroids - 1e-4 * mesh.radii[:, None] * mesh.normals
    d, _ = influence_matrices(inner[::7], pd, far_factor=np.inf, with_source=False)
    np.testing.assert_allclose(d.sum(axis=1), -1.0, atol=1e-10)
    dm, _ = influence_matrices(
        mesh.centroids, pd, self_idx=np.arange(mesh.n_panels), far_factor=np.inf
    )
    np.testing.assert_allclose(dm.sum(axis=1), -1.0, atol=1e-10)
    np.testing.assert_allclose(np.diag(dm), -0.5)
    outer = mesh.centroids[::7] + 0.5 * mesh.radii[::7, None] * mesh.normals[::7]
    d, _ = influence_matrices(outer, pd, far_factor=np.inf, with_source=False)
    np.testing.assert_allclose(d.sum(axis=1), 0.0, atol=1e-10)


def test_matrix_free_matches_matrix():
    m = wing_mesh(1.0, "coarse")
    pd = panel_data(m.vertices[m.panels])
    sig, mu = _RNG.normal(size=m.n_panels), _RNG.normal(size=m.n_panels)
    idx = np.arange(m.n_panels)
    d, s = influence_matrices(m.centroids, pd, self_idx=idx)
    phi = potential(m.centroids, pd, sig, mu, self_idx=idx)
    np.testing.assert_allclose(phi, d @ mu + s @ sig, rtol=1e-12, atol=1e-12)
    d2, s2 = influence_matrices(m.centroids, pd, self_idx=idx, with_source=False)
    assert s2 is None and np.array_equal(d, d2)


def test_segment_biot_savart_and_core():
    # Long straight segment -> infinite line vortex Gamma/(2 pi d), azimuthal.
    p = np.array([[0.0, 0.5, 0.0]])
    v = segment_velocity(p, np.array([[-1e4, 0, 0.0]]), np.array([[1e4, 0, 0.0]]), np.array([2.0]))
    np.testing.assert_allclose(v, [[0, 0, 2.0 / (2 * np.pi * 0.5)]], rtol=1e-7)  # x-hat x y-hat
    # Krasny core: finite on the segment line, -> singular law away from it as core -> 0.
    on = segment_velocity(
        np.array([[0.0, 0, 0]]),
        np.array([[-1, 0, 0.0]]),
        np.array([[1, 0, 0.0]]),
        np.ones(1),
        core=0.1,
    )
    assert np.all(np.isfinite(on)) and np.allclose(on, 0)
    near = np.array([[0.0, 0.01, 0.0]])
    a, b = np.array([[-1, 0, 0.0]]), np.array([[1, 0, 0.0]])
    v0 = segment_velocity(near, a, b, np.ones(1))
    vc = segment_velocity(near, a, b, np.ones(1), core=0.05)
    assert np.linalg.norm(vc) < np.linalg.norm(v0)
    np.testing.assert_allclose(segment_velocity(near, a, b, np.ones(1), core=1e-9), v0, rtol=1e-6)


def test_bad_inputs():
    with pytest.raises(ValueError):
        panel_data(np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="zero area"):
        panel_data(np.zeros((1, 4, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        panel_data(np.full((1, 4, 3), np.nan))
    with pytest.raises(ValueError):
        influence_matrices(np.zeros((3, 2)), panel_data(QUAD[None]))


def test_body_velocity_matches_exact_kernels():
    # fused source + doublet body velocity at wake-like points: the exact kernels with an
    # infinite switch, and within the point source + dipole error beyond it for smooth
    # strengths like a swimmer's (uniform-onset sources, a lifting-like doublet)
    mesh = wing_mesh(2.0, "coarse", 0.1, 0.12)
    quads = mesh.vertices[mesh.panels]
    pd = panel_data(quads)
    rng = np.random.default_rng(3)
    sig = -mesh.normals[:, 0]
    c = mesh.centroids
    mu = np.sign(c[:, 1]) * np.sqrt(np.clip(1 - c[:, 0] / 0.1, 0, 1)) * (1 - (c[:, 2] / 0.1) ** 2)
    pts = np.column_stack(
        [rng.uniform(0.1, 0.5, 300), rng.uniform(-0.03, 0.03, 300), rng.uniform(-0.12, 0.12, 300)]
    )
    ref = source_velocity(pts, pd, sig, np.inf) + ring_velocity(pts, quads, mu, 0.005)
    exact = body_velocity(pts, pd, sig, mu, np.inf, 0.005)
    np.testing.assert_allclose(exact, ref, atol=1e-12 * np.abs(ref).max())
    far = body_velocity(pts, pd, sig, mu, 3.0, 0.005)
    assert np.abs(far - ref).max() < 1e-2 * np.abs(ref).max()
