"""Energy audit of a simulation run: where every joule of fuel went.

    fuel energy (+ energy the storage released) = engine losses + accessories
                + driveline losses (each element) + machine and storage losses
                + energy into rotating inertias + friction brake
                + road load work + potential energy gain + kinetic energy gain

The vehicle-side terms are computed from the achieved speed trace alone
(kinetic energy from its end points, potential energy from the grade along
the distance, road load from the mean speeds); the powertrain-side terms
from the component models.  The residual, as a fraction of the fuel energy,
shows any energy the simulation created or lost without accounting for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hesbus_cli.simulation.quasi_static import SimulationResult

J_PER_KWH = 3.6e6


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


def energy_audit(result: SimulationResult) -> EnergyAudit:
    if isinstance(getattr(result, "audit", None), EnergyAudit):   # a planetary run keeps its own
        return result.audit
    s = result.steps
    g = result.graph
    ch = g.chassis
    eng = result.path.source
    dt = s.dt
    fuel_j = float(np.sum(s.fuel_rate * dt)) * eng.model.lhv_j_per_kg
    w_e = s.engine_speed
    brake_work = float(np.sum(s.engine_torque * w_e * dt))
    terms = {"engine_loss": fuel_j - brake_work,
             "accessories": float(np.sum(s.accessory_torque * w_e * dt))}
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
        from hesbus_cli.analyses.storage import machine_path_losses, storage_audit_terms
        inertia += float(np.sum(s.j_lumped * s.al_wheel * s.w_wheel * dt))
        for key, val in machine_path_losses(result).items():
            terms[key] = terms.get(key, 0.0) + val
        more, released, acc_battery = storage_audit_terms(result)
        terms.update(more)
        terms["accessories"] += acc_battery
    terms["driveline_inertia"] = inertia
    terms["friction_brake"] = float(np.sum(-s.brake_torque * s.w_wheel * dt))
    # Vehicle side, from the achieved trace only.
    v = result.achieved_speed
    m_trans = ch.mass_kg * (ch.rotating_mass_factor or 1.0)
    j_wheel = 0.0 if ch.rotating_mass_factor is not None else g.shaft_inertia.get(g.wheel_shaft, 0.0)
    m_kin = m_trans + j_wheel / g.wheels.radius_m ** 2
    terms["road_load"] = float(np.sum(s.f_road * s.vm * dt))
    moving = s.vm > 0
    rise = np.where(moving, s.vm * dt * s.grade / np.sqrt(1 + s.grade ** 2), 0.0)
    terms["potential_energy"] = ch.mass_kg * ch.gravity_m_per_s2 * float(np.sum(rise))
    terms["kinetic_energy"] = 0.5 * m_kin * float(v[-1] ** 2 - v[0] ** 2)
    residual = fuel_j + released - sum(terms.values())
    return EnergyAudit({k: val / J_PER_KWH for k, val in terms.items()}, fuel_j / J_PER_KWH,
                       residual / J_PER_KWH, released / J_PER_KWH)
