"""The Pazy wing's equivalent beam (Riso & Cesnik 2020 distributions, AePW3 "Pre-Pazy" stage).

The tables ship in ``structures/data/pazy`` (its README gives their source, frame and units).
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

from importlib import resources

import numpy as np

from ._validate import check_bool, check_count, check_number
from .beam import Beam
from .sections import LumpedMass, Section, lumped_mass_from_frame

__all__ = ["pazy_beam", "CHORD", "ELASTIC_AXIS", "TIP_MASS", "TIP_MASS_OFFSET"]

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


def _stiffness_6x6(row: np.ndarray, shear: float) -> np.ndarray:
    """The 6x6 stiffness of a table row (Element, K11, K22, K33, K44, K12, K13, K14, K23, K24, K34)."""
    k11, k22, k33, k44, k12, k13, k14, k23, k24, k34 = row[1:]
    k4 = np.array([
        [k11, k12, k13, k14],
        [k12, k22, k23, k24],
        [k13, k23, k33, k34],
        [k14, k24, k34, k44],
    ])
    return Section.from_4x4(k4, shear=shear).stiffness


def pazy_beam(
    skin: bool = True,
    tip_mass: bool = False,
    refinement: int = 1,
    element_nodes: int = 2,
    shear_stiffness: float = 1.0e7,
) -> Beam:
    """The Pazy wing beam along +y, clamped at the root, lumped masses at the 16 keypoints.

    The default, one two-node element per data segment, is the discrete model the equivalent-beam
    data were identified on (UM/NAST: 15 constant-strain elements with the masses at their 16 end
    points); it reproduces UM/NAST's frequencies. Refining (``refinement > 1`` or three-node
    elements) converges to the continuum beam with those piecewise-constant properties and point
    masses, whose third out-of-plane frequency is about 1.4 % lower (see docs/beam.md).

    Parameters
    ----------
    skin : bool
        The skin-on (True) or skin-off (False) distributions.
    tip_mass : bool
        Add the 10 g trailing-edge tip mass (point mass, no inertia).
    refinement : int
        Elements per data segment (the data has 15 segments of constant stiffness), >= 1.
    element_nodes : int
        2 or 3 nodes per element.
    shear_stiffness : float
        N, both transverse shears, positive; the data has none (shear-rigid section).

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
    tag = "on" if skin else "off"
    keypoints = _table("keypoints.csv")[:, 1:]
    stiffness = _table(f"stiffness_skin_{tag}.csv")
    inertia = _table(f"inertia_skin_{tag}.csv")
    per_segment = refinement * (element_nodes - 1)
    nodes, stacks = [keypoints[:1]], []
    for seg in range(keypoints.shape[0] - 1):
        t = np.linspace(0.0, 1.0, per_segment + 1)[1:, None]
        nodes.append(keypoints[seg] + t * (keypoints[seg + 1] - keypoints[seg]))
        stacks += [_stiffness_6x6(stiffness[seg], shear_stiffness)] * refinement
    nodes = np.vstack(nodes)
    lumped = []
    for k, row in enumerate(inertia):
        # the table's products of inertia are the tensor's own entries (structures/data/pazy/README.md)
        lumped.append(lumped_mass_from_frame(k * per_segment, row[1], row[2:5], row[5:],
                                             frame="nastran", products="tensor"))
    if tip_mass:
        lumped.append(LumpedMass(nodes.shape[0] - 1, TIP_MASS, np.array([0.0, -TIP_MASS_OFFSET, 0.0])))
    return Beam.from_nodes(nodes, np.array(stacks), np.zeros((6, 6)), element_nodes, lumped)
