"""Errors raised by the structures package."""

from __future__ import annotations

import numpy as np

__all__ = ["ConvergenceError", "EvaluationError", "LargeStrainWarning", "ShapeError", "SingularMatrixError"]


class ShapeError(ValueError):
    """An array argument has the wrong shape; the message names the expected and actual shapes."""


class ConvergenceError(RuntimeError):
    """A nonlinear solve (or an iterative eigen-solve) did not converge.

    Parameters
    ----------
    message : str
        What failed, and where (load factor, time).
    history : list of float, optional
        The residual norms of the iterations tried, in order (none for a solve that keeps no
        history); the last few are appended to the message.

    Attributes
    ----------
    history : list of float
        The residual norms of the iterations tried, in order.
    """

    def __init__(self, message: str, history: list[float] | None = None):
        self.history = list(history or [])
        if self.history:
            tail = ", ".join(f"{r:.3e}" for r in self.history[-8:])
            message = f"{message} (last residual norms: {tail})"
        super().__init__(message)


class SingularMatrixError(ConvergenceError, np.linalg.LinAlgError):
    """A linear system of a solve is singular: the beam is a mechanism at that state (e.g. a
    tangent that lost its stiffness), so the solve cannot go on.

    A :class:`ConvergenceError` (with the residual history so far) and also a
    ``numpy.linalg.LinAlgError``, the error SciPy's dense solvers raise for singular systems,
    so that either ``except`` catches it.
    """


class EvaluationError(RuntimeError):
    """A compiled CasADi function of the beam equations returned an error code."""


class LargeStrainWarning(UserWarning):
    """A solved state has axial or shear strains beyond ``structures.strains.STRAIN_LIMIT``:
    past the small-strain range of the linear-elastic sectional law, so the answer (however well
    converged) does not describe a real beam."""
