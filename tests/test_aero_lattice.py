"""Lattice geometry: rings a quarter panel aft, three-quarter collocation, diagonal normals."""

import numpy as np
import pytest

import aerowarp


def test_rectangular_geometry():
    lat = aerowarp.Lattice.rectangular(semi_span=2.0, chord=1.0, n_chord=4, n_span=8)
    (grid,) = lat.surfaces
    assert grid.shape == (5, 9, 3) and lat.shapes == ((4, 8),) and lat.n_panels == 32
    rings = lat.rings[0]
    # panel length 0.25: ring rows at the quarter points, the last a quarter panel behind the TE
    np.testing.assert_allclose(rings[:, 0, 0], [0.0625, 0.3125, 0.5625, 0.8125, 1.0625], atol=1e-15)
    colloc = lat.collocation.reshape(4, 8, 3)
    np.testing.assert_allclose(colloc[:, 0, 0], [0.1875, 0.4375, 0.6875, 0.9375], atol=1e-15)
    np.testing.assert_allclose(colloc[0, :, 1], 0.125 + 0.25 * np.arange(8), atol=1e-15)
    np.testing.assert_allclose(lat.normals, np.tile([0.0, 0.0, 1.0], (32, 1)), atol=1e-15)
    np.testing.assert_allclose(lat.areas, 0.0625, rtol=1e-14)
    assert lat.planform_area == pytest.approx(2.0, rel=1e-14)


def test_tapered_swept_geometry():
    lat = aerowarp.Lattice.tapered(semi_span=3.0, root_chord=2.0, tip_chord=1.0, n_chord=2,
                                   n_span=3, sweep_deg=45.0)
    grid = lat.surfaces[0]
    np.testing.assert_allclose(grid[0, :, 0], [0.0, 1.0, 2.0, 3.0], atol=1e-14)   # tan 45 = 1
    np.testing.assert_allclose(grid[-1, :, 0] - grid[0, :, 0], [2.0, 5 / 3, 4 / 3, 1.0], atol=1e-14)
    assert lat.planform_area == pytest.approx(4.5, rel=1e-14)   # (2 + 1) / 2 * 3


def test_normals_from_diagonals_of_a_tilted_grid():
    grid = aerowarp.Lattice.rectangular(1.0, 1.0, 2, 2).surfaces[0].copy()
    theta = np.radians(10.0)
    rot = np.array([[np.cos(theta), 0, np.sin(theta)], [0, 1, 0], [-np.sin(theta), 0, np.cos(theta)]])
    lat = aerowarp.Lattice.from_grid(grid @ rot.T)
    np.testing.assert_allclose(lat.normals, np.tile(rot[:, 2], (4, 1)), atol=1e-15)


def test_several_surfaces_and_offsets():
    a = aerowarp.Lattice.rectangular(1.0, 1.0, 2, 3).surfaces[0]
    lat = aerowarp.Lattice.from_grid([a, a + np.array([3.0, 0.0, 0.5])])
    assert lat.n_panels == 12
    np.testing.assert_array_equal(lat.panel_offsets, [0, 6, 12])
    np.testing.assert_array_equal(lat.vertex_offsets, [0, 12, 24])
    assert lat.collocation.shape == (12, 3)


def test_with_vertices_keeps_settings():
    lat = aerowarp.Lattice.rectangular(1.0, 1.0, 2, 3, symmetry=True, core_radius=1e-6)
    moved = lat.with_vertices(lat.surfaces[0] + np.array([0.0, 0.0, 0.1]))
    assert moved.symmetry and moved.core_radius == 1e-6
    np.testing.assert_allclose(moved.collocation[:, 2], 0.1)
    with pytest.raises(ValueError, match=r"expected shape \(3, 4, 3\), got \(3, 3, 3\)"):
        lat.with_vertices(np.zeros((3, 3, 3)))


def test_invalid_lattices_raise():
    with pytest.raises(ValueError, match=r"shape \(M \+ 1, N \+ 1, 3\).*got \(3, 3\)"):
        aerowarp.Lattice.from_grid(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="degenerate panel"):
        aerowarp.Lattice.from_grid(np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match="y >= 0"):
        grid = aerowarp.Lattice.rectangular(1.0, 1.0, 1, 1).surfaces[0] - np.array([0, 0.5, 0])
        aerowarp.Lattice.from_grid(grid, symmetry=True)
    with pytest.raises(ValueError, match="n_span must be a positive integer, got 0"):
        aerowarp.Lattice.rectangular(1.0, 1.0, 2, 0)
    with pytest.raises(ValueError, match="core_radius must be positive"):
        aerowarp.Lattice.rectangular(1.0, 1.0, 2, 2, core_radius=0.0)
    with pytest.raises(ValueError, match="spacing must be"):
        aerowarp.Lattice.rectangular(1.0, 1.0, 2, 2, spacing="log")


@pytest.mark.parametrize("m, n", [(1, 1), (2, 3), (8, 30)])
def test_ring_vertex_map_is_ring_vertices(m, n):
    """The sparse ring map on a random grid is ring_vertices exactly (0 difference); its last
    block row is the trailing-edge ring line; its transpose lumps ring loads to the vertices
    with the same virtual work, (R x) . f = x . (R^T f), to rounding."""
    rng = np.random.default_rng(m * 100 + n)
    grid = rng.standard_normal((m + 1, n + 1, 3))
    ring_map = aerowarp.ring_vertex_map(m, n)
    assert ring_map.shape == ((m + 1) * (n + 1),) * 2 and ring_map.nnz == 2 * (m + 1) * (n + 1)
    rings = aerowarp.lattice.ring_vertices(grid)
    np.testing.assert_array_equal(ring_map @ grid.reshape(-1, 3), rings.reshape(-1, 3))
    np.testing.assert_array_equal(ring_map[m * (n + 1):] @ grid.reshape(-1, 3), rings[-1])
    loads = rng.standard_normal(((m + 1) * (n + 1), 3))
    work_rings = np.sum((ring_map @ grid.reshape(-1, 3)) * loads)
    work_vertices = np.sum(grid.reshape(-1, 3) * (ring_map.T @ loads))
    assert abs(work_rings - work_vertices) <= 1e-13 * np.abs(grid).max() * np.abs(loads).sum()


def test_collocation_vertex_map():
    """The sparse collocation map is collocation_points to rounding (sums reordered)."""
    grid = np.random.default_rng(5).standard_normal((4, 6, 3))
    colloc = aerowarp.collocation_vertex_map(3, 5) @ grid.reshape(-1, 3)
    np.testing.assert_allclose(colloc, aerowarp.lattice.collocation_points(grid).reshape(-1, 3),
                               rtol=0, atol=1e-15 * np.abs(grid).max())
    with pytest.raises(ValueError, match="positive integers"):
        aerowarp.ring_vertex_map(0, 3)


def test_panels_inside_the_vortex_core_are_refused():
    with pytest.raises(ValueError, match=r"panel \(0, 0\) is 5e-13 m across.*core_radius = 1e-09 m"):
        aerowarp.Lattice.rectangular(0.55, 1e-12, 2, 4)
    with pytest.raises(ValueError, match="core_radius = 0.01 m"):
        aerowarp.Lattice.rectangular(1.0, 0.1, 8, 4, core_radius=1e-2)
    aerowarp.Lattice.rectangular(1.0, 0.1, 4, 4, core_radius=1e-2)     # 0.025 m panels: 2.5 radii
