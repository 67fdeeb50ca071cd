"""Symbolic element and node equations (CasADi SX), built once per element type and cached.

Every quantity the solvers need comes from three scalar functionals written here once:

- the strain energy ``U(q)`` of an element (Gauss quadrature of ``1/2 eps^T S eps``),
- its kinetic energy ``T(q, qd)`` (``1/2 [V; Omega]^T M_s [V; Omega]``, section velocities in B),
- the virtual work ``W(q; v)`` of the applied loads (dead, follower, gravity) for a virtual
  displacement ``v``.

The residual is ``dU/dq + d/dt(dT/dqd) - dT/dq - dW/dv`` and the tangent stiffness, the
gyroscopic/damping matrix and the mass matrix are its exact Jacobians with respect to ``q``,
``qd`` and ``qdd``. Nothing is differentiated by hand. See ``docs/beam.md`` for the equations.

Degrees of freedom per node are ``[u (3, G frame), psi (3, G frame)]``: the displacement of the
reference line and the CRV of the rotation from the undeformed section frame, ``C_GB = exp(psi) C_GB0``.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import casadi as ca

__all__: list[str] = []

_OPTS = {"cse": True}


def _skew(v):
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def _unskew(a):
    # Axial vector of the antisymmetric part; exact for a skew matrix.
    return 0.5 * ca.vertcat(a[2, 1] - a[1, 2], a[0, 2] - a[2, 0], a[1, 0] - a[0, 1])


def _crv_coefficients(psi):
    """Rodrigues coefficients a = sin t / t, b = (1 - cos t) / t^2, c = (t - sin t) / t^3, t = |psi|.

    A Taylor branch near zero keeps values and all derivatives finite (the exact branch is fed a
    dummy angle there, so neither branch ever produces a NaN).
    """
    t2 = ca.dot(psi, psi)
    small = t2 < 1e-4
    t2s = ca.if_else(small, 1.0, t2)
    th = ca.sqrt(t2s)
    sin_t = ca.sin(th)
    a = ca.if_else(small, 1 - t2 / 6 + t2**2 / 120 - t2**3 / 5040, sin_t / th)
    b = ca.if_else(small, 0.5 - t2 / 24 + t2**2 / 720 - t2**3 / 40320, 2 * ca.sin(th / 2) ** 2 / t2s)
    c = ca.if_else(small, 1 / 6 - t2 / 120 + t2**2 / 5040 - t2**3 / 362880, (th - sin_t) / (th * t2s))
    return a, b, c


def _crv_matrix(psi):
    a, b, _ = _crv_coefficients(psi)
    p = _skew(psi)
    return ca.SX.eye(3) + a * p + b * (p @ p)


@functools.lru_cache(maxsize=None)
def _rotation_functions():
    """Closed forms on CRVs, with E = exp(skew(psi)) and T(psi) its tangent operator.

    - ``rotate(psi, x) = E x``; ``rotate_t(psi, x) = E^T x``;
    - ``material(psi, dpsi) = T dpsi = unskew(E^T dE)``, the material rotation rate;
    - ``spatial(psi, dpsi) = T^T dpsi = unskew(dE E^T)``, the spatial rotation rate.
    """
    psi = ca.SX.sym("psi", 3)
    x = ca.SX.sym("x", 3)
    a, b, c = _crv_coefficients(psi)
    px = ca.cross(psi, x)
    ppx = ca.cross(psi, px)
    rotate = ca.Function("crv_rotate", [psi, x], [x + a * px + b * ppx], _OPTS)
    rotate_t = ca.Function("crv_rotate_t", [psi, x], [x - a * px + b * ppx], _OPTS)
    material = ca.Function("crv_material_rate", [psi, x], [x - b * px + c * ppx], _OPTS)
    spatial = ca.Function("crv_spatial_rate", [psi, x], [x + b * px + c * ppx], _OPTS)
    return rotate, rotate_t, material, spatial


def _mat(col, r, c):
    # numpy side flattens matrices in row-major order; rebuild them row by row
    return ca.vertcat(*[ca.horzcat(*[col[i * c + j] for j in range(c)]) for i in range(r)])


def element_layout(n_nodes: int, n_gk: int, n_gm: int) -> dict[str, int]:
    """Sizes of the per-element data column passed to the element function, in order."""
    return {
        "wrap": n_nodes,
        "Nk": n_nodes * n_gk,
        "dNk": n_nodes * n_gk,
        "wk": n_gk,
        "R0k": 9 * n_gk,
        "x0pk": 3 * n_gk,
        "Nm": n_nodes * n_gm,
        "wm": n_gm,
        "R0m": 9 * n_gm,
        "S": 36,
        "Ms": 36,
        "f_dead": 3,
        "m_dead": 3,
        "f_fol": 3,
        "m_fol": 3,
        "gravity": 3,
    }


def node_layout() -> dict[str, int]:
    """Sizes of the per-node data column passed to the node function, in order."""
    return {
        "R0": 9,
        "mass": 1,
        "offset": 3,
        "inertia": 9,
        "f_dead": 3,
        "m_dead": 3,
        "f_fol": 3,
        "m_fol": 3,
        "gravity": 3,
    }


def _split(data, layout):
    out, i = {}, 0
    for name, size in layout.items():
        out[name] = data[i : i + size]
        i += size
    return out


def _lagrange_terms(r_static, kinetic, q, qd, qdd):
    """Inertia by Lagrange's equations, then all Jacobians; also the inertia force ``M(q) qdd``
    (the part of the residual linear in the accelerations: ``p = dT/dqd = M(q) qd``)."""
    p = ca.gradient(kinetic, qd)
    convective = ca.jtimes(p, q, qd)
    inertia = ca.jtimes(p, qd, qdd)
    r = r_static + convective + inertia - ca.gradient(kinetic, q)
    return r, ca.jacobian(r, q), ca.jacobian(r, qd), ca.jacobian(r, qdd), inertia


class BeamFunctions(NamedTuple):
    """The CasADi functions of one element type (or of a node).

    - ``static(q, data) -> (r, K, U)``
    - ``dynamic(q, qd, qdd, data) -> (r, K, C, M, U, T)``
    - ``static_residual(q, data) -> r``, the same ``r`` as ``static`` without the tangent
    - ``dynamic_residual(q, qd, qdd, data) -> (r, F)``, the same ``r`` as ``dynamic`` and the
      inertia force ``F = M qdd``, without the tangents (a Newton iteration's convergence check)

    The residual-only functions are built from the same expressions, so their ``r`` is the
    tangent functions' ``r`` bit for bit.
    """

    static: ca.Function
    dynamic: ca.Function
    static_residual: ca.Function
    dynamic_residual: ca.Function


def _functions(name: str, q, qd, qdd, data, r_static, k_static, strain_energy, kinetic) -> BeamFunctions:
    r, K, C, M, inertia = _lagrange_terms(r_static, kinetic, q, qd, qdd)
    return BeamFunctions(
        ca.Function(f"{name}_static", [q, data], [r_static, k_static, strain_energy],
                    ["q", "data"], ["r", "K", "U"], _OPTS),
        ca.Function(f"{name}_dynamic", [q, qd, qdd, data], [r, K, C, M, strain_energy, kinetic],
                    ["q", "qd", "qdd", "data"], ["r", "K", "C", "M", "U", "T"], _OPTS),
        ca.Function(f"{name}_static_residual", [q, data], [r_static], ["q", "data"], ["r"], _OPTS),
        ca.Function(f"{name}_dynamic_residual", [q, qd, qdd, data], [r, inertia],
                    ["q", "qd", "qdd", "data"], ["r", "F"], _OPTS),
    )


@functools.lru_cache(maxsize=None)
def element_functions(n_nodes: int, n_gk: int, n_gm: int):
    """CasADi functions of one beam element with ``n_nodes`` nodes.

    ``n_gk`` Gauss points integrate the strain energy (reduced integration, ``n_nodes - 1``, keeps
    the shear-deformable element free of locking) and ``n_gm`` integrate inertia and distributed
    loads. Returns the :class:`BeamFunctions`.
    """
    nd = 6 * n_nodes
    layout = element_layout(n_nodes, n_gk, n_gm)
    q = ca.SX.sym("q", nd)
    qd = ca.SX.sym("qd", nd)
    qdd = ca.SX.sym("qdd", nd)
    v = ca.SX.sym("v", nd)
    data = ca.SX.sym("data", sum(layout.values()))
    d = _split(data, layout)
    rotate, rotate_t, material, spatial = _rotation_functions()

    u = [q[6 * k : 6 * k + 3] for k in range(n_nodes)]
    # Unwrapped nodal CRVs: wrap = +-1 adds one turn so that the element interpolates across
    # the +-pi seam continuously (the nodes themselves keep |psi| <= pi).
    chi = []
    for k in range(n_nodes):
        psi_k = q[6 * k + 3 : 6 * k + 6]
        m = d["wrap"][k]
        chi.append(psi_k + m * 2 * math.pi * psi_k / ca.sqrt(ca.dot(psi_k, psi_k) + (1 - m * m)))
    chi_dot = [ca.jtimes(c, q, qd) for c in chi]
    chi_var = [ca.jtimes(c, q, v) for c in chi]
    S = _mat(d["S"], 6, 6)
    Ms = _mat(d["Ms"], 6, 6)
    first_moment = _unskew(Ms[3:6, 0:3])  # m * cg offset, B frame

    strain_energy = 0
    for g in range(n_gk):
        N = [d["Nk"][k + n_nodes * g] for k in range(n_nodes)]
        dN = [d["dNk"][k + n_nodes * g] for k in range(n_nodes)]
        psi = sum(N[k] * chi[k] for k in range(n_nodes))
        dpsi = sum(dN[k] * chi[k] for k in range(n_nodes))
        du = sum(dN[k] * u[k] for k in range(n_nodes))
        R0 = _mat(d["R0k"][9 * g : 9 * g + 9], 3, 3)
        x0p = d["x0pk"][3 * g : 3 * g + 3]
        gamma = R0.T @ (rotate_t(psi, x0p + du) - x0p)
        kappa = R0.T @ material(psi, dpsi)
        eps = ca.vertcat(gamma, kappa)
        strain_energy += 0.5 * d["wk"][g] * ca.dot(eps, S @ eps)

    kinetic = 0
    work = 0
    for g in range(n_gm):
        N = [d["Nm"][k + n_nodes * g] for k in range(n_nodes)]
        psi = sum(N[k] * chi[k] for k in range(n_nodes))
        psi_dot = sum(N[k] * chi_dot[k] for k in range(n_nodes))
        psi_var = sum(N[k] * chi_var[k] for k in range(n_nodes))
        u_dot = sum(N[k] * qd[6 * k : 6 * k + 3] for k in range(n_nodes))
        u_var = sum(N[k] * v[6 * k : 6 * k + 3] for k in range(n_nodes))
        R0 = _mat(d["R0m"][9 * g : 9 * g + 9], 3, 3)
        w = d["wm"][g]
        vel = ca.vertcat(R0.T @ rotate_t(psi, u_dot), R0.T @ material(psi, psi_dot))
        kinetic += 0.5 * w * ca.dot(vel, Ms @ vel)
        force = d["f_dead"] + rotate(psi, R0 @ d["f_fol"]) + Ms[0, 0] * d["gravity"]
        work += w * ca.dot(force, u_var)
        # gravity acts at the offset centre of mass: a moment (R m xi) x g about the reference line
        lever = rotate(psi, R0 @ first_moment)
        work += w * ca.dot(ca.cross(lever, d["gravity"]), spatial(psi, psi_var))
        work += w * ca.dot(d["m_dead"], spatial(psi, psi_var))
        work += w * ca.dot(d["m_fol"], R0.T @ material(psi, psi_var))

    r_static = ca.gradient(strain_energy, q) - ca.gradient(work, v)
    return _functions(f"beam{n_nodes}", q, qd, qdd, data, r_static, ca.jacobian(r_static, q),
                      strain_energy, kinetic)


@functools.lru_cache(maxsize=None)
def node_functions():
    """CasADi functions of one node: lumped mass (offset, inertia) and nodal loads.

    Returns the :class:`BeamFunctions`, with the outputs of :func:`element_functions` (``U``,
    the strain energy, is zero).
    """
    layout = node_layout()
    q = ca.SX.sym("q", 6)
    qd = ca.SX.sym("qd", 6)
    qdd = ca.SX.sym("qdd", 6)
    v = ca.SX.sym("v", 6)
    data = ca.SX.sym("data", sum(layout.values()))
    d = _split(data, layout)
    rotate, rotate_t, material, spatial = _rotation_functions()
    psi = q[3:6]
    R0 = _mat(d["R0"], 3, 3)
    m = d["mass"]
    offset = d["offset"]
    inertia = _mat(d["inertia"], 3, 3)
    vel_b = R0.T @ rotate_t(psi, qd[0:3])
    omega_b = R0.T @ material(psi, qd[3:6])
    vel_cg = vel_b + ca.cross(omega_b, offset)
    kinetic = 0.5 * m * ca.dot(vel_cg, vel_cg) + 0.5 * ca.dot(omega_b, inertia @ omega_b)
    rot_var = spatial(psi, v[3:6])
    work = ca.dot(d["f_dead"] + rotate(psi, R0 @ d["f_fol"]) + m * d["gravity"], v[0:3])
    work += ca.dot(ca.cross(rotate(psi, R0 @ (m * offset)), d["gravity"]), rot_var)
    work += ca.dot(d["m_dead"], rot_var)
    work += ca.dot(d["m_fol"], R0.T @ material(psi, v[3:6]))
    r_static = -ca.gradient(work, v)
    return _functions("node", q, qd, qdd, data, r_static, ca.jacobian(r_static, q), ca.SX(0), kinetic)
