"""The linear aeroelastic model of a wing about its (deformed) equilibrium, and flutter sweeps.

Chain, per speed: static aeroelastic equilibrium (``deformed=True``) or the undeformed pitched
wing; the beam linearised and projected on its modes with the lattice gains
(:class:`~stability.linear.ModalStructure`); the linear UVLM about the same lattice with a frozen
wake (``aerowarp.linear``), its inputs and outputs projected on the modes, the gust input
convected across the lattice by a delay line (:class:`ConvectedGustSystem`); a Krylov
reduced-order model of it (:func:`~stability.reduction.krylov_reduce`, in the coordinates of
:class:`WakeProfiles`), optionally balanced and truncated
(:func:`~stability.reduction.balanced_truncation`); the coupled discrete-time system
(:func:`~stability.statespace.couple`); continuous-time eigenvalues, tracked across speeds.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

import aerowarp
import structures as st

from .flutter import FlutterResult, find_events, select_structural_modes, track_modes
from .linear import ModalStructure
from .reduction import balanced_truncation, krylov_reduce
from .static import StaticEquilibrium, _check_conditions, _strips, static_equilibrium
from .statespace import AeroelasticSystem, couple
from .wing import WingModel

__all__ = ["LinearModel", "linear_model", "linear_system", "flutter_sweep", "rescaled",
           "convected_gust_maps", "ConvectedGustSystem", "WakeProfiles"]

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class LinearModel:
    """A linear aeroelastic model and what it was built from.

    system : the coupled AeroelasticSystem. structure : ModalStructure. rom : the reduced aero
    model. equilibrium : the StaticEquilibrium (None for ``deformed=False``). timings : seconds
    per stage ("equilibrium", "structure", "uvlm", "reduction" (Krylov), "balancing",
    "coupling"). gust_reference : (3,) m, G, the point whose gust velocity is the input
    ``gust_w`` (None for a uniform gust input).
    """

    system: AeroelasticSystem
    structure: ModalStructure
    rom: object
    equilibrium: StaticEquilibrium | None
    velocity: float
    tip_deflection: float
    timings: dict = field(default_factory=dict)
    gust_reference: np.ndarray | None = None


def _gust_map(n_vertices: int) -> np.ndarray:
    """A uniform vertical gust velocity (m/s, +z) at every lattice vertex: (3 n_v, 1)."""
    out = np.zeros((3 * n_vertices, 1))
    out[2::3, 0] = 1.0
    return out


def convected_gust_maps(lattice: aerowarp.Lattice, step_length: float, reference=None) -> np.ndarray:
    """Vertex gust velocities of a vertical gust convected downstream, per delayed sample.

    A frozen gust moving with the stream reaches a point at ``x`` the time ``(x - x_ref) / V``
    after the reference point ``x_ref``. In steps of ``dt`` that is ``d = (x - x_ref) / (V dt)``,
    ``V dt = step_length`` (m, one chordwise panel for the linear UVLM's default step). The gust
    at a vertex at step k is the reference's gust ``g`` at the fractional delay ``d``, linearly
    interpolated between the samples ``g[k - n]`` and ``g[k - n - 1]`` (``n = floor(d)``); a
    vertex slightly upstream of the reference (``-1 < d < 0``, e.g. by twist) extrapolates from
    ``g[k]`` and ``g[k - 1]``.

    Parameters
    ----------
    lattice : the lattice (its vertices in the linear UVLM's input order).
    step_length : m, the distance the stream travels in one step.
    reference : (3,) m, G frame; default the root leading edge (vertex (0, 0) of the first
        surface).

    Returns
    -------
    (3 n_v, n_delays + 1): column j the vertex velocities (z components, m/s) per unit gust
    velocity at the reference j steps earlier.
    """
    x = np.concatenate([g.reshape(-1, 3)[:, 0] for g in lattice.surfaces])
    x_ref = float(lattice.surfaces[0][0, 0, 0] if reference is None else np.asarray(reference)[0])
    if not step_length > 0:
        raise ValueError(f"step_length must be positive, got {step_length}")
    d = (x - x_ref) / step_length
    if d.min() <= -1.0:
        raise ValueError(f"the gust reference x = {x_ref:g} m lies {-d.min() * step_length:g} m "
                         f"downstream of the lattice's most upstream vertex (at most one step allowed)")
    n = np.maximum(np.floor(d).astype(int), 0)
    f = d - n
    out = np.zeros((3 * x.size, int(n.max()) + 2))
    rows = 3 * np.arange(x.size) + 2
    np.add.at(out, (rows, n), 1.0 - f)
    np.add.at(out, (rows, n + 1), f)
    if not np.any(out[:, -1]):
        out = out[:, :-1]
    return out


class _DelayedOperator:
    """``A_c = [[A, B_r], [0, S]]``: the aero state matrix with the delay line of the gust
    samples ``r_j = g[k - j]`` (j = 1 .. n_d; ``S`` shifts them by one, ``r_1`` takes the input)."""

    def __init__(self, A, B_delayed: np.ndarray):
        self.inner = A
        self.B_delayed = B_delayed
        self.n_inner = B_delayed.shape[0]
        self.n_delay = B_delayed.shape[1]
        self.n_states = self.n_inner + self.n_delay
        self.shape = (self.n_states, self.n_states)

    def __matmul__(self, x):
        x = np.asarray(x)
        vector = x.ndim == 1
        x = x[:, None] if vector else x
        xa, r = x[:self.n_inner], x[self.n_inner:]
        out = np.empty_like(x, dtype=np.result_type(x, np.float64))
        out[:self.n_inner] = np.asarray(self.inner @ xa) + self.B_delayed @ r
        if self.n_delay:
            out[self.n_inner] = 0.0
            out[self.n_inner + 1:] = r[:-1]
        return out[:, 0] if vector else out


class ConvectedGustSystem:
    """The projected linear UVLM driven by one convected gust: a delay line of its samples.

    ``system`` has the inputs ``[structural (p_s), g_0 .. g_nd]`` with ``g_j`` the reference
    gust of j steps ago (the columns of :func:`convected_gust_maps`). Here the inputs are
    ``[structural, g]`` with ``g`` the gust velocity at the reference point now, and the past
    samples ``r_j = g[k - j]`` are states::

        x[k+1] = A x[k] + B_s s[k] + B_0 g[k] + sum_j B_j r_j[k],   r_1[k+1] = g[k],  r_j[k+1] = r_{j-1}[k]
        y[k]   = C x[k] + D_s s[k] + D_0 g[k] + sum_j D_j r_j[k]

    It offers what :func:`~stability.reduction.krylov_reduce` needs (``A @ X``,
    ``solve_shifted``) and ``frequency_response``. The delay line is exact for a gust sampled
    at the steps; the fractional delays are linear interpolations between samples.
    """

    def __init__(self, system, n_structural: int):
        n_s = int(n_structural)
        B, D = np.asarray(system.B), np.asarray(system.D)
        if not 0 <= n_s < B.shape[1]:
            raise ValueError(f"n_structural must leave at least one gust column of {B.shape[1]}")
        self.inner = system
        self.dt = float(system.dt)
        self.n_structural = n_s
        n_d = B.shape[1] - n_s - 1
        self.A = _DelayedOperator(system.A, np.ascontiguousarray(B[:, n_s + 1:]))
        n = self.A.n_states
        self.B = np.zeros((n, n_s + 1))
        self.B[:B.shape[0]] = B[:, :n_s + 1]
        if n_d:
            self.B[B.shape[0], n_s] = 1.0
        self.C = np.hstack([np.asarray(system.C), D[:, n_s + 1:]])
        self.D = D[:, :n_s + 1].copy()

    @property
    def n_states(self) -> int:
        return self.A.n_states

    def solve_shifted(self, z, rhs) -> np.ndarray:
        """``(z I - A_c)^{-1} rhs``: the delay line by forward substitution, then the UVLM's own."""
        rhs = np.asarray(rhs)
        vector = rhs.ndim == 1
        rhs = rhs[:, None] if vector else rhs
        na = self.A.n_inner
        r = np.empty_like(rhs[na:], dtype=np.result_type(rhs, z, np.float64))
        acc = 0.0
        for j in range(r.shape[0]):
            acc = (rhs[na + j] + acc) / z
            r[j] = acc
        xa = self.inner.solve_shifted(z, rhs[:na] + self.A.B_delayed @ r)
        out = np.concatenate([xa, r], axis=0)
        return out[:, 0] if vector else out

    def frequency_response(self, z) -> np.ndarray:
        """``C (zI - A)^{-1} B + D`` at the complex point z (q, p)."""
        return self.C @ self.solve_shifted(z, self.B) + self.D


class WakeProfiles:
    """An isometric compression of the linear UVLM's states for its Krylov reduction.

    The wake circulation of a frozen-wake UVLM only moves down its rows (``S``) and takes the
    trailing edge's circulation at row 0 (``E``), so along the rows of every spanwise column the
    wake part of ``B`` is a multiple of ``e_0`` (the input enters the bound circulation), and
    that of ``(z I - A)^{-1} R`` is ``R_z`` (the rows' resolvent, ``(z I - S)^{-1}``) applied to
    R's wake part plus a multiple of ``R_z e_0``. So the Krylov vectors of ``order`` moments at
    ``points`` have wake parts in the span of the profiles ``R_z e_0, ..., R_z^order e_0``
    (real and imaginary parts) times any spanwise vector: with ``T`` an orthonormal basis of
    those profiles (L x q, q << L rows), ``expand`` maps ``[Gamma, c, rest]`` to
    ``[Gamma, T c (per column), rest]`` and ``compress`` is its transpose.

    ``operator`` is the UVLM's StateOperator (``system.A``, or ``system.A.inner`` of a
    ConvectedGustSystem); ``n_states`` the system's (the StateOperator's and any states after
    them, e.g. the gust's delay line, are kept as they are).
    """

    def __init__(self, operator, points, order: int, n_states: int):
        lengths = {l for l, _ in operator.wake_shapes}
        if len(lengths) != 1:
            raise ValueError(f"WakeProfiles needs the same wake rows on every surface, got {sorted(lengths)}")
        n_rows = lengths.pop()
        # an orthonormal basis of the profiles, built as the Krylov spaces are (Arnoldi with
        # two Gram-Schmidt passes): the raw powers R_z^i e_0 of nearby points are nearly
        # dependent and would give their span only to a few digits
        basis = np.zeros((n_rows, 0))

        def add(v):
            nonlocal basis
            for _ in range(2):
                v = v - basis @ (basis.T @ v)
            norm = np.linalg.norm(v)
            if norm > 1e-12 * np.sqrt(n_rows):
                basis = np.column_stack([basis, v / norm])

        for z in points:
            z = complex(z)
            q = np.eye(n_rows)[:, 0].astype(complex)
            krylov = []
            for _ in range(int(order)):
                acc, out = 0.0, np.empty(n_rows, dtype=complex)
                for r in range(n_rows):        # R_z: w_r = (v_r + w_{r-1}) / z
                    acc = (q[r] + acc) / z
                    out[r] = acc
                for _ in range(2):             # complex Arnoldi: the same span, stably
                    for k in krylov:
                        out = out - k * np.vdot(k, out)
                q = out / np.linalg.norm(out)
                krylov.append(q)
                add(q.real)
                if abs(z.imag) >= 1e-14:
                    add(q.imag)
        self.profiles = basis                  # (L, q) orthonormal
        self.n_bound = operator.n_bound
        self.columns = [n for _, n in operator.wake_shapes]
        self.n_rows = n_rows
        self.n_states = int(n_states)
        self.n_wake = operator.n_wake
        q = self.profiles.shape[1]
        self.n_compressed = self.n_states - self.n_wake + q * sum(self.columns)

    def compress(self, x: np.ndarray) -> np.ndarray:
        """(n_states, m) -> (n_compressed, m)."""
        kb, kw, m = self.n_bound, self.n_wake, x.shape[1]
        parts, start = [x[:kb]], kb
        for n in self.columns:
            block = x[start:start + self.n_rows * n].reshape(self.n_rows, n * m)
            parts.append((self.profiles.T @ block).reshape(-1, m))
            start += self.n_rows * n
        parts.append(x[kb + kw:])
        return np.concatenate(parts, axis=0)

    def expand(self, y: np.ndarray) -> np.ndarray:
        """(n_compressed, m) -> (n_states, m)."""
        kb, m, q = self.n_bound, y.shape[1], self.profiles.shape[1]
        out = np.empty((self.n_states, m))
        out[:kb] = y[:kb]
        src, dst = kb, kb
        for n in self.columns:
            block = y[src:src + q * n].reshape(q, n * m)
            out[dst:dst + self.n_rows * n] = (self.profiles @ block).reshape(-1, m)
            src += q * n
            dst += self.n_rows * n
        out[dst:] = y[src:]
        return out


def linear_model(
    wing: WingModel,
    velocity: float,
    density: float = 1.225,
    alpha_deg: float = 0.0,
    deformed: bool = True,
    gravity: bool = False,
    n_modes: int = 16,
    krylov_order: int = 4,
    krylov_frequencies=(0.0, 0.4, 1.2),
    damping_ratio: float = 0.0,
    stabilise: bool = True,
    balance_tol: float | None = 1e-6,
    convected_gust: bool = True,
    equilibrium: StaticEquilibrium | None = None,
    device: str = "cpu",
) -> LinearModel:
    """The linear aeroelastic model of ``wing`` at one speed.

    Parameters
    ----------
    wing, velocity (m/s), density (kg/m^3), alpha_deg (root pitch, deg), gravity : the condition.
    deformed : linearise about the static aeroelastic equilibrium (True) or about the undeformed
        pitched wing, with the steady aerodynamics on it but no deformation and no load stiffness.
    n_modes : structural modes of the basis.
    krylov_order, krylov_frequencies : the aero ROM: moments matched per expansion point, at the
        reduced frequencies ``k = omega b / V`` given (b the mean semichord; 0 is the steady
        limit). Zero alone converges slowly away from it: with the structural damping of the
        model at zero, ROM errors at the structural frequencies of low speeds (where the reduced
        frequencies are high) then show as spurious instabilities; three points (0, 0.4, 1.2)
        remove them on the Pazy wing (see the tests).
    damping_ratio : modal structural damping.
    stabilise : drop unstable eigenvalues of the aero ROM (flagged in ``rom.stable``).
    balance_tol : a second stage: balanced truncation of the Krylov ROM
        (:func:`~stability.reduction.balanced_truncation`) to the fewest states whose error
        bound is ``balance_tol`` of its largest Hankel singular value, the velocity and gust
        inputs weighted by ``V / b`` (a modal velocity counts as much as a displacement at
        reduced frequency 1) and the root's forces and moments by the ratio of the modal forces'
        largest steady gain to theirs; None keeps the Krylov ROM. Needs ``stabilise``.
    convected_gust : the gust input ``gust_w`` is the vertical gust velocity at the root's
        leading edge, reaching every lattice vertex at its own time ``(x - x_ref) / V`` later
        (a delay line of its samples, :class:`ConvectedGustSystem`); False: the same gust
        velocity at every vertex at once.
    equilibrium : a StaticEquilibrium to start the equilibrium from (sweeps).
    device : Warp device of the aerodynamics.
    """
    _check_conditions(velocity, density, alpha_deg)
    with aerowarp.blas_threads(device):
        return _linear_model(wing, velocity, density, alpha_deg, deformed, gravity, n_modes, krylov_order,
                             krylov_frequencies, damping_ratio, stabilise, balance_tol, convected_gust,
                             equilibrium, device)


def _linear_model(wing, velocity, density, alpha_deg, deformed, gravity, n_modes, krylov_order,
                  krylov_frequencies, damping_ratio, stabilise, balance_tol, convected_gust, equilibrium,
                  device) -> LinearModel:
    """The body of :func:`linear_model` (arguments checked, BLAS threads held)."""
    stage = _linearise(wing, velocity, density, alpha_deg, deformed, gravity, n_modes, damping_ratio,
                       convected_gust, equilibrium, device)
    return _reduce(stage, wing, krylov_order, krylov_frequencies, stabilise, balance_tol)


@dataclass(frozen=True)
class _Linearised:
    """What the first stage of :func:`linear_model` hands to the second: the full-order model."""

    velocity: float
    structure: ModalStructure
    projected: object
    equilibrium: StaticEquilibrium | None
    tip: float
    reference: np.ndarray | None
    timings: dict


def _linearise(wing, velocity, density, alpha_deg, deformed, gravity, n_modes, damping_ratio,
               convected_gust, equilibrium, device) -> _Linearised:
    """Equilibrium, linear structure and the projected full-order linear UVLM (Warp work)."""
    t0 = time.perf_counter()
    if deformed:
        eq = static_equilibrium(wing, velocity, density, alpha_deg, gravity=gravity, initial=equilibrium,
                                device=device)
        beam, state, strips, lattice = eq.beam, eq.beam_state, eq.strips, eq.lattice
        ring_forces = eq.aero.vertex_forces[0]
        tip = float(eq.tip_displacement[2])
    else:
        eq = None
        beam = wing.pitched_beam(alpha_deg)
        strips = _strips(wing, beam)
        state = st.BeamState.undeformed(beam, st.Loads(gravity=[0.0, 0.0, -9.81]) if gravity else None)
        lattice = aerowarp.Lattice.from_grid(strips.vertices(None), symmetry=wing.symmetry)
        ring_forces = None
        tip = 0.0
    t1 = time.perf_counter()
    wake_rows = max(1, int(round(wing.wake_length_chords * wing.n_chord)))
    lin = aerowarp.LinearUVLM(lattice, np.array([velocity, 0.0, 0.0]), density, wake_rows, device=device)
    if ring_forces is not None:
        # the load stiffness of the linear UVLM's own reference forces (its finite frozen wake),
        # so that the model is the exact derivative of one nonlinear residual
        ring_forces = lin.reference_forces.reshape(wing.n_chord + 1, wing.n_span + 1, 3)
    t2 = time.perf_counter()
    structure = ModalStructure.build(beam, state, strips, ring_forces, n_modes=n_modes, damping_ratio=damping_ratio)
    t3a = time.perf_counter()
    n_v = structure.vertex_gain.shape[0] // 3
    reference = np.array(lattice.surfaces[0][0, 0], dtype=float)
    gust_maps = convected_gust_maps(lattice, velocity * lin.dt, reference) if convected_gust else _gust_map(n_v)
    projected = lin.project((structure.vertex_gain, structure.vertex_gain, gust_maps),
                            np.vstack([structure.ring_force_gain, structure.root_force_gain]))
    if convected_gust:
        projected = ConvectedGustSystem(projected, 2 * n_modes)
    t3 = time.perf_counter()
    timings = dict(equilibrium=t1 - t0, structure=t3a - t2, uvlm=(t2 - t1) + (t3 - t3a))
    return _Linearised(float(velocity), structure, projected, eq, tip, reference if convected_gust else None,
                       timings)


def _reduce(stage: _Linearised, wing, krylov_order, krylov_frequencies, stabilise, balance_tol) -> LinearModel:
    """Krylov reduction, optional balanced truncation and coupling (dense work only: no Warp)."""
    structure, projected, velocity = stage.structure, stage.projected, stage.velocity
    n_modes = structure.n_modes
    t3 = time.perf_counter()
    semichord = 0.5 * float(np.mean(wing.chord))
    points = tuple(np.exp(1j * k * velocity * projected.dt / semichord) for k in krylov_frequencies)
    delayed = isinstance(projected, ConvectedGustSystem)
    operator = projected.A.inner if delayed else projected.A
    profiles = WakeProfiles(operator, points, krylov_order, projected.A.n_states)
    rom = krylov_reduce(projected, krylov_order, points=points, stabilise=stabilise, compression=profiles)
    t4 = time.perf_counter()
    if balance_tol is not None:
        weights = np.full(rom.B.shape[1], velocity / semichord)
        weights[:n_modes] = 1.0
        # outputs: the root forces and moments brought to the modal forces' level of steady gain
        gain = np.abs(rom.frequency_response(1.0) * weights).max(axis=1)
        out_weights = np.ones(rom.C.shape[0])
        for rows in (slice(n_modes, n_modes + 3), slice(n_modes + 3, n_modes + 6)):
            if gain[rows].size:
                out_weights[rows] = gain[:n_modes].max() / max(gain[rows].max(), 1e-300)
        rom = balanced_truncation(rom, balance_tol, weights, out_weights)
    t4b = time.perf_counter()
    system = couple(structure, rom.A, rom.B, rom.C, rom.D, rom.dt, n_gust=1, gust_names=["gust_w"])
    t5 = time.perf_counter()
    timings = dict(stage.timings, reduction=t4 - t3, balancing=t4b - t4, coupling=t5 - t4b)
    return LinearModel(system, structure, rom, stage.equilibrium, velocity, stage.tip, timings, stage.reference)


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
    """
    if model.equilibrium is not None:
        raise ValueError("only a deformed=False model can be rescaled to another speed")
    _check_conditions(velocity, 1.0, 0.0)
    s = float(velocity) / model.velocity
    n = model.structure.n_modes
    rom = model.rom
    col = np.ones(rom.B.shape[1])
    col[:n] = s
    dcol = np.full(rom.B.shape[1], s)
    dcol[:n] = s * s
    return couple(model.structure, rom.A, rom.B * col, s * rom.C, rom.D * dcol, rom.dt / s,
                  n_gust=rom.B.shape[1] - 2 * n, gust_names=model.system.inputs)


def linear_system(wing: WingModel, velocity: float, density: float = 1.225, alpha_deg: float = 0.0, **kwargs):
    """The coupled linear aeroelastic system as a ``control.StateSpace`` (discrete time).

    Inputs: ``gust_w``, the vertical gust velocity (m/s) at the root's leading edge (the
    lattice's vertex (0, 0), ``LinearModel.gust_reference``), convected downstream at the
    free-stream speed: a vertex at ``x`` sees it ``(x - x_ref) / V`` later (with
    ``convected_gust=False``, at once). Outputs: the modal coordinates
    ``eta0..``, the tip displacement ``tip_x, tip_y, tip_z`` (m, G) and the clamp's reaction
    ``root_Fx .. root_Mz`` (changes from the equilibrium: N, N m about the root, G). See
    :func:`linear_model`.
    """
    return linear_model(wing, velocity, density, alpha_deg, **kwargs).system.statespace()


def _deformed_sweep(wing, velocities, density, alpha_deg, n_modes, modes, speeds, kwargs) -> list:
    """The deformed sweep as a two-stage pipeline over the speeds: the main thread solves the
    equilibrium and builds the full-order linear model of one speed (Warp kernels, its own CPU
    threads) while a worker reduces, couples and solves the eigenvalue problem of the speed
    before (dense algebra on one BLAS thread), so the two share the cores. Each equilibrium
    starts from the previous one, as in a plain loop; the results are the same.
    Returns, per speed, ``(modes(...), tip deflection, timings)``."""
    import inspect
    from concurrent.futures import ThreadPoolExecutor

    opts = {k: p.default for k, p in inspect.signature(linear_model).parameters.items()
            if p.default is not inspect.Parameter.empty}
    unknown = set(kwargs) - (set(opts) - {"deformed", "n_modes", "equilibrium"})
    if unknown:
        raise TypeError(f"flutter_sweep: unexpected arguments {sorted(unknown)}")
    opts.update(balance_tol=None)   # one eigenvalue problem per model: the Krylov ROM as it is
    opts.update(kwargs)

    def finish(stage):
        model = _reduce(stage, wing, opts["krylov_order"], opts["krylov_frequencies"], opts["stabilise"],
                        opts["balance_tol"])
        return modes(model.system, stage.velocity), model.tip_deflection, model.timings

    eq, futures = None, []
    with aerowarp.blas_threads(opts["device"]), ThreadPoolExecutor(max_workers=1) as pool:
        for v in speeds:
            _check_conditions(v, density, alpha_deg)
            stage = _linearise(wing, v, density, alpha_deg, True, opts["gravity"], n_modes, opts["damping_ratio"],
                               opts["convected_gust"], eq, opts["device"])
            eq = stage.equilibrium
            if futures:
                futures[-1].result()    # at most two speeds in flight: one reducing, one building
            futures.append(pool.submit(finish, stage))
        return [f.result() for f in futures]


def flutter_sweep(
    wing: WingModel,
    velocities,
    density: float = 1.225,
    alpha_deg: float = 0.0,
    deformed: bool = True,
    n_modes: int = 16,
    n_tracked: int | None = None,
    progress: bool = False,
    **kwargs,
) -> FlutterResult:
    """Eigenvalues of the linear aeroelastic system over ``velocities`` (m/s), tracked modes,
    damping and frequency, onset and restabilisation speeds.

    ``deformed=True`` re-solves the static equilibrium at every speed (each from the previous one)
    and linearises about it (building one speed's model while the previous one is reduced:
    :func:`_deformed_sweep`); ``deformed=False`` linearises the undeformed wing once, at the median
    speed, and rescales that model to every speed (:func:`rescaled`). ``n_tracked`` modes (default
    ``n_modes``) are followed. A deformed sweep keeps the Krylov ROM (``balance_tol=None``
    unless given): each model serves one eigenvalue problem, which costs less on the Krylov
    model than its balanced truncation does. ``kwargs`` go to :func:`linear_model` (krylov_order, damping_ratio,
    device, ...).
    """
    from tqdm import tqdm

    velocities = np.asarray(velocities, dtype=float)
    if velocities.ndim != 1 or velocities.size < 2 or np.any(np.diff(velocities) <= 0):
        raise ValueError("velocities must be an increasing 1-D array of at least two speeds")
    n_tracked = n_tracked or n_modes
    eigs, picked, shapes, tips, timings = [], [], [], [], []
    base = None
    device = kwargs.get("device", "cpu")

    def modes(system, v):
        """Eigenvalues and the tracked structural modes of one coupled system."""
        t0 = time.perf_counter()
        lam, vec = system.eigen()
        na = system.n_aero
        idx = select_structural_modes(lam, vec, slice(na, na + 2 * n_modes), n_tracked)
        if idx.size < n_tracked:
            raise RuntimeError(f"only {idx.size} oscillatory structural modes at {v} m/s")
        return lam, lam[idx], vec[na:na + n_modes, idx], time.perf_counter() - t0

    speeds = tqdm(velocities, desc=f"flutter, {alpha_deg:g} deg", unit="speed", disable=not progress, leave=False)
    if not deformed:  # one linearisation, rescaled to every speed
        base = linear_model(wing, float(np.median(velocities)), density, alpha_deg, deformed=False,
                            n_modes=n_modes, **kwargs)
        results = []
        with aerowarp.blas_threads(device):
            for v in speeds:
                t0 = time.perf_counter()
                system = rescaled(base, v)
                results.append((modes(system, v), 0.0, {"coupling": time.perf_counter() - t0}))
    else:
        results = _deformed_sweep(wing, velocities, density, alpha_deg, n_modes, modes, speeds, kwargs)
    for (lam, lam_picked, shape, t_eig), tip, stage_timings in results:
        eigs.append(lam)
        picked.append(lam_picked)
        shapes.append(shape)
        tips.append(tip)
        timings.append(dict(stage_timings, eigenvalues=t_eig))
    tracked = track_modes(picked, shapes)
    damping = -tracked.real / np.abs(tracked)
    freq = tracked.imag / (2 * np.pi)
    width = max(e.size for e in eigs)
    all_eigs = np.full((velocities.size, width), np.nan, dtype=complex)
    for i, e in enumerate(eigs):
        all_eigs[i, : e.size] = e
    events = find_events(velocities, damping, freq, np.array(tips))
    settings = dict(density=density, alpha_deg=alpha_deg, deformed=deformed, n_modes=n_modes,
                    timings=timings, **kwargs)
    if base is not None:
        settings["linearisation_timings"] = base.timings
    return FlutterResult(velocities, all_eigs, damping, freq, tracked, np.array(tips), events, settings)
