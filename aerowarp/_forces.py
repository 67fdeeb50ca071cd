"""Vortex segments of a lattice and its wake, and the forces on the bound segments.

The induced velocity and the Joukowski forces both work on the lattice's unique
segments with their net circulation.  Bound grids take the first wake row as the ring
behind their trailing edge, so the trailing-edge segment carries the shed circulation
(zero in a steady flow); wake grids take the same row as the ring ahead of their first
row, so that segment is counted once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from . import _device, kernels
from .lattice import Lattice


def segment_midpoints(rings: np.ndarray) -> np.ndarray:
    """Midpoints of a ring grid's segments in kernels.grid_segments order.

    Parameters
    ----------
    rings : ndarray, shape (m + 1, n + 1, 3)
        Ring vertices (m, G frame).

    Returns
    -------
    ndarray, shape ((m + 1) n + m (n + 1), 3)
        Spanwise segment midpoints (row-major), then chordwise ones.
    """
    span = 0.5 * (rings[:, :-1] + rings[:, 1:])
    chord = 0.5 * (rings[:-1] + rings[1:])
    return np.concatenate([span.reshape(-1, 3), chord.reshape(-1, 3)])


@dataclass
class SegmentSet:
    """Device arrays of unique segments: end points (m, G frame) and net circulation (m^2/s)."""

    a: wp.array
    b: wp.array
    gamma: wp.array
    offsets: np.ndarray  # start of each grid's segments
    grids: list = field(default_factory=list)  # the ring-vertex grids they were filled from

    @classmethod
    def allocate(cls, shapes, device: str) -> "SegmentSet":
        counts = [_device.n_grid_segments(m, n) for m, n in shapes]
        total = int(sum(counts))
        return cls(wp.zeros(total, dtype=wp.vec3d, device=device),
                   wp.zeros(total, dtype=wp.vec3d, device=device),
                   wp.zeros(total, dtype=wp.float64, device=device),
                   np.cumsum([0] + counts))


def fill_segments(segments: SegmentSet, rings, gammas, upstream, downstream, on_plane,
                  device: str):
    """Fill ``segments`` from ring grids, circulations and the rows beyond each grid."""
    for k, (r, g, up, down) in enumerate(zip(rings, gammas, upstream, downstream)):
        _device.grid_segments_into(segments.a, segments.b, segments.gamma, r, g, up, down,
                                   on_plane[k], int(segments.offsets[k]), device)
    segments.grids = list(rings)


def add_velocity(out: wp.array, points: wp.array, segment_sets, lattice: Lattice, device: str):
    """``out += velocity induced at points by every segment set`` (image vortices included).

    A GPU walks the structured sets' grids (kernels.grid_velocity_kernel); a CPU takes every
    set's segment list in one call of the lane kernel."""
    if not str(device).startswith("cuda"):
        _device.add_induced_velocity(out, points, [(s.a, s.b, s.gamma) for s in segment_sets],
                                     lattice.symmetry, lattice.core_radius, device)
        return
    for s in segment_sets:
        if len(s.grids) == len(s.offsets) - 1:     # structured: walk the grids
            for k, rings in enumerate(s.grids):
                _device.add_grid_velocity(out, points, rings,
                                          s.gamma[int(s.offsets[k]):int(s.offsets[k + 1])],
                                          lattice.symmetry, lattice.core_radius, device)
        else:
            _device.add_induced_velocity(out, points, [(s.a, s.b, s.gamma)], lattice.symmetry,
                                         lattice.core_radius, device)


def bound_forces(lattice: Lattice, bound: SegmentSet, rings_dev, velocity_mid: wp.array,
                 density: float, device: str, dgamma_dt=None) -> tuple:
    """Joukowski forces of the bound segments lumped to the ring vertices, plus the
    unsteady term rho dGamma/dt (ring vector area) when ``dgamma_dt`` is given.

    Returns
    -------
    tuple of ndarray, each (M + 1, N + 1, 3)
        Force (N, G frame) at each ring vertex of each surface.
    """
    seg_force = wp.zeros(bound.a.shape[0], dtype=wp.vec3d, device=device)
    wp.launch(kernels.joukowski_forces, dim=bound.a.shape[0],
              inputs=[bound.a, bound.b, bound.gamma, velocity_mid, wp.float64(density)],
              outputs=[seg_force], device=device)
    out = []
    for k, (m, n) in enumerate(lattice.shapes):
        vf = wp.zeros((m + 1, n + 1), dtype=wp.vec3d, device=device)
        wp.launch(kernels.lump_segment_forces, dim=(m + 1, n + 1),
                  inputs=[seg_force, int(bound.offsets[k])], outputs=[vf], device=device)
        if dgamma_dt is not None:
            wp.launch(kernels.add_unsteady_forces, dim=(m + 1, n + 1),
                      inputs=[rings_dev[k], dgamma_dt[k], wp.float64(density)], outputs=[vf],
                      device=device)
        out.append(vf.numpy())
    return tuple(out)


def totals(lattice: Lattice, vertex_forces, moment_point) -> tuple:
    """Total force (N) and moment (N m) about ``moment_point`` (m, G frame), G frame.

    The lumped forces act at the ring vertices; lumping half of a segment's force to each
    end keeps both the total force and the moment of the segment force at its midpoint.
    """
    point = np.asarray(moment_point, dtype=np.float64)
    force = np.zeros(3)
    moment = np.zeros(3)
    for f, r in zip(vertex_forces, lattice.rings):
        force += f.reshape(-1, 3).sum(axis=0)
        moment += np.cross(r.reshape(-1, 3) - point, f.reshape(-1, 3)).sum(axis=0)
    return force, moment
