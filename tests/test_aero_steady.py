"""Steady vortex lattice: symmetry plane, several surfaces, CL_alpha convergence and trends."""

import numpy as np
import pytest

import aerowarp
from _aero_helpers import DEVICES


def _mirror_full(grid):
    """The half grid (M + 1, N + 1, 3) on y >= 0 and its mirror image, meshed as one surface."""
    return np.concatenate([grid[:, :0:-1] * np.array([1.0, -1.0, 1.0]), grid], axis=1)


@pytest.mark.parametrize("device", DEVICES)
def test_symmetry_plane_equals_meshed_full_span(device):
    half = aerowarp.Lattice.tapered(semi_span=2.0, root_chord=1.0, tip_chord=0.5, n_chord=4,
                                    n_span=6, sweep_deg=25.0, symmetry=True)
    grid = half.surfaces[0].copy()
    grid[..., 2] = 0.1 * grid[..., 1] ** 2       # dihedral: not flat
    half = aerowarp.Lattice.from_grid(grid, symmetry=True)
    full = aerowarp.Lattice.from_grid(_mirror_full(grid))
    s_half = aerowarp.solve_steady(half, 20.0, 4.0, 1.2, device=device)
    s_full = aerowarp.solve_steady(full, 20.0, 4.0, 1.2, device=device)
    n = 6
    g_full = s_full.gamma.reshape(4, 2 * n)[:, n:]
    scale = np.abs(s_half.gamma).max()
    # images are exact: only rounding separates the two, 1e-10 relative
    np.testing.assert_allclose(s_half.gamma.reshape(4, n), g_full, rtol=0, atol=1e-10 * scale)
    f_half, f_full = s_half.vertex_forces[0], s_full.vertex_forces[0]
    fscale = np.abs(f_half).max()
    np.testing.assert_allclose(f_half[:, 1:], f_full[:, n + 1:], rtol=0, atol=1e-10 * fscale)
    # the root column of the full wing carries both halves: twice the x and z components
    np.testing.assert_allclose(2 * f_half[:, 0, [0, 2]], f_full[:, n, [0, 2]], rtol=0,
                               atol=1e-10 * fscale)
    assert s_half.CL == pytest.approx(s_full.CL, rel=1e-10)
    assert s_half.CD_induced == pytest.approx(s_full.CD_induced, rel=1e-10)


def test_two_surfaces_equal_one():
    """A wing cut into two surfaces at mid-span gives the same circulation and force."""
    lat = aerowarp.Lattice.rectangular(semi_span=3.0, chord=1.0, n_chord=4, n_span=8)
    grid = lat.surfaces[0]
    split = aerowarp.Lattice.from_grid([grid[:, :5], grid[:, 4:]], symmetry=True)
    one = aerowarp.solve_steady(lat, 10.0, 3.0, 1.0)
    two = aerowarp.solve_steady(split, 10.0, 3.0, 1.0)
    g_one = one.gamma.reshape(4, 8)
    g_two = np.concatenate([two.gamma[:16].reshape(4, 4), two.gamma[16:].reshape(4, 4)], axis=1)
    np.testing.assert_allclose(g_two, g_one, rtol=1e-10)
    np.testing.assert_allclose(two.force, one.force, rtol=1e-10, atol=1e-12 * abs(one.lift))
    np.testing.assert_allclose(two.moment, one.moment, rtol=1e-10, atol=1e-12 * abs(one.lift))


def test_vertex_forces_sum_and_moment_transfer():
    lat = aerowarp.Lattice.tapered(2.0, 1.0, 0.6, 4, 6, sweep_deg=10.0)
    p1, p2 = np.zeros(3), np.array([0.25, 0.3, -0.1])
    s1 = aerowarp.solve_steady(lat, 15.0, 5.0, 1.225, moment_point=p1)
    s2 = aerowarp.solve_steady(lat, 15.0, 5.0, 1.225, moment_point=p2)
    total = sum(f.reshape(-1, 3).sum(axis=0) for f in s1.vertex_forces)
    np.testing.assert_allclose(total, s1.force, rtol=1e-13)
    np.testing.assert_allclose(s2.moment, s1.moment + np.cross(p1 - p2, s1.force), rtol=1e-12,
                               atol=1e-12 * np.abs(s1.moment).max())
    # lift normal to the stream: drag is small and positive (induced), lift positive
    assert s1.lift > 0 and 0 < s1.drag < 0.1 * s1.lift


def _cl_alpha(aspect_ratio, n_chord, n_span, spacing="uniform"):
    lat = aerowarp.Lattice.rectangular(semi_span=aspect_ratio / 2, chord=1.0, n_chord=n_chord,
                                       n_span=n_span, symmetry=True, spacing=spacing)
    return aerowarp.solve_steady(lat, 1.0, 1.0, 1.0).CL / np.radians(1.0)


def test_cl_alpha_converges_first_order_in_m_and_n():
    """Doubling M and N together at AR 8: 4.7499, 4.6721, 4.6300 (uniform spanwise panels).

    The error is spanwise: the chordwise 1/4-3/4 rule is exact for a flat plate in 2-D
    (the slope hardly changes with M at fixed N), and the spanwise error falls as 1/N with
    uniform or half-cosine spacing alike.  Observed order 0.89 over these refinements
    (0.95 at the next, 32 x 64), so 0.8 to 1.2 brackets first order.
    """
    values = np.array([_cl_alpha(8.0, m, n) for m, n in [(4, 8), (8, 16), (16, 32)]])
    d = np.diff(values)
    order = np.log2(d[0] / d[1])
    assert 0.8 < order < 1.2
    assert np.all(d < 0)                   # monotone, from above
    # Richardson with the observed order: 4.581, 1.1 % under the finest lattice's value
    extrapolated = values[-1] + d[1] / (2 ** order - 1)
    assert values[-1] - 0.015 * values[-1] < extrapolated < values[-1]


def test_cl_alpha_rises_with_aspect_ratio_below_lifting_line():
    """CL_alpha (1/rad) of flat rectangular wings with 16 spanwise panels per unit semi-span
    (M = 4; the chordwise count does not matter for a flat plate): 3.649, 4.607, 5.282 at
    AR 4, 8, 16 (Richardson over 4, 8, 16 panels per unit: 3.607, 4.583, 5.269), under
    Prandtl's elliptic lifting-line slope 2 pi / (1 + 2 / AR) = 4.189, 5.027, 5.585: a
    rectangular flat plate carries less than the elliptic loading and lifting-line theory
    neglects the chord.  At AR 1000 the slope is 2 pi within 0.5 % (6.270)."""
    ars = np.array([4.0, 8.0, 16.0])
    slopes = np.array([_cl_alpha(ar, 4, int(8 * ar)) for ar in ars])
    lifting_line = 2 * np.pi / (1 + 2 / ars)
    np.testing.assert_allclose(slopes, [3.649, 4.607, 5.282], atol=1e-3)
    assert np.all(np.diff(slopes) > 0)
    assert np.all(slopes < lifting_line)
    slope_2d = _cl_alpha(1000.0, 8, 4)
    assert slope_2d == pytest.approx(2 * np.pi, rel=5e-3)


def test_solve_steady_rejects_bad_input():
    lat = aerowarp.Lattice.rectangular(1.0, 1.0, 2, 2)
    with pytest.raises(ValueError, match="velocity must be positive"):
        aerowarp.solve_steady(lat, -1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="density must be positive"):
        aerowarp.solve_steady(lat, 1.0, 2.0, 0.0)


def test_steady_cache_reuses_factors_and_matches_the_direct_solve():
    """A coupled iteration's next lattice, solved by GMRES preconditioned with the previous LU
    factors, gives the direct solution to the cache's residual tolerance (1e-13)."""
    lat = aerowarp.Lattice.tapered(2.0, 0.5, 0.3, 6, 12, symmetry=True)
    grid = lat.surfaces[0]
    bent = grid.copy()
    bent[..., 2] += 0.02 * (grid[..., 1] / 2.0) ** 2     # a bending of 1 % of the span at the tip
    moved = aerowarp.Lattice.from_grid(bent, symmetry=True)
    cache = aerowarp.SteadyCache()
    first = aerowarp.solve_steady(lat, 30.0, 4.0, 1.225, cache=cache)
    assert cache.factorisations == 1
    np.testing.assert_array_equal(first.gamma, aerowarp.solve_steady(lat, 30.0, 4.0, 1.225).gamma)
    second = aerowarp.solve_steady(moved, 30.0, 4.0, 1.225, cache=cache)
    direct = aerowarp.solve_steady(moved, 30.0, 4.0, 1.225)
    assert cache.factorisations == 1 and 0 < cache.iterations <= cache.max_iter
    np.testing.assert_allclose(second.gamma, direct.gamma, rtol=0, atol=1e-11 * np.abs(direct.gamma).max())
    np.testing.assert_allclose(second.force, direct.force, rtol=1e-11)
    # another size: factored anew
    other = aerowarp.Lattice.tapered(2.0, 0.5, 0.3, 4, 12, symmetry=True)
    aerowarp.solve_steady(other, 30.0, 4.0, 1.225, cache=cache)
    assert cache.factorisations == 2


def test_steady_cache_warm_start_from_the_previous_solution():
    """``warm_start``: the refinement starts from the last solution; the same answer to the
    residual tolerance, in fewer products than from the factors' own solution when the new
    system is near the old one (the late iterations of a coupled solve)."""
    lat = aerowarp.Lattice.tapered(2.0, 0.5, 0.3, 6, 12, symmetry=True)
    grid = lat.surfaces[0]
    shapes = []
    for tip in (0.02, 0.0201, 0.020101):     # bendings converging to 1 % of the span
        bent = grid.copy()
        bent[..., 2] += tip * (grid[..., 1] / 2.0) ** 2
        shapes.append(aerowarp.Lattice.from_grid(bent, symmetry=True))
    caches = [aerowarp.SteadyCache(), aerowarp.SteadyCache(warm_start=True)]
    for cache in caches:
        aerowarp.solve_steady(lat, 30.0, 4.0, 1.225, cache=cache)
        aerowarp.solve_steady(shapes[0], 30.0, 4.0, 1.225, cache=cache)
    sweeps = []
    for cache in caches:
        before = cache.iterations
        out = aerowarp.solve_steady(shapes[2], 30.0, 4.0, 1.225, cache=cache)
        sweeps.append(cache.iterations - before)
        direct = aerowarp.solve_steady(shapes[2], 30.0, 4.0, 1.225)
        np.testing.assert_allclose(out.gamma, direct.gamma, rtol=0, atol=1e-11 * np.abs(direct.gamma).max())
        assert cache.factorisations == 1
    assert sweeps[1] < sweeps[0]      # measured: 1 sweep against 3


def test_stall_warning_beyond_the_limit_angle():
    lat = aerowarp.Lattice.rectangular(1.0, 0.2, 2, 2)
    assert aerowarp.MAX_INCIDENCE_DEG == 15.0
    with pytest.warns(UserWarning, match="stall"):
        aerowarp.solve_steady(lat, 10.0, -16.0, 1.2)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        aerowarp.solve_steady(lat, 10.0, 15.0, 1.2)
