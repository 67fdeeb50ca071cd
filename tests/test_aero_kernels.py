"""Biot-Savart kernels against a plain numpy float64 implementation (tests/_aero_helpers.py)."""

import numpy as np
import pytest
import warp as wp

import aerowarp
from aerowarp import kernels
from _aero_helpers import DEVICES, numpy_ring, numpy_ring_matrix, numpy_segment

CORE = 1e-9


@wp.kernel
def _segment_at_points(points: wp.array(dtype=wp.vec3d), a: wp.vec3d, b: wp.vec3d,
                       core2: wp.float64, out: wp.array(dtype=wp.vec3d)):
    t = wp.tid()
    out[t] = kernels.segment_velocity(points[t], a, b, core2)


@wp.kernel
def _ring_at_points(points: wp.array(dtype=wp.vec3d), corners: wp.array(dtype=wp.vec3d),
                    core2: wp.float64, out: wp.array(dtype=wp.vec3d)):
    t = wp.tid()
    out[t] = kernels.ring_velocity(points[t], corners[0], corners[1], corners[2], corners[3], core2)


def _launch(kernel, points, args, device):
    out = wp.zeros(points.shape[0], dtype=wp.vec3d, device=device)
    wp.launch(kernel, dim=points.shape[0],
              inputs=[wp.array(points, dtype=wp.vec3d, device=device), *args,
                      wp.float64(CORE ** 2)], outputs=[out], device=device)
    return out.numpy()


def _random_grid(rng, m, n):
    """A warped, non-planar ring grid: exercises every term of the kernels."""
    i, j = np.meshgrid(np.arange(m + 1), np.arange(n + 1), indexing="ij")
    grid = np.stack([0.3 * i, 0.5 * j, 0.05 * np.sin(i + j)], axis=-1)
    return grid + 0.05 * rng.standard_normal(grid.shape)


@pytest.mark.parametrize("device", DEVICES)
def test_segment_matches_numpy_at_random_points(device):
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal(3), rng.standard_normal(3)
    points = 2.0 * rng.standard_normal((500, 3))
    got = _launch(_segment_at_points, points, [wp.vec3d(*a), wp.vec3d(*b)], device)
    ref = numpy_segment(points, a, b, CORE)
    # two algebraically equal float64 formulas: agreement to rounding, 1e-12 relative
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("device", DEVICES)
def test_ring_matches_numpy_at_random_points(device):
    rng = np.random.default_rng(2)
    corners = rng.standard_normal((4, 3))
    points = 2.0 * rng.standard_normal((500, 3))
    got = _launch(_ring_at_points, points, [wp.array(corners, dtype=wp.vec3d, device=device)],
                  device)
    ref = numpy_ring(points, corners, CORE)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("device", DEVICES)
def test_cutoff_gives_zero_not_nan(device):
    a, b = np.zeros(3), np.array([1.0, 0.0, 0.0])
    points = np.array([
        [0.0, 0.0, 0.0],          # on an end point
        [1.0, 0.0, 0.0],          # on the other
        [0.5, 0.0, 0.0],          # on the segment
        [2.0, 0.0, 0.0],          # on its extension
        [0.5, 0.5e-9, 0.0],       # inside the core
        [0.5, 0.0, 2e-9],         # just outside the core
    ])
    got = _launch(_segment_at_points, points, [wp.vec3d(*a), wp.vec3d(*b)], device)
    assert np.all(np.isfinite(got))
    np.testing.assert_array_equal(got[:5], 0.0)
    # outside the core the line-vortex value Gamma / (2 pi h) (cos t1 - cos t2 = 2 here)
    np.testing.assert_allclose(np.linalg.norm(got[5]), 1.0 / (2 * np.pi * 2e-9), rtol=1e-9)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("symmetry", [False, True])
def test_aic_blocks_match_numpy_rings(device, symmetry):
    rng = np.random.default_rng(3)
    rings = _random_grid(rng, 3, 4) + np.array([0.0, 0.2, 0.0])
    points = np.array([2.0, 3.0, 1.0]) * rng.random((40, 3)) - np.array([0.5, 0.5, 0.5])
    normals = rng.standard_normal((40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    ref = numpy_ring_matrix(points, rings, symmetry, CORE)
    vel = aerowarp.velocity_matrix(points, rings, symmetry, CORE, device)
    nw = aerowarp.normalwash_matrix(points, normals, rings, symmetry, CORE, device)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(vel, ref, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(nw, np.einsum("pk,prk->pr", normals, ref), rtol=1e-12,
                               atol=1e-12 * scale)
    if not str(device).startswith("cuda"):
        # laid out ring by ring (written so by the kernel): the same values, Fortran order
        by_ring = aerowarp.normalwash_matrix(points, normals, rings, symmetry, CORE, device, rings_major=True)
        assert by_ring.flags.f_contiguous and not by_ring.flags.c_contiguous
        np.testing.assert_array_equal(by_ring, nw)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("symmetry", [False, True])
def test_segment_velocity_equals_rings_times_gamma(device, symmetry):
    """The unique-segment form (net circulations) equals the sum over rings."""
    rng = np.random.default_rng(4)
    lat = aerowarp.Lattice.tapered(1.5, 0.6, 0.3, 3, 5, sweep_deg=20.0, symmetry=symmetry)
    gamma = rng.standard_normal(lat.n_panels)
    points = rng.random((30, 3)) * np.array([1.5, 1.5, 0.4]) + np.array([-0.2, 0.0, 0.05])
    ref = numpy_ring_matrix(points, lat.rings[0], symmetry, CORE)
    got = aerowarp.induced_velocity(lat, gamma, points, device=device)
    np.testing.assert_allclose(got, np.einsum("prk,r->pk", ref, gamma), rtol=1e-11,
                               atol=1e-12 * np.abs(ref).max() * np.abs(gamma).max())


def test_normalwash_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"normals: expected shape \(2, 3\), got \(3, 3\)"):
        aerowarp.normalwash_matrix(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match=r"ring grid 0: expected shape"):
        aerowarp.velocity_matrix(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="unknown or unavailable Warp device"):
        aerowarp.velocity_matrix(np.zeros((2, 3)), np.zeros((2, 2, 3)), device="tpu:7")
    with pytest.raises(ValueError, match="batch must be a positive integer, got 0"):
        next(aerowarp.influence.velocity_component_batches(np.zeros((2, 3)), np.zeros((2, 2, 3)), 0))


@pytest.mark.parametrize("device", DEVICES)
def test_normalwash_block_sizes_agree(device):
    """The AIC kernel's columns per thread (1, 2, 4, 8; defaults 8 on CPU, 2 on CUDA) change
    only the order of the work: 7 spanwise columns leave a remainder for every block size."""
    from aerowarp import _device
    rng = np.random.default_rng(5)
    rings = _random_grid(rng, 3, 7) + np.array([0.0, 0.1, 0.0])
    points = rng.random((20, 3)) * np.array([1.0, 3.5, 0.5])
    normals = rng.standard_normal((20, 3))
    ref = np.einsum("pk,prk->pr", normals, numpy_ring_matrix(points, rings, True, CORE))
    for block in (1, 2, 4, 8):
        out = wp.zeros((20, 21), dtype=wp.float64, device=device)
        _device.normalwash_into(out, wp.array(points, dtype=wp.vec3d, device=device),
                                wp.array(normals, dtype=wp.vec3d, device=device),
                                wp.array(rings, dtype=wp.vec3d, device=device), True, CORE, 0,
                                device, block)
        np.testing.assert_allclose(out.numpy(), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("device", DEVICES)
def test_grid_walk_velocity_block_sizes_match_rings(device):
    """The grid-walk velocity kernel (strips of 1, 2, 4, 8 columns; 7 columns leave a
    remainder for each) against the numpy ring sum, images included."""
    from aerowarp import _device, _forces
    from aerowarp.influence import segment_sets
    rng = np.random.default_rng(6)
    # 11 columns: a full strip of the AIC kernel (kernels.LANE_BLOCK = 8 columns) and a part one
    lat = aerowarp.Lattice.from_grid(_random_grid(rng, 3, 11) + np.array([0.0, 0.1, 0.0]),
                                     symmetry=True)
    gamma = rng.standard_normal(lat.n_panels)
    points = rng.random((40, 3)) * np.array([1.0, 3.5, 0.5])
    ref = np.einsum("prk,r->pk", numpy_ring_matrix(points, lat.rings[0], True, CORE), gamma)
    (bound,) = segment_sets(lat, gamma, None, device)
    for block in (1, 2, 4, 8):
        out = wp.zeros(40, dtype=wp.vec3d, device=device)
        _device.add_grid_velocity(out, wp.array(points, dtype=wp.vec3d, device=device),
                                  bound.grids[0], bound.gamma, True, CORE, device, block)
        np.testing.assert_allclose(out.numpy(), ref, rtol=1e-11,
                                   atol=1e-12 * np.abs(ref).max())
    # and the plain segment-list kernel it replaced
    out = wp.zeros(40, dtype=wp.vec3d, device=device)
    _forces.add_velocity(out, wp.array(points, dtype=wp.vec3d, device=device),
                         [_forces.SegmentSet(bound.a, bound.b, bound.gamma, bound.offsets)], lat,
                         device)
    np.testing.assert_allclose(out.numpy(), ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("symmetry", [False, True])
@pytest.mark.parametrize("n_points", [1, 5, 13, 37])
def test_cpu_lane_kernels_match_numpy(symmetry, n_points):
    """The CPU's lane kernels (kernels.lane_normalwash, kernels.lane_velocity,
    kernels.lane_velocity_matrix: 8 points a thread, or 4 and their images) against the numpy
    rings, for point counts that leave every kind of remainder, with points on end points, on a
    segment and inside the core (zero there)."""
    from aerowarp import _device, _forces
    from aerowarp.influence import segment_sets
    rng = np.random.default_rng(10 + n_points)
    # 11 columns: a full strip of the AIC kernel (kernels.LANE_BLOCK = 8 columns) and a part one
    lat = aerowarp.Lattice.from_grid(_random_grid(rng, 3, 11) + np.array([0.0, 0.1, 0.0]),
                                     symmetry=symmetry)
    rings = lat.rings[0]
    points = rng.random((n_points, 3)) * np.array([1.0, 3.5, 0.5])
    special = [rings[1, 2], 0.5 * (rings[2, 3] + rings[2, 4]), rings[0, 0] + 1e-10]
    points[:min(3, n_points)] = special[:min(3, n_points)]
    normals = rng.standard_normal((n_points, 3))
    ref = numpy_ring_matrix(points, rings, symmetry, CORE)
    out = wp.zeros((n_points, lat.n_panels), dtype=wp.float64, device="cpu")
    cpu = dict(dtype=wp.vec3d, device="cpu")
    _device.normalwash_into(out, wp.array(points, **cpu), wp.array(normals, **cpu),
                            wp.array(rings, **cpu), symmetry, CORE, 0, "cpu")
    got = out.numpy()
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, np.einsum("pk,prk->pr", normals, ref), rtol=1e-11,
                               atol=1e-12 * np.abs(ref).max())
    # the velocity AIC: 11 columns are two full strips (LANE_VELOCITY_BLOCK = 4) and a part one
    comps = aerowarp.influence.velocity_components(points, rings, symmetry, CORE, "cpu")
    assert comps.shape == (3, n_points, lat.n_panels) and comps[0].flags.c_contiguous
    np.testing.assert_allclose(np.moveaxis(comps, 0, -1), ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max())
    # in batches of 4 through one buffer: each batch is the whole matrix's rows, the last shorter
    batches = [(rows, v.copy()) for rows, v in
               aerowarp.influence.velocity_component_batches(points, rings, 4, symmetry, CORE, "cpu")]
    assert [(r.start, r.stop) for r, _ in batches] == [(lo, min(lo + 4, n_points)) for lo in range(0, n_points, 4)]
    for rows, v in batches:
        np.testing.assert_array_equal(v, comps[:, rows])
    gamma = rng.standard_normal(lat.n_panels)
    (bound,) = segment_sets(lat, gamma, None, "cpu")
    vel = wp.array(np.ones((n_points, 3)), **cpu)      # the kernel adds to it
    _forces.add_velocity(vel, wp.array(points, **cpu), [bound], lat, "cpu")
    np.testing.assert_allclose(vel.numpy() - 1.0, np.einsum("prk,r->pk", ref, gamma), rtol=1e-11,
                               atol=1e-12 * np.abs(ref).max() * np.abs(gamma).max())


def test_cpu_threads_change_nothing(monkeypatch):
    """Kernels split over CPU threads (aerowarp._device.launch_split) give the one-thread
    result bit for bit: every chunk writes its own rows."""
    rng = np.random.default_rng(7)
    lat = aerowarp.Lattice.tapered(1.5, 0.6, 0.3, 4, 9, sweep_deg=20.0, symmetry=True)
    gamma = rng.standard_normal(lat.n_panels)
    points = rng.random((101, 3)) * np.array([1.5, 1.5, 0.4])
    results = []
    for threads in ("1", "2", "3"):
        monkeypatch.setenv("AEROWARP_CPU_THREADS", threads)
        results.append((aerowarp.bound_aic(lat),
                        aerowarp.velocity_matrix(points, lat.rings, True),
                        aerowarp.induced_velocity(lat, gamma, points)))
    for other in results[1:]:
        for a, b in zip(results[0], other):
            np.testing.assert_array_equal(a, b)
    monkeypatch.setenv("AEROWARP_CPU_THREADS", "zero")
    with pytest.raises(ValueError, match="AEROWARP_CPU_THREADS must be an integer >= 1"):
        aerowarp.bound_aic(lat)


def test_blas_is_held_to_one_thread_inside_the_cpu_solvers(monkeypatch):
    """OpenBLAS workers spinning after a call take the cores of the split CPU kernels:
    inside aerowarp's CPU solvers BLAS runs on AEROWARP_BLAS_THREADS threads (default 1), on
    a CUDA device's host on half the cores, at most 8 (all 16 of an H100 host made the static
    sweep 4.4 times slower); a nested context with the same limit changes nothing."""
    from threadpoolctl import threadpool_info

    from aerowarp import _device

    def blas_threads():
        return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    monkeypatch.delenv("AEROWARP_BLAS_THREADS", raising=False)
    before = blas_threads()
    with _device.blas_threads("cpu"):
        assert set(blas_threads().values()) == {1}
        with _device.blas_threads("cpu"):
            assert set(blas_threads().values()) == {1}
        assert set(blas_threads().values()) == {1}
    assert blas_threads() == before
    with _device.blas_threads("cuda:0"):          # the device string is all it looks at
        assert set(blas_threads().values()) == {min(8, max(1, _device.cpu_threads() // 2))}
    assert blas_threads() == before
    monkeypatch.setenv("AEROWARP_BLAS_THREADS", "0")
    with _device.blas_threads("cpu"):
        assert blas_threads() == before
    monkeypatch.setenv("AEROWARP_BLAS_THREADS", "-2")
    with pytest.raises(ValueError, match="AEROWARP_BLAS_THREADS must be an integer >= 0"):
        with _device.blas_threads("cpu"):
            pass
