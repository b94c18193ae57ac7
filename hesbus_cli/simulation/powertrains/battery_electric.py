"""The battery-electric bus: one traction machine on a fixed reduction to the wheels,
fed by a battery (no engine, no fuel).

Quasi-static over the cycle's intervals, on whole arrays from the interval the
time loop asks for: the wheel torque of Eq. (13) with every rotor and gear
shaft counted through its ratio (they all turn with the wheels), carried back
through the reduction's ratio and efficiency to the machine; the machine's
loss model gives its electric power, the accessories draw from the battery as
well, and the battery's internal resistance gives the current (V I − R I² = P)
and the SOC by Ah counting (Eq. 4).  Braking regenerates above the strategy's
minimum speed (5 km/h as in the paper's strategies) as much as the machine's
envelope, its most-returning torque and the battery's charge current and SOC
window allow; the friction brake takes the rest.  An interval is not
deliverable where the machine's envelope, the battery's current limit or its
lowest SOC stop it; the time loop's forward check then lowers its end speed.
"""

from __future__ import annotations

import math
import numpy as np

from hesbus_cli.components.electric import ElectricMachine, MachineLossModel
from hesbus_cli.errors import SimulationError
from hesbus_cli.simulation.core import STANDSTILL, DriveForce, LaunchStep
from hesbus_cli.simulation.drives import ElectricDrive
from hesbus_cli.simulation.quasi_static import wheel_demand
from hesbus_cli.simulation.powertrains.electric_result import ElectricResult

TORQUE_TOL = 1e-6


class BatteryElectric:
    type = "battery_electric"
    needs_strategy = True
    strategy_calls = ("regeneration_allowed",)      # what its runs ask the strategy (``ElectricRun``)

    def __init__(self, graph):
        self.graph = graph
        self.path = graph.primary
        self.machine: ElectricMachine = self.path.source
        self.battery = graph.storages[self.machine.storage]
        # --initial-soc sets this storage's level; its strategy balances nothing (the bus charges at the depot)
        self.balanced_storage = self.machine.storage
        self.cyclic_storage = None
        ch = graph.chassis
        r = graph.wheels.radius_m
        states = self.path.constant_states(1, 0)
        self.ratios = [float(x[0]) for x in self.path.ratio_to_wheel(states)]
        # every shaft turns with the wheels: their inertia at the wheel [kg m²]
        if ch.rotating_mass_factor is not None:
            self.mass_kg = ch.mass_kg * ch.rotating_mass_factor
            self.j_wheel = self.j_driveline = 0.0
        else:
            j = graph.shaft_inertia
            # the machine's rotor and the reduction's shafts, seen at the wheels
            self.j_driveline = sum(j.get(s, 0.0) * k * k for s, k in zip(self.path.shafts[:-1], self.ratios[:-1]))
            self.j_wheel = j.get(graph.wheel_shaft, 0.0) + self.j_driveline
            self.mass_kg = ch.mass_kg + self.j_wheel / r ** 2

    # ------------------------------------------------------------------ runs
    def start(self, cycle, strategy=None, initial_levels=None):
        strategy = strategy or self.graph.strategy
        soc0 = (initial_levels or {}).get(self.machine.storage, self.graph.initial_levels[self.machine.storage])
        return ElectricRun(self, cycle, strategy, soc0)

    # ------------------------------------------------------------------ full load
    def _drive(self):
        return ElectricDrive(self.machine, self.battery, self.graph.chassis.accessory_power_w)

    def full_soc(self) -> float:
        return self.battery.soc_max

    @staticmethod
    def forward_plant():
        """Its dynamics for the forward method (``simulation.forward``), imported when asked."""
        from hesbus_cli.simulation.powertrains.electric_forward import ElectricForward
        return ElectricForward

    def performance_levels(self) -> dict:
        """The storage levels the performance checks start from: the battery full."""
        return {self.machine.storage: self.full_soc()}

    def max_drive_force(self, speed_mps, grade: float = 0.0) -> DriveForce:
        r = self.graph.wheels.radius_m
        w_m = self.ratios[0] * float(speed_mps) / r
        if w_m > self.machine.model.max_speed * (1 + 1e-9):
            return DriveForce(0.0, None)
        t = self._drive().traction_cap(w_m, self.full_soc(), 1.0)
        f = float(self.path.forward_torque(np.array([t]), self.path.constant_states(1, 0))[0]) / r
        return DriveForce(min(f, float(self.graph.chassis.adhesion_limit(grade))), "machine_drive")

    def speed_limit_mps(self) -> float:
        return self.machine.model.max_speed * self.graph.wheels.radius_m / self.ratios[0]

    def launch(self):
        return ElectricLaunch(self)


class ElectricLaunch:
    """Full demand from standstill: the machine's envelope within the battery's
    current, its torque lagging the command (Eq. 3)."""

    def __init__(self, pt: BatteryElectric):
        self.pt = pt
        self.drive = pt._drive()
        self.torque = 0.0

    def step(self, v: float, dt: float) -> LaunchStep:
        pt = self.pt
        r = pt.graph.wheels.radius_m
        w_m = pt.ratios[0] * v / r
        cmd = self.drive.traction_cap(w_m, pt.full_soc(), dt)
        tau = pt.machine.time_constant_s
        self.torque = cmd if tau <= 0 else self.torque + (cmd - self.torque) * min(1.0, dt / tau)
        t_wheel = float(pt.path.forward_torque(np.array([self.torque]), pt.path.constant_states(1, 0))[0])
        return LaunchStep(t_wheel / r, pt.mass_kg, {"mode": "machine_drive",
                                                    "machine_speed_rpm": w_m * 30 / math.pi,
                                                    "machine_torque_nm": self.torque})


def _machine_arrays(machine: ElectricMachine):
    """The machine's envelope, loss and most-returning braking torque on arrays
    (the loss model's closed forms; a measured map element by element)."""
    model = machine.model
    if isinstance(model, MachineLossModel):
        envelope, loss, best_regen = model.envelope_array, model.loss_array, model.best_regen_torque_array
    else:
        envelope = np.vectorize(model.envelope, otypes=[float])
        loss = np.vectorize(model.loss, otypes=[float])
        best_regen = np.vectorize(model.best_regen_torque, otypes=[float])
    return envelope, loss, best_regen


class ElectricRun:
    """One run of a battery-electric bus (``core.PowertrainRun``)."""

    candidates = 64

    def __init__(self, pt: BatteryElectric, cycle, strategy, soc0: float):
        self.pt, self.cycle, self.strategy = pt, cycle, strategy
        self.graph = pt.graph
        self.t = cycle.time_s
        self.dt = np.diff(self.t)
        self.grade = 0.5 * (cycle.grade[1:] + cycle.grade[:-1])
        self.v = cycle.speed_mps.astype(float).copy()
        self.n = len(self.dt)
        self.soc = np.empty(self.n + 1)
        self.soc[0] = soc0
        self.rec: dict = {}
        self.envelope, self.loss, self.best_regen = _machine_arrays(pt.machine)

    def _evaluate(self, v0, v1, dt, grade, soc0):
        """Every quantity of these intervals, in order from ``soc0``."""
        pt, g = self.pt, self.graph
        ch, r, bat = g.chassis, g.wheels.radius_m, pt.battery
        # Eq. (13) at the wheels, and every rotor and gear shaft, which all turn with them
        d = wheel_demand(g, v0, v1, dt, grade)
        vm, a, f_road, f_grade, w_wheel = d["vm"], d["accel"], d["f_road"], d["f_grade"], d["w_wheel"]
        t_wheel = d["t_wheel"] + pt.j_driveline * d["al_wheel"]
        ratio = pt.ratios[0]
        w_m = ratio * w_wheel
        states = pt.path.constant_states(len(vm), 0)
        # the machine torque the wheels ask for, back through the reduction
        t_need = t_wheel
        for e, s in zip(reversed(pt.path.elements), reversed(states)):
            t_need = e.backward(t_need, s)
        env = self.envelope(w_m)
        # braking: regeneration above the strategy's speed, within the machine and the charge current
        regen_ok = self.strategy.regeneration_allowed(vm) & (t_need < 0)
        v_oc, res, q = bat.open_circuit_voltage, bat.internal_resistance, bat.capacity_ah * 3600.0
        i_max = bat.max_current
        p_acc = ch.accessory_power_w
        # the charge the battery takes at its current limit, less what the accessories use
        p_chg = v_oc * i_max + res * i_max * i_max + p_acc
        cap = np.minimum(env, self.best_regen(w_m))
        # the braking torque whose electric power returns p_chg (the efficient root)
        model = pt.machine.model if isinstance(pt.machine.model, MachineLossModel) else None
        too_much = -(-cap * w_m + self.loss(w_m, -cap)) > p_chg
        if model is not None:
            cap = np.where(too_much, model.regen_torque_for_power_array(w_m, p_chg), cap)
        elif too_much.any():
            # a measured map: the same root by the map's own search, where the cap returns too much
            cap = cap.copy()
            for j in np.flatnonzero(too_much).tolist():
                cap[j] = -pt.machine.model.torque_for_power(float(w_m[j]), -p_chg)
        t_m = np.where(t_need > 0, t_need, np.where(regen_ok, np.maximum(t_need, -cap), 0.0))
        p_el = np.where(t_m != 0.0, t_m * w_m + self.loss(w_m, t_m), 0.0)
        # only worth regenerating where it returns energy
        useless = (t_m < 0) & (p_el >= 0)
        t_m = np.where(useless, 0.0, t_m)
        p_el = np.where(useless, 0.0, p_el)
        p_term = p_el + p_acc
        if res > 0:
            disc = v_oc * v_oc - 4 * res * p_term
            i = np.where(disc >= 0, (v_oc - np.sqrt(np.maximum(disc, 0.0))) / (2 * res), v_oc / (2 * res))
        else:
            i = p_term / v_oc
        # SOC window: regeneration stops at soc_max (recomputed from the first interval that passes it)
        soc = soc0 - np.concatenate(([0.0], np.cumsum(i * dt))) / q
        over = np.flatnonzero((soc[1:] > bat.soc_max + 1e-12) & (i < 0))
        while len(over):
            k = int(over[0])
            # this interval charges only up to soc_max; the accessories still draw
            i_k = min(0.0, -(bat.soc_max - soc[k]) * q / dt[k])
            p_k = v_oc * i_k - res * i_k * i_k
            t_k = 0.0
            if p_k - p_acc < 0 and model is not None:
                t_k = model.torque_for_power(float(w_m[k]), p_k - p_acc)
            t_m[k], p_el[k], p_term[k], i[k] = t_k, p_k - p_acc, p_k, i_k
            if t_k == 0.0:
                p_el[k], p_term[k] = 0.0, p_acc
                i[k] = p_acc / v_oc if res <= 0 else (v_oc - math.sqrt(v_oc * v_oc - 4 * res * p_acc)) / (2 * res)
            soc = soc0 - np.concatenate(([0.0], np.cumsum(i * dt))) / q
            over = np.flatnonzero((soc[1:] > bat.soc_max + 1e-12) & (i < 0))
        # what the machine's torque gives at the wheels, and the friction brake
        t_fwd = t_m
        for e, s in zip(pt.path.elements, states):
            t_fwd = e.forward(t_fwd, s)
        t_brake = np.minimum(t_wheel - t_fwd, 0.0)
        feasible = ((t_wheel - t_fwd <= TORQUE_TOL * max(1.0, r)) & (np.abs(t_m) <= env * (1 + 1e-9) + TORQUE_TOL)
                    & (i <= i_max * (1 + 1e-9)) & (soc[1:] >= bat.soc_min - 1e-12))
        return {"vm": vm, "accel": a, "grade": grade, "dt": dt, "f_road": f_road, "f_grade": f_grade,
                "t_wheel": t_wheel, "w_wheel": w_wheel, "w_m": w_m, "t_m": t_m, "t_m_wheel": t_fwd,
                "p_el": p_el, "p_term": p_term, "i": i, "t_brake": t_brake, "soc": soc, "feasible": feasible}

    # ------------------------------------------------------------------ the loop's protocol
    def run_from(self, k):
        v = self.v
        out = self._evaluate(v[k:-1], v[k + 1:], self.dt[k:], self.grade[k:], self.soc[k])
        for key, arr in out.items():
            if key == "soc":
                self.soc[k:] = arr
            elif k == 0:
                self.rec[key] = np.array(arr)
            else:
                self.rec[key][k:] = arr
        bad = np.flatnonzero(~out["feasible"])
        if len(bad) and out["soc"][bad[0] + 1] < self.pt.battery.soc_min - 1e-12:
            # not a speed the bus can lower its way out of: the battery is empty
            j = k + int(bad[0])
            km = float(np.sum(0.5 * (self.v[1:j + 1] + self.v[:j]) * self.dt[:j])) / 1000
            raise SimulationError(f"{self.graph.name}: the battery reaches its lowest charge (SOC "
                                  f"{self.pt.battery.soc_min:g}) at t = {self.t[j]:g} s, after {km:.1f} km: "
                                  f"{self.cycle.name} is longer than this bus's range from SOC {self.soc[0]:g}")
        return k + int(bad[0]) if len(bad) else None

    def feasible_at(self, k, cand):
        m = len(cand)
        return self._evaluate(np.full(m, self.v[k]), cand, np.full(m, self.dt[k]), np.full(m, self.grade[k]),
                              self.soc[k])["feasible"]

    def cannot_follow(self, k):
        return (f"{self.graph.name}: at t = {self.t[k]:g} s the machine and battery cannot hold even a "
                f"coast-down from {self.v[k] * 3.6:.1f} km/h (SOC {self.soc[k]:.3f})")

    def result(self, corrected):
        rec = {k: np.asarray(v) for k, v in self.rec.items() if k != "feasible"}
        drive = rec["t_m"] > 0
        regen = rec["t_m"] < 0
        braking = ~drive & (rec["t_brake"] < 0)
        modes = np.where(rec["vm"] <= 0, STANDSTILL,
                         np.where(drive, "machine_drive", np.where(regen, "regeneration",
                                                                   np.where(braking, "friction_brake",
                                                                            "coasting")))).tolist()
        return ElectricResult(self.graph.name, self.cycle.name, self.graph, self.t, self.cycle.speed_mps,
                              self.v.copy(), rec, self.soc.copy(), modes, corrected, self.strategy,
                              self.pt.j_driveline)
