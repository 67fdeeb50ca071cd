"""The CasADi tangents against central finite differences of the assembled residuals.

Issue 2: "CasADi tangent against central finite differences of the residual at random deformed
states (relative error below 1e-6), including the follower-load and lumped-mass terms."

The beams are small but general: a curved and twisted reference line, a fully coupled (random
symmetric positive-definite) section stiffness, a sectional mass with its centre offset from the
reference line, and lumped masses with offsets and rotary inertia. The states are random with
rotation vectors of norm 0.2-0.9 rad, inside |psi| < pi where no CRV rescaling happens.

Finite-difference step: h = 1e-6 (m and rad, on a beam of about 1 m). The central difference's
truncation error is ~h^2 |r'''| / 6 ~ 1e-12 |K| and its round-off ~eps |r| / h ~ 1e-10 |K| for
these states, so a relative error above 1e-6 is a wrong tangent, not finite-difference noise.
"""

import numpy as np
import pytest

import structures as st
from _beam_helpers import central_difference, random_state, relative_error

H = 1e-6
RTOL = 1e-6  # issue 2


def _spd(rng, n, scales):
    """Random symmetric positive-definite n x n matrix with diagonal ~ ``scales``."""
    a = rng.standard_normal((n, n))
    d = np.sqrt(scales)
    return d[:, None] * (0.3 * (a @ a.T) / n + np.eye(n)) * d[None, :]


def general_beam(element_nodes: int, seed: int = 7) -> st.Beam:
    """Three elements on a helix-like line with coupled sections and lumped masses.

    The stiffness is soft (EA ~ 2 N, EI ~ 0.03 N m^2) so that the load stiffness of loads of a few
    N is a sizeable part of the tangent and the finite differences of the residual keep their
    round-off far below the load terms being checked.
    """
    rng = np.random.default_rng(seed)
    n_nodes = 3 * (element_nodes - 1) + 1
    s = np.linspace(0.0, 1.0, n_nodes)
    nodes = np.column_stack([0.2 * np.sin(2.0 * s), s, 0.15 * s**2])
    e2 = np.column_stack([-np.cos(0.5 * s), np.zeros_like(s), np.sin(0.5 * s)])  # pre-twisted sections
    stiffness = np.stack([_spd(rng, 6, np.array([2.0, 0.8, 0.9, 0.02, 0.03, 0.05])) for _ in range(3)])
    mass = st.section_mass(1.3, cg=(0.05, -0.02), inertia=(0.02, 0.004, 0.015))
    lumped = [
        st.LumpedMass(node=n_nodes - 1, mass=0.4, offset=[0.02, 0.08, -0.03],
                      inertia=np.array([[2e-3, 1e-4, 0.0], [1e-4, 1e-3, 2e-4], [0.0, 2e-4, 3e-3]])),
        st.LumpedMass(node=n_nodes // 2, mass=0.25, offset=[0.0, -0.05, 0.04], inertia=np.diag([1e-3, 2e-3, 5e-4])),
    ]
    return st.Beam.from_nodes(nodes, stiffness, mass, element_nodes=element_nodes,
                              lumped_masses=lumped, section_e2=e2)


def load_cases(beam: st.Beam, rng: np.random.Generator) -> dict[str, st.Loads]:
    """Every kind of applied load, one case each, plus all of them at once."""
    nn, ne = beam.n_nodes, beam.n_elements
    r = lambda n, scale: scale * rng.standard_normal((n, 3))  # noqa: E731
    cases = {
        "follower nodal force and moment": st.Loads(follower_force=r(nn, 5.0), follower_moment=r(nn, 1.0)),
        "follower distributed force and moment": st.Loads(follower_distributed_force=r(ne, 8.0),
                                                          follower_distributed_moment=r(ne, 2.0)),
        "dead nodal and distributed moments": st.Loads(nodal_moment=r(nn, 1.0), distributed_moment=r(ne, 2.0)),
        "gravity on offset and lumped masses": st.Loads(gravity=[15.0, -20.0, -98.1]),  # a 10 g manoeuvre
    }
    everything = st.Loads(nodal_force=r(nn, 3.0), distributed_force=r(ne, 3.0))
    for loads in cases.values():
        everything = everything + loads
    cases["all loads, dead forces included"] = everything
    return cases


def _static_residual(asm, loads):
    return lambda q: asm.static(q, loads, tangent=False).r


@pytest.mark.parametrize("element_nodes", [2, 3])
def test_internal_tangent_matches_finite_differences(element_nodes):
    beam = general_beam(element_nodes)
    asm = st.assembler(beam)
    rng = np.random.default_rng(100 + element_nodes)
    for _ in range(2):
        q = random_state(beam, rng)
        K = asm.static(q, None).K
        K_fd = central_difference(_static_residual(asm, None), q, asm.free, H)
        assert relative_error(K, K_fd) < RTOL


@pytest.mark.parametrize("element_nodes", [2, 3])
@pytest.mark.parametrize("case", [
    "follower nodal force and moment",
    "follower distributed force and moment",
    "dead nodal and distributed moments",
    "gravity on offset and lumped masses",
    "all loads, dead forces included",
])
def test_load_stiffness_matches_finite_differences(element_nodes, case):
    """The load-dependent part of the tangent on its own, so that it is not hidden under the
    (much larger) internal stiffness: K(q; loads) - K(q; none) against the finite differences of
    r(q; loads) - r(q; none), and the full tangent as well."""
    beam = general_beam(element_nodes)
    asm = st.assembler(beam)
    rng = np.random.default_rng(200 + element_nodes)
    loads = load_cases(beam, rng)[case]
    q = random_state(beam, rng)
    K_full = asm.static(q, loads).K
    K_load = (K_full - asm.static(q, None).K).toarray()
    assert np.abs(K_load).max() > 1e-2 * np.abs(K_full).max()  # the load part is not negligible
    load_residual = lambda x: asm.static(x, loads, tangent=False).r - asm.static(x, None, tangent=False).r  # noqa: E731
    K_load_fd = central_difference(load_residual, q, asm.free, H)
    assert relative_error(K_load, K_load_fd) < RTOL
    assert relative_error(K_full, central_difference(_static_residual(asm, loads), q, asm.free, H)) < RTOL


@pytest.mark.parametrize("element_nodes", [2, 3])
def test_dynamic_tangents_match_finite_differences(element_nodes):
    """K = dr/dq, C = dr/dqd, M = dr/dqdd of the residual with inertia (distributed mass with an
    offset centre, lumped masses with offsets and inertia), with every kind of load applied."""
    beam = general_beam(element_nodes)
    asm = st.assembler(beam)
    rng = np.random.default_rng(300 + element_nodes)
    loads = load_cases(beam, rng)["all loads, dead forces included"]
    q = random_state(beam, rng)
    qd = random_state(beam, rng, u_scale=2.0, psi_norm=(1.0, 3.0))  # m/s, rad/s
    qdd = random_state(beam, rng, u_scale=20.0, psi_norm=(10.0, 30.0))  # m/s^2, rad/s^2
    a = asm.dynamic(q, qd, qdd, loads)
    free = asm.free
    assert relative_error(a.K, central_difference(lambda x: asm.dynamic(x, qd, qdd, loads).r, q, free, H)) < RTOL
    # the residual is quadratic in qd (kinetic energy quadratic in the rates) and linear in qdd, so
    # their central differences have no truncation error: a larger step only cuts the round-off
    h_rate = 1e-3
    assert relative_error(a.C, central_difference(lambda x: asm.dynamic(q, x, qdd, loads).r, qd, free, h_rate)) < RTOL
    assert relative_error(a.M, central_difference(lambda x: asm.dynamic(q, qd, x, loads).r, qdd, free, h_rate)) < RTOL
    # the gyroscopic part is there to be checked: C does not vanish at a nonzero rate
    assert np.abs(a.C.toarray()).max() > 1e-2 * np.abs(a.M.toarray()).max()
    # at rest the dynamic tangent is the static one, and the residual the static residual
    rest = asm.dynamic(q, np.zeros_like(q), np.zeros_like(q), loads)
    static = asm.static(q, loads)
    np.testing.assert_allclose(rest.r, static.r, rtol=0, atol=1e-12 * np.abs(static.r).max())
    assert relative_error(static.K, rest.K.toarray()) < 1e-12


@pytest.mark.parametrize("element_nodes, n_elements", [(2, 8), (3, 8)])
def test_tangent_past_pi_is_finite_and_consistent(element_nodes, n_elements):
    """The full-circle roll: node rotations run from 0 to pi and back (the solver keeps
    |psi| <= pi, so the rotation of 2 pi at the tip is stored as 0), and the elements across the
    seam interpolate unwrapped CRVs. The tangent there must still be finite and exact."""
    beam = st.Beam.uniform(length=1.0, n_elements=n_elements, element_nodes=element_nodes,
                           EA=1e4, GA=1e4, GJ=1.0, EI_flap=1.0, EI_edge=1.0)
    state = st.solve_static(beam, tip_moment=[2 * np.pi, 0, 0])
    asm = st.assembler(beam)
    norms = np.linalg.norm(state.psi, axis=1)
    assert norms.max() > np.pi - 1e-6 and norms.max() <= np.pi + 1e-12  # a node sits on the seam
    assert np.any(asm.wraps(state.q) != 0)  # and some element interpolates across it
    a = asm.static(state.q, state.loads)
    K = a.K.toarray()
    assert np.all(np.isfinite(K))
    assert np.abs(a.r).max() < 1e-8  # an equilibrium (N, N m): the roll of the verification tests
    K_fd = central_difference(_static_residual(asm, state.loads), state.q, asm.free, H)
    assert relative_error(K, K_fd) < RTOL


def test_clamped_mass_rows_are_the_inertia_of_the_reaction():
    """The clamp's reaction in motion (``reactions`` with accelerations) is linear in the
    accelerations with the matrix ``clamped_mass_rows`` (about a deformed state). A beam of
    distributed mass: the Pazy beam's masses are lumped at its nodes, whose inertia at the clamp
    acts on the clamped node alone (zero rows)."""
    beam = st.Beam.uniform(length=1.0, n_elements=8, EA=1e7, GA=1e7, GJ=50.0, EI_flap=100.0,
                           EI_edge=1e4, mass_per_length=0.5, torsional_inertia=1e-3,
                           cg=(0.02, 0.0))
    state = st.solve_static(beam, tip_force=[0.0, 0.0, 5.0])
    asm = st.assembler(beam)
    rows = asm.clamped_mass_rows(state.q)
    free = beam.free_dofs
    zero = np.zeros(beam.n_dof)
    f0, m0 = asm.reactions(state.q, None, zero, zero)
    rng = np.random.default_rng(2)
    qdd = np.zeros(beam.n_dof)
    qdd[free] = rng.standard_normal(free.size)
    f1, m1 = asm.reactions(state.q, None, zero, qdd)
    np.testing.assert_allclose(np.concatenate([f1 - f0, m1 - m0]), rows @ qdd[free], rtol=1e-10,
                               atol=1e-12 * np.abs(rows).max())
    # only the element at the clamp couples: the consistent mass of a quadratic element,
    # m L_e / 30 [[4, 2, -1], [2, 16, 2], [-1, 2, 4]], gives the lateral force at the clamp per
    # acceleration of the element's middle node m L_e / 15 (0.5 kg/m x 0.125 m / 15)
    assert 0 < np.abs(rows).max() < beam.total_mass
    assert rows[2, 2] == pytest.approx(0.5 * 0.125 / 15, rel=1e-9)
    assert rows[2, 6 + 2] == pytest.approx(-0.5 * 0.125 / 30, rel=1e-9)


# ------------------------------------------------------------------ residual-only evaluations
@pytest.mark.parametrize("element_nodes", [2, 3])
def test_residual_only_evaluations_equal_the_tangent_ones(element_nodes):
    """The residual-only functions (a Newton iteration's convergence check, reactions, load
    scales) are built from the same expressions as the tangent ones: the same residual bit for
    bit; their inertia force is ``M qdd`` to round-off. Every kind of load, a deformed state
    with rates (and one past pi, where elements unwrap their CRVs)."""
    beam = general_beam(element_nodes)
    asm = st.assembler(beam)
    rng = np.random.default_rng(500 + element_nodes)
    loads = load_cases(beam, rng)["all loads, dead forces included"]
    loads = loads + st.Loads(generalized=rng.standard_normal(beam.n_dof))
    for psi_norm in ((0.2, 0.9), (2.9, 3.1)):
        q = random_state(beam, rng, psi_norm=psi_norm)
        qd = random_state(beam, rng, u_scale=2.0, psi_norm=(1.0, 3.0))
        qdd = random_state(beam, rng, u_scale=20.0, psi_norm=(10.0, 30.0))
        full = asm.dynamic(q, qd, qdd, loads)
        r, inertia = asm.dynamic_residual(q, qd, qdd, loads)
        np.testing.assert_array_equal(r, full.r)
        np.testing.assert_allclose(inertia, full.M @ qdd[asm.free], rtol=0,
                                   atol=1e-14 * np.abs(full.M @ qdd[asm.free]).max())
        np.testing.assert_array_equal(asm.static(q, loads, tangent=False).r, asm.static(q, loads).r)
    assert np.any(asm.wraps(q) != 0)


def test_assembled_matrices_own_their_structure():
    """K, C, M come out with their own index arrays: changing one in place (scipy's
    ``eliminate_zeros``, ``sort_indices``) leaves the next evaluations as they were."""
    beam = general_beam(2)
    asm = st.assembler(beam)
    rng = np.random.default_rng(11)
    q, qd, qdd = (random_state(beam, rng) for _ in range(3))
    before = asm.dynamic(q, qd, qdd, None)
    changed = asm.dynamic(q, qd, qdd, None)
    changed.M.data[:] = 0.0
    changed.M.eliminate_zeros()
    changed.K.indices[:] = 0
    after = asm.dynamic(q, qd, qdd, None)
    for name in "KCM":
        a, b = getattr(before, name), getattr(after, name)
        np.testing.assert_array_equal(a.indices, b.indices)
        np.testing.assert_array_equal(a.indptr, b.indptr)
        np.testing.assert_array_equal(a.data, b.data)


def test_assembler_pickles_and_serves_other_threads():
    """The CasADi buffers an Assembler evaluates in are per thread and not pickled: a copy
    and a worker thread give the same residual and tangent bit for bit."""
    import pickle
    from concurrent.futures import ThreadPoolExecutor

    beam = general_beam(3)
    asm = st.assembler(beam)
    rng = np.random.default_rng(12)
    q, qd, qdd = (random_state(beam, rng) for _ in range(3))
    ref = asm.dynamic(q, qd, qdd, None)
    copy = pickle.loads(pickle.dumps(asm))
    with ThreadPoolExecutor(max_workers=1) as pool:
        threaded = pool.submit(asm.dynamic, q, qd, qdd, None).result()
    for other in (copy.dynamic(q, qd, qdd, None), threaded):
        np.testing.assert_array_equal(other.r, ref.r)
        np.testing.assert_array_equal(other.K.data, ref.K.data)
        np.testing.assert_array_equal(other.M.data, ref.M.data)


def test_rotation_derivative_against_finite_differences():
    """``dE/dpsi`` per rotation (what the strip Jacobian applies to a strip's vertices) against
    central differences of the rotation matrix, and contracted with a vector it is
    ``rotated_jacobian``. Rotations from near zero (the Taylor branch) to near pi."""
    from structures import crv_to_matrix, rotated_jacobian, rotation_derivative

    rng = np.random.default_rng(21)
    directions = rng.standard_normal((6, 3))
    angles = np.array([1e-3, 0.05, 0.5, 1.5, 2.5, 3.1])
    psi = directions / np.linalg.norm(directions, axis=1, keepdims=True) * angles[:, None]
    D = rotation_derivative(psi)
    h = 1e-6
    for c in range(3):
        step = np.zeros(3)
        step[c] = h
        fd = (crv_to_matrix(psi + step) - crv_to_matrix(psi - step)) / (2 * h)
        np.testing.assert_allclose(D[..., c], fd, rtol=0, atol=1e-9)
    a = rng.standard_normal((6, 3))
    np.testing.assert_allclose(np.einsum("nabc,nb->nac", D, a), rotated_jacobian(psi, a), rtol=0, atol=1e-14)
