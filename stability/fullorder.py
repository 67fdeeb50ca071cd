"""The full-order linear aeroelastic model as the arbiter of its reduced ones: a-posteriori
error estimates of a reduced model's eigenvalues, and the exact full-order eigenvalues.

The coupled discrete system (:func:`~stability.statespace.couple`) is the modal structure under
the trapezoidal rule, ``E s[k+1] = F s[k] + G (Q[k] + Q[k+1])`` with ``s = [eta, eta']``,
driven by the aerodynamic modal forces ``Q = H(z) s``, ``H(z) = C (zI - A)^{-1} B + D`` (the
aerodynamic system's structural inputs and modal-force outputs). Its eigenvalues other than
those of the aerodynamics alone are the roots of the small nonlinear eigenvalue problem::

    T(z) s = 0,    T(z) = z E - F - (1 + z) G H(z)          (2 n_modes square)

which needs only the transfer function of the aerodynamics, never its state matrix: for the
full-order linear UVLM (about 10^4 states on the Pazy wing) ``H(z) s`` costs one solve
``(zI - A)^{-1} B s`` through its structured operator (:meth:`aerowarp.LinearSystem.solve_shifted`).

- **Error estimate.** A reduced model's coupled eigenpair ``(z, v)`` and left eigenvector ``w``
  satisfy ``T_r(z) s = 0`` for its own ``H_r``. One Newton step of the full problem from it is
  ``dz = (1 + z) y^H G (H(z) - H_r(z)) s / (w^H v)`` with ``y^H = w_s^H S^{-1}``
  (``S = E - G D_s``, ``w_s`` the structural part of ``w``; ``T = S N`` for the Schur
  complement ``N`` of the coupled state matrix, whose left null vector ``w_s`` is, and
  ``w^H v = w_s^H N'(z) s``). ``H(z) s`` is one full-order solve per mode and ``H_r(z) s``
  comes from the eigenvector itself (``C_r x_a + D s``), so the estimate of all the structural
  modes costs ``n_modes`` solves. The continuous-time correction ``dlambda = log(1 + dz / z) / dt``
  is the estimate; ``|dlambda| / |lambda|`` bounds the error of the damping ratio to first order.
- **Exact eigenvalues.** :func:`full_order_eigenvalues` solves ``T(z) s = 0`` from each reduced
  eigenvalue by the secant method on the eigenvalue of ``S^{-1} T(z)`` nearest zero, with the
  first step the Newton estimate above (``2 n_modes`` solves an iteration).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .flutter import select_structural_modes
from .linear import newmark_discrete

__all__ = ["RomError", "FullOrderModes", "estimate_rom_error", "full_order_eigenvalues", "solve_full_order",
           "gust_response_error", "response_errors", "ResponseCheck"]

#: Modes damped more than this (damping ratio), or to less than half in one step, are left out
#: of the error estimate and control.
MAX_ESTIMATED_DAMPING = 0.5

#: The largest growth ``|z|^-L`` of the wake's resolvent terms over its L rows at which the
#: full-order model is evaluated (beyond it, cancellation of large terms loses the digits).
MAX_WAKE_GROWTH = 1e8

#: A mode whose damping-error estimate is within this share of its own damping ratio needs no
#: more accuracy (its sign and first digit are settled).
RELATIVE_DAMPING_TOL = 0.1

#: The largest rounding (relative to the largest response of an output to an input over the
#: points) that a reduced model's response may carry as a sum over its eigenvectors; beyond it
#: the response is solved from the Schur form instead (:meth:`ResponseCheck.reduced`).
MODAL_ROUNDING_TOL = 1e-6


@dataclass(frozen=True)
class RomError:
    """A-posteriori error estimate of a linear model's reduced aerodynamics, per structural mode.

    Attributes
    ----------
    eigenvalues : (n,) complex, rad/s
        The reduced coupled model's structural eigenvalues (upper half plane, by frequency).
    corrections : (n,) complex, rad/s
        The first-order change of each toward the full-order model's (one Newton step of the
        full problem, see the module docstring).
    indices : (n,) int
        Their positions in the coupled system's ``eigenvalues``.
    tol : float or None
        The tolerance the reduction was grown to (damping-ratio units), None if none.
    enrichments : int
        Rounds of tangential directions the error control added.
    n_states : int
        Aerodynamic states of the reduced model.
    balance_bound : float or None
        The balanced truncation's a-priori bound (``2 sum`` of the discarded Hankel singular
        values over the largest), None without that stage.
    gust_error : float or None
        The gust input's frequency-response error (every output's largest error over its
        largest full-order response) at check frequencies between and around the structural
        ones (:func:`gust_response_error`), None without a gust input or error control.
    """

    eigenvalues: np.ndarray
    corrections: np.ndarray
    indices: np.ndarray
    tol: float | None = None
    enrichments: int = 0
    n_states: int = 0
    balance_bound: float | None = None
    gust_error: float | None = None

    @property
    def damping_error(self) -> np.ndarray:
        """(n,) ``|dlambda| / |lambda|``: a first-order bound of each mode's damping-ratio error."""
        return np.abs(self.corrections) / np.maximum(np.abs(self.eigenvalues), 1e-300)

    @property
    def frequency_error_hz(self) -> np.ndarray:
        """(n,) Hz, the estimated frequency error of each mode."""
        return np.abs(self.corrections.imag) / (2 * np.pi)

    @property
    def max_damping_error(self) -> float:
        return float(self.damping_error.max(initial=0.0))

    @property
    def damping(self) -> np.ndarray:
        """(n,) the reduced model's damping ratios of the modes."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), 1e-300)

    @property
    def within_tolerance(self) -> np.ndarray:
        """(n,) bool: each mode's estimate is at most ``tol`` or a tenth of its own damping
        ratio (``RELATIVE_DAMPING_TOL``: a well-damped mode needs no more than the sign and the
        first digit of its damping, which also keeps a crossing located by interpolation
        between two speeds within a tenth of their gap; all True without a tolerance)."""
        if self.tol is None:
            return np.ones(self.eigenvalues.shape, dtype=bool)
        return self.damping_error <= np.maximum(self.tol, RELATIVE_DAMPING_TOL * np.abs(self.damping))

    @property
    def converged(self) -> bool:
        """Whether every mode is :attr:`within_tolerance` (the gust's response is judged by
        the reduction against ``LinearSettings.gust_tol``)."""
        return bool(np.all(self.within_tolerance))

    def at(self, indices) -> np.ndarray:
        """The damping-error estimate of the coupled eigenvalues ``indices`` (NaN for one that is
        not a structural mode of the estimate).

        Parameters
        ----------
        indices : array of int
            Positions in the coupled system's ``eigenvalues``.
        """
        lookup = dict(zip(self.indices.tolist(), self.damping_error.tolist()))
        return np.array([lookup.get(int(i), np.nan) for i in np.atleast_1d(indices)])


def _wake_rows(full) -> int:
    """The longest wake (rows) of a full-order aerodynamic system (1 if it has none)."""
    operator = full.A
    while not hasattr(operator, "wake_shapes") and hasattr(operator, "inner"):
        operator = operator.inner
    return max((l for l, _ in getattr(operator, "wake_shapes", ())), default=1)


def _resolvable(z, full) -> np.ndarray:
    """Where the full-order resolvent can be evaluated to working accuracy: the wake's terms
    grow as ``|z|^-L`` (L its rows) and cancel in the result, so a point that decays by more
    than ``MAX_WAKE_GROWTH`` over the wake's length (or to less than half in one step) is left
    out."""
    r = np.abs(np.asarray(z))
    with np.errstate(divide="ignore"):
        growth = -_wake_rows(full) * np.log(np.maximum(r, 1e-300))
    return (r > 0.5) & (growth < np.log(MAX_WAKE_GROWTH))


def _structural_pieces(structure, aero_D: np.ndarray, dt: float):
    """E, F, G of the trapezoidal modal structure and ``S^{-1}`` applied later: S = E - G D_s."""
    n = structure.n_modes
    E, F, G = newmark_discrete(structure.M, structure.C, structure.K, dt)
    S = E - G @ np.asarray(aero_D)[:n, :2 * n]
    return E, F, G, S


def _full_response(full, n: int, z, s: np.ndarray):
    """``H(z) s`` (n, m) of the full-order aerodynamics and the states ``(zI - A)^{-1} B s``
    (z one shift, or one per column of s)."""
    B = np.asarray(full.B)[:, :2 * n]
    x = full.solve_shifted(z, B @ s)
    return np.asarray(full.C)[:n] @ x + np.asarray(full.D)[:n, :2 * n] @ s, x


def estimate_rom_error(full, structure, system, tol: float | None = None, enrichments: int = 0,
                       balance_bound: float | None = None, keep_states: bool = False,
                       gust_error: float | None = None):
    """The error estimate of a coupled reduced model's structural eigenvalues against the
    full-order aerodynamics (``n_modes`` full-order solves).

    Parameters
    ----------
    full : the full-order aerodynamic system (``A``, ``B``, ``C``, ``D``, ``dt``,
        ``solve_shifted``): the projected linear UVLM of the same model.
    structure : ModalStructure.
    system : AeroelasticSystem, the coupled reduced model.
    tol, enrichments, balance_bound, gust_error : recorded in the result.
    keep_states : also return each mode's point z and full-order state ``(zI - A)^{-1} B s``
        (the error control's new directions).

    Returns
    -------
    RomError, or ``(RomError, (points (n,), states (n_full, n)))`` with ``keep_states``.
    """
    n, na, dt = structure.n_modes, system.n_aero, system.dt
    z_all, w_all, v_all = system.eigen_left()
    lam_all = system.eigenvalues
    # the structural modes, then those of them the estimate can judge: the lightly damped ones
    # (those that can flutter); a heavily damped one decays within a few steps, where the
    # wake's resolvent (powers of 1/z) is ill-conditioned. Choosing the n modes among the
    # judgeable eigenvalues instead let a spurious aerodynamic pole of little structural share
    # stand in for a mode damped beyond the limit (the Pazy's first bending mode at 68 m/s,
    # 0.25 deg, damping ratio 0.55: a pole of share 0.02 took its place, and the error control
    # spent its eight rounds on it)
    structural = select_structural_modes(lam_all, v_all, slice(na, na + 2 * n), n, w_all)
    lam = lam_all[structural]
    damping = -lam.real / np.maximum(np.abs(lam), 1e-300)
    idx = structural[(damping < MAX_ESTIMATED_DAMPING) & _resolvable(z_all[structural], full)]
    E, F, G, S = _structural_pieces(structure, system.aero_D, dt)
    Ca, Ds = system.aero_C[:n], system.aero_D[:n, :2 * n]
    z, v, w = z_all[idx], v_all[:, idx], w_all[:, idx]
    s, xa = v[na:na + 2 * n], v[:na]
    # all the modes' full-order solves together, each at its own z
    h_full, states = _full_response(full, n, z, s)
    h_rom = Ca @ xa + Ds @ s
    y = np.linalg.solve(S.conj().T, w[na:na + 2 * n])
    dz = (1 + z) * np.einsum("ij,ij->j", y.conj(), G @ (h_full - h_rom)) / np.einsum("ij,ij->j", w.conj(), v)
    corrections = np.log1p(dz / z) / dt
    error = RomError(lam_all[idx], corrections, idx, tol, enrichments, na, balance_bound, gust_error)
    return (error, (z, states)) if keep_states else error


class ResponseCheck:
    """The full-order responses of a system to some inputs at check points, kept to judge
    successive reduced models against: each point's full-order solve is done once (with the
    other inputs' at the same point, in one batched solve), however many models are checked
    there.

    Parameters
    ----------
    full : the full-order aerodynamic system (``B``, ``C``, ``D``, ``dt``, ``solve_shifted``).
    inputs : sequence of (column, rate column or None)
        Each input: a column of ``B``; with a rate column, a deflection whose rate is that
        column, formed as the linear models do, ``(1 - z^-1) / dt`` times it (a control
        surface).
    rows : slice or index array
        The outputs held.
    """

    def __init__(self, full, inputs, rows=slice(None)):
        self.full = full
        self.inputs = [(int(c), None if r is None else int(r)) for c, r in inputs]
        self.rows = rows
        self._index: dict = {}          # point -> position in the stored responses
        self._h: list = []              # per point: (q, p) full-order outputs
        self._x: list = []              # per point: (n_full, p) full-order states

    def directions(self, points) -> np.ndarray:
        """(n_inputs, p, m) the input vectors at ``points`` (one column per input and point)."""
        points = np.asarray(points, dtype=complex)
        U = np.zeros((np.asarray(self.full.B).shape[1], len(self.inputs), points.size), dtype=complex)
        for i, (column, rate) in enumerate(self.inputs):
            U[column, i] = 1.0
            if rate is not None:
                U[rate, i] = (1.0 - 1.0 / points) / self.full.dt
        return U

    def full_order(self, points, states: bool = True):
        """The full-order outputs (q, p, m) and states (n_full, p, m; None without ``states``)
        at ``points``, solved for the points not seen before (all inputs of all new points in
        one batched solve)."""
        points = np.asarray(points, dtype=complex)
        new = [z for z in dict.fromkeys(points.tolist()) if z not in self._index]
        if new:
            z_new = np.array(new, dtype=complex)
            p, m = len(self.inputs), z_new.size
            U = self.directions(z_new).transpose(0, 2, 1).reshape(-1, m * p)   # point major
            x = self.full.solve_shifted(np.repeat(z_new, p), np.asarray(self.full.B) @ U)
            h = np.asarray(self.full.C)[self.rows] @ x + np.asarray(self.full.D)[self.rows] @ U
            for k, z in enumerate(new):
                self._index[z] = len(self._h)
                self._h.append(h[:, k * p:(k + 1) * p])
                self._x.append(x[:, k * p:(k + 1) * p])
        at = [self._index[z] for z in points.tolist()]
        return (np.stack([self._h[k] for k in at], axis=-1),
                np.stack([self._x[k] for k in at], axis=-1) if states else None)

    def reduced(self, rom, points, inputs=None) -> np.ndarray:
        """The reduced model's outputs (q, p, m) at ``points`` (p the ``inputs``, positions in
        the check's, default all): a sum over the eigenvectors of its A (one eigendecomposition
        for all points), or, where that sum's rounding could exceed ``MODAL_ROUNDING_TOL`` of
        the response (ill-conditioned eigenvectors, terms that cancel), one Schur form and a
        triangular solve a point. numpy's ``eig`` works without the interpreter's lock, so the
        check runs beside another thread's work (``eigvals`` and scipy's ``schur`` hold it)."""
        points = np.asarray(points, dtype=complex)
        U = self.directions(points)
        if inputs is not None:
            U = U[:, list(inputs)]
        A_r = np.asarray(rom.A, dtype=float)
        B, C = np.asarray(rom.B), np.asarray(rom.C)[self.rows]
        fed = np.einsum("qi,ipm->qpm", np.asarray(rom.D)[self.rows], U)
        h = _modal_response(A_r, B, C, U, points, fed)
        return h if h is not None else _schur_response(A_r, B, C, U, points) + fed

    def errors(self, rom, points, states: bool = True, inputs=None) -> list:
        """Per input: the relative error of ``rom``'s response at each of ``points`` (per output,
        the largest error over the points over the largest full-order response there; each
        point's share of it), its largest, and the full-order states at the points.

        Parameters
        ----------
        rom : the reduced system (``A``, ``B``, ``C``, ``D``).
        points : (m,) complex z.
        states : bool
            Return the states (else None in their place; :meth:`full_order` gives those of
            chosen points).
        inputs : sequence of int or None
            The inputs judged (positions in the check's; default all); the full-order solves
            at new points are done for all of them.

        Returns
        -------
        list of (error per point (m,), the largest over the points, full-order states
        (n_full, m) or None), one per input.
        """
        h_full, x = self.full_order(points, states)
        inputs = range(len(self.inputs)) if inputs is None else list(inputs)
        h_rom = self.reduced(rom, points, inputs)
        out = []
        for k, i in enumerate(inputs):
            scale = np.maximum(np.abs(h_full[:, i]).max(axis=1, keepdims=True), 1e-300)
            per_point = (np.abs(h_rom[:, k] - h_full[:, i]) / scale).max(axis=0)
            out.append((per_point, float(per_point.max(initial=0.0)), None if x is None else x[:, i]))
        return out


    def errors_each(self, roms, points, inputs) -> list:
        """:meth:`errors` of several reduced models, each for its own input (``roms[k]`` for
        ``inputs[k]``), the full-order solves at new points shared: (error per point, largest)
        a model.

        Parameters
        ----------
        roms : sequence of reduced systems.
        points : (m,) complex z.
        inputs : sequence of int, positions in the check's inputs, one a model.
        """
        self.full_order(points, states=False)          # the new points, all inputs together
        return [self.errors(rom, points, states=False, inputs=[i])[0][:2] for rom, i in zip(roms, inputs)]


def response_errors(full, rom, points, inputs, rows=slice(None)) -> list:
    """:func:`gust_response_error` of several inputs at once: one batched full-order solve (its
    factors shared by the inputs at each point) and one Schur form of the reduced model
    (:class:`ResponseCheck`, which keeps the full-order responses for more models).

    Parameters
    ----------
    full, rom : the full-order and reduced aerodynamic systems.
    points : (m,) complex z.
    inputs : sequence of (column, rate column or None).
    rows : the outputs held.

    Returns
    -------
    list of (error per point (m,), the largest over the points, full-order states (n_full, m)),
    one per input.
    """
    return ResponseCheck(full, inputs, rows).errors(rom, points)


def gust_response_error(full, rom, points, column: int, rows=slice(None), rate_column: int | None = None):
    """Relative error of a reduced model's response to one input (``column``, e.g. the gust) at
    ``points`` (complex z), against the full-order model's: per output (of ``rows``), the
    largest error over the points over the largest full-order response there; each point's
    share of it. With ``rate_column``, the input is a deflection whose rate is that column,
    formed as the linear models do, ``(1 - z^-1) / dt`` times it (a control surface).

    Returns
    -------
    (error per point (m,), the largest over the points, full-order states (n_full, m))
    """
    return response_errors(full, rom, points, [(column, rate_column)], rows)[0]


@dataclass(frozen=True)
class FullOrderModes:
    """The full-order coupled eigenvalues of a linear model's structural modes.

    Attributes
    ----------
    eigenvalues : (n,) complex, rad/s, continuous time.
    rom_eigenvalues : (n,) complex, rad/s, the reduced model's they were started from.
    iterations : (n,) int, secant iterations (each ``2 n_modes`` full-order solves).
    residuals : (n,) the smallest eigenvalue magnitude of ``S^{-1} T(z)`` at the end, relative
        to the largest.
    converged : (n,) bool.
    seconds : float, wall time.
    """

    eigenvalues: np.ndarray
    rom_eigenvalues: np.ndarray
    iterations: np.ndarray
    residuals: np.ndarray
    converged: np.ndarray
    seconds: float

    @property
    def damping(self) -> np.ndarray:
        """(n,) damping ratio ``-Re(lambda) / |lambda|`` (positive: stable)."""
        return -self.eigenvalues.real / np.abs(self.eigenvalues)

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.eigenvalues.imag / (2 * np.pi)


def full_order_eigenvalues(model, which=None, tol: float = 1e-10, max_iter: int = 30) -> FullOrderModes:
    """The structural eigenvalues of the full-order coupled system of a linear model: the roots
    of ``T(z) s = 0`` (module docstring) with the full-order aerodynamics, from each of the
    reduced model's structural eigenvalues.

    Parameters
    ----------
    model : LinearModel
        Built by :func:`~stability.linear_model` (it keeps its full-order aerodynamics).
    which : array of int or None
        Positions of the eigenvalues to solve for in ``model.system.eigenvalues`` (default: the
        structural modes of the error estimate, ``model.error.indices``).
    tol : float
        Converged when the secant step is below ``tol`` times ``|z|``.
    max_iter : int
        Secant iterations per mode.
    """
    if model.full_aero is None:
        raise ValueError("full_order_eigenvalues: the model keeps no full-order aerodynamics")
    return solve_full_order(model.full_aero, model.structure, model.system, which, tol, max_iter)


def solve_full_order(full, structure, system, which=None, tol: float = 1e-10,
                     max_iter: int = 30, estimate: RomError | None = None) -> FullOrderModes:
    """:func:`full_order_eigenvalues` for a full-order aerodynamic system ``full``, a structure
    and the coupled reduced ``system`` (e.g. one rescaled to another speed); ``estimate``, the
    system's :func:`estimate_rom_error` where it is at hand (its corrections are the first
    secant steps)."""
    t0 = time.perf_counter()
    n, dt = structure.n_modes, system.dt
    if estimate is None:
        estimate = estimate_rom_error(full, structure, system)
    if which is None:
        start = estimate.eigenvalues
        corrections = estimate.corrections
    else:
        which = np.atleast_1d(np.asarray(which, dtype=int))
        start = system.eigenvalues[which]
        lookup = dict(zip(estimate.indices.tolist(), estimate.corrections.tolist()))
        corrections = np.array([lookup.get(int(i), 0.0) for i in which], dtype=complex)
    E, F, G, S = _structural_pieces(structure, system.aero_D, dt)
    identity = np.eye(2 * n)

    def smallest(z):
        """The eigenvalue of S^-1 T(z) nearest zero and the scale of T."""
        h, _ = _full_response(full, n, z, identity)
        mu = np.linalg.eigvals(np.linalg.solve(S, z * E - F - (1 + z) * (G @ h)))
        k = int(np.argmin(np.abs(mu)))
        return mu[k], np.abs(mu).max()

    out, iters, res, ok = [], [], [], []
    for lam0, dlam in zip(start, corrections):
        z0 = np.exp(lam0 * dt)
        if not _resolvable(z0, full):
            out.append(lam0)
            iters.append(0)
            res.append(np.nan)
            ok.append(False)
            continue
        z_prev, (mu_prev, _) = z0, smallest(z0)
        z = z0 * np.exp(dlam * dt)          # the Newton estimate as the first step
        converged, it, scale = False, 1, 1.0
        for it in range(1, max_iter + 1):
            if not _resolvable(z, full):        # damped beyond what the full model resolves
                break
            mu, scale = smallest(z)
            if mu == mu_prev:
                converged = True
                break
            step = -mu * (z - z_prev) / (mu - mu_prev)
            z_prev, mu_prev = z, mu
            z = z + step
            if abs(step) <= tol * abs(z):
                converged = True
                break
        out.append(np.log(z) / dt)
        iters.append(it)
        res.append(abs(mu_prev) / max(scale, 1e-300))
        ok.append(converged)
    return FullOrderModes(np.array(out, dtype=complex), np.asarray(start), np.array(iters, dtype=int),
                          np.array(res), np.array(ok, dtype=bool), time.perf_counter() - t0)


def _modal_response(a, b, c, u, points, fed):
    """``c (zI - a)^{-1} b u + fed`` (q, p, m) at each of ``points`` as a sum over the
    eigenvectors of ``a``, or None where the sum's rounding, ``eps`` times the sum of its terms'
    magnitudes, could exceed ``MODAL_ROUNDING_TOL`` of the largest response of an output to an
    input over the points (or the eigenvectors are singular)."""
    lam, x = np.linalg.eig(a)
    try:
        xb = np.linalg.solve(x, b)
    except np.linalg.LinAlgError:
        return None
    cx = c @ x
    y = np.einsum("ri,ipm->rpm", xb, u) / (points[None, None, :] - lam[:, None, None])
    h = np.einsum("qr,rpm->qpm", cx, y) + fed
    terms = np.einsum("qr,rpm->qpm", np.abs(cx), np.abs(y)) + np.abs(fed)
    scale = np.maximum(np.abs(h).max(axis=2, keepdims=True), 1e-300)
    rounding = np.finfo(float).eps * float((terms / scale).max(initial=0.0))
    return h if rounding <= MODAL_ROUNDING_TOL else None


def _schur_response(a, b, c, u, points):
    """``c (zI - a)^{-1} b u`` (q, p, m) at each of ``points`` from one complex Schur form of
    ``a``: back substitution for all points at once, one row of the triangle a step."""
    t, z = complex_schur(a)
    bz = np.einsum("ri,ipm->rpm", z.conj().T @ b, u)
    y = np.empty_like(bz)
    for k in range(a.shape[0] - 1, -1, -1):
        y[k] = (bz[k] + np.tensordot(t[k, k + 1:], y[k + 1:], axes=1)) / (points - t[k, k])
    return np.einsum("qr,rpm->qpm", c @ z, y)


def complex_schur(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Complex Schur form of a real matrix, ``a = Z T Z^H`` (T upper triangular, Z unitary),
    from LAPACK's real one: each 2 x 2 diagonal block (a complex pair) is made triangular by one
    unitary rotation whose first column is the block's eigenvector, applied to T's two rows and
    columns and to Z's two columns. The same form as ``scipy.linalg.rsf2csf``, without its
    small eigenvalue problem a block (a millisecond each of call overhead, most of the cost on
    a model of several hundred states).

    Parameters
    ----------
    a : (n, n) real ndarray
    """
    t_real, z_real = scipy.linalg.schur(np.asarray(a, dtype=float), output="real")
    t = t_real.astype(complex)
    z = z_real.astype(complex)
    for k in np.flatnonzero(np.diagonal(t_real, -1)):   # LAPACK zeroes the rest of the subdiagonal
        p, q, r, s = t[k, k], t[k, k + 1], t[k + 1, k], t[k + 1, k + 1]
        half = 0.5 * (p - s)
        lam = 0.5 * (p + s) + np.sqrt(half * half + q * r)
        v = np.array([lam - s, r])
        v /= np.linalg.norm(v)
        g = np.array([[v[0], -np.conj(v[1])], [v[1], np.conj(v[0])]])
        t[k:k + 2, k:] = g.conj().T @ t[k:k + 2, k:]
        t[:k + 2, k:k + 2] = t[:k + 2, k:k + 2] @ g
        z[:, k:k + 2] = z[:, k:k + 2] @ g
        t[k + 1, k] = 0.0
    return t, z
