"""Frequency-domain flutter (stability.frequency_domain): the k, p-k and g-methods on the UVLM's
GAFs against the state-space eigen-analysis of the same model (same modes, same lattice, same
wake), the deformed-equilibrium table, the result's shape and V-g tables, GAFs from a file, and
the bad inputs.

The state-space references are :func:`stability.flutter_sweep` of the undeformed wing with its
events bisected to 0.02 m/s (``refine=True``); the frequency-domain sweeps use 0.25 m/s steps.
At an onset (zero damping) the three methods solve the same harmonic equation as the state
space, so they agree to the GAF spline's and the interpolation's accuracy; the issue asks 1 %
(p-k, g) and 3 % (k).
"""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import stability
from stability.flutter import plot_vg, select_structural_modes


def _state_space(wing, speeds, density, n_modes):
    return stability.flutter_sweep(wing, speeds, density=density, alpha_deg=0.0, deformed=False, n_modes=n_modes,
                                   refine=True, refine_tol=0.02)


@pytest.fixture(scope="module")
def goland():
    """Goland wing, 8 elements, M = 8, N = 8 (half span, symmetry plane), 10-chord wake, 6 modes,
    rho = 1.02 (SHARPy's case; tests/test_flutter.py has the fine lattice)."""
    wing = stability.cases.goland(n_elements=8, n_chord=8, n_span=8, wake_length_chords=10.0)
    speeds = np.arange(140.0, 170.01, 0.25)
    pk = stability.frequency_domain_flutter(wing, speeds, 1.02, method="pk", n_modes=6)
    reference = _state_space(wing, np.arange(140.0, 171.0, 5.0), 1.02, 6)
    return wing, speeds, pk, reference


@pytest.fixture(scope="module")
def pazy():
    """The coarse Pazy of the ROM tests: M = 8, N = 15, 10-chord wake, 8 modes, 0 deg."""
    wing = stability.cases.pazy(skin=True, n_chord=8, n_span=15, wake_length_chords=10.0)
    gaf = stability.generalized_aero_forces(wing, 8, speed_range=(50.0, 80.0))
    reference = _state_space(wing, np.arange(50.0, 81.0, 5.0), 1.225, 8)
    return wing, gaf, reference


# Goland, measured: state space 153.145 m/s, 11.722 Hz; p-k 153.153, g 153.153, k 153.149 m/s
# (0.006 %, 0.006 %, 0.002 %), 11.734 Hz (0.10 %: the state space's trapezoidal structure warps
# its frequencies by about (omega dt)^2 / 12, 0.24 % at this omega dt of 0.17)
@pytest.mark.parametrize("method,tol", [("pk", 0.01), ("g", 0.01), ("k", 0.03)])
def test_goland_onset_matches_the_state_space(goland, method, tol):
    wing, speeds, pk, reference = goland
    res = pk if method == "pk" else stability.frequency_domain_flutter(None, speeds, 1.02, method=method,
                                                                       gafs=pk.gaf)
    assert reference.flutter_speed == pytest.approx(153.1, abs=0.5)        # the model's own onset
    assert res.flutter_speed == pytest.approx(reference.flutter_speed, rel=tol)
    assert res.flutter_frequency_hz == pytest.approx(reference.flutter_frequency_hz, rel=tol)
    assert [e.kind for e in res.onsets] == ["onset"]
    assert res.onsets[0].mode == reference.onsets[0].mode == 1


# Pazy, measured: state space 61.752 m/s, 36.990 Hz; p-k 61.755, g 61.755, k 61.754 m/s
# (0.005 %, 0.005 %, 0.0025 %), 36.996 Hz (0.017 %)
@pytest.mark.parametrize("method,tol", [("pk", 0.01), ("g", 0.01), ("k", 0.03)])
def test_pazy_onset_matches_the_state_space(pazy, method, tol):
    wing, gaf, reference = pazy
    res = stability.frequency_domain_flutter(None, np.arange(50.0, 80.01, 0.25), 1.225, method=method, gafs=gaf)
    assert res.flutter_speed == pytest.approx(reference.flutter_speed, rel=tol)
    assert res.flutter_frequency_hz == pytest.approx(reference.flutter_frequency_hz, rel=tol)
    # the same mode, a torsion mode by its shape in both
    assert res.mode_types[res.onsets[0].mode] == reference.mode_types[reference.onsets[0].mode] == "T1"


def test_light_hale_wing_onset_matches_the_state_space():
    """The HALE wing at 20 km (mass ratio about 11: apparent mass and unsteady aerodynamics
    weigh far more than on the Pazy), M = 8, N = 32, 10-chord wake, 8 modes. Measured: state
    space 28.55 m/s, 3.95 Hz; p-k, g and k 28.53 m/s, 3.96 Hz (0.07 %)."""
    wing = stability.cases.hale(n_chord=8, n_span=32, wake_length_chords=10.0)
    rho = stability.cases.HALE_DENSITY
    reference = _state_space(wing, np.arange(20.0, 41.0, 4.0), rho, 8)
    speeds = np.arange(20.0, 40.01, 0.25)
    pk = stability.frequency_domain_flutter(wing, speeds, rho, method="pk", n_modes=8)
    for res in (pk, *(stability.frequency_domain_flutter(None, speeds, rho, method=m, gafs=pk.gaf) for m in "gk")):
        tol = 0.03 if res.method == "k" else 0.01
        assert res.flutter_speed == pytest.approx(reference.flutter_speed, rel=tol)
        assert res.flutter_frequency_hz == pytest.approx(reference.flutter_frequency_hz, rel=tol)


def test_deformed_table_gives_the_state_space_roots(pazy):
    """About the static equilibrium of the Pazy at 5 deg and 55 m/s (tip 0.19 m up): the g-method
    roots at 55 m/s on the GAFs of that equilibrium (its load stiffness in the modal stiffness)
    against the state-space eigenvalues of ``linear_model`` there, mapped back through the
    trapezoidal rule of its structure (``(2/dt) tanh(lambda dt / 2)``: the state space's
    frequencies are warped by about (omega dt)^2 / 12, 1.4 % at the 8th mode). Measured: all 8
    within 4.4e-4 of |lambda| (the largest at the heavily damped first bending mode, zeta 0.28,
    where the damping perturbation is first order); p-k within 2.6e-3 there (its damping is
    zero-th order off the axis), 2.9e-4 elsewhere."""
    wing, _, _ = pazy
    model = stability.AeroelasticModel(wing, 5.0)
    eq = stability.static_equilibrium(model, 55.0, 1.225)
    gaf = stability.generalized_aero_forces(model, 8, speed_range=(40.0, 70.0), equilibrium=eq)
    assert gaf.attrs["deformed"] and gaf.attrs["tip_deflection"] == pytest.approx(eq.tip_displacement[2])
    lin = stability.linear_model(model, 55.0, 1.225, equilibrium=eq, n_modes=8)
    lam, vec = lin.system.eigen()
    idx = select_structural_modes(lam, vec, slice(lin.system.n_aero, lin.system.n_aero + 16), 8)
    dt = lin.system.dt
    reference = (2 / dt) * np.tanh(lam[idx] * dt / 2)
    g = stability.frequency_domain_flutter(None, [55.0, 55.5], 1.225, method="g", gafs=gaf)
    pk = stability.frequency_domain_flutter(None, [55.0, 55.5], 1.225, method="pk", gafs=gaf)
    assert np.max(np.abs(g.tracked[0] - reference) / np.abs(reference)) < 1e-3
    pk_error = np.abs(pk.tracked[0] - reference) / np.abs(reference)
    assert pk_error[0] < 1e-2 and np.max(pk_error[1:]) < 1e-3
    assert np.all(g.tip_deflection == pytest.approx(eq.tip_displacement[2]))


def test_result_is_a_flutter_result_with_vg_tables(goland, tmp_path):
    _, speeds, pk, _ = goland
    assert isinstance(pk, stability.FlutterResult) and isinstance(pk, stability.FrequencyDomainResult)
    n_v, n = pk.damping.shape
    assert (n_v, n) == (speeds.size, 6) and pk.tracked.shape == (n_v, n) and pk.reduced_frequency.shape == (n_v, n)
    # k = omega b / V of each root
    np.testing.assert_allclose(pk.reduced_frequency, pk.tracked.imag * pk.gaf.semichord / speeds[:, None],
                               rtol=1e-6)
    # Nastran's g = 2 Re(p) / Im(p) = -2 zeta / sqrt(1 - zeta^2): positive unstable
    np.testing.assert_allclose(pk.g, -2 * pk.damping / np.sqrt(1 - pk.damping ** 2), rtol=1e-9, atol=1e-15)
    table = pk.vg_table()
    assert list(table.columns) == ["velocity", "mode", "label", "reduced_frequency", "frequency_hz", "zeta", "g",
                                   "real_part"]
    assert len(table) == n_v * n
    one = stability.vg_table(pk, mode=1)
    onset = pk.onsets[0]
    assert np.interp(onset.speed, one.velocity, one.g) == pytest.approx(0.0, abs=1e-4)
    assert one.g.iloc[-1] > 0 > one.g.iloc[0]
    # the state space's result has the same table (no reduced frequencies)
    assert np.isnan(stability.vg_table(goland[3]).reduced_frequency).all()
    plot_vg(pk)
    ds = pk.to_xarray()
    assert ds.attrs["method"] == "pk" and ds["g"].dims == ("velocity", "mode")
    path = pk.save(tmp_path / "pk.nc")
    assert stability.load(path)["reduced_frequency"].shape == (n_v, n)


def test_gafs_from_a_file_give_the_same_onset(pazy, tmp_path):
    """A table written in the documented npz layout (as from another code: no shapes, no
    labels) and read back gives the same p-k onset."""
    _, gaf, _ = pazy
    path = tmp_path / "external.npz"
    np.savez(path, reduced_frequencies=gaf.k, q_hh_real=gaf.q_hh.real, q_hh_imag=gaf.q_hh.imag,
             semichord=gaf.semichord, frequencies_hz=gaf.frequencies_hz, masses=gaf.masses)
    external = stability.read_gaf(path)
    speeds = np.arange(55.0, 70.01, 0.5)
    a = stability.frequency_domain_flutter(None, speeds, 1.225, gafs=gaf)
    b = stability.frequency_domain_flutter(None, speeds, 1.225, gafs=external)
    assert b.flutter_speed == pytest.approx(a.flutter_speed, rel=1e-9)
    assert b.mode_shares is None and b.mode_types[0] == "mode 0"


def test_bad_inputs(pazy):
    _, gaf, _ = pazy
    speeds = [60.0, 61.0]
    with pytest.raises(ValueError, match="method must be one of"):
        stability.frequency_domain_flutter(None, speeds, method="pkng", gafs=gaf)
    with pytest.raises(ValueError, match="cannot be used with gafs="):
        stability.frequency_domain_flutter(None, speeds, gafs=gaf, n_modes=4)
    with pytest.raises(ValueError, match="velocities must be an increasing"):
        stability.frequency_domain_flutter(None, [61.0, 60.0], gafs=gaf)
    with pytest.raises(ValueError, match="give a wing or a GAF table"):
        stability.frequency_domain_flutter(None, speeds)
    with pytest.raises(ValueError, match="n_tracked must be in 1..8"):
        stability.frequency_domain_flutter(None, speeds, gafs=gaf, n_tracked=9)
    with pytest.raises(TypeError, match="gafs must be a stability.GAF"):
        stability.frequency_domain_flutter(None, speeds, gafs=gaf.q_hh)
    # a table that stops short of the modes' reduced frequencies at 20 m/s
    with pytest.raises(ValueError, match=r"p-k at 20 m/s: mode \d needs k = .*outside the GAF table"):
        stability.frequency_domain_flutter(None, [20.0, 21.0], gafs=gaf)
