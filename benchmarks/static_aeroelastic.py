"""Benchmark of the static aeroelastic solution of the Pazy wing.

One equilibrium at 50 m/s, 5 deg, M = 16, N = 60 (the lattice of the tests) and N = 30 (SHARPy's
AePW3 lattice, 16 x 30 per side), and the 10-70 m/s sweep at N = 60 started from each previous
speed: wall time, coupling iterations, time per iteration in the aerodynamics and the structure.
Medians (and the best) of repeated runs after a warm-up (Warp compiles its kernels and CasADi
its element functions on first use): this machine's speed drifts within minutes, and the best
shows its quiet minutes. ``static_equilibrium(wing, ...)`` builds the wing's AeroelasticModel at
every call; the rows "model built once" time the solve alone, as a script that reuses a model
(or a sweep) sees it. The CPU kernels run on ``aerowarp.cpu_threads()`` threads.
Run: ``python benchmarks/static_aeroelastic.py``.
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import stability
from stability.cli.pazy import STATIC_SPEEDS


def one_solution(wing, repeat: int, device: str, label: str, model_once: bool = False) -> None:
    """``static_equilibrium(wing, ...)`` (its model built at every call), or with
    ``model_once`` the solve on an AeroelasticModel built before the clock starts."""
    stability.static_equilibrium(wing, velocity=50.0, alpha_deg=5.0, device=device)  # warm-up
    model = stability.AeroelasticModel(wing, 5.0, device)
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        if model_once:
            eq = stability.solve_equilibrium(model, model.condition(50.0))
        else:
            eq = stability.static_equilibrium(wing, velocity=50.0, alpha_deg=5.0, device=device)
        runs.append((time.perf_counter() - t, eq))
    wall = statistics.median(r[0] for r in runs)
    best = min(r[0] for r in runs)
    eq = runs[0][1]
    n = eq.iterations  # aerodynamic solves timed: one per coupling iteration
    print(f"{label:>28} {wall:8.3f} {best:7.3f} {eq.iterations:10d} {1e3 * eq.timings['aero'] / n:11.1f} "
          f"{1e3 * eq.timings['structure'] / n:12.1f} {eq.tip_displacement[2]:8.4f}")


def main(repeat: int = 5, device: str = "cpu") -> None:
    from aerowarp import cpu_threads

    print(f"static aeroelastic benchmark: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}, device {device}, "
          f"{cpu_threads()} CPU kernel threads, load average {os.getloadavg()[0]:.2f}")
    print(f"{'case':>28} {'wall s':>8} {'best s':>7} {'iterations':>10} {'aero ms/it':>11} "
          f"{'struct ms/it':>12} {'tip z m':>8}")
    wing = stability.cases.pazy(skin=True)
    one_solution(wing, repeat, device, "50 m/s, 5 deg, 16x60")
    one_solution(wing, repeat, device, "16x60, model built once", model_once=True)
    one_solution(wing.replace(n_span=30), repeat, device, "50 m/s, 5 deg, 16x30")
    one_solution(wing.replace(n_span=30), repeat, device, "16x30, model built once", model_once=True)
    t = time.perf_counter()
    eqs = stability.static_sweep(wing, STATIC_SPEEDS, 5.0, device=device)
    sweep = time.perf_counter() - t
    its = sum(e.iterations for e in eqs)
    aero = sum(e.timings["aero"] for e in eqs)
    struct = sum(e.timings["structure"] for e in eqs)
    print(f"{'sweep 10-70 m/s (8 speeds)':>28} {sweep:8.3f} {'':>7} {its:10d} {1e3 * aero / its:11.1f} "
          f"{1e3 * struct / its:12.1f} {eqs[-1].tip_displacement[2]:8.4f}")
    print("per speed:", ", ".join(f"{e.velocity:g}: {e.iterations} its" for e in eqs))


if __name__ == "__main__":
    main()
