"""Wing files: a wing's stations, element properties, point masses, planform and lattice as tables.

:meth:`WingModel.from_table` reads a TOML or YAML wing file, a CSV table of stations, or a data
frame (a pandas DataFrame or a mapping of columns); :meth:`WingModel.to_file` writes TOML or YAML.
Every column names its unit, ``"chord [m]"``, ``"K33 [N m^2]"``, ``"twist [deg]"``: values are
converted to SI on reading, and a unit of the wrong kind (a length for a stiffness) is an error
naming the column. Range checks catch the usual slips of a value given in another unit than its
column says (an elastic axis in metres labelled a chord fraction, a stiffness in N mm^2 labelled
N m^2). ``docs/wings.md`` gives the layout, the columns, their conventions and examples.
"""

from __future__ import annotations

import csv
import math
import re
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

import structures as st

__all__ = ["FORMAT", "VERSION", "read_wing", "write_wing", "parse_unit"]

FORMAT = "aerowarp-wing"
"""The ``format`` key of a wing file."""
VERSION = 1
"""The layout's version, the ``version`` key of a wing file."""

# ----------------------------------------------------------------------------- units
# symbol: (factor to SI, dimension exponents of (mass, length, time))
_UNITS = {
    "m": (1.0, (0, 1, 0)), "mm": (1e-3, (0, 1, 0)), "cm": (1e-2, (0, 1, 0)), "km": (1e3, (0, 1, 0)),
    "in": (0.0254, (0, 1, 0)), "ft": (0.3048, (0, 1, 0)),
    "kg": (1.0, (1, 0, 0)), "g": (1e-3, (1, 0, 0)), "t": (1e3, (1, 0, 0)), "lb": (0.45359237, (1, 0, 0)),
    "s": (1.0, (0, 0, 1)), "ms": (1e-3, (0, 0, 1)),
    "N": (1.0, (1, 1, -2)), "kN": (1e3, (1, 1, -2)), "mN": (1e-3, (1, 1, -2)),
    "lbf": (4.4482216152605, (1, 1, -2)),
}
_DIMENSIONLESS = {"-", "1", ""}
_TOKEN = re.compile(r"^([A-Za-z]+)(?:\^|\*\*)?(-?\d+)?$")


def parse_unit(text: str, column: str = "unit") -> tuple[float, tuple[int, int, int]]:
    """The factor to SI and the (mass, length, time) exponents of a unit such as ``"N m^2"``.

    Symbols: m, mm, cm, km, in, ft; kg, g, t, lb; s, ms; N, kN, mN, lbf. Products by spaces,
    ``*`` or ``.``, powers by ``^``, ``**`` or a trailing integer (``m2``), one ``/`` before the
    denominator (``kg/m``, ``kg mm^3 / s^2``); ``-`` or ``1`` for a pure number.

    Parameters
    ----------
    text : str
        The unit.
    column : str
        The column it labels, for the error message.
    """
    text = text.strip()
    if text in _DIMENSIONLESS:
        return 1.0, (0, 0, 0)
    numerator, _, denominator = text.partition("/")
    if "/" in denominator:
        raise ValueError(f"column {column!r}: unit {text!r} has more than one '/'")
    factor, dims = 1.0, np.zeros(3, dtype=int)
    for sign, part in ((1, numerator), (-1, denominator)):
        for token in re.split(r"[\s*.·]+", part.strip()):
            if not token or token == "1":
                continue
            match = _TOKEN.match(token)
            if not match or match.group(1) not in _UNITS:
                raise ValueError(f"column {column!r}: unknown unit {token!r} in {text!r} "
                                 f"(known: {', '.join(_UNITS)})")
            power = sign * int(match.group(2) or 1)
            f, d = _UNITS[match.group(1)]
            factor *= f ** power
            dims += power * np.array(d)
    return factor, tuple(int(x) for x in dims)


_LENGTH, _MASS, _FORCE = (0, 1, 0), (1, 0, 0), (1, 1, -2)
_NUMBER = (0, 0, 0)


def _dims_text(dims) -> str:
    names = [(name, p) for name, p in zip(("kg", "m", "s"), dims) if p]
    return " ".join(n if p == 1 else f"{n}^{p}" for n, p in names) or "a pure number"


def _split_column(name: str) -> tuple[str, str | None]:
    """``"chord [m]"`` -> ``("chord", "m")``; no brackets -> ``(name, None)``."""
    match = re.match(r"^\s*([^\[\]]+?)\s*(?:\[([^\[\]]*)\])?\s*$", str(name))
    if not match:
        raise ValueError(f"column {name!r}: write a column as 'quantity [unit]', e.g. 'chord [m]'")
    return match.group(1), match.group(2)


class _Table:
    """One table of a wing file: its columns by quantity, values converted to SI on request."""

    def __init__(self, title: str, columns: Mapping, rows: int | None = None):
        self.title = title
        self.columns = {}
        for name, values in columns.items():
            quantity, unit = _split_column(name)
            if quantity in self.columns:
                raise ValueError(f"{title}: two columns for {quantity!r}")
            self.columns[quantity] = (str(name), unit, values)
        lengths = {len(np.atleast_1d(v)) for _, _, v in self.columns.values() if not np.isscalar(v)}
        if len(lengths) > 1 or (rows is not None and lengths and lengths != {rows}):
            want = f" ({rows} expected)" if rows is not None else ""
            raise ValueError(f"{title}: columns of different lengths {sorted(lengths)}{want}")
        self.n_rows = lengths.pop() if lengths else (rows if rows is not None else (1 if self.columns else 0))

    def __contains__(self, quantity: str) -> bool:
        return quantity in self.columns

    def name(self, quantity: str) -> str:
        return self.columns[quantity][0]

    def raw(self, quantity: str) -> np.ndarray:
        """The column's numbers as given (a single value stands for every row)."""
        column, _, values = self.columns[quantity]
        try:
            arr = np.array(values, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{self.title}: column {column!r} holds values that are not numbers") from None
        if arr.ndim == 0 and self.n_rows:
            arr = np.full(self.n_rows, float(arr))
        if arr.ndim != 1:
            raise ValueError(f"{self.title}: column {column!r} must be one number or a list of numbers")
        return arr

    def unit(self, quantity: str) -> str | None:
        return self.columns[quantity][1]

    def get(self, quantity: str, dims, default=None, rows: int | None = None) -> np.ndarray | None:
        """The column in SI (None or ``default`` when absent), its unit checked against ``dims``."""
        if quantity not in self.columns:
            return default
        column, unit, _ = self.columns[quantity]
        if unit is None:
            if dims != _NUMBER:
                raise ValueError(f"{self.title}: column {column!r} needs its unit, e.g. "
                                 f"'{quantity} [{_dims_text(dims)}]'")
            factor = 1.0
        else:
            factor, got = parse_unit(unit, column)
            if got != tuple(dims):
                raise ValueError(f"{self.title}: column {column!r} is in {_dims_text(got)}, but {quantity} "
                                 f"is in {_dims_text(dims)}")
        values = self.raw(quantity)
        n = rows if rows is not None else values.size
        if not np.all(np.isfinite(values[:n])):
            raise ValueError(f"{self.title}: column {column!r} has empty or non-finite values")
        return values * factor

    def unknown(self, known) -> list[str]:
        return [self.columns[q][0] for q in self.columns if q not in known]


# ----------------------------------------------------------------------------- the layout
_STATION_KEYS = ("x", "y", "z", "chord", "elastic_axis", "twist")
_PLANFORM_KEYS = ("span_fraction", "chord", "elastic_axis", "twist")
_ELEMENT_MASS_KEYS = ("mass_per_length", "cg_x", "cg_z", "I_torsion", "I_flap", "I_edge")
_MID_KEYS = ("mid_x", "mid_y", "mid_z")
_POINT_KEYS = ("station", "node", "mass", "mass_x", "mass_y", "mass_z", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
_LATTICE_KEYS = ("n_chord", "n_span", "chordwise_spacing", "spanwise_spacing", "wake_length_chords")
_STIFFNESS_6 = [f"K{i}{j}" for i in range(1, 7) for j in range(i, 7)]
_MASS_6 = [f"M{i}{j}" for i in range(1, 7) for j in range(i, 7)]
_STIFFNESS_4 = [f"K{i}{j}" for i in range(1, 5) for j in range(i, 5)]
_FOURS = [0, 3, 4, 5]  # the 4x4 slots' places in the 6x6


def _stiffness_dims(i: int, j: int, slots: list[int]) -> tuple:
    """N times m per curvature slot (twist and bending strains are per metre)."""
    bending = sum(slots[k] >= 3 for k in (i, j))
    return (1, 1 + bending, -2)


def _mass_dims(i: int, j: int) -> tuple:
    """kg/m times m per rotational slot."""
    rotational = sum(k >= 3 for k in (i, j))
    return (1, -1 + rotational, 0)


def _load_document(source) -> tuple[dict, str]:
    """The wing file as a nested dict of tables, and where it came from (for messages)."""
    if isinstance(source, (str, Path)):
        path = Path(source)
        if not path.is_file():
            raise FileNotFoundError(f"wing file {path} does not exist")
        suffix = path.suffix.lower()
        if suffix == ".toml":
            import tomllib
            with open(path, "rb") as fh:
                try:
                    return tomllib.load(fh), str(path)
                except tomllib.TOMLDecodeError as err:
                    raise ValueError(f"wing file {path}: not valid TOML ({err})") from None
        if suffix in (".yaml", ".yml"):
            yaml = _yaml()
            with open(path) as fh:
                doc = yaml.load(fh, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
            if not isinstance(doc, dict):
                raise ValueError(f"wing file {path}: expected a mapping of tables at the top level")
            return doc, str(path)
        if suffix == ".csv":
            with open(path, newline="") as fh:
                rows = list(csv.reader(fh))
            rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
            if len(rows) < 3:
                raise ValueError(f"wing file {path}: a header and at least two stations are needed")
            header, body = rows[0], rows[1:]
            columns = {h: [r[k].strip() if k < len(r) else "" for r in body] for k, h in enumerate(header)}
            return _single_table(columns, str(path)), str(path)
        raise ValueError(f"wing file {path}: unknown format {suffix!r} (use .toml, .yaml or .csv)")
    if hasattr(source, "columns") and hasattr(source, "__getitem__"):   # a pandas DataFrame
        return _single_table({str(c): list(source[c]) for c in source.columns}, "data frame"), "data frame"
    if isinstance(source, Mapping):
        if "stations" in source:
            return dict(source), "mapping"
        return _single_table(dict(source), "mapping"), "mapping"
    raise TypeError(f"from_table takes a path (.toml, .yaml, .csv), a data frame or a mapping, "
                    f"got {type(source).__name__}")


def _yaml():
    try:
        import yaml
    except ImportError:
        raise ImportError("YAML wing files need PyYAML: pip install 'aerowarp[yaml]'") from None
    return yaml


def _blank(value) -> bool:
    return value is None or (isinstance(value, str) and not value.strip()) or (
        isinstance(value, float) and math.isnan(value))


def _single_table(columns: dict, where: str) -> dict:
    """One table of stations (a CSV or a data frame) split into the file's tables: element
    columns on the rows of each element's inboard station (the last row blank), point-mass
    columns on the rows of the stations that carry one."""
    stations, elements, points = {}, {}, {}
    for name, values in columns.items():
        quantity, _ = _split_column(name)
        if quantity in _STATION_KEYS:
            stations[name] = values
        elif quantity in _POINT_KEYS and quantity not in ("station", "node"):
            points[name] = values
        else:
            elements[name] = values
    n = len(next(iter(columns.values())))
    for name, values in elements.items():
        if not _blank(values[-1]):
            raise ValueError(f"{where}: column {name!r} is an element property: the last station's row "
                             f"must be blank (an element lies between a row and the next)")
    doc = {"stations": stations, "elements": {k: list(v)[:-1] for k, v in elements.items()}}
    if points:
        mass_col = next((k for k in points if _split_column(k)[0] == "mass"), None)
        if mass_col is None:
            raise ValueError(f"{where}: point-mass columns {list(points)} need a 'mass [kg]' column")
        rows = [k for k in range(n) if not _blank(points[mass_col][k])]
        doc["point_masses"] = {"station": rows, **{k: [0.0 if _blank(v[r]) else v[r] for r in rows]
                                                   for k, v in points.items()}}
    return doc


def _check_keys(table, known, title: str) -> None:
    """Refuse keys (columns, by their quantity) that the layout does not know."""
    if isinstance(table, _Table):
        extra = table.unknown(known)
    else:
        extra = [k for k in table if _split_column(k)[0] not in known]
    if extra:
        raise ValueError(f"{title}: unknown keys {extra} (see docs/wings.md for the columns)")


# ----------------------------------------------------------------------------- reading
def read_wing(source, **overrides):
    """A :class:`~stability.WingModel` from a wing file or a table (see :meth:`WingModel.from_table`)."""
    from .wing import WingModel, _stations

    doc, where = _load_document(source)
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: expected a mapping of tables")
    if doc.get("format", FORMAT) != FORMAT:
        raise ValueError(f"{where}: format is {doc.get('format')!r}, expected {FORMAT!r}")
    if doc.get("version", VERSION) > VERSION:
        raise ValueError(f"{where}: version {doc['version']} is newer than this library's {VERSION}")
    _check_keys(doc, ("format", "version", "name", "symmetry", "lattice", "beam", "stations", "elements",
                      "point_masses", "planform", "control_surfaces"), where)
    lattice = dict(doc.get("lattice", {}))
    _check_keys(lattice, _LATTICE_KEYS, f"{where} [lattice]")
    beam_opts = dict(doc.get("beam", {}))
    _check_keys(beam_opts, ("element_order", "refinement", "shear"), f"{where} [beam]")
    for key in list(overrides):
        if key in _LATTICE_KEYS:
            lattice[key] = overrides.pop(key)
        elif key in ("element_order", "refinement", "shear"):
            beam_opts[key] = overrides.pop(key)
    fields = {"name": overrides.pop("name", doc.get("name", Path(where).stem)),
              "symmetry": overrides.pop("symmetry", doc.get("symmetry", True))}
    frame = overrides.pop("frame", None)
    products = overrides.pop("products", None)
    if overrides:
        raise TypeError(f"from_table got unexpected keyword arguments {sorted(overrides)}")

    if "element_order" not in beam_opts:
        raise ValueError(f"{where}: say the element order the data were made for, [beam] element_order = 1 "
                         f"(two-node) or 2 (three-node), or element_order= to from_table")
    order = beam_opts["element_order"]
    if isinstance(order, bool) or order not in (1, 2):
        raise ValueError(f"{where}: element_order must be 1 or 2, got {order!r}")
    refinement = _count(beam_opts.get("refinement", 1), "refinement", where)
    shear = beam_opts.get("shear")

    stations = _Table(f"{where} [stations]", doc.get("stations", {}))
    _check_keys(stations, _STATION_KEYS, stations.title)
    n_kp = stations.n_rows or 0
    if n_kp < 2:
        raise ValueError(f"{stations.title}: at least two stations are needed")
    keypoints = np.column_stack([stations.get(c, _LENGTH, default=np.zeros(n_kp)) for c in ("x", "y", "z")])
    if "y" not in stations:
        raise ValueError(f"{stations.title}: the stations need a 'y [m]' column (the span)")
    seg = np.linalg.norm(np.diff(keypoints, axis=0), axis=1)
    if np.any(seg <= 0):
        raise ValueError(f"{stations.title}: stations {np.flatnonzero(seg <= 0).tolist()} and the next coincide")
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    semi_span = arc[-1]

    n_el = n_kp - 1
    elements = _Table(f"{where} [elements] ({n_kp} stations, {n_el} elements)", doc.get("elements", {}), n_el)
    planform = _planform(doc, stations, arc / semi_span, where)
    _check_span(planform, where, semi_span)
    chord_kp = np.interp(arc / semi_span, *planform["chord"])

    sections = _sections(elements, n_el, shear, np.minimum(chord_kp[:-1], chord_kp[1:]))
    p = order
    per = refinement * p
    nodes = [keypoints[:1]]
    mid = [elements.get(c, _LENGTH) for c in _MID_KEYS]
    if any(m is not None for m in mid):
        if any(m is None for m in mid) or p != 2 or refinement != 1:
            raise ValueError(f"{elements.title}: mid_x, mid_y, mid_z give the middle nodes of three-node "
                             f"elements (element_order = 2, refinement = 1), all three together")
    for e in range(n_el):
        t = np.linspace(0.0, 1.0, per + 1)[1:, None]
        new = keypoints[e] + t * (keypoints[e + 1] - keypoints[e])
        if mid[0] is not None:
            new[0] = [mid[0][e], mid[1][e], mid[2][e]]
        nodes.append(new)
    nodes = np.vstack(nodes)
    lumped = _point_masses(doc, where, n_kp, nodes.shape[0], per, semi_span, frame, products)
    stiffness = np.repeat(np.array([s.stiffness for s in sections]), refinement, axis=0)
    mass = np.repeat(np.array([s.mass for s in sections]), refinement, axis=0)
    beam = st.Beam.from_nodes(nodes, stiffness, mass, lumped_masses=lumped, element_order=p)
    if not np.any(mass) and not lumped:
        raise ValueError(f"{where}: the wing has no mass: give element masses or [point_masses]")

    surfaces = _control_surfaces(doc, where)
    n_span = lattice.get("n_span", 30)
    # the lattice's stations (moved onto the surfaces' ends) sample the planform
    lattice_stations = _stations(n_span, lattice.get("spanwise_spacing", "uniform"), surfaces,
                                 float(beam.element_lengths.sum()))
    values = {key: np.interp(lattice_stations, fractions, table) for key, (fractions, table) in planform.items()}
    _check_twist(values, where)
    scalars = {k: (float(v[0]) if np.all(v == v[0]) else v) for k, v in values.items()}
    return WingModel(beam, chord=scalars["chord"], elastic_axis=scalars["elastic_axis"],
                     twist_deg=scalars["twist"], n_span=n_span, control_surfaces=surfaces,
                     **{k: lattice[k] for k in lattice if k != "n_span"}, **fields)


def _control_surfaces(doc: dict, where: str) -> tuple:
    """The ``[control_surfaces]`` table: ``name``, ``y0``, ``y1`` (lengths along the span),
    ``hinge`` (a chord fraction, unit ``chord``), optional ``max_deflection`` (deg) and the
    surface's inertia: ``mass`` (kg), ``cg`` (a length aft of the hinge) and ``inertia``
    (kg m^2 about the hinge)."""
    if "control_surfaces" not in doc:
        return ()
    from .controls import ControlSurface

    raw = dict(doc["control_surfaces"])
    names = raw.pop("name", None)
    table = _Table(f"{where} [control_surfaces]", raw)
    _check_keys(table, ("y0", "y1", "hinge", "max_deflection", "mass", "cg", "inertia"), table.title)
    if names is None or isinstance(names, str) or len(names) != table.n_rows:
        raise ValueError(f"{table.title}: needs a 'name' list, one per surface")
    y0, y1 = table.get("y0", _LENGTH), table.get("y1", _LENGTH)
    if "hinge" not in table or (table.unit("hinge") or "").strip() != "chord":
        raise ValueError(f"{table.title}: needs a 'hinge [chord]' column (a chord fraction from the leading edge)")
    hinge = table.raw("hinge")
    limit = None
    if "max_deflection" in table:
        if (table.unit("max_deflection") or "").strip() != "deg":
            raise ValueError(f"{table.title}: column {table.name('max_deflection')!r} is in 'deg'")
        limit = table.raw("max_deflection")
    inertias = {key: table.get(quantity, dims) for key, quantity, dims in
                (("mass", "mass", _MASS), ("cg", "cg", _LENGTH), ("inertia", "inertia", (1, 2, 0)))
                if quantity in table}
    out = []
    for k, name in enumerate(names):
        extra = {} if limit is None else {"max_deflection_deg": float(limit[k])}
        extra.update({key: float(values[k]) for key, values in inertias.items()})
        try:
            out.append(ControlSurface(str(name), (float(y0[k]), float(y1[k])), float(hinge[k]), **extra))
        except ValueError as err:
            raise ValueError(f"{table.title}: {err}") from None
    return tuple(out)


def _count(value, name: str, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{where}: {name} must be a positive integer, got {value!r}")
    return value


def _planform(doc: dict, stations: _Table, station_fractions: np.ndarray, where: str) -> dict:
    """chord (m), elastic_axis (chord fraction) and twist (deg), each as (span fractions, values)."""
    table = stations
    fractions = station_fractions
    if "planform" in doc:
        table = _Table(f"{where} [planform]", doc["planform"])
        _check_keys(table, _PLANFORM_KEYS, table.title)
        if "span_fraction" not in table:
            raise ValueError(f"{table.title}: needs a 'span_fraction [-]' column (0 root, 1 tip)")
        fractions = table.get("span_fraction", _NUMBER)
        if fractions[0] != 0.0 or fractions[-1] != 1.0 or np.any(np.diff(fractions) <= 0):
            raise ValueError(f"{table.title}: column {table.name('span_fraction')!r} must rise from 0 to 1")
        for key in ("chord", "elastic_axis", "twist"):
            if key in stations:
                raise ValueError(f"{where}: {key} is given both in [stations] and in [planform]")
    out = {}
    if "chord" not in table:
        raise ValueError(f"{table.title}: needs a 'chord [m]' column")
    chord = table.get("chord", _LENGTH)
    if np.any(chord <= 0):
        raise ValueError(f"{table.title}: column {table.name('chord')!r} must be positive")
    out["chord"] = (fractions, chord)
    if "elastic_axis" not in table:
        raise ValueError(f"{table.title}: needs an elastic-axis column, 'elastic_axis [chord]' (a fraction "
                         f"of the chord from the leading edge) or 'elastic_axis [m]' (from the leading edge)")
    column, unit = table.name("elastic_axis"), table.unit("elastic_axis")
    if unit is not None and unit.strip() == "chord":
        axis = table.raw("elastic_axis")
        if not np.all((axis >= 0) & (axis <= 1)):
            raise ValueError(f"{table.title}: column {column!r} is a fraction of the chord from the leading edge, "
                             f"in [0, 1]; it has {axis.min():g} to {axis.max():g} (a percentage? metres? "
                             f"write the column as 'elastic_axis [m]' for a distance)")
        if np.any((axis < 0.1) | (axis > 0.9)):
            warnings.warn(f"{table.title}: column {column!r} puts the elastic axis at {axis.min():.3g} to "
                          f"{axis.max():.3g} of the chord: if these are distances from the leading edge, "
                          f"write the column as 'elastic_axis [m]'", UserWarning, stacklevel=4)
    else:
        metres = table.get("elastic_axis", _LENGTH)
        if np.any(metres < 0) or np.any(metres > chord):
            bad = int(np.flatnonzero((metres < 0) | (metres > chord))[0])
            raise ValueError(f"{table.title}: column {column!r} is the distance from the leading edge, within "
                             f"the chord; row {bad} has {metres[bad]:g} m on a {chord[bad]:g} m chord (a chord "
                             f"fraction or a percentage? write 'elastic_axis [chord]' for a fraction)")
        axis = metres / chord
    out["elastic_axis"] = (fractions, axis)
    if "twist" in table:
        unit = (table.unit("twist") or "").strip()
        if unit not in ("deg", "rad"):
            raise ValueError(f"{table.title}: column {table.name('twist')!r} is in 'deg' or 'rad'")
        twist = table.raw("twist")
        out["twist"] = (fractions, np.degrees(twist) if unit == "rad" else twist)
    else:
        out["twist"] = (fractions, np.zeros(fractions.size))
    return out


def _check_span(planform: dict, where: str, semi_span: float) -> None:
    chord = planform["chord"][1]
    if semi_span > 1000 * chord.max() or semi_span < 0.01 * chord.min():
        raise ValueError(f"{where}: the stations span {semi_span:g} m and the chord is {chord.min():g} to "
                         f"{chord.max():g} m: are the 'y' and 'chord' columns in the units they say?")


def _check_twist(values: dict, where: str) -> None:
    if np.any(np.abs(values["twist"]) > 45):
        raise ValueError(f"{where}: a built-in twist above 45 deg: is the twist column in the unit it says?")


def _sections(elements: _Table, n_el: int, shear, chords: np.ndarray) -> list:
    """One :class:`structures.Section` per element, with the range checks of units."""
    has6 = any(k in elements for k in ("K55", "K56", "K66"))
    names = _STIFFNESS_6 if has6 else _STIFFNESS_4
    slots = list(range(6)) if has6 else _FOURS
    known = set(names) | set(_MASS_6) | set(_ELEMENT_MASS_KEYS) | set(_MID_KEYS) | (set() if has6 else {"GA2", "GA3"})
    _check_keys(elements, known, elements.title)
    size = 6 if has6 else 4
    k = np.zeros((n_el, size, size))
    for name in names:
        i, j = int(name[1]) - 1, int(name[2]) - 1
        values = elements.get(name, _stiffness_dims(i, j, slots))
        if values is None:
            if i == j:
                raise ValueError(f"{elements.title}: needs the stiffness column {name!r} "
                                 f"({'6x6' if has6 else '4x4'} layout, see docs/wings.md)")
            continue
        k[:, i, j] = k[:, j, i] = values
    _check_gyration(k, slots, chords, elements)
    masses = _element_masses(elements, n_el, chords)
    ga = [elements.get(c, _FORCE) for c in ("GA2", "GA3")]
    out = []
    for e in range(n_el):
        try:
            if has6:
                out.append(st.Section.from_6x6(k[e], masses[e]))
            else:
                pair = None if shear is None else shear
                if ga[0] is not None or ga[1] is not None:
                    base = k[e, 0, 0] if shear is None else shear
                    pair = (base if ga[0] is None else ga[0][e], base if ga[1] is None else ga[1][e])
                out.append(st.Section.from_4x4(k[e], masses[e], shear=pair))
        except (ValueError, TypeError) as err:
            raise ValueError(f"{elements.title}: element {e}: {err}") from None
    return out


def _check_gyration(k: np.ndarray, slots: list, chords: np.ndarray, elements: _Table) -> None:
    """A stiffness radius of gyration ``sqrt(K_bb / EA)`` above the chord is no real section."""
    for i, slot in enumerate(slots):
        if slot < 3:
            continue
        radius = np.sqrt(k[:, i, i] / k[:, 0, 0])
        bad = np.flatnonzero(radius > chords)
        if bad.size:
            e = int(bad[0])
            name = elements.name(f"K{i + 1}{i + 1}")
            raise ValueError(
                f"{elements.title}: column {name!r}: element {e} has sqrt({name.split()[0]} / K11) = "
                f"{radius[e]:.3g} m, more than its chord ({chords[e]:.3g} m), which no section has: is the "
                f"column in the unit it says (N mm^2 given for N m^2?), or K11 too small?")


def _element_masses(elements: _Table, n_el: int, chords: np.ndarray) -> np.ndarray:
    """(n_el, 6, 6) sectional masses from the M columns (B frame) or the engineering columns."""
    out = np.zeros((n_el, 6, 6))
    m6 = [c for c in _MASS_6 if c in elements]
    eng = [c for c in _ELEMENT_MASS_KEYS if c in elements]
    if m6 and eng:
        raise ValueError(f"{elements.title}: give the element masses as M columns or as mass_per_length, "
                         f"cg_x, ... columns, not both")
    for name in m6:
        i, j = int(name[1]) - 1, int(name[2]) - 1
        out[:, i, j] = out[:, j, i] = elements.get(name, _mass_dims(i, j))
    if eng:
        if "mass_per_length" not in elements:
            raise ValueError(f"{elements.title}: the columns {eng} need a 'mass_per_length [kg/m]' column")
        m = elements.get("mass_per_length", (1, -1, 0))
        cg_x = elements.get("cg_x", _LENGTH, default=np.zeros(n_el))
        cg_z = elements.get("cg_z", _LENGTH, default=np.zeros(n_el))
        for name, offset in (("cg_x", cg_x), ("cg_z", cg_z)):
            bad = np.flatnonzero(np.abs(offset) > chords)
            if bad.size:
                raise ValueError(f"{elements.title}: column {elements.name(name)!r}: element {int(bad[0])}'s "
                                 f"centre of mass lies farther than its chord from the reference line: is the "
                                 f"column in the unit it says?")
        c2, c3 = -cg_x, cg_z          # data frame (x aft, z up) to B (e2 forward, e3 up)
        inertia = [elements.get(name, (1, 1, 0), default=default) for name, default in
                   (("I_torsion", m * (c2**2 + c3**2)), ("I_flap", m * c3**2), ("I_edge", m * c2**2))]
        for e in range(n_el):
            out[e] = st.section_mass(m[e], (c2[e], c3[e]), (inertia[0][e], inertia[1][e], inertia[2][e]))
            out[e, 4, 5] = out[e, 5, 4] = -m[e] * c2[e] * c3[e]     # the offset's product of inertia
    return out


def _point_masses(doc: dict, where: str, n_kp: int, n_nodes: int, per: int, semi_span: float,
                  frame: str | None, products: str | None) -> list:
    if "point_masses" not in doc:
        return []
    raw = dict(doc["point_masses"])
    frame = frame or raw.pop("frame", "nastran")
    products = products or raw.pop("products", "tensor")
    raw.pop("frame", None)
    raw.pop("products", None)
    table = _Table(f"{where} [point_masses]", raw)
    _check_keys(table, _POINT_KEYS, table.title)
    n = table.n_rows or 0
    if ("station" in table) == ("node" in table):
        raise ValueError(f"{table.title}: give each point mass's 'station' (index of the stations, from 0) "
                         f"or its beam 'node' (index after refinement), one of the two")
    key = "station" if "station" in table else "node"
    index = table.raw(key)
    limit = n_kp if key == "station" else n_nodes
    if np.any(index != np.round(index)) or np.any(index < 0) or np.any(index >= limit):
        raise ValueError(f"{table.title}: column {table.name(key)!r} must hold indices 0..{limit - 1}")
    nodes = index.astype(int) * (per if key == "station" else 1)
    if "mass" not in table:
        raise ValueError(f"{table.title}: needs a 'mass [kg]' column")
    mass = table.get("mass", _MASS)
    offsets = np.column_stack([table.get(c, _LENGTH, default=np.zeros(n)) for c in ("mass_x", "mass_y", "mass_z")])
    far = np.flatnonzero(np.linalg.norm(offsets, axis=1) > semi_span)
    if far.size:
        raise ValueError(f"{table.title}: point mass {int(far[0])} lies farther from its node than the semi-span "
                         f"({semi_span:g} m): are its offset columns in the units they say?")
    inertia_names = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
    inertia = np.column_stack([table.get(c, (1, 2, 0), default=np.zeros(n)) for c in inertia_names])
    out = []
    for r in range(n):
        try:
            out.append(st.lumped_mass_from_frame(int(nodes[r]), float(mass[r]), offsets[r], inertia[r],
                                                 frame=frame, products=products))
        except (ValueError, TypeError) as err:
            raise ValueError(f"{table.title}: point mass {r}: {err}") from None
    return out


# ----------------------------------------------------------------------------- writing
def _column_values(values):
    """A column's values, one number when they are all the same."""
    values = np.asarray(values, dtype=float)
    return float(values[0]) if np.all(values == values[0]) else values.tolist()


def _upper(matrix_stack: np.ndarray, names: list, units) -> dict:
    out = {}
    for name in names:
        i, j = int(name[1]) - 1, int(name[2]) - 1
        values = matrix_stack[:, i, j]
        if i == j or np.any(values != 0):
            out[f"{name} [{units(i, j)}]"] = _column_values(values)
    return out


def _stiffness_unit(i: int, j: int) -> str:
    bending = sum(k >= 3 for k in (i, j))
    return ("N", "N m", "N m^2")[bending]


def _mass_unit(i: int, j: int) -> str:
    rotational = sum(k >= 3 for k in (i, j))
    return ("kg/m", "kg", "kg m")[rotational]


def wing_document(wing) -> dict:
    """The wing file's tables of ``wing`` (exactly its beam, planform and lattice)."""
    beam = wing.beam
    p = beam.element_nodes - 1
    chain = np.array([np.arange(e * p, e * p + p + 1) for e in range(beam.n_elements)])
    if not np.array_equal(beam.elements, chain) or beam.clamped_node != 0:
        raise ValueError("a wing file holds a chain of elements clamped at node 0 (Beam.from_nodes' beams)")
    if not np.array_equal(beam.section_e2, np.broadcast_to([-1.0, 0.0, 0.0], beam.section_e2.shape)):
        raise ValueError("a wing file holds beams whose section e2 is -x of G at every node (sweep-free wings)")
    ends = beam.nodes[::p]
    doc = {"format": FORMAT, "version": VERSION, "name": wing.name, "symmetry": bool(wing.symmetry),
           "lattice": {"n_chord": int(wing.n_chord), "n_span": int(wing.n_span),
                       "chordwise_spacing": wing.chordwise_spacing, "spanwise_spacing": wing.spanwise_spacing,
                       "wake_length_chords": float(wing.wake_length_chords)},
           "beam": {"element_order": int(p), "refinement": 1},
           "stations": {"x [m]": ends[:, 0].tolist(), "y [m]": ends[:, 1].tolist(), "z [m]": ends[:, 2].tolist()},
           "elements": {**_upper(beam.stiffness, _STIFFNESS_6, _stiffness_unit),
                        **{k: v for k, v in _upper(beam.mass, _MASS_6, _mass_unit).items()
                           if np.any(np.asarray(v) != 0)}},
           "planform": {"span_fraction [-]": wing.span_fractions().tolist(),
                        **{name: _column_values(values) for name, values in
                           (("chord [m]", wing.chord), ("elastic_axis [chord]", wing.elastic_axis_at_stations()),
                            ("twist [deg]", wing.twist_deg))}}}
    if wing.control_surfaces:
        cs = wing.control_surfaces
        doc["control_surfaces"] = {"name": [c.name for c in cs], "y0 [m]": [c.span[0] for c in cs],
                                   "y1 [m]": [c.span[1] for c in cs], "hinge [chord]": [c.hinge for c in cs],
                                   "max_deflection [deg]": [c.max_deflection_deg for c in cs]}
        if any(c.has_inertia for c in cs):
            doc["control_surfaces"].update({"mass [kg]": [c.mass for c in cs], "cg [m]": [c.cg for c in cs],
                                            "inertia [kg m^2]": [c.inertia for c in cs]})
    if p == 2:
        mids = beam.nodes[1::2]
        doc["elements"].update({f"{c} [m]": mids[:, k].tolist() for k, c in enumerate(_MID_KEYS)})
    if beam.lumped_masses:
        lm = beam.lumped_masses
        inertia = np.array([[m.inertia[0, 0], m.inertia[1, 1], m.inertia[2, 2], m.inertia[0, 1], m.inertia[0, 2],
                             m.inertia[1, 2]] for m in lm])
        doc["point_masses"] = {
            "frame": "B", "products": "tensor", "node": [int(m.node) for m in lm],
            "mass [kg]": [float(m.mass) for m in lm],
            **{f"{c} [m]": [float(m.offset[k]) for m in lm] for k, c in enumerate(("mass_x", "mass_y", "mass_z"))},
            **{f"{c} [kg m^2]": inertia[:, k].tolist() for k, c in
               enumerate(("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"))}}
    return doc


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (int, float)):
        return repr(value)        # repr is the shortest text that reads back to the same float
    items = [_toml_value(v) for v in value]
    if len(items) <= 6:
        return "[" + ", ".join(items) + "]"
    rows = [", ".join(items[k:k + 6]) for k in range(0, len(items), 6)]
    return "[\n    " + ",\n    ".join(rows) + ",\n]"


def _toml(doc: dict) -> str:
    """``doc`` (scalars, then tables of scalars and lists of numbers) as TOML, one column a key
    and six numbers a line (a general TOML writer would put one number a line)."""
    def key(k):
        return k if re.match(r"^[A-Za-z0-9_-]+$", k) else _toml_value(k)

    lines = [f"{key(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for title, table in doc.items():
        if isinstance(table, dict):
            lines += ["", f"[{title}]"] + [f"{key(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def write_wing(wing, path) -> Path:
    """Write ``wing`` as a TOML (``.toml``) or YAML (``.yaml``, ``.yml``) wing file; returns the path."""
    path = Path(path)
    doc = wing_document(wing)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        text = _toml(doc)
    elif suffix in (".yaml", ".yml"):
        text = _yaml().safe_dump(doc, sort_keys=False)
    else:
        raise ValueError(f"to_file writes .toml or .yaml wing files, got {path.name!r}")
    path.write_text(f"# aerowarp wing file: {wing.name} (layout in docs/wings.md)\n" + text)
    return path
