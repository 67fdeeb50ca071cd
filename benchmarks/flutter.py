"""Benchmark of the flutter analysis of the Pazy wing at SHARPy's AePW3 settings: skin on,
M = 16, N = 30, a 20-chord wake, 16 modes, the reduced aerodynamics under error control
(``rom_tol`` = 1e-4, as a deformed sweep runs it: no balancing, no gust control).

Target (issue 14): SHARPy 2.4, measured side by side on two cores for the deformed Pazy at one
speed with these settings, takes 172 s; aerowarp at least 60 times faster, about 2.8 s a speed,
with the error estimate at most 20 % of it and the full-order reference eigenvalues at one
speed in at most 60 s.

1. Per-speed wall time of the deformed analysis at 5 deg as the sweep runs it, split by stage:
   static equilibrium (from the previous speed), structural linearisation, linear UVLM and its
   projection, reduction (Krylov basis and projections), error estimate (its full-order solves),
   eigenvalues, coupling (medians over a few speeds); with ``--baseline`` also the former fixed
   reduction (order 4 at k = 0, 0.4, 1.2, no error control) in the same run.
2. The full-order reference: ``full_order_eigenvalues`` of the 16 structural modes at one speed.
3. The straight-wing analysis: one linearisation, then 81 speeds rescaled.
4. The deformed sweep 10-90 m/s in 1 m/s steps at 5 deg (``--sweep``; many minutes).
5. The linear system of a speed with control surfaces (the control-surface issue's target: a
   case with two surfaces and six outputs at most 1.2 times the gust-only linear system):
   ``linear_system`` of the deformed wing at 40 m/s, 5 deg, with the default reduction (gust
   and response checks, balancing), gust only against the aileron and flap of
   ``benchmarks/control_surfaces.py`` with its six outputs (seven rounds, the two alternated;
   the median of the rounds' ratios).

Run: ``python benchmarks/flutter.py [--baseline] [--sweep]``. The analyses hold BLAS to one
thread on the CPU (``AEROWARP_BLAS_THREADS``, default 1): on a 2-core machine OpenBLAS's
threads contend with Warp's.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import stability
from control_surfaces import OUTPUTS, SURFACES, alternated, median_ratio
from stability.aeroelastic import linear_model

SHARPY_SECONDS = 172.0      # SHARPy 2.4, one deformed speed at these settings, two cores (issue 14)
STAGES = ("equilibrium", "structure", "uvlm", "reduction", "error_estimate", "eigenvalues", "coupling")


def per_speed(wing, **settings):
    """Median stage times of four consecutive deformed speeds at 5 deg, and the last model."""
    stages, eq, model = [], None, None
    for v in (40.0, 41.0, 42.0, 43.0):
        t = time.perf_counter()
        model = linear_model(wing, v, alpha_deg=5.0, equilibrium=eq, balance_tol=None, gust_tol=None,
                             **settings)
        t1 = time.perf_counter()
        model.system.eigen()            # computed (and kept) by the error control when it is on
        t2 = time.perf_counter()
        eq = model.equilibrium
        timings = dict(model.timings)
        timings["eigenvalues"] = timings.get("eigenvalues", 0.0) + (t2 - t1)
        stages.append(dict(timings, total=t2 - t))
    return {key: statistics.median(s.get(key, 0.0) for s in stages) for key in (*STAGES, "total")}, model


def with_surfaces(wing, repeats: int = 7):
    """The linear system at 40 m/s, 5 deg, gust only and with two surfaces and six outputs, the
    two alternated ``repeats`` times (the machine's drift shared): {label: (median seconds,
    states)} and the median of the rounds' ratios."""
    surfaced = wing.replace(control_surfaces=SURFACES)
    built = alternated({"gust only": lambda: stability.linear_system(wing, 40.0, alpha_deg=5.0),
                        "aileron + flap, 6 outputs": lambda: stability.linear_system(
                            surfaced, 40.0, alpha_deg=5.0, outputs=OUTPUTS)}, repeats)
    (gust, _), (surf, _) = built.values()
    return ({label: (statistics.median(t), system.nstates) for label, (t, system) in built.items()},
            median_ratio(surf, gust))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--baseline", action="store_true", help="also time the former fixed reduction")
    parser.add_argument("--sweep", action="store_true", help="also time the 81-speed deformed sweep")
    args = parser.parse_args()
    print(f"flutter benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d %H:%M')}, OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
          f"load {os.getloadavg()[0]:.2f}")
    wing = stability.cases.pazy(skin=True, n_span=30, wake_length_chords=20.0)
    linear_model(wing, 40.0, alpha_deg=5.0, n_modes=4)  # warm-up: kernels and element functions
    runs = {"error control (rom_tol 1e-4)": per_speed(wing)}
    if args.baseline:
        runs["fixed: order 4 at k = 0, 0.4, 1.2"] = per_speed(wing, krylov_frequencies=(0.0, 0.4, 1.2),
                                                              rom_tol=None)
    names = list(runs)
    print("deformed Pazy, 5 deg, M = 16, N = 30, 20-chord wake, 16 modes: seconds a speed "
          "(median of 4)")
    print(f"  {'stage':>14} " + " ".join(f"{n:>34}" for n in names))
    for key in (*STAGES, "total"):
        print(f"  {key:>14} " + " ".join(f"{runs[n][0][key]:34.3f}" for n in names))
    for n in names:
        timing, model = runs[n]
        error = model.error
        share = timing["error_estimate"] / timing["total"]
        print(f"  {n}: {model.rom.n_states} aero states; vs SHARPy's {SHARPY_SECONDS:g} s (timed on "
              f"dev-2core: on another machine scale by the two machines' ratio, BENCHMARKS.md): "
              f"{SHARPY_SECONDS / timing['total']:.0f}x"
              + ("" if error is None else f"; estimate {error.max_damping_error:.1e} after "
                 f"{error.enrichments} rounds, {100 * share:.0f} % of the speed"))
    model = runs[names[0]][1]
    t = time.perf_counter()
    exact = stability.full_order_eigenvalues(model)
    seconds = time.perf_counter() - t
    true = np.abs(exact.eigenvalues - exact.rom_eigenvalues) / np.abs(exact.eigenvalues)
    print(f"full-order reference at 43 m/s ({model.full_aero.n_states} aero states): {seconds:.1f} s, "
          f"{exact.iterations.sum()} secant iterations; largest distance of the reduced model's "
          f"eigenvalues {true.max():.1e} (estimate {model.error.max_damping_error:.1e})")
    cases, ratio = with_surfaces(wing)
    (gust_s, gust_n), (surf_s, surf_n) = cases.values()
    print(f"linear system at 40 m/s, 5 deg (7 rounds alternated, medians): gust only {gust_s:.2f} s, "
          f"{gust_n} states; aileron + flap, 6 outputs {surf_s:.2f} s, {surf_n} states; ratio (the "
          f"rounds' median) {ratio:.2f} (target at most 1.2)")
    straight = stability.cases.pazy(skin=True, n_span=30)
    speeds = np.arange(10.0, 90.5, 1.0)
    t = time.perf_counter()
    res = stability.flutter_sweep(straight, speeds, alpha_deg=0.0, deformed=False, n_modes=16)
    seconds = time.perf_counter() - t
    lin = res.settings["linearisation_timings"]
    print(f"straight wing (10-chord wake), one linearisation ({sum(lin.values()):.2f} s) + "
          f"{speeds.size} speeds: {seconds:.2f} s; {res.summary()}")
    if args.sweep:
        t = time.perf_counter()
        res = stability.flutter_sweep(wing, speeds, alpha_deg=5.0, deformed=True, n_modes=16)
        sweep = time.perf_counter() - t
        print(f"deformed sweep 10-90 m/s ({speeds.size} speeds) at 5 deg: {sweep:.1f} s "
              f"({sweep / speeds.size:.2f} s per speed); {res.summary()}")


if __name__ == "__main__":
    main()
