"""Nonlinear static solution: Newton with adaptive load stepping and a limit on the rotation per step.

No line search: a step whose rotations exceed a bound is shortened, a load increment whose
iterations diverge is halved (see :func:`newton` for why).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse.linalg as spla

from .rotation import crv_rescale
from ._validate import as_array, check_bool, check_count, check_number
from .assembly import assembler
from .beam import Beam
from .exceptions import ConvergenceError
from .loads import Loads
from .state import BeamState
from .strains import check_strains

__all__ = ["solve_static", "newton"]

log = logging.getLogger(__name__)


def _rescale(q: np.ndarray) -> np.ndarray:
    q = q.reshape(-1, 6).copy()
    q[:, 3:] = crv_rescale(q[:, 3:])
    return q.ravel()


def newton(residual, q0: np.ndarray, free: np.ndarray, rtol: float, atol: float, dq_tol: float,
           max_iter: int, scale: float, max_rotation: float = 1.0):
    """Newton iterations on ``residual(q) -> (r_free, K_free)`` with a limit on the rotation.

    Full Newton steps, except that a step turning any node by more than ``max_rotation`` (rad) is
    scaled down to that; after each step CRVs longer than pi are replaced by their equivalents.
    No line search on the residual norm: for beams stiff in extension a good step often raises
    the axial residual by orders of magnitude before quadratic convergence sets in. Divergence is
    detected instead (a singular tangent, a non-finite step or residual, or a residual still
    above the first after four iterations), and the caller cuts the load increment.

    Parameters
    ----------
    residual : callable
        ``residual(q) -> (r, K)``: the residual (n_free,) in N and N m, and its sparse tangent
        (n_free, n_free), at the full dof vector ``q`` (n_dof,).
    q0 : (n_dof,) ndarray
        Start: displacements (m, G frame) and CRVs (rad, G frame), six per node.
    free : (n_free,) int ndarray
        Indices of the free dofs in ``q``.
    rtol, atol : float
        Residual tolerance ``atol + rtol * scale`` (infinity norm, N / N m). Converged when the
        residual is within it and the last step is within ``dq_tol``.
    dq_tol : float
        Step tolerance (infinity norm, m / rad).
    max_iter : int
        Newton steps at most.
    scale : float
        Force scale of the relative tolerance, N.
    max_rotation : float
        Largest rotation of a node in one step, rad.

    Returns
    -------
    q : (n_dof,) ndarray
        The last iterate.
    history : list of float
        Residual infinity norms, from the start's.
    converged : bool
        Never raises on non-convergence: the caller decides.
    """
    q = q0.copy()
    r, K = residual(q)
    history = [float(np.abs(r).max())]
    tol = atol + rtol * scale
    if history[0] <= tol:
        return q, history, True
    rot = (np.arange(q.size) % 6 >= 3)[free]
    for it in range(max_iter):
        try:
            dx = spla.splu(K.tocsc()).solve(-r)
        except RuntimeError:  # singular tangent
            return q, history, False
        if not np.all(np.isfinite(dx)):
            return q, history, False
        biggest = np.abs(dx[rot]).max() if rot.any() else 0.0
        if biggest > max_rotation:
            dx *= max_rotation / biggest
        q = q.copy()
        q[free] += dx
        q = _rescale(q)
        r, K = residual(q)
        history.append(float(np.abs(r).max()))
        if not np.isfinite(history[-1]) or (it >= 3 and history[-1] > history[0]):
            return q, history, False
        if history[-1] <= tol and np.abs(dx).max() <= dq_tol:
            return q, history, True
    return q, history, False


def solve_static(
    beam: Beam,
    tip_force=None,
    tip_moment=None,
    follower: bool = False,
    gravity=None,
    loads: Loads | None = None,
    initial: BeamState | None = None,
    n_load_steps: int = 1,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_iter: int = 25,
    min_step: float = 1e-4,
) -> BeamState:
    """Static equilibrium of a clamped beam under dead and follower loads.

    Newton's method (:func:`newton`: full steps limited to 1 rad of rotation per node, no line
    search) on load increments from the initial state's loads to the total; an increment whose
    iterations fail (diverge, or reach ``max_iter``) is halved and retried, a converged one
    doubles the next.

    Parameters
    ----------
    beam : the Beam.
    tip_force : (3,) N at the tip node: G frame, or the tip's section frame B if ``follower``.
    tip_moment : (3,) N m at the tip node, same frame rule.
    follower : whether ``tip_force`` and ``tip_moment`` follow the tip section.
    gravity : (3,) m/s^2, G frame, e.g. ``[0, 0, -9.81]``.
    loads : further Loads (any combination of nodal/distributed, dead/follower).
    initial : a state to start from, the undeformed beam by default. The load increments go
        from the initial state's loads (if any) to the total loads.
    n_load_steps : first number of load increments; failed increments are halved and
        successful ones grown, so this only sets the first step.
    rtol, atol : residual tolerance ``atol + rtol * |applied forces|`` (infinity norm, N / N m),
        plus a round-off floor of 1e-13 times the largest axial/shear stiffness; the last Newton
        step must also be below 1e-8 times the beam's size (m, rad). ``rtol > 0``, ``atol >= 0``.
    max_iter : Newton iterations per load increment, a positive integer.
    min_step : smallest load-factor increment before giving up, in (0, 1].

    Returns
    -------
    BeamState
        The equilibrium, with ``loads`` set to the total applied loads.

    Raises
    ------
    ConvergenceError
        If a load increment below ``min_step`` still fails; carries the residual history.
    ValueError, TypeError
        For an argument out of its range or of the wrong kind, naming it, before any work.

    Warns
    -----
    LargeStrainWarning
        If an axial or shear strain of the equilibrium exceeds
        ``structures.strains.STRAIN_LIMIT`` (the linear-elastic section law is a small-strain
        law; curvature and twist are not limited).
    """
    if not isinstance(beam, Beam):
        raise TypeError(f"beam must be a structures.Beam, got {type(beam).__name__}")
    if loads is not None and not isinstance(loads, Loads):
        raise TypeError(f"loads must be a structures.Loads, got {type(loads).__name__}")
    if initial is not None and not isinstance(initial, BeamState):
        raise TypeError(f"initial must be a structures.BeamState, got {type(initial).__name__}")
    follower = check_bool(follower, "follower")
    check_number(rtol, "rtol")
    check_number(atol, "atol", strict=False)
    max_iter = check_count(max_iter, "max_iter")
    check_number(min_step, "min_step", maximum=1.0)
    total = loads if loads is not None else Loads()
    if tip_force is not None or tip_moment is not None:
        tip = Loads.at_node(beam, beam.tip_node,
                            force=None if tip_force is None else as_array(tip_force, (3,), "tip_force"),
                            moment=None if tip_moment is None else as_array(tip_moment, (3,), "tip_moment"),
                            follower=follower)
        total = total + tip
    if gravity is not None:
        total = total + Loads(gravity=as_array(gravity, (3,), "gravity"))
    n_load_steps = check_count(n_load_steps, "n_load_steps")

    if initial is not None and initial.beam is not beam and initial.beam.n_dof != beam.n_dof:
        raise ValueError(f"initial state belongs to another beam ({initial.beam.n_dof} dofs, "
                         f"this beam has {beam.n_dof})")
    asm = assembler(beam)
    free = asm.free
    q = np.zeros(beam.n_dof) if initial is None else initial.q.copy()
    # round-off floor of the internal forces: eps times the largest sectional force stiffness
    floor = 1e-13 * float(np.abs(beam.stiffness[:, :3, :3]).max())

    # load path: from the loads the initial state is in equilibrium with, to the total
    start = initial.loads if initial is not None and initial.loads is not None else Loads()
    history: list[float] = []
    lam, dlam = 0.0, 1.0 / n_load_steps
    while lam < 1.0:
        target = min(1.0, lam + dlam)
        step_loads = start.scaled(1.0 - target) + total.scaled(target)
        # force scale of the tolerance: the applied loads' generalised forces at the undeformed state
        scale = float(np.abs(asm.static(np.zeros(beam.n_dof), step_loads, tangent=False).r).max())
        fn = lambda x, L=step_loads: (lambda a: (a.r, a.K))(asm.static(x, L))  # noqa: E731
        q_new, hist, ok = newton(fn, q, free, rtol, atol + floor, dq_tol=1e-8 * max(1.0, _size(beam)),
                                 max_iter=max_iter, scale=scale)
        history.extend(hist)
        if ok:
            q, lam = q_new, target
            dlam = min(2 * dlam, 1.0)
            log.debug("load factor %.4f converged in %d iterations", lam, len(hist) - 1)
        else:
            dlam /= 2
            if dlam < min_step:
                raise ConvergenceError(
                    f"static solve failed at load factor {lam:.4g} (increment below {min_step})", history
                )
    check_strains(beam, q, "static solve")
    return BeamState(beam, q, loads=total, residual_history=tuple(history))


def _size(beam: Beam) -> float:
    return float(np.ptp(beam.nodes, axis=0).max())
