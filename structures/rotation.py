"""Rotations on the host (numpy, float64): Cartesian rotation vectors (CRV).

A CRV ``psi`` stands for the rotation matrix ``exp(skew(psi))`` (Rodrigues): a rotation by the
angle ``|psi|`` (rad) about the axis ``psi / |psi|``, in the components of the frame the matrix
maps into (G for the beam's unknowns). Functions here are vectorised over leading axes: ``psi``
of shape ``(..., 3)`` gives matrices of shape ``(..., 3, 3)``. The symbolic (CasADi) forms that
the element equations differentiate live in ``structures._element``; these are their numeric
twins, for pre- and post-processing.
"""

from __future__ import annotations

import numpy as np

__all__ = ["skew", "crv_coefficients", "crv_to_matrix", "matrix_to_crv", "crv_rescale", "crv_compose"]


def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric cross-product matrix: ``skew(a) @ b == cross(a, b)``.

    Parameters
    ----------
    v : (..., 3) array_like
        Vectors, any unit, in any frame (the matrix acts in the same frame).

    Returns
    -------
    (..., 3, 3) ndarray
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def crv_coefficients(psi: np.ndarray):
    """The Rodrigues coefficients ``a = sin t / t``, ``b = (1 - cos t) / t^2`` and
    ``c = (t - sin t) / t^3`` of CRVs, ``t = |psi|`` (the numeric twins of the element
    equations' symbolic ones).

    Parameters
    ----------
    psi : (..., 3) array_like
        CRVs, rad. Below ``t^2 = 1e-4`` a Taylor branch keeps full accuracy (the exact branch
        sees a dummy angle there, so neither branch gives a NaN).

    Returns
    -------
    a, b, c : (...) ndarray
    """
    psi = np.asarray(psi, dtype=float)
    t2 = np.sum(psi * psi, axis=-1)
    small = t2 < 1e-4
    t2s = np.where(small, 1.0, t2)
    th = np.sqrt(t2s)
    sin_t = np.sin(th)
    a = np.where(small, 1 - t2 / 6 + t2**2 / 120 - t2**3 / 5040, sin_t / th)
    b = np.where(small, 0.5 - t2 / 24 + t2**2 / 720 - t2**3 / 40320, 2 * np.sin(th / 2) ** 2 / t2s)
    c = np.where(small, 1 / 6 - t2 / 120 + t2**2 / 5040 - t2**3 / 362880, (th - sin_t) / (th * t2s))
    return a, b, c


def crv_to_matrix(psi: np.ndarray) -> np.ndarray:
    """Rotation matrices ``exp(skew(psi))`` of CRVs.

    Parameters
    ----------
    psi : (..., 3) array_like
        CRVs, rad (the angle is the norm); any norm, including zero (a Taylor branch below
        ``|psi|^2 = 1e-4`` keeps full accuracy there).

    Returns
    -------
    (..., 3, 3) ndarray
        Proper orthogonal matrices.
    """
    psi = np.asarray(psi, dtype=float)
    a, b, _ = crv_coefficients(psi)
    a, b = a[..., None, None], b[..., None, None]
    p = skew(psi)
    return np.eye(3) + a * p + b * (p @ p)


def matrix_to_crv(rot: np.ndarray) -> np.ndarray:
    """Principal CRVs (norm in [0, pi]) of rotation matrices.

    Goes through the unit quaternion (Shepperd's choice of the largest component), which stays
    accurate near zero and near pi.

    Parameters
    ----------
    rot : (..., 3, 3) array_like
        Proper orthogonal matrices.

    Returns
    -------
    (..., 3) ndarray
        CRVs, rad, with ``crv_to_matrix(matrix_to_crv(rot)) == rot`` to round-off.
    """
    rot = np.asarray(rot, dtype=float)
    shape = rot.shape[:-2]
    r = rot.reshape(-1, 3, 3)
    tr = np.trace(r, axis1=1, axis2=2)
    diag = np.stack([r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    pick = np.argmax(np.column_stack([tr, diag]), axis=1)
    quat = np.empty((r.shape[0], 4))
    for i in range(r.shape[0]):
        m = r[i]
        k = pick[i]
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr[i])
            quat[i] = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        else:
            a = k - 1
            b, c = (a + 1) % 3, (a + 2) % 3
            s = 2.0 * np.sqrt(max(1.0 + m[a, a] - m[b, b] - m[c, c], 0.0))
            qv = np.empty(3)
            qv[a] = 0.25 * s
            qv[b] = (m[b, a] + m[a, b]) / s
            qv[c] = (m[c, a] + m[a, c]) / s
            quat[i] = [(m[c, b] - m[b, c]) / s, *qv]
    quat[quat[:, 0] < 0] *= -1.0
    vnorm = np.linalg.norm(quat[:, 1:], axis=1)
    angle = 2.0 * np.arctan2(vnorm, quat[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(vnorm > 1e-12, angle / np.where(vnorm > 1e-12, vnorm, 1.0), 2.0)
    return (quat[:, 1:] * scale[:, None]).reshape(shape + (3,))


def crv_rescale(psi: np.ndarray) -> np.ndarray:
    """Equivalent CRVs with norm at most pi: ``psi (1 - 2 pi / |psi|)`` where ``|psi| > pi``.

    Parameters
    ----------
    psi : (..., 3) array_like
        CRVs, rad.

    Returns
    -------
    (..., 3) ndarray
        A new array; the rotation each CRV stands for is unchanged.
    """
    psi = np.array(psi, dtype=float)
    flat = psi.reshape(-1, 3)
    n = np.linalg.norm(flat, axis=1)
    big = n > np.pi
    flat[big] *= (1.0 - 2.0 * np.pi / n[big])[:, None]
    return flat.reshape(psi.shape)


def crv_compose(psi_a: np.ndarray, rot_b: np.ndarray) -> np.ndarray:
    """Principal CRV of ``exp(skew(psi_a)) @ rot_b``: rotation ``rot_b`` followed by ``psi_a``.

    Parameters
    ----------
    psi_a : (..., 3) array_like
        CRVs of the second rotation, rad, in the components of the frame ``rot_b`` maps into.
    rot_b : (..., 3, 3) array_like
        Matrices of the first rotation.

    Returns
    -------
    (..., 3) ndarray
    """
    return matrix_to_crv(crv_to_matrix(psi_a) @ rot_b)
