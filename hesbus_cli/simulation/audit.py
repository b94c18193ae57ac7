"""The energy audit of a simulation run, one balance for every powertrain: where every joule of fuel went.

    fuel energy (+ energy the storage released) = engine losses + accessories
                + driveline losses (each element) + machine and storage losses
                + energy into rotating inertias + engine starts + friction brake
                + road load work + potential energy gain + kinetic energy gain

Every result type gives its powertrain's side as a ``Ledger`` (its ``ledger``):
the start fuel and engine shaft work, each element's and machine's loss, the
storages' losses and the energy they released, the accessories and the
driveline inertias.  ``energy_audit`` does the rest the same way for every
bus, from the result's standard ``series`` (``simulation.result``): the fuel
energy, the engine's loss, the engine starts and the friction brake, and the
vehicle side from the achieved speed trace alone (road load and potential
energy from the mean speeds, kinetic energy of the vehicle and its wheels from
the trace's end points; every other rotor is in ``driveline_inertia``).  The
residual, as a fraction of the energy that went in, shows any energy the
simulation created or lost without accounting for it.

The ledgers of the chain buses (``chain_ledger``: TV, HEV, HHV) and of the
planetary hybrid (``planetary_ledger``) are here; the battery-electric bus's
is its result's (``powertrains.battery_electric``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hesbus_cli.components.electric import ElectricMachine
from hesbus_cli.components.hydraulic import PumpMotor
from hesbus_cli.simulation.drives import ElectricDrive
from hesbus_cli.units import J_PER_KWH


@dataclass
class EnergyAudit:
    terms_kwh: dict          # sink name -> kWh (positive: energy taken from the sources)
    fuel_energy_kwh: float
    residual_kwh: float
    storage_released_kwh: float = 0.0   # net energy the battery or accumulator gave up

    @property
    def residual_fraction(self) -> float:
        """Residual over all the energy that went in (fuel and storage)."""
        total = self.fuel_energy_kwh + abs(self.storage_released_kwh)
        return self.residual_kwh / total if total else 0.0

    def as_dict(self) -> dict:
        return {"fuel_energy_kwh": self.fuel_energy_kwh,
                "storage_released_kwh": self.storage_released_kwh,
                **{f"{k}_kwh": v for k, v in self.terms_kwh.items()},
                "residual_kwh": self.residual_kwh, "residual_fraction": self.residual_fraction}


@dataclass
class Ledger:
    """A powertrain's side of its run's energy audit [J].

    ``terms``: its sinks, by the names the audit reports (``accessories``, each
    element's and machine's ``<name>_loss``, the storages' losses,
    ``driveline_inertia``: the energy into every rotor but the wheels').  The
    engine's loss, the engine starts and the friction brake are not in it:
    ``energy_audit`` computes them from the result's series for every bus."""

    terms: dict
    released_j: float = 0.0       # net energy the storages gave up
    start_fuel_kg: float = 0.0    # fuel burned by engine starts (in their cost, not the engine's loss)


def energy_audit(result) -> EnergyAudit:
    """The audit of any run (``simulation.result.RunResult``) from its ``ledger`` and ``series``."""
    led = result.ledger
    g = result.graph
    ch = g.chassis
    s = result.series
    dt = s["dt"]
    fuel = result.fuel_properties          # None: no engine
    lhv = fuel[0] if fuel is not None else 0.0
    fuel_j = float(np.sum(s["fuel_rate"] * dt)) * lhv
    terms = {}
    if fuel is not None:
        engine_work = float(np.sum(s["engine_torque"] * s["engine_speed"] * dt))
        terms["engine_loss"] = fuel_j - led.start_fuel_kg * lhv - engine_work
    terms.update(led.terms)
    if fuel is not None:
        # engine starts (``simulation.starts``): the cranking energy drawn from its source and the
        # start fuel, lost (the inertia's energy goes when the engine stops)
        terms["engine_start"] = float(np.sum(s["engine_start_energy"]))
    terms["friction_brake"] = float(np.sum(-s["brake_torque"] * s["w_wheel"] * dt))
    # Vehicle side, from the achieved trace only: the vehicle and its wheels
    v = result.achieved_speed
    j_wheel = 0.0 if ch.rotating_mass_factor is not None else g.shaft_inertia.get(g.wheel_shaft, 0.0)
    m_kin = ch.mass_kg * (ch.rotating_mass_factor or 1.0) + j_wheel / g.wheels.radius_m ** 2
    terms["road_load"] = float(np.sum(s["f_road"] * s["vm"] * dt))
    terms["potential_energy"] = float(np.sum(s["f_grade"] * s["vm"] * dt))
    terms["kinetic_energy"] = 0.5 * m_kin * float(v[-1] ** 2 - v[0] ** 2)
    residual = fuel_j + led.released_j - sum(terms.values())
    return EnergyAudit({k: val / J_PER_KWH for k, val in terms.items()}, fuel_j / J_PER_KWH,
                       residual / J_PER_KWH, led.released_j / J_PER_KWH)


def kinetic_energy_change_j(result, j_at_wheels: float) -> float:
    """½ (J / r²) (v_end² − v_start²) [J] of rotors of inertia ``j_at_wheels`` [kg m²] (seen at
    the wheels) that turn with the wheels throughout; none where a declared δ stands for them."""
    if result.graph.chassis.rotating_mass_factor is not None:
        return 0.0
    v = result.achieved_speed
    return j_at_wheels / result.graph.wheels.radius_m ** 2 * 0.5 * float(v[-1] ** 2 - v[0] ** 2)


def chain_ledger(result) -> Ledger:
    """The ledger of a run along chains of elements (TV, HEV, HHV)."""
    s = result.steps
    g = result.graph
    ch = g.chassis
    dt = s.dt
    start_fuel = float(np.sum(s.start_fuel)) if "start_fuel" in s.data else 0.0
    w_e = s.engine_speed
    terms = {"accessories": float(np.sum(s.accessory_torque * w_e * dt))}
    for e, loss in zip(result.path.elements, s.element_loss):
        terms[f"{e.name}_loss"] = float(np.sum(loss * dt))
    inertia = 0.0
    if ch.rotating_mass_factor is None:
        lumped = getattr(result, "lumped_shafts", ())
        for shaft, w, al in zip(result.path.shafts[:-1], s.shaft_speed[:-1], s.shaft_accel[:-1]):
            if shaft not in lumped:
                inertia += g.shaft_inertia.get(shaft, 0.0) * float(np.sum(w * al * dt))
    released = 0.0
    if "j_lumped" in s.data:      # a hybrid: shafts turning with the wheels, the machine and its storage
        inertia += float(np.sum(s.j_lumped * s.al_wheel * s.w_wheel * dt))
        for key, val in machine_path_losses(result).items():
            terms[key] = terms.get(key, 0.0) + val
        more, released, acc_battery = storage_audit_terms(result)
        terms.update(more)
        terms["accessories"] += acc_battery
    terms["driveline_inertia"] = inertia
    return Ledger(terms, released, start_fuel)


def storage_energy_change_j(result) -> float:
    """Stored energy at the end minus at the start [J] (chemical at OCV, or gas work)."""
    d = result.drive
    if isinstance(d, ElectricDrive):
        b = d.battery
        return b.open_circuit_voltage * b.capacity_ah * 3600.0 * float(result.level[-1] - result.level[0])
    acc = d.acc
    return acc.stored_energy(acc.gas_volume(result.level[-1])) - acc.stored_energy(acc.gas_volume(result.level[0]))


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


def storage_audit_terms(result) -> tuple[dict, float, float]:
    """(loss terms in J, energy the storage released in J, accessory energy the
    battery supplied in J) for the energy audit."""
    m, dt = result.machine, result.steps.dt
    mech = m["torque"] * m["speed"]
    if result.is_electric:
        terms, released = electric_terms(result.machine_path.source.name, result.drive.battery, m["current"],
                                         m["electric_power"], mech, dt)
        # the terminal power beyond the machine's: the accessories and an engine start's cranking
        acc_from_battery = float(np.sum((m["terminal_power"] - m["electric_power"] - m["start_power"]) * dt))
        return terms, released, acc_from_battery
    terms = hydraulic_terms(result.drive.pm, m["flow"], m["gas_pressure"], m["port_pressure"], mech, dt)
    return terms, -storage_energy_change_j(result), 0.0


def machine_path_losses(result) -> dict:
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


def planetary_ledger(result) -> Ledger:
    """The ledger of a planetary hybrid's run (``simulation.planetary.PlanetaryResult``)."""
    g, rec, dt, vgas = result.graph, result.rec, result.dt, result.gas_volume
    ch = g.chassis
    mg = next(c for c in g.components.values() if isinstance(c, ElectricMachine))
    pm = next(c for c in g.components.values() if isinstance(c, PumpMotor))
    battery, acc = g.storages[mg.storage], g.storages[pm.storage]
    e_terms, batt_released = electric_terms(mg.name, battery, rec["i_batt"], rec["p_mg_el"],
                                            rec["w_mg"] * rec["t_mg"], dt)
    h_terms = hydraulic_terms(pm, rec["q_pm"], rec["p_gas"], rec["p_port"], rec["w_pm"] * rec["t_pm"], dt)
    acc_released = acc.stored_energy(vgas[0]) - acc.stored_energy(vgas[-1])
    # the final drive's input shaft turns with the wheels, lumped with them (``quasi_static.wheel_demand``)
    jfd = sum(g.shaft_inertia.get(c.input, 0.0) * c.ratio ** 2 for c in g.components.values()
              if getattr(c, "output", None) == g.wheel_shaft)
    terms = {
        "accessories": ch.accessory_power_w * float(np.sum(dt)),
        **e_terms, **h_terms,
        "gear_pair_loss": float(np.sum(rec["gear_loss"] * dt)),
        "planetary_mesh_loss": float(np.sum(rec["mesh_loss"] * dt)),
        "clutch_loss": float(np.sum(rec["clutch_loss"] * dt)),
        "final_drive_loss": float(np.sum(rec["fd_loss"] * dt)),
        "driveline_inertia": kinetic_energy_change_j(result, jfd) + float(np.sum(rec["inertia_power"] * dt)),
    }
    return Ledger(terms, batt_released + acc_released, float(np.sum(rec["start_fuel"])))
