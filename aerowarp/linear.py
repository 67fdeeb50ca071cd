"""The linearised discrete-time UVLM about a frozen-wake reference (Maraniello & Palacios 2019).

:class:`LinearUVLM` builds, about the steady solution of a lattice at rest with a flat wake,
the first-order step of the prescribed-wake UVLM of :func:`aerowarp.step`; its
:meth:`~LinearUVLM.project` returns the system (:class:`~aerowarp.LinearSystem`, in
:mod:`aerowarp._linear_system`) for given input and output maps.  The derivatives of the
normal-wash with respect to the geometry come from the analytic segment gradients of
:mod:`aerowarp._linear_kernels` and :mod:`aerowarp.normalwash`.  See docs/linear_uvlm.md.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import warp as wp

from . import _device, _forces, _linear_kernels
from ._linear_system import LinearSystem, StateOperator
from .influence import Wake, normalwash_matrix, segment_sets, velocity_component_batches
from .lattice import Lattice, collocation_vertex_map, ring_vertex_map
from .normalwash import _closed_ring_segments, _expand_xyz, _target_terms

__all__ = ["LinearUVLM", "LinearSystem", "StateOperator"]

#: Target points per batch when the velocity Jacobians are evaluated (bounds the memory of
#: the dense (batch, 3 n_v) blocks).
_POINT_BATCH = 256

#: Points per batch of the velocity influence of the unit rings at the segment midpoints on a CPU
#: (its buffer is 3 x batch x rings doubles: 31 MB on the AePW3 Pazy's 20-chord wake, where 256 points'
#: 62 MB made the linear UVLM's projection about 7 % slower, 0.285-0.301 s against 0.247-0.282 s).
_VELOCITY_BATCH = 128

_INPUT_NAMES = ("dzeta", "dzeta_dot", "du_ext")


def _as_map(matrix, rows: int, name: str):
    """An input/output map as a dense or sparse 2-D matrix with ``rows`` rows (or None)."""
    if matrix is None:
        return None
    if not sp.issparse(matrix):
        matrix = np.asarray(matrix, dtype=np.float64)
        if matrix.ndim == 1:
            matrix = matrix[:, None]
    if matrix.ndim != 2 or matrix.shape[0] != rows:
        raise ValueError(f"{name}: expected shape ({rows}, p), got {matrix.shape}")
    return sp.csr_matrix(matrix, dtype=np.float64) if sp.issparse(matrix) else matrix


def _column_threads(device: str) -> bool:
    """Whether the Jacobian kernels run one spanwise column per thread (with atomics and
    the wake rows contracted on the device: a GPU) rather than one grid per thread."""
    return wp.get_device(device).is_cuda


def _dense(matrix) -> np.ndarray:
    return matrix.toarray() if sp.issparse(matrix) else np.asarray(matrix)


class _LaneBatch:
    """A batch of points for the CPU's lane kernel of the velocity Jacobian
    (:func:`aerowarp._linear_kernels.lane_velocity_jacobian`): LANES points a thread, packed by
    :func:`aerowarp._device.pack_lanes` (the last group padded); the outputs on the host are (3,
    columns, padded points), the points last and contiguous."""

    def __init__(self, points: np.ndarray, device: str, wake_inputs: list):
        self.device = device
        self._wake_inputs = wake_inputs
        self.size = points.shape[0]
        (coords,), rows = _device.pack_lanes([points], False)
        self.groups = rows.shape[0]
        self.padded = self.groups * _linear_kernels.LANES
        self._coords = [wp.array(c, dtype=_linear_kernels.lanes, device=device) for c in coords]
        self._ids = wp.array(np.arange(self.groups, dtype=np.int32), dtype=int, device=device)
        self._target = self.zeros(3)
        self._velocity = wp.zeros((3, self.groups), dtype=_linear_kernels.lanes, device=device)

    def zeros(self, columns: int) -> wp.array:
        return wp.zeros((3, columns, self.groups), dtype=_linear_kernels.lanes, device=self.device)

    def launch(self, rings, seg_gamma, vertex0: int, symmetry: int, core2, d_src) -> None:
        _device.launch_split(_linear_kernels.lane_velocity_jacobian, self.groups,
                             [self._ids, *self._coords, rings, seg_gamma, symmetry, core2, vertex0],
                             [d_src, self._target, self._velocity], {0, 1, 2, 3}, self.device)

    def host(self, d_src) -> np.ndarray:
        """(3, columns, padded points)."""
        return d_src.numpy().reshape(3, -1, self.padded)

    def wake_rows(self, d_wake, n_rows: int, n: int, surface: int):
        """Of the wake grid of ``surface``: its row 0 (3, 3 (n + 1), padded points) and, with
        a wake input (3 (n + 1), p) for it, the later rows times that input (points, 3,
        n_rows - 1, p), else None."""
        rows = self.host(d_wake).reshape(3, n_rows, 3 * (n + 1), self.padded)
        rest = None
        wake_input = self._wake_inputs[surface]
        if wake_input is not None:
            rest = np.stack([np.matmul(wake_input.T, rows[c, 1:]) for c in range(3)])
            rest = rest.transpose(3, 0, 1, 2)[:self.size]
        return rows[:, 0], rest

    def target(self):
        """dv/dx (points, 3, 3) and v (points, 3)."""
        grad = self._target.numpy().reshape(3, 3, self.padded)[:, :, :self.size].transpose(2, 0, 1)
        vel = self._velocity.numpy().reshape(3, self.padded)[:, :self.size].T
        return grad, vel


class _ColumnBatch:
    """A batch of points for the GPU's velocity-Jacobian kernel (a thread a point and a
    spanwise column, atomic sums), the wake's rows contracted on the device; the same views
    on the host as :class:`_LaneBatch`'s (no padding)."""

    def __init__(self, points: np.ndarray, device: str, row_eye: list, wake_inputs):
        self.device = device
        self.size = self.padded = points.shape[0]
        self._points = _device.vec3(points, device)
        self._row_eye, self._wake_inputs = row_eye, wake_inputs
        self._kernel = _linear_kernels.velocity_jacobian_kernel(True)
        self._target = wp.zeros((self.size, 3, 3), dtype=wp.float64, device=device)
        self._velocity = wp.zeros((self.size, 3), dtype=wp.float64, device=device)

    def zeros(self, columns: int) -> wp.array:
        return wp.zeros((self.size, 3, columns), dtype=wp.float64, device=self.device)

    def launch(self, rings, seg_gamma, vertex0: int, symmetry: int, core2, d_src) -> None:
        _device.launch_split(self._kernel, (self.size, rings.shape[1]),
                             [self._points, rings, seg_gamma, symmetry, core2, vertex0, 1],
                             [d_src, self._target, self._velocity], {0, 7, 8, 9}, self.device)

    def host(self, d_src) -> np.ndarray:
        return d_src.numpy().transpose(1, 2, 0)

    def wake_rows(self, d_wake, n_rows: int, n: int, surface: int):
        b, dev = self.size, self.device
        first = wp.zeros((b, 3, 1, 3 * (n + 1)), dtype=wp.float64, device=dev)
        wp.launch(_linear_kernels.contract_rows, dim=(b, 3, 1),
                  inputs=[d_wake, 0, 3 * (n + 1), self._row_eye[surface]], outputs=[first], device=dev)
        rest = None
        w_in = self._wake_inputs[surface]
        if w_in is not None:
            out = wp.zeros((b, 3, n_rows - 1, w_in.shape[1]), dtype=wp.float64, device=dev)
            wp.launch(_linear_kernels.contract_rows, dim=(b, 3, n_rows - 1),
                      inputs=[d_wake, 1, 3 * (n + 1), w_in], outputs=[out], device=dev)
            rest = out.numpy()
        return first.numpy().reshape(b, 3, -1).transpose(1, 2, 0), rest

    def target(self):
        return self._target.numpy(), self._velocity.numpy()


def _row_sums(block: np.ndarray, l: int, n: int) -> np.ndarray:
    """``block`` (K, l n), columns ordered (row, column) of a wake, summed over its l rows:
    (K, n), read in the block's own memory order (C or Fortran) without a copy."""
    if block.flags.f_contiguous and not block.flags.c_contiguous:
        return block.T.reshape(l, n, -1).sum(axis=0).T
    return block.reshape(-1, l, n).sum(axis=1)


class LinearUVLM:
    """Linearised discrete-time UVLM about a lattice at rest with a frozen flat wake.

    The reference is the steady solution of the lattice in the uniform stream
    ``free_stream`` with a flat wake of ``wake_rows`` rows leaving every trailing-edge
    ring line along the stream, each row ``|free_stream| dt`` long (every wake ring of a
    column carries its trailing-edge ring's circulation).  About it, one step ``dt`` of
    the nonlinear UVLM of :func:`aerowarp.step` (prescribed wake) is linearised exactly
    at first order, except that the wake geometry is frozen: only its first row, which
    sits on the trailing-edge ring line, moves with the lattice (``wake_displacements=True``
    linearises the convected wake geometry too).

    States (natural order): bound circulation ``Gamma`` (K), wake circulation
    ``Gamma_w`` (K_w, flat surface, row, column; row 0 newest), ``Gamma`` of the previous
    step (K) and, with ``gamma_rate_order=2``, of the step before (K).
    Inputs (each 3 n_v, vertex order = each surface's vertices reshaped (-1, 3),
    surfaces concatenated, x, y, z innermost, m or m/s, G frame): vertex displacements
    ``dzeta``, vertex velocities ``dzeta_dot`` and the external (gust) velocity at the
    vertices ``du_ext``; the last two reach collocation points and segment midpoints
    through the bilinear maps the nonlinear code applies to the vertex velocities.
    Outputs: vertex force perturbations (3 n_v, N, G frame), lumped as
    :attr:`SteadySolution.vertex_forces`.  See docs/linear_uvlm.md.

    Parameters
    ----------
    lattice : Lattice
        Reference geometry (any shape: e.g. a deformed wing), at rest.
    free_stream : array_like, shape (3,)
        Uniform stream (m/s, G frame).
    density : float
        Air density (kg/m^3).
    wake_rows : int
        Wake rows L per surface; the wake is ``L |free_stream| dt`` long.
    dt : float, optional
        Time step (s); by default the mean chordwise panel length over ``|free_stream|``.
    gamma_rate_order : {1, 2}
        Backward-difference order of dGamma/dt in the unsteady force, as
        :class:`UnsteadyFlow` (default 2, its default).
    wake_displacements : bool
        Also linearise the wake geometry of the prescribed-wake UVLM: wake vertex row r
        carries the trailing-edge displacement of r steps ago (as the nonlinear step
        convects it).  The projected system then holds the reduced displacement input of
        the last L + 1 steps as extra states ((L + 1) p_dzeta of them).  False: the wake
        is frozen except its first row (the classical frozen-wake linear UVLM).
    device : str
        Warp device the influence matrices and Jacobians are built on.

    Attributes
    ----------
    dt : float
    n_states : int
        ``K (1 + gamma_rate_order) + K_w``.
    reference_gamma : ndarray, shape (K,)
        Steady bound circulation (m^2/s).
    reference_wake : Wake
        The frozen wake with its steady circulation.
    reference_forces : ndarray, shape (n_v, 3)
        Vertex forces of the reference (N, G frame).
    normalwash_jacobian : ndarray, shape (K, 3 n_v)
        ``d[n . (V_inf + v_induced)] / d zeta`` at frozen circulation (1/s).
    n_panels, n_wake_panels, n_vertices : int
        K, K_w and n_v.
    """

    def __init__(self, lattice: Lattice, free_stream, density: float, wake_rows: int,
                 dt: float | None = None, gamma_rate_order: int = 2,
                 wake_displacements: bool = False, device: str = "cpu"):
        if not isinstance(lattice, Lattice):
            raise TypeError(f"lattice must be a Lattice, got {type(lattice).__name__}")
        v_inf = np.asarray(free_stream, dtype=np.float64)
        if v_inf.shape != (3,) or not np.all(np.isfinite(v_inf)) or not np.any(v_inf):
            raise ValueError(f"free_stream: expected a non-zero finite (3,) vector, "
                             f"got shape {v_inf.shape}")
        if not (np.isfinite(density) and density > 0.0):
            raise ValueError(f"density must be positive and finite, got {density}")
        if int(wake_rows) != wake_rows or wake_rows < 1:
            raise ValueError(f"wake_rows must be a positive integer, got {wake_rows}")
        if gamma_rate_order not in (1, 2):
            raise ValueError(f"gamma_rate_order must be 1 or 2, got {gamma_rate_order}")
        speed = float(np.linalg.norm(v_inf))
        if dt is None:
            edges = np.concatenate([np.linalg.norm(np.diff(g, axis=0), axis=-1).ravel()
                                    for g in lattice.surfaces])
            dt = float(edges.mean()) / speed
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be positive and finite, got {dt}")
        self.device = _device.check_device(device)
        self.lattice = lattice
        self.free_stream = v_inf
        self.density = float(density)
        self.wake_rows = int(wake_rows)
        self.dt = float(dt)
        self.gamma_rate_order = int(gamma_rate_order)
        self.wake_displacements = bool(wake_displacements)
        lat, dev = lattice, self.device
        self.n_panels = lat.n_panels
        self.n_vertices = int(lat.vertex_offsets[-1])
        self._wake_shapes = tuple((self.wake_rows, n) for _, n in lat.shapes)
        self.n_wake_panels = int(sum(l * n for l, n in self._wake_shapes))
        self.n_states = self.n_panels * (1 + self.gamma_rate_order) + self.n_wake_panels

        # ---- reference: steady circulation with the finite frozen wake, its loads
        from .steady import steady_wake   # steady imports influence only
        wake_grids = steady_wake(lat, v_inf, self.wake_rows, speed * self.dt)
        a0 = normalwash_matrix(lat.collocation, lat.normals, lat.rings, lat.symmetry,
                               lat.core_radius, dev)
        # on a CPU ring by ring (the transpose of a C-ordered array): the propagator's Woodbury
        # pieces are then one matrix product a surface (StateOperator._factors)
        a_w = normalwash_matrix(lat.collocation, lat.normals, wake_grids, lat.symmetry,
                                lat.core_radius, dev, rings_major=not str(dev).startswith("cuda"))
        # solve_with_wake's system, with A_w K (K the Kutta matrix of steady.kutta_matrix)
        # summed column by column instead of multiplied densely
        w_off = np.cumsum([0] + [l * n for l, n in self._wake_shapes])
        steady = a0.copy()
        te_cols = []
        for k, ((m, n), (l, _)) in enumerate(zip(lat.shapes, self._wake_shapes)):
            cols = lat.panel_offsets[k] + (m - 1) * n + np.arange(n)
            steady[:, cols] += _row_sums(a_w[:, w_off[k]:w_off[k + 1]], l, n)
            te_cols.append(np.tile(cols, l))
        gamma0 = scipy.linalg.solve(steady, -lat.normals @ v_inf)
        del steady
        if not np.all(np.isfinite(gamma0)):
            raise np.linalg.LinAlgError("linear UVLM: singular steady influence matrix")
        wake_gamma0 = gamma0[np.concatenate(te_cols)]
        wake0 = Wake(tuple(wake_grids), tuple(wake_gamma0[w_off[k]:w_off[k + 1]].reshape(shape)
                                              for k, shape in enumerate(self._wake_shapes)))
        self.reference_gamma = gamma0
        self.reference_wake = wake0
        self.reference_wake_gamma = wake_gamma0
        sets = segment_sets(lat, gamma0, wake0, dev)
        self._mid = np.concatenate([_forces.segment_midpoints(r) for r in lat.rings])
        vel = _device.vec3(np.broadcast_to(v_inf, self._mid.shape), dev)
        _forces.add_velocity(vel, _device.vec3(self._mid, dev), sets, lat, dev)
        self._v_mid = vel.numpy()
        forces = _forces.bound_forces(lat, sets[0], None, vel, self.density, dev)
        self.reference_forces = np.concatenate([f.reshape(-1, 3) for f in forces])

        # ---- sparse geometry: segments, maps from vertices
        self._build_segments()
        self._seg_gamma = self._s_bound @ gamma0 + self._s_wake @ self.reference_wake_gamma
        # compact wake for the Jacobians: behind its first ring, a flat column of equal
        # rings is one ring of the remaining length (colinear chordwise segments
        # telescope, inner spanwise segments carry nothing); the first ring is kept as
        # it is, since it is what moves with the trailing edge
        self._compact_wake = Wake(
            tuple(np.stack([w[0], w[1], w[-1]]) if w.shape[0] > 2 else w for w in wake_grids),
            tuple(g[:2] for g in wake0.gamma))

        # ---- no-penetration: A0 dGamma + Aw dGamma_w + K_zeta dzeta + K_u (du - dzeta_dot)
        # P = -A0^{-1} A_w is applied through A0's factors, never formed (StateOperator)
        self._a0_lu = scipy.linalg.lu_factor(a0)
        self.normalwash_jacobian = self._normalwash_jacobian()
        te = [lat.panel_offsets[k] + (m - 1) * n + np.arange(n)
              for k, (m, n) in enumerate(lat.shapes)]
        self._trailing_edge = np.concatenate(te)
        self._operator = StateOperator(a_w, self._wake_shapes, self._trailing_edge,
                                       self.gamma_rate_order, bound_lu=self._a0_lu)

    # ------------------------------------------------------------------ geometry
    def _build_segments(self):
        """Segment tables in kernels.grid_segments order and the sparse maps on them."""
        lat = self.lattice
        ends_a, ends_b = [], []
        sb_r, sb_c, sb_v, sw_r, sw_c, sw_v = [], [], [], [], [], []
        ring_blocks, colloc_blocks, area_r, area_c, area_v = [], [], [], [], []
        s0, w0 = 0, 0
        for k, ((m, n), grid, rings) in enumerate(zip(lat.shapes, lat.surfaces, lat.rings)):
            v0, p0 = int(lat.vertex_offsets[k]), int(lat.panel_offsets[k])
            vid = v0 + np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1)
            pid = p0 + np.arange(m * n).reshape(m, n)
            on_plane = _device.root_on_plane(grid, lat.symmetry)
            # spanwise (i, j): behind - ahead
            for i in range(m + 1):
                s = s0 + i * n + np.arange(n)
                ends_a.append(vid[i, :-1])
                ends_b.append(vid[i, 1:])
                if i < m:
                    sb_r.append(s), sb_c.append(pid[i]), sb_v.append(np.ones(n))
                else:
                    sw_r.append(s), sw_c.append(w0 + np.arange(n)), sw_v.append(np.ones(n))
                if i > 0:
                    sb_r.append(s), sb_c.append(pid[i - 1]), sb_v.append(-np.ones(n))
            # chordwise (i, j): left - right
            c0 = s0 + (m + 1) * n
            for i in range(m):
                s = c0 + i * (n + 1) + np.arange(n + 1)
                ends_a.append(vid[i])
                ends_b.append(vid[i + 1])
                j = np.arange(n + 1)
                keep = np.ones(n + 1, bool)
                if on_plane:
                    keep[0] = False
                left = keep & (j > 0)
                right = keep & (j < n)
                sb_r.append(s[left]), sb_c.append(pid[i, j[left] - 1]), sb_v.append(np.ones(left.sum()))
                sb_r.append(s[right]), sb_c.append(pid[i, j[right]]), sb_v.append(-np.ones(right.sum()))
            ring_blocks.append(ring_vertex_map(m, n))
            colloc_blocks.append(collocation_vertex_map(m, n))
            # ring vector areas (half the diagonals' cross product), a quarter to each corner
            area = 0.5 * np.cross(rings[1:, 1:] - rings[:-1, :-1], rings[:-1, 1:] - rings[1:, :-1])
            for di in (0, 1):
                for dj in (0, 1):
                    corner = vid[di:di + m, dj:dj + n].ravel()
                    for c in range(3):
                        area_r.append(3 * corner + c)
                        area_c.append(pid.ravel())
                        area_v.append(0.25 * area[..., c].ravel())
            s0 += _device.n_grid_segments(m, n)
            w0 += self.wake_rows * n
        n_seg, n_v, kb, kw = s0, self.n_vertices, self.n_panels, self.n_wake_panels
        self.n_segments = n_seg
        cat = np.concatenate
        self._s_bound = sp.csr_matrix((cat(sb_v), (cat(sb_r), cat(sb_c))), shape=(n_seg, kb))
        self._s_wake = sp.csr_matrix((cat(sw_v), (cat(sw_r), cat(sw_c))), shape=(n_seg, kw))
        a, b = cat(ends_a), cat(ends_b)
        self._seg_ends = (a, b)
        rows = np.arange(n_seg)
        half = sp.csr_matrix((np.full(2 * n_seg, 0.5), (cat([rows, rows]), cat([a, b]))),
                             shape=(n_seg, n_v))
        diff = sp.csr_matrix((cat([-np.ones(n_seg), np.ones(n_seg)]), (cat([rows, rows]),
                                                                       cat([a, b]))),
                             shape=(n_seg, n_v))
        ring = sp.block_diag(ring_blocks, format="csr")
        self._ring_map3 = _expand_xyz(ring)                    # vertices -> ring vertices
        self._lump3 = _expand_xyz(half.T.tocsr())              # segment forces -> vertices
        self._mid3 = _expand_xyz(half @ ring)                  # vertices -> segment midpoints
        self._dl3 = _expand_xyz(diff @ ring)                   # vertices -> segment vectors
        colloc = sp.block_diag(colloc_blocks, format="csr")
        nrm = self.lattice.normals
        # n_p . (velocity interpolated to the collocation point)
        k_u = [sp.diags(nrm[:, c]) @ colloc for c in range(3)]
        k_u = sp.hstack(k_u).tocsr()                           # columns (c, vertex)
        perm = np.arange(3 * n_v).reshape(3, n_v).T.ravel()    # -> (vertex, c)
        self._k_u = k_u[:, perm]
        self._ring_area3 = sp.csr_matrix((self.density * cat(area_v), (cat(area_r), cat(area_c))),
                                         shape=(3 * n_v, kb))
        # the wake's first row is the trailing-edge ring line: the last block row of each ring map
        self._te_map = sp.block_diag([r[m * (n + 1):] for r, (m, n) in
                                      zip(ring_blocks, lat.shapes)], format="csr")
        self._te_map3 = _expand_xyz(self._te_map)
        seg_vec = self._dl3 @ self.lattice_vector()
        self._seg_vec = seg_vec.reshape(-1, 3)

    def lattice_vector(self) -> np.ndarray:
        """Reference vertex positions flat (3 n_v,), m, G frame, in the input order."""
        return np.concatenate([g.reshape(-1) for g in self.lattice.surfaces])

    def _velocity_jacobians(self, points: np.ndarray, wake_input=None):
        """Batches ``(rows, J, G, v, Jw)`` of the induced velocity's Jacobians at points.

        ``J`` (3, 3 n_v, b): dv/dzeta through the sources (bound rings and the wake's
        first row on the trailing-edge ring line), ``J[c, :, p]`` the gradient of component c
        at point p (the points last: the layout of the CPU kernel's output, and of the sparse
        products that map it); ``G`` (b, 3, 3): dv/dx at the point (``G[p, c]`` the gradient
        of component c); ``v`` (b, 3) the induced velocity.  Reference circulation, frozen.
        With ``wake_input`` (3 n_te, p), the map from p reduced inputs to the trailing-edge
        ring-line displacements (surface, j, xyz), ``Jw`` (b, 3, L + 1, p) is dv/d(wake vertex
        row r) times that map, rows r >= 1 (row 0 is in ``J``); otherwise None.

        On a CPU the lane kernel (:func:`aerowarp._linear_kernels.lane_velocity_jacobian`,
        LANES points a thread); on a GPU a thread a point and a spanwise column.
        """
        lat, dev = self.lattice, self.device
        core2 = wp.float64(lat.core_radius ** 2)
        offsets = lat.panel_offsets
        wake = self.reference_wake if wake_input is not None else self._compact_wake
        grids = list(lat.rings) + list(wake.vertices)
        gammas = [self.reference_gamma[offsets[k]:offsets[k + 1]].reshape(m, n)
                  for k, (m, n) in enumerate(lat.shapes)] + list(wake.gamma)
        n_bound = len(lat.surfaces)
        sources, start = [], 0
        for r, g in zip(grids[:n_bound], gammas[:n_bound]):
            sources.append(_closed_ring_segments(r, g, dev) + (start,))
            start += r.shape[0] * r.shape[1]
        wake_sources = [_closed_ring_segments(r, g, dev)
                        for r, g in zip(grids[n_bound:], gammas[n_bound:])]
        # the three components' maps as one block-diagonal product: the kernel's (3, columns,
        # points) output is one (3 columns, points) operand, the result a (3, 3 n_v, points) view
        ring_map3_t = sp.block_diag([self._ring_map3.T] * 3, format="csr")
        te_off = np.cumsum([0] + [n + 1 for _, n in lat.shapes])
        # the wake's first row is the trailing-edge ring line (self._te_map)
        te_maps = [sp.block_diag([self._te_map3[3 * te_off[k]:3 * te_off[k + 1]].T] * 3, format="csr")
                   for k in range(n_bound)]
        n3 = 3 * self.n_vertices
        on_gpu = _column_threads(dev)
        batch = _POINT_BATCH * (4 if on_gpu else 1)     # threads are (point, column) on a GPU
        if wake_input is not None and not on_gpu:
            batch = _POINT_BATCH // 4                   # (3, 3 n_wake_vertices, batch) on the host
        inputs = [None if wake_input is None else wake_input[3 * te_off[k]:3 * te_off[k + 1]]
                  for k in range(n_bound)]
        if on_gpu:
            row_eye = [_device.scalars(np.eye(3 * (n + 1)), dev) for _, n in lat.shapes]
            on_device = [None if w is None else _device.scalars(w, dev) for w in inputs]
        held = {}       # the outputs' buffers, zeroed for each batch of their size (fresh memory
                        # for each costs its page faults)

        def zeros(group, columns: int, key):
            out = held.get((key, group.padded))
            if out is None:
                out = held[key, group.padded] = group.zeros(columns)
            else:
                out.zero_()
            return out

        for lo in range(0, points.shape[0], batch):
            hi = min(lo + batch, points.shape[0])
            group = (_ColumnBatch(points[lo:hi], dev, row_eye, on_device) if on_gpu
                     else _LaneBatch(points[lo:hi], dev, inputs))
            d_bound = zeros(group, 3 * start, "bound")
            for rings, seg_gamma, v_start in sources:
                group.launch(rings, seg_gamma, v_start, int(lat.symmetry), core2, d_bound)
            # dv/d(ring vertices) -> dv/d(lattice vertices), per component, the points last
            jac = (ring_map3_t @ group.host(d_bound).reshape(-1, group.padded)).reshape(3, n3, -1)
            jac_w = None
            if wake_input is not None:
                jac_w = np.zeros((hi - lo, 3, self.wake_rows + 1, wake_input.shape[1]))
            for k, ((rings, seg_gamma), (_, n)) in enumerate(zip(wake_sources, lat.shapes)):
                n_rows = rings.shape[0]
                d_wake = zeros(group, 3 * n_rows * (n + 1), k)
                group.launch(rings, seg_gamma, 0, int(lat.symmetry), core2, d_wake)
                first, rest = group.wake_rows(d_wake, n_rows, n, k)
                jac += (te_maps[k] @ first.reshape(-1, group.padded)).reshape(3, n3, -1)
                if jac_w is not None:
                    jac_w[:, :, 1:] += rest
            grad, vel = group.target()
            yield slice(lo, hi), jac[:, :, :hi - lo], grad, vel, jac_w

    def _normalwash_jacobian(self) -> np.ndarray:
        """d[n . (V_inf + v)] / d zeta at the collocation points, frozen circulation."""
        lat = self.lattice
        out = np.zeros((self.n_panels, 3 * self.n_vertices))
        nrm = lat.normals
        vel = np.zeros((self.n_panels, 3))
        d_target = np.zeros((self.n_panels, 3))
        for rows, jac, grad, v, _ in self._velocity_jacobians(lat.collocation):
            out[rows] = (jac[0] * nrm[rows, 0] + jac[1] * nrm[rows, 1] + jac[2] * nrm[rows, 2]).T
            d_target[rows] = np.einsum("pc,pcx->px", nrm[rows], grad)
            vel[rows] = v
        vel += self.free_stream
        p_off, v_off = lat.panel_offsets, lat.vertex_offsets
        for k, grid in enumerate(lat.surfaces):
            r = slice(p_off[k], p_off[k + 1])
            c = slice(3 * v_off[k], 3 * v_off[k + 1])
            out[r, c] += _target_terms(grid, d_target[r], vel[r], nrm[r])
        return out

    # ------------------------------------------------------------------ projection
    def _input_maps(self, input_maps):
        n3 = 3 * self.n_vertices
        if input_maps is None:
            eye = sp.identity(n3, format="csr")
            return (eye, eye, eye)
        if isinstance(input_maps, dict):
            unknown = set(input_maps) - set(_INPUT_NAMES)
            if unknown:
                raise ValueError(f"input_maps: unknown keys {sorted(unknown)}, "
                                 f"expected some of {_INPUT_NAMES}")
            input_maps = tuple(input_maps.get(k) for k in _INPUT_NAMES)
        input_maps = tuple(input_maps)
        if len(input_maps) != 3:
            raise ValueError(f"input_maps: expected 3 blocks {_INPUT_NAMES}, got {len(input_maps)}")
        return tuple(_as_map(m, n3, f"input_maps[{name!r}]")
                     for m, name in zip(input_maps, _INPUT_NAMES))

    def project(self, input_maps=None, output_map=None) -> LinearSystem:
        """The discrete-time system with projected inputs and outputs, in standard form.

        Parameters
        ----------
        input_maps : dict or tuple of three matrices (3 n_v, p_i), optional
            Maps from the p_i reduced inputs of each block to the vertex displacements
            ``"dzeta"`` (m), vertex velocities ``"dzeta_dot"`` (m/s) and external velocity
            at the vertices ``"du_ext"`` (m/s), G frame, dense or scipy sparse; a block
            that is None (or missing from the dict) is unused.  None: identities (tests).
        output_map : matrix (q, 3 n_v), optional
            Map from the vertex forces (N, G frame) to the q outputs; identity if None.

        Returns
        -------
        LinearSystem
            ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``, u the inputs of the
            blocks stacked in the order dzeta, dzeta_dot, du_ext.
        """
        maps = self._input_maps(input_maps)
        n3 = 3 * self.n_vertices
        out_map = sp.identity(n3, format="csr") if output_map is None else output_map
        if sp.issparse(out_map):
            out_map = sp.csr_matrix(out_map, dtype=np.float64)
        else:
            out_map = np.asarray(out_map, dtype=np.float64)
            if out_map.ndim == 1:
                out_map = out_map[None, :]
        if out_map.ndim != 2 or out_map.shape[1] != n3:
            raise ValueError(f"output_map: expected shape (q, {n3}), got {out_map.shape}")
        q = out_map.shape[0]
        kb, rho = self.n_panels, self.density
        # W[a, s] = the output weight of segment s's force (half of each end's row)
        w = _dense(self._lump3.T @ out_map.T).T.reshape(q, self.n_segments, 3)
        l0, v0, g0 = self._seg_vec, self._v_mid, self._seg_gamma
        c_seg = rho * np.einsum("qsx,sx->qs", w, np.cross(v0, l0))     # dGamma_s (V x l)
        t = rho * g0[None, :, None] * np.cross(l0[None], w)           # Gamma_s (dV x l)
        c_gamma = _dense(self._s_bound.T @ c_seg.T).T
        c_wake = _dense(self._s_wake.T @ c_seg.T).T
        # induced velocity of unit bound and wake rings at the segment midpoints
        grids = list(self.lattice.rings) + list(self.reference_wake.vertices)
        batch = _POINT_BATCH if _column_threads(self.device) else _VELOCITY_BATCH
        for rows, vm in velocity_component_batches(self._mid, grids, batch, self.lattice.symmetry,
                                                   self.lattice.core_radius, self.device):
            # the three components in one product: (q, 3 points) by (3 points, rings)
            tv = (np.ascontiguousarray(t[:, rows].transpose(0, 2, 1)).reshape(q, -1)
                  @ vm.reshape(-1, vm.shape[-1]))
            c_gamma += tv[:, :kb]
            c_wake += tv[:, kb:]
        # geometry: the induced velocity's sources and targets, the segment vectors
        d_zeta = np.zeros((q, n3))
        t_target = np.empty_like(t)
        te_input = None
        if self.wake_displacements and maps[0] is not None:
            te_input = _dense(self._te_map3 @ maps[0])
            c_delay = np.zeros((q, self.wake_rows + 1, te_input.shape[1]))
        for rows, jac, grad, _, jac_w in self._velocity_jacobians(self._mid, te_input):
            for c in range(3):
                d_zeta += t[:, rows, c] @ jac[c].T
            t_target[:, rows] = np.einsum("qsx,sxy->qsy", t[:, rows], grad)
            if jac_w is not None:
                c_delay += (t[:, rows].reshape(q, -1)
                            @ jac_w.reshape(-1, c_delay[0].size)).reshape(c_delay.shape)
        d_zeta += _dense(self._mid3.T @ t_target.reshape(q, -1).T).T
        d_zeta += _dense(self._dl3.T @ (rho * g0[None, :, None]
                                        * np.cross(w, v0[None])).reshape(q, -1).T).T
        d_velocity = _dense(self._mid3.T @ t.reshape(q, -1).T).T     # V += du - dzeta_dot
        c_rate = _dense(self._ring_area3.T @ out_map.T).T
        dt = self.dt
        if self.gamma_rate_order == 1:
            rate = [1.0 / dt, -1.0 / dt]
        else:
            rate = [1.5 / dt, -2.0 / dt, 0.5 / dt]
        c_blocks = [c_gamma + rate[0] * c_rate, c_wake] + [r * c_rate for r in rate[1:]]
        delay = None
        if te_input is not None:
            k_delay = np.zeros((kb, self.wake_rows + 1, te_input.shape[1]))
            nrm = self.lattice.normals
            for rows, _, _, _, jac_w in self._velocity_jacobians(self.lattice.collocation,
                                                                 te_input):
                k_delay[rows] = np.einsum("pc,pcrk->prk", nrm[rows], jac_w, optimize=True)
            delay = -scipy.linalg.lu_solve(self._a0_lu, k_delay.reshape(kb, -1)).reshape(
                k_delay.shape)
            c_blocks.append(c_delay.reshape(q, -1))
        c_mat = np.concatenate(c_blocks, axis=1)
        # inputs: no-penetration right-hand sides and the direct force terms
        rhs, d_cols = [], []
        for m_in, sign, name in zip(maps, (1.0, -1.0, 1.0), _INPUT_NAMES):
            if m_in is None:
                continue
            if name == "dzeta":
                rhs.append(np.asarray(self.normalwash_jacobian @ m_in))
                d_cols.append(np.asarray(d_zeta @ m_in))
            else:
                rhs.append(sign * _dense(self._k_u @ m_in))
                d_cols.append(sign * np.asarray(d_velocity @ m_in))
        if rhs:
            rhs = np.concatenate([np.asarray(r).reshape(kb, -1) for r in rhs], axis=1)
            d_nat = np.concatenate([np.asarray(d).reshape(q, -1) for d in d_cols], axis=1)
        else:
            rhs, d_nat = np.zeros((kb, 0)), np.zeros((q, 0))
        b_gamma = -scipy.linalg.lu_solve(self._a0_lu, rhs)
        operator = self._operator
        if delay is not None:
            operator = StateOperator(operator.propagator, self._wake_shapes, self._trailing_edge,
                                     self.gamma_rate_order, delay, operator.bound_lu)
        b_nat = np.zeros((operator.n_states, b_gamma.shape[1]))
        b_nat[:kb] = b_gamma
        if delay is not None:       # eta_0 = the displacement input of this step
            p_z = te_input.shape[1]
            b_nat[self.n_states:self.n_states + p_z, :p_z] = np.eye(p_z)
        return LinearSystem(operator, b_nat, c_mat, d_nat, self.dt)
