"""``hesbus optimize``: the dynamic-programming fuel optimum of a hybrid on a cycle, beside
what its rule-based strategy and its ECMS burn there.

The optimum is the dynamic programming strategy's (``strategies.dynamic_programming`` for
a parallel hybrid, ``strategies.synergy_dynamic_programming`` for the HESV, over SOC ×
accumulator pressure):
planned over the whole cycle, then replayed through the same ``simulate`` as any
other strategy, so its run has every output a run has.  ``fuel_l_per_100km`` is the
plan's own value (fuel with the storage back at its start level); the replay's
equivalent fuel is beside it, and the two agree within a fraction of a percent on
the bundled buses (tests hold them within 0.5 %; with an accessory load the
battery's drain while standing moves less than a grid step at a time and the two
drift apart, by 1.2 % for the HEV with 8 kW).  An accumulator starts where the
rule-based run's is in cyclic steady state, and its optimum ends at or above
that start (a surplus is not priced): the optimum depends on the start.
"""

from __future__ import annotations

import dataclasses
import time

from hesbus_cli import bundled
from hesbus_cli.errors import InputError


def dp_strategy(graph, name_or_path: str | None = None):
    """The dynamic programming strategy for a bus: from a strategy file where given, else
    the bundled ``<vehicle>_dp`` file, else one with the levels of the bus's own strategy."""
    from hesbus_cli.loader.strategy_files import load_strategy
    from hesbus_cli.strategies.dynamic_programming import DynamicProgramming
    from hesbus_cli.strategies.synergy_dynamic_programming import SynergyDynamicProgramming

    if graph.powertrain not in ("parallel_hybrid", "planetary_hybrid"):
        raise InputError(f"{graph.name}: dynamic programming is built for the hybrids (the parallel ones and the "
                         f"planetary HESV); this bus is a {graph.powertrain}")
    kind = DynamicProgramming if graph.powertrain == "parallel_hybrid" else SynergyDynamicProgramming
    if name_or_path is not None:
        strat = load_strategy(name_or_path, graph)
    elif f"{graph.name}_dp" in bundled.names("strategies"):
        strat = load_strategy("dp", graph)
    else:
        own = graph.strategy
        if kind is SynergyDynamicProgramming:
            if own is None:
                raise InputError(f"{graph.name}: no strategy section to take the storage limits from; give a "
                                 "synergy_dynamic_programming strategy file with --strategy")
            return SynergyDynamicProgramming(
                modes=own.modes, v1=0.0, v2=0.0, hysteresis=0.0, min_dwell_s=0.0, v_regen_1=own.v_regen_1,
                regen_min_speed=own.regen_min_speed, p1=own.p1, p_h=own.p_h, soc_off=own.soc_off,
                soc_full=own.soc_full, parking_charge_below=own.parking_charge_below,
                parking_engine_speed=own.parking_engine_speed,
                equivalent_fuel_conversion_efficiency=own.equivalent_fuel_conversion_efficiency, graph=graph)
        if own is None:
            raise InputError(f"{graph.name}: no strategy section to take the storage window from; "
                             "give a dynamic_programming strategy file with --strategy")
        strat = DynamicProgramming(
            machine=own.machine, grid=201, candidates=24, machine_off_below=own.machine_off_below,
            regeneration_off_above=own.regeneration_off_above,
            regeneration_min_speed=own.regeneration_min_speed,
            equivalent_fuel_conversion_efficiency=own.equivalent_fuel_conversion_efficiency,
            level_kind=own.level_kind, band=0.1 if own.level_kind == "soc" else None, graph=graph)
    if not isinstance(strat, kind):
        raise InputError(f"--strategy: {name_or_path!r} is a {strat.type} strategy; optimize needs a "
                         f"{kind.type} one for a {graph.powertrain}")
    return strat


def _synergy_grid(plan) -> dict:
    """The HESV's two-state grid as ``hesbus optimize --json`` gives it."""
    return {"levels": int(len(plan.socs) * len(plan.gas_volumes)), "soc_levels": int(len(plan.socs)),
            "pressure_levels": int(len(plan.gas_volumes)), "candidates": int(plan.candidates),
            "soc_min": float(plan.socs[0]), "soc_max": float(plan.socs[-1]),
            "pressure_min_bar": float(plan.pressures.min()) / 1e5, "pressure_max_bar": float(plan.pressures.max()) / 1e5,
            "interpolation": "bilinear in SOC and gas volume",
            "engine_state": "on/off in the interval before (starts cost what simulate counts)"}


def ecms_strategy(graph):
    """The bus's bundled ECMS (``<vehicle>_ecms``), or None where it has none."""
    from hesbus_cli.loader.strategy_files import load_strategy

    if f"{graph.name}_ecms" not in bundled.names("strategies"):
        return None
    return load_strategy("ecms", graph)


def optimize(graph, cycle, *, grid: int | None = None, strategy: str | None = None,
             compare: bool = True) -> tuple[dict, object]:
    """The DP optimum (its summary keys as ``hesbus optimize --json`` prints them) and the
    replayed run's result; with ``compare`` also the rule-based and ECMS runs' fuel."""
    from hesbus_cli.analyses.compare import run_or_single_pass
    from hesbus_cli.analyses.fuel import summary
    from hesbus_cli.simulation import run
    from hesbus_cli.simulation.powertrains import powertrain_of

    dp = dp_strategy(graph, strategy)
    synergy = graph.powertrain == "planetary_hybrid"
    if grid is not None:
        # the HESV's two states: --grid is the SOC's levels, the pressure's in proportion
        dp = dataclasses.replace(dp, soc_grid=grid, pressure_grid=max(3, round(grid * dp.pressure_grid / dp.soc_grid))) \
            if synergy else dataclasses.replace(dp, grid=grid)
    # the bus's own strategy's run: where an accumulator starts, the trace the bus follows, and
    # the comparison
    rule = run_or_single_pass(graph, cycle)[0] if graph.strategy is not None else None
    start_note = "the vehicle file's initial level"
    levels = None
    pt = powertrain_of(graph)
    if pt.cyclic_storage is not None and rule is not None:
        # an accumulator starts where the rule-based strategy's run is in cyclic steady state
        # (its file's 150 bar is where that strategy drains it to, too low to launch on)
        levels = {pt.cyclic_storage: float(rule.storages[pt.cyclic_storage].level[0])}
        start_note = "the rule-based run's cyclic steady state"
    plan_cycle, trace_note = cycle, "the cycle's"
    if rule is not None and rule.corrected_steps > 0:
        # the cycle asks more than the bus gives somewhere: the optimum is planned on the speed
        # the bus does follow (the rule-based run's, its forward check's), not on a trace no
        # control could follow (where the plan's value would be a fiction)
        plan_cycle = dataclasses.replace(cycle, speed_mps=rule.achieved_speed.copy())
        trace_note = (f"the rule-based run's achieved speed (the cycle asks more than the bus gives at "
                      f"{rule.corrected_steps} steps; largest shortfall {rule.max_speed_error_kmh:.1f} km/h)")
    t0 = time.perf_counter()
    result = run(dataclasses.replace(graph, strategy=dp), plan_cycle, balance=False, initial_levels=levels)
    runtime = time.perf_counter() - t0
    plan = result.strategy.plan
    s = summary(result)
    _, rho = result.fuel_properties
    per_100km = 1000.0 / rho / (result.distance_m / 1e5)
    doc = {
        "vehicle": graph.name,
        "cycle": cycle.name,
        "method": "dp",
        "fuel_l_per_100km": plan.fuel_kg * per_100km,
        "replay_fuel_l_per_100km": s["equivalent_fuel_l_per_100km"],
        "replay_engine_fuel_l_per_100km": s["fuel_l_per_100km"],
        "grid": _synergy_grid(plan) if synergy else {
            "levels": int(len(plan.states)), "candidates": dp.candidates + 3,
            "level_min": float(plan.levels.min()) / (1.0 if dp.level_kind == "soc" else 1e5),
            "level_max": float(plan.levels.max()) / (1.0 if dp.level_kind == "soc" else 1e5),
            "level_unit": "soc" if dp.level_kind == "soc" else "bar",
            "engine_state": "on/off in the interval before (starts cost what simulate counts)"},
        "start_level": start_note,
        "trace": trace_note,
        "runtime_s": runtime,
        "sweep_runtime_s": plan.runtime_s,
    }
    for key in ("soc_initial", "soc_final", "pressure_initial_bar", "pressure_final_bar"):
        if key in s:
            doc[key] = s[key]
    doc.update({"rule_based_fuel_l_per_100km": None, "ecms_fuel_l_per_100km": None,
                "rule_based_gap_pct": None, "ecms_gap_pct": None})
    if compare:
        best = doc["fuel_l_per_100km"]
        if rule is not None:
            doc["rule_based_fuel_l_per_100km"] = summary(rule)["equivalent_fuel_l_per_100km"]
            doc["rule_based_gap_pct"] = 100.0 * (doc["rule_based_fuel_l_per_100km"] - best) / best
        ecms = ecms_strategy(graph)
        if ecms is not None:
            e = run(dataclasses.replace(graph, strategy=ecms), cycle)
            doc["ecms_fuel_l_per_100km"] = summary(e)["equivalent_fuel_l_per_100km"]
            doc["ecms_gap_pct"] = 100.0 * (doc["ecms_fuel_l_per_100km"] - best) / best
    return doc, result
