"""Control surfaces: trailing-edge flaps on a wing, and their deflections in a flight condition.

A :class:`ControlSurface` is a part of the chord aft of a hinge line over a part of the span. The
lattice puts a chordwise panel edge on the hinge and spanwise edges at the surface's ends (its
nearest vertices move there). A deflection rotates the lattice vertices aft of the hinge about
the hinge line of the (deformed) wing, trailing edge down positive: exact geometry in the
nonlinear solves, its derivative in the linear ones. The vertices on a surface's end stations
turn by half the deflection, so that the one-panel ramp to the fixed wing on either side is
centred on the surface's edge.

Deflections are in degrees in the static and time-domain solves (the unit of ``alpha_deg``) and
in radians as inputs of the linear models (SI).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["ControlSurface", "control_deflections"]


@dataclass(frozen=True)
class ControlSurface:
    """A trailing-edge control surface (flap, aileron) of a wing.

    Parameters
    ----------
    name : str
        Its name: the key of its deflection in ``controls=`` and the name of its input in the
        linear models (a Python identifier, not ``gust_w``).
    span : (2,) tuple of float
        Its inboard and outboard ends, m along the beam's reference line from the root
        (``0 <= y0 < y1 <= semi_span``).
    hinge : float
        Hinge line, fraction of the chord from the leading edge, in (0, 1): the surface is the
        part of the chord aft of it.
    max_deflection_deg : float
        The largest deflection a solve accepts, deg (either sign); beyond it a ValueError.
    mass : float
        The surface's mass, kg (0: massless). Its mass belongs to the wing's mass data (the
        beam's sections); ``mass``, ``cg`` and ``inertia`` say how it moves with the deflection:
        a surface turning with an angular acceleration puts its inertia loads on the beam (the
        linear models' input ``<name>_acc``, the time march's second backward difference).
    cg : float
        Its centre of mass, m aft of the hinge line (negative: forward, a mass-balanced surface).
    inertia : float
        Its moment of inertia about the hinge line, kg m^2 (at least ``mass * cg**2``).
    """

    name: str
    span: tuple
    hinge: float
    max_deflection_deg: float = 30.0
    mass: float = 0.0
    cg: float = 0.0
    inertia: float = 0.0

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier() or self.name == "gust_w":
            raise ValueError(f"ControlSurface.name must be a Python identifier other than 'gust_w', "
                             f"got {self.name!r}")
        try:
            y0, y1 = (float(v) for v in self.span)
        except (TypeError, ValueError):
            raise ValueError(f"ControlSurface {self.name!r}: span must be (y0, y1) in m, got {self.span!r}") from None
        if not (np.isfinite(y0) and np.isfinite(y1) and 0.0 <= y0 < y1):
            raise ValueError(f"ControlSurface {self.name!r}: span must be (y0, y1) with 0 <= y0 < y1 (m along "
                             f"the span from the root), got {self.span!r}")
        hinge = float(self.hinge)
        if not 0.0 < hinge < 1.0:
            raise ValueError(f"ControlSurface {self.name!r}: hinge is a chord fraction in (0, 1) from the "
                             f"leading edge, got {self.hinge!r}")
        limit = float(self.max_deflection_deg)
        if not (np.isfinite(limit) and 0.0 < limit <= 90.0):
            raise ValueError(f"ControlSurface {self.name!r}: max_deflection_deg must be in (0, 90], "
                             f"got {self.max_deflection_deg!r}")
        mass, cg, inertia = (float(v) for v in (self.mass, self.cg, self.inertia))
        if not (np.isfinite(mass) and mass >= 0.0):
            raise ValueError(f"ControlSurface {self.name!r}: mass must be >= 0 kg, got {self.mass!r}")
        if not np.isfinite(cg):
            raise ValueError(f"ControlSurface {self.name!r}: cg must be finite (m aft of the hinge), got {self.cg!r}")
        if not (np.isfinite(inertia) and inertia >= mass * cg * cg * (1 - 1e-12)):
            raise ValueError(f"ControlSurface {self.name!r}: inertia about the hinge must be at least mass * cg^2 = "
                             f"{mass * cg * cg:.4g} kg m^2 (the parallel-axis term), got {self.inertia!r}")
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "cg", cg)
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "span", (y0, y1))
        object.__setattr__(self, "hinge", hinge)
        object.__setattr__(self, "max_deflection_deg", limit)


    @property
    def has_inertia(self) -> bool:
        """Whether its motion loads the beam (a mass or an inertia given)."""
        return self.mass > 0.0 or self.inertia > 0.0


def check_surfaces(surfaces, semi_span: float) -> tuple:
    """``surfaces`` as a tuple of ControlSurface, checked against the wing: inside its span
    (m), names unique, spans not overlapping."""
    surfaces = tuple(surfaces)
    for s in surfaces:
        if not isinstance(s, ControlSurface):
            raise TypeError(f"control_surfaces must hold stability.ControlSurface objects, got {type(s).__name__}")
        if s.span[1] > semi_span * (1 + 1e-12):
            raise ValueError(f"ControlSurface {s.name!r}: its span {s.span} m reaches beyond the wing's "
                             f"semi-span, {semi_span:g} m")
    names = [s.name for s in surfaces]
    if len(set(names)) != len(names):
        raise ValueError(f"control surface names must be unique, got {names}")
    ordered = sorted(surfaces, key=lambda s: s.span[0])
    for a, b in zip(ordered, ordered[1:]):
        if b.span[0] < a.span[1]:
            raise ValueError(f"control surfaces {a.name!r} {a.span} and {b.name!r} {b.span} overlap in span")
    return surfaces


def snap(stations: np.ndarray, targets, what: str) -> np.ndarray:
    """``stations`` (increasing, from 0 to 1) with the nearest interior one moved onto each of
    ``targets`` (fractions in [0, 1]); targets at 0 or 1 need no move. A ValueError when two
    targets would take the same station or a move would fold the order."""
    out = np.array(stations, dtype=float)
    taken = {}
    for t in sorted(set(float(t) for t in targets)):
        if np.min(np.abs(out - t)) <= 1e-12:
            taken.setdefault(int(np.argmin(np.abs(out - t))), t)
            continue
        k = int(np.argmin(np.abs(out[1:-1] - t))) + 1
        if k in taken:
            raise ValueError(f"the lattice is too coarse to put {what} at both {taken[k]:g} and {t:g} "
                             f"(fractions): use more panels")
        taken[k] = t
        out[k] = t
    if np.any(np.diff(out) <= 0):
        raise ValueError(f"the lattice is too coarse to place {what}: use more panels")
    return out


def control_deflections(surfaces, controls) -> dict:
    """``controls`` (a mapping of surface names to deflections, deg) checked against the wing's
    surfaces: names known, values finite and within each surface's ``max_deflection_deg``."""
    if controls is None:
        return {}
    if not isinstance(controls, Mapping):
        raise TypeError(f"controls must map surface names to deflections in deg, got {type(controls).__name__}")
    by_name = {s.name: s for s in surfaces}
    out = {}
    for name, value in controls.items():
        if name not in by_name:
            known = ", ".join(by_name) or "none"
            raise ValueError(f"controls: unknown control surface {name!r} (the wing's: {known})")
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"controls[{name!r}] must be a deflection in deg, got {value!r}")
        value = float(value)
        limit = by_name[name].max_deflection_deg
        if not (np.isfinite(value) and abs(value) <= limit):
            raise ValueError(f"controls[{name!r}] = {value!r} deg is beyond the surface's max_deflection_deg, "
                             f"{limit:g} deg")
        out[name] = value
    return out
