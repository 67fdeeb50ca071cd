"""Benchmark of aerowarp's hot paths: AIC assembly and one free-wake time step.

    python benchmarks/aero.py                      # Warp CPU against numpy, then the free wake
    python benchmarks/aero.py --device cuda:0      # the same on a GPU (numpy still on the CPU)

For 512, 2048, 8192 and 32768 panels it times the bound-on-bound normal-wash AIC of a flat
rectangular lattice (no symmetry plane): Warp on the chosen device against a vectorised
numpy float64 implementation (ring by ring, four segments each, over all target-ring
pairs at once, in row chunks to bound memory).  A "ring interaction" is one target-ring
pair.  Warp compiles at the first launch, so every case is warmed up first; the device is
synchronised before the clock is read; the table gives medians.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
import warp as wp

import aerowarp
from aerowarp import _device, kernels

wp.set_module_options({"enable_backward": False})

SHAPES = {512: (16, 32), 2048: (32, 64), 8192: (64, 128), 32768: (128, 256)}


def numpy_aic(points, normals, rings, chunk_pairs=2_000_000):
    """Normal-wash AIC of unit rings with numpy float64, vectorised over target-ring pairs."""
    m, n = rings.shape[0] - 1, rings.shape[1] - 1
    corners = [rings[:-1, :-1], rings[:-1, 1:], rings[1:, 1:], rings[1:, :-1]]
    corners = [c.reshape(-1, 3) for c in corners]
    out = np.empty((points.shape[0], m * n))
    rows = max(1, chunk_pairs // (m * n))
    for start in range(0, points.shape[0], rows):
        p = points[start:start + rows, None, :]
        vel = np.zeros((p.shape[0], m * n, 3))
        for k in range(4):
            a, b = corners[k][None], corners[(k + 1) % 4][None]
            r1, r2 = p - a, p - b
            c = np.cross(r1, r2)
            c2 = np.einsum("...i,...i", c, c)
            n1 = np.sqrt(np.einsum("...i,...i", r1, r1))
            n2 = np.sqrt(np.einsum("...i,...i", r2, r2))
            r0 = b - a
            s = np.einsum("...i,...i", r0, r1 / n1[..., None] - r2 / n2[..., None])
            far = c2 > 1e-18 * np.einsum("...i,...i", r0, r0)
            vel += np.where(far, s / (4 * np.pi * np.where(far, c2, 1.0)), 0.0)[..., None] * c
        out[start:start + rows] = np.einsum("pk,prk->pr", normals[start:start + rows], vel)
    return out


@wp.kernel
def naive_aic(points: wp.array(dtype=wp.vec3d), normals: wp.array(dtype=wp.vec3d),
              rings: wp.array2d(dtype=wp.vec3d), core2: wp.float64,
              out: wp.array2d(dtype=wp.float64)):
    """Baseline: one thread per target-ring pair, four segments per ring, nothing shared."""
    p, r = wp.tid()
    n = rings.shape[1] - 1
    i = r // n
    j = r - i * n
    v = kernels.ring_velocity(points[p], rings[i, j], rings[i, j + 1], rings[i + 1, j + 1],
                              rings[i + 1, j], core2)
    out[p, r] = wp.dot(normals[p], v)


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_aic(device, sizes, numpy_max, with_naive, block=None):
    lat_rows = []
    for n_panels in sizes:
        m, n = SHAPES[n_panels]
        lat = aerowarp.Lattice.rectangular(semi_span=n / 4, chord=m / 8, n_chord=m, n_span=n,
                                           symmetry=False)
        pts = _device.vec3(lat.collocation, device)
        nrm = _device.vec3(lat.normals, device)
        rings = _device.vec3(lat.rings[0], device)
        out = wp.zeros((n_panels, n_panels), dtype=wp.float64, device=device)

        def warp_aic():
            _device.normalwash_into(out, pts, nrm, rings, False, lat.core_radius, 0, device,
                                    block)
            wp.synchronize_device(device)

        def naive():
            wp.launch(naive_aic, dim=(n_panels, n_panels),
                      inputs=[pts, nrm, rings, wp.float64(lat.core_radius ** 2)], outputs=[out],
                      device=device)
            wp.synchronize_device(device)

        repeats = 5 if n_panels <= 8192 else 3
        t_naive = None
        if with_naive:
            naive()                                    # compile / warm up
            t_naive = _median_time(naive, repeats)
        warp_aic()                                     # compile / warm up
        t_warp = _median_time(warp_aic, repeats)
        t_np = None
        if n_panels <= numpy_max:
            numpy_aic(lat.collocation[:8], lat.normals[:8], lat.rings[0])   # warm up
            ref = None

            def run_np():
                nonlocal ref
                ref = numpy_aic(lat.collocation, lat.normals, lat.rings[0])

            t_np = _median_time(run_np, 3 if n_panels <= 2048 else 1)
            err = np.abs(out.numpy() - ref).max() / np.abs(ref).max()
            assert err < 1e-12, f"Warp and numpy AIC differ by {err:.2e}"
        lat_rows.append((n_panels, t_warp, t_naive, t_np))
    return lat_rows


def bench_free_wake(device, n_wake_rows=625):
    """One free-wake step: 512 bound panels (16 x 32), 625 x 32 = 20,000 wake panels."""
    m, n = SHAPES[512]
    lat = aerowarp.Lattice.rectangular(semi_span=8.0, chord=2.0, n_chord=m, n_span=n,
                                       symmetry=False)
    flow = aerowarp.UnsteadyFlow(free_stream=aerowarp.free_stream(10.0, 5.0), density=1.225,
                                 dt=2.0 / (m * 10.0), n_wake=n_wake_rows, free_wake=True)
    state = aerowarp.UnsteadyState(lat, flow, device=device, initial="steady")
    aerowarp.step(state)                               # warm up
    wp.synchronize_device(device)

    def one_step():
        aerowarp.step(state)
        wp.synchronize_device(device)

    return _median_time(one_step, 3), m * n, n_wake_rows * n


def agreement(device, reference="cpu"):
    """Largest relative difference between two devices: AIC, steady and unsteady results."""
    lat = aerowarp.Lattice.tapered(3.0, 1.0, 0.5, 8, 24, sweep_deg=20.0, symmetry=True)
    rows = []

    def rel(a, b):
        return float(np.abs(a - b).max() / np.abs(b).max())

    aic = [aerowarp.bound_aic(lat, device=d) for d in (device, reference)]
    rows.append(("bound AIC (192 x 192, images)", rel(*aic)))
    steady = [aerowarp.solve_steady(lat, 30.0, 4.0, 1.225, device=d) for d in (device, reference)]
    rows.append(("steady circulation", rel(steady[0].gamma, steady[1].gamma)))
    rows.append(("steady vertex forces", rel(steady[0].vertex_forces[0],
                                             steady[1].vertex_forces[0])))
    lifts = []
    for d in (device, reference):
        flow = aerowarp.UnsteadyFlow(free_stream=(30.0, 0.0, 1.0), density=1.225, dt=1 / 240,
                                     n_wake=40, free_wake=True,
                                     gust=aerowarp.OneMinusCosineGust(length=2.0, amplitude=1.0))
        state = aerowarp.UnsteadyState(lat, flow, device=d)
        lifts.append(np.array([aerowarp.step(state).lift for _ in range(30)]))
    rows.append(("free-wake gust run, lift over 30 steps", rel(*lifts)))
    grads = [aerowarp.normalwash_derivatives(lat, steady[1].gamma, steady[1].wake, device=d)
             for d in (device, reference)]
    rows.append(("normal-wash Jacobian", rel(grads[0].d_vertices, grads[1].d_vertices)))
    print(f"agreement {device} vs {reference} (max |difference| / max |value|):")
    for name, value in rows:
        print(f"  {name:45s} {value:.2e}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--sizes", type=int, nargs="*", default=sorted(SHAPES))
    parser.add_argument("--numpy-max", type=int, default=8192,
                        help="largest lattice also timed with numpy (default 8192)")
    parser.add_argument("--no-free-wake", action="store_true")
    parser.add_argument("--agreement", action="store_true",
                        help="only compare results on --device against the CPU")
    parser.add_argument("--block", default="default",
                        help="'default': the device's kernel (the lane kernel on a CPU, the column "
                             "walk with 2 columns a thread on a GPU); a number: the column walk "
                             "with that many spanwise columns per thread; 'auto': the fastest "
                             "walk of 1, 2, 4, 8 at the largest size")
    parser.add_argument("--naive", action="store_true",
                        help="also time a one-thread-per-pair Warp kernel (GPU baseline)")
    args = parser.parse_args(argv)
    wp.config.quiet = True
    wp.init()
    device = _device.check_device(args.device)
    name = wp.get_device(device).name
    if args.agreement:
        agreement(device)
        return
    print(f"aerowarp AIC benchmark on {device} ({name}); warp {wp.__version__}, "
          f"numpy {np.__version__}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPU cores; float64")
    block = args.block
    if block == "auto":
        best = None
        for b in (1, 2, 4, 8):
            (row,) = bench_aic(device, [max(args.sizes)], 0, False, b)
            rate = row[0] ** 2 / row[1]
            print(f"block {b}: {rate:.3e} ring interactions/s at {row[0]} panels", flush=True)
            if best is None or rate > best[1]:
                best = (b, rate)
        block = best[0]
    if block == "default" and not device.startswith("cuda"):
        block = None
        print(f"AIC kernel: CPU lanes ({kernels.LANES} targets a thread)")
    else:
        block = kernels.BLOCK_CUDA if block == "default" else int(block)
        print(f"AIC kernel: column walk, {block} spanwise columns per thread")
    print(f"{'panels':>7} {'interactions':>13} {'warp s':>10} {'warp int/s':>11} "
          f"{'naive int/s':>11} {'numpy s':>9} {'numpy int/s':>11} {'speed-up':>8}")
    for n_panels, t_warp, t_naive, t_np in bench_aic(device, args.sizes, args.numpy_max,
                                                     args.naive, block):
        pairs = n_panels ** 2
        naive_col = f"{pairs / t_naive:11.3e}" if t_naive else f"{'-':>11}"
        np_cols = (f"{t_np:9.3f} {pairs / t_np:11.3e} {t_np / t_warp:8.1f}" if t_np
                   else f"{'-':>9} {'-':>11} {'-':>8}")
        print(f"{n_panels:7d} {pairs:13.3e} {t_warp:10.4f} {pairs / t_warp:11.3e} {naive_col} "
              f"{np_cols}", flush=True)
    if not args.no_free_wake:
        t_step, n_bound, n_wake = bench_free_wake(device)
        print(f"free-wake step: {n_bound} bound + {n_wake} wake panels: {t_step:.3f} s "
              f"(median of 3)")


if __name__ == "__main__":
    main()
