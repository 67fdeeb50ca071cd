"""The wake as the wing sees it: exact near the trailing edge, agglomerated further away.

The induced velocity at the wing's own points (collocation points and bound-segment midpoints)
is most of the cost of an unsteady step with a long wake: every wake segment is summed at every
point, though beyond a few chords the wake acts on the wing through little more than the
dipole moment of its rings.  :class:`FarWake` keeps the first rows of each wake grid exact and
replaces the rows behind them, level after level, by coarser grids on a subset of the wake
vertices: a level merges blocks of ``row_stride x col_stride`` rings (powers of two, the
columns capped at the span; each level doubles the shorter side of the last one's block) into one ring on the block's corner vertices, with the
area-weighted mean circulation of the rings it replaces (kernels.coarsen_wake), so that a flat
block keeps its dipole moment.  A level starts where the block's diagonal is at most ``ratio``
times the distance of its first row from the trailing edge, which bounds the error of a block
by about ``ratio**2`` of its own contribution (the quadrupole the merge leaves out).  The rings
of each level are closed loops, so the coarse wake is divergence free.

The wake itself is not changed: its convection (free or prescribed) and its circulation stay at
full resolution; only the wing's view of it is coarse.  The levels are set by the distance from
the trailing edge, which suits targets on the wing only: the wake-on-wake induction of a free
wake, whose targets lie in the wake itself, stays exact (it would need target-dependent levels,
a treecode).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from . import _device, kernels
from ._forces import SegmentSet


def check_far_wake(ratio) -> None:
    """Validate a ``far_wake`` setting (:class:`aerowarp.UnsteadyFlow`), public as
    ``aerowarp.check_far_wake`` for settings objects that pass it on.

    Parameters
    ----------
    ratio : float or None
        None (every wake ring summed) or the largest block diagonal over the block's distance
        from the trailing edge, in (0, 1] (see :func:`far_wake_levels`).

    Raises
    ------
    ValueError
        If ``ratio`` is neither None nor in (0, 1].
    """
    if ratio is not None and not (np.isfinite(ratio) and 0.0 < ratio <= 1.0):
        raise ValueError(f"far_wake must be in (0, 1] or None, got {ratio}")


@dataclass(frozen=True)
class Level:
    """Wake rows ``start`` to ``stop - 1`` merged in blocks of ``row_stride x col_stride`` rings."""

    start: int
    stop: int
    row_stride: int
    col_stride: int


def far_wake_levels(n_rows: int, n_cols: int, row_length: float, col_width: float,
                    ratio: float) -> list:
    """The levels of one wake grid: the first exact (strides 1), then blocks that grow by
    doubling their shorter side (rows or columns, the columns capped at ``n_cols``).

    Parameters
    ----------
    n_rows, n_cols : rings of the wake grid (rows downstream, columns spanwise).
    row_length : length of a wake row (m), ``|free stream| dt``.
    col_width : mean spanwise width of a wake column (m).
    ratio : largest block diagonal over the distance of the block's first row from the
        trailing edge, in (0, 1].

    Returns
    -------
    list of Level covering rows 0 to ``n_rows - 1`` in order.
    """
    if not 0.0 < ratio <= 1.0:
        raise ValueError(f"far-wake ratio must be in (0, 1], got {ratio}")
    levels = []
    start, row_stride, col_stride = 0, 1, 1
    while True:
        if row_stride * row_length <= col_stride * col_width or col_stride == n_cols:
            next_rows, next_cols = 2 * row_stride, col_stride
        else:
            next_rows, next_cols = row_stride, min(2 * col_stride, n_cols)
        diagonal = float(np.hypot(next_rows * row_length, next_cols * col_width))
        first = int(np.ceil(diagonal / (ratio * row_length) - 1e-9))
        stop = start + -(-max(first - start, 0) // row_stride) * row_stride
        if stop >= n_rows or next_rows > n_rows:
            break
        if stop > start:
            levels.append(Level(start, stop, row_stride, col_stride))
            start = stop
        row_stride, col_stride = next_rows, next_cols
    levels.append(Level(start, n_rows, row_stride, col_stride))
    return levels


def _breaks(start: int, stop: int, stride: int) -> np.ndarray:
    """Indices start, start + stride, ... and stop (the last block may be shorter)."""
    return np.unique(np.r_[np.arange(start, stop, stride), stop]).astype(np.int32)


class FarWake:
    """The wing's view of the wakes of a lattice: per surface its exact near rows and coarse levels.

    Parameters
    ----------
    wake_shapes : (rings downstream, rings spanwise) of each wake grid.
    row_length : length of a wake row (m).
    col_widths : mean spanwise width of a wake column (m), per surface.
    ratio : see :func:`far_wake_levels`.
    device : Warp device.

    Attributes
    ----------
    levels : per surface, the list of Level.
    segments : the _forces.SegmentSet :meth:`fill` writes (near grids and coarse grids).
    n_rings : rings of the coarse view in all (against ``sum(m n)`` exact).
    """

    def __init__(self, wake_shapes, row_length: float, col_widths, ratio: float, device: str):
        self.levels = [far_wake_levels(m, n, row_length, w, ratio)
                       for (m, n), w in zip(wake_shapes, col_widths)]
        self._grids = []      # per surface: [(rows, cols, vertices, gamma, zeros)] of the coarse levels
        shapes = []
        for (m, n), levels in zip(wake_shapes, self.levels):
            near = levels[0]
            shapes.append((near.stop, n))
            coarse = []
            for level in levels[1:]:
                rows = _breaks(level.start, level.stop, level.row_stride)
                cols = _breaks(0, n, level.col_stride)
                coarse.append((wp.array(rows, dtype=int, device=device),
                               wp.array(cols, dtype=int, device=device),
                               wp.zeros((len(rows), len(cols)), dtype=wp.vec3d, device=device),
                               wp.zeros((len(rows) - 1, len(cols) - 1), dtype=wp.float64,
                                        device=device),
                               wp.zeros(len(cols) - 1, dtype=wp.float64, device=device)))
                shapes.append((len(rows) - 1, len(cols) - 1))
            self._grids.append(coarse)
        self.segments = SegmentSet.allocate(shapes, device)
        self.n_rings = int(sum(m * n for m, n in shapes))
        self.device = device

    def fill(self, wakes, wake_gammas, upstream, zeros, on_plane, coarse: bool = True) -> None:
        """Fill :attr:`segments` from the wake grids (Warp arrays (K + 1, n + 1) vertices and (K, n)
        circulations); ``upstream`` and ``zeros`` (n,) per surface stand in for the rings ahead of
        the first row and behind the near rows (as ``_forces.fill_segments``).  Without
        ``coarse`` only the near rows are refilled: the coarse levels are those of the last fill
        (right while the wake behind the near rows has not changed: within a step)."""
        dev = self.device
        seg = self.segments
        grids = []
        g = 0
        for k, (wake, gamma, levels) in enumerate(zip(wakes, wake_gammas, self.levels)):
            stop = levels[0].stop
            near, near_gamma = wake[:stop + 1], gamma[:stop]
            _device.grid_segments_into(seg.a, seg.b, seg.gamma, near, near_gamma, upstream[k],
                                       zeros[k], on_plane[k], int(seg.offsets[g]), dev)
            grids.append(near)
            g += 1
            for rows, cols, grid, grid_gamma, grid_zeros in self._grids[k]:
                if coarse:
                    wp.launch(kernels.coarsen_wake, dim=grid.shape, inputs=[wake, gamma, rows, cols],
                              outputs=[grid, grid_gamma], device=dev)
                    _device.grid_segments_into(seg.a, seg.b, seg.gamma, grid, grid_gamma,
                                               grid_zeros, grid_zeros, on_plane[k],
                                               int(seg.offsets[g]), dev)
                grids.append(grid)
                g += 1
        seg.grids = grids
