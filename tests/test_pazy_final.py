"""The final, tunnel-tested Pazy wing (structures.pazy_beam(variant="final"), cases.pazy(variant="final")).

Reference numbers come from the shipped tables (structures/data/pazy_final, source and frame in its
README), read here independently of structures.pazy: the total masses of model_parameters.csv, and
a beam rebuilt from the tables through the public Section.from_4x4 / lumped_mass_from_frame /
Beam.from_sections path (the issue's consistency check of the data against the builder).
"""

import csv
from importlib import resources

import numpy as np
import pytest

import stability
import structures as st
from stability import cases

SHEAR = 1.0e7  # N, pazy_beam's documented shear_stiffness default (the data are shear-rigid)


def _rows(name):
    text = resources.files("structures").joinpath("data", "pazy_final", name).read_text()
    return list(csv.DictReader(text.splitlines()))


def _parameter(start, variant=None):
    values = [float(r["value"]) for r in _rows("model_parameters.csv")
              if r["parameter"].startswith(start) and variant in (None, r["variant"])]
    assert len(values) == 1, (start, variant, values)
    return values[0]


def _independent_beam(skin, tip_mass):
    tag = f"technion_final_skin_{'on' if skin else 'off'}"
    nodes = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])]
                      for r in _rows("beam_keypoints.csv") if r["variant"].startswith("technion_final")])
    sections = []
    for r in (r for r in _rows("beam_stiffness.csv") if r["variant"] == tag):
        k = [float(v) for v in list(r.values())[2:12]]  # K11 K22 K33 K44 K12 K13 K14 K23 K24 K34
        k4 = np.array([[k[0], k[4], k[5], k[6]], [k[4], k[1], k[7], k[8]],
                       [k[5], k[7], k[2], k[9]], [k[6], k[8], k[9], k[3]]])
        sections.append(st.Section.from_4x4(k4, shear=SHEAR))
    lumped = []
    for r in (r for r in _rows("beam_inertia.csv") if r["variant"] == tag):
        values = [float(v) for v in list(r.values())[2:12]]
        lumped.append(st.lumped_mass_from_frame(int(r["keypoint"]) - 1, values[0], values[1:4], values[4:],
                                                frame="nastran", products="conm2"))
    if tip_mass:
        axis_x = _parameter("reference (beam) axis x-position from LE")
        offset = (_parameter("TE tip mass position x") - axis_x,
                  _parameter("TE tip mass position y") - _parameter("root offset of beam origin") - nodes[-1, 1],
                  _parameter("TE tip mass position z"))
        lumped.append(st.lumped_mass_from_frame(len(nodes) - 1, _parameter("optional TE tip mass"), offset,
                                                frame="nastran"))
    return st.Beam.from_sections(nodes, sections, element_order=1, lumped_masses=lumped)


@pytest.mark.parametrize("skin", [True, False])
def test_total_mass_is_the_tables_sum(skin):
    total = _parameter("total beam mass", f"technion_final_skin_{'on' if skin else 'off'}")
    assert total == pytest.approx(0.3565955 if skin else 0.3473298, abs=1e-7)  # README's totals
    assert st.pazy_beam(skin=skin, variant="final").total_mass == pytest.approx(total, rel=1e-9)
    with_tip = st.pazy_beam(skin=skin, tip_mass=True, variant="final").total_mass
    assert with_tip == pytest.approx(total + _parameter("optional TE tip mass"), rel=1e-9)
    if skin:  # the FEM's total with the trailing-edge mass
        assert with_tip == pytest.approx(_parameter("GFEM total mass with 10 g TE mass"), abs=1e-7)  # 7 digits


@pytest.mark.parametrize("tip_mass", [False, True])
@pytest.mark.parametrize("skin", [True, False])
def test_unloaded_modes_are_ordered_in_their_families_and_match_an_independent_build(skin, tip_mass):
    beam = st.pazy_beam(skin=skin, tip_mass=tip_mass, variant="final")
    modes = st.modes(beam, None, n_modes=5)
    f = modes.frequencies_hz
    assert np.all(np.isfinite(f)) and np.all(np.diff(f) > 0)
    assert st.classify(beam, modes) == ["OOP", "OOP", "T", "OOP", "IP"]  # OOP1 < OOP2 < T1 < OOP3 < IP1
    assert 3.5 < f[0] < 5.0  # a few Hz, as the pre-Pazy wing's 4.4-4.7 Hz
    ref = st.modes(_independent_beam(skin, tip_mass), None, n_modes=5).frequencies_hz
    np.testing.assert_allclose(f, ref, rtol=5e-3)


def test_final_wing_planform_comes_from_its_tables():
    wing = cases.pazy(variant="final")
    np.testing.assert_allclose(wing.chord, _parameter("chord (GFEM"), rtol=1e-12)
    assert wing.elastic_axis * wing.chord[0] == pytest.approx(_parameter("reference (beam) axis x-position"))
    assert wing.beam.nodes[-1, 1] == pytest.approx(_parameter("semispan_beam"), rel=1e-9)
    assert (wing.n_chord, wing.n_span) == (cases.pazy().n_chord, cases.pazy().n_span)


@pytest.mark.parametrize("skin", [True, False])
def test_static_equilibrium_is_close_to_the_pre_pazy_wing(skin):
    """30 m/s, 5 deg, 1.225 kg/m^3, no gravity, 30 spanwise panels: the final wing's tip rises
    0.0552 m skin on and 0.0578 m skin off, the pre-Pazy wing's 0.0516 m and 0.0586 m (+7 % and
    -1.4 %): the final wing is a little softer in bending with the skin on (OOP1 4.19 against
    4.68 Hz) and carries more mass; 15 % bounds the difference."""
    tips = []
    for variant in ("pre", "final"):
        eq = stability.static_equilibrium(cases.pazy(variant=variant, skin=skin, n_span=30), velocity=30.0,
                                          density=1.225, alpha_deg=5.0, gravity=False)
        assert np.all(np.isfinite(eq.tip_displacement))
        tips.append(eq.tip_displacement[2])
    pre, final = tips
    assert final > 0.03
    assert final == pytest.approx(pre, rel=0.15)


def test_wrong_variant_is_refused():
    with pytest.raises(ValueError, match=r"variant must be \"pre\" or \"final\", got 'Final'"):
        st.pazy_beam(variant="Final")
    with pytest.raises(ValueError, match="variant"):
        cases.pazy(variant="tudelft")
    with pytest.raises(ValueError, match="variant"):
        st.pazy_beam(variant=None)
