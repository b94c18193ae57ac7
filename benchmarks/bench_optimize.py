#!/usr/bin/env python3
"""The ECMS and the dynamic-programming optimum (issue 12), measured; printed as JSON.

- charge sustaining of each bus's bundled ECMS on every bundled cycle and on the
  CCBC driven four times in a row: the storage's end level less its start (SOC for
  the HEV; bar for the HHV, whose accumulator runs in cyclic steady state as every
  strategy's does; both for the HESV), against the targets |dSOC| <= 0.005 and
  |dp| <= 2 bar;
- rule-based, ECMS and DP equivalent fuel [L/100 km] of each bus on the CCBC, the
  Manhattan and the Orange County cycles, and each one's gap to the optimum;
- time: the DP's backward sweep (targets: HEV on the CCBC <= 10 s, the HESV's two-state
  sweep <= 60 s), and an ECMS run
  against the rule-based run of the same bus (target: at most 3 times), both its
  single pass and the run each strategy gives by default (the rule-based HEV's
  charge balance search, the HHV's cyclic steady state);
  medians of ``--repeats`` runs after a warm-up, in-process.

HESV ECMS, measured at commit "HESV ECMS: a mode that cannot give the demand ..." (2 shared
cores): CCBC single pass 666 ms against the rule-based 53 ms (12.5x); the default run (the
accumulator's cyclic steady state; the rule-based strategy's charge balance search too)
1335 ms against 369 ms (3.6x, above the 3x target: about 2 ms of array calls per traction
step).  Both storages held on 10 of the 16 bundled cycles and the CCBC x4; the cycles above
85 km/h (parallel mode 2's top speed) drain the battery through the split's M/G.

HESV DP (synergy_dynamic_programming, 81 SOC x 30 pressure levels x 13 engine states, about 93
candidates per traction interval), measured on branch hesv-dp with the 2 cores shared by four
sessions: the CCBC sweep 21 s at a load average of 3, 56-102 s at 5-6 (the rule-based single
pass took 166 ms then, 53 ms unloaded); `--fuel --buses hesv`: CCBC rule 19.63 / ECMS 19.23 /
DP 18.67 (replay 18.60), Manhattan 35.54 / 28.74 / 28.88 (28.69), Orange County 29.98 / 27.22 /
27.11 (26.77); on the last two the DP plans on the rule-based run's achieved speed from its
150 bar start, the ECMS runs the cycle from its own cyclic start.

HESV ECMS with a stop within the start cost's horizon paying the rest of its start (branch
hesv-ecms-gap; ``synergy_ecms.StartLedger``), against 9043882: CCBC 19.232 -> 19.108 L/100 km
(43 -> 34 engine starts; 3.03 -> 2.36 % above the DP's 18.667), Manhattan 28.744 -> 28.580,
Orange County 27.219 -> 27.145; both storages held on 11 of 17 before and after (the same
cycles: the sustaining rows of this file's runs); the equivalent fuel lower on 12 of the 17,
the same on 4, +0.14 % on the WVU interstate (which neither holds: +0.138 SOC).  CCBC run
time unchanged within the noise (alternating processes, medians of 14, process time: single
pass 1.50 -> 1.43 s, default run 2.96 -> 2.87 s; the ledger costs about 10 ms a pass).

HESV ECMS with a second integral on the battery's SOC where the bus stands
(``battery_standstill_integral_gain_per_s``; branch hesv-sustain against 0087fa3).  Before it the
SOC at every stop of the CBD sat 0.005-0.01 above the target (its stops return 72 % of their energy
to the battery, where ``stop_return_share``'s estimate gives the accumulator all it can take
first), so the CBD (+0.0077) and Manhattan (+0.0055) ended just outside 0.005.  The default runs
of all 17 (16 cycles and the CCBC x4; held = |dSOC| <= 0.005 and |dp| <= 2 bar; fuel L/100 km):

| proportional k_b | time integral | standstill integral | held | CCBC  | Manhattan | Orange County |
|------------------|---------------|---------------------|------|-------|-----------|---------------|
| 60 (before)      | 0.1           | 0                   | 11   | 19.108| 28.580    | 27.145        |
| 60               | 0.3           | 0                   | (5 of 8 tried; CBD +0.0056, Manhattan +0.0052) |
| 60               | 0             | 0.1                 | 11   | 19.182| 28.72     | 27.18         |
| 60               | 0.1           | 0.05                | 12   | 19.212| 28.603    | 27.165        |
| 60               | 0.1           | 0.1                 | 12   | 19.197| 28.620    | 27.188        |
| 60               | 0.1           | 0.2                 | 12   | 19.109| 28.616    | 27.197        |
| 30 (bundled)     | 0.1           | 0.2                 | 12   | 19.038| 28.574    | 26.975        |
| 30               | 0.1           | 0.1                 | 10   | 19.115| 28.633    | 26.984        |
| 30               | 0.1           | 0.3                 | 9    | 19.079| 28.567    | 26.996        |
| 20               | 0.1           | 0.2                 | 7    | 19.003| 28.611    | 27.028        |

The bundled row holds all but the commuter, the UDDS (above 85 km/h every control draws the
battery: ``test_above_parallel_mode_2s_top_speed_every_traction_control_draws_the_battery``), the
New York bus and the WVU interstate (missed by 12.4 and 13 km/h: the bus cannot drive them) and the
arterial (the accumulator's cyclic search meets a jump, 8 bar; ``bench_hesv_ecms.py``).  Its
neighbours hold 7-10: 0.005 at the end of a cycle is held by a margin of 0.001-0.004 on most, so
which cycles pass moves with any gain; the bundled set is the best measured on every column, not a
robust optimum.  The accumulator's gain 2 -> 4 with the bundled row: 11 of 17, the arterial still
12.5 bar off, the CCBC 19.232.  Also measured and not taken: learning what each storage's stops return from the
run's own brakings (the HEV's ``learned_return_prior_kwh`` for two storages, prior 0.05 kWh): 13 of
17 (the arterial within 0.001 SOC but +2.3 bar) but the CCBC 19.439 (+4.1 % over the DP): the
battery's throughput rose from 0.94 / 1.03 kWh out / in to 1.07 / 1.17; a prior of 0.3 kWh, the
CCBC 19.346 and its accumulator 10 bar off.

HESV ECMS with each battery integral held within +-30 s (``battery_integral_limit_s``, anti-windup;
against 3c29856): the WVU interstate's ~500 s above 85 km/h hold the SOC at its floor and wound the
integrals up to 265 s (time) and 114 s (standstill), so the battery was overcharged afterwards and
ended +0.1148 (31.509 L/100 km); held, it ends +0.0015, +0.17 bar (31.193).  The largest integrals of
the 12 cycles held before were 25 s (the CCBC x4) and 15 s: their runs are unchanged to the bit, so
13 of 17 held (the UDDS -0.148 -> -0.151, still not; at 60 s the WVU interstate ends -0.0055).
HESV ECMS time (against 717ef6e; ``run`` of the CCBC in one process, process
time, the four runs alternating, medians of 5, two processes each tree): the starting candidates'
crank on arrays (``starts.electric_crank_energy_array``; 15 % of ``PlanetaryStepModel.traction`` by
line profile) and the P/M's candidates of a step as one interval in floats where they turn it at
one speed (``PlanetaryStepModel._pump_motor_from`` through the HHV's
``HydraulicDrive.apply_interval_from``; 29 % of ``traction`` before): default run ECMS / rule-based
3.3 / 3.3 -> 2.92 / 2.84 (ECMS 866-881 -> 765-788 ms, rule-based 262-267 -> 269-270 ms), single pass
11.8-12.1 -> 10.6-11.0.  The 17 runs (16 cycles and the CCBC x4, default and single pass) bit-identical.
HESV: the engine charging the battery where the bus stands (Section 2.5's second parking row, with
Clutch 3 engaged as MODEL.md reads it; ``PlanetaryStepModel.parking_battery``), a control of the ECMS
(below ``parking_battery_charge_below_soc`` 0.57, up to the target, its integrals held at 0 meanwhile)
and of the DP (against 066340c).  Sustaining rows of this file: the UDDS -0.151 -> -0.0037 SOC (its
last stops charge 0.358 -> 0.417 and 0.507 -> 0.602; 33.472 -> 33.143 L/100 km), the other 16 runs
bit-identical: 14 of 17 held (not: the commuter -0.228, was -0.273; the New York bus -0.0064; the
arterial's accumulator, whose end pressure jumps from 310.5 to 288.8 bar between starts of 302 and
303 bar, no cyclic state, and -0.006 SOC at every start).  The threshold's neighbours: 0.58 the same
17 runs; 0.59 holds the New York bus (-0.0027) and loses WVU suburban (+0.0059): 14 each.  Tried and
not taken: charging wherever
the SOC is below the target (the New York bus held but +1.2 % fuel in 1-2 s charges, WVU suburban
+0.0097 from the integrals carrying the charge on; holding the integrals at 0 meanwhile, +0.0059).
The DP's CCBC optimum 18.667 -> 18.639 (replay 18.624), sweep 12 -> 13 s; Manhattan 28.88 -> 28.847,
Orange County 27.11 -> 27.100 (``--fuel --buses hesv``); the ECMS's gap 1.99 -> 2.14 %.
The HESV's rule for the parallel hybrids' ECMS (``ecms``; branch parallel-ecms-starts, against
c2791ad), measured and not taken.  Their ECMS does start the engine more often than the DP on
the CCBC (HEV 35 starts, 19 on-periods under 10 s ended while the bus still drove, against the
DP's 18 and 4; HHV 31 and 11 against 22 and 8), but with a stop within the horizon paying the
rest of its start (``synergy_ecms.StartLedger`` shared by both): CCBC HEV 21.850 -> 22.007 L/100
km (35 -> 35 starts; +2.91 -> +3.65 % over the DP's 21.232), HHV 23.125 -> 23.231 (31 -> 31;
+2.49 -> +2.96 % over 22.562); Manhattan HEV 35.579 -> 35.355, HHV 37.711 -> 37.254; Orange County
HEV 31.155 -> 31.133, HHV 32.754 -> 32.738; the HEV held 0.005 SOC on 15 of 17 (Orange County
-0.0051, WVU city -0.0052), the HHV 2 bar on 17 of 17.  The engine stops at every braking and
standstill, which the ledger cannot charge, so it kept started engines running to the next
braking instead of saving starts.  HEV single pass about 15 % slower (the ledger's ~10 ms a
pass on a 53 ms run).

Usage: python benchmarks/bench_optimize.py [--repeats N] [--quick] [--fuel] [--buses hev,hhv,hesv]

Measured on branch ecms-targets against 4c0d76d (shared 2-core machine, noisy):
charge sustaining, HEV 12/17 within 0.005 SOC (worst +0.0099, CCBC x4) -> 17/17
(worst -0.0049, wvu_suburban), HHV 17/17 within 2 bar both (worst -1.17 bar); CCBC
ECMS fuel, HEV 21.59 (+1.7 %, its +0.0094 SOC credited) -> 21.85 (+2.9 %), HHV 23.13
unchanged; ECMS / rule-based single pass, HEV 2.99 -> 2.2-3.1 here (alternately with
the old code, medians of 9: 2.93 / 2.96 / 3.20 / 3.22 / 4.01 -> 2.74 / 2.27 / 2.76 /
2.85 / 3.10), HHV 14.8 -> 7.5 (alternately: 13.7 / 13.8 -> 7.1 / 7.0): the HHV's
target of 3 is not met (each of the ~280 traction intervals of the CCBC whose gas
volume differs from the one before is evaluated anew, about 0.1-0.2 ms of numpy calls
each), and the HEV's only just.

HHV ECMS sped up on branch hhv-ecms-speed against 3c29856, every result the same bit for
bit (the ECMS runs of the HEV and the HHV on the 16 bundled cycles, single pass and default,
every array and the summary; the DP runs of both on the CCBC and the Manhattan cycle).
Measured with the old and the new code in alternating processes, process time, medians of 9
runs each, the 2 cores shared with other sessions: CCBC ECMS / rule-based single pass
6.69 / 6.96 / 6.24 -> 4.38 / 4.44 / 4.30 (ECMS 90 -> 57 ms, rule-based 13 ms), default run
(the accumulator's cyclic steady state) 6.38 / 6.01 / 5.91 -> 4.25 / 4.18 / 4.20 (168-200 ->
113-115 ms); HEV unchanged (single pass 2.39 / 2.49 / 2.58 -> 2.46 / 2.38 / 2.23).  What it
took: a gas volume met for the first time has its one interval evaluated alone
(``ParallelStepModel.traction_interval_from``: the interval's terms as floats, each
candidate's motoring or pumping branch one formula on gathered arrays, about 100 array
operations instead of 150 and 0.06 ms instead of 0.13), a block of rows only where the same
volume comes again (54 of the 328 evaluations); a start's costs worked out only where they
could change the choice (95 of the 174 steps after a stopped engine); the crank's flow with
one motoring torque; the machine's cap only where no candidate is feasible.  The target of 3
is still not met.  Where the ECMS's ~4.3 rule-based runs go (each part's calls answered from a
memo, rule-based = 1): the chain itself (loop, drives, forward check, ``prepare``) 1.1, the
274 one-interval evaluations 1.4-1.7, the 54 blocks 0.6-0.7, the 79 start evaluations 0.2-0.4,
the per-step weighing (equivalence factor, costs, the cheapest) 0.6-0.8: nearly all of it
numpy's overhead per call (~0.5 us) on arrays of 27 candidates; only fewer evaluations or
compiled code would take it below 3.

HHV ECMS's default run on branch hhv-speed against 19ff6fa, every result the same bit for bit
(the 68 ECMS runs of the HEV and the HHV on the 16 bundled cycles and the CCBC x4, single pass
and default, every array hashed; the HEV's and the HHV's DP on the CCBC).  The HHV's ECMS has no
memory of the run (no integral term, no learned returns), so its choice is a function of the
step's inputs and the gas volume, and the runs of the cyclic steady state's search, from 250 bar
and then from where that run ended (274.2 bar), join where the accumulator first fills (interval
530 of 1314): the strategy keeps its last trace's table and choices (``Ecms.kept``, as the HESV
DP keeps its plans), and the second run weighs only its first 530 intervals (28.5 ms against the
first's 57, the chain's 13.5 of it).  (The branch also gathered a block's candidate
coefficients in a third array form of the P/M's formulas, ``apply_rows_from``, about 175 -> 155 us
a block, about 1 ms a run: not merged, a third copy of that physics for 2 % of a run; the figures
below include it, so the single pass on main is about 1 ms slower; on main after the merge,
the same A/B script against 802ad71, medians of 9 pairs: single pass 4.38 -> 4.61, default run
4.23 -> 3.00.)  Old and new code in alternating
processes, each process 9 (default) and 15 (single) ECMS / rule-based pairs, process time, the
minimum of each (the 2 cores shared with other sessions, load 2.5-3): default run 4.25 / 4.29 /
4.41 / 4.35 / 4.26 -> 3.28 / 3.26 / 3.23 / 2.91 / 3.20 (ECMS 110-114 -> 84-87 ms, rule-based
25-27 ms; the 2.91 a loaded process, its rule-based 57 ms); single pass 4.48 / 4.39 / 4.35 /
4.39 / 4.43 -> 4.58 / 4.55 / 4.51 / 4.52 / 4.55 (ECMS 55-57 -> 56-59 ms: keeping the choices
costs about what the blocks save).  The target of 3 is not met, by about 6 ms of the default
run: the first run's evaluations (274 intervals alone, ~65 us each; 54 blocks, ~230 us) and its
weighing are as before.  The timing rows below run each ECMS run with a fresh strategy
(``fresh``): one kept from the repeat before would weigh nothing again.  Not taken: tabulating
the candidates in ``prepare`` over a grid of gas volumes per traction row (an estimate): 16
volumes of the CCBC's 621 rows (268k candidates; ``traction_from`` of all rows from each volume)
took 34 ms, about as much as the evaluations it would replace.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import median_time, repeated_cycle  # noqa: E402

BUSES = ("hev", "hhv")
PLANETARY = ("hesv",)          # two storages: its ECMS, and its DP over SOC x pressure
FUEL_CYCLES = ("ccbc", "manhattan_bus", "orange_county_bus")


def end_change(result, graph):
    if graph.powertrain == "planetary_hybrid":
        # (SOC, bar): the battery's and the accumulator's
        return (round(float(result.soc[-1] - result.soc[0]), 5),
                round(float(result.pressure[-1] - result.pressure[0]) / 1e5, 3))
    storage = graph.machine_paths()[0].source.storage
    level = result.storages[storage].level
    d = float(level[-1] - level[0])
    return d if graph.strategy.level_kind == "soc" else d / 1e5


def sustaining(names, reps):
    from hesbus_cli import bundled
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.strategy_files import with_strategy
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run

    out = {}
    for bus in names:
        g = with_strategy(load_vehicle(bus), "ecms")
        if g.powertrain == "planetary_hybrid":
            unit, limit = ("soc", "bar"), (0.005, 2.0)
        else:
            unit, limit = ("soc", 0.005) if g.strategy.level_kind == "soc" else ("bar", 2.0)
        rows = {}
        cycles = [(c, load_cycle(c)) for c in bundled.names("cycles")]
        cycles.append(("ccbc_x4", repeated_cycle(load_cycle("ccbc"), reps)))
        for name, cyc in cycles:
            try:
                r = run(g, cyc)
                d = end_change(r, g)
                rows[name] = d if isinstance(d, tuple) else round(d, 5)
            except Exception as exc:          # a failure is reported, not left out
                rows[name] = f"{type(exc).__name__}: {exc}"
        if isinstance(limit, tuple):
            pairs = [v for v in rows.values() if isinstance(v, tuple)]
            out[bus] = {"unit": unit, "limit": limit, "end_less_start": rows,
                        "within": sum(1 for a, b in pairs if abs(a) <= limit[0] and abs(b) <= limit[1]),
                        "cycles": len(rows), "worst": [max((abs(v[i]) for v in pairs), default=None)
                                                       for i in (0, 1)]}
            continue
        numeric = [abs(v) for v in rows.values() if isinstance(v, float)]
        out[bus] = {"unit": unit, "limit": limit, "end_less_start": rows,
                    "within": sum(1 for v in numeric if v <= limit), "cycles": len(rows),
                    "worst": max(numeric) if numeric else None}
    return out


def fuels(names, cycles):
    from hesbus_cli.analyses.optimize import optimize
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle

    out = {}
    for bus in names:
        g = load_vehicle(bus)
        out[bus] = {}
        for c in cycles:
            doc, _ = optimize(g, load_cycle(c))
            out[bus][c] = {k: (round(doc[k], 3) if isinstance(doc[k], float) else doc[k]) for k in
                           ("fuel_l_per_100km", "replay_fuel_l_per_100km", "rule_based_fuel_l_per_100km",
                            "ecms_fuel_l_per_100km", "rule_based_gap_pct", "ecms_gap_pct", "sweep_runtime_s",
                            "runtime_s")}
            out[bus][c]["trace"] = doc["trace"]
    return out


def fresh(strategy):
    """The strategy without what it kept of runs before (``Ecms.kept``)."""
    import dataclasses

    return dataclasses.replace(strategy, kept={}) if hasattr(strategy, "kept") else strategy


def timing(names, repeats):
    import dataclasses

    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.strategy_files import load_strategy, with_strategy
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run

    ccbc = load_cycle("ccbc")
    out = {}
    for bus in names:
        g = load_vehicle(bus)
        e = with_strategy(g, "ecms")
        row = {}
        for label, balance in (("single_pass", False), ("default", None)):
            rule = median_time(lambda: run(g, ccbc, balance=balance), repeats, warm=1)
            # each run with a strategy of its own, as in a fresh process: an accumulator's ECMS
            # keeps the choices of its runs of a trace (``Ecms.kept``), so a run repeated with the
            # same strategy would weigh nothing again
            ecms = median_time(lambda: run(e, ccbc, balance=balance, strategy=fresh(e.strategy)), repeats, warm=1)
            row[label] = {"rule_based_ms": round(rule * 1e3, 2), "ecms_ms": round(ecms * 1e3, 2),
                          "ratio": round(ecms / rule, 2)}
        dp = load_strategy("dp", g)
        if g.powertrain == "planetary_hybrid":
            # from the rule-based run's cyclic start, as ``hesbus optimize`` plans
            start = float(run(g, ccbc).pressure[0])
            sweeps = [dataclasses.replace(dp, plans={}).prepare(ccbc, {"accumulator": start}).plan.runtime_s
                      for _ in range(max(1, repeats // 2))]
            row["dp_sweep_s"] = round(statistics.median(sweeps), 3)
            row["dp_grid"] = {"soc": dp.soc_grid, "pressure": dp.pressure_grid, "split_speeds": dp.split_candidates}
            out[bus] = row
            continue
        levels = None
        if bus == "hhv":
            start = run(g, ccbc).storages[g.machine_paths()[0].source.storage].level[0]
            levels = {g.machine_paths()[0].source.storage: float(start)}
        sweeps = [dataclasses.replace(dp).prepare(ccbc, levels).plan.runtime_s for _ in range(max(1, repeats // 2))]
        row["dp_sweep_s"] = round(statistics.median(sweeps), 3)
        row["dp_grid"] = dp.grid
        out[bus] = row
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="the timing only")
    ap.add_argument("--fuel", action="store_true", help="the fuel table only")
    ap.add_argument("--buses", default=",".join(BUSES + PLANETARY), help="comma-separated (default: all)")
    a = ap.parse_args()
    buses = tuple(a.buses.split(","))
    if a.fuel:
        print(json.dumps({"fuel_l_per_100km": fuels(buses, FUEL_CYCLES)}, indent=2))
        return
    result = {"timing_ccbc": timing(buses, a.repeats)}
    if not a.quick:
        result["ecms_charge_sustaining"] = sustaining(buses, 4)
        result["fuel_l_per_100km"] = fuels(buses, FUEL_CYCLES)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
