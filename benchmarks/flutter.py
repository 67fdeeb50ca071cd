"""Benchmark of the flutter analysis of the Pazy wing (skin on, M = 16, N = 30, 10-chord wake,
16 modes, Krylov order 4 at reduced frequencies 0, 0.4, 1.2, then balanced truncation at 1e-6).

1. Per-speed wall time of the deformed analysis at 5 deg as the sweep runs it, split by stage:
   static equilibrium (from the previous speed), structural linearisation, linear UVLM and its
   projection, Krylov reduction, coupling, eigenvalues (medians over a few speeds); then what
   the balanced truncation (``linear_model``'s default, skipped in deformed sweeps) would add.
2. The deformed sweep 10-90 m/s in 1 m/s steps at 5 deg (``--sweep``; minutes).
3. The straight-wing analysis: one linearisation, then 81 speeds rescaled.

Run: ``python benchmarks/flutter.py [--sweep]``. The analyses hold BLAS to one thread on the CPU
(``AEROWARP_BLAS_THREADS``, default 1): on a 2-core machine OpenBLAS's threads contend with Warp's.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import stability
from stability.aeroelastic import linear_model


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sweep", action="store_true", help="also time the 81-speed deformed sweep")
    args = parser.parse_args()
    print(f"flutter benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d %H:%M')}, OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
          f"load {os.getloadavg()[0]:.2f}")
    wing = stability.cases.pazy(skin=True, n_span=30)
    linear_model(wing, 40.0, alpha_deg=5.0)  # warm-up: kernels and element functions
    stages, eq = [], None
    for v in (40.0, 41.0, 42.0, 43.0):
        t = time.perf_counter()
        model = linear_model(wing, v, alpha_deg=5.0, equilibrium=eq, balance_tol=None)
        t1 = time.perf_counter()
        model.system.eigen()
        t2 = time.perf_counter()
        eq = model.equilibrium
        stages.append(dict(model.timings, eigenvalues=t2 - t1, total=t2 - t))
    print(f"deformed analysis per speed, 5 deg (median of {len(stages)}; aero states of the Krylov ROM "
          f"{model.rom.n_states}, coupled states {model.system.A.shape[0]}):")
    for key in ("equilibrium", "structure", "uvlm", "reduction", "coupling", "eigenvalues", "total"):
        print(f"  {key:>12}: {statistics.median(s[key] for s in stages):7.3f} s")
    model = linear_model(wing, 43.0, alpha_deg=5.0, equilibrium=eq)   # the default: balanced
    t = time.perf_counter()
    model.system.eigen()
    print(f"  with linear_model's balanced truncation (tol 1e-6): + {model.timings['balancing']:.3f} s -> "
          f"{model.rom.n_states} aero states (from {model.rom.krylov_states}); eigenvalues then "
          f"{time.perf_counter() - t:.3f} s")
    speeds = np.arange(10.0, 90.5, 1.0)
    t = time.perf_counter()
    res = stability.flutter_sweep(wing, speeds, alpha_deg=0.0, deformed=False, n_modes=16)
    straight = time.perf_counter() - t
    lin = res.settings["linearisation_timings"]
    print(f"straight wing, one linearisation ({sum(lin.values()):.2f} s) + {speeds.size} speeds: "
          f"{straight:.2f} s; {res.summary()}")
    if args.sweep:
        t = time.perf_counter()
        res = stability.flutter_sweep(wing, speeds, alpha_deg=5.0, deformed=True, n_modes=16)
        sweep = time.perf_counter() - t
        print(f"deformed sweep 10-90 m/s ({speeds.size} speeds) at 5 deg: {sweep:.1f} s "
              f"({sweep / speeds.size:.2f} s per speed); {res.summary()}")


if __name__ == "__main__":
    main()
