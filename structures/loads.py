"""Applied loads on a beam: nodal and distributed, dead (G frame) or follower (B frame), gravity."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ._validate import as_array

__all__ = ["Loads"]

_NODAL = ("nodal_force", "nodal_moment", "follower_force", "follower_moment")
_DISTRIBUTED = (
    "distributed_force", "distributed_moment", "follower_distributed_force", "follower_distributed_moment",
)


@dataclass(frozen=True)
class Loads:
    """Loads on a beam; every field is optional (``None`` means zero).

    Parameters
    ----------
    nodal_force, nodal_moment : (n_nodes, 3) N, N m, G frame
        Dead forces and moments at the nodes: their direction stays fixed in space.
    follower_force, follower_moment : (n_nodes, 3) N, N m, section frame B of each node
        Follower forces and moments: their components are in the deformed section frame and turn
        with it.
    distributed_force, distributed_moment : (n_elements, 3) N/m, N m/m, G frame
        Dead loads per unit undeformed length, constant over each element.
    follower_distributed_force, follower_distributed_moment : (n_elements, 3), B frame
        Follower loads per unit undeformed length.
    gravity : (3,) m/s^2, G frame
        Acceleration of gravity acting on the distributed and lumped masses, e.g. ``[0, 0, -9.81]``.
    generalized : (n_dof,)
        Generalised forces conjugate to the degrees of freedom (N for ``u``; for ``psi`` the work
        per unit CRV change, N m), added to the equations as they are, with no load stiffness.
        For loads computed elsewhere in work-conjugate form (e.g. aerodynamic forces carried by
        points attached to the sections).
    """

    nodal_force: np.ndarray | None = None
    nodal_moment: np.ndarray | None = None
    follower_force: np.ndarray | None = None
    follower_moment: np.ndarray | None = None
    distributed_force: np.ndarray | None = None
    distributed_moment: np.ndarray | None = None
    follower_distributed_force: np.ndarray | None = None
    follower_distributed_moment: np.ndarray | None = None
    gravity: np.ndarray | None = None
    generalized: np.ndarray | None = None

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                shape = {"gravity": (3,), "generalized": (-1,)}.get(f.name, (-1, 3))
                object.__setattr__(self, f.name, as_array(value, shape, f"Loads.{f.name}"))

    @classmethod
    def at_node(cls, beam, node: int, force=None, moment=None, follower: bool = False, gravity=None) -> "Loads":
        """A force and a moment at one node.

        Parameters
        ----------
        beam : Beam
            Sets the size of the nodal arrays.
        node : int
            Index of the loaded node.
        force : (3,) array_like, optional
            N; G frame, or the node's section frame B if ``follower``.
        moment : (3,) array_like, optional
            N m; same frame rule.
        follower : bool
            Whether the force and moment turn with the section.
        gravity : (3,) array_like, optional
            m/s^2, G frame.
        """
        arrays = {}
        for name, value in (("force", force), ("moment", moment)):
            if value is not None:
                arr = np.zeros((beam.n_nodes, 3))
                arr[node] = as_array(value, (3,), name)
                arrays[("follower_" if follower else "nodal_") + name] = arr
        return cls(**arrays, gravity=gravity)

    def resolved(self, beam) -> dict[str, np.ndarray]:
        """All fields as arrays sized for ``beam`` (zeros where ``None``); checks the sizes.

        Parameters
        ----------
        beam : Beam

        Returns
        -------
        dict of str to ndarray
            One entry per field, in the field's unit and frame.
        """
        out = {}
        for name in _NODAL + _DISTRIBUTED:
            n = beam.n_nodes if name in _NODAL else beam.n_elements
            value = getattr(self, name)
            if value is None:
                out[name] = np.zeros((n, 3))
            elif value.shape != (n, 3):
                raise ValueError(f"Loads.{name} has shape {value.shape}, the beam needs ({n}, 3)")
            else:
                out[name] = value
        out["gravity"] = np.zeros(3) if self.gravity is None else self.gravity
        if self.generalized is None:
            out["generalized"] = np.zeros(beam.n_dof)
        elif self.generalized.shape != (beam.n_dof,):
            raise ValueError(f"Loads.generalized has shape {self.generalized.shape}, the beam needs ({beam.n_dof},)")
        else:
            out["generalized"] = self.generalized
        return out

    def scaled(self, factor: float) -> "Loads":
        """The same loads times ``factor`` (gravity included).

        Parameters
        ----------
        factor : float
            Dimensionless load factor.
        """
        return Loads(**{f.name: None if getattr(self, f.name) is None else factor * getattr(self, f.name)
                        for f in fields(self)})

    def __add__(self, other: "Loads") -> "Loads":
        def add(a, b):
            if a is None:
                return b
            return a if b is None else a + b
        return Loads(**{f.name: add(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)})

    @property
    def is_zero(self) -> bool:
        return all(getattr(self, f.name) is None or not np.any(getattr(self, f.name)) for f in fields(self))
