"""The linear system's convected gust input: the delay structure, the delay line's algebra, and
the linear response against the nonlinear time domain for a gust convected across the chord."""

import numpy as np
import pytest

import aerowarp
import stability
import structures as st
from aerowarp.linear import LinearUVLM
from stability.reduction import ConvectedGustSystem, convected_gust_maps


def test_delays_count_panels_travelled():
    """Flat 4 x 2 lattice, chord 1, leading edge on x = 0: with one chordwise panel per step the
    vertex row i sees the leading edge's gust exactly i steps later; with 0.8 panel per step
    (fractional delays i / 0.8) the weights interpolate linearly between the two samples."""
    lat = aerowarp.Lattice.rectangular(semi_span=1.0, chord=1.0, n_chord=4, n_span=2, symmetry=True)
    maps = convected_gust_maps(lat, 0.25)
    assert maps.shape == (3 * 15, 5)                  # delays 0 .. 4 steps
    w = maps.reshape(5, 3, 3, 5)                      # (chordwise i, spanwise j, xyz, delay)
    assert np.all(w[:, :, :2] == 0.0)                 # vertical gust only
    for i in range(5):
        np.testing.assert_array_equal(w[i, :, 2], np.eye(5)[[i] * 3])
    w = convected_gust_maps(lat, 0.2).reshape(5, 3, 3, -1)[:, 0, 2]
    for i, d in enumerate(np.arange(5) * 1.25):       # x = 0.25 i, 0.2 m per step
        n = int(np.floor(d))
        expected = np.zeros(w.shape[1])
        expected[n] += 1 - (d - n)
        if d > n:
            expected[n + 1] += d - n
        np.testing.assert_allclose(w[i], expected, rtol=0, atol=1e-15)
    # the reference must not lie more than a step downstream of the lattice
    with pytest.raises(ValueError, match="downstream"):
        convected_gust_maps(lat, 0.25, reference=[0.5, 0.0, 0.0])


def test_delay_line_is_a_pure_delay_of_the_inner_inputs():
    """The convected-gust system's transfer function is sum_j z^-j H_j(z), H_j the linear UVLM's
    response to the gust delayed by j steps (its j-th gust column), to round-off; its
    solve_shifted inverts (z I - A)."""
    lat = aerowarp.Lattice.rectangular(semi_span=0.5, chord=0.2, n_chord=4, n_span=3, symmetry=True)
    lin = LinearUVLM(lat, np.array([10.0, 0.0, 0.0]), 1.225, 12)
    maps = convected_gust_maps(lat, 10.0 * lin.dt)
    assert maps.shape[1] == 5
    n3 = 3 * lin.n_vertices
    heave = np.zeros((n3, 1))
    heave[2::3] = 1.0
    totals = np.zeros((2, n3))                        # total vertical and streamwise force
    totals[0, 2::3] = totals[1, 0::3] = 1.0
    inner = lin.project((heave, None, maps), totals)
    system = ConvectedGustSystem(inner, 1)
    assert system.B.shape == (inner.n_states + 4, 2) and system.n_states == inner.n_states + 4
    for z in (1.0, np.exp(0.3j), 0.9 * np.exp(1.1j)):
        h_inner = inner.frequency_response(z)
        h = system.frequency_response(z)
        np.testing.assert_allclose(h[:, 0], h_inner[:, 0], rtol=1e-12)
        expected = sum(z ** -j * h_inner[:, 1 + j] for j in range(maps.shape[1]))
        np.testing.assert_allclose(h[:, 1], expected, rtol=1e-11)
        rhs = np.random.default_rng(0).normal(size=(system.n_states, 3))
        x = system.solve_shifted(z, rhs)
        np.testing.assert_allclose(z * x - system.A @ x, rhs, rtol=0, atol=1e-11 * np.abs(rhs).max())


@pytest.fixture(scope="module")
def pazy_small():
    return stability.cases.pazy(n_chord=8, n_span=15, wake_length_chords=4.0)


@pytest.mark.slow
def test_short_gust_matches_the_nonlinear_response(pazy_small):
    """Pazy wing, 30 m/s, 0 deg, M = 8, N = 15, a 4-chord wake; a 1-cos gust one chord long
    (3.3 ms to pass a point, as long as it takes to cross the chord) of 0.1 % of U, its front
    at the root's leading edge at t = 0; trapezoidal beam (rho_inf = 1, the linear model's
    rule); 0.2 s (one period of the first mode, 4.7 Hz). The nonlinear tip response against
    ``control.forced_response`` of ``linear_system`` driven by the gust at the root's leading
    edge (``gust_w``), at the same dt and wake.

    Peak within 2 % in value and in time (as a share of the first period), as issue 6 asks:
    measured 0.02 % and the same step. The whole history within 0.5 % of the peak (measured
    0.04 %; the nonlinear terms are of the order of the gust's 0.1 % of U). The uniform gust
    input of the same signal (every vertex at once: ``convected_gust=False``) misses the history
    by 11 % of the peak (the chord's convection delay is what it leaves out), which the
    assertion that it is off by more than 5 % keeps in view."""
    import control

    speed = 30.0
    model = stability.linear_model(pazy_small, speed, 1.225, 0.0)
    x_ref = model.gust_reference
    np.testing.assert_allclose(x_ref, [-pazy_small.elastic_axis * 0.1, 0.0, 0.0], atol=1e-12)
    gust = aerowarp.OneMinusCosineGust(length=0.1, amplitude=1e-3 * speed, x0=x_ref[0])
    hist = stability.gust_response(pazy_small, speed, 1.225, 0.0, gust, duration=0.2, rho_inf=1.0, tol=1e-8)
    t = hist.time
    zn = hist.tip_displacement[:, 2] - hist.tip_displacement[0, 2]
    u = np.array([gust.velocity(x_ref[None], x, speed)[0, 2] for x in t])
    period = 1 / st.modes(pazy_small.beam, None, 1).frequencies_hz[0]

    def tip(system):
        sys_ = system.statespace()
        assert sys_.dt == pytest.approx(hist.dt, rel=1e-9)
        return control.forced_response(sys_, T=t, U=u).outputs[sys_.output_labels.index("tip_z")]

    zl = tip(model.system)
    assert zn.max() == pytest.approx(zl.max(), rel=0.02)
    assert abs(t[np.argmax(zn)] - t[np.argmax(zl)]) <= 0.02 * period
    assert np.abs(zl - zn).max() < 0.005 * zn.max()

    # root loads, elastic and inertia parts on both sides: the peak shear within 2 % at the
    # same step (measured 1.4 %), the root bending moment's peak within 1 % (measured 0.3 %).
    # While the 3.3 ms gust acts, modes above the 16 of the linear model carry part of the root
    # shear (26 % of the peak at 2 ms); from 10 ms on the histories agree to 1.8 % of the peak.
    sys_ = model.system.statespace()
    out = control.forced_response(sys_, T=t, U=u).outputs
    fz_l = out[sys_.output_labels.index("root_Fz")]
    fz_n = hist.root_force[:, 2] - hist.root_force[0, 2]
    mx_l = out[sys_.output_labels.index("root_Mx")]
    mx_n = hist.root_moment[:, 0] - hist.root_moment[0, 0]
    peak = np.argmax(np.abs(fz_n))
    assert fz_l[np.argmax(np.abs(fz_l))] == pytest.approx(fz_n[peak], rel=0.02)
    assert np.argmax(np.abs(fz_l)) == peak
    assert mx_l[np.argmax(np.abs(mx_l))] == pytest.approx(mx_n[np.argmax(np.abs(mx_n))], rel=0.01)
    late = t >= 0.01
    assert np.abs(fz_l - fz_n)[late].max() < 0.03 * np.abs(fz_n[peak])
    uniform = stability.linear_model(pazy_small, speed, 1.225, 0.0, convected_gust=False)
    assert np.abs(tip(uniform.system) - zn).max() > 0.05 * zn.max()
