"""The Pazy wing's equivalent beam against the published AePW3 results."""

import dataclasses

import numpy as np
import pytest

import structures as st
from stability._reference import table
from stability.structural import bending_test, deformed_modes

MODE_NAMES = ["OOP1", "OOP2", "T1", "OOP3", "IP1"]


def _um_nast_frequencies(skin: bool) -> list[float]:
    """UM/NAST's unloaded frequencies (Hz), the model the beam data come from, from the shipped
    reference table stability/data/reference/pazy_modes_unloaded.csv (AePW3, Riso & Cesnik 2020
    data)."""
    rows = [r for r in table("pazy_modes_unloaded")
            if r["source"] == "UM/NAST" and r["skin"] == ("on" if skin else "off")]
    assert len(rows) == 1, rows
    return [float(rows[0][f"{name}_Hz"]) for name in MODE_NAMES]


@pytest.mark.parametrize("skin", [True, False])
def test_unloaded_modes_within_one_percent_of_um_nast(skin):
    beam = st.pazy_beam(skin=skin)
    m = st.modes(beam, None, n_modes=5)
    # UM/NAST, AePW3 (Riso & Cesnik 2020 data): OOP1, OOP2, T1, OOP3, IP1 in Hz
    np.testing.assert_allclose(m.frequencies_hz, _um_nast_frequencies(skin), rtol=0.01)
    assert st.classify(beam, m) == ["OOP", "OOP", "T", "OOP", "IP"]


def test_refined_pazy_beam_converges_to_the_continuum_values():
    """The data's own discretisation (15 elements) against the converged beam: OOP3 is the
    mode most sensitive to it (documented in docs/beam.md)."""
    coarse = st.modes(st.pazy_beam(skin=True), None, 5).frequencies_hz
    fine = st.modes(st.pazy_beam(skin=True, refinement=4, element_nodes=3), None, 5).frequencies_hz
    finer = st.modes(st.pazy_beam(skin=True, refinement=8, element_nodes=3), None, 5).frequencies_hz
    np.testing.assert_allclose(fine, finer, rtol=1e-5)  # converged
    # first two bending modes and torsion barely move; OOP3 drops 1-2 % with refinement
    np.testing.assert_allclose(fine[:3], coarse[:3], rtol=0.007)
    assert 0.01 < 1 - fine[3] / coarse[3] < 0.02


def test_total_mass_matches_data():
    # structures/data/pazy/README.md (shipped with the beam tables; no reference CSV has them):
    # total mass 0.3321 kg (skin on), 0.3285 kg (skin off); the optional tip mass is 10 g
    assert st.pazy_beam(skin=True).total_mass == pytest.approx(0.3321, abs=1e-4)
    assert st.pazy_beam(skin=False).total_mass == pytest.approx(0.3285, abs=1e-4)
    assert st.pazy_beam(skin=True, tip_mass=True).total_mass == pytest.approx(0.3321 + 0.010, abs=1e-4)


def test_bending_test_slope():
    beam = st.pazy_beam(skin=True)
    offset = (0.0, -(0.5 - st.pazy.ELASTIC_AXIS) * st.pazy.CHORD, 0.0)  # tip mass at mid-chord
    test = bending_test(beam, np.linspace(0.0, 1.0, 5), offset_B=offset)
    slope_cm = 100 * test.slope_m_per_kg
    # SHARPy, AePW3 bending test: -10.35 cm/kg (same beam data, gravity on). No shipped reference
    # table holds the bending-test slopes yet, so the published numbers stand here.
    assert slope_cm == pytest.approx(-10.35, rel=0.02)
    # Technion experiment: -10.98 cm/kg; the beam data are stiffer than the tested wing
    assert slope_cm == pytest.approx(-10.98, rel=0.08)
    # the response softens: the deflection per kg falls with mass (geometric stiffening of the
    # shortening projection); the curve to 3.5 kg is plotted by `aerowarp pazy`
    heavy = bending_test(beam, [0.0, 1.0, 3.5], offset_B=offset)
    per_kg = np.diff(heavy.tip_displacement) / np.diff(heavy.masses)
    assert abs(per_kg[1]) < abs(per_kg[0])


@pytest.mark.parametrize("skin", [True, False])
def test_deformed_modes_under_tip_follower_force(skin):
    beam = st.pazy_beam(skin=skin)
    d = deformed_modes(beam, np.linspace(0.0, 30.0, 11), n_modes=5)
    assert d.names == ["OOP", "OOP", "T", "OOP", "IP"]
    f = d.frequencies_hz
    span = beam.nodes[beam.tip_node, 1]
    assert d.tip_displacement[-1] / span > 0.45  # deep into the nonlinear range
    oop2, t1, ip1 = f[:, 1], f[:, 2], f[:, 4]
    # seed study Fig. 9: the first torsion frequency falls and crosses the second out-of-plane
    # bending mode; the first in-plane frequency drops
    assert np.all(np.diff(t1) < 0)
    assert t1[0] > oop2[0] and t1[-1] < oop2[-1]
    assert ip1[-1] < 0.7 * ip1[0]


def test_tip_mass_lowers_torsion():
    plain = st.modes(st.pazy_beam(skin=True), None, 5).frequencies_hz
    heavy = st.modes(st.pazy_beam(skin=True, tip_mass=True), None, 5).frequencies_hz
    assert heavy[2] < plain[2]  # 10 g at the trailing edge adds torsional inertia
    assert dataclasses.replace(st.pazy_beam(), lumped_masses=()).total_mass == 0.0
