"""Rich tables for people; JSON and CSV are in ``output``."""

from __future__ import annotations

from rich.console import Console
from rich.markup import escape
from rich.table import Table

console = Console()


def _columns(t: Table, cols, ids: dict, left=()) -> None:
    """Add ``cols`` to ``t``.  An identifier a user types back (a cycle's, a bus's, a
    model's name: ``ids`` maps its column to the values) is never cut: its column is at
    least as wide as the longest; the other columns fold where the console is narrow."""
    for col in cols:
        if col in ids:
            t.add_column(col, no_wrap=True, min_width=max([len(col), *(len(str(v)) for v in ids[col])]))
        else:
            t.add_column(col, justify="left" if col in left else "right", overflow="fold")


def _kv_table(title: str, rows) -> None:
    t = Table(title=title, show_header=True, header_style="bold")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in rows:
        t.add_row(k, v)
    console.print(t)


def simulation_table(s: dict) -> None:
    """The summary of one run: the rows whose quantity this bus has."""
    a = s["energy_audit"]
    rows = [("distance", f"{s['distance_km']:.3f} km")]
    if s.get("method") == "forward":
        rows.insert(0, ("method", f"forward, step {s['dt_s']:g} s (clutch slip {s['clutch_slip_energy_kwh']:.3f} kWh)"))
    if s.get("electricity_kwh_per_100km") is not None:
        rows += [("electricity (battery terminals, net of regeneration)",
                  f"{s['electricity_kwh_per_100km']:.1f} kWh/100 km  ({s['battery_energy_kwh']:.3f} kWh)"),
                 ("diesel equivalent by energy content", f"{s['diesel_equivalent_l_per_100km']:.2f} L/100 km")]
    else:
        rows.append(("fuel", f"{s['fuel_l_per_100km']:.2f} L/100 km  ({s['fuel_l']:.3f} L, {s['fuel_kg']:.3f} kg)"))
    if "engine_work_kwh" in s:
        rows += [("engine positive work", f"{s['engine_work_kwh']:.2f} kWh"),
                 ("mean BSFC (positive work)",
                  f"{s['mean_bsfc_g_per_kwh']:.0f} g/kWh" if s["mean_bsfc_g_per_kwh"] else "-")]
    if "engine_idle_s" in s:
        rows.append(("engine idling", f"{s['engine_idle_s']:.0f} s"))
    rows += [("speed error max / RMS", f"{s['max_speed_error_kmh']:.2f} / {s['rms_speed_error_kmh']:.2f} km/h"),
             ("energy audit residual", f"{100 * s['energy_audit_error']:.4f} %")]
    _kv_table(f"{s['vehicle']} on {s['cycle']}", rows + _storage_rows(s))
    t = Table(title="energy audit", header_style="bold")
    t.add_column("where the energy went")
    t.add_column("kWh", justify="right")
    t.add_column("share", justify="right")
    total = a["fuel_energy_kwh"] + max(a.get("storage_released_kwh", 0.0), 0.0)
    for k, v in a.items():
        if k.endswith("_kwh") and k not in ("fuel_energy_kwh", "storage_released_kwh"):
            t.add_row(k[:-4].replace("_", " "), f"{v:.3f}", f"{100 * v / total:.1f} %" if total else "")
    if a["fuel_energy_kwh"]:
        t.add_row("fuel energy", f"{a['fuel_energy_kwh']:.3f}", "")
    t.add_row("storage released (net)", f"{a.get('storage_released_kwh', 0.0):.3f}", "")
    console.print(t)


def _storage_rows(s: dict) -> list:
    rows = []
    if s.get("equivalent_fuel_l_per_100km") is not None:
        rows.append(("equivalent fuel", f"{s['equivalent_fuel_l_per_100km']:.2f} L/100 km"))
    if "engine_on_s" in s:
        rows.append(("engine running", f"{s['engine_on_s']:.0f} s"))
    if "regen_energy_kwh" in s:
        rows.append(("regenerated into storage", f"{s['regen_energy_kwh']:.3f} kWh"))
    if "mode_time_s" in s:
        rows.append(("time in each mode", ", ".join(f"{k} {v:.0f} s" for k, v in s["mode_time_s"].items())))
        rows.append(("mode switches", str(s["mode_switches"])))
    if "soc_initial" in s:
        rows += [("SOC start / end", f"{s['soc_initial']:.3f} / {s['soc_final']:.3f}"),
                 ("battery life (Eq. 8)", f"{s['battery_life_cycles']:.0f} cycles "
                                          f"(Ah_eff {s['battery_ah_eff_per_cycle']:.2f} Ah per cycle)")]
    if "pressure_initial_bar" in s:
        rows.append(("pressure start / end", f"{s['pressure_initial_bar']:.1f} / {s['pressure_final_bar']:.1f} bar"))
    if s.get("balance"):
        b = s["balance"]
        rows.append(("charge balance", f"{b['threshold']} = {b['value']:.2f} ({b['evaluations']} runs)"))
    elif s.get("balanced") is False:
        rows.append(("charge balance", "not reached: single pass (see the warning)"))
    return rows


def performance_table(p: dict) -> None:
    _kv_table(f"{p['vehicle']} performance (paper Table 3){_method_note(p)}", [
        ("0-40 km/h", f"{p['accel_0_40_s']:.2f} s"),
        ("max grade at 15 km/h", f"{p['max_grade_15kmh_pct']:.2f} %"
                                 + (f"  (gear {p['max_grade_gear']})" if p["max_grade_gear"] else "")),
        ("top speed", f"{p['top_speed_kmh']:.2f} km/h  ("
                      + (f"gear {p['top_speed_gear']}, " if p["top_speed_gear"] else "")
                      + f"limited by {p['top_speed_limited_by']})"),
    ])


def cycles_table(rows, title: str = "bundled drive cycles") -> None:
    t = Table(title=title, header_style="bold")
    _columns(t, ("cycle", "duration s", "distance km", "max km/h", "mean km/h", "idle", "stops"),
             {"cycle": [r["cycle"] for r in rows]})
    for r in rows:
        t.add_row(r["cycle"], f"{r['duration_s']:.0f}", f"{r['distance_km']:.3f}",
                  f"{r['max_speed_kmh']:.1f}", f"{r['mean_speed_kmh']:.2f}",
                  f"{r['idle_fraction']:.2f}", str(r["stops"]))
    console.print(t)


def maps_table(rows) -> None:
    t = Table(title="bundled map models and their fit to the reference maps", header_style="bold")
    _columns(t, ("model", "kind", "error mean", "error max", "CCBC mean", "CCBC max"),
             {"model": [r["name"] for r in rows], "kind": [r["kind"] for r in rows]})

    def fmt(v, unit):
        return "-" if v is None else f"{v:.2f}{unit}"

    for r in rows:
        if r["kind"] == "engine":
            cells = (r["bsfc_error_pct_mean"], r["bsfc_error_pct_max"], r.get("bsfc_error_pct_mean_ccbc"),
                     r.get("bsfc_error_pct_max_ccbc"))
            unit = " % BSFC"
        elif r["kind"] == "machine":
            cells = (r["efficiency_error_points_mean"], r["efficiency_error_points_max"], None, None)
            unit = " points"
        else:   # a pump/motor: the stated grid, and its headline figures over the CCBC points
            cells = (r.get("efficiency_error_points_mean_grid"), r.get("efficiency_error_points_max_grid"),
                     r.get("efficiency_error_points_mean"), r.get("efficiency_error_points_max"))
            unit = " points"
        t.add_row(r["name"], r["kind"], *(fmt(v, unit) for v in cells))
    console.print(t)
    for r in rows:
        console.print(f"{r['name']}: over {escape(r['fit_region'])}; reference {escape(r['reference'])}")
        if r.get("ccbc_region"):
            console.print(f"  CCBC: {escape(r['ccbc_region'])}; cycle fuel error {r['cycle_fuel_error_pct_ccbc']:+.2f} %; "
                          f"at 15 % load and above {fmt(r['bsfc_error_pct_mean_ccbc_load_15pct_and_above'], ' %')} "
                          f"mean, {fmt(r['bsfc_error_pct_max_ccbc_load_15pct_and_above'], ' %')} max")
        if r.get("grid_region"):
            console.print(f"  grid: {fmt(r['efficiency_error_points_mean_grid'], ' points')} mean, "
                          f"{fmt(r['efficiency_error_points_max_grid'], ' points')} max over {escape(r['grid_region'])}; "
                          f"the same formulas at the unit's own displacement: {r['formula_check_points_max']:.2g} points max")
        if r.get("alternative_set"):
            console.print(f"  model uncertainty: the {r['alternative_set']} set moves the efficiency at the CCBC points by "
                          f"{fmt(r['alternative_set_efficiency_difference_points_mean'], ' points')} mean, "
                          f"{fmt(r['alternative_set_efficiency_difference_points_max'], ' points')} max; HHV CCBC fuel "
                          f"{fmt(r['alternative_set_hhv_ccbc_fuel_change_pct'], ' %')}")


def check_table(d: dict) -> None:
    t = Table(title=f"{d['vehicle']} ({d['powertrain']}): modes, ratios to {d['output_shaft']}",
              header_style="bold")
    _columns(t, ("mode", "dof", "speed of each source", "feasible", "problems"),
             {"mode": [m["name"] for m in d["modes"]]}, left=("speed of each source", "problems"))
    for m in d["modes"]:
        if m["ratios"]:
            speeds = ", ".join(f"{k} {v:g}" for k, v in m["ratios"].items())
        elif m["speed_relations"]:
            speeds = ", ".join(f"{k} = {a:g} out {b:+g} {m['free_speed']}" for k, (a, b) in m["speed_relations"].items())
        else:
            speeds = "-"
        t.add_row(m["name"], str(m["dof"]), speeds, "yes" if m["feasible"] else "NO",
                  "; ".join(m["problems"]) or "")
    console.print(t)


def _num(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def performance_tables(rows: list[dict]) -> None:
    t = Table(title=f"dynamic performance (paper Table 3){_method_note(rows[0]) if rows else ''}",
              header_style="bold")
    _columns(t, ("vehicle", "0-40 km/h s", "max grade at 15 km/h %", "top speed km/h", "top speed limited by"),
             {"vehicle": [p["vehicle"] for p in rows]}, left=("top speed limited by",))
    for p in rows:
        t.add_row(p["vehicle"], f"{p['accel_0_40_s']:.2f}", f"{p['max_grade_15kmh_pct']:.2f}",
                  f"{p['top_speed_kmh']:.2f}", p["top_speed_limited_by"])
    console.print(t)


def compare_table(doc: dict) -> None:
    t = Table(title=f"buses on {doc['cycle']} ({doc['cycle_distance_km']:.3f} km), paper Table 5",
              header_style="bold")
    electric = any(r.get("electricity_kwh_per_100km") is not None for r in doc["vehicles"])
    by_strategy = any("strategy" in r for r in doc["vehicles"])
    cols = ["vehicle"] + (["strategy"] if by_strategy else []) + ["engine fuel L/100 km", "equivalent fuel L/100 km"]
    if electric:
        cols += ["electricity kWh/100 km", "diesel equivalent L/100 km (energy content)"]
    # the threshold searched is a name a user types back (into the vehicle file): kept whole
    thresholds = [r["balance_threshold"] for r in doc["vehicles"] if r.get("balance_threshold")]
    _columns(t, cols + ["battery life cycles", f"improvement over {doc['reference']} %", "balanced by",
                        "at"], {"vehicle": [r["vehicle"] for r in doc["vehicles"]], "balanced by": thresholds,
                                "strategy": [str(r.get("strategy") or "-") for r in doc["vehicles"]]},
             left=("balanced by",))
    for r in doc["vehicles"]:
        by, at = ((r["balance_threshold"], f"{r['balance_value']:.2f}") if r.get("balance_threshold") else
                  ("not reached", "single pass") if r.get("balanced") is False else ("-", "-"))
        extra = ([_num(r.get("electricity_kwh_per_100km"), ".1f"), _num(r.get("diesel_equivalent_l_per_100km"), ".2f")]
                 if electric else [])
        strat = [str(r.get("strategy") or "-")] if by_strategy else []
        t.add_row(r["vehicle"], *strat, f"{r['engine_fuel_l_per_100km']:.2f}",
                  _num(r["equivalent_fuel_l_per_100km"], ".2f"),
                  *extra, _num(r["battery_life_cycles"], ",.0f"), _num(r["fuel_economy_improvement_pct"], ".1f"),
                  by, at)
    console.print(t)


def optimize_table(doc: dict) -> None:
    """``hesbus optimize``: the optimum beside the rule-based strategy and the ECMS."""
    t = Table(title=f"{doc['vehicle']} on {doc['cycle']}: fuel optimum (dynamic programming)", header_style="bold")
    for col in ("strategy", "equivalent fuel L/100 km", "above the optimum %"):
        t.add_column(col)
    t.add_row("dynamic programming (optimum)", f"{doc['fuel_l_per_100km']:.2f}", "0")
    t.add_row("  its replay through simulate", f"{doc['replay_fuel_l_per_100km']:.2f}",
              _num(100 * (doc['replay_fuel_l_per_100km'] / doc['fuel_l_per_100km'] - 1), ".2f"))
    if doc.get("rule_based_fuel_l_per_100km") is not None:
        t.add_row("rule-based (the vehicle file's)", f"{doc['rule_based_fuel_l_per_100km']:.2f}",
                  _num(doc["rule_based_gap_pct"], ".2f"))
    if doc.get("ecms_fuel_l_per_100km") is not None:
        t.add_row("ECMS (bundled)", f"{doc['ecms_fuel_l_per_100km']:.2f}", _num(doc["ecms_gap_pct"], ".2f"))
    console.print(t)
    g = doc["grid"]
    levels = (f"{g['soc_levels']} SOC levels {g['soc_min']:g}-{g['soc_max']:g} x {g['pressure_levels']} pressure "
              f"levels {g['pressure_min_bar']:.0f}-{g['pressure_max_bar']:.0f} bar") if "soc_levels" in g \
        else f"{g['levels']} levels {g['level_min']:g}-{g['level_max']:g} {g['level_unit']}"
    console.print(f"grid: {levels} x {g['candidates']} controls, engine on/off; start: {doc['start_level']}; "
                  f"{doc['runtime_s']:.2f} s")


def cost_table(rep: dict) -> None:
    t = Table(title=f"{rep['period_years']:g}-year cost ({rep['costs']}; {rep['unit']}; "
                    f"fuel relative to {rep['fuel_reference']})", header_style="bold")
    _columns(t, ("vehicle", "cost line", "engine", "battery packs", "battery", "fuel", "share of map cheapest"),
             {"vehicle": [v["vehicle"] for v in rep["vehicles"]]}, left=("cost line",))
    for v in rep["vehicles"]:
        t.add_row(v["vehicle"], v["equation"], f"{v['engine_kusd']:.2f}", f"{v['battery_packs']:.2f}",
                  f"{v['battery_kusd']:.2f}", f"{v['fuel_kusd']:.2f}",
                  f"{100 * rep['map_share_cheapest'][v['vehicle']]:.0f} %")
    console.print(t)
    b = Table(title="equal-cost lines (Fig. 15 boundaries)", header_style="bold")
    for col in ("buses", "line", "bounds a cheapest region on the map"):
        b.add_column(col)
    for x in rep["boundaries"]:
        b.add_row(f"{x['bus_1']} = {x['bus_2']}", x["line"], "yes" if x["on_map"] else "no")
    console.print(b)
    if "at" in rep:
        at = rep["at"]
        _kv_table(f"totals at x = {at['x']:g}, y = {at['y']:g}",
                  [(k, f"{v:.2f}") for k, v in at["totals_kusd"].items()] + [("cheapest", at["cheapest"])])


def reproduction_tables(rep, files: list[str]) -> None:
    for title, rows in (("Table 3: paper beside hesbus", rep.table3), ("Table 5: paper beside hesbus", rep.table5)):
        forward = any("hesbus_forward" in r for r in rows)
        t = Table(title=title, header_style="bold")
        heads = ("bus", "quantity", "paper", "hesbus") + (("hesbus forward",) if forward else ()) + ("difference",)
        _columns(t, heads, {"bus": [r["vehicle"] for r in rows]}, left=("quantity",))
        for r in rows:
            fmt = ",.0f" if "cycles" in r["quantity"] else ".2f"
            cells = [r["vehicle"], escape(r["quantity"]), _num(r["paper"], fmt), _num(r["hesbus"], fmt)]
            if forward:
                cells.append(_num(r.get("hesbus_forward"), fmt))
            t.add_row(*cells, _num(r["difference_pct"], "+.1f") + (" %" if r["difference_pct"] is not None else ""))
        console.print(t)
    from hesbus_cli.analyses.cost import equation_text

    t = Table(title="Eq. (15): z = a·x + b·y + c, thousand USD", header_style="bold")
    _columns(t, ("bus", "paper", "hesbus cost model fed the paper's Table 5", "hesbus cost model on hesbus's results"),
             {"bus": [r["vehicle"] for r in rep.eq15]}, left=("paper", "hesbus cost model fed the paper's Table 5",
                                                             "hesbus cost model on hesbus's results"))
    for r in rep.eq15:
        t.add_row(r["vehicle"], equation_text(r["paper_a_x"], r["paper_b_y"], r["paper_c"]),
                  equation_text(r["from_paper_table5_a_x"], r["from_paper_table5_b_y"], r["from_paper_table5_c"]),
                  equation_text(r["hesbus_a_x"], r["hesbus_b_y"], r["hesbus_c"]))
    console.print(t)
    console.print("written: " + ", ".join(files))


def _method_note(row: dict) -> str:
    """How a performance row was computed, where it is not the default backward method."""
    return f", forward method at {row['dt_s']:g} s" if row.get("method") == "forward" else ""
