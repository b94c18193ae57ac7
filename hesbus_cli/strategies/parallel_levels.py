"""What every strategy of a parallel hybrid shares: the one machine beside the engine it
drives (checked against the vehicle), its storage's levels, and the choice of the
cheapest weighed candidate (the ECMS and dynamic programming)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from hesbus_cli.components.electric import ElectricMachine
from hesbus_cli.components.hydraulic import PumpMotor
from hesbus_cli.io.schema import Spec
from hesbus_cli.io.specs import Efficiency, NonNegative, Notes, StorageThreshold


class WindowSpec(Spec):
    """What the section of every optimising strategy of a parallel hybrid holds: its
    machine, its storage's window, and how many candidate torques it weighs."""

    machine: str
    machine_off_below: StorageThreshold
    regeneration_off_above: StorageThreshold
    regeneration_min_speed_kmh: NonNegative = 5.0
    candidates: int = Field(default=24, ge=4, le=400, description="machine torques weighed per interval, "
                            "besides the engine alone, the machine alone and the engine at full load")
    equivalent_fuel_conversion_efficiency: Efficiency
    notes: Notes = None


def the_machine(name: str, graph, doc, who: str):
    """The machine a parallel strategy names, checked: an electric machine or pump/motor of
    this vehicle and its only one beside the engine; returns (machine, "soc" or "pressure")."""
    where = ["strategy"]
    machine = graph.components.get(name)
    if not isinstance(machine, (ElectricMachine, PumpMotor)):
        machines = [n for n, c in graph.components.items() if isinstance(c, (ElectricMachine, PumpMotor))]
        raise doc.error(where + ["machine"], f"{name!r} is not an electric machine or pump/motor "
                        f"of this vehicle (machines: {', '.join(machines) or 'none'})")
    if len(graph.machine_paths()) != 1:
        raise doc.error(where, f"{who} drives one machine beside the engine; this vehicle has "
                        f"{len(graph.machine_paths())}")
    return machine, ("soc" if isinstance(machine, ElectricMachine) else "pressure")


def refuse_accessories_on_accumulator(kind: str, graph, doc, who: str):
    """An accumulator cannot power the accessories, so with accessories the engine never
    stops (``engine_runs``); the optimising strategies' step model assumes it may: refused."""
    if kind == "pressure" and graph.chassis.accessory_power_w > 0:
        raise doc.error(["strategy", "type"], f"{who}: the accumulator cannot power the accessories "
                        f"({graph.chassis.accessory_power_w / 1000:g} kW), so the engine never stops, which this "
                        "strategy's step model does not count yet; use the rule-based strategy, or no accessories")


def check_level_kind(spec, keys, kind: str, doc):
    """Each storage level the section gives (``keys``) in the storage's own kind."""
    for key in keys:
        th = getattr(spec, key)
        if th is not None and (kind == "soc") != (th.soc is not None):
            raise doc.error(["strategy", key], f"the machine's storage is a "
                            f"{'battery' if kind == 'soc' else 'hydraulic accumulator'}: give "
                            f"{'soc' if kind == 'soc' else 'pressure_bar'}")


def cheapest(cost, ok, t_e, t_mw, demand: float, engine_cap: float, machine_cap) -> tuple:
    """(engine share, machine share) of the feasible candidate of least cost; where none is
    feasible, the engine as far as it can and the machine the rest (the run's forward
    check then lowers the speed if even that falls short).  ``machine_cap``: the machine's
    largest wheel torque, or a function giving it (asked only where nothing is feasible)."""
    cost = np.where(ok, cost, np.inf)
    j = cost.argmin()                   # the method: a per-step hot path
    if not math.isfinite(cost[j]):
        te = min(demand, engine_cap)
        return te, min(demand - te, machine_cap() if callable(machine_cap) else machine_cap)
    return float(t_e[j]), float(t_mw[j])


@dataclass(frozen=True)
class StorageLevels:
    """An optimising strategy's machine and storage window (``WindowSpec``, in SI: levels
    as SOC or Pa, speed m/s), and the calls of a parallel hybrid's runs
    (``ParallelHybrid.strategy_calls``) it answers from them alone."""

    machine: str
    machine_off_below: float          # storage level (SOC [-] or pressure [Pa])
    regeneration_off_above: float
    regeneration_min_speed: float     # m/s
    candidates: int
    equivalent_fuel_conversion_efficiency: float
    level_kind: str                   # "soc" or "pressure"

    def machine_may_drive(self, level) -> bool:
        """The machine drives while its storage is above ``machine_off_below``."""
        return level > self.machine_off_below

    def engine_runs(self, needed: bool, level, accessory_power_w: float, electric: bool) -> bool:
        """Where the split gives the engine work, and where the accessories need it (an
        accumulator cannot power them; a battery not at or below machine_off_below)."""
        return needed or (accessory_power_w > 0 and (not electric or level <= self.machine_off_below))

    def regeneration_allowed(self, speed, level) -> bool:
        return speed >= self.regeneration_min_speed and level < self.regeneration_off_above
