"""The forward plant of the planetary hybrid (the HESV): its dual planetary set
by Eq. (11)'s dynamics, the modes of its strategy chosen from the driver's
demand (the rules', or a weighing strategy's: ``PlanetaryForward._weighed``).

States, integrated at the driver loop's fixed step (``simulation.forward``):
the vehicle's speed; the engine's speed wherever it is not tied to the wheels
(declutched and idling or being brought to its clutch's speed, slipping its
clutch below idle, and in the power split, where it is the free speed of the
two-degree-of-freedom set); the M/G's speed while it is free of the set
between two modes; the battery's SOC and the accumulator's gas volume; the engine's torque behind Eq. (2)'s lag (rising; a fuel cut drops it
at once) and the M/G's behind Eq. (3)'s (exact over a step), as the chain
plants do.

Kinematics and losses are the graph's, per mode (``graph.kinematics`` through
``planetary.planetary_parts``): in a one-degree-of-freedom mode every shaft
turns at its ratio to the drive shaft, each source's torque reaching it
through its gear pair and its mesh efficiency in the direction its power flows
(``ModeReport.mesh_efficiency``); in the power split every shaft's speed is
``a ω_d + b ω_e`` and Lagrange's equations of the lossless set (Eq. 11 with
its inertias, the rotors' energy ½ (A ω_d² + 2 B ω_d ω_e + C ω_e²)) give both
accelerations from the engine's and the M/G's torques and the load,

    a_mg T_mg − T_d = A α_d + B α_e,     T_e' + b_mg T_mg = B α_d + C α_e,

the meshes' loss (``ModeReport.split_mesh_loss``) made up by the engine (T_e'
is what reaches the set).  The vehicle, its wheels and the drive shaft are
one more inertia on the drive shaft, behind the final drive's efficiency.

Control: each ``DECISION_S`` (the backward run's interval) the strategy decides the mode
(``planetary.PlanetaryRun``'s own rules: its band, dwell and fallbacks, ``parallel_traction``
and ``split_traction``, on the driver's mean drive-shaft demand over the second before instead
of the trace's), at once where the driver turns from drive to brake, where the held mode's
engine would leave its speed range, or where the held mode has not given what the driver asks
for longer than the engine's lag; each step the sources share the driver's demand in the held
mode by its source order (``parallel_traction``) or, braking, the P/M then the M/G.  In the
power split the M/G gives the driver's output torque while the engine's own torque brings it
to the split's speed (the minimum-BSFC line's, or the speed of no M/G power where the battery
cannot take or give it, as ``split_traction`` chooses), the M/G holding the engine within its
speed range and, at full load, giving up output so that the engine reaches its speed.
A strategy that weighs candidate controls (the ECMS, the dynamic programme) decides once per
interval of the cycle through its own ``choose_traction`` on the backward method's step model
(``_weighed``), the machines then holding its torques and the engine giving the rest.
Mode changes: the engine joins from its own speed controller (declutched, it is brought to its
clutch's ring, below idle its clutch slips, then the clutch closes; where that ring turns faster
than the engine may, it joins parallel mode 2 at the drive shaft's speed: ``_join_base``), leaves a lock through the
split (brought to the next lock's speed), and a declutched mode whose M/G speed is not the
present one is reached through the M/G free of the set (``MGFREE``: the engine's clutch and the
set's open, the M/G bringing its own rotor to the next speed from the battery); what is left of
a speed difference when a clutch or the brake closes is taken up keeping angular momentum, the
energy it destroys counted as the clutches' loss.  An engine the strategy does not need idles
declutched for ``ENGINE_STOP_DELAY_S`` and stops (a fuel cut at once where its clutch keeps it
turning with the wheels); one it needs again is cranked for ``CRANK_TIME_S`` by the M/G from the
battery as the backward run charges a start (``simulation.starts``; the engine's own fuel where
the battery cannot), the M/G and the P/M driving meanwhile.  Standing with the accumulator low,
the engine charges it through the P/M (Table 1's parking row), under its speed controller, the
P/M taking what the engine gives beyond that controller's need; where a weighing strategy asks
it (Section 2.5), the battery through the M/G the same way, up to the engine torque it chose.

Forces are taken at each step's start and every energy at its mean speeds, so
the energy audit closes by construction.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.errors import InputError
from hesbus_cli.components.engine import optimal_operating_line
from hesbus_cli.simulation.core import STANDSTILL
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.forward import ForwardPlant, driver_demand, lag_share, road_coefficients, standing
from hesbus_cli.simulation.planetary import (
    START_KEYS,
    PlanetaryResult,
    engine_clutch_slip_torque,
    parallel_traction,
    planetary_parts,
    split_traction,
)
from hesbus_cli.simulation.planetary_step import ROLES
from hesbus_cli.simulation.powertrains.chain_forward import SYNC_SHARE, SYNC_TIME_S, SYNC_TOL_RAD_S, engine_response
from hesbus_cli.simulation.starts import crank_energy, electric_crank_energy, fuel_crank_kg

CRANK_TIME_S = 0.3           # a start: the engine brought from rest to idle in this long (as the parallel hybrids)
ENGINE_STOP_DELAY_S = 1.0    # an engine not needed stops after this long (the cycle's own decision step)
JOIN_SHARE = 0.95           # a declutched engine joins at its clutch's ring up to this share of its top speed,
JOIN_BACK_SHARE = 0.85      # ... or, once on its way to join parallel mode 2, up to this share
DECISION_S = 1.0             # the strategy decides the mode this often (the backward run's interval)
UPDATE_S = 0.1               # ... and the split's engine speed this often

REC_KEYS = ("fuel_rate", "w_e", "t_e", "w_mg", "t_mg", "p_mg_el", "i_batt", "w_pm", "t_pm", "q_pm",
            "p_gas", "p_port", "t_brake", "t_wheel", "w_wheel", "t_drive_src", "f_road", "f_grade", "vm",
            "gear_loss", "fd_loss", "engine_on", "clutch_loss", "t_acc", "inertia_power", "mesh_loss")

# kinematic configurations: the engine locked to the wheels, free in the split, declutched, or
# driving the P/M at a standstill
LOCKED, SPLIT, FREE, PARK = "locked", "split", "free", "park"
# ... and, between two modes whose M/G speeds differ, the M/G free of the set (only the carrier's brake
# engaged: its members unloaded) while it brings itself to the next mode's speed
MGFREE = "mg_free"


class ForwardPlanetaryResult(PlanetaryResult):
    """A forward run of the planetary hybrid (``planetary_forward``): per step of ``dt_s``;
    the backward run's own views (summary keys, CSV columns, ledger)."""

    method = "forward"

    def __init__(self, *args, dt_s=0.01, driver=None, clutch_slip_j=0.0, accessories_j=0.0, **kw):
        super().__init__(*args, **kw)
        self.dt_s, self.driver, self.clutch_slip_j = dt_s, driver, clutch_slip_j
        self._accessories_j = accessories_j

    @property
    def ledger(self):
        led = super().ledger
        led.terms["accessories"] = self._accessories_j       # what the engine and the battery gave them
        return led


class PlanetaryForward(ForwardPlant):
    """Forward plant of the planetary hybrid (see the module docstring)."""

    @staticmethod
    def refusal(graph, strategy) -> str | None:
        """Every planetary strategy runs forward (the rules, and those that weigh candidate
        controls through the backward method's step model: ``_weighed``)."""
        return None

    def __init__(self, pt, ref, strategy=None, initial_levels=None):
        graph = pt.graph
        self.pt, self.graph, self.ref = pt, graph, ref
        st = self.st = strategy if strategy is not None else graph.strategy
        why = self.refusal(graph, st)
        if why is not None:
            raise InputError(why)
        eng, mg, pm, battery, acc, reports, gear_of, fd = planetary_parts(graph)
        self.eng, self.mg, self.pm, self.battery, self.acc = eng, mg, pm, battery, acc
        self.reports = reports
        ch = graph.chassis
        self.p_acc = p_acc = ch.accessory_power_w
        self.ele = ElectricDrive(mg, battery, p_acc)
        self.hyd = HydraulicDrive(pm, acc, st.p_h)
        self.eta_mg = gear_of["mg"].efficiency if "mg" in gear_of else 1.0
        self.eta_pm = gear_of["pm"].efficiency if "pm" in gear_of else 1.0
        self.names = {"engine": eng.name, "motor_generator": mg.name, "pump_motor": pm.name}
        self.clutch_slip = engine_clutch_slip_torque(graph, eng)
        self.r = r = graph.wheels.radius_m
        self.i_fd, self.eta_fd = fd.ratio, fd.efficiency
        self.k = self.i_fd / r                                  # drive-shaft acceleration per m/s²
        self.h = h = ref.step_s
        delta = ch.rotating_mass_factor
        j = {} if delta is not None else dict(graph.shaft_inertia)
        skip = {graph.wheel_shaft, graph.ratio_reference_shaft}
        self.rot = [(s, jj) for s, jj in sorted(j.items()) if s not in skip and jj > 0.0]
        # the vehicle, its wheels and the drive shaft, as a mass [kg] and as an inertia on the drive shaft
        self.m_kin = (ch.mass_kg * delta if delta is not None else
                      ch.mass_kg + (j.get(graph.wheel_shaft, 0.0) + j.get(fd.input, 0.0) * self.i_fd ** 2) / r ** 2)
        self.j_vehicle_d = self.m_kin / self.k ** 2
        self.crank = eng.shaft
        self.mg_shaft = mg.shaft
        self.j_m = dict(self.rot).get(mg.shaft, 0.0)
        self.w_m = 0.0                                      # the M/G's speed while it is free (MGFREE)
        self.j_crank = graph.shaft_inertia.get(eng.shaft, 0.0)
        # the free engine's rotor (declutched, in the split, charging at a standstill): with delta
        # declared the rotors turning with the wheels are in delta, but the split's second degree
        # of freedom is the engine's own speed, which its own flywheel sets (the set's Eq. (11)
        # has no solution without it)
        self.j_e = max(self.j_crank, 1e-3) if delta is None else max(eng.inertia_kg_m2, 1e-3)
        self.j_free = 0.0 if delta is None else self.j_e      # what the free engine adds to its shaft's rotors
        m = st.modes
        self.m_elec, self.m_p1 = m["electric"], m["electric_with_engine"]
        self.m_split = m["power_split"]
        self.m_direct = m.get("direct")
        self.m_park = m.get("parking_charge")
        self.m_park_battery = m.get("parking_battery_charge")     # a weighing strategy's (Section 2.5)
        self.parks = {x for x in (self.m_park, self.m_park_battery) if x is not None}
        # a strategy that weighs candidate controls (the ECMS, the dynamic programme) decides the
        # mode and the split through the backward method's step model (``_weighed``)
        self.weighs = st.needs_step_model
        rs = reports[self.m_split]
        self.a_mg, self.b_mg = rs.speed_relations[mg.name]
        self.tb_out = rs.torque_balance["output"]
        # the rotors a change of kinematics must keep the angular momentum of (``_change``): those
        # above and, with delta declared, the engine's own flywheel, which it carries into every
        # configuration (locked, its speed is the lock's: a clutch or brake that opens changes no speed)
        self.rot_x = self.rot + ([(self.crank, self.j_free)] if self.j_free > 0.0 else [])
        # every mode's shaft coefficients (ω = a ω_d + b ω_e) and the engine's ratio where it is locked
        self.coef, self.rho_e = {}, {}
        for name, rep in reports.items():
            if rep.dof == 2:
                self.coef[name] = {s: rep.shaft_relations.get(s, (0.0, 0.0)) for s, _ in self.rot_x}
            elif name in self.parks:
                self.coef[name] = {s: (0.0, rep.shaft_ratios.get(s, 0.0)) for s, _ in self.rot_x}
            else:
                self.coef[name] = {s: (rep.shaft_ratios.get(s, 0.0), 0.0) for s, _ in self.rot_x}
                if self.crank in rep.shaft_ratios:
                    self.rho_e[name] = rep.shaft_ratios[self.crank]
        # the split's rotors: ½ (A ω_d² + 2 B ω_d ω_e + C ω_e²)
        cs = self.coef[self.m_split]
        self.jA = sum(jj * cs[s][0] ** 2 for s, jj in self.rot)
        self.jB = sum(jj * cs[s][0] * cs[s][1] for s, jj in self.rot)
        self.jC = sum(jj * cs[s][1] ** 2 for s, jj in self.rot) + self.j_free
        # the ring of the engine's clutch in a declutched mode turns at this ratio to the drive shaft
        clutch_ring = next(s for s in reports[self.m_elec].shaft_ratios
                           if any(getattr(c, "shafts", None) and eng.shaft in c.shafts and s in c.shafts
                                  for c in graph.components.values()))
        self.rho_ring = reports[self.m_elec].shaft_ratios[clutch_ring]
        # ... and in every one-degree-of-freedom mode (declutched in it, the engine joins at that speed)
        self.ring_of = {name: rep.shaft_ratios[clutch_ring] for name, rep in reports.items()
                        if rep.dof != 2 and name not in self.parks and clutch_ring in rep.shaft_ratios}
        _, self.ool_w, self.ool_t = optimal_operating_line(eng)
        self.t_max, self.t_ct, self.lag_e, self.tau_speed = engine_response(eng, h)
        tau_m = getattr(mg, "time_constant_s", 0.0) or 0.0
        self.lag_m = lag_share(tau_m, h)
        tau_p = getattr(pm, "time_constant_s", 0.0) or 0.0
        self.lag_p = lag_share(tau_p, h)
        c0, c1, c2, fg = road_coefficients(graph, ref.grade)
        self.c0, self.c1, self.c2, self.fg = c0.tolist(), c1.tolist(), c2.tolist(), fg.tolist()
        self.f_ff = driver_demand(graph, ref).tolist()
        self.stand = standing(ref)
        self.t_grip = (np.asarray(ch.adhesion_limit(ref.grade), float) * r).tolist()
        self.decide_every = max(1, int(round(DECISION_S / h)))
        self.update_every = max(1, int(round(UPDATE_S / h)))
        self.start_fuel = getattr(eng, "start_fuel_kg", 0.0)
        self.lhv = eng.model.lhv_j_per_kg
        # the state
        lv = initial_levels or {}
        self.soc = float(lv.get(mg.storage, graph.initial_levels[mg.storage]))
        self.vgas = float(acc.gas_volume(lv.get(pm.storage, graph.initial_levels[pm.storage])))
        self.config, self.mode = FREE, self.m_elec        # declutched, the engine at rest
        self.on = False
        self.w_e = 0.0
        self.t_e = self.t_mg = self.t_pm = 0.0            # the lagged torques (M/G's, P/M's on their shafts)
        self.band = (None, 0.0)
        self.plan = None                                  # the strategy's last decision
        self.crank_left, self.crank_power, self.crank_total = 0.0, 0.0, 0.0
        self.unneeded_s = 0.0
        self.a_last = 0.0
        n = ref.steps
        self.rec = {k: [0.0] * n for k in REC_KEYS + START_KEYS}
        self.modes = [STANDSTILL] * n
        self.socs, self.vgases = [self.soc] * (n + 1), [self.vgas] * (n + 1)
        self.slip_j = 0.0
        self.acc_j = 0.0
        self._j_cache = {}
        self._pm_app = None
        self._td_sum, self._td_n = 0.0, 0
        self._short_s = 0.0
        self.patience_s = max(eng.time_constant_s, h)

    # ------------------------------------------------------------------ kinematics
    def _omega(self, config, mode, w_d, w_e):
        """Every rotor's speed in a configuration (the engine's own where it is declutched)."""
        c = self.coef[mode]
        out = []
        for s, _ in self.rot_x:
            if s == self.crank and config in (FREE, MGFREE):
                out.append(w_e)
            elif config == MGFREE and s == self.mg_shaft:
                out.append(self.w_m)
            elif config == LOCKED and s == self.crank:
                out.append(self.rho_e[mode] * w_d)
            else:
                a, b = c[s]
                out.append(a * w_d + b * w_e)
        return out

    def _change(self, v, config, mode):
        """The kinematics change to (config, mode) at speed v: the shafts that must turn together
        are brought to it keeping angular momentum (the slip of the clutches and the brake that
        engage); returns (speed after, rotors' energy change J, energy destroyed J).  A stopped
        engine left declutched spins down apart (its energy was counted where it was given);
        a standing bus is held by its brake."""
        if config == self.config and mode == self.mode:
            return v, 0.0, 0.0
        w_d = self.k * v
        old = self._omega(self.config, self.mode, w_d, self.w_e)
        if config == MGFREE:
            # a release: the engine's clutch and the set's clutches open, every shaft keeps its speed
            # (a stopped engine spins down apart)
            if self.mg_shaft in dict(self.rot):
                self.w_m = old[[s for s, _ in self.rot].index(self.mg_shaft)]
            if not self.on:
                self.w_e = 0.0
            self.config, self.mode = config, mode
            return v, 0.0, 0.0
        use_d = config != PARK and v > 0.0
        use_e = config in (SPLIT, PARK) or (config == FREE and self.on)
        rows, keep = [], []
        for s, _ in self.rot_x:
            if s == self.crank and config == FREE:
                rows.append((0.0, 1.0 if self.on else 0.0))
                keep.append(self.on)
            elif s == self.crank and config == LOCKED:
                rows.append((self.rho_e[mode], 0.0))
                keep.append(True)
            else:
                rows.append(self.coef[mode][s])
                keep.append(True)
        idx = [0] * use_d + [1] * use_e
        n = len(idx)
        mm = np.zeros((n, n))
        rhs = np.zeros(n)
        for (_, jj), row, om, kp in zip(self.rot_x, rows, old, keep):
            if not kp:
                continue
            rr = np.array([row[c] for c in idx])
            mm += jj * np.outer(rr, rr)
            rhs += jj * rr * om
        if use_d:
            mm[0, 0] += self.j_vehicle_d
            rhs[0] += self.j_vehicle_d * w_d
        q = [0.0, 0.0]
        if n:
            if abs(np.linalg.det(mm)) <= 1e-12:
                # a degree of freedom with no rotor on it has no speed that keeps angular momentum (a
                # model without the inertia it needs: not to be hidden by stopping the shafts)
                raise RuntimeError(f"{self.graph.name}: the change from {self.config} {self.mode} to {config} "
                                   f"{mode} has a degree of freedom without inertia")
            sol = np.linalg.solve(mm, rhs)
            for c, x in zip(idx, sol.tolist()):
                q[c] = x
        if not use_d:
            q[0] = w_d if config == PARK else 0.0
        new = [row[0] * (q[0] if config != PARK else 0.0) + row[1] * q[1] for row in rows]
        e_old = sum(0.5 * jj * om * om for (_, jj), om, kp in zip(self.rot_x, old, keep) if kp)
        e_new = sum(0.5 * jj * om * om for (_, jj), om, kp in zip(self.rot_x, new, keep) if kp)
        dv_e = 0.5 * self.j_vehicle_d * (q[0] * q[0] - w_d * w_d) if use_d else 0.0
        lost = e_old - e_new - dv_e
        self.config, self.mode = config, mode
        if config == LOCKED:
            self.w_e = self.rho_e[mode] * q[0]
        else:
            self.w_e = q[1] if use_e else 0.0
        return (q[0] / self.k if use_d else v), e_new - e_old, lost

    # ------------------------------------------------------------------ the strategy
    def _decide(self, i, v0, t_d, standing_now, a_cmd):
        """The strategy's mode for the driver's drive-shaft torque ``t_d`` (``PlanetaryRun``'s
        rules: its band with hysteresis and dwell, the fallbacks where a mode cannot deliver; or
        a weighing strategy's choice, ``_weighed``): [kind, mode, shares, split engine speed,
        role, fallback, engine needed, the machines' held drive-shaft torques or None]."""
        st, reps, h = self.st, self.reports, self.h
        w_d = self.k * v0
        if standing_now:
            self.band = (None, 0.0)
            if self.m_park is not None and st.parking_charge_wanted(self.acc.pressure(self.vgas)):
                return ["park", self.m_park, {}, st.parking_engine_speed, None, False, True, None]
            if self.m_park_battery is not None and self.ref.interval is not None:
                # Section 2.5: a weighing strategy may charge the battery through the M/G standing, at
                # the engine torque it says (None: not now), decided as the backward run's interval
                ref = self.ref
                dt = ref.interval_left_s(i)
                t_e = st.parking_battery_torque(int(ref.interval[i]), self.soc, self.vgas, dt,
                                                (self.on or self.crank_left > 0.0, self.w_e, self.mode))
                if t_e is not None:
                    return ["park", self.m_park_battery, {}, st.parking_engine_speed, None, False, True, t_e]
            return ["stand", self.m_elec, {}, None, None, False, False, None]
        if t_d > 0.0 and self.weighs and self.ref.interval is not None:
            plan = self._weighed(i, v0, t_d, a_cmd)
            if plan is not None:
                return plan
        if t_d > 0.0:
            roles, self.band = st.traction_roles(v0, h * self.decide_every, self.band)
            best = None
            for role in roles:
                rep = reps[st.modes[role]]
                fallback = role != roles[0]
                if role == "power_split":
                    res = split_traction(rep, t_d, w_d, self.eng, self.mg, self.battery, self.ool_t, self.ool_w,
                                          self.eta_mg, self.soc, h, st)
                    plan = ["split", rep.name, res[0], res[3][0] if res[3] is not None else None, role, False, True,
                            None]
                    if not res[2]:
                        t_e, w_e = self._split_most(w_d)
                        plan[3], give = w_e, t_e * self.tb_out
                else:
                    shares, ok = self._parallel_shares(role, t_d, w_d, fallback, True)
                    plan = ["parallel", rep.name, shares, None, role, fallback, "engine" in shares, None]
                    give = sum(shares.values())
                    if not ok and not self._reachable_now(plan, w_d):
                        give = -1.0             # last: the M/G cannot bring itself to the mode's speed
                if res[2] if role == "power_split" else ok:
                    return plan
                if best is None or give > best[0]:
                    best = (give, plan)
            return best[1]                      # none can give it all: the mode that gives the most
        self.band = (None, 0.0)
        mode = reps[st.modes[st.regeneration_role(v0)]].name
        return ["regen", mode, self._regen_shares(mode, v0, t_d), None, None, False, False, None]

    def _weighed(self, i, v0, t_d, a_cmd):
        """A weighing strategy's plan for the driver's positive drive-shaft torque ``t_d``, or
        None where it finds no feasible control (the rules' fallbacks then).

        It decides as a supervisory controller does, once per interval of the cycle (the
        backward method's decision step, by which the ECMS keeps its feedback's memory and the
        dynamic programme its plan) and again at once where the held plan cannot give what the
        driver asks: through its own ``choose_traction`` on the backward method's step model,
        from the plant's state (its speed, storages, whether the engine runs, its speed and
        mode) and the driver's demand then, as the interval's demand (Eq. 13's columns at the
        driver's acceleration over the rest of the interval).  Until the next decision the
        machines hold the drive-shaft torques it chose and the engine gives the rest of the
        driver's demand (``_held_shares``); in the power split the engine holds the speed it
        chose."""
        ref, st, r = self.ref, self.st, self.r
        k = int(ref.interval[i])
        dt = ref.interval_left_s(i)
        before = (self.on or self.crank_left > 0.0, self.w_e, self.mode)
        # the driver's wheel torque less what the present mode's rotors take (the step model adds
        # each candidate mode's own)
        vm = max(v0 + 0.5 * a_cmd * dt, 0.0)
        if vm <= 0.0:
            return None
        f_road = self.c0[i] + vm * (self.c1[i] + self.c2[i] * vm)
        dem = (vm, a_cmd, min((self.f_ff[i] + self.m_kin * a_cmd) * r, self.t_grip[i]), f_road, self.fg[i])
        chosen = st.choose_traction(k, dem, dt, self.soc, self.vgas, before)
        if chosen is None:
            return None
        role, t_pm, t_mg, w_e = chosen
        rep = self.reports[st.modes[role]]
        if role == "power_split":
            return ["split", rep.name, {}, w_e, role, False, True, None]
        held = {src: c for src, c in (("pump_motor", t_pm), ("motor_generator", t_mg))
                if c != 0.0 and rep.ratios.get(self.names[src])}
        # the engine runs where the control leaves it a share of the demand the strategy weighed
        # (its mode's rotors included), as the backward run's ``_chosen_traction`` gives it one
        t_weighed = dem[2] / (self.i_fd * self.eta_fd) + st.model.j_role[ROLES.index(role)] * self.k * a_cmd
        engine = rep.ratios.get(self.names["engine"]) is not None and t_weighed - sum(held.values()) > 1e-9
        mode = rep.name
        if not engine and mode == self.m_p1:
            mode = self.m_elec          # parallel mode 1 with nothing for the engine: the electric mode's shafts
        shares, _ = self._held_shares(mode, held, engine, t_d, self.k * v0)
        return ["parallel", mode, shares, None, role, False, engine, held]

    def _held_shares(self, mode, held, engine, t_d, w_d):
        """(shares, whether they give ``t_d``) of a weighed one-degree-of-freedom plan: the
        machines hold their torques and the engine, where it runs, gives the rest within its
        full load; without it the M/G follows the driver's demand around the P/M's held torque.
        A demand below the machines' own takes the M/G's share down first, then the P/M's."""
        shares, rep = dict(held), self.reports[mode]
        if t_d <= 0.0:
            return {}, True
        rest = t_d - sum(shares.values())
        if rest < 0.0:
            for src in ("motor_generator", "pump_motor"):
                c = shares.get(src, 0.0)
                if c > 0.0:
                    cut = min(c, -rest)
                    shares[src] = c - cut
                    rest += cut
            return shares, True
        if engine:
            rho = self.rho_e[mode]
            w_e = rho * w_d
            mesh = rep.mesh_efficiency.get(self.names["engine"], 1.0)
            cap = (float(self.eng.max_torque(min(max(w_e, self.eng.idle_speed), self.eng.speed_max)))
                   - (self.p_acc / w_e if w_e > 0 else 0.0)) * rho * mesh
            shares["engine"] = rest
            return shares, rest <= cap * (1 + 1e-9)
        if rep.ratios.get(self.names["motor_generator"]):
            shares["motor_generator"] = shares.get("motor_generator", 0.0) + rest
        return shares, True

    def _parallel_shares(self, role, t_d, w_d, fallback, with_ok=False):
        """A one-degree-of-freedom traction mode's drive-shaft shares (``parallel_traction``)."""
        if t_d <= 0.0:
            return ({}, True) if with_ok else {}
        rep = self.reports[self.st.modes[role]]
        res = parallel_traction(rep, role, t_d, w_d, self.eng, self.hyd, self.ele, self.eta_pm, self.eta_mg,
                                 self.soc, self.vgas, self.acc.pressure(self.vgas), self.h, self.st, self.names,
                                 self.clutch_slip, fallback=fallback)
        return (res[0], res[2]) if with_ok else res[0]

    def _reachable_now(self, plan, w_d) -> bool:
        """Whether the plant can go towards a parallel plan now: not where it must first bring the
        M/G free of the set to another speed and the battery can give the M/G nothing (at the
        bottom of its window: the M/G cannot spin its own rotor up)."""
        cfg, _ = self._reachable(self._target_config(plan[0], plan[1], plan[6]), plan[1], w_d)
        if cfg != MGFREE:
            return True
        w_mg = self.w_m if self.config == MGFREE else self.coef[self.mode][self.mg_shaft][0] * w_d
        return self._mg_limits(w_mg)[1] > 0.0

    def _split_most(self, w_d):
        """(engine torque, engine speed) of the split giving the most output torque now: at full
        load (``split_engine``), or, where that would have the M/G motor and the strategy lets the
        battery give nothing, at the speed of no M/G power (torque 0 where that is beyond the
        engine's range: the split then gives nothing)."""
        t_e, w_e = self.pt.split_engine(w_d)
        a, b = self.a_mg, self.b_mg
        if -t_e / b * (a * w_d + b * w_e) > 0.0 and not self.st.may_drive("motor_generator", self.soc):
            w_e = -a / b * w_d
            eng = self.eng
            if not eng.idle_speed <= w_e <= eng.speed_max:
                return 0.0, min(max(w_e, eng.idle_speed), eng.speed_max)
            t_e = float(eng.max_torque(w_e))
        return t_e, w_e

    def _split_speed(self, t_d, w_d, w_before):
        """The split's engine speed for the driver's demand (``split_traction``'s: the minimum-BSFC
        line's, or the speed of no M/G power where the battery cannot take or give it)."""
        if t_d <= 0.0:
            return w_before
        res = split_traction(self.reports[self.m_split], t_d, w_d, self.eng, self.mg, self.battery, self.ool_t,
                              self.ool_w, self.eta_mg, self.soc, self.h, self.st)
        if not res[2]:
            return self.pt.split_engine(w_d)[1]     # beyond what it gives: the speed that gives the most
        return res[3][0] if res[3] is not None else w_before

    def _regen_shares(self, mode, v0, t_d):
        """Braking: the P/M first, then the M/G, each within what it and its storage take
        (Section 2.4's order, as ``PlanetaryRun``); the friction brake the rest."""
        st, h = self.st, self.h
        rep = self.reports[mode]
        w_d = self.k * v0
        shares = {}
        if not st.regeneration_allowed(v0):
            return shares
        pressure = self.acc.pressure(self.vgas)
        remaining = t_d
        for src in st.REGENERATION_ORDER:
            ratio = rep.ratios.get(self.names[src])
            if ratio is None or remaining >= -1e-9:
                continue
            w_s = abs(ratio) * w_d
            mesh = rep.mesh_efficiency.get(self.names[src], 1.0)
            if src == "pump_motor":
                cap = self.hyd.regen_cap(w_s, self.vgas, h) if st.may_regenerate(src, pressure) else 0.0
                cap_d = cap * abs(ratio) / (self.eta_pm * mesh)
            else:
                cap = self.ele.regen_cap(w_s, self.soc, h) if st.may_regenerate(src, self.soc) else 0.0
                cap_d = cap * abs(ratio) / (self.eta_mg * mesh)
            c = max(remaining, -cap_d)
            shares[src] = c
            remaining -= c
        return shares

    # ------------------------------------------------------------------ one step
    def step(self, i, v0, a_cmd):
        h, r, k = self.h, self.r, self.k
        eng = self.eng
        standing_now = v0 <= 0.0 and self.stand[i]
        # the driver's wheel torque and its drive-shaft side
        j_now = self._j_drive(self.config, self.mode)
        t_dem = (self.f_ff[i] + (self.m_kin + j_now * k * k) * a_cmd) * r
        if t_dem > self.t_grip[i]:
            t_dem = self.t_grip[i]
        t_d = t_dem / (self.i_fd * self.eta_fd) if t_dem >= 0 else t_dem * self.eta_fd / self.i_fd
        # the strategy's mode, at the cycle's own decision step (at once where the driver turns from
        # drive to brake or the bus stands); the shares of the mode it holds, every step
        plan = self.plan
        cannot = False
        kind_now = None if plan is None else plan[0]
        turned = plan is None or ((t_d > 0.0) != (kind_now in ("split", "parallel"))) \
            or (standing_now != (kind_now in ("park", "stand")))
        self._td_sum += t_d
        self._td_n += 1
        # a mode whose engine would leave its speed range cannot be held (decided again at once)
        out_of_range = plan is not None and plan[0] == "parallel" and plan[6] and \
            self.rho_e.get(plan[1], 0.0) * k * v0 > eng.speed_max
        # ... nor one that cannot give what the driver asks for longer than the engine's lag (a
        # start, a lock take that long)
        short = plan is not None and plan[0] in ("parallel", "split") and self._short_s >= self.patience_s
        if turned or out_of_range or short or i % self.decide_every == 0:
            # the driver's mean demand over the step before (as the backward run decides on an
            # interval's mean), or the present one where the driver has just turned
            t_mean = self._td_sum / self._td_n
            t_seen = t_d if turned or out_of_range or short or (t_mean > 0.0) != (t_d > 0.0) else t_mean
            self._short_s = 0.0
            self._td_sum, self._td_n = 0.0, 0
            plan = self.plan = self._decide(i, v0, t_seen, standing_now, a_cmd)
        elif kind_now == "parallel":
            if plan[7] is not None:
                plan[2], ok = self._held_shares(plan[1], plan[7], plan[6], t_d, k * v0)
            else:
                plan[2], ok = self._parallel_shares(plan[4], t_d, k * v0, plan[5], True)
            cannot = not ok                   # the mode's sources cannot give it all
        elif kind_now == "regen":
            plan[2] = self._regen_shares(plan[1], v0, t_d)
        elif kind_now == "split" and i % self.update_every == 0 and not self.weighs:
            plan[3] = self._split_speed(t_d, k * v0, plan[3])
        kind, mode, shares, w_split, _, _, needs_engine, _ = plan
        v0 = self._engine_state(i, v0, kind, mode, needs_engine)
        w_d0 = k * v0
        saturated = False
        # the configuration the plant can be in now, on its way to the strategy's mode
        target_cfg = self._target_config(kind, mode, needs_engine)
        cfg, cmode = self._reachable(target_cfg, mode, w_d0)
        if (cfg, cmode) != (self.config, self.mode):
            v0, rot_e, lost = self._change(v0, cfg, cmode)
            w_d0 = k * v0
            self.rec["inertia_power"][i] += rot_e / h
            self.rec["clutch_loss"][i] += lost / h
        if (cfg, cmode) != (target_cfg, mode):
            saturated = t_d > 0.0
        f_road = self.c0[i] + v0 * (self.c1[i] + self.c2[i] * v0)
        f_grade = self.fg[i]
        if cfg == SPLIT:
            v1, sat = self._step_split(i, v0, t_dem, t_d, f_road, f_grade, shares, w_split, mode, target_cfg)
        else:
            v1, sat = self._step_1dof(i, v0, t_dem, t_d, f_road, f_grade, kind, shares, cfg, cmode, mode)
        self.modes[i] = STANDSTILL if self.rec["vm"][i] <= 0.0 and cfg != PARK else \
            (self.m_p1 if (cfg == FREE and self._slipping) else cmode)
        if self.crank_left > 0.0:
            # the crank spins the engine up from rest to idle at a held torque (its speed in the record;
            # its energy is the start's, charged when it began)
            done = round((self.crank_total - self.crank_left) / h)
            self.rec["w_e"][i] = eng.idle_speed * (done + 0.5) / round(self.crank_total / h)
            self.crank_left -= h
            if self.crank_left <= 1e-9:
                self.crank_left, self.crank_power = 0.0, 0.0
                self.on, self.w_e = True, eng.idle_speed
        self.socs[i + 1], self.vgases[i + 1] = self.soc, self.vgas
        # a clutch closes where its sides have met
        v1 = self._close(i, v1, target_cfg, mode)
        # a weighing strategy's plan is judged once the plant has reached it (on its way, the machines
        # give what they can: it chose knowing the engine was stopped or declutched)
        waiting = saturated and self.weighs
        # short of the driver's demand (reported as saturation: the driver's integral holds)
        short_now = saturated or sat or cannot
        self._short_s = self._short_s + h if t_d > 0.0 and not waiting and short_now else 0.0
        return v1, short_now

    def _j_drive(self, config, mode) -> float:
        """The rotors' inertia on the drive shaft in a one-degree-of-freedom configuration (in the
        split, the drive shaft's own term A)."""
        key = (config, mode)
        j = self._j_cache.get(key)
        if j is None:
            j = self._j_cache[key] = self._j_drive_of(config, mode)
        return j

    def _j_drive_of(self, config, mode) -> float:
        if config == SPLIT:
            return self.jA
        if config == PARK:
            return 0.0
        c = self.coef[mode]
        if config == MGFREE:
            return sum(jj * c[s][0] ** 2 for s, jj in self.rot if s not in (self.crank, self.mg_shaft))
        return sum(jj * c[s][0] ** 2 for s, jj in self.rot
                   if s != self.crank or config == LOCKED)

    def _target_config(self, kind, mode, needs_engine):
        """The configuration the strategy's mode asks: the split, the parking charge, the engine
        locked to the wheels (a mode that runs it, or a dragged one already turning with them),
        or declutched."""
        if kind == "split":
            return SPLIT
        if kind == "park":
            return PARK
        rho = self.rho_e.get(mode)
        if rho is not None and ((kind == "parallel" and needs_engine)
                                or (self.config == LOCKED and self.rho_e.get(self.mode) == rho)):
            return LOCKED
        return FREE

    def _reachable(self, target, mode, w_d):
        """Where the plant goes this step towards (target, mode): a running engine that must
        change its lock goes through the split (the M/G brings it to the next speed); a
        declutched one is brought to its clutch's speed by its own controller first; a
        stopped one is being cranked, the machines driving meanwhile; a declutched mode whose
        M/G speed is not the present one is reached through the M/G free of the set."""
        cur, cmode = self.config, self.mode
        on, idle = self.on, self.eng.idle_speed
        base = self._join_base(w_d)
        if cur == MGFREE:
            return MGFREE, (mode if target == FREE else base)
        if on and cur == LOCKED and self.rho_e[cmode] * w_d < 0.95 * idle:
            return self._declutched(mode if target == FREE else self.m_elec, w_d)   # below idle: it opens
        if target == LOCKED:
            same = cur == LOCKED and self.rho_e.get(cmode) == self.rho_e[mode]
            if not on:
                return (LOCKED, mode) if same else self._declutched(base, w_d)
            if self.rho_e[mode] * w_d < 0.95 * idle:
                return self._declutched(self.m_elec, w_d)               # it slips its clutch (parallel mode 1)
            if same:
                return LOCKED, mode
            return (SPLIT, self.m_split) if cur in (LOCKED, SPLIT) else self._declutched(base, w_d)
        if target == SPLIT:
            return (SPLIT, mode) if on and cur in (LOCKED, SPLIT) else self._declutched(base, w_d)
        if target == PARK:
            return (PARK, mode) if on and cur in (FREE, PARK) else self._declutched(self.m_elec, w_d)
        return self._declutched(mode, w_d)

    def _join_base(self, w_d):
        """The declutched mode a declutched engine joins from: the electric mode (it joins
        parallel mode 1 at its clutch's ring), or, where that ring turns faster than the
        engine may (above about 36 km/h), the direct mode declutched (the M/G brought to the
        drive shaft's speed first; the engine joins parallel mode 2 at the drive shaft's)."""
        if self.m_direct is None:
            return self.m_elec
        # with hysteresis: the route already taken is kept until the other one's end of the band
        # (between the two, either joins within the engine's range), so that a bus about the
        # band's speed does not turn its M/G back and forth between the two
        direct = self.config in (FREE, MGFREE) and self.mode == self.m_direct
        share = JOIN_BACK_SHARE if direct else JOIN_SHARE
        return self.m_elec if self.rho_ring * w_d <= share * self.eng.speed_max else self.m_direct

    def _lock_from(self, mode):
        """The mode a declutched engine's clutch closes into from declutched ``mode``."""
        return self.m_direct if mode == self.m_direct else self.m_p1

    def _declutched(self, mode, w_d):
        """A declutched mode: at once where the M/G turns at its speed already, else through the
        M/G free of the set."""
        if self.mg_shaft not in self.coef[mode]:
            return FREE, mode
        if self.config == FREE and self.coef[self.mode][self.mg_shaft] == self.coef[mode][self.mg_shaft]:
            return FREE, mode                       # the same M/G ratio: nothing to bring
        now = self._omega(self.config, self.mode, w_d, self.w_e)[[s for s, _ in self.rot].index(self.mg_shaft)]
        there = self.coef[mode][self.mg_shaft][0] * w_d
        return (FREE, mode) if abs(now - there) <= self._tol(there) else (MGFREE, mode)

    def _tol(self, w):
        return max(SYNC_TOL_RAD_S, SYNC_SHARE * abs(w))

    def _close(self, i, v1, target, mode):
        """Clutches that close at the step's end: the engine joins its clutch's ring, or leaves
        the split for a locked mode, where the speeds have met."""
        w_d = self.k * v1
        cfg = self.config
        if cfg == MGFREE:
            there = self.coef[self.mode][self.mg_shaft][0] * w_d
            if abs(self.w_m - there) > self._tol(there):
                return v1
            new = (FREE, self.mode)                 # the M/G at its mode's speed: the brake or clutch closes
            v2, rot_e, lost = self._change(v1, *new)
            self.rec["inertia_power"][i] += rot_e / self.h
            self.rec["clutch_loss"][i] += lost / self.h
            return v2
        if not self.on or cfg == PARK:
            return v1
        new = None
        if cfg == FREE and target in (LOCKED, SPLIT):
            w_ring = self.ring_of.get(self.mode, self.rho_ring) * w_d
            if w_ring >= self.eng.idle_speed and abs(self.w_e - w_ring) <= self._tol(w_ring):
                new = (LOCKED, self._lock_from(self.mode))
            elif self._slipping and self.w_e - w_ring <= SYNC_TOL_RAD_S:
                new = (LOCKED, self.m_p1)
        elif cfg == SPLIT and target == LOCKED:
            if abs(self.w_e - self.rho_e[mode] * w_d) <= self._tol(w_d):
                new = (LOCKED, mode)
        if new is None:
            return v1
        v2, rot_e, lost = self._change(v1, *new)
        self.rec["inertia_power"][i] += rot_e / self.h
        self.rec["clutch_loss"][i] += lost / self.h
        return v2

    # ------------------------------------------------------------------ the engine's state
    def _engine_state(self, i, v0, kind, mode, needs):
        """Starts and stops: an engine needed and stopped is cranked (or, turning with the
        wheels already, fuelled); one not needed stops after the delay (at once where its clutch
        keeps it turning with the wheels: a fuel cut)."""
        h = self.h
        if needs:
            self.unneeded_s = 0.0
            if not self.on and self.crank_left <= 0.0:
                if self.config == LOCKED and self.w_e >= self.eng.idle_speed:
                    self.on = True                      # fuel again: it turns already
                    self._record_start(i, 0.0, 0.0)
                else:
                    self._start_crank(i)
        elif self.on:
            self.unneeded_s += h
            if self.config == LOCKED or self.unneeded_s >= ENGINE_STOP_DELAY_S:
                self.on = False
                self.t_e = 0.0
                if self.config in (FREE, PARK, MGFREE):
                    self.w_e = 0.0                      # it spins down declutched
        return v0

    def _start_crank(self, i):
        eng = self.eng
        e_mech = crank_energy(self.j_crank, eng.idle_speed)
        steps = max(1, round(CRANK_TIME_S / self.h))
        self.crank_left = self.crank_total = steps * self.h
        p_dis = self.battery.power_limits(self.soc, self.h)[0]
        p_start = electric_crank_energy(self.mg, eng.idle_speed, e_mech, self.crank_left) / self.crank_left
        if self.st.may_drive("motor_generator", self.soc) and p_start < 0.5 * p_dis:
            self.crank_power = p_start
            self._record_start(i, p_start * self.crank_left, 0.0)
        else:
            fuel = fuel_crank_kg(e_mech, self.lhv, self.st.equivalent_fuel_conversion_efficiency)
            self.crank_power = 0.0
            self._record_start(i, fuel * self.lhv, fuel)

    def _record_start(self, i, energy, fuel):
        rec = self.rec
        fuel += self.start_fuel
        rec["engine_start"][i] = 1.0
        rec["start_energy"][i] = energy + self.start_fuel * self.lhv
        rec["start_power"][i] = self.crank_power
        rec["start_fuel"][i] = fuel
        rec["fuel_rate"][i] += fuel / self.h

    # ------------------------------------------------------------------ machines
    def _machine_torque(self, which, cmd, w_signed, capped=False):
        """The M/G's or the P/M's shaft torque (signed along its speed's direction) this step:
        the command behind its lag, within its envelope and its storage's limits (the
        strategy's, as the backward run's ``traction_cap`` / ``regen_cap``; each side only
        where it is asked or still lagging)."""
        h, st = self.h, self.st
        w = abs(w_signed)
        sgn = 1.0 if w_signed >= 0 else -1.0
        electric = which == "mg"
        prev = (self.t_mg if electric else self.t_pm) * sgn          # its drive torque, motoring positive
        want = cmd * sgn
        if want == 0.0 and prev == 0.0:
            return 0.0, 0.0
        lag = self.lag_m if electric else self.lag_p
        if capped and (0.0 <= prev <= want or want <= prev <= 0.0):
            # the command is within this step's limits (the strategy's shares were taken within
            # them) and the lagged torque lies between it and the last one
            d = prev + (want - prev) * lag
            if electric:
                self.t_mg = d * sgn
            else:
                self.t_pm = d * sgn
            return d * sgn, want * sgn
        lo = hi = 0.0
        if want > 0.0 or prev > 0.0:
            if electric:
                hi = self.ele.traction_cap(w, self.soc, h) if st.may_drive("motor_generator", self.soc) else 0.0
            elif st.may_drive("pump_motor", self.acc.pressure(self.vgas)):
                hi = self.hyd.traction_cap(w, self.vgas, h)
        if want < 0.0 or prev < 0.0:
            if electric:
                lo = -(self.ele.regen_cap(w, self.soc, h) if st.may_regenerate("motor_generator", self.soc) else 0.0)
            elif st.may_regenerate("pump_motor", self.acc.pressure(self.vgas)):
                lo = -self.hyd.regen_cap(w, self.vgas, h)
        want = min(max(want, lo), hi)
        d = prev + (want - prev) * lag
        d = min(max(d, lo), hi)
        if electric:
            self.t_mg = d * sgn
        else:
            self.t_pm = d * sgn
        return d * sgn, want * sgn

    def _engine_torque(self, t_cmd, w_e):
        t_max, t_ct = self.t_max(w_e), self.t_ct(w_e)
        t_cmd = min(max(t_cmd, t_ct), t_max)
        t_e = self.t_e + (t_cmd - self.t_e) * self.lag_e if t_cmd > self.t_e else t_cmd
        self.t_e = t_e = min(max(t_e, t_ct), t_max)
        return t_e, t_cmd >= t_max

    # ------------------------------------------------------------------ one-degree-of-freedom modes
    _slipping = False

    def _step_1dof(self, i, v0, t_dem, t_d, f_road, f_grade, kind, shares, cfg, cmode, mode):
        if cfg == PARK:
            return self._step_park(i, v0, t_dem, f_road, f_grade)
        h, r, k = self.h, self.r, self.k
        eng, rep = self.eng, self.reports[cmode]
        w_d0 = k * v0
        eta = {"motor_generator": self.eta_mg, "pump_motor": self.eta_pm}
        j_rot = self._j_drive(cfg, cmode)
        sat = False
        crank_busy = self.crank_left > 0.0
        standing_now = kind in ("stand", "park")
        # what each machine is asked (drive-shaft torques): the strategy's shares; while the engine
        # cannot drive yet (cranked, brought to its clutch's speed), the machines give all they can
        asked = dict(shares) if cmode == mode else {}
        if kind in ("parallel", "split") and cmode != mode:
            res = parallel_traction(rep, "electric", t_d, w_d0, eng, self.hyd, self.ele, self.eta_pm, self.eta_mg,
                                     self.soc, self.vgas, self.acc.pressure(self.vgas), h, self.st, self.names,
                                     None, fallback=True)
            asked = {s: c for s, c in res[0].items() if s != "engine"}
            sat = not res[2]
        self._slipping = False
        t_src = 0.0
        gear_p = mesh_p = 0.0          # per unit drive-shaft speed: loss torques (× ω_dm later)
        mach = {}
        for src, which in (("motor_generator", "mg"), ("pump_motor", "pm")):
            ratio = rep.ratios.get(self.names[src])
            if which == "mg" and cfg == MGFREE:
                continue                                   # free of the set: below
            if not ratio or standing_now:
                self._machine_torque(which, 0.0, 0.0)
                mach[which] = (0.0, 0.0)
                continue
            mesh = rep.mesh_efficiency.get(self.names[src], 1.0)
            c_d = asked.get(src, 0.0)
            cmd_drive = c_d / (abs(ratio) * eta[src] * mesh) if c_d >= 0 else c_d * eta[src] * mesh / abs(ratio)
            sgn = 1.0 if ratio >= 0 else -1.0
            t_s, _ = self._machine_torque(which, cmd_drive * sgn, ratio * max(w_d0, 1e-9), src in asked)
            d = t_s * sgn                                  # its drive torque, motoring positive
            if which == "pm":
                d = self._pump_step(abs(ratio) * w_d0, d)  # an accumulator running empty or full gives less
                t_s = d * sgn
            member = d * eta[src] if d >= 0 else d / eta[src]
            contrib = member * abs(ratio) * (mesh if member >= 0 else 1.0 / mesh)
            t_src += contrib
            gear_p += (d - member) * abs(ratio)
            mesh_p += member * abs(ratio) - contrib
            mach[which] = (ratio, t_s)
        # the engine
        t_acc = 0.0
        t_c = 0.0
        w_e0 = self.w_e
        eng_contrib = 0.0
        alpha_e = 0.0
        if self.on and cfg == LOCKED:
            rho = self.rho_e[cmode]
            mesh_e = rep.mesh_efficiency.get(self.names["engine"], 1.0)
            w_e0 = rho * w_d0
            t_acc = self.p_acc / w_e0 if w_e0 > 0 else 0.0
            want = shares.get("engine", 0.0) if (kind == "parallel" and cmode == mode) else 0.0
            t_cmd = want / (rho * mesh_e) + t_acc if want > 0 else t_acc
            t_e, full = self._engine_torque(t_cmd, w_e0)
            sat = sat or full
            t_net = t_e - t_acc
            eng_contrib = t_net * rho * (mesh_e if t_net >= 0 else 1.0 / mesh_e)
            mesh_p += t_net * rho - eng_contrib
            t_src += eng_contrib
        elif self.on:
            # declutched: its speed controller holds idle, brings it to its clutch's ring, or (below
            # idle, parallel mode 1) holds it at idle while the clutch slips and carries the engine's share
            w_ring = self.ring_of.get(cmode, self.rho_ring) * w_d0
            t_acc = self.p_acc / w_e0 if w_e0 > 0 else 0.0
            syncing = kind in ("parallel", "split") and mode != self.m_elec and not crank_busy \
                and (not self.weighs or self.plan[6])        # (a weighed plan may leave the engine nothing)
            slip = syncing and cfg == FREE and w_ring < eng.idle_speed and kind == "parallel" and "engine" in shares \
                and self._lock_from(cmode) == self.m_p1
            if slip:
                rep1 = self.reports[self.m_p1]
                rho = rep1.ratios[self.names["engine"]]
                mesh_e = rep1.mesh_efficiency.get(self.names["engine"], 1.0)
                want_c = shares.get("engine", 0.0) / (rho * mesh_e)
                if self.clutch_slip is not None:
                    want_c = min(want_c, self.clutch_slip)
                avail = self.t_e - t_acc + self.j_e * (w_e0 - eng.idle_speed) / self.tau_speed
                t_c = max(0.0, min(want_c, avail)) if w_e0 > w_ring else 0.0
                sat = sat or t_c < want_c - 1e-9
                t_cmd = t_acc + want_c + self.j_e * (eng.idle_speed - w_e0) / self.tau_speed
                self._slipping = True
                eng_contrib = t_c * rho * mesh_e
                mesh_p += t_c * rho - eng_contrib
                t_src += eng_contrib
            else:
                w_t = w_ring if (syncing and w_ring >= eng.idle_speed) else eng.idle_speed
                tau_s = SYNC_TIME_S if w_t != eng.idle_speed else self.tau_speed
                t_cmd = t_acc + self.j_e * (w_t - w_e0) / tau_s
            t_e, _ = self._engine_torque(t_cmd, w_e0)
            alpha_e = (t_e - t_acc - t_c) / self.j_e
        else:
            self.t_e = 0.0
            t_e = 0.0
            w_e0 = self.w_e if cfg == LOCKED else 0.0
        # the drive shaft, the final drive, the vehicle
        t_drive_steady = t_src * (self.i_fd * self.eta_fd if t_src >= 0 else self.i_fd / self.eta_fd)
        t_brake = min(0.0, t_dem - t_drive_steady) if t_dem < 0.0 else 0.0
        f_res = f_road + f_grade
        a, t_net_d, c = self._solve_1dof(t_src, j_rot, t_brake, f_res)
        if v0 <= 0.0 and (a <= 0.0 or t_dem <= 0.0 or self.stand[i]):
            a, f_road, f_grade = 0.0, 0.0, 0.0
            t_net_d = t_src
            c = self.i_fd * self.eta_fd if t_net_d >= 0 else self.i_fd / self.eta_fd
            t_brake = -c * t_net_d
        elif v0 + a * h < 0.0:
            a = -v0 / h
            t_net_d = t_src - j_rot * k * a
            c = self.i_fd * self.eta_fd if t_net_d >= 0 else self.i_fd / self.eta_fd
            t_brake = min(0.0, r * (self.m_kin * a + f_road + f_grade) - c * t_net_d)
        self.a_last = a
        v1 = v0 + a * h
        vm = 0.5 * (v0 + v1)
        w_dm = k * vm
        rec = self.rec
        # the engine over the step
        if self.on and cfg == LOCKED:
            w_em = self.rho_e[cmode] * w_dm
            self.w_e = self.rho_e[cmode] * k * v1
        elif self.on:
            w_e1 = w_e0 + alpha_e * h
            if w_e1 < 0.5 * eng.idle_speed:
                w_e1 = 0.5 * eng.idle_speed
                alpha_e = (w_e1 - w_e0) / h
            w_em = 0.5 * (w_e0 + w_e1)
            self.w_e = w_e1
            rec["inertia_power"][i] += self.j_e * alpha_e * w_em
            if t_c:
                w_ring_m = self.rho_ring * w_dm
                rec["clutch_loss"][i] += t_c * (w_em - w_ring_m)
                self.slip_j += t_c * (w_em - w_ring_m) * h
        else:
            w_em = self.rho_e[cmode] * w_dm if cfg == LOCKED else 0.0
            self.w_e = self.rho_e[cmode] * k * v1 if cfg == LOCKED else 0.0
        if self.on:
            rec["w_e"][i], rec["t_e"][i], rec["t_acc"][i], rec["engine_on"][i] = w_em, t_e - t_acc, t_acc, 1.0
            self.acc_j += t_acc * w_em * h
        else:
            rec["w_e"][i] = w_em
        # the machines and their storages at the step's mean speeds
        ratio_pm, t_pm = mach["pm"]
        w_pm = ratio_pm * w_dm
        if cfg == MGFREE:
            w_mg, t_mg = self._free_mg(i, w_d0, k * a, cmode)
        else:
            ratio_mg, t_mg = mach["mg"]
            w_mg = ratio_mg * w_dm
        self._storages(i, w_mg, t_mg, w_pm, t_pm)
        rec["gear_loss"][i] += gear_p * w_dm
        rec["mesh_loss"][i] += mesh_p * w_dm
        w_wm = vm / r
        rec["fd_loss"][i] = t_net_d * w_dm - c * t_net_d * w_wm
        rec["inertia_power"][i] += j_rot * k * a * w_dm
        rec["t_drive_src"][i] = t_src
        self._record_vehicle(i, vm, a, f_road, f_grade, t_dem, t_brake)
        return v1, sat

    def _free_mg(self, i, w_d0, al_d, mode):
        """The M/G free of the set brings itself to its next mode's speed (its own torque on its
        own rotor, within its envelope and the battery's limits, behind Eq. (3)'s lag): (its
        mean speed, its torque) over the step."""
        h = self.h
        rho = self.coef[mode][self.mg_shaft][0]
        w0 = self.w_m
        al_t = rho * al_d + (rho * w_d0 - w0) / SYNC_TIME_S
        lo, hi = self._mg_limits(w0)
        cmd = min(max(self.j_m * al_t, lo), hi)
        t = self.t_mg + (cmd - self.t_mg) * self.lag_m
        self.t_mg = t = min(max(t, lo), hi)
        w1 = w0 + t / self.j_m * h
        wm = 0.5 * (w0 + w1)
        self.w_m = w1
        self.rec["inertia_power"][i] += t * wm            # all of its torque goes into its rotor
        return wm, t

    def _solve_1dof(self, t_src, j_rot, t_brake, f_res):
        """m a = (c (T_src − J k a) + T_brake) / r − F, the final drive's factor c by the sign of
        the torque it carries."""
        r, k, m = self.r, self.k, self.m_kin
        for c in ((self.i_fd * self.eta_fd, self.i_fd / self.eta_fd) if t_src >= 0 else
                  (self.i_fd / self.eta_fd, self.i_fd * self.eta_fd)):
            a = (c * t_src + t_brake - r * f_res) / (r * m + c * j_rot * k)
            t_net = t_src - j_rot * k * a
            if (t_net >= 0) == (c < self.i_fd):
                return a, t_net, c
        # at the kink: the final drive carries nothing
        a = (t_brake - r * f_res) / (r * m)
        return a, t_src - j_rot * k * a, self.i_fd

    # ------------------------------------------------------------------ the power split
    def _step_split(self, i, v0, t_dem, t_d_dem, f_road, f_grade, shares, w_split, mode, target):
        h, r, k = self.h, self.r, self.k
        eng, rep = self.eng, self.reports[self.m_split]
        a_mg, b_mg = self.a_mg, self.b_mg
        jA, jB, jC = self.jA, self.jB, self.jC
        w_d0, w_e0 = k * v0, self.w_e
        # the engine's speed target: the split's own (the strategy's), or the next mode's lock
        al_d = k * self.a_last
        # the engine's speed target: the split's own (the strategy's), or the next mode's lock (which
        # moves with the drive shaft: its rate is followed too)
        rho_t = self.rho_e[mode] if (target == LOCKED and mode in self.rho_e) else \
            (self.rho_ring if target == FREE else None)
        w_t = rho_t * w_d0 if rho_t is not None else (w_split if w_split is not None else w_e0)
        w_t = min(max(w_t, eng.idle_speed), eng.speed_max)
        follow = rho_t * al_d if rho_t is not None else 0.0
        # the M/G gives the driver's output torque; the engine's own torque brings it to the split's
        # speed (as its speed controller holds a speed, ``tau_speed``) or, on the way to a lock, to
        # the lock's speed (quickly, ``SYNC_TIME_S``, as the chain plants' shifts)
        al_e_t = follow + (w_t - w_e0) / (self.tau_speed if target == SPLIT else SYNC_TIME_S)
        t_acc = self.p_acc / w_e0 if w_e0 > 0 else 0.0
        loss_u = rep.split_mesh_loss(1.0, w_d0, w_e0)       # the meshes' loss per N·m reaching the set
        t_d_want = max(t_d_dem, 0.0)
        # the M/G's member torque limits (its shaft's within its envelope and the battery's)
        w_mg0 = a_mg * w_d0 + b_mg * w_e0
        t_lo, t_hi = self._mg_limits(w_mg0)
        sun_hi = t_hi * self.eta_mg if t_hi * w_mg0 > 0 else t_hi / self.eta_mg
        sun_lo = t_lo * self.eta_mg if t_lo * w_mg0 > 0 else t_lo / self.eta_mg
        sun_lo, sun_hi = min(sun_lo, sun_hi), max(sun_lo, sun_hi)
        # the set's torques that give the driver's demand at the target's acceleration
        sun_full = (t_d_want + jA * al_d + jB * al_e_t) / a_mg
        t_sun_req = min(max(sun_full, sun_lo), sun_hi)
        te_req = jC * al_e_t + jB * al_d - b_mg * t_sun_req
        t_cmd = te_req * (1.0 + loss_u / w_e0) + t_acc if te_req >= 0 else te_req * (1.0 - loss_u / w_e0) + t_acc
        t_e, full = self._engine_torque(t_cmd, w_e0)
        t_net = t_e - t_acc
        te_set = t_net / (1.0 + loss_u / w_e0) if t_net >= 0 else t_net / max(1e-6, 1.0 - loss_u / w_e0)
        # the output first; the engine's speed, falling while its torque builds behind its lag, held
        # within its range by the M/G
        sun_want = t_sun_req
        if target != SPLIT or (full and w_e0 < w_t):
            # on the way to a lock (or in the split below its speed with the engine at full load) the
            # engine approaches the target at least as its speed controller would bring it
            # (``tau_speed``): the M/G gives up output where it must
            sun_sync = (jC * (follow + (w_t - w_e0) / self.tau_speed) + jB * al_d - te_set) / b_mg
            if (w_t > w_e0) == (b_mg < 0):
                sun_want = min(sun_want, sun_sync)
            else:
                sun_want = max(sun_want, sun_sync)
        w_next = w_e0 + (te_set + b_mg * sun_want - jB * al_d) / jC * h
        floor, ceil = eng.idle_speed, eng.speed_max
        if not floor <= w_next <= ceil:
            w_hold = floor if w_next < floor else ceil
            sun_want = (jC * (w_hold - w_e0) / SYNC_TIME_S + jB * al_d - te_set) / b_mg
        short = sun_want < sun_full - 1e-6
        sun_want = min(max(sun_want, sun_lo), sun_hi)
        t_mg_cmd = sun_want / self.eta_mg if sun_want * w_mg0 > 0 else sun_want * self.eta_mg
        t_mg_cmd = min(max(t_mg_cmd, t_lo), t_hi)
        t_mg = self.t_mg + (t_mg_cmd - self.t_mg) * self.lag_m          # Eq. (3)
        self.t_mg = t_mg = min(max(t_mg, t_lo), t_hi)
        t_sun = t_mg * self.eta_mg if t_mg * w_mg0 > 0 else t_mg / self.eta_mg
        self._machine_torque("pm", 0.0, w_d0)
        # the dynamics: a_mg T_sun − T_d = A α_d + B α_e;  T_e' + b T_sun = B α_d + C α_e;
        # m a = (c T_d + T_brake) / r − F
        f_res = f_road + f_grade
        t_steady = a_mg * t_sun
        t_brake = min(0.0, t_dem - t_steady * self.i_fd * self.eta_fd) if t_dem < 0.0 else 0.0
        q_e = te_set + b_mg * t_sun
        a = t_d = c = None
        for c_try in (self.i_fd * self.eta_fd, self.i_fd / self.eta_fd):
            # α_e = (q_e − B k a) / C;  T_d = a_mg T_sun − A k a − B α_e
            num = c_try * (a_mg * t_sun - jB * q_e / jC) + t_brake - r * f_res
            den = r * self.m_kin + c_try * k * (jA - jB * jB / jC)
            a_try = num / den
            td_try = a_mg * t_sun - jA * k * a_try - jB * (q_e - jB * k * a_try) / jC
            if (td_try >= 0) == (c_try < self.i_fd):
                a, t_d, c = a_try, td_try, c_try
                break
        if a is None:
            c = self.i_fd
            a = (t_brake - r * f_res) / (r * self.m_kin)
            t_d = a_mg * t_sun - jA * k * a - jB * (q_e - jB * k * a) / jC
        if v0 + a * h < 0.0:
            a = -v0 / h
            t_d = a_mg * t_sun - jA * k * a - jB * (q_e - jB * k * a) / jC
            c = self.i_fd * self.eta_fd if t_d >= 0 else self.i_fd / self.eta_fd
            t_brake = min(0.0, r * (self.m_kin * a + f_res) - c * t_d)
        al_d = k * a
        al_e = (q_e - jB * al_d) / jC
        self.a_last = a
        v1 = v0 + a * h
        vm = 0.5 * (v0 + v1)
        w_dm = k * vm
        w_e1 = w_e0 + al_e * h
        w_em = 0.5 * (w_e0 + w_e1)
        self.w_e = w_e1
        w_mgm = a_mg * w_dm + b_mg * w_em
        rec = self.rec
        rec["w_e"][i], rec["t_e"][i], rec["t_acc"][i], rec["engine_on"][i] = w_em, t_net, t_acc, 1.0
        self.acc_j += t_acc * w_em * h
        rec["mesh_loss"][i] += (t_net - te_set) * w_em
        rec["gear_loss"][i] += (t_mg - t_sun) * w_mgm
        rec["inertia_power"][i] += jA * al_d * w_dm + jB * (al_d * w_em + al_e * w_dm) + jC * al_e * w_em
        w_wm = vm / r
        rec["fd_loss"][i] = t_d * w_dm - c * t_d * w_wm
        rec["t_drive_src"][i] = a_mg * t_sun
        self._storages(i, w_mgm, t_mg, w_dm, 0.0)
        self._record_vehicle(i, vm, a, f_road, f_grade, t_dem, t_brake)
        return v1, short

    def _mg_limits(self, w_signed):
        """(lowest, highest) M/G shaft torque along its speed's direction this step in the split:
        its envelope within the battery's power limits (the backward split's own feasibility;
        the strategy's SOC thresholds choose the split's engine speed, not the reaction)."""
        mg = self.mg
        w = abs(w_signed)
        env = mg.max_torque(w)
        p_dis, p_chg = self.battery.power_limits(self.soc, self.h)
        p_dis -= self.p_acc if not self.on else 0.0
        if w <= 1e-3:
            mot = gen = env if mg.electric_power(w, env) <= p_dis else 0.0
        else:
            mot = env if mg.electric_power(w, env) <= p_dis else max(0.0, mg.torque_for_power(w, p_dis))
            gen = env if mg.electric_power(w, -env) >= -p_chg else max(0.0, -mg.torque_for_power(w, -p_chg))
        if w_signed >= 0:
            return -gen, mot
        return -mot, gen

    # ------------------------------------------------------------------ standing: the parking charge
    def _step_park(self, i, v0, t_dem, f_road, f_grade):
        """Standing, the engine drives the P/M (Table 1's parking row), or the M/G at the torque a
        weighing strategy asked (Section 2.5's battery charge), under its speed controller at the
        strategy's parking speed; the brake holds the bus."""
        h, eng = self.h, self.eng
        rep = self.reports[self.mode]
        battery = self.mode == self.m_park_battery
        src, which, eta = ("motor_generator", "mg", self.eta_mg) if battery else ("pump_motor", "pm", self.eta_pm)
        ratio = rep.ratios.get(self.names[src], 0.0)
        mesh = rep.mesh_efficiency.get(self.names["engine"], 1.0)
        c = self.coef[self.mode]
        j_eff = sum(jj * c[s][1] ** 2 for s, jj in self.rot) + self.j_free
        w_e0 = self.w_e
        w_s0 = abs(ratio) * w_e0
        t_acc = self.p_acc / w_e0 if w_e0 > 0 else 0.0
        w_t = self.st.parking_engine_speed
        if battery:
            cap = self.ele.regen_cap(w_s0, self.soc, h) if w_e0 > 0 else 0.0
            load_cap = min(cap * abs(ratio) / (eta * mesh), self.plan[7])       # at the engine
        else:
            cap = self.hyd.regen_cap(w_s0, self.vgas, h) if w_e0 > 0 else 0.0
            load_cap = cap * abs(ratio) / (eta * mesh)
        speed_term = j_eff * (w_t - w_e0) / self.tau_speed
        t_cmd = t_acc + load_cap + speed_term
        t_e, _ = self._engine_torque(t_cmd, w_e0)
        # the machine takes what the engine gives beyond its speed controller's need (the engine's
        # torque builds behind its lag, the machine's load with it)
        load = min(load_cap, max(0.0, t_e - t_acc - speed_term))
        gen = load * eta * mesh / abs(ratio) if ratio else 0.0
        # the M/G's torque signed along its speed, as in traction; the P/M's along its speed's size
        sgn = -1.0 if battery and ratio < 0 else 1.0
        t_s, _ = self._machine_torque(which, -gen * sgn, sgn * (w_s0 if w_s0 > 0 else 1e-9))
        d = t_s * sgn                                       # its drive torque: charging, negative
        if not battery:
            d = self._pump_step(w_s0, d)
            t_s = d * sgn
        member = d / eta                                    # charging: the set gives more than the shaft takes
        t_set = -member * abs(ratio) / mesh                 # what the engine's shaft gives the set
        alpha = (t_e - t_acc - t_set) / j_eff
        w_e1 = max(w_e0 + alpha * h, 0.5 * eng.idle_speed)
        alpha = (w_e1 - w_e0) / h
        w_em = 0.5 * (w_e0 + w_e1)
        self.w_e = w_e1
        rec = self.rec
        rec["w_e"][i], rec["t_e"][i], rec["t_acc"][i], rec["engine_on"][i] = w_em, t_e - t_acc, t_acc, 1.0
        self.acc_j += t_acc * w_em * h
        w_sm = abs(ratio) * w_em
        rec["mesh_loss"][i] += t_set * w_em + member * w_sm
        rec["gear_loss"][i] += (d - member) * w_sm
        rec["inertia_power"][i] += j_eff * alpha * w_em
        if battery:
            self._machine_torque("pm", 0.0, 0.0)
            self._storages(i, sgn * w_sm, t_s, 0.0, 0.0)
        else:
            self._storages(i, 0.0, 0.0, w_sm, t_s)
        self._record_vehicle(i, 0.0, 0.0, 0.0, 0.0, t_dem, 0.0)
        self.a_last = 0.0
        return v0, False

    # ------------------------------------------------------------------ storages and the record
    def _pump_step(self, w, d):
        """The accumulator's step for the P/M's drive torque d at speed w (the step's start):
        the torque it gives (less where the gas reaches a volume limit within the step)."""
        if d == 0.0:
            self._pm_app = None
            return 0.0
        app = self._pm_app = self.hyd.apply(w, d, self.vgas, self.h, self.on)
        if app[5] != d:
            self.t_pm = self.t_pm * (app[5] / d)
        return app[5]

    def _storages(self, i, w_mg, t_mg, w_pm, t_pm):
        rec, h = self.rec, self.h
        p_start = self.crank_power if self.crank_left > 0.0 else 0.0
        on = self.on
        if t_mg != 0.0 or p_start > 0.0 or (self.p_acc > 0 and not on):
            soc1, cur, p_el, _ = self.ele.apply(abs(w_mg), t_mg * (1 if w_mg >= 0 else -1), self.soc, h, on, p_start)
            rec["i_batt"][i], rec["p_mg_el"][i] = cur, p_el
            if not on:
                self.acc_j += self.p_acc * h
            self.soc = soc1
        rec["w_mg"][i], rec["t_mg"][i] = w_mg, t_mg
        pressure = self.acc.pressure(self.vgas)
        rec["p_gas"][i] = rec["p_port"][i] = pressure
        app, self._pm_app = self._pm_app, None
        if app is not None:
            self.vgas, rec["q_pm"][i], rec["p_gas"][i], rec["p_port"][i] = app[0], app[1], app[3], app[4]
        rec["w_pm"][i], rec["t_pm"][i] = w_pm, t_pm

    def _record_vehicle(self, i, vm, a, f_road, f_grade, t_dem, t_brake):
        rec = self.rec
        rec["vm"][i], rec["f_road"][i], rec["f_grade"][i] = vm, f_road, f_grade
        rec["t_wheel"][i], rec["w_wheel"][i], rec["t_brake"][i] = t_dem, vm / self.r, t_brake

    # ------------------------------------------------------------------ full load
    def full_load_acceleration(self, v: float, grade: float):
        """Steady state at speed ``v`` on ``grade`` at full demand: the strategy's traction
        mode there with every source settled at what it gives (the backward method's
        ``PlanetaryHybrid.max_drive_force`` at the storage levels this plant holds), the rotors
        of that mode accelerating with the vehicle, within the grip."""
        pt = self.pt
        pt.soc, pt.vgas = self.soc, self.vgas
        ch = self.graph.chassis
        if v > pt.speed_limit_mps() * (1 + 1e-9):
            return None, None
        role, t_d = pt.best_mode(float(v))
        rep = pt.reports[role]
        f = min(pt._wheel_force(t_d), float(ch.adhesion_limit(grade)))
        f_res = float(ch.road_force(v, grade)) + float(ch.grade_force(grade))
        return (f - f_res) / pt.mode_mass_kg(role, True), rep.name

    # ------------------------------------------------------------------ the result
    def result(self, cycle, ref, speeds, driver):
        rec = {k: np.asarray(v, float) for k, v in self.rec.items()}
        rec["grade"] = ref.grade
        # the engine's own fuel rate at each step's mean speed and torque (on arrays, once)
        eng = self.eng
        on = rec["engine_on"] > 0
        burn = np.asarray(eng.fuel_rate(np.minimum(rec["w_e"], eng.speed_max), rec["t_e"] + rec["t_acc"]), float)
        rec["fuel_rate"] = rec["fuel_rate"] + np.where(on, burn, 0.0)
        acc = self.acc
        vg = np.asarray(self.vgases)
        pressure = np.array([acc.pressure(x) for x in vg.tolist()])
        return ForwardPlanetaryResult(self.graph.name, cycle.name, ref.time_s, ref.speed_mps,
                                      np.asarray(speeds, float), rec, self.modes, self.graph, self.st,
                                      np.asarray(self.socs), pressure, vg, 0, dt_s=ref.step_s, driver=driver,
                                      clutch_slip_j=float(np.sum(rec["clutch_loss"]) * ref.step_s),
                                      accessories_j=self.acc_j)
