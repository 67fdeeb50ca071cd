"""Static aeroelastic equilibrium: beam <-> steady UVLM until the shape stops changing.

The coupled solve is a fixed point accelerated by Anderson's method: the steady vortex lattice on
the current shape gives the aerodynamic loads; the beam, started from the current shape, finds the
equilibrium under them (a Newton solve, the loads frozen for that solve); the new shape combines
the last few of these structural answers with least-squares weights. Converged when the update of
every degree of freedom is below ``tol`` times the largest of them. Measured on the Pazy wing
(5 deg, 30 spanwise panels, tol 1e-7): 5, 6 and 7 iterations at 30, 50 and 60 m/s, against 7, 8
and 8 for the plain fixed point (``memory=0``) and 6, 10 and 11 with Aitken's dynamic relaxation.

From the undeformed wing the first iteration runs on a lattice of half the panels each way (a
quarter of the panels, a sixteenth of the interactions): its answer is 20-25 % off the
equilibrium whatever the lattice, and the iterations after it on the wing's own lattice converge
as from the full first iteration (measured: the same 5, 6 and 8 iterations at 30, 50 and 60 m/s,
tol 1e-7, N = 60). A start from ``initial`` (a sweep) runs every iteration on the lattice itself.

The result is the beam's answer to the last aerodynamic loads (in equilibrium with them, so the
clamp's reaction balances them exactly) with the lattice and circulation of the shape those
loads were computed on, which lies within ``tol`` of it: no extra aerodynamic solve is spent on
the answer. From one iteration to the next the influence system
is solved by GMRES preconditioned with the previous iteration's LU factors
(``aerowarp.SteadyCache``).
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

import aerowarp
import structures as st

from .mapping import StripMap
from .wing import WingModel

__all__ = ["StaticEquilibrium", "static_equilibrium", "AeroelasticConvergenceError"]

log = logging.getLogger(__name__)

GRAVITY = np.array([0.0, 0.0, -9.81])


class AeroelasticConvergenceError(st.ConvergenceError):
    """The coupled beam-UVLM iteration did not converge; ``history`` holds the update norms."""


@dataclass(frozen=True)
class StaticEquilibrium:
    """A static aeroelastic equilibrium.

    Attributes
    ----------
    wing, velocity (m/s), density (kg/m^3), alpha_deg (root pitch), gravity (bool).
    beam : the pitched beam the state belongs to.
    beam_state : structures.BeamState at equilibrium (its loads are the aero and gravity loads).
    lattice : the deformed aerowarp.Lattice the loads were computed on (its shape is the one
        before the last structural update, which is below ``tol``).
    aero : the aerowarp.SteadySolution on it (circulation, vertex forces).
    lift : N, component of the aerodynamic force normal to the free stream (+z), meshed half.
    aero_force : (3,) N, G frame, total aerodynamic force on the meshed half.
    root_force, root_moment : (3,) N, N m, G frame: the reaction the clamp exerts on the wing
        (moment about the root node), balancing aerodynamics and gravity.
    tip_displacement : (3,) m, G frame, of the reference line's tip from its undeformed
        (pitched) position.
    iterations : coupling iterations. history : update norms per iteration.
    timings : seconds spent in "aero" and "structure".
    """

    wing: WingModel
    velocity: float
    density: float
    alpha_deg: float
    gravity: bool
    beam: st.Beam
    beam_state: st.BeamState
    strips: StripMap
    lattice: aerowarp.Lattice
    aero: aerowarp.SteadySolution
    aero_loads: st.Loads
    lift: float
    aero_force: np.ndarray
    root_force: np.ndarray
    root_moment: np.ndarray
    tip_displacement: np.ndarray
    iterations: int
    history: tuple = field(default=(), repr=False)
    timings: dict = field(default_factory=dict, repr=False)

    def plot(self, ax=None, show_lattice: bool = True):
        """3-D plot of the deformed wing, its lattice and its reference line; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            fig = plt.figure(figsize=(7, 5))
            ax = fig.add_subplot(projection="3d")
        grid = self.lattice.surfaces[0]
        if show_lattice:
            ax.plot_wireframe(grid[..., 0], grid[..., 1], grid[..., 2], color="0.5", linewidth=0.4)
        pos = self.beam_state.positions
        ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], "r.-", label="beam reference line")
        und = self.strips.vertices(None)
        ax.plot(und[0, :, 0], und[0, :, 1], und[0, :, 2], "k:", linewidth=0.8, label="undeformed LE")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(f"{self.wing.name}: {self.velocity:g} m/s, {self.alpha_deg:g} deg, "
                     f"tip z {self.tip_displacement[2]:.4f} m")
        span = self.wing.semi_span
        # true proportions, the flat directions kept visible
        ax.set_box_aspect((max(np.ptp(grid[..., 0]), 0.1 * span), span, max(np.ptp(grid[..., 2]), 0.1 * span)))
        ax.view_init(elev=20, azim=-130)
        ax.xaxis.set_major_locator(plt.MaxNLocator(3))
        ax.legend(loc="upper left")
        return ax


def _anderson(targets: list[np.ndarray], updates: list[np.ndarray]) -> np.ndarray:
    """Next iterate of a fixed point ``q -> H(q)`` by Anderson's acceleration.

    ``targets`` are the images ``H(q_k)``, ``updates`` the residuals ``H(q_k) - q_k`` of the last
    iterations. The new iterate combines the images with the weights that make the combined
    residual smallest in the least-squares sense (Walker & Ni 2011; in fluid-structure
    interaction, the interface quasi-Newton method of Degroote et al. 2009).
    """
    if len(updates) < 2:
        return targets[-1]
    d_res = np.column_stack([updates[i + 1] - updates[i] for i in range(len(updates) - 1)])
    d_tgt = np.column_stack([targets[i + 1] - targets[i] for i in range(len(targets) - 1)])
    coef, *_ = np.linalg.lstsq(d_res, -updates[-1], rcond=1e-12)
    return targets[-1] + d_tgt @ coef


#: Largest section incidence (deg) the attached-flow vortex lattice is taken to be valid for.
MAX_INCIDENCE_DEG = 15.0
_STALL = "potential flow with an attached, flat wake is not valid for such angles (stall)"


def _check_conditions(velocity: float, density: float, alpha_deg: float) -> None:
    if not (np.isfinite(velocity) and velocity > 0):
        raise ValueError(f"velocity must be positive (m/s), got {velocity}")
    if not (np.isfinite(density) and density > 0):
        raise ValueError(f"density must be positive (kg/m^3), got {density}")
    if not np.isfinite(alpha_deg):
        raise ValueError(f"alpha_deg must be finite, got {alpha_deg}")
    if abs(alpha_deg) > MAX_INCIDENCE_DEG:
        warnings.warn(f"alpha_deg = {alpha_deg}: {_STALL}", stacklevel=3)


def section_incidence_deg(lattice: aerowarp.Lattice) -> np.ndarray:
    """Geometric incidence (deg, nose up) of each chordwise strip line of each surface to the
    free stream (+x): the angle from the stream to the chord line (leading to trailing edge),
    both projected on the plane normal to the local span direction. (N + 1,) per surface,
    concatenated."""
    out = []
    for v in lattice.surfaces:
        chord = v[-1] - v[0]
        span = np.gradient(0.5 * (v[0] + v[-1]), axis=0)
        span /= np.linalg.norm(span, axis=1, keepdims=True)
        stream = np.array([1.0, 0.0, 0.0]) - span[:, :1] * span      # +x minus its span part
        out.append(np.degrees(np.arctan2(np.sum(np.cross(stream, chord) * span, axis=1),
                                         np.sum(stream * chord, axis=1))))
    return np.concatenate(out)


def _strips(wing: WingModel, beam: st.Beam) -> StripMap:
    return StripMap.build(beam, wing.span_fractions(), wing.chord, wing.elastic_axis,
                          wing.chord_fractions(), np.radians(wing.twist_deg))


def _coarse_wing(wing: WingModel) -> WingModel | None:
    """The wing with half the panels each way (no fewer spanwise panels than beam elements), or
    None where that is not at least twice as coarse."""
    n_chord = max(1, wing.n_chord // 2)
    n_span = max(wing.beam.n_elements, wing.n_span // 2)
    if 2 * n_chord * n_span > wing.n_chord * wing.n_span:
        return None
    return wing.replace(n_chord=n_chord, n_span=n_span)


#: (wing, pitched beam, strip map, coarse strip map or None) of recent (wing, angle) pairs: a
#: sweep or a repeated solve builds them once (all are immutable).
_MODELS: dict = {}


def _pitched_model(wing: WingModel, alpha_deg: float) -> tuple[st.Beam, StripMap, StripMap | None]:
    key = (id(wing), float(alpha_deg))
    hit = _MODELS.get(key)
    if hit is not None and hit[0] is wing:
        return hit[1:]
    beam = wing.pitched_beam(alpha_deg)
    strips = _strips(wing, beam)
    coarse = _coarse_wing(wing)
    coarse = None if coarse is None else _strips(coarse, beam)
    if len(_MODELS) >= 16:
        _MODELS.clear()
    _MODELS[key] = (wing, beam, strips, coarse)
    return beam, strips, coarse


def aero_loads(wing: WingModel, strips: StripMap, state: st.BeamState | None, velocity: float,
               density: float, device: str, cache: aerowarp.SteadyCache | None = None):
    """Steady UVLM on the shape of ``state``: (lattice, solution, beam nodal Loads)."""
    vertices = strips.vertices(state)
    lattice = aerowarp.Lattice.from_grid(vertices, symmetry=wing.symmetry)
    sol = aerowarp.solve_steady(lattice, velocity=velocity, alpha_deg=0.0, density=density,
                                device=device, cache=cache)
    loads = strips.nodal_loads(state, sol.vertex_forces[0])
    return lattice, sol, loads


def _structural_solve(beam: st.Beam, loads: st.Loads, start: st.BeamState,
                      settled: st.BeamState | None) -> st.BeamState:
    """The beam's equilibrium under ``loads``: Newton from ``start``, the shape the loads were
    computed on; where that fails, from ``settled``, the last equilibrium (a combination of shapes
    is in equilibrium with no loads, and from one the Pazy wing's beam at 70 m/s from rest failed
    at every load step). From ``start`` first because a start in equilibrium to the beam's
    round-off floor (1e-13 EA) may return after no Newton step at all, and the coupling's late
    updates then stall at that floor."""
    try:
        return st.solve_static(beam, loads=loads, initial=start)
    except st.ConvergenceError:
        if settled is None or settled is start:
            raise
        log.info("structural solve from the combined shape failed; from the last equilibrium")
        return st.solve_static(beam, loads=loads, initial=settled)


def static_equilibrium(
    wing: WingModel,
    velocity: float,
    density: float = 1.225,
    alpha_deg: float = 0.0,
    gravity: bool = False,
    tol: float = 1e-7,
    max_iter: int = 200,
    initial: StaticEquilibrium | None = None,
    device: str = "cpu",
    memory: int = 5,
    cache: aerowarp.SteadyCache | None = None,
) -> StaticEquilibrium:
    """Static aeroelastic equilibrium of a wing in a uniform stream along +x.

    Parameters
    ----------
    wing : the WingModel.
    velocity : free-stream speed, m/s.
    density : air density, kg/m^3.
    alpha_deg : root pitch, nose up, deg (the free stream stays along +x).
    gravity : whether gravity (-z, 9.81 m/s^2) acts on the beam's masses.
    tol : convergence tolerance on the update of the beam's degrees of freedom, relative to the
        largest of them (infinity norms).
    max_iter : coupling iterations before giving up.
    initial : an equilibrium of the same wing and angle to start from (a speed sweep).
    device : Warp device of the aerodynamics ("cpu", "cuda:0").
    memory : number of past iterations Anderson's acceleration combines (0: plain fixed point).
    cache : the influence factors to start from, and to leave for the next solve: a sweep passes
        one ``aerowarp.SteadyCache(warm_start=True)`` from speed to speed and factors the
        influence matrix once instead of once a speed. By default the solve's own.

    Raises
    ------
    AeroelasticConvergenceError
        If the coupled iteration does not converge in ``max_iter`` or diverges; with the history.
    """
    _check_conditions(velocity, density, alpha_deg)
    with aerowarp.blas_threads(device):     # once for all the iterations' solves
        return _static_equilibrium(wing, velocity, density, alpha_deg, gravity, tol, max_iter,
                                   initial, device, memory, cache)


def _static_equilibrium(wing, velocity, density, alpha_deg, gravity, tol, max_iter, initial,
                        device, memory, cache) -> StaticEquilibrium:
    beam, strips, coarse = _pitched_model(wing, alpha_deg)
    extra = st.Loads(gravity=GRAVITY) if gravity else st.Loads()
    free = beam.free_dofs
    if initial is not None:
        if initial.beam.n_dof != beam.n_dof or initial.alpha_deg != alpha_deg:
            raise ValueError("initial must be an equilibrium of the same wing at the same alpha_deg")
        state = st.BeamState(beam, initial.beam_state.q, loads=initial.beam_state.loads)
        coarse = None       # a nearby start: every iteration on the lattice itself
    else:
        state = None
    settled = state         # the last structural equilibrium
    timings = {"aero": 0.0, "structure": 0.0}
    history: list[float] = []
    targets: list[np.ndarray] = []
    updates: list[np.ndarray] = []
    # the influence factors of one iteration precondition the next, from its circulation
    if cache is None:
        cache = aerowarp.SteadyCache(warm_start=True)
    for it in range(1, max_iter + 1):
        t0 = time.perf_counter()
        on_coarse = it == 1 and coarse is not None
        try:
            if on_coarse:
                aero = aero_loads(wing, coarse, state, velocity, density, device)[2]
            else:
                lattice, sol, aero = aero_loads(wing, strips, state, velocity, density, device, cache)
        except aerowarp.lattice.SymmetryPlaneError as err:  # an iterate folded through the root
            if state is None:
                raise
            raise AeroelasticConvergenceError(
                f"coupled iteration diverges at {velocity} m/s: the shape of iteration {it} is no "
                f"lattice ({err})", history) from err
        t1 = time.perf_counter()
        loads = aero + extra
        start = state if state is not None else st.BeamState.undeformed(beam)
        try:
            target = _structural_solve(beam, loads, start, settled)
        except st.ConvergenceError as err:
            raise AeroelasticConvergenceError(
                f"structural solve failed in coupling iteration {it} at {velocity} m/s", history
            ) from err
        t2 = time.perf_counter()
        timings["aero"] += t1 - t0
        timings["structure"] += t2 - t1
        settled = target
        update = target.q[free] - start.q[free]
        size = max(np.abs(target.q[free]).max(), 1e-12)
        history.append(float(np.abs(update).max() / size))
        log.debug("coupling iteration %d: relative update %.3e", it, history[-1])
        if history[-1] <= tol and not on_coarse:
            break
        if not np.isfinite(history[-1]) or (it > 10 and history[-1] > 1e3 * min(history)):
            raise AeroelasticConvergenceError(f"coupled iteration diverges at {velocity} m/s", history)
        targets.append(target.q[free])
        updates.append(update)
        del targets[:-(memory + 1)], updates[:-(memory + 1)]
        q = start.q.copy()
        q[free] = _anderson(targets, updates)
        state = st.BeamState(beam, q, loads=loads)
    else:
        raise AeroelasticConvergenceError(
            f"coupled iteration did not converge in {max_iter} iterations at {velocity} m/s", history
        )
    # no further aerodynamic solve: the beam state is the structural answer to the last loads
    # (so the clamp reaction balances them exactly), the lattice and circulation those of the
    # shape the loads were computed on, within tol of it
    state = st.BeamState(beam, target.q, loads=loads, residual_history=target.residual_history)
    incidence = section_incidence_deg(lattice)
    if np.abs(incidence).max() > MAX_INCIDENCE_DEG:
        j = int(np.argmax(np.abs(incidence)))
        warnings.warn(f"at {velocity} m/s the equilibrium's sections meet the stream at up to "
                      f"{incidence[j]:.1f} deg (strip line {j}): {_STALL}", stacklevel=3)
    root_force, root_moment = st.assembler(beam).reactions(state.q, state.loads)
    tip = beam.tip_node
    lift = float(sol.force[2])
    return StaticEquilibrium(
        wing, float(velocity), float(density), float(alpha_deg), bool(gravity), beam, state, strips,
        lattice, sol, aero, lift, sol.force.copy(), root_force, root_moment,
        state.displacements[tip].copy(), it, tuple(history), timings,
    )
