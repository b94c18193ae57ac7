"""Measured causes of the reproduction's remaining gaps (issue 11).

Each function runs the bundled buses with one assumption changed (an override
of the file, an initial storage level without the cyclic search, or the
assumption profile) and returns the figures beside the default run's and the
paper's, so that ``report.md`` states how far each factor moves a figure.
Nothing here changes a bundled file: the sensitivity runs are what-ifs.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.analyses.sensitivity import file_value

# Eq. (8)'s constant: L · Ah_eff = 20000 · 3600 · Q / 2.3 [cycles · A·s per Ah of capacity]
EQ8_CYCLES_AS_PER_AH = 20000.0 * 3600.0 / 2.3

# the machine each hybrid launches with and the keys that size it, scaled together (the same base
# speed; the HEV's battery current limit with its machine: 10 C of 16.7 Ah at 600 V is about 100 kW,
# less than its 111 kW M/G draws)
LAUNCH_MACHINES = {
    "hev": ("motor_generator", ("components.motor_generator.scaling.max_torque_nm",
                                "components.motor_generator.scaling.max_power_kw", "components.battery.max_c_rate")),
    "hhv": ("pump_motor", ("components.pump_motor.max_torque_nm", "components.pump_motor.max_power_kw",
                           "components.pump_motor.displacement_cm3_per_rev")),
}


def launch_against_grade(bus: str, paper_accel_s: float, paper_grade_pct: float, profile) -> dict:
    """Table 3's 0-40 km/h time against its own grade for a hybrid that launches with its
    machine: the launch and the grade with the profile (every bus alike), then the machine
    scaled (torque, power and, for a pump/motor, displacement, for an M/G its battery's
    current limit, together) until the launch takes the paper's time, and the grade that
    machine would climb."""
    from hesbus_cli.analyses.performance import performance
    from hesbus_cli.loader.vehicle_files import load_vehicle

    machine, keys = LAUNCH_MACHINES[bus]   # torque first, power second
    base = {k: float(file_value(bus, k)) for k in keys}

    def perf(k):
        return performance(load_vehicle(bus, {key: v * k for key, v in base.items()}, profile=profile))

    rated = perf(1.0)
    out = {"machine": machine, "paper_accel_0_40_s": paper_accel_s, "paper_max_grade_15kmh_pct": paper_grade_pct,
           "accel_0_40_s": rated.accel_0_40_s, "max_grade_15kmh_pct": rated.max_grade_15kmh_pct,
           "rated_max_torque_nm": base[keys[0]], "rated_max_power_kw": base[keys[1]],
           "scale_for_paper_accel": None, "max_torque_nm_for_paper_accel": None,
           "max_power_kw_for_paper_accel": None, "max_grade_15kmh_pct_for_paper_accel": None,
           "accel_0_40_s_at_scale": None}
    if rated.accel_0_40_s <= paper_accel_s:
        return out
    lo, hi = 1.0, 4.0
    top = perf(hi)
    if top.accel_0_40_s > paper_accel_s:
        return out
    for _ in range(11):               # bisection on the scale: the launch time falls as it grows
        mid = 0.5 * (lo + hi)
        p = perf(mid)
        if p.accel_0_40_s > paper_accel_s:
            lo = mid
        else:
            hi, top = mid, p
    out.update({"scale_for_paper_accel": hi, "max_torque_nm_for_paper_accel": hi * base[keys[0]],
                "max_power_kw_for_paper_accel": hi * base[keys[1]],
                "max_grade_15kmh_pct_for_paper_accel": top.max_grade_15kmh_pct,
                "accel_0_40_s_at_scale": top.accel_0_40_s})
    return out


def _fuel_figures(s: dict, tv_fuel: float, basis: str) -> dict:
    fuel = s[basis]
    return {"engine_fuel_l_per_100km": s["engine_fuel_l_per_100km"],
            "equivalent_fuel_l_per_100km": s["equivalent_fuel_l_per_100km"],
            "fuel_economy_improvement_pct": 100.0 * (1.0 - fuel / tv_fuel),
            "battery_life_cycles": s.get("battery_life_cycles"),
            "battery_ah_eff_as_per_cycle": s.get("battery_ah_eff_as_per_cycle"),
            "soc_change": (s["soc_final"] - s["soc_initial"]) if "soc_final" in s else None,
            "pressure_initial_bar": s.get("pressure_initial_bar"), "pressure_final_bar": s.get("pressure_final_bar"),
            "accumulator_energy_change_kwh": (float(s["accumulator_energy_change_kwh"])
                                              if "accumulator_energy_change_kwh" in s else None),
            # the threshold the charge balance searched and its value (None for a single pass)
            "balance_threshold": (s.get("balance") or {}).get("threshold"),
            "balance_value": (s.get("balance") or {}).get("value")}


def _run(bus, cyc, overrides=None, profile=None, **kw):
    from hesbus_cli.analyses.fuel import summary
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run

    return summary(run(load_vehicle(bus, overrides or {}, profile=profile), cyc, **kw))


def _initial(bus, storage):
    from hesbus_cli.loader.vehicle_files import load_vehicle

    return load_vehicle(bus).initial_levels[storage]


def fuel_sensitivity(bus: str, cyc, base_result, tv_fuel: float, basis: str, cases: dict) -> dict:
    """The bus's Table 5 figures in its default run and with each case (name -> (overrides,
    run keywords, profile)) changed alone; improvements against the default TV's ``tv_fuel``
    on ``basis`` (engine fuel for the HHV, equivalent fuel for the battery hybrids).  The
    engine starts' cranking energy is given as the fuel it stands for at the strategy's
    conversion efficiency (as Table 5 converts the battery's change)."""
    from hesbus_cli.analyses.fuel import summary

    s = summary(base_result)
    lhv, rho = base_result.fuel_properties
    eta = base_result.strategy.equivalent_fuel_conversion_efficiency
    start_kg = s["engine_start_energy_kwh"] * 3.6e6 / (eta * lhv)
    out = {"default": _fuel_figures(s, tv_fuel, basis), "basis": basis, "tv_fuel_l_per_100km": tv_fuel,
           "engine_starts": s["engine_starts"], "engine_start_energy_kwh": s["engine_start_energy_kwh"],
           "engine_start_fuel_l_per_100km": start_kg / rho * 1000.0 / (s["distance_km"] / 100.0),
           "conversion_efficiency": eta, "cases": {}}
    for name, (overrides, kw, profile) in cases.items():
        out["cases"][name] = _fuel_figures(_run(bus, cyc, overrides, profile, **kw), tv_fuel, basis)
    return out


def battery_throughput(result, paper_life: float | None) -> dict:
    """Eqs. (5)-(8) for the run's battery: the effective and the plain Ah throughput per
    cycle, the mean |C-rate|, the depth of discharge, and the throughput the paper's
    life implies (Eq. 8's constant over its life)."""
    from hesbus_cli.analyses.storage import battery_life

    trace = next(t for t in result.storages.values() if t.kind == "battery")
    b = trace.component
    dt = result.series["dt"]
    i = np.abs(trace.current_a)
    plain_as = float(np.sum(i * dt))
    ah_eff, life = battery_life(result, trace.name)
    duration = float(np.sum(dt))
    constant = EQ8_CYCLES_AS_PER_AH * b.capacity_ah
    mean_c = plain_as / (b.capacity_ah * duration)   # mean |I| over Q [A per Ah]
    paper_ah_eff = constant / paper_life if paper_life else None
    return {"capacity_ah": b.capacity_ah, "eq8_constant_cycles_as": constant,
            "battery_life_cycles": life, "paper_battery_life_cycles": paper_life,
            "ah_eff_as_per_cycle": ah_eff, "ah_throughput_as_per_cycle": plain_as,
            "paper_ah_eff_as_per_cycle": paper_ah_eff,
            "mean_abs_c_rate": mean_c,
            # the paper's effective throughput at hesbus's severity weighting (Eq. 6), as a mean |C-rate|
            "paper_mean_abs_c_rate": (mean_c * paper_ah_eff / ah_eff) if paper_ah_eff and ah_eff > 0 else None,
            "depth_of_discharge": float(np.max(trace.level) - np.min(trace.level)),
            "regen_energy_kwh": float(np.sum(trace.regen_power_w * dt)) / 3.6e6}


def paper_soc_change(paper_engine_l, paper_equivalent_l, distance_km, result) -> float:
    """The battery's SOC change the paper's Table 5 implies from its equivalent minus engine fuel,
    at the strategy's declared conversion efficiency (> 0: the battery ended higher)."""
    lhv, rho = result.fuel_properties
    trace = next(t for t in result.storages.values() if t.kind == "battery")
    fuel_kg = (paper_equivalent_l - paper_engine_l) / 100.0 * distance_km * rho / 1000.0
    eta = result.strategy.equivalent_fuel_conversion_efficiency
    return -fuel_kg * lhv * eta / trace.component.energy_j
