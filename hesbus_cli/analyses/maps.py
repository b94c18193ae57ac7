"""The bundled map models and how well each holds to its reference.

Each model file carries the figures measured against the public reference it
follows (``tools/fit_*.py`` and ``tools/measure_cycle_region.py`` wrote them;
``tests/test_engine_model.py``, ``tests/test_machine_losses.py``,
``tests/test_engine_cycle_region.py`` and ``tests/test_pump_motor_reference.py``
recompute them from the reference data).  This lists them under one set of keys,
units in the names, each with the region it covers in words:

- engines: ``bsfc_error_pct_mean`` / ``_max`` over the map points at 15 % load and
  above (``fit_region``), and ``bsfc_error_pct_mean_ccbc`` / ``_max_ccbc`` with
  ``cycle_fuel_error_pct_ccbc`` over the CCBC operating points of the four paper
  buses fitted with that engine, pooled (``ccbc_region``), and the same at 15 % load
  and above (``..._ccbc_load_15pct_and_above``: below it the Cat 3126E map is a fill);
- machines: ``efficiency_error_points_mean`` / ``_max`` over the map (``fit_region``);
- pump/motors: ``efficiency_error_points_mean`` / ``_max`` against the published loss
  model as its source scales it, over the HHV's and HESV's CCBC operating points
  (``fit_region``), ``_mean_grid`` / ``_max_grid`` over a stated grid (``grid_region``),
  ``formula_check_points_max`` against the same formulas at the unit's own displacement,
  and, as model uncertainty, ``alternative_set_efficiency_difference_points_mean`` /
  ``_max`` (the other published coefficient set at the same CCBC points) with
  ``alternative_set_hhv_ccbc_fuel_change_pct``.

A figure a file does not hold is None.
"""

from __future__ import annotations

from hesbus_cli import bundled
from hesbus_cli.io.yaml_source import load_yaml

KINDS = {"engine_model": "engine", "machine_model": "machine", "pump_motor_model": "pump_motor"}


def _reference(data) -> str:
    ref = data.get("reference") or {}
    if isinstance(ref, dict):
        return str(ref.get("map") or ref.get("paper") or "")
    return str(ref)


def map_model_rows() -> list[dict]:
    """One row per bundled map model: name, kind, reference and its fit errors."""
    rows = []
    for name in bundled.names("maps"):
        path = bundled.folder("maps") / f"{name}.yaml"
        data = load_yaml(path, "map model").data
        kind = KINDS.get(data.get("kind"), data.get("kind"))
        row = {"name": data.get("name", name), "kind": kind, "reference": _reference(data), "file": path.name}
        fit = data.get("fit") or {}
        if kind == "engine":
            region = "load_15pct_and_above"
            err = (fit.get("bsfc_error") or {}).get(region, {})
            row.update({"bsfc_error_pct_mean": err.get("mean_abs_pct"), "bsfc_error_pct_max": err.get("max_abs_pct"),
                        "fit_region": f"{err.get('points')} map points inside full load at 15 % load and above"})
            row.update(_engine_ccbc(fit.get("ccbc_operating_points") or {}))
        elif kind == "machine":
            err = fit.get("efficiency_error_points_pct") or {}
            row.update({"efficiency_error_points_mean": err.get("mean_abs"),
                        "efficiency_error_points_max": err.get("max_abs"),
                        "fit_region": f"{err.get('points')} map points with speed > 0 and |T| >= 5 % of the "
                                      "maximum, inside the torque envelope, both quadrants"})
        else:
            row.update(_pump_motor(fit))
        rows.append(row)
    return rows


def _engine_ccbc(ccbc: dict) -> dict:
    pooled, loaded = ccbc.get("pooled") or {}, ccbc.get("pooled_load_15pct_and_above") or {}
    buses = ", ".join(ccbc.get("buses") or [])
    return {"bsfc_error_pct_mean_ccbc": pooled.get("mean_abs_pct"), "bsfc_error_pct_max_ccbc": pooled.get("max_abs_pct"),
            "cycle_fuel_error_pct_ccbc": pooled.get("cycle_fuel_error_pct"),
            "bsfc_error_pct_mean_ccbc_load_15pct_and_above": loaded.get("mean_abs_pct"),
            "bsfc_error_pct_max_ccbc_load_15pct_and_above": loaded.get("max_abs_pct"),
            "ccbc_region": (f"{pooled.get('points')} CCBC steps with the engine on and positive brake power of the "
                            f"{buses} fitted with this engine, pooled, against the reference map scaled alike; "
                            f"mean weighted by {ccbc.get('weighting')}") if pooled else None}


def _pump_motor(fit: dict) -> dict:
    err = fit.get("efficiency_error_points") or {}
    ccbc, grid = err.get("ccbc") or {}, err.get("grid") or {}
    check = fit.get("formula_check_at_unit_displacement") or {}
    alt = fit.get("alternative_set") or {}
    alt_ccbc = alt.get("ccbc") or {}
    source = "the published manufacturer_107cc loss model (PROVENANCE.md section 4) as its source scales it"
    return {"efficiency_error_points_mean": ccbc.get("mean_abs"), "efficiency_error_points_max": ccbc.get("max_abs"),
            "fit_region": (f"{ccbc.get('points')} CCBC operating points of the pump/motor ({fit.get('ccbc_operating_points')}), "
                           f"against {source}; no public efficiency map") if ccbc else
            "published loss coefficients, not fitted here (no public efficiency map)",
            "efficiency_error_points_mean_grid": grid.get("mean_abs"), "efficiency_error_points_max_grid": grid.get("max_abs"),
            "grid_region": f"{grid.get('points')} points: {fit.get('grid')}" if grid else None,
            "formula_check_points_max": max((check.get(k) or {}).get("max_abs", 0.0) for k in ("ccbc", "grid"))
            if check else None,
            "alternative_set": alt.get("set"),
            "alternative_set_efficiency_difference_points_mean": alt_ccbc.get("mean_abs"),
            "alternative_set_efficiency_difference_points_max": alt_ccbc.get("max_abs"),
            "alternative_set_hhv_ccbc_fuel_change_pct": alt.get("hhv_ccbc_fuel_change_pct")}
