"""Structural studies of a wing beam: unloaded modes, the tip-mass bending test, deformed modes."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

import structures as st

__all__ = ["BendingTest", "DeformedModes", "bending_test", "deformed_modes"]


@dataclass(frozen=True)
class BendingTest:
    """Tip vertical displacement against a tip mass under gravity.

    Attributes
    ----------
    masses : (n,) ndarray
        Tip masses, kg.
    tip_displacement : (n,) ndarray
        Tip node displacement along z of G at each mass, m (negative: down).
    slope_m_per_kg : float
        Least-squares slope of ``tip_displacement`` against ``masses`` up to ``fit_up_to``, m/kg.
    fit_up_to : float
        Largest mass in the fit, kg.
    """

    masses: np.ndarray
    tip_displacement: np.ndarray
    slope_m_per_kg: float
    fit_up_to: float


def bending_test(beam: st.Beam, masses, offset_B=(0.0, 0.0, 0.0), fit_up_to: float = 1.0,
                 gravity=(0.0, 0.0, -9.81)) -> BendingTest:
    """Static deflection of ``beam`` under gravity with a point mass added at its tip.

    Parameters
    ----------
    beam : structures.Beam
        The beam, clamped at its root; the mass goes at its ``tip_node``.
    masses : (n,) array_like
        Tip masses, kg, increasing, starting at 0 (the self-weight reference).
    offset_B : (3,) array_like
        The mass's position from the tip node, m, in the tip's section frame B (e2 towards
        the leading edge).
    fit_up_to : float
        Largest mass of the linear fit of the slope, kg.
    gravity : (3,) array_like
        Gravity's acceleration, m/s^2, G frame.
    """
    masses = np.asarray(masses, dtype=float)
    if masses.ndim != 1 or masses.size < 2 or np.any(np.diff(masses) <= 0) or masses[0] < 0:
        raise ValueError("masses must be an increasing 1-D array of at least two non-negative values")
    w, state = [], None
    for m in masses:
        b = beam
        if m > 0:
            b = dataclasses.replace(beam, lumped_masses=beam.lumped_masses
                                    + (st.LumpedMass(beam.tip_node, m, np.asarray(offset_B, float)),))
        state = st.solve_static(b, gravity=gravity, initial=None if state is None else
                                st.BeamState(b, state.q), n_load_steps=1)
        w.append(state.tip_displacement[2])
    w = np.array(w)
    sel = masses <= fit_up_to + 1e-12
    slope = float(np.polyfit(masses[sel], w[sel], 1)[0])
    return BendingTest(masses, w, slope, fit_up_to)


@dataclass(frozen=True)
class DeformedModes:
    """Natural frequencies along a static deformation path, modes tracked by shape.

    Attributes
    ----------
    loads : (n_load,) ndarray
        Tip force magnitudes, N (the ``tip_forces`` of :func:`deformed_modes`).
    tip_displacement : (n_load,) ndarray
        Tip displacement along z of G at each equilibrium, m.
    frequencies_hz : (n_load, n_modes) ndarray
        Natural frequencies, Hz; column j follows unloaded mode j.
    names : list of str
        (n_modes,) names of the modes at the first load (``structures.classify``: "OOP",
        "T", "IP" or "X").
    """

    loads: np.ndarray
    tip_displacement: np.ndarray
    frequencies_hz: np.ndarray
    names: list


def deformed_modes(beam: st.Beam, tip_forces, n_modes: int = 5, follower: bool = True) -> DeformedModes:
    """Modes about the equilibria under a growing tip force normal to the wing (B-frame e3).

    Each equilibrium starts from the previous one; modes are tracked from step to step by the
    modal assurance criterion, so a column follows one mode through frequency crossings.

    Parameters
    ----------
    beam : structures.Beam
        The beam, clamped at its root.
    tip_forces : (n_load,) array_like
        Tip force magnitudes, N, in the order the path is followed; the modes at the first
        (0: the unloaded beam) are the reference of the tracking and the names.
    n_modes : int
        Modes reported (three more are tracked to match one entering from above).
    follower : bool
        The force along the tip section's e3 (B frame), turning with it; False: along z of G.
    """
    forces = np.asarray(tip_forces, dtype=float)
    track_size = n_modes + 3  # extra modes so that one entering from above can be matched
    state, ref, freqs, tips = None, None, [], []
    names = None
    for F in forces:
        state = st.solve_static(beam, tip_force=[0.0, 0.0, F], follower=follower, initial=state)
        m = st.modes(beam, state, track_size)
        if ref is None:
            order = np.arange(track_size)
            names = st.classify(beam, m)[:n_modes]
        else:
            order = st.track(ref, m)
        ref = m.shapes[:, order]
        freqs.append(m.frequencies_hz[order][:n_modes])
        tips.append(state.tip_displacement[2])
    return DeformedModes(forces, np.array(tips), np.array(freqs), names)
