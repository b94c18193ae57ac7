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

``PlanetaryStepModel.coast`` is the run's braking and standing interval (the rules'
regeneration order, the dragged engine, the parking charge and its start) on arrays of
storage states: what the dynamic programming sweeps over its grid where the rules, not
the optimiser, decide.  The SOC and the gas volume may be arrays of any shapes that
broadcast (an SOC column against a gas-volume row, and the candidates along the last
axis in ``traction``): each storage's part follows from its own state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hesbus_cli.graph.kinematics import analyse_mode
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.planetary import engine_clutch_slip_torque, mode_inertias, planetary_parts
from hesbus_cli.simulation.starts import (crank_energy, crank_energy_array, electric_crank_energy,
                                          electric_crank_energy_array)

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
    parts = [np.asarray(x, dtype=float) for x in (pump_motor_nm, motor_generator_nm, engine_speed)]
    n = max(x.size for x in parts)
    if all(x.ndim <= 1 and x.size in (1, n) for x in parts):
        # the ECMS's every-step case (scalars and one 1-D grid): numpy's general broadcasting,
        # a few microseconds a call, is most of the cost of a call
        pm, mg, we = (x if x.size == n and x.ndim == 1 else np.full(n, x.item()) for x in parts)
    else:
        pm, mg, we = (x.ravel() for x in np.broadcast_arrays(*parts))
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
        # the modes the rules brake and stand in (``coast``)
        self.coast_reports = {role: analyse_mode(graph, modes[strategy.modes[role]], ref)
                              for role in ("regeneration_low_speed", "regeneration_high_speed", "parking_charge",
                                           "parking_battery_charge")
                              if strategy.modes.get(role) is not None}
        self.ele = ElectricDrive(mg, battery, graph.chassis.accessory_power_w)
        self.hyd = HydraulicDrive(pm, acc, strategy.p_h)
        self.eta_mg = gear_of["mg"].efficiency if "mg" in gear_of else 1.0
        self.eta_pm = gear_of["pm"].efficiency if "pm" in gear_of else 1.0
        self.i_fd, self.eta_fd, self.r = fd.ratio, fd.efficiency, graph.wheels.radius_m
        self.p_acc = graph.chassis.accessory_power_w
        j_mode, split_inertia = mode_inertias(graph, {r.name: r for r in (*self.reports.values(),
                                                                         *self.coast_reports.values())})
        self.j_coast = {role: j_mode[r.name] for role, r in self.coast_reports.items()}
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
            e_mech = crank_energy_array(self.j_crank, w_e, engine_speed_before)
            crank = np.where(starting, electric_crank_energy_array(self.mg, w_e, e_mech, dt) / dt, 0.0)
        t_acc = np.where(on & (w_e > 0), self.p_acc / np.where(w_e > 0, w_e, 1.0), 0.0)
        extra = np.where(on, 0.0, self.p_acc) + crank
        soc_new, _, ok_b = self.ele.apply_array(np.abs(w_mg), t_mg, soc, dt, extra)
        if split.any():
            # the split's M/G holds the reaction whatever its power (near its standstill speed it
            # may draw power while it brakes): the battery's limits only, as ``_split_traction``
            p_term = np.where(t_mg == 0.0, 0.0, self.mg.electric_power_array(np.abs(w_mg), t_mg)) + extra
            p_dis, p_chg = self.ele.power_limits_array(soc, dt)
            ok_b = np.where(split, (p_term <= p_dis + 1e-6) & (p_term >= -p_chg - 1e-6), ok_b)
        if np.ndim(v_gas) == 0:
            # one gas volume (the ECMS's step): its pressure and the unit's limits once
            v_new, t_done, ok_h = self._pump_motor_from(w_pm, t_pm, float(v_gas), dt)
        else:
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

    def _pump_motor_from(self, w_pm, t_pm, v_gas: float, dt: float):
        """``HydraulicDrive.apply_from`` of the candidates' P/M torques from one gas volume:
        where every candidate that works the P/M turns it at one speed (parallel mode 1's two
        roles; the others leave it idle), that one interval in floats
        (``HydraulicDrive.apply_interval_from``, element by element ``apply_from``'s numbers
        with fewer array operations), an idle P/M leaving the gas as it is."""
        works = t_pm != 0.0
        on = np.flatnonzero(works)
        if not len(on):
            return np.full(len(t_pm), v_gas), t_pm, np.ones(len(t_pm), dtype=bool)
        w_on = w_pm[on]
        w = float(w_on[0])
        if (w_on != w).any():
            return self.hyd.apply_from(w_pm, t_pm, v_gas, dt)
        limits = self.hyd.limits_of_interval(self.pm.speed_terms(w), v_gas)
        v_on, t_on, ok_on = self.hyd.apply_interval_from(w, t_pm[on], v_gas, dt, 2, limits)
        v_new = np.full(len(t_pm), v_gas)
        t_done = np.zeros(len(t_pm))
        ok = np.ones(len(t_pm), dtype=bool)
        v_new[on], t_done[on], ok[on] = v_on, t_on, ok_on
        return v_new, t_done, ok

    # ------------------------------------------------------------------ braking and standing
    def coast(self, st, dem, soc, v_gas, dt: float, engine_was_on=True, engine_speed_before: float = 0.0) -> dict:
        """A braking or standing interval (``dem``: vm ≤ 0, or a wheel torque demand ≤ 0) as the
        run's step does it under the rules of ``st`` (``planetary.PlanetaryRun``): braking, the
        P/M first (below p_h), then the M/G (below its highest SOC), then the dragged engine
        of regeneration 1 and the friction brake, none below the regeneration speed;
        standing, the engine charging the accumulator through the P/M below the parking
        threshold (a start where it was stopped, cranked by the M/G from the battery).

        ``soc`` and ``v_gas`` broadcast against each other (and ``engine_was_on``); returns
        arrays of their shape: ``fuel_rate`` [kg/s], ``soc`` and ``gas_volume`` after,
        ``engine_on``, ``starting``, and ``engine_speed`` [rad/s] (a dragged engine's
        speed, from which a start in the next interval cranks)."""
        eng, acc, hyd, ele = self.eng, self.acc, self.hyd, self.ele
        soc = np.asarray(soc, dtype=float)
        v_gas = np.asarray(v_gas, dtype=float)
        shape = np.broadcast_shapes(soc.shape, v_gas.shape, np.shape(engine_was_on))
        vm, a, t_w = dem[0], dem[1], dem[2]
        w_d = vm / self.r * self.i_fd
        al_d = a / self.r * self.i_fd
        zeros = np.zeros(shape)
        fuel, w_e, on, starting = zeros, zeros, np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
        names = {"engine": eng.name, "motor_generator": self.mg.name, "pump_motor": self.pm.name}
        scalar = lambda f, x: np.vectorize(lambda y: float(f(float(y))), otypes=[float])(x)
        extra = self.p_acc              # the accessories from the battery while the engine is stopped
        if vm > 0:
            rep = self.coast_reports[st.regeneration_role(vm)]
            t_d = (t_w / (self.i_fd * self.eta_fd) if t_w >= 0 else t_w * self.eta_fd / self.i_fd) \
                + self.j_coast[st.regeneration_role(vm)] * al_d
            remaining = np.full(shape, t_d)
            share = {}
            if st.regeneration_allowed(vm):
                for src in st.REGENERATION_ORDER:
                    ratio = rep.ratios.get(names[src])
                    if ratio is None:
                        continue
                    active = remaining < -1e-9
                    w_s = abs(ratio) * w_d
                    mesh = rep.mesh_efficiency.get(names[src], 1.0)
                    if src == "pump_motor":
                        cap = scalar(lambda v: hyd.regen_cap(w_s, v, dt) if st.may_regenerate(src, acc.pressure(v))
                                     else 0.0, v_gas) * abs(ratio) / (self.eta_pm * mesh)
                    else:
                        cap = scalar(lambda s: ele.regen_cap(w_s, s, dt) if st.may_regenerate(src, s) else 0.0,
                                     soc) * abs(ratio) / (self.eta_mg * mesh)
                    c = np.where(active, np.maximum(remaining, -cap), 0.0)
                    share[src] = (c, ratio, mesh)
                    remaining = remaining - c
                e_ratio = rep.ratios.get(names["engine"])
                if e_ratio:
                    w_e = np.full(shape, e_ratio * w_d)     # dragged, fuel cut
            soc_new, v_new = np.broadcast_to(soc, shape), np.broadcast_to(v_gas, shape)
            if "motor_generator" in share or extra > 0:
                c, ratio, mesh = share.get("motor_generator", (zeros, rep.ratios.get(names["motor_generator"], 0.0),
                                                                1.0))
                w_mg = (ratio or 0.0) * w_d
                p_shaft = _machine_power_array(_machine_power_array(c * w_d, mesh), self.eta_mg)
                t_mg = p_shaft / w_mg if abs(w_mg) > 1e-6 else zeros
                soc_new = ele.apply_array(abs(w_mg), t_mg * (1 if w_mg >= 0 else -1), soc, dt, extra)[0]
            if "pump_motor" in share:
                c, ratio, mesh = share["pump_motor"]
                w_pm = ratio * w_d
                p_shaft = _machine_power_array(_machine_power_array(c * w_d, mesh), self.eta_pm)
                t_pm = p_shaft / abs(w_pm) if abs(w_pm) > 1e-9 else zeros
                v_new = hyd.apply_array(abs(w_pm), t_pm, v_gas, dt)[0]
            return {"fuel_rate": fuel, "soc": np.broadcast_to(soc_new, shape), "gas_volume": np.broadcast_to(v_new, shape),
                    "engine_on": on, "starting": starting, "engine_speed": w_e}
        # standing: the parking charge below its threshold (Table 1's first parking row)
        rep = self.coast_reports.get("parking_charge")
        soc_new, v_new = np.broadcast_to(soc, shape), np.broadcast_to(v_gas, shape)
        if rep is not None and st.parking_charge_below is not None:
            want = np.broadcast_to(np.asarray(acc.pressure(v_gas)) < st.parking_charge_below, shape)
            if want.any():
                w_park = st.parking_engine_speed
                ratio_pm = rep.ratios.get(names["pump_motor"], 0.0)
                w_pm = abs(ratio_pm) * w_park
                mesh = rep.mesh_efficiency.get(names["engine"], 1.0)
                cap = scalar(lambda v: hyd.regen_cap(w_pm, v, dt), v_gas)
                t_e_member = np.minimum(cap * abs(ratio_pm) / (self.eta_pm * mesh), float(eng.max_torque(w_park)))
                t_member = -t_e_member * mesh / abs(ratio_pm) if ratio_pm else np.zeros_like(t_e_member)
                p_member = t_member * w_pm
                p_shaft = _machine_power_array(p_member, self.eta_pm)
                t_pm = p_shaft / w_pm if w_pm > 1e-9 else np.zeros_like(p_shaft)
                v_park, t_done, _ = hyd.apply_array(w_pm, t_pm, v_gas, dt)
                # the accumulator full within the step: the P/M took less, and so did the engine
                p_done = t_done * w_pm
                p_member_done = np.where(p_done > 0, p_done * self.eta_pm, p_done / self.eta_pm)
                t_e = np.where(t_done != t_pm, -p_member_done / (mesh * w_park), t_e_member)
                starting = want & ~np.asarray(engine_was_on, dtype=bool)
                fuel = np.where(want, eng.fuel_rate(np.full(shape, w_park), np.broadcast_to(t_e, shape)
                                                     + self.p_acc / w_park), 0.0) \
                    + np.where(starting, self.start_fuel / dt, 0.0)
                crank = electric_crank_energy(self.mg, w_park, crank_energy(self.j_crank, w_park, engine_speed_before),
                                              dt) / dt
                soc_run = ele.apply_array(0.0, 0.0, soc, dt, np.where(starting, crank, 0.0))[0]
                soc_off = ele.apply_array(0.0, 0.0, soc, dt, extra)[0]
                soc_new = np.where(want, soc_run, soc_off)
                v_new = np.where(want, v_park, v_gas)
                on = want
                w_e = np.where(want, w_park, 0.0)
                return {"fuel_rate": np.broadcast_to(fuel, shape), "soc": np.broadcast_to(soc_new, shape),
                        "gas_volume": np.broadcast_to(v_new, shape), "engine_on": on, "starting": starting,
                        "engine_speed": w_e}
        if extra > 0:
            soc_new = np.broadcast_to(ele.apply_array(0.0, 0.0, soc, dt, extra)[0], shape)
        return {"fuel_rate": fuel, "soc": soc_new, "gas_volume": v_new, "engine_on": on, "starting": starting,
                "engine_speed": w_e}


    def parking_battery_cap(self, st, soc: float, dt: float) -> float:
        """The largest engine torque [N·m] of the standing battery charge (Section 2.5: the
        engine drives the M/G, the mode ``parking_battery_charge``) at the strategy's parking
        speed: what the M/G may return to the battery there (``ElectricDrive.regen_cap``),
        carried back through its gear pair and the meshes, within the engine's full load less
        the accessories' torque; 0 where the strategy names no such mode."""
        rep = self.coast_reports.get("parking_battery_charge")
        if rep is None:
            return 0.0
        w_park = st.parking_engine_speed
        ratio = rep.ratios.get(self.mg.name, 0.0)
        mesh = rep.mesh_efficiency.get(self.eng.name, 1.0)
        cap = self.ele.regen_cap(abs(ratio) * w_park, soc, dt) * abs(ratio) / (self.eta_mg * mesh)
        return max(0.0, min(cap, float(self.eng.max_torque(w_park)) - self.p_acc / w_park))

    def parking_battery(self, st, engine_torque, soc, v_gas, dt: float, engine_was_on=True,
                        engine_speed_before: float = 0.0) -> dict:
        """Standing, the engine at the strategy's parking speed driving the M/G at each
        candidate engine torque [N·m] (the accessories' torque besides), as the run's step does
        it (``planetary.PlanetaryRun``; a start cranked by the M/G from the battery where the
        engine was stopped).  ``engine_torque``, ``soc`` and ``v_gas`` broadcast against each
        other; returns arrays of their shape: ``fuel_rate`` [kg/s], ``soc`` and ``gas_volume``
        after (the accumulator untouched), ``ok`` (the M/G and the battery can take it, the
        engine can give it), ``engine_on``, ``starting``, ``crank_power_w``, ``engine_speed``."""
        eng = self.eng
        rep = self.coast_reports["parking_battery_charge"]
        w_park = st.parking_engine_speed
        ratio = rep.ratios[self.mg.name]
        mesh = rep.mesh_efficiency.get(eng.name, 1.0)
        t_e = np.asarray(engine_torque, dtype=float)
        shape = np.broadcast_shapes(t_e.shape, np.shape(soc), np.shape(v_gas), np.shape(engine_was_on))
        w_mg = abs(ratio * w_park)
        # the engine's power less the meshes' loss reaches the M/G's member; its gear pair loses
        # its share of the rest (generating: member power times the pair's efficiency)
        p_shaft = _machine_power_array(-t_e * w_park * mesh, self.eta_mg)
        t_mg = p_shaft / w_mg
        starting = np.broadcast_to(~np.asarray(engine_was_on, dtype=bool), shape)
        crank = np.where(starting, electric_crank_energy(
            self.mg, w_park, crank_energy(self.j_crank, w_park, engine_speed_before), dt) / dt, 0.0)
        soc_new, _, ok_b = self.ele.apply_array(w_mg, t_mg, soc, dt, crank)
        t_total = t_e + self.p_acc / w_park
        fuel = eng.fuel_rate(np.full(shape, w_park), np.broadcast_to(t_total, shape)) \
            + np.where(starting, self.start_fuel / dt, 0.0)
        ok = ok_b & (t_e >= 0.0) & (t_total <= float(eng.max_torque(w_park)) * (1 + 1e-9) + 1e-6)
        return {"fuel_rate": np.broadcast_to(fuel, shape), "soc": np.broadcast_to(soc_new, shape),
                "gas_volume": np.broadcast_to(v_gas, shape), "ok": np.broadcast_to(ok, shape),
                "engine_on": np.ones(shape, dtype=bool), "starting": starting,
                "crank_power_w": np.broadcast_to(crank, shape), "engine_speed": np.full(shape, w_park)}


def _machine_power_array(member_power, eta):
    """``planetary._machine_power`` on arrays: shaft power of a machine behind a gear pair (or
    the meshes) of efficiency eta."""
    return np.where(member_power > 0, member_power / eta, member_power * eta)

