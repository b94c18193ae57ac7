"""Fuel results of a simulation run: the summary and the time series."""

from __future__ import annotations

import numpy as np

from hesbus_cli.analyses.energy_audit import energy_audit
from hesbus_cli.components.driveline import Gearbox
from hesbus_cli.simulation.quasi_static import CLUTCH_ENGAGED, CLUTCH_OPEN, SimulationResult

CLUTCH_NAMES = {CLUTCH_OPEN: "open", 1: "slipping", CLUTCH_ENGAGED: "engaged"}


def summary(result: SimulationResult) -> dict:
    """The figures a bus engineer asks for first, with units in the keys."""
    s = result.steps
    audit = energy_audit(result)
    eng = result.path.source
    dt = s.dt
    p_e = s.engine_speed * s.engine_torque
    pos = p_e > 0
    work_kwh = float(np.sum(p_e[pos] * dt[pos])) / 3.6e6
    fuel_pos_g = float(np.sum(s.fuel_rate[pos] * dt[pos])) * 1000
    return {
        "vehicle": result.vehicle,
        "cycle": result.cycle,
        "duration_s": float(result.time_s[-1] - result.time_s[0]),
        "distance_km": result.distance_m / 1000.0,
        "target_distance_km": float(np.sum(0.5 * (result.target_speed[1:] + result.target_speed[:-1]) * dt)) / 1000,
        "fuel_l_per_100km": result.fuel_l_per_100km,
        "fuel_kg": result.fuel_kg,
        "fuel_l": result.fuel_l,
        "engine_work_kwh": work_kwh,
        "mean_bsfc_g_per_kwh": fuel_pos_g / work_kwh if work_kwh > 0 else None,
        "engine_idle_s": float(np.sum(dt[s.clutch_state == CLUTCH_OPEN])),
        "fuel_cut_s": float(np.sum(dt[s.fuel_rate <= 0])),
        "max_speed_error_kmh": result.max_speed_error_kmh,
        "rms_speed_error_kmh": result.rms_speed_error_kmh,
        "corrected_steps": result.corrected_steps,
        "energy_audit_error": audit.residual_fraction,
        "energy_audit": audit.as_dict(),
        "engine": eng.scaling_note,
    }


def time_series(result: SimulationResult) -> dict:
    """One row per interval of the cycle, units in the column names."""
    s = result.steps
    t = result.time_s
    gear_col = None
    for e, st in zip(result.path.elements, s.states):
        if isinstance(e, Gearbox):
            gear_col = st + 1
    n = len(s.dt)
    return {
        "time_start_s": t[:-1],
        "time_end_s": t[1:],
        "target_speed_kmh": result.target_speed[1:] * 3.6,
        "achieved_speed_kmh": result.achieved_speed[1:] * 3.6,
        "mean_speed_kmh": s.vm * 3.6,
        "accel_m_per_s2": s.accel,
        "grade_pct": s.grade * 100,
        "gear": gear_col if gear_col is not None else np.zeros(n, int),
        "clutch": [CLUTCH_NAMES[int(c)] for c in s.clutch_state],
        "engine_speed_rpm": s.engine_speed * 30 / np.pi,
        "engine_torque_nm": s.engine_torque,
        "engine_power_kw": s.engine_speed * s.engine_torque / 1000,
        "fuel_rate_g_per_s": s.fuel_rate * 1000,
        "wheel_torque_nm": s.t_wheel,
        "wheel_power_kw": s.t_wheel * s.w_wheel / 1000,
        "brake_power_kw": -s.brake_torque * s.w_wheel / 1000,
        "road_load_n": s.f_road,
    }
