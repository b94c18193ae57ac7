"""A planetary hybrid's (the HESV's) traction interval on arrays of candidate controls:
what an optimising strategy weighs (the ECMS at each step), from the same components,
mode kinematics and step physics as the run (``simulation.planetary``).

A control of one traction interval is a traction role (Table 1's mode for it, named by
the strategy: ``electric`` parallel mode 1 without the engine, ``electric_with_engine``
parallel mode 1, ``direct`` parallel mode 2, ``power_split``) and its split:

- in a one-degree-of-freedom mode the P/M's and the M/G's drive-shaft torques [N·m]
  (> 0 driving, < 0 the engine charging the storage through it while the bus drives);
  the engine gives the rest, and runs where the rest is positive;
- in the power split the engine speed [rad/s]: the M/G's torque follows from the output
  torque (the torque balance), its power from its speed (the speed relation).

``PlanetaryStepModel.traction`` gives, for every candidate at once, the engine's fuel
rate, the battery's SOC and the accumulator's gas volume after the interval, and
whether the engine, the machines and the storages can do it: each source's operating
point as the run's step computes it (``planetary._parallel_traction`` /
``_split_traction`` and the operating points that follow from the shares), then the
engine's fuel map, ``ElectricDrive.apply_array`` and ``HydraulicDrive.apply_array``
(the array twins of the drives the run applies), once for all candidates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hesbus_cli.graph.kinematics import analyse_mode
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.planetary import engine_clutch_slip_torque, mode_inertias, planetary_parts
from hesbus_cli.simulation.starts import crank_energy, electric_crank_energy

TOL = 1e-6
ROLES = ("electric", "electric_with_engine", "direct", "power_split")
SPLIT = ROLES.index("power_split")


@dataclass
class Controls:
    """Candidate controls of one traction interval, as arrays of one length."""

    role: np.ndarray                 # index into ``ROLES``
    pump_motor_nm: np.ndarray        # P/M drive-shaft torque (one-degree-of-freedom modes)
    motor_generator_nm: np.ndarray   # M/G drive-shaft torque (one-degree-of-freedom modes)
    engine_speed: np.ndarray         # rad/s (power split; 0 elsewhere)

    def __len__(self):
        return len(self.role)

    @staticmethod
    def join(parts: list) -> "Controls":
        if not parts:
            return controls("electric", np.zeros(0))
        return Controls(*(np.concatenate([getattr(p, f) for p in parts])
                          for f in ("role", "pump_motor_nm", "motor_generator_nm", "engine_speed")))

    def at(self, j: int) -> tuple:
        """(role name, P/M drive-shaft torque, M/G drive-shaft torque, engine speed) of candidate j."""
        return (ROLES[int(self.role[j])], float(self.pump_motor_nm[j]), float(self.motor_generator_nm[j]),
                float(self.engine_speed[j]))


def controls(role: str, pump_motor_nm=0.0, motor_generator_nm=0.0, engine_speed=0.0) -> Controls:
    """Candidates of one role, the splits broadcast against each other."""
    pm, mg, we = np.broadcast_arrays(np.asarray(pump_motor_nm, dtype=float),
                                     np.asarray(motor_generator_nm, dtype=float),
                                     np.asarray(engine_speed, dtype=float))
    pm, mg, we = pm.ravel(), mg.ravel(), we.ravel()
    return Controls(np.full(len(pm), ROLES.index(role)), pm, mg, we)


def grid_controls(role: str, pump_motor_nm, motor_generator_nm) -> Controls:
    """Every pair of the P/M's and the M/G's candidate torques (1-D arrays) of one role."""
    pm, mg = np.asarray(pump_motor_nm, dtype=float), np.asarray(motor_generator_nm, dtype=float)
    n = len(pm) * len(mg)
    return Controls(np.full(n, ROLES.index(role)), np.repeat(pm, len(mg)), np.tile(mg, len(pm)), np.zeros(n))


class PlanetaryStepModel:
    """The traction interval physics of one planetary hybrid, on arrays of controls."""

    def __init__(self, graph, strategy):
        """``strategy``: names the mode of each role (``strategy.modes``) and the regeneration
        limit of the accumulator (``p_h``), as in the run."""
        eng, mg, pm, battery, acc, _, gear_of, fd = planetary_parts(graph)
        self.graph, self.eng, self.mg, self.pm, self.battery, self.acc = graph, eng, mg, pm, battery, acc
        modes = {m.name: m for m in graph.modes}
        ref = graph.ratio_reference_shaft
        self.reports = {role: analyse_mode(graph, modes[strategy.modes[role]], ref) for role in ROLES}
        self.ele = ElectricDrive(mg, battery, graph.chassis.accessory_power_w)
        self.hyd = HydraulicDrive(pm, acc, strategy.p_h)
        self.eta_mg = gear_of["mg"].efficiency if "mg" in gear_of else 1.0
        self.eta_pm = gear_of["pm"].efficiency if "pm" in gear_of else 1.0
        self.i_fd, self.eta_fd, self.r = fd.ratio, fd.efficiency, graph.wheels.radius_m
        self.p_acc = graph.chassis.accessory_power_w
        j_mode, split_inertia = mode_inertias(graph, {r.name: r for r in self.reports.values()})
        self.split_inertia = split_inertia[self.reports["power_split"].name]
        self.clutch_slip = engine_clutch_slip_torque(graph, eng)
        self.j_crank = graph.shaft_inertia.get(eng.shaft, 0.0)
        self.start_fuel = getattr(eng, "start_fuel_kg", 0.0)
        self.lhv = eng.model.lhv_j_per_kg
        names = {"engine": eng.name, "motor_generator": mg.name, "pump_motor": pm.name}
        # per role (index): each source's ratio to the drive shaft and mesh efficiency (0: not coupled)
        col = lambda src, what: np.array([getattr(self.reports[r], what).get(names[src], 0.0 if what == "ratios"
                                                                               else 1.0) for r in ROLES])
        self.ratio = {src: col(src, "ratios") for src in names}
        self.mesh = {src: col(src, "mesh_efficiency") for src in names}
        self.j_role = np.array([j_mode[self.reports[r].name] for r in ROLES])
        self.mode_names = [self.reports[r].name for r in ROLES]
        # the engine's peak torque: the split's output torque is at most this × its ratio
        self.engine_peak_torque = float(np.max(eng.max_torque(np.linspace(eng.idle_speed, eng.speed_max, 200))))

    # ------------------------------------------------------------------ the interval's numbers
    def drive_shaft(self, dem) -> tuple:
        """(drive-shaft speed rad/s, its acceleration rad/s², the road's drive-shaft torque N·m)
        of an interval with a positive wheel torque demand ``dem`` (``planetary.DEMAND_KEYS``)."""
        vm, a, t_w = dem[0], dem[1], dem[2]
        w_d = vm / self.r * self.i_fd
        return w_d, a / self.r * self.i_fd, t_w / (self.i_fd * self.eta_fd)

    def source_caps(self, role: str, dem, soc: float, v_gas: float, dt: float) -> dict:
        """Each machine's drive-shaft torque range in a one-degree-of-freedom role, as the run
        computes its caps (``_parallel_traction``; braking caps for charging): kind ->
        (largest charging torque as a negative number, largest driving torque); a machine the
        mode does not couple is absent."""
        w_d = self.drive_shaft(dem)[0]
        j = ROLES.index(role)
        out = {}
        for src, drive, eta in (("pump_motor", self.hyd, self.eta_pm), ("motor_generator", self.ele, self.eta_mg)):
            ratio = self.ratio[src][j]
            if not ratio:
                continue
            w_s, mesh = abs(ratio) * w_d, self.mesh[src][j]
            state = v_gas if src == "pump_motor" else soc
            drive_cap = drive.traction_cap(w_s, state, dt) * abs(ratio) * eta * mesh
            charge_cap = drive.regen_cap(w_s, state, dt) * abs(ratio) / (eta * mesh)
            out[src] = (-charge_cap, max(0.0, drive_cap))
        return out

    def engine_drive_cap(self, role: str, dem) -> float:
        """The drive-shaft torque [N·m] the engine can give in a one-degree-of-freedom role (its
        full load through its ratio, within its clutch's slip torque below idle; 0 where the
        mode does not couple it or it would turn too fast), as ``traction`` bounds it."""
        eng = self.eng
        j = ROLES.index(role)
        r_e = self.ratio["engine"][j]
        w_in = r_e * self.drive_shaft(dem)[0]
        if not r_e or w_in > eng.speed_max:
            return 0.0
        cap = float(eng.max_torque(float(max(w_in, eng.idle_speed))))
        if w_in < eng.idle_speed and self.clutch_slip is not None:
            cap = min(cap, self.clutch_slip)
        return cap * r_e * self.mesh["engine"][j]

    def split_speeds(self, dem) -> tuple:
        """(lowest, highest) engine speed of the power split at this interval: idle to the
        engine's top speed, and no faster than the M/G may turn."""
        rep = self.reports["power_split"]
        a_mg, b_mg = rep.speed_relations[self.mg.name]
        w_d = self.drive_shaft(dem)[0]
        lo, hi = self.eng.idle_speed, self.eng.speed_max
        w_mg = self.mg.model.max_speed
        # |a w_d + b w_e| <= w_mg
        bounds = sorted(((w_mg - a_mg * w_d) / b_mg, (-w_mg - a_mg * w_d) / b_mg))
        return max(lo, bounds[0]), min(hi, bounds[1])

    def split_zero_speed(self, dem) -> float:
        """The engine speed at which the split's M/G stands still (no M/G power)."""
        rep = self.reports["power_split"]
        a_mg, b_mg = rep.speed_relations[self.mg.name]
        return min(self.eng.speed_max, max(self.eng.idle_speed, -a_mg * self.drive_shaft(dem)[0] / b_mg))

    # ------------------------------------------------------------------ candidates
    def traction(self, c: Controls, dem, soc: float, v_gas: float, dt: float, engine_was_on: bool = True,
                 engine_speed_before: float = 0.0, split_before: bool = False) -> dict:
        """Every candidate of a traction interval (a positive wheel torque demand): a dict of
        arrays ``fuel_rate`` [kg/s] (a start's fuel included), ``soc`` and ``gas_volume``
        [m³] after the interval, ``ok`` (the engine, both machines and both storages can do
        it), ``engine_on``, ``starting`` (runs now, stopped in the interval before),
        ``crank_power_w`` (the battery's cranking power of a start), ``engine_speed``.

        ``engine_was_on``: the engine ran in the interval before (a run's first interval
        counts as one: nothing starts there); ``engine_speed_before``: its speed there (a
        dragged engine cranks from it; the split's engine accelerates from it where
        ``split_before``, the interval before in the split too)."""
        eng = self.eng
        w_d, al_d, t_d_road = self.drive_shaft(dem)
        role = c.role.astype(int)
        split = role == SPLIT
        t_d = t_d_road + self.j_role[role] * al_d
        r_e, r_mg, r_pm = self.ratio["engine"][role], self.ratio["motor_generator"][role], self.ratio["pump_motor"][role]
        m_e, m_mg, m_pm = self.mesh["engine"][role], self.mesh["motor_generator"][role], self.mesh["pump_motor"][role]
        pm_d = np.where(split | (r_pm == 0), 0.0, c.pump_motor_nm)
        mg_d = np.where(split | (r_mg == 0), 0.0, c.motor_generator_nm)
        # ---- one-degree-of-freedom modes: the engine gives the rest through its ratio
        rest = t_d - pm_d - mg_d
        has_e = r_e != 0
        on1 = has_e & (rest > 1e-9)
        w_in = r_e * w_d
        w_e1 = np.maximum(w_in, eng.idle_speed)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_e1 = np.where(on1, rest / np.where(has_e, r_e * m_e, 1.0), 0.0)
        full1 = eng.max_torque(w_e1)
        cap1 = full1
        if self.clutch_slip is not None:
            cap1 = np.where(w_in < eng.idle_speed, np.minimum(cap1, self.clutch_slip), cap1)
        ok1 = np.where(has_e, rest >= -TOL, np.abs(rest) <= TOL) \
            & (~on1 | ((t_e1 <= cap1 * (1 + 1e-9) + 1e-6) & (w_in <= eng.speed_max * (1 + 1e-9))))
        p_mg_member1 = _machine_power_array(mg_d * w_d, m_mg)
        p_pm_member = _machine_power_array(pm_d * w_d, m_pm)
        # ---- the power split (``_split_traction``'s operating point at the candidate speeds)
        rep = self.reports["power_split"]
        a_mg, b_mg = rep.speed_relations[self.mg.name]
        j_a, j_b, j_c = self.split_inertia
        w_e2 = np.where(split, c.engine_speed, eng.idle_speed)
        al_e = (w_e2 - engine_speed_before) / dt if split_before else 0.0
        q_d, q_e = j_a * al_d + j_b * al_e, j_b * al_d + j_c * al_e
        t_sun = (t_d + q_d) / a_mg
        t_e2 = q_e - b_mg * t_sun
        w_sun = a_mg * w_d + b_mg * w_e2
        mesh_loss = rep.split_mesh_loss(t_e2, w_d, w_e2)
        t_e2 = t_e2 + mesh_loss / w_e2
        full2 = eng.max_torque(w_e2)
        ok2 = (t_e2 <= full2 * (1 + 1e-9)) \
            & (np.abs(t_sun) <= self.mg.max_torque_array(np.abs(w_sun)) * (1 + 1e-9)) \
            & (w_e2 >= eng.idle_speed) & (w_e2 <= eng.speed_max)
        # ---- both together: the sources' operating points
        on = np.where(split, True, on1)
        w_e = np.where(split, w_e2, np.where(on1, w_e1, 0.0))
        t_e = np.where(split, t_e2, t_e1)
        w_mg = np.where(split, w_sun, r_mg * w_d)
        p_mg_shaft = _machine_power_array(np.where(split, t_sun * w_sun, p_mg_member1), self.eta_mg)
        w_pm = np.abs(r_pm * w_d)
        p_pm_shaft = _machine_power_array(p_pm_member, self.eta_pm)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_mg = np.where(np.abs(w_mg) > 1e-6, p_mg_shaft / np.abs(w_mg), 0.0)
            t_pm = np.where(w_pm > 1e-9, p_pm_shaft / w_pm, 0.0)
        # ---- an engine start: cranked by the M/G from the battery (``simulation.starts``)
        starting = on & (not engine_was_on)
        crank = np.zeros(len(c))
        if starting.any():
            for w in np.unique(w_e[starting]).tolist():
                e_mech = crank_energy(self.j_crank, w, engine_speed_before)
                crank[starting & (w_e == w)] = electric_crank_energy(self.mg, w, e_mech, dt) / dt
        t_acc = np.where(on & (w_e > 0), self.p_acc / np.where(w_e > 0, w_e, 1.0), 0.0)
        extra = np.where(on, 0.0, self.p_acc) + crank
        soc_new, _, ok_b = self.ele.apply_array(np.abs(w_mg), t_mg, soc, dt, extra)
        if split.any():
            # the split's M/G holds the reaction whatever its power (near its standstill speed it
            # may draw power while it brakes): the battery's limits only, as ``_split_traction``
            p_term = np.where(t_mg == 0.0, 0.0, self.mg.electric_power_array(np.abs(w_mg), t_mg)) + extra
            p_dis, p_chg = self.ele.power_limits_array(soc, dt)
            ok_b = np.where(split, (p_term <= p_dis + 1e-6) & (p_term >= -p_chg - 1e-6), ok_b)
        v_new, t_done, ok_h = self.hyd.apply_array(w_pm, t_pm, v_gas, dt)
        # the accumulator running full or empty within the interval leaves the demand unmet
        # (motoring) or the engine working for fluid that does not go in (pumping)
        ok_h = ok_h & (np.abs(t_done - t_pm) <= 1e-9 * np.maximum(1.0, np.abs(t_pm)))
        t_total = t_e + t_acc
        fuel = np.where(on, eng.fuel_rate(np.where(on, w_e, eng.idle_speed), np.where(on, t_total, 0.0)), 0.0)
        fuel = fuel + np.where(starting, self.start_fuel / dt, 0.0)
        ok = np.where(split, ok2, ok1) & ok_b & ok_h \
            & (~on | ((t_total <= np.where(split, full2, full1) * (1 + 1e-9) + 1e-6)
                      & (w_e <= eng.speed_max * (1 + 1e-9))))
        return {"fuel_rate": fuel, "soc": soc_new, "gas_volume": v_new, "ok": ok, "engine_on": on,
                "starting": starting, "crank_power_w": crank, "engine_speed": w_e}


def _machine_power_array(member_power, eta):
    """``planetary._machine_power`` on arrays: shaft power of a machine behind a gear pair (or
    the meshes) of efficiency eta."""
    return np.where(member_power > 0, member_power / eta, member_power * eta)

