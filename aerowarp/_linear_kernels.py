"""Warp kernels of the linear UVLM: the Jacobian of the induced velocity at points (a point a
thread, :func:`velocity_jacobian_kernel`, on a GPU; LANES points a thread in vector registers,
:func:`lane_velocity_jacobian`, on a CPU, compiled with plain ``-march=native``: 2.5x the
point kernel's speed on an AVX-512 Xeon).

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

from .kernels import LANES, ZERO, lanes, mirror

wp.set_module_options({"enable_backward": False})

EIGHT_PI = wp.constant(wp.float64(25.132741228718345))
INV_FOUR_PI = wp.constant(wp.float64(0.07957747154594767))    # 1 / (4 pi)
ONE = wp.constant(wp.float64(1.0))


@wp.func
def _jacobian_terms(r1: wp.vec3d, r2: wp.vec3d, core2: wp.float64):
    """The velocity of a unit segment (r1 = p - a, r2 = p - b) and its Jacobians in a few
    vectors, ``(f, c, h1, h2)``: v = f c, and component k's gradients are
    ``dv_k/dr1 = f (r2 x e_k) + c_k h1`` and ``dv_k/dr2 = f (e_k x r1) + c_k h2`` (the terms of
    kernels._normalwash_gradient with n = e_k, formed once for the three components).  On the
    extension of the segment's line (outside it) v is zero and the gradients are the linear
    term: ``c`` and the h are zero there and ``f`` is that term's factor."""
    zero = wp.vec3d(ZERO, ZERO, ZERO)
    c = wp.cross(r1, r2)
    r0 = r1 - r2
    c2 = wp.dot(c, c)
    q1 = wp.dot(r1, r1)
    q2 = wp.dot(r2, r2)
    r00 = wp.dot(r0, r0)
    if c2 <= core2 * r00 and q1 > core2 and q2 > core2 and wp.dot(r1, r0) * wp.dot(r2, r0) > ZERO:
        k = wp.abs(wp.float64(1.0) / q2 - wp.float64(1.0) / q1) / (EIGHT_PI * wp.sqrt(r00))
        return k, zero, zero, zero
    if c2 <= core2 * r00 or q1 <= core2 or q2 <= core2:
        return ZERO, zero, zero, zero
    i1 = wp.float64(1.0) / wp.sqrt(q1)      # three divisions a segment, the rest products
    i2 = wp.float64(1.0) / wp.sqrt(q2)
    u1 = r1 * i1
    u2 = r2 * i2
    s = wp.dot(r0, u1 - u2)
    ic2 = wp.float64(1.0) / c2
    inv = ic2 * INV_FOUR_PI
    ds1 = (u1 - u2) + (r0 - u1 * wp.dot(u1, r0)) * i1
    ds2 = (u2 - u1) - (r0 - u2 * wp.dot(u2, r0)) * i2
    two_s_c2 = wp.float64(2.0) * s * ic2
    h1 = inv * (ds1 - two_s_c2 * wp.cross(r2, c))
    h2 = inv * (ds2 - two_s_c2 * wp.cross(c, r1))
    return s * inv, c, h1, h2


@functools.lru_cache(maxsize=None)
def velocity_jacobian_kernel(atomic: bool):
    """The velocity-Jacobian kernel, with atomic accumulation (one spanwise column of a
    grid per thread: for a GPU) or plain (a whole grid per thread: the reference of the CPU's
    :func:`lane_velocity_jacobian`, which does the same for LANES points at once).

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
        # component c's gradients (of n . v with n = e_c; for an image, seen from the mirrored
        # target, n = mirror(e_c)); returns g v, mirrored back for an image
        r1 = x - a
        r2 = x - b
        f, cr, h1, h2 = _jacobian_terms(r1, r2, core2)
        for c in range(3):
            e = wp.vec3d(ZERO, ZERO, ZERO)
            e[c] = wp.float64(1.0)
            sign = g
            if image != 0 and c == 1:
                sign = -g
            g1 = sign * (f * wp.cross(r2, e) + cr[c] * h1)
            g2 = sign * (f * wp.cross(e, r1) + cr[c] * h2)
            dx = g1 + g2
            if image != 0:
                dx = mirror(dx)
            for d in range(3):
                accumulate(d_src, p, c, col_a + d, -g1[d])
                accumulate(d_src, p, c, col_b + d, -g2[d])
                accumulate(d_target, p, c, d, dx[d])
        v = (g * f) * cr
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


@wp.func
def _lane_jacobian_terms(r1x: lanes, r1y: lanes, r1z: lanes, r2x: lanes, r2y: lanes, r2z: lanes,
                         a: wp.vec3d, b: wp.vec3d, core2: wp.float64):
    """:func:`_jacobian_terms` for the LANES points of a group (``r1 = p - a``, ``r2 = p - b``
    by component): ``(f, cx, cy, cz, h1x, h1y, h1z, h2x, h2y, h2z)`` per lane, the three cases
    (regular, on the line's extension, inside a core) a select, so that the lanes stay in
    vector registers."""
    r0 = b - a                      # r1 - r2
    r00 = wp.dot(r0, r0)
    cut = core2 * r00
    k0 = wp.float64(1.0) / (EIGHT_PI * wp.sqrt(r00))
    f = lanes()
    cx = lanes()
    cy = lanes()
    cz = lanes()
    h1x = lanes()
    h1y = lanes()
    h1z = lanes()
    h2x = lanes()
    h2y = lanes()
    h2z = lanes()
    for l in range(LANES):
        ax = r1x[l]
        ay = r1y[l]
        az = r1z[l]
        bx = r2x[l]
        by = r2y[l]
        bz = r2z[l]
        c0 = ay * bz - az * by
        c1 = az * bx - ax * bz
        c2_ = ax * by - ay * bx
        cc = c0 * c0 + c1 * c1 + c2_ * c2_
        q1 = ax * ax + ay * ay + az * az
        q2 = bx * bx + by * by + bz * bz
        # the cases as margins (positive: the case holds), selects rather than branches
        ends = wp.min(q1, q2) - core2
        regular = wp.min(ends, cc - cut)
        along = (ax * r0[0] + ay * r0[1] + az * r0[2]) * (bx * r0[0] + by * r0[1] + bz * r0[2])
        on_line = wp.where(cc <= cut, wp.min(ends, along), -ONE)
        i1 = ONE / wp.sqrt(wp.where(ends > ZERO, q1, ONE))
        i2 = ONE / wp.sqrt(wp.where(ends > ZERO, q2, ONE))
        ic2 = ONE / wp.where(regular > ZERO, cc, ONE)
        u1x = ax * i1
        u1y = ay * i1
        u1z = az * i1
        u2x = bx * i2
        u2y = by * i2
        u2z = bz * i2
        dx = u1x - u2x
        dy = u1y - u2y
        dz = u1z - u2z
        s = r0[0] * dx + r0[1] * dy + r0[2] * dz
        inv = ic2 * INV_FOUR_PI
        p1 = u1x * r0[0] + u1y * r0[1] + u1z * r0[2]
        p2 = u2x * r0[0] + u2y * r0[1] + u2z * r0[2]
        t2 = wp.float64(2.0) * s * ic2
        # r2 x c and c x r1
        e1x = by * c2_ - bz * c1
        e1y = bz * c0 - bx * c2_
        e1z = bx * c1 - by * c0
        e2x = c1 * az - c2_ * ay
        e2y = c2_ * ax - c0 * az
        e2z = c0 * ay - c1 * ax
        keep = wp.where(regular > ZERO, inv, ZERO)
        f[l] = wp.where(regular > ZERO, s * inv, wp.where(on_line > ZERO, wp.abs(i2 * i2 - i1 * i1) * k0, ZERO))
        cx[l] = wp.where(regular > ZERO, c0, ZERO)
        cy[l] = wp.where(regular > ZERO, c1, ZERO)
        cz[l] = wp.where(regular > ZERO, c2_, ZERO)
        h1x[l] = keep * (dx + (r0[0] - u1x * p1) * i1 - t2 * e1x)
        h1y[l] = keep * (dy + (r0[1] - u1y * p1) * i1 - t2 * e1y)
        h1z[l] = keep * (dz + (r0[2] - u1z * p1) * i1 - t2 * e1z)
        h2x[l] = keep * (-dx - (r0[0] - u2x * p2) * i2 - t2 * e2x)
        h2y[l] = keep * (-dy - (r0[1] - u2y * p2) * i2 - t2 * e2y)
        h2z[l] = keep * (-dz - (r0[2] - u2z * p2) * i2 - t2 * e2z)
    return f, cx, cy, cz, h1x, h1y, h1z, h2x, h2y, h2z


@wp.func
def _lane_add(arr: wp.array3d(dtype=lanes), c: int, k: int, t: int, value: lanes):
    arr[c, k, t] = arr[c, k, t] + value


@wp.func
def _lane_segment_jacobian(x: lanes, y: lanes, z: lanes, a: wp.vec3d, b: wp.vec3d, g: wp.float64,
                           image: int, core2: wp.float64, t: int, col_a: int, col_b: int,
                           d_src: wp.array3d(dtype=lanes), d_target: wp.array3d(dtype=lanes)):
    """One segment's terms for a group of lanes, as ``add_segment`` of
    :func:`velocity_jacobian_kernel` for one point; returns ``g v`` by component (mirrored back
    for an image)."""
    r1x = x - lanes(a[0])
    r1y = y - lanes(a[1])
    r1z = z - lanes(a[2])
    r2x = x - lanes(b[0])
    r2y = y - lanes(b[1])
    r2z = z - lanes(b[2])
    f, cx, cy, cz, h1x, h1y, h1z, h2x, h2y, h2z = _lane_jacobian_terms(r1x, r1y, r1z, r2x, r2y, r2z,
                                                                       a, b, core2)
    fr1x = wp.cw_mul(f, r1x)
    fr1y = wp.cw_mul(f, r1y)
    fr1z = wp.cw_mul(f, r1z)
    fr2x = wp.cw_mul(f, r2x)
    fr2y = wp.cw_mul(f, r2y)
    fr2z = wp.cw_mul(f, r2z)
    mirrored = wp.float64(1.0)
    if image != 0:
        mirrored = wp.float64(-1.0)
    for c in range(3):
        cc = cx
        # f (r2 x e_c) and f (e_c x r1), component by component
        a1x = lanes()
        a1y = lanes()
        a1z = lanes()
        a2x = lanes()
        a2y = lanes()
        a2z = lanes()
        if c == 0:
            a1y = fr2z
            a1z = -fr2y
            a2y = -fr1z
            a2z = fr1y
        elif c == 1:
            cc = cy
            a1x = -fr2z
            a1z = fr2x
            a2x = fr1z
            a2z = -fr1x
        else:
            cc = cz
            a1x = fr2y
            a1y = -fr2x
            a2x = -fr1y
            a2y = fr1x
        sign = g
        if c == 1:
            sign = g * mirrored
        g1x = sign * (a1x + wp.cw_mul(cc, h1x))
        g1y = sign * (a1y + wp.cw_mul(cc, h1y))
        g1z = sign * (a1z + wp.cw_mul(cc, h1z))
        g2x = sign * (a2x + wp.cw_mul(cc, h2x))
        g2y = sign * (a2y + wp.cw_mul(cc, h2y))
        g2z = sign * (a2z + wp.cw_mul(cc, h2z))
        _lane_add(d_src, c, col_a, t, -g1x)
        _lane_add(d_src, c, col_a + 1, t, -g1y)
        _lane_add(d_src, c, col_a + 2, t, -g1z)
        _lane_add(d_src, c, col_b, t, -g2x)
        _lane_add(d_src, c, col_b + 1, t, -g2y)
        _lane_add(d_src, c, col_b + 2, t, -g2z)
        _lane_add(d_target, c, 0, t, g1x + g2x)
        _lane_add(d_target, c, 1, t, mirrored * (g1y + g2y))
        _lane_add(d_target, c, 2, t, g1z + g2z)
    gf = g * f
    return wp.cw_mul(gf, cx), mirrored * wp.cw_mul(gf, cy), wp.cw_mul(gf, cz)


@wp.kernel(module="unique", module_options={"cpu_compiler_flags": "-march=native"})
def lane_velocity_jacobian(group: wp.array(dtype=int), px: wp.array(dtype=lanes), py: wp.array(dtype=lanes),
                           pz: wp.array(dtype=lanes), rings: wp.array2d(dtype=wp.vec3d),
                           seg_gamma: wp.array(dtype=wp.float64), symmetry: int,
                           core2: wp.float64, vertex0: int, d_src: wp.array3d(dtype=lanes),
                           d_target: wp.array3d(dtype=lanes), velocity: wp.array2d(dtype=lanes)):
    """The CPU's velocity-Jacobian kernel over groups of LANES points (coordinates by
    component, :func:`aerowarp._device.pack_lanes` without mirror lanes): what
    :func:`velocity_jacobian_kernel` adds for a point, here for the lanes of group
    ``t = group[tid]``, into ``d_src[c, 3 (vertex0 + i (n + 1) + j) + d, t]``,
    ``d_target[c, d, t]`` and ``velocity[c, t]`` (lanes: on the host the points are the last
    axis, contiguous, the layout of the host's sparse products).  Launch over the groups (one
    thread walks the whole grid); ``group`` numbers them in the outputs, so that a launch split
    over threads (each its rows of ``group`` and the points) writes each group's own column."""
    tid = wp.tid()
    t = group[tid]                  # the outputs' column; the points are this launch's own
    m = rings.shape[0] - 1
    n = rings.shape[1] - 1
    chord0 = (m + 1) * n
    vx = lanes()
    vy = lanes()
    vz = lanes()
    for image in range(1 + symmetry):
        x = px[tid]
        y = py[tid]
        z = pz[tid]
        if image == 1:
            y = -y
        for i in range(m + 1):
            for j in range(n + 1):
                col = 3 * (vertex0 + i * (n + 1) + j)
                if j < n:
                    g = seg_gamma[i * n + j]
                    if g != ZERO:
                        ux, uy, uz = _lane_segment_jacobian(x, y, z, rings[i, j], rings[i, j + 1], g,
                                                            image, core2, t, col, col + 3, d_src,
                                                            d_target)
                        vx = vx + ux
                        vy = vy + uy
                        vz = vz + uz
                if i < m:
                    g = seg_gamma[chord0 + i * (n + 1) + j]
                    if g != ZERO:
                        ux, uy, uz = _lane_segment_jacobian(x, y, z, rings[i, j], rings[i + 1, j], g,
                                                            image, core2, t, col, col + 3 * (n + 1),
                                                            d_src, d_target)
                        vx = vx + ux
                        vy = vy + uy
                        vz = vz + uz
    velocity[0, t] = velocity[0, t] + vx
    velocity[1, t] = velocity[1, t] + vy
    velocity[2, t] = velocity[2, t] + vz
