"""Sectional strains of a beam state, on the host, and the check of the small-strain law.

The strains are those the element's strain energy is written in (``structures._element``), at
the stiffness Gauss points, evaluated here in numpy from the dofs once a solve is done (no
CasADi evaluation): the force strains ``gamma = R0^T (E(psi)^T (x0' + u') - x0')`` (axial,
shear e2, shear e3) and the moment strains ``kappa = R0^T T(psi) psi'`` (twist, bending about
e2, bending about e3), all in the undeformed section frame B.

The constitutive law is linear in these strains: it models a material in its small-strain
range, where an axial or shear strain of a few per cent is already beyond it. Curvature and
twist have no such limit (a slender beam rolled into a circle has a curvature of 2 pi / L with
small material strains), so only the force strains are checked.

The stress resultants ``K [gamma, kappa]`` are the internal loads, in the deformed section
frame: :func:`internal_loads` gives them at any point of the reference line.
"""

from __future__ import annotations

import warnings

import numpy as np

from .exceptions import LargeStrainWarning
from .rotation import crv_coefficients, crv_to_matrix

__all__ = ["STRAIN_LIMIT", "section_strains", "check_strains", "element_turns", "INTERNAL_LOADS",
           "internal_loads"]

#: Largest axial or shear strain (dimensionless) that the linear-elastic sectional law is
#: taken to hold for; a solve whose answer exceeds it warns (:class:`LargeStrainWarning`).
STRAIN_LIMIT = 0.05


def element_turns(psi_elements: np.ndarray) -> np.ndarray:
    """Per element and node, the number of turns (-1, 0, 1) that makes its CRVs continuous.

    Parameters
    ----------
    psi_elements : (n_elements, element_nodes, 3) ndarray
        The nodal CRVs of each element (rad, G frame), in element order.

    Returns
    -------
    (n_elements, element_nodes) ndarray
        Zero at each element's first node.
    """
    psi = psi_elements
    if np.abs(psi).max(initial=0.0) < np.pi / (2 * np.sqrt(3)):
        # every |psi| < pi / 2: no added turn brings a node nearer to another
        return np.zeros(psi.shape[:2])
    norm = np.linalg.norm(psi, axis=2, keepdims=True)
    unit = np.divide(psi, norm, out=np.zeros_like(psi), where=norm > 1e-12)
    candidates = psi[None] + np.array([-1.0, 0.0, 1.0])[:, None, None, None] * 2 * np.pi * unit[None]
    dist = np.linalg.norm(candidates - psi[None, :, :1, :], axis=3)
    wrap = np.argmin(dist, axis=0) - 1.0
    wrap[:, 0] = 0.0
    wrap[norm[..., 0] <= 1e-12] = 0.0
    return wrap


def _coefficients(psi: np.ndarray):
    """Rodrigues coefficients a, b, c (``structures.rotation.crv_coefficients``), (..., 1) each."""
    a, b, c = crv_coefficients(psi)
    return a[..., None], b[..., None], c[..., None]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` over the last axis of (..., 3) arrays, without its axis handling (a tenth of
    the time on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _gauss_fields(beam, q: np.ndarray):
    """The rotation (CRV, rad, G), its derivative (rad/m) and the displacement derivative at the
    stiffness Gauss points, (n_el, ng, 3) each, from the unwrapped nodal CRVs."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    conn = beam.elements
    u, psi = q[conn, :3], q[conn, 3:]                          # (n_el, k, 3)
    m = element_turns(psi)[..., None]
    norm = np.sqrt(np.sum(psi * psi, axis=-1, keepdims=True) + (1 - m * m))
    chi = psi + m * 2 * np.pi * psi / norm
    g = beam._gauss["k"]
    N, dN = g["N"], g["dNds"]                                  # (n_el, ng, k)
    return N @ chi, dN @ chi, dN @ u


def _force_strains(beam, psi_g, du, a, b) -> np.ndarray:
    g = beam._gauss["k"]
    x0p, R0 = g["x0p"], g["R0"]
    x = x0p + du
    px = _cross(psi_g, x)
    rotated_t = x - a * px + b * _cross(psi_g, px)
    return (np.swapaxes(R0, -1, -2) @ (rotated_t - x0p)[..., None])[..., 0]


def section_strains(beam, q: np.ndarray) -> np.ndarray:
    """Sectional strains at the stiffness Gauss points of every element.

    Parameters
    ----------
    beam : Beam
        The beam the dofs belong to.
    q : (n_dof,) array_like
        Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
        from the undeformed section frame (rad, G frame).

    Returns
    -------
    (n_elements, n_gauss, 6) ndarray
        ``[axial, shear e2, shear e3]`` (dimensionless) and ``[twist, bending about e2, bending
        about e3]`` (1/m), in the undeformed section frame B, at the ``element_nodes - 1``
        stiffness Gauss points of each element (zero for the undeformed beam).
    """
    psi_g, dpsi, du = _gauss_fields(beam, q)
    a, b, c = _coefficients(psi_g)
    gamma = _force_strains(beam, psi_g, du, a, b)
    pd = _cross(psi_g, dpsi)
    material = dpsi - b * pd + c * _cross(psi_g, pd)
    kappa = (np.swapaxes(beam._gauss["k"]["R0"], -1, -2) @ material[..., None])[..., 0]
    return np.concatenate([gamma, kappa], axis=-1)


#: The internal loads' components (:func:`internal_loads`), in the deformed section frame: the
#: axial force (N, along e1), the shear forces along e2 and e3 (N), the torsion moment (N m,
#: about e1) and the bending moments about e2 and e3 (N m).
INTERNAL_LOADS = ("axial", "shear_e2", "shear_e3", "torsion", "bending_e2", "bending_e3")


def _arc_stations(beam) -> np.ndarray:
    """Arc length of every node along the reference line (m), straight between consecutive nodes."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(beam.nodes, axis=0), axis=1))])


def internal_loads(beam, q: np.ndarray, span_fractions) -> np.ndarray:
    """Internal loads (stress resultants) at points of the reference line.

    The load the part of the beam outboard of a cut puts on the part inboard of it, through the
    face whose normal is e1, in the deformed section frame (the beam's convention: a positive
    bending moment about e2 goes with a positive curvature about e2, which bends the tip
    towards -e3). At the element's stiffness Gauss point nearest to the point the resultants are
    the section law's ``K [gamma, kappa]``; from there to the point, the forces are carried
    unchanged and the moment by the segment's equilibrium, ``M(s) = M_g + (x_g - x_s) x F``
    (deformed positions): within an element no load acts between the nodes, so with two-node
    elements (one stiffness Gauss point) the loads are the equilibrium of the whole part
    outboard of the cut, its applied, gravity and inertia loads included. With three-node
    elements the resultants vary over the element and the nearest Gauss point's are used.

    A point on a node belongs to the element inboard of it (the root: the first element), so
    the tip's loads are those of the last element, balancing the tip node's own loads.

    Parameters
    ----------
    beam : Beam
        The beam.
    q : (n_dof,) array_like
        Degrees of freedom (m, rad; G frame).
    span_fractions : float or (n,) array_like
        Arc-length fractions of the reference line from the root (node 0 along the nodes), in
        [0, 1].

    Returns
    -------
    (n, 6) ndarray
        ``axial, shear_e2, shear_e3`` (N) and ``torsion, bending_e2, bending_e3`` (N m), the
        order of :data:`INTERNAL_LOADS`.
    """
    fractions = np.atleast_1d(np.asarray(span_fractions, dtype=float))
    if fractions.ndim != 1 or not np.all((fractions >= 0.0) & (fractions <= 1.0)):
        raise ValueError(f"span_fractions must be in [0, 1], got {span_fractions!r}")
    q = np.asarray(q, dtype=float)
    if q.shape != (beam.n_dof,):
        raise ValueError(f"q must have shape ({beam.n_dof},), got {q.shape}")
    psi_g, dpsi, du = _gauss_fields(beam, q)
    a, b, c = _coefficients(psi_g)
    gamma = _force_strains(beam, psi_g, du, a, b)
    pd = _cross(psi_g, dpsi)
    kappa = (np.swapaxes(beam._gauss["k"]["R0"], -1, -2)
             @ (dpsi - b * pd + c * _cross(psi_g, pd))[..., None])[..., 0]
    resultants = np.einsum("eij,egj->egi", beam.stiffness, np.concatenate([gamma, kappa], axis=-1))
    nodes = beam.nodes + q.reshape(-1, 6)[:, :3]                # deformed reference line, G
    conn = beam.elements
    x_gauss = beam._gauss["k"]["N"] @ nodes[conn]               # (n_el, ng, 3)
    frames = crv_to_matrix(psi_g.reshape(-1, 3)).reshape(psi_g.shape + (3,)) @ beam._gauss["k"]["R0"]
    arc = _arc_stations(beam)
    s = fractions * arc[-1]
    # the node pair around each point, the point on the segment between them
    j = np.clip(np.searchsorted(arc, s, side="left"), 1, arc.size - 1)
    i = j - 1
    t = (s - arc[i]) / (arc[j] - arc[i])
    x_s = (1 - t)[:, None] * nodes[i] + t[:, None] * nodes[j]
    # the element holding that segment; its Gauss point nearest to the point (in arc length)
    first, last = conn[:, 0], conn[:, -1]
    element = np.array([int(np.flatnonzero((np.minimum(first, last) <= a_) & (np.maximum(first, last) >= b_))[0])
                        for a_, b_ in zip(np.minimum(i, j), np.maximum(i, j))])
    s_gauss = np.einsum("egk,ek->eg", beam._gauss["k"]["N"], arc[conn])   # the points' arc length
    g = np.argmin(np.abs(s_gauss[element] - s[:, None]), axis=1)
    F = resultants[element, g, :3]
    M = resultants[element, g, 3:]
    arm = np.einsum("nji,nj->ni", frames[element, g], x_gauss[element, g] - x_s)   # in the section frame
    return np.concatenate([F, M + np.cross(arm, F)], axis=1)


def check_strains(beam, q: np.ndarray, where: str, stacklevel: int = 3) -> float:
    """Warn (:class:`LargeStrainWarning`) where an axial or shear strain exceeds :data:`STRAIN_LIMIT`.

    Parameters
    ----------
    beam : Beam
    q : (n_dof,) array_like
        Degrees of freedom (m, rad; G frame).
    where : str
        What produced the state, for the message ("static solve", "step to t = 0.1 s").
    stacklevel : int
        Of the warning (the caller of the solver by default).

    Returns
    -------
    float
        The largest axial or shear strain (absolute value).
    """
    psi_g, _, du = _gauss_fields(beam, q)
    a, b, _ = _coefficients(psi_g)
    force_strains = np.abs(_force_strains(beam, psi_g, du, a, b))
    largest = float(force_strains.max(initial=0.0))
    if largest > STRAIN_LIMIT:
        e, _, k = np.unravel_index(int(np.argmax(force_strains)), force_strains.shape)
        kind = ("axial", "shear e2", "shear e3")[k]
        warnings.warn(
            f"{where}: {kind} strain {largest:.3g} in element {e} exceeds STRAIN_LIMIT = {STRAIN_LIMIT:g}: "
            f"beyond the small-strain linear-elastic section law, the answer is not physical "
            f"(loads too large for the section's EA/GA?)", LargeStrainWarning, stacklevel=stacklevel)
    return largest
