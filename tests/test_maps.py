"""Maps (stability.flutter_map, static_map, gust_batch): tasks per wing and angle (or gust) into a
store that keeps each finished task, a rerun that computes only what is missing, failures
recorded, and the same results on a Dask LocalCluster as in one process, also when one of its
workers is killed mid-map."""

from __future__ import annotations

import os
import signal
import threading
import time
import warnings

import numpy as np
import pytest

xr = pytest.importorskip("xarray")

import aerowarp  # noqa: E402
import stability  # noqa: E402
import stability.static  # noqa: E402
import stability.flutter  # noqa: E402
import stability.maps  # noqa: E402
from stability.exceptions import Interrupted  # noqa: E402

SPEEDS = np.arange(50.0, 71.0, 4.0)
ANGLES = [0.0, 1.0]
OPTIONS = dict(deformed=False, n_modes=6, progress=False)


@pytest.fixture(scope="module")
def wing():
    # the undeformed Pazy on 8 x 15 panels: onset 61.09 m/s at 0 deg (tests/test_flutter_refine.py)
    return stability.cases.pazy(n_chord=8, n_span=15)


@pytest.fixture(scope="module")
def serial_map(wing, tmp_path_factory):
    store = tmp_path_factory.mktemp("maps") / "serial.zarr"
    return stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client="serial", **OPTIONS)


def test_a_map_holds_each_tasks_sweep_and_its_onsets(wing, serial_map):
    assert serial_map.computed == 2 and serial_map.complete
    ds = stability.load(serial_map.store)
    assert ds.attrs["kind"] == "flutter_map" and set(ds.dims) >= {"wing", "alpha"}
    for alpha in ANGLES:
        direct = stability.flutter_sweep(wing, SPEEDS, alpha_deg=alpha, refine=True, deformed=False, n_modes=6)
        onset = float(ds["flutter_speed"].sel(wing=wing.name, alpha=alpha))
        assert onset == direct.flutter_speed
        xr.testing.assert_identical(serial_map.result(wing.name, alpha), direct.to_xarray())
    assert 55.0 < float(ds["flutter_speed"].sel(wing=wing.name, alpha=0.0)) < 70.0
    again = stability.flutter_map(wing, ANGLES, SPEEDS, store=serial_map.store, client="serial", **OPTIONS)
    assert again.computed == 0                                  # a rerun computes nothing
    with pytest.raises(ValueError, match="holds another map .*angles"):
        stability.flutter_map(wing, [0.0, 2.0], SPEEDS, store=serial_map.store, client="serial", **OPTIONS)


def test_an_interrupted_map_resumes_to_the_same_store(wing, serial_map, tmp_path, monkeypatch):
    store = tmp_path / "resumed.zarr"
    write = stability.maps._write
    calls = []

    def write_then_stop(*args):
        write(*args)
        calls.append(args[1:3])
        if len(calls) == 1:
            raise KeyboardInterrupt                              # Ctrl-C after the first task

    monkeypatch.setattr(stability.maps, "_write", write_then_stop)
    with pytest.raises(Interrupted) as caught:
        stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client="serial", **OPTIONS)
    partial = caught.value.partial
    assert partial.computed == 1 and not partial.complete
    assert [partial.status(wing.name, a) for a in ANGLES] == ["done", "missing"]
    monkeypatch.setattr(stability.maps, "_write", write)
    resumed = stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client="serial", **OPTIONS)
    assert resumed.computed == 1 and resumed.complete           # no task computed twice
    xr.testing.assert_identical(stability.load(store), stability.load(serial_map.store))
    for alpha in ANGLES:
        xr.testing.assert_identical(resumed.result(wing.name, alpha), serial_map.result(wing.name, alpha))


def test_a_failing_task_is_recorded_and_the_others_go_on(wing, tmp_path, monkeypatch):
    sweep = stability.flutter.flutter_sweep

    def fails_at_one_degree(*args, alpha_deg=None, **kwargs):
        if alpha_deg == 1.0:
            raise RuntimeError("static solve diverged (a test's failure)")
        warnings.warn("a doubtful damping (a test's warning)", UserWarning)
        return sweep(*args, alpha_deg=alpha_deg, **kwargs)

    monkeypatch.setattr(stability.flutter, "flutter_sweep", fails_at_one_degree)
    store = tmp_path / "failing.zarr"
    with pytest.warns(UserWarning, match=r"\(skin on\), 0 deg: a doubtful damping"):     # issued again by the map
        result = stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client="serial", **OPTIONS)
    assert result.warnings == {(wing.name, 0.0): "UserWarning: a doubtful damping (a test's warning)\n"}
    assert [result.status(wing.name, a) for a in ANGLES] == ["done", "failed"]
    assert "static solve diverged" in result.errors[(wing.name, 1.0)]
    assert list(stability.load(store)["status"].sel(wing=wing.name).values) == ["done", "failed"]
    monkeypatch.setattr(stability.flutter, "flutter_sweep", sweep)
    retried = stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client="serial", **OPTIONS)
    assert retried.computed == 1 and retried.complete and not retried.errors


@pytest.mark.slow
def test_a_local_cluster_gives_the_same_map(wing, serial_map, tmp_path):
    pytest.importorskip("dask.distributed")
    store = tmp_path / "cluster.zarr"
    result = stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client=None, workers=2, **OPTIONS)
    assert result.computed == 2
    for alpha in ANGLES:
        xr.testing.assert_identical(result.result(wing.name, alpha), serial_map.result(wing.name, alpha))


def test_bad_maps_are_refused(wing, tmp_path):
    with pytest.raises(ValueError, match="speeds must increase"):
        stability.flutter_map(wing, ANGLES, [60.0, 50.0], store=tmp_path / "a.zarr", client="serial")
    with pytest.raises(ValueError, match="angles must be distinct"):
        stability.flutter_map(wing, [1.0, 1.0], SPEEDS, store=tmp_path / "a.zarr", client="serial")
    with pytest.raises(TypeError, match="wings must be a WingModel"):
        stability.flutter_map([wing], ANGLES, SPEEDS, store=tmp_path / "a.zarr", client="serial")
    with pytest.raises(ValueError, match=r"'\.nc'\) or Zarr"):
        stability.flutter_map(wing, ANGLES, SPEEDS, store=tmp_path / "a.txt", client="serial")


def test_each_wing_may_have_its_own_angles(wing, serial_map, tmp_path):
    store = tmp_path / "own_angles.zarr"
    result = stability.flutter_map({"first": wing, "second": wing}, {"first": [0.0], "second": [1.0]}, SPEEDS,
                                   store=store, client="serial", **OPTIONS)
    assert result.computed == 2 and result.complete
    assert list(result.angles) == [0.0, 1.0] and list(result.angles_of("second")) == [1.0]
    ds = stability.load(store)
    assert ds["status"].values.tolist() == [["done", "none"], ["none", "done"]]
    assert np.isnan(float(ds["flutter_speed"].sel(wing="first", alpha=1.0)))
    for name, alpha in (("first", 0.0), ("second", 1.0)):
        xr.testing.assert_identical(result.result(name, alpha), serial_map.result(wing.name, alpha))
    with pytest.raises(ValueError, match=r"one entry per wing \(extra \['third'\]"):
        stability.flutter_map({"first": wing}, {"first": [0.0], "third": [1.0]}, SPEEDS, store=tmp_path / "b.zarr",
                              client="serial", **OPTIONS)


STATIC_SPEEDS = [20.0, 30.0, 40.0]


def test_a_static_map_holds_each_angles_sweep(wing, tmp_path, monkeypatch):
    store = tmp_path / "static.zarr"
    result = stability.static_map(wing, [2.0, 4.0], STATIC_SPEEDS, store=store, client="serial", progress=False)
    assert result.computed == 2 and result.complete and isinstance(stability.open_map(store), stability.StaticMap)
    ds = stability.load(store)
    assert ds.attrs["kind"] == "static_map" and dict(ds["tip_displacement"].sizes) == {
        "wing": 1, "alpha": 2, "velocity": 3, "axis": 3}
    for alpha in (2.0, 4.0):
        direct = stability.static_sweep(wing, STATIC_SPEEDS, alpha)
        xr.testing.assert_identical(result.result(wing.name, alpha), direct.to_xarray())
        tips = ds["tip_displacement"].sel(wing=wing.name, alpha=alpha, axis="z").values
        assert np.array_equal(tips, [eq.tip_displacement[2] for eq in direct])
    # the wing bends up more at the larger angle and speed
    z = ds["tip_displacement"].sel(wing=wing.name, axis="z").values
    assert np.all(np.diff(z, axis=1) > 0) and np.all(z[1] > z[0])

    solve = stability.static.solve_equilibrium

    def diverges_at_40(model, condition, *args):
        if condition.velocity >= 40.0:
            raise stability.AeroelasticConvergenceError("coupled iteration diverges at 40 m/s (a test's failure)")
        return solve(model, condition, *args)

    monkeypatch.setattr(stability.static, "solve_equilibrium", diverges_at_40)
    stopped = stability.static_map(wing, [2.0], STATIC_SPEEDS, store=tmp_path / "stopped.zarr", client="serial",
                                   progress=False)
    kept = stopped.result(wing.name, 2.0)
    assert stopped.complete and list(kept["velocity"].values) == [20.0, 30.0]    # the speeds before it
    assert "diverges at 40 m/s" in kept.attrs["stopped"]
    assert np.isnan(float(stability.load(stopped.store)["tip_displacement"].sel(velocity=40.0, axis="z")[0, 0]))
    assert "stopped" in stopped.summary()


def test_a_gust_batch_holds_each_run_and_its_peaks(tmp_path):
    wing = stability.cases.pazy(n_chord=4, n_span=15, wake_length_chords=2.0)
    gusts = {f"L{n}": aerowarp.OneMinusCosineGust(length=n * 0.1, amplitude=0.3, x0=-0.05) for n in (2, 4)}
    store = tmp_path / "gusts.zarr"
    result = stability.gust_batch(wing, gusts, 30.0, 1.225, 5.0, 0.01, store=store, client="serial", progress=False)
    assert result.computed == 2 and result.complete and result.gusts == ["L2", "L4"]
    ds = stability.load(store)
    assert ds.attrs["kind"] == "gust_batch" and dict(ds["tip_z_max"].sizes) == {"wing": 1, "gust": 2}
    for name, gust in gusts.items():
        direct = stability.gust_response(wing, 30.0, 1.225, 5.0, gust, 0.01)
        xr.testing.assert_identical(result.result(wing.name, name), direct.to_xarray())
        rise = direct.tip_displacement[:, 2] - direct.tip_displacement[0, 2]
        assert float(ds["tip_z_max"].sel(gust=name)[0]) == rise.max() > 0
    again = stability.gust_batch(wing, gusts, 30.0, 1.225, 5.0, 0.01, store=store, client="serial", progress=False)
    assert again.computed == 0
    with pytest.raises(ValueError, match="holds another map .*velocity"):
        stability.gust_batch(wing, gusts, 31.0, 1.225, 5.0, 0.01, store=store, client="serial", progress=False)
    with pytest.raises(TypeError, match=r"gusts\['bad'\] must be an aerowarp.Gust"):
        stability.gust_batch(wing, {"bad": 3.0}, 30.0, 1.225, 5.0, 0.01, store=tmp_path / "x.zarr", client="serial")
    with pytest.raises(TypeError, match="gust_batch\\(\\) got unexpected keyword arguments \\['bogus'\\]"):
        stability.gust_batch(wing, gusts, 30.0, 1.225, 5.0, 0.01, store=tmp_path / "x.zarr", bogus=1)


@pytest.mark.slow
def test_a_map_survives_a_killed_worker(wing, serial_map, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    angles = [0.0, 1.0, 0.5, 1.5]
    store = tmp_path / "killed.zarr"
    killed = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:

        def kill_a_busy_worker():
            """SIGKILL the process of a worker running a task, once the first result is stored."""
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline and not any(store.glob("*/*.zarr")):
                time.sleep(0.05)
            while time.monotonic() < deadline:
                busy = [address for address, keys in client.processing().items() if keys]
                if busy:
                    pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
        killer.start()
        result = stability.flutter_map(wing, angles, SPEEDS, store=store, client=client, **OPTIONS)
        killer.join()
    assert killed, "no worker was killed: the map finished first"
    assert result.complete and not result.errors
    for alpha in ANGLES:      # the serial map's angles, computed again here: the same, bit for bit
        xr.testing.assert_identical(result.result(wing.name, alpha), serial_map.result(wing.name, alpha))


def _worker_settings():
    import dask

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), dask.config.get("distributed.admin.tick.interval"),
            dask.config.get("distributed.worker.memory.monitor-interval"),
            dask.config.get("distributed.admin.system-monitor.interval"))


@pytest.mark.slow
def test_a_local_clients_workers_share_the_cores(monkeypatch):
    pytest.importorskip("dask.distributed")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    # as a Dask nanny of an earlier cluster with Dask's defaults leaves it in this process
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    with stability.maps.local_client(2) as client:
        threads = client.run(lambda: (os.environ.get("AEROWARP_CPU_THREADS"), aerowarp.cpu_threads()))
        settings = client.run(_worker_settings)
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "65536"      # this process's, put back
    assert len(threads) == 2
    # workers x Warp CPU threads = cores (one thread each on a 2-core machine)
    assert all(int(env) == got == max(1, cores // 2) for env, got in threads.values())
    # glibc's adaptive mmap threshold kept (no MALLOC_TRIM_THRESHOLD_) and the event loop's
    # wake-ups slowed: the settings under which a worker's sweep runs near a plain process's
    assert list(settings.values()) == [(None, "1s", "1s", "5s")] * 2
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        with stability.maps.local_client(0):
            pass


def test_a_map_of_a_few_more_tasks_than_cores_runs_them_all_at_once():
    """One worker a core, or one a task where the tasks outnumber the cores by at most half (a
    second round of a few tasks would leave most workers idle)."""
    from stability.maps import _map_workers

    assert [_map_workers(n, 16) for n in (None, 1, 16, 17, 21, 24, 25, 100)] == [16, 16, 16, 17, 21, 24, 16, 16]
    assert [_map_workers(n, 2) for n in (1, 2, 3, 4)] == [2, 2, 3, 2]
    assert _map_workers(1, 1) == 1 and _map_workers(2, 1) == 1


@pytest.mark.slow
def test_a_local_client_for_a_map_of_three_tasks_on_two_cores(monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(stability.maps, "_cores", lambda: 2)
    with stability.maps.local_client(tasks=3) as client:
        threads = client.run(lambda: os.environ.get("AEROWARP_CPU_THREADS"))
    assert sorted(threads.values()) == ["1", "1", "1"]          # three workers, a thread each
