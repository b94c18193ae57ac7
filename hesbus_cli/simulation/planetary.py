"""A planetary hybrid (the HESV), mode by mode, run by ``engine.simulate``
(started by ``powertrains.planetary_hybrid``).

Each time step the strategy picks a mode (Table 1); the model graph's
kinematics of that mode (``graph.kinematics.analyse_mode``) give every
source's speed and torque relation to the drive shaft; the strategy shares
the drive-shaft torque among the running sources within what each can give,
and the storages move.  The wheel torque each interval asks for is Eq. (13)
as every bus computes it (``quasi_static.wheel_demand``), on arrays: for the
whole cycle on the first pass, for windows ahead of the loop after a
correction of the forward check (as ``chain``), and for the forward check's
candidate end speeds at once.  The planetary sets lose what their meshes lose
(``graph.kinematics``: each source's mesh efficiency in a one-degree-of-freedom
mode, applied in the direction its power flows; in the power split the engine
makes up the meshes' loss), as the gear pairs, the final drive, the machines
and the storages lose theirs; an energy audit closes over all of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hesbus_cli.components.driveline import FrictionClutch
from hesbus_cli.components.electric import ElectricMachine
from hesbus_cli.components.engine import optimal_operating_line
from hesbus_cli.components.hydraulic import PumpMotor
from hesbus_cli.components.planetary import ShaftBrake, ShaftClutch
from hesbus_cli.errors import SimulationError
from hesbus_cli.graph.kinematics import analyse_mode
from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.simulation.audit import Ledger, planetary_ledger
from hesbus_cli.simulation.chain import FIRST_WINDOW, WINDOW
from hesbus_cli.simulation.core import STANDSTILL
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.forward_check import highest_first
from hesbus_cli.simulation.quasi_static import wheel_demand
from hesbus_cli.simulation.result import RunResult, accumulator_trace, battery_trace
from hesbus_cli.simulation.starts import crank_energy, electric_crank_energy, fuel_crank_kg

MODE_NONE = STANDSTILL
# an engine start's record (``simulation.starts``), written where one happens
START_KEYS = ("engine_start", "start_energy", "start_power", "start_fuel")
# the columns of ``quasi_static.wheel_demand`` an interval's step reads, in its order
DEMAND_KEYS = ("vm", "accel", "t_wheel", "f_road", "f_grade")


@dataclass
class PlanetaryResult(RunResult):
    """A planetary hybrid's run: the per-interval record of every source (``rec``)."""

    vehicle: str
    cycle: str
    time_s: np.ndarray
    target_speed: np.ndarray
    achieved_speed: np.ndarray
    rec: dict
    modes: list
    graph: object
    strategy: object
    soc: np.ndarray
    pressure: np.ndarray
    gas_volume: np.ndarray              # the accumulator's, at every sample [m³]
    corrected_steps: int = 0
    balance: dict = None

    @cached_property
    def ledger(self) -> Ledger:
        """The powertrain's side of the energy audit (``simulation.audit``)."""
        return planetary_ledger(self)

    @property
    def level(self):
        return self.soc

    @cached_property
    def series(self) -> dict:
        rec, dt = self.rec, self.dt
        v = self.achieved_speed
        on = rec["engine_on"] > 0
        return {"dt": dt, "vm": rec["vm"], "accel": (v[1:] - v[:-1]) / dt, "grade": rec["grade"],
                "f_road": rec["f_road"], "f_grade": rec["f_grade"], "t_wheel": rec["t_wheel"],
                "w_wheel": rec["w_wheel"], "brake_torque": rec["t_brake"], "engine_speed": rec["w_e"],
                "engine_torque": rec["t_e"] + rec["t_acc"], "fuel_rate": rec["fuel_rate"], "engine_on": on,
                # running with nothing to drive but its accessories (idling at a stop or for a low battery)
                "engine_idle": on & (np.abs(rec["t_e"]) <= 1e-9),
                "engine_start": rec["engine_start"] > 0, "engine_start_energy": rec["start_energy"]}

    @cached_property
    def storages(self) -> dict:
        rec = self.rec
        g = self.graph
        mg = next(c for c in g.components.values() if isinstance(c, ElectricMachine))
        pm = next(c for c in g.components.values() if isinstance(c, PumpMotor))
        battery, acc = g.storages[mg.storage], g.storages[pm.storage]
        braking = rec["t_drive_src"] < 0
        i = rec["i_batt"]
        terminal = battery.open_circuit_voltage * i - battery.internal_resistance * i * i
        return {mg.storage: battery_trace(mg.storage, battery, self.soc, i, terminal,
                                          np.where(braking, np.maximum(-rec["p_mg_el"], 0.0), 0.0)),
                pm.storage: accumulator_trace(pm.storage, acc, self.pressure, rec["q_pm"],
                                              np.where(braking, np.maximum(-rec["q_pm"], 0.0) * rec["p_port"], 0.0))}

    @property
    def machines(self) -> dict:
        g, rec = self.graph, self.rec
        mg = next(c for c in g.components.values() if isinstance(c, ElectricMachine))
        pm = next(c for c in g.components.values() if isinstance(c, PumpMotor))
        return {mg.name: (rec["w_mg"], rec["t_mg"]), pm.name: (rec["w_pm"], rec["t_pm"])}

    @property
    def fuel_properties(self) -> tuple:
        m = self.graph.engine_component().model
        return m.lhv_j_per_kg, m.density_kg_per_m3

    def extra_columns(self) -> dict:
        """Every clutch's and brake's state, the drive shaft's and every shaft's speed; a
        machine turns with its shaft whether or not it is working."""
        g, rec = self.graph, self.rec
        modes = {m.name: m for m in g.modes}
        switches = sorted(n for n, c in g.components.items()
                          if isinstance(c, (ShaftClutch, ShaftBrake, FrictionClutch)))
        cols = {f"{sw}_engaged": [int(m in modes and sw in modes[m].engaged) for m in self.modes] for sw in switches}
        fd = next(c.ratio for c in g.components.values() if getattr(c, "output", None) == g.wheel_shaft)
        cols["drive_shaft_speed_rpm"] = rec["w_wheel"] * fd * 30 / np.pi
        shafts = self.shaft_speed_columns()
        for comp in g.components.values():
            if isinstance(comp, (ElectricMachine, PumpMotor)):
                cols[f"{comp.name}_speed_rpm"] = shafts[f"{comp.shaft}_speed_rpm"]
        cols.update(shafts)
        return cols

    def shaft_speed_columns(self) -> dict:
        """Every shaft's speed [rpm] in every interval, from its mode's kinematics
        (``ModeReport.shaft_ratios`` / ``shaft_relations``); shafts a mode leaves free and
        unloaded (and everything at a standstill) are at rest."""
        g, rec = self.graph, self.rec
        modes = {m.name: m for m in g.modes}
        reports = {name: analyse_mode(g, modes[name], g.ratio_reference_shaft) for name in set(self.modes)
                   if name in modes}
        fd = next(c.ratio for c in g.components.values() if getattr(c, "output", None) == g.wheel_shaft)
        w_d = rec["w_wheel"] * fd
        w_e = rec["w_e"]
        engine_shaft = g.engine_component().shaft
        out = {}
        for shaft in sorted(g.shafts):
            speed = np.zeros(len(w_d))
            for k, name in enumerate(self.modes):
                rep = reports.get(name)
                if shaft == engine_shaft:
                    speed[k] = w_e[k]          # the engine's own speed (it slips its clutch below idle)
                elif rep is None:
                    speed[k] = 0.0
                elif shaft in rep.shaft_relations:
                    a, b = rep.shaft_relations[shaft]
                    speed[k] = a * w_d[k] + b * w_e[k]
                elif shaft in rep.shaft_ratios:
                    base = w_d[k] if modes[name].drives_wheels else w_e[k]
                    speed[k] = rep.shaft_ratios[shaft] * base
            out[f"{shaft}_speed_rpm"] = speed * 30 / np.pi
        return out


def planetary_parts(graph):
    """The HESV's parts from its graph: engine, M/G, P/M, battery, accumulator, the
    strategy's mode reports, the gear pairs behind each machine and the final drive."""
    eng = next(c for c in graph.components.values() if c.__class__.__name__ == "Engine")
    mg = next(c for c in graph.components.values() if isinstance(c, ElectricMachine))
    pm = next(c for c in graph.components.values() if isinstance(c, PumpMotor))
    battery = graph.storages[mg.storage]
    acc = graph.storages[pm.storage]
    modes = {m.name: m for m in graph.modes}
    ref = graph.ratio_reference_shaft
    reports = {name: analyse_mode(graph, modes[name], ref) for name in graph.strategy.modes.values()}
    # gears between each machine and the gear set (their efficiency), and the final drive
    from hesbus_cli.components.driveline import FixedGear
    gear_of = {}
    fd = None
    for c in graph.components.values():
        if isinstance(c, FixedGear):
            if c.input == mg.shaft:
                gear_of["mg"] = c
            elif c.input == pm.shaft:
                gear_of["pm"] = c
            elif c.output == graph.wheel_shaft:
                fd = c
    if fd is None or fd.input != ref:
        raise SimulationError(f"{graph.name}: expected a final drive from {ref!r} to the wheel shaft")
    return eng, mg, pm, battery, acc, reports, gear_of, fd


def mode_inertias(graph, reports) -> tuple[dict, dict]:
    """Per mode (by name): the rotating inertia [kg·m²] turning with the drive shaft in a
    one-degree-of-freedom mode, and a two-degree-of-freedom mode's rotors as (A, B, C) of
    ½ (A ω_d² + 2 B ω_d ω_e + C ω_e²) (none where the chassis lumps them in a rotating-mass
    factor)."""
    ch = graph.chassis
    skip = {graph.wheel_shaft, graph.ratio_reference_shaft}
    split_inertia = {}
    for m in reports.values():
        rel = {sh: ab for sh, ab in m.shaft_relations.items() if sh not in skip}
        js = [(graph.shaft_inertia.get(sh, 0.0) if ch.rotating_mass_factor is None else 0.0, a, b)
              for sh, (a, b) in rel.items()]
        split_inertia[m.name] = (sum(j * a * a for j, a, _ in js), sum(j * a * b for j, a, b in js),
                                 sum(j * b * b for j, _, b in js))
    j_mode = {m.name: (0.0 if ch.rotating_mass_factor is not None else
                       sum(graph.shaft_inertia.get(sh, 0.0) * ratio * ratio
                           for sh, ratio in m.shaft_ratios.items() if sh not in skip))
              for m in reports.values()}
    return j_mode, split_inertia


def engine_clutch_slip_torque(graph, eng):
    """The Eq. (12) slip torque [N·m] of the clutch on the engine's shaft, which limits a
    slipping engine (None: no such clutch)."""
    return next((c.slip_torque for c in graph.components.values()
                 if isinstance(c, ShaftClutch) and eng.shaft in c.shafts), None)


def _parallel_traction(rep, role, t_d, w_d, eng, hyd, ele, eta_pm, eta_mg, s_soc, s_vgas, pressure, dt, st,
                       names, engine_clutch_slip=None, fallback=False):
    """Drive-shaft shares in a one-degree-of-freedom mode: P/M, then M/G, then
    engine in parallel mode 1; engine, then M/G in parallel mode 2."""
    remaining, contrib = t_d, {}
    for src in st.source_order(role, fallback):
        if remaining <= 1e-9:
            break
        ratio = rep.ratios.get(names[src])
        if not ratio:
            continue
        w_s = ratio * w_d
        mesh = rep.mesh_efficiency.get(names[src], 1.0)
        if src == "pump_motor":
            cap = hyd.traction_cap(abs(w_s), s_vgas, dt) if st.may_drive(src, pressure) else 0.0
            cap_d = cap * abs(ratio) * eta_pm * mesh
        elif src == "motor_generator":
            cap = ele.traction_cap(abs(w_s), s_soc, dt) if st.may_drive(src, s_soc) else 0.0
            cap_d = cap * abs(ratio) * eta_mg * mesh
        else:
            if w_s > eng.speed_max:
                continue
            # below idle the engine clutch slips with the engine at idle speed, carrying at
            # most its Eq. (12) slip torque
            t_max = float(eng.max_torque(float(max(w_s, eng.idle_speed))))
            if w_s < eng.idle_speed and engine_clutch_slip is not None:
                t_max = min(t_max, engine_clutch_slip)
            cap_d = t_max * ratio * mesh
        c = min(remaining, cap_d)
        if c > 0:
            contrib[src] = c
            remaining -= c
    return contrib, rep.name, remaining <= 1e-6, None


def _split_traction(rep, t_d, w_d, eng, mg, battery, ool_t, ool_w, eta_mg, s_soc, dt, st,
                    inertia=(0.0, 0.0, 0.0), al_d=0.0, w_e_prev=None, reserve=0.0, engine_speed=None):
    """The power split: the engine torque follows from the output torque, its
    speed from the minimum-BSFC line, moved towards no M/G power where the
    battery cannot take or give what the line would ask.

    With two degrees of freedom the rotors' kinetic energy is
    ½ (A ω_d² + 2 B ω_d ω_e + C ω_e²) (``inertia`` = (A, B, C), from every
    shaft's speed relation ω = a ω_d + b ω_e); Lagrange's equations with the
    drive-shaft acceleration of the cycle and the engine's from its speed in
    the interval before (when that was in the split too) give the M/G and
    engine torques:  a_mg T_mg − T_d = A α_d + B α_e,  T_e + b_mg T_mg = B α_d + C α_e.

    ``engine_speed``: the engine speed a strategy that weighs candidates chose (instead of
    the minimum-BSFC line's)."""
    if rep.free_speed != eng.name or mg.name not in rep.speed_relations:
        return {}, rep.name, False, None
    tb = rep.torque_balance
    a_mg, b_mg = rep.speed_relations[mg.name]
    t_e_steady = t_d / tb["output"]
    lo, hi = eng.idle_speed, eng.speed_max
    w_zero = min(hi, max(lo, -a_mg * w_d / b_mg))
    # near the minimum-BSFC line, but never below the speed at which the M/G stops
    # generating: in the split "the remainder is converted into electric energy" (Section 2.2)
    w_e = min(hi, max(lo, float(np.interp(t_e_steady, ool_t, ool_w)), w_zero)) if engine_speed is None \
        else engine_speed
    j_a, j_b, j_c = inertia

    def operating_point(w_e):
        al_e = (w_e - w_e_prev) / dt if w_e_prev is not None else 0.0
        q_d, q_e = j_a * al_d + j_b * al_e, j_b * al_d + j_c * al_e
        t_sun = (t_d + q_d) / a_mg
        t_e = q_e - b_mg * t_sun
        w_sun = a_mg * w_d + b_mg * w_e
        p_shaft = _machine_power(t_sun * w_sun, eta_mg)
        t_mg = p_shaft / w_sun if abs(w_sun) > 1e-6 else t_sun
        # the machine's electric power for its shaft power t_mg·w_sun, whichever way it turns
        # (as ``ElectricDrive.apply`` computes it: speed magnitude, torque signed by the power)
        p_el = mg.electric_power(abs(w_sun), t_mg if w_sun >= 0 else -t_mg)
        # the meshes' loss at the lossless torques, made up by the engine
        mesh_loss = rep.split_mesh_loss(t_e, w_d, w_e)
        return t_e + mesh_loss / w_e, t_sun, w_sun, p_el, q_d * w_d + q_e * w_e, mesh_loss

    t_e, t_sun, w_sun, p_el, p_rotors, mesh_loss = operating_point(w_e)
    p_dis, p_chg = battery.power_limits(s_soc, dt)
    p_dis -= reserve          # an engine start's cranking, kept back
    if (p_el < 0 and (p_el < -p_chg or s_soc >= st.soc_full)) or (p_el > 0 and (p_el > p_dis or s_soc <= st.soc_off)):
        w_e = w_zero
        t_e, t_sun, w_sun, p_el, p_rotors, mesh_loss = operating_point(w_e)
    t_max = float(eng.max_torque(float(w_e)))
    feasible = (t_e <= t_max * (1 + 1e-9) and abs(t_sun) <= mg.max_torque(w_sun) * (1 + 1e-9)
                and lo <= w_e <= hi and (p_el <= p_dis + 1e-6) and (p_el >= -p_chg - 1e-6))
    return {"engine_split": t_d}, rep.name, feasible, (w_e, t_e, w_sun, t_sun, p_rotors, mesh_loss)


def _chosen_traction(chosen, rep, t_d_road, j_mode, al_d, w_d, k, mode_of, rec, split_traction, names):
    """The drive-shaft shares of a control a strategy chose (``choose_traction``: role, P/M and
    M/G drive-shaft torques [N·m], the split's engine speed [rad/s]): in a one-degree-of-
    freedom mode the engine gives the rest of the drive-shaft torque; the power split at the
    chosen engine speed (``_split_traction``)."""
    role, t_pm, t_mg, w_e = chosen
    t_d = t_d_road + j_mode[rep.name] * al_d
    if role == "power_split":
        within = k > 0 and mode_of[k - 1] == rep.name
        return split_traction(rep, t_d, rec["w_e"][k - 1] if within else None, w_e)
    contrib = {}
    for src, c in (("pump_motor", t_pm), ("motor_generator", t_mg)):
        if c != 0.0 and rep.ratios.get(names[src]):
            contrib[src] = c
    rest = t_d - sum(contrib.values())
    if rest > 1e-9 and rep.ratios.get(names["engine"]):
        contrib["engine"] = rest
    return contrib, rep.name, rest <= 1e-6 or "engine" in contrib, None


def _machine_power(member_power, eta):
    """Shaft power of a machine behind a gear pair of efficiency eta."""
    return member_power / eta if member_power > 0 else member_power * eta


# the interval's traction rules, public for the forward plant (``powertrains.planetary_forward``)
parallel_traction, split_traction = _parallel_traction, _split_traction


class PlanetaryRun:
    """One run of a planetary hybrid, interval by interval (``core.PowertrainRun``)."""

    candidates = 48

    def __init__(self, graph, cycle: Cycle, *, strategy=None, initial_soc=None, initial_pressure=None):
        strategy = strategy or graph.strategy
        eng, mg, pm, battery, acc, reports, gear_of, fd = planetary_parts(graph)
        st = strategy
        ele = ElectricDrive(mg, battery, graph.chassis.accessory_power_w)
        hyd = HydraulicDrive(pm, acc, st.p_h)
        p_acc = graph.chassis.accessory_power_w
        r_elec_e = reports[st.modes["electric_with_engine"]]
        r_direct = reports[st.modes["direct"]]
        r_park = reports.get(st.modes.get("parking_charge"))
        r_park_battery = reports.get(st.modes.get("parking_battery_charge"))
        eta_mg = gear_of["mg"].efficiency if "mg" in gear_of else 1.0
        eta_pm = gear_of["pm"].efficiency if "pm" in gear_of else 1.0
        ool_p, ool_w, ool_t = optimal_operating_line(eng)
        ch = graph.chassis
        r = graph.wheels.radius_m
        i_fd, eta_fd = fd.ratio, fd.efficiency
        # the final drive's input shaft turns with the wheels in every mode: its inertia, seen at
        # the wheels, is lumped with the wheel shaft's in Eq. (13) (``quasi_static.wheel_demand``)
        self.j_extra = graph.shaft_inertia.get(fd.input, 0.0) * i_fd ** 2
        by_name = {m.name: m for m in reports.values()}
        j_mode, split_inertia = mode_inertias(graph, reports)
        engine_clutch_slip = engine_clutch_slip_torque(graph, eng)
        # the mode reports name sources by component; the rules below speak of their kinds
        names = {"engine": eng.name, "motor_generator": mg.name, "pump_motor": pm.name}

        t = cycle.time_s
        v = cycle.speed_mps.astype(float).copy()
        n = len(t) - 1
        grade_all = 0.5 * (cycle.grade[1:] + cycle.grade[:-1])
        soc = np.empty(n + 1)
        soc[0] = graph.initial_levels[mg.storage] if initial_soc is None else initial_soc
        vgas = np.empty(n + 1)
        vgas[0] = acc.gas_volume(graph.initial_levels[pm.storage] if initial_pressure is None else initial_pressure)
        keys = ("fuel_rate", "w_e", "t_e", "w_mg", "t_mg", "p_mg_el", "i_batt", "w_pm", "t_pm", "q_pm",
                "p_gas", "p_port", "t_brake", "t_wheel", "w_wheel", "t_drive_src", "f_road", "f_grade", "vm",
                "gear_loss", "fd_loss", "engine_on", "clutch_loss", "t_acc", "inertia_power", "mesh_loss")
        rec = {k: np.zeros(n) for k in keys + START_KEYS}
        mode_of = [MODE_NONE] * n

        # engine starts (``simulation.starts``): the M/G cranks the engine shaft's inertia from
        # the battery, or the engine's own fuel where the battery cannot within its limits
        j_crank = graph.shaft_inertia.get(eng.shaft, 0.0)
        start_fuel = getattr(eng, "start_fuel_kg", 0.0)
        lhv = eng.model.lhv_j_per_kg
        fuel_eff = st.equivalent_fuel_conversion_efficiency

        def step(k, dem, s_soc, s_vgas, band_state):
            """One interval, its wheel demand ``dem`` = (vm, a, t_wheel, f_road, f_grade)
            (``wheel_demand``); where the engine starts and the battery cannot also crank it,
            again with the cranking power kept back from the M/G's traction, and where it
            cannot even so, cranked from fuel."""
            res = step_with(k, dem, s_soc, s_vgas, band_state, 0.0, False)
            short = res[6]
            if short is None:
                return res[:6]
            ele.reserve = short
            try:
                res = step_with(k, dem, s_soc, s_vgas, band_state, short, False)
            finally:
                ele.reserve = 0.0
            if res[6] is None:
                return res[:6]
            return step_with(k, dem, s_soc, s_vgas, band_state, 0.0, True)[:6]

        def step_with(k, dem, s_soc, s_vgas, band_state, reserve, crank_fuel):
            dt = t[k + 1] - t[k]
            vm, a, t_w, f_road, f_grade = dem
            w_w = vm / r
            w_d = w_w * i_fd
            al_d = a / r * i_fd
            out = dict(fuel_rate=0.0, w_e=0.0, t_e=0.0, w_mg=0.0, t_mg=0.0, p_mg_el=0.0, i_batt=0.0,
                       w_pm=0.0, t_pm=0.0, q_pm=0.0, p_gas=acc.pressure(s_vgas), p_port=0.0, t_brake=0.0,
                       t_wheel=t_w, w_wheel=w_w, t_drive_src=0.0, f_road=f_road, f_grade=f_grade, vm=vm,
                       gear_loss=0.0, fd_loss=0.0, engine_on=0.0, clutch_loss=0.0, t_acc=0.0, inertia_power=0.0,
                       mesh_loss=0.0)
            mode = MODE_NONE
            band, dwell = band_state
            pressure = acc.pressure(s_vgas)
            contrib = {}                     # source -> drive-shaft torque it delivers
            t_e_member = None
            split = None
            feasible = True
            if vm <= 0:
                if r_park is not None and st.parking_charge_wanted(pressure):
                    mode = r_park.name
                    w_e = st.parking_engine_speed
                    ratio_pm = r_park.ratios.get(names["pump_motor"], 0.0)
                    w_pm = abs(ratio_pm) * w_e
                    cap = hyd.regen_cap(w_pm, s_vgas, dt)
                    park_mesh = r_park.mesh_efficiency.get(names["engine"], 1.0)
                    t_e_member = min(cap * abs(ratio_pm) / (eta_pm * park_mesh), float(eng.max_torque(float(w_e))))
                    # the P/M's member takes the engine's power less the meshes' loss; its gear pair
                    # loses its share of the rest
                    contrib["pump_motor_park"] = (w_pm, -t_e_member * park_mesh / abs(ratio_pm) if ratio_pm else 0.0)
                    out.update(w_e=w_e, t_e=t_e_member, engine_on=1.0,
                               mesh_loss=t_e_member * w_e * (1.0 - park_mesh))
                elif r_park_battery is not None:
                    # Section 2.5: the engine may charge the battery through the M/G where the bus
                    # stands; a strategy that weighs it says at what engine torque (None: not now)
                    t_e_member = st.parking_battery_torque(
                        k, s_soc, s_vgas, dt, (k == 0 or bool(rec["engine_on"][k - 1]),
                                               rec["w_e"][k - 1] if k > 0 else 0.0,
                                               mode_of[k - 1] if k > 0 else MODE_NONE))
                    if t_e_member is not None:
                        mode = r_park_battery.name
                        w_e = st.parking_engine_speed
                        park_mesh = r_park_battery.mesh_efficiency.get(names["engine"], 1.0)
                        # the M/G's member takes the engine's power less the meshes' loss
                        contrib["motor_generator_park"] = (
                            r_park_battery.ratios[names["motor_generator"]] * w_e, -t_e_member * w_e * park_mesh)
                        out.update(w_e=w_e, t_e=t_e_member, engine_on=1.0,
                                   mesh_loss=t_e_member * w_e * (1.0 - park_mesh))
            else:
                t_d = t_w / (i_fd * eta_fd) if t_w >= 0 else t_w * eta_fd / i_fd
                if t_d > 0:
                    t_d_road = t_d
                    # a strategy that weighs candidate controls chooses the mode and the split
                    chosen = st.choose_traction(k, dem, dt, s_soc, s_vgas,
                                                (k == 0 or bool(rec["engine_on"][k - 1]),
                                                 rec["w_e"][k - 1] if k > 0 else 0.0,
                                                 mode_of[k - 1] if k > 0 else MODE_NONE))
                    if chosen is not None:
                        contrib, mode, feasible, split = _chosen_traction(
                            chosen, reports[st.modes[chosen[0]]], t_d_road, j_mode, al_d, w_d, k, mode_of, rec,
                            lambda rep, t_d, w_prev, w_e: _split_traction(
                                rep, t_d, w_d, eng, mg, battery, ool_t, ool_w, eta_mg, s_soc, dt, st,
                                split_inertia[rep.name], al_d, w_prev, reserve, engine_speed=w_e), names)
                    # the strategy's band and the modes to try in order (where none was chosen, or
                    # the choice cannot be done after all)
                    tried, (band, dwell) = st.traction_roles(vm, dt, (band, dwell)) \
                        if chosen is None or not feasible else ((), (band, dwell))
                    for role in tried:
                        rep = reports[st.modes[role]]
                        t_d = t_d_road + j_mode[rep.name] * al_d
                        if role == "power_split":
                            # the engine's acceleration within the split; the jump of its speed
                            # where the mode changes is not counted, as at a gear shift of the TV
                            # or an engine start in any bus (counting one side of such jumps
                            # would credit energy that was never charged)
                            within = k > 0 and mode_of[k - 1] == rep.name
                            res = _split_traction(rep, t_d, w_d, eng, mg, battery, ool_t, ool_w, eta_mg,
                                                  s_soc, dt, st, split_inertia[rep.name], al_d,
                                                  rec["w_e"][k - 1] if within else None, reserve)
                        else:
                            res = _parallel_traction(rep, role, t_d, w_d, eng, hyd, ele,
                                                     eta_pm, eta_mg, s_soc, s_vgas, pressure, dt, st, names,
                                                     engine_clutch_slip, fallback=role != tried[0])
                        contrib, mode, feasible, split = res
                        if feasible:
                            break
                else:
                    band, dwell = None, 0.0
                    rep = reports[st.modes[st.regeneration_role(vm)]]
                    mode = rep.name
                    t_d += j_mode[rep.name] * al_d        # the rotors give back their energy too
                    remaining = t_d                       # negative
                    if st.regeneration_allowed(vm):
                        for src in st.REGENERATION_ORDER:
                            ratio = rep.ratios.get(names[src])
                            if ratio is None or remaining >= -1e-9:
                                continue
                            w_s = abs(ratio) * w_d
                            mesh = rep.mesh_efficiency.get(names[src], 1.0)
                            if src == "pump_motor":
                                cap = hyd.regen_cap(w_s, s_vgas, dt) if st.may_regenerate(src, pressure) else 0.0
                                cap_d = cap * abs(ratio) / (eta_pm * mesh)
                            else:
                                cap = ele.regen_cap(w_s, s_soc, dt) if st.may_regenerate(src, s_soc) else 0.0
                                cap_d = cap * abs(ratio) / (eta_mg * mesh)
                            c = max(remaining, -cap_d)
                            contrib[src] = c
                            remaining -= c
                    e_ratio = rep.ratios.get(names["engine"])
                    if e_ratio and st.regeneration_allowed(vm):
                        # Table 1 keeps the engine clutch engaged in regeneration 1: the stopped
                        # engine (fuel cut) is dragged, and brakes after the P/M and the M/G, with
                        # what they leave (Section 2.4's order), before the friction brake
                        w_e = e_ratio * w_d
                        mesh = rep.mesh_efficiency.get(names["engine"], 1.0)
                        drag = float(eng.closed_throttle_torque(float(w_e))) * e_ratio / mesh
                        contrib["engine_drag"] = max(drag, remaining) if remaining < 0 else 0.0
                        remaining -= contrib["engine_drag"]
                        out.update(w_e=w_e, t_e=contrib["engine_drag"] * mesh / e_ratio,
                                   mesh_loss=-contrib["engine_drag"] * w_d * (1.0 - mesh))
            # --- the sources' operating points from their drive-shaft shares
            new_soc, new_vgas = s_soc, s_vgas
            p_mg_member = 0.0
            p_pm_member = 0.0
            if split is not None:
                w_e, t_e, w_sun, t_sun, p_rotors, mesh_loss = split
                out.update(w_e=w_e, t_e=t_e, engine_on=1.0, mesh_loss=mesh_loss)
                p_mg_member = t_sun * w_sun
                w_mg_shaft = w_sun
            else:
                w_mg_shaft = 0.0
            if "motor_generator_park" in contrib:
                w_mg_shaft, p_mg_member = contrib["motor_generator_park"]
            if "engine" in contrib:
                rep = r_elec_e if mode == r_elec_e.name else r_direct
                ratio = rep.ratios[names["engine"]]
                mesh = rep.mesh_efficiency.get(names["engine"], 1.0)
                w_in = ratio * w_d
                w_e = max(w_in, eng.idle_speed)       # below idle the engine clutch slips
                t_e = contrib["engine"] / (ratio * mesh)
                out.update(w_e=w_e, t_e=t_e, engine_on=1.0, clutch_loss=t_e * (w_e - w_in),
                           mesh_loss=out["mesh_loss"] + t_e * w_in - contrib["engine"] * w_d)
            if "motor_generator" in contrib:
                rep = by_name[mode]
                ratio = rep.ratios[names["motor_generator"]]
                w_mg_shaft = ratio * w_d
                p_drive = contrib["motor_generator"] * w_d
                p_mg_member = _machine_power(p_drive, rep.mesh_efficiency.get(names["motor_generator"], 1.0))
                out["mesh_loss"] += abs(p_mg_member - p_drive)
            if "pump_motor" in contrib or "pump_motor_park" in contrib:
                if "pump_motor_park" in contrib:
                    w_pm_shaft, t_member = contrib["pump_motor_park"]
                    p_pm_member = t_member * w_pm_shaft
                    pm_mesh, pm_mesh_loss = park_mesh, 0.0
                else:
                    rep = by_name[mode]
                    w_pm_shaft = rep.ratios[names["pump_motor"]] * w_d
                    pm_mesh = rep.mesh_efficiency.get(names["pump_motor"], 1.0)
                    p_pm_member = _machine_power(contrib["pump_motor"] * w_d, pm_mesh)
                    pm_mesh_loss = abs(p_pm_member - contrib["pump_motor"] * w_d)
                    out["mesh_loss"] += pm_mesh_loss
                p_pm_shaft = _machine_power(p_pm_member, eta_pm)
                t_pm = p_pm_shaft / abs(w_pm_shaft) if abs(w_pm_shaft) > 1e-9 else 0.0
                new_vgas, q, x, p_gas, port, t_done = hyd.apply(abs(w_pm_shaft), t_pm, s_vgas, dt, True)
                if t_done != t_pm:
                    # the accumulator ran full or empty within the step: the P/M gave less
                    p_pm_shaft = t_done * abs(w_pm_shaft)
                    p_pm_member = p_pm_shaft * eta_pm if p_pm_shaft > 0 else p_pm_shaft / eta_pm
                    t_pm = t_done
                    if "pump_motor_park" in contrib:
                        out["t_e"] = -p_pm_member / (pm_mesh * out["w_e"]) if out["w_e"] > 0 else 0.0
                        out["mesh_loss"] = out["t_e"] * out["w_e"] * (1.0 - pm_mesh)
                    else:
                        p_drive = _machine_power(p_pm_member, 1.0 / pm_mesh)
                        out["mesh_loss"] += abs(p_pm_member - p_drive) - pm_mesh_loss
                        contrib["pump_motor"] = p_drive / w_d
                        if p_pm_member > 0:
                            feasible = False          # traction fell short: the forward check lowers the speed
                out.update(w_pm=abs(w_pm_shaft), t_pm=t_pm, q_pm=q, p_gas=p_gas, p_port=port,
                           gear_loss=out["gear_loss"] + abs(p_pm_shaft - p_pm_member))
            if p_acc > 0 and not out["engine_on"] and s_soc <= st.soc_off:
                # a low battery cannot carry the accessories: the engine idles for them
                out.update(w_e=eng.idle_speed, t_e=0.0, engine_on=1.0)
            # an engine start: running now, not in the interval before (the first interval is
            # never one: an engine running there runs already)
            p_start = fuel = 0.0
            short = None
            if out["engine_on"] and k > 0 and not rec["engine_on"][k - 1]:
                # from rest, or from the speed a dragged, fuel-cut engine turned at
                e_mech = crank_energy(j_crank, out["w_e"], rec["w_e"][k - 1])
                fuel = start_fuel
                if crank_fuel:
                    fuel += fuel_crank_kg(e_mech, lhv, fuel_eff)
                    e_start = fuel * lhv
                else:
                    p_start = electric_crank_energy(mg, out["w_e"], e_mech, dt) / dt
                    e_start = p_start * dt + start_fuel * lhv
                out.update(engine_start=1.0, start_energy=e_start, start_power=p_start, start_fuel=fuel)
            if p_mg_member != 0.0 or (p_acc > 0 and not out["engine_on"]) or p_start > 0.0:
                p_mg_shaft = _machine_power(p_mg_member, eta_mg) if p_mg_member != 0.0 else 0.0
                t_mg = p_mg_shaft / w_mg_shaft if abs(w_mg_shaft) > 1e-6 else 0.0
                new_soc, i, p_el, p_term = ele.apply(abs(w_mg_shaft), t_mg * (1 if w_mg_shaft >= 0 else -1),
                                                     s_soc, dt, bool(out["engine_on"]), p_start)
                if p_start > 0.0:
                    p_dis = battery.power_limits(s_soc, dt)[0]
                    if p_term > p_dis + 1e-6 * max(1.0, p_dis):
                        short = p_start       # the battery cannot also crank: the caller decides again
                out.update(w_mg=w_mg_shaft, t_mg=t_mg, p_mg_el=p_el, i_batt=i,
                           gear_loss=out["gear_loss"] + abs(p_mg_shaft - p_mg_member))
            if out["engine_on"]:
                w_e = out["w_e"]
                out["t_acc"] = p_acc / w_e if w_e > 0 else 0.0
                t_e = out["t_e"] + out["t_acc"]
                out["fuel_rate"] = float(eng.fuel_rate(float(w_e), float(t_e))) + fuel / dt
                if t_e > float(eng.max_torque(float(w_e))) * (1 + 1e-9) + 1e-6 or w_e > eng.speed_max * (1 + 1e-9):
                    feasible = False
            # --- what reaches the wheels, and the friction brake
            if vm > 0:
                t_src = sum(c for key, c in contrib.items() if key != "pump_motor_park")
                inertia = j_mode.get(mode, 0.0) * al_d     # what the rotors of this mode take
                t_net = t_src - inertia
                t_wheel_from = t_net * i_fd * eta_fd if t_net >= 0 else t_net * i_fd / eta_fd
                out["t_drive_src"] = t_src
                out["inertia_power"] = inertia * w_d + (split[4] if split is not None else 0.0)
                out["fd_loss"] = t_net * w_d - t_wheel_from * w_w
                out["t_brake"] = min(0.0, t_w - t_wheel_from)
                if t_w - t_wheel_from > 1e-6:
                    feasible = False
            return out, mode, new_soc, new_vgas, (band, dwell), feasible, short
        self.graph, self.cycle, self.strategy = graph, cycle, strategy
        self.t, self.v, self.n = t, v, n
        self.grade = grade_all
        self.soc, self.vgas, self.rec, self.keys = soc, vgas, rec, keys
        self.mode_of = mode_of
        self.acc = acc
        self.band_state = (None, 0.0)
        self._step = step
        self.dt = np.diff(t)
        self.demand = [[0.0] * n for _ in DEMAND_KEYS]     # ``wheel_demand`` of each interval, as lists
        self.demand_end = None

    def _wheel_demand(self, v0, v1, dt, grade) -> list:
        """Eq. (13) (``quasi_static.wheel_demand``) of these intervals: its columns
        ``DEMAND_KEYS``, as lists of floats for the interval loop."""
        d = wheel_demand(self.graph, v0, v1, dt, grade, self.j_extra)
        return [d[key].tolist() for key in DEMAND_KEYS]

    def _precompute(self, k, size):
        """The wheel demand of intervals k .. k + size - 1 (fewer at the end) from the speeds
        as they are now."""
        v, b = self.v, min(self.n, k + size)
        for col, part in zip(self.demand, self._wheel_demand(v[k:b], v[k + 1:b + 1], self.dt[k:b], self.grade[k:b])):
            col[k:b] = part
        self.demand_end = b

    def run_from(self, k):
        soc, vgas, rec, demand = self.soc, self.vgas, self.rec, self.demand
        # starts of an earlier pass over these intervals are gone
        for j in (k + np.flatnonzero(rec["engine_start"][k:])).tolist():
            for key in START_KEYS:
                rec[key][j] = 0.0
        # v[k + 1] may have been corrected: the demand from interval k on follows from it, window by
        # window ahead of the loop (the whole cycle on the first pass)
        size = self.n if self.demand_end is None else FIRST_WINDOW
        self.demand_end = k
        while k < self.n:
            if k == self.demand_end:
                self._precompute(k, size)
                size = min(2 * size, WINDOW)
            dem = tuple(col[k] for col in demand)
            out, mode, s1, g1, bs, ok = self._step(k, dem, soc[k], vgas[k], self.band_state)
            if not ok:
                return k
            for key in self.keys:
                rec[key][k] = out[key]
            if "engine_start" in out:
                for key in START_KEYS:
                    rec[key][k] = out[key]
            self.mode_of[k] = mode
            soc[k + 1], vgas[k + 1] = s1, g1
            self.band_state = bs
            k += 1
        return None

    def feasible_at(self, k, cand):
        """Which candidate end speeds of interval k the step delivers (``highest_first``).  A
        strategy that weighs candidate controls may say cheaply where no path of the step can
        (``traction_possible``, a necessary condition): the step is run only where it may."""
        soc, vgas, m = self.soc, self.vgas, len(cand)
        dem = list(zip(*self._wheel_demand(np.full(m, self.v[k]), cand, np.full(m, self.dt[k]),
                                           np.full(m, self.grade[k]))))
        possible = None
        bound = getattr(self.strategy, "traction_possible", None)
        if bound is not None:
            rec = self.rec
            possible = bound(k, dem, self.t[k + 1] - self.t[k], soc[k], vgas[k],
                             (k == 0 or bool(rec["engine_on"][k - 1]), rec["w_e"][k - 1] if k > 0 else 0.0,
                              self.mode_of[k - 1] if k > 0 else MODE_NONE))
        return highest_first(lambda j: self._step(k, dem[j], soc[k], vgas[k], self.band_state)[5], m, possible)

    def cannot_follow(self, k):
        return f"{self.graph.name}: at t = {self.t[k]:g} s no mode can follow the cycle"

    def result(self, corrected):
        acc, t, v = self.acc, self.t, self.v
        pressure = np.array([acc.pressure(x) for x in self.vgas])
        self.rec["grade"] = self.grade
        return PlanetaryResult(self.graph.name, self.cycle.name, t, self.cycle.speed_mps, v, self.rec,
                               self.mode_of, self.graph, self.strategy, self.soc, pressure, self.vgas, corrected)
