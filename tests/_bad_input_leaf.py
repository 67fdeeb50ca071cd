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


def _cantilever_tip(beam, force=1e-3):
    """Tip deflection of a one-element cantilever against Timoshenko's PL^3/3EI + PL/GA (the
    quadratic element with two-point stiffness quadrature is exact for a tip load, linear range)."""
    exact = force / (3 * 100.0) + force / 1e7
    return lambda state: abs(state.tip_displacement[2] - exact) <= 1e-6 * exact


def structural_cases() -> list[Case]:
    beam = _beam()
    line = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 1.0, 0.0]])
    stiffness = st.section_stiffness(1e7, 1e7, 1e7, 50.0, 100.0, 1e4)
    return [
        Case("structural", "uniform beam of negative length", lambda: _beam(length=-1.0), error=(ValueError, "length")),
        Case("structural", "a fractional number of elements", lambda: _beam(n_elements=2.5),
             error=(ValueError, "n_elements")),
        Case("structural", "a stiffness given as a string", lambda: _beam(EA="1e7"), error=(TypeError, "EA")),
        Case("structural", "a NaN bending stiffness", lambda: _beam(EI_flap=np.nan), error=(ValueError, "EI_flap")),
        Case("structural", "a centre of mass offset beyond the torsional inertia",
             lambda: _beam(cg=(1.5, 0.0)), error=(ValueError, r"torsional_inertia.*mass_per_length.*cg")),
        Case("structural", "a hand-built mass matrix with too little torsional inertia",
             lambda: st.Beam.from_nodes(line, stiffness, st.section_mass(0.5, (1.5, 0.0), (1e-3, 1.0, 2.0))),
             error=(ValueError, r"mass of element 0 is not positive semi-definite: the inertia about e1 \(torsional\)")),
        Case("structural", "coincident nodes", lambda: st.Beam.from_nodes(line[[0, 1, 1]], stiffness, np.zeros((6, 6))),
             error=(ValueError, "zero length")),
        Case("structural", "tip force of the wrong shape", lambda: st.solve_static(beam, tip_force=[0.0, 1.0]),
             error=(ValueError, "tip_force")),
        Case("structural", "a NaN tip force", lambda: st.solve_static(beam, tip_force=[0.0, 0.0, np.nan]),
             error=(ValueError, "tip_force")),
        Case("structural", "gravity as a string", lambda: st.solve_static(beam, gravity="down"),
             error=(TypeError, "gravity")),
        Case("structural", "a static solve of a string", lambda: st.solve_static("beam", tip_force=[0.0, 0.0, 1.0]),
             error=(TypeError, "beam")),
        Case("structural", "negative static tolerance", lambda: st.solve_static(beam, tip_force=[0.0, 0.0, 1.0], rtol=-1e-10),
             error=(ValueError, "rtol")),
        Case("structural", "zero load steps", lambda: st.solve_static(beam, tip_force=[0.0, 0.0, 1.0], n_load_steps=0),
             error=(ValueError, "n_load_steps")),
        Case("structural", "zero dynamic tolerance", lambda: st.GeneralizedAlpha(beam, dt=1e-3, rtol=0.0),
             error=(ValueError, "rtol")),
        Case("structural", "negative time step", lambda: st.GeneralizedAlpha(beam, dt=-1e-3), error=(ValueError, "dt")),
        Case("structural", "Pazy skin 'maybe'", lambda: st.pazy_beam(skin="maybe"), error=(TypeError, "skin")),
        Case("structural", "Pazy tip mass as a number", lambda: st.pazy_beam(tip_mass=10.0), error=(TypeError, "tip_mass")),
        Case("structural", "Pazy refinement zero", lambda: st.pazy_beam(refinement=0), error=(ValueError, "refinement")),
        Case("structural", "Pazy four-node elements", lambda: st.pazy_beam(element_nodes=4),
             error=(ValueError, "element_nodes")),
        Case("structural", "zero modes", lambda: st.modes(beam, None, n_modes=0), error=(ValueError, "n_modes")),
        Case("structural", "a 1e6 N axial pull on a beam of EA 1e7 N: 10 % strain",
             lambda: st.solve_static(beam, tip_force=[0.0, 1e6, 0.0]),
             warns=(st.LargeStrainWarning, r"axial strain 0\.1 .*STRAIN_LIMIT"),
             check=lambda s: abs(s.tip_displacement[1] - 0.1) < 1e-6),
        Case("structural", "modes of a small cantilever", lambda: st.modes(beam, None, n_modes=3),
             check=lambda m: np.all(np.diff(m.frequencies_hz) >= 0) and m.frequencies_hz[0] > 0),
        Case("structural", "a one-element cantilever's tip deflection",
             lambda: st.solve_static(_beam(n_elements=1), tip_force=[0.0, 0.0, 1e-3]),
             check=_cantilever_tip(_beam)),
        Case("structural", "a beam rolled into a circle by a tip moment (large curvature, no strain warning)",
             lambda: st.solve_static(_beam(n_elements=8), tip_moment=[2 * np.pi * 100.0, 0.0, 0.0], n_load_steps=4),
             check=lambda s: np.linalg.norm(s.positions[-1]) < 1e-3
             and np.abs(st.section_strains(s.beam, s.q)[..., :3]).max() < 1e-6),
    ]


def _lattice(**changes):
    args = dict(semi_span=0.55, chord=0.1, n_chord=2, n_span=4, symmetry=True)
    args.update(changes)
    return aerowarp.Lattice.rectangular(**args)


def aero_cases() -> list[Case]:
    lat = _lattice()
    gust = aerowarp.OneMinusCosineGust
    return [
        Case("aero", "lattice with zero panels", lambda: aerowarp.Lattice.rectangular(0.55, 0.1, 0, 4),
             error=(ValueError, "n_chord")),
        Case("aero", "a fractional number of spanwise panels", lambda: _lattice(n_span=2.5), error=(ValueError, "n_span")),
        Case("aero", "a spacing that does not exist", lambda: _lattice(spacing="log"), error=(ValueError, "spacing")),
        Case("aero", "a chord of 1e-12 m: panels inside the vortex core", lambda: _lattice(chord=1e-12),
             error=(ValueError, r"5e-13 m across.*core_radius = 1e-09 m")),
        Case("aero", "a negative core radius", lambda: _lattice(core_radius=-1e-9), error=(ValueError, "core_radius")),
        Case("aero", "vertices of the wrong shape", lambda: aerowarp.Lattice.from_grid(np.zeros((3, 3))),
             error=(ValueError, r"vertices must have shape \(M \+ 1, N \+ 1, 3\)")),
        Case("aero", "NaN vertices", lambda: aerowarp.Lattice.from_grid(np.full((2, 2, 3), np.nan)),
             error=(ValueError, "vertices contain non-finite")),
        Case("aero", "a lattice of no surfaces", lambda: aerowarp.Lattice(()), error=(ValueError, "at least one surface")),
        Case("aero", "steady solve at a negative density", lambda: aerowarp.solve_steady(lat, 10.0, 5.0, -1.0),
             error=(ValueError, "density")),
        Case("aero", "steady solve at a speed given as a string", lambda: aerowarp.solve_steady(lat, "10", 5.0, 1.225),
             error=(TypeError, "velocity")),
        Case("aero", "steady solve at a NaN angle", lambda: aerowarp.solve_steady(lat, 10.0, np.nan, 1.225),
             error=(ValueError, "alpha_deg")),
        Case("aero", "steady solve of a string", lambda: aerowarp.solve_steady("wing", 10.0, 5.0, 1.225),
             error=(TypeError, "lat")),
        Case("aero", "moment point of the wrong shape",
             lambda: aerowarp.solve_steady(lat, 10.0, 5.0, 1.225, moment_point=(0.0, 0.0)),
             error=(ValueError, "moment_point")),
        Case("aero", "steady solve at 89 deg", lambda: aerowarp.solve_steady(lat, 10.0, 89.0, 1.225),
             warns=(UserWarning, "stall"), check=lambda sol: np.isfinite(sol.CL)),
        Case("aero", "a NaN gust amplitude", lambda: gust(length=1.0, amplitude=np.nan),
             error=(ValueError, "OneMinusCosineGust.amplitude")),
        Case("aero", "a gust of zero length", lambda: gust(length=0.0, amplitude=1.0),
             error=(ValueError, "OneMinusCosineGust.length")),
        Case("aero", "a gust along no direction", lambda: aerowarp.SharpEdgedGust(amplitude=1.0, direction=(0.0, 0.0, 0.0)),
             error=(ValueError, "direction")),
        Case("aero", "a gust front at infinity", lambda: aerowarp.SharpEdgedGust(amplitude=1.0, x0=np.inf),
             error=(ValueError, "SharpEdgedGust.x0")),
        Case("aero", "a harmonic gust of infinite wavelength", lambda: aerowarp.HarmonicGust(wavelength=np.inf),
             error=(ValueError, "HarmonicGust.wavelength")),
        Case("aero", "a turbulence record with NaN", lambda: aerowarp.FrozenTurbulence(times=[0.0, 1.0], values=[0.0, np.nan]),
             error=(ValueError, "values must be finite")),
        Case("aero", "von Karman turbulence of NaN intensity",
             lambda: aerowarp.von_karman_turbulence(np.nan, 100.0, 30.0, 1.0, 0.01, seed=1), error=(ValueError, "sigma")),
        Case("aero", "von Karman spectrum of negative length scale",
             lambda: aerowarp.von_karman_psd(np.ones(3), 1.0, -100.0, 30.0), error=(ValueError, "length_scale")),
        Case("aero", "a cache of negative tolerance", lambda: aerowarp.SteadyCache(rtol=-1.0), error=(ValueError, "rtol")),
        Case("aero", "steady solve of a flat plate", lambda: aerowarp.solve_steady(lat, 10.0, 5.0, 1.225),
             check=lambda sol: sol.CL > 0 and np.isfinite(sol.CD_induced)),
        Case("aero", "a 2 x 1 lattice solves (lift below the 2D thin-aerofoil value, drag positive)",
             lambda: aerowarp.solve_steady(aerowarp.Lattice.rectangular(1.0, 0.2, 2, 1), 10.0, 5.0, 1.225),
             check=lambda sol: 0.0 < sol.CL < 2 * np.pi * np.radians(5.0) and sol.CD_induced > 0.0),
        Case("aero", "a gust direction not of unit length is normalised",
             lambda: aerowarp.SharpEdgedGust(amplitude=2.0, direction=(0.0, 0.0, 4.0)),
             check=lambda g: np.allclose(g.velocity(np.zeros((1, 3)), 1.0, 10.0), [[0.0, 0.0, 2.0]])),
    ]
