"""Concurrent solves give the results of sequential ones, bit for bit on the CPU.

aerowarp splits its CPU kernels over a shared thread pool, holds BLAS to one thread inside its
solvers, and Warp and CasADi keep module-level state (loaded kernels, compiled functions,
per-thread buffers); none of it may leak from one solve into another running beside it. Two
different wings are solved at once, by two threads of one process and by two spawned processes
(Warp does not survive a fork), and compared with the same solves run one after the other:
the static aeroelastic equilibria of the Pazy wing (30 m/s, 5 deg) and of the Goland wing
(100 m/s, 2 deg) on coarse lattices (5 and 6 coupling iterations), on the beam's dofs and the
circulation; and two steady VLM solves of different lattices, large enough that each splits
its kernels over the pool. BLAS's thread limit inside the solvers is process-wide and one
thread's leaving it lifts it for the other (a strict xfail below, with its reproducer).
"""

from __future__ import annotations

import multiprocessing
import threading
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import aerowarp
import stability

#: The wings of the coupled cases: name -> (wing factory arguments, speed m/s, root pitch deg).
CASES = {
    "pazy": (dict(skin=True, n_chord=4, n_span=15), 30.0, 5.0),
    "goland": (dict(n_chord=4, n_span=16), 100.0, 2.0),
}


def solve_case(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Static equilibrium of one case, its wing built here: (beam dofs q, circulation gamma).

    Module level, so that a spawned process can run it."""
    kwargs, velocity, alpha = CASES[name]
    wing = getattr(stability.cases, name)(**kwargs)
    eq = stability.static_equilibrium(wing, velocity, alpha_deg=alpha)
    return eq.beam_state.q, eq.aero.gamma


def _lattice(n_chord: int, n_span: int, sweep_deg: float, symmetry: bool) -> aerowarp.Lattice:
    return aerowarp.Lattice.tapered(2.0, 0.6, 0.3, n_chord, n_span, sweep_deg=sweep_deg,
                                    symmetry=symmetry)


#: Two different steady lattices: 192 and 280 panels, with and without a symmetry plane (each
#: above the 16 lane groups at which launch_split starts to split).
LATTICES = {
    "swept, symmetric": dict(n_chord=6, n_span=32, sweep_deg=25.0, symmetry=True),
    "straight, one surface": dict(n_chord=7, n_span=40, sweep_deg=0.0, symmetry=False),
}


def solve_lattice(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Steady VLM solve of one lattice: (circulation, total force)."""
    s = aerowarp.solve_steady(_lattice(**LATTICES[name]), 25.0, 4.0, 1.225)
    return s.gamma, s.force


def assert_identical(results: dict, reference: dict, how: str):
    for name, arrays in reference.items():
        for label, got, want in zip(("first", "second"), results[name], arrays):
            np.testing.assert_array_equal(got, want, err_msg=f"{name}, {label} array, {how}")


@pytest.fixture(scope="module")
def sequential() -> dict:
    """The coupled cases solved one after the other in this process (the reference)."""
    return {name: solve_case(name) for name in CASES}


def _together(work: dict, rounds: int) -> list[dict]:
    """Run the callables of ``work`` (name -> callable) on one thread each, started together
    at a barrier, each ``rounds`` times in a row; the results of every round."""
    barrier = threading.Barrier(len(work))

    def run(fn):
        barrier.wait()
        return [fn() for _ in range(rounds)]

    with ThreadPoolExecutor(max_workers=len(work)) as pool:
        futures = {name: pool.submit(run, fn) for name, fn in work.items()}
        results = {name: f.result() for name, f in futures.items()}
    return [{name: results[name][k] for name in work} for k in range(rounds)]


def test_two_threads_solve_two_wings_as_one_after_the_other(sequential):
    # a few solves in a row, so that the two overlap at different stages of their iterations
    # (the Goland solve takes longer than the Pazy one)
    work = {name: (lambda name=name: solve_case(name)) for name in CASES}
    for k, results in enumerate(_together(work, rounds=3)):
        assert_identical(results, sequential, f"threads, solve {k}")


@pytest.mark.slow
def test_two_processes_solve_two_wings_as_one_after_the_other(sequential):
    """Spawned processes build their wings and load their Warp kernels and CasADi functions
    at the same time."""
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {name: pool.submit(solve_case, name) for name in CASES}
        results = {name: f.result(timeout=300) for name, f in futures.items()}
    assert_identical(results, sequential, "processes")


def test_two_threads_solve_two_lattices_as_one_after_the_other():
    """Each solve splits its kernels over aerowarp's one thread pool, which the two then share.

    BLAS is held to one thread around the whole test, reference included (an LU on more BLAS
    threads rounds differently; ``aerowarp.blas_threads`` holds the limit until the last thread
    leaves: test_blas_limit_holds_while_another_thread_leaves_its_own)."""
    with threadpool_limits(limits=1, user_api="blas"):
        reference = {name: solve_lattice(name) for name in LATTICES}
        work = {name: (lambda name=name: solve_lattice(name)) for name in LATTICES}
        for k, results in enumerate(_together(work, rounds=8)):
            assert_identical(results, reference, f"threads, solve {k}")


def _blas_threads_now() -> int:
    return max(pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas")


def test_blas_limit_holds_while_another_thread_leaves_its_own():
    """Inside ``blas_threads`` BLAS stays on one thread, whatever other threads do meanwhile.

    The race made deterministic: thread A enters, the main thread enters, A leaves."""
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS, which threadpool_info then lists)

    if _blas_threads_now() < 2:
        pytest.skip("BLAS runs on one thread here anyway")
    inside, leave = threading.Event(), threading.Event()

    def hold():
        with aerowarp.blas_threads("cpu"):
            inside.set()
            leave.wait()

    other = threading.Thread(target=hold, daemon=True)
    other.start()
    inside.wait()
    try:
        with aerowarp.blas_threads("cpu"):
            assert _blas_threads_now() == 1
            leave.set()
            other.join()
            assert _blas_threads_now() == 1, "the other thread's exit lifted this thread's limit"
    finally:
        leave.set()     # a failed assertion lets the other thread out (else the run hangs at exit)
