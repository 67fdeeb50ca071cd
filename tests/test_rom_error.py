"""Error control of the reduced aerodynamics (issue 14): the a-posteriori eigenvalue estimate,
the full-order eigenvalues it is measured against, the repair of spurious poles, uncertain
flutter events, and convergence studies."""

import numpy as np
import pytest

import stability
from stability import _reference
from stability.aeroelastic import linear_model
from stability.flutter import FlutterResult, find_events, select_structural_modes
from stability.fullorder import estimate_rom_error, full_order_eigenvalues
from stability.settings import LinearSettings
from stability.statespace import couple

HALE_DENSITY = stability.cases.HALE_DENSITY


def _tiny_wing():
    return stability.cases.goland(n_elements=4, n_chord=4, n_span=6, wake_length_chords=3.0)


def test_full_order_eigenvalues_against_a_dense_coupled_system():
    """On a lattice small enough to form the full-order aerodynamic state matrix, the coupled
    full-order system's structural eigenvalues by dense algebra against
    full_order_eigenvalues, which only solves through the structured operator."""
    wing = _tiny_wing()
    lin = linear_model(wing, 150.0, 1.02, alpha_deg=0.0, deformed=False, n_modes=4)
    full = lin.full_aero
    A = np.asarray(full.A @ np.eye(full.n_states))
    dense = couple(lin.structure, A, full.B, full.C, full.D, full.dt, n_gust=1, gust_names=["gust_w"])
    _, left, vec = dense.eigen_left()
    lam = dense.eigenvalues
    idx = select_structural_modes(lam, vec, slice(dense.n_aero, None), 4, left)
    exact = full_order_eigenvalues(lin)
    assert np.all(exact.converged)
    for value in exact.eigenvalues:
        assert np.min(np.abs(lam[idx] - value)) <= 1e-8 * abs(value)


def test_error_estimate_is_the_distance_to_the_full_order_eigenvalues():
    """The one-step estimate of each structural eigenvalue's error against the exact distance
    to the full-order eigenvalue, on reduced models left coarse on purpose (no error control,
    block moments at fixed reduced frequencies). The estimate is one Newton step, exact to first
    order: with moments at k = 0 and 0.5 (errors from 1e-6 to 1.5e-2) it is within 7 % of the
    error (measured 0.935-1.014 times it); with moments at zero frequency alone (errors to 23 %)
    it is never below half of it (measured 0.95-1.53 times)."""
    wing = stability.cases.pazy(skin=True, n_chord=8, n_span=15, wake_length_chords=5.0)
    for points, rtol in (((0.0, 0.5), 0.07), ((0.0,), None)):
        lin = linear_model(wing, 55.0, alpha_deg=0.0, deformed=False, n_modes=6, krylov_frequencies=points,
                           krylov_order=2, rom_tol=None, balance_tol=None)
        estimate = estimate_rom_error(lin.full_aero, lin.structure, lin.system)
        exact = full_order_eigenvalues(lin)
        assert np.all(exact.converged)
        true = np.abs(exact.eigenvalues - estimate.eigenvalues) / np.abs(exact.eigenvalues)
        measurable = true > 1e-8
        assert measurable.sum() >= 4
        if rtol is not None:
            np.testing.assert_allclose(estimate.damping_error[measurable], true[measurable], rtol=rtol)
        assert np.all(estimate.damping_error[measurable] >= 0.5 * true[measurable])


def test_error_control_meets_its_tolerance_against_the_full_order_model():
    """HALE wing at 28 m/s (just below its onset): every lightly damped mode (below 0.05) of the
    controlled model is within its tolerance of the full-order one (``rom_tol`` = 1e-4, or a quarter of its own
    damping ratio), up to the estimate's first-order accuracy (a factor 2 here); the flutter
    mode (damping 0.003) to 1e-4."""
    wing = stability.cases.hale(n_span=16)
    lin = linear_model(wing, 28.0, HALE_DENSITY, deformed=False, balance_tol=None)
    error = lin.error
    assert error.converged and error.tol == 1e-4
    exact = full_order_eigenvalues(lin)
    true = np.abs(exact.eigenvalues - error.eigenvalues) / np.abs(exact.eigenvalues)
    allowed = np.maximum(error.tol, 0.1 * np.abs(error.damping))
    # a spurious mode of the reduced model has no full-order root of its own: its secant ends
    # on the root of a mode nearer to it (one such at 237 rad/s, damping 0.023, here)
    nearest = np.array([np.argmin(np.abs(error.eigenvalues - root)) for root in exact.eigenvalues])
    own = nearest == np.arange(nearest.size)
    light = exact.converged & own & (error.damping < 0.05)     # the modes near the sign change
    assert light.sum() >= 10 and (~own).sum() <= 2
    assert np.all(true[light] <= 2 * allowed[light])
    flutter = np.argmin(np.abs(exact.eigenvalues - 25j))
    assert 0 < exact.damping[flutter] < 0.01 and light[flutter]


def test_spurious_poles_of_the_reduced_model_are_repaired_not_dropped():
    """The Galerkin projection of the HALE wing's aerodynamics has a spurious pole pair just
    outside the unit circle (|z| = 1.003 at 80 rad/s); the error control adds the full-order
    moments there, which moves it inside, instead of removing it (which cost the flutter mode
    its accuracy: an unstable torsion mode at 28 m/s where the full-order model is stable)."""
    wing = stability.cases.hale(n_span=16)
    lin = linear_model(wing, 28.0, HALE_DENSITY, deformed=False, balance_tol=None)
    assert lin.rom.removed_unstable == 0
    assert np.all(np.abs(np.linalg.eigvals(lin.rom.A)) < 1.0)
    exact = full_order_eigenvalues(lin)
    torsion = np.argmin(np.abs(exact.eigenvalues.imag - 25.0))
    assert exact.damping[torsion] > 0          # the full-order wing is stable at 28 m/s
    k = np.argmin(np.abs(lin.error.eigenvalues - exact.eigenvalues[torsion]))
    assert lin.error.damping[k] == pytest.approx(exact.damping[torsion], abs=1e-4)


def test_an_event_within_the_error_estimate_is_uncertain_and_not_the_flutter_speed():
    """A mode whose damping dips to -0.0002 with an error estimate of 0.001 (the Pazy's 89 Hz
    blip at 3 deg) gives uncertain events; the flutter speed is the next, certain onset."""
    v = np.arange(30.0, 41.0)
    damping = np.column_stack([
        np.array([4, 3, 2, 1, 0.5, 0.4, -0.2, 0.3, 0.6, 0.8, 1.0]) * 1e-3,   # the blip
        np.linspace(0.02, -0.01, v.size),                                    # a real onset
    ])
    freq = np.column_stack([np.full(v.size, 89.0), np.full(v.size, 34.0)])
    err = np.full(damping.shape, 1e-3)
    events = find_events(v, damping, freq, damping_error=err)
    blip = [e for e in events if e.mode == 0]
    assert [e.kind for e in blip] == ["onset", "restabilisation"] and all(e.uncertain for e in blip)
    real = [e for e in events if e.mode == 1]
    assert len(real) == 1 and not real[0].uncertain
    res = FlutterResult(v, damping.astype(complex), damping, freq, damping.astype(complex),
                        np.zeros(v.size), events, damping_error=err)
    assert res.flutter_speed == pytest.approx(real[0].speed)
    assert res.uncertain_events == blip
    assert "uncertain" in res.summary()
    # without an estimate the blip is the flutter speed, as before
    plain = find_events(v, damping, freq)
    assert plain[0].mode == 0 and not plain[0].uncertain


def test_hale_sweep_gives_one_onset_that_the_full_order_model_confirms():
    """HALE wing (8 x 16 lattice, 10-chord wake), 20-40 m/s: one event, the bending-torsion
    onset; the full-order model's damping of that mode at the two speeds around it brackets
    zero, and its interpolated crossing is within 0.5 % of the sweep's."""
    wing = stability.cases.hale(n_span=16)
    speeds = np.arange(20.0, 40.5, 1.0)
    res = stability.flutter_sweep(wing, speeds, HALE_DENSITY, deformed=False, n_modes=16)
    assert [e.kind for e in res.onsets] == ["onset"]
    onset = res.flutter_speed
    lo, hi = np.floor(onset), np.ceil(onset)
    zeta = []
    for v in (lo, hi):
        lin = linear_model(wing, v, HALE_DENSITY, deformed=False, n_modes=16)
        exact = full_order_eigenvalues(lin)
        mode = np.argmin(np.abs(exact.frequency_hz - res.flutter_frequency_hz))
        zeta.append(exact.damping[mode])
    assert zeta[0] > 0 > zeta[1]
    full_onset = lo + zeta[0] / (zeta[0] - zeta[1]) * (hi - lo)
    assert onset == pytest.approx(full_onset, rel=0.005)
    # the published strip-theory onset (stability/data/reference/hale_flutter.csv) is 32.21 m/s;
    # this lattice's 8 chordwise panels put the UVLM's about 12 % below it, a first-order
    # discretisation error that halves with each doubling of the panels
    # (tests/test_hale_aerodynamics.py; docs/aeroelastic.md)
    published = float(_reference.table("hale_flutter")[0]["flutter_speed_m_s"])
    assert 0.80 * published < onset < published


def test_convergence_study_tables_the_onset_against_each_refinement():
    wing = stability.cases.goland(n_elements=4, n_chord=4, n_span=8)
    with pytest.warns(UserWarning, match="not converged"):
        study = stability.convergence_study(wing, np.arange(100.0, 301.0, 10.0), wake_lengths=(5.0, 10.0),
                                            lattices=((4, 8), (8, 8)), density=1.02, n_modes=6, tol=1e-6)
    assert list(study.family) == ["wake", "wake", "lattice", "lattice"]
    # coarse lattices: 118 m/s at 4 x 8 panels, 153 m/s at 8 x 8 (the 166 m/s of SHARPy's test
    # needs 16 x 16, tests/test_flutter.py)
    assert np.all(np.isfinite(study.onset)) and np.all((study.onset > 100) & (study.onset < 200))
    assert study.onset[3] > study.onset[2]
    assert study.relative_change("wake").shape == (1,)
    assert not study.converged("wake")          # tol 1e-6: nothing converges that tightly
    text = study.summary()
    assert "not converged" in text and "lattice" in text
    with pytest.raises(ValueError, match="speed_range"):
        stability.convergence_study(wing, [150.0, 140.0, 130.0])


def test_observed_order_and_richardson_extrapolation():
    study = stability.ConvergenceStudy(
        np.array(["lattice"] * 3), np.full(3, 10.0), np.array([4, 8, 16]), np.full(3, 32),
        np.array([24.0, 28.0, 30.0]), np.full(3, 4.0), np.ones(3, dtype=int), [None] * 3)
    # differences 4 and 2 at a ratio of 2: first order, extrapolated 30 + 2 / (2 - 1) = 32
    assert study.observed_order() == pytest.approx(1.0)
    assert study.extrapolated() == pytest.approx(32.0)


def test_settings_of_the_error_control_are_validated():
    for bad in (dict(rom_tol=0.0), dict(gust_tol=-1.0), dict(max_enrichments=-1),
                dict(speed_range=(30.0, 20.0)), dict(speed_range=(0.0, 20.0))):
        name = next(iter(bad))
        with pytest.raises(ValueError, match=name):
            LinearSettings(**bad)
    assert LinearSettings(speed_range=(20, 40)).speed_range == (20.0, 40.0)


def test_a_mode_damped_beyond_the_estimate_is_left_out_not_replaced():
    """The Pazy (skin on, 8 x 15 panels) at 68 m/s and 0.25 deg: the first bending mode is
    damped beyond what the estimate judges (damping ratio 0.58 against MAX_ESTIMATED_DAMPING
    0.5). The estimate holds the other fifteen structural modes, each of large structural
    share; it used to fill the sixteenth place with an aerodynamic pole of structural share
    0.04, whose error (1.4e-2) the error control then chased."""
    from stability.fullorder import MAX_ESTIMATED_DAMPING
    wing = stability.cases.pazy(skin=True, n_chord=8, n_span=15)
    model = linear_model(wing, 68.0, alpha_deg=0.25, n_modes=16, balance_tol=None, gust_tol=None)
    system, error = model.system, model.error
    z, left, right = system.eigen_left()
    lam, na = system.eigenvalues, system.n_aero
    structural = select_structural_modes(lam, right, slice(na, na + 32), 16, left)
    damping = -lam[structural].real / np.abs(lam[structural])
    assert damping[0] > MAX_ESTIMATED_DAMPING          # measured: 0.576
    np.testing.assert_array_equal(error.indices, structural[damping < MAX_ESTIMATED_DAMPING])
    weight = np.abs(np.conj(left) * right)
    share = weight[na:na + 32].sum(axis=0) / weight.sum(axis=0)
    assert share[error.indices].min() > 0.5            # measured: 0.916
    assert error.converged and error.max_damping_error < 1e-3     # measured: 2.5e-4 after 2 rounds


def test_every_linear_model_carries_its_error_estimate():
    wing = _tiny_wing()
    lin = linear_model(wing, 150.0, 1.02, alpha_deg=2.0, n_modes=4)
    assert isinstance(lin.error, stability.RomError)
    assert lin.error.n_states == lin.rom.n_states
    assert lin.error.balance_bound is None or lin.error.balance_bound <= 1e-6 * 2
    assert lin.error.gust_error is not None and lin.error.gust_error <= 1e-3
    off = linear_model(wing, 150.0, 1.02, alpha_deg=2.0, n_modes=4, rom_tol=None)
    assert off.error is None


@pytest.mark.slow
def test_pazy_3_deg_early_event_is_confirmed_by_the_full_order_model():
    """Pazy, skin on, N = 30, 3 deg, deformed: besides the bending-torsion onset (SHARPy 49.34
    m/s; this sweep's 1 m/s grid from 30 m/s gives 49.33), the 89 Hz third bending mode's damping
    dips below zero near 37 m/s (onset 36.69, restabilisation 37.03 m/s on that grid). The dip is
    not the reduction's: its error estimate there is 4e-6 against the damping's -1.7e-4, the
    event is certain, and the full-order model gives -1.68e-4 at 37 m/s (+0.0083 at 36, +0.0055
    at 38). So the first event is the full-order model's too (whether a frozen 10-chord wake
    makes it is a question for convergence_study, not for a filter)."""
    wing = stability.cases.pazy(skin=True, n_span=30)
    res = stability.flutter_sweep(wing, np.arange(35.0, 39.5, 1.0), alpha_deg=3.0, deformed=True, n_modes=16)
    blip = [e for e in res.onsets if 80.0 < e.frequency_hz < 100.0]
    assert [e.kind for e in blip] == ["onset", "restabilisation"]
    assert not any(e.uncertain for e in blip)
    assert 36.0 < blip[0].speed < blip[1].speed < 38.0
    mode = blip[0].mode
    at37 = int(np.flatnonzero(res.velocities == 37.0)[0])
    assert res.damping[at37, mode] < 0 and res.damping_error[at37, mode] < abs(res.damping[at37, mode])
    eq = None
    for v in (35.0, 36.0, 37.0):
        lin = linear_model(wing, v, alpha_deg=3.0, equilibrium=eq, balance_tol=None, gust_tol=None)
        eq = lin.equilibrium
    exact = full_order_eigenvalues(lin)
    k = np.argmin(np.abs(exact.frequency_hz - res.frequency_hz[at37, mode]))
    assert exact.converged[k] and exact.damping[k] < 0
    assert exact.damping[k] == pytest.approx(res.damping[at37, mode], abs=2 * res.damping_error[at37, mode] + 1e-6)
    # picked by its shape, not by a frequency filter: the mode is in-plane-led at 35 m/s (it
    # veers with the third bending mode), not of the bending-torsion family
    assert res.mode_types[mode].startswith("IP")
    assert res.events(mode_type="bending-torsion") == []
    assert res.events(band_hz=(80.0, 100.0)) == blip


def test_complex_schur_and_the_reduced_response_against_dense_solves():
    """``complex_schur`` is a unitary triangularisation with the matrix's eigenvalues (its 2 x 2
    blocks rotated one by one); ``ResponseCheck.reduced`` equals ``C (zI - A)^{-1} B u + D u``
    solved densely at each point, a deflection input's rate column included: as a sum over the
    eigenvectors, and from the Schur form (back substitution at all points at once) where that
    sum could lose digits (a nearly defective A)."""
    from types import SimpleNamespace

    from stability.fullorder import ResponseCheck, _modal_response, _schur_response, complex_schur

    rng = np.random.default_rng(7)
    n, n_in, q = 40, 3, 4
    a = 0.9 * rng.normal(size=(n, n)) / np.sqrt(n)
    t, z = complex_schur(a)
    assert np.abs(np.tril(t, -1)).max() == 0.0
    np.testing.assert_allclose(z @ t @ z.conj().T, a, atol=1e-13)
    np.testing.assert_allclose(z.conj().T @ z, np.eye(n), atol=1e-13)
    lam = np.linalg.eigvals(a)
    assert max(np.abs(lam - d).min() for d in np.diag(t)) < 1e-12
    rom = SimpleNamespace(A=a, B=rng.normal(size=(n, n_in)), C=rng.normal(size=(q, n)), D=rng.normal(size=(q, n_in)))
    full = SimpleNamespace(B=rom.B, dt=1e-3)
    check = ResponseCheck(full, [(0, None), (1, 2)], rows=slice(0, 3))
    points = np.exp(1j * np.array([0.0, 0.1, 0.7, 2.0]))
    got = check.reduced(rom, points)
    U = check.directions(points)
    def dense(rom_):
        return np.stack([rom_.C[:3] @ np.linalg.solve(zk * np.eye(n) - rom_.A, rom_.B @ U[:, :, k])
                         + rom_.D[:3] @ U[:, :, k] for k, zk in enumerate(points)], axis=-1)

    want = dense(rom)
    scale = np.abs(want).max()
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12 * scale)
    fed = np.einsum("qi,ipm->qpm", rom.D[:3], U)
    modal = _modal_response(a, rom.B, rom.C[:3], U, points, fed)
    assert modal is not None            # a random matrix: well-conditioned eigenvectors
    np.testing.assert_allclose(modal, want, rtol=1e-11, atol=1e-12 * scale)
    np.testing.assert_allclose(_schur_response(a, rom.B, rom.C[:3], U, points) + fed, want, rtol=1e-11,
                               atol=1e-12 * scale)
    # a Jordan block barely split (eigenvector condition ~1e13): the modal sum declines, and the
    # response comes from the Schur form
    jordan = 0.5 * np.eye(n) + np.diag(np.ones(n - 1), 1) + np.diag(1e-14 * np.arange(n))
    near = SimpleNamespace(A=jordan, B=rom.B, C=rom.C, D=rom.D)
    assert _modal_response(jordan, rom.B, rom.C[:3], U, points, fed) is None
    np.testing.assert_allclose(check.reduced(near, points), dense(near), rtol=1e-9)
