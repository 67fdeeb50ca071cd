"""Benchmark of the coupled nonlinear gust run of the Pazy wing (stability.timedomain).

30 m/s, 5 deg, M = 16, N = 30, a wake of 20 chords (320 rows), a 1-cos gust 10 chords long of 1 %
of the free stream, strong coupling (tol 1e-6, Aitken), dt one chordwise panel per step. For the
prescribed wake (convected with the free stream) and the free wake (wake-on-wake induction every
step): coupled steps per second, coupling passes per step, and the share of the time spent in the
aerodynamics (``aerowarp.step``), the structure (the generalised-alpha step) and the coupling
(mapping, Jacobians, loads, rewinding the UVLM state). The equilibrium and a few warm-up steps
(Warp and CasADi compile on first use) are not timed; the gust's front is 4 chords past the
leading edge at t = 0, so the steps timed are inside the gust. Each wake runs exact and with the
far wake agglomerated (``CouplingSettings.far_wake``, ``--far-wake 0.25``; 0 leaves those rows
out). ``--split`` adds where the time of
a step goes: each named stage timed with the device synchronised at its end (so a kernel's time
lands in the stage that launched it; the synchronisation itself costs a little throughput).
Run: ``python benchmarks/gust.py [--device cuda:0] [--n-span 30] [--steps 60] [--free-steps 20]
[--far-wake 0.25] [--split]``.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import functools
import os
import platform
import time

import scipy.linalg
import warp as wp

import aerowarp
import stability
from stability.timedomain import AeroelasticStepper, CouplingSettings

SPEED, ALPHA_DEG, CHORD = 30.0, 5.0, 0.1


def _stages():
    """(owner, attribute, label) of the stages ``--split`` times."""
    import structures
    from aerowarp import _device, _forces, unsteady
    from stability import mapping

    U = unsteady.UnsteadyState
    return [(U, "convect", "aero: wake convection (free wake: wake-on-wake induction)"),
            (_device, "normalwash_into", "aero: AIC kernel"),
            (scipy.linalg, "lu_factor", "aero: host LU factor"),
            (aerowarp.SteadyCache, "solve", "aero: solve on kept LU factors (refinement, GMRES)"),
            (scipy.linalg, "lu_solve", "aero: host LU solve"),
            (U, "_add_induced", "aero: induction at the collocation points and segment midpoints"),
            (_forces, "bound_forces", "aero: force kernels + download"),
            (U, "_fill_segments", "aero: segment fill"),
            (U, "_upload_rings", "aero: ring upload"),
            (U, "snapshot", "coupling: rewind point (device copy)"),
            (U, "restore", "coupling: rewind"),
            (structures.GeneralizedAlpha, "step", "structure: generalised-alpha step"),
            (mapping.StripMap, "jacobian", "coupling: strip Jacobian"),
            (mapping.StripMap, "vertices", "coupling: strip vertices")]


@contextlib.contextmanager
def _timed_stages(totals: dict, counts: dict):
    """Wrap the stages with timers that synchronise the device at their end (outermost only)."""
    stages = _stages()
    depth = [0]
    saved = []
    for owner, name, label in stages:
        f = getattr(owner, name)
        saved.append((owner, name, f))

        def timed(*args, _f=f, _label=label, **kwargs):
            if depth[0]:
                return _f(*args, **kwargs)
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                return _f(*args, **kwargs)
            finally:
                wp.synchronize()
                totals[_label] += time.perf_counter() - t0
                counts[_label] += 1
                depth[0] -= 1

        setattr(owner, name, functools.wraps(f)(timed))
    try:
        yield
    finally:
        for owner, name, f in saved:
            setattr(owner, name, f)


def run_case(wing, eq, device: str, free_wake: bool, n_steps: int, warmup: int = 3,
             split: bool = False, far_wake: float | None = None) -> dict:
    # the front 4 chords past the leading edge at t = 0: the timed steps are inside the gust
    gust = aerowarp.OneMinusCosineGust(length=10 * CHORD, amplitude=0.01 * SPEED,
                                       x0=(4.0 - 0.441) * CHORD)
    settings = CouplingSettings(free_wake=free_wake, wake_length_chords=20.0, far_wake=far_wake)
    stepper = AeroelasticStepper(wing, SPEED, 1.225, ALPHA_DEG, gust, settings, device=device,
                                 equilibrium=eq)
    for _ in range(warmup):
        stepper.step()
    stepper.timings = {k: 0.0 for k in stepper.timings}
    passes = 0
    totals, counts = collections.defaultdict(float), collections.Counter()
    # the BLAS thread limit held over the timed loop, as gust_response holds it over a run
    with _timed_stages(totals, counts) if split else contextlib.nullcontext(), \
            aerowarp.blas_threads(device):
        wp.synchronize()
        t0 = time.perf_counter()
        for _ in range(n_steps):
            passes += stepper.step().subiterations
        wp.synchronize()
        wall = time.perf_counter() - t0
    shares = {k: v / wall for k, v in stepper.timings.items()}
    stages = {k: (1e3 * v / n_steps, counts[k] / n_steps) for k, v in totals.items()}
    if split:
        stages["rest: Python, host numpy, small transfers"] = (
            1e3 * (wall - sum(totals.values())) / n_steps, 0.0)
    return dict(steps_per_s=n_steps / wall, passes=passes / n_steps, ms_per_pass=1e3 * wall / passes,
                n_wake=stepper.flow.n_wake, stages=stages, **shares)


def main(device: str = "cpu", steps: int = 60, free_steps: int = 20, n_span: int = 30,
         split: bool = False, far_wake: float = 0.25) -> None:
    name = wp.get_device(device).name if device.startswith("cuda") else "cpu"
    print(f"coupled gust benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} "
          f"cores, {time.strftime('%Y-%m-%d')}, device {device} ({name}), M = 16, N = {n_span}")
    wing = stability.cases.pazy(n_chord=16, n_span=n_span, wake_length_chords=20.0)
    eq = stability.static_equilibrium(wing, SPEED, 1.225, ALPHA_DEG, device=device)
    print(f"{'wake':>10} {'far wake':>8} {'steps':>6} {'steps/s':>8} {'passes':>7} {'ms/pass':>8} "
          f"{'aero':>6} {'struct':>7} {'coupl':>6}")
    fars = (None,) if not far_wake else (None, far_wake)
    for free, n in ((False, steps), (True, free_steps)):
        for far in fars if n > 0 else ():
            r = run_case(wing, eq, device, free, n, split=split, far_wake=far)
            print(f"{'free' if free else 'prescribed':>10} {far or 'exact':>8} {n:6d} "
                  f"{r['steps_per_s']:8.2f} {r['passes']:7.2f} {r['ms_per_pass']:8.1f} {r['aero']:6.0%} "
                  f"{r['structure']:7.0%} {r['coupling']:6.0%}", flush=True)
            for label, (ms, calls) in sorted(r["stages"].items(), key=lambda kv: -kv[1][0]):
                print(f"{'':>10} {ms:8.2f} ms/step {calls:5.1f} calls/step  {label}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--free-steps", type=int, default=20)
    parser.add_argument("--n-span", type=int, default=30, help="spanwise panels")
    parser.add_argument("--split", action="store_true", help="time split of a step by stage")
    parser.add_argument("--far-wake", type=float, default=0.25,
                        help="far-wake ratio of the agglomerated rows (0: exact rows only)")
    a = parser.parse_args()
    main(a.device, a.steps, a.free_steps, a.n_span, a.split, a.far_wake)
