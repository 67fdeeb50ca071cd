"""Moving lattice data to a Warp device and launching the kernels on it.

Warp runs a CPU kernel on one thread. The heavy kernels here (influence matrices, induced
velocities, their derivatives) are independent over their target points, so on the CPU
:func:`launch_split` cuts the points into one chunk per core and launches the chunks from a
thread pool: the compiled kernel runs outside Python's global interpreter lock, and every chunk
writes its own rows, so the result is the same as one launch, bit for bit. The number of threads
is the number of cores this process may use, or ``AEROWARP_CPU_THREADS``.

OpenBLAS keeps its worker threads spinning for a while after each call; on a machine with few
cores they then take the cores from these kernels (measured many times slower, see "BLAS
threads" in docs/uvlm.md). :func:`blas_threads` holds BLAS to ``AEROWARP_BLAS_THREADS``
threads (0 leaves BLAS alone) inside the solvers: by default one with a CPU device, and with a
CUDA device half the host's cores, at most 8: with all the cores of a GPU host the static
sweep was slower than with any of 1, 4 or 8, and 8 ran the free-wake gust faster than 1
(docs/uvlm.md).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import warp as wp

# Warp announces its start and every module it loads on stdout; a library prints nothing unless
# asked (``warp.config.log_level = warp.LOG_INFO`` after importing aerowarp, or
# ``warp.config.quiet = False`` before Warp 1.20, brings the messages back); warnings still show
wp.config.quiet = True
if hasattr(wp, "LOG_WARNING"):
    wp.config.log_level = wp.LOG_WARNING

from . import kernels

_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def cpu_threads() -> int:
    """Threads aerowarp splits its CPU kernels over: ``AEROWARP_CPU_THREADS`` if set, else the
    number of cores this process may use."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:          # not on Linux
        cores = os.cpu_count() or 1
    return _positive_env("AEROWARP_CPU_THREADS", max(1, cores), 1)


def _positive_env(name: str, default: int, minimum: int) -> int:
    env = os.environ.get(name)
    if not env:
        return default
    try:
        value = int(env)
    except ValueError:
        value = minimum - 1
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {env!r}")
    return value


_blas_controller = None
_blas_lock = threading.Lock()
_blas_active = 0        # blas_threads contexts inside, over all threads
_blas_limiter = None    # threadpoolctl's limiter of the first of them, undone by the last out


@contextlib.contextmanager
def blas_threads(device: str):
    """Context manager: BLAS on ``AEROWARP_BLAS_THREADS`` threads for the work on ``device``
    (default 1 for a CPU device; half the cores, at most 8, for a CUDA device).

    aerowarp's solvers use it around their own work; a script that mixes its own BLAS-heavy
    steps with aerowarp CPU kernels may use it too, and a loop of many short calls (a stepper's
    steps) may hold it once around the loop. BLAS's thread count belongs to the process: the
    first context in (of any thread) sets the limit, contexts entered while one is held change
    nothing (a count and a lock, no threadpoolctl call), and the last one out restores BLAS, so
    that a thread leaving its context never lifts the limit under another thread's solve. Does
    nothing with ``AEROWARP_BLAS_THREADS=0``.

    Parameters
    ----------
    device : str
        The Warp device the work inside runs on ("cpu", "cuda:0"): it sets the default limit.
    """
    cuda = str(device).startswith("cuda")
    limit = _positive_env("AEROWARP_BLAS_THREADS", min(8, max(1, cpu_threads() // 2)) if cuda else 1, 0)
    if limit == 0:
        yield
        return
    global _blas_controller, _blas_active, _blas_limiter
    with _blas_lock:
        if _blas_active == 0:
            # the BLAS libraries loaded, found again whenever modules were imported since the
            # last look (an extension may bring its own OpenBLAS: slycot does)
            if _blas_controller is None or _blas_controller[0] != len(sys.modules):
                import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS is loaded by then)
                from threadpoolctl import ThreadpoolController
                _blas_controller = (len(sys.modules), ThreadpoolController())
            _blas_limiter = _blas_controller[1].limit(limits=limit, user_api="blas")
        _blas_active += 1
    try:
        yield
    finally:
        with _blas_lock:
            _blas_active -= 1
            if _blas_active == 0:
                _blas_limiter.restore_original_limits()
                _blas_limiter = None


def _executor(n: int) -> ThreadPoolExecutor:
    global _pool
    with _pool_lock:
        if _pool is None or _pool._max_workers < n:
            _pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="aerowarp-cpu")
        return _pool


def launch_split(kernel, dim, inputs: list, outputs: list, split: set, device: str,
                 min_rows: int = 8):
    """``wp.launch`` whose first launch dimension is cut into chunks run by CPU threads.

    Parameters
    ----------
    kernel, inputs, outputs, device : as for ``wp.launch``.
    dim : int or tuple; its first entry is the dimension that is split.
    split : positions, in ``inputs + outputs``, of the arrays indexed by that dimension (their
        first axis); each chunk gets views of those rows, every other argument whole.
    min_rows : smallest chunk worth a thread.

    On a GPU, with one thread, or with fewer rows than ``2 min_rows``, this is one launch.
    The kernel's module is loaded in the calling thread before the chunks run (Warp's loading
    is not safe from several threads at once).
    """
    dims = (dim,) if isinstance(dim, int) else tuple(dim)
    n_rows = int(dims[0])
    threads = 1 if str(device).startswith("cuda") else min(cpu_threads(), n_rows // max(min_rows, 1))
    if threads <= 1:
        wp.launch(kernel, dim=dims if len(dims) > 1 else dims[0], inputs=inputs, outputs=outputs,
                  device=device)
        return
    bounds = np.linspace(0, n_rows, threads + 1).astype(int)
    n_in = len(inputs)

    def run(k: int):
        lo, hi = int(bounds[k]), int(bounds[k + 1])
        args = [a[lo:hi] if i in split else a for i, a in enumerate(list(inputs) + list(outputs))]
        wp.launch(kernel, dim=(hi - lo,) + dims[1:] if len(dims) > 1 else hi - lo,
                  inputs=args[:n_in], outputs=args[n_in:], device=device)

    # Warp loads (and may compile) a kernel's module at its first launch, which is not safe from
    # several threads at once: load it here first (a look-up once it is loaded)
    kernel.module.load(wp.get_device(device))
    for future in [_executor(threads).submit(run, k) for k in range(threads)]:
        future.result()


def cuda_device() -> str | None:
    """The first CUDA device's Warp name ("cuda:0") where Warp finds one, else None."""
    wp.init()
    return "cuda:0" if wp.is_cuda_available() else None


def check_device(device: str) -> str:
    """Validate a Warp device name, initialising Warp on first use."""
    wp.init()
    try:
        return str(wp.get_device(device))
    except (RuntimeError, ValueError) as err:
        raise ValueError(f"unknown or unavailable Warp device {device!r}: {err}") from None


def vec3(values: np.ndarray, device: str) -> wp.array:
    """(..., 3) float64 host array -> Warp vec3d array of shape ``values.shape[:-1]``."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    return wp.array(values, dtype=wp.vec3d, device=device)


def scalars(values: np.ndarray, device: str) -> wp.array:
    """Host float64 array -> Warp float64 array of the same shape."""
    return wp.array(np.ascontiguousarray(values, dtype=np.float64), dtype=wp.float64,
                    device=device)


def zeros_vec3(shape, device: str) -> wp.array:
    return wp.zeros(shape, dtype=wp.vec3d, device=device)


_MIRROR = np.array([1.0, -1.0, 1.0])


def pack_lanes(arrays, symmetry: bool):
    """Host (P, 3) arrays (points, normals) as groups of ``kernels.LANES`` lanes for the CPU's lane
    kernels: per array three (groups, LANES) component arrays, and ``rows`` (groups, per) of the
    point in each lane (-1: padding, a copy of point 0).  With ``symmetry`` each group holds
    ``per = LANES / 2`` points and, in the upper lanes, their mirror images about y = 0."""
    lanes = kernels.LANES
    per = lanes // 2 if symmetry else lanes
    n_points = arrays[0].shape[0]
    groups = -(-n_points // per)
    rows = np.full(groups * per, -1, dtype=np.int32)
    rows[:n_points] = np.arange(n_points)
    rows = rows.reshape(groups, per)
    take = np.maximum(rows, 0)
    packed = []
    for a in arrays:
        g = np.asarray(a, dtype=np.float64)[take]                    # (groups, per, 3)
        if symmetry:
            g = np.concatenate([g, g * _MIRROR], axis=1)
        packed.append(np.ascontiguousarray(np.moveaxis(g, -1, 0)))   # (3, groups, LANES)
    return packed, rows


def _lanes(component: np.ndarray, device: str) -> wp.array:
    return wp.array(component, dtype=kernels.lanes, device=device)


def _leading_axis(out: wp.array) -> wp.array:
    """``out`` viewed with a leading axis of one (any strides: a transposed output too)."""
    if out.is_contiguous:
        return out.reshape((1,) + out.shape)
    return wp.array(ptr=out.ptr, shape=(1,) + tuple(out.shape), strides=(0,) + tuple(out.strides),
                    dtype=out.dtype, device=out.device)


def normalwash_into(out: wp.array, points: wp.array, normals: wp.array, rings: wp.array,
                    symmetry: bool, core_radius: float, col0: int, device: str,
                    block: int | None = None):
    """Write the normal-wash influence of the unit rings of one grid into ``out[:, col0:...]``.

    On a CPU the lane kernel (kernels.lane_normalwash); on a GPU the column walk with ``block``
    spanwise columns per thread (by default the fastest measured there).
    """
    n_span = rings.shape[1] - 1
    if points.shape[0] == 0 or rings.shape[0] < 2 or n_span < 1:
        return
    if not str(device).startswith("cuda") and block is None:
        (p, nrm), rows = pack_lanes([points.numpy(), normals.numpy()], symmetry)
        launch_split(kernels.lane_normalwash_kernel(rows.shape[1]),
                     (rows.shape[0], -(-n_span // kernels.LANE_BLOCK)),
                     [*(_lanes(c, device) for c in p), *(_lanes(c, device) for c in nrm),
                      wp.array(rows, dtype=int, device=device), rings,
                      wp.float64(core_radius ** 2), int(col0)], [_leading_axis(out)],
                     {0, 1, 2, 3, 4, 5, 6}, device)
        return
    if block is None:
        block = kernels.BLOCK_CUDA      # (a CPU without a block takes the lane kernel above)
    n_blocks = (n_span + block - 1) // block
    launch_split(kernels.normalwash_kernel(block), (points.shape[0], n_blocks),
                 [points, normals, rings, int(bool(symmetry)), wp.float64(core_radius ** 2),
                  int(col0)], [out], {0, 1, 6}, device)


def velocity_components_into(out: wp.array, packed, rings: wp.array, core_radius: float,
                             col0: int, device: str):
    """Write the velocity influence of the unit rings of one grid into ``out[c, :, col0:...]``
    (``out`` (3, points, columns) on a CPU device, ``packed`` the points as :func:`pack_lanes`
    gives them, with the symmetry's image lanes or without): the lane kernel
    (kernels.lane_velocity_matrix_kernel)."""
    n_span = rings.shape[1] - 1
    (p,), rows = packed
    if rows.shape[0] == 0 or rings.shape[0] < 2 or n_span < 1:
        return
    block = kernels.LANE_VELOCITY_BLOCK
    comps = [_lanes(c, device) for c in p]
    launch_split(kernels.lane_velocity_matrix_kernel(rows.shape[1], block),
                 (rows.shape[0], -(-n_span // block)),
                 [*comps, *comps, wp.array(rows, dtype=int, device=device), rings,
                  wp.float64(core_radius ** 2), int(col0)], [out], {0, 1, 2, 3, 4, 5, 6}, device)


def velocity_into(out: wp.array, points: wp.array, rings: wp.array, symmetry: bool,
                  core_radius: float, col0: int, device: str):
    """Add the velocity influence of the unit rings of one grid into ``out[:, col0:...]`` (the
    column walk: a GPU's)."""
    n_span = rings.shape[1] - 1
    if points.shape[0] == 0 or rings.shape[0] < 2 or n_span < 1:
        return
    launch_split(kernels.aic_velocity, (points.shape[0], n_span),
                 [points, rings, int(bool(symmetry)), wp.float64(core_radius ** 2), int(col0)],
                 [out], {0, 5}, device)


def n_grid_segments(m: int, n: int) -> int:
    """Unique segments of an m x n ring grid: spanwise (m + 1) n plus chordwise m (n + 1)."""
    return (m + 1) * n + m * (n + 1)


def grid_segments_into(seg_a, seg_b, seg_gamma, rings, gamma, upstream, downstream,
                       root_on_plane: bool, offset: int, device: str):
    """Fill the segment arrays from one ring grid and its circulation (kernels.grid_segments)."""
    wp.launch(kernels.grid_segments, dim=(rings.shape[0], rings.shape[1]),
              inputs=[rings, gamma, upstream, downstream, int(bool(root_on_plane)), int(offset)],
              outputs=[seg_a, seg_b, seg_gamma], device=device)


def add_induced_velocity(out: wp.array, points: wp.array, segments, symmetry: bool,
                         core_radius: float, device: str):
    """``out += velocity induced at points by the segments``, lists of (end a, end b,
    circulation) arrays: on a CPU the lane kernel (kernels.lane_velocity) in one pass over the
    points for the lists joined, on a GPU one thread a point a list
    (kernels.induced_velocity_segments)."""
    segments = [abg for abg in segments if abg[0].shape[0]]
    if points.shape[0] == 0 or not segments:
        return
    core2 = wp.float64(core_radius ** 2)
    if str(device).startswith("cuda"):
        for a, b, g in segments:
            launch_split(kernels.induced_velocity_segments, points.shape[0],
                         [points, a, b, g, int(bool(symmetry)), core2], [out], {0, 6}, device)
        return
    (p,), rows = pack_lanes([points.numpy()], symmetry)
    groups, per = rows.shape
    p = [_lanes(c, device) for c in p]
    valid = rows >= 0
    target = out.numpy()            # a view of a CPU array: adding to it adds to ``out``
    if len(segments) == 1:
        a, b, g = segments[0]
    else:                           # one pass over the points for all the lists
        a, b, g = (np.concatenate([abg[k].numpy() for abg in segments]) for k in range(3))
        a, b, g = vec3(a, device), vec3(b, device), scalars(g, device)
    v = [wp.empty(groups, dtype=kernels.lanes, device=device) for _ in range(3)]
    launch_split(kernels.lane_velocity, groups, [*p, a, b, g, core2], v, {0, 1, 2, 7, 8, 9}, device)
    v = np.stack([c.numpy() for c in v], axis=-1)                      # (groups, LANES, 3)
    if symmetry:
        v = v[:, :per] + v[:, per:] * _MIRROR
    target[rows[valid]] += v[valid]


#: Spanwise columns per strip of the grid-walk velocity kernel (kernels.grid_velocity_kernel).
VELOCITY_BLOCK_CPU = 8
VELOCITY_BLOCK_CUDA = 2


def add_grid_velocity(out: wp.array, points: wp.array, rings: wp.array, seg_gamma: wp.array,
                      symmetry: bool, core_radius: float, device: str, block: int | None = None):
    """``out += velocity induced at points by one grid's segments`` (kernels.grid_velocity_kernel)."""
    if points.shape[0] == 0 or rings.shape[0] < 1 or rings.shape[1] < 2:
        return
    if block is None:
        block = VELOCITY_BLOCK_CUDA if str(device).startswith("cuda") else VELOCITY_BLOCK_CPU
    launch_split(kernels.grid_velocity_kernel(block), points.shape[0],
                 [points, rings, seg_gamma, int(bool(symmetry)), wp.float64(core_radius ** 2)],
                 [out], {0, 5}, device)


def root_on_plane(vertices: np.ndarray, symmetry: bool) -> bool:
    """Whether a grid's root column lies on the symmetry plane (its chordwise root
    segments then meet their images and carry no net circulation)."""
    return bool(symmetry) and bool(np.all(np.abs(vertices[:, 0, 1]) <= 1e-12))
