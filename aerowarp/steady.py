"""Steady vortex-lattice solution with a horseshoe wake."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from . import _device, _forces
from .influence import Wake, normalwash_matrix, segment_sets
from .lattice import Lattice

__all__ = ["MAX_INCIDENCE_DEG", "SteadySolution", "SteadyCache", "solve_steady", "solve_with_wake", "free_stream",
           "steady_wake", "kutta_columns", "kutta_matrix"]

#: Largest angle of attack (deg) the attached-flow vortex lattice is taken to be valid for:
#: beyond it :func:`solve_steady` warns of stall (the answer is potential flow, not a real wing).
MAX_INCIDENCE_DEG = 15.0

#: The steady wake's far end lies this many lattice sizes downstream; its closing segment
#: then changes the velocity on the wing by about (size / distance)^2 = 1e-12 relative.
FAR_WAKE_FACTOR = 1e6


def free_stream(velocity: float, alpha_deg: float) -> np.ndarray:
    """Free-stream vector (m/s, G frame) tilted by ``alpha_deg`` in the x-z plane (from below).

    Parameters
    ----------
    velocity : float
        Free-stream speed (m/s).
    alpha_deg : float
        Angle of attack (deg): the stream comes from below for a positive angle.

    Returns
    -------
    ndarray, shape (3,)
        ``velocity * (cos a, 0, sin a)``, m/s, G frame.
    """
    a = np.radians(alpha_deg)
    return velocity * np.array([np.cos(a), 0.0, np.sin(a)])


def steady_wake(lattice: Lattice, direction, n_rows: int = 1, row_length: float | None = None
                ) -> tuple:
    """Flat wake grids leaving each trailing edge along ``direction``.

    Parameters
    ----------
    lattice : Lattice
        The wing.
    direction : array_like, shape (3,)
        Wake direction (G frame), normalised here.
    n_rows : int
        Wake rows K.
    row_length : float, optional
        Length (m) of each row; by default one row reaching ``FAR_WAKE_FACTOR`` lattice
        sizes downstream (a horseshoe wake).

    Returns
    -------
    tuple of ndarray, each (K + 1, N + 1, 3)
        Wake ring vertices (m, G frame).
    """
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    if row_length is None:
        every = np.concatenate([g.reshape(-1, 3) for g in lattice.surfaces])
        row_length = FAR_WAKE_FACTOR * max(np.ptp(every, axis=0).max(), 1e-3) / n_rows
    steps = row_length * np.arange(n_rows + 1)
    return tuple(te[None, :, :] + steps[:, None, None] * d for te in lattice.trailing_edges())


def kutta_columns(lattice: Lattice, wake_shapes) -> np.ndarray:
    """Bound panel whose circulation each wake ring carries in a steady flow.

    Every wake ring of column j carries the circulation of the trailing-edge ring of
    column j of the same surface.

    Returns
    -------
    ndarray of int, shape (sum K N,)
        Flat bound-panel index per wake ring (wake rings surface by surface, row-major).
    """
    out = []
    offsets = lattice.panel_offsets
    for k, ((m, n), (kw, nw)) in enumerate(zip(lattice.shapes, wake_shapes)):
        if nw != n:
            raise ValueError(f"wake {k}: expected {n} spanwise rings, got {nw}")
        out.append(np.tile(offsets[k] + (m - 1) * n + np.arange(n), kw))
    return np.concatenate(out)


def kutta_matrix(lattice: Lattice, wake_shapes) -> np.ndarray:
    """0/1 matrix taking bound circulation to wake circulation in a steady flow
    (:func:`kutta_columns` as a matrix).

    Returns
    -------
    ndarray, shape (sum K N, n_panels)
    """
    cols = kutta_columns(lattice, wake_shapes)
    out = np.zeros((cols.size, lattice.n_panels))
    out[np.arange(cols.size), cols] = 1.0
    return out


class SteadyCache:
    """The LU factors of the last steady influence system, kept for the next, nearby solve.

    In a coupled iteration the lattice moves a little from one solve to the next. Given the
    cache, :func:`solve_steady` solves the new system on the previous factors (a few matrix
    products, to a relative residual of ``rtol``) instead of factoring it anew: iterative
    refinement while each sweep cuts the residual tenfold, then GMRES preconditioned with the
    factors; it factors only when GMRES does not get there in ``max_iter`` iterations (the
    lattice moved too much, or its size changed). A fresh cache factors on first use.

    With ``warm_start`` the refinement starts from the previous solution instead of the old
    factors' solution of the new system: in a converging coupled iteration that one is nearer
    (on the Pazy wing at N = 60 it saves two of the six sweeps of the last iterations). The path
    then depends on the solve before, so an unsteady run (which must repeat itself on a
    restart) keeps the default.

    Parameters
    ----------
    rtol : float
        Relative residual (2-norm, over that of the right-hand side) a reuse of old factors
        must reach; positive.
    max_iter : int
        Refinement sweeps, and GMRES iterations, at most per reuse before factoring anew; >= 1.
    warm_start : bool
        Start the refinement from the previous solution (see above).
    """

    def __init__(self, rtol: float = 1e-13, max_iter: int = 12, warm_start: bool = False):
        _check_positive(rtol=rtol)
        if isinstance(max_iter, (bool, np.bool_)) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
            raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
        if not isinstance(warm_start, (bool, np.bool_)):
            raise TypeError(f"warm_start must be True or False, got {warm_start!r}")
        self.rtol = float(rtol)
        self.max_iter = int(max_iter)
        self.warm_start = bool(warm_start)
        self.lu = None
        self.factorisations = 0
        self.iterations = 0     # refinement sweeps and GMRES iterations of the reuses
        self._last = None

    def solve(self, matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve ``matrix x = rhs`` on the kept factors where they serve, else factor anew.

        Parameters
        ----------
        matrix : ndarray, shape (n, n)
            The influence matrix (1/m: normal velocity per unit circulation).
        rhs : ndarray, shape (n,)
            The normal wash to cancel (m/s).

        Returns
        -------
        ndarray, shape (n,)
            The circulations (m^2/s).
        """
        x = self._solve(matrix, rhs)
        if self.warm_start:
            self._last = x
        return x

    def _solve(self, matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        if self.lu is not None and self.lu[0].shape == matrix.shape:
            lu = self.lu
            scale = max(np.linalg.norm(rhs), np.finfo(float).tiny)
            # iterative refinement on the old factors: each sweep a product and a solve, and
            # the residual shrinks by the factors' distance from the matrix (1e-3 or less
            # between the steps of a run); GMRES where it does not shrink fast
            previous = self._last
            if previous is not None and previous.shape == rhs.shape:
                x = previous + scipy.linalg.lu_solve(lu, rhs - matrix @ previous)
            else:
                x = scipy.linalg.lu_solve(lu, rhs)
            residual = rhs - matrix @ x
            size = np.linalg.norm(residual)
            for sweep in range(self.max_iter):
                if size <= self.rtol * scale:
                    self.iterations += sweep
                    return x
                x = x + scipy.linalg.lu_solve(lu, residual)
                residual = rhs - matrix @ x
                size, last = np.linalg.norm(residual), size
                if size > 0.1 * last:
                    break
            precond = scipy.sparse.linalg.LinearOperator(
                matrix.shape, matvec=lambda r: scipy.linalg.lu_solve(lu, r), dtype=np.float64)
            count = [0]
            x, info = scipy.sparse.linalg.gmres(
                matrix, rhs, x0=x, M=precond, rtol=self.rtol, atol=0.0, restart=self.max_iter,
                maxiter=1, callback=lambda _: count.__setitem__(0, count[0] + 1),
                callback_type="pr_norm")
            self.iterations += count[0]
            if info == 0 and np.linalg.norm(matrix @ x - rhs) <= 10 * self.rtol * scale:
                return x
        self.lu = scipy.linalg.lu_factor(matrix, check_finite=False)
        self.factorisations += 1
        return scipy.linalg.lu_solve(self.lu, rhs)


def _bound_and_wake_aic(lat: Lattice, wake_grids, device: str) -> tuple:
    """Normal-wash influence of the bound rings and of the wake rings at the collocation points:
    (n_panels, n_panels) and (n_panels, sum K N), each wake's columns row-major.

    Where every wake starts on its surface's trailing-edge ring line (bit for bit, as
    :func:`steady_wake` builds them), each surface and its wake are one grid of M + K ring rows
    for one kernel pass: the wake's first segments are the trailing edge's, and the ring sums are
    those of separate passes, bit for bit, without a second pass over the points."""
    args = (lat.collocation, lat.normals)
    wakes = [np.asarray(w, dtype=np.float64) for w in wake_grids]
    if len(wakes) != len(lat.rings) or not all(
            w.shape[1:] == r.shape[1:] and np.array_equal(w[0], r[-1])
            for w, r in zip(wakes, lat.rings)):
        return (normalwash_matrix(*args, lat.rings, lat.symmetry, lat.core_radius, device),
                normalwash_matrix(*args, wakes, lat.symmetry, lat.core_radius, device))
    joined = normalwash_matrix(*args, [np.concatenate([r, w[1:]]) for r, w in zip(lat.rings, wakes)],
                               lat.symmetry, lat.core_radius, device)
    bound, wake, c0 = [], [], 0
    for (m, n), w in zip(lat.shapes, wakes):
        kw = w.shape[0] - 1
        bound.append(joined[:, c0:c0 + m * n])
        wake.append(joined[:, c0 + m * n:c0 + (m + kw) * n])
        c0 += (m + kw) * n
    if len(bound) == 1:             # views of the one array: no copy
        return bound[0], wake[0]
    return np.hstack(bound), np.hstack(wake)


def solve_with_wake(lat: Lattice, v_inf: np.ndarray, wake_grids, device: str,
                    cache: SteadyCache | None = None) -> tuple:
    """Bound circulation of a lattice at rest with a steady wake of given shape.

    Parameters
    ----------
    lat : Lattice
        The wing.
    v_inf : ndarray, shape (3,)
        Uniform stream (m/s, G frame).
    wake_grids : tuple of ndarray, each (K + 1, N + 1, 3)
        Wake ring vertices (m, G frame); every ring of a column carries the circulation
        of that column's trailing-edge ring (Kutta condition, steady flow).
    device : str
        Warp device.
    cache : SteadyCache, optional
        Factors of a previous, nearby system to precondition with (and to update).

    Returns
    -------
    gamma : ndarray, shape (n_panels,)
        Bound circulation (m^2/s).
    wake : Wake
        The wake with its circulation.
    """
    shapes = [(w.shape[0] - 1, w.shape[1] - 1) for w in wake_grids]
    kutta = kutta_columns(lat, shapes)
    a_bound, a_wake = _bound_and_wake_aic(lat, wake_grids, device)
    # + A_w K, in place (a fresh array): every wake ring of a column onto its trailing-edge ring,
    # the trailing-edge rings of a surface being consecutive columns (a slice, not a gather)
    matrix = a_bound
    w0 = 0
    for (m, n), (kw, nw) in zip(lat.shapes, shapes):
        te0 = int(kutta[w0])
        matrix[:, te0:te0 + nw] += a_wake[:, w0:w0 + kw * nw].reshape(-1, kw, nw).sum(axis=1)
        w0 += kw * nw
    rhs = -lat.normals @ v_inf
    gamma = scipy.linalg.solve(matrix, rhs) if cache is None else cache.solve(matrix, rhs)
    if not np.all(np.isfinite(gamma)):
        raise np.linalg.LinAlgError("steady VLM: singular influence matrix")
    wake_gamma = gamma[kutta]
    offsets = np.cumsum([0] + [kw * nw for kw, nw in shapes])
    return gamma, Wake(tuple(wake_grids), tuple(
        wake_gamma[offsets[k]:offsets[k + 1]].reshape(shape) for k, shape in enumerate(shapes)))


@dataclass(frozen=True)
class SteadySolution:
    """Result of :func:`solve_steady`.

    Attributes
    ----------
    lattice : Lattice
        The wing solved.
    velocity : float
        Free-stream speed (m/s).
    alpha_deg : float
        Angle of attack (deg) of the free stream in the x-z plane.
    density : float
        Air density (kg/m^3).
    moment_point : ndarray, shape (3,)
        Point (m, G frame) ``moment`` is taken about.
    wake : Wake
        The horseshoe wake (vertices, m, G frame) with its circulation (m^2/s).
    gamma : ndarray, shape (n_panels,)
        Bound ring circulation (m^2/s), flat panel ordering.
    vertex_forces : tuple of ndarray, each (M + 1, N + 1, 3)
        Force (N, G frame) lumped at each ring vertex, ring vertex (i, j) standing for
        lattice vertex (i, j); they sum to ``force``.
    force : ndarray, shape (3,)
        Total force on the meshed surfaces (N, G frame); the image half is not counted.
    moment : ndarray, shape (3,)
        Moment about ``moment_point`` (N m, G frame).
    lift, drag : float
        Force components normal and parallel to the free stream in the x-z plane (N).
    CL, CD_induced, CM : float
        ``lift``, ``drag`` and the y moment over ``q S`` (and ``q S c_ref`` for CM),
        S the planform area of the meshed surfaces.
    """

    lattice: Lattice
    velocity: float
    alpha_deg: float
    density: float
    moment_point: np.ndarray
    gamma: np.ndarray
    wake: Wake
    vertex_forces: tuple
    force: np.ndarray
    moment: np.ndarray
    lift: float
    drag: float
    CL: float
    CD_induced: float
    CM: float


def _check_real(name: str, value) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _check_positive(**values):
    for name, value in values.items():
        _check_real(name, value)
        if not value > 0.0:
            raise ValueError(f"{name} must be positive and finite, got {value}")


def solve_steady(lat: Lattice, velocity: float, alpha_deg: float, density: float,
                 moment_point=(0.0, 0.0, 0.0), reference_chord: float | None = None,
                 device: str = "cpu", cache: SteadyCache | None = None) -> SteadySolution:
    """Steady vortex-lattice solution of a lattice at rest in a uniform stream.

    Parameters
    ----------
    lat : Lattice
        The wing (one or more surfaces).
    velocity : float
        Free-stream speed (m/s).
    alpha_deg : float
        Angle of attack (deg): the stream is tilted in the x-z plane, coming from below.
        Beyond ``MAX_INCIDENCE_DEG`` (15 deg) either way a warning says the attached-flow model
        does not hold (stall).
    density : float
        Air density (kg/m^3).
    moment_point : array_like, shape (3,)
        Point (m, G frame) the moment is taken about.
    reference_chord : float, optional
        Chord (m) for CM; by default the planform area over the meshed span.
    device : str
        Warp device.
    cache : SteadyCache, optional
        Reuse the factors of the previous solve on a nearby lattice (coupled iterations).

    Returns
    -------
    SteadySolution
    """
    if not isinstance(lat, Lattice):
        raise TypeError(f"lat must be an aerowarp.Lattice, got {type(lat).__name__}")
    _check_positive(velocity=velocity, density=density)
    _check_real("alpha_deg", alpha_deg)
    if reference_chord is not None:
        _check_positive(reference_chord=reference_chord)
    if cache is not None and not isinstance(cache, SteadyCache):
        raise TypeError(f"cache must be an aerowarp.SteadyCache, got {type(cache).__name__}")
    if np.shape(moment_point) != (3,) or not np.all(np.isfinite(np.asarray(moment_point, dtype=np.float64))):
        raise ValueError(f"moment_point must be a finite (3,) point (m, G frame), got {moment_point!r}")
    if abs(alpha_deg) > MAX_INCIDENCE_DEG:
        warnings.warn(f"alpha_deg = {alpha_deg:g} is beyond MAX_INCIDENCE_DEG = {MAX_INCIDENCE_DEG:g} deg: "
                      f"potential flow with an attached, flat wake is not valid for such angles (stall)",
                      UserWarning, stacklevel=2)
    device = _device.check_device(device)
    v_inf = free_stream(velocity, alpha_deg)
    with _device.blas_threads(device):
        gamma, wake = solve_with_wake(lat, v_inf, steady_wake(lat, v_inf), device, cache)
        sets = segment_sets(lat, gamma, wake, device)
        mid = np.concatenate([_forces.segment_midpoints(r) for r in lat.rings])
        # the local velocity where a segment carries circulation: the trailing edge's segments
        # carry none in a steady flow (nor the root's chordwise ones on the symmetry plane)
        loaded = np.flatnonzero(sets[0].gamma.numpy())
        local = _device.vec3(np.broadcast_to(v_inf, (loaded.size, 3)), device)
        _forces.add_velocity(local, _device.vec3(mid[loaded], device), sets, lat, device)
        vel = np.broadcast_to(v_inf, mid.shape).copy()
        vel[loaded] = local.numpy()
        vertex_forces = _forces.bound_forces(lat, sets[0], None, _device.vec3(vel, device),
                                             density, device)
    point = np.asarray(moment_point, dtype=np.float64)
    force, moment = _forces.totals(lat, vertex_forces, point)
    a = np.radians(alpha_deg)
    lift = float(force @ np.array([-np.sin(a), 0.0, np.cos(a)]))
    drag = float(force @ np.array([np.cos(a), 0.0, np.sin(a)]))
    q_s = 0.5 * density * velocity ** 2 * lat.planform_area
    if reference_chord is None:
        span = sum(np.ptp(g[..., 1]) for g in lat.surfaces)
        reference_chord = lat.planform_area / span
    return SteadySolution(lat, float(velocity), float(alpha_deg), float(density), point, gamma,
                          wake, vertex_forces, force, moment, lift, drag, lift / q_s, drag / q_s,
                          float(moment[1]) / (q_s * reference_chord))
