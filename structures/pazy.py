"""The Pazy wing's equivalent beam: the AePW3 "Pre-Pazy" stage (Riso & Cesnik 2020 distributions)
and the final, tunnel-tested wing (Riso & Cesnik, J. Aircraft 2023).

The pre-Pazy tables ship in ``structures/data/pazy``, the final wing's in
``structures/data/pazy_final`` (their READMEs give source, frame and units).
Data frame of the positions, centres of gravity and inertias: x chordwise aft, y along the span,
z normal to the wing. Beam section frame B: e1 = y, e2 = -x (towards the leading edge), e3 = z.

The stiffness tables give (axial strain, twist rate, out-of-plane curvature, in-plane curvature)
without a sign convention for the curvatures. They are taken as the curvatures about e2 and e3 of
the section frame (e2 towards the leading edge, as in the beam frames of UM/NAST and SHARPy), so
the couplings enter unchanged. The alternative, curvature about +x (aft), flips the sign of the
bending-torsion coupling K23 (and of K13, K34): it leaves the unloaded frequencies unchanged to
0.01 %, but the static aeroelastic response then grows markedly less with speed than both
reference codes' (tip deflection ratio between 60 and 20 m/s at 5 deg, skin off: 9.5 against
10.26 for SHARPy and UM/NAST; 10.2 with the convention used). See docs/beam.md.
"""

from __future__ import annotations

import csv
from importlib import resources

import numpy as np

from ._validate import check_bool, check_count, check_number
from .beam import Beam
from .sections import LumpedMass, Section, lumped_mass_from_frame

__all__ = ["pazy_beam", "VARIANTS", "CHORD", "ELASTIC_AXIS", "TIP_MASS", "TIP_MASS_OFFSET",
           "FINAL_CHORD", "FINAL_ELASTIC_AXIS", "FINAL_TIP_MASS", "FINAL_TIP_MASS_OFFSET"]

VARIANTS = ("pre", "final")
"""The wings ``pazy_beam`` builds: the pre-Pazy stage and the final, tunnel-tested wing."""

CHORD = 0.100
"""Chord, m."""
ELASTIC_AXIS = 0.441
"""Beam reference line, fraction of the chord from the leading edge."""
TIP_MASS = 0.010
"""Optional trailing-edge tip mass, kg."""
TIP_MASS_OFFSET = (1.0 - ELASTIC_AXIS) * CHORD
"""Its distance aft of the reference line (at the trailing edge), m."""

def _table(name: str) -> np.ndarray:
    text = resources.files("structures").joinpath("data", "pazy", name).read_text()
    return np.loadtxt(text.splitlines(), delimiter=",", skiprows=1)


def _final_rows(name: str, variant: str) -> np.ndarray:
    """The numeric columns (between ``variant`` and ``source_file``) of a final-wing table's rows."""
    text = resources.files("structures").joinpath("data", "pazy_final", name).read_text()
    rows = [r[1:-1] for r in csv.reader(text.splitlines()[1:]) if r and r[0] == variant]
    return np.array(rows, dtype=float)


def _final_parameter(parameter: str) -> float:
    """A value of ``model_parameters.csv``, by the start of its ``parameter`` text."""
    text = resources.files("structures").joinpath("data", "pazy_final", "model_parameters.csv").read_text()
    values = [float(r[2]) for r in csv.reader(text.splitlines()[1:]) if r and r[0].startswith(parameter)]
    if len(values) != 1:
        raise LookupError(f"model_parameters.csv has {len(values)} rows starting {parameter!r}, expected 1")
    return values[0]


FINAL_CHORD = _final_parameter("chord (GFEM")
"""Chord of the final wing's FEM, m (nominal 0.100 m)."""
FINAL_ELASTIC_AXIS = _final_parameter("reference (beam) axis x-position from LE") / FINAL_CHORD
"""Its beam reference axis, fraction of that chord from the leading edge (0.441)."""
FINAL_TIP_MASS = _final_parameter("optional TE tip mass")
"""Its optional trailing-edge tip mass, kg (not in the inertia table)."""
FINAL_TIP_MASS_OFFSET = (
    _final_parameter("TE tip mass position x") - _final_parameter("reference (beam) axis x-position from LE"),
    _final_parameter("TE tip mass position y") - _final_parameter("root offset of beam origin in GFEM frame (y)")
    - _final_parameter("semispan_beam"),
    _final_parameter("TE tip mass position z"),
)
"""The tip mass's position from the last beam node, m, in the data (Nastran) frame: x aft, y along
the span, z up; about (0.066011, 0.004773, -0.0001), just aft of the trailing edge and outboard of
the last keypoint, where the FEM puts it."""


def _section(row: np.ndarray, shear: float) -> Section:
    """The section of a stiffness row (Element, K11, K22, K33, K44, K12, K13, K14, K23, K24, K34)."""
    k11, k22, k33, k44, k12, k13, k14, k23, k24, k34 = row[1:]
    k4 = np.array([
        [k11, k12, k13, k14],
        [k12, k22, k23, k24],
        [k13, k23, k33, k34],
        [k14, k24, k34, k44],
    ])
    return Section.from_4x4(k4, shear=shear)


def pazy_beam(
    skin: bool = True,
    tip_mass: bool = False,
    refinement: int = 1,
    element_nodes: int = 2,
    shear_stiffness: float = 1.0e7,
    variant: str = "pre",
) -> Beam:
    """The Pazy wing beam along +y, clamped at the root, lumped masses at the 16 keypoints.

    ``variant="pre"`` (the default) is the pre-Pazy stage's beam (Riso & Cesnik 2020);
    ``variant="final"`` the final wing tested in the Technion tunnel (Riso & Cesnik 2023): the same
    keypoints and discretisation, its own stiffness and lumped masses (all of its mass is lumped; the
    inertia table gives CONM2 products of inertia), a slightly smaller chord (``FINAL_CHORD``).

    The default, one two-node element per data segment, is the discrete model the equivalent-beam
    data were identified on (UM/NAST: 15 constant-strain elements with the masses at their 16 end
    points); it reproduces UM/NAST's pre-Pazy frequencies. Refining (``refinement > 1`` or three-node
    elements) converges to the continuum beam with those piecewise-constant properties and point
    masses, whose third out-of-plane frequency is about 1.4 % lower (see docs/beam.md).

    Parameters
    ----------
    skin : bool
        The skin-on (True) or skin-off (False) distributions.
    tip_mass : bool
        Add the 10 g trailing-edge tip mass (point mass, no inertia): for ``"pre"`` at the tip
        node's section, at the trailing edge (``TIP_MASS_OFFSET`` aft); for ``"final"`` where the
        FEM puts it, ``FINAL_TIP_MASS_OFFSET`` from the last node.
    refinement : int
        Elements per data segment (the data has 15 segments of constant stiffness), >= 1.
    element_nodes : int
        2 or 3 nodes per element.
    shear_stiffness : float
        N, both transverse shears, positive; the data has none (shear-rigid section).
    variant : {"pre", "final"}
        Which wing's tables (see ``VARIANTS``).

    Returns
    -------
    Beam
    """
    check_bool(skin, "skin")
    check_bool(tip_mass, "tip_mass")
    refinement = check_count(refinement, "refinement")
    if isinstance(element_nodes, (bool, np.bool_)) or element_nodes not in (2, 3):
        raise ValueError(f"element_nodes must be 2 or 3, got {element_nodes!r}")
    element_nodes = int(element_nodes)
    check_number(shear_stiffness, "shear_stiffness")
    if not isinstance(variant, str) or variant not in VARIANTS:
        raise ValueError(f'variant must be "pre" or "final", got {variant!r}')
    tag = "on" if skin else "off"
    if variant == "final":
        return _final_beam(tag, tip_mass, refinement, element_nodes, shear_stiffness)
    keypoints = _table("keypoints.csv")[:, 1:]
    stiffness = _table(f"stiffness_skin_{tag}.csv")
    inertia = _table(f"inertia_skin_{tag}.csv")
    per_segment = refinement * (element_nodes - 1)
    nodes, stacks = [keypoints[:1]], []
    for seg in range(keypoints.shape[0] - 1):
        t = np.linspace(0.0, 1.0, per_segment + 1)[1:, None]
        nodes.append(keypoints[seg] + t * (keypoints[seg + 1] - keypoints[seg]))
        stacks += [_section(stiffness[seg], shear_stiffness).stiffness] * refinement
    nodes = np.vstack(nodes)
    lumped = []
    for k, row in enumerate(inertia):
        # the table's products of inertia are the tensor's own entries (structures/data/pazy/README.md)
        lumped.append(lumped_mass_from_frame(k * per_segment, row[1], row[2:5], row[5:],
                                             frame="nastran", products="tensor"))
    if tip_mass:
        lumped.append(LumpedMass(nodes.shape[0] - 1, TIP_MASS, np.array([0.0, -TIP_MASS_OFFSET, 0.0])))
    return Beam.from_nodes(nodes, np.array(stacks), np.zeros((6, 6)), element_nodes, lumped)


def _final_beam(tag: str, tip_mass: bool, refinement: int, element_nodes: int,
                shear_stiffness: float) -> Beam:
    """The final wing's beam (arguments checked by ``pazy_beam``)."""
    keypoints = _final_rows("beam_keypoints.csv", "technion_final (skin on and skin off)")[:, 1:]
    stiffness = _final_rows("beam_stiffness.csv", f"technion_final_skin_{tag}")
    inertia = _final_rows("beam_inertia.csv", f"technion_final_skin_{tag}")
    per_segment = refinement * (element_nodes - 1)
    nodes, sections = [keypoints[:1]], []
    for seg in range(keypoints.shape[0] - 1):
        t = np.linspace(0.0, 1.0, per_segment + 1)[1:, None]
        nodes.append(keypoints[seg] + t * (keypoints[seg + 1] - keypoints[seg]))
        sections += [_section(stiffness[seg], shear_stiffness)] * refinement
    nodes = np.vstack(nodes)
    # (keypoint, mass, cgx, cgy, cgz, Ixx, Iyy, Izz, I21, I31, I32): CONM2 products, Nastran frame
    lumped = [lumped_mass_from_frame(k * per_segment, row[1], row[2:5], row[5:], frame="nastran",
                                     products="conm2")
              for k, row in enumerate(inertia)]
    if tip_mass:
        lumped.append(lumped_mass_from_frame(nodes.shape[0] - 1, FINAL_TIP_MASS, FINAL_TIP_MASS_OFFSET,
                                             frame="nastran"))
    return Beam.from_sections(nodes, sections, element_order=element_nodes - 1, lumped_masses=lumped)
