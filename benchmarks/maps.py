"""Benchmark of the parameter maps (``stability.flutter_map``): the cost of the store and of Dask,
and the speed-up over local workers.

Targets (the results-and-maps issue): the store's and Dask's overhead on a 20-task map at most
5 % of its compute time; the map's speed-up from 1 to N local workers at least 0.7 N on a
16-core machine (report what this machine gives); the whole main job (``aerowarp pazy``) in at
most 5 minutes on two cores and 1 minute on the 16-core GPU host (timed by ``--main-job``, which
runs it without the limit-cycle study, ``--no-lco``, which a CUDA host would add by default).

The map: 20 root angles of the deformed Pazy wing (skin on, 4 x 16 panels, 6 modes), each a
flutter sweep over 40-56 m/s in 4 m/s steps, refined to 0.05 m/s. Timed:

1. the 20 sweeps in a plain loop (``flutter_sweep`` and ``to_xarray``): the compute time;
2. ``flutter_map(client="serial")``: the same in one process, each result written to the store;
3. ``flutter_map`` on a LocalCluster of 1 worker (the cluster started and each worker warmed
   up by one short sweep before the clock, as a long-lived cluster is), and of 2, 4, ... workers
   up to the cores, each worker splitting the Warp CPU kernels over its share of the cores.
   The speed-up is timed on a map of at least three tasks a worker (``3 N`` angles over the same
   range where that is more than 20): 20 tasks on 16 workers leave four workers a second
   round, which caps the speed-up at 10 (0.63 N) however well the workers scale.

1, 2 and the one-worker map of 3 run in turn, ``--repeats`` rounds (default 3), and the
overhead is the median of the rounds' ratios: a machine whose speed drifts by 10-40 % between
runs minutes apart cannot resolve a few per cent from single runs. So each one-worker map also
gives its overhead within the run: its wall time over the seconds its tasks computed on the
worker (Dask's task stream), which no drift between runs enters (a slowing of the compute by
the client's writes beside it on the other core counts as compute there).

Run: ``python benchmarks/maps.py`` (add ``--main-job`` to time ``aerowarp pazy`` as well).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import stability
from stability.maps import local_client

ANGLES = np.round(np.linspace(0.25, 5.0, 20), 4)
SPEEDS = np.arange(40.0, 56.0 + 1e-9, 4.0)
OPTIONS = dict(deformed=True, n_modes=6)


def _wing():
    return stability.cases.pazy(skin=True, n_chord=4, n_span=16)


def _warm_up() -> None:
    """One short sweep: Warp's modules and the CasADi functions loaded in this process."""
    stability.flutter_sweep(_wing(), SPEEDS[:2], alpha_deg=1.0, n_modes=6)


def _plain_loop() -> float:
    wing = _wing()
    t = time.perf_counter()
    for a in ANGLES:
        stability.flutter_sweep(wing, SPEEDS, alpha_deg=float(a), refine=True, progress=False, **OPTIONS).to_xarray()
    return time.perf_counter() - t


def _map(folder: Path, client, angles=ANGLES) -> float:
    store = folder / f"map_{time.monotonic_ns()}.zarr"
    t = time.perf_counter()
    result = stability.flutter_map(_wing(), angles, SPEEDS, store=store, client=client, progress=False, **OPTIONS)
    elapsed = time.perf_counter() - t
    assert result.complete and result.computed == angles.size, result.errors
    shutil.rmtree(store)
    return elapsed


def _timed_map(folder: Path, client) -> tuple:
    """The map on ``client``'s cluster: (seconds, the seconds its tasks computed on the
    workers, from Dask's task stream). Their difference is what the store and Dask add to the
    map's wall time in the same run, free of the machine's drift between runs (a neighbour's
    slowing of the compute counts as compute)."""
    from distributed import get_task_stream

    with get_task_stream(client) as stream:
        elapsed = _map(folder, client)
    computed = sum(part["stop"] - part["start"] for task in stream.data for part in task["startstops"]
                   if part["action"] == "compute")
    return elapsed, computed


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--main-job", action="store_true", help="time `aerowarp pazy` too (minutes)")
    parser.add_argument("--workers", type=int, nargs="+", default=None,
                        help="local workers to time (default 1, 2, 4, ... up to the cores)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="rounds of the overhead's three runs, alternated (default 3)")
    args = parser.parse_args(argv)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    print(f"machine: {platform.node()} ({platform.processor() or platform.machine()}), {cores} cores, "
          f"python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _warm_up()
        counts = sorted(set([1, *(args.workers or {2 ** k for k in range(int(np.log2(cores)) + 1)} | {cores})]))
        # the speed-up's map: at least three tasks a worker, so that the last round is short
        scaling = ANGLES if 3 * counts[-1] <= ANGLES.size else np.round(np.linspace(0.25, 5.0, 3 * counts[-1]), 4)
        # the overhead: the plain loop, the map in one process and on one worker, in turn, so
        # that each round's three share the machine's state of the moment (a few per cent is
        # below a busy machine's drift between runs minutes apart); each round's ratios, then
        # their medians
        rounds = []
        with local_client(1) as client:
            client.run(_warm_up)        # the worker's Warp modules and CasADi functions loaded
            for r in range(args.repeats):
                plain = _plain_loop()
                serial = _map(folder, "serial")
                one, computed = _timed_map(folder, client)
                rounds.append((plain, serial, one, computed))
                # each time as it comes (a cut run keeps them)
                print(f"  round {r + 1}: plain loop {plain:.2f} s, map in one process {serial:.2f} s "
                      f"({100 * (serial / plain - 1):+.1f} %), 1 worker {one:.2f} s "
                      f"({100 * (one / plain - 1):+.1f} %; its tasks computed {computed:.2f} s, "
                      f"{100 * (one / computed - 1):+.1f} %)", flush=True)
        plain, serial, overhead, _ = (float(np.median(c)) for c in zip(*rounds))
        to_serial = float(np.median([r_[1] / r_[0] for r_ in rounds]))
        to_one = float(np.median([r_[2] / r_[0] for r_ in rounds]))
        in_run = float(np.median([r_[2] / r_[3] for r_ in rounds]))
        times = {}
        for n in counts:
            if n == 1 and scaling is ANGLES:
                times[n] = overhead
                continue
            with local_client(n) as client:
                client.run(_warm_up)
                times[n] = _map(folder, client, scaling)
            print(f"  {n} worker(s), {scaling.size} tasks: {times[n]:.2f} s", flush=True)
    print(f"\n| {ANGLES.size}-task flutter map ({SPEEDS.size} coarse speeds each), median of {len(rounds)} "
          f"round(s) | seconds | against the plain loop (median of the rounds' ratios) |")
    print("|---|---|---|")
    print(f"| plain loop (compute) | {plain:.2f} | 1.000 |")
    print(f"| map, one process (store) | {serial:.2f} | {to_serial:.3f} |")
    print(f"| map, LocalCluster of 1 worker | {overhead:.2f} | {to_one:.3f} |")
    print(f"| overhead of store and Dask, 1 worker (target at most 5 %) | | {100 * (to_one - 1):+.1f} % |")
    print(f"| the same in each run: the map's time over its tasks' compute on the worker (Dask's task "
          f"stream) | | {100 * (in_run - 1):+.1f} % |")
    print(f"\n| workers ({scaling.size}-task map) | seconds | speed-up over 1 worker | per worker "
          f"(target 0.7 on 16 cores) |")
    print("|---|---|---|---|")
    for n, t in times.items():
        print(f"| {n} | {t:.2f} | {times[1] / t:.2f} | {times[1] / t / n:.2f} |")
    if args.main_job:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            command = "import sys; from stability.cli import main; sys.exit(main(sys.argv[1:]))"
            run = subprocess.run([sys.executable, "-c", command, "pazy", "--no-progress", "--no-lco", "--out", tmp],
                                 check=True, stdout=subprocess.PIPE, text=True)
            main_job = time.perf_counter() - t
        parts = [line for line in run.stdout.splitlines() if line.startswith("time by part")]
        print(f"\n| main job (`aerowarp pazy --no-lco`, full flutter study) | {main_job:.1f} s "
              f"({main_job / 60:.1f} min) | target at most 5 min on 2 cores, 1 min on the 16-core GPU host |")
        if parts:
            print(parts[-1])


if __name__ == "__main__":
    main()
