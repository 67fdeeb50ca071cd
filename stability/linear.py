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
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import aerowarp
import structures as st

from .mapping import StripMap, span_nodes

__all__ = ["ControlGains", "ModalStructure", "RootPitch", "ring_transpose_matrix", "newmark_discrete"]

#: The root pitch's axis (G frame): the tunnel model's pitch about +y at the root, nose up.
PITCH_AXIS = np.array([0.0, 1.0, 0.0])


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
        the reaction's direct aerodynamic part (G), the exact derivative at a given deflection.
    root_correction : (6, 3 n_v) the clamp's reaction to the static deflection under forces at
        the ring vertices that the modes miss (the mode-acceleration method's static
        correction), which the coupled models add to ``root_force_gain``: without it the
        reaction converges slowly with the modes, its in-plane force most.
    reaction_gain : (6, 3 n_v) their sum, the coupled models' reaction per ring-vertex force.
    root_mass : (6, n_modes) change of the clamp's reaction per modal acceleration (kg, kg m):
        the consistent mass coupling of the elements at the clamp.
    beam, state, strips : what it was built from.
    stiffness : (n_free, n_free) sparse, the free dofs' stiffness the modes come from (K - K_f).
    root_rows : (6, n_free) the clamp's reaction per free dof (``root_stiffness`` before the
        projection).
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
    stiffness: object = field(default=None, repr=False)
    root_rows: np.ndarray | None = field(default=None, repr=False)
    root_correction: np.ndarray | None = field(default=None, repr=False)

    @property
    def reaction_gain(self) -> np.ndarray:
        return self.root_force_gain if self.root_correction is None else self.root_force_gain + self.root_correction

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
        # the reaction's static correction (the mode-acceleration method): the clamp's share of
        # the static deflection under the aerodynamic forces that the modes miss
        root_correction = K_root @ _residual_deflection(K, phi, Kr, np.asarray((J.T @ P).todense()))
        tip = 6 * beam.tip_node + np.arange(3)
        full = np.zeros((beam.n_dof, n_modes))
        full[free] = phi
        M_root = st.assembler(beam).clamped_mass_rows(state.q)
        return cls(Mr, Cr, Kr, freq, phi, vertex_gain, force_gain, ring_force_gain, full[tip],
                   K_root @ phi, root_force_gain, M_root @ phi, beam, state, strips, K, K_root,
                   root_correction)

    @property
    def n_modes(self) -> int:
        return self.M.shape[0]

    def residual_deflection(self, loads: np.ndarray) -> np.ndarray:
        """The static deflection of the free dofs under ``loads`` (generalised forces on the free
        dofs) that the modes miss: ``(K^-1 - Phi K_r^-1 Phi^T) loads`` (the static correction
        of the mode-acceleration method).

        Parameters
        ----------
        loads : (n_free,) or (n_free, k) ndarray
        """
        return _residual_deflection(self.stiffness, self.shapes, self.K, np.asarray(loads, dtype=float))

    def reaction_of(self, lattice_forces: np.ndarray, jacobian=None) -> np.ndarray:
        """(6,) the clamp's reaction (N, N m, G) to forces at the lattice vertices held on the
        structure statically, beyond what the modes carry to it: minus the clamp node's share,
        plus the reaction of the deflection the modes miss (as ``reaction_gain`` for the
        aerodynamic forces).

        Parameters
        ----------
        lattice_forces : (3 n_v,) ndarray
            N, G, at the lattice vertices.
        jacobian : sparse matrix, optional
            The strip map's Jacobian at the state, all dofs (computed if not given).
        """
        J = self.strips.jacobian(self.state) if jacobian is None else jacobian
        loads = J.T @ lattice_forces
        root = 6 * self.beam.clamped_node + np.arange(6)
        return -loads[root] + self.root_rows @ self.residual_deflection(loads[self.beam.free_dofs])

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
        return np.stack([internal_load_derivative(self.beam, self.state.q, full[:, k], span_fraction)
                         for k in range(self.n_modes)], axis=1)


def internal_load_derivative(beam: st.Beam, q: np.ndarray, direction: np.ndarray, span_fraction: float) -> np.ndarray:
    """(6,) derivative of ``structures.internal_loads`` at ``span_fraction`` along ``direction``
    (all dofs) at ``q``: central differences with a step of 1e-6 m or rad in the direction's
    largest dof.

    Parameters
    ----------
    beam : structures.Beam
    q : (n_dof,) ndarray
        The configuration (m, rad; G).
    direction : (n_dof,) ndarray
        The dofs' change.
    span_fraction : float
        In [0, 1], from the root.
    """
    h = 1e-6 / max(float(np.abs(direction).max()), 1e-300)
    plus = st.internal_loads(beam, q + h * direction, span_fraction)[0]
    minus = st.internal_loads(beam, q - h * direction, span_fraction)[0]
    return (plus - minus) / (2.0 * h)


def _residual_deflection(stiffness, shapes: np.ndarray, modal_stiffness: np.ndarray, loads: np.ndarray) -> np.ndarray:
    """``(K^-1 - Phi K_r^-1 Phi^T) loads``: the static deflection under ``loads`` (free dofs;
    one column or several) that the modes ``Phi`` miss."""
    full = spla.splu(sp.csc_matrix(stiffness)).solve(loads)
    return full - shapes @ np.linalg.solve(modal_stiffness, shapes.T @ loads)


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
    pitch : RootPitch or None
        The root pitch's gains, when it is an actuation (the last of ``names``).
    accelerations : tuple of str
        The acceleration inputs (rad/s^2): ``<name>_acc`` of each surface with inertia, then
        ``root_pitch_acc``.
    acceleration_modal, acceleration_root : (n_modes, k), (6, k)
        Their modal forces and the clamp's reaction per rad/s^2 (the inertia loads).
    """

    names: tuple
    vertex: np.ndarray
    modal_force: np.ndarray
    hinge_force_gain: np.ndarray
    hinge_modal: np.ndarray
    hinge_deflection: np.ndarray
    pitch: "RootPitch | None" = None
    accelerations: tuple = ()
    acceleration_modal: np.ndarray | None = None
    acceleration_root: np.ndarray | None = None

    @property
    def n_controls(self) -> int:
        """The actuations (the surfaces, then the root pitch if modelled): the deflection-like
        inputs of the aerodynamic model."""
        return len(self.names)

    @property
    def surfaces(self) -> tuple:
        """The control surfaces' names (the actuations with a hinge)."""
        return self.names[:self.n_hinges]

    @property
    def n_hinges(self) -> int:
        return self.hinge_force_gain.shape[0]

    @property
    def hinge_names(self) -> list:
        """The hinge-moment outputs, ``hinge_<name>``."""
        return [f"hinge_{n}" for n in self.surfaces]

    @classmethod
    def build(cls, wing, strips: StripMap, state: st.BeamState, structure: ModalStructure,
              ring_forces: np.ndarray | None, root_pitch: bool = False,
              gravity: np.ndarray | None = None) -> "ControlGains":
        """The gains of ``wing``'s surfaces on ``strips`` (the condition's deflected map) at
        ``state``, with the steady forces ``ring_forces`` (M+1, N+1, 3) at the ring vertices
        (None: no fixed-force terms, as about the undeformed wing), and with ``root_pitch`` the
        root pitch's (:class:`RootPitch`; ``gravity`` the condition's, m/s^2, G, or None).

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
        hinge_modal = modal_force.T.copy()
        # the surfaces' inertia loads per angular acceleration
        acc_names, acc_modal, acc_root = [], [], []
        J_full = None
        for name in names:
            if not wing.surface(name).has_inertia:
                continue
            J_full = strips.jacobian(state) if J_full is None else J_full
            forces = strips.inertia_forces(state, wing.surface_layout(name)[0], *wing.surface_inertia(name)).ravel()
            acc_names.append(f"{name}_acc")
            acc_modal.append(structure.force_gain @ forces)
            acc_root.append(structure.reaction_of(forces, J_full))
        if root_pitch:
            pitch = RootPitch.build(structure, strips, state, ring_forces, gravity)
            acc_names.append("root_pitch_acc")
            acc_modal.append(pitch.modal_inertia)
            acc_root.append(pitch.root_inertia)
        accelerations = (tuple(acc_names), np.array(acc_modal).reshape(-1, n).T, np.array(acc_root).reshape(-1, 6).T)
        if not root_pitch:
            return cls(names, vertex, modal_force, hinge_force_gain, hinge_modal, second, None, *accelerations)
        # the hinge moments of the steady forces turned with the wing (the body frame's view)
        turned = np.zeros((m, 1)) if ring_forces is None else hinge_force_gain @ pitch.turned_ring_forces[:, None]
        return cls(names + ("root_pitch",), np.hstack([vertex, pitch.vertex[:, None]]),
                   np.hstack([modal_force, pitch.modal_force[:, None]]), hinge_force_gain, hinge_modal,
                   np.hstack([second, turned]), pitch, *accelerations)


@dataclass(frozen=True)
class RootPitch:
    """The root pitch as an actuation: the whole wing turned by ``theta`` (rad, nose up) about
    ``PITCH_AXIS`` through the clamp, as a tunnel model's mount.

    The beam's coordinates stay those of the mount's (turning) frame: the wing's elastic motion
    relative to the clamp. In that frame the free stream and gravity turn by ``-theta``, the
    steady loads with them (fixed-force terms: ``-theta a x f0`` for the forces ``f0`` at the
    lattice vertices, ``-theta a x g`` for gravity), the lattice turns rigidly with the mount
    (its vertices move by ``theta a x (X - X_root)``, the linear UVLM's displacement and
    velocity inputs), and the mount's angular acceleration adds the inertia force ``-M r
    theta''`` of the rigid rotation's dofs ``r`` (the mount's rate and acceleration squared,
    Coriolis and centrifugal, are of second order). The outputs in G (tip, sensors, root
    reaction) add the rigid rotation of their equilibrium values.

    Attributes
    ----------
    vertex : (3 n_v,) lattice vertex displacement per radian (m/rad, G), ``a x (X - X_root)``.
    modal_force : (n_modes,) modal force per radian at fixed aerodynamic forces: the steady
        forces turned by ``-theta`` (N/rad; zero about the undeformed wing).
    turned_ring_forces : (3 n_v,) the steady forces at the ring vertices turned by one radian
        the other way, ``-a x f0`` (N/rad).
    root_force : (6,) the clamp's reaction per radian from the turned steady forces (N, N m).
    gravity_modal, gravity_root : (n_modes,), (6,) the modal force and the reaction per radian
        from gravity turned by ``-theta`` (zero without gravity).
    modal_inertia : (n_modes,) modal force per rad/s^2 of the mount's angular acceleration,
        ``-Phi^T (M r)`` (N m s^2 ... per modal coordinate).
    root_inertia : (6,) the clamp's reaction per rad/s^2, ``(M r)`` at the clamp's rows.
    root_rotation : (6,) the equilibrium's reaction turned with the mount, ``a x R0`` per rad.
    rigid_rows : (n_dof,) ``r``, the dofs' change per radian of the rigid rotation.
    residual : (n_dof,) the static deflection per radian under the turned steady loads that the
        modes miss (the full-order static solution less its modal one): the static correction
        of the outputs, whose modal truncation would otherwise show (the turned lift is a
        chordwise load, which few modes carry).
    root_residual : (6,) the clamp's reaction of the part of ``residual`` due to gravity (N,
        N m per rad; the aerodynamic part is in ``root_force``).
    origin : (3,) the clamp's position, m, G.
    beam, state : the beam and the equilibrium.
    """

    vertex: np.ndarray
    modal_force: np.ndarray
    turned_ring_forces: np.ndarray
    root_force: np.ndarray
    gravity_modal: np.ndarray
    gravity_root: np.ndarray
    modal_inertia: np.ndarray
    root_inertia: np.ndarray
    root_rotation: np.ndarray
    rigid_rows: np.ndarray
    residual: np.ndarray
    root_residual: np.ndarray
    origin: np.ndarray
    beam: st.Beam
    state: st.BeamState

    @classmethod
    def build(cls, structure: ModalStructure, strips: StripMap, state: st.BeamState,
              ring_forces: np.ndarray | None, gravity: np.ndarray | None = None) -> "RootPitch":
        """The root pitch's gains about ``state`` (see the class).

        Parameters
        ----------
        structure : ModalStructure
            The linear structure at ``state`` (modes, gains).
        strips : StripMap
            The strip map of the equilibrium (surfaces deflected).
        state : structures.BeamState
            The equilibrium; its loads are the applied ones (aerodynamic and gravity).
        ring_forces : (n_chord + 1, n_span + 1, 3) ndarray or None
            Steady forces at the ring vertices, N, G (None: none, as about the undeformed wing).
        gravity : (3,) ndarray or None
            Gravity's acceleration of the condition, m/s^2, G (None: none).
        """
        beam = structure.beam
        a = PITCH_AXIS
        origin = beam.nodes[beam.clamped_node] + state.q[6 * beam.clamped_node:6 * beam.clamped_node + 3]
        vertices = strips.vertices(state).reshape(-1, 3)
        vertex = np.cross(a, vertices - origin).ravel()
        rigid = rigid_rotation(beam, state.q, a, origin)
        free = beam.free_dofs
        asm = st.assembler(beam)
        zero = np.zeros(beam.n_dof)
        # the rigid rotation's inertia: M r on the free dofs, and at the clamp
        _, inertia = asm.dynamic_residual(state.q, zero, rigid, None)
        root_inertia = np.concatenate(asm.reactions(state.q, None, zero, rigid)) - np.concatenate(
            asm.reactions(state.q, None))
        modal_inertia = -structure.shapes.T @ inertia
        n = structure.n_modes
        if ring_forces is None:
            turned = np.zeros(vertex.size)
            modal_force, root_force = np.zeros(n), np.zeros(6)
        else:
            turned = -np.cross(a, ring_forces.reshape(-1, 3)).ravel()
            modal_force = structure.ring_force_gain @ turned
            root_force = structure.reaction_gain @ turned
        # the turned steady loads as generalised forces on the free dofs
        P = ring_transpose_matrix(*(d - 1 for d in strips.offsets_B.shape[:2]))
        loads = np.zeros(free.size) if ring_forces is None else strips.jacobian(state)[:, free].T @ (P @ turned)
        gravity_modal, gravity_root = np.zeros(n), np.zeros(6)
        gravity_forces = np.zeros(free.size)
        if gravity is not None and np.any(gravity):
            turned_gravity = st.Loads(gravity=-np.cross(a, gravity))
            # applied loads enter the residual (internal minus applied) with a minus sign
            gravity_forces = -(asm.static(state.q, turned_gravity, tangent=False).r
                               - asm.static(state.q, None, tangent=False).r)
            loads = loads + gravity_forces
            gravity_modal = structure.shapes.T @ gravity_forces
            gravity_root = (np.concatenate(asm.reactions(state.q, turned_gravity))
                            - np.concatenate(asm.reactions(state.q, None)))
        residual = np.zeros(beam.n_dof)
        if np.any(loads):
            residual[free] = structure.residual_deflection(loads)
        # the reaction's correction of the turned aerodynamic forces is in root_force (through
        # structure.reaction_gain); that of the turned gravity here
        root_residual = (structure.root_rows @ structure.residual_deflection(gravity_forces) if np.any(gravity_forces)
                         else np.zeros(6))
        # and of the mount's inertia force on the wing
        root_inertia = root_inertia + structure.root_rows @ structure.residual_deflection(-inertia)
        reaction = np.concatenate(asm.reactions(state.q, state.loads))
        root_rotation = np.concatenate([np.cross(a, reaction[:3]), np.cross(a, reaction[3:])])
        return cls(vertex, modal_force, turned, root_force, gravity_modal, gravity_root, modal_inertia,
                   root_inertia, root_rotation, rigid, residual, root_residual, origin, beam, state)

    def point(self, span_fraction: float) -> np.ndarray:
        """(3,) displacement of the reference line's point at ``span_fraction`` per radian of
        the rigid rotation (m/rad, G): ``a x (x - x_root)`` at the equilibrium."""
        i, j, t = span_nodes(self.beam, span_fraction)
        x = self.beam.nodes + self.state.q.reshape(-1, 6)[:, :3]
        return np.cross(PITCH_AXIS, (1 - t) * x[i] + t * x[j] - self.origin)


def rigid_rotation(beam: st.Beam, q: np.ndarray, axis: np.ndarray, origin: np.ndarray,
                   step: float = 1e-6) -> np.ndarray:
    """(n_dof,) change of the dofs per radian of a rigid rotation of the whole beam at ``q``
    about ``axis`` through ``origin`` (G): the displacements ``axis x (x - origin)`` of the
    deformed nodes and the CRVs' change of ``C = exp(theta axis) exp(psi)``, by central
    differences of the CRV composition (``step`` rad).

    Parameters
    ----------
    beam : structures.Beam
    q : (n_dof,) ndarray
        The configuration (m, rad; G).
    axis : (3,) ndarray
        Unit vector, G.
    origin : (3,) ndarray
        A point of the axis, m, G.
    step : float
        Of the central difference, rad.
    """
    dofs = np.asarray(q, dtype=float).reshape(-1, 6)
    x = beam.nodes + dofs[:, :3]
    out = np.zeros_like(dofs)
    out[:, :3] = np.cross(axis, x - origin)
    psi = dofs[:, 3:]
    current = st.rotation.crv_to_matrix(psi)
    turned = [st.rotation.matrix_to_crv(st.rotation.crv_to_matrix(sign * step * axis) @ current)
              for sign in (1.0, -1.0)]
    out[:, 3:] = (turned[0] - turned[1]) / (2 * step)
    return out.ravel()
