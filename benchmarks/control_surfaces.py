"""Benchmark of control surfaces in the linear and time-domain analyses of the Pazy wing.

Targets (the control-surface issue): a linear system with two control surfaces and six chosen
outputs costs at most 1.2 times the gust-only linear system; a closed-loop nonlinear gust run at
least 1/1.1 of the open-loop steps a second.

1. ``linear_system`` of the deformed Pazy at 5 deg, 40 m/s (skin on, M = 16, N = 30, 10-chord
   wake, 16 modes, the default error control), gust only against an aileron and a flap with
   the outputs tip_z, root_Fz, root_Mx, root_My, hinge_aileron, hinge_flap (three rounds, the
   two in turn; the ratio is the median of the rounds').
2. ``gust_response`` at 30 m/s, 3 deg (M = 8, N = 20, 0.05 s, 1-cos gust): open loop against a
   root-bending feedback to the aileron (``controller=``), coupled steps a second (eight
   rounds in turn, after a warm-up run: a run is 120 steps, about 2 s).

Run: ``python benchmarks/control_surfaces.py`` (not named control.py: it would shadow python-control).
"""

from __future__ import annotations

import platform
import statistics
import time

import control
import numpy as np

import aerowarp
import stability
from stability import ControlSurface

SURFACES = (ControlSurface("aileron", (0.35, 0.5), 0.75), ControlSurface("flap", (0.1, 0.25), 0.75))
OUTPUTS = ["tip_z", "root_Fz", "root_Mx", "root_My", "hinge_aileron", "hinge_flap"]


def alternated(builds: dict, repeats: int) -> dict:
    """Each build timed ``repeats`` times, the builds in turn (a machine's drift shared by all):
    {label: (seconds of each round, the last result)}."""
    times, out = {label: [] for label in builds}, {}
    for _ in range(repeats):
        for label, fn in builds.items():
            t = time.perf_counter()
            out[label] = fn()
            times[label].append(time.perf_counter() - t)
    return {label: (times[label], out[label]) for label in builds}


def median_ratio(a: list, b: list) -> float:
    """The median of the rounds' ratios ``a / b``."""
    return statistics.median(x / y for x, y in zip(a, b))


def main() -> None:
    print(f"machine: {platform.node()} ({platform.processor() or platform.machine()}), python {platform.python_version()}")
    wing = stability.cases.pazy(n_chord=16, n_span=30)
    with_surfaces = wing.replace(control_surfaces=SURFACES)
    stability.linear_system(wing, 40.0, alpha_deg=5.0)          # warm-up: kernels and element functions
    built = alternated({"gust only": lambda: stability.linear_system(wing, 40.0, alpha_deg=5.0),
                        "aileron + flap, 6 outputs": lambda: stability.linear_system(
                            with_surfaces, 40.0, alpha_deg=5.0, outputs=OUTPUTS)}, 3)
    print("| linear system, deformed Pazy, 5 deg, 40 m/s (3 rounds, alternated) | seconds (median) | states |")
    print("|---|---|---|")
    for label, (seconds, system) in built.items():
        print(f"| {label} | {statistics.median(seconds):.2f} | {system.nstates} |")
    (g, _), (c, _) = built.values()
    print(f"| ratio (median of the rounds'; target at most 1.2) | {median_ratio(c, g):.2f} | |")

    small = stability.cases.pazy(n_chord=8, n_span=20).replace(control_surfaces=SURFACES[:1])
    lm = stability.linear_model(small, 30.0, alpha_deg=3.0, n_modes=8)
    gust = aerowarp.OneMinusCosineGust(length=1.0, amplitude=0.3, x0=float(lm.gust_reference[0]))
    controller = control.ss([[0.0]], [[1.0]], [[-0.02]], [[0.0]], lm.system.dt, inputs=["root_Mx"],
                            outputs=["aileron"])

    def rate(extra):
        hist = stability.gust_response(small, 30.0, 1.225, 3.0, gust, 0.05, **extra)
        return (hist.time.size - 1) / hist.timings["total"]

    rates = {label: [] for label in ("open loop", "closed loop")}
    rate({"controller": controller})                            # warm-up of the closed loop's path
    for _ in range(8):
        rates["open loop"].append(rate({}))
        rates["closed loop"].append(rate({"controller": controller}))
    print()
    print("| gust response, Pazy M = 8, N = 20, 30 m/s (8 rounds, alternated) | steps/s (median) |")
    print("|---|---|")
    for label, values in rates.items():
        print(f"| {label} | {statistics.median(values):.1f} |")
    print(f"| open / closed (median of the rounds'; target at most 1.1) | "
          f"{median_ratio(rates['open loop'], rates['closed loop']):.2f} |")


if __name__ == "__main__":
    main()
