"""External velocity fields: frozen gusts convected with the free stream.

Every gust is a profile ``w(s)`` of the distance ``s = U t - (x - x0)`` its front has
travelled past the point's x coordinate, times a fixed direction (vertical by default):
the field is frozen and moves downstream at the free-stream speed ``U``.  At t = 0 the
front is at x = ``x0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Gust", "OneMinusCosineGust", "SharpEdgedGust", "HarmonicGust", "FrozenTurbulence",
           "von_karman_turbulence", "von_karman_psd"]


def _real(value, name: str, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` checked: a finite real number (positive, or >= 0, where asked), else an error
    naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if positive and not value > 0.0:
        raise ValueError(f"{name} must be positive, got {value}")
    if nonnegative and not value >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {value}")
    return value


def _unit_direction(direction) -> np.ndarray:
    d = np.asarray(direction, dtype=np.float64)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0.0:
        raise ValueError(f"direction must be a non-zero finite (3,) vector, got {direction!r}")
    return d / np.linalg.norm(d)


@dataclass(frozen=True, kw_only=True)
class Gust:
    """Base of the frozen gusts: ``velocity(points, time, speed)`` from ``profile(s, speed)``.

    Parameters
    ----------
    x0 : float
        x (m, G frame) of the gust front at t = 0.
    direction : array_like, shape (3,)
        Direction of the gust velocity (G frame); normalised.
    """

    x0: float = 0.0
    direction: tuple = (0.0, 0.0, 1.0)

    def __post_init__(self):
        _real(self.x0, f"{type(self).__name__}.x0")
        object.__setattr__(self, "direction", tuple(_unit_direction(self.direction)))

    def profile(self, s: np.ndarray, speed: float) -> np.ndarray:
        """Gust speed (m/s) at distances ``s`` (m) behind the front.

        Parameters
        ----------
        s : ndarray, shape (n,)
            Distance (m) the gust front has travelled past each point's x coordinate,
            ``U t - (x - x0)``; negative ahead of the front.
        speed : float
            Free-stream speed U (m/s) the gust is convected with.

        Returns
        -------
        ndarray, shape (n,)
            Gust speed (m/s) along ``direction``.
        """
        raise NotImplementedError

    def velocity(self, points, time: float, speed: float) -> np.ndarray:
        """Gust velocity at points.

        Parameters
        ----------
        points : ndarray, shape (n, 3)
            Where (m, G frame).
        time : float
            When (s).
        speed : float
            Free-stream speed U (m/s) the gust is convected with.

        Returns
        -------
        ndarray, shape (n, 3)
            Velocity (m/s, G frame).
        """
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"points: expected shape (n, 3), got {points.shape}")
        s = speed * time - (points[:, 0] - self.x0)
        return self.profile(s, speed)[:, None] * np.asarray(self.direction)[None, :]


@dataclass(frozen=True, kw_only=True)
class OneMinusCosineGust(Gust):
    """``w = amplitude / 2 (1 - cos(2 pi s / length))`` for 0 <= s <= length, else 0.

    Parameters
    ----------
    length : float
        Gust length (m), twice the gradient distance H; positive.
    amplitude : float
        Peak gust speed (m/s), finite.
    x0 : float
        x (m, G frame) of the gust front at t = 0, finite.
    direction : array_like, shape (3,)
        Direction of the gust velocity (G frame), finite and non-zero; normalised.
    """

    length: float = 1.0
    amplitude: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        _real(self.length, f"{type(self).__name__}.length", positive=True)
        _real(self.amplitude, f"{type(self).__name__}.amplitude")

    def profile(self, s, speed):
        inside = (s >= 0.0) & (s <= self.length)
        return np.where(inside, 0.5 * self.amplitude * (1.0 - np.cos(2 * np.pi * s / self.length)),
                        0.0)


@dataclass(frozen=True, kw_only=True)
class SharpEdgedGust(Gust):
    """``w = amplitude`` behind the front (s >= 0), 0 ahead of it.

    Parameters
    ----------
    amplitude : float
        Gust speed (m/s).
    x0 : float
        x (m, G frame) of the gust front at t = 0, finite.
    direction : array_like, shape (3,)
        Direction of the gust velocity (G frame), finite and non-zero; normalised.
    """

    amplitude: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        _real(self.amplitude, f"{type(self).__name__}.amplitude")

    def profile(self, s, speed):
        return np.where(s >= 0.0, self.amplitude, 0.0)


@dataclass(frozen=True, kw_only=True)
class HarmonicGust(Gust):
    """``w = amplitude sin(2 pi s / wavelength + phase)`` everywhere (a sinusoidal gust).

    Parameters
    ----------
    amplitude : float
        Gust speed amplitude (m/s).
    wavelength : float
        Wavelength (m); the reduced frequency is ``k = pi c / wavelength``.
    phase_deg : float
        Phase (deg) at the front position s = 0.
    x0 : float
        x (m, G frame) of the gust front at t = 0, finite.
    direction : array_like, shape (3,)
        Direction of the gust velocity (G frame), finite and non-zero; normalised.
    """

    amplitude: float = 1.0
    wavelength: float = 1.0
    phase_deg: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        _real(self.amplitude, f"{type(self).__name__}.amplitude")
        _real(self.wavelength, f"{type(self).__name__}.wavelength", positive=True)
        _real(self.phase_deg, f"{type(self).__name__}.phase_deg")

    def profile(self, s, speed):
        return self.amplitude * np.sin(2 * np.pi * s / self.wavelength
                                       + np.radians(self.phase_deg))


@dataclass(frozen=True, kw_only=True)
class FrozenTurbulence(Gust):
    """A gust-speed time series recorded at x0, frozen and convected downstream.

    At a point x the speed at time t is the series at ``t - (x - x0) / U``, linearly
    interpolated, zero before the first and after the last sample.

    Parameters
    ----------
    times : ndarray, shape (n,)
        Increasing sample times (s) at x0.
    values : ndarray, shape (n,)
        Gust speed (m/s) at those times.
    x0 : float
        x (m, G frame) of the gust front at t = 0, finite.
    direction : array_like, shape (3,)
        Direction of the gust velocity (G frame), finite and non-zero; normalised.
    """

    times: np.ndarray = None
    values: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        times = np.asarray(self.times, dtype=np.float64)
        values = np.asarray(self.values, dtype=np.float64)
        if times.ndim != 1 or times.shape != values.shape or times.size < 2:
            raise ValueError(f"times and values must be 1-D of one length >= 2, got "
                             f"{times.shape} and {values.shape}")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
            raise ValueError("times and values must be finite (no NaN or inf)")
        if np.any(np.diff(times) <= 0.0):
            raise ValueError("times must increase strictly")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    def profile(self, s, speed):
        return np.interp(np.asarray(s) / speed, self.times, self.values, left=0.0, right=0.0)


for _gust in (OneMinusCosineGust, SharpEdgedGust, HarmonicGust, FrozenTurbulence):
    _gust.profile.__doc__ = Gust.profile.__doc__


#: Gamma(1/3) / (sqrt(pi) Gamma(5/6)) = 1.33955, rounded to 1.339 in MIL-F-8785C.
_VON_KARMAN_A = math.gamma(1 / 3) / (math.sqrt(math.pi) * math.gamma(5 / 6))


def von_karman_psd(omega, sigma: float, length_scale: float, speed: float) -> np.ndarray:
    """One-sided von Karman spectrum of the vertical gust speed (MIL-F-8785C form, exact constant).

    Parameters
    ----------
    omega : ndarray
        Circular frequency (rad/s) seen at a fixed point, finite.
    sigma : float
        RMS gust speed (m/s), >= 0.
    length_scale : float
        Turbulence length scale L (m), positive.
    speed : float
        Convection speed U (m/s), positive.

    Returns
    -------
    ndarray
        PSD (m^2/s^2 per rad/s); its integral over [0, inf) is ``sigma**2``.
    """
    _real(sigma, "sigma", nonnegative=True)
    _real(length_scale, "length_scale", positive=True)
    _real(speed, "speed", positive=True)
    if not np.all(np.isfinite(np.asarray(omega, dtype=np.float64))):
        raise ValueError("omega must be finite (no NaN or inf)")
    x = (_VON_KARMAN_A * length_scale * np.asarray(omega) / speed) ** 2
    return sigma ** 2 * length_scale / (np.pi * speed) * (1 + 8.0 / 3.0 * x) / (1 + x) ** (11 / 6)


def von_karman_turbulence(sigma: float, length_scale: float, speed: float, duration: float,
                          dt: float, seed: int, x0: float = 0.0,
                          direction=(0.0, 0.0, 1.0)) -> FrozenTurbulence:
    """A random vertical-gust series with the von Karman spectrum (random phases, fixed seed).

    The series is a sum of harmonics of ``2 pi / duration`` with amplitudes
    ``sqrt(2 PSD(omega_k) d_omega)`` and uniform random phases, so its mean square over
    the record equals the spectrum's sum over those harmonics.

    Parameters
    ----------
    sigma, length_scale, speed : float
        RMS gust speed (m/s, >= 0), length scale (m, positive), convection speed (m/s, positive).
    duration, dt : float
        Record length and sampling step (s), positive.
    seed : int
        Seed of ``numpy.random.default_rng``: equal seeds give equal records.
    x0 : float
        x (m) where the record applies at its time.
    direction : array_like, shape (3,)
        Gust direction (G frame).

    Returns
    -------
    FrozenTurbulence
    """
    for name, value in (("sigma", sigma), ("length_scale", length_scale), ("speed", speed),
                        ("duration", duration), ("dt", dt)):
        _real(value, name, positive=name != "sigma", nonnegative=True)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer, got {seed!r}")
    n = int(round(duration / dt))
    if n < 4:
        raise ValueError(f"duration / dt must give at least 4 samples, got {n}")
    rng = np.random.default_rng(seed)
    d_omega = 2 * np.pi / (n * dt)
    k = np.arange(1, n // 2)
    amplitude = np.sqrt(2 * von_karman_psd(k * d_omega, sigma, length_scale, speed) * d_omega)
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[k] = 0.5 * n * amplitude * np.exp(1j * rng.uniform(0.0, 2 * np.pi, k.size))
    values = np.fft.irfft(spectrum, n)
    return FrozenTurbulence(x0=x0, direction=direction, times=np.arange(n) * dt, values=values)
