"""Frequency-domain flutter from generalised aerodynamic forces: the k-method, the p-k method and
the g-method, with V-g tables in the Nastran convention.

The flutter equation of a modal structure (mass ``M``, viscous damping ``C``, stiffness ``K``)
with the GAFs ``Q(p_bar)`` of :mod:`stability.gaf` (``p_bar = p b / V``, ``k = omega b / V``,
``q = rho V^2 / 2``) is

    [M p^2 + C p + K - q Q(p_bar)] eta = 0.

The table knows ``Q`` on the imaginary axis only, ``Q(ik)``; the methods differ in how they use it
off the axis (where a mode is damped):

- **k-method** (V-g): harmonic motion is forced with an artificial structural damping ``g``:
  ``[-omega^2 M + (1 + i g) K_c - q Q(ik)] eta = 0``, solved at each k as the eigenproblem
  ``(M + rho/2 (b/k)^2 Q(ik)) eta = lambda K_c eta`` with ``lambda = (1 + i g) / omega^2``;
  ``V = omega b / k``. ``K_c = K + i C Omega`` holds the viscous damping as the equivalent
  structural damping at each mode's natural frequency (``Omega`` their diagonal; exact for
  modal damping at resonance). ``g`` is the damping the motion needs, not the system's: only
  ``g = 0`` is a physical solution (the flutter point).
- **p-k** (Hassig 1971; MSC Nastran's PK): ``Q(ik) = Q_R + i Q_I`` is split into an aerodynamic
  stiffness and damping, ``Q ~ Q_R + (Q_I / k) p_bar``, and for each mode the real eigenproblem
  ``[M p^2 + (C - q (b/V) Q_I / k) p + (K - q Q_R)] eta = 0`` is iterated on k until the
  mode's root has ``Im(p) b / V = k``. The damping is exact at zero damping, approximate
  (zero-th order) elsewhere.
- **g-method** (Chen 2000): the first-order damping perturbation of the GAFs off the axis,
  ``Q(p_bar) ~ Q(ik) + (p_bar - ik) dQ/d(ik) = Q(ik) - k Q'(k) - i Q'(k) p_bar`` (``Q' = dQ/dk``
  from the table's spline), gives the complex eigenproblem ``[M p^2 + (C + i q (b/V) Q') p +
  (K - q (Q - k Q'))] eta = 0``, iterated on k as the p-k one: the damping is right to first
  order, and exact at zero damping. (Chen sweeps k to find every root; here each mode's root is
  continued from the previous speed, with secant steps on ``Im(p) b / V - k``.)

Damping conventions: a root ``p = omega (gamma + i)`` (rad/s); this library's damping ratio
``zeta = -Re(p) / |p|`` (positive: stable, as :class:`~stability.FlutterResult`); Nastran's
``g = 2 gamma = 2 Re(p) / Im(p)`` (positive: unstable), so that ``g = 2 zeta_N`` with Nastran's
damping ratio ``zeta_N = -zeta`` (to first order; exactly ``g = -2 zeta / sqrt(1 - zeta^2)``).
The k-method's ``g`` is the same quantity by construction: it reports ``p = omega (g/2 + i)``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .flutter import FlutterResult, find_events, track_modes
from .gaf import GAF, generalized_aero_forces

__all__ = ["FrequencyDomainResult", "frequency_domain_flutter", "k_method", "pk_method", "g_method",
           "vg_table", "nastran_g", "retracked"]

METHODS = ("pk", "g", "k")


@dataclass(frozen=True)
class FrequencyDomainResult(FlutterResult):
    """A :class:`~stability.FlutterResult` of a frequency-domain method, with the converged reduced
    frequencies.

    Attributes
    ----------
    velocities : (n_v,) m/s.
    eigenvalues : (n_v, n_modes) complex rad/s, the tracked roots (one per mode and speed: each
        method's eigenproblem is the mode's own).
    damping : (n_v, n_modes) damping ratio ``zeta = -Re(p) / |p|`` (positive: stable).
    frequency_hz : (n_v, n_modes) ``Im(p) / 2 pi``.
    tracked : (n_v, n_modes) complex rad/s, the roots ``p``.
    tip_deflection : (n_v,) m, the table's equilibrium's tip z (0 for the undeformed wing).
    onsets : list of FlutterEvent (:func:`~stability.flutter.find_events`).
    settings : dict, the method, density, modes, the table's k range and attrs, timings.
    model : the AeroelasticModel the table was computed on (None for a table given).
    damping_error, verified, refined : None (no reduced model, no refinement).
    mode_shares : (n_v, n_modes, 3) or None, from the table's ``shares``.
    reduced_frequency : (n_v, n_modes) the k of each tracked mode's root, ``Im(p) b / V`` (NaN
        where the k-method's branch does not reach the speed).
    method : "pk", "g" or "k".
    gaf : the GAF table the roots were found with.
    """

    reduced_frequency: np.ndarray | None = None
    method: str = "pk"
    gaf: GAF | None = dataclasses.field(default=None, repr=False)

    @property
    def g(self) -> np.ndarray:
        """(n_v, n_modes) Nastran's damping ``g = 2 Re(p) / Im(p)`` (positive: unstable)."""
        return nastran_g(self.tracked)

    def vg_table(self, mode: int | None = None):
        """The V-g table (see :func:`vg_table`).

        Parameters
        ----------
        mode : int or None
            One tracked mode (None: all).
        """
        return vg_table(self, mode)

    def to_xarray(self):
        """:meth:`FlutterResult.to_xarray` with ``g`` and ``reduced_frequency`` (dims velocity,
        mode) and the method in the attrs."""
        from .results import variable

        ds = super().to_xarray()
        ds["g"] = variable(("velocity", "mode"), self.g, "1", "Nastran's g = 2 Re(p) / Im(p), positive unstable")
        if self.reduced_frequency is not None:
            ds["reduced_frequency"] = variable(("velocity", "mode"), self.reduced_frequency, "1", "k = omega b / V")
        ds.attrs["method"] = self.method
        return ds


def nastran_g(roots) -> np.ndarray:
    """Nastran's damping ``g = 2 gamma = 2 Re(p) / Im(p)`` of roots ``p = omega (gamma + i)``
    (positive: unstable; NaN for a root on the real axis).

    Parameters
    ----------
    roots : complex array_like
        rad/s.
    """
    p = np.asarray(roots, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(p.imag != 0, 2 * p.real / np.abs(p.imag), np.nan)


def vg_table(result: FlutterResult, mode: int | None = None):
    """The V-g table of a flutter result (any: a frequency-domain method's or
    :func:`~stability.flutter_sweep`'s): one row per speed and mode.

    Columns: ``velocity`` (m/s), ``mode`` (index), ``label`` (``result.mode_types``),
    ``reduced_frequency`` (k = omega b / V; NaN where unknown), ``frequency_hz``, ``zeta`` (the
    damping ratio, positive stable), ``g`` (Nastran's, ``2 Re(p) / Im(p)``, positive unstable),
    ``real_part`` (Re p, 1/s).

    Parameters
    ----------
    result : FlutterResult
    mode : int or None
        One tracked mode (None: all).

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    n_v, n = result.damping.shape
    modes = range(n) if mode is None else [int(mode)]
    if mode is not None and not 0 <= int(mode) < n:
        raise ValueError(f"mode must be in 0..{n - 1}, got {mode!r}")
    k = getattr(result, "reduced_frequency", None)
    if k is None:
        k = np.full((n_v, n), np.nan)
    labels = result.mode_types
    g = nastran_g(result.tracked)
    rows = [dict(velocity=float(result.velocities[i]), mode=j, label=labels[j], reduced_frequency=float(k[i, j]),
                 frequency_hz=float(result.frequency_hz[i, j]), zeta=float(result.damping[i, j]), g=float(g[i, j]),
                 real_part=float(result.tracked[i, j].real))
            for j in modes for i in range(n_v)]
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- the driver
def frequency_domain_flutter(
    wing,
    velocities,
    density: float = 1.225,
    method="pk",
    gafs: GAF | None = None,
    n_modes=None,
    alpha_deg: float | None = None,
    reduced_frequencies=None,
    n_tracked: int | None = None,
    tol: float = 1e-8,
    max_iter: int = 60,
    k_points: int = 400,
    device: str | None = None,
    settings=None,
    **options,
) -> FrequencyDomainResult:
    """Flutter of ``wing`` (or of a GAF table) over ``velocities`` by the k, p-k or g-method.

    Parameters
    ----------
    wing : WingModel, AeroelasticModel or None
        The wing whose GAFs are computed (:func:`~stability.generalized_aero_forces`, undeformed
        at ``alpha_deg``) when ``gafs`` is None; with ``gafs`` it may be None.
    velocities : (n_v,) array_like
        Increasing free-stream speeds, m/s.
    density : float
        Air density, kg/m^3.
    method : {"pk", "g", "k"} or callable
        The method (module docstring), or a function with the signature of :func:`pk_method`.
    gafs : GAF or None
        A table to use (from :func:`~stability.generalized_aero_forces` or
        :func:`~stability.read_gaf`) instead of computing one; it must cover the reduced
        frequencies the modes need (a ValueError names the speed and mode otherwise).
    n_modes : int, ModalBasis or None
        The basis of a computed table (``modes`` of :func:`~stability.generalized_aero_forces`;
        None: the settings' ``n_modes``).
    alpha_deg : float or None
        Root pitch of a computed table, deg.
    reduced_frequencies : array_like or None
        Of a computed table (None: chosen from the modes and ``velocities``).
    n_tracked : int or None
        The lowest modes followed (default all of the table's).
    tol : float
        p-k and g: convergence of each root's reduced frequency, relative.
    max_iter : int
        p-k and g: secant iterations per speed before a RuntimeError naming the mode.
    k_points : int
        k-method: reduced frequencies of its sweep (geometric over the table's positive range).
    device : str or None
        Warp device of a computed table.
    settings : LinearSettings or None
        Of a computed table (``n_modes``, ``damping_ratio``, ``convected_gust``).
    **options
        The fields of :class:`~stability.LinearSettings` as keywords.

    Returns
    -------
    FrequencyDomainResult
        A FlutterResult (``plot_vg``, ``to_xarray``, ``onsets``, ``flutter_speed``) with the
        roots' reduced frequencies and :meth:`~FrequencyDomainResult.vg_table`.
    """
    velocities = np.asarray(velocities, dtype=float)
    if velocities.ndim != 1 or velocities.size < 2 or np.any(np.diff(velocities) <= 0) or velocities[0] <= 0:
        raise ValueError("velocities must be an increasing 1-D array of at least two positive speeds (m/s)")
    if not (np.ndim(density) == 0 and np.isfinite(density) and density > 0):
        raise ValueError(f"density must be positive (kg/m^3), got {density!r}")
    solver = _solver(method)
    t0 = time.perf_counter()
    model = None
    if gafs is None:
        if wing is None:
            raise ValueError("frequency_domain_flutter: give a wing or a GAF table (gafs=)")
        from .model import as_model

        model = as_model(wing, alpha_deg, device, "frequency_domain_flutter")
        gafs = generalized_aero_forces(model, n_modes, reduced_frequencies,
                                       speed_range=(float(velocities[0]), float(velocities[-1])),
                                       settings=settings, **options)
    else:
        if not isinstance(gafs, GAF):
            raise TypeError(f"gafs must be a stability.GAF (generalized_aero_forces, read_gaf), got "
                            f"{type(gafs).__name__}")
        if n_modes is not None or reduced_frequencies is not None or settings is not None or options:
            raise ValueError("frequency_domain_flutter: n_modes, reduced_frequencies, settings and LinearSettings "
                             "keywords make a table; they cannot be used with gafs=")
        if wing is not None:
            from .model import AeroelasticModel

            model = wing if isinstance(wing, AeroelasticModel) else None
    t1 = time.perf_counter()
    n_tracked = gafs.n_modes if n_tracked is None else int(n_tracked)
    if not 1 <= n_tracked <= gafs.n_modes:
        raise ValueError(f"n_tracked must be in 1..{gafs.n_modes} (the table's modes), got {n_tracked}")
    kwargs = dict(k_points=k_points) if solver is k_method else dict(tol=tol, max_iter=max_iter)
    roots, vectors, k = retracked(*solver(gafs, velocities, density, n_tracked, **kwargs))
    t2 = time.perf_counter()
    name = next((m for m, f in _SOLVERS.items() if f is solver), getattr(solver, "__name__", "custom"))
    with np.errstate(invalid="ignore", divide="ignore"):
        damping = -roots.real / np.abs(roots)
    freq = roots.imag / (2 * np.pi)
    tip = np.full(velocities.size, float(gafs.attrs.get("tip_deflection", 0.0)))
    events = find_events(velocities, damping, freq, tip)
    shares = None
    if gafs.shares is not None:
        weights = np.abs(vectors) ** 2                                      # (n_v, n, n_t)
        weights = weights / np.maximum(weights.sum(axis=1, keepdims=True), 1e-300)
        shares = np.einsum("vnt,ns->vts", np.nan_to_num(weights), gafs.shares)
    info = dict(method=name, density=float(density), n_modes=gafs.n_modes, n_tracked=n_tracked,
                semichord=gafs.semichord, k_range=list(gafs.k_range), mach=gafs.mach,
                gaf={k_: v for k_, v in gafs.attrs.items()}, timings=dict(gaf=t1 - t0, solve=t2 - t1))
    if model is not None:
        info["alpha_deg"] = model.alpha_deg
    return FrequencyDomainResult(velocities, roots.copy(), damping, freq, roots, tip, events, info, model,
                                 None, None, shares, None, k, name, gafs)


def retracked(roots: np.ndarray, vectors: np.ndarray, k: np.ndarray) -> tuple:
    """The roots (n_v, n_t), their vectors (n_v, n, n_t) and reduced frequencies (n_v, n_t)
    with the modes followed across the speeds by their shapes' correlation and the roots'
    distance (:func:`~stability.flutter.track_modes`, as :func:`~stability.flutter_sweep`
    follows its modes): a continuation that swaps two modes at a coalescence is undone. Speeds
    where a root is missing (NaN: the k-method's branches) are left as they are."""
    if not (np.all(np.isfinite(roots)) and np.all(np.isfinite(vectors))):
        return roots, vectors, k
    _, order = track_modes(list(roots), list(vectors), return_order=True)
    rows = np.arange(roots.shape[0])[:, None]
    return roots[rows, order], np.stack([x[:, o] for x, o in zip(vectors, order)]), k[rows, order]


def _solver(method):
    if callable(method):
        return method
    if method not in _SOLVERS:
        raise ValueError(f"method must be one of {list(_SOLVERS)} or a callable, got {method!r}")
    return _SOLVERS[method]


# --------------------------------------------------------------------------- p-k and g
def _structure(gaf: GAF, n_tracked: int):
    """The natural frequencies (rad/s) and shapes of the table's modal structure, lowest first."""
    import scipy.linalg as sla

    w2, vec = sla.eig(gaf.stiffness, gaf.mass)
    order = np.argsort(w2.real)[:n_tracked]
    return np.sqrt(np.maximum(w2.real[order], 0.0)), vec[:, order]


#: Newton steps of a root at one k before every root of the state form is computed instead.
NEWTON_STEPS = 12
#: Two modes' roots closer than this (relative) are one root.
SAME_ROOT = 1e-6


def _duplicates(roots: np.ndarray, refs: np.ndarray) -> np.ndarray:
    """The modes whose root another mode holds, nearer its own reference (indices)."""
    closeness = np.abs(roots - refs) / np.maximum(np.abs(refs), 1e-300)
    kept, dup = [], []
    for j in np.argsort(closeness):
        if any(abs(roots[j] - roots[i]) <= SAME_ROOT * abs(roots[j]) for i in kept):
            dup.append(j)
        else:
            kept.append(j)
    return np.array(sorted(dup), dtype=int)


def _continued_roots(gaf: GAF, velocities, density: float, n_tracked: int, tol: float, max_iter: int,
                     matrices, name: str):
    """The roots of each mode over the speeds, continued from the natural frequencies and
    converged at each speed on ``Im(p) b / V = k`` (secant steps in k, all modes at once).

    ``matrices(k, V, q)`` gives the aerodynamic damping and stiffness added to the structure's,
    ``(n_t, n, n)`` each, for one k per tracked mode. Returns roots (n_v, n_t), vectors
    (n_v, n, n_t), k (n_v, n_t)."""
    n, b = gaf.n_modes, gaf.semichord
    M, C, K = gaf.mass, gaf.damping, gaf.stiffness
    inv_m = np.linalg.inv(M)
    lo, hi = gaf.k_range
    omega, shapes = _structure(gaf, n_tracked)
    p_ref = 1j * omega.astype(complex)
    vec_ref = shapes.astype(complex)
    roots = np.empty((velocities.size, n_tracked), dtype=complex)
    vectors = np.empty((velocities.size, n, n_tracked), dtype=complex)
    ks = np.empty((velocities.size, n_tracked))
    eye = np.eye(n)
    k_floor = 1e-3 * hi          # the tolerance's floor: a root that turns real converges at k = 0

    def eig_pick(_, C1, K0, refs, vrefs, avoid=None):
        """Every root of the state form; each mode's the nearest to its reference (the shapes'
        correlation breaking ties, a root in the lower half plane penalised, and one of
        ``avoid``, roots other modes hold, excluded)."""
        m = refs.size
        A = np.zeros((m, 2 * n, 2 * n), dtype=complex)
        A[:, :n, n:] = eye
        A[:, n:, :n] = -inv_m @ K0
        A[:, n:, n:] = -inv_m @ C1
        lam, vec = np.linalg.eig(A)
        shape = vec[:, :n, :]
        mac = np.abs(np.einsum("tn,tnm->tm", vrefs.conj().T, shape)) ** 2 / np.maximum(
            np.sum(np.abs(shape) ** 2, axis=1) * np.sum(np.abs(vrefs) ** 2, axis=0)[:, None], 1e-300)
        scale = np.maximum(np.abs(refs), 1e-9)[:, None]
        cost = np.abs(lam - refs[:, None]) / scale - 0.1 * mac + 10.0 * (lam.imag < -1e-9 * scale)
        if avoid is not None and np.size(avoid):
            held = np.abs(lam[:, :, None] - np.asarray(avoid)[None, None, :]) <= SAME_ROOT * np.abs(lam)[:, :, None]
            cost = cost + 100.0 * held.any(axis=2)
        pick = np.argmin(cost, axis=1)
        t = np.arange(m)
        return lam[t, pick], shape[t, :, pick].T

    def solve(k, v, q, refs, vrefs, full: bool = False, avoid=None):
        """Each mode's root of ``M p^2 + (C + C_a(k)) p + K + K_a(k)`` near ``refs``: Newton's
        iteration for the nonlinear eigenproblem (``x <- T(p)^-1 T'(p) x``, ``p <- p - x.x /
        x.y``) from the reference root and shape; where it does not settle near the reference
        (or with ``full``), every root of the state form and the nearest one."""
        c_a, k_a = matrices(k, v, q)
        C1, K0 = C[None] + c_a, K[None] + k_a
        if full or avoid is not None:
            return eig_pick(None, C1, K0, refs, vrefs, avoid)
        p, x = refs.astype(complex).copy(), vrefs.T.astype(complex).copy()[:, :, None]     # (m, n, 1)
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        ok = np.zeros(refs.size, dtype=bool)
        for _ in range(NEWTON_STEPS):
            T = M[None] * (p ** 2)[:, None, None] + C1 * p[:, None, None] + K0
            dT = 2 * M[None] * p[:, None, None] + C1
            try:
                y = np.linalg.solve(T, dT @ x)
            except np.linalg.LinAlgError:       # p is a root to machine precision
                ok[:] = True
                break
            step = (np.sum(np.conj(x) * x, axis=(1, 2)) / np.sum(np.conj(x) * y, axis=(1, 2)))
            p = p - step
            x = y / np.linalg.norm(y, axis=1, keepdims=True)
            ok = np.abs(step) <= 1e-12 * np.abs(p)
            if np.all(ok):
                break
        far = np.abs(p - refs) > 0.25 * np.maximum(np.abs(refs), 1e-9)
        bad = ~ok | far | (p.imag < -1e-9 * np.abs(p))
        if np.any(bad):
            p_b, x_b = eig_pick(None, C1[bad], K0[bad], refs[bad], vrefs[:, bad])
            p[bad], x[bad, :, 0] = p_b, x_b.T
        return p, x[:, :, 0].T

    def converge(v, q, k0, refs, vrefs, full, avoid=None):
        """The modes' roots at one speed: secant steps in k from ``k0`` (all modes at once)."""
        p0, e0 = solve(k0, v, q, refs, vrefs, full, avoid)
        f0 = p0.imag * b / v - k0
        done = np.abs(f0) <= tol * np.maximum(k0, k_floor)
        k1 = np.where(done, k0, np.clip(k0 + f0, lo, hi))
        for _ in range(max_iter):
            if np.all(done):
                break
            act = np.flatnonzero(~done)          # the modes still iterating
            p1, e1 = p0.copy(), e0.copy()
            p1[act], e1[:, act] = solve(k1[act], v, q, p0[act], e0[:, act], False, avoid)
            f1 = p1.imag * b / v - k1
            converged = np.abs(f1) <= tol * np.maximum(k1, k_floor)
            slope = np.where(np.abs(k1 - k0) > 0, (f1 - f0) / np.where(k1 != k0, k1 - k0, 1.0), -1.0)
            slope = np.where(np.abs(slope) > 1e-12, slope, -1.0)
            step = np.where(converged | done, 0.0, -f1 / slope)
            k0 = np.where(done, k0, k1)
            f0 = np.where(done, f0, f1)
            p0, e0 = p1, e1
            done = done | converged
            k1 = np.clip(k1 + step, lo, hi)
            stuck = ~done & (k1 == k0) & ((k1 == lo) | (k1 == hi))
            if np.any(stuck):
                j = int(np.flatnonzero(stuck)[0])
                want = k0[j] + f0[j]
                raise ValueError(f"{name} at {v:g} m/s: mode {j} needs k = {want:.4g}, outside the GAF table's "
                                 f"reduced frequencies [{lo:g}, {hi:g}] (compute the table over a wider range)")
        else:
            if not np.all(done):
                j = int(np.flatnonzero(~done)[0])
                raise RuntimeError(f"{name} at {v:g} m/s: mode {j}'s reduced frequency did not converge in "
                                   f"{max_iter} iterations (k = {k1[j]:.6g}, residual {f0[j]:.2e})")
        return p0, e0, k0

    for i, v in enumerate(velocities):
        q = 0.5 * density * v * v
        p, e, k = converge(v, q, np.clip(p_ref.imag * b / v, lo, hi), p_ref, vec_ref, i == 0)
        # two modes on one root (near a coalescence): the one farther from its reference takes
        # the nearest other root
        dup = _duplicates(p, p_ref)
        if dup.size:
            keep = np.setdiff1d(np.arange(p.size), dup)
            p[dup], e[:, dup], k[dup] = converge(v, q, k[dup], p_ref[dup], vec_ref[:, dup], True, p[keep])
        roots[i], vectors[i], ks[i] = p, e, k
        p_ref, vec_ref = roots[i].copy(), vectors[i].copy()
    return roots, vectors, ks


def pk_method(gaf: GAF, velocities, density: float, n_tracked: int | None = None, tol: float = 1e-8,
              max_iter: int = 60):
    """The p-k method (module docstring) on a GAF table.

    Parameters
    ----------
    gaf : GAF
    velocities : (n_v,) array_like
        m/s, increasing (each speed's roots start from the previous speed's).
    density : float
        kg/m^3.
    n_tracked : int or None
        The lowest modes followed (None: all).
    tol : float
        Relative convergence of each root's reduced frequency.
    max_iter : int
        Secant iterations per speed.

    Returns
    -------
    roots : (n_v, n_t) complex, rad/s. vectors : (n_v, n_modes, n_t) modal amplitudes.
    k : (n_v, n_t) reduced frequencies.
    """
    b = gaf.semichord

    def matrices(k, v, q):
        Q = gaf.at(k)
        # Q_I / k, its limit dQ_I/dk at k = 0
        small = k < 1e-10
        ratio = Q.imag / np.where(small, 1.0, k)[:, None, None]
        if np.any(small):
            ratio[small] = gaf.at(k[small], 1).imag
        return -q * (b / v) * ratio, -q * Q.real

    n_t = gaf.n_modes if n_tracked is None else int(n_tracked)
    return _continued_roots(gaf, np.asarray(velocities, dtype=float), density, n_t, tol, max_iter, matrices, "p-k")


def g_method(gaf: GAF, velocities, density: float, n_tracked: int | None = None, tol: float = 1e-8,
             max_iter: int = 60):
    """The g-method (module docstring) on a GAF table; the arguments and returns of
    :func:`pk_method`.

    Parameters
    ----------
    gaf, velocities, density, n_tracked, tol, max_iter
        As :func:`pk_method`'s (the table; m/s, increasing; kg/m^3; the lowest modes followed;
        the reduced frequency's relative convergence; secant iterations per speed).
    """
    b = gaf.semichord

    def matrices(k, v, q):
        Q = gaf.at(k)
        dQ = gaf.at(k, 1)
        return 1j * q * (b / v) * dQ, -q * (Q - k[:, None, None] * dQ)

    n_t = gaf.n_modes if n_tracked is None else int(n_tracked)
    return _continued_roots(gaf, np.asarray(velocities, dtype=float), density, n_t, tol, max_iter, matrices,
                            "g-method")


# --------------------------------------------------------------------------- k-method
def k_method(gaf: GAF, velocities, density: float, n_tracked: int | None = None, k_points: int = 400):
    """The k-method (V-g; module docstring) on a GAF table: the eigenproblem at ``k_points``
    reduced frequencies (geometric over the table's positive range, downwards: increasing
    speed), the branches followed by the eigenvectors' correlation, then each branch's ``g`` and
    frequency interpolated at ``velocities`` (linearly in V; NaN where the branch does not reach
    a speed; a branch whose speed turns back is cut there).

    Parameters
    ----------
    gaf : GAF
    velocities : (n_v,) array_like
        m/s, increasing.
    density : float
        kg/m^3.
    n_tracked : int or None
        The lowest modes (at the highest k) followed (None: all).
    k_points : int
        Reduced frequencies of the sweep, >= 4.

    Returns
    -------
    The returns of :func:`pk_method`; the roots are ``p = omega (g / 2 + i)``.
    """
    import scipy.linalg as sla

    velocities = np.asarray(velocities, dtype=float)
    n, b = gaf.n_modes, gaf.semichord
    n_t = n if n_tracked is None else int(n_tracked)
    if int(k_points) != k_points or k_points < 4:
        raise ValueError(f"k_points must be an integer >= 4, got {k_points!r}")
    positive = gaf.k[gaf.k > 0]
    lo, hi = (positive[0], gaf.k[-1]) if positive.size else (None, None)
    if lo is None or hi <= lo:
        raise ValueError("the k-method needs a GAF table with at least two positive reduced frequencies")
    ks = np.geomspace(hi, lo, int(k_points))
    omega_n, _ = _structure(gaf, n)
    k_c = gaf.stiffness + 1j * gaf.damping @ np.diag(omega_n)
    Q = gaf.at(ks)
    lams, vecs = [], []
    for k, q_k in zip(ks, Q):
        lam, vec = sla.eig(gaf.mass + 0.5 * density * (b / k) ** 2 * q_k, k_c)
        keep = np.argsort(-lam.real)[:n]         # the largest 1/omega^2: lowest frequencies first
        lams.append(lam[keep])
        vecs.append(vec[:, keep])
    with np.errstate(invalid="ignore", divide="ignore"):
        proxies = [np.sqrt(1.0 / np.maximum(l.real, 1e-300)) * (0.5 * l.imag / l.real + 1j) for l in lams]
    tracked, order = track_modes(proxies, vecs, return_order=True)
    vectors_k = np.stack([v[:, o] for v, o in zip(vecs, order)])          # (n_k, n, n)
    first = np.argsort(tracked[0].imag)[:n_t]
    tracked, vectors_k = tracked[:, first], vectors_k[:, :, first]
    omega = tracked.imag
    gamma = tracked.real / omega
    speed = omega * b / ks[:, None]
    roots = np.full((velocities.size, n_t), np.nan, dtype=complex)
    vectors = np.full((velocities.size, n, n_t), np.nan, dtype=complex)
    kv = np.full((velocities.size, n_t), np.nan)
    for j in range(n_t):
        v_j = speed[:, j]
        ok = np.isfinite(v_j) & np.isfinite(gamma[:, j]) & (omega[:, j] > 0)
        # the branch while its speed increases (k decreasing)
        idx = np.flatnonzero(ok)
        if idx.size < 2:
            continue
        run = [idx[0]]
        for i in idx[1:]:
            if v_j[i] > v_j[run[-1]]:
                run.append(i)
            else:
                break
        run = np.array(run)
        inside = (velocities >= v_j[run[0]]) & (velocities <= v_j[run[-1]])
        vv = velocities[inside]
        w = np.interp(vv, v_j[run], omega[run, j])
        g = np.interp(vv, v_j[run], 2 * gamma[run, j])
        roots[inside, j] = w * (0.5 * g + 1j)
        kv[inside, j] = w * b / vv
        pos = np.interp(vv, v_j[run], np.arange(run.size))
        nearest = run[np.clip(np.round(pos).astype(int), 0, run.size - 1)]
        vectors[inside, :, j] = vectors_k[nearest, :, j]
    return roots, vectors, kv


_SOLVERS = {"pk": pk_method, "g": g_method, "k": k_method}
