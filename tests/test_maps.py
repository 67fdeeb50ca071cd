"""Flutter maps (stability.flutter_map): tasks per wing and angle into a store that keeps each
finished task, a rerun that computes only what is missing, failures recorded, and the same
results on a Dask LocalCluster as in one process."""

from __future__ import annotations

import numpy as np
import pytest

xr = pytest.importorskip("xarray")

import stability  # noqa: E402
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
        return sweep(*args, alpha_deg=alpha_deg, **kwargs)

    monkeypatch.setattr(stability.flutter, "flutter_sweep", fails_at_one_degree)
    store = tmp_path / "failing.zarr"
    result = stability.flutter_map(wing, ANGLES, SPEEDS, store=store, client="serial", **OPTIONS)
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
