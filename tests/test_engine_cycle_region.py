"""Issue 11's standard for the engine models where the buses use them: over the CCBC operating
points (engine on, positive brake power) of the four paper buses, each engine model's fuel
against its reference map at the same points (scaled alike).

The first test is an independent check of the bundled Euro VI model (its own interpolation, the
simulation's fuel rate): fuel-weighted mean error 0.4-0.5 %, the cycle's fuel within 0.25 %; the
largest single-point errors (15-18 %) sit at the smallest loads, where the fuel is least.  The
others recompute, with tools/measure_cycle_region.py, the figures each engine map file holds
under ``fit.ccbc_operating_points`` (the Cat 3126E fitted by the override
``components.engine.model``) and hold the file to them."""

import math

import numpy as np
import pytest

from conftest import REFERENCE, reference_file, stored_fit
from hesbus_cli.io.cycle_files import load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run

RPM = math.pi / 30


@pytest.fixture(scope="module")
def reference_fuel():
    from scipy.interpolate import RegularGridInterpolator
    d = np.genfromtxt(reference_file("maps", "engine_lotus_tumftm_diesel_euro6_2231nm_bsfc.csv"),
                      delimiter=",", names=True)
    ns, ts = np.unique(d["speed_rpm"]), np.unique(d["torque_nm"])
    grid = np.full((len(ns), len(ts)), np.nan)
    grid[np.searchsorted(ns, d["speed_rpm"]), np.searchsorted(ts, d["torque_nm"])] = d["fuel_g_per_s"]
    assert not np.isnan(grid).any()
    return RegularGridInterpolator((ns, ts), grid, bounds_error=False, fill_value=np.nan)


@pytest.mark.parametrize("bus", ["tv", "hhv", "hev", "hesv"])
def test_fuel_error_over_the_ccbc_operating_points(bus, reference_fuel):
    g = load_vehicle(bus)
    m = g.engine_component().model
    assert m.base.name == "diesel_euro6_lotus_willans"
    s = run(g, load_cycle("ccbc")).series
    on = (s["engine_speed"] * s["engine_torque"] > 0) & s["engine_on"]
    w, t, dt, model = s["engine_speed"][on], s["engine_torque"][on], s["dt"][on], s["fuel_rate"][on]
    ref = reference_fuel(np.c_[w / m.s_n / RPM, t / m.s_t]) * m.s_n * m.s_t / 1000.0   # kg/s at the bus's rating
    inside = ~np.isnan(ref)
    assert inside.mean() > 0.98                      # nearly every point lies on the reference map
    rel = np.abs(model[inside] / ref[inside] - 1)
    weight = ref[inside] * dt[inside]
    assert np.sum(rel * weight) / np.sum(weight) <= 0.02
    assert np.sum(model[inside] * dt[inside]) / np.sum(weight) == pytest.approx(1.0, abs=0.01)


@pytest.fixture(scope="module", params=["diesel_euro6_lotus_willans", "diesel_cat3126e_willans"])
def ccbc_figures(request, measure_tool):
    name = request.param
    reference_file("maps", measure_tool.ENGINE_MAPS[name])
    return name, measure_tool.engine_ccbc_region(name, REFERENCE)


def test_map_files_hold_the_ccbc_figures(ccbc_figures, measure_tool):
    name, figures = ccbc_figures
    stored = stored_fit(name)["ccbc_operating_points"]
    assert stored["buses"] == list(measure_tool.BUSES)
    assert sorted(k for k in stored if k not in ("buses", "weighting")) == sorted(figures)
    for key, got in figures.items():
        want = stored[key]
        assert sorted(want) == sorted(got), key
        assert (want["points"], want["off_map"]) == (got["points"], got["off_map"]), key
        for fig in ("mean_abs_pct", "max_abs_pct", "cycle_fuel_error_pct"):
            assert want[fig] == pytest.approx(got[fig], abs=0.011), (name, key, fig)


def test_ccbc_figures_are_the_models_standard(ccbc_figures):
    """What the figures say: the cycle's fuel within 2 %, the fuel-weighted mean within 3 %
    pooled and 1.6 % at 15 % load and above (the Cat's worst points are its map's fill)."""
    name, f = ccbc_figures
    assert f["pooled"]["points"] == sum(f[b]["points"] for b in ("tv", "hhv", "hev", "hesv"))
    assert f["pooled"]["off_map"] <= 0.01 * f["pooled"]["points"]
    for key, got in f.items():
        assert abs(got["cycle_fuel_error_pct"]) <= 2.0, (name, key)
    assert f["pooled"]["mean_abs_pct"] <= 3.0
    assert f["pooled_load_15pct_and_above"]["mean_abs_pct"] <= 1.6
    assert f["pooled_load_15pct_and_above"]["max_abs_pct"] <= 10.0
