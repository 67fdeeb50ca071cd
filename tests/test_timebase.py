"""stability.timebase: continuous equivalents (Tustin, ZOH), resampling, the time-base guard of
the design functions, and the reductions and syntheses that keep the signal names (balred,
minreal, h2syn, hinfsyn), on small canonical systems and on a small Pazy wing model."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from stability.timebase import (NoContinuousEquivalentError, TimeBaseError, balred, check_design_time_base,
                                dlqr, h2syn, hinfsyn, lqr, minreal, resample, to_continuous)

DT = 0.01  # s


def _names(sys):
    return sys.input_labels, sys.output_labels, sys.state_labels


def _assert_same_matrices(a, b, atol):
    for name in "ABCD":
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=atol, err_msg=name)


@pytest.fixture
def random_discrete():
    """Stable discrete system: 6 states, 2 inputs, 3 outputs, spectral radius 0.9, named."""
    rng = np.random.default_rng(20240611)
    A = rng.normal(size=(6, 6))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    return control.ss(A, rng.normal(size=(6, 2)), rng.normal(size=(3, 6)), rng.normal(size=(3, 2)), DT,
                      inputs=["u_a", "u_b"], outputs=["y_p", "y_q", "y_r"],
                      states=[f"x{i}" for i in range(6)], name="plant")


@pytest.fixture
def oscillator():
    """Continuous second-order system: 5 Hz, 5 % damping, unit DC gain (rad/s poles known)."""
    omega, zeta = 2 * np.pi * 5.0, 0.05
    poles = np.array([-zeta * omega + 1j * omega * np.sqrt(1 - zeta**2),
                      -zeta * omega - 1j * omega * np.sqrt(1 - zeta**2)])
    sysc = control.ss([[0.0, 1.0], [-omega**2, -2 * zeta * omega]], [[0.0], [omega**2]], [[1.0, 0.0]], [[0.0]],
                      inputs=["force"], outputs=["position"], states=["q", "q_dot"], name="oscillator")
    return sysc, poles


@pytest.fixture
def random_continuous():
    """Stable continuous system, 5 states, 2 inputs, 2 outputs, frequencies far below pi/DT."""
    rng = np.random.default_rng(7)
    A = rng.normal(size=(5, 5)) - 3.0 * np.eye(5)
    return control.ss(A, rng.normal(size=(5, 2)), rng.normal(size=(2, 5)), rng.normal(size=(2, 2)),
                      inputs=["u0", "u1"], outputs=["y0", "y1"], states=[f"s{i}" for i in range(5)],
                      name="plantc")


# ------------------------------------------------------------------------------ Tustin
def test_tustin_round_trip(random_discrete):
    sysc = to_continuous(random_discrete)
    assert sysc.dt == 0 and sysc.name == "plant"
    assert _names(sysc) == _names(random_discrete)
    back = control.sample_system(sysc, DT, method="bilinear")
    _assert_same_matrices(back, random_discrete, atol=1e-10)
    assert _names(back) == _names(random_discrete)


def test_tustin_state_is_average_of_consecutive_states(random_discrete):
    """The docstring's claim: y[k] = C_c (x[k] + x[k+1])/2 + D_c u[k] exactly."""
    sysc = to_continuous(random_discrete)
    rng = np.random.default_rng(1)
    x, u = rng.normal(size=6), rng.normal(size=2)
    x_next = random_discrete.A @ x + random_discrete.B @ u
    np.testing.assert_allclose(sysc.C @ ((x + x_next) / 2) + sysc.D @ u,
                               random_discrete.C @ x + random_discrete.D @ u, rtol=0, atol=1e-12)


def test_tustin_recovers_poles_and_dc_gain(oscillator):
    sysc, poles = oscillator
    back = to_continuous(control.sample_system(sysc, DT, method="bilinear"))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(back.A)), np.sort_complex(poles),
                               rtol=1e-10)
    np.testing.assert_allclose(control.dcgain(back), 1.0, rtol=1e-13)
    assert _names(back) == _names(sysc)


def test_tustin_delay_goes_to_fast_real_pole():
    """z = 0 (a one-step delay) maps to s = -2/dt: the Pade approximant (1 - s dt/2)/(1 + s dt/2)."""
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT)
    sysc = to_continuous(delay)
    np.testing.assert_allclose(sysc.A, [[-2.0 / DT]], rtol=1e-14)
    s = 1j * 30.0
    np.testing.assert_allclose(sysc(s), (1 - s * DT / 2) / (1 + s * DT / 2), rtol=1e-13)


def test_tustin_refuses_z_minus_one():
    sysd = control.ss(np.diag([0.3, -1.0, -1.0]), np.ones((3, 1)), np.ones((1, 3)), 0.0, DT)
    with pytest.raises(NoContinuousEquivalentError, match=r"2 eigenvalue\(s\) of sys.A at z = -1") as info:
        to_continuous(sysd)
    assert isinstance(info.value, ValueError)
    np.testing.assert_allclose(info.value.eigenvalues, [-1.0, -1.0])


# ------------------------------------------------------------------------------ ZOH
def test_zoh_round_trip(random_continuous):
    sysd = control.sample_system(random_continuous, DT, method="zoh")
    back = to_continuous(sysd, method="zoh")
    assert back.dt == 0 and _names(back) == _names(random_continuous)
    for name in "ABCD":
        np.testing.assert_allclose(getattr(back, name), getattr(random_continuous, name), rtol=1e-9,
                                   atol=1e-9, err_msg=name)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(back.A)),
                               np.sort_complex(np.log(np.linalg.eigvals(sysd.A)) / DT), rtol=1e-10)


@pytest.mark.parametrize("z, what", [(-0.5, r"0\) or on the negative real axis \(1\)"),
                                     (0.0, r"at zero \(1\)")])
def test_zoh_refuses_negative_real_and_zero(z, what):
    sysd = control.ss(np.diag([0.5, z]), np.ones((2, 1)), np.ones((1, 2)), 0.0, DT)
    with pytest.raises(NoContinuousEquivalentError, match=what) as info:
        to_continuous(sysd, method="zoh")
    assert "no real matrix logarithm" in str(info.value) and "method='tustin'" in str(info.value)


# ------------------------------------------------------------------------------ resample
def test_resample_tustin_matches_direct_sampling(oscillator):
    sysc, _ = oscillator
    sysd = control.sample_system(sysc, DT, method="bilinear", name="osc_d")
    slow = resample(sysd, 2 * DT)
    direct = control.sample_system(sysc, 2 * DT, method="bilinear")
    assert slow.dt == pytest.approx(2 * DT) and slow.name == "osc_d"
    assert _names(slow) == _names(sysd)
    _assert_same_matrices(slow, direct, atol=1e-10)


def test_resample_zoh_is_exact(random_continuous):
    sysd = control.sample_system(random_continuous, DT, method="zoh")
    slow = resample(sysd, 3 * DT, method="zoh")
    direct = control.sample_system(random_continuous, 3 * DT, method="zoh")
    _assert_same_matrices(slow, direct, atol=1e-10)
    np.testing.assert_allclose(slow.A, np.linalg.matrix_power(sysd.A, 3), rtol=0, atol=1e-12)


def test_resample_turns_a_delay_into_a_pole():
    """The docstring's map: z0 = 0 at dt goes to z = (1 - r)/(1 + r) at r dt."""
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT)
    np.testing.assert_allclose(resample(delay, 2 * DT).A, [[-1.0 / 3.0]], rtol=1e-13)


# ------------------------------------------------------------------------------ input checks
def test_input_checks(random_discrete, random_continuous):
    with pytest.raises(TypeError, match="sys must be a control.StateSpace"):
        to_continuous(np.eye(2))
    with pytest.raises(ValueError, match="continuous-time already"):
        to_continuous(random_continuous)
    with pytest.raises(ValueError, match="dt = True"):
        to_continuous(control.ss(random_discrete.A, random_discrete.B, random_discrete.C,
                                 random_discrete.D, True))
    with pytest.raises(ValueError, match="method must be"):
        to_continuous(random_discrete, method="foh")
    with pytest.raises(ValueError, match="dt must be a positive"):
        resample(random_discrete, -0.1)
    with pytest.raises(TypeError, match="dt must be a positive number"):
        resample(random_discrete, "0.1")
    with pytest.raises(TypeError, match="unexpected keyword"):
        to_continuous(random_discrete, prewarp=1.0)


# ------------------------------------------------------------------------------ guard
def test_python_control_lqr_passes_discrete_plants_to_dlqr(random_discrete):
    """What python-control 0.10.2 does (the module docstring's claim): control.lqr on a discrete
    StateSpace returns dlqr's gain and z-plane eigenvalues; on the matrices, care's gain."""
    Q, R = np.eye(6), np.eye(2)
    K_lqr, _, E_lqr = control.lqr(random_discrete, Q, R)
    K_dlqr, _, E_dlqr = control.dlqr(random_discrete, Q, R)
    np.testing.assert_array_equal(K_lqr, K_dlqr)
    np.testing.assert_array_equal(E_lqr, E_dlqr)
    assert np.all(np.abs(E_lqr) < 1)
    K_care, _, _ = control.lqr(random_discrete.A, random_discrete.B, Q, R)
    assert not np.allclose(K_care, K_dlqr)


def test_lqr_guard(random_discrete, random_continuous):
    Q, R = np.eye(6), np.eye(2)
    with pytest.raises(TimeBaseError, match=r"control.lqr designs a continuous-time gain; this plant is "
                                            r"discrete \(dt = 0.01 s\): use control.dlqr") as info:
        lqr(random_discrete, Q, R)
    assert isinstance(info.value, TypeError)
    K, S, E = dlqr(random_discrete, Q, R)
    K0, S0, E0 = control.dlqr(random_discrete, Q, R)
    np.testing.assert_array_equal(K, K0)
    np.testing.assert_array_equal(S, S0)
    N = np.full((6, 2), 0.1)
    np.testing.assert_array_equal(dlqr(random_discrete, Q, R, N)[0], control.dlqr(random_discrete, Q, R, N)[0])

    Qc = np.eye(5)
    np.testing.assert_array_equal(lqr(random_continuous, Qc, R)[0], control.lqr(random_continuous, Qc, R)[0])
    with pytest.raises(TimeBaseError, match=r"this plant is continuous \(dt = 0\): use control.lqr"):
        dlqr(random_continuous, Qc, R)
    # the route the message suggests gives a continuous design of the same plant
    assert np.all(lqr(to_continuous(random_discrete), Q, R)[2].real < 0)


def test_check_design_time_base(random_discrete, random_continuous):
    check_design_time_base(random_discrete, "control.dlyap")
    check_design_time_base(random_continuous, "care")
    with pytest.raises(TimeBaseError, match="use control.dare"):
        check_design_time_base(random_discrete, "care")
    with pytest.raises(TimeBaseError, match="to_continuous"):
        check_design_time_base(random_discrete, "balred")
    with pytest.raises(TimeBaseError, match=r"dt = None"):
        check_design_time_base(control.ss(random_discrete.A, random_discrete.B, random_discrete.C,
                                          random_discrete.D, None), "lqr")
    with pytest.raises(ValueError, match="function_name must be one of"):
        check_design_time_base(random_discrete, "place")
    with pytest.raises(TypeError, match="sys must be a python-control system"):
        check_design_time_base(random_discrete.A, "lqr")


# ------------------------------------------------------------------------------ a wing model
@pytest.fixture(scope="module")
def pazy_system():
    import stability

    # n_span = 16: the lattice may not be coarser than the 15-element beam; no ROM error control
    # (rom_tol=None, gust_tol=None): the fixed Krylov and balanced reduction, built in a fraction of
    # a second
    return stability.linear_system(stability.cases.pazy(n_chord=4, n_span=16), velocity=30.0,
                                   alpha_deg=0.0, deformed=False, n_modes=4, rom_tol=None, gust_tol=None)


def test_pazy_to_continuous(pazy_system):
    from stability.flutter import select_structural_modes

    sysd = pazy_system
    dt = sysd.dt
    sysc = to_continuous(sysd)
    assert _names(sysc) == _names(sysd) and sysc.name == sysd.name
    assert "gust_w" in sysc.input_labels and "tip_z" in sysc.output_labels
    dc = control.dcgain(sysd)     # some outputs' DC gains are round-off (1e-13): an atol too
    np.testing.assert_allclose(control.dcgain(sysc), dc, rtol=1e-8, atol=1e-12 * np.abs(dc).max())

    z, left, right = sla.eig(sysd.A, left=True, right=True)
    assert np.min(np.abs(z + 1)) > 0.5     # nothing near z = -1
    s_log = np.log(z) / dt                 # the exact continuous eigenvalues (rad/s)
    # Tustin's image of z = exp(s dt): s_T = (2/dt) (z - 1)/(z + 1) = (2/dt) tanh(s dt / 2)
    s_tustin = (2 / dt) * np.tanh(s_log * dt / 2)
    s_c = np.linalg.eigvals(sysc.A)
    rows, cols = linear_sum_assignment(np.abs(s_tustin[:, None] - s_c[None, :]))
    np.testing.assert_allclose(s_c[cols], s_tustin[rows], rtol=1e-8)

    # the structural modes: s_T = s (1 - (s dt)^2/12 + (s dt)^4/120 - ...), the warping
    structural = np.array([label.startswith("eta") for label in sysd.state_labels])
    modes = select_structural_modes(s_log, right, structural, 4, left=left)
    s = s_log[modes]
    assert np.all(-s.real / np.abs(s) < 0.2)     # lightly damped
    warped = s * (1 - (s * dt) ** 2 / 12)
    assert np.all(np.abs(s_tustin[modes] - warped) <= np.abs(s) * np.abs(s * dt) ** 4 / 100)
    # and the continuous model's own eigenvalues are those: log(z)/dt to within the warping,
    # whose leading term (for s = j omega, a frequency raised by (omega dt)^2/12) is below 2 % here
    nearest = s_c[np.argmin(np.abs(s_c[None, :] - s[:, None]), axis=1)]
    assert np.all(np.abs(nearest - warped) <= np.abs(s) * np.abs(s * dt) ** 4 / 100)
    assert np.all(np.abs(nearest - s) / np.abs(s) < 0.02)


# ------------------------------------------------------------------------------ reductions
def _signal_names(sys):
    return sys.input_labels, sys.output_labels


def _hankel_singular_values(sys):
    """The reference: discrete Gramians by scipy's Stein solver, sqrt of the eigenvalues of
    Wc Wo, largest first."""
    Wc = sla.solve_discrete_lyapunov(sys.A, sys.B @ sys.B.T)
    Wo = sla.solve_discrete_lyapunov(sys.A.T, sys.C.T @ sys.C)
    return np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo))))[::-1], Wc, Wo


def _unit_circle_response(sys, n_points=2001):
    """(n_points, p, m) response at z = exp(j theta), theta in [0, pi] (both ends included)."""
    z = np.exp(1j * np.linspace(0.0, np.pi, n_points))
    return np.moveaxis(np.asarray(sys(z)).reshape(sys.noutputs, sys.ninputs, z.size), -1, 0)


def _largest_gain(G):
    return np.linalg.norm(G, ord=2, axis=(1, 2))


@pytest.fixture
def discrete_8():
    """Stable discrete system, 8 states, 2 inputs, 2 outputs, spectral radius 0.95, named."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(8, 8))
    A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
    return control.ss(A, rng.normal(size=(8, 2)), rng.normal(size=(2, 8)), rng.normal(size=(2, 2)), DT,
                      inputs=["aileron", "gust_w"], outputs=["tip_z", "root_Mx"], name="wing")


@pytest.mark.parametrize("method", ["truncate", "matchdc"])
def test_balred_discrete_by_discrete_gramians(discrete_8, method):
    """The bilinear route keeps the Hankel singular values: the reduced discrete model is
    balanced, its discrete Gramians both diag(sigma_1..sigma_r) of the scipy reference; the error
    on the unit circle is within 2 (sigma_{r+1} + ... + sigma_n); truncation is exact at z = -1,
    matchdc at z = 1; the full order gives the response back."""
    pytest.importorskip("slycot")
    sigma, _, _ = _hankel_singular_values(discrete_8)
    red = balred(discrete_8, 4, method=method)
    assert red.dt == DT and red.nstates == 4 and red.name == "wing"
    assert _signal_names(red) == _signal_names(discrete_8)
    sigma_r, Wc, Wo = _hankel_singular_values(red)
    np.testing.assert_allclose(sigma_r, sigma[:4], rtol=1e-9)
    np.testing.assert_allclose(Wc, np.diag(sigma[:4]), rtol=0, atol=1e-9 * sigma[0])
    np.testing.assert_allclose(Wo, np.diag(sigma[:4]), rtol=0, atol=1e-9 * sigma[0])
    error = _largest_gain(_unit_circle_response(discrete_8) - _unit_circle_response(red)).max()
    assert 0.1 * sigma[4] < error <= 2 * sigma[4:].sum()
    exact_at = -1.0 if method == "truncate" else 1.0
    np.testing.assert_allclose(red(exact_at), discrete_8(exact_at), rtol=0, atol=1e-10 * sigma[0])
    full = balred(discrete_8, 8, method=method)
    np.testing.assert_allclose(_unit_circle_response(full), _unit_circle_response(discrete_8), rtol=0,
                               atol=1e-9 * sigma[0])


def test_balred_discrete_keeps_the_unstable_part(discrete_8):
    """|z| >= 1 (here z = 1.2 and an integrator, z = 1) is kept whole and the stable part
    reduced within its own Hankel bound; an order below the unstable part's is refused."""
    pytest.importorskip("slycot")
    stable = discrete_8
    A = sla.block_diag(stable.A, [[1.2]], [[1.0]])
    B = np.vstack([stable.B, [[1.0, 0.5]], [[0.3, 1.0]]])
    C = np.hstack([stable.C, [[1.0, 0.2], [0.4, 1.0]]])
    sys = control.ss(A, B, C, stable.D, DT, inputs=stable.input_labels, outputs=stable.output_labels,
                     name="unstable")
    red = balred(sys, 6)
    assert red.nstates == 6 and red.dt == DT and _signal_names(red) == _signal_names(sys)
    z = np.linalg.eigvals(red.A)
    for kept in (1.2, 1.0):
        assert np.min(np.abs(z - kept)) < 1e-8
    assert np.sum(np.abs(z) < 1) == 4
    sigma, _, _ = _hankel_singular_values(stable)
    theta = np.linspace(0.05, np.pi, 1000)     # away from the integrator's pole at z = 1
    z_eval = np.exp(1j * theta)
    error = np.max([np.linalg.norm(sys(zk) - red(zk), 2) for zk in z_eval])
    assert error <= 2 * sigma[4:].sum()
    with pytest.raises(ValueError, match=r"orders: 1 is below the order of sys's unstable part, 2 "
                                         r"eigenvalues with \|z\| >= 1"):
        balred(sys, 1)


def test_balred_continuous_matches_python_control(random_continuous):
    pytest.importorskip("slycot")
    ours = balred(random_continuous, [2, 3])
    theirs = [control.balred(random_continuous, order) for order in (2, 3)]
    omega = np.logspace(-1, 2, 50)
    for a, b in zip(ours, theirs):
        assert a.dt == 0 and a.name == "plantc" and _signal_names(a) == _signal_names(random_continuous)
        np.testing.assert_allclose(a(1j * omega), b(1j * omega), rtol=1e-9, atol=1e-12)
    dc = balred(random_continuous, 2, method="matchdc")
    np.testing.assert_allclose(dc.dcgain(), random_continuous.dcgain(), rtol=1e-10)


def test_python_control_drops_names_and_the_time_base(discrete_8):
    """The module docstring's findings on python-control 0.10.2 (cheap ones: hinfsyn of a
    discrete plant is left out, it searches for minutes)."""
    pytest.importorskip("slycot")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        red = control.balred(discrete_8, 4)
    assert red.dt == 0 and red.input_labels == ["u[0]", "u[1]"]
    kept = control.minreal(discrete_8, verbose=False)
    assert kept.dt == DT and kept.output_labels == ["y[0]", "y[1]"]


def test_minreal_removes_an_uncontrollable_state(discrete_8):
    pytest.importorskip("slycot")
    n = discrete_8.nstates
    A = sla.block_diag(discrete_8.A, [[0.5]])
    B = np.vstack([discrete_8.B, np.zeros((1, 2))])
    C = np.hstack([discrete_8.C, np.ones((2, 1))])
    padded = control.ss(A, B, C, discrete_8.D, DT, inputs=discrete_8.input_labels,
                        outputs=discrete_8.output_labels, name="wing")
    red = minreal(padded)
    assert red.nstates == n and red.dt == DT and red.name == "wing"
    assert _signal_names(red) == _signal_names(discrete_8)
    ref = _unit_circle_response(discrete_8, 200)
    np.testing.assert_allclose(_unit_circle_response(red, 200), ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    assert minreal(discrete_8, tol=1e-10).nstates == n


# ------------------------------------------------------------------------------ syntheses
@pytest.fixture
def generalised_plant():
    """Discrete generalised plant, open-loop unstable (|z| = 1.05), 4 states: inputs gust_w
    (disturbance), noise (sensor noise), aileron (control); outputs tip_z, aileron_cost
    (performance), acc_z (measurement). D11 != 0 and D22 != 0 on purpose."""
    rng = np.random.default_rng(11)
    A = rng.normal(size=(4, 4))
    A *= 1.05 / np.max(np.abs(np.linalg.eigvals(A)))
    B1, B2, C1, C2 = (rng.normal(size=shape) for shape in ((4, 1), (4, 1), (1, 4), (1, 4)))
    B = np.hstack([B1, np.zeros((4, 1)), B2])
    C = np.vstack([C1, np.zeros((1, 4)), C2])
    D = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.5, 0.2]])
    return control.ss(A, B, C, D, 0.05, inputs=["gust_w", "noise", "aileron"],
                      outputs=["tip_z", "aileron_cost", "acc_z"], name="P")


def _h2_norm_discrete(sys):
    W = sla.solve_discrete_lyapunov(sys.A, sys.B @ sys.B.T)
    return np.sqrt(np.trace(sys.C @ W @ sys.C.T) + np.trace(sys.D @ sys.D.T))


def _assert_controller_names(K, P, cl=None):
    assert K.input_labels == ["acc_z"] and K.output_labels == ["aileron"] and K.dt == P.dt
    assert K.name == "P_controller"
    if cl is not None:
        assert cl.input_labels == ["gust_w", "noise"] and cl.output_labels == ["tip_z", "aileron_cost"]
        assert cl.name == "P_closed_loop" and cl.dt == P.dt


def test_h2syn_discrete_is_stabilising_and_optimal(generalised_plant, monkeypatch):
    """The discrete H2 design (no slycot needed: hidden here) stabilises the unstable plant, and
    the closed loop's H2 norm (scipy's Stein solver) is stationary: it grows, to second order and
    alike both ways, for a perturbation of every controller matrix."""
    import sys

    monkeypatch.setitem(sys.modules, "slycot", None)
    P = generalised_plant
    K = h2syn(P, 1, 1)
    cl = P.lft(K)
    _assert_controller_names(K, P)
    assert np.max(np.abs(cl.poles())) < 1.0
    cost = _h2_norm_discrete(cl) ** 2
    rng = np.random.default_rng(5)
    for _ in range(3):
        dA, dB, dC, dD = (rng.normal(size=np.shape(m)) for m in (K.A, K.B, K.C, K.D))
        rises = []
        for eps in (1e-3, -1e-3):
            Kp = control.ss(K.A + eps * dA, K.B + eps * dB, K.C + eps * dC, K.D + eps * dD, K.dt)
            rises.append(_h2_norm_discrete(P.lft(Kp)) ** 2 - cost)
        assert min(rises) > 0 and abs(rises[0] - rises[1]) < 0.1 * max(rises)
    assert np.any(K.D != 0)        # the optimum uses the current measurement


def test_h2syn_continuous(generalised_plant):
    pytest.importorskip("slycot")
    sysc = to_continuous(generalised_plant)
    with pytest.raises(ValueError, match="D11 != 0"):
        h2syn(sysc, 1, 1)
    D = np.array(sysc.D)
    D[0, 0] = 0.0
    P = control.ss(sysc.A, sysc.B, sysc.C, D, inputs=sysc.input_labels, outputs=sysc.output_labels, name="P")
    K = h2syn(P, 1, 1)
    assert K.dt == 0 and K.input_labels == ["acc_z"] and K.output_labels == ["aileron"]
    np.testing.assert_allclose(K.A, control.h2syn(P, 1, 1).A, rtol=1e-12, atol=1e-12)
    assert np.max(P.lft(K).poles().real) < 0


def test_hinfsyn_discrete_gamma_is_the_unit_circle_norm(generalised_plant):
    """Designed on the bilinear equivalent: the discrete closed loop is stable and its largest
    gain on the unit circle (grid, then refined) is gamma; SLICOT's discrete-time routine SB10DD,
    an independent check, finds gamma 1 % above admissible and 1 % below not."""
    pytest.importorskip("slycot")
    from scipy.optimize import minimize_scalar
    from slycot import sb10dd
    from slycot.exceptions import SlycotArithmeticError

    P = generalised_plant
    K, cl, gamma, rcond = hinfsyn(P, 1, 1)
    _assert_controller_names(K, P, cl)
    assert np.max(np.abs(cl.poles())) < 1.0 and rcond.shape == (4,)
    np.testing.assert_allclose(cl.A.shape[0], 8)

    def gain(theta):
        return np.linalg.norm(cl(np.exp(1j * theta)), 2)

    theta = np.linspace(0.0, np.pi, 4001)
    k = int(np.argmax([gain(t) for t in theta]))
    peak = -minimize_scalar(lambda t: -gain(t), bounds=(theta[max(k - 1, 0)], theta[min(k + 1, 4000)]),
                            method="bounded", options={"xatol": 1e-10}).fun
    np.testing.assert_allclose(peak, gamma, rtol=1e-5)
    A, B, C, D = (np.array(m) for m in (P.A, P.B, P.C, P.D))
    sb10dd(4, 3, 3, 1, 1, 1.01 * gamma, A, B, C, D)
    with pytest.raises(SlycotArithmeticError, match="not admissible"):
        sb10dd(4, 3, 3, 1, 1, 0.99 * gamma, A, B, C, D)

    # a search from an achievable norm finds the same gamma; from below the optimum, none
    assert hinfsyn(P, 1, 1, gamma_max=1.5 * gamma)[2] == pytest.approx(gamma, rel=1e-6)
    with pytest.raises(ValueError, match=r"no admissible controller for gamma_max = "):
        hinfsyn(P, 1, 1, gamma_max=0.5 * gamma)
    # a looser search: within 1 % of the optimum, and its loop's norm is its gamma
    K1, cl1, gamma1, _ = hinfsyn(P, 1, 1, gamma_tol=1e-2)
    assert gamma <= gamma1 <= 1.011 * gamma and np.max(np.abs(cl1.poles())) < 1.0
    np.testing.assert_allclose(np.max(_largest_gain(_unit_circle_response(cl1, 4001))), gamma1, rtol=1e-3)


def test_reduction_and_synthesis_input_checks(discrete_8, generalised_plant):
    pytest.importorskip("slycot")
    P = generalised_plant
    with pytest.raises(TypeError, match="sys must be a control.StateSpace"):
        balred(control.tf([1], [1, 2]), 1)
    with pytest.raises(TypeError, match="P must be a control.StateSpace"):
        hinfsyn(P.A, 1, 1)
    with pytest.raises(ValueError, match=r"orders must be between 0 and the system's number of states \(8\), "
                                         r"got 9"):
        balred(discrete_8, 9)
    with pytest.raises(ValueError, match="orders must be between 0 .* got -1"):
        balred(discrete_8, [2, -1])
    with pytest.raises(TypeError, match="orders must be an int"):
        balred(discrete_8, 2.0)
    with pytest.raises(ValueError, match="method must be 'truncate' or 'matchdc'"):
        balred(discrete_8, 2, method="hankel")
    with pytest.raises(TimeBaseError, match=r"dt = None"):
        balred(control.ss(discrete_8.A, discrete_8.B, discrete_8.C, discrete_8.D, None), 2)
    with pytest.raises(ValueError, match=r"tol must be a non-negative"):
        minreal(discrete_8, tol=-1.0)
    for synthesis in (h2syn, hinfsyn):
        with pytest.raises(ValueError, match=r"n_measurements must be between 1 and P.noutputs - 1 = 2"):
            synthesis(P, 3, 1)
        with pytest.raises(ValueError, match=r"n_controls must be between 1 and P.ninputs - 1 = 2"):
            synthesis(P, 1, 0)
        with pytest.raises(ValueError, match=r"n_controls = 2 exceeds P's 1 performance outputs"):
            synthesis(P, 2, 2)
        with pytest.raises(ValueError, match=r"n_measurements = 2 exceeds P's 1 disturbance inputs"):
            synthesis(control.ss(P.A, P.B[:, [0, 2]], P.C, P.D[:, [0, 2]], P.dt), 2, 1)
        with pytest.raises(TypeError, match="n_controls must be an int"):
            synthesis(P, 1, 1.0)
    with pytest.raises(ValueError, match="gamma_tol must be"):
        hinfsyn(P, 1, 1, gamma_tol=2.0)
    with pytest.raises(ValueError, match="gamma_max must be a positive"):
        hinfsyn(P, 1, 1, gamma_max=-1.0)
    with pytest.raises(TypeError, match="unexpected keyword"):
        hinfsyn(P, 1, 1, gamma=3.0)


def test_slycot_missing_names_the_extra(discrete_8, generalised_plant, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "slycot", None)
    extra = r"needs slycot .*: pip install aerowarp\[control\]"
    with pytest.raises(ImportError, match="balred " + extra):
        balred(discrete_8, 2)
    with pytest.raises(ImportError, match="minreal " + extra):
        minreal(discrete_8)
    with pytest.raises(ImportError, match="hinfsyn " + extra):
        hinfsyn(generalised_plant, 1, 1)
    sysc = to_continuous(generalised_plant)
    P = control.ss(sysc.A, sysc.B, sysc.C, np.where(np.arange(3)[:, None] + np.arange(3) == 0, 0.0, sysc.D))
    with pytest.raises(ImportError, match="h2syn " + extra):
        h2syn(P, 1, 1)


# ------------------------------------------------------------------------------ a wing with an aileron
@pytest.fixture(scope="module")
def pazy_aileron():
    import stability

    wing = stability.cases.pazy(n_chord=4, n_span=16).replace(
        control_surfaces=(stability.ControlSurface("aileron", (0.25, 0.5), 0.7),))
    model = stability.linear_model(wing, 30.0, alpha_deg=3.0, n_modes=4, rom_tol=None, gust_tol=None)
    return model.statespace(inputs=["aileron", "gust_w"], outputs=["root_Mx", "tip_z"])


def test_pazy_balred_keeps_names(pazy_aileron):
    """The aileron and gust to root bending and tip deflection: balanced truncation to 12 states
    keeps the names, the sample time and the Hankel singular values (scipy reference), and meets
    the error bound on the unit circle; the wake's pure delays (z = 0) and the lightly damped
    modes go through the bilinear map."""
    pytest.importorskip("slycot")
    sys = pazy_aileron
    z = np.linalg.eigvals(sys.A)
    assert np.min(np.abs(z)) < 1e-6 and np.max(np.abs(z)) < 1.0
    sigma, _, _ = _hankel_singular_values(sys)
    red = balred(sys, 12)
    assert red.nstates == 12 and red.dt == sys.dt and red.name == sys.name
    assert red.input_labels == ["aileron", "gust_w"] and red.output_labels == ["root_Mx", "tip_z"]
    np.testing.assert_allclose(_hankel_singular_values(red)[0], sigma[:12], rtol=1e-5, atol=1e-9 * sigma[0])
    G, Gr = _unit_circle_response(sys, 1001), _unit_circle_response(red, 1001)
    scale = np.array([1.0 / np.abs(G[:, i]).max() for i in range(2)])   # the bound is for the
    assert _largest_gain(G - Gr).max() <= 2 * sigma[12:].sum()            # unscaled system
    assert np.max(np.abs(G - Gr)[:, 1, :] * scale[1]) < 0.05              # tip: a useful model
