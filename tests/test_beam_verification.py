"""Verification of the geometrically exact beam against closed forms and published benchmarks.

Issue 2, "Verification": the linear cantilever, Euler-Bernoulli frequencies and their convergence
under mesh refinement, large rotations (full-circle roll, the 45-degree bend, the elastica under
dead and follower tip forces) and bad input. Every reference number has its source beside it, and
every tolerance says why it is what it is.
"""

import numpy as np
import pytest
from scipy import integrate

import structures as st
from _beam_helpers import arc_beam, elastica_tip, euler_bernoulli_cantilever_roots

# ----------------------------------------------------------------------------- linear cantilever
# Small loads keep the response linear: tip deflections ~3e-5 L, so the geometric nonlinearity
# changes the result by ~(w/L)^2 ~ 1e-9, far below the 0.1 % target of issue 2.
LINEAR = dict(length=2.0, EA=1e6, GA=5e5, GJ=30.0, EI_flap=50.0, EI_edge=400.0)
LOAD = 1e-3  # N or N m
# Meshes: the 3-node element (two-point reduced integration) reproduces the Timoshenko cantilever
# exactly for these load cases; the 2-node element (one-point integration) is too stiff in bending by
# the factor 1 - 1/(4 n^2) (-2.4e-4 at 32 elements, measured), well inside 0.1 %.
LINEAR_MESH = {2: 32, 3: 4}


def _linear_beam(element_nodes):
    return st.Beam.uniform(n_elements=LINEAR_MESH[element_nodes], element_nodes=element_nodes, **LINEAR)


@pytest.mark.parametrize("element_nodes", [2, 3])
@pytest.mark.parametrize("direction", ["flap", "edge"])
def test_linear_cantilever_tip_deflection_and_rotation(element_nodes, direction):
    beam = _linear_beam(element_nodes)
    L, P = LINEAR["length"], LOAD
    # flap: force along +z (e3), bending about e2 = -x; edge: force along +x (-e2), bending about e3 = +z
    axis, EI, force = {"flap": (2, LINEAR["EI_flap"], [0, 0, P]), "edge": (0, LINEAR["EI_edge"], [P, 0, 0])}[direction]
    state = st.solve_static(beam, tip_force=force)
    tip = beam.tip_node
    # Timoshenko cantilever under a tip load (e.g. Timoshenko & Gere, Mechanics of Materials):
    # w = P L^3 / (3 EI) + P L / GA, section rotation P L^2 / (2 EI) (shear does not rotate it)
    w_ref = P * L**3 / (3 * EI) + P * L / LINEAR["GA"]
    rot_ref = P * L**2 / (2 * EI)
    np.testing.assert_allclose(state.tip_displacement[axis], w_ref, rtol=1e-3)  # issue 2: 0.1 %
    # flap: +z deflection turns the section about +x; edge: +x deflection turns it about -z
    rot = state.psi[tip, 0] if direction == "flap" else -state.psi[tip, 2]
    np.testing.assert_allclose(rot, rot_ref, rtol=1e-3)  # issue 2: 0.1 %
    # no coupling into the other transverse direction for a diagonal section (round-off level);
    # the axial shortening is the second-order ~(3/5) w^2 / L of a bent beam, not a coupling
    other = 0 if direction == "flap" else 2
    assert abs(state.tip_displacement[other]) < 1e-9 * w_ref


@pytest.mark.parametrize("element_nodes", [2, 3])
def test_linear_cantilever_twist_and_extension(element_nodes):
    beam = _linear_beam(element_nodes)
    L, P = LINEAR["length"], LOAD
    twist = st.solve_static(beam, tip_moment=[0, P, 0])  # torque about the beam axis +y
    stretch = st.solve_static(beam, tip_force=[0, P, 0])  # axial force along +y
    # uniform shaft: twist angle T L / GJ; bar: extension P L / EA (elementary strength of materials)
    np.testing.assert_allclose(twist.psi[beam.tip_node, 1], P * L / LINEAR["GJ"], rtol=1e-3)  # 0.1 %
    np.testing.assert_allclose(stretch.tip_displacement[1], P * L / LINEAR["EA"], rtol=1e-3)  # 0.1 %


# ----------------------------------------------------------------------------- frequencies
# Euler-Bernoulli limit: GA = EA = 1e8 EI / L^2 makes the Timoshenko (shear) correction of the
# third frequency ~(beta L)^2 EI / (GA L^2) ~ 6e-7, and zero rotary inertia removes the Rayleigh
# correction. The generalised eigen-solve's round-off at this stiffness ratio is ~2e-7 (measured on
# the first mode at 32 three-node elements), the floor under every error used below.
EB = dict(length=1.0, EA=1e8, GA=1e8, GJ=1.0, EI_flap=1.0, EI_edge=1e4, mass_per_length=1.0)


def _eb_frequencies(element_nodes, n_elements, n_modes=3):
    """The lowest ``n_modes`` flap frequencies (Hz) of the clamped beam and the exact ones."""
    beam = st.Beam.uniform(n_elements=n_elements, element_nodes=element_nodes, **EB)
    m = st.modes(beam, None, n_modes=n_modes)
    # EI_edge = 1e4 EI_flap puts the first edgewise mode at 100 f1 and torsion is massless, so the
    # lowest three are flap modes: check that they move along z
    u = np.abs(m.shapes_nodes[:, :, :3]).max(axis=1)  # (n_modes, 3)
    assert np.all(u[:, 2] > 1e3 * u[:, :2].max(axis=1)), "the lowest modes are not flap modes"
    # f = (beta L)^2 / (2 pi) sqrt(EI / (m L^4)), beta L from cos cosh = -1 (Blevins 1979)
    bl = euler_bernoulli_cantilever_roots(n_modes)
    exact = bl**2 * np.sqrt(EB["EI_flap"] / (EB["mass_per_length"] * EB["length"] ** 4)) / (2 * np.pi)
    return m.frequencies_hz, exact


def test_euler_bernoulli_roots_match_the_quoted_values():
    # issue 2 (and Blevins 1979): beta L = 1.8751, 4.6941, 7.8548 to the digits quoted
    np.testing.assert_allclose(euler_bernoulli_cantilever_roots(3), [1.8751, 4.6941, 7.8548], atol=5e-5)


@pytest.mark.parametrize("element_nodes, n_elements", [(2, 64), (3, 8)])
def test_euler_bernoulli_cantilever_frequencies(element_nodes, n_elements):
    # Meshes: the third mode's error is ~0.17 % at 64 two-node and ~0.19 % at 8 three-node
    # elements (it falls as h^2 and h^4, see the next test), inside the 0.5 % of issue 2.
    f, exact = _eb_frequencies(element_nodes, n_elements)
    np.testing.assert_allclose(f, exact, rtol=5e-3)  # issue 2: 0.5 %


@pytest.mark.parametrize(
    "element_nodes, meshes, modes, order, margin",
    [
        # linear elements with consistent mass: eigenvalue error O(h^2p) = O(h^2) (Strang & Fix,
        # An Analysis of the Finite Element Method, ch. 6); measured 1.98-2.08 per halving
        (2, (8, 16, 32), (0, 1, 2), 2.0, 0.15),
        # quadratic elements: O(h^4). The first mode is left out: its error at 16 elements (1.6e-7)
        # is at the round-off floor; modes 2 and 3 stay >= 1.5e-5 there. Measured 3.90-4.00.
        (3, (4, 8, 16), (1, 2), 4.0, 0.3),
    ],
)
def test_frequency_convergence_order(element_nodes, meshes, modes, order, margin):
    """Observed order of the frequency error under mesh halving, fitted as log(err) vs log(h).

    The margins allow the pre-asymptotic terms (relative size (beta h)^2 at the coarsest mesh)
    that pull a fitted slope below its asymptotic value, not a different order: an error one
    order lower or higher would be off by 1 (linear) or 2 (quadratic elements).
    """
    errors = []
    for n in meshes:
        f, exact = _eb_frequencies(element_nodes, n)
        errors.append(np.abs(f / exact - 1))
    errors = np.array(errors)  # (n_meshes, 3)
    h = 1.0 / np.array(meshes)
    for k in modes:
        slope = np.polyfit(np.log(h), np.log(errors[:, k]), 1)[0]
        assert abs(slope - order) < margin, f"mode {k + 1}: observed order {slope:.3f}, errors {errors[:, k]}"


# ----------------------------------------------------------------------------- large rotations
@pytest.mark.parametrize("element_nodes, n_elements", [(2, 16), (3, 8)])
def test_tip_moment_rolls_the_cantilever_into_a_full_circle(element_nodes, n_elements):
    L, EI = 1.0, 1.0
    beam = st.Beam.uniform(length=L, n_elements=n_elements, element_nodes=element_nodes,
                           EA=1e4, GA=1e4, GJ=1.0, EI_flap=EI, EI_edge=EI)
    # pure bending: constant curvature M / EI = 2 pi / L closes the beam into a circle of
    # radius L / (2 pi) (Simo & Vu-Quoc 1986, example 7.1)
    state = st.solve_static(beam, tip_moment=[2 * np.pi * EI / L, 0, 0])
    pos = state.positions
    assert np.linalg.norm(pos[beam.tip_node]) < 1e-3 * L  # issue 2: tip back at the root within 1e-3 L
    # the middle of the beam sits at the top of the circle, one diameter above the root
    mid = beam.n_nodes // 2
    if element_nodes == 2:
        # one-point integration makes every element a chord of length h turned by the mid-element
        # angle: the discrete solution is the regular polygon with side h and turn kappa h per
        # side, whose top lies h / sin(kappa h / 2) above the root (0.64 % above L / pi at 16
        # elements). It is reproduced to round-off.
        h, kappa = L / n_elements, 2 * np.pi / L
        np.testing.assert_allclose(pos[mid], [0, 0, h / np.sin(kappa * h / 2)], atol=1e-12 * L)
    else:
        # quadratic elements approach the circle as h^4 (2.9e-5 L at 8, 1.8e-6 L at 16 elements)
        np.testing.assert_allclose(pos[mid], [0, 0, L / np.pi], atol=1e-4 * L)
    # and the tip section has turned by a full revolution: its frame is back to the undeformed one
    np.testing.assert_allclose(state.C_GB[beam.tip_node], beam.frames[beam.tip_node], atol=1e-6)


# Bathe & Bolourchi (1979) 45-degree bend as in Simo & Vu-Quoc (1986), Part II, example 7.5:
# R = 100 in, unit square section, E = 1e7 psi, G = E / 2 (nu = 0), 600 lb tip force normal to the
# plane of the arc. Tip positions at 600 lb (arc from the origin, initial tip (R(1 - cos 45),
# R sin 45, 0) = (29.29, 70.71, 0) in):
#   Simo & Vu-Quoc (1986), 8 linear elements:   (15.79, 47.23, 53.37)
#   Bathe & Bolourchi (1979):                    (15.9, 47.2, 53.4)
# i.e. tip displacements (-13.50, -23.48, 53.37) and (-13.39, -23.51, 53.4). Converged solutions
# of the same model differ from Bathe & Bolourchi's 13.4 by 1.5-2 % (e.g. 13.60 here, 13.72 in
# Kynema's spectral elements), so the 1 % check is against Simo & Vu-Quoc, whose numbers carry
# more digits; Bathe & Bolourchi's are checked within the rounding of their 3 digits plus 2 %.
SIMO_VU_QUOC_TIP = np.array([15.79, 47.23, 53.37])
BATHE_BOLOURCHI_TIP = np.array([15.9, 47.2, 53.4])


def _bend_45(element_nodes, n_elements):
    R, E = 100.0, 1e7
    G, A, I, J = E / 2, 1.0, 1.0 / 12, 1.0 / 6  # in^2, in^4; J polar, as in Simo & Vu-Quoc
    k = st.section_stiffness(E * A, G * A, G * A, G * J, E * I, E * I)  # lb, lb in^2
    beam = arc_beam(R, np.pi / 4, n_elements, element_nodes, k, st.section_mass(0.0))
    state = st.solve_static(beam, tip_force=[0, 0, 600.0])  # lb, out of the plane of the arc
    return beam, state


@pytest.mark.parametrize(
    "element_nodes, n_elements",
    [(2, 8),  # the mesh of Simo & Vu-Quoc
     (3, 8)],  # converged to 4 digits (16 and 32 elements agree to 1e-5 relative)
)
def test_45_degree_bend_tip_displacement(element_nodes, n_elements):
    beam, state = _bend_45(element_nodes, n_elements)
    initial_tip = beam.nodes[beam.tip_node]
    np.testing.assert_allclose(initial_tip, [100 * (1 - np.cos(np.pi / 4)), 100 * np.sin(np.pi / 4), 0], atol=1e-12)
    u = state.tip_displacement
    # Simo & Vu-Quoc (1986), example 7.5: each component within 1 % (issue 2)
    np.testing.assert_allclose(u, SIMO_VU_QUOC_TIP - initial_tip, rtol=1e-2)
    # Bathe & Bolourchi (1979): 3-digit positions; 2 % covers their coarse mesh on the 13.4 in
    # component (converged solutions give 13.6-13.7), 1 % the other two
    bathe = BATHE_BOLOURCHI_TIP - initial_tip
    np.testing.assert_allclose(u[0], bathe[0], rtol=2e-2)
    np.testing.assert_allclose(u[1:], bathe[1:], rtol=1e-2)


# Elastica: a 1 m cantilever along +y with EI = 1 under a tip force along +z (dead) or normal to
# the tip section (follower), loads P L^2 / EI chosen so that the tip deflects 57-75 % of the length.
# EA = GA = 1e6 EI / L^2 make the beam nearly inextensible and shear-rigid: the tip of the
# Reissner beam then differs from the elastica's by at most ~(P / EA + P / GA) L = 2 lam 1e-6 L.
ELASTICA = dict(length=1.0, EA=1e6, GA=1e6, GJ=1.0, EI_flap=1.0, EI_edge=10.0)
ELASTICA_CASES = [(False, 3.0), (False, 6.0), (True, 2.0), (True, 3.0)]  # (follower, P L^2 / EI)


@pytest.mark.parametrize("follower, load", ELASTICA_CASES)
def test_elastica_reference_satisfies_its_first_integral(follower, load):
    """The BVP reference checked by quadrature of the elastica's first integral.

    Multiplying theta'' = -lam cos(theta - shift) by theta' and using theta'(1) = 0 gives
    theta' = sqrt(2 lam (sin(theta_L - shift) - sin(theta - shift))) (shift = 0 dead, theta_L
    follower), so the length is 1 = int_0^theta_L dtheta / theta' and, for the dead load,
    y_tip = int cos(theta) dtheta / theta' = sqrt(2 sin(theta_L) / lam) in closed form.
    """
    y_ref, z_ref, theta_l = elastica_tip(load, follower)
    shift = theta_l if follower else 0.0
    # sin(theta_L - shift) - sin(theta - shift) = (theta_L - theta) cos((theta_L + theta)/2 - shift)
    # sinc((theta_L - theta) / 2 pi): the inverse-square-root singularity at theta_L is left to the
    # 'alg' weight of the quadrature and the rest is smooth
    gap_ratio = lambda t: np.cos((theta_l + t) / 2 - shift) * np.sinc((theta_l - t) / (2 * np.pi))  # noqa: E731
    smooth = lambda t, f: f(t) / np.sqrt(2 * load * gap_ratio(t))  # noqa: E731
    quad = lambda f: integrate.quad(smooth, 0, theta_l, args=(f,), weight="alg", wvar=(0, -0.5))[0]  # noqa: E731
    np.testing.assert_allclose(quad(lambda t: 1.0), 1.0, rtol=1e-8)
    np.testing.assert_allclose(quad(np.cos), y_ref, rtol=1e-8)
    np.testing.assert_allclose(quad(np.sin), z_ref, rtol=1e-8)
    if not follower:
        np.testing.assert_allclose(y_ref, np.sqrt(2 * np.sin(theta_l) / load), rtol=1e-8)


@pytest.mark.parametrize("follower, load", ELASTICA_CASES)
def test_tip_force_deep_in_the_nonlinear_range_against_the_elastica(follower, load):
    y_ref, z_ref, theta_ref = elastica_tip(load, follower)
    assert 0.5 < z_ref < 0.8  # deep in the nonlinear range: tip deflection 50-80 % of L (issue 2)
    L, P = ELASTICA["length"], load * ELASTICA["EI_flap"] / ELASTICA["length"] ** 2
    beam = st.Beam.uniform(n_elements=16, element_nodes=3, **ELASTICA)
    state = st.solve_static(beam, tip_force=[0, 0, P], follower=follower)
    tip = state.positions[beam.tip_node]
    # discretisation: the tip error of 3-node elements falls as h^4 (measured: 1.5e-5 L at 8
    # elements, < 1e-6 L at 16 with EA = 1e8); 2e-6 L bounds it at 16 elements. Plus the
    # extension and shear that the elastica lacks, ~(P/EA + P/GA) L.
    tol = 2e-6 * L + P * L * (1 / ELASTICA["EA"] + 1 / ELASTICA["GA"])
    np.testing.assert_allclose(tip, [0.0, y_ref, z_ref], atol=tol)
    # planar bending about +x: the tip CRV is (theta_L, 0, 0) while theta_L < pi
    np.testing.assert_allclose(state.psi[beam.tip_node], [theta_ref, 0.0, 0.0], atol=tol)


def test_elastica_convergence_of_two_node_elements():
    """The 2-node element's tip error against the follower elastica falls as h^2."""
    y_ref, z_ref, _ = elastica_tip(3.0, True)
    errors = []
    for n in (16, 32):
        beam = st.Beam.uniform(n_elements=n, element_nodes=2, **ELASTICA)
        state = st.solve_static(beam, tip_force=[0, 0, 3.0], follower=True)
        errors.append(np.linalg.norm(state.positions[beam.tip_node, 1:] - [y_ref, z_ref]))
    order = np.log2(errors[0] / errors[1])
    # linear interpolation of displacement and rotation: O(h^2) (measured 2.00); the extension
    # error (~6e-6 L) is 1 % of the 32-element error (3.7e-4 L), too small to move the order
    assert abs(order - 2.0) < 0.15, f"observed order {order:.3f}, errors {errors}"
    assert errors[1] < 1e-3  # L: the h^2 constant measured ~0.4 L^-1, i.e. 3.7e-4 L at 32 elements


# ----------------------------------------------------------------------------- bad input
_K = st.section_stiffness(100.0, 80.0, 80.0, 2.0, 3.0, 5.0)
_M = st.section_mass(1.0, (0.1, 0.0), (0.02, 0.005, 0.015))  # inertia about the reference line >= m d^2
_NODES = np.column_stack([np.zeros(5), np.linspace(0.0, 1.0, 5), np.zeros(5)])


def _with(mat, **entries):
    out = mat.copy()
    for key, value in entries.items():
        i, j = int(key[1]), int(key[2])
        out[i, j] = value
    return out


@pytest.mark.parametrize(
    "stiffness, mass, match",
    [
        (_with(_K, a01=1.0), _M, "Beam.stiffness must be symmetric"),
        (_with(_K, a44=-3.0), _M, "stiffness of element 0 is not positive definite"),
        (_with(_K, a44=0.0), _M, "stiffness of element 0 is not positive definite"),
        (_with(_with(_K, a45=10.0), a54=10.0), _M, "stiffness of element 0 is not positive definite"),
        (_K, _with(_M, a04=_M[0, 4] + 0.3), "Beam.mass must be symmetric"),
        (_K, _with(_M, a33=-1.0), "mass of element 0 is not positive semi-definite"),
        (_with(_K, a00=np.inf), _M, "Beam.stiffness contains NaN or inf"),
        (_K, _with(_M, a11=np.nan), "Beam.mass contains NaN or inf"),
    ],
    ids=["K-nonsymmetric", "K-indefinite", "K-singular", "K-coupled-indefinite",
         "M-nonsymmetric", "M-indefinite", "K-inf", "M-nan"],
)
def test_bad_section_matrices_are_rejected(stiffness, mass, match):
    with pytest.raises(ValueError, match=match):
        st.Beam.from_nodes(_NODES, stiffness, mass)


def test_bad_beam_geometry_is_rejected():
    repeated = _NODES.copy()
    repeated[2] = repeated[1]
    with pytest.raises(ValueError, match=r"elements \[0\] have zero length"):
        st.Beam.from_nodes(repeated, _K, _M)  # 3-node element 0 = nodes 0, 1, 2
    with pytest.raises(ValueError, match=r"elements \[1\] have zero length"):
        st.Beam.from_nodes(repeated, _K, _M, element_nodes=2)
    nan_nodes = _NODES.copy()
    nan_nodes[3, 0] = np.nan
    with pytest.raises(ValueError, match="nodes contains NaN or inf"):
        st.Beam.from_nodes(nan_nodes, _K, _M)
    with pytest.raises(ValueError, match="section_e2 contains NaN or inf"):
        st.Beam.from_nodes(_NODES, _K, _M, section_e2=[np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="section_e2 is parallel to the reference line"):
        st.Beam.from_nodes(_NODES, _K, _M, section_e2=[0.0, 1.0, 0.0]).frames
    with pytest.raises(ValueError, match="length must be positive and finite, got -1"):
        st.Beam.uniform(length=-1.0, n_elements=2, EA=1, GA=1, GJ=1, EI_flap=1, EI_edge=1)
    with pytest.raises(ValueError, match="length must be positive and finite, got nan"):
        st.Beam.uniform(length=np.nan, n_elements=2, EA=1, GA=1, GJ=1, EI_flap=1, EI_edge=1)
    with pytest.raises(ValueError, match="n_elements must be a positive integer"):
        st.Beam.uniform(length=1.0, n_elements=0, EA=1, GA=1, GJ=1, EI_flap=1, EI_edge=1)
    with pytest.raises(ValueError, match="EI_flap must be positive and finite, got nan"):
        st.Beam.uniform(length=1.0, n_elements=2, EA=1, GA=1, GJ=1, EI_flap=np.nan, EI_edge=1)
    with pytest.raises(ValueError, match="EA must be positive and finite, got -1"):
        st.Beam.uniform(length=1.0, n_elements=2, EA=-1, GA=1, GJ=1, EI_flap=1, EI_edge=1)
    with pytest.raises(ValueError, match="element_nodes must be 2 or 3, got 4"):
        st.Beam.from_nodes(_NODES, _K, _M, element_nodes=4)
    with pytest.raises(ValueError, match=r"Beam.elements refer to nodes outside 0..4"):
        st.Beam(_NODES, [[0, 1], [1, 7]], _K, _M)


def test_bad_lumped_masses_are_rejected():
    with pytest.raises(ValueError, match="LumpedMass.mass must be >= 0, got -1"):
        st.LumpedMass(node=1, mass=-1.0)
    with pytest.raises(ValueError, match="LumpedMass.mass contains NaN or inf"):
        st.LumpedMass(node=1, mass=np.nan)
    with pytest.raises(ValueError, match="LumpedMass.inertia must be symmetric"):
        st.LumpedMass(node=1, mass=1.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="LumpedMass.inertia must be positive semi-definite"):
        st.LumpedMass(node=1, mass=1.0, inertia=np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="LumpedMass.node must be a non-negative integer, got 1.5"):
        st.LumpedMass(node=1.5, mass=1.0)
    with pytest.raises(ValueError, match="LumpedMass at node 9, but the beam has 5 nodes"):
        st.Beam.from_nodes(_NODES, _K, _M, lumped_masses=[st.LumpedMass(node=9, mass=1.0)])
    with pytest.raises(TypeError, match="must hold LumpedMass objects"):
        st.Beam.from_nodes(_NODES, _K, _M, lumped_masses=[(1, 2.0)])


def test_wrong_shapes_are_rejected_naming_both_shapes():
    with pytest.raises(st.ShapeError, match=r"nodes must have shape \(n, 3\), got \(5, 2\)"):
        st.Beam.from_nodes(_NODES[:, :2], _K, _M)
    with pytest.raises(st.ShapeError, match=r"stiffness must have shape \(6, 6\) or \(2, 6, 6\), got \(5, 5\)"):
        st.Beam.from_nodes(_NODES, _K[:5, :5], _M)
    with pytest.raises(st.ShapeError, match=r"mass must have shape \(6, 6\) or \(2, 6, 6\), got \(3, 6, 6\)"):
        st.Beam.from_nodes(_NODES, _K, np.stack([_M] * 3))
    with pytest.raises(st.ShapeError, match=r"section_e2 must have shape \(3,\) or \(5, 3\), got \(2, 3\)"):
        st.Beam.from_nodes(_NODES, _K, _M, section_e2=np.zeros((2, 3)))
    with pytest.raises(st.ShapeError, match="3-node elements need n_elements\\*2\\+1 nodes, got 4"):
        st.Beam.from_nodes(_NODES[:4], _K, _M)
    with pytest.raises(st.ShapeError, match=r"elements must have shape \(n_elements, 2 or 3\), got \(1, 4\)"):
        st.Beam(_NODES, [[0, 1, 2, 3]], _K, _M)
    with pytest.raises(st.ShapeError, match=r"LumpedMass.offset must have shape \(3,\), got \(2,\)"):
        st.LumpedMass(node=1, mass=1.0, offset=[0.0, 1.0])


def test_bad_loads_are_rejected():
    beam = st.Beam.from_nodes(_NODES, _K, _M)  # 2 three-node elements, 5 nodes
    with pytest.raises(st.ShapeError, match=r"tip_force must have shape \(3,\), got \(2,\)"):
        st.solve_static(beam, tip_force=[1.0, 2.0])
    with pytest.raises(ValueError, match="tip_force contains NaN or inf"):
        st.solve_static(beam, tip_force=[1.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="tip_moment contains NaN or inf"):
        st.solve_static(beam, tip_moment=[np.inf, 0.0, 0.0])
    with pytest.raises(ValueError, match="gravity contains NaN or inf"):
        st.solve_static(beam, gravity=[0.0, 0.0, -np.inf])
    with pytest.raises(ValueError, match="Loads.follower_force contains NaN or inf"):
        st.Loads(follower_force=np.full((5, 3), np.nan))
    with pytest.raises(st.ShapeError, match=r"Loads.distributed_force must have shape \(n, 3\), got \(2, 2\)"):
        st.Loads(distributed_force=np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"Loads.nodal_force has shape \(3, 3\), the beam needs \(5, 3\)"):
        st.solve_static(beam, loads=st.Loads(nodal_force=np.zeros((3, 3))))
    with pytest.raises(ValueError, match=r"Loads.distributed_moment has shape \(5, 3\), the beam needs \(2, 3\)"):
        st.solve_static(beam, loads=st.Loads(distributed_moment=np.zeros((5, 3))))
    with pytest.raises(ValueError, match="n_load_steps must be a positive integer, got 0"):
        st.solve_static(beam, tip_force=[0.0, 0.0, 1.0], n_load_steps=0)


def test_bad_states_are_rejected():
    beam = st.Beam.from_nodes(_NODES, _K, _M)  # 30 dofs
    with pytest.raises(ValueError, match=r"BeamState.q must have shape \(30,\), got \(7,\)"):
        st.BeamState(beam, np.zeros(7))
    with pytest.raises(ValueError, match="n_modes must be a positive integer, got 0"):
        st.modes(beam, None, n_modes=0)
    other = st.Beam.from_nodes(_NODES[:3], _K, _M)
    with pytest.raises(ValueError, match="state belongs to another beam"):
        st.modes(beam, st.BeamState.undeformed(other), n_modes=2)


def test_mismatched_state_and_dof_vectors_are_rejected():
    """A state of another beam, or dof vectors of the wrong length, given to the solvers and the
    assembler (both public) must be named as such, not surface as an IndexError deep inside."""
    beam = st.Beam.from_nodes(_NODES, _K, _M)
    other = st.Beam.from_nodes(_NODES[:3], _K, _M)
    with pytest.raises(ValueError, match="another beam"):
        st.solve_static(beam, tip_force=[0.0, 0.0, 1.0], initial=st.BeamState.undeformed(other))
    asm = st.assembler(beam)
    with pytest.raises(ValueError, match=r"\(30,\)"):
        asm.static(np.zeros(7), None)
    with pytest.raises(ValueError, match=r"\(30,\)"):
        asm.dynamic(np.zeros(30), np.zeros(5), np.zeros(30), None)


@pytest.mark.parametrize(
    "call",
    [
        lambda: st.Beam.uniform(length=1, n_elements=2, EA=1, GA=1, GJ=1, EI_flap=1, EI_edge=1, EI_flp=2),
        lambda: st.Beam.from_nodes(_NODES, _K, _M, elements_nodes=3),
        lambda: st.solve_static(st.Beam.from_nodes(_NODES, _K, _M), tip_forc=[0, 0, 1]),
        lambda: st.Loads(nodal_forces=np.zeros((5, 3))),
        lambda: st.modes(st.Beam.from_nodes(_NODES, _K, _M), None, n_mode=3),
        lambda: st.section_stiffness(1, 1, 1, 1, 1, 1, EI4=2),
        lambda: st.section_mass(1.0, centre=(0, 0)),
        lambda: st.LumpedMass(node=1, mass=1.0, offest=[0, 0, 0]),
    ],
    ids=["Beam.uniform", "Beam.from_nodes", "solve_static", "Loads", "modes", "section_stiffness",
         "section_mass", "LumpedMass"],
)
def test_unknown_keyword_arguments_are_rejected(call):
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        call()


# ----------------------------------------------------------------------------- public helpers
@pytest.mark.parametrize("element_nodes", [2, 3])
def test_shape_functions_interpolate_the_nodes(element_nodes):
    """Lagrange functions: one at their own node and zero at the others, a partition of unity
    whose derivatives sum to zero; the private name of earlier releases is the same function."""
    from structures.beam import _shape_functions

    nodes = np.linspace(-1.0, 1.0, element_nodes)
    n, dn = st.shape_functions(element_nodes, nodes)
    np.testing.assert_allclose(n, np.eye(element_nodes), rtol=0, atol=1e-15)
    xi = np.linspace(-1.0, 1.0, 7)
    n, dn = st.shape_functions(element_nodes, xi)
    np.testing.assert_allclose(n.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dn.sum(axis=1), 0.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(n @ nodes, xi, rtol=0, atol=1e-15)  # isoparametric: x(xi) = xi
    assert st.shape_functions(element_nodes, 0.5)[0].shape == (1, element_nodes)
    assert _shape_functions is st.shape_functions
    with pytest.raises(ValueError, match="elements have 2 or 3 nodes, got 4"):
        st.shape_functions(4, xi)


def test_rotation_functions_are_public_and_consistent():
    """``crv_to_matrix`` and ``matrix_to_crv`` are inverse up to the principal branch, and the
    private module of earlier releases re-exports the same functions."""
    import structures._rotation as old

    rng = np.random.default_rng(3)
    axes = rng.standard_normal((5, 3))
    psi = axes / np.linalg.norm(axes, axis=1, keepdims=True) * np.array([0.0, 1e-3, 1.0, 3.0, 3.1])[:, None]
    rot = st.crv_to_matrix(psi)
    np.testing.assert_allclose(rot @ np.swapaxes(rot, 1, 2), np.broadcast_to(np.eye(3), rot.shape), atol=1e-15)
    np.testing.assert_allclose(st.matrix_to_crv(rot), psi, rtol=0, atol=1e-12)
    long = psi[3] * (1.0 - 2.0 * np.pi / np.linalg.norm(psi[3]))  # the same rotation, |psi| > pi
    np.testing.assert_allclose(st.crv_rescale(long), psi[3], rtol=0, atol=1e-14)
    np.testing.assert_allclose(st.crv_compose(psi[2], np.eye(3)), psi[2], rtol=0, atol=1e-14)
    np.testing.assert_allclose(st.skew(psi[2]) @ psi[4], np.cross(psi[2], psi[4]), rtol=0, atol=1e-15)
    assert (old.crv_to_matrix, old.matrix_to_crv) == (st.crv_to_matrix, st.matrix_to_crv)


def test_singular_tangent_raises_a_specific_error():
    """A tangent with no stiffness (a mechanism) in the sparse eigen-solve is named as singular:
    a ConvergenceError (so a RuntimeError) and a LinAlgError, whichever a caller catches."""
    import scipy.sparse as sp

    n = 700  # above the dense limit: the sparse factorisation meets the singular matrix
    with pytest.raises(st.SingularMatrixError, match=r"tangent stiffness \(700 dofs\) is singular"):
        st.eigenmodes(sp.eye(n), sp.csr_matrix((n, n)), 3)
    assert issubclass(st.SingularMatrixError, st.ConvergenceError)
    assert issubclass(st.SingularMatrixError, RuntimeError)
    assert issubclass(st.SingularMatrixError, np.linalg.LinAlgError)


# ----------------------------------------------------------------------------- strains
@pytest.mark.parametrize("element_nodes", [2, 3])
def test_section_strains_give_the_element_strain_energy(element_nodes):
    """The host strains at the stiffness Gauss points reproduce the CasADi element's strain
    energy, 1/2 sum w eps^T S eps, to round-off, at a large 3D deformation."""
    beam = st.Beam.uniform(length=1.0, n_elements=4, EA=1e4, GA=5e3, GJ=2.0, EI_flap=3.0, EI_edge=7.0,
                           element_nodes=element_nodes)
    state = st.solve_static(beam, tip_force=[0.3, 0.5, 2.0], tip_moment=[1.0, 2.0, 0.5])
    eps = st.section_strains(beam, state.q)
    energy = 0.5 * np.einsum("eg,egi,eij,egj->", beam._gauss["k"]["wds"], eps, beam.stiffness, eps)
    np.testing.assert_allclose(energy, st.mechanical_energy(state)[1], rtol=1e-12)
    np.testing.assert_array_equal(st.section_strains(beam, np.zeros(beam.n_dof)), 0.0)


@pytest.mark.parametrize("element_nodes, order", [(2, 2), (3, 3)])
def test_internal_loads_balance_the_tip_loads_at_large_deflection(element_nodes, order):
    """The stress resultants at points of a cantilever under a tip force and moment against the
    equilibrium of the part outboard of each point in the deformed geometry: the force is the
    tip force (to round-off: no load acts inside the elements), the moment ``M_tip + (x_tip -
    x_s) x P`` converges with the mesh (measured: 2-node 9.3e-4, 2.4e-4, 6.1e-5 at 4, 8, 16
    elements, second order; 3-node 3.5e-5, 4.6e-6, 5.6e-7, third order)."""
    P, M_tip = np.array([0.3, 0.5, 2.0]), np.array([1.0, 2.0, 0.5])
    fractions = np.array([0.0, 0.3, 0.5, 0.83, 1.0])
    errors = []
    for n_elements in (4, 8, 16):
        beam = st.Beam.uniform(length=1.0, n_elements=n_elements, EA=1e4, GA=5e3, GJ=2.0, EI_flap=3.0,
                               EI_edge=7.0, element_nodes=element_nodes)
        state = st.solve_static(beam, tip_force=P, tip_moment=M_tip)
        loads = st.internal_loads(beam, state.q, fractions)
        nodes = beam.nodes + state.q.reshape(-1, 6)[:, :3]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(beam.nodes, axis=0), axis=1))])
        np.testing.assert_allclose(np.linalg.norm(loads[:, :3], axis=1), np.linalg.norm(P), rtol=1e-10)
        worst = 0.0
        for fraction, load in zip(fractions, loads):
            x_s = np.array([np.interp(fraction * arc[-1], arc, nodes[:, k]) for k in range(3)])
            moment = M_tip + np.cross(nodes[-1] - x_s, P)
            worst = max(worst, abs(np.linalg.norm(load[3:]) / np.linalg.norm(moment) - 1))
        errors.append(worst)
    assert errors[-1] < (1e-4 if order == 2 else 1e-6)
    assert errors[0] / errors[1] > 0.8 * 2**order and errors[1] / errors[2] > 0.8 * 2**order


def test_internal_loads_signs_and_bad_input():
    """A small upward tip force on a beam along +y (e2 = -x, e3 = z): the shear along e3 is the
    force, the bending moment about e2 is -(L - s) P (a positive curvature about e2 bends the tip
    down), the tip's moment zero."""
    beam = st.Beam.uniform(length=1.0, n_elements=4, EA=1e6, GA=5e5, GJ=2.0, EI_flap=3.0, EI_edge=7.0,
                           element_nodes=2)
    state = st.solve_static(beam, tip_force=[0.0, 0.0, 1e-3])
    loads = st.internal_loads(beam, state.q, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(loads[:, 2], 1e-3, rtol=1e-6)
    np.testing.assert_allclose(loads[:, 4], [-1e-3, -0.5e-3, 0.0], rtol=1e-5, atol=1e-12)
    assert st.INTERNAL_LOADS[2] == "shear_e3" and st.INTERNAL_LOADS[4] == "bending_e2"
    with pytest.raises(ValueError, match="span_fractions must be in"):
        st.internal_loads(beam, state.q, 1.2)
    with pytest.raises(ValueError, match="q must have shape"):
        st.internal_loads(beam, state.q[:-1], 0.5)


def test_large_axial_strain_warns_and_large_curvature_does_not():
    beam = st.Beam.uniform(length=1.0, n_elements=2, EA=1e4, GA=1e4, GJ=1.0, EI_flap=1.0, EI_edge=1.0)
    with pytest.warns(st.LargeStrainWarning, match=r"axial strain 0\.1 in element \d exceeds STRAIN_LIMIT = 0\.05"):
        st.solve_static(beam, tip_force=[0.0, 1e3, 0.0])
    ok = st.solve_static(beam, tip_force=[0.0, 0.9 * st.STRAIN_LIMIT * 1e4, 0.0])
    assert st.check_strains(beam, ok.q, "here") == pytest.approx(0.9 * st.STRAIN_LIMIT, rel=1e-9)


def test_solver_tolerances_are_checked_up_front():
    beam = st.Beam.uniform(length=1.0, n_elements=2, EA=1e4, GA=1e4, GJ=1.0, EI_flap=1.0, EI_edge=1.0)
    for kwargs, name in [(dict(rtol=0.0), "rtol"), (dict(rtol=-1e-9), "rtol"), (dict(atol=-1.0), "atol"),
                         (dict(max_iter=0), "max_iter"), (dict(min_step=0.0), "min_step")]:
        with pytest.raises(ValueError, match=name):
            st.solve_static(beam, tip_force=[0.0, 0.0, 1.0], **kwargs)
    with pytest.raises(ValueError, match="rtol must be positive"):
        st.GeneralizedAlpha(beam, dt=1e-3, rtol=-1e-9)
    with pytest.raises(ValueError, match="max_iter must be a positive integer"):
        st.GeneralizedAlpha(beam, dt=1e-3, max_iter=0)


def test_centre_of_mass_offset_needs_its_parallel_axis_inertia():
    props = dict(length=1.0, n_elements=2, EA=1e4, GA=1e4, GJ=1.0, EI_flap=1.0, EI_edge=1.0, mass_per_length=0.5)
    with pytest.raises(ValueError, match=r"torsional_inertia = 0\.001 kg m .* at least mass_per_length \* \|cg\|\^2"):
        st.Beam.uniform(**props, torsional_inertia=1e-3, cg=(1.5, 0.0))
    st.Beam.uniform(**props, torsional_inertia=0.5 * 1.5**2, cg=(1.5, 0.0))   # the point mass on a rod: allowed
