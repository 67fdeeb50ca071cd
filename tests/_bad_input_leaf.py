"""Bad-input rows of the leaf packages (``structures``: the beam; ``aerowarp``: the lattice), for
``test_bad_input.py``."""

from __future__ import annotations

import numpy as np

import aerowarp
import structures as st
from _bad_input_cases import Case


def _beam(**changes):
    args = dict(length=1.0, n_elements=4, EA=1e7, GA=1e7, GJ=50.0, EI_flap=100.0, EI_edge=1e4,
                mass_per_length=0.5, torsional_inertia=1e-3)
    args.update(changes)
    return st.Beam.uniform(**args)


def structural_cases() -> list[Case]:
    beam = _beam()
    return [
        Case("structural", "uniform beam of negative length", lambda: _beam(length=-1.0), error=(ValueError, "length")),
        Case("structural", "tip force of the wrong shape", lambda: st.solve_static(beam, tip_force=[0.0, 1.0]),
             error=(ValueError, "tip_force")),
        Case("structural", "modes of a small cantilever", lambda: st.modes(beam, None, n_modes=3),
             check=lambda m: np.all(np.diff(m.frequencies_hz) >= 0) and m.frequencies_hz[0] > 0),
    ]


def aero_cases() -> list[Case]:
    lat = aerowarp.Lattice.rectangular(semi_span=0.55, chord=0.1, n_chord=2, n_span=4, symmetry=True)
    return [
        Case("aero", "lattice with zero panels", lambda: aerowarp.Lattice.rectangular(0.55, 0.1, 0, 4),
             error=(ValueError, "n_chord")),
        Case("aero", "steady solve at a negative density", lambda: aerowarp.solve_steady(lat, 10.0, 5.0, -1.0),
             error=(ValueError, "density")),
        Case("aero", "steady solve of a flat plate", lambda: aerowarp.solve_steady(lat, 10.0, 5.0, 1.225),
             check=lambda sol: sol.CL > 0 and np.isfinite(sol.CD_induced)),
    ]
