"""Linear structure about a static aeroelastic equilibrium, in modal coordinates, with the gains
between the beam and the lattice.

About an equilibrium ``q0`` (beam under its aerodynamic and gravity loads), the beam's residual
is ``r(q) = f_int(q) - f_gravity(q) - J(q)^T f``, with ``f`` the forces at the lattice vertices
and ``J = dX/dq`` the strip map's Jacobian. Its linearisation at fixed ``f0``:

    M dq'' + C dq' + (K - K_f) dq = J^T df,      K_f = d(J^T f0)/dq   (StripMap.load_stiffness)

where M, C, K come from the CasADi element functions (K with gravity's load stiffness) and the
aerodynamic force change ``df`` comes from the linear UVLM, driven by the vertex displacements
``J dq`` and velocities ``J dq'``. Projected on ``n_modes`` modes ``Phi`` of ``(M, K - K_f)``:

    eta'' M_r + ...:   M_r = Phi^T M Phi,  C_r = Phi^T C Phi + modal damping,  K_r = Phi^T (K - K_f) Phi,
    vertex displacements = (J Phi) eta,   modal forces = (Phi^T J^T) f_lattice.

Forces computed at the vortex-ring vertices go to the lattice vertices by the transpose of the
ring construction first (StripMap.ring_transpose), as in the static solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

import aerowarp
import structures as st

from .mapping import StripMap

__all__ = ["ModalStructure", "ring_transpose_matrix", "newmark_discrete"]


def ring_transpose_matrix(n_chord: int, n_span: int) -> sp.csr_matrix:
    """(3 n_v, 3 n_v) sparse matrix of StripMap.ring_transpose on flat vertex-force vectors: the
    transpose of ``aerowarp.ring_vertex_map`` on each of x, y, z.

    Parameters
    ----------
    n_chord, n_span : int
        Panels of the lattice (M, N).
    """
    return sp.kron(aerowarp.ring_vertex_map(n_chord, n_span).T, sp.identity(3), format="csr")


@dataclass(frozen=True)
class ModalStructure:
    """The linear beam about an equilibrium, in modal coordinates, with its lattice gains.

    Attributes
    ----------
    M, C, K : (n_modes, n_modes) modal mass, damping and stiffness (including the load
        stiffness of the reference aerodynamic forces and of gravity).
    frequencies_hz : (n_modes,) of the basis (from ``M``, ``K`` before projection).
    shapes : (n_free, n_modes) the basis, mass-normalised.
    vertex_gain : (3 n_v, n_modes) lattice vertex displacement per modal coordinate (m, G).
    force_gain : (n_modes, 3 n_v) modal force per lattice-vertex force (G).
    ring_force_gain : (n_modes, 3 n_v) modal force per force at the ring vertices (G), the
        convention of aerowarp's vertex forces.
    tip_gain : (3, n_modes) tip displacement (m, G) per modal coordinate.
    root_stiffness : (6, n_modes) change of the clamp's reaction (force N, moment N m about the
        root, G) per modal coordinate from the beam's elastic forces and the load stiffness.
    root_force_gain : (6, 3 n_v) minus the clamp node's share of forces at the ring vertices:
        the reaction's direct aerodynamic part (G).
    root_mass : (6, n_modes) change of the clamp's reaction per modal acceleration (kg, kg m):
        the consistent mass coupling of the elements at the clamp.
    beam, state, strips : what it was built from.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    vertex_gain: np.ndarray
    force_gain: np.ndarray
    ring_force_gain: np.ndarray
    tip_gain: np.ndarray
    root_stiffness: np.ndarray
    root_force_gain: np.ndarray
    root_mass: np.ndarray
    beam: st.Beam
    state: st.BeamState
    strips: StripMap

    @classmethod
    def build(cls, beam: st.Beam, state: st.BeamState, strips: StripMap, ring_forces: np.ndarray | None,
              n_modes: int = 16, damping_ratio: float = 0.0) -> "ModalStructure":
        """Linearise the beam about ``state`` (in equilibrium with ``ring_forces`` (M+1, N+1, 3)
        at the ring vertices, N, G, or with none) and project on ``n_modes`` modes.

        ``damping_ratio`` adds modal structural damping ``2 zeta omega`` to every mode.
        """
        if not 0.0 <= damping_ratio < 1.0:
            raise ValueError(f"damping_ratio must be in [0, 1), got {damping_ratio}")
        free = beam.free_dofs
        M, C, K = st.linear_matrices(beam, state)
        n_c, n_s = strips.offsets_B.shape[:2]
        root = 6 * beam.clamped_node + np.arange(6)
        K_root = st.assembler(beam).clamped_rows(state.q, state.loads)
        if ring_forces is not None:
            lattice_forces = strips.ring_transpose(ring_forces)
            K_load = strips.load_stiffness(state, lattice_forces)
            K = K - K_load[free][:, free]
            K_root = K_root - K_load[root][:, free].toarray()
        freq, _, phi = st.eigenmodes(M, K, n_modes)
        J_full = strips.jacobian(state)  # built once: free columns for the gains, root ones for the reaction
        J = J_full[:, free]
        Mr = phi.T @ (M @ phi)
        Cr = phi.T @ (C @ phi)
        Kr = phi.T @ (K @ phi)
        if damping_ratio:
            Cr = Cr + np.diag(2 * damping_ratio * 2 * np.pi * freq)
        vertex_gain = np.asarray(J @ phi)
        force_gain = vertex_gain.T.copy()
        P = ring_transpose_matrix(n_c - 1, n_s - 1)
        ring_force_gain = np.asarray((P.T @ vertex_gain).T)
        J_root = J_full[:, root]
        root_force_gain = -sp.csr_matrix(P.T @ J_root).T.toarray()
        tip = 6 * beam.tip_node + np.arange(3)
        full = np.zeros((beam.n_dof, n_modes))
        full[free] = phi
        M_root = st.assembler(beam).clamped_mass_rows(state.q)
        return cls(Mr, Cr, Kr, freq, phi, vertex_gain, force_gain, ring_force_gain, full[tip],
                   K_root @ phi, root_force_gain, M_root @ phi, beam, state, strips)

    @property
    def n_modes(self) -> int:
        return self.M.shape[0]


def newmark_discrete(M: np.ndarray, C: np.ndarray, K: np.ndarray, dt: float):
    """Trapezoidal (Newmark average-acceleration) discretisation of ``M x'' + C x' + K x = F``.

    With the state ``s = [x, x']``: ``x[k+1] - x[k] = h/2 (x'[k] + x'[k+1])`` and
    ``M (x'[k+1] - x'[k]) = h/2 (F[k] + F[k+1] - C (x'[k] + x'[k+1]) - K (x[k] + x[k+1]))``,
    i.e. ``E s[k+1] = F s[k] + G (F[k] + F[k+1])``; returns ``(E, F, G)``.
    Unconditionally stable and free of numerical damping; the frequency is warped by
    ``tan(omega h / 2) / (omega h / 2)``, under 1e-4 relative at 100 steps per period.
    """
    n = M.shape[0]
    h = float(dt)
    eye = np.eye(n)
    E = np.block([[eye, -0.5 * h * eye], [0.5 * h * K, M + 0.5 * h * C]])
    F = np.block([[eye, 0.5 * h * eye], [-0.5 * h * K, M - 0.5 * h * C]])
    G = np.vstack([np.zeros((n, n)), 0.5 * h * eye])
    return E, F, G
