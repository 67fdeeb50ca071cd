"""Parameter maps: many sweeps or runs as tasks, on Dask, into a store that keeps every finished
task.

- :func:`flutter_map` runs one :func:`~stability.flutter_sweep` per wing and root angle (the
  angle's continuation chain in speed, refined by bisection);
- :func:`static_map` one :func:`~stability.static_sweep` per wing and root angle;
- :func:`gust_batch` one :func:`~stability.gust_response` per wing and named gust (a gust-length
  sweep, say);
- :func:`lco_map` one :func:`~stability.lco_sweep` per wing and root angle (the angle's chain of
  time marches continued in speed, up, down or both), each finished speed of a chain kept too.

Each task's result is written to the store as soon as it finishes, by an atomic rename, so an
interrupted map (Ctrl-C, SIGTERM, a crash) leaves a consistent store, and a rerun with the same
store computes only what is missing. A task that fails records its error beside the results and
the others go on. With ``client=None`` the tasks run on a ``dask.distributed.LocalCluster`` of
single-threaded workers, one per core (one per task where the tasks outnumber the cores by at
most half: :func:`local_client`); a ``dask.distributed.Client`` or a scheduler address runs
them on that cluster unchanged; ``client="serial"`` runs them one after the other in this
process.

The store is a folder: ``map.json`` (what the map is: its kind, wings, angles or gusts, speeds,
settings), one Zarr store per finished task (``<wing>/alpha_<angle>.zarr`` or
``<wing>/<gust>.zarr``: the result's ``to_xarray()``) and ``<wing>/<task>.error.txt`` for a
failed one; an LCO map also keeps each chain's finished speeds in ``<wing>/<task>.chain`` (the
sweep's own store), so that a rerun resumes a chain after its last finished speed.
``stability.load(store)`` reads the map back (its ``to_xarray()``); :func:`open_map` gives the map's object (:class:`FlutterMap`, :class:`StaticMap`,
:class:`GustBatch` or :class:`LCOMap`), whose ``result(wing, key)`` is one task's dataset.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import traceback
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .exceptions import Interrupted
from .results import _xarray, attrs_of, check_writable, load, save, variable

__all__ = ["FlutterMap", "GustBatch", "LCOMap", "StaticMap", "flutter_map", "gust_batch", "lco_map", "local_client",
           "open_map", "static_map"]

_META = "map.json"


def _task_name(key) -> str:
    """A task's file name: a gust's own name, or ``alpha_<angle>`` ('p' for the point, 'm' for
    a minus sign)."""
    if isinstance(key, str):
        return key
    return f"alpha_{float(key):g}".replace("-", "m").replace(".", "p")


def _check_name(name, what: str) -> str:
    if not isinstance(name, str) or not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(f"{what}: the name {name!r} must be letters, digits, '-' or '_' (it names a file)")
    return name


def _as_wings(wings) -> dict:
    from .model import AeroelasticModel
    from .wing import WingModel

    if isinstance(wings, (WingModel, AeroelasticModel)):
        wing = wings if isinstance(wings, WingModel) else wings.wing
        return {wing.name: wings}
    if not isinstance(wings, dict) or not wings:
        raise TypeError(f"wings must be a WingModel or a non-empty dict of named WingModels, got {type(wings).__name__}")
    for name, wing in wings.items():
        _check_name(name, "wings")
        if not isinstance(wing, (WingModel, AeroelasticModel)):
            raise TypeError(f"wings[{name!r}] must be a WingModel, got {type(wing).__name__}")
    return dict(wings)


def _grid(values, name: str, increasing: bool) -> np.ndarray:
    out = np.atleast_1d(np.asarray(values, dtype=float))
    if out.ndim != 1 or out.size == 0 or not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be a non-empty 1-D sequence of finite numbers, got {values!r}")
    if increasing and np.any(np.diff(out) <= 0):
        raise ValueError(f"{name} must increase, got {values!r}")
    if len(set(_task_name(a) for a in out)) != out.size:
        raise ValueError(f"{name} must be distinct, got {values!r}")
    return out


def _per_wing(values, wings: dict, name: str, convert):
    """``values`` (one for every wing, or a dict of each wing's) as {wing: ``convert(value, its
    name)``}; a dict must name every wing and no other."""
    if not isinstance(values, dict):
        one = convert(values, name)
        return dict.fromkeys(wings, one)
    if set(values) != set(wings):
        extra, lacking = sorted(set(values) - set(wings)), sorted(set(wings) - set(values))
        raise ValueError(f"{name}: a dict needs one entry per wing (extra {extra}, missing {lacking})")
    return {w: convert(values[w], f"{name}[{w!r}]") for w in wings}


def _angle_grid(wings, angles, speeds, density, store):
    """What a map over wings, root angles and speeds checks before any work: the wings, each
    wing's angles and speeds, the density and the store; and the part of ``map.json`` they make."""
    wings = _as_wings(wings)
    angles = _per_wing(angles, wings, "angles", lambda v, n: _grid(v, n, increasing=False))
    speeds = _per_wing(speeds, wings, "speeds", lambda v, n: _grid(v, n, increasing=True))
    density = _check_density(density)
    store = check_writable(store)
    meta = {"wings": list(wings), "angles": {w: a.tolist() for w, a in angles.items()},
            "speeds": {w: v.tolist() for w, v in speeds.items()}, "density": density,
            "semi_spans": _spans(wings)}
    return wings, angles, speeds, density, store, meta


def _spans(wings: dict) -> dict:
    """Each wing's semi-span, m (for plots in % span)."""
    return {w: float(getattr(wing, "wing", wing).semi_span) for w, wing in wings.items()}


def _check_density(density) -> float:
    if not (np.isfinite(density) and density > 0):
        raise ValueError(f"density must be positive (kg/m^3), got {density!r}")
    return float(density)


def _check_options(options: dict, functions, settings_classes, taken, caller: str) -> None:
    """``options`` of a map: keywords of its functions or fields of their settings classes,
    checked before any work (a TypeError naming the unknown ones)."""
    import dataclasses
    import inspect

    known = set().union(*(inspect.signature(f).parameters for f in functions))
    known |= {f.name for cls in settings_classes for f in dataclasses.fields(cls)}
    known -= set(taken) | {"options"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"{caller}() got unexpected keyword arguments {unknown}; it passes on: {sorted(known)}")


@dataclass(frozen=True)
class _Store:
    """What every map's store shares: its tasks (wing, key), their status, results and errors.

    Attributes
    ----------
    store : pathlib.Path
        The map's folder.
    computed : int
        Tasks the call that returned it computed (0 for a store opened by hand).
    """

    store: pathlib.Path
    computed: int = 0
    _meta: dict = field(default=None, init=False, repr=False, compare=False)
    KIND: ClassVar[str] = ""

    def __post_init__(self):
        store = pathlib.Path(self.store)
        meta_path = store / _META
        if not meta_path.is_file():
            raise FileNotFoundError(f"{str(store)!r} is not a map's store (no {_META})")
        meta = json.loads(meta_path.read_text())
        kind = meta.get("kind", "flutter_map")
        if kind != self.KIND:
            raise ValueError(f"{str(store)!r} holds a {kind}, not a {self.KIND}: open it with stability.open_map")
        object.__setattr__(self, "store", store)
        object.__setattr__(self, "_meta", meta)

    @property
    def wings(self) -> list:
        return list(self._meta["wings"])

    def keys(self, wing: str) -> list:
        """The task keys of ``wing``: its root angles (deg), or its gusts' names.

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        """
        raise NotImplementedError

    def _path(self, wing: str, key, suffix: str) -> pathlib.Path:
        return self.store / wing / (_task_name(key) + suffix)

    def status(self, wing: str, key) -> str:
        """"done", "failed", "missing", or "none" (not a task of the map).

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        key : float or str
            The task's root angle (deg) or gust name.
        """
        if self._path(wing, key, ".zarr").exists():
            return "done"
        if self._path(wing, key, ".error.txt").exists():
            return "failed"
        names = [_task_name(k) for k in self.keys(wing)] if wing in self.wings else []
        return "missing" if _task_name(key) in names else "none"

    def result(self, wing: str, key):
        """The task's result as its ``xarray.Dataset`` (the result's ``to_xarray``).

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        key : float or str
            The task's root angle (deg) or gust name.
        """
        state = self.status(wing, key)
        if state != "done":
            raise KeyError(f"the map has no result for {wing!r} at {key!r} ({state})")
        return load(self._path(wing, key, ".zarr"))

    @property
    def errors(self) -> dict:
        """{(wing, key): the error's text} of the failed tasks."""
        return {(w, k): self._path(w, k, ".error.txt").read_text()
                for w in self.wings for k in self.keys(w) if self.status(w, k) == "failed"}

    @property
    def warnings(self) -> dict:
        """{(wing, key): the warnings' text} of the tasks that raised any (one a line)."""
        return {(w, k): self._path(w, k, ".warnings.txt").read_text()
                for w in self.wings for k in self.keys(w) if self._path(w, k, ".warnings.txt").exists()}

    @property
    def complete(self) -> bool:
        return all(self.status(w, k) == "done" for w in self.wings for k in self.keys(w))

    def _settings(self) -> dict:
        return {k: v for k, v in self._meta.items() if k not in ("wings", "angles", "gusts", "kind")}

    def summary(self) -> str:
        lines = [f"{self.KIND.replace('_', ' ')} {self.store}: {sum(len(self.keys(w)) for w in self.wings)} "
                 f"task(s) over {len(self.wings)} wing(s)"]
        for w in self.wings:
            for k in self.keys(w):
                state = self.status(w, k)
                text = self._describe(self.result(w, k)) if state == "done" else state
                label = f"{k:g} deg" if not isinstance(k, str) else k
                lines.append(f"  {w:>16s}  {label:>10s}  {text}")
        return "\n".join(lines)

    def _describe(self, dataset) -> str:
        return "done"

    @staticmethod
    def _axes(ax):
        """``ax``, or the axes of a new figure for a plot of lines."""
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(7, 4.5))
        return ax

    @staticmethod
    def _finish(ax, xlabel: str, ylabel: str):
        """Labels, grid and legend of a plot of lines; returns its figure."""
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        ax.figure.tight_layout()
        return ax.figure


class _AngleMap(_Store):
    """A map whose tasks are root angles, deg (``map.json``'s ``angles``: a list for every wing,
    or a dict of each wing's)."""

    def keys(self, wing: str) -> list:
        """The root angles of ``wing``'s tasks, deg, in the order they were given.

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        """
        angles = self._meta["angles"]
        return [float(a) for a in (angles[wing] if isinstance(angles, dict) else angles)]

    @property
    def angles(self) -> np.ndarray:
        """Every root angle of the map (of any wing), increasing, deg."""
        return np.array(sorted({a for w in self.wings for a in self.keys(w)}), dtype=float)

    def angles_of(self, wing: str) -> np.ndarray:
        """The root angles of ``wing``'s tasks, deg.

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        """
        return np.asarray(self.keys(wing), dtype=float)

    def _status_grid(self) -> np.ndarray:
        return np.array([[self.status(w, a) for a in self.angles] for w in self.wings], dtype=str)


class FlutterMap(_AngleMap):
    """A flutter map's store, read back (:func:`flutter_map`); tasks are (wing, root angle)."""

    KIND = "flutter_map"

    def to_xarray(self):
        """The map as an ``xarray.Dataset``: per wing and angle (dims ``wing``, ``alpha``) the
        first onset's speed (``flutter_speed``, m/s; NaN: none in the speeds, not computed, or
        not a task of the map), its frequency and tip deflection, and the task's ``status``;
        every event of every task along ``event`` (its wing, angle, kind, speed, frequency, tip
        deflection)."""
        xr = _xarray()
        wings, angles = self.wings, self.angles
        shape = (len(wings), angles.size)
        speed, freq, tip = (np.full(shape, np.nan) for _ in range(3))
        status = self._status_grid()
        names = ("speed", "frequency_hz", "tip_deflection", "uncertain")
        events = {k: [] for k in ("wing", "alpha", "kind") + names}
        for (i, w), (j, a) in ((iw, ja) for iw in enumerate(wings) for ja in enumerate(angles)):
            if status[i, j] != "done":
                continue
            ds = self.result(w, a)
            kinds = ds["event_kind"].values
            for k in range(kinds.size):
                events["wing"].append(w)
                events["alpha"].append(float(a))
                events["kind"].append(str(kinds[k]))
                for name in names:
                    events[name].append(ds[f"event_{name}"].values[k])
            onsets = [k for k in range(kinds.size) if kinds[k] == "onset" and not ds["event_uncertain"].values[k]]
            if onsets:
                first = min(onsets, key=lambda k: ds["event_speed"].values[k])
                speed[i, j] = ds["event_speed"].values[first]
                freq[i, j] = ds["event_frequency_hz"].values[first]
                tip[i, j] = ds["event_tip_deflection"].values[first]
        coords = {"wing": wings, "alpha": variable("alpha", angles, "deg", "root pitch")}
        data = {"flutter_speed": variable(("wing", "alpha"), speed, "m/s", "the first onset (not uncertain)"),
                "flutter_frequency_hz": variable(("wing", "alpha"), freq, "Hz"),
                "flutter_tip_deflection": variable(("wing", "alpha"), tip, "m"),
                "status": variable(("wing", "alpha"), status, "", "done, failed, missing or none (not a task)"),
                "event_wing": variable("event", np.array(events["wing"], dtype=str), ""),
                "event_alpha": variable("event", np.array(events["alpha"], dtype=float), "deg"),
                "event_kind": variable("event", np.array(events["kind"], dtype=str), ""),
                "event_speed": variable("event", np.array(events["speed"], dtype=float), "m/s"),
                "event_frequency_hz": variable("event", np.array(events["frequency_hz"], dtype=float), "Hz"),
                "event_tip_deflection": variable("event", np.array(events["tip_deflection"], dtype=float), "m"),
                "event_uncertain": variable("event", np.array(events["uncertain"], dtype=np.int8), "1")}
        return xr.Dataset(data, coords, attrs=attrs_of(kind=self.KIND, **self._settings()))

    def plot(self, wings=None, band_hz=None, axes=None):
        """The flutter boundary: each event's speed against the root angle, and against the tip
        deflection at the event (% of the semi-span), per wing; onsets filled, restabilisations
        open; events within the reduced model's error estimate left out.

        Parameters
        ----------
        wings : sequence of str or None
            The wings to draw (default all).
        band_hz : (float, float) or None
            Only the events whose frequency is in ``[low, high]`` Hz.
        axes : two matplotlib Axes or None
            Where to draw (default a new figure).

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt

        if axes is None:
            fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        ds = self.to_xarray()
        spans = self._meta.get("semi_spans", {})
        markers = "osD^v<>p*h"
        for n, wing in enumerate(wings or self.wings):
            pick = (ds["event_wing"].values == wing) & (ds["event_uncertain"].values == 0)
            if band_hz is not None:
                f = ds["event_frequency_hz"].values
                pick &= (f >= band_hz[0]) & (f <= band_hz[1])
            for kind, fill in (("onset", None), ("restabilisation", "none")):
                sel = pick & (ds["event_kind"].values == kind)
                if not sel.any():
                    continue
                kw = dict(marker=markers[n % len(markers)], ls="none", mfc=fill, label=f"{wing} {kind}")
                speed = ds["event_speed"].values[sel]
                axes[0].plot(speed, ds["event_alpha"].values[sel], **kw)
                tip = ds["event_tip_deflection"].values[sel]
                axes[1].plot(speed, 100 * tip / spans[wing] if wing in spans else tip, **kw)
        axes[0].set_ylabel("root angle of attack (deg)")
        axes[1].set_ylabel("tip deflection at the event (% span)" if spans else "tip deflection at the event (m)")
        for ax in axes:
            ax.set_xlabel("free-stream speed (m/s)")
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
            else:
                ax.text(0.5, 0.5, "no events", transform=ax.transAxes, ha="center")
        axes[0].set_title("flutter boundary against root angle")
        axes[1].set_title("against tip deflection")
        axes[0].figure.tight_layout()
        return axes[0].figure

    def _describe(self, dataset) -> str:
        onsets = [float(v) for v, k, u in zip(dataset["event_speed"].values, dataset["event_kind"].values,
                                              dataset["event_uncertain"].values) if k == "onset" and not u]
        return f"onset {min(onsets):.2f} m/s" if onsets else "no onset"


class StaticMap(_AngleMap):
    """A static map's store, read back (:func:`static_map`); tasks are (wing, root angle), each a
    static sweep over the map's speeds."""

    KIND = "static_map"

    def to_xarray(self):
        """The map as an ``xarray.Dataset`` with dims ``wing``, ``alpha``, ``velocity`` and
        ``axis``: the tip displacement and rotation (CRV) of each equilibrium, its lift (meshed
        half) and coupling iterations (NaN where a sweep stopped or a task is not done), the root
        force and moment, and each task's ``status``."""
        xr = _xarray()
        wings, angles = self.wings, self.angles
        given = self._meta["speeds"]
        speeds = np.array(sorted({v for w in wings for v in (given[w] if isinstance(given, dict) else given)}),
                          dtype=float)
        shape = (len(wings), angles.size, speeds.size)
        fields = {"tip_displacement": (3, "m"), "tip_rotation": (3, "rad"), "root_force": (3, "N"),
                  "root_moment": (3, "N m"), "lift": (0, "N"), "iterations": (0, "1")}
        out = {k: np.full(shape + ((n,) if n else ()), np.nan) for k, (n, _) in fields.items()}
        status = self._status_grid()
        for (i, w), (j, a) in ((iw, ja) for iw in enumerate(wings) for ja in enumerate(angles)):
            if status[i, j] != "done":
                continue
            ds = self.result(w, a)
            at = np.searchsorted(speeds, ds["velocity"].values)
            values = {"tip_displacement": ds["tip_displacement"].values,
                      "tip_rotation": ds["rotation"].values[:, -1, :], "root_force": ds["root_force"].values,
                      "root_moment": ds["root_moment"].values, "lift": ds["lift"].values,
                      "iterations": ds["iterations"].values}
            for k, v in values.items():
                out[k][i, j, at] = v
        dims = ("wing", "alpha", "velocity")
        data = {k: variable(dims + (("axis",) if n else ()), out[k], units) for k, (n, units) in fields.items()}
        data["status"] = variable(("wing", "alpha"), status, "", "done, failed, missing or none (not a task)")
        coords = {"wing": wings, "alpha": variable("alpha", angles, "deg", "root pitch"),
                  "velocity": variable("velocity", speeds, "m/s"), "axis": ["x", "y", "z"]}
        return xr.Dataset(data, coords, attrs=attrs_of(kind=self.KIND, **self._settings()))

    def plot(self, ax=None):
        """Tip vertical displacement against speed, one line per wing and root angle; returns the
        figure.

        Parameters
        ----------
        ax : matplotlib Axes or None
            Where to draw (default a new figure).
        """
        ax = self._axes(ax)
        ds = self.to_xarray()
        for w in self.wings:
            for a in self.angles_of(w):
                z = ds["tip_displacement"].sel(wing=w, alpha=a, axis="z").values
                ax.plot(ds["velocity"].values, z, "o-", ms=3, label=f"{w}, {a:g} deg")
        return self._finish(ax, "free-stream speed (m/s)", "tip vertical displacement (m)")

    def _describe(self, dataset) -> str:
        v, z = dataset["velocity"].values, dataset["tip_displacement"].values[:, 2]
        text = f"{v.size} speed(s), tip z {z[-1]:.4f} m at {v[-1]:g} m/s"
        return text + (f"; stopped: {dataset.attrs['stopped']}" if "stopped" in dataset.attrs else "")


class GustBatch(_Store):
    """A gust batch's store, read back (:func:`gust_batch`); tasks are (wing, gust name)."""

    KIND = "gust_batch"

    def keys(self, wing: str) -> list:
        """The gusts' names (the same for every wing).

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        """
        return list(self._meta["gusts"])

    @property
    def gusts(self) -> list:
        """The gusts' names."""
        return list(self._meta["gusts"])

    def to_xarray(self):
        """The batch as an ``xarray.Dataset`` with dims ``wing`` and ``gust``: the extreme
        changes from the first sample of the tip's vertical displacement (``tip_z_max``,
        ``tip_z_min``, m), of the root bending moment about x (``root_Mx_max``, ``root_Mx_min``,
        N m) and of the lift (``lift_max``, ``lift_min``, N), NaN where a run is not done, and each
        run's ``status``; the gusts as given (``gust_repr``)."""
        xr = _xarray()
        wings, gusts = self.wings, self.gusts
        shape = (len(wings), len(gusts))
        names = ("tip_z", "root_Mx", "lift")
        units = {"tip_z": "m", "root_Mx": "N m", "lift": "N"}
        extremes = {f"{n}_{e}": np.full(shape, np.nan) for n in names for e in ("max", "min")}
        status = np.array([[self.status(w, g) for g in gusts] for w in wings], dtype=str)
        for (i, w), (j, g) in ((iw, jg) for iw in enumerate(wings) for jg in enumerate(gusts)):
            if status[i, j] != "done":
                continue
            ds = self.result(w, g)
            series = {"tip_z": ds["tip_displacement"].values[:, 2], "root_Mx": ds["root_moment"].values[:, 0],
                      "lift": ds["lift"].values}
            for n, x in series.items():
                change = x - x[0]
                extremes[f"{n}_max"][i, j], extremes[f"{n}_min"][i, j] = change.max(), change.min()
        data = {k: variable(("wing", "gust"), v, units[k.rsplit("_", 1)[0]], "change from the first sample")
                for k, v in extremes.items()}
        data["status"] = variable(("wing", "gust"), status, "", "done, failed or missing")
        data["gust_repr"] = variable("gust", np.array([self._meta["gusts"][g] for g in gusts], dtype=str), "")
        return xr.Dataset(data, {"wing": wings, "gust": gusts},
                          attrs=attrs_of(kind=self.KIND, **self._settings()))

    def plot(self, ax=None):
        """The tip's vertical displacement from its first sample against time, one line per wing
        and gust; returns the figure.

        Parameters
        ----------
        ax : matplotlib Axes or None
            Where to draw (default a new figure).
        """
        ax = self._axes(ax)
        for w in self.wings:
            for g in self.gusts:
                if self.status(w, g) != "done":
                    continue
                ds = self.result(w, g)
                z = ds["tip_displacement"].values[:, 2]
                ax.plot(ds["time"].values, 1e3 * (z - z[0]), label=f"{w}, {g}")
        return self._finish(ax, "time (s)", "tip vertical displacement change (mm)")

    def _describe(self, dataset) -> str:
        z = dataset["tip_displacement"].values[:, 2]
        return f"tip z change {z.max() - z[0]:+.4f} / {z.min() - z[0]:+.4f} m"


class LCOMap(_AngleMap):
    """An LCO map's store, read back (:func:`lco_map`); tasks are (wing, root angle), each a
    limit-cycle sweep over the map's speeds (up, down or both)."""

    KIND = "lco_map"

    @property
    def directions(self) -> list:
        """The sweeps of each task: ["up"], ["down"] or ["up", "down"]."""
        direction = self._meta["direction"]
        return ["up", "down"] if direction == "both" else [direction]

    def sweep(self, wing: str, alpha: float):
        """One task's result as its object: an :class:`~stability.lco.LCOResult`, or an
        :class:`~stability.lco.LCOHysteresis` for ``direction="both"``.

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        alpha : float
            The task's root angle, deg.
        """
        from .lco import LCOHysteresis, LCOResult

        ds = self.result(wing, alpha)
        return (LCOHysteresis if ds.attrs.get("kind") == "lco_hysteresis" else LCOResult).from_xarray(ds)

    def to_xarray(self):
        """The map as an ``xarray.Dataset`` with dims ``wing``, ``alpha``, ``direction`` and
        ``speed`` (the union of the wings' speeds, ascending): each point's ``response``
        ("decays", "lco", "grows", "diverges"; "" where not run), tip half-amplitude (m and %
        span), twist half-amplitude (deg), frequency (Hz), growth rate (1/s), the largest
        section incidence met (deg) and ``settled``
        (NaN, or 0, where not run), each task's ``status``; every onset and offset along
        ``transition`` (its wing, angle, direction, kind, speed and bracket)."""
        from .lco import _sweeps

        xr = _xarray()
        wings, angles, directions = self.wings, self.angles, self.directions
        given = self._meta["speeds"]
        speeds = np.array(sorted({v for w in wings for v in given[w]}), dtype=float)
        shape = (len(wings), angles.size, len(directions), speeds.size)
        fields = {"half_amplitude_m": ("half_amplitude", "m", "tip z half-amplitude about its mean"),
                  "half_amplitude_pct_span": ("half_amplitude_pct_span", "%", "of the span"),
                  "twist_amplitude_deg": ("twist_amplitude", "deg", "tip rotation about y, half"),
                  "frequency_hz": ("frequency", "Hz", ""), "growth_rate": ("growth_rate", "1/s", "of the tip amplitude"),
                  "max_incidence_deg": ("max_incidence", "deg", "the largest a strip line met")}
        out = {k: np.full(shape, np.nan) for k in fields}
        response = np.full(shape, "", dtype=object)
        settled = np.zeros(shape, dtype=np.int8)
        status = self._status_grid()
        names = ("wing", "alpha", "direction", "kind", "speed", "lower", "upper")
        events = {k: [] for k in names}
        for (i, w), (j, a) in ((iw, ja) for iw in enumerate(wings) for ja in enumerate(angles)):
            if status[i, j] != "done":
                continue
            for res in _sweeps(self.sweep(w, a)):
                d = directions.index(res.direction)
                at = np.searchsorted(speeds, res.speeds)
                for k in fields:
                    value = getattr(res, k)
                    if value is not None:                   # None: a store older than the field
                        out[k][i, j, d, at] = value
                response[i, j, d, at] = res.response
                settled[i, j, d, at] = res.settled
                for t in res.transitions:
                    for name, value in zip(names, (w, float(a), t.direction, t.kind, t.speed, *t.bracket)):
                        events[name].append(value)
        dims = ("wing", "alpha", "direction", "speed")
        data = {name: variable(dims, out[k], units, note) for k, (name, units, note) in fields.items()}
        data["response"] = variable(dims, response.astype(str), "", "decays, lco, grows, diverges; '': not run")
        data["settled"] = variable(dims, settled, "1", "1: from settled cycles")
        data["status"] = variable(("wing", "alpha"), status, "", "done, failed, missing or none (not a task)")
        for name in ("wing", "direction", "kind"):
            data[f"transition_{name}"] = variable("transition", np.array(events[name], dtype=str), "")
        data["transition_alpha"] = variable("transition", np.array(events["alpha"], dtype=float), "deg")
        for name in ("speed", "lower", "upper"):
            data[f"transition_{name}"] = variable("transition", np.array(events[name], dtype=float), "m/s",
                                                  "" if name == "speed" else f"the bracket's {name} end")
        coords = {"wing": wings, "alpha": variable("alpha", angles, "deg", "root pitch"), "direction": directions,
                  "speed": variable("speed", speeds, "m/s")}
        return xr.Dataset(data, coords, attrs=attrs_of(kind=self.KIND, **self._settings()))

    def plot(self, quantity: str = "tip"):
        """The hysteresis of every task (:func:`~stability.lco.plot_hysteresis`), one column an
        angle and one row a wing; returns the figure.

        Parameters
        ----------
        quantity : {"tip", "twist"}
            The tip's vertical half-amplitude (% span) or its twist's (deg).
        """
        import matplotlib.pyplot as plt

        from .lco import plot_hysteresis

        wings, angles = self.wings, self.angles
        fig, axes = plt.subplots(len(wings), angles.size, figsize=(5 * angles.size, 4 * len(wings)),
                                 squeeze=False)
        for (i, w), (j, a) in ((iw, ja) for iw in enumerate(wings) for ja in enumerate(angles)):
            ax = axes[i, j]
            if self.status(w, a) == "done":
                plot_hysteresis(self.sweep(w, a), ax=ax, quantity=quantity)
            else:
                ax.text(0.5, 0.5, self.status(w, a), transform=ax.transAxes, ha="center")
            ax.set_title(f"{w}, {a:g} deg")
        fig.tight_layout()
        return fig

    def _describe(self, dataset) -> str:
        from .lco import _transitions

        found = _transitions(dataset.attrs.get("transitions"))
        return "; ".join(f"{t.direction} {t.kind} {t.speed:.2f} m/s" for t in found) or "no transition"


_KINDS = {cls.KIND: cls for cls in (FlutterMap, StaticMap, GustBatch, LCOMap)}


def open_map(store):
    """The map in ``store``, as its object: a :class:`FlutterMap`, :class:`StaticMap`,
    :class:`GustBatch` or :class:`LCOMap`.

    Parameters
    ----------
    store : str or path-like
        The map's folder.
    """
    path = pathlib.Path(store)
    meta_path = path / _META
    if not meta_path.is_file():
        raise FileNotFoundError(f"{str(path)!r} is not a map's store (no {_META})")
    kind = json.loads(meta_path.read_text()).get("kind", "flutter_map")
    if kind not in _KINDS:
        raise ValueError(f"{str(path)!r} holds a map of an unknown kind {kind!r}")
    return _KINDS[kind](path)


def _flutter_task(wing, alpha: float, speeds: np.ndarray, density: float, options: dict):
    """One flutter task on a worker: the sweep's dataset, or the error's text (the map goes on)."""
    from .flutter import flutter_sweep

    try:
        return flutter_sweep(wing, speeds, density, alpha_deg=alpha, **options).to_xarray(), None
    except Exception:
        return None, traceback.format_exc()


def _static_task(wing, alpha: float, speeds: np.ndarray, density: float, options: dict):
    """One static task: the sweep's dataset; where an equilibrium fails, the speeds before it,
    with the failure in the dataset's ``stopped`` attribute (the wing's own limit, kept as a
    result); the error's text where none converged."""
    from .results import sweep_dataset
    from .static import AeroelasticConvergenceError, static_sweep

    try:
        return static_sweep(wing, speeds, alpha, density, **options).to_xarray(), None
    except AeroelasticConvergenceError as err:
        finished = getattr(err, "partial", None)
        if not finished:
            return None, traceback.format_exc()
        ds = sweep_dataset(finished)
        ds.attrs["stopped"] = f"{type(err).__name__}: {err}"
        return ds, None
    except Exception:
        return None, traceback.format_exc()


def _gust_task(wing, gust, velocity: float, density: float, alpha: float, duration: float, options: dict):
    """One gust run: the time history's dataset, or the error's text."""
    from .timedomain import gust_response

    try:
        return gust_response(wing, velocity, density, alpha, gust, duration, **options).to_xarray(), None
    except Exception:
        return None, traceback.format_exc()


def _lco_task(wing, alpha: float, speeds: np.ndarray, density: float, direction: str, chain: str, options: dict):
    """One LCO task: the sweep's dataset, its finished speeds kept in ``chain`` (the sweep's own
    store, which a rerun resumes), or the error's text."""
    from .lco import lco_sweep

    try:
        return lco_sweep(wing, speeds, density, alpha, direction, store=chain, **options).to_xarray(), None
    except Exception:
        return None, traceback.format_exc()


def _recorded(function, *args):
    """``function(*args)`` (a task: ``(dataset, error)``) with the warnings it raised, as
    ``(dataset, error, [(category, message), ...])``, each message once: a worker's warnings
    reach the caller of the map (and the store) instead of the worker's stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dataset, error = function(*args)
    seen = {}
    for w in caught:
        seen.setdefault(str(w.message), w.category)
    return dataset, error, [(category, message) for message, category in seen.items()]


def _write(store: pathlib.Path, wing: str, key, dataset, error, raised=()) -> None:
    """A task's result into the store by an atomic rename (a consistent store whenever it stops),
    and the warnings it ``raised`` beside it (``<task>.warnings.txt``), issued again here."""
    folder = store / wing
    folder.mkdir(parents=True, exist_ok=True)
    name = _task_name(key)
    label = f"{key:g} deg" if not isinstance(key, str) else key
    for category, message in raised:
        warnings.warn(f"{wing}, {label}: {message}", category, stacklevel=4)
    notes = folder / f"{name}.warnings.txt"
    if raised:
        partial = folder / f".{name}.warnings.partial"
        partial.write_text("".join(f"{category.__name__}: {message}\n" for category, message in raised))
        os.replace(partial, notes)
    else:
        notes.unlink(missing_ok=True)
    if dataset is not None:
        partial = folder / f".{name}.partial.zarr"
        if partial.exists():
            shutil.rmtree(partial)
        save(dataset, partial)
        os.replace(partial, folder / f"{name}.zarr")
        (folder / f"{name}.error.txt").unlink(missing_ok=True)
    else:
        partial = folder / f".{name}.error.partial"
        partial.write_text(error)
        os.replace(partial, folder / f"{name}.error.txt")


@contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt while the map runs (on the main thread only)."""
    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:          # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # not on Linux
        return os.cpu_count() or 1


#: The Dask settings of the LocalClusters made here (``dask.config.set`` keys; the same belong in
#: the configuration of a real cluster's workers, docs/maps.md). A task shares its worker's
#: process with the worker's event loop: two single-threaded flutter sweeps side by side on two
#: cores took 64.9 s each as plain processes and 98.7-101.1 s as tasks of two Dask workers with
#: Dask's defaults; 84.9-87.1 s without the first setting below, 73.0-73.4 s with all of them.
#:
#: * ``MALLOC_TRIM_THRESHOLD_``: Dask sets it in its workers (to hand freed memory back to the
#:   OS at once); any value of it turns off glibc's adaptive mmap threshold, so that each of
#:   the linear models' large temporaries (tens of MB) is a fresh mapping whose pages fault in
#:   anew (the plain pair with it set: 82.3 s). The workers keep glibc's default.
#: * the event loop's tick (blocked-loop diagnostics, 20 ms by default), the memory monitor
#:   (100 ms) and the system monitor (500 ms) wake the worker's event loop thread, which then
#:   takes Python's lock from the task: 1 s, 1 s and 5 s here.
WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


@contextmanager
def _unset_env(name: str):
    """``name`` out of this process's environment while the block runs (the workers a
    LocalCluster spawns, or respawns, inherit it): a Dask nanny of an earlier cluster with
    Dask's defaults leaves its ``MALLOC_TRIM_THRESHOLD_`` there. Put back afterwards, unless
    something set it meanwhile."""
    saved = os.environ.pop(name, None)
    try:
        yield
    finally:
        if saved is not None and name not in os.environ:
            os.environ[name] = saved


def _map_workers(tasks: int | None, cores: int) -> int:
    """Worker processes for ``tasks`` tasks on ``cores``: one per core, or one per task where
    the tasks outnumber the cores by at most half. A second round of a few tasks would leave
    most workers idle; all the tasks at once, sharing the cores, end sooner (three flutter
    tasks on two cores: 32.5-33.2 s against 39.0-39.4 s in two rounds)."""
    if tasks is not None and cores < tasks <= cores + cores // 2:
        return int(tasks)
    return cores


@contextmanager
def local_client(workers: int | None = None, tasks: int | None = None):
    """Context manager: a ``dask.distributed.Client`` of a LocalCluster made for it (closed at
    the end) of ``workers`` single-threaded worker processes, each splitting aerowarp's CPU
    kernels over its share of the cores (``AEROWARP_CPU_THREADS``, at least one). Several maps
    may share it (the main job does).

    Parameters
    ----------
    workers : int or None
        Worker processes; None: one per core, or one per task for a map of ``tasks`` tasks
        that outnumber the cores by at most half (all of them at once, the cores shared,
        instead of a second round that leaves most workers idle).
    tasks : int or None
        The tasks the cluster is for (None: not known).
    """
    import dask
    from dask.distributed import Client, LocalCluster

    n = _map_workers(tasks, _cores()) if workers is None else workers
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    env = {"AEROWARP_CPU_THREADS": str(max(1, _cores() // n))}
    with _unset_env("MALLOC_TRIM_THRESHOLD_"), dask.config.set(WORKER_CONFIG), \
            LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True, dashboard_address=":0",  # any free port
                         env=env) as cluster, Client(cluster) as client:
        yield client


@contextmanager
def _executor(client, workers: int | None, tasks: int):
    """Where the map's ``tasks`` tasks run: a Dask client (made for the map, and closed after
    it, where ``client`` is None (:func:`local_client`) or an address), or "serial" for this
    process."""
    if isinstance(client, str) and client == "serial":
        yield "serial"
        return
    if client is None:
        with local_client(workers, tasks) as own:
            yield own
    elif isinstance(client, str):
        from dask.distributed import Client

        with Client(client) as own:
            yield own
    else:
        yield client


def _run(cls, store: pathlib.Path, meta: dict, tasks: list, client, workers, progress: bool):
    """Run the map's ``tasks`` (``(wing, key, function, args)``; ``function(*args)`` gives
    ``(dataset, error)``) that ``store`` lacks, writing each as it finishes; returns the map's
    object (``cls``). A store of another map is refused; Ctrl-C or SIGTERM raise Interrupted with
    the map so far."""
    from tqdm import tqdm

    meta = dict(json.loads(json.dumps(meta, default=repr, sort_keys=True)), kind=cls.KIND)
    store.mkdir(parents=True, exist_ok=True)
    meta_path = store / _META
    if meta_path.exists():
        theirs = json.loads(meta_path.read_text())
        differs = [k for k in sorted(set(meta) | set(theirs)) if theirs.get(k, "flutter_map" if k == "kind" else None)
                   != meta.get(k)]
        if differs:
            raise ValueError(f"store {str(store)!r} holds another map (its {', '.join(differs)} differ): "
                             f"choose another store or remove it")
    else:
        partial = store / f".{_META}.partial"
        partial.write_text(json.dumps(meta, indent=1, sort_keys=True))
        os.replace(partial, meta_path)
    done = cls(store)
    todo = [t for t in tasks if done.status(t[0], t[1]) != "done"]
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=cls.KIND.replace("_", " "), unit="task",
               disable=not progress)
    computed = 0
    try:
        with _sigterm_as_interrupt(), _executor(client, workers, len(todo)) as runner:
            if runner == "serial":
                for wing, key, function, args in todo:
                    _write(store, wing, key, *_recorded(function, *args))
                    computed += 1
                    bar.update()
            else:
                from dask.distributed import as_completed

                futures = {runner.submit(_recorded, function, *args, pure=False,
                                         key=f"{cls.KIND}-{wing}-{_task_name(key)}-{os.getpid()}"): (wing, key)
                           for wing, key, function, args in todo}
                try:
                    for future in as_completed(futures):
                        wing, key = futures[future]
                        try:
                            outcome = future.result()
                        except Exception:           # the task could not run (its workers kept dying)
                            outcome = None, traceback.format_exc(), []
                        _write(store, wing, key, *outcome)
                        computed += 1
                        bar.update()
                finally:
                    for future in futures:
                        future.cancel()
    except KeyboardInterrupt as err:
        bar.close()
        now = cls(store)
        finished = sum(now.status(t[0], t[1]) != "missing" for t in todo)     # the store is what counts
        raise Interrupted(f"after {finished} of {len(todo)} task(s)", cls(store, finished)) from err
    bar.close()
    return cls(store, computed)


def flutter_map(wings, angles, speeds, density: float = 1.225, store="flutter_map.zarr", client=None,
                refine: bool = True, deformed: bool = True, progress: bool = True, workers: int | None = None,
                **options) -> FlutterMap:
    """Flutter sweeps over wings and root angles, one task each, into a resumable store.

    Parameters
    ----------
    wings : WingModel or dict of str to WingModel
        The wing, or named wings (skins, variants); a name is a folder of the store.
    angles : sequence of float, or dict of str to sequence of float
        Root angles, deg: the same for every wing, or each wing's (a dict keyed as ``wings``).
    speeds : sequence of float, or dict of str to sequence of float
        Increasing speeds of each sweep, m/s (the coarse grid when ``refine``): the same for
        every wing, or each wing's.
    density : float
        Air density, kg/m^3.
    store : str or path-like
        The map's folder ('.zarr'); a rerun with the same store computes only what it lacks. A
        store of another map (other wings, angles, speeds or settings) is refused.
    client : None, "serial", a dask.distributed.Client or a scheduler address
        Where the tasks run: None, a LocalCluster of ``workers`` single-threaded workers (default
        one per core, or one per task, :func:`local_client`); "serial", this process.
    refine : bool
        Onsets by bisection (``flutter_sweep(refine=True)``).
    deformed : bool or dict of str to bool
        About each speed's static equilibrium (the angle's continuation chain), or the
        undeformed wing (linearised once and rescaled): for every wing, or each wing's.
    progress : bool
        A progress bar over the tasks.
    workers : int or None
        Workers of the LocalCluster made for ``client=None``.
    **options
        Other arguments of :func:`~stability.flutter_sweep` (``n_modes``, ``gravity``, the
        LinearSettings fields, ...), the same for every task.

    Returns
    -------
    FlutterMap

    Raises
    ------
    stability.exceptions.Interrupted
        On Ctrl-C or SIGTERM, with the map so far (``partial``): every finished task is in the
        store.
    """
    from .flutter import flutter_sweep
    from .settings import LinearSettings

    _check_options(options, [flutter_sweep], [LinearSettings], ("wing", "velocities", "density", "alpha_deg"),
                   "flutter_map")
    wings, per_wing, speeds, density, store, meta = _angle_grid(wings, angles, speeds, density, store)
    deformed = _per_wing(deformed, wings, "deformed", lambda v, n: bool(v))
    options = dict(options, refine=refine)
    meta.update(deformed=deformed, options=options)
    tasks = [(w, float(a), _flutter_task, (wings[w], float(a), speeds[w], density,
                                           dict(options, deformed=deformed[w])))
             for w in wings for a in per_wing[w]]
    return _run(FlutterMap, store, meta, tasks, client, workers, progress)


def static_map(wings, angles, speeds, density: float = 1.225, store="static_map.zarr", client=None,
               progress: bool = True, workers: int | None = None, **options) -> StaticMap:
    """Static sweeps over wings and root angles, one task each (the angle's continuation chain
    in speed), into a resumable store.

    A sweep whose equilibrium fails at some speed (static divergence, a coupled iteration that
    does not converge) keeps the speeds before it, with the failure in its dataset's
    ``stopped`` attribute.

    Parameters
    ----------
    wings : WingModel or dict of str to WingModel
        The wing, or named wings; a name is a folder of the store.
    angles : sequence of float, or dict of str to sequence of float
        Root angles, deg: the same for every wing, or each wing's.
    speeds : sequence of float, or dict of str to sequence of float
        Increasing speeds of each sweep, m/s: the same for every wing, or each wing's.
    density : float
        Air density, kg/m^3.
    store, client, progress, workers
        As :func:`flutter_map`.
    **options
        Other arguments of :func:`~stability.static_sweep` (``gravity``, ``device``, the
        StaticSettings fields), the same for every task.

    Returns
    -------
    StaticMap

    Raises
    ------
    stability.exceptions.Interrupted
        On Ctrl-C or SIGTERM, with the map so far.
    """
    from .settings import StaticSettings
    from .static import static_sweep

    _check_options(options, [static_sweep], [StaticSettings],
                   ("wing", "speeds", "alpha_deg", "density", "progress", "label"), "static_map")
    wings, per_wing, speeds, density, store, meta = _angle_grid(wings, angles, speeds, density, store)
    meta.update(options=options)
    tasks = [(w, float(a), _static_task, (wings[w], float(a), speeds[w], density, options))
             for w in wings for a in per_wing[w]]
    return _run(StaticMap, store, meta, tasks, client, workers, progress)


def gust_batch(wings, gusts: dict, velocity: float, density: float, alpha_deg: float, duration: float,
               store="gust_batch.zarr", client=None, progress: bool = True, workers: int | None = None,
               **options) -> GustBatch:
    """Gust responses over wings and named gusts (a gust-length sweep, say), one task each, into
    a resumable store.

    Parameters
    ----------
    wings : WingModel or dict of str to WingModel
        The wing, or named wings; a name is a folder of the store.
    gusts : dict of str to aerowarp.Gust
        The gusts by name (a name is a file of the store: letters, digits, '-', '_').
    velocity : float
        Free-stream speed, m/s.
    density : float
        Air density, kg/m^3.
    alpha_deg : float
        Root pitch, deg.
    duration : float
        Simulated time of each run, s.
    store, client, progress, workers
        As :func:`flutter_map`.
    **options
        Other arguments of :func:`~stability.gust_response` (``output_every``, ``device``,
        ``controls``, the CouplingSettings fields, ...), the same for every run.

    Returns
    -------
    GustBatch

    Raises
    ------
    stability.exceptions.Interrupted
        On Ctrl-C or SIGTERM, with the batch so far.
    """
    import aerowarp

    from .settings import CouplingSettings
    from .timedomain import gust_response

    _check_options(options, [gust_response], [CouplingSettings],
                   ("wing", "velocity", "density", "alpha_deg", "gust", "duration", "progress"), "gust_batch")
    wings = _as_wings(wings)
    if not isinstance(gusts, dict) or not gusts:
        raise TypeError(f"gusts must be a non-empty dict of named gusts, got {type(gusts).__name__}")
    for name, gust in gusts.items():
        _check_name(name, "gusts")
        if not isinstance(gust, aerowarp.Gust):
            raise TypeError(f"gusts[{name!r}] must be an aerowarp.Gust, got {type(gust).__name__}")
    for name, value in (("velocity", velocity), ("duration", duration)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive, got {value!r}")
    if not np.isfinite(alpha_deg):
        raise ValueError(f"alpha_deg must be finite, got {alpha_deg!r}")
    density = _check_density(density)
    store = check_writable(store)
    meta = {"wings": list(wings), "gusts": {g: repr(gust) for g, gust in gusts.items()}, "velocity": float(velocity),
            "density": density, "alpha_deg": float(alpha_deg), "duration": float(duration), "options": options}
    options = dict(options, progress=False)
    tasks = [(w, g, _gust_task, (wings[w], gust, float(velocity), density, float(alpha_deg), float(duration),
                                 options)) for w in wings for g, gust in gusts.items()]
    return _run(GustBatch, store, meta, tasks, client, workers, progress)


def lco_map(wings, angles, speeds, density: float = 1.225, store="lco_map.zarr", client=None, direction: str = "both",
            progress: bool = True, workers: int | None = None, **options) -> LCOMap:
    """Limit-cycle sweeps over wings and root angles, one task each (the angle's chain of time
    marches continued in speed, :func:`~stability.lco_sweep`), into a resumable store.

    Every finished speed of a chain is kept in ``<wing>/alpha_<a>.chain`` (the sweep's own store:
    its record and final state), so that an interrupted map, rerun with the same store, resumes
    each chain after its last finished speed and repeats the rest exactly; the task's result goes
    into ``<wing>/alpha_<a>.zarr`` when its chain ends. On a cluster the store must be on a
    filesystem the workers share.

    Parameters
    ----------
    wings : WingModel or dict of str to WingModel
        The wing, or named wings; a name is a folder of the store.
    angles : sequence of float, or dict of str to sequence of float
        Root angles, deg: the same for every wing, or each wing's.
    speeds : sequence of float, or dict of str to sequence of float
        Increasing speeds, m/s (run in increasing order up, decreasing down).
    density : float
        Air density, kg/m^3.
    store, client, progress, workers
        As :func:`flutter_map`.
    direction : {"up", "down", "both"}
        The sweeps of each task (as :func:`~stability.lco_sweep`).
    **options
        Other arguments of :func:`~stability.lco_sweep` (``refine``, ``device``, ``linear_onset``,
        the LCOSettings and CouplingSettings fields: ``max_time``, ``wake_length_chords``,
        ``aero_loads``, ...), the same for every task.

    Returns
    -------
    LCOMap

    Raises
    ------
    stability.exceptions.Interrupted
        On Ctrl-C or SIGTERM, with the map so far (every finished task in the store, and every
        finished speed of the chains under way).
    """
    from .lco import LCOSettings, lco_sweep
    from .settings import CouplingSettings

    _check_options(options, [lco_sweep], [LCOSettings, CouplingSettings],
                   ("wing", "speeds", "density", "alpha_deg", "direction", "store", "progress", "settings",
                    "coupling"), "lco_map")
    if direction not in ("up", "down", "both"):
        raise ValueError(f"direction must be 'up', 'down' or 'both', got {direction!r}")
    wings, per_wing, speeds, density, store, meta = _angle_grid(wings, angles, speeds, density, store)
    meta.update(direction=direction, options=options)
    root = store.resolve()
    tasks = [(w, float(a), _lco_task, (wings[w], float(a), speeds[w], density, direction,
                                       str(root / w / (_task_name(float(a)) + ".chain")), options))
             for w in wings for a in per_wing[w]]
    return _run(LCOMap, store, meta, tasks, client, workers, progress)
