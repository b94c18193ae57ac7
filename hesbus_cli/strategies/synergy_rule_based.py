"""Rule-based control of the hydraulic/electric synergy bus (paper Section 5.3).

The thresholds come from the vehicle file; the kinematics of each mode come
from the model graph (``graph.kinematics``), never from numbers typed here.

traction: below v1 the P/M and the M/G drive (parallel mode 1), the engine
  joins when they cannot give enough; between v1 and v2 the power split with
  the engine on its minimum-BSFC line; above v2 parallel mode 2 (engine first,
  M/G assist).  A speed hysteresis and a minimum dwell keep the mode from
  chattering.
braking: the P/M first (off above p_h), then the M/G, then the friction brake;
  regeneration 2 below a speed threshold, regeneration 1 above it; friction
  alone below 5 km/h.
standing: the engine charges the accumulator through the P/M while its
  pressure is below the parking threshold (Table 1's first parking row).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Annotated, ClassVar, Literal, Optional

from pydantic import Field, model_validator

from hesbus_cli.graph.kinematics import analyse_mode
from hesbus_cli.io.schema import Spec
from hesbus_cli.io.specs import (
    BalanceSpec,
    Efficiency,
    NonNegative,
    Notes,
    Positive,
    check_balance_thresholds,
)

KMH = 1 / 3.6
RPM = 3.141592653589793 / 30


# ---------------------------------------------------------------- its file schema
class SynergyModes(Spec):
    """Which declared mode plays each part of Section 5.3."""

    electric: str
    electric_with_engine: str
    power_split: str
    direct: str
    regeneration_low_speed: str
    regeneration_high_speed: str
    parking_charge: Optional[str] = None
    parking_battery_charge: Optional[str] = Field(
        default=None, description="standing, the engine charges the battery through the M/G (Section 2.5); a "
                                  "mode running the engine and the M/G that does not drive the wheels. Only a "
                                  "strategy that weighs candidates (synergy_ecms, synergy_dynamic_programming) "
                                  "decides when and how hard")


class SynergyStrategySpec(Spec):
    """Rule-based control of the hydraulic/electric synergy bus (paper Section 5.3)."""

    type: Literal["synergy_rule_based"]
    modes: SynergyModes
    electric_below_kmh: NonNegative            # v1
    parallel_2_above_kmh: Positive             # v2
    speed_hysteresis_kmh: NonNegative = 1.0
    min_mode_dwell_s: NonNegative = 2.0
    regeneration_1_above_kmh: Positive         # the speed threshold between regeneration 2 and 1
    regeneration_min_speed_kmh: NonNegative = 5.0
    pump_motor_off_below_bar: Positive         # p1
    pump_motor_regeneration_off_above_bar: Positive   # p_h
    machine_off_below_soc: Annotated[float, Field(ge=0, le=1)]
    regeneration_off_above_soc: Annotated[float, Field(ge=0, le=1)]
    parking_charge_below_bar: Optional[Positive] = None
    parking_engine_speed_rpm: Positive = 1500.0
    equivalent_fuel_conversion_efficiency: Efficiency
    balance: Optional[BalanceSpec] = None
    notes: Notes = None

    @model_validator(mode="after")
    def _order(self):
        if self.parallel_2_above_kmh <= self.electric_below_kmh:
            raise ValueError("parallel_2_above_kmh (v2) must be above electric_below_kmh (v1)")
        return storage_windows_in_order(self)


class SynergyWindowsSpec(Spec):
    """What a synergy strategy that weighs candidate controls (the ECMS, the dynamic programme)
    declares as the rule-based one does: Table 1's modes, braking's speeds and each storage's
    window (p1 .. p_h, the SOC's machine-off .. regeneration-off), in order."""

    modes: SynergyModes
    regeneration_1_above_kmh: Positive
    regeneration_min_speed_kmh: NonNegative = 5.0
    pump_motor_off_below_bar: Positive
    pump_motor_regeneration_off_above_bar: Positive
    machine_off_below_soc: Annotated[float, Field(ge=0, le=1)]
    regeneration_off_above_soc: Annotated[float, Field(ge=0, le=1)]
    parking_charge_below_bar: Optional[Positive] = None
    parking_engine_speed_rpm: Positive = 1500.0

    @model_validator(mode="after")
    def _order(self):
        return storage_windows_in_order(self)


def storage_windows_in_order(spec):
    """A synergy strategy's storage windows, each bottom below its top (p1 < p_h, the SOC's
    machine-off level below its regeneration-off level): the spec, or ValueError."""
    if spec.pump_motor_regeneration_off_above_bar <= spec.pump_motor_off_below_bar:
        raise ValueError("pump_motor_regeneration_off_above_bar (p_h) must be above pump_motor_off_below_bar (p1)")
    if spec.regeneration_off_above_soc <= spec.machine_off_below_soc:
        raise ValueError("regeneration_off_above_soc must be above machine_off_below_soc")
    return spec


@dataclass(frozen=True)
class SynergyRuleBased:
    type: ClassVar[str] = "synergy_rule_based"
    powertrains: ClassVar[tuple] = ("planetary_hybrid",)
    Spec: ClassVar[type] = SynergyStrategySpec
    needs_step_model: ClassVar[bool] = False     # its rules decide the modes (``choose_traction`` gives none)

    modes: dict                     # role -> mode name
    v1: float                       # m/s
    v2: float
    hysteresis: float
    min_dwell_s: float
    v_regen_1: float
    regen_min_speed: float
    p1: float                       # Pa
    p_h: float
    soc_off: float
    soc_full: float
    parking_charge_below: float | None
    parking_engine_speed: float     # rad/s
    equivalent_fuel_conversion_efficiency: float
    balance: object = None

    def with_threshold(self, name: str, value: float) -> "SynergyRuleBased":
        if name == "electric_below_kmh":
            return replace(self, v1=min(value * KMH, self.v2 - 0.5 * KMH))
        if name == "parallel_2_above_kmh":
            return replace(self, v2=max(value * KMH, self.v1 + 0.5 * KMH))
        raise KeyError(name)

    def threshold_value(self, name: str) -> float:
        return {"electric_below_kmh": self.v1, "parallel_2_above_kmh": self.v2}[name] / KMH

    @classmethod
    def build(cls, spec: SynergyStrategySpec, graph, doc) -> "SynergyRuleBased":
        """The strategy from its file section, each mode role checked against the graph's kinematics."""
        declared = check_modes(spec, graph, doc, "synergy_rule_based")
        if spec.modes.parking_battery_charge is not None:
            raise doc.error(["strategy", "modes", "parking_battery_charge"], "the rules give no battery charge "
                            "where the bus stands (Section 2.5 says when it may, not how hard); a strategy "
                            "that weighs it does: synergy_ecms or synergy_dynamic_programming")
        check_balance_thresholds(spec.balance, ("electric_below_kmh", "parallel_2_above_kmh"),
                                 "a synergy strategy", doc)
        return from_spec(spec, set(declared))

    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: the vehicle's level."""
        return level

    def prepare(self, cycle, initial_levels: dict | None = None) -> "SynergyRuleBased":
        return self

    def choose_traction(self, k: int, dem, dt: float, soc: float, v_gas: float, before: tuple):
        """A strategy that weighs candidate controls gives the interval's (role, P/M and M/G
        drive-shaft torques, split engine speed) here; the rules give none: their modes and
        source order decide (``traction_roles``, ``source_order``)."""
        return None

    # where a band's mode cannot deliver: parallel mode 1 with the engine (all three
    # sources), then parallel mode 2
    FALLBACKS: ClassVar[dict] = {"electric": ("electric", "electric_with_engine", "direct"),
                                 "power_split": ("power_split", "electric_with_engine", "direct"),
                                 "direct": ("direct", "electric_with_engine")}

    def traction_roles(self, speed: float, dt: float, band_state: tuple):
        """The band at this speed (hysteresis around v1 and v2, and no change before the
        minimum dwell), and the roles to try in order: ((roles), (band, dwell))."""
        band, dwell = band_state
        new_band = self.traction_band(speed, band)
        if band is not None and new_band != band and dwell < self.min_dwell_s:
            new_band = band
        band, dwell = (new_band, 0.0) if new_band != band else (band, dwell + dt)
        return self.FALLBACKS[band], (band, dwell)

    @staticmethod
    def source_order(role: str, fallback: bool) -> tuple:
        """Who drives first in a one-degree-of-freedom mode: the engine, then the M/G in
        parallel mode 2; in parallel mode 1 the P/M and the M/G first and the engine only
        for what they cannot give (Sections 2.1 and 5.3), also where parallel mode 1 stands
        in for a mode that cannot deliver (``fallback``)."""
        if role == "direct":
            return ("engine", "motor_generator")
        return ("pump_motor", "motor_generator", "engine")

    def may_drive(self, kind: str, level: float) -> bool:
        """The P/M drives above p1, the M/G above its lowest SOC."""
        return level > (self.p1 if kind == "pump_motor" else self.soc_off)

    def regeneration_role(self, speed: float) -> str:
        """Regeneration 1 above its speed, regeneration 2 below it."""
        return "regeneration_high_speed" if speed >= self.v_regen_1 else "regeneration_low_speed"

    # Section 2.4: the P/M brakes first, then the M/G, then the friction brake
    REGENERATION_ORDER: ClassVar[tuple] = ("pump_motor", "motor_generator")

    def regeneration_allowed(self, speed: float) -> bool:
        """No regeneration (and no dragged engine) below the minimum speed: friction only."""
        return speed >= self.regen_min_speed

    def may_regenerate(self, kind: str, level: float) -> bool:
        """The P/M takes energy below p_h, the M/G below its highest SOC."""
        return level < (self.p_h if kind == "pump_motor" else self.soc_full)

    def parking_charge_wanted(self, pressure: float) -> bool:
        """Standing: the engine charges the accumulator below the parking threshold."""
        return self.parking_charge_below is not None and pressure < self.parking_charge_below

    def parking_battery_torque(self, k: int, soc: float, v_gas: float, dt: float, before: tuple):
        """Standing (the accumulator's parking charge not wanted): the engine torque [N·m] at
        which the engine charges the battery through the M/G in interval k, or None.  The
        rules never do (``parking_battery_charge`` is for a strategy that weighs it).  ``before``:
        (the engine ran, its speed, the mode) in the interval before."""
        return None

    def traction_band(self, speed: float, current: str | None) -> str:
        """'electric', 'power_split' or 'direct' with hysteresis around v1 and v2."""
        h = self.hysteresis
        if current == "electric":
            return "electric" if speed < self.v1 + h else ("power_split" if speed < self.v2 else "direct")
        if current == "direct":
            return "direct" if speed > self.v2 - h else ("power_split" if speed >= self.v1 else "electric")
        if current == "power_split":
            if speed < self.v1 - h:
                return "electric"
            return "direct" if speed > self.v2 + h else "power_split"
        return "electric" if speed < self.v1 else ("power_split" if speed < self.v2 else "direct")


def check_modes(spec, graph, doc, who: str) -> dict:
    """The strategy section's mode roles (``spec.modes``), each checked against the graph's
    kinematics (feasible, its degrees of freedom, the sources it runs), and the parking
    charge's settings; returns the vehicle's declared modes by name."""
    if graph.powertrain != "planetary_hybrid":
        raise doc.error(["strategy", "type"], f"{who} drives a planetary_hybrid")
    declared = {m.name: m for m in graph.modes}
    for role, name in spec.modes.model_dump().items():
        if name is None:
            continue
        if name not in declared:
            raise doc.error(["strategy", "modes", role], f"no mode {name!r} in this vehicle "
                            f"(modes: {', '.join(declared)})")
        report = analyse_mode(graph, declared[name], graph.ratio_reference_shaft)
        if not report.feasible:
            raise doc.error(["strategy", "modes", role], f"mode {name!r} cannot be used: "
                            + "; ".join(report.problems))
        want = 2 if role == "power_split" else 1
        if report.dof != want:
            raise doc.error(["strategy", "modes", role], f"mode {name!r} has {report.dof} degrees of "
                            f"freedom; the {role} role needs {want}")
        mode = declared[name]
        kinds = {graph.components[s].__class__.__name__ for s in mode.sources_on}
        needs = {"electric": ({"ElectricMachine", "PumpMotor"}, {"Engine"}, True),
                 "electric_with_engine": ({"Engine", "ElectricMachine", "PumpMotor"}, set(), True),
                 "power_split": ({"Engine", "ElectricMachine"}, set(), True),
                 "direct": ({"Engine"}, set(), True),
                 "regeneration_low_speed": (set(), {"Engine"}, True),
                 "regeneration_high_speed": (set(), {"Engine"}, True),
                 "parking_charge": ({"Engine", "PumpMotor"}, set(), False),
                 "parking_battery_charge": ({"Engine", "ElectricMachine"}, set(), False)}[role]
        must, must_not, drives = needs
        if mode.drives_wheels != drives:
            raise doc.error(["strategy", "modes", role], f"mode {name!r} "
                            + ("does not drive the wheels" if drives else "drives the wheels")
                            + f"; the {role} role needs one that " + ("does" if drives else "does not"))
        if not must <= kinds or kinds & must_not:
            raise doc.error(["strategy", "modes", role], f"mode {name!r} runs {', '.join(sorted(mode.sources_on))}; "
                            f"the {role} role needs {'+'.join(sorted(must)) or 'no engine'} on"
                            + (f" and no {'/'.join(sorted(must_not))}" if must_not else ""))
    if spec.parking_charge_below_bar is not None and spec.modes.parking_charge is None:
        raise doc.error(["strategy", "parking_charge_below_bar"], "give strategy.modes.parking_charge too")
    eng = graph.engine_component()
    n_park = spec.parking_engine_speed_rpm * RPM
    if not (eng.idle_speed <= n_park <= eng.speed_max):
        raise doc.error(["strategy", "parking_engine_speed_rpm"], f"must lie in the engine's speed range "
                        f"{eng.idle_speed / RPM:.0f}-{eng.speed_max / RPM:.0f} rpm")
    return declared


def from_spec(spec, mode_names: set) -> SynergyRuleBased:
    roles = spec.modes.model_dump()
    return SynergyRuleBased(
        modes={k: v for k, v in roles.items() if v is not None},
        v1=spec.electric_below_kmh * KMH, v2=spec.parallel_2_above_kmh * KMH,
        hysteresis=spec.speed_hysteresis_kmh * KMH, min_dwell_s=spec.min_mode_dwell_s,
        v_regen_1=spec.regeneration_1_above_kmh * KMH, regen_min_speed=spec.regeneration_min_speed_kmh * KMH,
        p1=spec.pump_motor_off_below_bar * 1e5, p_h=spec.pump_motor_regeneration_off_above_bar * 1e5,
        soc_off=spec.machine_off_below_soc, soc_full=spec.regeneration_off_above_soc,
        parking_charge_below=None if spec.parking_charge_below_bar is None else spec.parking_charge_below_bar * 1e5,
        parking_engine_speed=spec.parking_engine_speed_rpm * 3.141592653589793 / 30,
        equivalent_fuel_conversion_efficiency=spec.equivalent_fuel_conversion_efficiency,
        balance=spec.balance)
