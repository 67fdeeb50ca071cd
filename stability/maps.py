"""Parameter maps: flutter sweeps over wings and root angles as tasks, on Dask, into a store that
keeps every finished task.

``flutter_map(wings, angles, speeds, store="pazy.zarr")`` runs one :func:`~stability.flutter_sweep`
per wing and root angle (the angle's continuation chain in speed, refined by bisection). Each
task's result is written to the store as soon as it finishes, by an atomic rename, so an
interrupted map (Ctrl-C, SIGTERM, a crash) leaves a consistent store, and a rerun with the same
store computes only what is missing. A task that fails records its error beside the results and
the others go on. With ``client=None`` the tasks run on a ``dask.distributed.LocalCluster`` of
one single-threaded worker per core; a ``dask.distributed.Client`` or a scheduler address runs
them on that cluster unchanged; ``client="serial"`` runs them one after the other in this
process.

The store is a folder: ``map.json`` (what the map is: wings, angles, speeds, settings), one Zarr
store per finished task (``<wing>/alpha_<angle>.zarr``, a FlutterResult's ``to_xarray()``) and
``<wing>/alpha_<angle>.error.txt`` for a failed one. ``stability.load(store)`` reads the map back
(:meth:`FlutterMap.to_xarray`); ``FlutterMap(store).result(wing, angle)`` one task's dataset.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .exceptions import Interrupted
from .results import _xarray, attrs_of, check_writable, load, save, variable

__all__ = ["FlutterMap", "flutter_map"]

_META = "map.json"


def _task_name(alpha: float) -> str:
    return f"alpha_{float(alpha):g}".replace("-", "m").replace(".", "p")


def _as_wings(wings) -> dict:
    from .model import AeroelasticModel
    from .wing import WingModel

    if isinstance(wings, (WingModel, AeroelasticModel)):
        wing = wings if isinstance(wings, WingModel) else wings.wing
        return {wing.name: wings}
    if not isinstance(wings, dict) or not wings:
        raise TypeError(f"wings must be a WingModel or a non-empty dict of named WingModels, got {type(wings).__name__}")
    for name, wing in wings.items():
        if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
            raise ValueError(f"wings: the name {name!r} must be letters, digits, '-' or '_' (it names a folder)")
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


@dataclass(frozen=True)
class FlutterMap:
    """A flutter map's store, read back.

    Attributes
    ----------
    store : pathlib.Path
        The map's folder.
    computed : int
        Tasks this call of :func:`flutter_map` computed (0 for a store opened by hand).
    """

    store: pathlib.Path
    computed: int = 0
    _meta: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        store = pathlib.Path(self.store)
        meta_path = store / _META
        if not meta_path.is_file():
            raise FileNotFoundError(f"{str(store)!r} is not a flutter map's store (no {_META})")
        object.__setattr__(self, "store", store)
        object.__setattr__(self, "_meta", json.loads(meta_path.read_text()))

    @property
    def wings(self) -> list:
        return list(self._meta["wings"])

    @property
    def angles(self) -> np.ndarray:
        return np.asarray(self._meta["angles"], dtype=float)

    def _path(self, wing: str, alpha: float, suffix: str) -> pathlib.Path:
        return self.store / wing / (_task_name(alpha) + suffix)

    def status(self, wing: str, alpha: float) -> str:
        """"done", "failed" or "missing".

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        alpha : float
            The root angle, deg.
        """
        if self._path(wing, alpha, ".zarr").exists():
            return "done"
        return "failed" if self._path(wing, alpha, ".error.txt").exists() else "missing"

    def result(self, wing: str, alpha: float):
        """The task's FlutterResult as its ``xarray.Dataset`` (``FlutterResult.to_xarray``).

        Parameters
        ----------
        wing : str
            The wing's name in the map.
        alpha : float
            The root angle, deg.
        """
        if self.status(wing, alpha) != "done":
            raise KeyError(f"the map has no result for {wing!r} at {alpha:g} deg ({self.status(wing, alpha)})")
        return load(self._path(wing, alpha, ".zarr"))

    @property
    def errors(self) -> dict:
        """{(wing, alpha_deg): the error's text} of the failed tasks."""
        return {(w, float(a)): self._path(w, a, ".error.txt").read_text()
                for w in self.wings for a in self.angles if self.status(w, a) == "failed"}

    @property
    def complete(self) -> bool:
        return all(self.status(w, a) == "done" for w in self.wings for a in self.angles)

    def to_xarray(self):
        """The map as an ``xarray.Dataset``: per wing and angle (dims ``wing``, ``alpha``) the
        first onset's speed (``flutter_speed``, m/s; NaN: none in the speeds, or not computed),
        its frequency and tip deflection, and the task's ``status``; every event of every task
        along ``event`` (its wing, angle, kind, speed, frequency, tip deflection)."""
        xr = _xarray()
        wings, angles = self.wings, self.angles
        shape = (len(wings), angles.size)
        speed, freq, tip = (np.full(shape, np.nan) for _ in range(3))
        status = np.empty(shape, dtype=object)
        events = {k: [] for k in ("wing", "alpha", "kind", "speed", "frequency_hz", "tip_deflection", "uncertain")}
        for i, w in enumerate(wings):
            for j, a in enumerate(angles):
                status[i, j] = self.status(w, a)
                if status[i, j] != "done":
                    continue
                ds = self.result(w, a)
                kinds = ds["event_kind"].values
                for k in range(kinds.size):
                    events["wing"].append(w)
                    events["alpha"].append(float(a))
                    events["kind"].append(str(kinds[k]))
                    for name in ("speed", "frequency_hz", "tip_deflection", "uncertain"):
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
                "status": variable(("wing", "alpha"), status.astype(str), "", "done, failed or missing"),
                "event_wing": variable("event", np.array(events["wing"], dtype=str), ""),
                "event_alpha": variable("event", np.array(events["alpha"], dtype=float), "deg"),
                "event_kind": variable("event", np.array(events["kind"], dtype=str), ""),
                "event_speed": variable("event", np.array(events["speed"], dtype=float), "m/s"),
                "event_frequency_hz": variable("event", np.array(events["frequency_hz"], dtype=float), "Hz"),
                "event_tip_deflection": variable("event", np.array(events["tip_deflection"], dtype=float), "m"),
                "event_uncertain": variable("event", np.array(events["uncertain"], dtype=np.int8), "1")}
        meta = {k: v for k, v in self._meta.items() if k not in ("wings", "angles")}
        return xr.Dataset(data, coords, attrs=attrs_of(kind="flutter_map", **meta))

    def summary(self) -> str:
        ds = self.to_xarray()
        lines = [f"flutter map {self.store}: {len(self.wings)} wing(s) x {self.angles.size} angle(s)"]
        for w in self.wings:
            for a in self.angles:
                v = float(ds["flutter_speed"].sel(wing=w, alpha=a))
                state = self.status(w, a)
                text = f"onset {v:.2f} m/s" if np.isfinite(v) else ("no onset" if state == "done" else state)
                lines.append(f"  {w:>12s}  {a:6g} deg  {text}")
        return "\n".join(lines)


def _check_options(options: dict) -> None:
    """``options`` of :func:`flutter_map`: keywords of ``flutter_sweep`` or LinearSettings
    fields, checked before any work (a TypeError naming the unknown ones)."""
    import dataclasses
    import inspect

    from .flutter import flutter_sweep
    from .settings import LinearSettings

    known = set(inspect.signature(flutter_sweep).parameters) | {f.name for f in dataclasses.fields(LinearSettings)}
    known -= {"wing", "velocities", "density", "alpha_deg", "options"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"flutter_map() got unexpected keyword arguments {unknown}; it passes on the keywords "
                        f"of flutter_sweep and the LinearSettings fields: {sorted(known)}")


def _flutter_task(wing, alpha: float, speeds: np.ndarray, density: float, options: dict):
    """One task on a worker: the sweep's dataset, or the error's text (the map goes on)."""
    from .flutter import flutter_sweep

    try:
        return flutter_sweep(wing, speeds, density, alpha_deg=alpha, **options).to_xarray(), None
    except Exception:
        return None, traceback.format_exc()


def _write(store: pathlib.Path, wing: str, alpha: float, dataset, error) -> None:
    """A task's result into the store by an atomic rename (a consistent store whenever it stops)."""
    folder = store / wing
    folder.mkdir(parents=True, exist_ok=True)
    name = _task_name(alpha)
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


@contextmanager
def _executor(client, workers: int | None):
    """Where the map's tasks run: a Dask client (made for the map, and closed after it, where
    ``client`` is None or an address), or "serial" for this process."""
    if isinstance(client, str) and client == "serial":
        yield "serial"
        return
    from dask.distributed import Client, LocalCluster

    if client is None:
        n = workers or os.cpu_count() or 1
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as own:
            yield own
    elif isinstance(client, str):
        with Client(client) as own:
            yield own
    else:
        yield client


def flutter_map(wings, angles, speeds, density: float = 1.225, store="flutter_map.zarr", client=None,
                refine: bool = True, deformed: bool = True, progress: bool = True, workers: int | None = None,
                **options) -> FlutterMap:
    """Flutter sweeps over wings and root angles, one task each, into a resumable store.

    Parameters
    ----------
    wings : WingModel or dict of str to WingModel
        The wing, or named wings (skins, variants); a name is a folder of the store.
    angles : sequence of float
        Root angles, deg.
    speeds : sequence of float
        Increasing speeds of each sweep, m/s (the coarse grid when ``refine``).
    density : float
        Air density, kg/m^3.
    store : str or path-like
        The map's folder ('.zarr'); a rerun with the same store computes only what it lacks. A
        store of another map (other wings, angles, speeds or settings) is refused.
    client : None, "serial", a dask.distributed.Client or a scheduler address
        Where the tasks run: None, a LocalCluster of ``workers`` single-threaded workers (default
        one per core); "serial", this process.
    refine : bool
        Onsets by bisection (``flutter_sweep(refine=True)``).
    deformed : bool
        About each speed's static equilibrium (the angle's continuation chain), or the
        undeformed wing.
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
    from tqdm import tqdm

    _check_options(options)
    wings = _as_wings(wings)
    angles = _grid(angles, "angles", increasing=False)
    speeds = _grid(speeds, "speeds", increasing=True)
    if not (np.isfinite(density) and density > 0):
        raise ValueError(f"density must be positive (kg/m^3), got {density!r}")
    store = check_writable(store)
    options = dict(options, refine=refine, deformed=deformed)
    meta = {"wings": list(wings), "angles": angles.tolist(), "speeds": speeds.tolist(), "density": float(density),
            "options": json.loads(json.dumps(options, default=repr, sort_keys=True))}
    store.mkdir(parents=True, exist_ok=True)
    meta_path = store / _META
    if meta_path.exists():
        theirs = json.loads(meta_path.read_text())
        differs = [k for k in meta if theirs.get(k) != meta[k]]
        if differs:
            raise ValueError(f"store {str(store)!r} holds another map (its {', '.join(differs)} differ): "
                             f"choose another store or remove it")
    else:
        partial = store / f".{_META}.partial"
        partial.write_text(json.dumps(meta, indent=1, sort_keys=True))
        os.replace(partial, meta_path)
    done = FlutterMap(store)
    todo = [(w, float(a)) for w in wings for a in angles if done.status(w, a) != "done"]
    bar = tqdm(total=len(wings) * angles.size, initial=len(wings) * angles.size - len(todo), desc="flutter map",
               unit="task", disable=not progress)
    computed = 0
    try:
        with _sigterm_as_interrupt(), _executor(client, workers) as runner:
            if runner == "serial":
                for w, a in todo:
                    _write(store, w, a, *_flutter_task(wings[w], a, speeds, density, options))
                    computed += 1
                    bar.update()
            else:
                from dask.distributed import as_completed

                futures = {runner.submit(_flutter_task, wings[w], a, speeds, density, options,
                                         key=f"flutter-{w}-{_task_name(a)}-{os.getpid()}", pure=False): (w, a)
                           for w, a in todo}
                try:
                    for future in as_completed(futures):
                        w, a = futures[future]
                        try:
                            dataset, error = future.result()
                        except Exception:           # the worker died, or the task could not run
                            dataset, error = None, traceback.format_exc()
                        _write(store, w, a, dataset, error)
                        computed += 1
                        bar.update()
                finally:
                    for future in futures:
                        future.cancel()
    except KeyboardInterrupt as err:
        bar.close()
        now = FlutterMap(store)
        finished = sum(now.status(w, a) != "missing" for w, a in todo)     # the store is what counts
        raise Interrupted(f"after {finished} of {len(todo)} task(s)", FlutterMap(store, finished)) from err
    bar.close()
    return FlutterMap(store, computed)
