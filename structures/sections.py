"""Sectional properties: 6x6 stiffness and mass matrices per unit length, and lumped masses.

Order of the six components, in the section frame B (e1 along the reference line, e2 towards the
leading edge, e3 = e1 x e2): ``[axial, shear e2, shear e3, twist, bending about e2 (flap),
bending about e3 (edgewise)]`` for stiffness, ``[v1, v2, v3, omega1, omega2, omega3]`` for mass.

:class:`Section` builds a section from the usual property tables (a 4x4 stiffness in the order
of equivalent-beam data, a full 6x6, or the engineering properties with their offsets);
:func:`lumped_mass_from_frame` turns a point mass given in a data frame (Nastran's x aft, y along
the span, z up, or B itself) into a :class:`LumpedMass`. ``docs/sections.md`` states every
convention.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ._validate import as_array, check_finite, check_number, check_symmetric

__all__ = ["section_stiffness", "section_mass", "LumpedMass", "Section", "lumped_mass_from_frame",
           "NASTRAN_TO_B", "SLOTS_4X4", "SLOTS_6X6"]


def section_stiffness(EA: float, GA2: float, GA3: float, GJ: float, EI2: float, EI3: float) -> np.ndarray:
    """Diagonal 6x6 sectional stiffness.

    Parameters
    ----------
    EA : axial stiffness, N.
    GA2, GA3 : shear stiffnesses along e2 and e3, N (large values model a shear-rigid section).
    GJ : torsional stiffness, N m^2.
    EI2 : bending stiffness about e2 (out-of-plane, flap), N m^2.
    EI3 : bending stiffness about e3 (in-plane, edgewise), N m^2.
    """
    return np.diag([EA, GA2, GA3, GJ, EI2, EI3]).astype(float)


def section_mass(
    mass_per_length: float,
    cg: tuple[float, float] = (0.0, 0.0),
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """6x6 sectional mass per unit length about the reference line.

    Parameters
    ----------
    mass_per_length : kg/m.
    cg : offset of the centre of mass from the reference line, (along e2, along e3), m.
    inertia : mass moments of inertia per unit length about axes through the reference line
        parallel to (e1, e2, e3), kg m. ``inertia[0]`` is the torsional inertia.
    """
    m = float(mass_per_length)
    xi = np.array([0.0, cg[0], cg[1]])
    s = np.array([[0, -xi[2], xi[1]], [xi[2], 0, -xi[0]], [-xi[1], xi[0], 0]])
    out = np.zeros((6, 6))
    out[:3, :3] = m * np.eye(3)
    out[:3, 3:] = -m * s
    out[3:, :3] = m * s
    out[3:, 3:] = np.diag(inertia)
    return out


@dataclass(frozen=True)
class LumpedMass:
    """A point mass with rotary inertia attached to a node.

    Parameters
    ----------
    node : index of the beam node it is attached to.
    mass : kg.
    offset : (3,) m, position of its centre of mass from the node, in the node's section frame B.
    inertia : (3, 3) kg m^2, inertia tensor about its centre of mass, in the section frame B.
    """

    node: int
    mass: float
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        object.__setattr__(self, "offset", as_array(self.offset, (3,), "LumpedMass.offset"))
        object.__setattr__(self, "inertia", as_array(self.inertia, (3, 3), "LumpedMass.inertia"))
        check_finite(np.array([self.mass]), "LumpedMass.mass")
        if self.mass < 0:
            raise ValueError(f"LumpedMass.mass must be >= 0, got {self.mass}")
        check_symmetric(self.inertia, "LumpedMass.inertia")
        if np.linalg.eigvalsh(self.inertia).min() < -1e-12 * max(1.0, np.abs(self.inertia).max()):
            raise ValueError("LumpedMass.inertia must be positive semi-definite")
        if int(self.node) != self.node or self.node < 0:
            raise ValueError(f"LumpedMass.node must be a non-negative integer, got {self.node}")


# ----------------------------------------------------------------------------- conventions
SLOTS_6X6 = ("axial", "shear2", "shear3", "twist", "flap", "edge")
"""Names of the six strain slots of a 6x6 section, in the project's order: axial strain, shear
along e2, shear along e3, twist rate, curvature about e2 (out-of-plane, flap), curvature about e3
(in-plane, edgewise)."""

SLOTS_4X4 = ("axial", "twist", "flap", "edge")
"""The slots of a 4x4 equivalent-beam stiffness table (extension, torsion, out-of-plane bending,
in-plane bending), named as in :data:`SLOTS_6X6`; they land in slots 0, 3, 4, 5 of the 6x6."""

_INDEX_4X4 = [0, 3, 4, 5]

NASTRAN_TO_B = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""Rotation from the data (Nastran beam) frame, x chordwise aft, y along the span, z up, to the
section frame B (e1 = y, e2 = -x towards the leading edge, e3 = z): ``v_B = NASTRAN_TO_B @ v``,
``J_B = NASTRAN_TO_B @ J @ NASTRAN_TO_B.T``."""
NASTRAN_TO_B.flags.writeable = False


def _matrix(value, size: int, name: str) -> np.ndarray:
    """``value`` as a finite symmetric positive semi-definite (size, size) float array."""
    arr = as_array(value, (size, size), name)
    check_symmetric(arr, name)
    smallest = np.linalg.eigvalsh(arr).min()
    if smallest < -1e-12 * max(1.0, np.abs(arr).max()):
        raise ValueError(f"{name} must be positive semi-definite, its smallest eigenvalue is {smallest:.4g}")
    return arr


def _stiffness_matrix(value, size: int, name: str, slots: tuple) -> np.ndarray:
    """A sectional stiffness: as :func:`_matrix`, and every diagonal entry positive (a zero or
    negative stiffness is a sign or unit slip, not a section)."""
    arr = as_array(value, (size, size), name)
    for i, slot in enumerate(slots):
        if not arr[i, i] > 0:
            raise ValueError(f"{name}[{i}, {i}] ({slot} stiffness) must be positive, got {arr[i, i]!r}")
    return _matrix(arr, size, name)


def _shear_pair(shear, default: float) -> tuple[float, float]:
    if shear is None:
        return default, default
    if np.ndim(shear) == 0:
        value = check_number(shear, "shear")
        return value, value
    pair = as_array(shear, (2,), "shear")
    return check_number(float(pair[0]), "shear[0]"), check_number(float(pair[1]), "shear[1]")


@dataclass(frozen=True, eq=False)
class Section:
    """A beam section: its 6x6 stiffness and 6x6 mass per unit length, in the section frame B.

    Build one from a property table with :meth:`from_4x4` (equivalent-beam data),
    :meth:`from_6x6` or :meth:`from_properties`; ``docs/sections.md`` states the conventions.
    Both arrays are read-only.

    Parameters
    ----------
    stiffness : (6, 6) array_like
        Symmetric positive semi-definite sectional stiffness with a positive diagonal, in the
        strain order [axial, shear e2, shear e3, twist, bending about e2 (flap), bending about e3
        (edge)] (:data:`SLOTS_6X6`), B frame, about the reference line; N (axial and shear
        slots), N m (their couplings with the others), N m^2 (twist and bending slots).
    mass : (6, 6) array_like
        Symmetric positive semi-definite sectional mass per unit length about the reference line,
        order [v1, v2, v3, omega1, omega2, omega3], B frame (kg/m, kg, kg m); zero (the default)
        for a section whose mass is all lumped.
    """

    stiffness: np.ndarray
    mass: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))

    def __post_init__(self):
        k = _stiffness_matrix(self.stiffness, 6, "Section.stiffness", SLOTS_6X6)
        m = _matrix(self.mass, 6, "Section.mass")
        k.flags.writeable = m.flags.writeable = False
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "mass", m)

    @classmethod
    def from_6x6(cls, K6, M6=None) -> "Section":
        """A section from its full 6x6 stiffness and mass, checked and named.

        Parameters
        ----------
        K6 : (6, 6) array_like
            Sectional stiffness, B frame, strain order of :class:`Section` (N, N m, N m^2);
            symmetric, positive semi-definite, positive diagonal.
        M6 : (6, 6) array_like or None
            Sectional mass per unit length about the reference line, B frame (kg/m, kg, kg m);
            symmetric positive semi-definite. None: no distributed mass.

        Returns
        -------
        Section
        """
        k = _stiffness_matrix(K6, 6, "K6", SLOTS_6X6)
        m = np.zeros((6, 6)) if M6 is None else _matrix(M6, 6, "M6")
        return cls(k, m)

    @classmethod
    def from_4x4(cls, K4, mass=None, shear=None) -> "Section":
        """A section from a 4x4 equivalent-beam stiffness (extension, torsion, flap, edge).

        ``K4`` is in the order of the equivalent-beam tables (UM/NAST, the Pazy data):
        strains (axial strain, twist rate, out-of-plane curvature, in-plane curvature), with its
        couplings. The curvatures are taken about e2 (towards the leading edge) and e3 (up) of the
        section frame B, the beam frames of UM/NAST and SHARPy, so every entry, couplings
        included, lands unchanged in slots (0, 3, 4, 5) of the 6x6 (``docs/sections.md``). The
        transverse shear slots (1, 2), absent from such data, get ``shear`` and no coupling.

        Parameters
        ----------
        K4 : (4, 4) array_like
            Symmetric positive semi-definite stiffness with a positive diagonal, order
            (extension, torsion, out-of-plane bending, in-plane bending) (:data:`SLOTS_4X4`):
            K11 EA N; K22 GJ, K33 EI flap, K44 EI edge N m^2; K12, K13, K14 N m; K23, K24, K34 N m^2.
        mass : (6, 6) array_like or None
            Sectional mass per unit length about the reference line, B frame (kg/m, kg, kg m).
            None: no distributed mass (a beam whose mass is lumped).
        shear : float or (2,) array_like or None
            Transverse shear stiffness GA, N, both directions or (along e2, along e3); positive.
            None: the section's own axial stiffness K11, which makes the section shear-rigid for a
            slender beam: over a length L the shear flexibility is EI / (EA L^2) = (r / L)^2 of
            the bending one, r the stiffness radius of gyration (Pazy: EA = 9.8e6 N; ``pazy_beam``
            passes its documented 1e7 N).

        Returns
        -------
        Section
        """
        k4 = _stiffness_matrix(K4, 4, "K4", SLOTS_4X4)
        ga2, ga3 = _shear_pair(shear, float(k4[0, 0]))
        out = np.zeros((6, 6))
        out[np.ix_(_INDEX_4X4, _INDEX_4X4)] = k4
        out[1, 1], out[2, 2] = ga2, ga3
        m = np.zeros((6, 6)) if mass is None else _matrix(mass, 6, "mass")
        return cls(out, m)

    @classmethod
    def from_properties(
        cls,
        EA: float,
        GJ: float,
        EI_flap: float,
        EI_edge: float,
        couplings: Mapping | None = None,
        shear_centre=(0.0, 0.0),
        neutral_axis=(0.0, 0.0),
        mass_per_length: float = 0.0,
        cg=(0.0, 0.0),
        inertias=(0.0, 0.0, 0.0),
        shear=None,
        chord: float | None = None,
    ) -> "Section":
        """A section from its engineering properties and the offsets of its axes.

        The stiffnesses are about the section's own axes (extension and bending about the
        neutral axis, shear and torsion about the shear centre); the offsets carry them to the
        reference line (``docs/sections.md``): a line at offset ``r = (0, r2, r3)`` in B has the
        strains ``gamma + kappa x r``, so the axial strain at the neutral axis is
        ``gamma1 + n3 kappa2 - n2 kappa3`` and the shear strains at the shear centre are
        ``gamma2 - s3 kappa1``, ``gamma3 + s2 kappa1``. With no offsets and no couplings the
        stiffness is :func:`section_stiffness` and the mass :func:`section_mass`, exactly.

        Parameters
        ----------
        EA : float
            Axial stiffness, N, positive.
        GJ : float
            Torsional stiffness about the shear centre, N m^2, positive.
        EI_flap : float
            Bending stiffness about e2 (out of plane) through the neutral axis, N m^2, positive.
        EI_edge : float
            Bending stiffness about e3 (in plane) through the neutral axis, N m^2, positive.
        couplings : mapping or None
            Further off-diagonal stiffness entries at the reference line, added after the
            offsets' terms: ``{(slot_a, slot_b): value}`` with slot names of :data:`SLOTS_6X6`,
            e.g. ``{("twist", "flap"): K}`` (N m^2 between twist and bending slots, N m between an
            axial or shear slot and a twist or bending one, N between axial and shear slots).
        shear_centre : (2,) array_like
            Offset of the shear centre from the reference line, (along e2 towards the leading
            edge, along e3 up), m, B frame.
        neutral_axis : (2,) array_like
            Offset of the neutral (tension) axis from the reference line, (along e2, along e3),
            m, B frame.
        mass_per_length : float
            kg/m, >= 0.
        cg : (2,) array_like
            Offset of the centre of mass from the reference line, (along e2, along e3), m, B frame.
        inertias : (3,) array_like
            Mass moments of inertia per unit length about axes through the reference line
            parallel to (e1, e2, e3), kg m, as :func:`section_mass`; each at least its
            parallel-axis part of ``cg``.
        shear : float or (2,) array_like or None
            Transverse shear stiffness about the shear centre, N, both directions or (along e2,
            along e3). None: ``EA`` (shear-rigid for a slender beam, see :meth:`from_4x4`).
        chord : float or None
            Chord, m. Given, every offset larger than it is refused as a likely unit slip
            (mm given for m); None: offsets are not range-checked.

        Returns
        -------
        Section
        """
        names = ("EA", "GJ", "EI_flap", "EI_edge")
        EA, GJ, EI_flap, EI_edge = (check_number(v, n) for v, n in zip((EA, GJ, EI_flap, EI_edge), names))
        ga2, ga3 = _shear_pair(shear, EA)
        s2, s3 = sc = as_array(shear_centre, (2,), "shear_centre")
        n2, n3 = na = as_array(neutral_axis, (2,), "neutral_axis")
        m = check_number(mass_per_length, "mass_per_length", strict=False)
        c = as_array(cg, (2,), "cg")
        inertia = as_array(inertias, (3,), "inertias")
        if chord is not None:
            chord = check_number(chord, "chord")
            for name, offset in (("shear_centre", sc), ("neutral_axis", na), ("cg", c)):
                if np.hypot(*offset) > chord:
                    raise ValueError(
                        f"{name} = {tuple(offset.tolist())} m lies farther from the reference line than the "
                        f"chord, {chord:g} m: an offset in another unit (mm for m)?")
        parallel = (m * float(c @ c), m * c[1] ** 2, m * c[0] ** 2)
        for i, axis in enumerate(("e1 (torsional)", "e2 (flap)", "e3 (edgewise)")):
            if parallel[i] - inertia[i] > 1e-10 * max(1.0, m, parallel[i]):
                raise ValueError(
                    f"inertias[{i}] = {inertia[i]:g} kg m about {axis} through the reference line is less "
                    f"than the parallel-axis part of cg, {parallel[i]:g} kg m: the inertia about the centre "
                    f"of mass would be negative")
        k = section_stiffness(EA, ga2, ga3, GJ, EI_flap, EI_edge)
        if np.any(sc != 0) or np.any(na != 0):
            t = np.eye(6)  # reference-line strains -> strains at the neutral axis and shear centre
            t[0, 4], t[0, 5], t[1, 3], t[2, 3] = n3, -n2, -s3, s2
            k = t.T @ k @ t
        for key, value in dict(couplings or {}).items():
            if not (isinstance(key, tuple) and len(key) == 2 and all(s in SLOTS_6X6 for s in key)) \
                    or key[0] == key[1]:
                raise ValueError(f"couplings keys are pairs of distinct slots of {SLOTS_6X6}, got {key!r}")
            i, j = SLOTS_6X6.index(key[0]), SLOTS_6X6.index(key[1])
            check_finite(np.array([value], dtype=float), f"couplings[{key!r}]")
            k[i, j] += value
            k[j, i] += value
        smallest = np.linalg.eigvalsh(k).min()
        if smallest <= 0:
            raise ValueError(f"the couplings make the stiffness indefinite (smallest eigenvalue {smallest:.4g}): "
                             f"each coupling K_ab must be below sqrt(K_aa K_bb)")
        return cls(k, section_mass(m, c, inertia))


def lumped_mass_from_frame(
    node: int,
    mass: float,
    offset=(0.0, 0.0, 0.0),
    inertia=None,
    frame: str = "nastran",
    products: str = "tensor",
) -> LumpedMass:
    """A :class:`LumpedMass` from a point mass given in a data frame, transformed to B.

    Parameters
    ----------
    node : int
        Index of the beam node it is attached to.
    mass : float
        kg, >= 0.
    offset : (3,) array_like
        Position of its centre of mass from the node, m, in ``frame``.
    inertia : (6,) or (3, 3) array_like or None
        Inertia about its centre of mass, kg m^2, in ``frame``: six values
        ``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` (the products as ``products`` says), or the full
        tensor (then ``products`` must be ``"tensor"``). None: no rotary inertia.
    frame : {"nastran", "B"}
        ``"nastran"``: the data / Nastran beam frame, x chordwise aft, y along the span from the
        root, z up (normal to the wing, lift side), transformed with :data:`NASTRAN_TO_B`;
        ``"B"``: already in the section frame (e1 along the span, e2 towards the leading edge,
        e3 up).
    products : {"tensor", "conm2"}
        What the six-value form's ``Ixy, Ixz, Iyz`` are: ``"tensor"``, the inertia tensor's own
        off-diagonal entries, ``-integral(x y dm)``; ``"conm2"``, MSC Nastran CONM2's I21, I31,
        I32, ``+integral(x y dm)``, whose negatives are the tensor's entries.

    Returns
    -------
    LumpedMass
        Offset and inertia tensor in the node's section frame B.
    """
    if frame not in ("nastran", "B"):
        raise ValueError(f'frame must be "nastran" or "B", got {frame!r}')
    if products not in ("tensor", "conm2"):
        raise ValueError(f'products must be "tensor" or "conm2", got {products!r}')
    mass = check_number(mass, "mass", strict=False)
    offset = as_array(offset, (3,), "offset")
    if inertia is None:
        j = np.zeros((3, 3))
    elif np.shape(inertia) == (3, 3):
        if products != "tensor":
            raise ValueError('a (3, 3) inertia is the tensor itself: products must be "tensor" '
                             '(give CONM2 values as the six (Ixx, Iyy, Izz, Ixy, Ixz, Iyz))')
        j = as_array(inertia, (3, 3), "inertia")
    else:
        ixx, iyy, izz, ixy, ixz, iyz = as_array(inertia, (6,), "inertia")
        if products == "conm2":
            ixy, ixz, iyz = -ixy, -ixz, -iyz
        j = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if frame == "nastran":
        offset, j = NASTRAN_TO_B @ offset, NASTRAN_TO_B @ j @ NASTRAN_TO_B.T
    return LumpedMass(node, mass, offset, j)
