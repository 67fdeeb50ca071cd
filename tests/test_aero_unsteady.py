"""Unsteady vortex lattice against classical 2-D theory, and its own consistency.

The 2-D cases use a wing of aspect ratio 1000 (semi-span 500 chords with the symmetry
plane) and 4 wide spanwise panels: its steady lift slope is 2 pi within 0.2 %.  Lift is
per unit span; s = 2 U t / c is the distance travelled in semichords.  The references are
the exact Wagner and Kuessner functions, computed from the exact Theodorsen and Sears
functions (tests/_aero_helpers.py), and Theodorsen's harmonic lift.
"""

import numpy as np
import pytest
import warp as wp

import aerowarp
from _aero_helpers import (DEVICES, harmonic_amplitude, kussner_exact, sears, theodorsen,
                           wagner_exact)

CHORD, SPEED, SEMI_SPAN = 1.0, 1.0, 500.0


def _strip_wing(n_chord):
    return aerowarp.Lattice.rectangular(semi_span=SEMI_SPAN, chord=CHORD, n_chord=n_chord,
                                        n_span=4, symmetry=True)


def _indicial_run(n_chord, n_wake, s_end, alpha_deg=0.0, gust=None):
    """Lift per unit span over 2 pi (alpha or w/U) after an impulsive start or a gust front."""
    lat = _strip_wing(n_chord)
    dt = CHORD / (n_chord * SPEED)
    flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(SPEED, alpha_deg), density=1.0,
                                 dt=dt, n_wake=n_wake, gust=gust)
    state = aerowarp.UnsteadyState(lat, flow)
    s, lift = [], []
    for _ in range(int(round(s_end * n_chord / 2))):
        loads = aerowarp.step(state)
        s.append(2 * SPEED * loads.time / CHORD)
        lift.append(loads.lift / SEMI_SPAN)
    return np.array(s), np.array(lift)


def _samples(s, values, at):
    idx = [int(np.argmin(np.abs(s - x))) for x in at]
    assert np.allclose(s[idx], at)
    return values[idx]


S_CHECK = np.arange(2.0, 20.01, 2.0)   # from one chord of travel on


def test_wagner_step_in_angle_of_attack():
    """M = 16, dt = c / 16 U, wake 25 chords: error after one chord of travel at most
    1.6 % (at s = 2; 0.7 % at s = 4, under 0.3 % from s = 8).  Against Jones's
    approximation 1 - 0.165 e^(-0.0455 s) - 0.335 e^(-0.3 s) the largest error is 1.2 %."""
    alpha = np.radians(1.0)
    s, lift = _indicial_run(16, 400, 20.0, alpha_deg=1.0)
    ratio = _samples(s, lift, S_CHECK) / (0.5 * SPEED ** 2 * CHORD * 2 * np.pi * alpha)
    np.testing.assert_allclose(ratio, wagner_exact(S_CHECK), rtol=0.03)


def test_kussner_sharp_edged_gust():
    """Front at the leading edge at t = 0.  The error is largest at one chord of travel
    (the front just past the trailing edge): 4.3, 3.04, 1.94 % with M = 8, 16, 32, and
    under 0.6 % from two chords on; M = 32 (dt = c / 32 U) meets 3 % everywhere.
    Jones's 1 - 0.5 e^(-0.13 s) - 0.5 e^(-s) is itself 3.4 % off the exact function at
    s = 20 (0.963 against 0.931), so the exact function is the reference here."""
    w0 = 0.01
    gust = aerowarp.SharpEdgedGust(amplitude=w0)
    s, lift = _indicial_run(32, 320, 20.0, gust=gust)
    ratio = _samples(s, lift, S_CHECK) / (0.5 * SPEED ** 2 * CHORD * 2 * np.pi * w0 / SPEED)
    np.testing.assert_allclose(ratio, kussner_exact(S_CHECK), rtol=0.03)


def test_wagner_converges_with_time_step():
    """Error at s = 2, 4, 6 with dt = c / (M U) for M = 4, 8, 16 (panels refined with dt):
    it falls by about 2 per halving (first order: the shed row is U dt long)."""
    at = np.array([2.0, 4.0, 6.0])
    exact = wagner_exact(at)
    errors = []
    for m in (4, 8, 16):
        s, lift = _indicial_run(m, 8 * m, 6.0, alpha_deg=1.0)
        ratio = _samples(s, lift, at) / (0.5 * CHORD * 2 * np.pi * np.radians(1.0))
        errors.append(np.abs(ratio - exact).max())
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 0.7), (errors, orders)


def test_wagner_converges_with_wake_length():
    """Lift at s = 20 with wakes of 2.5, 5, 10, 20 chords: the change halves (or better)
    with each doubling once the wake is longer than the distance travelled."""
    lifts = []
    for n_wake in (20, 40, 80, 160):
        s, lift = _indicial_run(8, n_wake, 20.0, alpha_deg=1.0)
        lifts.append(lift[-1])
    changes = np.abs(np.diff(lifts))
    assert changes[1] < 0.5 * changes[0]
    assert changes[2] < 1e-9 * abs(lifts[-1])   # a 10-chord wake already holds every shed row


def _harmonic_run(n_chord, k, motion, periods, wake_chords, amplitude):
    """Lift per unit span of the strip wing in harmonic plunge or pitch (about c / 4)."""
    lat = _strip_wing(n_chord)
    dt = CHORD / (n_chord * SPEED)
    omega = 2 * SPEED * k / CHORD
    flow = aerowarp.UnsteadyFlow(free_stream=(SPEED, 0.0, 0.0), density=1.0, dt=dt,
                                 n_wake=int(round(wake_chords * n_chord)))
    state = aerowarp.UnsteadyState(lat, flow)
    x0 = lat.surfaces[0]
    arm = x0[..., 0] - 0.25 * CHORD
    t_all, lift = [], []
    for n in range(int(round(periods * 2 * np.pi / omega / dt))):
        t = (n + 1) * dt
        x, v = x0.copy(), np.zeros_like(x0)
        q, dq = amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t)
        if motion == "plunge":           # z = h0 sin(omega t), up
            x[..., 2] += q
            v[..., 2] = dq
        else:                            # nose-up rotation about +y through c / 4
            x[..., 0] = 0.25 * CHORD + arm * np.cos(q)
            x[..., 2] = -arm * np.sin(q)
            v[..., 0] = -arm * np.sin(q) * dq
            v[..., 2] = -arm * np.cos(q) * dq
        loads = aerowarp.step(state, x, v)
        t_all.append(t)
        lift.append(loads.lift / SEMI_SPAN)
    t_all, lift = np.array(t_all), np.array(lift)
    last = t_all > t_all[-1] - 2 * np.pi / omega
    return harmonic_amplitude(t_all[last], lift[last], omega)


def _theodorsen_lift(k, motion, amplitude):
    """Theodorsen's lift per unit span (h up, alpha nose up, a = -1/2), complex amplitude."""
    b, rho, u = CHORD / 2, 1.0, SPEED
    omega = 2 * u * k / CHORD
    c = theodorsen(k)
    q = -1j * amplitude                  # amplitude sin(omega t) = Re(-i amplitude e^{i omega t})
    if motion == "plunge":
        return np.pi * rho * b ** 2 * omega ** 2 * q - 2 * np.pi * rho * u * b * c * 1j * omega * q
    a = -0.5
    return (np.pi * rho * b ** 2 * (1j * omega * u + b * a * omega ** 2) * q
            + 2 * np.pi * rho * u * b * c * (u + b * (0.5 - a) * 1j * omega) * q)


# k = 0.1: M = 8, 2 periods, wake 20 chords (errors 1.6 %, 1.6 %)
# k = 0.5: M = 16, 3 periods, wake 10 chords (errors 2.9 %, 2.7 %); M = 8 gives 5 %
@pytest.mark.parametrize("motion,k,n_chord,periods,wake_chords,amplitude", [
    ("plunge", 0.1, 8, 2, 20, 0.01), ("pitch", 0.1, 8, 2, 20, np.radians(0.5)),
    ("plunge", 0.5, 16, 3, 10, 0.01), ("pitch", 0.5, 16, 3, 10, np.radians(0.5)),
])
def test_theodorsen_harmonic_lift(motion, k, n_chord, periods, wake_chords, amplitude):
    # Theodorsen, exact: C(0.1) = 0.8319 - 0.1723i, C(0.5) = 0.5979 - 0.1507i
    assert theodorsen(0.1) == pytest.approx(0.8319 - 0.1723j, abs=1e-4)
    assert theodorsen(0.5) == pytest.approx(0.5979 - 0.1507j, abs=1e-4)
    got = _harmonic_run(n_chord, k, motion, periods, wake_chords, amplitude)
    ref = _theodorsen_lift(k, motion, amplitude)
    # 3 % of the complex amplitude bounds the magnitude error by 3 % and the phase by 1.7 deg
    assert abs(got - ref) < 0.03 * abs(ref), (abs(got) / abs(ref), np.angle(got / ref, deg=True))


# k = 0.1: M = 8 (error 1.6 %); k = 0.5: M = 24 (2.1 %; M = 8, 16, 32 give 5.8, 3.1, 1.7 %)
@pytest.mark.parametrize("k,n_chord,periods,wake_chords", [(0.1, 8, 2, 20), (0.5, 24, 3, 10)])
def test_sears_harmonic_gust(k, n_chord, periods, wake_chords):
    """Lift per unit span in a sinusoidal vertical gust against Sears' function.

    Sears, referred to the gust at mid-chord: L = 2 pi rho U b w_mid S(k); the gust's
    front position x0 = 0 puts w_mid = -i w0 e^{-i k} for w = w0 sin(2 pi s / wavelength).
    """
    w0, b = 0.01, CHORD / 2
    wavelength = np.pi * CHORD / k
    omega = 2 * np.pi * SPEED / wavelength
    dt = CHORD / (n_chord * SPEED)
    flow = aerowarp.UnsteadyFlow(free_stream=(SPEED, 0.0, 0.0), density=1.0, dt=dt,
                                 n_wake=int(round(wake_chords * n_chord)),
                                 gust=aerowarp.HarmonicGust(amplitude=w0, wavelength=wavelength))
    state = aerowarp.UnsteadyState(_strip_wing(n_chord), flow)
    t, lift = [], []
    for _ in range(int(round(periods * 2 * np.pi / omega / dt))):
        loads = aerowarp.step(state)
        t.append(loads.time)
        lift.append(loads.lift / SEMI_SPAN)
    t, lift = np.array(t), np.array(lift)
    last = t > t[-1] - 2 * np.pi / omega
    got = harmonic_amplitude(t[last], lift[last], omega)
    ref = 2 * np.pi * 1.0 * SPEED * b * (-1j * w0 * np.exp(-1j * k)) * sears(k)
    assert abs(got - ref) < 0.03 * abs(ref), (abs(got) / abs(ref), np.angle(got / ref, deg=True))


@pytest.mark.parametrize("device", DEVICES)
def test_steady_start_stays_steady_and_matches_solve_steady(device):
    lat = aerowarp.Lattice.rectangular(semi_span=4.0, chord=1.0, n_chord=4, n_span=8)
    flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(10.0, 3.0), density=1.2,
                                 dt=0.025, n_wake=400)            # wake 100 chords
    state = aerowarp.UnsteadyState(lat, flow, device=device, initial="steady")
    gamma0 = state.gamma
    for _ in range(3):
        loads = aerowarp.step(state)
    np.testing.assert_allclose(loads.gamma, gamma0, rtol=1e-12, atol=1e-14)
    total = sum(f.reshape(-1, 3).sum(axis=0) for f in loads.vertex_forces)
    np.testing.assert_allclose(total, loads.force, rtol=1e-13)
    steady = aerowarp.solve_steady(lat, 10.0, 3.0, 1.2, device=device)
    # the wake is 100 chords long instead of a horseshoe: a 1e-3 difference at AR 8
    assert loads.lift == pytest.approx(steady.lift, rel=1e-3)


def test_symmetry_plane_equals_full_span_unsteady():
    """Heaving half wing with images against the meshed full span, 1e-10."""
    half = aerowarp.Lattice.rectangular(semi_span=2.0, chord=1.0, n_chord=3, n_span=4)
    grid = half.surfaces[0]
    full_grid = np.concatenate([grid[:, :0:-1] * np.array([1.0, -1.0, 1.0]), grid], axis=1)
    runs = []
    for lat in (half, aerowarp.Lattice.from_grid(full_grid)):
        flow = aerowarp.UnsteadyFlow(free_stream=(10.0, 0.0, 0.5), density=1.0, dt=0.02,
                                     n_wake=12, free_wake=True)
        state = aerowarp.UnsteadyState(lat, flow)
        x0 = lat.surfaces[0]
        for n in range(6):
            t = (n + 1) * flow.dt
            x = x0 + np.array([0.0, 0.0, 0.05 * np.sin(20 * t)])
            v = np.zeros_like(x0) + np.array([0.0, 0.0, np.cos(20 * t)])
            loads = aerowarp.step(state, x, v)
        runs.append(loads.gamma.reshape(3, -1))
    np.testing.assert_allclose(runs[0], runs[1][:, 4:], rtol=0, atol=1e-10 * np.abs(runs[0]).max())


def test_free_wake_rolls_up_and_keeps_lift():
    lat = aerowarp.Lattice.rectangular(semi_span=2.0, chord=1.0, n_chord=4, n_span=8)
    results = {}
    for free in (False, True):
        flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(1.0, 5.0), density=1.0,
                                     dt=0.25, n_wake=40, free_wake=free)
        state = aerowarp.UnsteadyState(lat, flow)
        for _ in range(40):
            loads = aerowarp.step(state)
        results[free] = (loads.lift, state.wake())
    (lift_p, wake_p), (lift_f, wake_f) = results[False], results[True]
    assert np.all(np.isfinite(wake_f.vertices[0]))
    # half-way down the wake (away from the starting vortex, around which the last rows
    # spin) the sheet's edge has rolled inboard and the sheet has moved down: downwash
    mid_p, mid_f = wake_p.vertices[0][20], wake_f.vertices[0][20]
    assert mid_f[-1, 1] < mid_p[-1, 1] - 0.02
    assert mid_f[:, 2].mean() < mid_p[:, 2].mean() - 0.05
    # the lift changes by a few percent only (the rolled-up wake is further away)
    assert lift_f == pytest.approx(lift_p, rel=0.05)


def test_flow_settings_are_validated():
    with pytest.raises(ValueError, match="free_stream must be a non-zero"):
        aerowarp.UnsteadyFlow(free_stream=(0.0, 0.0, 0.0), density=1.0, dt=0.1, n_wake=4)
    with pytest.raises(ValueError, match="n_wake must be a positive integer, got 0"):
        aerowarp.UnsteadyFlow(free_stream=(1.0, 0.0, 0.0), density=1.0, dt=0.1, n_wake=0)
    with pytest.raises(ValueError, match="dt must be positive"):
        aerowarp.UnsteadyFlow(free_stream=(1.0, 0.0, 0.0), density=1.0, dt=-0.1, n_wake=4)
    flow = aerowarp.UnsteadyFlow(free_stream=(1.0, 0.0, 0.0), density=1.0, dt=0.1, n_wake=4)
    lat = aerowarp.Lattice.rectangular(1.0, 1.0, 2, 2)
    state = aerowarp.UnsteadyState(lat, flow)
    with pytest.raises(ValueError, match=r"vertices 0: expected shape \(3, 3, 3\), got \(3, 4, 3\)"):
        aerowarp.step(state, np.zeros((3, 4, 3)))
    with pytest.raises(ValueError, match="initial must be 'rest' or 'steady'"):
        aerowarp.UnsteadyState(lat, flow, initial="warm")


# ------------------------------------------------------------------ snapshots, the device path
def _moving_run(state, n, start=0):
    """Steps ``start + 1 .. start + n`` of a heave growing along the span (0.02 m at the root,
    0.06 m at the 2 m tip, 15 rad/s) of the lattice of :func:`_heaving_state`."""
    base = _heaving_state.grid
    shape = np.array([0.0, 0.0, 1.0]) * (1 + base[..., 1:2])
    out = []
    for s in range(start, start + n):
        t = (s + 1) * state.flow.dt
        out.append(aerowarp.step(state, base + 0.02 * np.sin(15 * t) * shape,
                                 0.3 * np.cos(15 * t) * shape))
    return out


def _heaving_state(device="cpu", free_wake=True, gust=None):
    lat = aerowarp.Lattice.rectangular(semi_span=2.0, chord=1.0, n_chord=3, n_span=5,
                                       symmetry=True)
    _heaving_state.grid = lat.surfaces[0]
    flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(10.0, 4.0), density=1.2,
                                 dt=0.1 / 3, n_wake=15, free_wake=free_wake, gust=gust)
    return aerowarp.UnsteadyState(lat, flow, device=device, initial="steady")


@pytest.mark.parametrize("on_device", [False, True])
def test_snapshot_restore_repeats_the_steps_bit_for_bit(on_device):
    """Free wake with a gust: 4 steps, a snapshot, 4 more; restored from the snapshot (into a
    fresh state for a host snapshot), the last 4 steps repeat exactly."""
    gust = aerowarp.OneMinusCosineGust(length=2.0, amplitude=0.5, x0=-0.5)
    state = _heaving_state(gust=gust)
    _moving_run(state, 4)
    snap = state.snapshot(on_device=on_device)
    assert snap.on_device == on_device and snap.n_steps == 4 and not snap.convected
    straight = _moving_run(state, 4, start=4)
    other = state if on_device else _heaving_state(gust=gust)
    other.restore(snap)
    assert other.time == snap.time and other.n_steps == 4
    resumed = _moving_run(other, 4, start=4)
    for a, b in zip(straight, resumed):
        np.testing.assert_array_equal(a.gamma, b.gamma)
        np.testing.assert_array_equal(a.vertex_forces[0], b.vertex_forces[0])
    np.testing.assert_array_equal(state.wake().vertices[0], other.wake().vertices[0])


def test_factors_are_reused_for_steps_and_restored_with_a_snapshot():
    """The LU factors of the influence matrix serve ``_REFACTOR_EVERY`` steps (GMRES from them in
    between), the snapshot carries their geometry and age, and a fresh state restored from it
    repeats the steps bit for bit across the next refactorisation; the circulation stays within
    1e-12 of a run that factors every step."""
    from aerowarp import unsteady

    every = unsteady._REFACTOR_EVERY
    state = _heaving_state()
    _moving_run(state, 5)
    snap = state.snapshot()
    assert snap.lu_vertices is not None and snap.lu_age == 4
    straight = _moving_run(state, every + 4, start=5)
    assert state._pass_cache.factorisations == 2        # steps 1 and every + 2
    other = _heaving_state()
    other.restore(snap)
    resumed = _moving_run(other, every + 4, start=5)
    for a, b in zip(straight, resumed):
        np.testing.assert_array_equal(a.gamma, b.gamma)
    old, unsteady._REFACTOR_EVERY = unsteady._REFACTOR_EVERY, 0
    try:
        fresh = _heaving_state()
        factored = _moving_run(fresh, every + 9)[5:]
    finally:
        unsteady._REFACTOR_EVERY = old
    assert fresh._pass_cache.factorisations == every + 9
    for a, b in zip(straight, factored):
        np.testing.assert_allclose(a.gamma, b.gamma, rtol=0, atol=1e-12 * np.abs(b.gamma).max())


def test_convect_then_solve_is_a_step_and_a_rewind_point():
    """``step`` = ``convect`` + ``solve``; a device snapshot taken after ``convect`` lets one step
    be solved again on another shape (the strong coupling's passes) with the same wake."""
    a, b = _heaving_state(), _heaving_state()
    _moving_run(a, 2)
    _moving_run(b, 2)
    x = _heaving_state.grid + np.array([0.0, 0.0, 0.01])
    ref = aerowarp.step(a, x)
    b.convect()
    assert b.convected
    with pytest.raises(RuntimeError, match="already convected"):
        b.convect()
    point = b.snapshot(on_device=True)
    assert point.convected
    b.solve(x + 0.05)                     # a trial shape
    factorisations = b._pass_cache.factorisations
    b.restore(point)
    again = b.solve(x)
    # the second solve of a step runs GMRES from the first one's LU factors (relative residual
    # 1e-13) where the straight step factors: the same circulation to 1e-12 of its size
    np.testing.assert_allclose(again.gamma, ref.gamma, rtol=0, atol=1e-12 * np.abs(ref.gamma).max())
    assert b._pass_cache.factorisations == factorisations and b._pass_cache.iterations >= 1
    np.testing.assert_array_equal(b.wake().vertices[0], a.wake().vertices[0])
    with pytest.raises(RuntimeError, match="convect"):
        b.solve(x)
    with pytest.raises(ValueError, match="snapshot wake 0"):
        _heaving_state().restore(aerowarp.unsteady.UnsteadySnapshot(
            point.time, 2, point.lattice, point.gamma_history, (np.zeros((4, 6, 3)),),
            (np.zeros((3, 5)),)))


def test_chunked_grid_velocity_matches_the_grid_walk():
    """The GPU path's chunked grid walk (run here on the CPU, with row chunks forced down to the
    fewest rows) against the whole-grid walk: the same sums in another order, 1e-14.  (The CPU's
    own path is the lane kernel, another formula: tests/test_aero_kernels.py checks it.)"""
    from aerowarp import _device, unsteady

    state = _heaving_state()
    _moving_run(state, 6)
    rng = np.random.default_rng(1)
    pts = np.concatenate([state.lattice.collocation, rng.normal(size=(40, 3)),
                          state.wake().vertices[0].reshape(-1, 3)])
    points = wp.array(pts, dtype=wp.vec3d, device="cpu")
    sets = [state._bound, state._wake_set]
    ref = wp.zeros(len(pts), dtype=wp.vec3d, device="cpu")
    lat = state.lattice
    for s in sets:
        for k, rings in enumerate(s.grids):
            _device.add_grid_velocity(ref, points, rings, s.gamma[int(s.offsets[k]):int(s.offsets[k + 1])],
                                      lat.symmetry, lat.core_radius, "cpu")
    for threads in (unsteady._GPU_THREADS, 10):
        got = wp.zeros(len(pts), dtype=wp.vec3d, device="cpu")
        old, unsteady._GPU_THREADS = unsteady._GPU_THREADS, threads
        try:
            unsteady._add_grid_velocity_chunked(got, points, sets, state.lattice, "cpu", {})
        finally:
            unsteady._GPU_THREADS = old
        scale = np.abs(ref.numpy()).max()
        np.testing.assert_allclose(got.numpy(), ref.numpy(), rtol=0, atol=1e-14 * scale)


@pytest.mark.gpu
@pytest.mark.parametrize("free_wake", [False, True])
def test_gpu_step_matches_the_cpu(free_wake):
    """The device path (chunked sums, GPU reciprocals) against the CPU over 8 heaving steps with
    a gust: circulation and forces within 1e-10 of their size (round-off of the 1e-16 kind,
    grown by the free wake's feedback)."""
    gust = aerowarp.OneMinusCosineGust(length=2.0, amplitude=0.5, x0=-0.5)
    runs = []
    for device in ("cpu", "cuda:0"):
        state = _heaving_state(device, free_wake=free_wake, gust=gust)
        runs.append((_moving_run(state, 8), state.wake().vertices[0]))
    (cpu, wake_c), (gpu, wake_g) = runs
    for a, b in zip(cpu, gpu):
        np.testing.assert_allclose(b.gamma, a.gamma, rtol=0, atol=1e-10 * np.abs(a.gamma).max())
        np.testing.assert_allclose(b.force, a.force, rtol=0, atol=1e-10 * np.abs(a.force).max())
    np.testing.assert_allclose(wake_g, wake_c, rtol=0, atol=1e-10)
