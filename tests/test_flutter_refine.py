"""flutter_sweep(refine=True): events bracketed from a coarse grid against uniform fine sweeps."""

import numpy as np
import pytest

import stability


def _match(events, kind, speed):
    """The event of ``kind`` nearest ``speed``."""
    return min((e for e in events if e.kind == kind), key=lambda e: abs(e.speed - speed))


def _shares_at(res, e):
    """The event's mode's shares of out-of-plane bending, torsion and in-plane bending, the
    mean of the two speeds around it."""
    i = int(np.flatnonzero(res.velocities == e.bracket[0])[0])
    return res.mode_shares[i:i + 2, e.mode].mean(axis=0)


def _check_refined(res, tol):
    """The result's arrays are sorted and hold each event's final bracket, at most ``tol`` wide."""
    assert np.all(np.diff(res.velocities) > 0)
    assert res.refined.shape == res.velocities.shape
    assert int(res.refined.sum()) == res.settings["refinement"]["added"]
    for e in res.onsets:
        lo, hi = e.bracket
        assert 0 < hi - lo <= tol and lo <= e.speed <= hi
        assert lo in res.velocities and hi in res.velocities


def test_refined_onset_of_the_undeformed_pazy_matches_fine_sweeps():
    """The rescaled (undeformed) Pazy at 0 deg: the onset refined from a 4 m/s grid to 0.05 m/s
    against uniform 0.25 and 0.1 m/s sweeps over the same range (the same base model: the
    rescaled model is linearised at the median speed, and the range's ends and median are the
    same), within 0.1 m/s; the same mode (by its shape's label) goes unstable."""
    wing = stability.cases.pazy(n_chord=8, n_span=15, wake_length_chords=5.0)
    kw = dict(alpha_deg=0.0, deformed=False, n_modes=8)
    span = (50.0, 86.0)
    coarse = np.arange(span[0], span[1] + 1e-9, 4.0)
    res = stability.flutter_sweep(wing, coarse, refine=True, refine_tol=0.05, progress=True, **kw)
    _check_refined(res, 0.05)
    np.testing.assert_array_equal(res.velocities[~res.refined], coarse)
    assert [e.kind for e in res.onsets] == ["onset"]
    onset = res.onsets[0]
    # measured: 2 models (the two speeds either side of the interpolated crossing, one round);
    # bisection from 4 m/s to 0.05 m/s needs 7
    assert res.settings["refinement"]["added"] <= 4
    for step in (0.25, 0.1):
        fine = stability.flutter_sweep(wing, np.arange(span[0], span[1] + 1e-9, step), **kw)
        ref = _match(fine.onsets, "onset", onset.speed)
        assert abs(onset.speed - ref.speed) < 0.1
        # measured: refined 61.0946 m/s; 0.25 m/s sweep 61.0940 (0.0006 off), 0.1 m/s sweep
        # 61.0946 (2.5e-5 off); 12 speeds (10 + 2) against 145 and 361; the 4 m/s grid alone
        # 60.96 m/s (0.13 off)
        assert abs(onset.frequency_hz - ref.frequency_hz) < 0.01      # measured: 37.0846 Hz, 1.3e-4 off
        assert res.mode_types[onset.mode] == fine.mode_types[ref.mode]
    # without refine the bracket is the two grid speeds around the crossing
    plain = stability.flutter_sweep(wing, coarse, **kw)
    lo, hi = plain.onsets[0].bracket
    assert (lo, hi) == (58.0, 62.0)
    assert plain.refined is None and "refinement" not in plain.settings
    # the coarse speeds keep their modes, in the same columns (the tracking through the added
    # speeds follows the same modes)
    np.testing.assert_allclose(res.damping[~res.refined], plain.damping, rtol=0, atol=1e-12)


def test_refined_events_of_the_deformed_pazy_at_5_deg_match_a_fine_sweep():
    """The deformed Pazy at 5 deg on a small lattice (4 x 16 panels): onset and restabilisation
    refined from a 4 m/s grid (each added speed's equilibrium continued from the speed below it)
    against uniform 0.1 m/s sweeps over 1 m/s around each, within 0.1 m/s. On this lattice
    the events sit at about 37.2 and 49.2 m/s (on the default 16 x 60 lattice 42-43 and
    49-50 m/s); the coarse grid alone puts the restabilisation at 47.7 m/s."""
    wing = stability.cases.pazy(n_chord=4, n_span=16)
    kw = dict(alpha_deg=5.0, deformed=True)
    res = stability.flutter_sweep(wing, np.arange(30.0, 58.0 + 1e-9, 4.0), refine=True, **kw)
    _check_refined(res, 0.05)
    assert [e.kind for e in res.onsets] == ["onset", "restabilisation"]
    # measured: 8 coarse speeds + 12 refined (six for each event: one model at each uncertain
    # prediction, a pair around a sure one) = 20 linear models (bisection: 8 + 14 = 22), against 113 for a uniform 0.25 m/s sweep over 30-58 m/s (22 for
    # the two 1 m/s windows at 0.1 m/s below)
    assert res.velocities.size <= 20
    for e in res.onsets:
        centre = 0.1 * round(e.speed / 0.1)
        fine = stability.flutter_sweep(wing, np.arange(centre - 0.5, centre + 0.5 + 1e-9, 0.1), **kw)
        ref = _match(fine.onsets, e.kind, e.speed)
        assert abs(e.speed - ref.speed) < 0.1
        # measured: onset 37.2378 against 37.2564 m/s (0.0186 off), restabilisation 49.1893
        # against 49.1893 m/s (4e-5 off)
        assert abs(e.frequency_hz - ref.frequency_hz) < 0.05      # measured: within 0.012 Hz
        assert abs(e.tip_deflection - ref.tip_deflection) < 1e-3  # measured: within 9.2e-5 m
        # the same mode by its shape there (the labels of mode_types are those of each sweep's
        # first speed, and this mode changes type on the way: T1 at 30 m/s, at the
        # restabilisation 0.38 bending, 0.34 torsion, 0.27 in-plane)
        np.testing.assert_allclose(_shares_at(res, e), _shares_at(fine, ref), atol=0.03)  # measured: 0.01


@pytest.mark.parametrize("tol", [0.0, -0.05, float("nan")])
def test_refine_tol_must_be_positive(tol):
    wing = stability.cases.pazy(n_chord=4, n_span=16)
    with pytest.raises(ValueError, match="refine_tol"):
        stability.flutter_sweep(wing, [40.0, 44.0], alpha_deg=0.0, deformed=False, n_modes=4, refine=True,
                                refine_tol=tol)
