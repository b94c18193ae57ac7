"""Issue 11's standard for the pump/motor: no measured map is public, so the reference is the
published coefficient set (../shared/data/maps/hydraulic_pm_107cc_pourmovahed1992_loss_coefficients.csv)
with the model of PROVENANCE.md section 4, evaluated by tools/measure_cycle_region.py
independently of hesbus_cli.components.hydraulic.  The bundled model file holds the figures
(``fit:``); these tests recompute them and hold the file to them, and check that the
comparison can tell a wrong model from the right one."""

import dataclasses
import math

import numpy as np
import pytest

from conftest import REFERENCE, reference_file, stored_fit
from hesbus_cli.loader.vehicle_files import load_vehicle

RPM = math.pi / 30


@pytest.fixture(scope="module")
def published(measure_tool):
    return measure_tool.published_sets(reference_file("maps", measure_tool.PUMP_CSV))


@pytest.fixture(scope="module")
def figures(measure_tool, published):
    return measure_tool.pump_motor_figures(REFERENCE)


def _close(want, got, path=()):
    """The file's figures (want) against the recomputed ones: counts and words exactly, an exact
    check's rounding noise as noise, figures to their last written digit."""
    if isinstance(got, dict):
        assert sorted(want) == sorted(got), path
        for k in got:
            _close(want[k], got[k], path + (k,))
    elif isinstance(got, (str, int)):
        assert want == got, path
    elif abs(got) < 1e-6:
        assert abs(want) < 1e-6, path
    else:
        assert want == pytest.approx(got, abs=0.002), path


def test_model_file_holds_the_figures(figures, measure_tool):
    stored = stored_fit(measure_tool.PUMP_MODEL)
    _close({k: stored[k] for k in figures}, figures)
    assert stored["grid"] and stored["ccbc_operating_points"]


def test_hesbus_computes_the_published_formulas(figures):
    """At the unit's own displacement hesbus's efficiency is the formulas' to rounding; against
    the source's linear size factor the two differ only by the hydrodynamic loss's d^(5/3): well
    under a point on the CCBC, up to ~12 points at the grid's fast, low-pressure corner."""
    check = figures["formula_check_at_unit_displacement"]
    assert check["grid"]["max_abs"] < 1e-9 and check["ccbc"]["max_abs"] < 1e-9
    assert check["grid"]["points"] >= 0.99 * figures["efficiency_error_points"]["grid"]["points"]
    err = figures["efficiency_error_points"]
    assert err["ccbc"]["points"] > 500
    assert 0 < err["ccbc"]["mean_abs"] <= 0.2 and err["ccbc"]["max_abs"] <= 1.0
    assert err["grid"]["max_abs"] <= 15.0


def test_the_check_tells_a_wrong_model(measure_tool, published):
    """The comparison fails a model whose hydrodynamic loss is 1 % off, or whose pumping
    efficiency is taken the motoring way."""
    sets, fluid = published
    pm = load_vehicle("hhv").components["pump_motor"]
    x, w, dp = 0.6, 2000 * RPM, 250e5
    for motoring in (True, False):
        eta = measure_tool.reference_efficiency(sets[measure_tool.BUNDLED_SET], fluid, 135, x, w, dp, motoring, False)
        assert pm.efficiency(x, w, dp, motoring) == pytest.approx(float(eta), abs=1e-12)
        wrong = dataclasses.replace(pm, losses=dataclasses.replace(pm.losses, ch=pm.losses.ch * 1.01))
        assert abs(wrong.efficiency(x, w, dp, motoring) - float(eta)) > 1e-5
    assert abs(pm.efficiency(x, w, dp, True) - pm.efficiency(x, w, dp, False)) > 1e-3


def test_the_other_published_set_is_the_model_uncertainty(figures):
    """uw_madison_107cc (less Coulomb friction, no hydrodynamic loss, more viscous loss and slip)
    is the more efficient at the CCBC points, by far more than hesbus's error, and it needs more than
    full displacement at some of them; with it the HHV burns a few per cent less."""
    alt, err = figures["alternative_set"], figures["efficiency_error_points"]["ccbc"]
    assert alt["set"] == "uw_madison_107cc"
    assert alt["ccbc"]["points"] == err["points"]
    assert alt["ccbc"]["mean_abs"] > 10 * err["mean_abs"] and alt["ccbc"]["mean_signed"] > 0
    assert alt["ccbc"]["max_abs"] >= alt["ccbc"]["mean_abs"]
    assert alt["hhv_ccbc_fuel_kg_with_set"] < alt["hhv_ccbc_fuel_kg"]
    assert alt["hhv_ccbc_fuel_change_pct"] == pytest.approx(
        (alt["hhv_ccbc_fuel_kg_with_set"] / alt["hhv_ccbc_fuel_kg"] - 1) * 100, abs=0.01)


def test_the_reference_evaluation_reads_the_csv(published):
    sets, fluid = published
    for name in ("manufacturer_107cc", "uw_madison_107cc"):
        c = sets[name]
        assert c["D"] == 107 and c["d"] == pytest.approx(107e-6 / (2 * math.pi), rel=1e-5)
    assert (fluid["mu"], fluid["B"], fluid["rho"]) == (0.02784, 1.7e9, 870)
    assert np.isfinite(list(sets["manufacturer_107cc"].values())).all()
