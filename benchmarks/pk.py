"""Benchmark of the frequency-domain flutter path of the Pazy wing at SHARPy's AePW3 settings:
skin on, M = 16, N = 30, 16 modes, the straight wing at 0 deg.

Targets (issue 20): a 16-mode GAF table at 20 reduced frequencies in at most 5 s on two cores,
and a p-k sweep of 81 speeds in at most 1 s after it.

1. The GAF table: :func:`stability.generalized_aero_forces` of 16 modes at the 20 automatic
   reduced frequencies for 40-90 m/s (the beam's linearisation, the linear UVLM and its
   projection, the shifted solves), with a 10-chord and a 20-chord wake; median of 3 after a
   warm-up (Warp's module loads).
2. The p-k, g-method and k-method sweeps of 81 speeds (40-90 m/s) on the 10-chord table;
   median of 5.
3. Baseline in the same run: the state-space sweep of the same wing and speeds
   (:func:`stability.flutter_sweep`, ``deformed=False``: one linearisation, reduction with error
   control, rescaled to the 81 speeds), and the onsets of every method beside it.

Run: ``python benchmarks/pk.py``. BLAS is held to one thread (``AEROWARP_BLAS_THREADS``,
default 1) as in ``benchmarks/flutter.py``.
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

import stability
from control_surfaces import _median

SPEEDS = np.linspace(40.0, 90.0, 81)


def timed(fn, repeats: int):
    """The median wall time of ``repeats`` calls of ``fn`` (after one warm-up call) and the last
    result."""
    fn()
    return _median(fn, repeats)


def main():
    os.environ.setdefault("AEROWARP_BLAS_THREADS", "1")
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    rows = []
    tables = {}
    for wake in (10.0, 20.0):
        wing = stability.cases.pazy(skin=True, n_span=30, wake_length_chords=wake)
        model = stability.AeroelasticModel(wing, 0.0)
        seconds, gaf = timed(lambda: stability.generalized_aero_forces(model, 16, speed_range=(40.0, 90.0)), 3)
        tables[wake] = (model, gaf)
        rows.append((f"GAF table, 16 modes x {gaf.k.size} k, {wake:g}-chord wake", seconds, 5.0))
    model, gaf = tables[10.0]
    results = {}
    for method in ("pk", "g", "k"):
        seconds, res = timed(lambda: stability.frequency_domain_flutter(None, SPEEDS, 1.225, method=method,
                                                                        gafs=gaf), 5)
        results[method] = res
        rows.append((f"{method}-method sweep, 81 speeds", seconds, 1.0 if method == "pk" else None))
    t = time.perf_counter()
    ss = stability.flutter_sweep(model, SPEEDS, density=1.225, deformed=False, n_modes=16)
    rows.append(("state-space sweep, 81 speeds (baseline)", time.perf_counter() - t, None))
    print("Pazy straight wing, skin on, M = 16, N = 30, 16 modes, 0 deg")
    print(f"{'stage':58s} {'seconds':>8s} {'target':>7s}")
    for name, seconds, target in rows:
        mark = "" if target is None else f"{target:7.1f} {'met' if seconds <= target else 'NOT met'}"
        print(f"{name:58s} {seconds:8.3f} {mark}")
    print("\nfirst onset (m/s, Hz):")
    for name, res in [("state space", ss), *[(f"{m}-method", r) for m, r in results.items()]]:
        v, f = res.flutter_speed, res.flutter_frequency_hz
        print(f"  {name:12s} " + ("none" if v is None else f"{v:8.3f} {f:7.3f}"))


if __name__ == "__main__":
    main()
