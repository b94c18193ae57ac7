"""What a run burned and stored: the one summary and the one time series of every
powertrain, read from its result's standard views (``simulation.result.RunResult``).

Every bus gives the same keys and columns wherever the quantity exists: a
bus without storage reports its equivalent fuel equal to its engine fuel; a
bus without an engine reports its energy at the battery terminals, and a
diesel equivalent by energy content, labelled as such.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.analyses.storage import battery_life, equivalent_fuel_kg, regen_energy_j

# Diesel by energy content, for a battery-electric bus's diesel-equivalent figure:
# EN 590 diesel, 42.8 MJ/kg at 0.835 kg/L (9.93 kWh per litre).
DIESEL_KWH_PER_L = 42.8e6 * 0.835 / 3.6e6


def summary(result) -> dict:
    """The figures a bus engineer asks for first, with units in the keys."""
    s = result.series
    dt = s["dt"]
    audit = result.audit
    d_m = result.distance_m
    d_100km = d_m / 1e5
    out = {
        "vehicle": result.vehicle,
        "cycle": result.cycle,
        "powertrain": result.powertrain,
        "duration_s": float(result.time_s[-1] - result.time_s[0]),
        "distance_km": d_m / 1000.0,
        "target_distance_km": float(np.sum(0.5 * (result.target_speed[1:] + result.target_speed[:-1]) * dt)) / 1000,
    }
    fuel = result.fuel_properties
    if fuel is not None:
        _, rho = fuel
        fuel_kg = result.fuel_kg
        per_100km = (lambda kg: kg / rho * 1000.0 / d_100km) if d_100km > 0 else (lambda kg: float("nan"))
        eq_kg = equivalent_fuel_kg(result)
        p_e = s["engine_speed"] * s["engine_torque"]
        pos = (p_e > 0) & s["engine_on"]
        work_kwh = float(np.sum(p_e[pos] * dt[pos])) / 3.6e6
        fuel_pos_g = float(np.sum(s["fuel_rate"][pos] * dt[pos])) * 1000
        out.update({
            "fuel_l_per_100km": per_100km(fuel_kg),
            "fuel_kg": fuel_kg,
            "fuel_l": fuel_kg / rho * 1000.0,
            "engine_fuel_l_per_100km": per_100km(fuel_kg),
            "equivalent_fuel_l_per_100km": per_100km(eq_kg),
            "equivalent_fuel_kg": eq_kg,
            "engine_work_kwh": work_kwh,
            "mean_bsfc_g_per_kwh": fuel_pos_g / work_kwh if work_kwh > 0 else None,
            "engine_on_s": float(np.sum(dt[s["engine_on"]])),
            "engine_idle_s": float(np.sum(dt[s["engine_idle"]])),
            "fuel_cut_s": float(np.sum(dt[s["engine_on"] & (s["fuel_rate"] <= 0)])),
            # off -> on within the run (simulation.starts): cranking energy from its source + start fuel
            "engine_starts": int(np.count_nonzero(s["engine_start"])),
            "engine_start_energy_kwh": float(np.sum(s["engine_start_energy"])) / 3.6e6,
        })
    else:
        batteries = [t for t in result.storages.values() if t.kind == "battery"]
        e_kwh = float(sum(np.sum(t.terminal_power_w * dt) for t in batteries)) / 3.6e6
        per_km = e_kwh / (d_m / 1000) if d_m > 0 else None
        out.update({
            "fuel_l_per_100km": 0.0, "fuel_kg": 0.0, "fuel_l": 0.0, "engine_fuel_l_per_100km": 0.0,
            "equivalent_fuel_l_per_100km": None, "equivalent_fuel_kg": None,
            "battery_energy_kwh": e_kwh,
            "energy_kwh_per_km": per_km,
            "electricity_kwh_per_100km": 100 * per_km if per_km is not None else None,
            "diesel_equivalent_l_per_100km": 100 * per_km / DIESEL_KWH_PER_L if per_km is not None else None,
            "diesel_equivalent_basis": f"battery energy by energy content of diesel ({DIESEL_KWH_PER_L:.2f} kWh/L)",
        })
    out.update(_storage_keys(result))
    out["method"] = result.method
    if result.method == "forward":
        out["dt_s"] = result.dt_s
        out["clutch_slip_energy_kwh"] = result.clutch_slip_j / 3.6e6
    out.update({
        "max_speed_error_kmh": result.max_speed_error_kmh,
        "rms_speed_error_kmh": result.rms_speed_error_kmh,
        "corrected_steps": result.corrected_steps,
        "mode_time_s": result.mode_time_s,
        "mode_switches": result.mode_switches,
        "balance": getattr(result, "balance", None),
        "energy_audit_error": audit.residual_fraction,
        "energy_audit": audit.as_dict(),
    })
    engine = result.graph.engine_component()
    if engine is not None:
        out["engine"] = engine.scaling_note
    return out


def _storage_keys(result) -> dict:
    """Level at the start and end of each storage, battery life, regenerated energy."""
    out = {}
    stores = result.storages
    if not stores:
        return out
    regen = regen_energy_j(result)
    out["regen_energy_kwh"] = sum(regen.values()) / 3.6e6
    for trace in stores.values():
        if trace.kind == "battery":
            ah_eff, life = battery_life(result, trace.name)
            out.update({"soc_initial": float(trace.level[0]), "soc_final": float(trace.level[-1]),
                        "battery_life_cycles": life, "battery_ah_eff_per_cycle": ah_eff / 3600.0,
                        "battery_ah_eff_as_per_cycle": ah_eff})
        else:
            out.update({"pressure_initial_bar": float(trace.level[0]) / 1e5,
                        "pressure_final_bar": float(trace.level[-1]) / 1e5,
                        "accumulator_energy_change_kwh": trace.energy_change_j / 3.6e6,
                        "accumulator_steady_state": getattr(result, "accumulator_cycle", None)})
    if len(stores) > 1:
        for trace in stores.values():
            out[f"regen_{trace.kind}_kwh"] = regen[trace.name] / 3.6e6
    return out


def time_series(result) -> dict:
    """One row per interval of the cycle, units in the column names."""
    s = result.series
    t = result.time_s
    cols = {
        "time_start_s": t[:-1],
        "time_end_s": t[1:],
        "target_speed_kmh": result.target_speed[1:] * 3.6,
        "achieved_speed_kmh": result.achieved_speed[1:] * 3.6,
        "mean_speed_kmh": s["vm"] * 3.6,
        "accel_m_per_s2": s["accel"],
        "grade_pct": s["grade"] * 100,
        "mode": result.modes,
        "engine_on": s["engine_on"].astype(int),
        "engine_start": s["engine_start"].astype(int),
        "engine_speed_rpm": s["engine_speed"] * 30 / np.pi,
        "engine_torque_nm": s["engine_torque"],
        "engine_power_kw": s["engine_speed"] * s["engine_torque"] / 1000,
        "fuel_rate_g_per_s": s["fuel_rate"] * 1000,
        "wheel_torque_nm": s["t_wheel"],
        "wheel_power_kw": s["t_wheel"] * s["w_wheel"] / 1000,
        "brake_power_kw": -s["brake_torque"] * s["w_wheel"] / 1000,
        "road_load_n": s["f_road"],
    }
    for name, (speed, torque) in result.machines.items():
        cols[f"{name}_speed_rpm"] = speed * 30 / np.pi
        cols[f"{name}_torque_nm"] = torque
    for trace in result.storages.values():
        lv = trace.level
        if trace.kind == "battery":
            cols.update({"battery_current_a": trace.current_a, "battery_power_kw": trace.terminal_power_w / 1000,
                         "soc_start": lv[:-1], "soc_end": lv[1:]})
        else:
            cols.update({"pump_motor_flow_l_per_s": trace.flow_m3_per_s * 1000,
                         "pressure_start_bar": lv[:-1] / 1e5, "pressure_end_bar": lv[1:] / 1e5})
    cols.update(result.extra_columns())
    return cols


# how a column is summed up over the steps of one row of a resampled time series
_FIRST = ("time_start_s", "soc_start", "pressure_start_bar")
_LAST = ("time_end_s", "target_speed_kmh", "achieved_speed_kmh", "soc_end", "pressure_end_bar")


def resampled(cols: dict, every_s: float) -> dict:
    """A forward run's time series at one row per ``every_s`` (its steps grouped in
    order): times and levels at each group's start and end, speeds at its end, the
    mode, gear and clutch of its last step, every other column its time-weighted mean."""
    t0, t1 = cols["time_start_s"], cols["time_end_s"]
    dt = t1 - t0
    edges = np.floor((t0 - t0[0]) / every_s + 1e-9).astype(int)
    starts = np.flatnonzero(np.r_[True, edges[1:] != edges[:-1]])
    ends = np.r_[starts[1:], len(t0)] - 1
    weight = np.add.reduceat(dt, starts)
    out = {}
    for key, col in cols.items():
        col = np.asarray(col)
        if key in _FIRST:
            out[key] = col[starts]
        elif key in _LAST or col.dtype.kind not in "fiub" or key in ("gear", "engine_on"):
            out[key] = col[ends]
        elif key == "engine_start":
            out[key] = np.maximum.reduceat(col, starts)
        else:
            out[key] = np.add.reduceat(col * dt, starts) / weight
    return out
