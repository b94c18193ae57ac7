"""What a hybrid run did with its storage: equivalent fuel, battery life
(Eqs. 5–8), regenerated energy, and the storage's part of the energy audit."""

from __future__ import annotations

import numpy as np

from hesbus_cli.components.electric import battery_life_cycles, severity_factor
from hesbus_cli.simulation.drives import ElectricDrive
from hesbus_cli.simulation.hybrid import HybridResult


def storage_energy_change_j(result: HybridResult) -> float:
    """Stored energy at the end minus at the start [J] (chemical at OCV, or gas work)."""
    d = result.drive
    if isinstance(d, ElectricDrive):
        b = d.battery
        return b.open_circuit_voltage * b.capacity_ah * 3600.0 * float(result.level[-1] - result.level[0])
    acc = d.acc
    return acc.stored_energy(acc.gas_volume(result.level[-1])) - acc.stored_energy(acc.gas_volume(result.level[0]))


def equivalent_fuel_kg(result: HybridResult) -> float:
    """Engine fuel plus the fuel the net storage energy stands for (Table 5)."""
    eta = result.strategy.equivalent_fuel_conversion_efficiency
    lhv = result.path.source.model.lhv_j_per_kg
    return result.fuel_kg - storage_energy_change_j(result) / (eta * lhv)


def battery_life(result: HybridResult) -> tuple[float, float]:
    """(Ah_eff per cycle [A·s], life in cycles L) from Eqs. (5)–(8)."""
    b = result.drive.battery
    i = np.abs(result.machine["current"])
    ah_eff = float(np.sum(severity_factor(i / b.capacity_ah) * i * result.steps.dt))
    return ah_eff, battery_life_cycles(ah_eff, b.capacity_ah)


def regen_energy_j(result: HybridResult) -> float:
    """Energy put into the storage while braking [J] (battery terminals, or accumulator port)."""
    s, m = result.steps, result.machine
    braking = m["wheel_torque"] < 0
    if result.is_electric:
        return float(np.sum(-m["terminal_power"][braking & (m["terminal_power"] < 0)] * s.dt[braking & (m["terminal_power"] < 0)]))
    q = m["flow"]
    into = braking & (q < 0)
    return float(np.sum(-q[into] * m["port_pressure"][into] * s.dt[into]))


def electric_terms(machine_name, battery, current, electric_power, shaft_power, dt):
    """(losses in J, energy the battery released in J): the machine's loss
    (electric minus shaft power) and the battery's R I²."""
    terms = {f"{machine_name}_loss": float(np.sum((electric_power - shaft_power) * dt)),
             "battery_loss": float(np.sum(battery.internal_resistance * current * current * dt))}
    return terms, float(np.sum(battery.open_circuit_voltage * current * dt))


def hydraulic_terms(pm, flow, gas_pressure, port_pressure, shaft_power, dt):
    """Losses in J of a pump/motor and its accumulator's port (flow > 0 out of the accumulator)."""
    return {f"{pm.name}_loss": float(np.sum((flow * (port_pressure - pm.reservoir_pressure) - shaft_power) * dt)),
            "accumulator_port_loss": float(np.sum(flow * (gas_pressure - port_pressure) * dt)),
            "reservoir_backflow": float(np.sum(flow * pm.reservoir_pressure * dt))}


def storage_audit_terms(result: HybridResult) -> tuple[dict, float, float]:
    """(loss terms in J, energy the storage released in J, accessory energy the
    battery supplied in J) for the energy audit."""
    m, dt = result.machine, result.steps.dt
    mech = m["torque"] * m["speed"]
    if result.is_electric:
        terms, released = electric_terms(result.machine_path.source.name, result.drive.battery, m["current"],
                                         m["electric_power"], mech, dt)
        acc_from_battery = float(np.sum((m["terminal_power"] - m["electric_power"]) * dt))
        return terms, released, acc_from_battery
    terms = hydraulic_terms(result.drive.pm, m["flow"], m["gas_pressure"], m["port_pressure"], mech, dt)
    return terms, -storage_energy_change_j(result), 0.0


def machine_path_losses(result: HybridResult) -> dict:
    """Loss of each gear on the machine's path [J], from the wheel share back to the machine."""
    mp = result.machine_path
    s = result.steps
    n = len(s.dt)
    states = mp.constant_states(n, 0)
    w_wheel = s.w_wheel
    ratios = mp.ratio_to_wheel(states)
    t = result.machine["wheel_torque"]
    out = {}
    for k in range(len(mp.elements) - 1, -1, -1):
        e = mp.elements[k]
        t_in = e.backward(t, states[k])
        loss = t_in * ratios[k] * w_wheel - t * ratios[k + 1] * w_wheel
        out[f"{e.name}_loss"] = float(np.sum(loss * s.dt))
        t = t_in
    return out
