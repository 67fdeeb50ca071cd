"""The coupled aeroelastic system: modal structure (trapezoidal rule) with a discrete-time aero
model, as a discrete-time state space with named inputs and outputs.

Aerodynamics, in standard discrete form with inputs ``[eta, eta', gust]`` and outputs the modal
forces ``Q``::

    xa[k+1] = Aa xa[k] + Bs s[k] + Bg g[k],     Q[k] = Ca xa[k] + Ds s[k] + Dg g[k],   s = [eta, eta']

Structure (linear.newmark_discrete): ``E s[k+1] = F s[k] + G (Q[k] + Q[k+1])``. Eliminating
``Q[k+1]`` (an implicit, exactly solved coupling: no lag between the aerodynamics and the
structure) with ``S = E - G Ds``::

    s[k+1] = S^-1 [ (F + G Ds + G Ca Bs) s[k] + G Ca (I + Aa) xa[k] + G (Dg + Ca Bg) g[k] + G Dg g[k+1] ]

and the state ``s~ = s - S^-1 G Dg g`` removes the dependence on ``g[k+1]``, leaving a standard
system in ``[xa, s~]``. Continuous-time eigenvalues are ``log(z) / dt``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .linear import ModalStructure, newmark_discrete

__all__ = ["AeroelasticSystem", "couple", "select_signals", "sensor_label", "sensor_fraction", "with_upstream_aero",
           "has_decomposition"]


def sensor_label(span_fraction: float) -> str:
    """The label of a sensor's outputs (``disp_z@<label>``): its percentage of the span, ``p``
    for a decimal point (python-control refuses dots in signal names): 0.5 -> ``50%``,
    0.375 -> ``37p5%``.

    Parameters
    ----------
    span_fraction : float
        In [0, 1].
    """
    return f"{100.0 * float(span_fraction):.6g}".replace(".", "p") + "%"


def sensor_fraction(name: str) -> float | None:
    """The span fraction of a sensor output's name (``disp_z@50%``, ``acc_x@37p5%``; the inverse
    of :func:`sensor_label`), or None for a name that is not a sensor's.

    Parameters
    ----------
    name : str
        A signal name.
    """
    match = re.fullmatch(r"(disp|rot|acc)_[xyz]@([0-9]+(?:p[0-9]+)?)%", name)
    if not match:
        return None
    fraction = float(match.group(2).replace("p", ".")) / 100.0
    return fraction if 0.0 <= fraction <= 1.0 else None


@dataclass(frozen=True)
class AeroelasticSystem:
    """Discrete-time aeroelastic system ``x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]``.

    ``inputs``, ``outputs``, ``states`` name the columns/rows; ``n_aero`` states come first,
    then the modal displacements and velocities. ``structure`` the ModalStructure used.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    inputs: list
    outputs: list
    states: list
    n_aero: int
    structure: ModalStructure = field(repr=False)
    aero_C: np.ndarray | None = field(default=None, repr=False)
    aero_D: np.ndarray | None = field(default=None, repr=False)

    def _decomposition(self, left: bool):
        """``(z, left vectors or None, right vectors)`` of A, computed once (the left ones only
        when asked for; then both in one LAPACK call)."""
        cache = self.__dict__.setdefault("_eig_cache", {})
        if "left" in cache:
            return cache["left"]
        if left:
            if "right" in cache:        # the same eigenvalues, in the same order: W^H = V^-1
                z, _, vr = cache["right"]
                cache["left"] = (z, np.linalg.inv(vr).conj().T, vr)
            else:
                z, vl, vr = sla.eig(self.A, left=True, right=True)
                cache["left"] = (z.astype(complex), vl, vr)
            return cache["left"]
        if "right" not in cache:
            z, vr = np.linalg.eig(self.A)
            cache["right"] = (z.astype(complex), None, vr)
        return cache["right"]

    @property
    def eigenvalues_discrete(self) -> np.ndarray:
        return self._decomposition(False)[0]

    def _continuous(self, z: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.abs(z) > 0, np.log(np.where(np.abs(z) > 0, z, 1.0)) / self.dt, -np.inf)

    def eigen(self):
        """Continuous-time eigenvalues (rad/s) and right eigenvectors of the coupled system
        (computed once; the arrays are shared: copy before changing them)."""
        z, _, vec = self._decomposition(False)
        return self._continuous(z), vec

    def eigen_left(self):
        """Discrete eigenvalues z, left eigenvectors w (``w^H A = z w^H``) and right eigenvectors
        of A (computed once)."""
        return self._decomposition(True)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Continuous-time eigenvalues ``log(z)/dt``, rad/s (``-inf`` for z = 0: a pure delay)."""
        return self._continuous(self.eigenvalues_discrete)

    def statespace(self):
        """The system as a ``control.StateSpace`` (discrete, ``dt``) with its names."""
        import control

        return control.StateSpace(self.A, self.B, self.C, self.D, self.dt,
                                  inputs=self.inputs, outputs=self.outputs, states=self.states)


def couple(structure: ModalStructure, aero_A: np.ndarray, aero_B: np.ndarray, aero_C: np.ndarray,
           aero_D: np.ndarray, dt: float, n_gust: int = 0, gust_names=None,
           extra_outputs=(), sensors=()) -> AeroelasticSystem:
    """Couple a modal structure with a discrete aero model whose inputs are ``[eta (n), eta' (n),
    exogenous (n_gust)]`` (the exogenous inputs: control deflections and rates, the gust) and
    whose outputs are the ``n`` modal forces (see the module docstring), optionally followed by
    the 6 components of the root's aerodynamic share (``structure.root_force_gain``), which add
    the clamp's reaction to the outputs (``root_Fx .. root_Mz``: N and N m about the root, G
    frame: the elastic part through ``structure.root_stiffness``, the inertia of the elements at
    the clamp through ``structure.root_mass`` times the modal accelerations of the equations of
    motion), then by aerodynamic outputs named ``extra_outputs`` (hinge moments), passed
    through with the coupled states. ``sensors``, pairs of a label and a (6, n) gain of a point's
    displacement and rotation per modal coordinate (``ModalStructure.point_gain``), add their
    displacements, rotations and accelerations (``disp_x@<label>`` .. ``acc_z@<label>``)."""
    n = structure.n_modes
    Aa, Ba, Ca_all, Da_all = (np.asarray(m, dtype=float) for m in (aero_A, aero_B, aero_C, aero_D))
    na = Aa.shape[0]
    n_extra = len(extra_outputs)
    n_root = Ca_all.shape[0] - n - n_extra  # 6 when the aero model also gives the root's share
    if (Ba.shape != (na, 2 * n + n_gust) or Ca_all.shape[1] != na or n_root not in (0, 6)
            or Da_all.shape != (n + n_root + n_extra, 2 * n + n_gust)):
        raise ValueError(f"aero model shapes {Ba.shape}, {Ca_all.shape}, {Da_all.shape} do not fit "
                         f"{n} modes and {n_gust} gust inputs")
    Ca, Da = Ca_all[:n], Da_all[:n]
    Bs, Bg = Ba[:, : 2 * n], Ba[:, 2 * n:]
    Ds, Dg = Da[:, : 2 * n], Da[:, 2 * n:]
    E, F, G = newmark_discrete(structure.M, structure.C, structure.K, dt)
    S = E - G @ Ds
    Ss = np.linalg.solve(S, np.hstack([F + G @ Ds + G @ Ca @ Bs, G @ Ca @ (np.eye(na) + Aa),
                                       G @ (Dg + Ca @ Bg), G @ Dg]))
    Ass, Asa = Ss[:, : 2 * n], Ss[:, 2 * n: 2 * n + na]
    Bsg, Tg = Ss[:, 2 * n + na: 2 * n + na + n_gust], Ss[:, 2 * n + na + n_gust:]
    # s = s~ + Tg g: substitute in both updates
    A = np.block([[Aa, Bs], [Asa, Ass]])
    B = np.vstack([Bg + Bs @ Tg, Bsg + Ass @ Tg]) if n_gust else np.zeros((na + 2 * n, 0))
    # outputs: modal displacements and the tip displacement
    tip = structure.tip_gain
    C_eta = np.hstack([np.zeros((n, na)), np.eye(n), np.zeros((n, n))])
    C = np.vstack([C_eta, tip @ C_eta[:, :]])
    D = np.vstack([Tg[:n], tip @ Tg[:n]]) if n_gust else np.zeros((n + 3, 0))
    outputs = [f"eta{i}" for i in range(n)] + ["tip_x", "tip_y", "tip_z"]
    if n_root:
        # reaction at the clamp: the beam's elastic (and load) stiffness rows plus the root's
        # share of the aerodynamic forces, y = Ca_r xa + Ds_r s + Dg_r g with s = s~ + Tg g
        # plus its inertia, root_mass eta'' with M eta'' = Q - K eta - C eta' at the same step
        inertia = np.linalg.solve(structure.M.T, structure.root_mass.T).T      # root_mass M^-1
        Ds_q = Ds - np.hstack([structure.K, structure.C])
        Ds_r = (Da_all[n:n + 6, : 2 * n] + np.hstack([structure.root_stiffness, np.zeros((6, n))])
                + inertia @ Ds_q)
        Ca_r = Ca_all[n:n + 6] + inertia @ Ca
        Dg_r = Da_all[n:n + 6, 2 * n:] + inertia @ Dg
        C = np.vstack([C, np.hstack([Ca_r, Ds_r])])
        D = np.vstack([D, Ds_r @ Tg + Dg_r if n_gust else np.zeros((6, 0))])
        outputs += ["root_Fx", "root_Fy", "root_Fz", "root_Mx", "root_My", "root_Mz"]
    if sensors:
        # accelerations from the equations of motion at the same step:
        # M eta'' = Ca xa + (Ds - [K C]) s + Dg g, with s = s~ + Tg g
        Ds_q = Ds - np.hstack([structure.K, structure.C])
        acc_C = np.linalg.solve(structure.M, np.hstack([Ca, Ds_q]))
        acc_D = np.linalg.solve(structure.M, Ds_q @ Tg + Dg) if n_gust else np.zeros((n, 0))
        for label, gain in sensors:
            gain = np.asarray(gain, dtype=float)
            C = np.vstack([C, gain[:3] @ C_eta, gain[3:] @ C_eta, gain[:3] @ acc_C])
            D = np.vstack([D, gain[:3] @ Tg[:n], gain[3:] @ Tg[:n], gain[:3] @ acc_D] if n_gust
                          else [D, np.zeros((9, 0))])
            outputs += [f"{kind}_{axis}@{label}" for kind in ("disp", "rot", "acc") for axis in "xyz"]
    if n_extra:
        rows = slice(n + n_root, n + n_root + n_extra)
        Ds_x, Dg_x = Da_all[rows, : 2 * n], Da_all[rows, 2 * n:]
        C = np.vstack([C, np.hstack([Ca_all[rows], Ds_x])])
        D = np.vstack([D, Ds_x @ Tg + Dg_x if n_gust else np.zeros((n_extra, 0))])
        outputs += list(extra_outputs)
    inputs = list(gust_names or [f"gust{i}" for i in range(n_gust)])
    states = ([f"aero{i}" for i in range(na)] + [f"eta{i}" for i in range(n)]
              + [f"eta_dot{i}" for i in range(n)])
    return AeroelasticSystem(A, B, C, D, float(dt), inputs, outputs, states, na, structure, Ca_all, Da_all)


def with_upstream_aero(system: AeroelasticSystem, main: AeroelasticSystem) -> AeroelasticSystem:
    """``system`` with its eigen-decomposition built from ``main``'s, where ``system`` couples
    the structure with ``main``'s aerodynamic states followed by more of them that only the
    exogenous inputs drive (the block-diagonal model of :func:`~stability.aeroelastic.reduce`
    with control surfaces). Its state matrix is then block triangular,
    ``[[M_pp, M_pq], [0, M_qq]]`` with ``p`` main's states and ``q`` the others: the eigenvalues
    are main's (right vectors ``[v_p, 0]``, left ``[w_p, w_q]`` with
    ``w_q^H = w_p^H M_pq (z - M_qq)^-1``) and those of ``M_qq`` (right ``[(z - M_pp)^-1 M_pq v_q,
    v_q]``, left ``[0, w_q]``), in that order, each vector of unit norm: the cost of the
    small blocks' decompositions instead of the whole system's. Returns ``system``, its
    decomposition cached (as :meth:`AeroelasticSystem.eigen_left` keeps it), unless an
    eigenvalue of ``M_qq`` equals one of main's (then it is computed whole when asked for);
    :func:`has_decomposition` tells which.

    Parameters
    ----------
    system : AeroelasticSystem
        The whole coupled system.
    main : AeroelasticSystem
        The coupled system of its first ``main.n_aero`` aerodynamic states alone.
    """
    n1, na, n_all = main.n_aero, system.n_aero, system.A.shape[0]
    p = np.r_[0:n1, na:n_all]
    q = np.arange(n1, na)
    M = np.asarray(system.A)
    if q.size == 0:
        return system
    if has_decomposition(system):
        raise ValueError("with_upstream_aero: the system's decomposition is computed already")
    if np.any(M[np.ix_(q, p)]) or main.A.shape[0] != p.size:
        raise ValueError("with_upstream_aero: the added aerodynamic states are not upstream of the others")
    lam, w_p, v_p = main.eigen_left()
    M_pq, M_qq = M[np.ix_(p, q)], M[np.ix_(q, q)]
    mu, w_q, v_q = sla.eig(M_qq, left=True, right=True)
    # (z - M)^-1 from the eigenvectors: of M_qq for main's eigenvalues, of M_pp for M_qq's
    lu_q = sla.lu_factor(v_q)
    lu_p = sla.lu_factor(v_p)
    gap = lam[:, None] - mu[None, :]
    if not np.all(np.abs(gap) > 0):
        return system               # a shared eigenvalue: the whole system's decomposition, when asked
    left_q = sla.lu_solve(lu_q, ((w_p.conj().T @ M_pq @ v_q) / gap).T, trans=1).conj()   # (r_q, n_p)
    right_p = v_p @ (sla.lu_solve(lu_p, M_pq @ v_q) / -gap)
    n = n_all
    vl = np.zeros((n, n), dtype=complex)
    vr = np.zeros((n, n), dtype=complex)
    k = p.size
    vl[p, :k], vl[q, :k] = w_p, left_q
    vr[p, :k] = v_p
    vl[q, k:] = w_q
    vr[p, k:], vr[q, k:] = right_p, v_q
    vl /= np.linalg.norm(vl, axis=0)
    vr /= np.linalg.norm(vr, axis=0)
    system.__dict__.setdefault("_eig_cache", {})["left"] = (np.concatenate([lam, mu]).astype(complex), vl, vr)
    return system


def has_decomposition(system: AeroelasticSystem) -> bool:
    """Whether ``system``'s eigen-decomposition (with the left vectors) is computed already.

    Parameters
    ----------
    system : AeroelasticSystem
    """
    return "left" in system.__dict__.get("_eig_cache", {})


def select_signals(system, inputs=None, outputs=None):
    """A ``control.StateSpace`` with the chosen inputs and outputs, in the order given.

    A control surface's deflection chosen without its rate (``<name>`` without
    ``<name>_rate``) gets the rate from the deflections themselves, by the backward difference
    ``(delta[k] - delta[k-1]) / dt``: one more state, ``<name>_previous``, holds the last
    deflection; the input is then the deflection alone (rad), as an actuator command. Choose
    both to give the rate yourself (from an actuator model).

    Parameters
    ----------
    system : control.StateSpace
        A discrete-time model of :func:`~stability.linear_system` (named signals).
    inputs, outputs : sequence of str or None
        Names among ``system.input_labels`` / ``output_labels``; None: all of them.

    Returns
    -------
    control.StateSpace
    """
    import control

    in_names, out_names = list(system.input_labels), list(system.output_labels)
    inputs = in_names if inputs is None else _names(inputs, in_names, "inputs")
    outputs = out_names if outputs is None else _names(outputs, out_names, "outputs")
    A, B, C, D = (np.array(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    states = list(system.state_labels)
    dt = float(system.dt)
    for name in inputs:
        rate = f"{name}_rate"
        if rate not in in_names or rate in inputs:
            continue
        j, r = in_names.index(name), in_names.index(rate)
        b_r, d_r = B[:, r] / dt, D[:, r] / dt
        n = A.shape[0]
        A = np.block([[A, -b_r[:, None]], [np.zeros((1, n + 1))]])
        B = np.vstack([B, np.zeros((1, B.shape[1]))])
        B[:n, j] += b_r
        B[n, j] = 1.0
        C = np.hstack([C, -d_r[:, None]])
        D[:, j] += d_r
        states.append(f"{name}_previous")
    cols = [in_names.index(n) for n in inputs]
    rows = [out_names.index(n) for n in outputs]
    return control.StateSpace(A, B[:, cols], C[rows], D[np.ix_(rows, cols)], dt,
                              inputs=list(inputs), outputs=list(outputs), states=states)


def _names(chosen, available, what: str) -> list:
    if isinstance(chosen, str):
        chosen = [chosen]
    chosen = list(chosen)
    unknown = [n for n in chosen if n not in available]
    if unknown:
        raise ValueError(f"{what}: unknown signal(s) {unknown}; the model's {what}: {', '.join(available)}")
    if len(set(chosen)) != len(chosen):
        raise ValueError(f"{what}: a signal is named twice in {chosen}")
    if not chosen:
        raise ValueError(f"{what}: choose at least one")
    return chosen
