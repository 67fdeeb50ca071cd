"""The linear aeroelastic model of a wing about its (deformed) equilibrium.

Chain, per speed: static aeroelastic equilibrium (``deformed=True``) or the undeformed pitched
wing; the beam linearised and projected on its modes with the lattice gains
(:class:`~stability.linear.ModalStructure`); the linear UVLM about the same lattice with a frozen
wake (``aerowarp.LinearUVLM``), its inputs and outputs projected on the modes, the gust input
convected across the lattice by a delay line (:class:`~stability.reduction.ConvectedGustSystem`);
a Krylov reduced-order model of it (:func:`~stability.reduction.krylov_reduce`, in the
coordinates of :class:`~stability.reduction.WakeProfiles`), optionally balanced and truncated
(:func:`~stability.reduction.balanced_truncation`); the coupled discrete-time system
(:func:`~stability.statespace.couple`). The work is split in two stages: :func:`linearise`
(equilibrium and full-order model: Warp kernels) and :func:`reduce` (dense algebra only), so
that a sweep can run them side by side (:func:`~stability.flutter_sweep`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

import aerowarp

from .linear import ModalStructure
from .model import AeroelasticModel, FlightCondition, as_model
from .reduction import (ConvectedGustSystem, WakeProfiles, balanced_truncation, convected_gust_maps,
                        krylov_reduce, uniform_gust_map)
from .settings import LinearSettings, StaticSettings, resolve
from .static import StaticEquilibrium, solve_equilibrium
from .statespace import AeroelasticSystem, couple

__all__ = ["LinearModel", "linear_model", "linear_system", "linearise", "reduce", "rescaled"]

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
        Seconds per stage ("equilibrium", "structure", "uvlm", "reduction" (Krylov),
        "balancing", "coupling").
    gust_reference : (3,) ndarray or None
        The point whose gust velocity is the input ``gust_w``, m, G frame (None for a uniform
        gust input).
    model : AeroelasticModel or None
        The model it was built from.
    condition : FlightCondition or None
        The flight condition it was built at.
    settings : LinearSettings or None
        The settings it was built with.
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
    **options
        The fields of :class:`~stability.LinearSettings` as keywords (``n_modes``,
        ``krylov_order``, ``krylov_frequencies``, ``damping_ratio``, ``stabilise``,
        ``balance_tol``, ``convected_gust``).
    """
    model = as_model(wing, alpha_deg, device, "linear_model")
    condition = model.condition(velocity, density, gravity)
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

    @property
    def velocity(self) -> float:
        return self.condition.velocity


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
        lattice = model.lattice(None)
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
    structure = ModalStructure.build(model.beam, state, model.strips, ring_forces, n_modes=n_modes,
                                     damping_ratio=settings.damping_ratio)
    t3a = time.perf_counter()
    n_v = structure.vertex_gain.shape[0] // 3
    reference = np.array(lattice.surfaces[0][0, 0], dtype=float)
    gust_maps = (convected_gust_maps(lattice, velocity * lin.dt, reference) if settings.convected_gust
                 else uniform_gust_map(n_v))
    projected = lin.project((structure.vertex_gain, structure.vertex_gain, gust_maps),
                            np.vstack([structure.ring_force_gain, structure.root_force_gain]))
    if settings.convected_gust:
        projected = ConvectedGustSystem(projected, 2 * n_modes)
    t3 = time.perf_counter()
    timings = dict(equilibrium=t1 - t0, structure=t3a - t2, uvlm=(t2 - t1) + (t3 - t3a))
    return Linearised(model, condition, structure, projected, eq, tip,
                      reference if settings.convected_gust else None, timings)


def reduce(stage: Linearised, settings: LinearSettings) -> LinearModel:
    """Krylov reduction, optional balanced truncation and coupling of a :func:`linearise` stage
    (dense work only: no Warp).

    Parameters
    ----------
    stage : Linearised
        The full-order model.
    settings : LinearSettings
        Krylov order and frequencies, stabilisation, balancing.
    """
    structure, projected, velocity = stage.structure, stage.projected, stage.velocity
    n_modes = structure.n_modes
    t3 = time.perf_counter()
    semichord = 0.5 * float(np.mean(stage.model.wing.chord))
    points = tuple(np.exp(1j * k * velocity * projected.dt / semichord) for k in settings.krylov_frequencies)
    delayed = isinstance(projected, ConvectedGustSystem)
    operator = projected.A.inner if delayed else projected.A
    profiles = WakeProfiles(operator, points, settings.krylov_order, projected.A.n_states)
    rom = krylov_reduce(projected, settings.krylov_order, points=points, stabilise=settings.stabilise,
                        compression=profiles)
    t4 = time.perf_counter()
    if settings.balance_tol is not None:
        weights = np.full(rom.B.shape[1], velocity / semichord)
        weights[:n_modes] = 1.0
        # outputs: the root forces and moments brought to the modal forces' level of steady gain
        gain = np.abs(rom.frequency_response(1.0) * weights).max(axis=1)
        out_weights = np.ones(rom.C.shape[0])
        for rows in (slice(n_modes, n_modes + 3), slice(n_modes + 3, n_modes + 6)):
            if gain[rows].size:
                out_weights[rows] = gain[:n_modes].max() / max(gain[rows].max(), 1e-300)
        rom = balanced_truncation(rom, settings.balance_tol, weights, out_weights)
    t4b = time.perf_counter()
    system = couple(structure, rom.A, rom.B, rom.C, rom.D, rom.dt, n_gust=1, gust_names=["gust_w"])
    t5 = time.perf_counter()
    timings = dict(stage.timings, reduction=t4 - t3, balancing=t4b - t4, coupling=t5 - t4b)
    return LinearModel(system, structure, rom, stage.equilibrium, velocity, stage.tip, timings,
                       stage.reference, stage.model, stage.condition, settings)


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
    s = float(velocity) / model.velocity
    n = model.structure.n_modes
    rom = model.rom
    col = np.ones(rom.B.shape[1])
    col[:n] = s
    dcol = np.full(rom.B.shape[1], s)
    dcol[:n] = s * s
    return couple(model.structure, rom.A, rom.B * col, s * rom.C, rom.D * dcol, rom.dt / s,
                  n_gust=rom.B.shape[1] - 2 * n, gust_names=model.system.inputs)


def linear_system(wing, velocity: float, density: float = 1.225, alpha_deg: float | None = None, **options):
    """The coupled linear aeroelastic system as a ``control.StateSpace`` (discrete time).

    Inputs: ``gust_w``, the vertical gust velocity (m/s) at the root's leading edge (the
    lattice's vertex (0, 0), ``LinearModel.gust_reference``), convected downstream at the
    free-stream speed: a vertex at ``x`` sees it ``(x - x_ref) / V`` later (with
    ``convected_gust=False``, at once). Outputs: the modal coordinates
    ``eta0..``, the tip displacement ``tip_x, tip_y, tip_z`` (m, G) and the clamp's reaction
    ``root_Fx .. root_Mz`` (changes from the equilibrium: N, N m about the root, G). See
    :func:`linear_model`.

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
    **options
        The other arguments of :func:`linear_model` (``deformed``, ``gravity``, ``equilibrium``,
        ``device``, ``settings`` and the :class:`~stability.LinearSettings` fields).
    """
    return linear_model(wing, velocity, density, alpha_deg, **options).system.statespace()
