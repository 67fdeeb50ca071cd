"""The linear aeroelastic model of a wing about its (deformed) equilibrium.

Chain, per speed: static aeroelastic equilibrium (``deformed=True``) or the undeformed pitched
wing; the beam linearised and projected on its modes with the lattice gains
(:class:`~stability.linear.ModalStructure`); the linear UVLM about the same lattice with a frozen
wake (``aerowarp.LinearUVLM``), its inputs and outputs projected on the modes, the gust input
convected across the lattice by a delay line (:class:`~stability.reduction.ConvectedGustSystem`);
a rational Krylov reduced-order model of it (:class:`~stability.reduction.KrylovBasis`, in the
coordinates of :class:`~stability.reduction.WakeProfiles`), grown until the a-posteriori error
estimate of the coupled structural eigenvalues (:mod:`stability.fullorder`) is below
``rom_tol``, optionally balanced and truncated (:func:`~stability.reduction.balanced_truncation`);
the coupled discrete-time system (:func:`~stability.statespace.couple`). The work is split in two stages: :func:`linearise`
(equilibrium and full-order model: Warp kernels) and :func:`reduce` (dense algebra only), so
that a sweep can run them side by side (:func:`~stability.flutter_sweep`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

import aerowarp

from .linear import ControlGains, ModalStructure
from .model import AeroelasticModel, FlightCondition, as_model
from .fullorder import ResponseCheck, RomError, estimate_rom_error
from .reduction import (ConvectedGustSystem, KrylovBasis, WakeProfiles, balanced_truncation,
                        convected_gust_maps, moment_vectors, uniform_gust_map)
from .settings import LinearSettings, StaticSettings, resolve
from .static import StaticEquilibrium, solve_equilibrium
from .statespace import (AeroelasticSystem, couple, has_decomposition, select_signals, sensor_label,
                         with_upstream_aero)

__all__ = ["LinearModel", "linear_model", "linear_system", "linearise", "reduce", "rescaled", "rescaled_aero"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LinearModel:
    """A linear aeroelastic model and what it was built from.

    Attributes
    ----------
    system : AeroelasticSystem
        The coupled system.
    structure : ModalStructure
        The modal structural model.
    rom : stability.reduction.ReducedSystem
        The reduced aerodynamic model.
    equilibrium : StaticEquilibrium or None
        The equilibrium linearised about (None for ``deformed=False``).
    velocity : float
        Free-stream speed, m/s.
    tip_deflection : float
        z (G) displacement of the equilibrium's tip, m (0 for ``deformed=False``).
    timings : dict
        Seconds per stage ("equilibrium", "structure", "uvlm", "reduction" (the Krylov basis
        and its projections), "error_estimate" (the full-order solves of the error control),
        "eigenvalues" (of the coupled models the control estimated), "balancing", "coupling";
        with control surfaces "surfaces", their reduced models with their response check,
        built on a second thread beside the others where the process has more than one CPU
        thread, so that the stages then add up to more than the wall time).
    gust_reference : (3,) ndarray or None
        The point whose gust velocity is the input ``gust_w``, m, G frame (None for a uniform
        gust input).
    model : AeroelasticModel or None
        The model it was built from.
    condition : FlightCondition or None
        The flight condition it was built at.
    settings : LinearSettings or None
        The settings it was built with.
    error : RomError or None
        The a-posteriori error estimate of the reduced aerodynamics per structural mode (None
        without error control, ``rom_tol=None``).
    full_aero : the full-order aerodynamic system it was reduced from (the projected linear
        UVLM), for :func:`~stability.full_order_eigenvalues`.
    controls : ControlGains or None
        The control surfaces' gains (None for a wing without surfaces).
    """

    system: AeroelasticSystem
    structure: ModalStructure
    rom: object
    equilibrium: StaticEquilibrium | None
    velocity: float
    tip_deflection: float
    timings: dict = field(default_factory=dict)
    gust_reference: np.ndarray | None = None
    model: AeroelasticModel | None = field(default=None, repr=False)
    condition: FlightCondition | None = None
    settings: LinearSettings | None = None
    error: RomError | None = None
    full_aero: object = field(default=None, repr=False)
    controls: ControlGains | None = field(default=None, repr=False)

    def frequency_response(self, frequencies_hz, inputs=None, outputs=None):
        """The discrete model's frequency response between named signals at ``frequencies_hz``
        (below the Nyquist frequency of ``dt``): a :class:`~stability.results.FrequencyResponse`
        (``to_xarray()``, ``save``).

        Parameters
        ----------
        frequencies_hz : (n_f,) array_like
            Hz, in [0, 1 / (2 dt)).
        inputs, outputs : sequence of str or None
            Signal names (None: all); as :meth:`statespace`.
        """
        from .results import FrequencyResponse

        f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
        dt = self.system.dt
        if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0) or np.any(f >= 0.5 / dt):
            raise ValueError(f"frequencies_hz must be in [0, {0.5 / dt:.6g}) Hz (the Nyquist frequency of "
                             f"dt = {dt:.4g} s), got {frequencies_hz!r}")
        sys = self.statespace(inputs, outputs)
        A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
        eye = np.eye(A.shape[0])
        response = np.array([C @ np.linalg.solve(np.exp(2j * np.pi * fk * dt) * eye - A, B) + D for fk in f])
        c = self.condition
        attrs = dict(velocity=self.velocity, dt=dt) if c is None else dict(
            velocity=c.velocity, density=c.density, alpha_deg=c.alpha_deg, dt=dt)
        return FrequencyResponse(f, response, tuple(sys.output_labels), tuple(sys.input_labels), attrs)

    def statespace(self, inputs=None, outputs=None, continuous: bool = False):
        """The coupled system as a ``control.StateSpace`` with the chosen signals (see
        :func:`linear_system`).

        Parameters
        ----------
        inputs, outputs : sequence of str or None
            Signal names to keep, in order (None: all).
        continuous : bool
            The continuous-time model by the inverse Tustin map instead of the discrete one.
        """
        system = self.system.statespace()
        if inputs is not None or outputs is not None:
            system = select_signals(system, inputs, outputs)
        if continuous:
            from .timebase import to_continuous

            system = to_continuous(system)
        return system


def linear_model(
    wing,
    velocity: float,
    density: float = 1.225,
    alpha_deg: float | None = None,
    deformed: bool = True,
    gravity: bool = False,
    equilibrium: StaticEquilibrium | None = None,
    device: str | None = None,
    settings: LinearSettings | None = None,
    controls=None,
    **options,
) -> LinearModel:
    """The linear aeroelastic model of ``wing`` at one speed.

    Parameters
    ----------
    wing : WingModel or AeroelasticModel
        The wing (an AeroelasticModel built once serves many speeds).
    velocity : float
        Free-stream speed, m/s.
    density : float
        Air density, kg/m^3.
    alpha_deg : float or None
        Root pitch, deg, nose up (None: 0, or the model's).
    deformed : bool
        Linearise about the static aeroelastic equilibrium (True) or about the undeformed
        pitched wing, with the steady aerodynamics on it but no deformation and no load stiffness.
    gravity : bool
        Gravity on the beam's masses (in the equilibrium and its load stiffness).
    equilibrium : StaticEquilibrium or None
        An equilibrium of the same model to start the static solve from (sweeps).
    device : str or None
        Warp device of the aerodynamics (None: "cpu", or the model's).
    settings : LinearSettings or None
        Modes, Krylov order and frequencies, damping, balancing, gust model
        (defaults: ``LinearSettings()``).
    controls : mapping or None
        Control-surface deflections of the equilibrium, {name: deg} (the trim); the model's
        inputs are their changes, in radians.
    **options
        The fields of :class:`~stability.LinearSettings` as keywords (``n_modes``,
        ``krylov_order``, ``krylov_frequencies``, ``rom_tol``, ``gust_tol``,
        ``max_enrichments``, ``speed_range``, ``damping_ratio``, ``stabilise``,
        ``balance_tol``, ``convected_gust``).
    """
    model = as_model(wing, alpha_deg, device, "linear_model")
    condition = model.condition(velocity, density, gravity, controls)
    settings = resolve(LinearSettings, settings, options, "linear_model")
    with aerowarp.blas_threads(model.device):
        stage = linearise(model, condition, settings, deformed, equilibrium)
        return reduce(stage, settings)


@dataclass(frozen=True)
class Linearised:
    """What :func:`linearise` hands to :func:`reduce`: the full-order projected model.

    Attributes
    ----------
    model, condition : what it was built for. structure : ModalStructure.
    projected : the projected linear UVLM (aerowarp.LinearSystem, or a ConvectedGustSystem).
    equilibrium : StaticEquilibrium or None. tip : m, the equilibrium's tip z.
    reference : (3,) m, G, the gust reference point (None for a uniform gust).
    timings : seconds per stage.
    """

    model: AeroelasticModel
    condition: FlightCondition
    structure: ModalStructure
    projected: object
    equilibrium: StaticEquilibrium | None
    tip: float
    reference: np.ndarray | None
    timings: dict
    controls: ControlGains | None = None

    @property
    def velocity(self) -> float:
        return self.condition.velocity

    @property
    def input_names(self) -> list:
        """The coupled system's exogenous inputs: each surface's deflection (rad) and the root
        pitch (rad, with ``root_pitch``), their rates (rad/s, ``<name>_rate``), ``gust_w``, then
        the accelerations (rad/s^2) of the surfaces with inertia (``<name>_acc``) and of the
        root pitch (``root_pitch_acc``)."""
        names = [] if self.controls is None else list(self.controls.names)
        accelerations = [] if self.controls is None else list(self.controls.accelerations)
        return names + [f"{n}_rate" for n in names] + ["gust_w"] + accelerations

    @property
    def n_controls(self) -> int:
        return _n_controls(self.controls)


def linearise(model: AeroelasticModel, condition: FlightCondition, settings: LinearSettings,
              deformed: bool = True, equilibrium: StaticEquilibrium | None = None,
              static_settings: StaticSettings = StaticSettings()) -> Linearised:
    """Equilibrium, linear structure and the projected full-order linear UVLM (the Warp work of
    :func:`linear_model`).

    Parameters
    ----------
    model : AeroelasticModel
        The wing at its angle on its device.
    condition : FlightCondition
        At the model's angle.
    settings : LinearSettings
        Modes, damping and gust model (the reduction settings are used by :func:`reduce`).
    deformed : bool
        About the static aeroelastic equilibrium (True) or the undeformed pitched wing.
    equilibrium : StaticEquilibrium or None
        An equilibrium of the same model to start the static solve from.
    static_settings : StaticSettings
        Of the static solve.
    """
    model.check_condition(condition)
    t0 = time.perf_counter()
    wing = model.wing
    if deformed:
        eq = solve_equilibrium(model, condition, static_settings, equilibrium)
        state, lattice = eq.beam_state, eq.lattice
        tip = float(eq.tip_displacement[2])
    else:
        eq = None
        state = model.undeformed(condition)
        lattice = model.lattice(None, condition=condition)
        tip = 0.0
    t1 = time.perf_counter()
    velocity = condition.velocity
    wake_rows = max(1, int(round(wing.wake_length_chords * wing.n_chord)))
    lin = aerowarp.LinearUVLM(lattice, np.array([velocity, 0.0, 0.0]), condition.density, wake_rows,
                              device=model.device)
    # the load stiffness of the linear UVLM's own reference forces (its finite frozen wake), so
    # that the model is the exact derivative of one nonlinear residual
    ring_forces = lin.reference_forces.reshape(wing.n_chord + 1, wing.n_span + 1, 3) if deformed else None
    t2 = time.perf_counter()
    n_modes = settings.n_modes
    strips = model.strips_for(condition)
    structure = ModalStructure.build(model.beam, state, strips, ring_forces, n_modes=n_modes,
                                     damping_ratio=settings.damping_ratio)
    controls = (ControlGains.build(wing, strips, state, structure, ring_forces, settings.root_pitch,
                                   model.extra_loads(condition).gravity)
                if wing.control_surfaces or settings.root_pitch else None)
    t3a = time.perf_counter()
    n_v = structure.vertex_gain.shape[0] // 3
    reference = np.array(lattice.surfaces[0][0, 0], dtype=float)
    gust_maps = (convected_gust_maps(lattice, velocity * lin.dt, reference) if settings.convected_gust
                 else uniform_gust_map(n_v))
    if controls is None:
        projected = lin.project((structure.vertex_gain, structure.vertex_gain, gust_maps),
                                np.vstack([structure.ring_force_gain, structure.reaction_gain]))
    else:
        projected = _project_with_controls(lin, structure, controls, gust_maps)
    if settings.convected_gust:
        projected = ConvectedGustSystem(projected, 2 * n_modes + 2 * _n_controls(controls))
    t3 = time.perf_counter()
    timings = dict(equilibrium=t1 - t0, structure=t3a - t2, uvlm=(t2 - t1) + (t3 - t3a))
    return Linearised(model, condition, structure, projected, eq, tip,
                      reference if settings.convected_gust else None, timings, controls)


def _project_with_controls(lin, structure: ModalStructure, controls: ControlGains, gust_maps):
    """The projected linear UVLM with the control surfaces' inputs and hinge-moment outputs:
    inputs ``[eta, eta', delta, delta', gust]`` (rad, rad/s for the surfaces), outputs the modal
    forces, the root's aerodynamic share and the hinge moments (N m), with the fixed-force
    terms of the steady loads added to the feedthrough (see :class:`ControlGains`)."""
    n, m = structure.n_modes, controls.n_controls
    moving = np.hstack([structure.vertex_gain, controls.vertex])
    # the moving inputs: the surfaces' deflections, then the root pitch's rigid turn
    out = np.vstack([structure.ring_force_gain, structure.reaction_gain, controls.hinge_force_gain])
    natural = lin.project((moving, moving, gust_maps), out)
    # natural column order [eta, delta, eta', delta', gust] -> [eta, eta', delta, delta', gust]
    p = natural.B_natural.shape[1]
    order = np.r_[0:n, n + m:2 * n + m, n:n + m, 2 * n + m:2 * n + 2 * m, 2 * (n + m):p]
    Dn = natural.D_natural[:, order].copy()
    Dn[:n, 2 * n:2 * n + m] += controls.modal_force
    hinge = slice(n + 6, n + 6 + controls.n_hinges)
    Dn[hinge, :n] += controls.hinge_modal
    Dn[hinge, 2 * n:2 * n + m] += controls.hinge_deflection
    if controls.pitch is not None:          # the clamp's share of the turned steady forces
        Dn[n:n + 6, 2 * n + m - 1] += controls.pitch.root_force
    return aerowarp.LinearSystem(natural.A, natural.B_natural[:, order], natural.C, Dn, natural.dt)


def reduce(stage: Linearised, settings: LinearSettings) -> LinearModel:
    """Krylov reduction with error control, optional balanced truncation and coupling of a
    :func:`linearise` stage (dense work and full-order solves only: no Warp).

    The basis: block moments at the steady point and tangential directions at the structural
    frequencies with the gust's moments over the band (:func:`_automatic_basis`), or block
    moments at ``settings.krylov_frequencies``; then, with ``settings.rom_tol``, rounds of
    tangential directions at the coupled eigenvalues of the modes whose error estimate
    (:func:`~stability.fullorder.estimate_rom_error`) exceeds it.

    With control surfaces, that basis holds the structure's and the gust's inputs only, and
    each surface's deflection with its rate gets a reduced model of its own
    (:func:`_surface_roms`, held to ``gust_tol`` by the same response check; built on a second
    thread beside the main model's rounds where the process has more than one CPU thread,
    :func:`_surface_roms_beside`); the aerodynamic model is the block-diagonal union. The
    structural eigenvalues do not depend on the surfaces' inputs (they only drive the system),
    so the eigenvalue error control and the balanced truncation run as without them, and the
    coupled system's decomposition comes from the blocks'
    (:func:`~stability.statespace.with_upstream_aero`).

    Parameters
    ----------
    stage : Linearised
        The full-order model.
    settings : LinearSettings
        Krylov points and order, error control, stabilisation, balancing.
    """
    structure, projected, velocity = stage.structure, stage.projected, stage.velocity
    n_modes = structure.n_modes
    n_controls = stage.n_controls
    names = stage.input_names
    hinge_names = [] if stage.controls is None else stage.controls.hinge_names
    n_hinges = len(hinge_names)
    pitch = _pitch(stage.controls)
    accelerations = _accelerations(stage.controls)
    sensors = _sensors(structure, settings)
    t3 = time.perf_counter()
    semichord = 0.5 * float(np.mean(stage.model.wing.chord))
    operator = _uvlm_operator(projected)
    # the surfaces' inputs (each deflection with its rate) have reduced models of their own
    # (:func:`_surface_roms`): the structural eigenvalues do not depend on them, so the error
    # control of the modes runs on the structure's and the gust's inputs alone
    first = 2 * n_modes
    surface_columns = [np.array([first + j, first + n_controls + j]) for j in range(n_controls)]
    main_columns = np.r_[0:first, first + 2 * n_controls:projected.B.shape[1]]
    automatic = settings.krylov_frequencies is None
    order = settings.krylov_order or (2 if automatic else 4)
    # a deflection moves the lattice's vertices as the modal inputs do: its steady moments, then
    # the check's full-order responses where the model is off (the gust's points add states that
    # the check does not ask for)
    surface_points = ([1.0] if automatic else
                      [np.exp(1j * k * velocity * projected.dt / semichord) for k in settings.krylov_frequencies])
    tol, rounds, error, gust_error = settings.rom_tol, 0, None, None
    gust_tol = settings.gust_tol if tol is not None else None
    # the response check holds the outputs that drive the structure and the root loads; the
    # hinge moments, local to the surfaces' panels, are reported with their own error
    checked_rows = slice(0, projected.C.shape[0] - n_hinges)
    initial_checks = _gust_check_points(structure, projected.dt) if gust_tol is not None else None
    # the surfaces' own reduced models need nothing of the main model's: begun first, beside it
    surface_roms = (_surface_roms_beside(projected, surface_points, order, surface_columns, initial_checks,
                                         checked_rows, gust_tol, settings) if n_controls else None)
    if automatic:
        basis, _ = _automatic_basis(projected, operator, structure, velocity, semichord, order,
                                    settings.speed_range, main_columns)
    else:
        basis = KrylovBasis(projected, WakeProfiles(operator, surface_points, order, projected.A.n_states))
        for z in surface_points:
            basis.add_moments(z, order, columns=main_columns)

    spent = dict(error_estimate=0.0, eigenvalues=0.0, coupling=0.0)     # seconds

    def coupled(r, scale: float = 1.0):
        start = time.perf_counter()
        system_ = (couple(structure, r.A, r.B, r.C, r.D, r.dt, n_gust=r.B.shape[1] - 2 * n_modes,
                          gust_names=names, extra_outputs=hinge_names, sensors=sensors, pitch=pitch,
                          accelerations=accelerations)
                   if scale == 1.0 else _rescale(structure, r, scale, names, n_controls, hinge_names, sensors,
                                                 pitch, accelerations))
        spent["coupling"] += time.perf_counter() - start
        return system_

    def estimate(full, system_, **kwargs):
        """The error estimate of ``system_``; its eigenvalues (kept for the sweep) timed apart."""
        start = time.perf_counter()
        system_.eigen_left()
        mid = time.perf_counter()
        out = estimate_rom_error(full, structure, system_, tol, rounds, **kwargs)
        spent["eigenvalues"] += mid - start
        spent["error_estimate"] += time.perf_counter() - mid
        return out

    def gust_check(r):
        """The reduced model's response error to the gust input(s) at the check points (the
        control surfaces' models are checked apart, :func:`_surface_roms`): per point the
        largest over the inputs, and the largest overall."""
        start = time.perf_counter()
        results = responses.errors(r, checks, states=False)
        spent["error_estimate"] += time.perf_counter() - start
        per_point = np.max([p for p, _, _ in results], axis=0)
        return per_point, float(per_point.max(initial=0.0))

    exogenous = [(c, None) for c in range(first + 2 * n_controls, projected.B.shape[1])]
    checks = initial_checks if exogenous else None
    # the full-order responses at the check points, solved once for every model checked there
    responses = ResponseCheck(projected, exogenous, checked_rows) if checks is not None else None
    # an undeformed model serving a range of speeds (rescaled) is checked across it too
    others = []
    if settings.speed_range is not None and stage.equilibrium is None:
        lo, hi = settings.speed_range
        grid = np.geomspace(lo, hi, RANGE_CHECKS) if hi > lo else np.array([lo])
        others = [float(v) / velocity for v in grid if not np.isclose(v, velocity, rtol=1e-9)]
    while True:
        rom = _driven_by(basis.project(order), main_columns)
        unstable = np.empty(0) if rom.stable else _unstable_poles(rom)
        system = coupled(rom)
        converged = gust_ok = True
        if tol is not None:
            error, (points, states) = estimate(projected, system, keep_states=True)
            converged = error.converged
            bad = ~error.within_tolerance
            new_points, new_states = [points[bad]], [states[:, bad]]
            for scale in others:
                other, (p_o, x_o) = estimate(_RescaledAero(projected, scale, n_modes, n_controls),
                                             coupled(rom, scale),
                                             keep_states=True)
                converged &= other.converged
                new_points.append(p_o[~other.within_tolerance])
                new_states.append(x_o[:, ~other.within_tolerance])
            if checks is not None:
                per_point, gust_error = gust_check(rom)
                gust_ok = gust_error <= gust_tol
        if (converged and gust_ok and unstable.size == 0) or rounds == settings.max_enrichments:
            break
        rounds += 1
        # repairs: block moments at the spurious poles outside the unit circle (the model then
        # interpolates the full-order response there, where it has no pole), the full-order
        # response of the modes whose estimate is above the tolerance, and the gust's at the
        # check frequencies where its response is off
        for z in unstable:
            basis.add_moments(z, 1, columns=main_columns)
        if not converged:
            # the states of a rescaled speed are directions of the same space: A does not change
            # with the speed, B only by column scaling
            basis.add_directions(np.concatenate(new_points), np.hstack(new_states))
        if not gust_ok:
            bad = per_point > gust_tol
            states_ = responses.full_order(checks[bad])[1]
            for i in range(states_.shape[1]):
                basis.add_directions(checks[bad], states_[:, i])
            checks = _refined_checks(checks, bad)
    if error is not None and gust_error is not None:
        error = dataclasses.replace(error, gust_error=gust_error)
    if unstable.size and settings.stabilise:
        warnings.warn(f"linear_model at {velocity:g} m/s: {unstable.size} spurious pole(s) of the "
                      f"reduced aerodynamics stayed outside the unit circle after {rounds} rounds; "
                      f"they are removed (rom.removed_unstable)", stacklevel=3)
        rom = _driven_by(basis.project(order, stabilise=True), main_columns)
        system = coupled(rom)
        if tol is not None:
            error = estimate(projected, system, gust_error=gust_error)
    if error is not None and not error.converged:
        warnings.warn(f"linear_model at {velocity:g} m/s: the reduced aerodynamics' eigenvalue "
                      f"error estimate is {error.max_damping_error:.2e} after {rounds} rounds of "
                      f"error control (rom_tol {tol:g}); the damping of the modes above it is "
                      f"uncertain to that level", stacklevel=3)
    t4 = time.perf_counter()
    spent_control = sum(spent.values())
    if settings.balance_tol is not None and rom_is_stable(rom):
        weights = np.full(rom.B.shape[1], velocity / semichord)
        weights[:n_modes] = 1.0
        weights[2 * n_modes:2 * n_modes + n_controls] = 1.0      # deflections, as displacements
        # outputs: the root forces and moments (and hinge moments) brought to the modal forces'
        # level of steady gain (of the inputs that drive this model)
        gain = np.abs((rom.frequency_response(1.0) * weights)[:, main_columns]).max(axis=1)
        out_weights = np.ones(rom.C.shape[0])
        hinges = [slice(n_modes + 6 + j, n_modes + 7 + j) for j in range(n_hinges)]
        for rows in (slice(n_modes, n_modes + 3), slice(n_modes + 3, n_modes + 6), *hinges):
            if gain[rows].size:
                out_weights[rows] = gain[:n_modes].max() / max(gain[rows].max(), 1e-300)
        balanced = balanced_truncation(rom, settings.balance_tol, weights, out_weights)
        hsv = balanced.hankel_singular_values
        bound = float(2.0 * hsv[balanced.n_states:].sum() / hsv[0])
        balanced_system = coupled(balanced)
        if tol is None:
            rom, system = balanced, balanced_system
        else:
            check = estimate(projected, balanced_system, balance_bound=bound)
            if checks is not None:
                check = dataclasses.replace(check, gust_error=gust_check(balanced)[1])
            if (check.max_damping_error <= max(tol, error.max_damping_error)
                    and (checks is None or check.gust_error <= max(gust_tol, error.gust_error))):
                rom, system, error = balanced, balanced_system, check
            else:
                log.info("balanced truncation to %d states: error estimate %.2e above the Krylov "
                         "model's %.2e; the Krylov model is kept", balanced.n_states,
                         check.max_damping_error, error.max_damping_error)
    elif settings.balance_tol is not None:
        warnings.warn(f"linear_model at {velocity:g} m/s: the reduced aerodynamics is not stable; "
                      f"the balanced truncation is skipped", stacklevel=3)
    t5 = time.perf_counter()
    balancing = t5 - t4 - (sum(spent.values()) - spent_control)
    waited = surface_seconds = 0.0
    if n_controls:
        # each surface's own reduced model, then all of them beside the structure's and the
        # gust's; the coupled system is block triangular (the surfaces' models are driven by
        # their inputs alone), so its eigenvalues are the main system's and the surfaces' models'
        waited = time.perf_counter()
        blocks, surface_seconds = surface_roms()
        waited = time.perf_counter() - waited
        models, surface_errors, surface_rounds, decompositions = zip(*blocks)
        main_system = system
        rom = _assembled([rom, *models], [main_columns, *surface_columns])
        system = with_upstream_aero(coupled(rom), main_system, _block_decomposition(decompositions))
        rounds = max([rounds, *surface_rounds])
        if tol is not None:
            worst = max(surface_errors)
            worst = worst if error.gust_error is None else max(error.gust_error, worst)
            if has_decomposition(system):
                # main's eigenvalues come first, in main's order, with the same structural parts
                # and the same participation: its estimate is this system's
                error = dataclasses.replace(error, enrichments=rounds, n_states=system.n_aero,
                                            gust_error=worst)
            else:
                error = estimate(projected, system, balance_bound=error.balance_bound, gust_error=worst)
    timings = dict(stage.timings, reduction=time.perf_counter() - t3 - balancing - sum(spent.values()) - waited,
                   balancing=balancing, **spent)
    if n_controls:
        timings["surfaces"] = surface_seconds
    return LinearModel(system, structure, rom, stage.equilibrium, velocity, stage.tip, timings,
                       stage.reference, stage.model, stage.condition, settings, error, projected,
                       stage.controls)


def rom_is_stable(rom) -> bool:
    """Whether every eigenvalue of a reduced system lies inside the unit circle (its projection
    was, or the unstable part was removed from it)."""
    return bool(rom.stable or rom.removed_unstable)


def _unstable_poles(rom) -> np.ndarray:
    """The eigenvalues of a reduced system on or outside the unit circle, one of each conjugate
    pair (upper half plane and real)."""
    z = np.linalg.eigvals(rom.A)
    return z[(np.abs(z) >= 1.0) & (z.imag >= 0.0)]


#: Speeds, spaced geometrically over ``speed_range``, at which an undeformed model that is
#: rescaled to the range is held to the tolerance (besides its own).
RANGE_CHECKS = 5


def _gust_check_points(structure, dt: float) -> np.ndarray:
    """Check frequencies of the gust's response, on the unit circle: half the lowest structural
    frequency, the geometric means of consecutive ones, 1.5 times the highest (below the
    Nyquist limit)."""
    omega = np.unique(np.round(2 * np.pi * np.asarray(structure.frequencies_hz, dtype=float), 9))
    omega = omega[omega > 0]
    check = np.concatenate([[0.5 * omega[0]], np.sqrt(omega[:-1] * omega[1:]), [1.5 * omega[-1]]])
    check = check[check * dt < 0.95 * np.pi]
    return np.exp(1j * check * dt)


def _refined_checks(points: np.ndarray, bad: np.ndarray) -> np.ndarray:
    """New check points halfway (in angle) between each failed point and its neighbours, merged
    with the old ones (kept as they are: their full-order responses are known), by angle."""
    angle = np.angle(points)
    new = set()
    for i in np.flatnonzero(bad):
        if i > 0:
            new.add(0.5 * (angle[i - 1] + angle[i]))
        if i + 1 < angle.size:
            new.add(0.5 * (angle[i] + angle[i + 1]))
    new = np.array(sorted(new - set(angle.tolist())))
    merged = np.concatenate([points, np.exp(1j * new)])
    return merged[np.argsort(np.concatenate([angle, new]), kind="stable")]


def _automatic_basis(projected, operator, structure, velocity: float, semichord: float, order: int,
                     speed_range, columns=None):
    """The reduced basis chosen from the wing: ``order`` block moments at zero frequency; at each
    structural frequency of the basis (at the model's speed and at the ends of ``speed_range``)
    the full-order response to the mode's harmonic motion; the gust input's ``order`` moments
    at reduced frequencies spaced by at most a factor 4 from half the lowest mode's (at the
    highest speed) to the highest mode's (at the lowest speed), below the time step's
    Nyquist limit. ``columns``: the inputs held (default all: the modal ones, then the gust's).
    Returns the basis and its block points (zero frequency, then the gust's)."""
    n = structure.n_modes
    dt = projected.dt
    columns = np.arange(projected.B.shape[1]) if columns is None else np.asarray(columns)
    omega = 2 * np.pi * np.asarray(structure.frequencies_hz, dtype=float)
    lo, hi = speed_range if speed_range is not None else (velocity, velocity)
    speeds = sorted({float(velocity), float(lo), float(hi)})
    # the same reduced frequency is the same z at every speed (one panel a step): dt scales as 1/V
    k_lo = 0.5 * omega.min() * semichord / hi
    k_hi = min(omega.max() * semichord / lo, 0.9 * np.pi * semichord / (velocity * dt))
    gust_columns = columns[columns >= 2 * n]
    gust_points = []
    if gust_columns.size and k_hi > 0:
        count = max(1, int(np.ceil(np.log(max(k_hi / k_lo, 1.0)) / np.log(4.0)))) + 1
        gust_points = [np.exp(1j * k * velocity * dt / semichord) for k in np.geomspace(k_lo, k_hi, count)]
    modal = [(np.exp(1j * w * dt * velocity / v), j, w) for v in speeds for j, w in enumerate(omega)
             if w * dt * velocity / v < 0.95 * np.pi]
    basis = KrylovBasis(projected, WakeProfiles(operator, [1.0, *gust_points], order, projected.A.n_states))
    basis.add_moments(1.0, order, columns=columns)
    if modal:
        u = np.zeros((projected.B.shape[1], len(modal)), dtype=complex)
        for i, (_, j, w) in enumerate(modal):
            u[j, i], u[n + j, i] = 1.0, 1j * w
        points = np.array([z for z, _, _ in modal])
        basis.add_directions(points, projected.solve_shifted(points, projected.B @ u))
    basis.add_moments_at(gust_points, order, columns=gust_columns)
    return basis, [1.0, *gust_points]


def _driven_by(rom, columns):
    """``rom`` with the inputs other than ``columns`` cut from its states (their B columns
    zero; the feedthrough kept): the part of a block model that these inputs drive."""
    B = np.zeros_like(rom.B)
    B[:, columns] = rom.B[:, columns]
    return dataclasses.replace(rom, B=B)


def _assembled(roms, columns):
    """The reduced models of groups of inputs (each driven by its ``columns`` alone, the first
    one's feedthrough for all) side by side: one block-diagonal model, its basis formed when
    first read (tens of MB of fresh memory that the coupled model does not need)."""
    r = [m.n_states for m in roms]
    A = np.zeros((sum(r), sum(r)))
    B = np.zeros((sum(r), roms[0].B.shape[1]))
    at = 0
    for m, cols in zip(roms, columns):
        A[at:at + m.n_states, at:at + m.n_states] = m.A
        B[at:at + m.n_states, cols] = m.B[:, cols]
        at += m.n_states
    first = roms[0]
    hsv = [m.krylov_states for m in roms if m.krylov_states is not None]
    return dataclasses.replace(
        first, A=A, B=B, C=np.hstack([m.C for m in roms]), _basis=_SideBySide([m.basis for m in roms]),
        points=tuple(z for m in roms for z in m.points), stable=all(m.stable for m in roms),
        removed_unstable=sum(m.removed_unstable for m in roms),
        krylov_states=(sum(m.krylov_states or m.n_states for m in roms) if hsv else None))


class _SideBySide:
    """Column blocks, put side by side when called (a deferred ``ReducedSystem.basis`` that
    pickles with its model)."""

    def __init__(self, blocks):
        self.blocks = list(blocks)

    def __call__(self) -> np.ndarray:
        return np.hstack(self.blocks)


def _uvlm_operator(projected):
    """The linear UVLM's StateOperator of a projected system (inside a convected gust's delay
    line, or the system's own)."""
    return projected.A.inner if isinstance(projected, ConvectedGustSystem) else projected.A


def _surface_roms_beside(projected, points, order: int, surfaces, checks, rows, gust_tol,
                         settings: LinearSettings):
    """:func:`_surface_roms` on a fork of ``projected`` (the same arrays, solve caches of its
    own, so that its models do not depend on what the main model's error control solves
    meanwhile), begun on a second thread where the process has more than one CPU thread
    (``aerowarp.cpu_threads()``; the main model's rounds take the first), else when asked for.
    Returns a function that waits for them: (their blocks, their seconds, the check's
    included)."""
    forked = projected.fork()
    operator = _uvlm_operator(forked)

    def build():
        start = time.perf_counter()
        blocks = _surface_roms(forked, operator, points, order, surfaces, checks, rows, gust_tol, settings)
        return blocks, time.perf_counter() - start

    if aerowarp.cpu_threads() == 1:
        return build
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="aerowarp-surfaces")
    future = pool.submit(build)
    pool.shutdown(wait=False)           # the thread ends with its task
    return future.result


def _surface_roms(projected, operator, points, order: int, surfaces, checks, rows, gust_tol,
                  settings: LinearSettings) -> list:
    """The reduced models of the control surfaces' inputs, one a surface (``surfaces``: the
    columns of each one's deflection and rate): ``order`` block moments at ``points``, then
    rounds of the full-order response to the deflection with its backward-difference rate at
    the check points where the model's is off by more than ``gust_tol`` (on the outputs
    ``rows``), the check refined around them, as the gust's; block moments at spurious poles
    outside the unit circle. The surfaces go through the rounds together, sharing the check
    points and so each round's full-order solves. Returns (model, response error or None
    without a check, rounds, the eigenvalues and left and right eigenvectors of its state
    matrix) a surface: the coupled system's decomposition is assembled from the last
    (:func:`_block_decomposition`), which are so found beside the main model's work.

    The models are larger than their input-output maps need: a direction's wake part is a single
    tone ``z^-k`` along the K wake rows, which the wake's shift nearly keeps, so a model is right
    only near its points until they are about ``2 pi / K`` apart over the checked band (174
    states a surface on the Pazy with a 20-chord wake, where balanced truncation keeps the
    response within 1e-3 with about 20)."""
    surfaces = [np.asarray(c) for c in surfaces]
    m = len(surfaces)
    B = np.asarray(projected.B)
    every = np.concatenate(surfaces)
    bases = [KrylovBasis(projected, WakeProfiles(operator, points, order, projected.A.n_states)) for _ in surfaces]
    real = [z for z in points if abs(complex(z).imag) < 1e-14]
    rest = [z for z in points if abs(complex(z).imag) >= 1e-14]
    for group in [[z] for z in real] + ([rest] if rest else []):
        moments = moment_vectors(projected, group, order, B[:, every])     # all surfaces together
        for i, z in enumerate(group):
            for j, basis in enumerate(bases):
                basis.add_moment_vectors(z, [w[i][:, 2 * j:2 * j + 2] for w in moments])
    responses = (ResponseCheck(projected, [(int(c[0]), int(c[1])) for c in surfaces], rows)
                 if checks is not None else None)
    roms, errors, rounds = [None] * m, [None] * m, [0] * m
    unstable = [np.empty(0)] * m
    active = list(range(m))
    while active:
        for j in active:
            roms[j] = _driven_by(bases[j].project(order), surfaces[j])
            unstable[j] = np.empty(0) if roms[j].stable else _unstable_poles(roms[j])
        bad = {}
        if responses is not None:
            judged = responses.errors_each([roms[j] for j in active], checks, active)
            for j, (per_point, error) in zip(active, judged):
                errors[j] = error
                if error > gust_tol:
                    bad[j] = per_point > gust_tol
        going = [j for j in active if (j in bad or unstable[j].size) and rounds[j] < settings.max_enrichments]
        if not going:
            break
        for j in going:
            rounds[j] += 1
            for z in unstable[j]:
                bases[j].add_moments(z, 1, columns=surfaces[j])
            if j in bad:
                bases[j].add_directions(checks[bad[j]], responses.full_order(checks[bad[j]])[1][:, j])
        if bad:
            checks = _refined_checks(checks, np.any([bad[j] for j in going if j in bad], axis=0))
        active = going
    for j in range(m):
        if unstable[j].size and settings.stabilise:
            roms[j] = _driven_by(bases[j].project(order, stabilise=True), surfaces[j])
            if responses is not None:
                errors[j] = responses.errors_each([roms[j]], checks, [j])[0][1]
    return [(rom, error, n, sla.eig(rom.A, left=True, right=True)) for rom, error, n in zip(roms, errors, rounds)]


def _block_decomposition(parts) -> tuple:
    """The eigenvalues and left and right eigenvectors (columns) of a block-diagonal matrix from
    its blocks' (``parts``: (mu, w, v) a block, in order)."""
    mu, w, v = zip(*parts)
    return (np.concatenate(mu).astype(complex), sla.block_diag(*w).astype(complex),
            sla.block_diag(*v).astype(complex))


def rescaled(model: LinearModel, velocity: float) -> AeroelasticSystem:
    """The coupled system of an undeformed-wing model at another speed, without rebuilding.

    With one chordwise panel per step (``dt ~ 1/V``) and a reference circulation proportional to
    V (the undeformed wing: no deformation changes with speed), the discrete UVLM's state matrix
    does not depend on the speed, and its input and output matrices scale with ``s = V/V_ref``:
    B [displacement, velocity, gust] by [s, 1, 1], C by s, D by [s^2, s, s], dt by 1/s. The
    Krylov basis spans the same space (column scaling of B), so the reduced model scales alike;
    so does the balanced truncation, whose input weights ``[1, V/b, V/b]`` scale as the inverse
    of the columns (the Gramians only scale). The gust's delay line counts steps, i.e. panels
    travelled: the same at every speed.

    Parameters
    ----------
    model : LinearModel
        Built with ``deformed=False``.
    velocity : float
        The new speed, m/s.
    """
    if model.equilibrium is not None:
        raise ValueError("only a deformed=False model can be rescaled to another speed")
    FlightCondition(velocity)       # the speed checked as any condition's
    controls = model.controls
    return _rescale(model.structure, model.rom, float(velocity) / model.velocity, model.system.inputs,
                    _n_controls(controls), [] if controls is None else controls.hinge_names,
                    _sensors(model.structure, model.settings), _pitch(controls), _accelerations(controls))


def _n_controls(controls: ControlGains | None) -> int:
    return 0 if controls is None else controls.n_controls


def _pitch(controls: ControlGains | None):
    return None if controls is None else controls.pitch


def _accelerations(controls: ControlGains | None):
    return None if controls is None else (controls.acceleration_modal, controls.acceleration_root)


def _sensors(structure, settings) -> list:
    """The (label, point gain, load gain) triples of ``settings.sensors`` (none without settings)."""
    points = () if settings is None else settings.sensors
    return [(sensor_label(s), structure.point_gain(s), structure.load_gain(s)) for s in points]


def _speed_scaling(n_inputs: int, n_modes: int, s: float, n_controls: int = 0):
    """The column scalings of B and D at ``s`` times the speed (see :func:`rescaled`): the
    displacement-like inputs (modal coordinates, deflections) as B s, D s^2; the rates and the
    gust as B 1, D s."""
    col = np.ones(n_inputs)
    dcol = np.full(n_inputs, s)
    for block in (slice(0, n_modes), slice(2 * n_modes, 2 * n_modes + n_controls)):
        col[block] = s
        dcol[block] = s * s
    return col, dcol


def _rescale(structure, rom, s: float, gust_names, n_controls: int = 0, extra_outputs=(),
             sensors=(), pitch=None, accelerations=None) -> AeroelasticSystem:
    """The coupled system of a reduced undeformed-wing model at ``s`` times its speed (the root
    pitch's structural terms do not depend on the speed)."""
    n = structure.n_modes
    col, dcol = _speed_scaling(rom.B.shape[1], n, s, n_controls)
    return couple(structure, rom.A, rom.B * col, s * rom.C, rom.D * dcol, rom.dt / s,
                  n_gust=rom.B.shape[1] - 2 * n, gust_names=gust_names, extra_outputs=extra_outputs,
                  sensors=sensors, pitch=pitch, accelerations=accelerations)


class _RescaledAero:
    """A full-order aerodynamic system rescaled to another speed as :func:`rescaled` does its
    reduced model (the state matrix is the same; B, C, D and dt scale)."""

    def __init__(self, full, s: float, n_modes: int, n_controls: int = 0):
        self.full = full
        col, dcol = _speed_scaling(full.B.shape[1], n_modes, s, n_controls)     # as _rescale's
        self.A = full.A
        self.B = np.asarray(full.B) * col
        self.C = s * np.asarray(full.C)
        self.D = np.asarray(full.D) * dcol
        self.dt = full.dt / s

    def solve_shifted(self, z, rhs):
        return self.full.solve_shifted(z, rhs)


def rescaled_aero(model: LinearModel, velocity: float):
    """The full-order aerodynamics of an undeformed-wing model at another speed (the counterpart
    of :func:`rescaled`, for the error estimate and the full-order eigenvalues there)."""
    if model.full_aero is None:
        return None
    return _RescaledAero(model.full_aero, float(velocity) / model.velocity, model.structure.n_modes,
                         _n_controls(model.controls))


def linear_system(wing, velocity: float, density: float = 1.225, alpha_deg: float | None = None,
                  inputs=None, outputs=None, continuous: bool = False, **options):
    """The coupled linear aeroelastic system as a ``control.StateSpace`` (discrete time at the
    aerodynamic step ``dt``, or continuous with ``continuous=True``).

    Inputs: each control surface's deflection ``<name>`` (rad, trailing edge down) and the root
    pitch ``root_pitch`` (rad, nose up; with ``root_pitch=True``, or when ``inputs`` name it),
    their rates ``<name>_rate`` (rad/s), then ``gust_w``, the vertical gust velocity (m/s) at the root's
    leading edge (the lattice's vertex (0, 0), ``LinearModel.gust_reference``), convected
    downstream at the free-stream speed: a vertex at ``x`` sees it ``(x - x_ref) / V`` later
    (with ``convected_gust=False``, at once), and last, with the root pitch, ``root_pitch_acc``
    (rad/s^2). Outputs: the modal coordinates ``eta0..``, the tip displacement ``tip_x, tip_y,
    tip_z`` (m, G), the clamp's reaction ``root_Fx .. root_Mz`` (changes from the equilibrium: N,
    N m about the root, G) and each surface's hinge moment ``hinge_<name>`` (N m, positive in the
    deflection's sense). See :func:`linear_model`.

    A surface or the pitch chosen in ``inputs`` without its rate (and acceleration) takes them
    from its deflections (backward differences, one or two more states:
    :func:`~stability.statespace.select_signals`).
    ``continuous=True`` maps the discrete model by the inverse Tustin transform
    (:func:`stability.timebase.to_continuous`; its pure delays become fast real poles at
    ``-2/dt``); design discrete controllers with ``control.dlqr`` on the discrete model, or
    continuous ones on the continuous model (``stability.timebase`` says which python-control
    functions take which).

    Parameters
    ----------
    wing : WingModel or AeroelasticModel
        The wing.
    velocity : float
        Free-stream speed, m/s.
    density : float
        Air density, kg/m^3.
    alpha_deg : float or None
        Root pitch, deg (None: 0, or the model's).
    inputs, outputs : sequence of str or None
        The signals to keep, by name, in the order given (None: all); an unknown name is a
        ValueError listing the model's.
    continuous : bool
        A continuous-time model (inverse Tustin) instead of the discrete one.
    **options
        The other arguments of :func:`linear_model` (``deformed``, ``gravity``, ``equilibrium``,
        ``device``, ``settings``, ``controls`` and the :class:`~stability.LinearSettings` fields).
    """
    names = [inputs] if isinstance(inputs, str) else list(inputs or [])
    if any(n.startswith("root_pitch") for n in names):
        options.setdefault("root_pitch", True)
    return linear_model(wing, velocity, density, alpha_deg, **options).statespace(inputs, outputs, continuous)
