"""Property-based tests (Hypothesis): invariants that must hold for any geometry, point or state.

* The vortex kernels never return NaN or inf: random small wings (chord, span, taper, sweep,
  dihedral, twist, panel counts, spacing, root on or off the symmetry plane) evaluated at random
  points and at the points where a Biot-Savart segment is singular (the lattice's own ring
  vertices and points on its segments, the steady wake's lines, their mirror images), where the
  vortex-core cut-off must act. The kernels that compute the same thing by different routes
  (the CPU's lane kernels on net segment circulations, the column walk on unit rings) agree there.
* A steady solve of such a wing is finite (circulation, vertex forces, totals, coefficients).
* ``symmetry=True`` is the explicitly mirrored two-surface lattice: the same circulation and
  force on the meshed half.
* CPU results are bit for bit the same on 1, 2 and 3 threads (``AEROWARP_CPU_THREADS``).
* The beam's tangent is the finite-difference Jacobian of its residual at random states, and
  random loads on a small cantilever give a finite equilibrium or a ``ConvergenceError``.

Every test runs with ``derandomize=True`` (the same examples on every run, as CI needs) and no
deadline (Warp and CasADi compile on first use).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as hs
from hypothesis.extra.numpy import arrays

import aerowarp
import structures as st
from aerowarp import _device
from _beam_helpers import cantilever, central_difference, relative_error

MIRROR = np.array([1.0, -1.0, 1.0])


def finite_floats(lo: float, hi: float):
    return hs.floats(lo, hi, allow_nan=False, allow_infinity=False)


# ---------------------------------------------------------------------------- lattices
def wing_grid(m: int, n: int, chord: float, span: float, taper: float, sweep_deg: float,
              dihedral_deg: float, twist_deg: float, root_y: float, cosine: bool) -> np.ndarray:
    """(m + 1, n + 1, 3) vertex grid of a trapezoidal wing from y = ``root_y`` outwards.

    The leading edge runs along the sweep and dihedral angles; each section's chord has length
    ``chord (1 + (taper - 1) eta)`` and is twisted (nose up) by ``twist_deg eta`` about the
    leading edge, eta = 0 at the root and 1 at the tip.
    """
    eta = np.linspace(0.0, 1.0, n + 1)
    if cosine:
        eta = np.sin(0.5 * np.pi * eta)
    xi = np.linspace(0.0, 1.0, m + 1)
    s = span * eta
    le = np.column_stack([s * np.tan(np.radians(sweep_deg)),
                          root_y + s * np.cos(np.radians(dihedral_deg)),
                          s * np.sin(np.radians(dihedral_deg))])
    c = chord * (1.0 + (taper - 1.0) * eta)
    tw = np.radians(twist_deg) * eta
    along = np.column_stack([np.cos(tw), np.zeros_like(tw), -np.sin(tw)]) * c[:, None]
    return le[None, :, :] + xi[:, None, None] * along[None, :, :]


@hs.composite
def wings(draw, max_chord: int = 4, max_span: int = 6, min_span: int = 1):
    """Keyword arguments of :func:`wing_grid`: a small wing of random shape."""
    return dict(
        m=draw(hs.integers(1, max_chord)),
        n=draw(hs.integers(min_span, max_span)),
        chord=draw(finite_floats(0.05, 3.0)),
        span=draw(finite_floats(0.1, 10.0)),
        taper=draw(finite_floats(0.2, 1.5)),
        sweep_deg=draw(finite_floats(-40.0, 50.0)),
        dihedral_deg=draw(finite_floats(-30.0, 30.0)),
        twist_deg=draw(finite_floats(-15.0, 15.0)),
        # on the symmetry plane (its root segments meet their images) or off it
        root_y=draw(hs.one_of(hs.just(0.0), finite_floats(0.01, 1.0))),
        cosine=draw(hs.booleans()),
    )


def singular_points(lattice: aerowarp.Lattice, wake: aerowarp.Wake | None,
                    fractions: np.ndarray) -> np.ndarray:
    """Points where some segment of the lattice (or its wake) is singular: every ring vertex,
    points along every ring segment at the given fractions of its length, the surface vertices
    and collocation points, the wake's vertices and points along its first row's lines, and
    (under symmetry) the mirror images of all of them (the image segments)."""
    out = []
    for rings in lattice.rings + (() if wake is None else wake.vertices):
        out.append(rings.reshape(-1, 3))
        for a, b in ((rings[:, :-1], rings[:, 1:]), (rings[:-1], rings[1:])):   # spanwise, chordwise
            for t in fractions:
                out.append((a + t * (b - a)).reshape(-1, 3))
    out += [g.reshape(-1, 3) for g in lattice.surfaces] + [lattice.collocation]
    points = np.concatenate(out)
    if lattice.symmetry:
        points = np.concatenate([points, points * MIRROR])
    return points


def box_points(lattice: aerowarp.Lattice, unit: np.ndarray) -> np.ndarray:
    """Points (k, 3) of the unit cube ``unit`` mapped to the lattice's bounding box grown by
    half its size on every side."""
    every = np.concatenate([r.reshape(-1, 3) for r in lattice.rings])
    lo, hi = every.min(axis=0), every.max(axis=0)
    pad = 0.5 * (hi - lo).max()
    return lo - pad + unit * (hi - lo + 2 * pad)


def assert_finite(name: str, *values):
    for value in values:
        value = np.asarray(value)
        assert np.all(np.isfinite(value)), f"{name}: {np.count_nonzero(~np.isfinite(value))} non-finite"


EPS = np.finfo(np.float64).eps


def line_speed_bound(points: np.ndarray, lattice: aerowarp.Lattice) -> np.ndarray:
    """(points, rings): the sum over each ring's four segments (and their images under symmetry)
    of 1 / (4 pi h), h the distance of the point from the segment's infinite line (at least the
    core radius): the speed a unit line vortex would induce there.

    It bounds the rounding of a segment's Biot-Savart term: near the line the velocity itself
    grows as 1 / h; on its extension beyond an end the term is the quotient of two quantities
    that vanish with h, and the rounding of the numerator (r0 . (r1/|r1| - r2/|r2|), a
    difference of nearly equal numbers of size |r0|) leaves an absolute error of a few eps / h.
    """
    out = []
    for rings in lattice.rings:
        corners = [rings[:-1, :-1], rings[:-1, 1:], rings[1:, 1:], rings[1:, :-1]]
        total = 0.0
        for k in range(4):
            a = corners[k].reshape(-1, 3)
            b = corners[(k + 1) % 4].reshape(-1, 3)
            for x in ((points, points * MIRROR) if lattice.symmetry else (points,)):
                r0 = b - a                                              # (rings, 3)
                r1 = x[:, None, :] - a[None]                            # (points, rings, 3)
                h = np.linalg.norm(np.cross(r1, r0), axis=2) / np.linalg.norm(r0, axis=1)
                total = total + 1.0 / (4 * np.pi * np.maximum(h, lattice.core_radius))
        out.append(total)
    return np.concatenate(out, axis=1)


#: Two routes to the same velocity agree to this many eps bounds (``line_speed_bound``): each
#: term is a few operations (a few eps of rounding each) on both routes.
ROUTES_AGREE = 64.0


# the fractions along a segment where points sit on it: its ends, its middle, and drawn ones
fractions_along = hs.lists(finite_floats(0.0, 1.0), min_size=1, max_size=3).map(
    lambda drawn: np.array([0.0, 0.5, 1.0] + drawn))


@settings(max_examples=100, deadline=None, derandomize=True)
@given(wing=wings(), symmetry=hs.booleans(), fractions=fractions_along,
       unit=arrays(np.float64, (12, 3), elements=finite_floats(0.0, 1.0)),
       seed=hs.integers(0, 2**32 - 1))
def test_kernels_are_finite_everywhere_and_agree(wing, symmetry, fractions, unit, seed):
    """Induced velocities and influence matrices at random points and on the lattice's own
    segments and vertices are finite; and the three routes to them agree: the segment kernel on
    net circulations (``induced_velocity``) is the velocity AIC times the circulation, and the
    normal-wash AIC is the velocity AIC dotted with the normals.

    Tolerance: the routes evaluate each segment's term by different arithmetic (one folds the
    inverse lengths into one division, the other does not), sum the terms in different orders,
    and one forms a shared segment's net circulation before the product, the other after it. So
    they agree to a few eps of the size of the terms, which ``line_speed_bound`` bounds (near a
    segment's line, and on its extension where the term is an ill-conditioned 0/0); 64 of it is
    ten times the largest seen over 400 examples (4.5), while a cut-off that acts on one route
    and not the other leaves a term of the size of the bound itself (1 / eps of it).
    """
    lattice = aerowarp.Lattice.from_grid(wing_grid(**wing), symmetry=symmetry)
    rng = np.random.default_rng(seed)
    gamma = rng.standard_normal(lattice.n_panels)
    points = np.concatenate([singular_points(lattice, None, fractions), box_points(lattice, unit)])
    normals = rng.standard_normal(points.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)

    v = aerowarp.induced_velocity(lattice, gamma, points)
    V = aerowarp.velocity_matrix(points, lattice.rings, symmetry, lattice.core_radius)
    A = aerowarp.normalwash_matrix(points, normals, lattice.rings, symmetry, lattice.core_radius)
    aic = aerowarp.bound_aic(lattice)
    assert_finite("induced velocity", v)
    assert_finite("velocity matrix", V)
    assert_finite("normal-wash matrix", A)
    assert_finite("bound AIC", aic)
    assert aic.shape == (lattice.n_panels,) * 2

    # the rounding bound of every ring at every point (see line_speed_bound)
    bound = line_speed_bound(points, lattice)                           # (points, rings)
    err = np.linalg.norm(v - np.einsum("prk,r->pk", V, gamma), axis=1)
    ratio = err / (EPS * (bound @ np.abs(gamma)))
    assert ratio.max() <= ROUTES_AGREE, f"induced velocity off by {ratio.max():.3g} eps bounds"
    ratio = np.abs(A - np.einsum("prk,pk->pr", V, normals)) / (EPS * bound)
    assert ratio.max() <= ROUTES_AGREE, f"normal-wash off by {ratio.max():.3g} eps bounds"

    # with the steady wake: its lines and vertices are singular points too
    solution = aerowarp.solve_steady(lattice, 10.0, 5.0, 1.225)
    on_wake = singular_points(lattice, solution.wake, fractions)
    assert_finite("induced velocity with the wake",
                  aerowarp.induced_velocity(lattice, solution.gamma, on_wake, wake=solution.wake))
    assert_finite("wake AIC", aerowarp.wake_aic(lattice, solution.wake))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(wing=wings(), symmetry=hs.booleans(), velocity=finite_floats(0.1, 300.0),
       alpha=finite_floats(-12.0, 12.0), density=finite_floats(0.01, 2.0),
       core=hs.sampled_from([1e-9, 1e-6, 1e-3]))
def test_steady_solution_is_finite(wing, symmetry, velocity, alpha, density, core):
    lattice = aerowarp.Lattice.from_grid(wing_grid(**wing), symmetry=symmetry, core_radius=core)
    s = aerowarp.solve_steady(lattice, velocity, alpha, density, moment_point=(0.1, 0.2, 0.0))
    assert_finite("steady solution", s.gamma, s.force, s.moment, s.lift, s.drag, s.CL,
                  s.CD_induced, s.CM, *s.vertex_forces, *s.wake.gamma)
    np.testing.assert_allclose(sum(f.sum(axis=(0, 1)) for f in s.vertex_forces), s.force,
                               rtol=1e-12, atol=1e-12 * np.abs(s.force).max())


# ---------------------------------------------------------------------------- symmetry
@settings(max_examples=60, deadline=None, derandomize=True)
@given(wing=wings(max_span=5), alpha=finite_floats(-12.0, 12.0))
def test_symmetry_plane_is_the_mirrored_lattice(wing, alpha):
    """A wing with ``symmetry=True`` has the circulation and the force of the meshed half of the
    explicitly mirrored two-surface lattice with ``symmetry=False``.

    Where the root lies on the plane, the explicit lattice has two coincident chordwise root
    lines with opposite circulation, which induce nothing together but each carry a
    Kutta-Joukowski force, rho Gamma V x l (opposite on the two halves, a side force in the
    main); with image vortices there is one line with no net circulation and no force. The
    meshed half's force is compared with that split off.

    Tolerance 1e-10 of Gamma / (V c_mean) and F / (q S): the two systems differ in size and
    ordering, and the image rings' influence is computed at the mirrored point rather than from
    mirrored vertices, a few ulps per entry; through the LU solve of these small, well
    conditioned systems (condition numbers of 10-1000) that is below 1e-12, and the far ends of
    the horseshoe wakes (at FAR_WAKE_FACTOR lattice sizes, which the image doubles) change the
    velocity on the wing by ~1e-12. Observed: below 1e-13.
    """
    velocity, density = 20.0, 1.2
    grid = wing_grid(**wing)
    half = aerowarp.solve_steady(aerowarp.Lattice.from_grid(grid, symmetry=True), velocity,
                                 alpha, density)
    # the image surface: y mirrored and the spanwise order reversed, so that its normals (from
    # the diagonals' cross product) are the mirror images of the meshed surface's and its rings
    # turn the way image rings do: the same circulation makes the image flow
    image = (grid * MIRROR)[:, ::-1]
    both = aerowarp.solve_steady(aerowarp.Lattice.from_grid((image, grid)), velocity, alpha,
                                 density)
    m, n = grid.shape[0] - 1, grid.shape[1] - 1
    g_image, g_meshed = both.gamma[:m * n], both.gamma[m * n:]
    area = half.lattice.planform_area
    gamma_scale = velocity * area / wing["span"]
    np.testing.assert_allclose(g_meshed, half.gamma, rtol=0, atol=1e-10 * gamma_scale)
    np.testing.assert_allclose(g_image.reshape(m, n)[:, ::-1].ravel(), half.gamma, rtol=0,
                               atol=1e-10 * gamma_scale)

    force = both.vertex_forces[1].sum(axis=(0, 1))
    if wing["root_y"] == 0.0:
        # the meshed half's root line, ring vertex (i + 1, 0) -> (i, 0), carries ring (i, 0)'s
        # circulation; the local velocity at its middle (the coincident image line is inside
        # the core there)
        rings = both.lattice.rings[1]
        a, b = rings[1:, 0], rings[:-1, 0]
        local = aerowarp.free_stream(velocity, alpha) + aerowarp.induced_velocity(
            both.lattice, both.gamma, 0.5 * (a + b), wake=both.wake)
        force = force - (density * g_meshed.reshape(m, n)[:, :1] * np.cross(local, b - a)).sum(axis=0)
    q_s = 0.5 * density * velocity**2 * area
    np.testing.assert_allclose(force, half.force, rtol=0, atol=1e-10 * q_s)


# ---------------------------------------------------------------------------- threads
def _thread_results(lattice: aerowarp.Lattice, points: np.ndarray, gamma: np.ndarray) -> dict:
    solution = aerowarp.solve_steady(lattice, 30.0, 4.0, 1.225)
    return {
        "bound AIC": aerowarp.bound_aic(lattice),
        "velocity matrix": aerowarp.velocity_matrix(points, lattice.rings, lattice.symmetry,
                                                    lattice.core_radius),
        "induced velocity": aerowarp.induced_velocity(lattice, gamma, points),
        "induced velocity with the wake": aerowarp.induced_velocity(
            lattice, solution.gamma, points, wake=solution.wake),
        "steady circulation": solution.gamma,
        "steady vertex forces": np.stack(solution.vertex_forces),
        "steady force": solution.force,
    }


@settings(max_examples=4, deadline=None, derandomize=True)
@given(wing=wings(max_span=40, min_span=32).map(lambda w: {**w, "m": 6}),
       symmetry=hs.booleans(), seed=hs.integers(0, 2**32 - 1))
def test_cpu_results_do_not_depend_on_the_thread_count(wing, symmetry, seed):
    """Influence matrices, induced velocities and a steady solve on 1, 2 and 3 CPU threads are
    the same bit for bit: every chunk of ``launch_split`` writes its own rows with the same
    arithmetic. The lattice (6 x 32-40 panels, 320+ target points) is large enough that the
    work really is split in three (``launch_split`` splits only with at least 2 min_rows rows,
    the lane kernels' rows being groups of 8 points, 4 under symmetry): checked on the
    executor each kernel's chunks are submitted to."""
    lattice = aerowarp.Lattice.from_grid(wing_grid(**wing), symmetry=symmetry)
    rng = np.random.default_rng(seed)
    points = np.concatenate([lattice.collocation, box_points(lattice, rng.random((130, 3)))])
    gamma = rng.standard_normal(lattice.n_panels)
    results, split = {}, {}
    launch, executor = _device.launch_split, _device._executor
    for threads in (1, 2, 3):
        kernel, used = [None], set()

        def spy_launch(k, *args, kernel=kernel, **kwargs):
            kernel[0] = k.key
            return launch(k, *args, **kwargs)

        def spy_executor(n, kernel=kernel, used=used):
            used.add((kernel[0], n))
            return executor(n)

        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("AEROWARP_CPU_THREADS", str(threads))
            mp.setattr(_device, "launch_split", spy_launch)
            mp.setattr(_device, "_executor", spy_executor)
            assert aerowarp.cpu_threads() == threads
            results[threads] = _thread_results(lattice, points, gamma)
        split[threads] = used
    # every split kernel (the normal-wash AIC's, the velocity AIC's, the induced velocity's)
    # took all the threads
    assert split[1] == set()
    for threads in (2, 3):
        assert {n for _, n in split[threads]} == {threads}, split
        assert len({k for k, _ in split[threads]}) >= 3, split
    for threads in (2, 3):
        for name, reference in results[1].items():
            np.testing.assert_array_equal(results[threads][name], reference,
                                          err_msg=f"{name} on {threads} threads")


# ---------------------------------------------------------------------------- the beam
_BEAMS: dict = {}


def small_cantilever(element_nodes: int) -> st.Beam:
    """The 1 m cantilever of _beam_helpers, 3 two-node or 2 three-node elements, built once per
    run (the assembler is cached on the beam, and building it compiles its functions)."""
    if element_nodes not in _BEAMS:
        _BEAMS[element_nodes] = cantilever(3 if element_nodes == 2 else 2, element_nodes)
    return _BEAMS[element_nodes]


# rotation angles from none through the small-angle branch of the CRV maps to near pi (a
# finite-difference step never crosses pi)
rotation_angles = hs.one_of(hs.just(0.0), finite_floats(1e-9, 1e-3), finite_floats(1e-3, 3.0))


@hs.composite
def beam_states(draw, beam: st.Beam):
    """Dofs (n_dof,) of ``beam``: displacements up to 0.2 m and rotations of random axis and
    angle at every node but the clamped one."""
    nn = beam.n_nodes
    u = draw(arrays(np.float64, (nn, 3), elements=finite_floats(-0.2, 0.2)))
    axis = draw(arrays(np.float64, (nn, 3), elements=finite_floats(-1.0, 1.0)))
    angle = draw(arrays(np.float64, (nn,), elements=rotation_angles))
    size = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.where(size > 1e-3, axis / np.maximum(size, 1e-3), [1.0, 0.0, 0.0])
    q = np.concatenate([u, axis * angle[:, None]], axis=1)
    q[beam.clamped_node] = 0.0
    return q.ravel()


#: Finite-difference step and tolerance of tests/test_beam_tangents.py (its docstring gives the
#: error budget: truncation ~1e-12 |K|, round-off ~1e-10 |K|; here |r| ~ EA 0.2 at most).
H = 1e-6
RTOL = 1e-6


def _check_tangent(beam: st.Beam, q: np.ndarray, loads):
    asm = st.assembler(beam)
    # the CRV unwrapping of an element (asm.wraps) is a choice between turns that jumps where two
    # are equally near: a finite difference across that jump is no derivative
    wraps = asm.wraps(q)
    for j in asm.free:
        for sign in (1.0, -1.0):
            x = q.copy()
            x[j] += sign * H
            assume(np.array_equal(asm.wraps(x), wraps))
    K = asm.static(q, loads).K
    assert np.all(np.isfinite(K.data))
    K_fd = central_difference(lambda x: asm.static(x, loads, tangent=False).r, q, asm.free, H)
    assert relative_error(K, K_fd) < RTOL


@pytest.mark.parametrize("element_nodes", [2, 3])
@settings(max_examples=25, deadline=None, derandomize=True)
@given(data=hs.data())
def test_internal_tangent_matches_finite_differences(element_nodes, data):
    beam = small_cantilever(element_nodes)
    _check_tangent(beam, data.draw(beam_states(beam)), None)


@pytest.mark.parametrize("element_nodes", [2, 3])
@settings(max_examples=15, deadline=None, derandomize=True)
@given(data=hs.data(), force=arrays(np.float64, (3,), elements=finite_floats(-20.0, 20.0)),
       moment=arrays(np.float64, (3,), elements=finite_floats(-5.0, 5.0)))
def test_tangent_with_follower_tip_loads_matches_finite_differences(element_nodes, data, force,
                                                                    moment):
    """The follower loads' stiffness (they turn with the tip section) on top of the internal one."""
    beam = small_cantilever(element_nodes)
    loads = st.Loads.at_node(beam, beam.tip_node, force=force, moment=moment, follower=True)
    _check_tangent(beam, data.draw(beam_states(beam)), loads)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(element_nodes=hs.sampled_from([2, 3]),
       force=arrays(np.float64, (3,), elements=finite_floats(-40.0, 40.0)),
       moment=arrays(np.float64, (3,), elements=finite_floats(-15.0, 15.0)),
       follower=hs.booleans(),
       distributed=arrays(np.float64, (3,), elements=finite_floats(-30.0, 30.0)))
def test_random_loads_give_an_equilibrium_or_a_clean_error(element_nodes, force, moment,
                                                           follower, distributed):
    """Tip forces up to 40 N (P L^2 / EI up to 13 on the flap axis), tip moments up to 15 N m
    (M L / EI up to 5 rad of bending, past a full turn in torsion), dead or follower, and a
    uniform dead distributed force: the static solve returns a finite equilibrium (its residual
    within the solver's tolerance, its CRVs within pi) or raises ``ConvergenceError``."""
    beam = small_cantilever(element_nodes)
    loads = st.Loads(distributed_force=np.tile(distributed, (beam.n_elements, 1)))
    try:
        state = st.solve_static(beam, tip_force=force, tip_moment=moment, follower=follower,
                                loads=loads)
    except st.ConvergenceError as err:
        assert "static solve failed" in str(err)
        return
    assert np.all(np.isfinite(state.q))
    assert np.linalg.norm(state.psi, axis=1).max() <= np.pi + 1e-12
    asm = st.assembler(beam)
    scale = np.abs(asm.static(np.zeros(beam.n_dof), state.loads, tangent=False).r).max()
    residual = np.abs(asm.static(state.q, state.loads, tangent=False).r).max()
    # the solver's tolerance: 1e-10 (1 + scale) and a round-off floor of 1e-13 EA
    assert residual <= 1e-10 * (1.0 + scale) + 1e-13 * 1e4 + 1e-12
