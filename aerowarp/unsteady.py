"""Unsteady vortex-lattice time marching: a state (circulation, wake) and a step function.

Each step (Katz & Plotkin 2001, sec. 13.8; Murua et al. 2012):

1. (:meth:`UnsteadyState.convect`) the wake is convected (with the free stream, or with the local velocity for a free
   wake) and a new first row is attached to the trailing edge; its rings take the
   trailing-edge circulation of the previous step, the last row leaves the wake;
2. (:meth:`UnsteadyState.solve`, on the new geometry) the bound circulation solves the no-penetration condition at the new collocation
   points, with the wake, the free stream, the gust and the body's own velocity;
3. forces: Kutta-Joukowski on every bound segment with the local velocity relative to
   the body, plus ``rho dGamma/dt`` times each ring's vector area (backward difference).

The state lives on the device; the caller passes the new vertex positions and
velocities each step, so a structural solver can be advanced alongside.  The convection
depends only on the state at the old time, so a strong coupling convects once per step and
re-solves step 2-3 for each trial shape, rewinding with :meth:`UnsteadyState.snapshot` /
:meth:`UnsteadyState.restore` (which also carry a run across a restart).  On a CUDA device the
wake never leaves it (only a gust's velocity at the wake vertices of a free wake is evaluated
on the host), and the induced velocities are summed over chunks of segments in parallel
(kernels.grid_velocity_chunks_kernel) so that a few hundred collocation points fill the GPU.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import warp as wp

from . import _device, _forces, kernels
from ._far_wake import FarWake, check_far_wake
from .exceptions import ConvergenceError
from .gusts import Gust
from .influence import Wake
from .lattice import Lattice, collocation_points, ring_vertices
from .steady import SteadyCache, kutta_columns, solve_with_wake, steady_wake

__all__ = ["UnsteadyFlow", "UnsteadyState", "UnsteadySnapshot", "UnsteadyForces", "step"]


@dataclass(frozen=True)
class UnsteadyFlow:
    """Fixed settings of an unsteady run.

    Parameters
    ----------
    free_stream : array_like, shape (3,)
        Uniform stream (m/s, G frame).
    density : float
        Air density (kg/m^3).
    dt : float
        Time step (s); ``|free_stream| dt`` is the length of a wake row.
    n_wake : int
        Wake rows kept per surface (the wake's length is ``n_wake |free_stream| dt``).
    gust : Gust, optional
        Frozen gust convected with ``|free_stream|``.
    free_wake : bool
        Convect the wake with the local velocity (free stream + gust + induced) instead
        of the free stream alone.
    gamma_rate_order : {1, 2}
        Order of the backward difference for dGamma/dt.
    far_wake : float, optional
        Agglomerate the wake far from the wing in the velocity it induces at the wing's own
        points (collocation points and bound segments): blocks of wake rings whose diagonal is
        at most ``far_wake`` times their distance from the trailing edge act as one ring with
        their area-weighted mean circulation (``aerowarp._far_wake``; the error of a block is
        about ``far_wake**2`` of its contribution).  The wake's own convection stays exact.
        None (the default): every wake ring is summed.  0.25 makes a step with a 20-chord wake
        several times faster and changes the Pazy wing's gust lift by about 2e-4 of its peak
        (docs/uvlm.md).
    """

    free_stream: tuple
    density: float
    dt: float
    n_wake: int
    gust: Gust | None = None
    free_wake: bool = False
    gamma_rate_order: int = 2
    far_wake: float | None = None

    def __post_init__(self):
        v = np.asarray(self.free_stream, dtype=np.float64)
        if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0.0:
            raise ValueError(f"free_stream must be a non-zero finite (3,) vector, "
                             f"got {self.free_stream!r}")
        object.__setattr__(self, "free_stream", tuple(v))
        for name in ("density", "dt"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        if int(self.n_wake) != self.n_wake or self.n_wake < 1:
            raise ValueError(f"n_wake must be a positive integer, got {self.n_wake}")
        if self.gust is not None and not isinstance(self.gust, Gust):
            raise TypeError(f"gust must be a Gust, got {type(self.gust).__name__}")
        if self.gamma_rate_order not in (1, 2):
            raise ValueError(f"gamma_rate_order must be 1 or 2, got {self.gamma_rate_order}")
        check_far_wake(self.far_wake)

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.free_stream))

    def external_velocity(self, points: np.ndarray, time: float) -> np.ndarray:
        """Free stream plus gust at points, m/s, G frame.

        Parameters
        ----------
        points : ndarray, shape (n, 3)
            Where (m, G frame).
        time : float
            When (s), the flow's time (the gust front's travel is ``speed * time``).

        Returns
        -------
        ndarray, shape (n, 3)
            Velocity (m/s, G frame).
        """
        v = np.broadcast_to(np.asarray(self.free_stream), points.shape).copy()
        if self.gust is not None:
            v += self.gust.velocity(points, time, self.speed)
        return v


@dataclass(frozen=True)
class UnsteadyForces:
    """Aerodynamic loads after a step.

    Attributes
    ----------
    time : float
        Time (s) the loads belong to.
    vertex_forces : tuple of ndarray, each (M + 1, N + 1, 3)
        Force (N, G frame) at each ring vertex (standing for lattice vertex (i, j)):
        Joukowski segment forces split half to each end, the unsteady term a quarter to
        each ring corner.  They sum to ``force``.
    force : ndarray, shape (3,)
        Total force on the meshed surfaces (N, G frame).
    lift : float
        Component of ``force`` normal to the free stream in its x-z plane (N).
    gamma : ndarray, shape (n_panels,)
        Bound circulation (m^2/s).
    """

    time: float
    vertex_forces: tuple
    force: np.ndarray
    lift: float
    gamma: np.ndarray


def _as_grids(values, lattice: Lattice, name: str) -> tuple:
    if isinstance(values, np.ndarray) and values.ndim == 3:
        values = (values,)
    values = tuple(np.asarray(v, dtype=np.float64) for v in values)
    if len(values) != len(lattice.surfaces):
        raise ValueError(f"{name}: expected {len(lattice.surfaces)} grids, got {len(values)}")
    for k, (v, g) in enumerate(zip(values, lattice.surfaces)):
        if v.shape != g.shape:
            raise ValueError(f"{name} {k}: expected shape {g.shape}, got {v.shape}")
    return values


@dataclass(frozen=True)
class UnsteadySnapshot:
    """A copy of the step-dependent data of an :class:`UnsteadyState` (:meth:`UnsteadyState.snapshot`).

    Attributes
    ----------
    time : float
        Time (s) of the state.
    n_steps : int
        Steps the state had taken.
    lattice : Lattice
        Geometry at ``time``.
    gamma_history : ndarray, shape (2, n_panels)
        Bound circulation (m^2/s) of the last two steps, newest first.
    wake_vertices : tuple, one (K + 1, N + 1, 3) array per surface
        Wake ring vertices (m, G frame): host ndarrays, or Warp arrays on the state's device
        (``on_device``).
    wake_gamma : tuple, one (K, N) array per surface
        Wake ring circulations (m^2/s), host or device as ``wake_vertices``.
    convected : bool
        Taken between :meth:`UnsteadyState.convect` and :meth:`UnsteadyState.solve`: the wake
        is already at the new time, its first row not yet attached to the new trailing edge.
    lu_vertices : tuple of ndarray or None
        Lattice vertices of the geometry whose influence matrix the state's LU factors are of
        (None: no factors), and ``lu_age`` the steps since they were computed: a restore between
        steps refactors that geometry, so that the steps after it take the same path.
    lu_age : int
        Steps since the LU factors of ``lu_vertices`` were computed (0 without factors).
    """

    time: float
    n_steps: int
    lattice: Lattice
    gamma_history: np.ndarray
    wake_vertices: tuple
    wake_gamma: tuple
    convected: bool = False
    lu_vertices: tuple | None = None
    lu_age: int = 0

    @property
    def on_device(self) -> bool:
        """Whether the wake arrays are Warp arrays (a rewind point) rather than host arrays."""
        return isinstance(self.wake_vertices[0], wp.array)

    def wake(self) -> Wake:
        """The wake as host arrays."""
        if self.on_device:
            return Wake(tuple(w.numpy() for w in self.wake_vertices),
                        tuple(g.numpy() for g in self.wake_gamma))
        return Wake(self.wake_vertices, self.wake_gamma)


class UnsteadyState:
    """Circulation and wake of an unsteady run, held on a Warp device.

    Parameters
    ----------
    lattice : Lattice
        The wing at the start (t = 0).
    flow : UnsteadyFlow
        Settings of the run.
    device : str
        Warp device the wake and circulation live on.
    initial : {"rest", "steady"}
        "rest": no circulation, every wake vertex on the trailing edge (an impulsive
        start).  "steady": the steady solution with a flat wake of ``n_wake`` rows along
        the free stream.

    Attributes
    ----------
    time : float
        Current time (s).
    lattice : Lattice
        Current geometry.
    n_steps : int
        Steps taken.
    """

    def __init__(self, lattice: Lattice, flow: UnsteadyFlow, device: str = "cpu",
                 initial: str = "rest"):
        if not isinstance(lattice, Lattice):
            raise TypeError(f"lattice must be a Lattice, got {type(lattice).__name__}")
        self.device = _device.check_device(device)
        self.flow = flow
        self.lattice = lattice
        self.time = 0.0
        self.n_steps = 0
        k_rows = int(flow.n_wake)
        if initial == "rest":
            wake_grids = tuple(np.repeat(te[None], k_rows + 1, axis=0)
                               for te in lattice.trailing_edges())
            gamma = np.zeros(lattice.n_panels)
            wake_gamma = tuple(np.zeros((k_rows, n)) for _, n in lattice.shapes)
        elif initial == "steady":
            wake_grids = steady_wake(lattice, flow.free_stream, k_rows, flow.speed * flow.dt)
            steady_cache = SteadyCache()
            gamma, wake = solve_with_wake(lattice, np.asarray(flow.free_stream), wake_grids,
                                          self.device, steady_cache)
            wake_gamma = wake.gamma
        else:
            raise ValueError(f"initial must be 'rest' or 'steady', got {initial!r}")
        dev = self.device
        self._cuda = wp.get_device(dev).is_cuda
        self._gamma_history = [gamma.copy(), gamma.copy()]  # newest first
        self._wake = [_device.vec3(w, dev) for w in wake_grids]
        self._wake_next = [wp.zeros_like(w) for w in self._wake]
        self._wake_gamma = [_device.scalars(g, dev) for g in wake_gamma]
        self._wake_gamma_next = [wp.zeros_like(g) for g in self._wake_gamma]
        self._wake_velocity = [wp.zeros_like(w) for w in self._wake] if flow.free_wake else None
        self._gamma = [wp.zeros((m, n), dtype=wp.float64, device=dev) for m, n in lattice.shapes]
        self._zeros = [wp.zeros(n, dtype=wp.float64, device=dev) for _, n in lattice.shapes]
        self._bound = _forces.SegmentSet.allocate(lattice.shapes, dev)
        self._wake_set = _forces.SegmentSet.allocate([(k_rows, n) for _, n in lattice.shapes], dev)
        # the wake as the wing's points see it: the exact set, or its far-field agglomeration
        self._far = None
        self._far_stale = True
        if flow.far_wake is not None:
            widths = [float(np.mean(np.linalg.norm(np.diff(te, axis=0), axis=1)))
                      for te in lattice.trailing_edges()]
            self._far = FarWake([(k_rows, n) for _, n in lattice.shapes], flow.speed * flow.dt,
                                widths, flow.far_wake, dev)
        self._rings = [_device.vec3(r, dev) for r in lattice.rings]
        self._on_plane = [_device.root_on_plane(g, lattice.symmetry) for g in lattice.surfaces]
        self._partials = {}
        self._lu_key = None
        self._lu = None
        self._lu_vertices = None    # the geometry of the factors, and the steps since
        self._lu_age = 0
        # later solves of one step (the passes of a strong coupling, after a rewind to the
        # convected state) start GMRES from the factors of the step's first solve
        self._pass_cache = SteadyCache()
        self._convected = False
        if initial == "steady" and self._far is not None:
            gamma = self._steady_far_view(gamma, steady_cache.lu)
            self._gamma_history = [gamma.copy(), gamma.copy()]
        self._upload_gamma(gamma)
        self._fill_segments(shed_in_wake=True)

    def _steady_far_view(self, gamma: np.ndarray, lu, max_iter: int = 10) -> np.ndarray:
        """The steady circulation with the wake as the wing sees it (``flow.far_wake``), from the
        exact one: ``M gamma = rhs - n . (v_far - v_exact)(gamma)`` by fixed point on the exact
        system's factors ``lu`` (the difference is a small fraction of the wake's normal wash,
        so each iteration gains about three digits).  Raises ConvergenceError with the changes
        of the iterations if it has not settled to 1e-14 after ``max_iter`` of them."""
        lat = self.lattice
        dev = self.device
        shapes = [(int(g.shape[0]), int(g.shape[1])) for g in self._wake_gamma]
        kutta = kutta_columns(lat, shapes)
        offsets = np.cumsum([0] + [m * n for m, n in shapes])
        points = _device.vec3(lat.collocation, dev)
        rhs = -lat.normals @ np.asarray(self.flow.free_stream)
        history = []
        for _ in range(max_iter):
            wake_gamma = gamma[kutta]
            for k, shape in enumerate(shapes):
                self._wake_gamma[k].assign(wake_gamma[offsets[k]:offsets[k + 1]].reshape(shape))
            self._far_stale = True
            self._fill_segments(shed_in_wake=False, exact=True)
            far = wp.zeros(lat.n_panels, dtype=wp.vec3d, device=dev)
            exact = wp.zeros(lat.n_panels, dtype=wp.vec3d, device=dev)
            self._add_induced(far, points, [self._far.segments])
            self._add_induced(exact, points, [self._wake_set])
            correction = np.einsum("ij,ij->i", lat.normals, far.numpy() - exact.numpy())
            new = scipy.linalg.lu_solve(lu, rhs - correction)
            change = float(np.abs(new - gamma).max())
            gamma = new
            history.append(change)
            if change <= 1e-14 * float(np.abs(gamma).max()):
                break
        else:
            raise ConvergenceError(f"steady circulation with the far wake: no convergence in "
                                   f"{max_iter} fixed-point iterations (max |change|)", history)
        wake_gamma = gamma[kutta]
        for k, shape in enumerate(shapes):
            self._wake_gamma[k].assign(wake_gamma[offsets[k]:offsets[k + 1]].reshape(shape))
        self._far_stale = True
        return gamma

    # ------------------------------------------------------------------ accessors
    @property
    def gamma(self) -> np.ndarray:
        """Bound circulation (n_panels,) m^2/s, flat panel ordering."""
        return self._gamma_history[0].copy()

    @property
    def convected(self) -> bool:
        """True between :meth:`convect` and :meth:`solve`."""
        return self._convected

    def wake(self) -> Wake:
        """The wake, copied to the host."""
        return Wake(tuple(w.numpy() for w in self._wake),
                    tuple(g.numpy() for g in self._wake_gamma))

    # ------------------------------------------------------------------ snapshots
    def snapshot(self, on_device: bool = False) -> UnsteadySnapshot:
        """A copy of the current state to :meth:`restore` later.

        Parameters
        ----------
        on_device : bool
            Keep the wake's copy on the state's device (a rewind point within a run: no host
            transfer of the wake) instead of copying it to the host (a checkpoint to save).
        """
        if on_device:
            wake = tuple(wp.clone(w) for w in self._wake)
            wake_gamma = tuple(wp.clone(g) for g in self._wake_gamma)
        else:
            wake = tuple(w.numpy().copy() for w in self._wake)
            wake_gamma = tuple(g.numpy().copy() for g in self._wake_gamma)
        return UnsteadySnapshot(self.time, self.n_steps, self.lattice,
                                np.array(self._gamma_history), wake, wake_gamma,
                                self._convected, self._lu_vertices, self._lu_age)

    def restore(self, snapshot: UnsteadySnapshot) -> None:
        """Return to ``snapshot`` (of this state, or of one with the same lattice shapes, wake
        length and flow); the steps that follow repeat those after the snapshot bit for bit.

        Parameters
        ----------
        snapshot : UnsteadySnapshot
            From :meth:`snapshot` of this state or of one with the same lattice shapes, wake
            length and flow.
        """
        if not isinstance(snapshot, UnsteadySnapshot):
            raise TypeError(f"snapshot must be an UnsteadySnapshot, got {type(snapshot).__name__}")
        if snapshot.lattice.shapes != self.lattice.shapes:
            raise ValueError(f"snapshot lattice: expected panel shapes {self.lattice.shapes}, "
                             f"got {snapshot.lattice.shapes}")
        for k, (w, g) in enumerate(zip(snapshot.wake_vertices, snapshot.wake_gamma)):
            expected = tuple(self._wake[k].shape) + (3,)
            got = tuple(w.shape) + ((3,) if isinstance(w, wp.array) else ())
            if got != expected or tuple(g.shape) != tuple(self._wake_gamma[k].shape):
                raise ValueError(f"snapshot wake {k}: expected vertices {expected} and "
                                 f"circulation {tuple(self._wake_gamma[k].shape)}, got {got} and "
                                 f"{tuple(g.shape)}")
        history = np.asarray(snapshot.gamma_history, dtype=np.float64)
        if history.shape != (2, self.lattice.n_panels):
            raise ValueError(f"snapshot gamma_history: expected shape (2, {self.lattice.n_panels}), "
                             f"got {history.shape}")
        for k in range(len(self._wake)):
            if snapshot.on_device:
                wp.copy(self._wake[k], snapshot.wake_vertices[k])
                wp.copy(self._wake_gamma[k], snapshot.wake_gamma[k])
            else:
                self._wake[k].assign(np.ascontiguousarray(snapshot.wake_vertices[k],
                                                          dtype=np.float64))
                self._wake_gamma[k].assign(np.ascontiguousarray(snapshot.wake_gamma[k],
                                                                dtype=np.float64))
        self._gamma_history = [history[0].copy(), history[1].copy()]
        self._far_stale = True
        self.lattice = snapshot.lattice
        self.time = float(snapshot.time)
        self.n_steps = int(snapshot.n_steps)
        self._convected = bool(snapshot.convected)
        self._upload_rings(self.lattice)
        self._upload_gamma(self._gamma_history[0])
        if not self._convected:
            self._fill_segments(shed_in_wake=True)
            # between steps: the factors of the snapshot's geometry (a rewind within a step, to
            # the convected state, keeps the current ones: they are a cache of that step)
            self._restore_factors(snapshot.lu_vertices, snapshot.lu_age)

    def _restore_factors(self, vertices, age: int) -> None:
        self._lu_age = int(age)
        if vertices is None:
            self._pass_cache.lu = self._lu = self._lu_key = self._lu_vertices = None
            return
        lat = self.lattice.with_vertices(tuple(np.asarray(v, dtype=np.float64) for v in vertices))
        key = tuple(r.tobytes() for r in lat.rings)
        if key == self._lu_key and self._pass_cache.lu is not None:
            return
        rings = [_device.vec3(r, self.device) for r in lat.rings]
        aic = self._queue_aic(lat, _device.vec3(lat.collocation, self.device), rings)
        self._lu = self._pass_cache.lu = scipy.linalg.lu_factor(aic.numpy())
        self._lu_key = key
        self._lu_vertices = tuple(g.copy() for g in lat.surfaces)

    def _queue_aic(self, lat: Lattice, points: wp.array, rings) -> wp.array:
        """The normal-wash influence matrix of ``lat`` on the device (launched, not waited for)."""
        aic = wp.empty((lat.n_panels, lat.n_panels), dtype=wp.float64, device=self.device)
        normals = _device.vec3(lat.normals, self.device)
        for k, col0 in enumerate(lat.panel_offsets[:-1]):
            _device.normalwash_into(aic, points, normals, rings[k], lat.symmetry, lat.core_radius,
                                    int(col0), self.device)
        return aic

    # ------------------------------------------------------------------ the step
    def convect(self) -> None:
        """First half of a step: convect the wake from ``time`` to ``time + dt`` and shed the
        trailing-edge circulation into its first row (whose vertices :meth:`solve` then attaches
        to the new trailing edge).  Depends on the state at ``time`` only."""
        if self._convected:
            raise RuntimeError("the wake is already convected: solve() the step first")
        flow = self.flow
        dev = self.device
        if flow.free_wake:
            for k in range(len(self._wake)):
                vel = self._wake_velocity[k]
                if flow.gust is None:
                    vel.fill_(wp.vec3d(*flow.free_stream))
                else:
                    points = self._wake[k].numpy().reshape(-1, 3)
                    vel.assign(flow.external_velocity(points, self.time).reshape(vel.shape + (3,)))
                self._add_induced(vel.flatten(), self._wake[k].flatten(),
                                  [self._bound, self._wake_set])
        for k, (m, n) in enumerate(self.lattice.shapes):
            trailing_edge = self._rings[k][m]   # replaced by the new one in solve()
            if flow.free_wake:
                wp.launch(kernels.shift_wake, dim=self._wake[k].shape,
                          inputs=[self._wake[k], self._wake_velocity[k], wp.float64(flow.dt),
                                  trailing_edge],
                          outputs=[self._wake_next[k]], device=dev)
            else:
                wp.launch(kernels.shift_wake_uniform, dim=self._wake[k].shape,
                          inputs=[self._wake[k], wp.vec3d(*flow.free_stream), wp.float64(flow.dt),
                                  trailing_edge],
                          outputs=[self._wake_next[k]], device=dev)
            wp.launch(kernels.shift_wake_gamma, dim=self._wake_gamma[k].shape,
                      inputs=[self._wake_gamma[k], self._gamma[k][m - 1]],
                      outputs=[self._wake_gamma_next[k]], device=dev)
        self._wake, self._wake_next = self._wake_next, self._wake
        self._wake_gamma, self._wake_gamma_next = self._wake_gamma_next, self._wake_gamma
        self._far_stale = True
        # the factors are kept for _REFACTOR_EVERY steps: the solves in between run GMRES from
        # them (a factorisation where GMRES does not converge)
        self._lu_age += 1
        if self._lu_age > _REFACTOR_EVERY:
            self._pass_cache.lu = None
        self._convected = True

    def solve(self, vertices=None, vertex_velocities=None) -> UnsteadyForces:
        """Second half of a step (after :meth:`convect`): the new geometry, its bound circulation
        and the loads at ``time + dt``.  See :func:`step` for the arguments; here
        ``vertex_velocities`` may also be a callable of no arguments that returns them: it is
        called once the device work on the new geometry (influence matrix, wake induction) has
        been queued, so that the caller's host work overlaps it.

        Parameters
        ----------
        vertices : ndarray (M + 1, N + 1, 3) or a sequence of them, optional
            Lattice vertices (m, G frame) at the new time; unchanged if omitted.
        vertex_velocities : ndarray (M + 1, N + 1, 3), a sequence of them, or a callable, optional
            Velocities (m/s, G frame) of the lattice vertices at the new time (zero if omitted),
            or a callable of no arguments returning them.

        Returns
        -------
        UnsteadyForces
        """
        if not self._convected:
            raise RuntimeError("convect() the wake before solve()")
        flow = self.flow
        dev = self.device
        old = self.lattice
        lat = old if vertices is None else old.with_vertices(_as_grids(vertices, old, "vertices"))
        t_new = self.time + flow.dt
        self.lattice = lat
        self._upload_rings(lat)
        # the wake's first row on the new trailing edge (the last ring row)
        for k, (m, n) in enumerate(lat.shapes):
            wp.copy(self._wake[k], self._rings[k], dest_offset=0, src_offset=m * (n + 1),
                    count=n + 1)

        # device work on the geometry, queued before the host work below: the influence matrix
        # (unless the geometry is the last factorised one) and the wake's normal wash
        self._fill_segments(shed_in_wake=False)
        colloc = lat.collocation
        key = tuple(r.tobytes() for r in lat.rings)
        points = _device.vec3(colloc, dev)
        aic = None
        if key != self._lu_key:
            aic = self._queue_aic(lat, points, self._rings)
        wake_wash = wp.zeros(colloc.shape[0], dtype=wp.vec3d, device=dev)
        self._add_induced(wake_wash, points, [self._wing_wake()])

        if callable(vertex_velocities):
            vertex_velocities = vertex_velocities()
        if vertex_velocities is None:
            body = tuple(np.zeros_like(g) for g in lat.surfaces)
        else:
            body = _as_grids(vertex_velocities, lat, "vertex_velocities")
        body_colloc = np.concatenate([collocation_points(v).reshape(-1, 3) for v in body])
        relative = flow.external_velocity(colloc, t_new) - body_colloc
        relative += wake_wash.numpy()
        rhs = -np.einsum("ij,ij->i", lat.normals, relative)
        gamma = self._solve_circulation(key, None if aic is None else aic.numpy(), rhs)
        if not np.all(np.isfinite(gamma)):
            raise np.linalg.LinAlgError(f"UVLM step at t = {t_new}: non-finite circulation")
        previous, before = self._gamma_history
        if flow.gamma_rate_order == 2 and self.n_steps >= 1:
            rate = (3.0 * gamma - 4.0 * previous + before) / (2.0 * flow.dt)
        else:
            rate = (gamma - previous) / flow.dt
        self._gamma_history = [gamma.copy(), previous]
        self._upload_gamma(gamma)
        self._fill_segments(shed_in_wake=True)

        # loads: Joukowski with the velocity relative to the body, plus the unsteady term
        mid = np.concatenate([_forces.segment_midpoints(r) for r in lat.rings])
        body_mid = np.concatenate([_forces.segment_midpoints(ring_vertices(v)) for v in body])
        vel_mid = _device.vec3(flow.external_velocity(mid, t_new) - body_mid, dev)
        self._add_induced(vel_mid, _device.vec3(mid, dev), [self._bound, self._wing_wake()])
        offsets = lat.panel_offsets
        rate_dev = [_device.scalars(rate[offsets[k]:offsets[k + 1]].reshape(m, n), dev)
                    for k, (m, n) in enumerate(lat.shapes)]
        vertex_forces = _forces.bound_forces(lat, self._bound, self._rings, vel_mid, flow.density,
                                             dev, dgamma_dt=rate_dev)
        force, _ = _forces.totals(lat, vertex_forces, np.zeros(3))
        self.time = t_new
        self.n_steps += 1
        self._convected = False
        u = np.asarray(flow.free_stream) / flow.speed
        lift_dir = np.array([-u[2], 0.0, u[0]]) / max(np.hypot(u[0], u[2]), 1e-300)
        return UnsteadyForces(t_new, vertex_forces, force, float(force @ lift_dir), gamma)

    # ------------------------------------------------------------------ internals
    def _upload_gamma(self, gamma: np.ndarray):
        offsets = self.lattice.panel_offsets
        for k, (m, n) in enumerate(self.lattice.shapes):
            self._gamma[k].assign(gamma[offsets[k]:offsets[k + 1]].reshape(m, n))

    def _upload_rings(self, lattice: Lattice):
        for dst, r in zip(self._rings, lattice.rings):
            dst.assign(np.ascontiguousarray(r, dtype=np.float64))

    def _fill_segments(self, shed_in_wake: bool, exact: bool = False):
        """Segments of the current bound rings and wake.

        With ``shed_in_wake`` the first wake row closes the bound trailing edge (the
        state after a step); without it the wake's first segment carries its full
        circulation and the bound grid is left open (the wake seen while the new bound
        circulation is unknown).  With a far wake the exact wake's segments are filled only
        where they are used: a free wake's convection, or ``exact``.
        """
        shed = [g[0] for g in self._wake_gamma]
        upstream = shed if shed_in_wake else self._zeros
        if shed_in_wake:
            _forces.fill_segments(self._bound, self._rings, self._gamma, self._zeros, shed,
                                  self._on_plane, self.device)
        if self._far is None or self.flow.free_wake or exact:
            _forces.fill_segments(self._wake_set, self._wake, self._wake_gamma, upstream,
                                  self._zeros, self._on_plane, self.device)
        if self._far is not None:
            # the coarse levels change only where the wake behind the near rows does: at a
            # convection, a restore, or a new steady wake circulation
            self._far.fill(self._wake, self._wake_gamma, upstream, self._zeros, self._on_plane,
                           coarse=self._far_stale)
            self._far_stale = False

    def _wing_wake(self) -> _forces.SegmentSet:
        """The wake's segments as the wing's points see them (``flow.far_wake``)."""
        return self._wake_set if self._far is None else self._far.segments

    def _solve_circulation(self, key: tuple, aic: np.ndarray | None, rhs: np.ndarray) -> np.ndarray:
        """Bound circulation from the normal-wash balance ``aic gamma = rhs``.

        ``key`` names the geometry (its ring vertices' bytes); ``aic`` is None when that is the
        geometry of the last factorisation (a rigid wing): its LU factors then.  A new geometry:
        GMRES preconditioned with the factors of the last factorised one, to a relative residual
        of 1e-13 (``SteadyCache``), as long as those are at most ``_REFACTOR_EVERY`` steps old
        and GMRES gets there; otherwise a new factorisation.  The path depends on the state
        alone (a snapshot carries the factorised geometry and its age, and a restore between
        steps refactors it), so a run resumed from a snapshot repeats the same arithmetic.
        """
        if aic is None:
            return scipy.linalg.lu_solve(self._lu, rhs)
        cache = self._pass_cache
        if cache.lu is not None:
            factorisations = cache.factorisations
            gamma = cache.solve(aic, rhs)
            if cache.factorisations == factorisations:
                return gamma
        else:
            cache.lu = scipy.linalg.lu_factor(aic)
            cache.factorisations += 1
            gamma = scipy.linalg.lu_solve(cache.lu, rhs)
        self._lu, self._lu_key = cache.lu, key
        self._lu_vertices = tuple(g.copy() for g in self.lattice.surfaces)
        self._lu_age = 0
        return gamma

    def _add_induced(self, out: wp.array, points: wp.array, sets) -> None:
        """``out += velocity induced at points by the segment sets`` (images included).

        On the CPU the launch helper of ``_forces`` (a grid walk per point, split over the CPU
        threads); on a GPU each point's sum is split over chunks of each grid
        (kernels.grid_velocity_chunks_kernel), so that the few hundred collocation points of a
        wing still fill the device, and the chunks are added in order (deterministic, no atomics).
        """
        if not self._cuda:
            _forces.add_velocity(out, points, sets, self.lattice, self.device)
            return
        _add_grid_velocity_chunked(out, points, sets, self.lattice, self.device, self._partials)


def _add_grid_velocity_chunked(out: wp.array, points: wp.array, sets, lattice: Lattice,
                               device: str, partials: dict) -> None:
    """The GPU path of :meth:`UnsteadyState._add_induced`; ``partials`` caches the buffers of the
    chunk sums by shape.  Runs on any device (the CPU too, for the tests)."""
    n_points = points.shape[0]
    if n_points == 0:
        return
    core2 = wp.float64(lattice.core_radius ** 2)
    symmetry = int(bool(lattice.symmetry))
    block = _GPU_BLOCK
    for s in sets:
        for k, rings in enumerate(s.grids):
            n_strips = (rings.shape[1] - 1) // block + 1
            rows, n_row_chunks = _row_chunks(n_points * n_strips, rings.shape[0])
            n_chunks = n_row_chunks * n_strips
            partial = partials.get((n_chunks, n_points))
            if partial is None:
                partial = wp.empty((n_chunks, n_points), dtype=wp.vec3d, device=device)
                partials[(n_chunks, n_points)] = partial
            gamma = s.gamma[int(s.offsets[k]):int(s.offsets[k + 1])]
            wp.launch(kernels.grid_velocity_chunks_kernel(block), dim=(n_chunks, n_points),
                      inputs=[points, rings, gamma, symmetry, core2, int(rows)],
                      outputs=[partial], device=device)
            wp.launch(kernels.add_chunk_sums, dim=n_points, inputs=[partial], outputs=[out],
                      device=device)


#: Steps an unsteady state keeps the LU factors of its influence matrix: the solves of the steps
#: in between run GMRES preconditioned with them (a few matrix products) instead of a new
#: factorisation.
_REFACTOR_EVERY = 16

#: Spanwise columns per strip of the chunked grid walk on a GPU.
_GPU_BLOCK = 2
#: Threads a GPU launch of the chunked grid walk aims at: a few waves of an H100
#: (132 SMs x 2048 resident threads = 270 k).
_GPU_THREADS = 1 << 19
#: Fewest vertex rows per chunk: each chunk walks one row more than it counts.
_MIN_ROWS = 8


def _row_chunks(threads_per_row_chunk: int, n_rows: int) -> tuple[int, int]:
    """(vertex rows per chunk, row chunks) of a grid of ``n_rows`` vertex rows."""
    n_chunks = max(1, min(-(-_GPU_THREADS // threads_per_row_chunk), -(-n_rows // _MIN_ROWS)))
    rows = -(-n_rows // n_chunks)
    return rows, -(-n_rows // rows)


def step(state: UnsteadyState, vertices=None, vertex_velocities=None) -> UnsteadyForces:
    """Advance ``state`` by one time step ``state.flow.dt`` (in place) and return the loads.

    The same as ``state.convect()`` then ``state.solve(vertices, vertex_velocities)``.

    Parameters
    ----------
    state : UnsteadyState
        Advanced in place: time, geometry, circulation and wake.
    vertices : ndarray (M + 1, N + 1, 3) or a sequence of them, optional
        Lattice vertices (m, G frame) at the new time; unchanged if omitted.
    vertex_velocities : ndarray (M + 1, N + 1, 3) or a sequence of them, optional
        Vertex velocities (m/s, G frame) at the new time; zero if omitted.

    Returns
    -------
    UnsteadyForces
        Loads at the new time.
    """
    # the arguments are checked before the wake moves
    if vertices is not None:
        _as_grids(vertices, state.lattice, "vertices")
    if vertex_velocities is not None and not callable(vertex_velocities):
        _as_grids(vertex_velocities, state.lattice, "vertex_velocities")
    state.convect()
    return state.solve(vertices, vertex_velocities)
