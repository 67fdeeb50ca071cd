"""Results as data: xarray views of the result objects, saved to NetCDF or Zarr and read back.

Every result has ``to_xarray()`` (named dimensions, units in each variable's ``attrs["units"]``,
the condition and settings in the dataset's ``attrs``) and ``save(path)``; :func:`load` reads
any saved result back as the same ``xarray.Dataset``, bit for bit:

- ``StaticEquilibrium``: dims ``node``, ``axis`` (x, y, z of G), ``load`` (the internal loads'
  components), ``chord_vertex``, ``span_vertex``, ``iteration``;
- ``StaticSweep`` (what :func:`~stability.static_sweep` returns): the same with ``velocity``;
- ``TimeHistory``: ``time``, ``axis``, ``node``, ``surface``;
- ``FlutterResult``: ``velocity``, ``mode``, ``eigenvalue``, ``share``, ``event`` and ``side``
  (an event's bracket);
- ``FrequencyResponse`` (``LinearModel.frequency_response``): ``frequency``, ``output``, ``input``.

The file format follows the path: ``.nc`` is NetCDF-4 (written with h5netcdf), ``.zarr`` a Zarr
store (a folder). Complex variables are stored as their real and imaginary parts
(``<name>__real``, ``<name>__imag``: NetCDF has no complex type) and joined again on reading.
"""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass

import numpy as np

__all__ = ["FrequencyResponse", "Saved", "load", "save", "check_writable"]

AXES = ("x", "y", "z")
_REAL, _IMAG = "__real", "__imag"
_SUFFIXES = (".nc", ".zarr")


def _xarray():
    try:
        import xarray
    except ImportError as err:  # a core dependency; a broken install names it
        raise ImportError("results as data need xarray (pip install xarray h5netcdf zarr)") from err
    return xarray


def attrs_of(**values) -> dict:
    """Dataset attributes in the types NetCDF keeps: numbers, strings, booleans as 0/1, anything
    else (settings, mappings) as JSON; None left out."""
    out = {}
    for key, value in values.items():
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)):
            out[key] = int(value)
        elif isinstance(value, (int, float, str, np.integer, np.floating)):
            out[key] = value.item() if isinstance(value, np.generic) else value
        else:
            out[key] = json.dumps(value, default=_json_default, sort_keys=True)
    return out


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "__dataclass_fields__"):
        return {k: getattr(value, k) for k in value.__dataclass_fields__}
    return repr(value)


def variable(dims, values, units: str, description: str = ""):
    """An ``xarray.Variable`` with its units (and a description) in its attrs."""
    attrs = {"units": units}
    if description:
        attrs["description"] = description
    return _xarray().Variable(dims, np.asarray(values), attrs)


def _format(path) -> tuple[pathlib.Path, str]:
    path = pathlib.Path(path)
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        raise ValueError(f"path {str(path)!r}: a result is saved as NetCDF ('.nc') or Zarr ('.zarr'), "
                         f"not {suffix or 'a path without a suffix'!r}")
    return path, suffix


def check_writable(path) -> pathlib.Path:
    """``path`` checked before any work is done: a '.nc' or '.zarr' suffix, and a folder that
    exists (or can be made) and can be written to; returns it as a Path.

    Parameters
    ----------
    path : str or path-like
        Where a result will be saved.
    """
    path, _ = _format(path)
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".aerowarp-write-test-{id(path)}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise PermissionError(f"cannot write results to {str(path)!r}: {err}") from None
    return path


def _split_complex(ds):
    out = ds.copy()
    for name in list(ds.variables):
        var = ds.variables[name]
        if np.iscomplexobj(var.values):
            attrs = dict(var.attrs)
            for part, values in ((_REAL, var.values.real), (_IMAG, var.values.imag)):
                out[name + part] = (var.dims, values.copy(), attrs)
            out = out.drop_vars(name)
    return out


def _join_complex(ds):
    out = ds
    for name in [n for n in ds.variables if n.endswith(_REAL)]:
        base = name[: -len(_REAL)]
        imag = base + _IMAG
        if imag not in ds.variables:
            continue
        real = ds.variables[name]
        values = real.values + 1j * ds.variables[imag].values
        out = out.drop_vars([name, imag]).assign({base: (real.dims, values, dict(real.attrs))})
    return out


def save(result, path) -> pathlib.Path:
    """Write ``result`` (anything with ``to_xarray()``, or an ``xarray.Dataset``) to ``path``:
    NetCDF-4 for '.nc', a Zarr store for '.zarr' (replaced if it exists).

    Parameters
    ----------
    result : a result object or xarray.Dataset
    path : str or path-like

    Returns
    -------
    pathlib.Path
        The path written.
    """
    xr = _xarray()
    ds = result if isinstance(result, xr.Dataset) else result.to_xarray()
    path, suffix = _format(check_writable(path))
    stored = _split_complex(ds)
    if suffix == ".nc":
        stored.to_netcdf(path, engine="h5netcdf")
    else:
        _to_zarr(stored, path)
    return path


def _to_zarr(dataset, path: pathlib.Path) -> None:
    """``dataset`` as a Zarr (format 2: strings without warnings) directory store at ``path``,
    replacing what is there: encoded into a memory store, then its keys written as the files a
    directory store holds. The same store as ``to_zarr(path)``, in a third of the time (a
    flutter task's 16 variables: 0.05 against 0.13 s), since each of Zarr's file operations is a
    round trip to its I/O thread (75 for that task)."""
    import shutil

    import zarr

    keys: dict = {}
    dataset.to_zarr(zarr.storage.MemoryStore(store_dict=keys), mode="w", consolidated=False, zarr_format=2)
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    for key, buffer in keys.items():
        target = path.joinpath(*key.split("/"))
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(buffer.to_bytes())


def load(path):
    """A saved result (:func:`save`, ``result.save``) as the ``xarray.Dataset`` its
    ``to_xarray()`` gave, read into memory; a map's store (``flutter_map``, ``static_map``,
    ``gust_batch``) as its map (``stability.open_map(path).to_xarray()``).

    Parameters
    ----------
    path : str or path-like
        A '.nc' file or a '.zarr' store.
    """
    xr = _xarray()
    path, suffix = _format(path)
    if not path.exists():
        raise FileNotFoundError(f"no saved result at {str(path)!r}")
    if (path / "map.json").is_file():            # a map's store
        from .maps import open_map

        return open_map(path).to_xarray()
    if suffix == ".nc":
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            data = ds.load()
    else:
        with xr.open_zarr(path, consolidated=False) as ds:
            data = ds.load()
    return _join_complex(data)


class Saved:
    """What a result with ``to_xarray()`` shares: ``save(path)``."""

    def save(self, path) -> pathlib.Path:
        """Write :meth:`to_xarray` to ``path``; :func:`stability.load` reads it back.

        Parameters
        ----------
        path : str or path-like
            A '.nc' file (NetCDF-4) or a '.zarr' store.

        Returns
        -------
        pathlib.Path
        """
        return save(self, path)


# ----------------------------------------------------------------------------- units
_OUTPUT_UNITS = {"tip": "m", "root_F": "N", "root_M": "N m", "hinge": "N m", "eta": "1", "disp": "m",
                 "rot": "rad", "acc": "m/s^2", "axial": "N", "shear": "N", "torsion": "N m", "bending": "N m"}


def signal_units(name: str) -> str:
    """The SI unit of a linear model's signal, by its name (``tip_z``: m, ``root_Mx``: N m,
    ``gust_w``: m/s, a surface: rad, ``<name>_rate``: rad/s, ``<name>_acc``: rad/s^2, ...)."""
    if name == "gust_w":
        return "m/s"
    for prefix, unit in _OUTPUT_UNITS.items():
        if name.startswith(prefix):
            return unit
    if name.endswith("_rate"):
        return "rad/s"
    if name.endswith("_acc"):
        return "rad/s^2"
    return "rad"


@dataclass(frozen=True)
class FrequencyResponse(Saved):
    """The frequency response of a linear model between named signals.

    Attributes
    ----------
    frequency_hz : (n_f,) Hz.
    response : (n_f, n_outputs, n_inputs) complex, output per unit input (SI units of each).
    outputs, inputs : tuple of str, the signal names.
    attrs : dict, the model's condition (velocity, density, alpha_deg, dt).
    """

    frequency_hz: np.ndarray
    response: np.ndarray
    outputs: tuple
    inputs: tuple
    attrs: dict

    def to_xarray(self):
        """``xarray.Dataset`` with ``response`` (dims frequency, output, input; complex), and the
        units of each output and input as coordinates."""
        xr = _xarray()
        coords = {"frequency": variable("frequency", self.frequency_hz, "Hz"),
                  "output": list(self.outputs), "input": list(self.inputs),
                  "output_units": ("output", [signal_units(n) for n in self.outputs]),
                  "input_units": ("input", [signal_units(n) for n in self.inputs])}
        data = {"response": variable(("frequency", "output", "input"), self.response, "output_units / input_units",
                                     "the output per unit input, SI")}
        return xr.Dataset(data, coords, attrs=attrs_of(kind="frequency_response", **self.attrs))



# ----------------------------------------------------------------------------- builders
def _condition_attrs(condition) -> dict:
    return dict(velocity=condition.velocity, density=condition.density, alpha_deg=condition.alpha_deg,
                gravity=condition.gravity, controls_deg=dict(condition.controls_deg))


def static_dataset(eq):
    """The ``xarray.Dataset`` of a StaticEquilibrium (``StaticEquilibrium.to_xarray``)."""
    import structures as st

    xr = _xarray()
    beam, q = eq.beam, eq.beam_state.q.reshape(-1, 6)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(beam.nodes, axis=0), axis=1))])
    fractions = arc / arc[-1]
    vertices = np.asarray(eq.lattice.surfaces[0])
    coords = {"node": np.arange(beam.n_nodes), "axis": list(AXES), "load": list(st.INTERNAL_LOADS),
              "span_fraction": variable("node", fractions, "1", "arc length of the reference line from the root"),
              "chord_vertex": np.arange(vertices.shape[0]), "span_vertex": np.arange(vertices.shape[1]),
              "iteration": np.arange(1, len(eq.history) + 1)}
    data = {
        "position": variable(("node", "axis"), beam.nodes + q[:, :3], "m", "deformed reference line, G"),
        "displacement": variable(("node", "axis"), q[:, :3], "m", "from the undeformed (pitched) line, G"),
        "rotation": variable(("node", "axis"), q[:, 3:], "rad", "CRV of the sections' rotation, G"),
        "internal_loads": variable(("node", "load"), st.internal_loads(beam, eq.beam_state.q, fractions),
                                   "N, N m", "structures.internal_loads at the nodes, deformed section frame"),
        "tip_displacement": variable("axis", eq.tip_displacement, "m"),
        "root_force": variable("axis", eq.root_force, "N", "the clamp's force on the wing, G"),
        "root_moment": variable("axis", eq.root_moment, "N m", "the clamp's moment on the wing about the root, G"),
        "aero_force": variable("axis", eq.aero_force, "N", "on the meshed half, G"),
        "lift": variable((), eq.lift, "N", "normal to the free stream, meshed half"),
        "lattice_vertices": variable(("chord_vertex", "span_vertex", "axis"), vertices, "m"),
        "history": variable("iteration", np.asarray(eq.history, dtype=float), "1",
                            "relative update of each coupling iteration"),
    }
    attrs = attrs_of(kind="static_equilibrium", wing=eq.wing.name, iterations=eq.iterations,
                     **_condition_attrs(eq.condition), settings=eq.settings)
    return xr.Dataset(data, coords, attrs=attrs)


def sweep_dataset(equilibria):
    """The ``xarray.Dataset`` of a static sweep: the equilibria's along ``velocity`` (shorter
    iteration histories padded with NaN)."""
    xr = _xarray()
    if not len(equilibria):
        raise ValueError("an empty static sweep has no data")
    parts = [static_dataset(eq) for eq in equilibria]
    velocities = [eq.velocity for eq in equilibria]
    ds = xr.concat([p.drop_attrs() for p in parts], dim="velocity", join="outer", coords="minimal",
                   compat="override")
    ds = ds.assign_coords(velocity=variable("velocity", velocities, "m/s"))
    ds["iterations"] = variable("velocity", [eq.iterations for eq in equilibria], "1")
    first = equilibria[0]
    ds.attrs = attrs_of(kind="static_sweep", wing=first.wing.name, density=first.density,
                        alpha_deg=first.alpha_deg, gravity=first.condition.gravity, settings=first.settings)
    for name, var in parts[0].variables.items():      # concat drops the units of some
        if name in ds.variables:
            ds[name].attrs.update(var.attrs)
    return ds


def history_dataset(hist):
    """The ``xarray.Dataset`` of a TimeHistory (``TimeHistory.to_xarray``)."""
    xr = _xarray()
    surfaces = sorted(hist.deflections_deg)
    q = np.array([s.q for s in hist.beam_states]).reshape(len(hist.beam_states), -1, 6)
    coords = {"time": variable("time", hist.time, "s"), "axis": list(AXES), "node": np.arange(q.shape[1]),
              "surface": surfaces}
    data = {
        "tip_displacement": variable(("time", "axis"), hist.tip_displacement, "m",
                                     "from the equilibrium's undeformed reference, G"),
        "lift": variable("time", hist.lift, "N", "meshed half"),
        "aero_force": variable(("time", "axis"), hist.aero_force, "N", "meshed half, G"),
        "root_force": variable(("time", "axis"), hist.root_force, "N", "the clamp's force on the wing, G"),
        "root_moment": variable(("time", "axis"), hist.root_moment, "N m", "about the root, G"),
        "subiterations": variable("time", hist.subiterations, "1", "coupling passes of each step"),
        "displacement": variable(("time", "node", "axis"), q[..., :3], "m", "the beam's nodes, G"),
        "rotation": variable(("time", "node", "axis"), q[..., 3:], "rad", "CRVs of the sections, G"),
        "deflection": variable(("time", "surface"),
                               np.array([hist.deflections_deg[n] for n in surfaces]).T.reshape(len(hist.time), -1),
                               "deg", "control surfaces (and root_pitch), trailing edge down / nose up"),
        "hinge_moment": variable(("time", "surface"),
                                 np.array([hist.hinge_moments.get(n, np.full(len(hist.time), np.nan))
                                           for n in surfaces]).T.reshape(len(hist.time), -1),
                                 "N m", "aerodynamic, positive in the deflection's sense (NaN: no hinge)"),
    }
    attrs = attrs_of(kind="time_history", wing=hist.equilibrium.wing.name, velocity=hist.velocity,
                     density=hist.density, alpha_deg=hist.alpha_deg, dt=hist.dt, n_wake=hist.n_wake,
                     gust=repr(hist.gust), settings=hist.settings)
    return xr.Dataset(data, coords, attrs=attrs)


def flutter_dataset(result):
    """The ``xarray.Dataset`` of a FlutterResult (``FlutterResult.to_xarray``)."""
    xr = _xarray()
    n_v, n_modes = result.damping.shape
    events = list(result.onsets)
    coords = {"velocity": variable("velocity", result.velocities, "m/s"), "mode": np.arange(n_modes),
              "eigenvalue": np.arange(result.eigenvalues.shape[1]), "event": np.arange(len(events)),
              "side": ["low", "high"]}
    brackets = np.array([(np.nan, np.nan) if getattr(e, "bracket", None) is None else e.bracket
                         for e in events], dtype=float).reshape(len(events), 2)
    data = {
        "damping": variable(("velocity", "mode"), result.damping, "1", "damping ratio of each tracked mode"),
        "frequency_hz": variable(("velocity", "mode"), result.frequency_hz, "Hz"),
        "tracked": variable(("velocity", "mode"), result.tracked, "rad/s", "the tracked continuous eigenvalues"),
        "eigenvalues": variable(("velocity", "eigenvalue"), result.eigenvalues, "rad/s",
                                "all continuous eigenvalues (NaN padded)"),
        "tip_deflection": variable("velocity", result.tip_deflection, "m", "z of the equilibrium's tip"),
        "event_speed": variable("event", [e.speed for e in events], "m/s"),
        "event_frequency_hz": variable("event", [e.frequency_hz for e in events], "Hz"),
        "event_tip_deflection": variable("event", [e.tip_deflection for e in events], "m"),
        "event_kind": variable("event", np.array([e.kind for e in events], dtype=str), ""),
        "event_mode": variable("event", np.array([e.mode for e in events], dtype=np.int64), "1"),
        "event_uncertain": variable("event", np.array([bool(e.uncertain) for e in events], dtype=np.int8), "1",
                                    "1: the negative damping stays inside the error estimate"),
        "event_bracket": variable(("event", "side"), brackets, "m/s",
                                  "the two speeds the crossing is interpolated between (NaN: none)"),
    }
    if getattr(result, "refined", None) is not None:
        data["refined"] = variable("velocity", np.asarray(result.refined, dtype=np.int8), "1",
                                   "1: a speed added by the bisection of an event")
    if result.damping_error is not None:
        data["damping_error"] = variable(("velocity", "mode"), result.damping_error, "1")
    if result.verified is not None:
        data["verified"] = variable(("velocity", "mode"), np.asarray(result.verified, dtype=np.int8), "1")
    if result.mode_shares is not None:
        coords["share"] = ["bending", "torsion", "in_plane"]
        data["mode_shares"] = variable(("velocity", "mode", "share"), result.mode_shares, "1")
    settings = {k: v for k, v in result.settings.items() if "timings" not in k}     # run times are not results
    model = getattr(result, "model", None)
    attrs = attrs_of(kind="flutter", wing=None if model is None else model.wing.name, settings=settings)
    return xr.Dataset(data, coords, attrs=attrs)
