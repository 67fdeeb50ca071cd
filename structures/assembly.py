"""Global residual and sparse tangent matrices of a beam, from the mapped CasADi functions.

An :class:`Assembler` is made once per beam (``assembler(beam)`` caches it on the beam): it holds
the element and node functions mapped over the beam, the constant quadrature data, and the
sparsity pattern of the free degrees of freedom. Evaluations only fill in the changing columns
(CRV unwrapping, loads) and scatter the element blocks with one ``bincount``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._element import element_functions, element_layout, node_functions, node_layout
from ._jit import compiled
from .beam import Beam
from .exceptions import ShapeError
from .loads import Loads

__all__ = ["Assembler", "assembler", "Assembled"]


@dataclass(frozen=True)
class Assembled:
    """Residual and tangents on the free degrees of freedom.

    ``r`` (n_free,); ``K``, ``C``, ``M`` sparse CSR (n_free, n_free) or None when not asked for;
    ``strain_energy`` and ``kinetic_energy`` in J.
    """

    r: np.ndarray
    K: sp.csr_matrix | None = None
    C: sp.csr_matrix | None = None
    M: sp.csr_matrix | None = None
    strain_energy: float = 0.0
    kinetic_energy: float = 0.0


@functools.lru_cache(maxsize=None)
def compiled_element_functions(n_nodes: int, n_gk: int, n_gm: int):
    """The element functions, natively compiled where possible (see structures._jit)."""
    return tuple(compiled(f) for f in element_functions(n_nodes, n_gk, n_gm))


@functools.lru_cache(maxsize=None)
def compiled_node_functions():
    return tuple(compiled(f) for f in node_functions())


class _Pattern:
    """Scatter of dense blocks (n_blocks, nd, nd) at dof lists (n_blocks, nd) into CSR on free dofs."""

    def __init__(self, dof_lists: list[np.ndarray], free_map: np.ndarray, n_free: int):
        rows, cols = [], []
        for dofs in dof_lists:
            rows.append(np.repeat(dofs, dofs.shape[1], axis=1).ravel())
            cols.append(np.tile(dofs, (1, dofs.shape[1])).ravel())
        rows, cols = free_map[np.concatenate(rows)], free_map[np.concatenate(cols)]
        self.keep = (rows >= 0) & (cols >= 0)
        keys = rows[self.keep].astype(np.int64) * n_free + cols[self.keep]
        unique, self.inverse = np.unique(keys, return_inverse=True)
        self.indices = (unique % n_free).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(unique // n_free, minlength=n_free))])
        self.nnz = unique.size
        self.n_free = n_free

    def matrix(self, blocks: list[np.ndarray]) -> sp.csr_matrix:
        values = np.concatenate([b.ravel() for b in blocks])[self.keep]
        data = np.bincount(self.inverse, weights=values, minlength=self.nnz)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n_free, self.n_free))


def _row_slices(layout: dict[str, int]) -> tuple[dict[str, slice], int]:
    """Row slices of each named block of a data column, and the column's length."""
    rows, start = {}, 0
    for name, size in layout.items():
        rows[name] = slice(start, start + size)
        start += size
    return rows, start


def _blocks(dm, n_blocks: int, nd: int) -> np.ndarray:
    """Mapped CasADi matrix output (nd, nd * n) -> (n, nd, nd)."""
    return np.asarray(dm).reshape(nd, n_blocks, nd).transpose(1, 0, 2)


class Assembler:
    """Evaluates a beam's residual and tangents. Build with :func:`assembler`."""

    def __init__(self, beam: Beam):
        self.beam = beam
        k = beam.element_nodes
        g = beam._gauss
        self.n_gk, self.n_gm = g["n_gk"], g["n_gm"]
        static, dynamic = compiled_element_functions(k, self.n_gk, self.n_gm)
        nstatic, ndynamic = compiled_node_functions()
        n_el, n_nodes = beam.n_elements, beam.n_nodes
        self._el_static, self._el_dynamic = static.map(n_el), dynamic.map(n_el)
        self._nd_static, self._nd_dynamic = nstatic.map(n_nodes), ndynamic.map(n_nodes)
        self.nd = 6 * k

        self._el_rows, n_rows = _row_slices(element_layout(k, self.n_gk, self.n_gm))
        data = np.zeros((n_rows, n_el))
        put = lambda name, arr: data.__setitem__(self._el_rows[name], arr.reshape(n_el, -1).T)  # noqa: E731
        put("Nk", g["k"]["N"])
        put("dNk", g["k"]["dNds"])
        put("wk", g["k"]["wds"])
        put("R0k", g["k"]["R0"])
        put("x0pk", g["k"]["x0p"])
        put("Nm", g["m"]["N"])
        put("wm", g["m"]["wds"])
        put("R0m", g["m"]["R0"])
        put("S", beam.stiffness)
        put("Ms", beam.mass)
        self._el_data = data

        self._nd_rows, n_rows = _row_slices(node_layout())
        ndata = np.zeros((n_rows, n_nodes))
        nm = beam.node_masses
        ndata[self._nd_rows["R0"]] = beam.frames.reshape(n_nodes, 9).T
        ndata[self._nd_rows["mass"]] = nm["mass"][None, :]
        ndata[self._nd_rows["offset"]] = nm["offset"].T
        ndata[self._nd_rows["inertia"]] = nm["inertia"].reshape(n_nodes, 9).T
        self._nd_data = ndata

        self.element_dofs = (6 * beam.elements[:, :, None] + np.arange(6)).reshape(n_el, -1)
        self.node_dofs = 6 * np.arange(n_nodes)[:, None] + np.arange(6)
        self.free = beam.free_dofs
        free_map = -np.ones(beam.n_dof, dtype=int)
        free_map[self.free] = np.arange(self.free.size)
        self._free_map = free_map
        self.pattern = _Pattern([self.element_dofs, self.node_dofs], free_map, self.free.size)

    # ------------------------------------------------------------------ helpers
    def wraps(self, q: np.ndarray) -> np.ndarray:
        """Per element and node, the number of turns (-1, 0, 1) that makes its CRVs continuous."""
        psi = q.reshape(-1, 6)[:, 3:][self.beam.elements]  # (n_el, k, 3)
        norm = np.linalg.norm(psi, axis=2, keepdims=True)
        unit = np.divide(psi, norm, out=np.zeros_like(psi), where=norm > 1e-12)
        candidates = psi[None] + np.array([-1.0, 0.0, 1.0])[:, None, None, None] * 2 * np.pi * unit[None]
        dist = np.linalg.norm(candidates - psi[None, :, :1, :], axis=3)
        wrap = np.argmin(dist, axis=0) - 1.0
        wrap[:, 0] = 0.0
        wrap[norm[..., 0] <= 1e-12] = 0.0
        return wrap

    def _check(self, **vectors) -> None:
        n = self.beam.n_dof
        for name, v in vectors.items():
            if np.shape(v) != (n,):
                raise ShapeError(f"{name} must have shape ({n},), got {np.shape(v)}")

    def _element_data(self, q: np.ndarray, loads: dict) -> np.ndarray:
        data = self._el_data.copy()
        rows = self._el_rows
        data[rows["wrap"]] = self.wraps(q).T
        data[rows["f_dead"]] = loads["distributed_force"].T
        data[rows["m_dead"]] = loads["distributed_moment"].T
        data[rows["f_fol"]] = loads["follower_distributed_force"].T
        data[rows["m_fol"]] = loads["follower_distributed_moment"].T
        data[rows["gravity"]] = loads["gravity"][:, None]
        return data

    def _node_data(self, loads: dict) -> np.ndarray:
        data = self._nd_data.copy()
        rows = self._nd_rows
        data[rows["f_dead"]] = loads["nodal_force"].T
        data[rows["m_dead"]] = loads["nodal_moment"].T
        data[rows["f_fol"]] = loads["follower_force"].T
        data[rows["m_fol"]] = loads["follower_moment"].T
        data[rows["gravity"]] = loads["gravity"][:, None]
        return data

    def _full_vector(self, el_r, nd_r, loads: dict) -> np.ndarray:
        r = np.zeros(self.beam.n_dof)
        np.add.at(r, self.element_dofs.T, np.asarray(el_r))
        r += np.asarray(nd_r).T.ravel()
        return r - loads["generalized"]

    # ------------------------------------------------------------------ evaluations
    def static(self, q: np.ndarray, loads: Loads | None, tangent: bool = True) -> Assembled:
        """Residual (internal minus applied forces) and tangent stiffness at ``q`` (n_dof,)."""
        self._check(q=q)
        res = (loads or Loads()).resolved(self.beam)
        el = self._el_static(q[self.element_dofs].T, self._element_data(q, res))
        nd = self._nd_static(q.reshape(-1, 6).T, self._node_data(res))
        r = self._full_vector(el[0], nd[0], res)[self.free]
        K = None
        if tangent:
            K = self.pattern.matrix([_blocks(el[1], self.beam.n_elements, self.nd),
                                     _blocks(nd[1], self.beam.n_nodes, 6)])
        return Assembled(r, K, strain_energy=float(np.sum(np.asarray(el[2]))))

    def dynamic(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, loads: Loads | None) -> Assembled:
        """Residual with inertia, and K = dr/dq, C = dr/dqd, M = dr/dqdd at (q, qd, qdd)."""
        res = (loads or Loads()).resolved(self.beam)
        el, nd = self._evaluate_dynamic(q, qd, qdd, res)
        n_el, n_n = self.beam.n_elements, self.beam.n_nodes
        mats = [self.pattern.matrix([_blocks(el[i], n_el, self.nd), _blocks(nd[i], n_n, 6)]) for i in (1, 2, 3)]
        return Assembled(
            self._full_vector(el[0], nd[0], res)[self.free], *mats,
            strain_energy=float(np.sum(np.asarray(el[4]))),
            kinetic_energy=float(np.sum(np.asarray(el[5])) + np.sum(np.asarray(nd[5]))),
        )

    def _evaluate_dynamic(self, q, qd, qdd, res: dict):
        """The mapped element and node functions with inertia at (q, qd, qdd)."""
        self._check(q=q, qd=qd, qdd=qdd)
        ed = self.element_dofs.T
        el = self._el_dynamic(q[ed], qd[ed], qdd[ed], self._element_data(q, res))
        nq = lambda x: x.reshape(-1, 6).T  # noqa: E731
        return el, self._nd_dynamic(nq(q), nq(qd), nq(qdd), self._node_data(res))

    def clamped_rows(self, q: np.ndarray, loads: Loads | None) -> np.ndarray:
        """d(residual at the clamped node)/d(free dofs) at ``q``: (6, n_free).

        The linearised reaction: the clamp's force and moment change by this matrix times the
        free dofs' change (elements only: the node terms of the clamped node act on it alone).
        """
        self._check(q=q)
        res = (loads or Loads()).resolved(self.beam)
        el = self._el_static(q[self.element_dofs].T, self._element_data(q, res))
        return self._root_rows(_blocks(el[1], self.beam.n_elements, self.nd))

    def clamped_mass_rows(self, q: np.ndarray) -> np.ndarray:
        """d(residual at the clamped node)/d(free accelerations) at ``q`` (at rest): (6, n_free).

        The inertia part of the linearised reaction: the consistent mass coupling of the
        elements at the clamp (the lumped masses at the clamped node act on it alone).
        """
        zero = np.zeros(self.beam.n_dof)
        el, _ = self._evaluate_dynamic(q, zero, zero, Loads().resolved(self.beam))
        return self._root_rows(_blocks(el[3], self.beam.n_elements, self.nd))

    def _root_rows(self, blocks) -> np.ndarray:
        root = 6 * self.beam.clamped_node + np.arange(6)
        rows = np.zeros((6, self.beam.n_dof))
        for e in np.flatnonzero(np.isin(self.element_dofs, root).any(axis=1)):
            dofs = self.element_dofs[e]
            local = [np.flatnonzero(dofs == r)[0] for r in root]
            np.add.at(rows, (slice(None), dofs), blocks[e][local])
        return rows[:, self.free]

    def reactions(self, q: np.ndarray, loads: Loads | None, qd: np.ndarray | None = None,
                  qdd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and moment (N m) the clamp exerts on the beam at ``q``, G frame.

        The clamped node's residual: internal minus applied forces there, which the support
        balances; the moment is about the clamped node (its CRV is zero, so the generalised force
        is the moment itself). In motion, with the rates ``qd`` and ``qdd``, the residual
        includes the inertia forces of the elements at the clamp.
        """
        res = (loads or Loads()).resolved(self.beam)
        if qd is None and qdd is None:
            el = self._el_static(q[self.element_dofs].T, self._element_data(q, res))
            nd = self._nd_static(q.reshape(-1, 6).T, self._node_data(res))
        else:
            zero = np.zeros(self.beam.n_dof)
            el, nd = self._evaluate_dynamic(q, zero if qd is None else qd,
                                            zero if qdd is None else qdd, res)
        r = self._full_vector(el[0], nd[0], res)
        root = 6 * self.beam.clamped_node
        return r[root:root + 3].copy(), r[root + 3:root + 6].copy()

    def full(self, x_free: np.ndarray) -> np.ndarray:
        """Free-dof vector (n_free,) -> full (n_dof,) with zeros at the clamped node."""
        out = np.zeros(self.beam.n_dof)
        out[self.free] = x_free
        return out


def assembler(beam: Beam) -> Assembler:
    """The (cached) Assembler of ``beam``."""
    cached = beam.__dict__.get("_assembler")
    if cached is None:
        cached = Assembler(beam)
        beam.__dict__["_assembler"] = cached
    return cached
