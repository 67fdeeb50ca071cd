"""Warp kernel of the linear UVLM: the Jacobian of the induced velocity at points.

It differs from :func:`aerowarp.kernels.normalwash_gradient` in two ways: it returns all
three velocity components at once, and it keeps the first-order term of a target that
lies on the extension of a segment's line (outside the segment).  There the velocity is
zero but not its derivative: moving the target, or an end, off the line by ``h`` gives
``v = k (r1 x r2) + O(h^3)`` with ``k = |1/|r2|^2 - 1/|r1|^2| / (8 pi |r0|)``.  Such
targets are everywhere in a lattice of rigid chordwise strips: the midpoint of a
chordwise segment lies on the line of every other chordwise segment of its column (and
on a flat wing the spanwise segments of a row line up too).
"""

import functools

import warp as wp

from .kernels import ZERO, _normalwash_gradient, mirror

wp.set_module_options({"enable_backward": False})

EIGHT_PI = wp.constant(wp.float64(25.132741228718345))


@wp.func
def _gradient_pair(r1: wp.vec3d, r2: wp.vec3d, nrm: wp.vec3d, core2: wp.float64):
    """Gradients of w = n . v (unit segment, r1 = p - a, r2 = p - b) w.r.t. r1 and r2,
    with the linear term of a target on the segment's extension, and the velocity v:
    ``(g1, g2, v)``.  kernels._normalwash_gradient off the extension; on it v is zero (the
    target is in the core of the segment's line) and the gradients are the linear term."""
    c = wp.cross(r1, r2)
    r0 = r1 - r2
    if (wp.dot(c, c) <= core2 * wp.dot(r0, r0) and wp.dot(r1, r1) > core2
            and wp.dot(r2, r2) > core2 and wp.dot(r1, r0) * wp.dot(r2, r0) > ZERO):
        k = wp.abs(wp.float64(1.0) / wp.dot(r2, r2) - wp.float64(1.0) / wp.dot(r1, r1)) / (
            EIGHT_PI * wp.sqrt(wp.dot(r0, r0)))
        return k * wp.cross(r2, nrm), k * wp.cross(nrm, r1), wp.vec3d(ZERO, ZERO, ZERO)
    return _normalwash_gradient(r1, r2, nrm, core2)


@functools.lru_cache(maxsize=None)
def velocity_jacobian_kernel(atomic: bool):
    """The velocity-Jacobian kernel, with atomic accumulation (one spanwise column of a
    grid per thread: for a GPU) or plain (a whole grid per thread: for the CPU).

    ``kernel(points, rings, seg_gamma, symmetry, core2, vertex0, columns, d_src, d_target,
    velocity)`` adds dv_c/d(ring vertex) into ``d_src[p, c, 3 (vertex0 + i (n + 1) + j) + d]``,
    dv_c/dx_p[d] into ``d_target[p, c, d]`` and v(x_p) into ``velocity[p]`` for one grid
    of segments with net circulation ``seg_gamma`` (kernels.grid_segments order), images
    included.  Launch over (points, ceil((n + 1) / columns)): thread (p, jb) takes, for the
    vertex columns j of its block, the spanwise segments (i, j) and the chordwise ones (i, j);
    ``columns < n + 1`` needs ``atomic`` (neighbouring columns share vertices).
    """

    @wp.func
    def accumulate(arr: wp.array3d(dtype=wp.float64), i: int, j: int, k: int,
                   value: wp.float64):
        if wp.static(atomic):
            wp.atomic_add(arr, i, j, k, value)
        else:
            arr[i, j, k] = arr[i, j, k] + value

    @wp.func
    def add_segment(x: wp.vec3d, a: wp.vec3d, b: wp.vec3d, g: wp.float64, image: int,
                    core2: wp.float64, p: int, col_a: int, col_b: int,
                    d_src: wp.array3d(dtype=wp.float64),
                    d_target: wp.array3d(dtype=wp.float64)) -> wp.vec3d:
        # the gradient of each velocity component c is that of n . v with n = e_c; returns
        # g v (the same from every component's call), mirrored back for an image
        v = wp.vec3d(ZERO, ZERO, ZERO)
        for c in range(3):
            e = wp.vec3d(ZERO, ZERO, ZERO)
            e[c] = wp.float64(1.0)
            if image != 0:
                e = mirror(e)
            g1, g2, v_c = _gradient_pair(x - a, x - b, e, core2)
            v = v_c
            dx = g * (g1 + g2)
            if image != 0:
                dx = mirror(dx)
            for d in range(3):
                accumulate(d_src, p, c, col_a + d, -g * g1[d])
                accumulate(d_src, p, c, col_b + d, -g * g2[d])
                accumulate(d_target, p, c, d, dx[d])
        v = g * v
        if image != 0:
            v = mirror(v)
        return v

    @wp.kernel(module="unique")
    def velocity_jacobian(points: wp.array(dtype=wp.vec3d), rings: wp.array2d(dtype=wp.vec3d),
                          seg_gamma: wp.array(dtype=wp.float64), symmetry: int,
                          core2: wp.float64, vertex0: int, columns: int,
                          d_src: wp.array3d(dtype=wp.float64),
                          d_target: wp.array3d(dtype=wp.float64),
                          velocity: wp.array2d(dtype=wp.float64)):
        p, jb = wp.tid()
        m = rings.shape[0] - 1
        n = rings.shape[1] - 1
        chord0 = (m + 1) * n
        j0 = jb * columns
        j1 = wp.min(j0 + columns, n + 1)
        vel = wp.vec3d(ZERO, ZERO, ZERO)
        for image in range(1 + symmetry):
            x = points[p]
            if image == 1:
                x = mirror(x)
            for i in range(m + 1):
                for j in range(j0, j1):
                    col = 3 * (vertex0 + i * (n + 1) + j)
                    if j < n:
                        g = seg_gamma[i * n + j]
                        if g != ZERO:
                            vel = vel + add_segment(x, rings[i, j], rings[i, j + 1], g, image,
                                                    core2, p, col, col + 3, d_src, d_target)
                    if i < m:
                        g = seg_gamma[chord0 + i * (n + 1) + j]
                        if g != ZERO:
                            vel = vel + add_segment(x, rings[i, j], rings[i + 1, j], g, image,
                                                    core2, p, col, col + 3 * (n + 1), d_src,
                                                    d_target)
        for c in range(3):
            if wp.static(atomic):
                wp.atomic_add(velocity, p, c, vel[c])
            else:
                velocity[p, c] = velocity[p, c] + vel[c]

    return velocity_jacobian


@wp.kernel
def contract_rows(d_src: wp.array3d(dtype=wp.float64), row0: int, row_size: int,
                  weights: wp.array2d(dtype=wp.float64), out: wp.array4d(dtype=wp.float64)):
    """``out[p, c, r, k] = sum_q d_src[p, c, (row0 + r) row_size + q] weights[q, k]``: the
    Jacobian with respect to each row of a grid's vertices (``row_size`` = 3 (n + 1)
    columns) times a map from k inputs to a row's displacement.  Launch over
    (points, 3, rows)."""
    p, c, r = wp.tid()
    base = (row0 + r) * row_size
    for k in range(weights.shape[1]):
        acc = ZERO
        for q in range(row_size):
            acc = acc + d_src[p, c, base + q] * weights[q, k]
        out[p, c, r, k] = acc
