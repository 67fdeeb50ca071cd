"""The far-wake agglomeration of the wing's view of the wake (``UnsteadyFlow.far_wake``).

Its levels, the coarse rings it builds, exactness where nothing is merged, and its error against
the exact wake as the ratio falls (the quadrupole the merge leaves out: about ratio**2).
"""

import numpy as np
import pytest
import warp as wp

import aerowarp
from aerowarp._far_wake import FarWake, far_wake_levels
from _aero_helpers import DEVICES


@pytest.mark.parametrize("n_rows, n_cols, row_length, col_width, ratio", [
    (320, 30, 0.00625, 0.0183, 0.25), (320, 30, 0.00625, 0.0183, 0.5), (160, 8, 0.25, 0.25, 0.25),
    (1000, 7, 0.01, 0.3, 0.1), (50, 64, 1.0, 0.05, 1.0)])
def test_levels_cover_the_wake_and_keep_the_ratio(n_rows, n_cols, row_length, col_width, ratio):
    levels = far_wake_levels(n_rows, n_cols, row_length, col_width, ratio)
    assert levels[0].start == 0 and (levels[0].row_stride, levels[0].col_stride) == (1, 1)
    assert levels[-1].stop == n_rows
    for before, after in zip(levels, levels[1:]):
        assert after.start == before.stop > before.start
        assert after.row_stride >= before.row_stride and after.col_stride >= before.col_stride
    for level in levels[1:]:
        for stride, cap in ((level.row_stride, None), (level.col_stride, n_cols)):
            assert stride == cap or stride & (stride - 1) == 0
        diagonal = np.hypot(level.row_stride * row_length, level.col_stride * col_width)
        assert diagonal <= ratio * level.start * row_length * (1 + 1e-12)


def test_ratio_is_validated():
    for bad in (0.0, -0.1, 1.5, np.nan):
        with pytest.raises(ValueError, match="far_wake must be in"):
            aerowarp.UnsteadyFlow(free_stream=(1.0, 0.0, 0.0), density=1.0, dt=0.1, n_wake=4,
                                  far_wake=bad)
    with pytest.raises(ValueError, match="ratio must be in"):
        far_wake_levels(10, 4, 1.0, 1.0, 0.0)


def test_coarse_rings_carry_the_area_weighted_mean():
    """The coarse grids sit on the wake's own vertices, and each coarse ring carries the mean of
    the rings it replaces weighted by their areas (against numpy on a wavy, stretched wake)."""
    rng = np.random.default_rng(3)
    n_rows, n = 96, 12
    x = np.cumsum(0.1 * (1 + 0.3 * rng.random(n_rows + 1)))
    y = np.linspace(0.0, 3.0, n + 1)
    wake = np.stack(np.broadcast_arrays(x[:, None], y[None, :], 0.0), axis=-1).astype(float)
    wake[..., 2] = 0.05 * np.sin(3 * wake[..., 0]) * np.cos(wake[..., 1])
    gamma = np.sin(0.2 * np.arange(n_rows))[:, None] * (1 + np.arange(n))[None, :] * 0.1
    far = FarWake([(n_rows, n)], 0.1, [0.25], 0.3, "cpu")
    assert len(far.levels[0]) > 2
    wake_dev = wp.array(wake, dtype=wp.vec3d, device="cpu")
    gamma_dev = wp.array(gamma, dtype=wp.float64, device="cpu")
    zeros = [wp.zeros(n, dtype=wp.float64, device="cpu")]
    far.fill([wake_dev], [gamma_dev], zeros, zeros, [False])
    grids = far.segments.grids
    assert len(grids) == len(far.levels[0])
    np.testing.assert_array_equal(grids[0].numpy(), wake[:far.levels[0][0].stop + 1])
    area = 0.5 * np.linalg.norm(np.cross(wake[1:, 1:] - wake[:-1, :-1],
                                         wake[:-1, 1:] - wake[1:, :-1]), axis=-1)
    for level, (rows, cols, coarse, coarse_gamma, _) in zip(far.levels[0][1:], far._grids[0]):
        r, c = rows.numpy(), cols.numpy()
        assert r[0] == level.start and r[-1] == level.stop and c[0] == 0 and c[-1] == n
        np.testing.assert_array_equal(coarse.numpy(), wake[np.ix_(r, c)])
        expected = np.array([[np.sum((gamma * area)[r[a]:r[a + 1], c[b]:c[b + 1]])
                              / np.sum(area[r[a]:r[a + 1], c[b]:c[b + 1]])
                              for b in range(len(c) - 1)] for a in range(len(r) - 1)])
        np.testing.assert_allclose(coarse_gamma.numpy(), expected, rtol=1e-13)


def _wing():
    return aerowarp.Lattice.rectangular(semi_span=2.0, chord=1.0, n_chord=4, n_span=8,
                                        symmetry=True)


def _heave_run(far_wake, n_wake=160, steps=24, device="cpu", free_wake=False, gust=True):
    """Lift history of a heaving rectangular wing (AR 4) in a 1-cos gust, steady start."""
    lat = _wing()
    g = aerowarp.OneMinusCosineGust(length=2.0, amplitude=0.05, x0=-0.5) if gust else None
    flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(1.0, 4.0), density=1.0,
                                 dt=0.25, n_wake=n_wake, gust=g, free_wake=free_wake,
                                 far_wake=far_wake)
    state = aerowarp.UnsteadyState(lat, flow, device=device, initial="steady")
    x0 = lat.surfaces[0]
    lift, gammas = [], []
    for k in range(steps):
        t = (k + 1) * flow.dt
        x = x0 + np.array([0.0, 0.0, 0.02 * np.sin(1.5 * t)])
        v = np.zeros_like(x0) + np.array([0.0, 0.0, 0.03 * np.cos(1.5 * t)])
        loads = aerowarp.step(state, x, v)
        lift.append(loads.lift)
        gammas.append(loads.gamma)
    return np.array(lift), np.array(gammas)


def test_a_wake_too_short_to_merge_is_exact():
    """Only the exact level: the far view is the wake itself, bit for bit."""
    assert len(far_wake_levels(6, 8, 0.25, 0.25, 0.25)) == 1
    exact, far = _heave_run(None, n_wake=6, steps=6), _heave_run(0.25, n_wake=6, steps=6)
    np.testing.assert_array_equal(far[1], exact[1])


def test_steady_start_stays_steady_with_the_far_wake():
    """The steady start solves the far view's own steady flow: no transient at the first step."""
    lat = _wing()
    flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(1.0, 4.0), density=1.0,
                                 dt=0.25, n_wake=160, far_wake=0.25)
    state = aerowarp.UnsteadyState(lat, flow, initial="steady")
    gamma0 = state.gamma
    for _ in range(3):
        loads = aerowarp.step(state)
    np.testing.assert_allclose(loads.gamma, gamma0, rtol=1e-12, atol=1e-14)


def test_error_falls_with_the_ratio():
    """Heaving wing in a gust, a 40-chord prescribed wake: the lift's departure from the exact
    wake's, relative to the range of the exact lift history, falls about as ratio**2."""
    exact, _ = _heave_run(None)
    swing = np.ptp(exact)
    errors = {r: np.abs(_heave_run(r)[0] - exact).max() / swing for r in (0.5, 0.25, 0.125)}
    # measured: 7.9e-4, 1.4e-4, 1.6e-5 (x 5.8 and x 8.4 per halving)
    assert errors[0.25] < 1e-3, errors
    assert errors[0.25] < errors[0.5] / 2.5 and errors[0.125] < errors[0.25] / 2.5, errors


@pytest.mark.parametrize("device", DEVICES)
def test_free_wake_with_far_view(device):
    """A free wake (its convection exact) with the wing's view agglomerated: within 1e-3 of the
    exact run's lift swing; and on a GPU the same as on the CPU to round-off."""
    exact, _ = _heave_run(None, n_wake=120, steps=12, free_wake=True)
    far, gamma = _heave_run(0.25, n_wake=120, steps=12, free_wake=True, device=device)
    # measured on the CPU: 2.0e-4
    assert np.abs(far - exact).max() < 1e-3 * np.ptp(exact)
    if device != "cpu":
        _, gamma_cpu = _heave_run(0.25, n_wake=120, steps=12, free_wake=True)
        np.testing.assert_allclose(gamma, gamma_cpu, rtol=0, atol=1e-10 * np.abs(gamma_cpu).max())


def test_coupled_gust_run_with_the_far_wake():
    """The Pazy wing (M = 8, N = 15, 10-chord wake) in a 1-cos gust, strong coupling: with the
    far wake at 0.25 the tip's rise stays within 1e-3 of the exact wake's, and the undisturbed
    run stays at its trimmed equilibrium (the trim and the run see the same far wake)."""
    import stability

    wing = stability.cases.pazy(n_chord=8, n_span=15, wake_length_chords=10.0)
    gust = aerowarp.OneMinusCosineGust(length=0.5, amplitude=0.3, x0=-0.1)
    rise = {}
    for far in (None, 0.25):
        hist = stability.gust_response(wing, 30.0, 1.225, 5.0, gust, duration=0.03, far_wake=far)
        rise[far] = hist.tip_displacement[:, 2] - hist.tip_displacement[0, 2]
    peak = np.abs(rise[None]).max()
    # measured: peak rise 0.609 mm; departure 5.9e-5 of it at 0.25 (5.8e-4 at 0.5); the trimmed
    # static tip (52.32 mm) moves by 2e-5 of itself
    assert peak > 1e-4
    assert np.abs(rise[0.25] - rise[None]).max() < 1e-3 * peak
    still = stability.gust_response(wing, 30.0, 1.225, 5.0, None, duration=0.005,
                                    far_wake=0.25)
    dz = still.tip_displacement[:, 2] - still.tip_displacement[0, 2]
    assert np.abs(dz).max() < 1e-9 * still.tip_displacement[0, 2]


def test_steady_start_with_the_far_wake_raises_when_it_does_not_settle(monkeypatch):
    """The fixed point of the far-wake steady start, held to one iteration, raises
    ConvergenceError (a RuntimeError) with the change of that iteration."""
    lat = aerowarp.Lattice.rectangular(0.55, 0.1, 4, 8, symmetry=True)
    flow = aerowarp.UnsteadyFlow(free_stream=(30.0, 0.0, 2.0), density=1.225, dt=0.1 / 4 / 30,
                                 n_wake=200, far_wake=0.5)
    original = aerowarp.UnsteadyState._steady_far_view
    monkeypatch.setattr(aerowarp.UnsteadyState, "_steady_far_view",
                        lambda self, gamma, lu: original(self, gamma, lu, max_iter=1))
    with pytest.raises(aerowarp.ConvergenceError, match="far wake: no convergence in 1") as err:
        aerowarp.UnsteadyState(lat, flow, initial="steady")
    assert isinstance(err.value, RuntimeError) and len(err.value.history) == 1
    assert err.value.history[0] > 0.0
