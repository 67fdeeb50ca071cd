"""Natural modes of a beam about an equilibrium (unloaded, under gravity, under follower loads)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import assembler
from .beam import Beam
from .exceptions import ConvergenceError, SingularMatrixError
from .state import BeamState

__all__ = ["Modes", "modes", "eigenmodes", "linear_matrices", "mac", "track", "classify"]

_DENSE_LIMIT = 600
_DENSE_LIMIT_NONSYMMETRIC = 200


@dataclass(frozen=True)
class Modes:
    """Natural modes about a reference state.

    Attributes
    ----------
    frequencies_hz : (n_modes,) Hz, ascending (real part of sqrt(eigenvalue) / 2 pi).
    eigenvalues : (n_modes,) complex, omega^2 in (rad/s)^2; complex only for a non-symmetric
        tangent (follower loads) that has lost stability.
    shapes : (n_free, n_modes) on the free degrees of freedom, mass-normalised
        (``shape.T M shape = 1``); real parts.
    shapes_nodes : (n_modes, n_nodes, 6) the same with the clamped node's zeros, per node
        ``[u (m, G), psi (G)]``.
    M, K : sparse (n_free, n_free) mass and tangent stiffness used.
    state : the reference BeamState.
    """

    frequencies_hz: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    shapes_nodes: np.ndarray
    M: object
    K: object
    state: BeamState


def linear_matrices(beam: Beam, state: BeamState | None = None):
    """Mass, damping (gyroscopic) and tangent stiffness on the free dofs about ``state``.

    The tangent includes the load stiffness of the state's follower loads and of gravity acting
    on offset masses.

    Parameters
    ----------
    beam : Beam
    state : BeamState, optional
        The reference state (its loads included); the undeformed beam at rest by default.

    Returns
    -------
    M, C, K : (n_free, n_free) scipy.sparse.csr_matrix
    """
    state = state if state is not None else BeamState.undeformed(beam)
    if state.beam is not beam:
        raise ValueError("state belongs to another beam")
    a = assembler(beam).dynamic(state.q, state.qd, np.zeros(beam.n_dof), state.loads)
    return a.M, a.C, a.K


def eigenmodes(M, K, n_modes: int):
    """The ``n_modes`` lowest modes of ``M x'' + K x = 0`` for sparse or dense (n, n) M and K.

    K may be non-symmetric (follower loads); M may be singular (massless dofs get infinite
    frequency and are left out). Solved as ``M x = mu K x`` with ``mu = 1/omega^2``, dense up to
    600 dofs (200 for a non-symmetric K), by Arnoldi with a factorised K above.

    Parameters
    ----------
    M, K : (n, n) sparse matrix or ndarray
        Mass and stiffness matrices (consistent units, e.g. those of :func:`linear_matrices`).
    n_modes : int
        Number of modes, at most ``n``.

    Returns
    -------
    frequencies_hz : (n_modes,) ndarray
        Hz, ascending.
    eigenvalues : (n_modes,) complex ndarray
        omega^2, (rad/s)^2.
    shapes : (n, n_modes) ndarray
        Mass-normalised real shapes, largest component positive.

    Raises
    ------
    ConvergenceError
        If the eigen-solver does not converge; SingularMatrixError if the sparse solve meets a
        singular K.
    """
    if int(n_modes) != n_modes or n_modes < 1:
        raise ValueError(f"n_modes must be a positive integer, got {n_modes}")
    M = sp.csr_matrix(M)
    K = sp.csr_matrix(K)
    n = K.shape[0]
    if n_modes > n:
        raise ValueError(f"n_modes={n_modes} exceeds the {n} free degrees of freedom")
    asym = abs(K - K.T).max() if n else 0.0
    symmetric = asym <= 1e-10 * abs(K).max()
    if n <= (_DENSE_LIMIT if symmetric else _DENSE_LIMIT_NONSYMMETRIC):
        Md, Kd = M.toarray(), K.toarray()
        try:
            if symmetric:
                try:
                    mu, vec = sla.eigh(Md, Kd)
                except np.linalg.LinAlgError:  # K not positive definite: the general solver
                    mu, vec = sla.eig(Md, Kd)
            else:
                mu, vec = sla.eig(Md, Kd)
        except np.linalg.LinAlgError as err:
            raise ConvergenceError(f"the dense eigen-solve of {n} dofs did not converge ({err})") from err
    else:
        try:
            lu = spla.splu(K.tocsc())
        except RuntimeError as err:  # SuperLU's "Factor is exactly singular"
            raise SingularMatrixError(f"the tangent stiffness ({n} dofs) is singular ({err})") from err
        op = spla.LinearOperator((n, n), matvec=lambda x: lu.solve(M @ x), dtype=float)
        try:
            mu, vec = spla.eigs(op, k=min(n_modes + 4, n - 2), which="LM")
        except spla.ArpackNoConvergence as err:
            raise ConvergenceError(f"ARPACK found {len(err.eigenvalues)} of {min(n_modes + 4, n - 2)} "
                                   f"eigenvalues of {n} dofs ({err})") from err
    mu = np.asarray(mu, dtype=complex)
    keep = np.abs(mu) > 1e-12 * np.abs(mu).max()
    order = np.argsort(-np.abs(mu[keep]))[:n_modes]
    mu, vec = mu[keep][order], vec[:, keep][:, order]
    if mu.size < n_modes:
        raise ValueError(f"only {mu.size} modes have mass; asked for {n_modes}")
    lam = 1.0 / mu
    vec = np.real(vec)
    for j in range(vec.shape[1]):
        gm = vec[:, j] @ (M @ vec[:, j])
        vec[:, j] /= np.sqrt(abs(gm))
        big = np.argmax(np.abs(vec[:, j]))
        vec[:, j] *= np.sign(vec[big, j])
    freq = np.real(np.sqrt(lam.astype(complex))) / (2 * np.pi)
    return freq, lam, vec


def modes(beam: Beam, state: BeamState | None = None, n_modes: int = 6) -> Modes:
    """The ``n_modes`` lowest-frequency modes of ``beam`` about ``state`` (undeformed if None).

    The tangent includes the load stiffness of the state's loads (follower loads, gravity on
    offset masses). See :func:`eigenmodes` for the eigen-solution.

    Parameters
    ----------
    beam : Beam
    state : BeamState, optional
        The reference state (an equilibrium, with its loads); None: the undeformed beam.
    n_modes : int
        Number of modes.

    Returns
    -------
    Modes
    """
    M, _, K = linear_matrices(beam, state)
    freq, lam, vec = eigenmodes(M, K, n_modes)
    full = np.zeros((n_modes, beam.n_dof))
    full[:, beam.free_dofs] = vec.T
    return Modes(freq, lam, vec, full.reshape(n_modes, beam.n_nodes, 6), M, K,
                 state if state is not None else BeamState.undeformed(beam))


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of two sets of shapes.

    Parameters
    ----------
    a : (n, p) ndarray
        Shapes, one per column, on the same dofs as ``b`` (any unit).
    b : (n, q) ndarray

    Returns
    -------
    (p, q) ndarray
        In [0, 1]; 1 for parallel shapes.
    """
    num = np.abs(a.T @ b) ** 2
    return num / np.outer(np.sum(a * a, axis=0), np.sum(b * b, axis=0))


def track(reference: np.ndarray, current: Modes) -> np.ndarray:
    """Order of ``current``'s modes that best matches the ``reference`` shapes.

    Parameters
    ----------
    reference : (n_free, p) ndarray
        Shapes to follow, e.g. ``Modes.shapes`` of the previous point of a sweep.
    current : Modes
        The new modes, with at least ``p`` shapes on the same dofs.

    Returns
    -------
    (p,) int ndarray
        ``idx`` such that ``current.shapes[:, idx[j]]`` continues reference mode ``j`` (a
        one-to-one assignment maximising the summed MAC).
    """
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(-mac(reference, current.shapes))
    out = np.empty(reference.shape[1], dtype=int)
    out[rows] = cols
    return out


def classify(beam: Beam, result: Modes) -> list[str]:
    """Name each mode by where its kinetic energy sits, for a wing along y with z normal.

    ``"OOP"`` (out-of-plane bending: u_z, rotation about x), ``"T"`` (torsion: rotation about
    y), ``"IP"`` (in-plane bending: u_x, rotation about z), ``"X"`` (extension: u_y).

    Parameters
    ----------
    beam : Beam
        The beam the modes belong to (its free dofs' components).
    result : Modes
        The modes to name.

    Returns
    -------
    list of str
        One name per mode.
    """
    M = result.M
    names = []
    groups = {"OOP": (2, 3), "T": (4,), "IP": (0, 5), "X": (1,)}
    comp = beam.free_dofs % 6
    for j in range(result.shapes.shape[1]):
        phi = result.shapes[:, j]
        share = {}
        for name, idx in groups.items():
            sel = np.where(np.isin(comp, idx), phi, 0.0)
            share[name] = float(sel @ (M @ sel))
        names.append(max(share, key=share.get))
    return names
