"""Derivatives of the normal-wash with respect to vertex positions, for the linear UVLM.

The linearised UVLM about a reference (Maraniello & Palacios 2019) needs, besides the
AIC blocks of :mod:`aerowarp.influence`, the change of the normal-wash
``w = A_bb(zeta) Gamma + A_wb(zeta, zeta_w) Gamma_w`` at the collocation points when the
lattice vertices ``zeta`` move at frozen circulation.  ``zeta`` enters three ways: the
ring vertices (sources), the collocation points and the normals (targets), and the
wake's first row, which sits on the trailing-edge ring line.  The source and target
terms come from an analytic gradient of the segment kernel (kernels.normalwash_gradient);
the geometric maps are chained here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import warp as wp

from . import _device, _forces, kernels
from .influence import Wake
from .lattice import Lattice, collocation_vertex_map, ring_vertex_map

__all__ = ["NormalwashDerivatives", "normalwash_derivatives"]


@dataclass(frozen=True)
class NormalwashDerivatives:
    """Jacobians of the collocation normal-wash at frozen circulation.

    Attributes
    ----------
    normalwash : ndarray, shape (n_panels,)
        ``w = A_bb Gamma + A_wb Gamma_w`` (m/s), the induced normal velocity.
    d_vertices : ndarray, shape (n_panels, 3 n_vertices)
        dw / d zeta (1/s): lattice vertices in flat order (surface, i, j) with x, y, z
        innermost; the wake's first row moves with the trailing edge, the rest is frozen.
    d_wake : ndarray, shape (n_panels, 3 n_wake_vertices) or None
        dw / d zeta_w with every wake vertex (surface, k, j, xyz) independent.
    """

    normalwash: np.ndarray
    d_vertices: np.ndarray
    d_wake: np.ndarray | None


def _expand_xyz(matrix: sp.spmatrix) -> sp.csr_matrix:
    """Apply a vertex map to each of x, y, z: kron(matrix, I3)."""
    return sp.kron(matrix, sp.identity(3), format="csr")


def _target_terms(grid: np.ndarray, d_target: np.ndarray, velocity: np.ndarray,
                  normals: np.ndarray) -> np.ndarray:
    """dw/d(vertices) of one surface through its collocation points and normals.

    Parameters
    ----------
    grid : (M + 1, N + 1, 3) vertices; d_target, velocity, normals : (M N, 3).
    """
    m, n = grid.shape[0] - 1, grid.shape[1] - 1
    out = np.zeros((m * n, (m + 1) * (n + 1), 3))
    # through the collocation point, the vertices' bilinear weights (lattice.collocation_vertex_map)
    colloc = collocation_vertex_map(m, n).tocoo()
    out[colloc.row, colloc.col] += colloc.data[:, None] * d_target[colloc.row]
    out = out.reshape(m * n, m + 1, n + 1, 3)
    p = np.arange(m * n).reshape(m, n)
    # normal = N / |N|, N = d1 x d2: dw = v . dn = q . dN with q = (I - n n^T) v / |N|
    d1 = grid[1:, 1:] - grid[:-1, :-1]
    d2 = grid[:-1, 1:] - grid[1:, :-1]
    big_n = np.linalg.norm(np.cross(d1, d2), axis=-1)[..., None]
    nrm = normals.reshape(m, n, 3)
    v = velocity.reshape(m, n, 3)
    q = (v - nrm * np.sum(nrm * v, axis=-1, keepdims=True)) / big_n
    g_d1 = np.cross(d2, q)     # q . (dd1 x d2) = dd1 . (d2 x q)
    g_d2 = np.cross(q, d1)     # q . (d1 x dd2) = dd2 . (q x d1)
    i, j = np.arange(m)[:, None], np.arange(n)[None, :]
    out[p, i + 1, j + 1] += g_d1
    out[p, i, j] -= g_d1
    out[p, i, j + 1] += g_d2
    out[p, i + 1, j] -= g_d2
    return out.reshape(m * n, -1)


def _closed_ring_segments(rings: np.ndarray, gamma: np.ndarray, device: str) -> tuple:
    """Ring grid (m + 1, n + 1, 3) and net segment circulations of its closed rings
    (kernels.grid_segments order, nothing up- or downstream), on the device."""
    m, n = rings.shape[0] - 1, rings.shape[1] - 1
    seg = _forces.SegmentSet.allocate([(m, n)], device)
    zeros = wp.zeros(n, dtype=wp.float64, device=device)
    rings_dev = _device.vec3(rings, device)
    _device.grid_segments_into(seg.a, seg.b, seg.gamma, rings_dev, _device.scalars(gamma, device),
                               zeros, zeros, False, 0, device)
    return rings_dev, seg.gamma


def normalwash_derivatives(lattice: Lattice, gamma, wake: Wake | None = None,
                           device: str = "cpu") -> NormalwashDerivatives:
    """Jacobian of the collocation normal-wash with respect to the vertex positions.

    Parameters
    ----------
    lattice : Lattice
        Reference geometry.
    gamma : ndarray, shape (n_panels,)
        Bound circulation (m^2/s), frozen.
    wake : Wake, optional
        Wake (frozen circulation); its first row must lie on the trailing-edge ring lines.
    device : str
        Warp device.

    Returns
    -------
    NormalwashDerivatives
    """
    gamma = np.asarray(gamma, dtype=np.float64)
    if gamma.shape != (lattice.n_panels,):
        raise ValueError(f"gamma: expected shape ({lattice.n_panels},), got {gamma.shape}")
    device = _device.check_device(device)
    n_p = lattice.n_panels
    vertex_offsets = lattice.vertex_offsets
    n_v = int(vertex_offsets[-1])
    pts = _device.vec3(lattice.collocation, device)
    nrm = _device.vec3(lattice.normals, device)
    d_target = wp.zeros(n_p, dtype=wp.vec3d, device=device)
    velocity = wp.zeros(n_p, dtype=wp.vec3d, device=device)
    core2 = wp.float64(lattice.core_radius ** 2)
    sym = int(lattice.symmetry)

    def source_gradient(grids, gammas):
        """d w / d(ring vertices) of closed unit rings weighted by their circulation."""
        counts = [g.shape[0] * g.shape[1] for g in grids]
        d_src = wp.zeros((n_p, 3 * int(sum(counts))), dtype=wp.float64, device=device)
        start = 0
        for r, g in zip(grids, gammas):
            rings, seg_gamma = _closed_ring_segments(r, g, device)
            _device.launch_split(kernels.normalwash_gradient, n_p,
                                 [pts, nrm, rings, seg_gamma, sym, core2, start],
                                 [d_src, d_target, velocity], {0, 1, 7, 8, 9}, device)
            start += r.shape[0] * r.shape[1]
        return d_src.numpy()

    offsets = lattice.panel_offsets
    gammas = [gamma[offsets[k]:offsets[k + 1]].reshape(m, n)
              for k, (m, n) in enumerate(lattice.shapes)]
    d_rings = source_gradient(lattice.rings, gammas)
    ring_maps = [ring_vertex_map(m, n) for m, n in lattice.shapes]
    ring_map = sp.block_diag([_expand_xyz(r) for r in ring_maps], format="csr")
    d_vertices = np.asarray((ring_map.T @ d_rings.T).T)
    d_wake = None
    if wake is not None:
        if len(wake.vertices) != len(lattice.surfaces):
            raise ValueError(f"wake: expected {len(lattice.surfaces)} grids, "
                             f"got {len(wake.vertices)}")
        d_wake = source_gradient(wake.vertices, wake.gamma)
        # the wake's first row is the trailing-edge ring line, the last block row of the ring map
        w_start = 0
        for k, ((m, n), w) in enumerate(zip(lattice.shapes, wake.vertices)):
            te = np.asarray(lattice.rings[k][-1])
            if not np.allclose(w[0], te, rtol=0, atol=1e-12 * max(1.0, np.abs(te).max())):
                raise ValueError(f"wake {k}: first row must lie on the trailing-edge ring line")
            # the columns of the last two vertex rows, the only ones the trailing edge moves with
            cols = slice(3 * (vertex_offsets[k] + (m - 1) * (n + 1)),
                         3 * (vertex_offsets[k] + (m + 1) * (n + 1)))
            te_map = _expand_xyz(ring_maps[k][m * (n + 1):, (m - 1) * (n + 1):])
            d_first = d_wake[:, 3 * w_start:3 * (w_start + n + 1)]
            d_vertices[:, cols] += (te_map.T @ d_first.T).T
            w_start += w.shape[0] * w.shape[1]
    d_t = d_target.numpy()
    vel = velocity.numpy()
    for k, grid in enumerate(lattice.surfaces):
        rows = slice(offsets[k], offsets[k + 1])
        cols = slice(3 * vertex_offsets[k], 3 * vertex_offsets[k + 1])
        d_vertices[rows, cols] += _target_terms(grid, d_t[rows], vel[rows], lattice.normals[rows])
    normalwash = np.einsum("ij,ij->i", lattice.normals, vel)
    assert d_vertices.shape == (n_p, 3 * n_v)
    return NormalwashDerivatives(normalwash, d_vertices, d_wake)
