"""Shared fixtures of the aerowarp tests: devices, reference numpy kernels, 2-D theory."""

import numpy as np
import pytest
import warp as wp
from scipy.integrate import quad
from scipy.special import hankel2, jv

wp.init()

#: "cpu" always; "cuda:0" marked ``gpu`` (conftest.py skips it where no CUDA device is present).
DEVICES = ["cpu", pytest.param("cuda:0", marks=pytest.mark.gpu)]


def numpy_segment(p, a, b, core=1e-9):
    """Unit-circulation segment a -> b at points p (n, 3), the angle form of Biot-Savart.

    v = (cos t1 - cos t2) / (4 pi h) e, h the distance from the line, e = r0 x r1 / |r0 x r1|
    (Katz & Plotkin 2001, eq. 2.68); zero inside the core.
    """
    r0 = b - a
    r1 = p - a
    r2 = p - b
    cross = np.cross(r0, r1)
    h = np.linalg.norm(cross, axis=-1) / np.linalg.norm(r0)
    n1 = np.linalg.norm(r1, axis=-1)
    n2 = np.linalg.norm(r2, axis=-1)
    inside = (h <= core) | (n1 <= core) | (n2 <= core)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos1 = r1 @ r0 / (np.linalg.norm(r0) * n1)
        cos2 = r2 @ r0 / (np.linalg.norm(r0) * n2)
        e = cross / np.linalg.norm(cross, axis=-1, keepdims=True)
        v = ((cos1 - cos2) / (4 * np.pi * h))[:, None] * e
    v[inside] = 0.0
    return v


def numpy_ring(p, corners, core=1e-9):
    """Unit ring through the four corners (4, 3) at points p (n, 3)."""
    return sum(numpy_segment(p, corners[k], corners[(k + 1) % 4], core) for k in range(4))


def numpy_ring_matrix(points, rings, symmetry=False, core=1e-9):
    """Velocity (n_p, m n, 3) of each unit ring of a ring grid (m + 1, n + 1, 3), with images."""
    m, n = rings.shape[0] - 1, rings.shape[1] - 1
    mirror = np.array([1.0, -1.0, 1.0])
    out = np.zeros((points.shape[0], m * n, 3))
    for i in range(m):
        for j in range(n):
            corners = np.array([rings[i, j], rings[i, j + 1], rings[i + 1, j + 1], rings[i + 1, j]])
            out[:, i * n + j] = numpy_ring(points, corners, core)
            if symmetry:  # image ring: mirrored corners, reversed order
                out[:, i * n + j] += numpy_ring(points, (corners * mirror)[::-1], core)
    return out


# ------------------------------------------------------------------ 2-D unsteady theory
def theodorsen(k):
    """Theodorsen's function C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the 2nd kind."""
    return hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))


def sears(k):
    """Sears' function, gust referred to mid-chord: [J0 - i J1] C + i J1."""
    return (jv(0, k) - 1j * jv(1, k)) * theodorsen(k) + 1j * jv(1, k)


def indicial(transfer, s):
    """Step response at s semichords of a causal transfer function H(k) with H(0) = 1:
    (2 / pi) int_0^inf Re H(k) sin(k s) / k dk (Bisplinghoff, Ashley & Halfman 1955, ch. 5)."""
    f = lambda k: transfer(k).real / k  # noqa: E731
    head = quad(lambda k: f(k) * np.sin(k * s), 1e-12, 1.0, limit=200)[0]
    tail = quad(f, 1.0, np.inf, weight="sin", wvar=s, limlst=200)[0]
    return 2.0 / np.pi * (head + tail)


def wagner_exact(s):
    """Wagner's function from the exact C(k)."""
    return np.array([indicial(theodorsen, x) for x in np.atleast_1d(s)])


def kussner_exact(s):
    """Kuessner's function from the exact Sears function, gust front at the leading edge at s = 0."""
    return np.array([indicial(lambda k: sears(k) * np.exp(-1j * k), x) for x in np.atleast_1d(s)])


def harmonic_amplitude(t, y, omega):
    """Complex amplitude Y of y(t) ~ Re(Y exp(i omega t)) + mean, least squares over the samples."""
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(basis, y, rcond=None)[0]
    return a - 1j * b
