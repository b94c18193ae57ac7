#!/usr/bin/env python3
"""The forward dynamic simulation (issue 13), measured; printed as JSON.

Per bus that runs forward, on the CCBC at the default 10 ms step:
- in-process time of one forward run (median of ``--repeats`` after a warm-up;
  targets: TV <= 2 s, each hybrid <= 5 s, on the 2-core machine);
- its fuel (a diesel bus; equivalent fuel for a hybrid) or battery energy (a BEV)
  beside the backward method's single pass (the same strategy from the same storage
  levels), and the difference; for a hybrid also each method's default run
  (``default_runs``: charge balanced by the same search, the accumulator in cyclic steady
  state), the comparison the 2 % target is read on, with both runs' start and end levels;
- the largest and the rms speed-following error (target: below 1 km/h);
- the energy audit's residual (target: within 0.5 %) and the clutch's slip energy;
- what halving the step does to the fuel or energy (target: below 0.5 %);
- 0-40 km/h by the forward and by the backward method;
- for a hybrid, the engine's own fuel by both methods and the storages' levels at the
  start and the end of the forward run (the HESV has two: its battery and its accumulator).

Usage: python benchmarks/bench_forward.py [--repeats N] [--strategy NAME] [VEHICLE ...]
(``--strategy``: each bus with that bundled strategy, e.g. ``ecms`` or ``dp``, both methods alike;
a bus it does not apply to is reported as such)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_core import median_time  # noqa: E402


def figure(summary: dict):
    """The run's consumption figure: L/100 km of (equivalent) fuel, or kWh/km at the battery."""
    if summary.get("equivalent_fuel_l_per_100km") is not None:
        return "equivalent_fuel_l_per_100km", summary["equivalent_fuel_l_per_100km"]
    return "energy_kwh_per_km", summary["energy_kwh_per_km"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--strategy", help="a bundled strategy every bus runs with (default: each file's own)")
    ap.add_argument("vehicles", nargs="*", help="the bundled buses to measure (default: every one)")
    args = ap.parse_args()

    from hesbus_cli import bundled
    from hesbus_cli.analyses.fuel import summary
    from hesbus_cli.analyses.performance import forward_acceleration, performance
    from hesbus_cli.errors import InputError
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.strategy_files import with_strategy
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run, run_forward
    from hesbus_cli.simulation.powertrains import powertrain_of

    ccbc = load_cycle("ccbc")
    out = {"cycle": "ccbc", "dt_s": 0.01, "strategy": args.strategy, "targets": {"time_s": {"tv": 2.0, "hybrid": 5.0},
                                                      "fuel_difference_pct": 2.0, "max_speed_error_kmh": 1.0,
                                                      "audit_residual": 0.005, "half_step_change_pct": 0.5}}
    for name in args.vehicles or bundled.names("vehicles"):
        graph = load_vehicle(name)
        if args.strategy is not None:
            try:
                graph = with_strategy(graph, args.strategy)
            except InputError as exc:
                out[name] = {"strategy": f"not for this bus: {exc}"}
                continue
        if powertrain_of(graph).forward_plant() is None:
            out[name] = {"forward": "not built yet"}
            continue
        fwd = run_forward(graph, ccbc, dt_s=0.01)
        half = run_forward(graph, ccbc, dt_s=0.005)
        # the same strategy from the same storage levels: the backward single pass
        back = summary(run(graph, ccbc, balance=False))
        s, s_half = summary(fwd), summary(half)
        key, value = figure(s)
        t = median_time(lambda: run_forward(graph, ccbc, dt_s=0.01), args.repeats, warm=1)
        t40, _ = forward_acceleration(graph)
        out[name] = {
            "time_s": round(t, 3),
            "figure": key,
            "forward": round(value, 4),
            "backward": round(figure(back)[1], 4),
            "difference_pct": round(100 * (value / figure(back)[1] - 1), 3),
            "half_step_change_pct": round(100 * (figure(s_half)[1] / value - 1), 4),
            "max_speed_error_kmh": round(s["max_speed_error_kmh"], 3),
            "rms_speed_error_kmh": round(s["rms_speed_error_kmh"], 3),
            "energy_audit_error": s["energy_audit_error"],
            "clutch_slip_energy_kwh": round(s["clutch_slip_energy_kwh"], 4),
            "accel_0_40_s_forward": round(t40, 3),
            "accel_0_40_s_backward": round(performance(graph).accel_0_40_s, 3),
        }
        if s.get("engine_fuel_l_per_100km") is not None and key == "equivalent_fuel_l_per_100km":
            # a hybrid: the engine's own fuel beside, and every storage's level at the start and the end
            out[name]["engine_fuel_forward"] = round(s["engine_fuel_l_per_100km"], 4)
            out[name]["engine_fuel_backward"] = round(back["engine_fuel_l_per_100km"], 4)
            out[name]["levels_forward"] = {k: [round(float(t.level[0]), 4), round(float(t.level[-1]), 4)]
                                           for k, t in fwd.storages.items()}
        if graph.strategy is not None and graph.strategy.balance is not None or graph.storages and \
                powertrain_of(graph).cyclic_storage is not None:
            # each method's default run: charge balanced by the same search, the accumulator in cyclic
            # steady state (the forward search's every step a forward pass)
            b = run(graph, ccbc)
            t0 = time.perf_counter()
            f = run(graph, ccbc, method="forward", dt_s=0.01)
            t_f = time.perf_counter() - t0
            sb, sf = summary(b), summary(f)
            out[name]["default_runs"] = {
                "backward": round(figure(sb)[1], 4), "forward": round(figure(sf)[1], 4),
                "difference_pct": round(100 * (figure(sf)[1] / figure(sb)[1] - 1), 3),
                "engine_fuel_backward": round(sb["engine_fuel_l_per_100km"], 4),
                "engine_fuel_forward": round(sf["engine_fuel_l_per_100km"], 4),
                "balance_backward": b.balance, "balance_forward": f.balance,
                "forward_time_s": round(t_f, 1),
                "levels_backward": {k: [round(float(t.level[0]), 4), round(float(t.level[-1]), 4)]
                                    for k, t in b.storages.items()},
                "levels_forward": {k: [round(float(t.level[0]), 4), round(float(t.level[-1]), 4)]
                                   for k, t in f.storages.items()}}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
