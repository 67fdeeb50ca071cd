"""Flutter analysis: eigenvalues against speed, mode tracking, onset and restabilisation speeds.

At each speed the coupled system gives continuous-time eigenvalues ``lambda`` (rad/s) and
eigenvectors. The aeroelastic modes are the eigenvalues (upper half plane) whose eigenvectors sit
mostly in the structural states; they are followed from one speed to the next by the correlation
of their structural parts (complex MAC), with the frequency distance as a tie-breaker. For each
tracked mode: frequency ``Im(lambda)/2pi`` (Hz) and damping ratio
``zeta = -Re(lambda)/|lambda|`` (positive: stable). An onset is a speed where a mode's damping
ratio crosses zero from positive to negative, a restabilisation the reverse; both are located by
linear interpolation between the two speeds that bracket the crossing, with the frequency (and the
tip deflection, where known) interpolated alike.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .exceptions import Interrupted
from .results import Saved

__all__ = ["FlutterEvent", "FlutterResult", "flutter_sweep", "select_structural_modes", "track_modes",
           "find_events", "plot_vg", "plot_root_locus", "StructuralModeError", "basis_shares", "MODE_TYPES"]


class StructuralModeError(RuntimeError):
    """Fewer oscillatory structural modes than asked to track were found at a speed."""


@dataclass(frozen=True)
class FlutterEvent:
    """A zero crossing of a mode's damping, its values interpolated linearly between the two
    speeds of the sweep around it.

    Attributes
    ----------
    speed : float
        Free-stream speed of the crossing, m/s.
    frequency_hz : float
        The mode's frequency at the crossing, Hz.
    tip_deflection : float
        z (G) displacement of the reference equilibrium's tip at the crossing, m (NaN if
        unknown).
    kind : str
        "onset" (the mode becomes unstable), "restabilisation", or "divergence": the sweep's
        static equilibrium failed at ``speed`` (no equilibrium near the previous speed's; the
        sweep ends there, frequency 0, mode -1).
    mode : int
        Index of the tracked mode (a column of ``FlutterResult.damping``; -1 for a divergence).
    uncertain : bool
        The mode's negative damping on the unstable side of the crossing stays within the
        reduced model's error estimate (``FlutterResult.damping_error``) at every speed: the
        reduced model cannot tell whether the mode goes unstable. Not a flutter speed.
    bracket : (float, float) or None
        The two speeds of the result between which the crossing is interpolated, m/s: adjacent
        speeds of the sweep, or with ``flutter_sweep(refine=True)`` the final bracket of the
        refinement (at most ``refine_tol`` wide). None for a divergence.
    """

    speed: float
    frequency_hz: float
    tip_deflection: float
    kind: str
    mode: int
    uncertain: bool = False
    bracket: tuple | None = None


@dataclass(frozen=True)
class FlutterResult(Saved):
    """Eigenvalues and tracked modes over a speed sweep.

    Attributes
    ----------
    velocities : (n_v,) m/s.
    eigenvalues : (n_v, n_eig) complex rad/s, all continuous-time eigenvalues at each speed
        (padded with NaN where a speed has fewer).
    damping : (n_v, n_modes) damping ratio of each tracked mode (positive: stable).
    frequency_hz : (n_v, n_modes).
    tracked : (n_v, n_modes) complex, the tracked eigenvalues.
    tip_deflection : (n_v,) m, tip z of the reference equilibrium at each speed.
    onsets : list of FlutterEvent, in order of speed.
    settings : what made the sweep: density, alpha_deg, deformed, n_modes, gravity, device,
        ``linear`` (the LinearSettings) and per-speed ``timings``.
    model : the AeroelasticModel of the sweep (None for a result built by hand).
    mode_shares : (n_v, n_modes, 3) or None
        Each tracked mode's shares of out-of-plane bending, torsion and in-plane bending at each
        speed (:func:`basis_shares` of the modal basis, weighted by the squared modal
        amplitudes of its eigenvector; they sum to 1).
    damping_error : (n_v, n_modes) or None
        The reduced model's estimate of each tracked damping ratio's error
        (:class:`~stability.fullorder.RomError`; 0 where the full-order model verified it, NaN
        where none was made), None without error control.
    verified : (n_v, n_modes) bool or None
        Where the damping is the full-order model's (``flutter_sweep(verify=True)``: the modes
        whose damping's sign the reduced model could not decide).
    refined : (n_v,) bool or None
        The speeds that ``flutter_sweep(refine=True)`` added to bracket the events (False: the
        speeds asked for); None without refinement.
    """

    velocities: np.ndarray
    eigenvalues: np.ndarray
    damping: np.ndarray
    frequency_hz: np.ndarray
    tracked: np.ndarray
    tip_deflection: np.ndarray
    onsets: list
    settings: dict = field(default_factory=dict)
    model: object = field(default=None, repr=False)
    damping_error: np.ndarray | None = None
    verified: np.ndarray | None = None
    mode_shares: np.ndarray | None = None
    refined: np.ndarray | None = None

    @property
    def mode_types(self) -> list:
        """Each tracked mode's label at the first speed, by its shape: "OOP" (out-of-plane
        bending), "T" (torsion) or "IP" (in-plane bending), the largest share of
        :attr:`mode_shares`, numbered by frequency within its type ("OOP1", "T1", "OOP2", ...)."""
        if self.mode_shares is None:
            return [f"mode {j}" for j in range(self.damping.shape[1])]
        kinds = np.argmax(self.mode_shares[0], axis=1)
        order = np.argsort(self.frequency_hz[0])
        labels, count = [None] * kinds.size, dict.fromkeys(range(len(MODE_TYPES)), 0)
        for j in order:
            count[kinds[j]] += 1
            labels[j] = f"{MODE_TYPES[kinds[j]]}{count[kinds[j]]}"
        return labels

    def events(self, mode_type: str | None = None, band_hz=None) -> list:
        """The events of the modes of one type, or in a frequency band.

        Parameters
        ----------
        mode_type : str or None
            "OOP", "T" or "IP": the mode's largest share (the mean of the two speeds around
            the event) is that type; "bending-torsion": the mode is an out-of-plane bending or
            a torsion mode at the sweep's first speed (:attr:`mode_types`; its shape may mix
            the two, or veer, on the way); a label of :attr:`mode_types` ("T1"): that mode;
            None: any. The types come from the shapes, not from column indices or frequencies.
        band_hz : (float, float) or None
            Keep the events whose frequency is in ``[low, high]`` Hz.
        """
        if mode_type is not None and mode_type not in ("OOP", "T", "IP", "bending-torsion") \
                and mode_type not in self.mode_types:
            raise ValueError(f"mode_type must be 'OOP', 'T', 'IP', 'bending-torsion' or one of "
                             f"{self.mode_types}, got {mode_type!r}")
        out = []
        for e in self.onsets:
            if band_hz is not None and not (band_hz[0] <= e.frequency_hz <= band_hz[1]):
                continue
            if mode_type is not None:
                if e.mode < 0 or self.mode_shares is None:
                    continue
                i = int(np.clip(np.searchsorted(self.velocities, e.speed) - 1, 0, self.velocities.size - 2))
                share = self.mode_shares[i:i + 2, e.mode].mean(axis=0)
                if mode_type == "bending-torsion":
                    if not self.mode_types[e.mode].startswith(("OOP", "T")):
                        continue
                elif mode_type in MODE_TYPES:
                    if MODE_TYPES[int(np.argmax(share))] != mode_type:
                        continue
                elif self.mode_types[e.mode] != mode_type:
                    continue
            out.append(e)
        return out

    def _first_onset(self):
        return next((e for e in self.onsets if e.kind == "onset" and not e.uncertain), None)

    @property
    def flutter_speed(self) -> float | None:
        """Speed of the first onset that is not uncertain (m/s), or None if no mode goes unstable
        in the sweep."""
        first = self._first_onset()
        return None if first is None else first.speed

    @property
    def flutter_frequency_hz(self) -> float | None:
        first = self._first_onset()
        return None if first is None else first.frequency_hz

    @property
    def uncertain_events(self) -> list:
        """The events whose damping stays within the reduced model's error estimate."""
        return [e for e in self.onsets if e.uncertain]

    def to_xarray(self):
        """The sweep as an ``xarray.Dataset`` (:mod:`stability.results`: dims ``velocity``,
        ``mode``, ``eigenvalue``, ``share``, ``event``; units in attrs)."""
        from .results import flutter_dataset

        return flutter_dataset(self)

    @classmethod
    def from_xarray(cls, dataset) -> "FlutterResult":
        """The FlutterResult of its dataset (:meth:`to_xarray`, ``stability.load`` of a saved
        sweep, a map's ``result(wing, alpha)``), for plots and tables; without its model
        (``model`` is None) and with the settings as saved (plain values, the run times left
        out).

        Parameters
        ----------
        dataset : xarray.Dataset
            A flutter sweep's dataset (``attrs["kind"] == "flutter"``).
        """
        import json

        if dataset.attrs.get("kind") != "flutter":
            raise ValueError(f"dataset: not a flutter sweep's (its kind is {dataset.attrs.get('kind')!r})")

        def values(name, dtype=None):
            if name not in dataset.variables:
                return None
            out = np.asarray(dataset[name].values)
            return out.astype(dtype) if dtype is not None else out

        brackets = values("event_bracket")
        events = [FlutterEvent(float(dataset["event_speed"].values[k]), float(dataset["event_frequency_hz"].values[k]),
                               float(dataset["event_tip_deflection"].values[k]), str(dataset["event_kind"].values[k]),
                               int(dataset["event_mode"].values[k]), bool(dataset["event_uncertain"].values[k]),
                               None if np.isnan(brackets[k]).any() else (float(brackets[k, 0]), float(brackets[k, 1])))
                  for k in range(dataset.sizes.get("event", 0))]
        settings = json.loads(dataset.attrs["settings"]) if "settings" in dataset.attrs else {}
        return cls(values("velocity"), values("eigenvalues"), values("damping"), values("frequency_hz"),
                   values("tracked"), values("tip_deflection"), events, settings, None,
                   values("damping_error"), values("verified", bool), values("mode_shares"),
                   values("refined", bool))

    def summary(self) -> str:
        if not self.onsets:
            return (f"no damping zero crossing between {self.velocities[0]:g} and "
                    f"{self.velocities[-1]:g} m/s")
        return "; ".join(f"static divergence at {e.speed:.2f} m/s (the sweep ends)" if e.kind == "divergence"
                         else f"{e.kind} of mode {e.mode} at {e.speed:.2f} m/s, {e.frequency_hz:.2f} Hz"
                         + ("" if np.isnan(e.tip_deflection) else f", tip {e.tip_deflection:.4f} m")
                         + (" (uncertain: within the reduced model's error estimate)" if e.uncertain else "")
                         for e in self.onsets)


#: Mode types by shape: out-of-plane bending, torsion, in-plane bending.
MODE_TYPES = ("OOP", "T", "IP")

def basis_shares(structure, semichord: float) -> np.ndarray:
    """The shares of out-of-plane bending, torsion and in-plane bending of each mode of a modal
    basis (n_modes, 3), by shape: the sums over the nodes of the squared displacement along the
    section's e3 (normal), the rotation about e1 (the reference line) times ``semichord`` (m),
    and the displacement along e2 (chordwise), normalised to sum to 1.

    Parameters
    ----------
    structure : ModalStructure
    semichord : float
        m, the length that turns a rotation into a displacement comparable with the others.
    """
    beam = structure.beam
    full = np.zeros((beam.n_dof, structure.n_modes))
    full[beam.free_dofs] = structure.shapes
    nodal = full.reshape(-1, 6, structure.n_modes)
    frames = beam.frames
    oop = np.einsum("ki,kin->kn", frames[:, :, 2], nodal[:, :3])
    ip = np.einsum("ki,kin->kn", frames[:, :, 1], nodal[:, :3])
    twist = semichord * np.einsum("ki,kin->kn", frames[:, :, 0], nodal[:, 3:])
    energy = np.stack([np.sum(oop ** 2, axis=0), np.sum(twist ** 2, axis=0), np.sum(ip ** 2, axis=0)], axis=1)
    return energy / np.maximum(energy.sum(axis=1, keepdims=True), 1e-300)


def select_structural_modes(eigenvalues: np.ndarray, vectors: np.ndarray, structural: slice,
                            n_modes: int, left: np.ndarray | None = None) -> np.ndarray:
    """Indices of the ``n_modes`` upper-half-plane eigenvalues with the most structural content.

    With the left eigenvectors ``left`` the content is the structural states' share of the
    participation factors ``|w_k v_k|`` (independent of how the states are scaled: on a light
    wing the aerodynamic states of the reduced model dominate every eigenvector's norm, and
    the norm's share would rank spurious aerodynamic modes above the wing's own); without
    them, the structural states' share of the right eigenvector's norm."""
    lam = np.asarray(eigenvalues)
    if left is not None:
        weight = np.abs(np.conj(left) * vectors)
        share = weight[structural].sum(axis=0) / np.maximum(weight.sum(axis=0), 1e-300)
    else:
        share = np.linalg.norm(vectors[structural], axis=0) / np.maximum(np.linalg.norm(vectors, axis=0), 1e-300)
    candidates = np.flatnonzero((lam.imag > 0) & np.isfinite(lam))
    best = candidates[np.argsort(-share[candidates])][:n_modes]
    return best[np.argsort(lam[best].imag)]


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    num = np.abs(a.conj().T @ b) ** 2
    return num / np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))


def track_modes(eigenvalues: list, shapes: list, return_order: bool = False):
    """Order the modes of each speed to continue those of the previous speed.

    ``eigenvalues[i]`` (m,) complex and ``shapes[i]`` (s, m) the structural parts of the modes
    at speed i (the same number m at every speed). Returns (n_v, m) complex, column j one mode,
    and with ``return_order`` the (n_v, m) positions of each speed's modes it took.
    """
    out = [np.asarray(eigenvalues[0])]
    orders = [np.arange(out[0].size)]
    prev_shape = np.asarray(shapes[0])
    for lam, shape in zip(eigenvalues[1:], shapes[1:]):
        lam, shape = np.asarray(lam), np.asarray(shape)
        scale = np.maximum(np.abs(out[-1])[:, None], 1e-12)
        cost = -_mac(prev_shape, shape) + 0.5 * np.abs(out[-1][:, None] - lam[None, :]) / scale
        rows, cols = linear_sum_assignment(cost)
        order = cols[np.argsort(rows)]
        out.append(lam[order])
        orders.append(order)
        prev_shape = shape[:, order]
    return (np.vstack(out), np.vstack(orders)) if return_order else np.vstack(out)


def _stays_within_error(d: np.ndarray, err: np.ndarray, start: int, step: int) -> bool:
    """Whether the stretch of non-positive damping ``d`` from ``start`` (walking by ``step``)
    stays within its error estimate ``err`` (NaN: no estimate, so not within)."""
    i = start
    while 0 <= i < d.size and d[i] <= 0:
        if not (np.isfinite(err[i]) and -d[i] <= err[i]):
            return False
        i += step
    return True


def find_events(velocities: np.ndarray, damping: np.ndarray, frequency_hz: np.ndarray,
                tip: np.ndarray | None = None, noise: float = 1e-5,
                damping_error: np.ndarray | None = None) -> list:
    """Zero crossings of each mode's damping, interpolated linearly between speeds.

    Crossings between two damping ratios both below ``noise`` in magnitude are not events: a mode
    the aerodynamics does not touch wanders about zero at round-off level. With
    ``damping_error`` (the estimate of each damping ratio's error, as ``damping``), a crossing
    whose unstable side stays within the estimate at every speed of it is ``uncertain``.
    """
    v = np.asarray(velocities, dtype=float)
    tip = np.full(v.shape, np.nan) if tip is None else np.asarray(tip, dtype=float)
    err = np.full(damping.shape, np.nan) if damping_error is None else np.asarray(damping_error, dtype=float)
    events = []
    for j in range(damping.shape[1]):
        d = damping[:, j]
        for i in range(v.size - 1):
            if not (np.isfinite(d[i]) and np.isfinite(d[i + 1])):
                continue
            if max(abs(d[i]), abs(d[i + 1])) < noise:
                continue  # an undamped mode (e.g. in-plane at zero incidence) at round-off level
            if d[i] > 0 >= d[i + 1] or d[i] <= 0 < d[i + 1]:
                if d[i] == 0 and i > 0:
                    continue
                t = d[i] / (d[i] - d[i + 1]) if d[i] != d[i + 1] else 0.0
                kind = "onset" if d[i] > 0 else "restabilisation"
                lerp = lambda a: float(a[i] + t * (a[i + 1] - a[i]))  # noqa: E731
                uncertain = (_stays_within_error(d, err[:, j], i + 1, 1) if kind == "onset"
                             else _stays_within_error(d, err[:, j], i, -1))
                events.append(FlutterEvent(lerp(v), lerp(frequency_hz[:, j]), lerp(tip), kind, j,
                                           uncertain, (float(v[i]), float(v[i + 1]))))
    return sorted(events, key=lambda e: e.speed)


def plot_vg(result: FlutterResult, names=None, axes=None, max_frequency_hz: float | None = None):
    """V-g and V-f plots: damping ratio and frequency of the tracked modes against speed.

    ``max_frequency_hz`` keeps the modes whose frequency at the first speed is below it; the
    legend names them by type (``result.mode_types``) unless ``names`` are given.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    n = result.damping.shape[1]
    names = names or result.mode_types
    shown = [j for j in range(n) if max_frequency_hz is None or result.frequency_hz[0, j] <= max_frequency_hz]
    for j in shown:
        line, = axes[0].plot(result.velocities, result.damping[:, j], "-", lw=1.2, label=names[j])
        axes[1].plot(result.velocities, result.frequency_hz[:, j], "-", lw=1.2, color=line.get_color())
    axes[0].axhline(0.0, color="k", lw=0.8)
    for e in result.onsets:
        if e.kind == "divergence":
            for ax in axes:
                ax.axvline(e.speed, color="r", ls="--", lw=1.0, label="static divergence")
            continue
        if e.mode not in shown:
            continue
        axes[0].plot(e.speed, 0.0, "kv" if e.kind == "onset" else "k^", ms=6)
        axes[1].plot(e.speed, e.frequency_hz, "kv" if e.kind == "onset" else "k^", ms=6)
    axes[0].set_ylabel("damping ratio (positive: stable)")
    axes[1].set_ylabel("frequency (Hz)")
    axes[1].set_xlabel("free-stream speed (m/s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    return axes


def plot_root_locus(result: FlutterResult, ax=None, max_frequency_hz: float | None = None):
    """Tracked eigenvalues in the complex plane, coloured by speed (modes below
    ``max_frequency_hz`` at the first speed, if given)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5))
    keep = [j for j in range(result.tracked.shape[1])
            if max_frequency_hz is None or result.frequency_hz[0, j] <= max_frequency_hz]
    lam = result.tracked[:, keep]
    v = np.repeat(result.velocities[:, None], lam.shape[1], axis=1)
    sc = ax.scatter(lam.real.ravel(), (lam.imag / (2 * np.pi)).ravel(), c=v.ravel(), s=8, cmap="viridis")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("frequency (Hz)")
    plt.colorbar(sc, ax=ax, label="speed (m/s)")
    ax.grid(True, alpha=0.3)
    return ax


# ---------------------------------------------------------------------------- the sweep
def flutter_sweep(
    wing,
    velocities,
    density: float = 1.225,
    alpha_deg: float | None = None,
    deformed: bool = True,
    n_tracked: int | None = None,
    progress: bool = False,
    gravity: bool = False,
    device: str | None = None,
    settings=None,
    verify: bool = True,
    equilibrium=None,
    refine: bool = False,
    refine_tol: float = 0.05,
    **options,
) -> FlutterResult:
    """Eigenvalues of the linear aeroelastic system over ``velocities``, tracked modes, damping
    and frequency, onset and restabilisation speeds.

    ``deformed=True`` re-solves the static equilibrium at every speed (each from the previous
    one, on one model) and linearises about it, building one speed's model while the previous
    one is reduced (:func:`_deformed_sweep`); ``deformed=False`` linearises the undeformed wing
    once, at the median speed, and rescales that model to every speed
    (:func:`~stability.aeroelastic.rescaled`).

    ``refine=True`` then narrows every event's bracket (the two speeds around it): a model is
    made at the crossing interpolated from the damping around the bracket where the curvature
    moves that prediction by more than ``refine_tol / 2``, else at the two speeds
    ``refine_tol / 2`` either side of it, or at the bracket's midpoint where it is at most
    ``2 refine_tol`` wide or the interpolation cannot be trusted (deformed: each static equilibrium continued from the
    lower bracketing speed's, the direction the sweep came from; undeformed: the rescaled
    model); the modes are tracked again over all the speeds so far and the part that holds the
    sign change is kept, until every bracket is at most ``refine_tol`` wide. All events are
    narrowed at once, round by round, and an event that the re-tracking moves or adds is
    narrowed alike. Each event is then interpolated inside its final bracket
    (:attr:`FlutterEvent.bracket`), and the added speeds are in the result's arrays
    (:attr:`FlutterResult.refined`). A smooth damping needs two to four models per event (from a
    4 m/s step to 0.05 m/s; bisection would need 7); where the predictions keep falling to one
    side of the crossing (a curved damping near the end of a hump) the bracket is also cut from
    its far side once one end has stayed through three rounds. An event the given speeds miss (a mode unstable over less than one step) is not found.

    Parameters
    ----------
    wing : WingModel or AeroelasticModel
        The wing (a model is built once for the sweep).
    velocities : (n_v,) array_like
        Increasing free-stream speeds, m/s.
    density : float
        Air density, kg/m^3.
    alpha_deg : float or None
        Root pitch, deg (None: 0, or the model's).
    deformed : bool
        About each speed's static equilibrium, or the undeformed wing.
    n_tracked : int or None
        Modes followed (default ``n_modes``).
    progress : bool
        A progress bar over the speeds.
    gravity : bool
        Gravity on the beam's masses.
    device : str or None
        Warp device (None: "cpu", or the model's).
    equilibrium : StaticEquilibrium or None
        Where a deformed sweep's first static solve starts (an equilibrium of the same wing and
        root angle, e.g. from :func:`~stability.static_equilibrium` or a previous sweep's
        speed); None: from the undeformed wing.
    verify : bool
        Where a tracked mode's damping is within its error estimate (the reduced model cannot
        tell its sign), solve the full-order model for that eigenvalue
        (:func:`~stability.fullorder.solve_full_order`) and use it (``FlutterResult.verified``).
    refine : bool
        Bisect each event's bracket after the pass over ``velocities`` (see above).
    refine_tol : float
        m/s, the width of the final bracket of each event with ``refine``; positive.
    settings : LinearSettings or None
        Of each speed's linear model. The default leaves the gust's response out of the error
        control (``gust_tol=None``: eigenvalues need none of it) and keeps the Krylov ROM in a
        deformed sweep (``balance_tol=None``): each model serves one eigenvalue problem, which
        costs less on the Krylov model than its balanced truncation does.
    **options
        The fields of :class:`~stability.LinearSettings` as keywords (``n_modes``,
        ``krylov_order``, ``damping_ratio``, ...).
    """
    from tqdm import tqdm

    import aerowarp

    from .aeroelastic import linear_model, rescaled, rescaled_aero
    from .fullorder import estimate_rom_error, solve_full_order
    from .model import as_model
    from .settings import LinearSettings, resolve

    velocities = np.asarray(velocities, dtype=float)
    if velocities.ndim != 1 or velocities.size < 2 or np.any(np.diff(velocities) <= 0):
        raise ValueError("velocities must be an increasing 1-D array of at least two speeds")
    if not (isinstance(refine_tol, (int, float, np.integer, np.floating)) and np.isfinite(refine_tol)
            and refine_tol > 0):
        raise ValueError(f"refine_tol must be a positive speed (m/s), got {refine_tol!r}")
    refine_tol = float(refine_tol)
    model = as_model(wing, alpha_deg, device, "flutter_sweep")
    if settings is None:
        settings = (LinearSettings(balance_tol=None, gust_tol=None) if deformed
                    else LinearSettings(gust_tol=None))
    settings = resolve(LinearSettings, settings, options, "flutter_sweep")
    n_modes = settings.n_modes
    n_tracked = n_tracked or n_modes
    semichord = 0.5 * float(np.mean(model.wing.chord))
    if n_tracked > n_modes:
        raise ValueError(f"n_tracked ({n_tracked}) cannot exceed n_modes ({n_modes}): only structural "
                         f"modes are tracked")

    def modes(system, v, rom_error=None, full=None):
        """Eigenvalues and the tracked structural modes of one coupled system, each tracked
        mode's damping-error estimate, and (``verify``) the full-order eigenvalues of the modes
        whose damping's sign the estimate leaves open."""
        t0 = time.perf_counter()
        _, left, vec = system.eigen_left()
        lam = system.eigenvalues
        na = system.n_aero
        idx = select_structural_modes(lam, vec, slice(na, na + 2 * n_modes), n_tracked, left)
        if idx.size < n_tracked:
            raise StructuralModeError(f"only {idx.size} oscillatory structural modes at {v} m/s "
                                      f"(n_tracked = {n_tracked})")
        picked = lam[idx].copy()
        err = np.full(idx.size, np.nan) if rom_error is None else rom_error.at(idx)
        verified = np.zeros(idx.size, dtype=bool)
        if verify and full is not None:
            doubtful = np.flatnonzero(np.isfinite(err) & (np.abs(picked.real) <= err * np.abs(picked)))
            if doubtful.size:
                exact = solve_full_order(full, system.structure, system, idx[doubtful], estimate=rom_error)
                for pos, k in enumerate(doubtful):
                    if exact.converged[pos]:
                        picked[k], err[k], verified[k] = exact.eigenvalues[pos], 0.0, True
        eta = vec[na:na + n_modes, idx]
        weights = np.abs(eta) ** 2
        shares = (weights / np.maximum(weights.sum(axis=0), 1e-300)).T @ basis_shares(system.structure, semichord)
        return lam, picked, eta, err, verified, shares, time.perf_counter() - t0

    speeds = tqdm(velocities, desc=f"flutter, {model.alpha_deg:g} deg", unit="speed", disable=not progress,
                  leave=False)
    base, results, stop = None, [], None
    equilibria = []         # a deformed sweep's, per finished speed (where refine continues them)
    if equilibrium is not None:
        if not deformed:
            raise ValueError("flutter_sweep: equilibrium= starts a deformed sweep's static solves; "
                             "the undeformed sweep (deformed=False) has none")
        model.check_result(equilibrium, "equilibrium")
    if not deformed:  # one linearisation, rescaled to every speed
        if settings.speed_range is None:
            settings = dataclasses.replace(settings, speed_range=(float(velocities[0]), float(velocities[-1])))
        base = linear_model(model, float(np.median(velocities)), density, deformed=False, gravity=gravity,
                            settings=settings)

        def speed_at(v: float, estimate: bool):
            """One speed of the rescaled model, with its error estimate and verification."""
            t0 = time.perf_counter()
            system = rescaled(base, v)
            full = rescaled_aero(base, v) if estimate else None
            error = None if full is None else estimate_rom_error(full, base.structure, system, settings.rom_tol)
            t1 = time.perf_counter()
            return (modes(system, v, error, full), 0.0,
                    {"coupling": t1 - t0 if error is None else 0.0,
                     "error_estimate": t1 - t0 if error is not None else 0.0})

        def speed(i, estimate: bool):
            return speed_at(float(velocities[i]), estimate)

        # the model is held to the tolerance across the range (reduce's checks); the estimate is
        # made at RESCALED_ESTIMATES speeds spread over the sweep and then at the two speeds
        # around every event (an event's certainty needs it there)
        control = settings.rom_tol is not None
        spread = set(np.unique(np.linspace(0, velocities.size - 1, min(RESCALED_ESTIMATES, velocities.size))
                               .round().astype(int)).tolist()) if control else set()
        with aerowarp.blas_threads(model.device):
            try:
                for i, v in enumerate(speeds):
                    results.append(speed(i, i in spread))
                if control and len(results) == velocities.size:
                    done = set(spread)
                    for _ in range(3):      # an estimate may move an event: until none is new
                        with warnings.catch_warnings():     # the final assembly warns
                            warnings.simplefilter("ignore")
                            found = _assemble(velocities, results, {}, model).onsets
                        around = {j for e in found if e.kind != "divergence"
                                  for j in _bracket(velocities, e.speed)} - done
                        if not around:
                            break
                        for j in sorted(around):
                            results[j] = speed(j, True)
                        done |= around
            except KeyboardInterrupt as err:
                stop = ("interrupted", float(v), err)
    else:
        stop = _deformed_sweep(model, speeds, density, gravity, settings, modes, results, equilibrium,
                               equilibria if refine else None)
    info = dict(density=float(density), alpha_deg=model.alpha_deg, deformed=bool(deformed), n_modes=n_modes,
                gravity=bool(gravity), device=model.device, linear=settings)
    if base is not None:
        info["linearisation_timings"] = base.timings
    if stop is not None and not results:
        raise stop[2]           # nothing finished to keep
    done = velocities[:len(results)]
    if refine and done.size >= 2 and (stop is None or stop[0] == "diverged"):
        if deformed:
            def compute(new, starts):
                out, eqs = [], []
                found = _deformed_sweep(model, new, density, gravity, settings, modes, out, None, eqs, starts)
                return out, eqs, found
        else:
            def compute(new, starts):
                out = []
                try:
                    with aerowarp.blas_threads(model.device):
                        for v in new:
                            out.append(speed_at(float(v), control))
                except KeyboardInterrupt as err:
                    return out, [None] * len(out), ("interrupted", float(v), err)
                return out, [None] * len(out), None
        states = equilibria if deformed else [None] * done.size
        bar = tqdm(desc=f"refining, {model.alpha_deg:g} deg", unit="speed", disable=not progress, leave=False)
        try:
            done, results, added, failed = _refine_events(done, results, states, compute, refine_tol, model, bar)
        finally:
            bar.close()
        step = float(np.median(np.diff(velocities))) if velocities.size > 2 else np.inf
        info["refinement"] = dict(tol=refine_tol, added=int(np.count_nonzero(added)))
        result = dataclasses.replace(_assemble(done, results, info, model, step), refined=np.array(added))
        if failed is not None and failed[0] == "interrupted":
            raise Interrupted(f"at {failed[1]:g} m/s (refining)", result) from failed[2]
        if failed is not None:
            warnings.warn(f"flutter_sweep: the static equilibrium failed at {failed[1]:g} m/s while "
                          f"refining ({failed[2]}); the events keep the brackets they had", stacklevel=2)
    else:
        result = _assemble(done, results, info, model)
    if stop is None:
        return result
    kind, speed, err = stop
    if kind == "interrupted":
        raise Interrupted(f"at {speed:g} m/s", result) from err
    # a static equilibrium that does not exist (or was not found) ends the sweep there: the
    # speeds before it are kept and the end is an event of its own
    warnings.warn(f"flutter_sweep: the static equilibrium failed at {speed:g} m/s ({err}); the "
                  f"result holds the {len(results)} speeds before it and a 'divergence' event",
                  stacklevel=2)
    event = FlutterEvent(speed, 0.0, float("nan"), "divergence", -1)
    return dataclasses.replace(result, onsets=sorted([*result.onsets, event], key=lambda e: e.speed),
                               settings=dict(result.settings, stopped=f"static equilibrium failed at {speed:g} m/s"))


#: Speeds of a rescaled (undeformed) sweep at which every mode's error is estimated, besides
#: the two around each event.
RESCALED_ESTIMATES = 17


def _bracket(velocities: np.ndarray, speed: float) -> tuple:
    """The positions of the two sweep speeds around ``speed``."""
    i = int(np.clip(np.searchsorted(velocities, speed) - 1, 0, velocities.size - 2))
    return i, i + 1


def _assemble(velocities: np.ndarray, results: list, info: dict, model, step: float | None = None
              ) -> FlutterResult:
    """The FlutterResult of per-speed ``(modes(...), tip, timings)``: modes tracked across the
    speeds, events located, a warning for an event located across a gap wider than 1.5 times the
    sweep's step (``step``, m/s; None: the median gap)."""
    eigs, picked, shapes, tips, timings, errors, verified, shares = [], [], [], [], [], [], [], []
    for (lam, lam_picked, shape, err, checked, share, t_eig), tip, stage_timings in results:
        shares.append(share)
        eigs.append(lam)
        picked.append(lam_picked)
        shapes.append(shape)
        errors.append(err)
        verified.append(checked)
        tips.append(tip)
        timings.append(dict(stage_timings, eigenvalues=t_eig))
    tracked, orders = track_modes(picked, shapes, return_order=True)
    damping_error = np.vstack([e[o] for e, o in zip(errors, orders)])
    verified = np.vstack([c[o] for c, o in zip(verified, orders)])
    shares = np.stack([sh[o] for sh, o in zip(shares, orders)])
    damping = -tracked.real / np.abs(tracked)
    freq = tracked.imag / (2 * np.pi)
    width = max(e.size for e in eigs)
    all_eigs = np.full((velocities.size, width), np.nan, dtype=complex)
    for i, e in enumerate(eigs):
        all_eigs[i, : e.size] = e
    events = find_events(velocities, damping, freq, np.array(tips), damping_error=damping_error)
    if velocities.size > 2:
        gaps = np.diff(velocities)
        step = float(np.median(gaps)) if step is None else step
        for e in events:
            i = int(np.clip(np.searchsorted(velocities, e.speed) - 1, 0, gaps.size - 1))
            if gaps[i] > 1.5 * step:
                warnings.warn(f"the {e.kind} at {e.speed:.2f} m/s is interpolated across a gap of "
                              f"{gaps[i]:g} m/s ({velocities[i]:g}-{velocities[i + 1]:g}), wider than "
                              f"the sweep's step of {step:g} m/s", stacklevel=3)
    estimated = bool(np.any(np.isfinite(damping_error)))
    return FlutterResult(velocities, all_eigs, damping, freq, tracked, np.array(tips), events,
                         dict(info, timings=timings), model, damping_error if estimated else None,
                         verified if estimated else None, shares)


def _probes(lo: float, hi: float, speeds: np.ndarray, damping: np.ndarray, tol: float,
            stalled: bool = False) -> list:
    """The speeds at which to look next for a damping's sign change inside the bracket
    ``[lo, hi]``, from the mode's damping at the bracket's ends and the samples next to them
    (``speeds``, ``damping``, increasing speeds): the two speeds ``tol / 2`` either side of the
    crossing interpolated there (kept inside the bracket, its ends left out), so that a crossing
    found to within ``tol / 2`` is bracketed to ``tol`` at once, and otherwise the bracket
    shrinks to the side of it. The crossing is the root inside the bracket of the parabola
    through the three samples nearest the linear interpolation's (the samples a round adds sit
    close to the crossing, so the next round's parabola is the better for them), or that linear
    interpolation. Where the parabola's root is more than ``tol / 2`` from the linear one, the
    prediction is not good to ``tol / 2`` either (of the first predictions across 4 m/s on the
    Pazy, most were 0.1-2 m/s off): the one speed of the crossing instead, whose model then
    sits near it for the next parabola (a crossing found within ``tol`` of it is bracketed by
    one more model). ``stalled`` (one end of the bracket has stayed through the last three rounds:
    a curved damping whose predictions fall to one side, each round moving only the near end):
    the crossing and the midpoint between it and the farther end instead, so that the bracket
    shrinks from both sides. The midpoint where the bracket is at most ``2 tol`` wide or its
    ends do not change sign (the tracking moved the event)."""
    width = hi - lo
    ends = damping[[int(np.flatnonzero(speeds == lo)[0]), int(np.flatnonzero(speeds == hi)[0])]]
    if width <= 2 * tol or not np.all(np.isfinite(ends)) or ends[0] * ends[1] >= 0:
        return [0.5 * (lo + hi)]
    root = linear = lo + width * ends[0] / (ends[0] - ends[1])
    usable = np.isfinite(damping)
    if np.count_nonzero(usable) >= 3:
        x, d = speeds[usable], damping[usable]
        near = np.argsort(np.abs(x - root))[:3]
        shift = x[near] - root
        c2, c1, c0 = np.polyfit(shift / width, d[near], 2)
        roots = root + width * np.roots([c2, c1, c0]) if abs(c2) > 1e-300 else np.array([])
        inside = [r.real for r in np.atleast_1d(roots) if abs(r.imag) <= 1e-12 * width and lo < r.real < hi]
        if len(inside) == 1:
            root = inside[0]
    # how far the curvature moved the prediction: where more than tol / 2, the parabola's own
    # error is likely of that order too, and a pair around it would most often fall to one side
    uncertain = abs(root - linear) > 0.5 * tol
    root = min(max(root, lo + 0.5 * tol), hi - 0.5 * tol)
    if stalled:
        far = lo if root - lo > hi - root else hi
        return sorted([root, 0.5 * (root + far)])
    if uncertain:
        # one model there: the bracket's new end sits near the crossing, the next parabola
        # through it is the better, and a crossing found within tol of it needs one more model
        return [root]
    # a hair under tol apart: a pair that brackets the crossing is done (exactly tol apart,
    # rounding could leave it wider than tol, and cost another round)
    half = 0.5 * tol * (1.0 - 1e-9)
    return [p for p in (root - half, root + half) if lo + 1e-9 * width < p < hi - 1e-9 * width]


def _refine_events(velocities: np.ndarray, results: list, states: list, compute, tol: float, model, bar):
    """Narrow the bracket of every event of a sweep until it is at most ``tol`` (m/s) wide.

    Each round tracks the modes over all the speeds so far (:func:`_assemble`), takes for every
    bracket wider than ``tol`` the speeds of :func:`_probes` (a damping that is nearly linear
    across the bracket is bracketed to ``tol`` by two models; a midpoint where the interpolation
    cannot be trusted) and has ``compute(speeds, starts)`` make the models there, ``starts`` the
    states (equilibria, or None) of the speed below each; it returns the per-speed results, their
    states and None or where it stopped (as :func:`_deformed_sweep`). The rounds are capped at
    twice the halvings the widest gap needs, plus two (an event the re-tracking moves starts
    again).

    Returns the speeds, results, a mask of the added speeds (all sorted by speed) and None or
    where ``compute`` stopped.
    """
    import bisect

    v, res, sts = [float(x) for x in velocities], list(results), list(states)
    added = [False] * len(v)
    widest = float(np.max(np.diff(v)))
    kept = {}
    rounds = 2 * int(np.ceil(np.log2(max(widest / tol, 1.0)))) + 2
    for _ in range(rounds):
        with warnings.catch_warnings():     # the final assembly warns
            warnings.simplefilter("ignore")
            sweep = _assemble(np.array(v), res, {}, model)
        wide = {(e.bracket, e.mode) for e in sweep.onsets
                if e.bracket is not None and e.bracket[1] - e.bracket[0] > tol}
        if not wide:
            break
        # the rounds each bracket's end has stayed (kept four rounds: three rounds fell short of it)
        kept = {(mode, end): kept.get((mode, end), 0) + 1 for (lo, hi), mode in wide for end in (lo, hi)}
        probes = set()
        for (lo, hi), mode in wide:
            near = slice(max(v.index(lo) - 1, 0), v.index(hi) + 2)     # the ends and their neighbours
            stalled = max(kept[(mode, lo)], kept[(mode, hi)]) >= 4
            probes.update(_probes(lo, hi, np.array(v[near]), sweep.damping[near, mode], tol, stalled))
        mids = sorted(probes)
        bar.total = bar.n + len(mids)
        bar.refresh()
        below = [bisect.bisect_left(v, m) - 1 for m in mids]
        new, new_states, stop = compute(mids, [sts[i] for i in below])
        for m, r, s in zip(mids, new, new_states):
            k = bisect.bisect_left(v, m)
            v.insert(k, m)
            res.insert(k, r)
            sts.insert(k, s)
            added.insert(k, True)
        bar.update(len(new))
        if stop is not None:
            return np.array(v), res, added, stop
    else:
        warnings.warn(f"flutter_sweep: an event's bracket is still wider than refine_tol = {tol:g} m/s "
                      f"after {rounds} rounds of refinement (the tracking moves it)", stacklevel=3)
    return np.array(v), res, added, None


def _deformed_sweep(model, speeds, density: float, gravity: bool, settings, modes, results: list,
                    start=None, equilibria: list | None = None, starts: list | None = None):
    """The deformed sweep as a two-stage pipeline over the speeds: the main thread solves the
    equilibrium and builds the full-order linear model of one speed (Warp kernels, its own CPU
    threads) while a worker reduces, couples and solves the eigenvalue problem of the speed
    before (dense algebra on one BLAS thread), so the two share the cores; in a process of one
    CPU thread (``aerowarp.cpu_threads()``, a map's worker) the speeds are built and reduced
    one after the other. Each equilibrium starts from the previous one, as in a plain loop; the
    results are the same.

    Appends, per finished speed, ``(modes(...), tip deflection, timings)`` to ``results`` (and its
    static equilibrium to ``equilibria``, if given). With ``starts`` (one equilibrium per speed)
    each speed's static solve starts from its own, not from the previous speed's.
    Returns None, or where the sweep stopped early: ``("interrupted" or "diverged", speed, error)``
    (Ctrl-C or SIGTERM; a static equilibrium that failed), the speeds before it finished."""
    from concurrent.futures import ThreadPoolExecutor

    import aerowarp

    from .aeroelastic import linearise, reduce
    from .static import AeroelasticConvergenceError

    def finish(stage):
        lin = reduce(stage, settings)
        return (modes(lin.system, stage.velocity, lin.error, lin.full_aero),
                lin.tip_deflection, lin.timings)

    eq, futures, stop = start, [], None
    # with one CPU thread (a map's worker on its share of the cores) the two stages cannot
    # overlap, and two busy threads on one core only take turns: each speed is reduced where it
    # was built (two single-threaded sweeps side by side on two cores: 64.9 s against 74.5 s)
    inline = not str(model.device).startswith("cuda") and aerowarp.cpu_threads() == 1
    with aerowarp.blas_threads(model.device), ThreadPoolExecutor(max_workers=1) as pool:
        for k, v in enumerate(speeds):
            if starts is not None:
                eq = starts[k]
            try:
                stage = linearise(model, model.condition(v, density, gravity), settings, True, eq)
            except AeroelasticConvergenceError as err:
                stop = ("diverged", float(v), err)
                break
            except KeyboardInterrupt as err:
                stop = ("interrupted", float(v), err)
                break
            eq = stage.equilibrium
            if equilibria is not None:
                equilibria.append(eq)
            if inline:
                try:
                    results.append(finish(stage))
                except KeyboardInterrupt as err:
                    if equilibria is not None:
                        equilibria.pop()        # the speeds kept are the ones finished
                    stop = ("interrupted", float(v), err)
                    break
                continue
            if futures:
                futures[-1].result()    # at most two speeds in flight: one reducing, one building
            futures.append(pool.submit(finish, stage))
        for f in futures:               # the speeds in flight finish (under a second each)
            results.append(f.result())
    return stop
