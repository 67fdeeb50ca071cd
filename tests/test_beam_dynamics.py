"""The generalised-alpha integrator on free vibrations of the Pazy beam."""

import numpy as np
import pytest

import structures as st


@pytest.fixture(scope="module")
def pazy():
    beam = st.pazy_beam(skin=True)
    f1 = st.modes(beam, None, 1).frequencies_hz[0]
    return beam, f1


def _release(beam, force, rho, dt, n_steps, q0=None):
    start = st.solve_static(beam, tip_force=[0.0, 0.0, force]).q if q0 is None else q0
    integ = st.GeneralizedAlpha(beam, dt=dt, rho_inf=rho)
    s = integ.initial(st.BeamState(beam, start))
    e0 = sum(st.mechanical_energy(s))
    tip, energy = [], []
    for _ in range(n_steps):
        s = integ.step(s, None)
        tip.append(s.tip_displacement[2])
        energy.append(sum(st.mechanical_energy(s)))
    return np.array(tip), np.array(energy) / e0, s


def test_small_free_vibration_period_and_energy(pazy):
    beam, f1 = pazy
    period = 1.0 / f1
    shape = st.modes(beam, None, 1).shapes_nodes[0].ravel()
    q0 = 1e-4 * shape / np.abs(shape[2::6]).max()  # first mode, 0.1 mm at the tip: linear range
    tip, energy, _ = _release(beam, 0.0, 1.0, period / 40, 120, q0=q0)
    t = np.arange(1, tip.size + 1) * period / 40
    idx = np.flatnonzero(np.diff(np.sign(tip)) != 0)
    # crossing times by linear interpolation between the steps that bracket them
    cross = t[idx] + (t[idx + 1] - t[idx]) * tip[idx] / (tip[idx] - tip[idx + 1])
    measured = 2 * np.mean(np.diff(cross))
    # trapezoidal rule at 40 steps per period: the period lengthens by (pi/40)^2/3 = 2e-3
    assert measured == pytest.approx(period * (1 + (np.pi / 40) ** 2 / 3), rel=5e-4)


def test_energy_is_conserved_without_numerical_damping(pazy):
    """rho_inf = 1 (trapezoidal rule) in the linear range, released from a static deflection
    (a consistent nonlinear state: a linear mode shape lacks the second-order shortening and
    would excite the axial modes at the Nyquist frequency)."""
    beam, f1 = pazy
    _, energy, _ = _release(beam, 0.01, 1.0, 1.0 / f1 / 40, 120)
    assert np.abs(energy - 1).max() < 1e-6


def test_numerical_damping_dissipates(pazy):
    beam, f1 = pazy
    _, energy, _ = _release(beam, 0.5, 0.6, 1.0 / f1 / 40, 80)
    # the discrete energy of generalised-alpha is not monotone step by step; it never grows
    # past its start and has lost a measurable share after two periods
    assert energy.max() < 1.0 + 1e-6 and energy[-1] < 1.0 - 1e-3


def test_steps_are_pure_functions(pazy):
    """Restarting from a saved state gives the same history bit for bit."""
    beam, f1 = pazy
    integ = st.GeneralizedAlpha(beam, dt=1.0 / f1 / 40, rho_inf=0.9)
    s0 = integ.initial(st.BeamState(beam, st.solve_static(beam, tip_force=[0, 0, 0.5]).q))
    one = s0
    for _ in range(10):
        one = integ.step(one, None)
    mid = s0
    for _ in range(5):
        mid = integ.step(mid, None)
    saved = st.BeamState(beam, mid.q.copy(), mid.qd.copy(), mid.qdd.copy(), time=mid.time, accel=mid.accel.copy())
    for _ in range(5):
        saved = integ.step(saved, None)
    np.testing.assert_array_equal(saved.q, one.q)
    np.testing.assert_array_equal(saved.qd, one.qd)


def test_bad_settings():
    beam = st.pazy_beam()
    with pytest.raises(ValueError, match="dt must be positive"):
        st.GeneralizedAlpha(beam, dt=0.0)
    with pytest.raises(ValueError, match="rho_inf must be in"):
        st.GeneralizedAlpha(beam, dt=1e-3, rho_inf=1.5)


def test_step_from_a_guess_converges_to_the_same_state_in_fewer_iterations():
    """A strong coupling calls the step again with updated loads: started from the previous
    call's accelerations, Newton reaches the same state (to its tolerance) in fewer iterations."""
    beam = st.pazy_beam()
    integ = st.GeneralizedAlpha(beam, dt=4e-4)
    rng = np.random.default_rng(3)
    s0 = integ.initial(st.BeamState(beam, st.solve_static(beam, tip_force=[0, 0, 5.0]).q))
    first = integ.step(s0, st.Loads(generalized=0.05 * rng.standard_normal(beam.n_dof)))
    loads = st.Loads(generalized=first.loads.generalized * 1.001)   # the next pass: 0.1 % change
    cold = integ.step(s0, loads)
    warm = integ.step(s0, loads, guess=first)
    assert len(warm.residual_history) < len(cold.residual_history)
    np.testing.assert_allclose(warm.q, cold.q, rtol=0, atol=1e-10 * np.abs(cold.q).max())
    with pytest.raises(ValueError, match="guess must be a result of this step"):
        integ.step(first, loads, guess=first)


# ------------------------------------------------------------------ modified Newton
def _count_builds(integ, monkeypatch):
    """Patch ``integ``'s class to count the iteration matrices it builds."""
    builds = []
    original = st.GeneralizedAlpha._linearised

    def counted(self, *args):
        builds.append(1)
        return original(self, *args)

    monkeypatch.setattr(st.GeneralizedAlpha, "_linearised", counted)
    return builds


def test_modified_newton_meets_the_tolerance_of_newton(pazy, monkeypatch):
    """A nonlinear forced run (a 3 N tip force switched on at t = 0 under a harmonic follower
    moment: 10 % of the span at the peak) with the iteration matrix kept while it contracts the
    residual 10 times per iteration, against Newton's method (``tangent_refresh=0``): the same
    history to the Newton tolerance (rtol 1e-9 of the loads: 1e-8 of the motion), with fewer
    matrices built and factorised."""
    beam, f1 = pazy
    dt = 1.0 / f1 / 40
    runs = {}
    for refresh in (0.1, 0.0):
        integ = st.GeneralizedAlpha(beam, dt=dt, rho_inf=0.9, tangent_refresh=refresh)
        builds = _count_builds(integ, monkeypatch)
        s = integ.initial(st.BeamState.undeformed(beam))
        tips, evaluations = [], 0
        for n in range(60):
            moment = 0.3 * np.sin(2 * np.pi * f1 * (n + 1) * dt)
            loads = st.Loads.at_node(beam, beam.tip_node, force=[0, 0, 3.0]) + st.Loads.at_node(
                beam, beam.tip_node, moment=[0, moment, 0], follower=True)
            s = integ.step(s, loads)
            tips.append(s.tip_displacement)
            evaluations += len(s.residual_history)
        runs[refresh] = np.array(tips), len(builds), evaluations
    (modified, builds_modified, _), (newton, builds_newton, evaluations_newton) = runs[0.1], runs[0.0]
    assert np.abs(newton[:, 2]).max() > 0.09 * beam.nodes[beam.tip_node, 1]
    np.testing.assert_allclose(modified, newton, rtol=0, atol=1e-8 * np.abs(newton).max())
    assert builds_newton == evaluations_newton      # Newton: a matrix at every iterate
    assert builds_modified < 0.6 * builds_newton


def test_iteration_matrix_is_reused_only_from_a_guess(pazy, monkeypatch):
    """A call with ``guess`` (a strong coupling's later pass) starts from the matrix of the call
    that made the guess and builds none when it keeps contracting; a call without one is a pure
    function of its arguments, bit for bit."""
    beam, f1 = pazy
    integ = st.GeneralizedAlpha(beam, dt=1.0 / f1 / 40)
    builds = _count_builds(integ, monkeypatch)
    s0 = integ.initial(st.BeamState(beam, st.solve_static(beam, tip_force=[0, 0, 2.0]).q))
    loads = st.Loads.at_node(beam, beam.tip_node, force=[0, 0, 2.5])
    first = integ.step(s0, loads)
    assert len(builds) >= 1
    builds.clear()
    again = loads.scaled(1.001)
    warm = integ.step(s0, again, guess=first)
    assert len(builds) == 0 and len(warm.residual_history) >= 2
    cold = integ.step(s0, again)
    np.testing.assert_allclose(warm.q, cold.q, rtol=0, atol=1e-10 * np.abs(cold.q).max())
    repeat = integ.step(s0, again)
    np.testing.assert_array_equal(repeat.q, cold.q)
    np.testing.assert_array_equal(repeat.qdd, cold.qdd)
    # a guess from another call (not the last one from s0) starts with a new matrix
    builds.clear()
    integ.step(s0, again, guess=first)
    assert len(builds) >= 1


def test_load_scale_from_the_generalised_forces_is_the_residual_at_rest(pazy):
    """Loads of generalised forces alone (the coupled run's) give their tolerance scale without
    an assembly: the same number as the residual of the undeformed beam under them; others
    (gravity added) take the residual."""
    from structures.dynamic import _load_scale

    beam, _ = pazy
    rng = np.random.default_rng(8)
    zero = np.zeros(beam.n_dof)
    for loads in (st.Loads(generalized=rng.standard_normal(beam.n_dof)),
                  st.Loads(generalized=rng.standard_normal(beam.n_dof), gravity=[0, 0, -9.81])):
        residual = st.assembler(beam).static(zero, loads, tangent=False).r
        assert _load_scale(beam, loads) == float(np.abs(residual).max())
    assert _load_scale(beam, None) == 0.0 and _load_scale(beam, st.Loads()) == 0.0


def test_integrator_pickles_without_its_matrix():
    import pickle

    beam = st.pazy_beam()
    integ = st.GeneralizedAlpha(beam, dt=1e-3)
    s0 = integ.initial(st.BeamState.undeformed(beam))
    first = integ.step(s0, st.Loads.at_node(beam, beam.tip_node, force=[0, 0, 1.0]))
    copy = pickle.loads(pickle.dumps(integ))
    assert (copy.dt, copy.rho_inf, copy.tangent_refresh) == (integ.dt, integ.rho_inf, integ.tangent_refresh)
    assert copy._memory.recall(s0, first) is None and integ._memory.recall(s0, first) is not None
    with pytest.raises(ValueError, match="tangent_refresh must be in"):
        st.GeneralizedAlpha(beam, dt=1e-3, tangent_refresh=1.0)


def test_a_step_newton_cannot_take_converges_by_line_search():
    """Released at rho_inf = 1 from the static shape under 2.6 N to vibrate under 2 N (the axial
    modes undamped, 20 steps per period), the second step's Newton iterations overshoot and
    diverge (25 iterations without converging, the bare method's ConvergenceError); the step
    starts again with each update halved until it lowers the residual, and converges: the
    residual at the answer is within the tolerance."""
    beam = st.pazy_beam(skin=True)
    eq = st.solve_static(beam, tip_force=[0, 0, 2.0])
    f1 = st.modes(beam, eq, 1).frequencies_hz[0]
    start = st.solve_static(beam, tip_force=[0, 0, 2.6], initial=eq)
    loads = st.Loads.at_node(beam, beam.tip_node, force=[0, 0, 2.0])
    integ = st.GeneralizedAlpha(beam, dt=1 / f1 / 20, rho_inf=1.0, tangent_refresh=0.0)
    s = integ.step(integ.initial(st.BeamState(beam, start.q, loads=loads), loads), loads)
    new = integ.step(s, loads)
    assert len(new.residual_history) > integ.max_iter      # the first attempt used them all
    r, inertia = st.assembler(beam).dynamic_residual(new.q, new.qd, new.qdd, loads)
    tol = integ.rtol * max(2.0, np.abs(inertia).max()) + 1e-14 * np.abs(beam.stiffness[:, :3, :3]).max()
    assert np.abs(r).max() <= tol


def test_singular_iteration_matrix_raises_a_specific_error():
    """A massless beam whose damping cancels its stiffness in the iteration matrix
    ``S = M + gamma h c (C + D) + beta h^2 c K`` (powers of two: S is exactly zero) stops the
    step with a SingularMatrixError, which the coupled code catches as a ConvergenceError."""
    import scipy.sparse as sp

    beam = st.Beam.uniform(length=1.0, n_elements=2, EA=1e4, GA=1e4, GJ=1.0, EI_flap=1.0, EI_edge=1.0)
    h = 2.0**-6
    am, af, gamma, beta = st.GeneralizedAlpha(beam, dt=h, rho_inf=1.0).coefficients
    _, _, K = st.linear_matrices(beam)
    damping = sp.csr_matrix(-(beta * h / gamma) * K)
    integ = st.GeneralizedAlpha(beam, dt=h, rho_inf=1.0, damping=damping)
    s0 = integ.initial(st.BeamState.undeformed(beam))
    with pytest.raises(st.SingularMatrixError, match=r"step at t = 0.015625 s: the iteration matrix is singular"):
        integ.step(s0, st.Loads.at_node(beam, beam.tip_node, force=[0, 0, 1.0]))
    assert issubclass(st.SingularMatrixError, st.ConvergenceError)


def test_a_prescribed_clamp_rotation_turns_the_beam_with_its_inertia():
    """A stiff cantilever (first in-plane mode 40 Hz) whose clamp is turned about z by a smooth
    prescribed history (the tunnel mount's pitch, ``step(clamp=)``): the tip follows the rigid
    rotation, and the clamp's moment is the rotary inertia ``m L^3 / 3`` times the acceleration
    (least squares over the run: measured 0.26 %; the beam's own oscillation about it 5 % of
    the peak)."""
    length, m = 1.0, 2.0
    beam = st.Beam.uniform(length=length, n_elements=8, EA=1e7, GA=1e7, GJ=1e4, EI_flap=1e4, EI_edge=1e4,
                           mass_per_length=m)
    dt, period, amplitude = 1e-3, 0.5, 0.05
    integ = st.GeneralizedAlpha(beam, dt=dt, rho_inf=1.0)
    state = integ.initial(st.BeamState(beam, np.zeros(beam.n_dof)))
    angle = lambda t: amplitude * (t / period - np.sin(2 * np.pi * t / period) / (2 * np.pi))
    acceleration = lambda t: amplitude * 2 * np.pi / period**2 * np.sin(2 * np.pi * t / period)
    moments, accelerations = [], []
    for k in range(1, 501):
        state = integ.step(state, None, clamp=[0.0, 0.0, 0.0, 0.0, 0.0, angle(k * dt)])
        moments.append(st.assembler(beam).reactions(state.q, None, state.qd, state.qdd)[1][2])
        accelerations.append(acceleration(k * dt))
    theta = angle(500 * dt)
    tip = beam.nodes[-1] + state.q[-6:-3]
    np.testing.assert_allclose(tip, [-length * np.sin(theta), length * np.cos(theta), 0.0], atol=1e-4)
    np.testing.assert_allclose(state.q[3:6], [0.0, 0.0, theta], atol=1e-14)
    inertia = np.linalg.lstsq(np.array(accelerations)[:, None], np.array(moments), rcond=None)[0][0]
    assert inertia == pytest.approx(m * length**3 / 3, rel=0.01)
    with pytest.raises(ValueError, match="clamp must be the clamped node's 6 dofs"):
        integ.step(state, None, clamp=[0.0, 1.0])
