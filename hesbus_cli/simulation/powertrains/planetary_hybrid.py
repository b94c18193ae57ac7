"""The planetary hybrid: sources joined by planetary sets, clutches and brakes, in
the modes its vehicle file declares (the HESV's Table 1).

Runs mode by mode (``simulation.planetary.PlanetaryRun``).  At full load each
traction mode the strategy names (parallel mode 1 with every source,
parallel mode 2, the power split) gives what its sources can: the engine at
full load (slipping its clutch at idle below idle speed, within the clutch's
Eq. (12) torque), the machines at their envelope within what the storages
(as full as the strategy lets them be) can give, each through the mode's
ratio from the graph's kinematics and the gear pairs' efficiencies.  The
launch follows the same physics as the chain buses: the engine's Eq. (2)
lag, the machines' Eq. (3) lag, and the inertia of every shaft that turns
with the wheels in the mode (the engine's only while its clutch does not slip).
"""

from __future__ import annotations

import math

import numpy as np

from hesbus_cli.components.planetary import ShaftClutch
from hesbus_cli.simulation.core import DriveForce, LaunchStep
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.planetary import PlanetaryRun, planetary_parts

TRACTION_ROLES = ("electric_with_engine", "direct", "power_split")


class PlanetaryHybrid:
    type = "planetary_hybrid"
    needs_strategy = True

    # what its runs ask the strategy at each step (``planetary.PlanetaryRun``)
    strategy_calls = ("traction_roles", "source_order", "may_drive", "regeneration_role", "regeneration_allowed",
                      "may_regenerate", "parking_charge_wanted", "choose_traction")

    @staticmethod
    def forward_plant():
        """Its dynamics for the forward method (``simulation.forward``), imported when asked."""
        from hesbus_cli.simulation.powertrains.planetary_forward import PlanetaryForward
        return PlanetaryForward

    def performance_levels(self) -> dict:
        """The storage levels the performance checks start from, as the backward method's
        (``__init__``): the battery at the file's SOC, the accumulator at p_h."""
        return {self.mg.storage: self.soc, self.pm.storage: self.acc.pressure(self.vgas)}

    def __init__(self, graph):
        self.graph = graph
        eng, mg, pm, battery, acc, reports, gear_of, fd = planetary_parts(graph)
        st = graph.strategy
        self.eng, self.mg, self.pm, self.battery, self.acc, self.fd = eng, mg, pm, battery, acc, fd
        self.reports = {role: reports[st.modes[role]] for role in TRACTION_ROLES}
        self.ele = ElectricDrive(mg, battery)
        self.hyd = HydraulicDrive(pm, acc)
        self.soc = graph.initial_levels[mg.storage]
        self.vgas = acc.gas_volume(min(st.p_h, acc.full_pressure))
        self.eta_mg = gear_of["mg"].efficiency if "mg" in gear_of else 1.0
        self.eta_pm = gear_of["pm"].efficiency if "pm" in gear_of else 1.0
        self.balanced_storage = mg.storage    # the strategy balances the battery's charge
        self.cyclic_storage = pm.storage      # the accumulator runs in cyclic steady state
        self.kinds = {eng.name: "engine", mg.name: "motor_generator", pm.name: "pump_motor"}
        self.clutch_slip = next((c.slip_torque for c in graph.components.values()
                                 if isinstance(c, ShaftClutch) and eng.shaft in c.shafts), None)

    # ------------------------------------------------------------------ runs
    def start(self, cycle, strategy=None, initial_levels=None):
        levels = initial_levels or {}
        return PlanetaryRun(self.graph, cycle, strategy=strategy, initial_soc=levels.get(self.mg.storage),
                            initial_pressure=levels.get(self.pm.storage))

    def cyclic_range(self, strategy) -> tuple:
        """The accumulator's initial pressures to search: empty (precharge) to p_h."""
        return self.acc.min_pressure, min(strategy.p_h, self.acc.full_pressure)

    # ------------------------------------------------------------------ full load
    def source_caps(self, role: str, w_d: float) -> dict:
        """Each running source's largest torque on its own shaft [N·m] in a one-degree-of-
        freedom mode at drive-shaft speed ``w_d``, and its ratio to the drive shaft."""
        rep = self.reports[role]
        eng = self.eng
        out = {}
        for name, ratio in rep.ratios.items():
            kind = self.kinds.get(name)
            w_s = ratio * w_d
            mesh = rep.mesh_efficiency.get(name, 1.0)      # the planetary meshes on its path
            if kind == "engine":
                if w_s > eng.speed_max:
                    continue
                t = float(eng.max_torque(np.array([max(w_s, eng.idle_speed)]))[0])
                if w_s < eng.idle_speed and self.clutch_slip is not None:
                    t = min(t, self.clutch_slip)         # Eq. (12): what the slipping clutch carries
                out[kind] = (t, ratio, mesh)
            elif kind == "motor_generator":
                out[kind] = (self.ele.traction_cap(abs(w_s), self.soc, 1.0), abs(ratio), self.eta_mg * mesh)
            elif kind == "pump_motor":
                out[kind] = (self.hyd.traction_cap(abs(w_s), self.vgas, 1.0), abs(ratio), self.eta_pm * mesh)
        return out

    def split_engine(self, w_d: float) -> tuple[float, float]:
        """The power split at full load: (engine torque that drives the split, engine speed)
        giving the most output torque with the M/G holding the reaction within its envelope;
        the torque is the engine's full load less what makes up the meshes' loss."""
        rep = self.reports["power_split"]
        eng, mg = self.eng, self.mg
        a, b = rep.speed_relations[mg.name]
        tb = rep.torque_balance
        w = np.linspace(eng.idle_speed, eng.speed_max, 60)
        w_sun = a * w_d + b * w
        t_full = eng.max_torque(w)
        t_net = t_full - np.array([rep.split_mesh_loss(t, w_d, x) for t, x in zip(t_full.tolist(), w.tolist())]) / w
        t_e = np.minimum(t_net, np.array([mg.max_torque(x) for x in w_sun]) / abs(tb[mg.name]))
        i = int(np.argmax(t_e))
        return float(t_e[i]), float(w[i])

    def mode_drive_torque(self, role: str, w_d: float) -> float:
        """Steady drive-shaft torque [N·m] of a traction mode at full load."""
        if role == "power_split":
            return self.split_engine(w_d)[0] * self.reports[role].torque_balance["output"]
        return sum(t * ratio * eta for t, ratio, eta in self.source_caps(role, w_d).values())

    def _wheel_force(self, t_d: float) -> float:
        return t_d * self.fd.ratio * self.fd.efficiency / self.graph.wheels.radius_m

    def best_mode(self, v_mps: float) -> tuple[str, float]:
        w_d = v_mps / self.graph.wheels.radius_m * self.fd.ratio
        best_role, best = TRACTION_ROLES[0], -1.0
        for role in TRACTION_ROLES:
            t_d = self.mode_drive_torque(role, w_d)
            if t_d > best:
                best_role, best = role, t_d
        return best_role, best

    def max_drive_force(self, speed_mps, grade: float = 0.0) -> DriveForce:
        role, t_d = self.best_mode(float(speed_mps))
        f = min(self._wheel_force(t_d), float(self.graph.chassis.adhesion_limit(grade)))
        return DriveForce(f, self.reports[role].name)

    def speed_limit_mps(self) -> float:
        """The highest speed a traction mode can run at: each one-degree-of-freedom mode
        while one of its sources is within its speed limit; the power split while the M/G
        can turn at the speed its relation asks with the engine between idle and maximum."""
        r_w = self.graph.wheels.radius_m / self.fd.ratio
        best = 0.0
        for role, rep in self.reports.items():
            if role == "power_split":
                a, b = rep.speed_relations[self.mg.name]
                w_mg = self.mg.model.max_speed
                # |a w_d + b w_e| <= w_mg for some w_e in [idle, max]: the largest such w_d
                w_e = self.eng.speed_max if b < 0 else self.eng.idle_speed
                w_d = (w_mg - b * w_e) / a if a > 0 else 0.0
            else:
                limits = {"engine": self.eng.speed_max, "motor_generator": self.mg.model.max_speed,
                          "pump_motor": self.pm.max_speed}
                w_d = max((limits[self.kinds[n]] / abs(k) for n, k in rep.ratios.items() if k), default=0.0)
            best = max(best, w_d * r_w)
        return best

    def mode_mass_kg(self, role: str, engine_coupled: bool) -> float:
        """The vehicle's equivalent mass in a mode: every shaft turning with the drive
        shaft counted through its ratio (the engine's only while it is coupled); in the
        power split the shafts whose speed follows the drive shaft at a held engine speed."""
        g = self.graph
        ch = g.chassis
        if ch.rotating_mass_factor is not None:
            return ch.mass_kg * ch.rotating_mass_factor
        r, i_fd = g.wheels.radius_m, self.fd.ratio
        j = g.shaft_inertia
        skip = {g.wheel_shaft, g.ratio_reference_shaft}
        rep = self.reports[role]
        j_d = j.get(self.fd.input, 0.0)
        if role == "power_split":
            j_d += sum(j.get(sh, 0.0) * a * a for sh, (a, _) in rep.shaft_relations.items() if sh not in skip)
        else:
            j_d += sum(j.get(sh, 0.0) * ratio * ratio for sh, ratio in rep.shaft_ratios.items()
                       if sh not in skip and (engine_coupled or sh != self.eng.shaft))
        return ch.mass_kg + (j.get(g.wheel_shaft, 0.0) + j_d * i_fd ** 2) / r ** 2

    def launch(self):
        return PlanetaryLaunch(self)


class PlanetaryLaunch:
    """Full demand from standstill: each step the traction mode that can give the most,
    each source's torque lagging its command (Eq. 2 for the engine, Eq. 3 for the
    machines), the equivalent mass of the mode."""

    def __init__(self, pt: PlanetaryHybrid):
        self.pt = pt
        self.torque = {"engine": 0.0, "motor_generator": 0.0, "pump_motor": 0.0}
        self.tau = {"engine": pt.eng.time_constant_s,
                    "motor_generator": getattr(pt.mg, "time_constant_s", 0.0),
                    "pump_motor": getattr(pt.pm, "time_constant_s", 0.0)}

    def _lag(self, kind: str, command: float, dt: float) -> float:
        tau = self.tau[kind]
        t = self.torque[kind]
        t = command if tau <= 0 else t + (command - t) * min(1.0, dt / tau)
        self.torque[kind] = t
        return t

    def step(self, v: float, dt: float) -> LaunchStep:
        pt = self.pt
        eng = pt.eng
        w_d = v / pt.graph.wheels.radius_m * pt.fd.ratio
        role, _ = pt.best_mode(v)
        if role == "power_split":
            t_cmd, w_e = pt.split_engine(w_d)
            t_e = self._lag("engine", t_cmd, dt)
            for kind in ("motor_generator", "pump_motor"):
                self._lag(kind, 0.0, dt)
            t_d = t_e * pt.reports[role].torque_balance["output"]
            coupled = True
        else:
            caps = pt.source_caps(role, w_d)
            t_d = 0.0
            w_e, t_e, coupled = 0.0, 0.0, False
            for kind in self.torque:
                if kind not in caps:
                    self._lag(kind, 0.0, dt)
                    continue
                cmd, ratio, eta = caps[kind]
                t = self._lag(kind, cmd, dt)
                t_d += t * ratio * eta
                if kind == "engine":
                    w_in = ratio * w_d
                    coupled = w_in >= eng.idle_speed      # below idle its clutch slips
                    w_e, t_e = max(w_in, eng.idle_speed), t
        record = {"mode": pt.reports[role].name, "engine_speed_rpm": w_e * 30 / math.pi, "engine_torque_nm": t_e}
        return LaunchStep(pt._wheel_force(t_d), pt.mode_mass_kg(role, coupled), record)
