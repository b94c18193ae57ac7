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

Two powertrain models implement those three steps, both built from the model
graph and its mode kinematics: ``chain.ChainRun`` for buses whose sources
each reach the wheels along a chain of elements (the TV, the HEV, the HHV:
the modes are the gears and the machine alone), and
``planetary.PlanetaryRun`` for buses with planetary sets, clutches and
brakes (the HESV: the modes are the vehicle file's).  A strategy that carries
no state (the TV's: no storage) lets ``ChainRun`` evaluate a whole stretch of
intervals at once on arrays; the others go interval by interval.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from hesbus_cli.errors import SimulationError
from hesbus_cli.simulation.forward_check import highest_reachable_speed

STANDSTILL = "standstill"


class PowertrainRun(Protocol):
    """One run of one powertrain over one cycle (see the module docstring)."""

    v: np.ndarray                 # speed at each sample [m/s]; the engine lowers it where needed
    candidates: int               # end speeds tried per correction

    def run_from(self, k: int) -> int | None:
        """Evaluate intervals k, k+1, ... in order; the index of the first one that
        cannot be delivered, or None when the cycle is done."""

    def feasible_at(self, k: int, end_speeds: np.ndarray) -> list:
        """Whether interval k could end at each of these speeds, from its state."""

    def cannot_follow(self, k: int) -> str:
        """The message where not even a coast-down can be delivered."""

    def result(self, corrected_steps: int):
        """The run's result."""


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
        best = highest_reachable_speed(lambda cand: run.feasible_at(bad, cand), target, run.candidates)
        if best is None:
            raise SimulationError(run.cannot_follow(bad))
        run.v[bad + 1] = best
        k = last = bad
    return run.result(corrected)


def powertrain_run(graph, cycle, strategy=None, initial_level=None) -> PowertrainRun:
    """The powertrain model of a graph: planetary where it has modes declared over
    planetary sets, clutches and brakes; a chain of elements otherwise.
    ``initial_level``: the SOC of a battery, or the pressure of a chain hybrid's accumulator."""
    if graph.powertrain == "planetary_hybrid":
        from hesbus_cli.simulation.planetary import PlanetaryRun
        return PlanetaryRun(graph, cycle, strategy=strategy, initial_soc=initial_level)
    from hesbus_cli.simulation.chain import ChainRun
    return ChainRun(graph, cycle, strategy=strategy, initial_level=initial_level)


def mode_time_s(modes, dt) -> dict:
    """Seconds spent in each mode, in order of first use."""
    out: dict = {}
    for m, d in zip(modes, np.asarray(dt).tolist()):
        out[m] = out.get(m, 0.0) + d
    return out


def mode_switches(modes) -> int:
    return sum(1 for a, b in zip(modes, modes[1:]) if a != b)
