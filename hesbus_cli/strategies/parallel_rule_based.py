"""Rule-based torque split of a parallel hybrid (paper Sections 5.1 and 5.2).

One rule set serves the HEV and the HHV; only the thresholds differ, and they
come from the vehicle file:

traction (wheel torque wanted > 0):
  - below ``machine_first_below`` (v0; every speed when omitted) the machine
    drives first and the engine adds what the machine cannot give;
  - above it, the machine drives alone while the demand power is below
    ``machine_alone_below`` (P0), otherwise the engine drives and the machine
    assists above the engine's limit;
  - the machine is off while its storage is below ``machine_off_below``
    (SOC, or p1 for an accumulator).
braking (< 0):
  - the machine regenerates as much as it and its storage can take, the
    friction brake does the rest; regeneration is off below
    ``regeneration_min_speed`` (5 km/h) and above ``regeneration_off_above``
    (a full battery, or p_h).
the engine stops whenever the rules give it nothing to do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar, Literal, Optional

from pydantic import Field

from hesbus_cli.io.schema import Spec
from hesbus_cli.strategies.parallel_levels import check_level_kind, the_machine
from hesbus_cli.io.specs import (
    BalanceSpec,
    Efficiency,
    NonNegative,
    Notes,
    StorageThreshold,
    check_balance_thresholds,
)


# ---------------------------------------------------------------- its file schema
class ParallelStrategySpec(Spec):
    """Rule-based torque split of a parallel hybrid (paper Sections 5.1 and 5.2)."""

    type: Literal["parallel_rule_based"]
    machine: str
    machine_first_below_kmh: Optional[NonNegative] = Field(
        default=None, description="v0: below it the machine drives first and the engine tops up; "
                                  "omitted: at every speed")
    machine_alone_below_kw: Optional[NonNegative] = Field(
        default=None, description="P0: in high-speed conditions the machine drives alone while the demand "
                                  "power is below it")
    machine_alone_above_kmh: NonNegative = Field(
        default=0.0, description="where high-speed conditions begin, for the P0 rule (Section 5.2); 0: above v0")
    machine_off_below: StorageThreshold
    regeneration_off_above: StorageThreshold
    regeneration_min_speed_kmh: NonNegative = 5.0
    stop_engine_when_not_needed: bool = True
    equivalent_fuel_conversion_efficiency: Efficiency
    balance: Optional[BalanceSpec] = None
    notes: Notes = None


@dataclass(frozen=True)
class ParallelRuleBased:
    type: ClassVar[str] = "parallel_rule_based"
    powertrains: ClassVar[tuple] = ("parallel_hybrid",)
    Spec: ClassVar[type] = ParallelStrategySpec
    needs_step_model: ClassVar[bool] = False     # its rules need no candidates weighed

    machine: str
    machine_first_below: float        # m/s; math.inf: at every speed
    machine_alone_below: float        # W; 0: never
    machine_off_below: float          # storage level (SOC [-] or pressure [Pa])
    regeneration_off_above: float     # storage level
    regeneration_min_speed: float     # m/s
    stop_engine_when_not_needed: bool
    equivalent_fuel_conversion_efficiency: float
    level_kind: str                   # "soc" or "pressure"
    machine_alone_above: float = 0.0  # m/s; the P0 rule applies above this speed (and above v0)
    balance: object = None            # BalanceSpec or None

    def with_threshold(self, name: str, value: float) -> "ParallelRuleBased":
        """A copy with one threshold changed (values in the file's units)."""
        if name == "machine_first_below_kmh":
            return replace(self, machine_first_below=value / 3.6)
        if name == "machine_alone_below_kw":
            return replace(self, machine_alone_below=value * 1000.0)
        raise KeyError(name)

    def threshold_value(self, name: str) -> float:
        if name == "machine_first_below_kmh":
            return self.machine_first_below * 3.6
        if name == "machine_alone_below_kw":
            return self.machine_alone_below / 1000.0
        raise KeyError(name)

    def split_traction(self, speed, demand, wheel_speed, engine_cap, machine_cap, machine_ok):
        """(engine share, machine share) of a positive wheel torque demand."""
        if not machine_ok:
            machine_cap = 0.0
        if speed < self.machine_first_below or (speed >= self.machine_alone_above
                                                and demand * wheel_speed < self.machine_alone_below):
            t_m = min(demand, machine_cap)
            return demand - t_m, t_m
        t_e = min(demand, engine_cap)
        return t_e, min(demand - t_e, machine_cap)

    @classmethod
    def build(cls, spec: ParallelStrategySpec, graph, doc) -> "ParallelRuleBased":
        """The strategy from its file section, checked against the vehicle's graph."""
        where = ["strategy"]
        _, kind = the_machine(spec.machine, graph, doc, "parallel_rule_based")
        check_level_kind(spec, ("machine_off_below", "regeneration_off_above"), kind, doc)
        strat = from_spec(spec, kind)
        if strat.machine_off_below >= strat.regeneration_off_above:
            raise doc.error(where + ["machine_off_below"],
                            "machine_off_below must be below regeneration_off_above")
        check_balance_thresholds(spec.balance, ("machine_first_below_kmh", "machine_alone_below_kw"),
                                 "a parallel strategy", doc)
        if spec.balance is not None and spec.balance.threshold == "machine_first_below_kmh" \
                and spec.machine_first_below_kmh is None:
            raise doc.error(where + ["balance", "threshold"],
                            "balancing on machine_first_below_kmh needs that threshold in the strategy")
        return strat

    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: the vehicle's level."""
        return level

    def prepare(self, cycle, initial_levels: dict | None = None) -> "ParallelRuleBased":
        return self

    def machine_may_drive(self, level) -> bool:
        """The machine drives while its storage is above ``machine_off_below``."""
        return level > self.machine_off_below

    def engine_runs(self, needed: bool, level, accessory_power_w: float, electric: bool) -> bool:
        """Whether the engine runs this step: where the split gives it work, always unless
        the file lets it stop, and where the accessories need it (an accumulator cannot
        power them, and a battery not at or below the strategy's lowest charge)."""
        return (needed or not self.stop_engine_when_not_needed
                or (accessory_power_w > 0 and (not electric or level <= self.machine_off_below)))

    def regeneration_allowed(self, speed, level) -> bool:
        return speed >= self.regeneration_min_speed and level < self.regeneration_off_above


def from_spec(spec, level_kind: str) -> ParallelRuleBased:
    def level(th):
        if level_kind == "soc":
            return th.soc
        return th.pressure_bar * 1e5
    v0 = spec.machine_first_below_kmh
    p0 = spec.machine_alone_below_kw
    return ParallelRuleBased(
        machine=spec.machine,
        machine_first_below=math.inf if v0 is None else v0 / 3.6,
        machine_alone_below=0.0 if p0 is None else p0 * 1000.0,
        machine_alone_above=spec.machine_alone_above_kmh / 3.6,
        machine_off_below=level(spec.machine_off_below),
        regeneration_off_above=level(spec.regeneration_off_above),
        regeneration_min_speed=spec.regeneration_min_speed_kmh / 3.6,
        stop_engine_when_not_needed=spec.stop_engine_when_not_needed,
        equivalent_fuel_conversion_efficiency=spec.equivalent_fuel_conversion_efficiency,
        level_kind=level_kind,
        balance=spec.balance,
    )
