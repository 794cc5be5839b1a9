"""Wing and sphere meshes: closure, orientation, layout, resolution handling, gradients."""

import numpy as np
import pytest
from scipy.integrate import quad

from solver.panel.geometry import (
    RESOLUTIONS,
    Resolution,
    check_watertight,
    naca00_half_thickness,
    resolve_resolution,
    sphere_mesh,
    wing_mesh,
)


@pytest.mark.parametrize("preset", ["coarse", "paper"])
@pytest.mark.parametrize("ar", [1.0, 4.0, 1000.0])
def test_wing_is_watertight_and_outward(preset, ar):
    m = wing_mesh(ar, preset)
    ok, msg = check_watertight(m)
    assert ok, msg
    assert m.n_panels == resolve_resolution(preset).n_panels
    # Closed surface: sum n A = 0; divergence theorem gives the (positive) volume.
    np.testing.assert_allclose((m.normals * m.areas[:, None]).sum(0), 0.0, atol=1e-12 * ar)
    vol = np.sum(np.einsum("pk,pk->p", m.centroids, m.normals) * m.areas) / 3
    # Exact section area of the closed-TE NACA 0012 (quadrature of 2 y_t), times the span.
    sec, _ = quad(lambda x: 2 * naca00_half_thickness(x), 0, 1, limit=200)
    exact = sec * 0.1**2 * ar * 0.1
    # Inscribed polygon: volume slightly low, by O(1/n_chord^2) (paper: 0.3 %).
    assert 0.95 * exact < vol < exact


def test_wing_layout_conventions():
    m = wing_mesh(2.0, Resolution(8, 4, 2))
    c, s = 0.1, 0.2
    assert np.isclose(m.vertices[:, 0].min(), 0.0) and np.isclose(m.vertices[:, 0].max(), c)
    np.testing.assert_allclose([m.vertices[:, 2].min(), m.vertices[:, 2].max()], [-s / 2, s / 2])
    # Trailing-edge vertex row at x = c, y = 0, ordered along +z.
    te = m.vertices[m.te_vertices]
    np.testing.assert_allclose(te[:, :2], np.tile([c, 0.0], (5, 1)), atol=1e-15)
    assert np.all(np.diff(te[:, 2]) > 0)
    # TE pairs: upper above, lower below, both touching the TE, in the same strip.
    assert np.all(m.centroids[m.te_upper, 1] > 0) and np.all(m.centroids[m.te_lower, 1] < 0)
    np.testing.assert_allclose(m.centroids[m.te_upper, 2], m.centroids[m.te_lower, 2])
    assert np.all(m.region[m.te_upper] == 1) and np.all(m.region[m.te_lower] == 0)
    # Normals point away from the chord line on the wing, +-z on the caps.
    wing = m.region < 2
    assert np.all(np.sign(m.normals[wing, 1]) == np.sign(m.centroids[wing, 1]))
    caps = ~wing
    np.testing.assert_allclose(np.abs(m.normals[caps, 2]), 1.0)
    assert np.all(np.sign(m.normals[caps, 2]) == np.sign(m.centroids[caps, 2]))
    # Frames are orthonormal and right-handed with n last.
    f = m.frames
    np.testing.assert_allclose(
        np.einsum("pij,pkj->pik", f, f), np.tile(np.eye(3), (len(f), 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(f), 1.0)


def test_spacing_refines_toward_tips_and_edges():
    m = wing_mesh(8.0, "coarse")
    dz = np.diff(m.info["z_stations"])
    assert dz[0] < dz[len(dz) // 2] / 5 and np.isclose(dz[0], dz[-1])
    dx = np.diff(m.info["x_stations"])
    assert dx[0] < dx[len(dx) // 2] / 10 and np.isclose(dx[0], dx[-1])


def test_half_cosine_spacing_refines_the_leading_edge_only():
    # the paper preset: x_i = c (1 - cos(pi i / 2N)), fine at the LE, ~pi c / 2N at the TE
    m = wing_mesh(2.0, "paper", chord=0.1)
    n = m.info["resolution"].n_chord
    dx = np.diff(m.info["x_stations"])
    assert np.all(np.diff(dx) > 0)
    assert dx[0] == pytest.approx(0.1 * (1 - np.cos(np.pi / (2 * n))))
    assert dx[-1] == pytest.approx(0.1 * np.pi / (2 * n), rel=1e-3)
    ok, msg = check_watertight(m)
    assert ok, msg


def test_bad_chordwise_spacing():
    with pytest.raises(ValueError, match="chordwise"):
        Resolution(16, 10, 2, chordwise="uniform")


def test_sphere_mesh_closed():
    m = sphere_mesh(12, 24)
    ok, msg = check_watertight(m)
    assert ok, msg
    r = np.linalg.norm(m.vertices, axis=1)
    np.testing.assert_allclose(r, 1.0)
    assert np.all(np.einsum("pk,pk->p", m.normals, m.centroids) > 0)


def test_surface_gradient_second_order():
    # mu = x^2 y on the sphere: tangential gradient known exactly; the error must fall
    # ~4x per doubling (three-point differences are second order).
    errs = []
    for n in (10, 20, 40):
        m = sphere_mesh(n, 2 * n)
        p = m.centroids / np.linalg.norm(m.centroids, axis=1)[:, None]  # project on sphere
        mu = m.centroids[:, 0] ** 2 * m.centroids[:, 1]
        g = m.surface_gradient(mu)
        full = np.stack([2 * p[:, 0] * p[:, 1], p[:, 0] ** 2, 0 * p[:, 0]], axis=1)
        nn = m.normals
        exact = full - np.einsum("pk,pk->p", full, nn)[:, None] * nn
        errs.append(np.abs(g - exact).max())
    assert errs[1] < errs[0] / 3 and errs[2] < errs[1] / 3, errs


def test_resolution_validation():
    assert resolve_resolution("paper") is RESOLUTIONS["paper"]
    r = Resolution(10, 4, 2)
    assert resolve_resolution(r) is r and r.n_panels == 2 * 10 * 4 + 2 * 10 * 2
    with pytest.raises(ValueError, match="unknown resolution"):
        resolve_resolution("fine")
    with pytest.raises(ValueError, match="too small"):
        Resolution(3, 4)
    with pytest.raises(ValueError, match="too small"):
        Resolution(8, 1)
    with pytest.raises(ValueError, match="integer"):
        Resolution(8.5, 4)
    with pytest.raises(ValueError, match="aspect_ratio"):
        wing_mesh(0.0)
    with pytest.raises(ValueError, match="aspect_ratio"):
        wing_mesh(float("nan"))


def test_degenerate_mesh_is_a_clear_error():
    # a tip strip of one panel row made the surface-gradient stencil singular (was a bare
    # LinAlgError from deep inside the mesh builder)
    from solver.panel.geometry import Resolution, wing_mesh

    with pytest.raises(ValueError, match="degenerate panel mesh"):
        wing_mesh(2.0, Resolution(12, 6, 1, chordwise="half_cosine"), 0.1, 0.12)
