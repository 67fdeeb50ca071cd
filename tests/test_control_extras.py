"""python-control's Slycot routines on the wing's models (the ``[control]`` extra): balanced
truncation (``balred``), minimal realisation (``minreal``) and H2 / H-infinity synthesis
(``h2syn``, ``hinfsyn``).

The wing's ``linear_system`` is discrete (the coupled Newmark/UVLM step). In python-control
0.10.2, ``balred``, ``h2syn`` and ``hinfsyn`` call SLICOT's continuous-time routines whatever the
system's ``dt`` (``balred`` hard-codes ``dico='C'``; ``h2syn``/``hinfsyn`` carry a "only continuous
supported right now" TODO and no check), so the path shown here converts to continuous time
first, by the inverse of ``sample_system(..., method="bilinear")``, and back. The reductions and
syntheses return generic signal names (``u[0]``, ``y[0]``, ``x[0]``). Each of these is a test
marked ``xfail`` (``strict=False``): it asks for the behaviour a user would want, fails today, and
passes (XPASS) once python-control provides it, so a wrapper that works around it can go.
``hinfsyn`` on a discrete plant is not called at all: SB10AD then searches gamma for more than
ten minutes.
"""

import warnings

import numpy as np
import pytest

control = pytest.importorskip("control")
pytest.importorskip("slycot")

import stability  # noqa: E402

#: Reduced order of the continuous tip response: its Hankel singular values come in near-equal
#: pairs (lightly damped modes); the seventh is 0.5 % of the first.
ORDER = 6


def _inverse_tustin(sysd):
    """The continuous system whose ``sample_system(..., dt, method="bilinear")`` is ``sysd``
    (the bilinear map's inverse, exact where ``A + I`` is invertible: no pole at z = -1)."""
    T, eye = sysd.dt, np.eye(sysd.nstates)
    P = np.linalg.inv(sysd.A + eye)
    return control.ss(2.0 / T * (sysd.A - eye) @ P, 2.0 / T * P @ sysd.B, 2.0 * sysd.C @ P,
                      sysd.D - sysd.C @ P @ sysd.B, 0, inputs=sysd.input_labels,
                      outputs=sysd.output_labels, states=sysd.state_labels)


def _response(sys, omega):
    """Frequency response (outputs, inputs, len(omega)) at ``omega`` rad/s (z = exp(j omega dt)
    for a discrete system)."""
    x = np.exp(1j * omega * sys.dt) if sys.isdtime(strict=True) else 1j * omega
    return np.asarray(sys(x)).reshape(sys.noutputs, sys.ninputs, omega.size)


@pytest.fixture(scope="module")
def wing_d():
    """A small undeformed Pazy wing at 30 m/s (flutter is at 65): 4 modes, 4 x 15 panels, a
    5-chord wake (52 states, one gust input, 13 outputs, dt 0.83 ms); about 3 s."""
    wing = stability.cases.pazy(n_chord=4, n_span=15, wake_length_chords=5.0)
    return stability.linear_system(wing, velocity=30.0, alpha_deg=0.0, deformed=False, n_modes=4)


@pytest.fixture(scope="module")
def wing_c(wing_d):
    return _inverse_tustin(wing_d)


@pytest.fixture(scope="module")
def tip_c(wing_c):
    """The continuous gust-to-tip-deflection response, m per m/s."""
    return wing_c[wing_c.output_labels.index("tip_z"), 0]


def test_inverse_tustin_round_trips_and_the_wing_is_stable(wing_d, wing_c):
    back = control.sample_system(wing_c, wing_d.dt, method="bilinear")
    for name in "ABCD":
        m, ref = getattr(back, name), getattr(wing_d, name)
        np.testing.assert_allclose(m, ref, rtol=0, atol=1e-12 * np.abs(ref).max(), err_msg=name)
    assert back.isdtime(strict=True) and back.dt == wing_d.dt
    # stable below flutter in both time bases: what balred's stable branch needs
    assert np.abs(wing_d.poles()).max() < 1.0 and wing_c.poles().real.max() < 0.0
    # the in-plane root loads of the undeformed wing under a vertical gust are round-off (1e-11
    # of the largest gain): held to the largest gain's scale
    dc = wing_d.dcgain()
    np.testing.assert_allclose(wing_c.dcgain(), dc, rtol=1e-9, atol=1e-9 * np.abs(dc).max())


def test_balred_meets_the_hankel_error_bound_on_both_time_bases(wing_d, tip_c):
    """``||G - G_r||_inf <= 2 sum of the truncated Hankel singular values``; the bilinear map
    takes the imaginary axis onto the unit circle, so the bound holds for the resampled
    discrete models too. ``matchdc`` keeps the steady gain exactly."""
    hsv = np.sort(np.real(control.hsvd(tip_c)))[::-1]
    bound = 2.0 * hsv[ORDER:].sum()
    red = control.balred(tip_c, ORDER)
    assert red.nstates == ORDER and red.isctime(strict=True) and red.poles().real.max() < 0.0
    omega = np.linspace(0.0, 0.999 * np.pi / wing_d.dt, 3000)
    err_c = np.abs(_response(tip_c, omega) - _response(red, omega)).max()
    red_d = control.sample_system(red, wing_d.dt, method="bilinear")
    tip_d = wing_d[wing_d.output_labels.index("tip_z"), 0]
    err_d = np.abs(_response(tip_d, omega) - _response(red_d, omega)).max()
    assert 0.0 < err_c <= bound and 0.0 < err_d <= bound
    assert bound < 0.1 * abs(tip_c.dcgain())     # a useful reduction, not a vacuous bound
    dc = control.balred(tip_c, ORDER, method="matchdc")
    np.testing.assert_allclose(dc.dcgain(), tip_c.dcgain(), rtol=1e-8)


def test_minreal_removes_an_uncontrollable_state_and_keeps_dt(wing_d):
    """The wing's model is minimal (balanced truncation made it so): ``minreal`` keeps its 52
    states; one uncontrollable state appended (seen at every output) is removed, and the
    response and the discrete time base are kept."""
    assert control.minreal(wing_d, verbose=False).nstates == wing_d.nstates
    n = wing_d.nstates
    A = np.block([[wing_d.A, np.zeros((n, 1))], [np.zeros((1, n)), 0.5 * np.ones((1, 1))]])
    B = np.vstack([wing_d.B, np.zeros((1, wing_d.ninputs))])
    C = np.hstack([wing_d.C, np.ones((wing_d.noutputs, 1))])
    padded = control.ss(A, B, C, wing_d.D, wing_d.dt)
    red = control.minreal(padded, verbose=False)
    assert red.nstates == n and red.dt == wing_d.dt
    omega = np.linspace(0.0, 0.999 * np.pi / wing_d.dt, 200)
    ref = _response(wing_d, omega)
    np.testing.assert_allclose(_response(red, omega), ref, rtol=0, atol=1e-9 * np.abs(ref).max())


_NAMES = ("python-control 0.10.2 returns generic signal names (u[0], y[0], x[0]); "
          "a wrapper restores them")


@pytest.mark.xfail(raises=AssertionError, strict=False, reason=_NAMES)
def test_balred_keeps_signal_names(wing_c):
    red = control.balred(wing_c, 12)
    assert red.input_labels == wing_c.input_labels and red.output_labels == wing_c.output_labels


@pytest.mark.xfail(raises=AssertionError, strict=False, reason=_NAMES)
def test_minreal_keeps_signal_names(wing_d):
    red = control.minreal(wing_d, verbose=False)
    assert red.input_labels == wing_d.input_labels and red.output_labels == wing_d.output_labels


@pytest.mark.xfail(raises=AssertionError, strict=False,
                   reason="python-control 0.10.2 balred treats every system as continuous "
                          "(dico='C'): a discrete one comes back unreduced with dt = 0")
def test_balred_of_a_discrete_system_stays_discrete(wing_d):
    with warnings.catch_warnings():     # Slycot: the order asked is below the "unstable" part's
        warnings.simplefilter("ignore")
        red = control.balred(wing_d, ORDER)
    assert red.isdtime(strict=True) and red.dt == wing_d.dt and red.nstates == ORDER


#: Tip deflection weight, m (1 cm of deflection weighs as 1 m/s of actuation), and sensor noise, m.
TIP_SCALE, NOISE = 0.01, 1e-3


def _plant(G):
    """A generalised plant around the reduced tip response ``G`` (gust m/s -> tip m).

    Inputs: the gust ``w``, sensor noise ``v``, an actuator ``u`` (a stand-in until the model has
    control-surface inputs: a second vertical velocity entering where the gust does). Outputs:
    ``z_tip`` (tip deflection / TIP_SCALE), ``z_u`` (= u), the measurement ``y`` = tip +
    NOISE v. The feedthrough from the gust to the tip (1e-20 after balanced truncation) is left
    out: SB10HD needs D11 = 0."""
    A, B, C = G.A, G.B, G.C
    n = A.shape[0]
    return control.ss(A, np.hstack([B, np.zeros((n, 1)), B]),
                      np.vstack([C / TIP_SCALE, np.zeros((1, n)), C]),
                      [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, NOISE, 0.0]],
                      inputs=["w", "v", "u"], outputs=["z_tip", "z_u", "y"])


def _with_gain(K, s):
    """The controller ``K`` with its output scaled by ``s``."""
    return control.ss(K.A, K.B, s * K.C, s * K.D, K.dt)


@pytest.fixture(scope="module")
def plant(tip_c):
    return _plant(control.balred(tip_c, ORDER))


def test_h2syn_and_hinfsyn_stabilise_and_beat_no_control(plant):
    """The open loop is stable, so K = 0 is admissible: each optimal controller must do at
    least as well in its own norm. H2: scaling the optimal gain by 0.9 or 1.1 costs H2 norm (a
    local check of optimality). H-infinity: SB10AD's gamma is the closed loop's norm."""
    open_loop = plant[0:2, 0:2]
    K = control.h2syn(plant, 1, 1)
    assert K.nstates == plant.nstates and K.isctime(strict=True)
    cl = plant.lft(K)
    assert cl.poles().real.max() < 0.0
    h2 = control.norm(cl, p=2)
    assert h2 < 0.7 * control.norm(open_loop, p=2)
    for s in (0.9, 1.1):
        assert control.norm(plant.lft(_with_gain(K, s)), p=2) > h2

    # SB10AD's search near the optimum is ill-conditioned (a controller pole runs off to
    # infinity; a Riccati condition of 1e-17): on this plant it has reported gamma 0.90 for a
    # closed loop whose norm is 2.42. stability.timebase.hinfsyn stops the search 1 % short of
    # the optimum and checks the loop, designing for a gamma a step above where they disagree
    # (measured: gamma 1.2084, the loop's norm 1.2083; the optimum about 1.2005)
    from stability.timebase import hinfsyn

    Kinf, cl_inf, gamma, _ = hinfsyn(plant, 1, 1, gamma_tol=1e-2)
    assert Kinf.isctime(strict=True) and cl_inf.poles().real.max() < 0.0
    omega = np.logspace(0, 4, 50)
    np.testing.assert_allclose(_response(cl_inf, omega), _response(plant.lft(Kinf), omega),
                               rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(control.linfnorm(cl_inf)[0], gamma, rtol=1e-4)
    assert gamma < 0.5 * control.linfnorm(open_loop)[0]


@pytest.mark.xfail(raises=AssertionError, strict=False,
                   reason="python-control 0.10.2 h2syn does not check dt: a discrete plant gets "
                          "a continuous-time (dt = 0) controller designed as if A were continuous")
def test_h2syn_refuses_or_keeps_a_discrete_plant(plant, wing_d):
    plant_d = control.sample_system(plant, wing_d.dt, method="bilinear")
    try:
        K = control.h2syn(plant_d, 1, 1)
    except (ValueError, control.ControlArgument, NotImplementedError):
        return
    assert K.dt == plant_d.dt
