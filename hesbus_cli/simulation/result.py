"""The one result type of a run, whatever the powertrain.

Every powertrain's result is a ``RunResult``: the run's identity and speed
trace, and the same few views of what happened, in SI units, that the one
summary, the one time-series writer and the analyses read
(``analyses.fuel``):

- ``series``: per-interval arrays under standard names (``STANDARD_SERIES``);
  a bus without an engine has zeros for the engine's;
- ``storages``: one ``StorageTrace`` per storage (a battery or an
  accumulator), keyed by its component name: level at every sample, current
  or flow, the power it took in while braking, its energy change;
- ``machines``: each machine's shaft speed and torque per interval;
- ``fuel_properties``: the engine's fuel (lower heating value, density), or
  None for a bus without an engine;
- ``ledger``: the powertrain's side of the energy audit (``simulation.audit.Ledger``),
  and ``audit``, the audit itself, the same for every bus (``audit.energy_audit``);
- ``extra_columns()``: the time-series columns only this powertrain has
  (gear and clutch, the planetary modes' clutches and shaft speeds).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hesbus_cli.simulation.audit import EnergyAudit, energy_audit
from hesbus_cli.simulation.core import mode_switches, mode_time_s

# name -> meaning (SI): what every result's ``series`` holds, one value per interval
STANDARD_SERIES = {
    "dt": "interval length [s]",
    "vm": "mean speed [m/s]",
    "accel": "acceleration [m/s²]",
    "grade": "grade, rise over run [-]",
    "f_road": "rolling and aerodynamic resistance [N]",
    "f_grade": "grade resistance [N]",
    "t_wheel": "wheel torque the trace asks for [N·m]",
    "w_wheel": "wheel speed [rad/s]",
    "brake_torque": "friction brake torque at the wheels, ≤ 0 [N·m]",
    "engine_speed": "engine speed [rad/s]",
    "engine_torque": "engine brake torque, accessories included [N·m]",
    "fuel_rate": "fuel mass flow [kg/s]",
    "engine_on": "engine running (bool)",
    "engine_idle": "engine running and driving nothing but its accessories (bool)",
    "engine_start": "engine started in this interval: running, and not in the one before (bool)",
    "engine_start_energy": "what the start cost: cranking energy drawn from its source and start fuel [J]",
}


@dataclass(frozen=True)
class StorageTrace:
    """What one storage did over a run."""

    name: str
    kind: str                       # "battery" or "accumulator"
    component: object               # the Battery or Accumulator
    level: np.ndarray               # per sample: SOC [-] or gas pressure [Pa]
    regen_power_w: np.ndarray       # per interval: power taken in while braking (≥ 0) [W]
    energy_change_j: float          # stored energy at the end minus at the start [J]
    current_a: np.ndarray | None = None          # battery: per interval, > 0 discharging [A]
    terminal_power_w: np.ndarray | None = None   # battery: per interval, > 0 discharging [W]
    flow_m3_per_s: np.ndarray | None = None      # accumulator: per interval, > 0 out of it [m³/s]


def battery_trace(name, battery, level, current, terminal_power, regen_power) -> StorageTrace:
    return StorageTrace(name, "battery", battery, np.asarray(level), np.asarray(regen_power),
                        battery.open_circuit_voltage * battery.capacity_ah * 3600.0 * float(level[-1] - level[0]),
                        current_a=np.asarray(current), terminal_power_w=np.asarray(terminal_power))


def accumulator_trace(name, acc, pressure, flow, regen_power) -> StorageTrace:
    change = acc.stored_energy(acc.gas_volume(pressure[-1])) - acc.stored_energy(acc.gas_volume(pressure[0]))
    return StorageTrace(name, "accumulator", acc, np.asarray(pressure), np.asarray(regen_power), change,
                        flow_m3_per_s=np.asarray(flow))


class RunResult:
    """The interface every powertrain's result gives (see the module docstring).

    A subclass holds ``vehicle``, ``cycle``, ``graph``, ``strategy``, ``time_s``,
    ``target_speed``, ``achieved_speed`` (per sample, m/s), ``corrected_steps``,
    ``modes`` (per interval) and ``balance``, and implements ``series``,
    ``storages``, ``machines``, ``fuel_properties``, ``ledger`` and ``extra_columns``."""

    method = "backward"          # the backward (quasi-static) method; ``simulation.forward`` gives "forward"

    @cached_property
    def audit(self) -> EnergyAudit:
        """Where every joule went (``simulation.audit.energy_audit``); computed when first asked."""
        return energy_audit(self)

    @property
    def powertrain(self) -> str:
        return self.graph.powertrain

    @property
    def dt(self) -> np.ndarray:
        return np.diff(self.time_s)

    @property
    def distance_m(self) -> float:
        s = self.series
        return float(np.sum(s["vm"] * s["dt"]))

    @property
    def fuel_kg(self) -> float:
        s = self.series
        return float(np.sum(s["fuel_rate"] * s["dt"]))

    @property
    def speed_error_kmh(self) -> np.ndarray:
        return (self.target_speed - self.achieved_speed) * 3.6

    @property
    def max_speed_error_kmh(self) -> float:
        return float(np.max(np.abs(self.speed_error_kmh)))

    @property
    def rms_speed_error_kmh(self) -> float:
        return float(np.sqrt(np.mean(self.speed_error_kmh ** 2)))

    @property
    def mode_time_s(self) -> dict:
        return mode_time_s(self.modes, self.dt)

    @property
    def mode_switches(self) -> int:
        return mode_switches(self.modes)

    @property
    def level(self) -> np.ndarray:
        """The level of the storage the strategy balances (charge sustaining reads it)."""
        stores = self.storages
        if not stores:
            raise AttributeError(f"{self.vehicle} has no storage")
        batteries = [s for s in stores.values() if s.kind == "battery"]
        return (batteries or list(stores.values()))[0].level

    def extra_columns(self) -> dict:
        return {}
