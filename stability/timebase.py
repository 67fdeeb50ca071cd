"""Time bases of the linear models: continuous equivalents, resampling, design-function guards, and
python-control's reductions and syntheses for either time base.

The linear aeroelastic models (:func:`stability.linear_system`,
``AeroelasticSystem.statespace()``) are discrete-time ``control.StateSpace`` objects at the
aerodynamic step ``dt`` (the panel convection time ``chord / (n_chord V)``, s), with named
inputs, outputs and states. This module gives

* :func:`to_continuous`: the continuous-time equivalent, by the inverse Tustin (bilinear) map or
  the inverse zero-order hold (a matrix logarithm);
* :func:`resample`: the model at another sample time (a controller's), through the continuous
  equivalent;
* :func:`check_design_time_base`, :func:`lqr`, :func:`dlqr`: a guard that a design function gets
  a plant of its own time base, and the two regulators behind it;
* :func:`balred`, :func:`minreal`, :func:`h2syn`, :func:`hinfsyn`: python-control's reductions
  and syntheses for either time base, keeping the signal names (they need slycot, the
  ``[control]`` extra, except :func:`h2syn` of a discrete plant).

Which python-control (0.10.2) functions take which time base, read from its sources
(``control/statefbk.py``, ``stochsys.py``, ``mateqn.py``, ``modelsimp.py``, ``timeresp.py``,
``dtime.py``, ``statesp.py``) and checked by ``tests/test_timebase.py`` where they can be run:

Discrete-time models (the library's own), with the system's ``dt``:
    ``dlqr`` and ``dlqe`` (a continuous system is refused: ``ControlArgument``, a TypeError);
    ``dare`` and ``dlyap`` (matrices only: nothing is checked, give them the discrete ``A``);
    ``forced_response``, ``step_response``, ``impulse_response``, ``initial_response`` (the time
    vector must be spaced by multiples of ``sys.dt``); ``frequency_response``/``bode`` (evaluated
    at ``z = exp(j omega dt)``, up to the Nyquist frequency ``pi/dt``); ``poles`` (z-plane),
    ``damp`` (converted to the s-plane by ``log(z)/dt``); ``interconnect`` and ``feedback``
    (equal ``dt``). ``place`` takes matrices: for a discrete plant its poles are z-plane.

Continuous-time models only:
    ``lqr`` and ``lqe``: in 0.10.2 a *discrete* StateSpace handed to them is passed on, without a
    word, to ``dlqr`` / ``dlqe`` (``if isinstance(args[0], LTI) and isdtime(args[0],
    strict=True): return dlqr(*args, **kwargs)``, ``statefbk.py``; the same for ``lqe`` in
    ``stochsys.py``). The gain is then the discrete-time optimum of the summed cost (right for
    a controller at the plant's rate), not the continuous one that the call asked for, and the
    returned closed-loop eigenvalues ``E`` are
    z-plane values (a stable loop has ``|E| < 1``, often with ``Re E > 0``), not rad/s. Called
    with matrices, ``lqr(sys.A, sys.B, Q, R)`` of a discrete plant is silently wrong: it solves
    the continuous Riccati equation for the discrete ``A``. ``care`` and ``lyap`` take matrices
    and check nothing. ``sample_system`` refuses a discrete system (ValueError);
    ``hankel_singular_values`` raises NotImplementedError for one. ``balanced_reduction``
    (``balred``) hard-codes ``dico = 'C'``: it reduces any model as a continuous one and returns
    a system with ``dt = 0``, silently wrong for a discrete plant (and it needs slycot). Its
    stable/unstable split is the continuous one too (``Re z >= 0`` counts as unstable, so a
    discrete model keeps all its eigenvalues of positive real part and comes back larger than
    asked, with a Slycot warning). ``h2syn`` and ``hinfsyn`` (``robust.py``: "only continuous
    supported right now") read a discrete plant's matrices as continuous ones and return a
    ``dt = 0`` controller: on a small stable discrete plant the ``h2syn`` controller, run at the
    plant's rate, gives an unstable loop (``|z|`` up to 4), and ``hinfsyn`` searched its gamma for
    more than a minute without an answer.

So the guard is needed where python-control swaps or misreads the time base without saying so:
:func:`lqr` here refuses a discrete plant (use :func:`dlqr`, or :func:`to_continuous` first),
and :func:`check_design_time_base` is there to call before ``care``, ``lyap`` or ``lqe`` on a
system's matrices (for ``balred``, ``h2syn``, ``hinfsyn``, use the functions of this module).
``dlqr`` itself is safe in python-control; :func:`dlqr` here only gives the same error type and
message for a continuous plant.

Which conversion, when
----------------------
Tustin (``method="tustin"``) is the exact inverse of ``control.sample_system(sysc, dt,
method="bilinear")``, keeps stability exactly (the unit disc onto the left half plane), and has
an image for every eigenvalue but ``z = -1``; its frequency axis is warped,
``omega_d = (2/dt) arctan(omega dt / 2)``. Use it for the library's models (whose pure delays sit
at ``z = 0``) and to design in continuous time. ZOH (``method="zoh"``) is the inverse of the
step-invariant discretisation (``sample_system(..., "zoh")``, what a plant behind a zero-order
hold and a sampler is: the step response agrees at the sampling instants), with the eigenvalues
``log(z)/dt`` of ``AeroelasticSystem.eigenvalues``; but no real logarithm exists for an
eigenvalue at zero or on the negative real axis, so it fails on the wake's and the convected
gust's pure delays.

Reductions and syntheses
------------------------
In either time base (python-control 0.10.2 and Slycot 0.7), ``balred``, ``minreal``, ``h2syn``
and ``hinfsyn`` return generic signal names (``u[0]``, ``y[0]``, ``x[0]``) and a generic system
name: the wing's ``aileron``, ``gust_w``, ``tip_z`` are lost. ``minreal`` keeps ``dt`` (0.10.1
did not). ``h2syn`` (SB10HD) accepts a continuous plant with ``D11 != 0``, whose closed loop has
an infinite H2 norm whatever the controller; ``hinfsyn`` (SB10AD) handles ``D11`` and ``D22``.
All four need slycot. (Their discrete-time failures are listed above.)

:func:`balred`, :func:`minreal`, :func:`h2syn`, :func:`hinfsyn` here keep the names (the
controller's inputs are the plant's measurements, its outputs the plant's controls; the closed
loop's are the plant's disturbances and performance outputs) and the time base:

* :func:`balred` of a discrete model goes through the bilinear map: reduced in continuous time
  (SLICOT's square-root balanced truncation, or the singular perturbation for ``"matchdc"``) and
  mapped back. The map keeps the Hankel singular values exactly (the Hankel operator's
  singular values are invariant under the Moebius map of the frequency variable, the unit
  circle onto the imaginary axis), the stable/unstable split exactly (``|z| < 1`` is
  ``Re s < 0``), the H-infinity norm of the error (so the bound ``2 sum of the truncated
  singular values`` holds on the unit circle) and, for ``"matchdc"``, the gain at ``z = 1``;
  the reduced discrete model is itself balanced, its discrete Gramians both the leading
  singular values (after a scaling of its state by ``sqrt(dt)``). That is not the direct
  truncation of a discrete balanced realisation (whose truncation is not balanced); both meet
  the bound. The result does not depend on the sample time used in the map; an eigenvalue at
  ``z = -1`` has no image (:class:`NoContinuousEquivalentError`).
* :func:`hinfsyn` of a discrete plant designs on the continuous bilinear equivalent and maps
  the controller back. This is exact: a transfer function's values on the unit circle are the
  equivalent's on the imaginary axis, and the map commutes with the feedback interconnection
  (it is a change of the frequency variable), so the closed loops correspond, their stability
  too, and the H-infinity norm, a supremum over the axis, is the same number.
* :func:`h2syn` of a discrete plant solves the discrete-time problem itself (two discrete
  Riccati equations, scipy): the bilinear route would not be the discrete H2 problem, because
  the H2 norm is an integral, and ``d omega = (1 + (omega dt/2)^2) d theta / dt`` weights the
  discrete response by a factor that grows without bound towards the Nyquist frequency; and
  the equivalent's ``D11`` is the discrete response at ``z = -1``, nonzero in general, which
  makes the continuous H2 norm infinite.
"""

from __future__ import annotations

import importlib
import logging
import numbers
import warnings

import aerowarp
import control
import numpy as np
import scipy.linalg as sla

__all__ = ["NoContinuousEquivalentError", "TimeBaseError", "balred", "check_design_time_base", "dlqr",
           "h2syn", "hinfsyn", "lqr", "minreal", "resample", "to_continuous"]

logger = logging.getLogger(__name__)


class TimeBaseError(control.ControlArgument):
    """A design function of one time base was given a system of the other (or of none).

    A ``control.ControlArgument``, hence a ``TypeError``: the argument's kind is wrong, as when
    python-control's ``dlqr`` is given a continuous system.
    """


class NoContinuousEquivalentError(ValueError):
    """A discrete system with eigenvalues that the chosen map cannot take to continuous time.

    Parameters
    ----------
    message : str
        What is wrong and what to do.
    eigenvalues : numpy.ndarray
        The offending discrete eigenvalues (z, dimensionless).
    """

    def __init__(self, message: str, eigenvalues: np.ndarray):
        super().__init__(message)
        self.eigenvalues = np.asarray(eigenvalues)


# the python-control design functions the guard knows: time base, what they do, their counterpart
_DESIGN_FUNCTIONS = {
    "lqr": ("continuous", "designs a continuous-time gain", "dlqr"),
    "lqe": ("continuous", "designs a continuous-time estimator gain", "dlqe"),
    "care": ("continuous", "solves the continuous-time algebraic Riccati equation", "dare"),
    "lyap": ("continuous", "solves the continuous-time Lyapunov equation", "dlyap"),
    "balred": ("continuous", "reduces a model as a continuous-time one (python-control 0.10.2 "
               "hard-codes dico='C' and returns dt = 0)", None),
    "h2syn": ("continuous", "designs a controller for a continuous-time plant (python-control 0.10.2 "
              "reads a discrete plant's matrices as continuous ones)", None),
    "hinfsyn": ("continuous", "designs a controller for a continuous-time plant (python-control "
                "0.10.2 reads a discrete plant's matrices as continuous ones)", None),
    "dlqr": ("discrete", "designs a discrete-time gain", "lqr"),
    "dlqe": ("discrete", "designs a discrete-time estimator gain", "lqe"),
    "dare": ("discrete", "solves the discrete-time algebraic Riccati equation", "care"),
    "dlyap": ("discrete", "solves the discrete-time Lyapunov (Stein) equation", "lyap"),
}

_METHODS = {"tustin": "tustin", "bilinear": "tustin", "zoh": "zoh"}


def _check_statespace(sys, name: str = "sys") -> None:
    if not isinstance(sys, control.StateSpace):
        raise TypeError(f"{name} must be a control.StateSpace, not {type(sys).__name__}")


def _sample_time(sys) -> float:
    """The sample time (s) of a discrete system with a numeric one; a ValueError otherwise."""
    dt = sys.dt
    if dt is None:
        raise ValueError("sys has an unspecified time base (dt = None): set sys.dt to its sample "
                         "time in s")
    if dt is True:
        raise ValueError("sys is discrete with an unspecified sample time (dt = True): give it its "
                         "sample time in s")
    if dt == 0:
        raise ValueError("sys is continuous-time already (dt = 0)")
    return float(dt)


def _positive_time(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a positive number of seconds, not {type(value).__name__}")
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive, finite time in s, got {value!r}")
    return float(value)


def _method(method) -> str:
    try:
        return _METHODS[method]
    except (KeyError, TypeError):
        raise ValueError(f"method must be 'tustin' (or 'bilinear') or 'zoh', got {method!r}") from None


def _tolerance(tol) -> float:
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not (0 <= tol < 1):
        raise ValueError(f"tol must be a number in [0, 1), got {tol!r}")
    return float(tol)


def _named(sys, A, B, C, D, dt):
    return control.StateSpace(A, B, C, D, dt, inputs=sys.input_labels, outputs=sys.output_labels,
                              states=sys.state_labels, name=sys.name)


def to_continuous(sys: control.StateSpace, method: str = "tustin", *, tol: float = 1e-8
                  ) -> control.StateSpace:
    """The continuous-time equivalent of a discrete-time state space.

    Tustin (``method="tustin"``, the default), the exact inverse of ``control.sample_system(sysc,
    dt, method="bilinear")``: with the forward map ``z = (1 + s dt/2) / (1 - s dt/2)``, i.e.
    ``s = (2/dt) (z - 1) / (z + 1)``, and ``P = (A + I)^-1``::

        A_c = (2/dt) P (A - I),   B_c = (2/dt) P B,   C_c = 2 C P,   D_c = D - C P B

    Each eigenvalue ``z`` goes to ``s = (2/dt) (z - 1)/(z + 1) = (2/dt) tanh(log(z)/2)``, which
    for ``z = exp(lambda dt)`` is ``lambda`` warped: ``lambda (1 - (lambda dt)^2/12 + ...)``.
    The unit disc goes onto the left half plane (stability is kept exactly) and ``z = 1`` onto
    ``s = 0`` (the DC gain is kept exactly). An eigenvalue at ``z = 0`` (a pure delay of the wake
    or of the convected gust) becomes a fast real pole at ``s = -2/dt``: a one-step delay
    ``z^-1`` becomes ``(1 - s dt/2) / (1 + s dt/2)``, the first-order Pade approximant of
    ``exp(-s dt)``. An eigenvalue at ``z = -1`` (the Nyquist frequency) has no image: an error.
    The continuous state stands for the average of consecutive discrete states: the output
    equation ``y[k] = C_c x_c + D_c u[k]`` holds exactly with ``x_c = (x[k] + x[k+1])/2``, so
    the states keep their names and, to first order in dt, their meaning.

    ZOH (``method="zoh"``), the inverse of ``sample_system(..., method="zoh")``:
    ``[[A_c, B_c], [0, 0]] = logm([[A, B], [0, I]]) / dt``, ``C_c = C``, ``D_c = D``. Each
    eigenvalue goes to ``log(z)/dt`` (the principal logarithm: frequencies below the Nyquist
    frequency ``pi/dt`` rad/s), as in ``AeroelasticSystem.eigenvalues``. An eigenvalue at zero
    or on the negative real axis has no real logarithm: an error (use Tustin).

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time system with a numeric sample time ``sys.dt`` (s), n states.
    method : {"tustin", "bilinear", "zoh"}
        The inverse map ("bilinear" is "tustin").
    tol : float
        Distance (dimensionless, in the z-plane) within which an eigenvalue counts as at
        ``z = -1`` (Tustin), or at zero or on the negative real axis (ZOH: ``|z| <= tol``, or
        ``Re z < 0`` and ``|Im z| <= tol |z|``).

    Returns
    -------
    control.StateSpace
        The continuous-time system (``dt = 0``; eigenvalues in rad/s) with the same input, output
        and state names and the same name.

    Raises
    ------
    TypeError
        ``sys`` is not a ``control.StateSpace``.
    ValueError
        ``sys`` is not discrete with a numeric sample time, or ``method``/``tol`` are invalid.
    NoContinuousEquivalentError
        (a ValueError) Eigenvalues that the map cannot take: ``z = -1`` (Tustin), zero or
        negative real (ZOH). Its ``eigenvalues`` holds them.
    """
    _check_statespace(sys)
    dt = _sample_time(sys)
    method = _method(method)
    tol = _tolerance(tol)
    A, B, C, D = (np.array(m, dtype=float, ndmin=2) for m in (sys.A, sys.B, sys.C, sys.D))
    n, m = A.shape[0], B.shape[1]
    z = np.linalg.eigvals(A) if n else np.zeros(0, complex)
    if method == "tustin":
        bad = z[np.abs(z + 1) <= tol]
        if bad.size:
            raise NoContinuousEquivalentError(
                f"{bad.size} eigenvalue(s) of sys.A at z = -1 (within tol = {tol:g}; "
                f"{np.array2string(bad, precision=6)}) have no continuous-time image under the "
                f"Tustin map s = (2/dt) (z - 1)/(z + 1): remove those states first (a "
                f"Nyquist-frequency oscillation, or pure delays with an odd step: balanced "
                f"truncation, LinearSettings.balance_tol, or control.minreal), or use method='zoh' "
                f"if no eigenvalue is on the negative real axis", bad)
        if n == 0:
            return _named(sys, A, B, C, D, 0)
        lu = sla.lu_factor(A + np.eye(n))
        X = sla.lu_solve(lu, np.hstack([A - np.eye(n), B]))
        CP = sla.lu_solve(lu, C.T, trans=1).T           # C (A + I)^-1
        return _named(sys, (2.0 / dt) * X[:, :n], (2.0 / dt) * X[:, n:], 2.0 * CP, D - CP @ B, 0)
    on_axis = (np.abs(z) <= tol) | ((z.real < 0) & (np.abs(z.imag) <= tol * np.abs(z)))
    bad = z[on_axis]
    if bad.size:
        n_zero = int(np.sum(np.abs(bad) <= tol))
        raise NoContinuousEquivalentError(
            f"{bad.size} eigenvalue(s) of sys.A at zero ({n_zero}) or on the negative real axis "
            f"({bad.size - n_zero}) ({np.array2string(bad, precision=6)}) have no real matrix "
            f"logarithm: the zero-order-hold inverse does not exist; use method='tustin' (z = 0 "
            f"goes to s = -2/dt), or remove the pure delays first (balanced truncation, "
            f"LinearSettings.balance_tol, or control.minreal)", bad)
    if n == 0:
        return _named(sys, A, B, C, D, 0)
    block = np.block([[A, B], [np.zeros((m, n)), np.eye(m)]])
    L = sla.logm(block)
    if np.iscomplexobj(L):
        if np.max(np.abs(L.imag)) > 1e-10 * max(1.0, np.max(np.abs(L.real))):
            raise NoContinuousEquivalentError(
                "the matrix logarithm of [[A, B], [0, I]] is not real (eigenvalues close to the "
                "negative real axis): use method='tustin'", z)
        L = L.real
    return _named(sys, L[:n, :n] / dt, L[:n, n:] / dt, C, D, 0)


def resample(sys: control.StateSpace, dt: float, method: str = "tustin", *, tol: float = 1e-8
             ) -> control.StateSpace:
    """The discrete-time system at another sample time: :func:`to_continuous`, then
    ``control.sample_system(..., dt)`` by the same map (Tustin: "bilinear"; ZOH: "zoh").

    Tustin from ``dt0`` to ``dt`` maps each eigenvalue ``z0`` to ``z = (1 + r w)/(1 - r w)``,
    ``w = (z0 - 1)/(z0 + 1)``, ``r = dt/dt0``. A pure delay of one old step (``z0 = 0``) is not a
    delay at the new rate: it becomes the pole ``z = (1 - r)/(1 + r)`` (``-1/3`` for ``r = 2``),
    the first-order Pade approximant of the old delay, sampled; a delay line of the convected gust
    becomes such a cascade. ZOH cannot take the delays at all (``z0 = 0``); for a plant without
    them it is exact: resampling at ``k dt0`` gives ``A^k`` and the held input's integral.

    Content above the new Nyquist frequency ``pi/dt`` (rad/s) is not represented: with ZOH a
    continuous eigenvalue ``lambda`` with ``Im lambda > pi/dt`` is seen as ``lambda - 2 pi j/dt``
    (aliasing); with
    Tustin all frequencies are squeezed below ``pi/dt`` (``omega_d = (2/dt) arctan(omega dt/2)``)
    instead. Either way a controller slower than the aerodynamic step does not see the fast
    aerodynamic states (wake, gust delay line) correctly: the slow modes are accurate, the fast
    ones only in their effect on the slow ones.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time system with a numeric sample time ``sys.dt`` (s).
    dt : float
        The new sample time, s.
    method : {"tustin", "bilinear", "zoh"}
        The map for both steps ("bilinear" is "tustin").
    tol : float
        As in :func:`to_continuous`.

    Returns
    -------
    control.StateSpace
        The system at ``dt``, with the same input, output and state names and the same name.

    Raises
    ------
    TypeError
        ``sys`` is not a ``control.StateSpace``, or ``dt`` is not a number.
    ValueError
        ``dt`` is not positive, or as :func:`to_continuous`.
    """
    _check_statespace(sys)
    dt = _positive_time(dt, "dt")
    method = _method(method)
    sysc = to_continuous(sys, method, tol=tol)
    return control.sample_system(sysc, dt, method="bilinear" if method == "tustin" else "zoh",
                                 name=sys.name)


def _describe_dt(dt) -> str:
    if dt is True:
        return "dt = True, an unspecified sample time"
    return f"dt = {dt:g} s"


def check_design_time_base(sys, function_name: str) -> None:
    """Raise :class:`TimeBaseError` if ``sys`` is not of the time base of a python-control design
    function (see the module docstring for which functions take which and why).

    Parameters
    ----------
    sys : control.StateSpace or other python-control LTI system
        The plant.
    function_name : str
        The python-control function about to be called: ``"lqr"``, ``"lqe"``, ``"care"``,
        ``"lyap"``, ``"balred"``, ``"h2syn"``, ``"hinfsyn"`` (continuous time) or ``"dlqr"``,
        ``"dlqe"``, ``"dare"``,
        ``"dlyap"`` (discrete time); a ``"control."`` prefix is allowed.

    Raises
    ------
    TimeBaseError
        (a ``control.ControlArgument``, hence a TypeError) A discrete plant for a continuous-time
        function or the converse, or a plant of unspecified time base (``dt = None``), which
        python-control takes as continuous in ``lqr`` and as discrete in ``dlqr``.
    TypeError
        ``sys`` is not a python-control LTI system, or ``function_name`` is not a string.
    ValueError
        ``function_name`` is not one of those above.
    """
    if not isinstance(sys, control.LTI):
        raise TypeError(f"sys must be a python-control system (control.StateSpace), not "
                        f"{type(sys).__name__}")
    if not isinstance(function_name, str):
        raise TypeError(f"function_name must be a str, not {type(function_name).__name__}")
    name = function_name.removeprefix("control.")
    if name not in _DESIGN_FUNCTIONS:
        raise ValueError(f"function_name must be one of {sorted(_DESIGN_FUNCTIONS)}, got "
                         f"{function_name!r}")
    base, what, other = _DESIGN_FUNCTIONS[name]
    dt = sys.dt
    if dt is None:
        raise TimeBaseError(f"control.{name} {what}; this plant's time base is unspecified (dt = None), "
                            f"which python-control takes as continuous in lqr and as discrete in "
                            f"dlqr: set its dt (0 for continuous time, the sample time in s)")
    discrete = control.isdtime(sys, strict=True)
    if base == "continuous" and discrete:
        if other is None:
            fix = (f"use stability.timebase.{name}, which takes either time base, or convert it with "
                   f"stability.timebase.to_continuous(plant) first (and back with control.sample_system)")
        else:
            fix = f"use control.{other}, or to_continuous(plant) first"
        raise TimeBaseError(f"control.{name} {what}; this plant is discrete ({_describe_dt(dt)}): {fix}")
    if base == "discrete" and not discrete:
        raise TimeBaseError(f"control.{name} {what}; this plant is continuous (dt = 0): use "
                            f"control.{other}, or control.sample_system(plant, Ts) first")


def _regulator(design, sys, Q, R, N, method, integral_action):
    args = (sys, Q, R) if N is None else (sys, Q, R, N)
    kwargs = {key: value for key, value in (("method", method), ("integral_action", integral_action))
              if value is not None}
    return design(*args, **kwargs)


def lqr(sys: control.StateSpace, Q, R, N=None, *, method: str | None = None, integral_action=None):
    """``control.lqr`` for a continuous-time plant only: a discrete one raises instead of being
    passed on to ``dlqr`` unannounced (python-control 0.10.2 does that, and returns z-plane
    closed-loop eigenvalues; see the module docstring).

    Minimises ``J = integral of (x' Q x + u' R u + 2 x' N u) dt`` for ``u = -K x``.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time plant (``dt = 0``), n states, m inputs.
    Q : array_like
        (n, n) state weight (with ``integral_action``: (n + p, n + p)).
    R : array_like
        (m, m) input weight.
    N : array_like or None
        (n, m) cross weight (None: zero).
    method : str or None
        python-control's Riccati solver, "slycot" or "scipy" (None: its default).
    integral_action : numpy.ndarray or None
        (p, n) matrix of states whose integrals are fed back too (python-control's keyword).

    Returns
    -------
    K : numpy.ndarray
        (m, n) gain, ``u = -K x``.
    S : numpy.ndarray
        (n, n) solution of the continuous-time Riccati equation.
    E : numpy.ndarray
        (n,) closed-loop eigenvalues, rad/s.

    Raises
    ------
    TypeError
        ``sys`` is not a ``control.StateSpace``.
    TimeBaseError
        (a TypeError) ``sys`` is discrete (use :func:`dlqr`, or :func:`to_continuous` first) or
        of unspecified time base.
    """
    _check_statespace(sys)
    check_design_time_base(sys, "lqr")
    return _regulator(control.lqr, sys, Q, R, N, method, integral_action)


def dlqr(sys: control.StateSpace, Q, R, N=None, *, method: str | None = None, integral_action=None):
    """``control.dlqr`` for a discrete-time plant, with :func:`check_design_time_base`'s message
    for a continuous one.

    Minimises ``J = sum over k of (x' Q x + u' R u + 2 x' N u)`` for ``u[k] = -K x[k]`` at the
    plant's sample time: for the library's models that is the aerodynamic step; for a controller
    at its own rate, :func:`resample` the plant first.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (``dt > 0`` or True), n states, m inputs.
    Q : array_like
        (n, n) state weight (with ``integral_action``: (n + p, n + p)).
    R : array_like
        (m, m) input weight.
    N : array_like or None
        (n, m) cross weight (None: zero).
    method : str or None
        python-control's Riccati solver, "slycot" or "scipy" (None: its default).
    integral_action : numpy.ndarray or None
        (p, n) matrix of states whose sums are fed back too (python-control's keyword).

    Returns
    -------
    K : numpy.ndarray
        (m, n) gain, ``u[k] = -K x[k]``.
    S : numpy.ndarray
        (n, n) solution of the discrete-time Riccati equation.
    E : numpy.ndarray
        (n,) closed-loop eigenvalues, z-plane (dimensionless; stable: ``|E| < 1``).

    Raises
    ------
    TypeError
        ``sys`` is not a ``control.StateSpace``.
    TimeBaseError
        (a TypeError) ``sys`` is continuous (use :func:`lqr`, or ``control.sample_system``
        first) or of unspecified time base.
    """
    _check_statespace(sys)
    check_design_time_base(sys, "dlqr")
    return _regulator(control.dlqr, sys, Q, R, N, method, integral_action)


# ---------------------------------------------------------------- reductions and syntheses
def _require_slycot(function_name: str) -> None:
    try:
        importlib.import_module("slycot")
    except ImportError:
        raise control.ControlSlycot(
            f"stability.timebase.{function_name} needs slycot (the SLICOT routines behind "
            f"python-control's {function_name}): pip install aerowarp[control]") from None


def _is_discrete(sys, function_name: str) -> bool:
    """True for a discrete system, False for a continuous one; TimeBaseError for dt = None."""
    if sys.dt is None:
        raise TimeBaseError(f"{function_name}: sys has an unspecified time base (dt = None): set its dt "
                            f"(0 for continuous time, the sample time in s)")
    return bool(control.isdtime(sys, strict=True))


def _matrices(sys):
    return tuple(np.array(m, dtype=float, ndmin=2) for m in (sys.A, sys.B, sys.C, sys.D))


def _bilinear_sample_time(sys) -> float:
    """The sample time used in the bilinear map (any positive value gives the same answers;
    2 s for ``dt = True``, where s = (z - 1)/(z + 1))."""
    return 2.0 if sys.dt is True else float(sys.dt)


def _continuous_image(sys):
    """The matrices of the bilinear (Tustin) equivalent of a discrete system, and the map's T."""
    T = _bilinear_sample_time(sys)
    work = sys if sys.dt is not True else control.StateSpace(*_matrices(sys), T)
    return _matrices(to_continuous(work)), T


def _design_matrices(sys, discrete: bool):
    """The matrices a continuous-time design works on: the system's own, or for a discrete one
    its bilinear equivalent's; and the map's T (None for a continuous system)."""
    return _continuous_image(sys) if discrete else (_matrices(sys), None)


def _discrete_image(A, B, C, D, T: float, what: str):
    """The forward Tustin map at T, the exact inverse of :func:`to_continuous`:
    ``Q = (I - A T/2)^-1``, ``A_d = Q (I + A T/2)``, ``B_d = T Q B``, ``C_d = C Q``,
    ``D_d = D + (T/2) C Q B``."""
    n = A.shape[0]
    if n == 0:
        return A, B, C, D
    M = np.eye(n) - 0.5 * T * A
    s = np.linalg.eigvals(A)
    if np.min(np.abs(s - 2.0 / T)) <= 1e-10 * max(1.0, 2.0 / T):
        raise ValueError(f"{what} has an eigenvalue at s = 2/T = {2.0 / T:g} (the bilinear image of "
                         f"z = infinity): it has no discrete-time state-space form")
    lu = sla.lu_factor(M)
    X = sla.lu_solve(lu, np.hstack([np.eye(n) + 0.5 * T * A, B]))
    CQ = sla.lu_solve(lu, C.T, trans=1).T
    return X[:, :n], T * X[:, n:], CQ, D + 0.5 * T * CQ @ B


def _orders(orders, n: int):
    """The requested orders as a list of ints, and whether one int was given."""
    scalar = isinstance(orders, numbers.Integral) and not isinstance(orders, bool)
    values = [orders] if scalar else orders
    try:
        values = list(values)
    except TypeError:
        raise TypeError(f"orders must be an int or a sequence of ints, not {type(orders).__name__}") from None
    if not values:
        raise ValueError("orders is empty: give at least one order")
    for order in values:
        if isinstance(order, bool) or not isinstance(order, numbers.Integral):
            raise TypeError(f"orders must be an int or a sequence of ints, got {order!r}")
        if not 0 <= order <= n:
            raise ValueError(f"orders must be between 0 and the system's number of states ({n}), "
                             f"got {order}")
    return [int(order) for order in values], scalar


def balred(sys: control.StateSpace, orders, method: str = "truncate"):
    """Balanced reduction of a continuous- or discrete-time system, keeping its signal names.

    ``control.balred`` reduces every system as a continuous one and drops the names (see the
    module docstring). Here a continuous system is reduced by SLICOT's square-root balanced
    truncation (AB09MD, ``method="truncate"``) or singular perturbation approximation (AB09ND,
    ``method="matchdc"``, which keeps the DC gain); a discrete one by the same routines on its
    bilinear (Tustin) equivalent, mapped back (the map keeps the Hankel singular values, the
    stable/unstable split and the H-infinity norm exactly, so this is balanced reduction by the
    discrete Gramians: the reduced model is balanced in discrete time with the leading Hankel
    singular values, and ``"matchdc"`` keeps the gain at ``z = 1``). The unstable part (the
    eigenvalues with ``Re s >= 0``, or ``|z| >= 1``: integrators, flutter above the flutter
    speed) is kept whole and the stable part reduced, after Hsu and Hou's additive split.

    For the stable part, ``||G - G_r||_inf <= 2 (sigma_{r+1} + ... + sigma_n)`` (the Hankel
    singular values of the stable part; on the unit circle for a discrete system).

    Parameters
    ----------
    sys : control.StateSpace
        The system, continuous (``dt = 0``) or discrete (``dt > 0`` or True), n states.
    orders : int or sequence of int
        Order(s) of the reduced model(s), each between the unstable part's order and n. An order
        above the order of a minimal realisation of the stable part (plus the unstable part's)
        gives that smaller model (SLICOT's choice; logged at INFO).
    method : {"truncate", "matchdc"}
        Balanced truncation (the feedthrough kept; exact at infinite frequency, ``z = -1``), or
        the singular perturbation approximation (the DC gain kept).

    Returns
    -------
    control.StateSpace or list of control.StateSpace
        The reduced model (a list for a sequence of orders), of ``sys``'s time base and
        ``dt``, with its input and output names and its name; the states are new combinations,
        named ``x[i]``.

    Raises
    ------
    TypeError
        ``sys`` is not a ``control.StateSpace``, or ``orders`` not int(s).
    ValueError
        An order outside ``[0, n]`` or below the order of the unstable part, or an unknown
        ``method``.
    TimeBaseError
        (a TypeError) ``sys`` has an unspecified time base (``dt = None``).
    NoContinuousEquivalentError
        (a ValueError) A discrete ``sys`` with an eigenvalue at ``z = -1`` (no bilinear image).
    control.ControlSlycot
        (an ImportError) slycot is not installed: ``pip install aerowarp[control]``.
    """
    _check_statespace(sys)
    if method not in ("truncate", "matchdc"):
        raise ValueError(f"method must be 'truncate' or 'matchdc', got {method!r}")
    discrete = _is_discrete(sys, "balred")
    order_list, scalar = _orders(orders, sys.nstates)
    _require_slycot("balred")
    from slycot import ab09md, ab09nd

    (A, B, C, D), T = _design_matrices(sys, discrete)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    reduced = []
    for order in order_list:
        if n == 0:
            Ar, Br, Cr, Dr = A, B, C, D
        else:
            with warnings.catch_warnings(), aerowarp.blas_threads("cpu"):
                # SLICOT's warnings of a changed order: the checks below say it in our terms
                warnings.simplefilter("ignore")
                if method == "truncate":
                    nr, Ar, Br, Cr, ns, _ = ab09md("C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(),
                                                   alpha=0.0, nr=order, tol=0.0)
                    Dr = D
                else:
                    nr, Ar, Br, Cr, Dr, ns, _ = ab09nd("C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(),
                                                       D.copy(), alpha=0.0, nr=order, tol1=0.0, tol2=0.0)
            n_unstable = n - ns
            if order < n_unstable:
                boundary = "|z| >= 1" if discrete else "Re s >= 0"
                raise ValueError(f"orders: {order} is below the order of sys's unstable part, "
                                 f"{n_unstable} eigenvalues with {boundary}, which balred keeps whole: "
                                 f"ask for at least {n_unstable}")
            if nr < order:
                logger.info("balred: order %d asked, %d returned (the order of a minimal realisation "
                            "of the stable part, plus the %d unstable states)", order, nr, n_unstable)
            Ar, Br, Cr, Dr = (np.array(x, dtype=float, ndmin=2) for x in (Ar, Br, Cr, Dr))
            Br, Cr = Br.reshape(nr, m), Cr.reshape(p, nr)
        if discrete:
            Ar, Br, Cr, Dr = _discrete_image(Ar, Br, Cr, Dr, T, "the reduced model")
            # the Tustin scaling leaves discrete Gramians T Sigma and Sigma / T: a state scaled by
            # sqrt(T) makes both Sigma, the reduced model balanced in discrete time
            Br, Cr = Br / np.sqrt(T), Cr * np.sqrt(T)
        reduced.append(control.StateSpace(Ar, Br, Cr, Dr, sys.dt, inputs=sys.input_labels,
                                          outputs=sys.output_labels, name=sys.name))
    return reduced[0] if scalar else reduced


def minreal(sys: control.StateSpace, tol: float | None = None) -> control.StateSpace:
    """Minimal realisation (uncontrollable and unobservable states removed), keeping the signal
    names, the name and ``dt``.

    SLICOT's TB01PD, as ``control.minreal`` (which drops the names, and in 0.10.1 ``dt``). The
    criterion is algebraic, the same in either time base.

    Parameters
    ----------
    sys : control.StateSpace
        The system, of any time base.
    tol : float or None
        Rank tolerance (dimensionless): a reciprocal condition number below it counts as rank
        deficient, after scaling the system (None: SLICOT's default, ``n^2`` times the machine
        epsilon).

    Returns
    -------
    control.StateSpace
        The minimal system, with ``sys``'s input and output names, name and ``dt``; the states
        are new combinations, named ``x[i]``.

    Raises
    ------
    TypeError
        ``sys`` is not a ``control.StateSpace``, or ``tol`` not a number.
    ValueError
        ``tol`` is negative or not finite.
    control.ControlSlycot
        (an ImportError) slycot is not installed: ``pip install aerowarp[control]``.
    """
    _check_statespace(sys)
    if tol is not None:
        if isinstance(tol, bool) or not isinstance(tol, numbers.Real):
            raise TypeError(f"tol must be a number or None, not {type(tol).__name__}")
        if not (np.isfinite(tol) and tol >= 0):
            raise ValueError(f"tol must be a non-negative, finite number, got {tol!r}")
    _require_slycot("minreal")
    with aerowarp.blas_threads("cpu"):
        red = sys.minreal(0.0 if tol is None else float(tol))
    return control.StateSpace(red.A, red.B, red.C, red.D, sys.dt, inputs=sys.input_labels,
                              outputs=sys.output_labels, name=sys.name)


def _partition(P, n_measurements, n_controls):
    """Check the synthesis dimensions; the disturbance and performance counts (m1, p1)."""
    for value, name in ((n_measurements, "n_measurements"), (n_controls, "n_controls")):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be an int, not {type(value).__name__}")
    m, p = P.ninputs, P.noutputs
    if not 1 <= n_measurements <= p - 1:
        raise ValueError(f"n_measurements must be between 1 and P.noutputs - 1 = {p - 1} (the "
                         f"measurements are P's last n_measurements outputs, the performance outputs "
                         f"the others), got {n_measurements}")
    if not 1 <= n_controls <= m - 1:
        raise ValueError(f"n_controls must be between 1 and P.ninputs - 1 = {m - 1} (the controls are "
                         f"P's last n_controls inputs, the disturbances the others), got {n_controls}")
    if n_controls > p - n_measurements:
        raise ValueError(f"n_controls = {n_controls} exceeds P's {p - n_measurements} performance "
                         f"outputs (P.noutputs - n_measurements): D12 cannot have full column rank")
    if n_measurements > m - n_controls:
        raise ValueError(f"n_measurements = {n_measurements} exceeds P's {m - n_controls} disturbance "
                         f"inputs (P.ninputs - n_controls): D21 cannot have full row rank")
    return m - n_controls, p - n_measurements


def _named_loop(P, K, m1, p1, dt):
    """The controller with the plant's measurement and control names, and the closed loop."""
    K = control.StateSpace(K.A, K.B, K.C, K.D, dt, inputs=P.output_labels[p1:],
                           outputs=P.input_labels[m1:], name=f"{P.name}_controller")
    cl = P.lft(K)
    cl = control.StateSpace(cl.A, cl.B, cl.C, cl.D, dt, inputs=P.input_labels[:m1],
                            outputs=P.output_labels[:p1], name=f"{P.name}_closed_loop")
    return K, cl


def _shift_feedthrough(Ak, Bk, Ck, Dk, D22):
    """The controller for ``y = y0 + D22 u`` from one designed for ``y0`` (``u = K0 y0``)."""
    W = np.linalg.inv(np.eye(Dk.shape[0]) + Dk @ D22)
    BD = Bk @ D22 @ W
    return Ak - BD @ Ck, Bk - BD @ Dk, W @ Ck, W @ Dk


def _h2_discrete(P, m1, p1):
    """The discrete-time H2-optimal controller (over all proper controllers, ``u = K y``).

    With ``x+ = A x + B1 w + B2 u``, ``z = C1 x + D11 w + D12 u``, ``y = C2 x + D21 w + D22 u``:
    the control Riccati equation gives ``X``, ``F = -R^-1 (B2' X A + D12' C1)`` and
    ``F0 = -R^-1 (B2' X B1 + D12' D11)``, ``R = B2' X B2 + D12' D12``; the cost is the
    full-information optimum plus ``sum ||R^1/2 (u - F x - F0 w)||^2``, so the optimal ``u`` is
    ``F x_hat + F0 w_hat``, the estimates given ``y`` up to the present step: the filter Riccati
    equation gives ``Y``, ``S = C2 Y C2' + D21 D21'``, ``L = -(A Y C2' + B1 D21') S^-1`` and
    ``M = (F Y C2' + F0 D21') S^-1``, and with the predicted state as the controller's::

        A_K = A + B2 F + L C2 - B2 M C2,   B_K = B2 M - L,   C_K = F - M C2,   D_K = M

    (for ``D22 = 0``; ``D22`` is then folded in).
    """
    A, B, C, D = _matrices(P)
    B1, B2, C1, C2 = B[:, :m1], B[:, m1:], C[:p1], C[p1:]
    D11, D12, D21, D22 = D[:p1, :m1], D[:p1, m1:], D[p1:, :m1], D[p1:, m1:]
    try:
        X = sla.solve_discrete_are(A, B2, C1.T @ C1, D12.T @ D12, s=C1.T @ D12)
        Y = sla.solve_discrete_are(A.T, C2.T, B1 @ B1.T, D21 @ D21.T, s=B1 @ D21.T)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise ValueError(f"h2syn: no stabilising solution of the discrete Riccati equations ({error}); "
                         f"the H2 problem needs (A, B2) stabilisable, (C2, A) detectable, and "
                         f"[[A - z I, B2], [C1, D12]] of full column rank and [[A - z I, B1], [C2, "
                         f"D21]] of full row rank on the unit circle") from None
    R = B2.T @ X @ B2 + D12.T @ D12
    S = C2 @ Y @ C2.T + D21 @ D21.T
    F = -np.linalg.solve(R, B2.T @ X @ A + D12.T @ C1)
    F0 = -np.linalg.solve(R, B2.T @ X @ B1 + D12.T @ D11)
    L = -np.linalg.solve(S, C2 @ Y @ A.T + D21 @ B1.T).T
    M = np.linalg.solve(S, C2 @ Y @ F.T + D21 @ F0.T).T
    Ak = A + B2 @ F + L @ C2 - B2 @ M @ C2
    return _shift_feedthrough(Ak, B2 @ M - L, F - M @ C2, M, D22)


def h2syn(P: control.StateSpace, n_measurements: int, n_controls: int) -> control.StateSpace:
    """H2-optimal controller of a generalised plant, continuous or discrete, keeping the names.

    ``P`` maps ``[w; u]`` (disturbances, then the last ``n_controls`` inputs: controls) to
    ``[z; y]`` (performance outputs, then the last ``n_measurements`` outputs: measurements); the
    controller ``u = K y`` (positive feedback, as ``P.lft(K)``) minimises the H2 norm of the
    closed loop ``w -> z``. A continuous plant: SLICOT's SB10HD (``control.h2syn``), which needs
    ``D11 = 0`` (else every closed loop has an infinite H2 norm: refused here) and gives a
    strictly proper controller. A discrete plant: the discrete-time problem, by two discrete
    Riccati equations (scipy; no slycot needed), minimising ``sum over k of ||z[k]||^2`` for unit
    impulses in each ``w``; the optimal controller uses the current measurement (``D_K != 0``)
    and ``D11 != 0`` is allowed. (Designing on the bilinear equivalent would minimise another,
    frequency-weighted, norm: see the module docstring.)

    Parameters
    ----------
    P : control.StateSpace
        The generalised plant, continuous (``dt = 0``) or discrete (``dt > 0`` or True).
    n_measurements : int
        Number of measurements, P's last outputs (the controller's inputs).
    n_controls : int
        Number of controls, P's last inputs (the controller's outputs).

    Returns
    -------
    control.StateSpace
        The controller, of P's time base: inputs named as P's measurement outputs, outputs as
        P's control inputs, name ``"<P.name>_controller"``.

    Raises
    ------
    TypeError
        ``P`` is not a ``control.StateSpace``, or the counts are not ints.
    ValueError
        A count out of range (each at least 1; the disturbances at least as many as the
        measurements, the performance outputs at least as many as the controls), a continuous
        plant with ``D11 != 0``, or no stabilising Riccati solution (the problem's assumptions).
    TimeBaseError
        (a TypeError) ``P`` has an unspecified time base (``dt = None``).
    control.ControlSlycot
        (an ImportError) a continuous plant and slycot not installed: ``pip install
        aerowarp[control]``.
    """
    _check_statespace(P, "P")
    m1, p1 = _partition(P, n_measurements, n_controls)
    discrete = _is_discrete(P, "h2syn")
    if discrete:
        with aerowarp.blas_threads("cpu"):
            K = control.StateSpace(*_h2_discrete(P, m1, p1), P.dt)
    else:
        D11 = np.asarray(P.D)[:p1, :m1]
        if np.any(D11 != 0):
            raise ValueError("h2syn: a continuous plant with D11 != 0 (a direct feedthrough from the "
                             "disturbances to the performance outputs) has an infinite closed-loop H2 "
                             "norm: remove the feedthrough, or design in discrete time")
        _require_slycot("h2syn")
        with aerowarp.blas_threads("cpu"):
            K = control.h2syn(P, n_measurements, n_controls)
    return _named_loop(P, K, m1, p1, P.dt)[0]


def hinfsyn(P: control.StateSpace, n_measurements: int, n_controls: int, *,
            gamma_tol: float | None = None, gamma_max: float | None = None):
    """H-infinity-optimal controller of a generalised plant, continuous or discrete, keeping the
    names.

    ``P`` partitioned as in :func:`h2syn`; SLICOT's SB10AD (as ``control.hinfsyn``: bisection,
    then scanning) finds the least achievable closed-loop norm ``gamma`` of ``w -> z``, to a
    tolerance ``gamma_tol``, and a controller ``u = K y`` for it. A discrete plant is designed on
    its bilinear (Tustin) equivalent and the controller mapped back: exact, since the unit circle
    corresponds to the imaginary axis point for point and the map commutes with the loop (module
    docstring); the discrete closed loop's H-infinity norm on the unit circle is ``gamma``.

    At the optimum the central controller degenerates: a pole runs off to ``s = -infinity``
    (about ``-1e10`` with the default tolerance), which a discrete design shows as a controller
    pole at ``z = -1`` and a closed-loop pole a hair inside the unit circle there. For a
    controller to implement, ``gamma_tol=1e-2`` gives one with a norm at most about 1 % above the
    optimum and no such pole.

    The search starts, as ``control.hinfsyn``'s, at ``gamma = 1e100``: a bisection of about
    ``log2(1e100 / gamma)`` halvings (330 for gamma near 0.1), each with its Riccati equations,
    about 2 min for a 73-state Pazy plant on two cores against
    3 s once reduced to 12 states by :func:`balred` (the same gamma to 0.5 %). ``gamma_max``, any
    achievable norm (that of an :func:`h2syn` controller's loop, say), cuts the steps to tens
    (24 states: 0.3 s against 11 s).

    Parameters
    ----------
    P : control.StateSpace
        The generalised plant, continuous (``dt = 0``) or discrete (``dt > 0`` or True).
    n_measurements : int
        Number of measurements, P's last outputs (the controller's inputs).
    n_controls : int
        Number of controls, P's last inputs (the controller's outputs).
    gamma_tol : float or None
        SB10AD's GTOL (dimensionless), how close gamma comes to the optimum (None: ``sqrt(eps)``,
        as ``control.hinfsyn``). Observed: within about ``gamma_tol`` relative from the default
        start, within about ``gamma_tol * gamma_max`` from a given one.
    gamma_max : float or None
        Where the search for gamma starts (SB10AD's GAMMA): an upper bound, at least the least
        achievable closed-loop norm (None: 1e100, as ``control.hinfsyn``).

    Returns
    -------
    K : control.StateSpace
        The controller, of P's time base: inputs named as P's measurement outputs, outputs as
        P's control inputs, name ``"<P.name>_controller"``.
    CL : control.StateSpace
        The closed loop ``P.lft(K)`` from P's disturbance inputs to its performance outputs (their
        names), name ``"<P.name>_closed_loop"``.
    gamma : float
        Its H-infinity norm, the achieved gamma (SB10AD's; the continuous equivalent's for a
        discrete plant, the same number).
    rcond : numpy.ndarray
        SB10AD's reciprocal condition estimates (control and measurement transformations, X and Y
        Riccati equations), as ``control.hinfsyn``.

    Raises
    ------
    TypeError
        ``P`` is not a ``control.StateSpace``, or the counts are not ints.
    ValueError
        A count out of range (as :func:`h2syn`), ``gamma_tol`` outside ``[0, 1)``, ``gamma_max``
        not positive or below the least achievable norm, or a controller with a pole at
        ``s = 2/dt`` (no discrete-time form).
    TimeBaseError
        (a TypeError) ``P`` has an unspecified time base (``dt = None``).
    NoContinuousEquivalentError
        (a ValueError) A discrete ``P`` with an eigenvalue at ``z = -1``.
    control.ControlSlycot
        (an ImportError) slycot is not installed: ``pip install aerowarp[control]``.
    """
    _check_statespace(P, "P")
    m1, p1 = _partition(P, n_measurements, n_controls)
    if gamma_tol is not None:
        if isinstance(gamma_tol, bool) or not isinstance(gamma_tol, numbers.Real) or not 0 <= gamma_tol < 1:
            raise ValueError(f"gamma_tol must be a number in [0, 1) or None, got {gamma_tol!r}")
    if gamma_max is not None:
        if (isinstance(gamma_max, bool) or not isinstance(gamma_max, numbers.Real)
                or not (np.isfinite(gamma_max) and gamma_max > 0)):
            raise ValueError(f"gamma_max must be a positive, finite number or None, got {gamma_max!r}")
    discrete = _is_discrete(P, "hinfsyn")
    _require_slycot("hinfsyn")
    from slycot import sb10ad
    from slycot.exceptions import SlycotArithmeticError

    (A, B, C, D), T = _design_matrices(P, discrete)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    start = 1e100 if gamma_max is None else float(gamma_max)
    try:
        with aerowarp.blas_threads("cpu"):
            # job 3: bisection, then scanning (control.hinfsyn's)
            gamma, Ak, Bk, Ck, Dk, *_, rcond = sb10ad(
                n, m, p, n_controls, n_measurements, start, A, B, C, D, job=3,
                gtol=0.0 if gamma_tol is None else float(gamma_tol))
    except SlycotArithmeticError as error:
        if gamma_max is None:
            raise
        raise ValueError(f"hinfsyn: no admissible controller for gamma_max = {gamma_max:g} ({str(error).strip()}): "
                         f"it is below the least achievable norm, or the problem has none; raise "
                         f"gamma_max or leave it None") from error
    # SB10AD's search can end where a Riccati solution is ill-conditioned and return a
    # controller whose loop's norm is far above the gamma it reports (on a reduced Pazy plant:
    # gamma 0.91 for a loop of 2.40, an X-Riccati condition of 1e-17): the loop is checked in
    # the plant's own time base, and a gamma a step above is designed for directly (SLICOT's
    # job 4) until the two agree
    for _ in range(40):
        Kd = _discrete_image(Ak, Bk, Ck, Dk, T, "the controller") if discrete else (Ak, Bk, Ck, Dk)
        K, cl = _named_loop(P, control.StateSpace(*Kd, P.dt), m1, p1, P.dt)
        loop_norm = float(control.linfnorm(cl)[0])
        if loop_norm <= gamma * (1 + 1e-3):        # the norm's own accuracy near the optimum
            break
        gamma = gamma * (1 + max(gamma_tol or 0.0, 0.01))
        with aerowarp.blas_threads("cpu"):
            try:
                gamma, Ak, Bk, Ck, Dk, *_, rcond = sb10ad(n, m, p, n_controls, n_measurements, gamma, A, B, C, D,
                                                          job=4)
            except SlycotArithmeticError:
                continue
    else:
        raise RuntimeError(f"hinfsyn: SLICOT's controllers do not reach the norms they report (last: gamma "
                           f"{gamma:.6g}, the loop's norm {loop_norm:.6g}); the plant may be ill-conditioned: "
                           f"reduce it (balred) or scale its signals")
    return K, cl, float(gamma), np.asarray(rcond)
