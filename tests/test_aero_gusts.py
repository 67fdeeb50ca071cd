"""Frozen gust fields and the von Karman turbulence generator."""

import numpy as np
import pytest
from scipy.integrate import quad

import aerowarp

SPEED = 10.0


def _at_x(x):
    return np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])


def test_one_minus_cosine_profile_convects_with_the_stream():
    gust = aerowarp.OneMinusCosineGust(length=2.0, amplitude=3.0)
    x = np.array([-1.0, 0.0, 0.5, 1.0, 2.0])
    # at t = 0.2 s the front is at x = 2 m: s = 2 - x
    w = gust.velocity(_at_x(x), 0.2, SPEED)
    s = 2.0 - x
    expected = np.where((s >= 0) & (s <= 2.0), 1.5 * (1 - np.cos(np.pi * s)), 0.0)
    np.testing.assert_allclose(w[:, 2], expected, atol=1e-15)
    np.testing.assert_array_equal(w[:, :2], 0.0)
    assert w[3, 2] == pytest.approx(3.0)               # peak half a gust length behind the front


def test_sharp_edged_and_harmonic_gusts():
    sharp = aerowarp.SharpEdgedGust(amplitude=2.0, x0=1.0, direction=(0.0, 1.0, 1.0))
    w = sharp.velocity(_at_x(np.array([0.5, 1.5])), 0.0, SPEED)
    np.testing.assert_allclose(w, [[0.0, np.sqrt(2), np.sqrt(2)], [0.0, 0.0, 0.0]])
    harmonic = aerowarp.HarmonicGust(amplitude=1.0, wavelength=4.0, phase_deg=90.0)
    w = harmonic.velocity(_at_x(np.array([0.0, 1.0])), 0.0, SPEED)
    np.testing.assert_allclose(w[:, 2], [1.0, np.cos(np.pi / 2 * -1.0)], atol=1e-15)


def test_frozen_turbulence_is_a_delayed_time_series():
    gust = aerowarp.FrozenTurbulence(times=np.array([0.0, 1.0, 2.0]),
                                     values=np.array([0.0, 2.0, 0.0]), x0=0.0)
    # x = 5 m sees the record at x0 0.5 s late
    w = gust.velocity(_at_x(np.array([0.0, 5.0, -1.0])), 1.0, SPEED)
    np.testing.assert_allclose(w[:, 2], [2.0, 1.0, 1.8])
    assert gust.velocity(_at_x(np.array([0.0])), 5.0, SPEED)[0, 2] == 0.0


def test_von_karman_spectrum_integrates_to_sigma_squared():
    total = quad(aerowarp.von_karman_psd, 0.0, np.inf, args=(1.5, 50.0, SPEED))[0]
    assert total == pytest.approx(1.5 ** 2, rel=1e-6)


def test_von_karman_record_variance_and_seed():
    sigma, scale, dt, duration = 1.0, 20.0, 0.02, 400.0
    a = aerowarp.von_karman_turbulence(sigma, scale, SPEED, duration, dt, seed=3)
    b = aerowarp.von_karman_turbulence(sigma, scale, SPEED, duration, dt, seed=3)
    c = aerowarp.von_karman_turbulence(sigma, scale, SPEED, duration, dt, seed=4)
    np.testing.assert_array_equal(a.values, b.values)
    assert not np.allclose(a.values, c.values)
    # the record's mean square is the spectrum summed over its harmonics (exactly: they are
    # orthogonal over the record); that sum misses only the band below 2 pi / duration
    n = a.values.size
    d_omega = 2 * np.pi / duration
    k = np.arange(1, n // 2)
    expected = np.sum(aerowarp.von_karman_psd(k * d_omega, sigma, scale, SPEED) * d_omega)
    assert np.mean(a.values ** 2) == pytest.approx(expected, rel=1e-10)
    assert expected == pytest.approx(sigma ** 2, rel=0.05)
    assert abs(a.values.mean()) < 1e-12


def test_gust_inputs_are_validated():
    with pytest.raises(ValueError, match="length must be positive"):
        aerowarp.OneMinusCosineGust(length=0.0, amplitude=1.0)
    with pytest.raises(ValueError, match="direction must be a non-zero"):
        aerowarp.SharpEdgedGust(amplitude=1.0, direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="times must increase"):
        aerowarp.FrozenTurbulence(times=np.array([0.0, 0.0]), values=np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"points: expected shape \(n, 3\)"):
        aerowarp.SharpEdgedGust(amplitude=1.0).velocity(np.zeros(3), 0.0, 1.0)


@pytest.mark.parametrize("make, field", [
    (lambda: aerowarp.OneMinusCosineGust(length=1.0, amplitude=np.nan), "OneMinusCosineGust.amplitude"),
    (lambda: aerowarp.OneMinusCosineGust(length=np.inf), "OneMinusCosineGust.length"),
    (lambda: aerowarp.SharpEdgedGust(x0=np.nan), "SharpEdgedGust.x0"),
    (lambda: aerowarp.HarmonicGust(phase_deg=np.inf), "HarmonicGust.phase_deg"),
    (lambda: aerowarp.SharpEdgedGust(direction=(np.nan, 0.0, 1.0)), "direction"),
    (lambda: aerowarp.FrozenTurbulence(times=[0.0, np.nan], values=[0.0, 1.0]), "times and values must be finite"),
    (lambda: aerowarp.von_karman_turbulence(1.0, 100.0, 0.0, 1.0, 0.01, seed=1), "speed"),
    (lambda: aerowarp.von_karman_turbulence(1.0, 100.0, 30.0, 1.0, -0.01, seed=1), "dt"),
    (lambda: aerowarp.von_karman_psd([np.nan], 1.0, 100.0, 30.0), "omega"),
])
def test_gust_fields_are_checked_by_name(make, field):
    with pytest.raises(ValueError, match=field):
        make()
