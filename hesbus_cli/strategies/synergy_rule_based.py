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

KMH = 1 / 3.6


@dataclass(frozen=True)
class SynergyRuleBased:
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
    machine_off_below: float = 0.0  # for the shared balance code (SOC)

    def with_threshold(self, name: str, value: float) -> "SynergyRuleBased":
        if name == "electric_below_kmh":
            return replace(self, v1=min(value * KMH, self.v2 - 0.5 * KMH))
        if name == "parallel_2_above_kmh":
            return replace(self, v2=max(value * KMH, self.v1 + 0.5 * KMH))
        raise KeyError(name)

    def threshold_value(self, name: str) -> float:
        return {"electric_below_kmh": self.v1, "parallel_2_above_kmh": self.v2}[name] / KMH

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
        balance=spec.balance, machine_off_below=spec.machine_off_below_soc)
