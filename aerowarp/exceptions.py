"""Errors raised by the aerowarp package."""

from __future__ import annotations

__all__ = ["ConvergenceError", "SymmetryPlaneError"]


class ConvergenceError(RuntimeError):
    """An iterative solve did not converge.

    Parameters
    ----------
    message : str
        What did not converge, and where.
    history : list of float or None
        The residual (or change) norms of the iterations tried, in order; the last eight are
        appended to the message.

    Attributes
    ----------
    history : list of float
        The residual (or change) norms of the iterations tried, in order.
    """

    def __init__(self, message: str, history: list[float] | None = None):
        self.history = list(history or [])
        if self.history:
            tail = ", ".join(f"{r:.3e}" for r in self.history[-8:])
            message = f"{message} (last residual norms: {tail})"
        super().__init__(message)


class SymmetryPlaneError(ValueError):
    """A surface of a lattice with a symmetry plane reaches across it (a vertex at y < 0)."""
