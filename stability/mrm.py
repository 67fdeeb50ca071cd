"""Static aeroelastic deflection by the Modal Rotation Method (MRM; Drachinsky & Raveh, AIAA J
2020, doi:10.2514/1.J058899): a chosen number of the wing's linear modes with nonlinear
kinematics.

The beam's deformation is held by modal coordinates ``xi`` of its linear (unloaded) modes ``Phi``
(mass-normalised, modal stiffness ``K_r``). Their linear dof field ``u = Phi xi`` gives each
segment between consecutive nodes its deformation in the undeformed configuration: the relative
rotation ``dpsi_k = psi_{k+1} - psi_k`` and the stretch and shear ``e_k = du_k - (psi_k +
psi_{k+1}) / 2 x L_k`` (``L_k`` the undeformed segment). The MRM applies them in the rotated
frames, summed from the clamped root::

    C_{k+1} = C_k exp(dpsi_k),     x_{k+1} = x_k + C_k exp(dpsi_k / 2) (L_k + e_k),

so that a large bending rotates the outer segments instead of stretching them (the linear
superposition's error at large deflection), while the strains, and so the elastic energy
``xi^T K_r xi / 2``, stay linear in ``xi``. To first order in ``xi`` the shape is ``Phi xi``.

The static equilibrium is ``K_r xi = J(xi)^T f(q(xi))``: the aerodynamic loads of the steady
UVLM on the lattice of the MRM shape (a follower update: computed anew on every iterate's shape,
with gravity where asked), as generalised forces on the beam's dofs, projected by the Jacobian
``J = dq/dxi`` of the kinematics (central differences of the map, steps of 1e-6 of the largest
coordinate, at least 1e-9). It is solved by a fixed-point iteration ``xi <- K_r^-1 J^T f`` with
Anderson's acceleration (as :func:`~stability.static_equilibrium`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

import aerowarp
import structures as st

from .results import Saved, attrs_of, variable

__all__ = ["ModalRotationEquilibrium", "modal_rotation_equilibrium", "modal_rotation_flutter", "modal_rotation_jacobian",
           "modal_rotation_shape"]


@dataclass(frozen=True)
class ModalRotationEquilibrium(Saved):
    """A static aeroelastic equilibrium of the Modal Rotation Method.

    Attributes
    ----------
    modal_coordinates : (n_modes,) ``xi``, per the mass-normalised linear modes.
    frequencies_hz : (n_modes,) the linear modes' frequencies, Hz.
    beam_state : structures.BeamState
        The MRM shape as the beam's dofs (displacement m, CRV, G), with the loads of its
        equilibrium.
    linear_displacements : (n_nodes, 3) m, G, the linear superposition ``Phi xi`` of the same
        coordinates (what linear kinematics would put there).
    tip_displacement : (3,) m, G, of the reference line's tip (MRM).
    lift : float, N, normal to the stream, meshed half.
    lattice : aerowarp.Lattice, the deformed lattice of the last aerodynamic solve.
    iterations : int, the fixed-point iterations.
    history : tuple of float, the relative update of each iteration.
    model, condition : what it was solved for (AeroelasticModel, FlightCondition).
    timings : dict, seconds ("aero": the UVLM solves, "structure": the kinematics and projection).
    modes : (n_dof, n_modes) the linear modes on all the beam's dofs (zero at the clamp).
    vertex_forces : (n_chord + 1, n_span + 1, 3) N, G, the last solve's forces at the rings'
        vertices.
    """

    modal_coordinates: np.ndarray
    frequencies_hz: np.ndarray
    beam_state: st.BeamState = field(repr=False)
    linear_displacements: np.ndarray = field(repr=False)
    tip_displacement: np.ndarray
    lift: float
    lattice: object = field(repr=False)
    iterations: int
    history: tuple
    model: object = field(repr=False)
    condition: object = None
    timings: dict = field(default_factory=dict)
    modes: np.ndarray | None = field(default=None, repr=False)
    vertex_forces: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_modes(self) -> int:
        return self.modal_coordinates.size

    @property
    def velocity(self) -> float:
        return self.condition.velocity

    def rotated_modes(self):
        """The linear modes rotated by the deformation: the MRM kinematics' tangent ``dq/dxi`` at
        the equilibrium's coordinates, as a :class:`~stability.ModalBasis` (the linear modes'
        frequencies, unit generalised masses) for :func:`~stability.generalized_aero_forces`:
        the MRM's flutter model (:func:`modal_rotation_flutter`)."""
        from .gaf import ModalBasis

        beam = self.beam_state.beam
        jac = modal_rotation_jacobian(beam, self.modes, self.modal_coordinates)
        return ModalBasis(self.frequencies_hz, jac.reshape(beam.n_nodes, 6, self.n_modes))

    def beam_tangent(self) -> tuple:
        """The geometrically exact beam's tangent at the MRM shape on the rotated modes:
        ``(J^T M J, J^T (K_t - K_f) J)`` (n_modes, n_modes) each, ``J`` =
        :meth:`rotated_modes`' shapes, ``M`` and ``K_t`` the beam's mass and tangent stiffness
        at the shape (``structures.linear_matrices``), ``K_f`` the load stiffness of the last
        solve's aerodynamic forces held at the lattice's vertices (as
        :class:`~stability.linear.ModalStructure`'s). The MRM's own model is the linear modes'
        (unit masses, ``(2 pi f)^2``): its potential's Hessian lacks the geometric stiffness of
        the internal forces its few modes cannot carry (the shear and axial forces), which the
        beam's tangent has.
        """
        beam = self.beam_state.beam
        free = beam.free_dofs
        strips = self.model.strips_for(self.condition)
        state = st.BeamState(beam, self.beam_state.q)
        mass, _, stiffness = st.linear_matrices(beam, state)
        k_f = strips.load_stiffness(state, strips.ring_transpose(self.vertex_forces))[free][:, free]
        jac = modal_rotation_jacobian(beam, self.modes, self.modal_coordinates)[free]
        return jac.T @ (mass @ jac), jac.T @ ((stiffness - k_f) @ jac)

    @property
    def alpha_deg(self) -> float:
        return self.model.alpha_deg

    def to_xarray(self):
        """The equilibrium as an ``xarray.Dataset``: ``modal_coordinates`` (dim ``mode``),
        ``displacement`` and ``linear_displacement`` (``node``, ``axis``), ``rotation`` (CRV),
        ``tip_displacement``; the condition in the attrs."""
        from .results import AXES, _condition_attrs, _xarray

        xr = _xarray()
        q = self.beam_state.q.reshape(-1, 6)
        coords = {"mode": np.arange(self.n_modes), "node": np.arange(q.shape[0]), "axis": list(AXES)}
        data = {
            "modal_coordinates": variable("mode", self.modal_coordinates, "1", "per mass-normalised mode"),
            "frequencies_hz": variable("mode", self.frequencies_hz, "Hz"),
            "displacement": variable(("node", "axis"), q[:, :3], "m", "MRM shape, G"),
            "rotation": variable(("node", "axis"), q[:, 3:], "rad", "CRV of the sections' rotation, G"),
            "linear_displacement": variable(("node", "axis"), self.linear_displacements, "m",
                                            "linear superposition of the same modal coordinates"),
            "tip_displacement": variable("axis", self.tip_displacement, "m"),
            "lift": variable((), self.lift, "N", "normal to the free stream, meshed half"),
        }
        attrs = attrs_of(kind="modal_rotation_equilibrium", wing=self.model.wing.name, iterations=self.iterations,
                         n_modes=self.n_modes, **_condition_attrs(self.condition))
        return xr.Dataset(data, coords, attrs=attrs)


def modal_rotation_shape(beam: st.Beam, shapes: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """The beam's dofs (n_dof,) of the MRM shape of modal coordinates ``xi`` (module docstring).

    Parameters
    ----------
    beam : structures.Beam
        Clamped at node 0, its nodes in order along the reference line.
    shapes : (n_dof, n_modes) ndarray
        The linear modes on all dofs (zero at the clamp), displacement m and small rotation rad
        (G) per unit coordinate.
    xi : (n_modes,) ndarray
        Modal coordinates.
    """
    u = (np.asarray(shapes) @ np.asarray(xi, dtype=float)).reshape(-1, 6)
    disp, rot = u[:, :3], u[:, 3:]
    nodes = beam.nodes
    d_psi = np.diff(rot, axis=0)
    arms = np.diff(nodes, axis=0)
    stretch = np.diff(disp, axis=0) - 0.5 * np.cross(rot[:-1] + rot[1:], arms)
    whole = st.rotation.crv_to_matrix(d_psi)                 # (n_seg, 3, 3)
    half = st.rotation.crv_to_matrix(0.5 * d_psi)
    n = nodes.shape[0]
    frames = np.empty((n, 3, 3))
    positions = np.empty((n, 3))
    frames[0] = st.rotation.crv_to_matrix(rot[0])
    positions[0] = nodes[0] + disp[0]
    for k in range(n - 1):
        positions[k + 1] = positions[k] + frames[k] @ (half[k] @ (arms[k] + stretch[k]))
        frames[k + 1] = frames[k] @ whole[k]
    q = np.empty((n, 6))
    q[:, :3] = positions - nodes
    q[:, 3:] = st.rotation.matrix_to_crv(frames)
    return q.ravel()


def modal_rotation_jacobian(beam: st.Beam, shapes: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """(n_dof, n_modes) ``dq/dxi`` of :func:`modal_rotation_shape` at ``xi``: central differences
    with steps of 1e-6 of the largest coordinate (at least 1e-9).

    Parameters
    ----------
    beam : structures.Beam
    shapes : (n_dof, n_modes) ndarray
        The linear modes on all dofs.
    xi : (n_modes,) ndarray
        Modal coordinates.
    """
    xi = np.asarray(xi, dtype=float)
    step = 1e-6 * max(float(np.abs(xi).max(initial=0.0)), 1e-3)
    jac = np.empty((beam.n_dof, xi.size))
    for j in range(xi.size):
        e = np.zeros(xi.size)
        e[j] = step
        jac[:, j] = (modal_rotation_shape(beam, shapes, xi + e) - modal_rotation_shape(beam, shapes, xi - e)) / (2 * step)
    return jac


def _chain_check(beam: st.Beam) -> None:
    """The MRM's chain: the clamp at node 0 and each element's nodes consecutive."""
    if beam.clamped_node != 0 or np.any(np.diff(np.asarray(beam.elements), axis=1) != 1) or np.any(
            np.asarray(beam.elements)[1:, 0] != np.asarray(beam.elements)[:-1, -1]):
        raise ValueError("modal_rotation_equilibrium needs a beam clamped at node 0 with its nodes in order "
                         "along the reference line (a single chain of elements)")


def modal_rotation_equilibrium(
    wing,
    velocity: float,
    density: float = 1.225,
    alpha_deg: float | None = None,
    n_modes: int = 16,
    gravity: bool = False,
    initial: ModalRotationEquilibrium | None = None,
    device: str | None = None,
    settings=None,
    **options,
) -> ModalRotationEquilibrium:
    """The static aeroelastic equilibrium of ``wing`` by the Modal Rotation Method: ``n_modes``
    linear modes of the unloaded (pitched) beam with modal-rotation kinematics and follower
    aerodynamic loads (module docstring).

    Parameters
    ----------
    wing : WingModel or AeroelasticModel
        The wing (its beam clamped at node 0, nodes in order along the span).
    velocity : float
        Free-stream speed, m/s.
    density : float
        Air density, kg/m^3.
    alpha_deg : float or None
        Root pitch, deg (None: 0, or the model's).
    n_modes : int
        Linear modes of the basis.
    gravity : bool
        Gravity on the beam's masses (as generalised forces on the MRM shape).
    initial : ModalRotationEquilibrium or None
        An MRM equilibrium of the same model and modes to start from (a sweep's previous speed).
    device : str or None
        Warp device of the aerodynamics (None: "cpu", or the model's).
    settings : StaticSettings or None
        Tolerance (on the modal coordinates' update, relative to the largest), iteration limit
        and Anderson memory.
    **options
        The fields of :class:`~stability.StaticSettings` as keywords.
    """
    from .linear import ModalStructure
    from .model import as_model
    from .settings import StaticSettings, resolve
    from .static import AeroelasticConvergenceError, _anderson

    model = as_model(wing, alpha_deg, device, "modal_rotation_equilibrium")
    settings = resolve(StaticSettings, settings, options, "modal_rotation_equilibrium")
    if isinstance(n_modes, bool) or np.ndim(n_modes) != 0 or int(n_modes) != n_modes or n_modes < 1:
        raise ValueError(f"n_modes must be a positive integer, got {n_modes!r}")
    condition = model.condition(velocity, density, gravity)
    beam = model.beam
    _chain_check(beam)
    free = beam.free_dofs
    structure = ModalStructure.build(beam, st.BeamState.undeformed(beam), model.strips_for(condition), None,
                                     n_modes=int(n_modes))
    shapes = np.zeros((beam.n_dof, structure.n_modes))
    shapes[free] = structure.shapes
    asm = model.assembler
    extra = model.extra_loads(condition)
    xi = np.zeros(structure.n_modes)
    if initial is not None:
        model.check_result(initial, "initial")
        if initial.n_modes != structure.n_modes:
            raise ValueError(f"initial has {initial.n_modes} modes, this solve {structure.n_modes}")
        xi = initial.modal_coordinates.copy()
    cache = aerowarp.SteadyCache(warm_start=True)
    history, targets, updates = [], [], []
    timings = {"aero": 0.0, "structure": 0.0}

    def dofs(x):
        return modal_rotation_shape(beam, shapes, x)

    with aerowarp.blas_threads(model.device):
        for it in range(1, settings.max_iter + 1):
            t0 = time.perf_counter()
            state = st.BeamState(beam, dofs(xi))
            try:
                lattice, sol, aero = model.aero_loads(state, condition, cache)
            except aerowarp.lattice.SymmetryPlaneError as err:
                raise AeroelasticConvergenceError(f"MRM iteration diverges at {velocity} m/s: the shape of "
                                                  f"iteration {it} is no lattice ({err})", history) from err
            t1 = time.perf_counter()
            loads = aero + extra
            applied = -(asm.static(state.q, loads, tangent=False).r - asm.static(state.q, None, tangent=False).r)
            jac = modal_rotation_jacobian(beam, shapes, xi)[free]
            target = np.linalg.solve(structure.K, jac.T @ applied)
            timings["aero"] += t1 - t0
            timings["structure"] += time.perf_counter() - t1
            update = target - xi
            history.append(float(np.abs(update).max() / max(np.abs(target).max(), 1e-300)))
            if history[-1] <= settings.tol:
                xi = target
                break
            if not np.isfinite(history[-1]) or (it > 10 and history[-1] > 1e3 * min(history)):
                raise AeroelasticConvergenceError(f"MRM iteration diverges at {velocity} m/s", history)
            targets.append(target)
            updates.append(update)
            del targets[:-(settings.memory + 1)], updates[:-(settings.memory + 1)]
            xi = _anderson(targets, updates)
        else:
            raise AeroelasticConvergenceError(f"MRM iteration did not converge in {settings.max_iter} iterations "
                                              f"at {velocity} m/s", history)
    state = st.BeamState(beam, dofs(xi), loads=loads)
    linear = (shapes @ xi).reshape(-1, 6)[:, :3]
    return ModalRotationEquilibrium(xi, np.asarray(structure.frequencies_hz, dtype=float), state, linear,
                                    state.displacements[beam.tip_node].copy(), float(sol.force[2]), lattice, it,
                                    tuple(history), model, condition, timings, shapes,
                                    np.asarray(sol.vertex_forces[0]).copy())


def modal_rotation_flutter(
    wing,
    velocities,
    density: float = 1.225,
    alpha_deg: float | None = None,
    n_modes: int = 16,
    method="pk",
    reduced_frequencies=None,
    ramp_step: float = 2.0,
    n_tracked: int | None = None,
    beam_tangent: bool = False,
    deformed_lattice: bool = False,
    device: str | None = None,
    settings=None,
    **options,
):
    """Flutter about the MRM's static equilibria, in the MRM's approximation (the AePW3 study's
    second tool chain): at each speed the MRM equilibrium (:func:`modal_rotation_equilibrium`,
    started from the previous speed's), its linear modes rotated by the deformation
    (:meth:`ModalRotationEquilibrium.rotated_modes`), their GAFs on the undeformed (pitched)
    wing's lattice (:func:`~stability.generalized_aero_forces`) and the modal structure of the
    linear modes (unit masses, ``(2 pi f)^2`` stiffness: the MRM's elastic energy); the roots at
    the speed by
    the frequency-domain ``method``, each mode followed on that table from the sweep's first
    speed up in steps of at most ``ramp_step``.

    Parameters
    ----------
    wing : WingModel or AeroelasticModel
        The wing.
    velocities : (n_v,) array_like
        Increasing free-stream speeds, m/s.
    density : float
        Air density, kg/m^3.
    alpha_deg : float or None
        Root pitch, deg (None: 0, or the model's).
    n_modes : int
        Linear modes of the MRM basis (and of the flutter model).
    method : {"pk", "g", "k"} or callable
        As :func:`~stability.frequency_domain_flutter`'s ("k" is refused: its branches are not
        followed one speed at a time).
    reduced_frequencies : array_like or None
        Of each speed's table (None: chosen from the modes and ``velocities``).
    ramp_step : float
        m/s, the largest step of each table's continuation from the first speed.
    n_tracked : int or None
        The lowest modes followed (None: half the basis; the highest modes of the deformed
        structure may need reduced frequencies above the table's).
    beam_tangent : bool
        The structure of the beam's tangent at the MRM shape on the rotated modes
        (:meth:`ModalRotationEquilibrium.beam_tangent`) instead of the linear modes' (the MRM's).
    deformed_lattice : bool
        The GAFs about the MRM shape's lattice instead of the undeformed wing's (the MRM's).
    device : str or None
        Warp device.
    settings : StaticSettings or None
        Of the MRM statics.
    **options
        The fields of :class:`~stability.StaticSettings` as keywords.

    Returns
    -------
    FrequencyDomainResult
        ``tip_deflection`` the MRM equilibria's tip z; ``settings["equilibria"]`` their tip
        displacements (m, G).
    """
    from .flutter import find_events
    from .frequency_domain import FrequencyDomainResult, _solver, k_method, retracked
    from .gaf import generalized_aero_forces
    from .model import as_model
    from .settings import StaticSettings, resolve

    velocities = np.asarray(velocities, dtype=float)
    if velocities.ndim != 1 or velocities.size < 2 or np.any(np.diff(velocities) <= 0) or velocities[0] <= 0:
        raise ValueError("velocities must be an increasing 1-D array of at least two positive speeds (m/s)")
    if not (np.isfinite(ramp_step) and ramp_step > 0):
        raise ValueError(f"ramp_step must be a positive speed (m/s), got {ramp_step!r}")
    solver = _solver(method)
    if solver is k_method:
        raise ValueError("modal_rotation_flutter: method 'k' has no root at a given speed; use 'pk' or 'g'")
    model = as_model(wing, alpha_deg, device, "modal_rotation_flutter")
    settings = resolve(StaticSettings, settings, options, "modal_rotation_flutter")
    v0 = float(velocities[0])
    roots, vectors, ks, tips, equilibria, basis_shares = [], [], [], [], [], []
    eq, gaf = None, None
    for v in velocities:
        eq = modal_rotation_equilibrium(model, float(v), density, n_modes=n_modes, initial=eq, settings=settings)
        gaf = generalized_aero_forces(model, eq.rotated_modes(), reduced_frequencies,
                                      equilibrium=eq if deformed_lattice else None,
                                      speed_range=(v0, float(velocities[-1])))
        if beam_tangent:
            mass, stiffness = eq.beam_tangent()
            gaf = dataclasses.replace(gaf, mass=mass, stiffness=stiffness)
        ramp = np.linspace(v0, v, max(2, int(np.ceil((v - v0) / ramp_step)) + 1)) if v > v0 else np.array([v, v + 1e-3])
        p, x, k = solver(gaf, ramp, density, n_tracked or max(1, int(n_modes) // 2))
        at = -1 if v > v0 else 0
        roots.append(p[at])
        vectors.append(x[at])
        ks.append(k[at])
        tips.append(float(eq.tip_displacement[2]))
        equilibria.append(eq.tip_displacement.tolist())
        basis_shares.append(gaf.shares)
    roots, vectors_all, ks = retracked(np.array(roots), np.array(vectors), np.array(ks))
    with np.errstate(invalid="ignore", divide="ignore"):
        damping = -roots.real / np.abs(roots)
    freq = roots.imag / (2 * np.pi)
    tip = np.array(tips)
    weights = np.abs(vectors_all) ** 2                                   # (n_v, n, n_t)
    weights = weights / np.maximum(weights.sum(axis=1, keepdims=True), 1e-300)
    shares = np.einsum("vnt,vns->vts", weights, np.array(basis_shares))
    events = find_events(velocities, damping, freq, tip)
    name = getattr(solver, "__name__", "custom").replace("_method", "")
    info = dict(method=f"mrm-{name}", density=float(density), alpha_deg=model.alpha_deg, n_modes=int(n_modes),
                semichord=gaf.semichord, equilibria=equilibria, beam_tangent=bool(beam_tangent),
                deformed_lattice=bool(deformed_lattice))
    return FrequencyDomainResult(velocities, roots.copy(), damping, freq, roots, tip, events, info, model,
                                 None, None, shares, None, ks, info["method"], gaf)
