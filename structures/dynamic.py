"""Nonlinear implicit time integration: the generalised-alpha method (Chung & Hulbert 1993).

The form of Arnold & Bruls (2007) for nonlinear second-order systems: the equations of motion hold
exactly at each new time, and an acceleration-like variable ``a`` carries the alpha weighting,

    (1 - am) a[n+1] + am a[n] = (1 - af) qdd[n+1] + af qdd[n]
    q[n+1]  = q[n] + h qd[n] + h^2 ((1/2 - beta) a[n] + beta a[n+1])
    qd[n+1] = qd[n] + h ((1 - gamma) a[n] + gamma a[n+1])
    r(q[n+1], qd[n+1], qdd[n+1], t[n+1]) = 0,

with am = (2 rho - 1)/(rho + 1), af = rho/(rho + 1), gamma = 1/2 + af - am,
beta = (gamma + 1/2)^2 / 4. ``rho_inf = 1`` dissipates nothing (the trapezoidal rule);
smaller values damp the highest frequencies, down to ``rho_inf = 0``. Second-order accurate.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, fields

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import assembler
from .beam import Beam
from ._validate import check_count, check_number
from .exceptions import ConvergenceError, ShapeError, SingularMatrixError
from .loads import Loads
from .state import BeamState

__all__ = ["GeneralizedAlpha", "mechanical_energy"]


def _rescale_rates(q: np.ndarray, *rates: np.ndarray):
    """Map CRVs with |psi| > pi to the equivalent shorter vector, rates through its Jacobian.

    (The second-order term of the map in the accelerations is left out: it only matters on the
    rare step where a node's rotation crosses pi.)
    """
    qn = q.reshape(-1, 6).copy()
    psi = qn[:, 3:]
    norm = np.linalg.norm(psi, axis=1)
    big = np.flatnonzero(norm > np.pi)
    out = [r.reshape(-1, 6).copy() for r in rates]
    for i in big:
        t = norm[i]
        e = psi[i] / t
        scale = 1.0 - 2.0 * np.pi / t
        jac = scale * np.eye(3) + (2.0 * np.pi / t) * np.outer(e, e)
        psi[i] = scale * psi[i]
        for r in out:
            r[i, 3:] = jac @ r[i, 3:]
    return (qn.ravel(), *[r.ravel() for r in out])


class _TangentMemory:
    """The factorised iteration matrix of the last step, with the state it stepped from and the
    state it produced (weak references): a later call from that state with that result as its
    ``guess`` starts from it. Pickles and copies as empty."""

    def __init__(self):
        self._slot = None

    def recall(self, state: BeamState, guess: BeamState | None):
        slot = self._slot
        if guess is None or slot is None or slot[0]() is not state or slot[1]() is not guess:
            return None
        return slot[2]

    def keep(self, state: BeamState, result: BeamState, lu) -> None:
        self._slot = (weakref.ref(state), weakref.ref(result), lu)

    def __reduce__(self):
        return (_TangentMemory, ())


@dataclass(frozen=True)
class GeneralizedAlpha:
    """Generalised-alpha integrator of a beam's nonlinear equations of motion.

    Newton's method on the new accelerations, modified: the iteration matrix
    ``S = M + gamma h c C + beta h^2 c K`` (``c = (1 - af) / (1 - am)``) is built and factorised
    at the first iterate and kept for the next updates while each cuts the residual (infinity
    norm) to at most ``tangent_refresh`` times the one before; an update of a kept matrix that
    does not is taken back and redone by Newton from where it started, and while Newton's own
    updates contract less than that (before its quadratic convergence) a matrix is built at
    every iterate. Iterations with a kept matrix evaluate the residual alone. A later call for
    the same step (``guess``) starts from the matrix of the earlier one. The answer meets the
    same tolerance either way.

    Parameters
    ----------
    beam : the Beam.
    dt : time step, s.
    rho_inf : spectral radius at infinite frequency, in [0, 1]; 1 adds no numerical damping.
    rtol : Newton tolerance on the residual, relative to the larger of the applied loads and the
        inertia forces (N), plus a round-off floor of 1e-14 times the largest axial/shear
        stiffness; positive.
    max_iter : Newton iterations per step, a positive integer.
    damping : optional (n_free, n_free) structural damping matrix (N s/m), added as ``D qd``.
    tangent_refresh : in [0, 1): the contraction of the residual per update that keeps the
        iteration matrix (see above); 0 builds it at every iterate (Newton's method).
    """

    beam: Beam
    dt: float
    rho_inf: float = 0.9
    rtol: float = 1e-9
    max_iter: int = 25
    damping: object = None
    tangent_refresh: float = 0.1

    def __post_init__(self):
        if not isinstance(self.beam, Beam):
            raise TypeError(f"beam must be a structures.Beam, got {type(self.beam).__name__}")
        check_number(self.dt, "dt")
        check_number(self.rho_inf, "rho_inf", strict=False, maximum=1.0)
        check_number(self.rtol, "rtol")
        check_count(self.max_iter, "max_iter")
        check_number(self.tangent_refresh, "tangent_refresh", strict=False)
        if not self.tangent_refresh < 1.0:
            raise ValueError(f"tangent_refresh must be in [0, 1), got {self.tangent_refresh}")
        if self.damping is not None:
            n = self.beam.free_dofs.size
            if np.shape(self.damping) != (n, n):
                raise ShapeError(f"damping must have shape ({n}, {n}) (the free dofs), got {np.shape(self.damping)}")
        object.__setattr__(self, "_memory", _TangentMemory())

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """(alpha_m, alpha_f, gamma, beta)."""
        rho = self.rho_inf
        am = (2 * rho - 1) / (rho + 1)
        af = rho / (rho + 1)
        gamma = 0.5 + af - am
        return am, af, gamma, 0.25 * (gamma + 0.5) ** 2

    def _residual(self, q, qd, qdd, loads):
        a = assembler(self.beam).dynamic(q, qd, qdd, loads)
        if self.damping is None:
            return a.r, a.K, a.C, a.M
        free = self.beam.free_dofs
        return a.r + self.damping @ qd[free], a.K, a.C + self.damping, a.M

    def _linearised(self, q, qd, qdd, loads, c_damping: float, c_stiffness: float):
        """Residual, inertia force ``M qdd`` (n_free,) and the factorised iteration matrix."""
        r, K, C, M = self._residual(q, qd, qdd, loads)
        if self.damping is None:
            # K, C and M share one structure: the sum of sparse matrices, entry by entry
            S = sp.csr_matrix(((M.data + c_damping * C.data) + c_stiffness * K.data, M.indices.copy(),
                               M.indptr.copy()), shape=M.shape)
            S.eliminate_zeros()
        else:
            S = M + c_damping * C + c_stiffness * K
        try:
            lu = spla.splu(S.tocsc())
        except RuntimeError as err:  # SuperLU's "Factor is exactly singular"
            raise SingularMatrixError(f"the iteration matrix is singular ({err})") from err
        return r, M @ qdd[self.beam.free_dofs], lu

    def _residual_only(self, q, qd, qdd, loads):
        r, inertia = assembler(self.beam).dynamic_residual(q, qd, qdd, loads)
        if self.damping is not None:
            r = r + self.damping @ qd[self.beam.free_dofs]
        return r, inertia

    def initial(self, state: BeamState, loads: Loads | None = None, time: float = 0.0) -> BeamState:
        """The state with accelerations consistent with its loads (``M qdd = -r(q, qd, 0)``).

        Parameters
        ----------
        state : BeamState
            Displacements, rotations and velocities to start from (its accelerations are
            replaced).
        loads : Loads or None
            Loads at the start; None takes the state's.
        time : float
            s, the time of the returned state.

        Returns
        -------
        BeamState
            With ``qdd`` and ``accel`` set to the consistent accelerations.
        """
        loads = loads if loads is not None else state.loads
        free = self.beam.free_dofs
        r, _, _, M = self._residual(state.q, state.qd, np.zeros(self.beam.n_dof), loads)
        qdd = np.zeros(self.beam.n_dof)
        massive = np.flatnonzero(np.abs(M.diagonal()) > 0)
        if massive.size:
            # massless dofs carry no inertia: their accelerations start at zero
            Mm = M[massive][:, massive]
            qdd[free[massive]] = spla.spsolve(Mm.tocsc(), -r[massive])
        return BeamState(self.beam, state.q, state.qd, qdd, loads=loads, time=time, accel=qdd)

    def step(self, state: BeamState, loads: Loads | None = None,
             guess: BeamState | None = None, clamp=None) -> BeamState:
        """Advance ``state`` by one step under ``loads`` (applied at the new time).

        Pure: ``state`` is not changed, so a coupled code may call it again from the same state
        with updated loads (sub-iterations of a strong coupling). ``guess``, the result of such an
        earlier call for the same step, starts Newton from its accelerations instead of those of
        ``state`` (fewer iterations when the loads changed little), and, if it was the last
        call from ``state``, with its iteration matrix. The answer depends only on the arguments
        (and on which earlier call made ``guess``), so a resumed run repeats its history.

        Parameters
        ----------
        state : BeamState
            The state at time ``t`` (from :meth:`initial` or an earlier step).
        loads : Loads or None
            The loads at ``t + dt`` (None: no loads).
        guess : BeamState, optional
            An earlier result of this step (same beam, time ``t + dt``) to start Newton from.
        clamp : (6,) array_like, optional
            The clamped node's dofs at ``t + dt`` (m, rad; G): a prescribed motion of the
            support (a tunnel mount turning the root). Its rates are those of the integrator's
            kinematics from the clamp's earlier dofs, so the elements at the clamp feel its
            motion's inertia (all of it, geometrically exact). None: its motion goes on from the
            state's (a clamp at rest stays there).

        Returns
        -------
        BeamState
            The state at ``t + dt``, with ``loads`` and the residual history of the step.

        Raises
        ------
        ConvergenceError
            If Newton's method, restarted with halved updates, does not converge in
            ``max_iter`` iterations; SingularMatrixError if an iteration matrix is singular.
        """
        am, af, gamma, beta = self.coefficients
        h = self.dt
        c = (1 - af) / (1 - am)
        free = self.beam.free_dofs
        q0, v0, qdd0, a0 = state.q, state.qd, state.qdd, state.accel
        if guess is not None and (guess.beam.n_dof != self.beam.n_dof
                                  or abs(guess.time - (state.time + h)) > 1e-9 * max(h, abs(guess.time))):
            raise ValueError("guess must be a result of this step (same beam, time t + dt)")
        x = (qdd0 if guess is None else guess.qdd).copy()  # unknown: the new accelerations
        root = 6 * self.beam.clamped_node + np.arange(6)
        if clamp is not None:
            # the clamp's acceleration unknown that puts it at the prescribed dofs
            target = np.asarray(clamp, dtype=float)
            if target.shape != (6,) or not np.all(np.isfinite(target)):
                raise ValueError(f"clamp must be the clamped node's 6 dofs (finite), got shape {target.shape}")
            a_clamp = (target - q0[root] - h * v0[root] - h * h * (0.5 - beta) * a0[root]) / (beta * h * h)
            x[root] = ((1 - am) * a_clamp - af * qdd0[root] + am * a0[root]) / (1 - af)

        def kinematics(x):
            a1 = (af * qdd0 - am * a0 + (1 - af) * x) / (1 - am)
            v1 = v0 + h * ((1 - gamma) * a0 + gamma * a1)
            q1 = q0 + h * v0 + h * h * ((0.5 - beta) * a0 + beta * a1)
            return q1, v1, a1

        history = []
        # force scales: the applied loads and the inertia forces (which balance the elastic ones
        # in a free vibration); the floor is the round-off of the internal forces
        load_scale = _load_scale(self.beam, loads)
        floor = 1e-14 * float(np.abs(self.beam.stiffness[:, :3, :3]).max())
        weights = (gamma * h * c, beta * h * h * c)

        def linearised(q1, v1, x):
            try:
                return self._linearised(q1, v1, x, loads, *weights)
            except SingularMatrixError as err:
                raise SingularMatrixError(f"generalised-alpha step at t = {state.time + h:.6g} s: {err}",
                                          history) from err

        def converged(r, inertia) -> bool:
            norm = float(np.abs(r).max())
            history.append(norm)
            return norm <= self.rtol * max(load_scale, float(np.abs(inertia).max())) + floor

        newton = self.tangent_refresh == 0
        lu = None if newton else self._memory.recall(state, guess)
        kept = lu is not None       # the last update's matrix was not built where it started
        previous = None             # (x, norm) of the iterate the last update started from
        start = x
        for _ in range(self.max_iter):
            q1, v1, a1 = kinematics(x)
            if lu is None or newton:
                r, inertia, lu = linearised(q1, v1, x)
                built = True
            else:
                r, inertia = self._residual_only(q1, v1, x, loads)
                built = False
            if converged(r, inertia):
                return self._result(state, loads, lu, q1, v1, x, a1, history)
            norm = history[-1]
            if not np.isfinite(norm):
                break
            if not built and previous is not None and norm > self.tangent_refresh * previous[1]:
                # the last update contracted too little. A kept matrix's: take it back and
                # redo it by Newton from where it started. Newton's own (not yet quadratic):
                # build the matrix here. (A point's residual is the same bit for bit whichever
                # function evaluates it.)
                if kept:
                    x, norm = previous
                    q1, v1, _ = kinematics(x)
                r, inertia, lu = linearised(q1, v1, x)
                built = True
            kept = not built
            previous = (x, norm)
            x = x.copy()
            x[free] += lu.solve(-r)

        # the iteration failed (Newton's too, from some states of a beam stiff in extension,
        # where an update overshoots and the next one more): again from the start, by Newton
        # with each update halved until it lowers the residual
        x = start
        for _ in range(self.max_iter):
            q1, v1, a1 = kinematics(x)
            r, inertia, lu = linearised(q1, v1, x)
            if converged(r, inertia):
                return self._result(state, loads, lu, q1, v1, x, a1, history)
            norm, dx, t = history[-1], lu.solve(-r), 1.0
            for _ in range(12):
                trial = x.copy()
                trial[free] += t * dx
                q1, v1, _ = kinematics(trial)
                if float(np.abs(self._residual_only(q1, v1, trial, loads)[0]).max()) < norm:
                    break
                t *= 0.5
            x = trial
        raise ConvergenceError(f"generalised-alpha step at t = {state.time + h:.6g} s did not converge", history)

    def _result(self, state, loads, lu, q1, v1, x, a1, history) -> BeamState:
        q1, v1, x, a1 = _rescale_rates(q1, v1, x, a1)
        result = BeamState(self.beam, q1, v1, x, loads=loads, time=state.time + self.dt, accel=a1,
                           residual_history=tuple(history))
        self._memory.keep(state, result, lu)
        return result


def _load_scale(beam: Beam, loads: Loads | None) -> float:
    """Largest applied generalised force at the undeformed state (N, N m): the residual there,
    from the loads' generalised forces alone when they are all there is."""
    if loads is None:
        return 0.0
    others = (getattr(loads, f.name) for f in fields(loads) if f.name != "generalized")
    if all(v is None for v in others):
        return 0.0 if loads.generalized is None else float(np.abs(loads.generalized[beam.free_dofs]).max())
    return float(np.abs(assembler(beam).static(np.zeros(beam.n_dof), loads, tangent=False).r).max())


def mechanical_energy(state: BeamState) -> tuple[float, float]:
    """Kinetic and strain energy of a state.

    Parameters
    ----------
    state : BeamState
        Its dofs and velocities (``q``, ``qd``) are used.

    Returns
    -------
    kinetic, strain : float
        J.
    """
    a = assembler(state.beam).dynamic(state.q, state.qd, np.zeros(state.beam.n_dof), None)
    return a.kinetic_energy, a.strain_energy
