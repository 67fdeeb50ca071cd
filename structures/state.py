"""The state of a beam: degrees of freedom and their rates, with derived geometry."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from .rotation import crv_to_matrix, matrix_to_crv
from .beam import Beam
from .loads import Loads

__all__ = ["BeamState"]


@dataclass(frozen=True)
class BeamState:
    """A configuration of a beam (and, in time, its rates).

    Parameters
    ----------
    beam : the Beam.
    q : (n_dof,) degrees of freedom, six per node: displacement (m, G) and CRV ``psi`` (G) of the
        rotation from the undeformed section frame, ``C_GB = exp(skew(psi)) C_GB0``.
    qd, qdd : (n_dof,) first and second time derivatives of ``q`` (zeros for a static state).
    loads : the Loads the state is in equilibrium with (used by modes and linearisation).
    time : s.
    accel : (n_dof,) the generalised-alpha acceleration-like variable (dynamics only).
    residual_history : residual norms of the solve that produced the state.
    """

    beam: Beam
    q: np.ndarray
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None
    loads: Loads | None = None
    time: float = 0.0
    accel: np.ndarray | None = None
    residual_history: tuple = field(default=(), compare=False)

    def __post_init__(self):
        n = self.beam.n_dof
        for name in ("q", "qd", "qdd", "accel"):
            value = getattr(self, name)
            if value is None:
                value = np.zeros(n)
            value = np.array(value, dtype=float)
            if value.shape != (n,):
                raise ValueError(f"BeamState.{name} must have shape ({n},), got {value.shape}")
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @classmethod
    def undeformed(cls, beam: Beam, loads: Loads | None = None) -> "BeamState":
        """The beam at rest in its undeformed configuration (all dofs and rates zero).

        Parameters
        ----------
        beam : Beam
        loads : Loads or None
            The loads the state is taken to be in equilibrium with (None: none).
        """
        return cls(beam, np.zeros(beam.n_dof), loads=loads)

    @property
    def displacements(self) -> np.ndarray:
        """(n_nodes, 3) m, G frame."""
        return self.q.reshape(-1, 6)[:, :3]

    @property
    def psi(self) -> np.ndarray:
        """(n_nodes, 3) CRV of the rotation from the undeformed section frame, G components."""
        return self.q.reshape(-1, 6)[:, 3:]

    @property
    def positions(self) -> np.ndarray:
        """(n_nodes, 3) m, G frame."""
        return self.beam.nodes + self.displacements

    @functools.cached_property
    def C_GB(self) -> np.ndarray:
        """(n_nodes, 3, 3) section frames: columns e1, e2, e3 in G components."""
        return crv_to_matrix(self.psi) @ self.beam.frames

    @functools.cached_property
    def rotations(self) -> np.ndarray:
        """(n_nodes, 3) principal CRV of the total rotation C_GB of each section."""
        return matrix_to_crv(self.C_GB)

    @property
    def velocities(self) -> np.ndarray:
        """(n_nodes, 3) m/s, G frame."""
        return self.qd.reshape(-1, 6)[:, :3]

    @property
    def tip_displacement(self) -> np.ndarray:
        """(3,) m, G frame, at the beam's tip node."""
        return self.displacements[self.beam.tip_node].copy()
