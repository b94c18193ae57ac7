"""The HESV with its adaptive ECMS (``--strategy ecms``): CPU time of one single pass
(``balance=False``) and of the default run (the accumulator in cyclic steady state) on the
arterial, commuter and CCBC cycles, with the forward check's cheap feasibility test
(``SynergyEcms.traction_possible``) and, with ``--before``, without it (the step run at every
candidate end speed the search looks at, as before the test existed).  Both give the same
runs bit for bit (``tests/test_hesv_ecms_forward_check.py``).  Prints one JSON document.

    python benchmarks/bench_hesv_ecms.py [--before] [--single-only] [CYCLE ...]

Measured 2026-12-17 on this 2-core machine, shared with other jobs (CPU seconds, process time,
one run each; the figures vary by some 10-30 % with the load), before (a1115be) and after
(31f29e0) the test; the runs bit for bit the same:

| run                   | before | after | corrections / runs of the cyclic search    |
|-----------------------|--------|-------|--------------------------------------------|
| arterial single pass  | 1.52   | 0.49  | 38 corrections                             |
| commuter single pass  | 11.43  | 1.02  | 121 corrections                            |
| CCBC single pass      | 0.87   | 0.74  | none (the test is never asked)             |
| arterial default run  | 25.40  | 7.84  | 16 runs, not converged (g jumps -33 bar)   |
| commuter default run  | 199.80 | 13.69 | 12 runs, not converged (g jumps -40 bar)   |
| CCBC default run      | 2.50   | 1.94  | 2 runs, converged at 320 bar               |

(The brief's figures, 5 s and 89 s for the arterial, 210 s for the commuter, were taken on a
more loaded machine.)  Of the arterial single pass's forward check, the step ran 1910 times
before (every candidate from the top down to the first feasible one), 115 after.

Why the default runs take 16 and 12 runs (``balance.cyclic_accumulator``): the end pressure
jumps.  Arterial: g = p_end - p0 is +52.6 bar from 250 bar, and across 295.146 -> 295.171 bar it
falls from +17.5 to -15.9 bar: one interval (t = 273 s, 64 km/h) flips between parallel mode 2
and parallel mode 1 on the P/M and M/G, the P/M's second taking 33 bar that the last braking
does not give back (every other interval, the speed and the fuel within 0.1 % the same).  No
start in [125, 320] bar ends within 1 bar (a scan every 5 bar: g from +177 to +16 bar below
the jump, -13 to -17 above): the secant and bisection take 12 runs to close the bracket to
0.025 bar around the jump, then the 4 fixed-point runs alternate 285.7 -> 306.4 -> 290.9 ->
309.9 bar (driven again and again the bus would swing between two cycles).  Commuter: the same
at 272.41 -> 272.69 bar (+15.0 to -24.7 bar), 12 runs (the limit), the fixed point stopping
at once (it would repeat a start).  Neither a staircase nor the 1-bar tolerance: a jump in a
strategy decision.  Stopping the bisection once its bracket is narrower than the tolerance
would save 5 runs on the arterial with the same result, but it is not honest in general: on
denver_16th_st_mall_bus g steps +8.5 bar at 236.10 and -4.3 bar at 237.03 and the run between
(236.715 bar) balances within 0.32 bar, found only by that refinement (tried: it changed the
result there).
"""

from __future__ import annotations

import json
import sys
import time

CYCLES = ("arterial_sae_j1376", "commuter_sae_j1376", "ccbc")


def main(argv) -> dict:
    before = "--before" in argv
    single_only = "--single-only" in argv
    cycles = [a for a in argv if not a.startswith("--")] or list(CYCLES)
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.strategy_files import with_strategy
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run
    from hesbus_cli.strategies.synergy_ecms import SynergyEcms

    if before:
        SynergyEcms.traction_possible = None       # the forward check runs the step everywhere
    graph = with_strategy(load_vehicle("hesv"), "ecms")
    run(graph, load_cycle("ccbc"), balance=False)  # warm-up (imports, maps)
    rows = []
    for name in cycles:
        cycle = load_cycle(name)
        t0 = time.process_time()
        r = run(graph, cycle, balance=False)
        row = {"cycle": name, "single_pass_cpu_s": round(time.process_time() - t0, 3),
               "corrected_steps": r.corrected_steps}
        if not single_only:
            t0 = time.process_time()
            r = run(graph, cycle)
            rec = r.accumulator_cycle
            row.update(default_run_cpu_s=round(time.process_time() - t0, 3), cyclic_runs=rec["runs"],
                       cyclic_converged=rec["converged"], initial_pressure_bar=round(rec["initial_pressure_bar"], 4),
                       final_pressure_bar=round(rec["final_pressure_bar"], 4))
        rows.append(row)
    return {"benchmark": "hesv_ecms", "forward_check_test": not before, "runs": rows}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
