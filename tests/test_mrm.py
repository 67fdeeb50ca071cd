"""The Modal Rotation Method's statics (stability.mrm) against the geometrically exact beam's
static aeroelastic equilibrium (stability.static_equilibrium) of the Pazy wing at 5 deg: the
same wing, lattice (M = 8, N = 30) and follower UVLM loads, the deformation from 8 or 16 linear
modes of the unloaded beam with modal-rotation kinematics.

Measured tip z, exact beam against MRM (16 modes; 8 modes):
20 m/s 0.02195 m (5e-7; 2.9e-5), 40 m/s 0.09637 m (2.8e-6; 4.5e-4), 60 m/s 0.22611 m, 41 % of
the span (2.1e-6; 2.5e-3). The linear superposition of the same modal coordinates puts the tip
4.2 % higher at 60 m/s and misses its 5.7 cm of foreshortening along the span.
"""

import numpy as np
import pytest

import stability
from stability.mrm import modal_rotation_shape


@pytest.fixture(scope="module")
def pazy():
    wing = stability.cases.pazy(skin=True, n_chord=8, n_span=30)
    return stability.AeroelasticModel(wing, 5.0)


@pytest.fixture(scope="module")
def at_60(pazy):
    return (stability.static_equilibrium(pazy, 60.0, 1.225),
            {n: stability.modal_rotation_equilibrium(pazy, 60.0, 1.225, n_modes=n) for n in (8, 16)})


def test_small_deflection_agrees_with_the_exact_beam(pazy):
    # the issue: within 1 % at 20 m/s (tip 4 % of the span); measured 5e-7 (16 modes), 2.9e-5 (8)
    exact = stability.static_equilibrium(pazy, 20.0, 1.225)
    mrm = stability.modal_rotation_equilibrium(pazy, 20.0, 1.225, n_modes=16)
    assert exact.tip_displacement[2] == pytest.approx(0.0220, abs=2e-4)
    assert mrm.tip_displacement[2] == pytest.approx(exact.tip_displacement[2], rel=0.01)
    np.testing.assert_allclose(mrm.tip_displacement, exact.tip_displacement, atol=1e-4 * exact.tip_displacement[2])
    assert mrm.lift == pytest.approx(exact.lift, rel=1e-3)


def test_large_deflection(pazy, at_60):
    """At 60 m/s (tip 41 % of the span) the MRM still follows the exact beam: 16 modes within
    1e-4 of the tip z (measured 2.1e-6), 8 modes within 1 % (measured 2.5e-3, 90 times its
    2.9e-5 at 20 m/s: the truncation's error grows with the deflection), the foreshortening (tip
    y) within 1 %; the linear superposition of the same coordinates is 4.2 % high and has none."""
    exact, mrm = at_60
    z = exact.tip_displacement[2]
    assert z == pytest.approx(0.226, abs=2e-3)
    assert mrm[16].tip_displacement[2] == pytest.approx(z, rel=1e-4)
    assert mrm[8].tip_displacement[2] == pytest.approx(z, rel=0.01)
    assert abs(mrm[8].tip_displacement[2] / z - 1) > 1e-3
    assert mrm[16].tip_displacement[1] == pytest.approx(exact.tip_displacement[1], rel=0.01)
    assert exact.tip_displacement[1] < -0.05
    linear = mrm[16].linear_displacements[-1]
    assert linear[2] / z - 1 == pytest.approx(0.042, abs=0.005)
    assert abs(linear[1]) < 1e-6


def test_kinematics_are_the_linear_modes_to_first_order_and_rigid_in_rotation(pazy):
    """The MRM shape of small coordinates is the linear superposition (first order), and the
    segments keep their lengths under any coordinates of bending modes (no stretch: the
    relative rotations turn them)."""
    beam = pazy.beam
    structure = stability.linear.ModalStructure.build(beam, stability.model.st.BeamState.undeformed(beam),
                                                      pazy.strips, None, n_modes=4)
    shapes = np.zeros((beam.n_dof, 4))
    shapes[beam.free_dofs] = structure.shapes
    xi = np.array([1e-3, -2e-3, 1.5e-3, 1e-3])
    errors = [np.abs(modal_rotation_shape(beam, shapes, s * xi) - shapes @ (s * xi)).max() for s in (1.0, 0.1)]
    assert errors[0] / errors[1] == pytest.approx(100.0, rel=0.05)       # the difference is second order
    q = modal_rotation_shape(beam, shapes, np.array([0.3, 0.0, 0.0, 0.0])).reshape(-1, 6)
    lin = (shapes[:, 0] * 0.3).reshape(-1, 6)
    length = lambda x: np.linalg.norm(np.diff(beam.nodes + x, axis=0), axis=1).sum()  # noqa: E731
    assert length(q[:, :3]) == pytest.approx(length(0 * lin[:, :3]), rel=1e-4)    # bending: no stretch
    assert length(lin[:, :3]) > 1.01 * length(0 * lin[:, :3])                        # linear: stretched


def test_result_as_data(at_60, tmp_path):
    _, mrm = at_60
    ds = mrm[8].to_xarray()
    assert ds["modal_coordinates"].dims == ("mode",) and ds.attrs["kind"] == "modal_rotation_equilibrium"
    back = stability.load(mrm[8].save(tmp_path / "mrm.nc"))
    np.testing.assert_array_equal(back["tip_displacement"].values, mrm[8].tip_displacement)


def test_flutter_about_the_mrm_shape(pazy):
    """The Pazy's low-speed ("hump") flutter at 5 deg, which only the deflected wing has. The
    state space about each exact equilibrium (16 modes; speeds 40, 42, 44, 48, 50 m/s): onset
    42.13 m/s, 33.99 Hz, restabilisation 49.49 m/s. On the MRM's shapes with the linear modes
    rotated by the deformation, the p-k method:

    - with the beam's tangent on the rotated modes and the GAFs about the MRM lattice: onset
      42.13 m/s, 34.01 Hz, restabilisation 49.46 m/s (measured; within 1 % asserted: the same
      physics in another basis);
    - in the MRM's own approximation (the linear modes' stiffness, the undeformed wing's GAFs):
      no crossing, the torsion mode's damping ratio stays near 0.010 (measured 0.0101 to 0.0106)
      where the state space's falls to -0.016: the MRM's potential lacks the geometric stiffness
      of the internal forces its modes do not carry, which turns the deflected wing's torsion
      (41 Hz at 40 m/s against the deformed beam's 35.6) onto the bending mode.
    """
    speeds = np.array([40.0, 42.0, 44.0, 48.0, 50.0])
    reference = stability.flutter_sweep(pazy, speeds, 1.225, deformed=True, n_modes=16)
    kinds = [(e.kind, e.mode) for e in reference.onsets]
    assert kinds == [("onset", 2), ("restabilisation", 2)]
    full = stability.modal_rotation_flutter(pazy, speeds, 1.225, n_modes=16, beam_tangent=True,
                                            deformed_lattice=True)
    assert [(e.kind, e.mode) for e in full.onsets] == kinds
    for got, ref in zip(full.onsets, reference.onsets):
        assert got.speed == pytest.approx(ref.speed, rel=0.01)
        assert got.frequency_hz == pytest.approx(ref.frequency_hz, rel=0.01)
        assert got.tip_deflection == pytest.approx(ref.tip_deflection, rel=0.01)
    approximation = stability.modal_rotation_flutter(pazy, speeds, 1.225, n_modes=16)
    assert approximation.onsets == []
    torsion = approximation.mode_types.index("T1")
    assert np.all(approximation.damping[:, torsion] > 0.009)


def test_bad_inputs(pazy):
    with pytest.raises(ValueError, match="n_modes must be a positive integer"):
        stability.modal_rotation_equilibrium(pazy, 20.0, n_modes=0)
    with pytest.raises(TypeError, match="unexpected keyword"):
        stability.modal_rotation_equilibrium(pazy, 20.0, n_mode=8)
    with pytest.raises(ValueError, match="velocity"):
        stability.modal_rotation_equilibrium(pazy, -20.0)
    with pytest.raises(ValueError, match="method 'k' has no root"):
        stability.modal_rotation_flutter(pazy, [20.0, 30.0], method="k")
    eq = stability.modal_rotation_equilibrium(pazy, 20.0, n_modes=4)
    with pytest.raises(ValueError, match="needs its modal basis"):
        stability.generalized_aero_forces(pazy, 4, [0.0, 0.1], equilibrium=eq)
