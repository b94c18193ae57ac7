"""The battery-electric bus's result (its backward and its forward runs): per-interval
arrays, the SOC at every sample, and the standard views every result gives
(``simulation.result.RunResult``)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hesbus_cli.simulation.audit import Ledger, electric_terms, kinetic_energy_change_j
from hesbus_cli.simulation.result import RunResult, battery_trace


@dataclass
class ElectricResult(RunResult):
    """A battery-electric run: per-interval arrays (``rec``), the SOC at every sample."""

    vehicle: str
    cycle: str
    graph: object
    time_s: np.ndarray
    target_speed: np.ndarray
    achieved_speed: np.ndarray
    rec: dict
    soc: np.ndarray
    modes: list
    corrected_steps: int
    strategy: object
    j_driveline: float                  # the machine's and the reduction's rotors, seen at the wheels [kg m²]
    balance: dict = None

    @cached_property
    def series(self) -> dict:
        rec = self.rec
        zero = np.zeros(len(rec["vm"]))
        off = np.zeros(len(rec["vm"]), bool)
        return {"dt": rec["dt"], "vm": rec["vm"], "accel": rec["accel"], "grade": rec["grade"],
                "f_road": rec["f_road"], "f_grade": rec["f_grade"], "t_wheel": rec["t_wheel"],
                "w_wheel": rec["w_wheel"], "brake_torque": rec["t_brake"], "engine_speed": zero,
                "engine_torque": zero, "fuel_rate": zero, "engine_on": off, "engine_idle": off,
                "engine_start": off, "engine_start_energy": zero}

    @cached_property
    def storages(self) -> dict:
        rec = self.rec
        name = self.graph.primary.source.storage
        into = (rec["t_wheel"] < 0) & (rec["p_term"] < 0)
        return {name: battery_trace(name, self.graph.storages[name], self.soc, rec["i"], rec["p_term"],
                                    np.where(into, -rec["p_term"], 0.0))}

    @property
    def machines(self) -> dict:
        return {self.graph.primary.source.name: (self.rec["w_m"], self.rec["t_m"])}

    @property
    def fuel_properties(self):
        return None

    @cached_property
    def ledger(self) -> Ledger:
        """The powertrain's side of the energy audit (``simulation.audit``): the battery's
        energy released, the machine's, the reduction's and the battery's losses, the
        accessories, and the rotors (the machine's and the reduction's shafts), which all
        turn with the wheels."""
        g, rec, dt = self.graph, self.rec, self.dt
        bat = g.storages[g.primary.source.storage]
        pt_path = g.primary
        w_m, t_m = rec["w_m"], rec["t_m"]
        terms, released = electric_terms(pt_path.source.name, bat, rec["i"], rec["p_el"], t_m * w_m, dt)
        terms["accessories"] = g.chassis.accessory_power_w * float(np.sum(dt))
        # each gear of the reduction: power in minus power out
        states = pt_path.constant_states(len(dt), 0)
        ratios = pt_path.ratio_to_wheel(states)
        t = t_m
        for k, (e, s) in enumerate(zip(pt_path.elements, states)):
            t_out = e.forward(t, s)
            terms[f"{e.name}_loss"] = float(np.sum((t * ratios[k] - t_out * ratios[k + 1]) * rec["w_wheel"] * dt))
            t = t_out
        terms["driveline_inertia"] = kinetic_energy_change_j(self, self.j_driveline)
        return Ledger(terms, released)


@dataclass
class ForwardElectricResult(ElectricResult):
    """A forward run of a battery-electric bus (``electric_forward``): per step of ``dt_s``."""

    dt_s: float = 0.01
    driver: object = None
    method = "forward"
    clutch_slip_j = 0.0          # no clutch
