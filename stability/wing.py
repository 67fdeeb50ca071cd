"""Wing models: a beam, a planform around its reference line, and the lattice specification."""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np

import structures as st

from .controls import ControlSurface, check_surfaces, snap

__all__ = ["WingModel"]


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class WingModel:
    """A flexible wing: beam, planform and vortex-lattice specification.

    The beam's reference line starts at the origin along +y (the root); the planform is a flat
    plate around it. Chord positions are fractions of the chord from the leading edge.

    Parameters
    ----------
    beam : structures.Beam
        The wing's beam, reference line along +y from the origin, e2 towards the leading edge.
    chord : float or (n_span + 1,) array, m
        Chord at the lattice's spanwise stations (a scalar for a constant chord).
    elastic_axis : float or (n_span + 1,) array
        Position of the beam reference line, fraction of the local chord from the leading edge,
        at the lattice's spanwise stations (a scalar for the whole span). With a chord and an
        elastic axis that vary, the lattice follows the planform: its leading edge lies
        ``elastic_axis * chord`` ahead of the reference line at each station.
    twist_deg : float or (n_span + 1,) array, deg
        Built-in twist of the sections, nose up positive (about e1).
    n_chord, n_span : int
        Chordwise (M) and spanwise (N) panels of the lattice.
    chordwise_spacing, spanwise_spacing : "uniform" or "cosine"
        Panel spacing ("cosine": full-cosine chordwise, half-cosine towards the tip spanwise).
    wake_length_chords : float
        Length of the shed wake in chords (unsteady and linear analyses).
    symmetry : bool
        Image the wing about y = 0: a wall-mounted wing or one half of a symmetric wing.
    name : str
        For tables and plots.
    control_surfaces : tuple of ControlSurface
        Trailing-edge surfaces (``stability.ControlSurface``): the lattice puts a chordwise
        panel edge on each hinge and spanwise edges at each surface's ends (the nearest
        vertices move there); deflections come with a condition (``controls=``).
    """

    beam: st.Beam
    chord: float | np.ndarray
    elastic_axis: float | np.ndarray
    twist_deg: float | np.ndarray = 0.0
    n_chord: int = 16
    n_span: int = 30
    chordwise_spacing: str = "uniform"
    spanwise_spacing: str = "uniform"
    wake_length_chords: float = 10.0
    symmetry: bool = True
    name: str = "wing"
    control_surfaces: tuple = ()

    def __post_init__(self):
        if not isinstance(self.beam, st.Beam):
            raise TypeError(f"beam must be a structures.Beam, got {type(self.beam).__name__}")
        for name in ("n_chord", "n_span"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value}")
        axis = np.asarray(self.elastic_axis, dtype=float)
        if axis.ndim == 0:
            if not 0.0 <= float(axis) <= 1.0:
                raise ValueError(f"elastic_axis is a chord fraction in [0, 1], got {self.elastic_axis}")
            object.__setattr__(self, "elastic_axis", float(axis))
        else:
            if axis.shape != (self.n_span + 1,):
                raise ValueError(f"elastic_axis must be a chord fraction or one per spanwise station, "
                                 f"({self.n_span + 1},), got shape {axis.shape}")
            if not np.all((axis >= 0.0) & (axis <= 1.0)):
                raise ValueError(f"elastic_axis is a chord fraction in [0, 1] at every station, got values "
                                 f"from {axis.min():g} to {axis.max():g}")
            object.__setattr__(self, "elastic_axis", axis.copy())
        for name in ("chordwise_spacing", "spanwise_spacing"):
            if getattr(self, name) not in ("uniform", "cosine"):
                raise ValueError(f"{name} must be 'uniform' or 'cosine', got {getattr(self, name)!r}")
        chord = np.broadcast_to(np.asarray(self.chord, dtype=float), (self.n_span + 1,)).copy()
        if not np.all(np.isfinite(chord)) or np.any(chord <= 0):
            raise ValueError("chord must be positive and finite")
        twist = np.broadcast_to(np.asarray(self.twist_deg, dtype=float), (self.n_span + 1,)).copy()
        if not np.all(np.isfinite(twist)):
            raise ValueError("twist_deg must be finite")
        object.__setattr__(self, "chord", chord)
        object.__setattr__(self, "twist_deg", twist)
        if not self.wake_length_chords > 0:
            raise ValueError(f"wake_length_chords must be positive, got {self.wake_length_chords}")
        if self.n_span < self.beam.n_elements:
            raise ValueError(
                f"the lattice ({self.n_span} spanwise panels) is coarser than the beam "
                f"({self.beam.n_elements} elements): use n_span >= {self.beam.n_elements}"
            )
        if np.any(self.beam.nodes[:, 1] < -1e-12):
            raise ValueError("the wing's beam must lie at y >= 0 (root at the origin, along +y)")
        if isinstance(self.control_surfaces, ControlSurface):
            object.__setattr__(self, "control_surfaces", (self.control_surfaces,))
        object.__setattr__(self, "control_surfaces", check_surfaces(self.control_surfaces, self.semi_span))
        if self.control_surfaces:
            self.chord_fractions()          # the hinges and ends must each find a vertex
            self.span_fractions()

    # ------------------------------------------------------------------ builders
    @classmethod
    def uniform(cls, semi_span: float, chord: float, elastic_axis: float, cg: float,
                mass_per_length: float, torsional_inertia: float, EI_flap: float, GJ: float,
                EI_edge: float, n_elements: int = 16, n_chord: int = 8, n_span: int = 16,
                EA: float | None = None, GA: float | None = None, element_nodes: int = 3,
                **kwargs) -> "WingModel":
        """A straight wing of uniform section (Goland, Patil-Hodges-Cesnik HALE).

        Parameters
        ----------
        semi_span : float
            Length of the beam along +y, m.
        chord : float
            Chord, m.
        elastic_axis : float
            Position of the beam reference line (elastic axis), fraction of the chord from the
            leading edge.
        cg : float
            Position of the sections' centre of mass, fraction of the chord from the leading
            edge.
        mass_per_length : float
            Mass per unit span, kg/m.
        torsional_inertia : float
            Mass moment of inertia per unit span about the reference (elastic) axis, kg m.
        EI_flap : float
            Bending stiffness about e2 (out of plane, flap), N m^2.
        GJ : float
            Torsional stiffness, N m^2.
        EI_edge : float
            Bending stiffness about e3 (in plane, edgewise), N m^2.
        n_elements : int
            Beam elements.
        n_chord, n_span : int
            Chordwise and spanwise panels of the lattice.
        EA : float or None
            Axial stiffness, N (None: 1e4 times the largest of EI_flap, EI_edge and GJ over the
            chord squared, which makes the section inextensible).
        GA : float or None
            Shear stiffness in both transverse directions, N (None: as EA's default, which
            makes the section shear-rigid).
        element_nodes : int
            Nodes per beam element, 2 or 3.
        **kwargs
            Further WingModel fields (twist_deg, spacing, wake_length_chords, symmetry, name).
        """
        for name, value in (("elastic_axis", elastic_axis), ("cg", cg)):
            if not (np.ndim(value) == 0 and np.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} is a chord fraction in [0, 1] from the leading edge, got {value!r}")
        for name, value in (("semi_span", semi_span), ("chord", chord), ("mass_per_length", mass_per_length),
                            ("torsional_inertia", torsional_inertia), ("EI_flap", EI_flap), ("GJ", GJ),
                            ("EI_edge", EI_edge)):
            if not (np.ndim(value) == 0 and np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        rigid = 1e4 * max(EI_flap, EI_edge, GJ) / chord**2
        beam = st.Beam.uniform(
            length=semi_span, n_elements=n_elements, EA=EA or rigid, GA=GA or rigid, GJ=GJ,
            EI_flap=EI_flap, EI_edge=EI_edge, mass_per_length=mass_per_length,
            torsional_inertia=torsional_inertia, cg=((elastic_axis - cg) * chord, 0.0),
            element_nodes=element_nodes,
        )
        return cls(beam, chord, elastic_axis, n_chord=n_chord, n_span=n_span, **kwargs)

    @classmethod
    def from_table(cls, source, **overrides) -> "WingModel":
        """A wing from its tables: a TOML or YAML wing file, a CSV of stations, or a data frame.

        The layout, the columns and their conventions are in ``docs/wings.md``. Each column names
        its unit (``"chord [m]"``, ``"K33 [N m^2]"``, ``"elastic_axis [chord]"`` or
        ``"elastic_axis [m]"`` from the leading edge); values are converted to SI. The stations
        are the beam's keypoints (``x, y, z``, and the planform there: ``chord``,
        ``elastic_axis``, ``twist``, interpolated linearly in span fraction onto the lattice);
        ``[elements]`` holds one row per segment between stations (a 4x4 ``K11..K44`` or 6x6
        ``K11..K66`` stiffness, optional masses); ``[point_masses]`` the lumped masses. A value
        that its column's unit makes implausible (an elastic axis outside the chord, a stiffness
        radius of gyration above the chord) is a ValueError naming the column.

        Parameters
        ----------
        source : str, path, data frame or mapping
            A ``.toml``, ``.yaml`` or ``.csv`` file; a pandas DataFrame or a mapping of columns
            (one table of stations, as a CSV); or a mapping of tables (as a TOML file).
        **overrides
            Lattice settings (``n_chord``, ``n_span``, ``chordwise_spacing``,
            ``spanwise_spacing``, ``wake_length_chords``), ``name``, ``symmetry``, the beam's
            ``element_order`` (1 or 2, required where the file does not say),
            ``refinement`` (elements per segment) and ``shear`` (N, the transverse shear
            stiffness of 4x4 sections; default their K11, shear-rigid), the point masses' ``frame`` ("nastran" or
            "B") and ``products`` ("tensor" or "conm2").

        Returns
        -------
        WingModel
        """
        from .wingfile import read_wing

        return read_wing(source, **overrides)

    def to_file(self, path) -> "pathlib.Path":
        """Write the wing as a TOML (``.toml``) or YAML (``.yaml``) wing file that
        :meth:`from_table` reads back into an identical model (its beam's nodes, 6x6 sections and
        lumped masses in the section frame, its planform at the lattice's stations).

        Parameters
        ----------
        path : str or path
            The file to write.

        Returns
        -------
        pathlib.Path
        """
        from .wingfile import write_wing

        return write_wing(self, path)

    def replace(self, **changes) -> "WingModel":
        """A copy with fields changed (``dataclasses.replace``).

        A new spanwise lattice (``n_span``, ``spanwise_spacing``, or ``control_surfaces``, whose
        ends move stations) carries the chord, elastic axis and twist over, interpolated linearly in the span fraction, unless they are given too.
        """
        if "n_span" in changes or "spanwise_spacing" in changes or "control_surfaces" in changes:
            stations = _stations(changes.get("n_span", self.n_span),
                                 changes.get("spanwise_spacing", self.spanwise_spacing),
                                 changes.get("control_surfaces", self.control_surfaces), self.semi_span)
            old = self.span_fractions()
            for name in ("chord", "twist_deg", "elastic_axis"):
                if name not in changes:
                    values = np.broadcast_to(getattr(self, name), old.shape)
                    changes[name] = (float(values[0]) if np.all(values == values[0])
                                     else np.interp(stations, old, values))
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ geometry
    @property
    def semi_span(self) -> float:
        """Length of the beam's reference line (m)."""
        return float(self.beam.element_lengths.sum())

    def pitched_beam(self, alpha_deg: float) -> st.Beam:
        """The beam with its root pitched nose-up by ``alpha_deg`` about +y, as a tunnel model.

        Parameters
        ----------
        alpha_deg : float
            Root pitch, deg, nose up: the nodes and section frames turn about +y of G through
            the origin (0: the beam itself).
        """
        if alpha_deg == 0.0:
            return self.beam
        rot = _rot_y(np.radians(alpha_deg))
        e2 = self.beam.frames[:, :, 1] @ rot.T
        return dataclasses.replace(self.beam, nodes=self.beam.nodes @ rot.T, section_e2=e2)

    def elastic_axis_at_stations(self) -> np.ndarray:
        """(n_span + 1,) elastic-axis positions, fraction of the local chord from the leading edge."""
        return np.broadcast_to(np.asarray(self.elastic_axis, dtype=float), (self.n_span + 1,)).copy()

    def leading_edge_x(self) -> float:
        """The most upstream point of the undeformed, unpitched leading edge, x of G, m (a gust
        front placed there reaches the wing first at its start)."""
        return float(np.min(-self.elastic_axis_at_stations() * self.chord))

    def chord_fractions(self) -> np.ndarray:
        """(n_chord + 1,) vertex positions, fraction of the chord from the leading edge (with a
        vertex on every control surface's hinge)."""
        u = np.linspace(0.0, 1.0, self.n_chord + 1)
        base = u if self.chordwise_spacing == "uniform" else 0.5 * (1 - np.cos(np.pi * u))
        if not self.control_surfaces:
            return base
        return snap(base, [s.hinge for s in self.control_surfaces], "a chordwise panel edge on each hinge")

    def span_fractions(self) -> np.ndarray:
        """(n_span + 1,) spanwise stations, fraction of the reference line's length from the root
        (with a station at each control surface's ends)."""
        return _stations(self.n_span, self.spanwise_spacing, self.control_surfaces, self.semi_span)

    def surface(self, name: str) -> ControlSurface:
        """The control surface called ``name`` (a ValueError naming the wing's surfaces if none).

        Parameters
        ----------
        name : str
            The surface's name.
        """
        for s in self.control_surfaces:
            if s.name == name:
                return s
        known = ", ".join(s.name for s in self.control_surfaces) or "none"
        raise ValueError(f"unknown control surface {name!r} (the wing's: {known})")

    def surface_layout(self, name: str) -> tuple[int, np.ndarray]:
        """Where a surface sits on the lattice: the index of its hinge among
        :meth:`chord_fractions` and the (n_span + 1,) share of its deflection that each spanwise
        station turns by (1 inside, 1/2 on its end stations, 0 elsewhere).

        Parameters
        ----------
        name : str
            The surface's name.
        """
        surface = self.surface(name)
        hinge = int(np.argmin(np.abs(self.chord_fractions() - surface.hinge)))
        eta = self.span_fractions()
        lo, hi = (y / self.semi_span for y in surface.span)
        tol = 1e-12
        share = np.where((eta > lo + tol) & (eta < hi - tol), 1.0, 0.0)
        share[np.abs(eta - lo) <= tol] = 0.5
        share[np.abs(eta - hi) <= tol] = 0.5 if hi < 1 - tol else 1.0
        if lo <= tol:
            share[0] = 1.0
        return hinge, share


    def surface_inertia(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """A surface's static moment about its hinge (kg m, ``mass * cg``) and its moment of
        inertia about it (kg m^2), shared among the spanwise stations, (n_span + 1,) each: each
        station takes the part of the surface's span nearest to it.

        Parameters
        ----------
        name : str
            The surface's name.
        """
        surface = self.surface(name)
        eta = self.span_fractions() * self.semi_span
        edges = np.concatenate([[eta[0]], 0.5 * (eta[1:] + eta[:-1]), [eta[-1]]])
        y0, y1 = surface.span
        width = np.clip(np.minimum(edges[1:], y1) - np.maximum(edges[:-1], y0), 0.0, None)
        share = width / (y1 - y0)
        return surface.mass * surface.cg * share, surface.inertia * share


def _span_fractions(n_span: int, spacing: str) -> np.ndarray:
    u = np.linspace(0.0, 1.0, int(n_span) + 1)
    return u if spacing == "uniform" else np.sin(0.5 * np.pi * u)


def _stations(n_span: int, spacing: str, surfaces, semi_span: float) -> np.ndarray:
    """The lattice's spanwise stations (span fractions), a station at each surface's ends."""
    base = _span_fractions(n_span, spacing)
    if not surfaces:
        return base
    surfaces = check_surfaces(surfaces, semi_span)
    ends = [y / semi_span for s in surfaces for y in s.span]
    return snap(base, ends, "a spanwise panel edge at each control surface's ends")
