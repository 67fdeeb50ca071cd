"""Generalised aerodynamic forces (GAFs) of a modal basis from the linear UVLM, their
interpolation in reduced frequency, Roger's rational-function approximation, and GAF files.

Conventions (those of MSC Nastran's aeroelastic analysis, Rodden & Johnson): time dependence
``exp(i omega t)``, reduced frequency ``k = omega b / V`` with ``b`` the reference semichord
(half the wing's mean chord), reduced Laplace variable ``p_bar = p b / V``. The modal
aerodynamic forces of a harmonic motion ``eta(t) = eta_0 exp(i omega t)`` in a gust of vertical
velocity ``w_g`` (m/s, at the reference point, convected with the stream) are

    f(t) = q (Q_hh(ik) eta + Q_hg(ik) w_g / V),       q = rho V^2 / 2,

``f`` the generalised forces of the modes (their work-conjugates: N per unit modal coordinate of
a mass-normalised basis), ``Q_hh`` (n_modes, n_modes) and ``Q_hg`` (n_modes,) dimensionless
per unit modal coordinate and per unit gust angle. Row i is the force on mode i, column j the
motion of mode j.

The GAFs come from the discrete-time linear UVLM of :func:`~stability.aeroelastic.linearise`
(frozen wake, the beam's modes as inputs: each mode's lattice displacement and velocity), its
frequency response at ``z = exp(i omega dt)``: ``Q_hh(ik) = [H_eta(z) + i omega H_eta_dot(z)] / q``
and ``Q_hg(ik) = H_g(z) V / q``. For the undeformed wing (or a pitched one with its steady
loading) the reduced form does not depend on the speed, so one table serves every speed; about a
deformed equilibrium it is that shape's and speed's (used at other speeds it is the
frozen-shape approximation of the Modal Rotation Method).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass, field

import numpy as np

from .results import Saved, attrs_of, variable

__all__ = ["GAF", "ModalBasis", "RogerFit", "generalized_aero_forces", "read_gaf", "roger_lags"]


# --------------------------------------------------------------------------- modal basis
@dataclass(frozen=True)
class ModalBasis:
    """A structural modal basis given from outside (e.g. a Nastran SOL 103 run), for
    :func:`generalized_aero_forces` and the frequency-domain solvers.

    Parameters
    ----------
    frequencies_hz : (n_modes,) array_like
        Natural frequencies, Hz, positive.
    shapes : (n_nodes, 6, n_modes) array_like or None
        Each mode's displacement (m, G frame) and small rotation (rad, G frame) at the wing
        beam's nodes (``wing.beam.nodes``, in order), per unit modal coordinate. Needed to compute
        GAFs on a wing; None for a basis that only comes with its GAFs (:func:`read_gaf`).
    masses : (n_modes,) array_like or None
        Generalised masses (units of the shapes' normalisation: kg for shapes in m per unit
        coordinate); None: 1 (mass-normalised).
    damping_ratio : float or (n_modes,) array_like
        Modal viscous damping ratios, in [0, 1).
    """

    frequencies_hz: np.ndarray
    shapes: np.ndarray | None = None
    masses: np.ndarray | None = None
    damping_ratio: float | np.ndarray = 0.0

    def __post_init__(self):
        f = np.atleast_1d(np.asarray(self.frequencies_hz, dtype=float))
        if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise ValueError(f"frequencies_hz must be a 1-D array of positive frequencies (Hz), got shape "
                             f"{np.shape(self.frequencies_hz)}")
        n = f.size
        object.__setattr__(self, "frequencies_hz", f)
        m = np.ones(n) if self.masses is None else np.atleast_1d(np.asarray(self.masses, dtype=float))
        if m.shape != (n,) or not np.all(np.isfinite(m)) or np.any(m <= 0):
            raise ValueError(f"masses must be ({n},) positive generalised masses (one per frequency), "
                             f"got shape {m.shape}")
        object.__setattr__(self, "masses", m)
        z = np.broadcast_to(np.asarray(self.damping_ratio, dtype=float), (n,)).copy() \
            if np.ndim(self.damping_ratio) == 0 or np.shape(self.damping_ratio) == (n,) else None
        if z is None or np.any(z < 0) or np.any(z >= 1):
            raise ValueError(f"damping_ratio must be a number or ({n},) array in [0, 1), got "
                             f"{self.damping_ratio!r}")
        object.__setattr__(self, "damping_ratio", z)
        if self.shapes is not None:
            s = np.asarray(self.shapes, dtype=float)
            if s.ndim != 3 or s.shape[1] != 6 or s.shape[2] != n:
                raise ValueError(f"shapes must be (n_nodes, 6, {n}) (displacements and rotations at the beam's "
                                 f"nodes per mode, {n} modes as frequencies_hz), got shape {s.shape}")
            object.__setattr__(self, "shapes", s)

    @property
    def n_modes(self) -> int:
        return self.frequencies_hz.size

    def matrices(self) -> tuple:
        """The modal mass, damping and stiffness matrices (n_modes, n_modes), diagonal:
        ``m``, ``2 zeta omega m``, ``omega^2 m``."""
        w = 2 * np.pi * self.frequencies_hz
        return np.diag(self.masses), np.diag(2 * self.damping_ratio * w * self.masses), np.diag(w ** 2 * self.masses)


# --------------------------------------------------------------------------- the GAF table
@dataclass(frozen=True)
class GAF(Saved):
    """A table of generalised aerodynamic forces against reduced frequency, with its modal basis.

    Attributes
    ----------
    reduced_frequencies : (n_k,) increasing, ``k = omega b / V`` (dimensionless, >= 0).
    q_hh : (n_k, n_modes, n_modes) complex, ``Q_hh(ik)``: modal force per dynamic pressure per
        unit modal coordinate (row: force on the mode, column: the moving mode).
    q_hg : (n_k, n_modes) complex or None, ``Q_hg(ik)``: modal force per dynamic pressure per unit
        gust angle ``w_g / V`` (the gust at ``attrs["gust_reference"]``, convected), None where
        not known.
    semichord : float, m, the reference length ``b`` of ``k``.
    frequencies_hz : (n_modes,) the basis' natural frequencies, Hz.
    mass, damping, stiffness : (n_modes, n_modes) the modal structure (kg-normalised as the
        shapes; the stiffness with the load stiffness of the equilibrium, if any).
    mach : float, the Mach number of the aerodynamics (0: incompressible UVLM).
    shares : (n_modes, 3) or None, each mode's shares of out-of-plane bending, torsion and
        in-plane bending (:func:`~stability.flutter.basis_shares`), for mode labels.
    attrs : dict, what made the table (wing, alpha_deg, velocity the reference speed, m/s,
        deformed, tip_deflection m, dt s, source).
    """

    reduced_frequencies: np.ndarray
    q_hh: np.ndarray
    q_hg: np.ndarray | None
    semichord: float
    frequencies_hz: np.ndarray
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    mach: float = 0.0
    shares: np.ndarray | None = None
    attrs: dict = field(default_factory=dict)

    def __post_init__(self):
        k = np.atleast_1d(np.asarray(self.reduced_frequencies, dtype=float))
        if k.ndim != 1 or k.size < 2 or not np.all(np.isfinite(k)) or np.any(k < 0) or np.any(np.diff(k) <= 0):
            raise ValueError(f"reduced_frequencies must be an increasing 1-D array of at least two non-negative "
                             f"values, got {self.reduced_frequencies!r}")
        f = np.atleast_1d(np.asarray(self.frequencies_hz, dtype=float))
        n = f.size
        q = np.asarray(self.q_hh, dtype=complex)
        if q.shape != (k.size, n, n):
            raise ValueError(f"q_hh must be (n_k, n_modes, n_modes) = ({k.size}, {n}, {n}) for {k.size} reduced "
                             f"frequencies and {n} modes, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("q_hh has non-finite entries")
        g = None
        if self.q_hg is not None:
            g = np.asarray(self.q_hg, dtype=complex)
            if g.shape == (k.size, n, 1):
                g = g[:, :, 0]
            if g.shape != (k.size, n):
                raise ValueError(f"q_hg must be (n_k, n_modes) = ({k.size}, {n}), got shape {g.shape}")
        for name in ("mass", "damping", "stiffness"):
            m = np.asarray(getattr(self, name), dtype=float)
            if m.shape != (n, n):
                raise ValueError(f"{name} must be ({n}, {n}) for {n} modes, got shape {m.shape}")
            object.__setattr__(self, name, m)
        if not (np.isfinite(self.semichord) and self.semichord > 0):
            raise ValueError(f"semichord must be a positive length (m), got {self.semichord!r}")
        if self.shares is not None and np.shape(self.shares) != (n, 3):
            raise ValueError(f"shares must be ({n}, 3), got shape {np.shape(self.shares)}")
        object.__setattr__(self, "reduced_frequencies", k)
        object.__setattr__(self, "frequencies_hz", f)
        object.__setattr__(self, "q_hh", q)
        object.__setattr__(self, "q_hg", g)
        object.__setattr__(self, "semichord", float(self.semichord))
        object.__setattr__(self, "mach", float(self.mach))

    # ------------------------------------------------------------------ basics
    @property
    def k(self) -> np.ndarray:
        """The reduced frequencies (``reduced_frequencies``)."""
        return self.reduced_frequencies

    @property
    def n_modes(self) -> int:
        return self.frequencies_hz.size

    @property
    def masses(self) -> np.ndarray:
        """(n_modes,) the generalised masses (the mass matrix' diagonal)."""
        return np.diag(self.mass).copy()

    @property
    def k_range(self) -> tuple:
        """(lowest, highest) tabulated reduced frequency."""
        return float(self.k[0]), float(self.k[-1])

    def _spline(self, which: str):
        cache = self.__dict__.setdefault("_splines", {})
        if which not in cache:
            from scipy.interpolate import make_interp_spline

            data = self.q_hh if which == "hh" else self.q_hg
            if data is None:
                raise ValueError("this GAF table has no gust column (q_hg is None)")
            flat = data.reshape(self.k.size, -1)
            both = np.concatenate([flat.real, flat.imag], axis=1)
            cache[which] = make_interp_spline(self.k, both, k=min(3, self.k.size - 1))
        return cache[which]

    def _check_k(self, k, name: str = "k") -> np.ndarray:
        k = np.asarray(k, dtype=float)
        lo, hi = self.k_range
        span = 1e-9 * max(hi, 1.0)
        if not np.all(np.isfinite(k)) or np.any(k < lo - span) or np.any(k > hi + span):
            bad = k[~(np.isfinite(k) & (k >= lo - span) & (k <= hi + span))]
            raise ValueError(f"{name} = {bad.ravel()[:4]} is outside the GAF table's reduced frequencies "
                             f"[{lo:g}, {hi:g}] (no extrapolation: compute the table over a wider range)")
        return np.clip(k, lo, hi)

    def _evaluate(self, which: str, k, derivative: int):
        k = self._check_k(k)
        vals = self._spline(which)(k.ravel(), nu=derivative) if derivative else self._spline(which)(k.ravel())
        half = vals.shape[1] // 2
        out = vals[:, :half] + 1j * vals[:, half:]
        shape = (self.n_modes, self.n_modes) if which == "hh" else (self.n_modes,)
        return out.reshape(k.shape + shape)

    def at(self, k, derivative: int = 0) -> np.ndarray:
        """``Q_hh(ik)`` interpolated (a cubic spline through the table, real and imaginary parts),
        or its ``derivative``-th derivative with respect to k.

        Parameters
        ----------
        k : float or array_like
            Reduced frequencies within :attr:`k_range` (a ValueError outside it).
        derivative : int
            0 (the value), 1 or 2 (d/dk, d2/dk2).

        Returns
        -------
        complex ndarray, ``k.shape + (n_modes, n_modes)``.
        """
        if derivative not in (0, 1, 2):
            raise ValueError(f"derivative must be 0, 1 or 2, got {derivative!r}")
        return self._evaluate("hh", k, derivative)

    def gust_at(self, k, derivative: int = 0) -> np.ndarray:
        """``Q_hg(ik)`` interpolated as :meth:`at` (``k.shape + (n_modes,)``).

        Parameters
        ----------
        k : float or array_like
            Reduced frequencies within :attr:`k_range`.
        derivative : int
            0, 1 or 2.
        """
        if derivative not in (0, 1, 2):
            raise ValueError(f"derivative must be 0, 1 or 2, got {derivative!r}")
        return self._evaluate("hg", k, derivative)

    def roger(self, n_lags: int, lags=None, k_range=None) -> "RogerFit":
        """Roger's rational-function approximation of ``Q_hh`` (see :class:`RogerFit`).

        Parameters
        ----------
        n_lags : int
            Aerodynamic lag terms (each adds ``n_modes`` states), >= 0.
        lags : (n_lags,) array_like or None
            Reduced lag roots ``beta_l`` (positive, distinct); None: :func:`roger_lags`.
        k_range : (float, float) or None
            Fit the tabulated points within it (None: all of them).
        """
        return RogerFit.fit(self, n_lags, lags, k_range)

    def to_xarray(self):
        """The table as an ``xarray.Dataset``: ``q_hh`` (dims ``reduced_frequency``,
        ``force_mode``, ``motion_mode``; complex), ``q_hg`` (``reduced_frequency``,
        ``force_mode``), ``frequencies_hz``, ``mass``, ``damping``, ``stiffness``; ``semichord``
        and ``mach`` in the attrs (the format :func:`read_gaf` reads)."""
        from .results import _xarray

        xr = _xarray()
        n = self.n_modes
        coords = {"reduced_frequency": variable("reduced_frequency", self.k, "1", "k = omega b / V"),
                  "force_mode": np.arange(n), "motion_mode": np.arange(n)}
        data = {
            "q_hh": variable(("reduced_frequency", "force_mode", "motion_mode"), self.q_hh, "1",
                             "modal force / dynamic pressure per unit modal coordinate"),
            "frequencies_hz": variable("motion_mode", self.frequencies_hz, "Hz"),
            "mass": variable(("force_mode", "motion_mode"), self.mass, "kg", "modal mass"),
            "damping": variable(("force_mode", "motion_mode"), self.damping, "kg/s", "modal viscous damping"),
            "stiffness": variable(("force_mode", "motion_mode"), self.stiffness, "N/m", "modal stiffness"),
        }
        if self.q_hg is not None:
            data["q_hg"] = variable(("reduced_frequency", "force_mode"), self.q_hg, "1",
                                    "modal force / dynamic pressure per unit gust angle w_g / V")
        if self.shares is not None:
            coords["share"] = ["bending", "torsion", "in_plane"]
            data["shares"] = variable(("motion_mode", "share"), self.shares, "1")
        attrs = attrs_of(kind="gaf", semichord=self.semichord, mach=self.mach, **self.attrs)
        return xr.Dataset(data, coords, attrs=attrs)


def _gaf_attrs(ds_attrs: dict) -> dict:
    import json

    out = {}
    for key, value in ds_attrs.items():
        if key in ("kind", "semichord", "mach"):
            continue
        if isinstance(value, str) and value[:1] in "[{":
            try:
                value = json.loads(value)
            except ValueError:
                pass
        out[key] = value.item() if isinstance(value, np.generic) else value
    return out


def read_gaf(path) -> GAF:
    """Read a GAF table (and its modal basis) from a file.

    Two formats:

    - NetCDF (``.nc``) or Zarr (``.zarr``) as :meth:`GAF.save` writes it: variables ``q_hh``
      (dims reduced_frequency, force_mode, motion_mode; complex, or as ``q_hh__real`` and
      ``q_hh__imag``), optionally ``q_hg`` (reduced_frequency, force_mode), ``frequencies_hz``
      (motion_mode), ``mass``, ``damping``, ``stiffness`` (force_mode, motion_mode); the
      coordinate ``reduced_frequency``; attrs ``semichord`` (m) and optionally ``mach``.
    - NumPy ``.npz`` with the arrays ``reduced_frequencies`` (n_k,), ``q_hh`` (n_k, n, n) complex
      (or ``q_hh_real`` and ``q_hh_imag``), ``semichord`` (scalar, m), ``frequencies_hz`` (n,),
      and optionally ``q_hg`` (n_k, n) complex (or ``q_hg_real``/``q_hg_imag``), ``masses`` (n,)
      generalised masses (default 1) or the matrices ``mass``, ``stiffness`` (default
      ``masses (2 pi f)^2`` on the diagonal), ``damping`` (n, n) or ``damping_ratio`` (n,)
      (default 0), ``mach`` (default 0).

    The conventions are the module's (:mod:`stability.gaf`): ``k = omega b / V``, the forces
    ``q Q_hh(ik) eta``, time dependence ``exp(i omega t)``. A table from a code that uses
    ``exp(-i omega t)`` (or ``exp(st)`` with ``s = -i omega``) must be conjugated first.

    Parameters
    ----------
    path : str or path-like
        A ``.nc``, ``.zarr`` or ``.npz`` file.
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no GAF file at {str(path)!r}")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        return _gaf_from_arrays(arrays, str(path))
    if suffix not in (".nc", ".zarr"):
        raise ValueError(f"read_gaf: {str(path)!r} is neither '.npz' nor NetCDF ('.nc') / Zarr ('.zarr')")
    from .results import load

    ds = load(path)
    missing = [v for v in ("q_hh", "frequencies_hz") if v not in ds.variables] + \
        (["reduced_frequency"] if "reduced_frequency" not in ds.coords else []) + \
        (["semichord (attribute)"] if "semichord" not in ds.attrs else [])
    if missing:
        raise ValueError(f"read_gaf: {str(path)!r} lacks {missing}")
    arrays = {"reduced_frequencies": ds["reduced_frequency"].values, "q_hh": ds["q_hh"].values,
              "frequencies_hz": ds["frequencies_hz"].values, "semichord": float(ds.attrs["semichord"]),
              "mach": float(ds.attrs.get("mach", 0.0))}
    for name in ("q_hg", "mass", "damping", "stiffness", "shares"):
        if name in ds.variables:
            arrays[name] = ds[name].values
    return _gaf_from_arrays(arrays, str(path), _gaf_attrs(dict(ds.attrs)))


def _gaf_from_arrays(arrays: dict, source: str, attrs: dict | None = None) -> GAF:
    """A GAF from the arrays of a file (see :func:`read_gaf`), with errors naming the file."""

    def complex_of(name):
        if name in arrays:
            return np.asarray(arrays[name])
        if f"{name}_real" in arrays and f"{name}_imag" in arrays:
            return np.asarray(arrays[f"{name}_real"]) + 1j * np.asarray(arrays[f"{name}_imag"])
        return None

    required = ["reduced_frequencies", "semichord", "frequencies_hz"]
    missing = [n for n in required if n not in arrays] + (["q_hh"] if complex_of("q_hh") is None else [])
    if missing:
        raise ValueError(f"GAF file {source!r}: missing {missing} (see stability.read_gaf for the format)")
    f = np.atleast_1d(np.asarray(arrays["frequencies_hz"], dtype=float))
    n = f.size
    if "mass" in arrays:
        mass = np.asarray(arrays["mass"], dtype=float)
        masses = np.diag(mass) if mass.ndim == 2 else mass
    else:
        masses = np.ones(n) if "masses" not in arrays else np.atleast_1d(np.asarray(arrays["masses"], dtype=float))
        if masses.shape != (n,):
            raise ValueError(f"GAF file {source!r}: masses must be ({n},) for {n} frequencies_hz, got "
                             f"shape {masses.shape}")
        mass = np.diag(masses)
    w = 2 * np.pi * f
    if np.shape(masses) != (n,):
        raise ValueError(f"GAF file {source!r}: mass must be ({n}, {n}) for {n} frequencies_hz, got shape "
                         f"{np.shape(arrays['mass'])}")
    stiffness = np.asarray(arrays["stiffness"], dtype=float) if "stiffness" in arrays else np.diag(w ** 2 * masses)
    if "damping" in arrays:
        damping = np.asarray(arrays["damping"], dtype=float)
    else:
        ratio = np.broadcast_to(np.asarray(arrays.get("damping_ratio", 0.0), dtype=float), (n,))
        damping = np.diag(2 * ratio * w * masses)
    try:
        return GAF(np.asarray(arrays["reduced_frequencies"], dtype=float), complex_of("q_hh"), complex_of("q_hg"),
                   float(np.asarray(arrays["semichord"])), f, mass, damping, stiffness,
                   float(np.asarray(arrays.get("mach", 0.0))), arrays.get("shares"),
                   dict(attrs or {}, source=source))
    except ValueError as err:
        raise ValueError(f"GAF file {source!r}: {err}") from None


# --------------------------------------------------------------------------- Roger's RFA
def roger_lags(n_lags: int, k_max: float) -> np.ndarray:
    """Default reduced lag roots of Roger's approximation: ``beta_l = 1.7 k_max (l / (n_lags +
    1))^2``, l = 1..n_lags (a common choice spreading the lags over the fitted range; Tiffany &
    Adams, NASA TP-2776, 1988).

    Parameters
    ----------
    n_lags : int
        Number of lags, >= 0.
    k_max : float
        The highest fitted reduced frequency, positive.
    """
    l = np.arange(1, int(n_lags) + 1, dtype=float)
    return 1.7 * float(k_max) * (l / (n_lags + 1)) ** 2


@dataclass(frozen=True)
class RogerFit:
    """Roger's rational-function approximation of a GAF table (Roger, AGARD-CP-228, 1977)::

        Q(p_bar) ~ A_0 + A_1 p_bar + A_2 p_bar^2 + sum_l A_{2+l} p_bar / (p_bar + beta_l),

    ``p_bar = p b / V`` (``= ik`` on the imaginary axis), fitted by linear least squares on the
    real and imaginary parts at the tabulated reduced frequencies, each entry independently. As a
    time-domain model the lag terms are states ``x_l`` with ``dx_l/dt = deta/dt - (V/b) beta_l
    x_l`` (n_modes each), so the aeroelastic system is a finite state space at any speed
    (:meth:`statespace`).

    Attributes
    ----------
    lags : (n_lags,) the reduced lag roots ``beta_l``.
    coefficients : (3 + n_lags, n_modes, n_modes) real, ``A_0, A_1, A_2, A_3, ...``.
    reduced_frequencies : (n_fit,) the fitted k.
    error : float, the largest over the fitted k of ``||Q_fit(ik) - Q(ik)||_F / ||Q(ik)||_F``.
    errors : (n_fit,) that relative error at each fitted k.
    gaf : the table it was fitted to.
    """

    lags: np.ndarray
    coefficients: np.ndarray
    reduced_frequencies: np.ndarray
    error: float
    errors: np.ndarray
    gaf: GAF = field(repr=False)

    @classmethod
    def fit(cls, gaf: GAF, n_lags: int, lags=None, k_range=None) -> "RogerFit":
        """Fit ``gaf`` (see :meth:`GAF.roger`).

        Parameters
        ----------
        gaf : GAF
            The table.
        n_lags : int
            Lag terms, >= 0.
        lags : (n_lags,) array_like or None
            Reduced lag roots (None: :func:`roger_lags` of the highest fitted k).
        k_range : (float, float) or None
            The tabulated k fitted (None: all).
        """
        if isinstance(n_lags, bool) or int(n_lags) != n_lags or n_lags < 0:
            raise ValueError(f"n_lags must be a non-negative integer, got {n_lags!r}")
        n_lags = int(n_lags)
        k = gaf.k
        if k_range is not None:
            lo, hi = (float(x) for x in k_range)
            k = k[(k >= lo) & (k <= hi)]
        if 2 * k.size < 3 + n_lags:
            raise ValueError(f"Roger's fit with {n_lags} lags has {3 + n_lags} coefficients per entry; "
                             f"{k.size} reduced frequencies give only {2 * k.size} equations")
        if lags is None:
            lags = roger_lags(n_lags, max(k.max(), 1e-12))
        lags = np.atleast_1d(np.asarray(lags, dtype=float))
        if lags.shape != (n_lags,) or np.any(lags <= 0) or np.unique(lags).size != n_lags:
            raise ValueError(f"lags must be {n_lags} positive distinct reduced lag roots, got {lags!r}")
        basis = _roger_basis(1j * k, lags)                                 # (n_k, 3 + n_lags) complex
        system = np.vstack([basis.real, basis.imag])
        q = gaf.at(k)
        rhs = np.vstack([q.real.reshape(k.size, -1), q.imag.reshape(k.size, -1)])
        coef, *_ = np.linalg.lstsq(system, rhs, rcond=None)
        n = gaf.n_modes
        coefficients = coef.reshape(3 + n_lags, n, n)
        fitted = np.einsum("kc,cij->kij", basis, coefficients)
        errors = np.linalg.norm(fitted - q, axis=(1, 2)) / np.maximum(np.linalg.norm(q, axis=(1, 2)), 1e-300)
        return cls(lags, coefficients, k, float(errors.max()), errors, gaf)

    @property
    def n_lags(self) -> int:
        return self.lags.size

    def evaluate(self, p_bar) -> np.ndarray:
        """The approximation at reduced Laplace variables ``p_bar`` (complex; ``1j * k`` on the
        imaginary axis): ``p_bar.shape + (n_modes, n_modes)`` complex.

        Parameters
        ----------
        p_bar : complex or array_like
            ``p b / V``, dimensionless.
        """
        p = np.asarray(p_bar, dtype=complex)
        return np.einsum("kc,cij->kij", _roger_basis(p.ravel(), self.lags), self.coefficients).reshape(
            p.shape + (self.gaf.n_modes,) * 2)

    def statespace(self, velocity: float, density: float):
        """The aeroelastic system of the modal structure with this aerodynamics at one speed: a
        continuous-time ``control.StateSpace`` with states ``eta`` (n), ``eta_dot`` (n) and the
        lag states ``lag<l>_<j>`` (n per lag), inputs ``f<j>`` (external modal forces, N) and
        outputs ``eta<j>``::

            (M - q (b/V)^2 A_2) eta'' + (C - q (b/V) A_1) eta' + (K - q A_0) eta = q sum_l A_{2+l} x_l + f

        Parameters
        ----------
        velocity : float
            Free-stream speed, m/s, positive.
        density : float
            Air density, kg/m^3, positive.
        """
        import control

        A = self.state_matrix(velocity, density)
        n, nl = self.gaf.n_modes, self.n_lags
        m_bar = self.gaf.mass - 0.5 * density * self.gaf.semichord ** 2 * self.coefficients[2]
        B = np.zeros((A.shape[0], n))
        B[n:2 * n] = np.linalg.inv(m_bar)
        C = np.zeros((n, A.shape[0]))
        C[:, :n] = np.eye(n)
        states = ([f"eta{j}" for j in range(n)] + [f"eta_dot{j}" for j in range(n)]
                  + [f"lag{l}_{j}" for l in range(nl) for j in range(n)])
        return control.StateSpace(A, B, C, np.zeros((n, n)), inputs=[f"f{j}" for j in range(n)],
                                  outputs=[f"eta{j}" for j in range(n)], states=states)

    def state_matrix(self, velocity: float, density: float) -> np.ndarray:
        """The continuous state matrix of :meth:`statespace` ((2 + n_lags) n square, 1/s).

        Parameters
        ----------
        velocity : float
            m/s, positive.
        density : float
            kg/m^3, positive.
        """
        if not (np.isfinite(velocity) and velocity > 0 and np.isfinite(density) and density > 0):
            raise ValueError(f"velocity and density must be positive, got {velocity!r}, {density!r}")
        g, a = self.gaf, self.coefficients
        n, nl, b = g.n_modes, self.n_lags, g.semichord
        q = 0.5 * density * velocity ** 2
        m_bar = g.mass - q * (b / velocity) ** 2 * a[2]
        c_bar = g.damping - q * (b / velocity) * a[1]
        k_bar = g.stiffness - q * a[0]
        inv = np.linalg.inv(m_bar)
        size = (2 + nl) * n
        A = np.zeros((size, size))
        A[:n, n:2 * n] = np.eye(n)
        A[n:2 * n, :n] = -inv @ k_bar
        A[n:2 * n, n:2 * n] = -inv @ c_bar
        for l in range(nl):
            rows = slice((2 + l) * n, (3 + l) * n)
            A[n:2 * n, rows] = q * inv @ a[3 + l]
            A[rows, n:2 * n] = np.eye(n)
            A[rows, rows] = -(velocity / b) * self.lags[l] * np.eye(n)
        return A


def _roger_basis(p: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """(n_p, 3 + n_lags) complex: ``1, p, p^2, p / (p + beta_l)``."""
    p = np.asarray(p, dtype=complex)
    return np.column_stack([np.ones_like(p), p, p ** 2] + [p / (p + beta) for beta in lags])


# --------------------------------------------------------------------------- from the UVLM
#: Reduced frequencies of an automatic table: this many, 0 and then geometrically spaced.
AUTO_POINTS = 20
#: The highest reduced frequency of an automatic table, as a share of the UVLM step's Nyquist limit.
NYQUIST_SHARE = 0.8


def generalized_aero_forces(
    wing,
    modes=None,
    reduced_frequencies=None,
    mach: float = 0.0,
    equilibrium=None,
    alpha_deg: float | None = None,
    velocity: float | None = None,
    speed_range=None,
    device: str | None = None,
    settings=None,
    **options,
) -> GAF:
    """The generalised aerodynamic forces of a modal basis of ``wing`` from its linear UVLM.

    The beam is linearised about the undeformed (pitched) wing, or about ``equilibrium``, and
    projected on its modes (:class:`~stability.linear.ModalStructure`, as the state-space model
    of :func:`~stability.linear_model`) or on the given ``ModalBasis``; the linear UVLM (frozen
    wake, :func:`~stability.aeroelastic.linearise`) is driven by each mode's lattice displacement
    and velocity and by the convected gust, and its frequency response at ``z = exp(i omega dt)``
    gives the table (see :mod:`stability.gaf` for the conventions).

    Parameters
    ----------
    wing : WingModel or AeroelasticModel
        The wing.
    modes : None, int or ModalBasis
        The basis: None, the ``n_modes`` of ``settings`` (default 16); an int, that many modes of
        the beam; a :class:`ModalBasis` with ``shapes`` at the beam's nodes (modes from outside).
    reduced_frequencies : (n_k,) array_like or None
        Increasing ``k = omega b / V`` (b half the mean chord), in ``[0, k_nyquist)`` with
        ``k_nyquist = pi b / (V dt)`` of the UVLM's step (pi n_chord / 2 for uniform chordwise
        panels); well below it for accuracy (a wake wavelength is ``pi n_chord / k`` panels).
        None: ``AUTO_POINTS`` values,
        0 then geometric from 0.3 times the lowest mode's k at the top of ``speed_range`` to
        1.5 times the highest's at its bottom (capped at 0.8 of the Nyquist limit).
    mach : float
        Mach number; the UVLM is incompressible, so only 0 is computed (tables at other Mach
        numbers can be brought with :func:`read_gaf`).
    equilibrium : StaticEquilibrium, ModalRotationEquilibrium or None
        A static aeroelastic equilibrium of the same wing and root angle to linearise about (its
        speed is the reference speed; with the beam's modes the stiffness has its load
        stiffness; a given basis keeps its own matrices, and is what a
        :class:`~stability.ModalRotationEquilibrium` needs: its ``rotated_modes()``). None: the
        undeformed wing.
    alpha_deg : float or None
        Root pitch, deg (None: 0, the model's, or the equilibrium's).
    velocity : float or None
        Reference speed of the linear UVLM, m/s (None: the equilibrium's, else 1 m/s; the
        reduced table of the undeformed wing does not depend on it).
    speed_range : (float, float) or None
        m/s, the speeds the automatic table must serve (needed when ``reduced_frequencies`` is None).
    device : str or None
        Warp device (None: "cpu", or the model's).
    settings : LinearSettings or None
        ``n_modes``, ``damping_ratio``, ``convected_gust`` are used.
    **options
        The fields of :class:`~stability.LinearSettings` as keywords.
    """
    import aerowarp

    from .aeroelastic import linearise
    from .flutter import basis_shares
    from .model import as_model
    from .settings import LinearSettings, resolve

    if not (np.ndim(mach) == 0 and mach == 0):
        raise ValueError(f"mach = {mach!r}: the UVLM is incompressible and computes mach = 0 only "
                         f"(bring tables at other Mach numbers with stability.read_gaf)")
    if equilibrium is not None:
        if alpha_deg is None:
            alpha_deg = equilibrium.alpha_deg
        if velocity is not None and not np.isclose(velocity, equilibrium.velocity):
            raise ValueError(f"velocity = {velocity:g} m/s differs from the equilibrium's "
                             f"{equilibrium.velocity:g} m/s")
    model = as_model(wing, alpha_deg, device, "generalized_aero_forces")
    basis = None
    if isinstance(modes, ModalBasis):
        basis = modes
        if basis.shapes is None:
            raise ValueError("modes: a ModalBasis without shapes cannot drive the lattice (give shapes at "
                             "the beam's nodes)")
        n_nodes = model.beam.n_nodes
        if basis.shapes.shape[0] != n_nodes:
            raise ValueError(f"modes: the ModalBasis has shapes at {basis.shapes.shape[0]} nodes, the wing's beam "
                             f"has {n_nodes} (shapes must be (n_nodes, 6, n_modes) = ({n_nodes}, 6, "
                             f"{basis.n_modes}))")
    elif modes is not None:
        if isinstance(modes, bool) or np.ndim(modes) != 0 or int(modes) != modes or modes < 1:
            raise ValueError(f"modes must be None, a positive number of modes or a ModalBasis, got {modes!r}")
        options["n_modes"] = int(modes)
    settings = resolve(LinearSettings, settings, options, "generalized_aero_forces")
    if equilibrium is not None:
        model.check_result(equilibrium, "equilibrium")
        from .static import StaticEquilibrium

        if basis is None and not isinstance(equilibrium, StaticEquilibrium):
            raise ValueError("equilibrium: an equilibrium other than a StaticEquilibrium (a modal rotation one) "
                             "needs its modal basis, modes=equilibrium.rotated_modes()")
        condition = equilibrium.condition
    else:
        condition = model.condition(1.0 if velocity is None else velocity, 1.225)
    v = condition.velocity
    b = 0.5 * float(np.mean(model.wing.chord))
    if reduced_frequencies is not None:
        k = np.atleast_1d(np.asarray(reduced_frequencies, dtype=float))
        if k.ndim != 1 or k.size < 2 or not np.all(np.isfinite(k)) or np.any(np.diff(k) <= 0) or k[0] < 0:
            raise ValueError(f"reduced_frequencies must be an increasing 1-D array of at least two non-negative "
                             f"values, got {reduced_frequencies!r}")
    elif speed_range is None:
        raise ValueError("reduced_frequencies: give the reduced frequencies, or speed_range (m/s) to "
                         "choose them from the modes")
    else:
        lo, hi = (float(s) for s in speed_range)
        if not (0 < lo <= hi and np.isfinite(hi)):
            raise ValueError(f"speed_range must be (low, high) positive speeds, got {speed_range!r}")
    with aerowarp.blas_threads(model.device):
        if basis is None:
            stage = linearise(model, condition, settings, equilibrium is not None, equilibrium)
            structure, projected, reference = stage.structure, stage.projected, stage.reference
            mass, damping, stiffness = structure.M, structure.C, structure.K
            frequencies = np.asarray(structure.frequencies_hz, dtype=float)
            shares = basis_shares(structure, b)
        else:
            projected, reference, shares = _projected_basis(model, condition, equilibrium, basis,
                                                            settings.convected_gust, b)
            mass, damping, stiffness = basis.matrices()
            frequencies = basis.frequencies_hz
    n = frequencies.size
    dt = projected.dt
    k_nyquist = np.pi * b / (v * dt)
    if reduced_frequencies is None:
        k = auto_reduced_frequencies(frequencies, b, lo, hi, k_nyquist)
    else:
        if k[-1] >= k_nyquist:
            raise ValueError(f"reduced_frequencies must lie in [0, {k_nyquist:.4g}) (the Nyquist limit "
                             f"pi b / (V dt) of the UVLM's step), got [{k[0]:g}, {k[-1]:g}]")
    with aerowarp.blas_threads(model.device):
        q_hh, q_hg = _response(projected, n, k, v / b, dt, 0.5 * condition.density * v * v, v)
    attrs = dict(wing=model.wing.name, alpha_deg=model.alpha_deg, velocity=v, deformed=equilibrium is not None,
                 tip_deflection=0.0 if equilibrium is None else float(equilibrium.tip_displacement[2]),
                 dt=dt, k_nyquist=float(k_nyquist), source="aerowarp UVLM",
                 basis="beam" if basis is None else "given",
                 gust_reference="uniform" if reference is None else np.asarray(reference, dtype=float).tolist())
    return GAF(k, q_hh, q_hg, b, frequencies, mass, damping, stiffness, 0.0, shares, attrs)


def auto_reduced_frequencies(frequencies_hz, semichord: float, low: float, high: float, k_nyquist: float,
                             count: int = AUTO_POINTS) -> np.ndarray:
    """``count`` reduced frequencies serving modes of ``frequencies_hz`` between the speeds
    ``low`` and ``high`` (m/s): 0, then geometric from ``0.3 omega_min b / high`` to
    ``1.5 omega_max b / low`` (at most ``NYQUIST_SHARE`` of ``k_nyquist``).

    Parameters
    ----------
    frequencies_hz : (n,) array_like
        Hz.
    semichord : float
        m.
    low, high : float
        m/s.
    k_nyquist : float
        The UVLM step's Nyquist reduced frequency.
    count : int
        Points, >= 3.
    """
    w = 2 * np.pi * np.asarray(frequencies_hz, dtype=float)
    k_hi = min(1.5 * w.max() * semichord / low, NYQUIST_SHARE * k_nyquist)
    k_lo = min(0.3 * w.min() * semichord / high, 0.1 * k_hi)
    return np.concatenate([[0.0], np.geomspace(k_lo, k_hi, count - 1)])


def _response(projected, n: int, k: np.ndarray, v_over_b: float, dt: float, q: float, v: float):
    """``Q_hh`` (n_k, n, n) and ``Q_hg`` (n_k, n) from the projected UVLM (inputs ``[eta, eta',
    gust]``, the first n outputs the modal forces) at the reduced frequencies ``k``: all the
    shifted solves in one call (one shift per right-hand side)."""
    B = np.asarray(projected.B)
    C = np.asarray(projected.C)[:n]
    D = np.asarray(projected.D)[:n]
    omega = k * v_over_b
    rhs = np.concatenate([np.concatenate([B[:, :n] + 1j * w * B[:, n:2 * n], B[:, 2 * n:2 * n + 1]], axis=1)
                          for w in omega], axis=1)
    z = np.repeat(np.exp(1j * omega * dt), n + 1)
    x = projected.solve_shifted(z, rhs)
    h = (C @ x).reshape(n, k.size, n + 1).transpose(1, 0, 2)
    q_hh = (h[:, :, :n] + D[None, :, :n] + 1j * omega[:, None, None] * D[None, :, n:2 * n]) / q
    q_hg = (h[:, :, n] + D[None, :, 2 * n]) * v / q
    return q_hh, q_hg


def _projected_basis(model, condition, equilibrium, basis: ModalBasis, convected: bool, semichord: float):
    """The linear UVLM about the undeformed wing or ``equilibrium`` projected on a basis given at
    the beam's nodes (inputs ``[eta, eta', gust]``, outputs the modal forces), the gust's
    reference point (None: a uniform gust) and the basis' shape shares."""
    import aerowarp

    from .flutter import basis_shares
    from .linear import ring_transpose_matrix
    from .reduction import ConvectedGustSystem, convected_gust_maps, uniform_gust_map

    beam = model.beam
    state = equilibrium.beam_state if equilibrium is not None else model.undeformed(condition)
    strips = model.strips_for(condition)
    lattice = aerowarp.Lattice.from_grid(strips.vertices(state), symmetry=model.wing.symmetry)
    full = basis.shapes.reshape(-1, basis.n_modes)          # (n_dof, n) in the beam's dof order
    vertex_gain = np.asarray(strips.jacobian(state) @ full)
    n_c, n_s = strips.offsets_B.shape[:2]
    ring_force_gain = np.asarray((ring_transpose_matrix(n_c - 1, n_s - 1).T @ vertex_gain).T)
    wing = model.wing
    wake_rows = max(1, int(round(wing.wake_length_chords * wing.n_chord)))
    lin = aerowarp.LinearUVLM(lattice, np.array([condition.velocity, 0.0, 0.0]), condition.density, wake_rows,
                              device=model.device)
    n_v = vertex_gain.shape[0] // 3
    reference = np.array(lattice.surfaces[0][0, 0], dtype=float)
    gust = (convected_gust_maps(lattice, condition.velocity * lin.dt, reference) if convected
            else uniform_gust_map(n_v))
    projected = lin.project((vertex_gain, vertex_gain, gust), ring_force_gain)
    if convected:
        projected = ConvectedGustSystem(projected, 2 * basis.n_modes)
    shape_view = _ShapeView(beam, full[beam.free_dofs], basis.n_modes)
    return projected, reference if convected else None, basis_shares(shape_view, semichord)


@dataclass(frozen=True)
class _ShapeView:
    """What :func:`~stability.flutter.basis_shares` reads of a modal structure."""

    beam: object
    shapes: np.ndarray
    n_modes: int
