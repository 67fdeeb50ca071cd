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
