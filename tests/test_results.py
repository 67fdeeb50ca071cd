"""Results as data: every result's xarray view has its documented dims and units, and saving it
to NetCDF or Zarr and loading it back gives the same dataset bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

xr = pytest.importorskip("xarray")

import aerowarp  # noqa: E402
import stability  # noqa: E402
from stability import ControlSurface  # noqa: E402

FORMATS = (".nc", ".zarr")


@pytest.fixture(scope="module")
def wing():
    return stability.cases.pazy(n_chord=4, n_span=16).replace(
        control_surfaces=(ControlSurface("aileron", (0.3, 0.5), 0.75),))


@pytest.fixture(scope="module")
def results(wing):
    """One of each result type, small."""
    eq = stability.static_equilibrium(wing, 30.0, alpha_deg=3.0, controls={"aileron": 1.0})
    sweep = stability.static_sweep(wing, [20.0, 30.0], alpha_deg=3.0)
    gust = aerowarp.OneMinusCosineGust(length=0.5, amplitude=0.3)
    history = stability.gust_response(wing, 30.0, 1.225, 3.0, gust, 0.005, controls={"aileron": 1.0})
    model = stability.linear_model(wing, 30.0, alpha_deg=3.0, n_modes=4, deformed=False, rom_tol=None,
                                   gust_tol=None)
    response = model.frequency_response(np.linspace(0.0, 50.0, 11), inputs=["aileron", "gust_w"],
                                        outputs=["tip_z", "root_Mx"])
    flutter = stability.flutter_sweep(stability.cases.pazy(n_chord=4, n_span=16), np.arange(55.0, 76.0, 5.0),
                                      deformed=False, n_modes=4)
    return {"static": eq, "sweep": sweep, "history": history, "response": response, "flutter": flutter}


DIMS = {
    "static": {"node", "axis", "load", "chord_vertex", "span_vertex", "iteration"},
    "sweep": {"velocity", "node", "axis", "load", "chord_vertex", "span_vertex", "iteration"},
    "history": {"time", "axis", "node", "surface"},
    "response": {"frequency", "output", "input"},
    "flutter": {"velocity", "mode", "eigenvalue", "event", "share", "side"},
}


@pytest.mark.parametrize("kind", sorted(DIMS))
def test_the_xarray_views_have_their_dims_and_units(results, kind):
    ds = results[kind].to_xarray()
    assert set(ds.dims) == DIMS[kind]
    for name, var in ds.data_vars.items():
        assert "units" in var.attrs, name
    assert ds.attrs["kind"] in ("static_equilibrium", "static_sweep", "time_history", "frequency_response",
                                "flutter")


@pytest.mark.parametrize("suffix", FORMATS)
@pytest.mark.parametrize("kind", sorted(DIMS))
def test_save_and_load_round_trip_exactly(results, kind, suffix, tmp_path):
    result = results[kind]
    path = result.save(tmp_path / f"{kind}{suffix}")
    xr.testing.assert_identical(stability.load(path), result.to_xarray())


def test_the_views_hold_the_results_values(results, wing):
    eq = results["static"]
    ds = eq.to_xarray()
    np.testing.assert_array_equal(ds["tip_displacement"].values, eq.tip_displacement)
    assert ds["root_moment"].attrs["units"] == "N m" and ds.attrs["velocity"] == 30.0
    np.testing.assert_array_equal(ds["internal_loads"].sel(load="bending_e2").values[[0, -1]],
                                  [eq.internal_loads(0.0)["bending_e2"], eq.internal_loads(1.0)["bending_e2"]])
    sweep = results["sweep"].to_xarray()
    np.testing.assert_array_equal(sweep["velocity"].values, [20.0, 30.0])
    np.testing.assert_array_equal(sweep["lift"].values, [e.lift for e in results["sweep"]])
    history = results["history"].to_xarray()
    np.testing.assert_array_equal(history["deflection"].sel(surface="aileron").values,
                                  results["history"].deflections_deg["aileron"])
    response = results["response"]
    view = response.to_xarray()
    assert list(view["output_units"].values) == ["m", "N m"] and list(view["input_units"].values) == ["rad", "m/s"]
    # the response at zero frequency is the steady gain of the discrete model
    plant = stability.linear_model(wing, 30.0, alpha_deg=3.0, n_modes=4, deformed=False, rom_tol=None,
                                   gust_tol=None).statespace(inputs=["aileron", "gust_w"], outputs=["tip_z", "root_Mx"])
    A, B, C, D = (np.asarray(m) for m in (plant.A, plant.B, plant.C, plant.D))
    steady = C @ np.linalg.solve(np.eye(A.shape[0]) - A, B) + D
    np.testing.assert_allclose(view["response"].sel(frequency=0.0).values, steady, rtol=1e-12)
    flutter = results["flutter"]
    np.testing.assert_array_equal(flutter.to_xarray()["damping"].values, flutter.damping)


def test_bad_paths_are_refused_before_any_work(results, tmp_path):
    with pytest.raises(ValueError, match=r"saved as NetCDF \('\.nc'\) or Zarr \('\.zarr'\)"):
        results["static"].save(tmp_path / "result.csv")
    with pytest.raises(FileNotFoundError, match="no saved result"):
        stability.load(tmp_path / "missing.nc")
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    with pytest.raises(PermissionError, match="cannot write results"):
        results["static"].save(blocked / "result.nc")       # its folder is a file
    with pytest.raises(ValueError, match="frequencies_hz must be in"):
        stability.linear_model(stability.cases.pazy(n_chord=4, n_span=16), 30.0, n_modes=2, deformed=False,
                               rom_tol=None, gust_tol=None).frequency_response([1e6])
