"""The forward plant of the battery-electric bus: its machine follows the driver
through Eq. (3)'s lag, its battery moves step by step.

Each step the driver's wheel torque (held to the grip) is carried back through the
reduction to a machine torque request; traction is held to what the machine's
envelope and the battery's discharge limit give (``ElectricDrive.traction_cap``,
the parallel hybrids' own), braking to what regeneration takes above the
strategy's minimum speed (``ElectricDrive.regen_cap``); the machine's torque
follows the request behind Eq. (3)'s first-order lag ``lambda_m / (s + lambda_m)``
(exact over a step), within those limits; the friction brake gives the rest of a
braking request.  The machine's electric power and the battery's current and SOC
are ``ElectricDrive.apply``'s at the step's mean speed.  Every rotor turns with the
wheels (one reduction, no clutch), counted in the vehicle's mass as the backward
run counts them; the result is the backward run's own type
(``battery_electric.ElectricResult``), so the audit, the summary and the battery
life are read the same way.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.simulation.core import STANDSTILL
from hesbus_cli.simulation.forward import ForwardPlant, driver_demand, lag_share, road_coefficients, standing
from hesbus_cli.simulation.powertrains.electric_result import ForwardElectricResult


class ElectricForward(ForwardPlant):
    """Forward plant of a battery-electric bus (see the module docstring)."""

    def __init__(self, pt, ref, strategy=None, initial_levels=None):
        graph = pt.graph
        self.pt, self.graph, self.ref = pt, graph, ref
        self.strategy = strategy if strategy is not None else graph.strategy
        storage = pt.machine.storage
        self.soc = float((initial_levels or {}).get(storage, graph.initial_levels[storage]))
        self.drive = pt._drive()
        self.r = graph.wheels.radius_m
        self.h = h = ref.step_s
        self.ratio = pt.ratios[0]
        states = pt.path.constant_states(1, 0)
        ratio = [float(np.asarray(e.ratio_of(s))[0]) for e, s in zip(pt.path.elements, states)]
        eff = [float(np.asarray(e.efficiency_of(s))[0]) for e, s in zip(pt.path.elements, states)]
        self.cpos = [a * b for a, b in zip(ratio, eff)]
        self.cneg = [a / b for a, b in zip(ratio, eff)]
        self.mass = pt.mass_kg                  # every rotor turns with the wheels
        tau = pt.machine.time_constant_s
        self.lag = lag_share(tau, h)
        self.v_regen = self.strategy.regeneration_min_speed
        c0, c1, c2, fg = road_coefficients(graph, ref.grade)
        self.c0, self.c1, self.c2, self.fg = c0.tolist(), c1.tolist(), c2.tolist(), fg.tolist()
        self.f_ff = driver_demand(graph, ref).tolist()
        self.stand = standing(ref)
        self.t_grip = (np.asarray(graph.chassis.adhesion_limit(ref.grade), float) * self.r).tolist()
        self.t_m = 0.0
        n = ref.steps
        self.rec = {k: [0.0] * n for k in ("vm", "accel", "f_road", "f_grade", "t_wheel", "w_wheel", "w_m", "t_m",
                                           "t_m_wheel", "p_el", "p_term", "i", "t_brake")}
        self.socs = [self.soc] * (n + 1)

    def _forward(self, t):
        for cp, cn in zip(self.cpos, self.cneg):
            t *= cp if t >= 0 else cn
        return t

    def _back(self, t):
        for cp, cn in zip(reversed(self.cpos), reversed(self.cneg)):
            t /= cp if t >= 0 else cn
        return t

    def _limits(self, w_m, regen_ok):
        """(largest generating torque as a negative number, largest driving torque) this step."""
        drive, soc, h = self.drive, self.soc, self.h
        return (-drive.regen_cap(w_m, soc, h) if regen_ok else 0.0), drive.traction_cap(w_m, soc, h)

    def step(self, i, v0, a_cmd):
        h, r, m = self.h, self.r, self.mass
        t_dem = (self.f_ff[i] + m * a_cmd) * r
        if t_dem > self.t_grip[i]:
            t_dem = self.t_grip[i]
        w_m0 = self.ratio * v0 / r
        lo, hi = self._limits(w_m0, v0 >= self.v_regen)
        t_req = self._back(t_dem)
        saturated = t_req > hi
        t_cmd = min(max(t_req, lo), hi)
        t_m = self.t_m + (t_cmd - self.t_m) * self.lag
        t_m = min(max(t_m, lo), hi)
        self.t_m = t_m
        t_fwd = self._forward(t_m)
        t_brake = min(0.0, t_dem - t_fwd) if t_dem < 0.0 else 0.0      # only where the driver brakes
        f_road = self.c0[i] + v0 * (self.c1[i] + self.c2[i] * v0)
        f_grade = self.fg[i]
        a = ((t_fwd + t_brake) / r - f_road - f_grade) / m
        if v0 <= 0.0 and (a <= 0.0 or t_dem <= 0.0 or self.stand[i]):
            a, f_road, f_grade = 0.0, 0.0, 0.0            # standing, held by the brake
            t_brake = -t_fwd
        elif v0 + a * h < 0.0:
            a = -v0 / h                                    # stops within the step
            t_brake = min(0.0, r * (m * a + f_road + f_grade) - t_fwd)
        v1 = v0 + a * h
        vm = 0.5 * (v0 + v1)
        w_m = self.ratio * vm / r
        soc_new, cur, p_el, p_term = self.drive.apply(w_m, t_m, self.soc, h, False)
        rec = self.rec
        rec["vm"][i], rec["accel"][i], rec["f_road"][i], rec["f_grade"][i] = vm, a, f_road, f_grade
        rec["t_wheel"][i], rec["w_wheel"][i], rec["w_m"][i], rec["t_m"][i] = t_dem, vm / r, w_m, t_m
        rec["t_m_wheel"][i], rec["p_el"][i], rec["p_term"][i], rec["i"][i] = t_fwd, p_el, p_term, cur
        rec["t_brake"][i] = t_brake
        self.soc = soc_new
        self.socs[i + 1] = soc_new
        return v1, saturated

    def full_load_acceleration(self, v: float, grade: float):
        """Steady state at speed ``v`` on ``grade`` at full demand: the machine at its
        traction limit (the battery as this plant holds it), within the grip.
        (acceleration, mode) or (None, mode) above the machine's speed."""
        r = self.r
        w_m = self.ratio * v / r
        if w_m > self.pt.machine.model.max_speed * (1 + 1e-9):
            return None, "machine_drive"
        ch = self.graph.chassis
        t = min(self._forward(self.drive.traction_cap(w_m, self.soc, 1.0)), float(ch.adhesion_limit(grade)) * r)
        f_res = float(ch.road_force(v, grade)) + float(ch.grade_force(grade))
        return (t / r - f_res) / self.mass, "machine_drive"

    def result(self, cycle, ref, speeds, driver):
        rec = {k: np.asarray(v, float) for k, v in self.rec.items()}
        rec["dt"] = np.full(ref.steps, ref.step_s)
        rec["grade"] = ref.grade
        drive, regen = rec["t_m"] > 0, rec["t_m"] < 0
        braking = ~drive & (rec["t_brake"] < 0)
        modes = np.where(rec["vm"] <= 0, STANDSTILL,
                         np.where(drive, "machine_drive", np.where(regen, "regeneration",
                                                                   np.where(braking, "friction_brake",
                                                                            "coasting")))).tolist()
        return ForwardElectricResult(self.graph.name, cycle.name, self.graph, ref.time_s, ref.speed_mps,
                                     np.asarray(speeds, float), rec, np.asarray(self.socs), modes, 0,
                                     self.strategy, self.pt.j_driveline, dt_s=ref.step_s, driver=driver)
