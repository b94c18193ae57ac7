"""The simulation engine: one time-stepping loop and one forward check for every bus.

Every powertrain runs the same way over a cycle's intervals (quasi-static,
backward from the wheels):

1. the powertrain evaluates intervals from ``k`` on, in order, until one it
   cannot deliver (``run_from``): its strategy picks the mode of each
   interval (a gear with the engine clutch engaged, the machine alone, a
   planetary mode of Table 1) and the share of each source, within what the
   mode's kinematics (from the model graph) and the storages allow;
2. where an interval cannot be delivered, the forward check asks the
   powertrain which end speeds it could reach from the same state
   (``feasible_at``) and lowers the interval's end speed to the highest one
   (``forward_check.highest_reachable_speed``); the cycle goes on from there
   and the result reports the speed error instead of pretending;
3. the powertrain assembles its result (``result``).

The loop imports no powertrain: each registered powertrain
(``simulation/powertrains/``) starts runs that provide those three steps
(``core.PowertrainRun``).  A strategy that carries no state (the TV's: no
storage) lets a run evaluate a whole stretch of intervals at once on arrays;
the others go interval by interval.
"""

from __future__ import annotations

from hesbus_cli.errors import SimulationError
from hesbus_cli.simulation.core import PowertrainRun
from hesbus_cli.simulation.forward_check import grid, highest_reachable_speed


def simulate(run: PowertrainRun):
    """Run a powertrain over its cycle with the forward check; its result."""
    k = 0
    corrected = 0
    last = None
    while True:
        bad = run.run_from(k)
        if bad is None:
            break
        if bad == last:
            # the end speed the check found deliverable is not when the interval is run:
            # the two disagree (a bug, not the bus); say so rather than loop
            raise SimulationError(f"{run.cannot_follow(bad)}: the forward check's end speed "
                                  f"{run.v[bad + 1] * 3.6:.2f} km/h was not deliverable when run")
        corrected += 1
        target = float(run.v[bad + 1])
        best = highest_reachable_speed(lambda cand: run.feasible_at(bad, cand), target, run.candidates,
                                       make_grid=getattr(run, "candidate_grid", grid))
        if best is None:
            raise SimulationError(run.cannot_follow(bad))
        run.v[bad + 1] = best
        k = last = bad
    return run.result(corrected)

