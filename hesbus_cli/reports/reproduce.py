"""The paper reproduced with hesbus's models: Table 3, Table 5, Eq. (15) and Figs. 12-15.

``reproduce()`` runs the four bundled buses and returns every table (each of
the paper's values beside hesbus's and the difference) and the data of every
figure; ``write_reproduction()`` writes them as CSV, PNG and a Markdown
report.  The paper's own values come from the bundled results files
``paper_table3`` and ``paper_table5``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

BUSES = ("tv", "hhv", "hev", "hesv")
# the bundled buses' engine model and the alternative the reproduction shows beside it
ENGINE_MODELS = ("diesel_euro6_lotus_willans", "diesel_cat3126e_willans")
ENGINE_MODEL_WHY = ("a city bus of the paper's time (2018-2019, China V/VI) has Euro V/VI engine technology; the "
                    "Cat 3126E model (1999-2003, about 246 g/kWh over the CCBC) stays bundled as the alternative")
PAPER_EQ15 = {"hhv": (2.22, 0.0, 9.0), "hev": (0.0, 1.11, 8.7), "hesv": (1.11, 0.55, 7.79)}


def _diff_pct(hesbus, paper):
    if hesbus is None or paper is None or paper == 0:
        return None
    return 100.0 * (hesbus - paper) / paper


@dataclass
class Reproduction:
    cycle: str
    table3: list = field(default_factory=list)      # rows: vehicle, quantity, paper, hesbus, hesbus_forward, difference_pct
    table5: list = field(default_factory=list)
    eq15: list = field(default_factory=list)
    cost_paper_inputs: dict = field(default_factory=dict)
    cost_hesbus: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)      # vehicle -> time series columns
    engines: dict = field(default_factory=dict)     # vehicle -> Engine
    bsfc_shares: dict = field(default_factory=dict)
    cost_map_paper: object = None                   # analyses.cost.CostMap
    cost_map_hesbus: object = None
    paper_cycle: str = ""                           # the cycle of the paper's Table 5
    costs: object = None
    compare_doc: dict = field(default_factory=dict)
    engine_sensitivity: list = field(default_factory=list)   # rows: engine_model, vehicle, quantity, paper, hesbus
    table3_profile: list = field(default_factory=list)       # Table 3 with an assumption profile
    claims: list = field(default_factory=list)               # the paper's claims on Figs. 12-14, checked
    explanations: dict = field(default_factory=dict)         # measured causes of the largest gaps
    profile_name: str | None = None


def reproduce(cycle_name: str = "ccbc", costs_name: str = "paper_2019", profile=None) -> Reproduction:
    """``profile``: an assumption profile (``io.profile_files``) for a second Table 3 beside
    the physical one, every bus alike."""
    import numpy as np

    from hesbus_cli.analyses import cost as cost_model
    from hesbus_cli.analyses.compare import compare
    from hesbus_cli.analyses.engine_operation import bsfc_band_shares
    from hesbus_cli.analyses.fuel import time_series
    from hesbus_cli.analyses.performance import forward_performance, performance
    from hesbus_cli.components.engine import Engine
    from hesbus_cli.simulation.powertrains import powertrain_of
    from hesbus_cli.io.cost_files import load_costs
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.io.result_files import ResultsSpec, load_performance_results, load_results
    from hesbus_cli.loader.vehicle_files import load_vehicle

    graphs = [(b, load_vehicle(b)) for b in BUSES]
    cyc = load_cycle(cycle_name)
    costs = load_costs(costs_name)
    paper3 = {v.vehicle: v for v in load_performance_results("paper_table3").vehicles}
    paper5_spec = load_results("paper_table5")
    paper5 = {v.vehicle: v for v in paper5_spec.vehicles}
    rep = Reproduction(cycle=cyc.name, costs=costs, paper_cycle=paper5_spec.cycle)

    for name, g in graphs:
        p = performance(g)
        # the forward method's Table 3 beside (for the buses it runs)
        pf = forward_performance(g) if powertrain_of(g).forward_plant() is not None else None
        ref = paper3.get(name)
        for key, label in (("accel_0_40_s", "0-40 km/h [s]"), ("max_grade_15kmh_pct", "max grade at 15 km/h [%]"),
                           ("top_speed_kmh", "top speed [km/h]")):
            paper = getattr(ref, key) if ref else None
            val = getattr(p, key)
            rep.table3.append({"vehicle": name, "quantity": label, "paper": paper, "hesbus": val,
                               "hesbus_forward": getattr(pf, key) if pf is not None else None,
                               "difference_pct": _diff_pct(val, paper)})

    if profile is not None:
        rep.profile_name = profile.name
        for name in BUSES:
            p = performance(load_vehicle(name, profile=profile))
            ref = paper3.get(name)
            for key, label in (("accel_0_40_s", "0-40 km/h [s]"), ("max_grade_15kmh_pct", "max grade at 15 km/h [%]"),
                               ("top_speed_kmh", "top speed [km/h]")):
                paper = getattr(ref, key) if ref else None
                physical = next(r["hesbus"] for r in rep.table3 if r["vehicle"] == name and r["quantity"] == label)
                val = getattr(p, key)
                rep.table3_profile.append({"vehicle": name, "quantity": label, "paper": paper, "hesbus": physical,
                                           "hesbus_with_profile": val, "difference_pct": _diff_pct(val, paper)})

    doc, results = compare(graphs, cyc, reference="tv")
    rep.compare_doc = doc
    for row in doc["vehicles"]:
        ref = paper5.get(row["vehicle"])
        for key, label in (("engine_fuel_l_per_100km", "engine fuel [L/100 km]"),
                           ("equivalent_fuel_l_per_100km", "equivalent fuel [L/100 km]"),
                           ("battery_life_cycles", "battery life [cycles]"),
                           ("fuel_economy_improvement_pct", "fuel economy improvement [%]")):
            paper = getattr(ref, key) if ref else None
            if paper is None and row[key] is None:
                continue
            rep.table5.append({"vehicle": row["vehicle"], "quantity": label, "paper": paper,
                               "hesbus": row[key], "difference_pct": _diff_pct(row[key], paper)})

    parts = [cost_model.bus_parts(g) for _, g in graphs]
    # the paper's Eq. (15) is for the three hybrids
    hybrid_parts = [p for p in parts if p.vehicle != "tv"]
    lines_paper = cost_model.cost_lines(hybrid_parts, paper5_spec, costs)
    lines_hesbus = cost_model.cost_lines(hybrid_parts, ResultsSpec.model_validate(doc, strict=False), costs)
    rep.cost_map_paper = cost_model.cost_map(lines_paper, costs)
    rep.cost_map_hesbus = cost_model.cost_map(lines_hesbus, costs)
    for lp, lh in zip(lines_paper, lines_hesbus):
        a, b, c = PAPER_EQ15[lp.vehicle]
        rep.eq15.append({"vehicle": lp.vehicle, "paper_a_x": a, "paper_b_y": b, "paper_c": c,
                         "from_paper_table5_a_x": lp.a_x, "from_paper_table5_b_y": lp.b_y,
                         "from_paper_table5_c": lp.c,
                         "hesbus_a_x": lh.a_x, "hesbus_b_y": lh.b_y, "hesbus_c": lh.c,
                         "hesbus_engine_kusd": lh.engine_kusd, "hesbus_battery_kusd": lh.battery_kusd,
                         "hesbus_fuel_kusd": lh.fuel_kusd})
    rep.cost_paper_inputs = cost_model.cost_report(lines_paper, costs, cmap=rep.cost_map_paper)
    rep.cost_hesbus = cost_model.cost_report(lines_hesbus, costs, cmap=rep.cost_map_hesbus)

    # engine-model sensitivity: Tables 3 and 5's figures with each engine model, every bus alike
    for model in ENGINE_MODELS:
        alt = [(b, load_vehicle(b, {"components.engine.model": model})) for b in BUSES]
        alt_doc, _ = compare(alt, cyc, reference="tv")
        rows5 = {r["vehicle"]: r for r in alt_doc["vehicles"]}
        for name, g in alt:
            p = performance(g)
            ref3, ref5, row = paper3.get(name), paper5.get(name), rows5[name]
            for key, label, value, paper in (
                    ("accel_0_40_s", "0-40 km/h [s]", p.accel_0_40_s, getattr(ref3, "accel_0_40_s", None)),
                    ("max_grade_15kmh_pct", "max grade at 15 km/h [%]", p.max_grade_15kmh_pct,
                     getattr(ref3, "max_grade_15kmh_pct", None)),
                    ("engine_fuel_l_per_100km", "engine fuel [L/100 km]", row["engine_fuel_l_per_100km"],
                     getattr(ref5, "engine_fuel_l_per_100km", None)),
                    ("equivalent_fuel_l_per_100km", "equivalent fuel [L/100 km]", row["equivalent_fuel_l_per_100km"],
                     getattr(ref5, "equivalent_fuel_l_per_100km", None)),
                    ("fuel_economy_improvement_pct", "fuel economy improvement [%]",
                     row["fuel_economy_improvement_pct"], getattr(ref5, "fuel_economy_improvement_pct", None))):
                if value is None and paper is None:
                    continue
                rep.engine_sensitivity.append({"engine_model": model, "default": model == ENGINE_MODELS[0],
                                               "vehicle": name, "quantity": label, "paper": paper,
                                               "hesbus": value, "difference_pct": _diff_pct(value, paper)})

    for name, g in graphs:
        ts = time_series(results[g.name])
        rep.series[name] = ts
        eng = next(c for c in g.components.values() if isinstance(c, Engine))
        rep.engines[name] = eng
        dt = np.asarray(ts["time_end_s"]) - np.asarray(ts["time_start_s"])
        rep.bsfc_shares[name] = bsfc_band_shares(eng, np.asarray(ts["engine_speed_rpm"]),
                                                 np.asarray(ts["engine_torque_nm"]),
                                                 np.asarray(ts["fuel_rate_g_per_s"]), dt)
    rep.claims = paper_claims(rep, {g.name: results[g.name] for _, g in graphs})
    # Table 3's HESV row against the halved machines of Section 3.4: the same bus with the
    # HEV's full-size M/G (111 kW, 642 N*m), the HHV's full-size P/M and a 10 kWh battery
    full = performance(load_vehicle("hesv", FULL_SIZE_HESV))
    rep.explanations["hesv_full_size_machines"] = {"max_grade_15kmh_pct": full.max_grade_15kmh_pct,
                                                   "accel_0_40_s": full.accel_0_40_s,
                                                   "overrides": FULL_SIZE_HESV}
    cat_ideal = performance(load_vehicle("tv", {"components.engine.model": ENGINE_MODELS[1]}, profile=profile)) \
        if profile is not None else None
    if cat_ideal is not None:
        rep.explanations["tv_cat_engine_with_profile_accel_0_40_s"] = cat_ideal.accel_0_40_s
    rep.explanations.update(measured_causes(rep, cyc, {g.name: results[g.name] for _, g in graphs},
                                            paper3, paper5, profile))
    return rep


def measured_causes(rep: Reproduction, cyc, results: dict, paper3: dict, paper5: dict, profile) -> dict:
    """Sensitivity runs for the gaps the engine model and the machines' sizes do not explain
    (``reports.causes``): the hybrids' launch against their grade, the HESV's and the HHV's
    fuel, the batteries' throughput."""
    from hesbus_cli.analyses.sensitivity import file_value
    from hesbus_cli.reports import causes

    out = {}
    if profile is not None:
        for bus in ("hev", "hhv"):
            if bus in paper3:
                out[f"{bus}_launch_against_grade"] = causes.launch_against_grade(
                    bus, paper3[bus].accel_0_40_s, paper3[bus].max_grade_15kmh_pct, profile)
    tv_fuel = next(r["engine_fuel_l_per_100km"] for r in rep.compare_doc["vehicles"] if r["vehicle"] == "tv")
    cat = {"components.engine.model": ENGINE_MODELS[1]}
    hesv_acc = {"initial_levels": {"accumulator": causes._initial("hesv", "accumulator")}}
    out["hesv_fuel"] = causes.fuel_sensitivity("hesv", cyc, results["hesv"], tv_fuel, "equivalent_fuel_l_per_100km", {
        "cat_engine": (cat, {}, None),
        "accumulator_from_file_initial_pressure": (None, hesv_acc, None),
        "full_size_machines": (FULL_SIZE_HESV, {}, None),
        "battery_10_kwh": ({"components.battery.capacity_kwh": 10}, {}, None),
        "single_pass": (None, {"balance": False}, None)})
    hhv_full = float(file_value("hhv", "strategy.regeneration_off_above.pressure_bar")) * 1e5
    hhv_cases = {"cat_engine": (cat, {}, None),
                 "accumulator_from_file_initial_pressure":
                     (None, {"initial_levels": {"accumulator": causes._initial("hhv", "accumulator")}}, None),
                 "accumulator_full_at_p_h": (None, {"initial_levels": {"accumulator": hhv_full}}, None)}
    if profile is not None:
        hhv_cases["profile"] = (None, {}, profile)
    out["hhv_fuel"] = causes.fuel_sensitivity("hhv", cyc, results["hhv"], tv_fuel, "engine_fuel_l_per_100km", hhv_cases)
    if profile is not None:
        out["hhv_fuel"]["tv_engine_fuel_with_profile_l_per_100km"] = causes._run("tv", cyc, profile=profile)[
            "engine_fuel_l_per_100km"]
    r_half = float(file_value("hev", "components.battery.internal_resistance_ohm")) / 2
    out["hev_battery"] = causes.fuel_sensitivity("hev", cyc, results["hev"], tv_fuel, "equivalent_fuel_l_per_100km", {
        "internal_resistance_half": ({"components.battery.internal_resistance_ohm": r_half}, {}, None),
        "regeneration_to_standstill": ({"strategy.regeneration_min_speed_kmh": 0}, {}, None),
        "both": ({"components.battery.internal_resistance_ohm": r_half,
                  "strategy.regeneration_min_speed_kmh": 0}, {}, None)})
    for bus in ("hev", "hesv"):
        ref = paper5.get(bus)
        out[f"{bus}_battery_throughput"] = causes.battery_throughput(
            results[bus], getattr(ref, "battery_life_cycles", None))
    for key, bus in (("hesv_fuel", "hesv"), ("hhv_fuel", "hhv"), ("hev_battery", "hev")):
        ref = paper5.get(bus)
        out[key]["paper"] = {k: getattr(ref, k, None) for k in (
            "engine_fuel_l_per_100km", "equivalent_fuel_l_per_100km", "fuel_economy_improvement_pct",
            "battery_life_cycles")}
    out["hhv_fuel"]["paper_tv_engine_fuel_l_per_100km"] = getattr(paper5.get("tv"), "engine_fuel_l_per_100km", None)
    ref = paper5.get("hesv")
    if ref is not None and ref.engine_fuel_l_per_100km is not None and ref.equivalent_fuel_l_per_100km is not None:
        out["hesv_fuel"]["paper_soc_change"] = causes.paper_soc_change(
            ref.engine_fuel_l_per_100km, ref.equivalent_fuel_l_per_100km, results["hesv"].distance_m / 1000,
            results["hesv"])
    return out


# the HESV with the machines and battery Section 3.4 halves, at the HEV's and the HHV's sizes
FULL_SIZE_HESV = {"components.motor_generator.scaling.max_power_kw": 111,
                  "components.motor_generator.scaling.max_torque_nm": 642,
                  "components.battery.capacity_kwh": 10,
                  "components.pump_motor.displacement_cm3_per_rev": 135,
                  "components.pump_motor.max_torque_nm": 642,
                  "components.pump_motor.max_power_kw": 222}


def paper_claims(rep: Reproduction, results: dict) -> list:
    """Each qualitative claim the paper makes about Figs. 12-14, with hesbus's numbers and
    whether it holds on this cycle."""
    import numpy as np

    from hesbus_cli.analyses.fuel import summary

    sums = {name: summary(r) for name, r in results.items()}
    series = rep.series
    hybrids = [b for b in ("hhv", "hev", "hesv") if b in series]

    def dod(name):
        ts = series[name]
        soc = np.concatenate(([ts["soc_start"][0]], ts["soc_end"]))
        return float(soc.max() - soc.min())

    def mean_load(name):
        """Time-weighted mean of engine torque over full-load torque where it gives power."""
        ts, eng = series[name], rep.engines[name]
        w = np.asarray(ts["engine_speed_rpm"]) * np.pi / 30
        t = np.asarray(ts["engine_torque_nm"])
        dt = np.asarray(ts["time_end_s"]) - np.asarray(ts["time_start_s"])
        on = (w > 0) & (t > 0)
        return float(np.sum((t[on] / eng.max_torque(w[on])) * dt[on]) / np.sum(dt[on]))

    def mean_bsfc(name):
        ts = series[name]
        p = np.asarray(ts["engine_power_kw"])
        dt = np.asarray(ts["time_end_s"]) - np.asarray(ts["time_start_s"])
        pos = p > 0
        return float(np.sum(np.asarray(ts["fuel_rate_g_per_s"])[pos] * dt[pos]) / (np.sum(p[pos] * dt[pos]) / 3600))

    out = []

    def claim(text, figure, values, holds, unit="", note=None):
        out.append({"claim": text, "figure": figure, "values": values, "unit": unit, "holds": bool(holds),
                    "note": note})

    batt = [b for b in ("hev", "hesv") if b in series and "soc_end" in series[b]]
    d = {b: dod(b) for b in batt}
    claim("the depth of discharge stays below 10 % for the HEV and the HESV", "Fig. 12",
          {b: 100 * v for b, v in d.items()}, all(v < 0.10 for v in d.values()), "% SOC")
    ends = {b: sums[b]["soc_final"] - sums[b]["soc_initial"] for b in batt}
    claim("the terminal SOC about equals the initial SOC", "Fig. 12", {b: 100 * v for b, v in ends.items()},
          all(abs(v) <= 0.01 for v in ends.values()), "% SOC (final minus initial)")
    loads = {b: 100 * mean_load(b) for b in ["tv"] + hybrids}
    claim("the hybrids' engines work at moderate or high load compared with the TV's", "Fig. 13", loads,
          all(loads[b] > loads["tv"] for b in hybrids), "% of full-load torque, time-weighted while driving")
    off = {b: 100 * rep.bsfc_shares[b]["engine off"] for b in hybrids}
    claim("the HESV has the longest engine-off time of the hybrids", "Fig. 14", off,
          max(off, key=off.get) == "hesv", "% of cycle time")
    bsfc = {b: mean_bsfc(b) for b in ("hhv", "hev")}
    claim("the HHV works at a higher BSFC than the HEV", "Figs. 13-14", bsfc, bsfc["hhv"] > bsfc["hev"],
          "g/kWh over the positive engine work")
    band = {b: 100 * rep.bsfc_shares[b]["300-350"] for b in ["tv"] + hybrids}
    claim("the HESV spends the least time at 300-350 g/kWh", "Fig. 14", band,
          min(band.values()) == band["hesv"], "% of cycle time")
    # Fig. 14's "no load" class against simulate's idle and fuel-cut time
    agree = {}
    for b in ["tv"] + hybrids:
        s = sums[b]
        agree[b] = {"no_load_s": rep.bsfc_shares[b]["no load"] * s["duration_s"],
                    "engine_idle_s_plus_fuel_cut_s": s["engine_idle_s"] + s["fuel_cut_s"]}
    fuelled = {}
    for b in ["tv"] + hybrids:
        ts = series[b]
        dt = np.asarray(ts["time_end_s"]) - np.asarray(ts["time_start_s"])
        braking = ((np.asarray(ts["engine_power_kw"]) <= 0) & (np.asarray(ts["engine_speed_rpm"]) > 0)
                   & (np.asarray(ts["fuel_rate_g_per_s"]) > 0) & (np.asarray(ts["engine_torque_nm"]) != 0))
        fuelled[b] = float(np.sum(dt[braking]))
    note = ("the difference is the time the engine brakes with its clutch engaged at less than its "
            "closed-throttle torque, so it still takes fuel and is neither idling nor cut off: "
            + ", ".join(f"{b} {v:.0f} s" for b, v in fuelled.items()))
    claim("Fig. 14's no-load time equals simulate's engine idle plus fuel-cut time", "Fig. 14", agree,
          all(abs(v["no_load_s"] - v["engine_idle_s_plus_fuel_cut_s"]) <= 1.0 for v in agree.values()), "s",
          note)
    return out


TABLES = ("table3.csv", "table3_profile.csv", "table5.csv", "engine_sensitivity.csv", "eq15.csv", "cost_map.csv", "report.md")

FIGURES = {
    "fig12_soc.png": "Fig. 12: battery SOC over the cycle (HEV, HESV)",
    "fig13_engine_points.png": "Fig. 13: engine operating points on the BSFC map (one colour bar for all)",
    "fig14_bsfc_distribution.png": "Fig. 14: share of cycle time by BSFC band",
    "fig15_cost_regions.png": "Fig. 15: cheapest bus over x and y, from hesbus's results",
    "fig15_cost_regions_paper_table5.png": "Fig. 15 from the paper's own Table 5",
    "speed_trace.png": "the cycle's target speed, and each bus's deviation from it",
}


OUTPUT_FILES = TABLES + tuple(FIGURES)


def write_reproduction(rep: Reproduction, out: Path) -> list[Path]:
    """Every table as CSV, every figure as PNG and report.md, in folder ``out``."""
    from hesbus_cli.io.output_files import csv_text, rows_to_columns, write_atomic
    from hesbus_cli.figures import plots

    out = Path(out)
    written = []

    def put(name, text):
        write_atomic(out / name, text)
        written.append(out / name)

    put("table3.csv", csv_text(rows_to_columns(rep.table3)))
    if rep.table3_profile:
        put("table3_profile.csv", csv_text(rows_to_columns(rep.table3_profile)))
    put("table5.csv", csv_text(rows_to_columns(rep.table5)))
    put("engine_sensitivity.csv", csv_text(rows_to_columns(rep.engine_sensitivity)))
    put("eq15.csv", csv_text(rows_to_columns(rep.eq15)))
    put("cost_map.csv", csv_text(rep.cost_map_hesbus.columns(rep.costs.system_power_unit_kw)))
    plots.soc_history(out / "fig12_soc.png", {k: v for k, v in rep.series.items() if "soc_end" in v},
                      cycle=rep.cycle)
    plots.engine_operating_points(out / "fig13_engine_points.png", rep.engines, rep.series, cycle=rep.cycle)
    plots.bsfc_distribution(out / "fig14_bsfc_distribution.png", rep.bsfc_shares, cycle=rep.cycle)
    for name, m, source, cyc in (
            ("fig15_cost_regions.png", rep.cost_map_hesbus, "hesbus's results", rep.cycle),
            ("fig15_cost_regions_paper_table5.png", rep.cost_map_paper, "the paper's Table 5", rep.paper_cycle)):
        plots.cost_regions(out / name, m.xs, m.ys, m.cheapest, m.names, m.boundary_lines(),
                           source=source, cycle=cyc)
    plots.speed_trace(out / "speed_trace.png", rep.series, rep.cycle)
    written += [out / f for f in FIGURES]
    put("report.md", report_markdown(rep))
    return written


def _claim_value(v):
    if isinstance(v, dict):
        return "(" + ", ".join(f"{k.replace('_', ' ')} {x:.0f}" for k, x in v.items()) + ")"
    return f"{v:.1f}"


def _cell(v, fmt=".2f"):
    return "–" if v is None else format(v, fmt)


def report_markdown(rep: Reproduction) -> str:
    from hesbus_cli.analyses.cost import equation_text

    lines = [f"# The paper reproduced by hesbus ({rep.cycle})", "",
             "Every value of the paper beside hesbus's, from the bundled vehicle, map and cycle files.",
             "Differences are (hesbus − paper) / paper.", "",
             "## Table 3: dynamic performance", "",
             "hesbus by its default backward method; beside it the forward method's (`--method forward`: "
             "the launch through clutch slip, the shifts' torque interruption and the lags integrated at "
             "10 ms; the HESV's modes changed with Eq. (11)'s dynamics). The difference is the backward value's.",
             "",
             "| bus | quantity | paper | hesbus | hesbus forward | difference |", "|---|---|---:|---:|---:|---:|"]
    for r in rep.table3:
        lines.append(f"| {r['vehicle']} | {r['quantity']} | {_cell(r['paper'])} | {_cell(r['hesbus'])} | "
                     f"{_cell(r.get('hesbus_forward'))} | {_cell(r['difference_pct'], '+.1f')} % |")
    if rep.table3_profile:
        lines += ["", f"### Table 3 with the `{rep.profile_name}` assumption profile", "",
                  "The same buses with the profile's simplifications applied to every bus alike "
                  "(`profiles/{0}.yaml`: Eq. (13)'s δ = 1, no gear-shift time, no torque lag); the "
                  "physical values are hesbus's defaults.".format(rep.profile_name), "",
                  "| bus | quantity | paper | hesbus | hesbus with the profile | difference |",
                  "|---|---|---:|---:|---:|---:|"]
        for r in rep.table3_profile:
            lines.append(f"| {r['vehicle']} | {r['quantity']} | {_cell(r['paper'])} | {_cell(r['hesbus'])} | "
                         f"{_cell(r['hesbus_with_profile'])} | {_cell(r['difference_pct'], '+.1f')} % |")
    lines += ["", "## Table 5: fuel and battery life", "",
              "| bus | quantity | paper | hesbus | difference |", "|---|---|---:|---:|---:|"]
    for r in rep.table5:
        fmt = ",.0f" if "cycles" in r["quantity"] else ".2f"
        lines.append(f"| {r['vehicle']} | {r['quantity']} | {_cell(r['paper'], fmt)} | "
                     f"{_cell(r['hesbus'], fmt)} | {_cell(r['difference_pct'], '+.1f')} % |")
    lines += ["", "## Engine-model sensitivity: Tables 3 and 5 with each engine model", "",
              f"The default is `{ENGINE_MODELS[0]}`: {ENGINE_MODEL_WHY}.  Every bus gets the same model.", "",
              "| bus | quantity | paper | " + " | ".join(f"`{m}`" for m in ENGINE_MODELS) + " |",
              "|---|---|---:|" + "---:|" * len(ENGINE_MODELS)]
    cells: dict = {}
    for r in rep.engine_sensitivity:
        cells.setdefault((r["vehicle"], r["quantity"]), {"paper": r["paper"]})[r["engine_model"]] = r["hesbus"]
    for (bus, qty), c in cells.items():
        lines.append(f"| {bus} | {qty} | {_cell(c['paper'])} | "
                     + " | ".join(_cell(c.get(m)) for m in ENGINE_MODELS) + " |")
    lines += ["", "With the Cat 3126E's poor part-load efficiency the hybrids save what the paper says they "
              "save (about 30 %); the Euro VI model is efficient at part load too, so the TV burns near the "
              "paper's 31.8 L/100 km and the hybrids save less: the absolute and the relative figures "
              "cannot both be met by either public engine map.", ""]
    lines += ["## Claims: what the paper says of Figs. 12-14, checked", ""]
    for c in rep.claims:
        vals = ", ".join(f"{k} {_claim_value(v)}" for k, v in c["values"].items())
        lines.append(f"- **{'holds' if c['holds'] else 'does not hold'}**: {c['claim']} ({c['figure']}): "
                     f"{vals} [{c['unit']}]" + (f"; {c['note']}" if c.get("note") else ""))
    lines += [""]
    lines += ["", "## Eq. (15): five-year cost z = a·x + b·y + c [thousand USD]", "",
              f"Cost file `{rep.costs.name}`; fuel relative to `{rep.costs.fuel_reference}` "
              f"({rep.costs.fuel_basis} fuel).", "",
              "| bus | paper | hesbus cost model fed the paper's Table 5 | hesbus cost model on hesbus's results |",
              "|---|---|---|---|"]
    for r in rep.eq15:
        lines.append(f"| {r['vehicle']} | {equation_text(r['paper_a_x'], r['paper_b_y'], r['paper_c'])} | "
                     f"{equation_text(r['from_paper_table5_a_x'], r['from_paper_table5_b_y'], r['from_paper_table5_c'])} | "
                     f"{equation_text(r['hesbus_a_x'], r['hesbus_b_y'], r['hesbus_c'])} |")
    lines += ["", "The constants are the engine, the battery packs worn out over the period and the fuel "
              "relative to the reference bus.  Table 5 prints one decimal, so its HEV (22.0) and HESV "
              "(21.9) are within its rounding and no fuel difference is counted between them, as in the "
              "paper's constants (results/paper_table5.yaml: fuel_resolution_l_per_100km 0.1); hesbus's "
              "own results count every difference.  The paper prints 9 and 7.79 where its parts give "
              "8.98 and 7.83 (MODEL.md).", "",
              "Share of the map (x, y in 0–"
              f"{rep.costs.map.x_max_thousand_usd_per_100kw:g}) where each bus is cheapest:", "",
              "| bus | from the paper's Table 5 | from hesbus's results |", "|---|---:|---:|"]
    for v in rep.cost_paper_inputs["map_share_cheapest"]:
        lines.append(f"| {v} | {100 * rep.cost_paper_inputs['map_share_cheapest'][v]:.0f} % | "
                     f"{100 * rep.cost_hesbus['map_share_cheapest'][v]:.0f} % |")
    lines += ["", "Equal-cost lines (hesbus's results):", ""]
    lines += [f"- {b['bus_1']} = {b['bus_2']}: {b['line']}" for b in rep.cost_hesbus["boundaries"]]
    lines += ["", "## Fig. 14: engine operation by BSFC band [% of cycle time]", ""]
    bands = list(next(iter(rep.bsfc_shares.values())))
    lines += ["| bus | " + " | ".join(bands) + " |", "|---|" + "---:|" * len(bands)]
    for bus, sh in rep.bsfc_shares.items():
        lines.append(f"| {bus} | " + " | ".join(f"{100 * sh[b]:.1f}" for b in bands) + " |")
    lines += ["", "## Figures", ""]
    lines += [f"- `{f}`: {d}" for f, d in FIGURES.items()]
    ex = rep.explanations
    full = ex.get("hesv_full_size_machines", {})
    lines += ["", "## Why hesbus differs", "",
              "- Fuel: the bundled buses use a Willans model fitted to the public LOTUS Euro VI map (the "
              "engine-model sensitivity above gives the Cat 3126E alternative); the paper's own maps are not "
              "published.  With the Euro VI model the TV lands near the paper and the hybrids save less than "
              "it says; with the Cat 3126E the savings match and the absolute fuel is some 25 % high.  "
              "Equivalent fuel counts the battery's SOC change only, as Table 5 defines it; the accumulators "
              "run in cyclic steady state (they end within 1 bar of where they began).  The HESV's planetary "
              "sets lose 2 % of the power their meshes carry (a declared basic efficiency of 0.98 per set); "
              "with that it lands within Table 5's ±12 %, still below the paper, as every hybrid does with "
              "the efficient Euro VI engine.  "
              "Every engine start costs its cranking energy (from the battery or the accumulator) in every "
              "hybrid, which the paper does not say it counts.",
              "- 0–40 km/h: hesbus's defaults count the 0.6 s AMT shifts, the Eq. (2)/(3) torque lags and "
              "every rotor's inertia; the `paper_idealised` table takes them out for every bus alike.  The "
              "TV then takes " + (f"{next(r['hesbus_with_profile'] for r in rep.table3_profile if r['vehicle'] == 'tv' and r['quantity'].startswith('0-40')):.2f} s"
                                  if rep.table3_profile else "–")
              + (f" ({ex['tv_cat_engine_with_profile_accel_0_40_s']:.2f} s with the Cat 3126E, whose "
                 "full-load torque at low speed is about twice the scaled Euro VI model's at 1000 rpm)"
                 if "tv_cat_engine_with_profile_accel_0_40_s" in ex else "")
              + ".  The hybrids stay slower than Table 3 even so: the HEV's and the HHV's launch times "
              "need larger machines than their own grades imply (measured below).",
              "- HESV grade and launch: with Section 3.4's halved machines and 5 kWh battery the HESV climbs "
              f"{next((r['hesbus'] for r in rep.table3 if r['vehicle'] == 'hesv' and 'grade' in r['quantity']), 0):.2f} % at "
              "15 km/h; the same bus with the HEV's full-size M/G (111 kW, 642 N·m), the HHV's full-size P/M "
              f"and a 10 kWh battery climbs {full.get('max_grade_15kmh_pct', float('nan')):.2f} % (the paper: 25.71 %) "
              f"and reaches 40 km/h in {full.get('accel_0_40_s', float('nan')):.2f} s (5.69 s): Table 3's HESV row "
              "reads as computed with full-size machines, while the text halves them; the files follow the text.",
              "- HESV top speed: with Table 2's 7.46 final drive parallel mode 2 stops at 85 km/h (3300 rpm); "
              "the power split goes on to "
              f"{next((r['hesbus'] for r in rep.table3 if r['vehicle'] == 'hesv' and 'top' in r['quantity']), 0):.1f} km/h, "
              "limited by the engine's power, inside the M/G's speed limit (the paper: 96.69 km/h).",
              ]
    if any(r["balanced"] is False for r in rep.compare_doc.get("vehicles", [])):
        lines.append("- Not charge balanced on this cycle: "
                     + ", ".join(r["vehicle"] for r in rep.compare_doc["vehicles"] if r["balanced"] is False)
                     + " (single passes; equivalent fuel counts the battery's change).")
    lines += causes_markdown(ex, rep.profile_name) + [""]
    return "\n".join(lines)


def causes_markdown(ex: dict, profile_name: str | None) -> list[str]:
    """One bullet per gap ``measured_causes`` measured, with its numbers."""
    out = []
    launch_names = {"hev": ("HEV", "M/G", " with its battery's current limit"), "hhv": ("HHV", "P/M", "")}
    for bus, (label, machine, extra) in launch_names.items():
        la = ex.get(f"{bus}_launch_against_grade")
        if not la:
            continue
        text = (f"- {label} 0–40 km/h against its own grade (`{profile_name}`): with the rated {machine} "
                f"({la['rated_max_torque_nm']:.0f} N·m, {la['rated_max_power_kw']:.0f} kW) the {label} takes "
                f"{la['accel_0_40_s']:.2f} s (paper {la['paper_accel_0_40_s']:.2f} s) and climbs "
                f"{la['max_grade_15kmh_pct']:.2f} % at 15 km/h (paper {la['paper_max_grade_15kmh_pct']:.2f} %): "
                "the grade is met. ")
        if la["scale_for_paper_accel"] is not None:
            text += (f"To launch in {la['paper_accel_0_40_s']:.2f} s the {machine}{extra} must be "
                     f"{la['scale_for_paper_accel']:.2f} times as large ({la['max_torque_nm_for_paper_accel']:.0f} N·m, "
                     f"{la['max_power_kw_for_paper_accel']:.0f} kW: {la['accel_0_40_s_at_scale']:.2f} s), and that bus "
                     f"climbs {la['max_grade_15kmh_pct_for_paper_accel']:.2f} %: Table 3's launch time and its grade "
                     f"imply different {machine}s, so the paper is inconsistent with itself here.")
        else:
            text += f"Not even a {machine} four times as large reaches the paper's time."
        out.append(text)

    def case(d, name):
        return d["cases"].get(name)

    hf = ex.get("hesv_fuel")
    if hf:
        d, cat, acc = hf["default"], case(hf, "cat_engine"), case(hf, "accumulator_from_file_initial_pressure")
        full, big, paper = case(hf, "full_size_machines"), case(hf, "battery_10_kwh"), hf["paper"]
        out.append(
            f"- HESV fuel (engine {d['engine_fuel_l_per_100km']:.2f}, equivalent {d['equivalent_fuel_l_per_100km']:.2f} "
            f"L/100 km, improvement {d['fuel_economy_improvement_pct']:.1f} %; paper "
            f"{_cell(paper['engine_fuel_l_per_100km'], '.1f')}, {_cell(paper['equivalent_fuel_l_per_100km'], '.1f')}, "
            f"{_cell(paper['fuel_economy_improvement_pct'], '.1f')} %), "
            "measured one factor at a time: the absolute figures move with the engine model, the improvement with "
            f"the accumulator's start.  With the Cat 3126E the HESV burns {cat['engine_fuel_l_per_100km']:.2f} / "
            f"{cat['equivalent_fuel_l_per_100km']:.2f} L/100 km, past the paper; the efficient Euro VI map puts "
            "it below as it puts the TV (one map for every bus).  Started from the file's "
            f"{acc['pressure_initial_bar']:.0f} bar without the cyclic search (a single run, as the paper "
            f"gives no initial pressure) it burns {acc['engine_fuel_l_per_100km']:.2f} / "
            f"{acc['equivalent_fuel_l_per_100km']:.2f} L/100 km and improves {acc['fuel_economy_improvement_pct']:.1f} % "
            f"on the TV (its accumulator ends {acc['accumulator_energy_change_kwh']:.2f} kWh higher, not credited).  "
            f"Full-size machines give {full['equivalent_fuel_l_per_100km']:.2f}, a 10 kWh battery "
            f"{big['equivalent_fuel_l_per_100km']:.2f} L/100 km (both away from the paper); the "
            f"{hf['engine_starts']} engine starts cost {hf['engine_start_energy_kwh']:.3f} kWh of cranking "
            f"({hf['engine_start_fuel_l_per_100km']:.2f} L/100 km at the {100 * hf['conversion_efficiency']:.0f} % "
            "conversion), already counted.")
    hh = ex.get("hhv_fuel")
    if hh:
        d, full, low, cat = (hh["default"], case(hh, "accumulator_full_at_p_h"),
                             case(hh, "accumulator_from_file_initial_pressure"), case(hh, "cat_engine"))
        text = (f"- HHV engine fuel {d['engine_fuel_l_per_100km']:.2f} L/100 km (paper "
                f"{_cell(hh['paper']['engine_fuel_l_per_100km'], '.1f')}) in cyclic steady state "
                f"(the accumulator at {d['pressure_initial_bar']:.0f} bar at start and end).  Started full at p_h "
                f"({full['pressure_initial_bar']:.0f} bar) without the cyclic search it burns "
                f"{full['engine_fuel_l_per_100km']:.2f} (its accumulator ends {-full['accumulator_energy_change_kwh']:.2f} "
                f"kWh lower, not counted); from {low['pressure_initial_bar']:.0f} bar "
                f"{low['engine_fuel_l_per_100km']:.2f}; with the Cat 3126E {cat['engine_fuel_l_per_100km']:.2f}.")
        prof = case(hh, "profile")
        if prof:
            text += (f"  With `{profile_name}` (δ = 1: no rotating inertia, chiefly the engine's 1.5 kg·m² "
                     f"accelerated in every gear) it burns {prof['engine_fuel_l_per_100km']:.2f}, below the paper, "
                     f"but the TV then burns {hh['tv_engine_fuel_with_profile_l_per_100km']:.2f} (paper "
                     f"{_cell(hh['paper_tv_engine_fuel_l_per_100km'], '.1f')})")
        text += (f".  The {hh['engine_starts']} engine starts cost {hh['engine_start_energy_kwh']:.3f} kWh from the "
                 f"accumulator ({hh['engine_start_fuel_l_per_100km']:.2f} L/100 km at the "
                 f"{100 * hh['conversion_efficiency']:.0f} % conversion).  "
                 "The +5 % lies inside what the accumulator's initial state and the rotating inertia, both left "
                 "open by the paper, move; no one of them closes the TV's and the HHV's gaps together.")
        out.append(text)
    for bus, label in (("hev", "HEV"), ("hesv", "HESV")):
        bt = ex.get(f"{bus}_battery_throughput")
        if not bt or bt["paper_ah_eff_as_per_cycle"] is None:
            continue
        text = (f"- {label} battery life {bt['battery_life_cycles']:,.0f} cycles (paper "
                f"{bt['paper_battery_life_cycles']:,.0f}): Eq. (8)'s constant for {bt['capacity_ah']:.2f} Ah is "
                f"{bt['eq8_constant_cycles_as']:.4g} cycles·A·s, so the paper's life means "
                f"{bt['paper_ah_eff_as_per_cycle']:,.0f} A·s of effective throughput a cycle (mean |C-rate| "
                f"{bt['paper_mean_abs_c_rate']:.2f} at hesbus's severity weighting) where hesbus's strategy passes "
                f"{bt['ah_eff_as_per_cycle']:,.0f} A·s ({bt['ah_throughput_as_per_cycle']:,.0f} A·s unweighted, "
                f"mean |C-rate| {bt['mean_abs_c_rate']:.2f}, depth of discharge {100 * bt['depth_of_discharge']:.1f} %, "
                f"{bt['regen_energy_kwh']:.2f} kWh regenerated into the battery).")
        if bus == "hev" and ex.get("hev_battery"):
            hb = ex["hev_battery"]
            r, z, both = (case(hb, "internal_resistance_half"), case(hb, "regeneration_to_standstill"),
                          case(hb, "both"))
            text += (f"  The battery's internal resistance (the paper gives none) halved: {r['battery_life_cycles']:,.0f}; "
                     f"regeneration down to standstill instead of Section 5.2's 5 km/h: {z['battery_life_cycles']:,.0f}; "
                     f"both: {both['battery_life_cycles']:,.0f}.  A battery that loses less lets the charge balance "
                     f"launch on the M/G to a higher v0 ({hb['default']['balance_value']:.1f} → {r['balance_value']:.1f} "
                     "km/h) and more regeneration passes more charge: both raise the throughput towards the paper's, "
                     "so its figure lies within the battery data and the braking rule it leaves open or states.")
        if bus == "hesv" and hf:
            acc, one, big = (case(hf, "accumulator_from_file_initial_pressure"), case(hf, "single_pass"),
                             case(hf, "battery_10_kwh"))
            text += (f"  Started from {acc['pressure_initial_bar']:.0f} bar the P/M helps less and the battery "
                     f"does more: {acc['battery_life_cycles']:,.0f}.  A single pass without charge balancing gives "
                     f"{one['battery_life_cycles']:,.0f} ({one['battery_ah_eff_as_per_cycle']:,.0f} A·s), the "
                     f"paper's figure, but ends {-100 * one['soc_change']:.1f} % SOC lower, where the paper's own "
                     f"equivalent minus engine fuel means {-100 * hf['paper_soc_change']:.1f} % lower at the "
                     f"{100 * hf['conversion_efficiency']:.0f} % conversion and its text says the terminal SOC "
                     "about equals the initial: in hesbus the paper's battery life and its fuel imply different "
                     "runs.  With the un-halved 10 kWh battery the life would be "
                     f"{big['battery_life_cycles']:,.0f}: the paper's figure is for the halved battery, as the text says.")
        out.append(text)
    return out
