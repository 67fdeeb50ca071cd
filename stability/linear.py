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

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

import aerowarp
import structures as st

from .mapping import StripMap, span_nodes

__all__ = ["ControlGains", "ModalStructure", "ring_transpose_matrix", "newmark_discrete"]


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

    def point_gain(self, span_fraction: float) -> np.ndarray:
        """(6, n_modes) displacement (m) and small rotation (rad) of the reference line at
        ``span_fraction`` of its length per modal coordinate, G frame: the two nodes around it
        interpolated linearly in arc length.

        Parameters
        ----------
        span_fraction : float
            In [0, 1], from the root.
        """
        i, j, t = span_nodes(self.beam, span_fraction)
        full = self._full_shapes()
        return (1.0 - t) * full[6 * i:6 * i + 6] + t * full[6 * j:6 * j + 6]

    def _full_shapes(self) -> np.ndarray:
        full = np.zeros((self.beam.n_dof, self.n_modes))
        full[self.beam.free_dofs] = self.shapes
        return full

    def load_gain(self, span_fraction: float) -> np.ndarray:
        """(6, n_modes) change of the internal loads at ``span_fraction`` of the reference line
        per modal coordinate (``structures.internal_loads``: axial, shear e2, shear e3 in N;
        torsion, bending about e2 and e3 in N m; the equilibrium's deformed section frame), by
        central differences of the nonlinear loads along each mode (steps of 1e-6 m or rad in
        the mode's largest dof).

        Parameters
        ----------
        span_fraction : float
            In [0, 1], from the root.
        """
        full = self._full_shapes()
        q0 = self.state.q
        gain = np.zeros((6, self.n_modes))
        for k in range(self.n_modes):
            h = 1e-6 / max(float(np.abs(full[:, k]).max()), 1e-300)
            plus = st.internal_loads(self.beam, q0 + h * full[:, k], span_fraction)[0]
            minus = st.internal_loads(self.beam, q0 - h * full[:, k], span_fraction)[0]
            gain[:, k] = (plus - minus) / (2.0 * h)
        return gain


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


@dataclass(frozen=True)
class ControlGains:
    """The linear effect of control-surface deflections about an equilibrium (radians).

    Attributes
    ----------
    names : tuple of str
        The surfaces, in the order of the columns.
    vertex : (3 n_v, m) lattice vertex displacement per radian of each surface (m/rad, G), in
        the order of ``vertex_gain``'s rows: ``E(psi_s) da/d delta``.
    modal_force : (n_modes, m) modal force per radian at fixed aerodynamic forces: the steady
        forces' points of application moving with the surface (``Phi^T (dJ/d delta)^T f0``;
        zero about the undeformed wing).
    hinge_force_gain : (m, 3 n_v) hinge moment (N m, positive in the deflection's sense,
        trailing edge down) per force at the ring vertices (N, G): ``(dX/d delta)^T`` of the
        lattice-vertex forces.
    hinge_modal : (m, n_modes) hinge moment per modal coordinate at fixed forces (the
        transpose of ``modal_force``: one second derivative of the forces' work).
    hinge_deflection : (m, m) hinge moment per radian at fixed forces (``f0 . d2X/d delta2``).
    """

    names: tuple
    vertex: np.ndarray
    modal_force: np.ndarray
    hinge_force_gain: np.ndarray
    hinge_modal: np.ndarray
    hinge_deflection: np.ndarray

    @property
    def n_controls(self) -> int:
        return len(self.names)

    @property
    def hinge_names(self) -> list:
        """The hinge-moment outputs, ``hinge_<name>``."""
        return [f"hinge_{n}" for n in self.names]

    @classmethod
    def build(cls, wing, strips: StripMap, state: st.BeamState, structure: ModalStructure,
              ring_forces: np.ndarray | None) -> "ControlGains":
        """The gains of ``wing``'s surfaces on ``strips`` (the condition's deflected map) at
        ``state``, with the steady forces ``ring_forces`` (M+1, N+1, 3) at the ring vertices
        (None: no fixed-force terms, as about the undeformed wing).

        Parameters
        ----------
        wing : WingModel
            Whose ``control_surfaces`` and lattice layout are used.
        strips : StripMap
            The strip map of the equilibrium (its surfaces deflected).
        state : structures.BeamState
            The equilibrium.
        structure : ModalStructure
            Its modal structure (modes and the ring-force convention).
        ring_forces : (n_chord + 1, n_span + 1, 3) ndarray or None
            Steady forces at the ring vertices, N, G.
        """
        names = tuple(s.name for s in wing.control_surfaces)
        m = len(names)
        n = structure.n_modes
        n_c, n_s = strips.offsets_B.shape[:2]
        P = ring_transpose_matrix(n_c - 1, n_s - 1)
        free = structure.beam.free_dofs
        lattice_forces = None if ring_forces is None else strips.ring_transpose(ring_forces).ravel()
        zero = dataclasses.replace(strips, offsets_B=np.zeros_like(strips.offsets_B))
        J_zero = zero.jacobian(state) if lattice_forces is not None else None
        vertex = np.zeros((3 * n_c * n_s, m))
        modal_force = np.zeros((n, m))
        second = np.zeros((m, m))
        for j, name in enumerate(names):
            hinge, shares = wing.surface_layout(name)
            rate = strips.deflection_offsets(hinge, shares)
            vertex[:, j] = strips.vertex_derivative(state, rate).ravel()
            if lattice_forces is not None:
                J_rate = dataclasses.replace(strips, offsets_B=rate).jacobian(state) - J_zero
                modal_force[:, j] = structure.shapes.T @ (J_rate.T @ lattice_forces)[free]
                # d2 offsets / d delta2 = e1 x (e1 x r) shares^2: the arm turned a quarter more
                r = strips.offsets_B[hinge + 1:] - strips.offsets_B[hinge][None]
                curvature = np.zeros_like(strips.offsets_B)
                curvature[hinge + 1:, :, 1:] = -r[..., 1:] * (shares ** 2)[None, :, None]
                second[j, j] = float(strips.vertex_derivative(state, curvature).ravel() @ lattice_forces)
        hinge_force_gain = np.asarray((P.T @ vertex).T)
        return cls(names, vertex, modal_force, hinge_force_gain, modal_force.T.copy(), second)
