"""Lifting-surface lattices: vertex grids, vortex rings, collocation points and normals.

A lattice is fixed geometry: one or more surfaces, each a structured grid of
``(M + 1, N + 1)`` vertices in the G frame (x downstream, y span, z up), chordwise
index ``i`` from the leading edge to the trailing edge, spanwise index ``j`` from
root to tip.  Everything the solvers need (ring vertices, collocation points,
normals) is derived from the vertices here, on the host, in float64 numpy; the
kernels receive it through :mod:`aerowarp._device`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .exceptions import SymmetryPlaneError

__all__ = ["Lattice", "SymmetryPlaneError", "ring_vertices", "ring_vertex_map",
           "collocation_points", "collocation_vertex_map", "panel_normals"]

#: Default vortex-core cut-off radius (m): inside it a segment induces nothing.
DEFAULT_CORE_RADIUS = 1e-9

#: The quarter-panel shift of the rings: ring row ``i < M`` is ``RING_WEIGHTS[0] X[i] +
#: RING_WEIGHTS[1] X[i + 1]``, a quarter of panel ``i`` aft of vertex row ``i``.
RING_WEIGHTS = (0.75, 0.25)
#: The last ring row is ``TRAILING_RING_WEIGHTS[0] X[M] + TRAILING_RING_WEIGHTS[1] X[M - 1]``,
#: a quarter of the last panel behind the trailing edge (the wake's first row sits on it).
TRAILING_RING_WEIGHTS = (1.25, -0.25)
#: The collocation point: ``COLLOCATION_WEIGHTS[0] X[i] + COLLOCATION_WEIGHTS[1] X[i + 1]``
#: (the three-quarter chord) on both spanwise edges of the panel, averaged.
COLLOCATION_WEIGHTS = (0.25, 0.75)


def ring_vertices(vertices: np.ndarray) -> np.ndarray:
    """Vortex-ring corner points of one surface: the grid shifted a quarter panel aft.

    The same linear map as :func:`ring_vertex_map` (bit for bit), on the coordinates.

    Parameters
    ----------
    vertices : ndarray, shape (M + 1, N + 1, 3)
        Panel vertices (m, G frame), chordwise index from leading to trailing edge.

    Returns
    -------
    ndarray, shape (M + 1, N + 1, 3)
        Ring vertices (m, G frame).  Row ``i < M`` lies a quarter of panel ``i`` aft
        of vertex row ``i``; the last row lies a quarter of the last panel behind
        the trailing edge (Katz & Plotkin 2001, sec. 12.3).
    """
    (lead, lag), (edge, before) = RING_WEIGHTS, TRAILING_RING_WEIGHTS
    rings = np.empty_like(vertices)
    rings[:-1] = lead * vertices[:-1] + lag * vertices[1:]
    rings[-1] = edge * vertices[-1] + before * vertices[-2]
    return rings


def _panel_counts(m, n) -> tuple[int, int]:
    """``(M, N)`` as ints, both at least 1 (the maps' argument check)."""
    if int(m) != m or int(n) != n or m < 1 or n < 1:
        raise ValueError(f"m and n must be positive integers, got {m} and {n}")
    return int(m), int(n)


def ring_vertex_map(m: int, n: int) -> sp.csr_matrix:
    """The vertex-to-ring-vertex map of one surface of M x N panels, as a sparse matrix.

    Parameters
    ----------
    m, n : int
        Panels chordwise (M >= 1) and spanwise (N >= 1).

    Returns
    -------
    scipy.sparse.csr_matrix, shape ((M + 1)(N + 1), (M + 1)(N + 1))
        ``R`` with ``ring_vertices(X).reshape(-1, 3) == R @ X.reshape(-1, 3)`` for any grid
        ``X`` (M + 1, N + 1, 3): rows are ring vertices, columns vertices, both in the grid's
        flat (i, j) order (row-major).  Its last block of N + 1 rows, ``R[M (N + 1):]``, is the
        trailing-edge ring line; ``R.T`` carries loads at the ring vertices back to the
        vertices with the same virtual work, ``(R x) . f = x . (R.T f)``.
    """
    m, n = _panel_counts(m, n)
    idx = np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1)
    rows = np.concatenate([idx[:-1], idx[:-1], idx[-1:], idx[-1:]], axis=None)
    cols = np.concatenate([idx[:-1], idx[1:], idx[-1:], idx[-2:-1]], axis=None)
    vals = np.concatenate([np.full(m * (n + 1), RING_WEIGHTS[0]),
                           np.full(m * (n + 1), RING_WEIGHTS[1]),
                           np.full(n + 1, TRAILING_RING_WEIGHTS[0]),
                           np.full(n + 1, TRAILING_RING_WEIGHTS[1])])
    return sp.csr_matrix((vals, (rows, cols)), shape=((m + 1) * (n + 1),) * 2)


def collocation_points(vertices: np.ndarray) -> np.ndarray:
    """Three-quarter-chord, mid-span point of every panel.

    Parameters
    ----------
    vertices : ndarray, shape (M + 1, N + 1, 3)
        Panel vertices (m, G frame).

    Returns
    -------
    ndarray, shape (M, N, 3)
        Collocation points (m, G frame).
    """
    lead, lag = COLLOCATION_WEIGHTS
    three_quarter = lead * vertices[:-1] + lag * vertices[1:]
    return 0.5 * (three_quarter[:, :-1] + three_quarter[:, 1:])


def collocation_vertex_map(m: int, n: int) -> sp.csr_matrix:
    """The vertex-to-collocation-point map of one surface of M x N panels, as a sparse matrix.

    Parameters
    ----------
    m, n : int
        Panels chordwise (M >= 1) and spanwise (N >= 1).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (M N, (M + 1)(N + 1))
        ``C`` with ``C @ X.reshape(-1, 3)`` the collocation points of a grid ``X`` (equal to
        :func:`collocation_points` to rounding: the sums are ordered differently); rows are
        panels, columns vertices, both in flat (i, j) order.  Used for quantities interpolated
        from the vertices to the collocation points like the points themselves (velocities).
    """
    m, n = _panel_counts(m, n)
    idx = np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1)
    p = np.arange(m * n)
    rows, cols, vals = [], [], []
    for di, weight in enumerate(COLLOCATION_WEIGHTS):
        for dj in (0, 1):
            rows.append(p)
            cols.append(idx[di:di + m, dj:dj + n].ravel())
            vals.append(np.full(m * n, 0.5 * weight))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(m * n, (m + 1) * (n + 1)))


def panel_normals(vertices: np.ndarray) -> np.ndarray:
    """Unit normals from the cross product of each panel's diagonals.

    Parameters
    ----------
    vertices : ndarray, shape (M + 1, N + 1, 3)
        Panel vertices (m, G frame).

    Returns
    -------
    ndarray, shape (M, N, 3)
        Unit normals (G frame), +z for a flat wing in the x-y plane meshed along +x, +y.
    """
    diag_1 = vertices[1:, 1:] - vertices[:-1, :-1]
    diag_2 = vertices[:-1, 1:] - vertices[1:, :-1]
    normal = np.cross(diag_1, diag_2)
    return normal / np.linalg.norm(normal, axis=-1, keepdims=True)


#: A panel must be more than this many core radii across (chordwise and spanwise): its
#: collocation point lies half a panel from its ring's sides, and must lie outside their core.
CORE_FACTOR = 2.0


def _smallest_extent(grid: np.ndarray) -> tuple:
    """The smallest chordwise or spanwise extent of a surface's panels (m), the mean of two
    opposite sides (a triangular panel keeps a positive one), and that panel's (i, j)."""
    chordwise = np.linalg.norm(np.diff(grid, axis=0), axis=-1)      # (M, N + 1)
    spanwise = np.linalg.norm(np.diff(grid, axis=1), axis=-1)       # (M + 1, N)
    extent = np.minimum(0.5 * (chordwise[:, :-1] + chordwise[:, 1:]),
                        0.5 * (spanwise[:-1] + spanwise[1:]))       # (M, N)
    i, j = np.unravel_index(int(np.argmin(extent)), extent.shape)
    return float(extent[i, j]), (int(i), int(j))


def _validate_grid(grid, k: int) -> np.ndarray:
    grid = np.array(grid, dtype=np.float64)
    if grid.ndim != 3 or grid.shape[2] != 3 or grid.shape[0] < 2 or grid.shape[1] < 2:
        raise ValueError(
            f"surface {k}: vertices must have shape (M + 1, N + 1, 3) with M, N >= 1, "
            f"got {grid.shape}"
        )
    if not np.all(np.isfinite(grid)):
        raise ValueError(f"surface {k}: vertices contain non-finite values")
    area = np.linalg.norm(
        np.cross(grid[1:, 1:] - grid[:-1, :-1], grid[:-1, 1:] - grid[1:, :-1]), axis=-1
    )
    if np.any(area <= 0.0):
        raise ValueError(f"surface {k}: degenerate panel (zero diagonal cross product)")
    grid.setflags(write=False)
    return grid


@dataclass(frozen=True)
class Lattice:
    """One or more lifting surfaces as vertex grids in the G frame.

    Parameters
    ----------
    surfaces : tuple of ndarray, each shape (M_k + 1, N_k + 1, 3)
        Panel vertices (m, G frame) of each surface; chordwise index from leading to
        trailing edge, spanwise index from root to tip.
    symmetry : bool
        Mirror every surface about the plane y = 0 with image vortices (a wall-mounted
        wing, or one half of a symmetric wing).  Forces are those on the meshed surfaces.
    core_radius : float
        Vortex-core cut-off (m): a segment induces no velocity at points closer than
        this to its line or its end points.  Every panel must be more than
        ``CORE_FACTOR`` (2) core radii across, chordwise and spanwise.
    """

    surfaces: tuple
    symmetry: bool = False
    core_radius: float = DEFAULT_CORE_RADIUS

    def __post_init__(self):
        surfaces = self.surfaces
        if isinstance(surfaces, np.ndarray):
            surfaces = (surfaces,)
        if len(surfaces) == 0:
            raise ValueError("a lattice needs at least one surface")
        grids = tuple(_validate_grid(g, k) for k, g in enumerate(surfaces))
        object.__setattr__(self, "surfaces", grids)
        if isinstance(self.core_radius, (bool, np.bool_)) or not isinstance(
                self.core_radius, (int, float, np.integer, np.floating)):
            raise TypeError(f"core_radius must be a real number (m), got {self.core_radius!r}")
        if not (self.core_radius > 0.0 and np.isfinite(self.core_radius)):
            raise ValueError(f"core_radius must be positive and finite, got {self.core_radius}")
        if not isinstance(self.symmetry, (bool, np.bool_)):
            raise TypeError(f"symmetry must be True or False, got {self.symmetry!r}")
        for k, g in enumerate(grids):
            size, (i, j) = _smallest_extent(g)
            if size <= CORE_FACTOR * self.core_radius:
                raise ValueError(
                    f"surface {k}: panel ({i}, {j}) is {size:.3g} m across, not more than "
                    f"{CORE_FACTOR:g} vortex core radii (core_radius = {self.core_radius:g} m): its "
                    f"collocation point would lie inside its own ring's core and the solution would "
                    f"be meaningless; use larger panels or a smaller core_radius")
        if self.symmetry:
            for k, g in enumerate(grids):
                if np.any(g[..., 1] < -1e-12):
                    raise SymmetryPlaneError(
                        f"surface {k}: with symmetry=True every vertex must have y >= 0"
                    )

    # ---------------------------------------------------------------- builders
    @classmethod
    def from_grid(cls, vertices, symmetry: bool = False,
                  core_radius: float = DEFAULT_CORE_RADIUS) -> "Lattice":
        """A lattice from vertex grids given directly (a deformed wing, several surfaces).

        Parameters
        ----------
        vertices : ndarray, shape (M + 1, N + 1, 3), or a sequence of them
            Panel vertices (m, G frame).
        symmetry : bool
            Image vortices about y = 0.
        core_radius : float
            Vortex-core cut-off (m).
        """
        if isinstance(vertices, np.ndarray):
            vertices = (vertices,)
        return cls(tuple(vertices), symmetry=symmetry, core_radius=core_radius)

    @classmethod
    def rectangular(cls, semi_span: float, chord: float, n_chord: int, n_span: int,
                    symmetry: bool = True, spacing: str = "uniform",
                    core_radius: float = DEFAULT_CORE_RADIUS) -> "Lattice":
        """Flat rectangular wing, leading edge on x = 0, from y = 0 to ``semi_span``.

        Parameters
        ----------
        semi_span, chord : float
            Meshed span and chord (m).
        n_chord, n_span : int
            Panels chordwise (M) and spanwise (N).
        symmetry : bool
            Mirror about y = 0 (image vortices).
        spacing : {"uniform", "cosine"}
            Spanwise spacing; "cosine" clusters panels towards the tip (half-cosine).
        core_radius : float
            Vortex-core cut-off (m).
        """
        return cls.tapered(semi_span, chord, chord, n_chord, n_span, sweep_deg=0.0,
                           symmetry=symmetry, spacing=spacing, core_radius=core_radius)

    @classmethod
    def tapered(cls, semi_span: float, root_chord: float, tip_chord: float, n_chord: int,
                n_span: int, sweep_deg: float = 0.0, symmetry: bool = True,
                spacing: str = "uniform",
                core_radius: float = DEFAULT_CORE_RADIUS) -> "Lattice":
        """Flat trapezoidal wing in the x-y plane.

        Parameters
        ----------
        semi_span : float
            Meshed span (m), from y = 0.
        root_chord, tip_chord : float
            Chords (m) at y = 0 and y = ``semi_span``.
        n_chord, n_span : int
            Panels chordwise (M) and spanwise (N).
        sweep_deg : float
            Leading-edge sweep (deg), positive aft; the root leading edge is at x = 0.
        symmetry : bool
            Mirror about y = 0 (image vortices).
        spacing : {"uniform", "cosine"}
            Spanwise spacing; "cosine" clusters panels towards the tip.
        core_radius : float
            Vortex-core cut-off (m).
        """
        for name, value in (("semi_span", semi_span), ("root_chord", root_chord),
                            ("tip_chord", tip_chord)):
            if not value > 0.0:
                raise ValueError(f"{name} must be positive, got {value}")
        for name, value in (("n_chord", n_chord), ("n_span", n_span)):
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value}")
        eta = np.linspace(0.0, 1.0, int(n_span) + 1)
        if spacing == "cosine":
            eta = np.sin(0.5 * np.pi * eta)
        elif spacing != "uniform":
            raise ValueError(f"spacing must be 'uniform' or 'cosine', got {spacing!r}")
        xi = np.linspace(0.0, 1.0, int(n_chord) + 1)
        y = semi_span * eta
        x_le = y * np.tan(np.radians(sweep_deg))
        c = root_chord + (tip_chord - root_chord) * eta
        grid = np.zeros((int(n_chord) + 1, int(n_span) + 1, 3))
        grid[..., 0] = x_le[None, :] + xi[:, None] * c[None, :]
        grid[..., 1] = y[None, :]
        return cls((grid,), symmetry=symmetry, core_radius=core_radius)

    def with_vertices(self, vertices) -> "Lattice":
        """The same lattice (symmetry, core) on new vertex grids of the same shapes.

        Parameters
        ----------
        vertices : ndarray, shape (M + 1, N + 1, 3), or a sequence of them
            New panel vertices (m, G frame), one grid per surface.
        """
        if isinstance(vertices, np.ndarray):
            vertices = (vertices,)
        vertices = tuple(vertices)
        if len(vertices) != len(self.surfaces):
            raise ValueError(f"expected {len(self.surfaces)} surfaces, got {len(vertices)}")
        for k, (new, old) in enumerate(zip(vertices, self.surfaces)):
            if np.shape(new) != old.shape:
                raise ValueError(f"surface {k}: expected shape {old.shape}, got {np.shape(new)}")
        return dataclasses.replace(self, surfaces=vertices)

    # ---------------------------------------------------------------- derived geometry
    @property
    def shapes(self) -> tuple:
        """Panels per surface, ``((M_0, N_0), (M_1, N_1), ...)``."""
        return tuple((g.shape[0] - 1, g.shape[1] - 1) for g in self.surfaces)

    @property
    def n_panels(self) -> int:
        """Total number of panels (vortex rings) over all surfaces."""
        return int(sum(m * n for m, n in self.shapes))

    @property
    def panel_offsets(self) -> np.ndarray:
        """Start of each surface's panels in the flat panel ordering (row-major i, j)."""
        return np.cumsum([0] + [m * n for m, n in self.shapes])

    @property
    def vertex_offsets(self) -> np.ndarray:
        """Start of each surface's vertices in the flat vertex ordering (row-major i, j)."""
        return np.cumsum([0] + [g.shape[0] * g.shape[1] for g in self.surfaces])

    @cached_property
    def rings(self) -> tuple:
        """Ring vertices of every surface, each (M + 1, N + 1, 3) m, G frame."""
        return tuple(ring_vertices(g) for g in self.surfaces)

    @cached_property
    def collocation(self) -> np.ndarray:
        """Collocation points, flat (n_panels, 3) m, G frame."""
        return np.concatenate([collocation_points(g).reshape(-1, 3) for g in self.surfaces])

    @cached_property
    def normals(self) -> np.ndarray:
        """Unit panel normals, flat (n_panels, 3), G frame."""
        return np.concatenate([panel_normals(g).reshape(-1, 3) for g in self.surfaces])

    @cached_property
    def areas(self) -> np.ndarray:
        """Panel areas (m^2), flat (n_panels,): half the norm of the diagonals' cross product."""
        out = []
        for g in self.surfaces:
            cross = np.cross(g[1:, 1:] - g[:-1, :-1], g[:-1, 1:] - g[1:, :-1])
            out.append(0.5 * np.linalg.norm(cross, axis=-1).reshape(-1))
        return np.concatenate(out)

    @property
    def planform_area(self) -> float:
        """Projected area of the meshed surfaces on the x-y plane (m^2)."""
        total = 0.0
        for g in self.surfaces:
            cross = np.cross(g[1:, 1:] - g[:-1, :-1], g[:-1, 1:] - g[1:, :-1])
            total += 0.5 * np.abs(cross[..., 2]).sum()
        return float(total)

    def trailing_edges(self) -> tuple:
        """Trailing-edge ring line of each surface, (N + 1, 3) m, G frame."""
        return tuple(r[-1] for r in self.rings)
