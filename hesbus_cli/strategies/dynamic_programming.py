"""Dynamic programming: the fuel optimum of a parallel hybrid over a whole cycle, as a strategy.

The benchmark every causal strategy is measured against (Sundström and Guzzella,
"A generic dynamic programming Matlab function", IEEE CCA 2009; Bellman's
principle): with the whole cycle known, the least fuel that brings the storage
back to where it started.

- States: the storage level on a grid (SOC for a battery, the gas volume for
  an accumulator, spaced evenly in pressure over the strategy's window), and
  whether the engine ran in the interval before (a start costs what
  ``simulation.starts`` says).
- Controls of a traction interval: the machine's shaft torque, on the same
  candidates the ECMS weighs (``parallel_step.candidate_torques``: from the
  largest generating torque, the engine charging the storage, to the largest
  driving one, the engine alone, the machine alone, the engine at full load with
  the machine giving the rest); the engine gives the
  rest through the gear the gearbox's schedule chooses (the gear is the
  gearbox's, not a control: the transmission's own schedule, as in every run).
  A braking interval's control is how much the machine regenerates.
- The step model is the run's own (``parallel_step.ParallelStepModel`` on the
  cycle's trace, ``hybrid.trace_intervals``), evaluated on arrays: every grid
  state against every candidate, interval by interval backwards.
- Where no control can follow the trace from a state (the bus is slower than
  the cycle asks: the run's forward check lowers its speed there), the engine
  gives what it can alone and the storage is left as it is.
- The end level must not fall below the start level: the stored energy it is
  short of its start is priced at ``END_PRICE`` (20) times its fuel energy, far
  above what making it with the engine costs (about 2.5 times), so the optimum
  ends where it began (within a grid cell), or above it where regeneration the
  bus cannot avoid puts it.  (A penalty linear in the shortfall, not an infinite
  wall: interpolated between grid states, a wall creeps back one cell per step
  and forbids every excursion below the start.)

``prepare`` runs the backward sweep and keeps the cost-to-go of every interval;
the run then takes, at each step from the state it is really in, the control
that minimises fuel now plus the cost-to-go after it (the Bellman choice), so
the optimum is replayed through the same ``simulate`` as every other strategy
and the forward check still applies.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal, Optional

import numpy as np
from pydantic import Field

from hesbus_cli.errors import SimulationError
from hesbus_cli.io.specs import StorageThreshold
from hesbus_cli.simulation.hybrid import trace_intervals
from hesbus_cli.simulation.parallel_step import candidate_torques
from hesbus_cli.strategies.parallel_levels import (StorageLevels, WindowSpec, check_level_kind, cheapest,
                                                   refuse_accessories_on_accumulator, the_machine)

BIG = 1e15          # the cost-to-go of a state no control can leave within the limits [kg]
INFEASIBLE_KG = 1e13  # a plan's fuel at or above this: no feasible sequence from the start
END_PRICE = 20.0    # fuel energy per unit of stored energy the end level is short of its start


class DynamicProgrammingSpec(WindowSpec):
    """The fuel optimum over the whole cycle (dynamic programming) for a parallel hybrid."""

    type: Literal["dynamic_programming"]
    grid: int = Field(default=201, ge=5, le=5001, description="storage levels on the grid")
    grid_half_width: Optional[StorageThreshold] = Field(
        default=None, description="the grid spans the start level ± this, within the window (a finer grid "
                                  "for the same levels); omitted: the whole window")


@dataclass(frozen=True)
class DynamicProgramming(StorageLevels):
    type: ClassVar[str] = "dynamic_programming"
    powertrains: ClassVar[tuple] = ("parallel_hybrid",)
    Spec: ClassVar[type] = DynamicProgrammingSpec
    needs_step_model: ClassVar[bool] = True

    grid: int
    band: float | None = None         # the grid spans the start level ± this (within the window); None: the window
    balance: object = None
    graph: object = field(default=None, repr=False, compare=False)
    plan: object = field(default=None, repr=False, compare=False)     # ``Plan`` after prepare

    @classmethod
    def build(cls, spec: DynamicProgrammingSpec, graph, doc) -> "DynamicProgramming":
        where = ["strategy"]
        _, kind = the_machine(spec.machine, graph, doc, "dynamic_programming")
        refuse_accessories_on_accumulator(kind, graph, doc, "dynamic_programming")
        check_level_kind(spec, ("machine_off_below", "regeneration_off_above", "grid_half_width"), kind, doc)
        level = (lambda th: th.soc) if kind == "soc" else (lambda th: th.pressure_bar * 1e5)
        lo, hi = level(spec.machine_off_below), level(spec.regeneration_off_above)
        if lo >= hi:
            raise doc.error(where + ["machine_off_below"], "machine_off_below must be below regeneration_off_above")
        if spec.grid_half_width is not None and level(spec.grid_half_width) <= 0:
            raise doc.error(where + ["grid_half_width"], "the grid's half width must be above 0 (a grid of one "
                            "level could not move the storage)")
        return cls(machine=spec.machine, grid=spec.grid, candidates=spec.candidates, machine_off_below=lo,
                   regeneration_off_above=hi, regeneration_min_speed=spec.regeneration_min_speed_kmh / 3.6,
                   equivalent_fuel_conversion_efficiency=spec.equivalent_fuel_conversion_efficiency,
                   level_kind=kind, graph=graph,
                   band=None if spec.grid_half_width is None else level(spec.grid_half_width))

    # ------------------------------------------------------------------ planning
    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: the middle of
        the window (the bottom of it, where the machine may not drive, may not launch the
        bus).  The optimum ends at or above its start, an accumulator's surplus unpriced,
        so the search moves the start up to where it ends; the optimum found depends on
        that start (``hesbus optimize`` states the start it used)."""
        return 0.5 * (self.machine_off_below + self.regeneration_off_above) if self.level_kind == "pressure" else level

    def prepare(self, cycle, initial_levels: dict | None = None) -> "DynamicProgramming":
        """The backward sweep over ``cycle`` from the storage's initial level (the
        vehicle's, unless ``initial_levels`` names it); the strategy that replays it."""
        graph = self.graph
        storage = graph.machine_paths()[0].source.storage
        level0 = (initial_levels or {}).get(storage, graph.initial_levels[storage])
        plan = backward_sweep(self, cycle, level0)
        if plan.fuel_kg >= INFEASIBLE_KG:
            unit = f"SOC {level0:.3f}" if self.level_kind == "soc" else f"{level0 / 1e5:.1f} bar"
            raise SimulationError(f"{graph.name} on {cycle.name}: from {unit} no sequence of controls follows the "
                                  "cycle within the storage's window (the engine alone cannot launch the bus where "
                                  "the machine may not drive); start the storage higher")
        return replace(self, plan=plan)

    # ------------------------------------------------------------------ what the runs ask
    def split_traction(self, speed, demand, wheel_speed, engine_cap, machine_cap, machine_ok, step=None):
        """The Bellman choice at the run's own state: fuel now plus the cost-to-go after."""
        plan = self.plan
        t_m = step.candidates(self.candidates)
        # with a start where the engine was stopped (the crank drawn from the storage, or fuel)
        fuel, state_new, ok, t_mw, t_e, on, start_fuel = step.evaluate(t_m)
        level = step.model.drive.level_of(step.state)
        ok = ok & (machine_ok | (t_m <= 0)) & (self.regeneration_allowed(speed, level) | (t_m >= 0))
        cost = fuel * step.dt + start_fuel + plan.cost_to_go(step.i + 1, state_new, on)
        # where nothing can follow the trace, the engine alone as the sweep assumed (the run's
        # forward check then lowers the speed)
        return cheapest(cost, ok, t_e, t_mw, demand, engine_cap, 0.0)


@dataclass
class Plan:
    """The backward sweep's result: the grid and the cost-to-go J[i, engine_on, k] [kg of
    fuel] from interval i on, at grid state k, having run the engine (1) or not (0) in
    interval i - 1."""

    states: np.ndarray          # grid of storage states (SOC, or gas volume m³), increasing
    levels: np.ndarray          # their levels (SOC, or pressure Pa)
    cost: np.ndarray            # (intervals + 1, 2, grid)
    level0: float
    state0: float
    fuel_kg: float              # the optimum from the initial state
    runtime_s: float

    def cost_to_go(self, i: int, state_new, on):
        """J[i] at the states after a step, for the engine's state in it (linear in the state)."""
        j_on = np.interp(state_new, self.states, self.cost[i, 1], left=BIG, right=BIG)
        j_off = np.interp(state_new, self.states, self.cost[i, 0], left=BIG, right=BIG)
        return np.where(on, j_on, j_off)



def state_grid(strategy, drive, level0: float, n: int) -> tuple:
    """``n`` storage states over the strategy's window, the initial one a node."""
    lo, hi = strategy.machine_off_below, strategy.regeneration_off_above
    if strategy.level_kind == "soc":
        battery = drive.battery
        lo, hi = max(battery.soc_min, lo - 0.02), min(battery.soc_max, hi + 0.02)
    if strategy.band is not None:
        lo, hi = max(lo, level0 - strategy.band), min(hi, level0 + strategy.band)
    levels = np.linspace(lo, hi, n)
    k = int(np.argmin(np.abs(levels - level0)))
    levels[k] = level0
    levels = np.unique(levels)
    states = np.array([drive.state_of(x) for x in levels.tolist()])
    order = np.argsort(states)
    return states[order], levels[order], float(drive.state_of(level0))


def backward_sweep(strategy, cycle, level0: float) -> Plan:
    """The cost-to-go of every interval of ``cycle`` on the state grid, backwards."""
    import time

    t0 = time.perf_counter()
    graph = strategy.graph
    model, pre = trace_intervals(graph, cycle, strategy)
    drive = model.drive
    states, levels, state0 = state_grid(strategy, drive, level0, strategy.grid)
    n_int = len(pre["dt"])
    ng = len(states)
    # the end constraint, soft and linear in the shortfall (an infinite wall, interpolated,
    # would creep back one grid cell a step and forbid every excursion below the start):
    # stored energy short of the start's, priced at END_PRICE times its fuel energy
    e_states = model.stored_energy(states)
    e0 = float(model.stored_energy(state0))
    final = np.maximum(0.0, e0 - e_states) * END_PRICE / model.lhv
    cost = np.empty((n_int + 1, 2, ng))
    cost[n_int, 0] = cost[n_int, 1] = final
    col = {k: np.asarray(pre[k], dtype=float) for k in ("vm", "dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m",
                                                         "w_e", "te0", "te_slope")}
    acc_w = graph.chassis.accessory_power_w if drive.kind == "soc" else 0.0
    machine_ok = levels > strategy.machine_off_below
    regen_level_ok = levels < strategy.regeneration_off_above
    for i in range(n_int - 1, -1, -1):
        vm, dt, dem = col["vm"][i], col["dt"][i], col["t_wheel"][i]
        r_m, eta_m, w_m = col["r_m"][i], col["eta_m"][i], col["w_m"][i]
        nxt = cost[i + 1]
        if dem > 0 and vm > 0:
            lo, hi = drive.torque_range_array(w_m, states)
            t_m = candidate_torques(lo, hi, dem, col["cap_e"][i], r_m, eta_m, strategy.candidates)
            args = (states[:, None], dt, dem, col["cap_e"][i], r_m, eta_m, w_m, col["w_e"][i], col["te0"][i],
                    col["te_slope"][i], t_m)
            regen_ok = regen_level_ok & (vm >= strategy.regeneration_min_speed)
            allowed = (machine_ok[:, None] | (t_m <= 0)) & (regen_ok[:, None] | (t_m >= 0))
            # was on (1): no start; was off (0): a start where the engine runs
            for was, starting in ((1, False), (0, True)):
                fuel, s_new, ok, _, _, on, start_fuel = model.traction(*args, starting=starting)
                j_on = np.interp(s_new, states, nxt[1], left=BIG, right=BIG)
                j_off = np.interp(s_new, states, nxt[0], left=BIG, right=BIG)
                total = fuel * dt + start_fuel + np.where(on, j_on, j_off)
                c = np.where(ok & allowed, total, BIG)
                # where nothing can follow the trace (the bus is slower than the cycle there: the
                # run's forward check lowers its speed), the engine does what it can alone
                alone = strategy.candidates           # the engine-alone candidate (t_m = 0)
                cost[i, was] = np.minimum(np.where((ok & allowed).any(axis=1), c.min(axis=1), total[:, alone]), BIG)
            continue
        if dem < 0 and vm > 0 and w_m > 0:
            lo, _ = drive.torque_range_array(w_m, states)
            lo = np.maximum(lo, dem * eta_m / r_m)
            regen_ok = regen_level_ok & (vm >= strategy.regeneration_min_speed)
            lo = np.where(regen_ok, lo, 0.0)
            t_m = lo[:, None] * np.linspace(1.0, 0.0, strategy.candidates)
            s_new, ok, _ = model.braking(states[:, None], dt, dem, r_m, eta_m, w_m, t_m)
            # the run regenerates as much as it can (``hybrid.decide_interval``): the first
            # feasible candidate, the largest, not the cheapest
            first = np.argmax(ok, axis=1)
            rows = np.arange(ng)
            keep = np.zeros_like(ok)
            keep[rows, first] = ok[rows, first]
            ok = keep
        else:
            s_new, _, ok = drive.apply_array(w_m, np.zeros((ng, 1)), states[:, None], dt, acc_w)
        j_off = np.where(ok, np.interp(s_new, states, nxt[0], left=BIG, right=BIG), BIG).min(axis=1)
        # the engine is off in a braking or standing interval: it was off after it
        cost[i, 0] = cost[i, 1] = np.minimum(j_off, BIG)
    k0 = int(np.argmin(np.abs(states - state0)))
    fuel = float(cost[0, 1, k0])
    return Plan(states=states, levels=levels, cost=cost, level0=level0, state0=state0, fuel_kg=fuel,
                runtime_s=time.perf_counter() - t0)
