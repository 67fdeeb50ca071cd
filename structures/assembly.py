"""Global residual and sparse tangent matrices of a beam, from the mapped CasADi functions.

An :class:`Assembler` is made once per beam (``assembler(beam)`` caches it on the beam): it holds
the element and node functions mapped over the beam, the constant quadrature data, and the
sparsity pattern of the free degrees of freedom. Evaluations only fill in the changing columns
(CRV unwrapping, loads) of arrays bound to the CasADi functions once (``Function.buffer``, no
argument conversion per call) and scatter the element blocks' nonzeros with one ``bincount``.
The residual-only functions serve the evaluations that need no tangent (the iterations of the
dynamics' modified Newton that keep their matrix, reactions, load scales).
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ._element import BeamFunctions, element_functions, element_layout, node_functions, node_layout
from ._jit import compiled
from .beam import Beam
from .exceptions import EvaluationError, ShapeError
from .loads import Loads
from .strains import element_turns

__all__ = ["Assembler", "assembler", "Assembled"]


@dataclass(frozen=True)
class Assembled:
    """Residual and tangents on the free degrees of freedom.

    Attributes
    ----------
    r : (n_free,) ndarray
        Residual: internal minus applied generalised forces (N on displacement dofs, N m on
        rotation dofs), inertia forces included for a dynamic evaluation.
    K, C, M : (n_free, n_free) scipy.sparse.csr_matrix or None
        Tangent stiffness ``dr/dq``, gyroscopic/damping matrix ``dr/dqd`` and mass matrix
        ``dr/dqdd``; None where not asked for (``K`` of :meth:`Assembler.static` with
        ``tangent=False``, ``C`` and ``M`` of a static evaluation).
    strain_energy, kinetic_energy : float
        J; zero where not computed.
    """

    r: np.ndarray
    K: sp.csr_matrix | None = None
    C: sp.csr_matrix | None = None
    M: sp.csr_matrix | None = None
    strain_energy: float = 0.0
    kinetic_energy: float = 0.0


@functools.lru_cache(maxsize=None)
def compiled_element_functions(n_nodes: int, n_gk: int, n_gm: int) -> BeamFunctions:
    """The element functions, natively compiled where possible (see structures._jit)."""
    return BeamFunctions(*(compiled(f) for f in element_functions(n_nodes, n_gk, n_gm)))


@functools.lru_cache(maxsize=None)
def compiled_node_functions() -> BeamFunctions:
    return BeamFunctions(*(compiled(f) for f in node_functions()))


class _Pattern:
    """CSR structure on the free dofs of dense blocks (n_blocks, nd, nd) at dof lists (n_blocks, nd).

    Each function output scatters only its structural nonzeros into it (:meth:`scatter`), in the
    order of the blocks, so an entry shared by several blocks sums them in that order.
    """

    def __init__(self, dof_lists: list[np.ndarray], free_map: np.ndarray, n_free: int):
        self.dof_lists, self.free_map, self.n_free = dof_lists, free_map, n_free
        rows, cols = self._pairs([(np.repeat(np.arange(d.shape[1]), d.shape[1]),
                                   np.tile(np.arange(d.shape[1]), d.shape[1])) for d in dof_lists])
        keep = (rows >= 0) & (cols >= 0)
        self.keys = np.unique(rows[keep].astype(np.int64) * n_free + cols[keep])
        self.indices = (self.keys % n_free).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.keys // n_free, minlength=n_free))])
        self.indptr = self.indptr.astype(np.int32)
        self.nnz = self.keys.size
        for a in (self.keys, self.indices, self.indptr):
            a.flags.writeable = False

    def _pairs(self, local: list[tuple[np.ndarray, np.ndarray]]):
        """Free-dof (row, col) of the local entries ``local`` of every block, block by block."""
        rows = [self.free_map[d[:, r].ravel()] for d, (r, _) in zip(self.dof_lists, local)]
        cols = [self.free_map[d[:, c].ravel()] for d, (_, c) in zip(self.dof_lists, local)]
        return np.concatenate(rows), np.concatenate(cols)

    def scatter(self, local: list[tuple[np.ndarray, np.ndarray]]) -> "_Scatter":
        """The scatter of outputs whose blocks hold the entries ``local`` (rows, cols) per dof list."""
        rows, cols = self._pairs(local)
        keep = (rows >= 0) & (cols >= 0)
        position = np.searchsorted(self.keys, rows[keep].astype(np.int64) * self.n_free + cols[keep])
        return _Scatter(self, keep, position)


@dataclass(frozen=True)
class _Scatter:
    pattern: _Pattern
    keep: np.ndarray
    position: np.ndarray

    def data(self, blocks: list[np.ndarray]) -> np.ndarray:
        """CSR data (nnz,) of the blocks' nonzeros, each (n_blocks, nnz_block)."""
        values = np.concatenate([b.ravel() for b in blocks])[self.keep]
        return np.bincount(self.position, weights=values, minlength=self.pattern.nnz)

    def matrix(self, blocks: list[np.ndarray]) -> sp.csr_matrix:
        """A CSR matrix with its own copy of the structure (a caller may change it in place)."""
        p = self.pattern
        return sp.csr_matrix((self.data(blocks), p.indices.copy(), p.indptr.copy()), shape=(p.n_free, p.n_free))


def _nonzeros(f: ca.Function, i: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of output ``i``'s structural nonzeros, in CasADi's (column-major) order."""
    rows, cols = f.sparsity_out(i).get_triplet()
    return np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)


class _Workspace:
    """Inputs and outputs of one family's mapped functions (elements or nodes), bound once as
    CasADi FunctionBuffers: an evaluation fills the input arrays in place and copies nothing.

    Arrays are (n, size) row-major, which is CasADi's column-major layout of its (size, n)
    mapped arguments; output ``i`` of a function is (n, nnz of one block's output ``i``). One
    workspace per thread (the outputs are overwritten by the next evaluation).
    """

    def __init__(self, functions: BeamFunctions, n: int, nd: int, data: np.ndarray):
        self.q, self.qd, self.qdd = np.zeros((n, nd)), np.zeros((n, nd)), np.zeros((n, nd))
        self.data = data.copy()
        self._bound = {}
        for name, f in functions._asdict().items():
            mapped = f.map(n)
            buffer, call = mapped.buffer()
            args = (self.q, self.data) if f.n_in() == 2 else (self.q, self.qd, self.qdd, self.data)
            outs = tuple(np.zeros((n, f.nnz_out(i))) for i in range(f.n_out()))
            for i, a in enumerate(args):
                buffer.set_arg(i, memoryview(a))
            for i, a in enumerate(outs):
                buffer.set_res(i, memoryview(a))
            self._bound[name] = (buffer, call, outs, mapped)

    def __call__(self, name: str) -> tuple[np.ndarray, ...]:
        buffer, call, outs, _ = self._bound[name]
        call()
        if buffer.ret() != 0:
            raise EvaluationError(f"evaluation of the {name} beam function failed (code {buffer.ret()})")
        return outs


def _row_slices(layout: dict[str, int]) -> tuple[dict[str, slice], int]:
    """Row slices of each named block of a data column, and the column's length."""
    rows, start = {}, 0
    for name, size in layout.items():
        rows[name] = slice(start, start + size)
        start += size
    return rows, start


class Assembler:
    """Evaluates a beam's residual and tangents. Build with :func:`assembler`.

    Parameters
    ----------
    beam : Beam
        The beam; its element functions are built (or taken from the process cache) here.
    """

    def __init__(self, beam: Beam):
        self.beam = beam
        k = beam.element_nodes
        g = beam._gauss
        self.n_gk, self.n_gm = g["n_gk"], g["n_gm"]
        self._functions = (compiled_element_functions(k, self.n_gk, self.n_gm), compiled_node_functions())
        n_el, n_nodes = beam.n_elements, beam.n_nodes
        self.nd = 6 * k

        self._el_rows, n_rows = _row_slices(element_layout(k, self.n_gk, self.n_gm))
        data = np.zeros((n_el, n_rows))
        put = lambda name, arr: data.__setitem__((slice(None), self._el_rows[name]), arr.reshape(n_el, -1))  # noqa: E731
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
        ndata = np.zeros((n_nodes, n_rows))
        nm = beam.node_masses
        ndata[:, self._nd_rows["R0"]] = beam.frames.reshape(n_nodes, 9)
        ndata[:, self._nd_rows["mass"]] = nm["mass"][:, None]
        ndata[:, self._nd_rows["offset"]] = nm["offset"]
        ndata[:, self._nd_rows["inertia"]] = nm["inertia"].reshape(n_nodes, 9)
        self._nd_data = ndata

        self.element_dofs = (6 * beam.elements[:, :, None] + np.arange(6)).reshape(n_el, -1)
        self.node_dofs = 6 * np.arange(n_nodes)[:, None] + np.arange(6)
        self.free = beam.free_dofs
        free_map = -np.ones(beam.n_dof, dtype=int)
        free_map[self.free] = np.arange(self.free.size)
        self._free_map = free_map
        # residual scatter: local dof a of every element, then of the next, as np.add.at would
        self._el_index = self.element_dofs.T.ravel()
        self.pattern = _Pattern([self.element_dofs, self.node_dofs], free_map, self.free.size)
        el_f, nd_f = self._functions
        # (static K), (dynamic K, C, M): each with its own structural nonzeros
        self._scatters = {
            (kind, i): self.pattern.scatter([_nonzeros(getattr(el_f, kind), i), _nonzeros(getattr(nd_f, kind), i)])
            for kind, outputs in (("static", (1,)), ("dynamic", (1, 2, 3))) for i in outputs
        }
        self._local = threading.local()

    def __getstate__(self):
        state = dict(self.__dict__)
        del state["_local"]   # per-thread CasADi buffers: rebuilt on first use
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._local = threading.local()

    # ------------------------------------------------------------------ helpers
    def wraps(self, q: np.ndarray) -> np.ndarray:
        """Per element and node, the number of turns (-1, 0, 1) that makes its CRVs continuous.

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).

        Returns
        -------
        (n_elements, element_nodes) ndarray
            Zero at each element's first node.
        """
        return element_turns(q.reshape(-1, 6)[:, 3:][self.beam.elements])

    def _check(self, **vectors) -> None:
        n = self.beam.n_dof
        for name, v in vectors.items():
            if np.shape(v) != (n,):
                raise ShapeError(f"{name} must have shape ({n},), got {np.shape(v)}")

    def _workspaces(self) -> tuple[_Workspace, _Workspace]:
        ws = getattr(self._local, "workspaces", None)
        if ws is None:
            beam = self.beam
            el_f, nd_f = self._functions
            ws = (_Workspace(el_f, beam.n_elements, self.nd, self._el_data),
                  _Workspace(nd_f, beam.n_nodes, 6, self._nd_data))
            self._local.workspaces = ws
        return ws

    def _load(self, q: np.ndarray, qd: np.ndarray | None, qdd: np.ndarray | None, res: dict):
        """The workspaces with the state and the loads filled in."""
        el, nd = self._workspaces()
        el.q[:] = q[self.element_dofs]
        nd.q[:] = q.reshape(-1, 6)
        if qd is not None:
            el.qd[:], el.qdd[:] = qd[self.element_dofs], qdd[self.element_dofs]
            nd.qd[:], nd.qdd[:] = qd.reshape(-1, 6), qdd.reshape(-1, 6)
        rows, data = self._el_rows, el.data
        data[:, rows["wrap"]] = self.wraps(q)
        data[:, rows["f_dead"]] = res["distributed_force"]
        data[:, rows["m_dead"]] = res["distributed_moment"]
        data[:, rows["f_fol"]] = res["follower_distributed_force"]
        data[:, rows["m_fol"]] = res["follower_distributed_moment"]
        data[:, rows["gravity"]] = res["gravity"]
        rows, data = self._nd_rows, nd.data
        data[:, rows["f_dead"]] = res["nodal_force"]
        data[:, rows["m_dead"]] = res["nodal_moment"]
        data[:, rows["f_fol"]] = res["follower_force"]
        data[:, rows["m_fol"]] = res["follower_moment"]
        data[:, rows["gravity"]] = res["gravity"]
        return el, nd

    def _evaluate(self, kind: str, q, qd, qdd, res: dict):
        """Outputs of the element and node functions ``kind`` (a BeamFunctions field) at the state."""
        el, nd = self._load(q, qd, qdd, res)
        return el(kind), nd(kind)

    def _full_vector(self, el_r: np.ndarray, nd_r: np.ndarray, res: dict) -> np.ndarray:
        """Element (n_el, nd) and node (n_nodes, 6) vectors summed into (n_dof,), less the
        generalised loads."""
        r = np.bincount(self._el_index, weights=el_r.T.ravel(), minlength=self.beam.n_dof)
        r += nd_r.ravel()
        return r - res["generalized"]

    def _dense_blocks(self, kind: str, i: int, values: np.ndarray, node: bool = False) -> np.ndarray:
        """Output ``i`` of ``kind`` as dense blocks (n_blocks, nd, nd)."""
        f = getattr(self._functions[int(node)], kind)
        rows, cols = _nonzeros(f, i)
        nd = f.size1_out(i)
        blocks = np.zeros((values.shape[0], nd, nd))
        blocks[:, rows, cols] = values
        return blocks

    # ------------------------------------------------------------------ evaluations
    def static(self, q: np.ndarray, loads: Loads | None, tangent: bool = True) -> Assembled:
        """Residual (internal minus applied forces) and tangent stiffness at ``q`` (n_dof,).

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).
        loads : Loads or None
            Applied loads (None: no loads).
        tangent : bool
            False: the residual alone (no K, and no strain energy), from the residual-only
            functions.

        Returns
        -------
        Assembled
        """
        self._check(q=q)
        res = (loads or Loads()).resolved(self.beam)
        if not tangent:
            el, nd = self._evaluate("static_residual", q, None, None, res)
            return Assembled(self._full_vector(el[0], nd[0], res)[self.free])
        el, nd = self._evaluate("static", q, None, None, res)
        r = self._full_vector(el[0], nd[0], res)[self.free]
        K = self._scatters["static", 1].matrix([el[1], nd[1]])
        return Assembled(r, K, strain_energy=float(np.sum(el[2])))

    def dynamic(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, loads: Loads | None) -> Assembled:
        """Residual with inertia, and K = dr/dq, C = dr/dqd, M = dr/dqdd at (q, qd, qdd).

        K, C and M share one CSR structure (``self.pattern``), explicit zeros included.

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).
        qd, qdd : (n_dof,) ndarray
            First and second time derivatives of ``q`` (m/s and 1/s; m/s^2 and 1/s^2).
        loads : Loads or None
            Applied loads (None: no loads).

        Returns
        -------
        Assembled
        """
        self._check(q=q, qd=qd, qdd=qdd)
        res = (loads or Loads()).resolved(self.beam)
        el, nd = self._evaluate("dynamic", q, qd, qdd, res)
        mats = [self._scatters["dynamic", i].matrix([el[i], nd[i]]) for i in (1, 2, 3)]
        return Assembled(
            self._full_vector(el[0], nd[0], res)[self.free], *mats,
            strain_energy=float(np.sum(el[4])),
            kinetic_energy=float(np.sum(el[5]) + np.sum(nd[5])),
        )

    def dynamic_residual(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                         loads: Loads | None) -> tuple[np.ndarray, np.ndarray]:
        """The residual of :meth:`dynamic` (bit for bit) and the inertia force ``M qdd`` on the
        free dofs, (n_free,) each, without the tangents (a fraction of the work: ``docs/beam.md``).

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).
        qd, qdd : (n_dof,) ndarray
            First and second time derivatives of ``q`` (m/s and 1/s; m/s^2 and 1/s^2).
        loads : Loads or None
            Applied loads (None: no loads).
        """
        self._check(q=q, qd=qd, qdd=qdd)
        res = (loads or Loads()).resolved(self.beam)
        el, nd = self._evaluate("dynamic_residual", q, qd, qdd, res)
        no_loads = {"generalized": 0.0}
        return (self._full_vector(el[0], nd[0], res)[self.free],
                self._full_vector(el[1], nd[1], no_loads)[self.free])

    def clamped_rows(self, q: np.ndarray, loads: Loads | None) -> np.ndarray:
        """d(residual at the clamped node)/d(free dofs) at ``q``: (6, n_free).

        The linearised reaction: the clamp's force and moment change by this matrix times the
        free dofs' change (elements only: the node terms of the clamped node act on it alone).

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).
        loads : Loads or None
            Applied loads (None: no loads).
        """
        self._check(q=q)
        res = (loads or Loads()).resolved(self.beam)
        el, _ = self._evaluate("static", q, None, None, res)
        return self._root_rows(self._dense_blocks("static", 1, el[1]))

    def clamped_mass_rows(self, q: np.ndarray) -> np.ndarray:
        """d(residual at the clamped node)/d(free accelerations) at ``q`` (at rest): (6, n_free).

        The inertia part of the linearised reaction: the consistent mass coupling of the
        elements at the clamp (the lumped masses at the clamped node act on it alone).

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).
        """
        self._check(q=q)
        zero = np.zeros(self.beam.n_dof)
        el, _ = self._evaluate("dynamic", q, zero, zero, Loads().resolved(self.beam))
        return self._root_rows(self._dense_blocks("dynamic", 3, el[3]))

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

        Parameters
        ----------
        q : (n_dof,) ndarray
            Degrees of freedom, six per node: displacement (m, G frame) and CRV of the rotation
            from the undeformed section frame (rad, G frame).
        loads : Loads or None
            Applied loads (None: no loads).
        qd, qdd : (n_dof,) ndarray, optional
            Rates of ``q`` (m/s and 1/s; m/s^2 and 1/s^2); both None: at rest, without inertia.
            One alone is taken with the other zero.

        Returns
        -------
        force, moment : (3,) ndarray
        """
        self._check(q=q)
        res = (loads or Loads()).resolved(self.beam)
        if qd is None and qdd is None:
            el, nd = self._evaluate("static_residual", q, None, None, res)
        else:
            zero = np.zeros(self.beam.n_dof)
            qd, qdd = zero if qd is None else qd, zero if qdd is None else qdd
            self._check(qd=qd, qdd=qdd)
            el, nd = self._evaluate("dynamic_residual", q, qd, qdd, res)
        r = self._full_vector(el[0], nd[0], res)
        root = 6 * self.beam.clamped_node
        return r[root:root + 3].copy(), r[root + 3:root + 6].copy()

    def full(self, x_free: np.ndarray) -> np.ndarray:
        """Free-dof vector -> full vector with zeros at the clamped node.

        Parameters
        ----------
        x_free : (n_free,) ndarray
            Values on the free dofs (any unit).

        Returns
        -------
        (n_dof,) ndarray
        """
        out = np.zeros(self.beam.n_dof)
        out[self.free] = x_free
        return out


def assembler(beam: Beam) -> Assembler:
    """The Assembler of ``beam``, built at the first call and kept on the beam.

    Parameters
    ----------
    beam : Beam

    Returns
    -------
    Assembler
    """
    cached = beam.__dict__.get("_assembler")
    if cached is None:
        cached = Assembler(beam)
        beam.__dict__["_assembler"] = cached
    return cached
