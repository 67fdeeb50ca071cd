"""Generalised aerodynamic forces from the linear UVLM (stability.gaf): a 2-D typical section
against Theodorsen, the spline in k, Roger's rational-function approximation, the GAF files and
the bad inputs.

The 2-D section is the aspect-ratio-1000 strip of tests/test_aero_unsteady.py (semi-span 500
chords with the symmetry plane, 4 wide spanwise panels) moving in rigid plunge and pitch: a
``ModalBasis`` given from outside (the path of a user's FEM modes), so the GAFs are the
generalised lift and moment per dynamic pressure. The three-dimensional cases use the coarse
Pazy wing of the ROM tests (M = 8, N = 15, 10-chord wake, 8 modes).
"""

import numpy as np
import pytest

import stability
from _aero_helpers import sears, theodorsen
from stability.gaf import auto_reduced_frequencies

SPAN, CHORD, EA = 500.0, 1.0, 0.35          # m, m, chord fraction (a = 2 EA - 1 = -0.3)


def _theodorsen_gafs(k: float, a: float, b: float) -> np.ndarray:
    """Theodorsen's lift and moment about the elastic axis (h up, alpha nose up, exp(i omega t))
    per dynamic pressure on the span, [[L_h, L_alpha], [M_h, M_alpha]] (Bisplinghoff, Ashley &
    Halfman 1955, sec. 5-6, with h turned up)."""
    c = theodorsen(k)
    l_h = 2 * np.pi * k ** 2 - 4 * np.pi * 1j * k * c
    l_a = 2 * np.pi * b * (1j * k + a * k ** 2) + 4 * np.pi * b * c * (1 + (0.5 - a) * 1j * k)
    m_h = 2 * np.pi * b * a * k ** 2 - 4 * np.pi * b * (a + 0.5) * c * 1j * k
    m_a = (2 * np.pi * b ** 2 * (-(0.5 - a) * 1j * k + (1 / 8 + a ** 2) * k ** 2)
           + 4 * np.pi * b ** 2 * (a + 0.5) * c * (1 + (0.5 - a) * 1j * k))
    return SPAN * np.array([[l_h, l_a], [m_h, m_a]])


def _strip(n_chord: int) -> stability.WingModel:
    return stability.WingModel.uniform(semi_span=SPAN, chord=CHORD, elastic_axis=EA, cg=EA, mass_per_length=1.0,
                                       torsional_inertia=0.01, EI_flap=1e6, GJ=1e6, EI_edge=1e8, n_elements=2,
                                       n_chord=n_chord, n_span=4, wake_length_chords=30.0)


def _rigid_basis(wing) -> stability.ModalBasis:
    """Plunge (1 m up) and pitch (1 rad nose up, about +y through the reference line) of every node."""
    shapes = np.zeros((wing.beam.n_nodes, 6, 2))
    shapes[:, 2, 0] = 1.0
    shapes[:, 4, 1] = 1.0
    return stability.ModalBasis([1.0, 2.0], shapes)


@pytest.fixture(scope="module")
def strip_tables():
    out = {}
    for m in (16, 32):
        wing = _strip(m)
        out[m] = stability.generalized_aero_forces(wing, _rigid_basis(wing), [0.0, 0.1, 0.5])
    return out


@pytest.fixture(scope="module")
def pazy():
    wing = stability.cases.pazy(skin=True, n_chord=8, n_span=15, wake_length_chords=10.0)
    return wing, stability.generalized_aero_forces(wing, 8, speed_range=(50.0, 80.0))


@pytest.mark.parametrize("k", [0.1, 0.5])
def test_strip_lift_gafs_against_theodorsen(strip_tables, k):
    # Theodorsen, exact: C(0.1) = 0.8319 - 0.1723i, C(0.5) = 0.5979 - 0.1507i (REFERENCES.md)
    assert theodorsen(0.1) == pytest.approx(0.8319 - 0.1723j, abs=1e-4)
    assert theodorsen(0.5) == pytest.approx(0.5979 - 0.1507j, abs=1e-4)
    gaf = strip_tables[16]
    i = int(np.flatnonzero(gaf.k == k)[0])
    ref = _theodorsen_gafs(k, 2 * EA - 1, CHORD / 2)
    # M = 16, 30-chord wake: the lift per plunge and per pitch within 0.5 % at k = 0.1 and
    # 2.7 % at k = 0.5 (measured 0.44 %, 0.44 %; 2.65 %, 2.46 %): 3 % of each complex entry
    errors = np.abs(gaf.q_hh[i, 0] - ref[0]) / np.abs(ref[0])
    assert np.all(errors < 0.03), errors


@pytest.mark.parametrize("k", [0.1, 0.5])
def test_strip_moment_gafs_converge_to_theodorsen(strip_tables, k):
    """The moments about the elastic axis converge at first order in the chordwise panels (the
    lumping of the unsteady force on the rings' vertices: an arm error of a fraction of a panel):
    at k = 0.5 the errors are 14 %, 6.8 % and 3.4 % (M_h) for M = 16, 32, 64. The Richardson
    extrapolation of M = 16 and 32 (first order: 2 Q_32 - Q_16) is Theodorsen's within 1 %."""
    i = int(np.flatnonzero(strip_tables[16].k == k)[0])
    ref = _theodorsen_gafs(k, 2 * EA - 1, CHORD / 2)
    q16, q32 = strip_tables[16].q_hh[i], strip_tables[32].q_hh[i]
    e16, e32 = (np.abs(q[1] - ref[1]) / np.abs(ref[1]) for q in (q16, q32))
    # first order: the error halves with the panel size (ratios measured 1.9 to 2.05)
    assert np.all((e16 / e32 > 1.8) & (e16 / e32 < 2.2)), e16 / e32
    extrapolated = 2 * q32 - q16
    errors = np.abs(extrapolated - ref) / np.abs(ref)
    assert np.all(errors < 0.01), errors


@pytest.mark.slow
def test_strip_gafs_within_3_percent_of_theodorsen_at_128_panels():
    """Lift and moment GAFs of the strip with 128 chordwise panels against Theodorsen's at
    k = 0.1 and 0.5, within 3 % of each complex entry (the issue's 2-D check). The moments
    converge at first order (the test above), so they need the fine lattice: at M = 16 they are
    4.3 % and 14 % off at k = 0.1 and 0.5, at M = 64 1.2 % and 3.4 %."""
    wing = _strip(128)
    gaf = stability.generalized_aero_forces(wing, _rigid_basis(wing), [0.1, 0.5])
    for i, k in enumerate((0.1, 0.5)):
        ref = _theodorsen_gafs(k, 2 * EA - 1, CHORD / 2)
        errors = np.abs(gaf.q_hh[i] - ref) / np.abs(ref)
        # measured: k = 0.1: lift 0.14 %, 0.14 %, moment 0.69 %, 0.66 %; k = 0.5: lift 0.34 %,
        # 0.32 %, moment 1.71 %, 1.21 %
        assert np.all(errors < 0.03), (k, errors)


def test_strip_steady_gafs(strip_tables):
    """k = 0: no pure-plunge force, and the steady lift acts at the quarter chord (the moment
    about the elastic axis is the lift times 0.1 chord within 0.1 %, measured 0.03 %); the lift
    slope is 2 pi less the 30-chord wake's starting vortex (its downwash c / (2 d) of the
    incidence: 1.67 %) within 1 % (measured 1.65 % below 2 pi)."""
    q = strip_tables[16].q_hh[0]
    lift, moment = q[0, 1].real, q[1, 1].real
    assert abs(q[0, 0]) < 1e-8 * abs(lift) and abs(q[1, 0]) < 1e-8 * abs(lift)
    assert moment / lift == pytest.approx((EA - 0.25) * CHORD, rel=1e-3)
    assert lift / (SPAN * 2 * np.pi * CHORD) == pytest.approx(1 - 1 / 60, abs=0.01)


def test_spline_interpolates_between_the_tabulated_points(pazy):
    """The spline through the 20 automatic points against the UVLM's own GAFs at the midpoints
    between them (log midpoints): within 1 % of each matrix's norm (measured 0.1 % at most)."""
    wing, gaf = pazy
    np.testing.assert_allclose(gaf.at(gaf.k[5]), gaf.q_hh[5], rtol=1e-12, atol=1e-14)
    mids = np.sqrt(gaf.k[2:-1] * gaf.k[3:])[::4]
    direct = stability.generalized_aero_forces(wing, 8, mids)
    error = np.linalg.norm(gaf.at(mids) - direct.q_hh, axis=(1, 2)) / np.linalg.norm(direct.q_hh, axis=(1, 2))
    assert error.max() < 0.01, error
    # the derivative in k by the spline, against a central difference of the table's spline
    k0, h = gaf.k[8], 1e-6
    np.testing.assert_allclose(gaf.at(k0, 1), (gaf.at(k0 + h) - gaf.at(k0 - h)) / (2 * h), rtol=1e-5,
                               atol=1e-6 * np.abs(gaf.at(k0, 1)).max())


def test_automatic_reduced_frequencies(pazy):
    _, gaf = pazy
    b, w = 0.05, 2 * np.pi * gaf.frequencies_hz
    assert gaf.k.size == 20 and gaf.k[0] == 0.0
    assert gaf.k[1] == pytest.approx(0.3 * w.min() * b / 80.0)
    assert gaf.k[-1] == pytest.approx(min(1.5 * w.max() * b / 50.0, stability.gaf.NYQUIST_SHARE * gaf.attrs["k_nyquist"]))
    # pi b / (V dt), V dt one chordwise panel: pi M / 2
    assert gaf.attrs["k_nyquist"] == pytest.approx(np.pi * 8 / 2, rel=1e-9)
    k = auto_reduced_frequencies([1.0, 10.0], 0.5, 10.0, 20.0, 100.0, count=5)
    np.testing.assert_allclose(k[[1, -1]], [0.3 * 2 * np.pi * 0.5 / 20.0, 1.5 * 20 * np.pi * 0.5 / 10.0])


def test_roger_fit_error(pazy):
    """Roger's fit of the 8-mode Pazy table over its whole range (k = 0 to 2.8): the largest
    relative error over the k, measured 19 % without lags, 2.1 % with 4 and 0.84 % with 6
    (default lags 1.7 k_max (l / (n + 1))^2); the issue's 2 % is met with 6."""
    _, gaf = pazy
    errors = [gaf.roger(n).error for n in (0, 2, 4, 6)]
    assert errors[3] < 0.02, errors
    assert errors[0] > errors[1] > errors[2] > errors[3]
    fit = gaf.roger(6)
    np.testing.assert_allclose(fit.lags, 1.7 * gaf.k[-1] * (np.arange(1, 7) / 7) ** 2)
    # the approximation at the fitted points is within its reported error
    approx = fit.evaluate(1j * gaf.k)
    rel = np.linalg.norm(approx - gaf.q_hh, axis=(1, 2)) / np.linalg.norm(gaf.q_hh, axis=(1, 2))
    np.testing.assert_allclose(rel, fit.errors, rtol=1e-9, atol=1e-14)


def test_roger_state_space_flutters_where_pk_does(pazy):
    """The finite state space of the 6-lag fit: its flutter onset (the highest real part among
    the roots above 10 Hz crossing zero, bisected) within 1 % of the p-k onset on the same table
    (measured 61.42 against 61.76 m/s, 0.54 % low: the fit's error)."""
    _, gaf = pazy
    fit = gaf.roger(6)
    sys = fit.statespace(60.0, 1.225)
    n = gaf.n_modes
    assert sys.nstates == 8 * n and sys.ninputs == n and sys.noutputs == n
    assert sys.input_labels[0] == "f0" and sys.output_labels[-1] == f"eta{n - 1}"

    def growth(v):
        lam = np.linalg.eigvals(fit.state_matrix(v, 1.225))
        return lam[lam.imag > 2 * np.pi * 10.0].real.max()

    lo, hi = 55.0, 70.0
    assert growth(lo) < 0 < growth(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if growth(mid) < 0 else (lo, mid)
    pk = stability.frequency_domain_flutter(None, np.arange(55.0, 70.01, 0.25), 1.225, method="pk", gafs=gaf)
    assert 0.5 * (lo + hi) == pytest.approx(pk.flutter_speed, rel=0.01)


@pytest.mark.parametrize("suffix", [".nc", ".npz"])
def test_gaf_files_round_trip(pazy, tmp_path, suffix):
    _, gaf = pazy
    path = tmp_path / f"pazy_gaf{suffix}"
    if suffix == ".nc":
        gaf.save(path)
    else:       # the documented npz layout, as a user writes it from another code
        np.savez(path, reduced_frequencies=gaf.k, q_hh=gaf.q_hh, q_hg=gaf.q_hg, semichord=gaf.semichord,
                 frequencies_hz=gaf.frequencies_hz, masses=gaf.masses)
    back = stability.read_gaf(path)
    np.testing.assert_array_equal(back.q_hh, gaf.q_hh)
    np.testing.assert_array_equal(back.q_hg, gaf.q_hg)
    np.testing.assert_array_equal(back.k, gaf.k)
    assert back.semichord == gaf.semichord and back.mach == 0.0
    np.testing.assert_allclose(back.stiffness, gaf.stiffness, rtol=1e-12, atol=1e-9 * np.abs(gaf.stiffness).max())
    np.testing.assert_allclose(back.mass, gaf.mass, atol=1e-12)
    if suffix == ".nc":
        assert back.attrs["wing"] == gaf.attrs["wing"]
        np.testing.assert_array_equal(back.shares, gaf.shares)
    ds = stability.load(path) if suffix == ".nc" else None
    if ds is not None:
        assert ds["q_hh"].dims == ("reduced_frequency", "force_mode", "motion_mode")


@pytest.mark.parametrize("k,n_chord,tol", [(0.1, 16, 0.01), (0.5, 32, 0.03)])
def test_strip_gust_gafs_against_sears(strip_tables, k, n_chord, tol):
    """The gust column of the strip (the gust velocity at the leading edge, convected): Sears'
    lift 2 pi rho V b S(k) w_mid with w_mid = w e^(-ik) half a chord downstream, per dynamic
    pressure and gust angle 4 pi b S(k) e^(-ik) on the span. Measured: 0.44 % and 3.0 % at
    M = 16, 0.15 % and 1.5 % at M = 32 (k = 0.1, 0.5). The steady gust GAF is the lift of an
    incidence w / V: the pitch column's (equal to round-off, measured)."""
    gaf = strip_tables[n_chord]
    assert gaf.q_hg[0, 0].real == pytest.approx(gaf.q_hh[0, 0, 1].real, rel=1e-9)
    assert gaf.attrs["gust_reference"] == [-EA * CHORD, 0.0, 0.0]     # the root's leading edge
    i = int(np.flatnonzero(gaf.k == k)[0])
    ref = SPAN * 4 * np.pi * (CHORD / 2) * sears(k) * np.exp(-1j * k)
    assert abs(gaf.q_hg[i, 0] - ref) < tol * abs(ref), abs(gaf.q_hg[i, 0] - ref) / abs(ref)


# ----------------------------------------------------------------------------- bad input
def test_bad_inputs(pazy, tmp_path):
    wing, gaf = pazy
    lo, hi = gaf.k_range
    with pytest.raises(ValueError, match=r"k = \[3\.5\] is outside the GAF table's reduced frequencies"):
        gaf.at(3.5)
    with pytest.raises(ValueError, match="outside the GAF table"):
        gaf.at([-0.1, 0.2])
    with pytest.raises(ValueError, match="Nyquist"):
        stability.generalized_aero_forces(wing, 4, [0.0, 20.0])
    with pytest.raises(ValueError, match="reduced_frequencies must be an increasing"):
        stability.generalized_aero_forces(wing, 4, [0.5, 0.1])
    with pytest.raises(ValueError, match="speed_range"):
        stability.generalized_aero_forces(wing, 4)
    with pytest.raises(ValueError, match="incompressible"):
        stability.generalized_aero_forces(wing, 4, [0.0, 0.1], mach=0.5)
    with pytest.raises(ValueError, match="modes must be None, a positive number"):
        stability.generalized_aero_forces(wing, 0, [0.0, 0.1])
    n_nodes = wing.beam.n_nodes
    wrong = stability.ModalBasis([1.0, 2.0], np.zeros((n_nodes - 1, 6, 2)))
    with pytest.raises(ValueError, match=rf"shapes at {n_nodes - 1} nodes, the wing's beam has {n_nodes}"):
        stability.generalized_aero_forces(wing, wrong, [0.0, 0.1])
    with pytest.raises(ValueError, match=r"shapes must be \(n_nodes, 6, 2\)"):
        stability.ModalBasis([1.0, 2.0], np.zeros((n_nodes, 6, 3)))
    with pytest.raises(ValueError, match="frequencies_hz must be"):
        stability.ModalBasis([1.0, -2.0])
    # a GAF file of the wrong shape, and one lacking a field
    path = tmp_path / "bad.npz"
    np.savez(path, reduced_frequencies=gaf.k, q_hh=gaf.q_hh[:, :, :-1], semichord=0.05,
             frequencies_hz=gaf.frequencies_hz)
    with pytest.raises(ValueError, match=r"bad\.npz.*q_hh must be \(n_k, n_modes, n_modes\) = \(20, 8, 8\)"):
        stability.read_gaf(path)
    np.savez(path, reduced_frequencies=gaf.k, q_hh=gaf.q_hh, frequencies_hz=gaf.frequencies_hz)
    with pytest.raises(ValueError, match=r"missing \['semichord'\]"):
        stability.read_gaf(path)
    with pytest.raises(FileNotFoundError):
        stability.read_gaf(tmp_path / "none.npz")
    with pytest.raises(ValueError, match="n_lags must be a non-negative integer"):
        gaf.roger(-1)
    with pytest.raises(ValueError, match="lags must be 2 positive distinct"):
        gaf.roger(2, lags=[0.5, 0.5])
