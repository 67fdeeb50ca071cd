"""Derivatives of rotated vectors with respect to CRVs, for points carried by beam sections.

A point attached to a section sits at ``x + E(psi) a`` (``a`` in G components at the reference
rotation). These functions give, for many points at once, the Jacobian ``d(E(psi) a)/dpsi``
(3, 3) and the Hessian of the work ``f . E(psi) a`` of a fixed force (3, 3), which a coupled code
needs to linearise loads that turn with the structure, and the derivative ``dE/dpsi`` itself
(3, 3, 3) for many points carried by one rotation. They come from CasADi (built once,
compiled and mapped), like the element tangents.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ._element import _OPTS, _crv_matrix
from ._jit import compiled

__all__ = ["rotated_jacobian", "rotated_work_hessian", "rotation_derivative"]


@functools.lru_cache(maxsize=None)
def _functions():
    psi = ca.SX.sym("psi", 3)
    a = ca.SX.sym("a", 3)
    f = ca.SX.sym("f", 3)
    E = _crv_matrix(psi)
    rotated = E @ a
    jac = ca.Function("rotated_jacobian", [psi, a], [ca.jacobian(rotated, psi)], _OPTS)
    work = ca.dot(f, rotated)
    hess = ca.Function("rotated_work_hessian", [psi, a, f], [ca.hessian(work, psi)[0]], _OPTS)
    # row a of the output: d E[a, b] / d psi[c] at column 3 b + c
    dE = ca.vertcat(*[ca.horzcat(*[ca.jacobian(E[i, j], psi) for j in range(3)]) for i in range(3)])
    derivative = ca.Function("rotation_derivative", [psi], [dE], _OPTS)
    return jac, hess, derivative


@functools.lru_cache(maxsize=None)
def _compiled(index: int) -> ca.Function:
    return compiled(_functions()[index])


@functools.lru_cache(maxsize=64)
def _mapped(index: int, n: int) -> ca.Function:
    """Function ``index`` of :func:`_functions`, compiled where possible (structures._jit),
    mapped over ``n`` points: built once per size."""
    fn = _compiled(index)
    return fn.map(n) if n > 1 else fn


def rotated_jacobian(psi: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Jacobian ``d(E(psi) a)/dpsi`` of rotated vectors.

    Parameters
    ----------
    psi : (n, 3) or (3,) array_like
        CRVs, rad, G frame.
    a : (n, 3) or (3,) array_like
        The vectors at the reference rotation, G components (m for an arm).

    Returns
    -------
    (n, 3, 3) ndarray
        Units of ``a`` per rad.
    """
    psi, a = np.atleast_2d(psi), np.atleast_2d(a)
    n = psi.shape[0]
    out = np.asarray(_mapped(0, n)(psi.T, a.T))
    return out.reshape(3, n, 3).transpose(1, 0, 2)


def rotated_work_hessian(psi: np.ndarray, a: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Hessian of the work ``f . E(psi) a`` of a fixed force with respect to ``psi``.

    Parameters
    ----------
    psi : (n, 3) or (3,) array_like
        CRVs, rad, G frame.
    a : (n, 3) or (3,) array_like
        Arms at the reference rotation, m, G components.
    f : (n, 3) or (3,) array_like
        Forces, N, G frame.

    Returns
    -------
    (n, 3, 3) ndarray
        N m per rad^2.
    """
    psi, a, f = np.atleast_2d(psi), np.atleast_2d(a), np.atleast_2d(f)
    n = psi.shape[0]
    out = np.asarray(_mapped(1, n)(psi.T, a.T, f.T))
    return out.reshape(3, n, 3).transpose(1, 0, 2)


def rotation_derivative(psi: np.ndarray) -> np.ndarray:
    """``d E(psi) / d psi`` for ``psi`` (n, 3): (n, 3, 3, 3), index ``[k, a, b, c]`` for
    ``d E[a, b] / d psi[c]``. Linear in the rotated vector, so one per rotation serves every
    point it carries: ``rotated_jacobian(psi, a) = einsum("abc,b->ac", D, a)``.

    Parameters
    ----------
    psi : (n, 3) or (3,) array_like
        CRVs, rad, G frame.

    Returns
    -------
    (n, 3, 3, 3) ndarray
        Per rad.
    """
    psi = np.atleast_2d(psi)
    n = psi.shape[0]
    out = np.asarray(_mapped(2, n)(psi.T))
    return out.reshape(3, n, 3, 3).transpose(1, 0, 2, 3)
