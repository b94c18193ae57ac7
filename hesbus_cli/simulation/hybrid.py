"""The parallel hybrid's interval physics: engine path + machine path (run by ``chain.ChainRun``).

The vehicle's wheel torque comes from the same interval kinematics as the
conventional bus.  Every shaft that turns with the wheels whatever the clutch
does (gearbox input and output, coupling gear, machine rotor) is counted with
the vehicle's inertia; only the engine side of the clutch belongs to the
engine path.  A loop over the time steps (the storage level decides what the
rules may do) asks the strategy for the engine's and the machine's shares of
the wheel torque, within what each can give this step, and moves the storage;
the engine's path is then evaluated on whole arrays with its share.  The
loop and its forward check are the engine's (``engine.simulate``), the same
for every bus.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hesbus_cli.components.driveline import FixedGear, FrictionClutch, Gearbox
from hesbus_cli.components.electric import ElectricMachine
from hesbus_cli.graph.model_graph import ModelGraph, SourcePath
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.forward_check import highest_first
from hesbus_cli.simulation.parallel_step import ParallelStepModel, TractionStep
from hesbus_cli.simulation.quasi_static import SimulationResult, wheel_demand, wheel_demand_at
from hesbus_cli.simulation.result import accumulator_trace, battery_trace
from hesbus_cli.simulation.starts import (crank_energy, electric_crank_energy, fuel_crank_kg,
                                          gas_volume_after_draw, hydraulic_crank_energy)

TOL = 1e-6


def make_drive(graph: ModelGraph, path: SourcePath, strategy=None):
    """The machine and its storage; a hydraulic one fills up to the strategy's
    regeneration limit (p_h) within a step."""
    m = path.source
    storage = graph.storages[m.storage]
    if isinstance(m, ElectricMachine):
        return ElectricDrive(m, storage, graph.chassis.accessory_power_w)
    limit = getattr(strategy, "regeneration_off_above", None)
    return HydraulicDrive(m, storage, limit)


@dataclass
class HybridResult(SimulationResult):
    """A parallel hybrid's run: the engine path's intervals and the machine with its storage."""

    machine_path: SourcePath = None
    drive: object = None
    level: np.ndarray = None            # storage level at each sample (SOC or Pa)
    machine: dict = field(default_factory=dict)   # per interval arrays
    lumped_shafts: tuple = ()

    @property
    def is_electric(self) -> bool:
        return isinstance(self.drive, ElectricDrive)

    def _engine_on(self) -> np.ndarray:
        return self.machine["engine_on"]

    def _engine_starts(self) -> tuple:
        return self.machine["engine_start"], self.machine["start_energy"]

    @cached_property
    def storages(self) -> dict:
        m = self.machine
        name = self.machine_path.source.storage
        braking = m["wheel_torque"] < 0
        if self.is_electric:
            tp = m["terminal_power"]
            return {name: battery_trace(name, self.drive.battery, self.level, m["current"], tp,
                                        np.where(braking & (tp < 0), -tp, 0.0))}
        q = m["flow"]
        return {name: accumulator_trace(name, self.drive.acc, self.level, q,
                                        np.where(braking & (q < 0), -q * m["port_pressure"], 0.0))}

    @property
    def machines(self) -> dict:
        return {self.machine_path.source.name: (self.machine["speed"], self.machine["torque"])}

    def extra_columns(self) -> dict:
        cols = super().extra_columns()
        cols["machine_wheel_torque_nm"] = self.machine["wheel_torque"]
        if not self.is_electric:
            cols["displacement_fraction"] = self.machine["displacement"]
        return cols


def lumped_shafts(graph: ModelGraph, ep: SourcePath, mp: SourcePath):
    """Shafts turning with the wheels whatever the clutch does, and their path for the ratio."""
    out = {}
    for path in (ep, mp):
        first = 1 if path is ep else 0
        for k in range(first, len(path.shafts) - 1):
            out.setdefault(path.shafts[k], (path, k))
    return out


def precompute(graph, ep, mp, lumped, v0, v1, dt, grade, states=None, start_gear=0, tables=None, model=None):
    """Everything of the intervals that does not depend on the storage level
    (the gears by the schedule over these intervals, on from ``start_gear``, the
    gear of the interval before them, unless ``states`` gives them).  ``tables``
    (``GearTables``, where ``states`` are the gearbox's gears and nothing else)
    gives the ratios, the lumped inertia and the machine path's efficiency of each
    gear, looked up instead of worked out again interval by interval.  With a step
    ``model`` (``parallel_step.ParallelStepModel``, for a strategy that weighs its
    candidates) also the running engine's speed and torque coefficients."""
    ch = graph.chassis
    vm = 0.5 * (v0 + v1)
    if states is None:
        states = ep.states(vm, start_gear)
    wheels = wheel_demand(graph, v0, v1, dt, grade)
    t_wheel, w_wheel, al_wheel = wheels["t_wheel"], wheels["w_wheel"], wheels["al_wheel"]
    if tables is not None:
        ep_ratios, mp_ratios, j_lumped, eta_m = tables.of(states)
    else:
        ep_ratios, mp_ratios, j_lumped, eta_m = _ratios(graph, ep, mp, lumped, states, len(vm))
    t_wheel = t_wheel + j_lumped * al_wheel
    # Engine path at full load: what it could add at the wheels (engine running).
    eng = ep.source
    clutch = ep.clutch
    launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
    w_in = ep_ratios[0] * w_wheel
    slip = w_in < launch
    w_e = np.where(slip, launch, w_in)
    al_e = np.where(slip, 0.0, ep_ratios[0] * al_wheel)
    t_e_max = eng.max_torque(w_e) - ch.accessory_power_w / w_e - graph.shaft_inertia.get(ep.shafts[0], 0.0) * al_e
    cap_e = np.maximum(ep.forward_torque(np.maximum(t_e_max, 0.0), states), 0.0)
    cap_e = np.where(w_e <= eng.speed_max * (1 + 1e-9), cap_e, 0.0)
    # Machine path: one fixed chain of gears.
    r_m = mp_ratios[0]
    out = {"vm": vm, "dt": dt, "t_wheel": t_wheel, "w_wheel": w_wheel, "cap_e": cap_e,
           "r_m": r_m, "eta_m": eta_m, "w_m": r_m * w_wheel, "w_in": w_in, "states": states,
           "j_lumped": j_lumped}
    if model is not None:
        n = len(vm)
        out.update(model.engine_columns(*(np.broadcast_to(np.asarray(x, dtype=float), (n,))
                                          for x in (v0, v1, dt, grade)), states))
    return out


def _ratios(graph, ep, mp, lumped, states, n):
    """ω_shaft / ω_wheel along each path (the machine's: one fixed chain of gears), the
    inertia of the shafts that turn with the wheels, seen there, and the machine path's
    efficiency, for n intervals in element states ``states``."""
    mst = mp.constant_states(n, 0)
    ep_ratios, mp_ratios = ep.ratio_to_wheel(states), mp.ratio_to_wheel(mst)
    j_lumped = np.zeros(n)
    if graph.chassis.rotating_mass_factor is None:
        for shaft, (path, k) in lumped.items():
            ratio = (ep_ratios if path is ep else mp_ratios)[k]
            j_lumped = j_lumped + graph.shaft_inertia.get(shaft, 0.0) * ratio * ratio
    eta_m = np.ones(n)
    for e, s in zip(mp.elements, mst):
        eta_m = eta_m * e.efficiency_of(s)
    return ep_ratios, mp_ratios, j_lumped, eta_m


class GearTables:
    """``_ratios`` of each gear of the engine path's gearbox (the other elements in their
    one state), worked out once: intervals in states with those gears look theirs up,
    the very numbers ``_ratios`` gives them (each interval's are worked out alone)."""

    def __init__(self, graph, ep, mp, lumped):
        self.gb = ep.gearbox_index
        g = len(ep.elements[self.gb].ratios) if self.gb is not None else 1
        states = ep.constant_states(g, 0)
        if self.gb is not None:
            states[self.gb] = np.arange(g, dtype=np.intp)
        self.ep_ratios, self.mp_ratios, self.j_lumped, self.eta_m = _ratios(graph, ep, mp, lumped, states, g)

    def of(self, states):
        gears = states[self.gb] if self.gb is not None else np.zeros(len(states[0]), np.intp)
        return ([r[gears] for r in self.ep_ratios], [r[gears] for r in self.mp_ratios], self.j_lumped[gears],
                self.eta_m[gears])


class CandidateRow:
    """``precompute`` of one interval ending at one candidate speed, in plain floats: the
    float twin of the arrays (``quasi_static.wheel_demand_at`` for Eq. 13's wheel torque,
    the gear by the schedule from the gear before, its ratios, lumped inertia and
    machine-path efficiency from the ``GearTables``, the engine's own full load carried
    forward through each element's ratio and efficiency as ``driveline._forward`` does),
    the very same operations in the same order, so that each row is, to the bit, the one
    ``candidate_rows`` gives (tests/test_array_twins.py).

    Why: where the machine may not drive (a battery at its floor on a long day) the
    forward check weighs end speeds from the highest down and stops at the first the
    engine path delivers; on arrays each of its passes cost some 60 numpy calls on a few
    dozen elements, nearly all of it numpy's overhead per call, where one candidate in
    plain floats costs a few microseconds (``chain.ChainRun._walk``).  Not for a strategy
    that weighs candidates with a step model (its engine columns are arrays only), nor
    for an engine path with elements other than clutches and gears (``usable``)."""

    def __init__(self, graph, ep, mp, tables: "GearTables"):
        self.graph = graph
        self.ep = ep
        eng = ep.source
        self.max_torque = eng.max_torque
        self.engine = eng
        clutch = ep.clutch
        self.launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
        self.accessory_power = graph.chassis.accessory_power_w
        self.j_engine = graph.shaft_inertia.get(ep.shafts[0], 0.0)
        self.speed_limit = eng.speed_max * (1 + 1e-9)
        self.gb = ep.gearbox_index
        self.gearbox = ep.elements[self.gb] if self.gb is not None else None
        self.ordered = self.gearbox is None or self.gearbox.ordered
        # each gear's numbers as plain floats (``float`` of a float64 is the same number)
        self.ep_ratio = tables.ep_ratios[0].tolist()
        self.mp_ratio = tables.mp_ratios[0].tolist()
        self.j_lumped = tables.j_lumped.tolist()
        self.eta_m = tables.eta_m.tolist()
        gears = len(self.ep_ratio)
        self.states_of = [[g if k == self.gb else 0 for k in range(len(ep.elements))] for g in range(gears)]
        self.usable = all(isinstance(e, (FixedGear, Gearbox, FrictionClutch)) for e in ep.elements)
        if not self.usable:
            return
        # (ratio, efficiency) of each element in each gear, torque carried forward (a clutch: 1, 1)
        self.chain = [[(float(np.asarray(e.ratio_of(st)).reshape(-1)[0]),
                        float(np.asarray(e.efficiency_of(st)).reshape(-1)[0])) if not isinstance(e, FrictionClutch)
                       else None for e, st in zip(ep.elements, states)] for states in self.states_of]
        # the engine path's torque multiplication of each gear (its forward torque per N·m, driving)
        self.multiplication = [math.prod(r * e for r, e in (c for c in chain if c is not None)) for chain in self.chain]
        ch = graph.chassis
        self.road_rises = bool(getattr(ch.road_load, "rises_with_speed", lambda: False)())
        # for ``falls``: the wheel torque's rise per end speed at dt = 1 s (m r and the shafts
        # turning with the wheels, each gear's lumped ones), and the full load's steepest
        # slope over every speed the engine may turn at (a range's own where that is not enough)
        r = self.radius = graph.wheels.radius_m
        k_acc = ch.rotating_mass_factor * ch.mass_kg if ch.rotating_mass_factor is not None else ch.mass_kg
        j_wheel = 0.0 if ch.rotating_mass_factor is not None else graph.shaft_inertia.get(graph.wheel_shaft, 0.0)
        self.demand_rise = [k_acc * r + (j_wheel + j) / r for j in self.j_lumped]
        self.slope_all = eng.max_torque_slope(min(self.launch, eng.idle_speed), self.speed_limit)
        # what ``falls`` rests on: the gears in order, the road load rising with the speed, every
        # ratio and efficiency positive (the full load's torque multiplied, not turned)
        self.certain = (self.usable and self.ordered and self.road_rises
                        and all(r > 0 and e > 0 for chain in self.chain for c in chain if c is not None
                                for r, e in [c]))

    def judge_at(self, v0: float, dt: float, grade: float, gear_before: int):
        """A function of the end speed v1 (and optionally its gear, where the caller knows
        it) giving (gear, t_wheel, cap_e, vm, w_wheel, w_in), what the forward check
        judges a candidate by; ``row`` gives the rest."""
        wheel = wheel_demand_at(self.graph, v0, dt, grade)
        next_gear = self.gearbox.next_gear if self.gearbox is not None else None
        j_lumped, ep_ratio, chains = self.j_lumped, self.ep_ratio, self.chain
        launch, acc, j_e, limit, max_torque = (self.launch, self.accessory_power, self.j_engine, self.speed_limit,
                                               self.max_torque)

        def judge(v1: float, gear=None) -> tuple:
            vm, w_wheel, al_wheel, t_wheel = wheel(v1)
            if gear is None:
                gear = next_gear(gear_before, vm) if next_gear is not None else 0
            t_wheel = t_wheel + j_lumped[gear] * al_wheel
            ratio = ep_ratio[gear]
            w_in = ratio * w_wheel
            if w_in < launch:
                w_e, al_e = launch, 0.0
            else:
                w_e, al_e = w_in, ratio * al_wheel
            t = max_torque(w_e) - acc / w_e - j_e * al_e
            if not t >= 0.0:
                t = 0.0
            for c in chains[gear]:          # driveline._forward, element by element
                if c is not None:
                    t = t * c[0] * c[1] if t >= 0 else t * c[0] / c[1]
            cap_e = t if t >= 0.0 else 0.0
            if not w_e <= limit:
                cap_e = 0.0
            return gear, t_wheel, cap_e, vm, w_wheel, w_in
        return judge

    def row(self, judged: tuple, dt: float) -> dict:
        """The whole row (``precompute``'s keys, the states a list of ints) of a candidate
        judged by ``judge_at``."""
        gear, t_wheel, cap_e, vm, w_wheel, w_in = judged
        r_m = self.mp_ratio[gear]
        return {"vm": vm, "dt": dt, "t_wheel": t_wheel, "w_wheel": w_wheel, "cap_e": cap_e, "r_m": r_m,
                "eta_m": self.eta_m[gear], "w_m": r_m * w_wheel, "w_in": w_in, "j_lumped": self.j_lumped[gear],
                "states": list(self.states_of[gear])}

    def falls(self, lo: tuple, hi: tuple, dt: float, spacing: float) -> bool:
        """Whether, between two candidates judged (``lo`` below ``hi``, neighbours at least
        ``spacing`` apart), ``engine_path_possible``'s margin provably falls from each
        candidate to the next, so that the candidates the engine path can carry are those
        below one end speed and a search may skip the others.  It rests on: one gear and one
        clutch state at both ends (the schedule ordered and the clutch's input speed rising
        with the end speed, so theirs in between too); the bus moving and driving; the wheel
        torque rising with the end speed by at least its acceleration's m r / dt and the
        inertia of the shafts turning with the wheels (the road load rising with the speed),
        faster than the engine path's full load can (the engine's steepest full-load slope,
        ``max_torque_slope``, over every speed it may turn at or else over the range, the
        accessories' torque falling with the speed and the crankshaft's inertia asking more
        as the end speed rises, all multiplied by the gear's ratios and efficiencies; a
        slipping clutch holds the engine at its launch speed, the full load constant); a
        speed limit only takes the full load away.  The fall over one spacing must exceed a
        billionth of the torques, far beyond what rounding can blur (a few ulps).  False
        where any of it is not known."""
        if not self.certain or lo[0] != hi[0] or lo[3] <= 0.0 or lo[1] < 0.0:
            return False
        gear = lo[0]
        slipping = lo[5] < self.launch
        if slipping != (hi[5] < self.launch):
            return False
        blur = 1e-9 * (abs(hi[1]) + abs(hi[2]) + abs(lo[1]) + abs(lo[2]) + 1.0)
        demand_slope = self.demand_rise[gear] / dt * (1 - 1e-9)
        if slipping:
            return demand_slope * spacing > blur           # the full load constant
        w_lo = lo[5]
        if w_lo <= 0.0:
            return False
        ratio, r = self.ep_ratio[gear], self.radius
        per_v = ratio / (2.0 * r)                               # dω_e / dv1
        w_hi = hi[5]
        rest = (max(self.accessory_power / (w_lo * w_lo), self.accessory_power / (w_hi * w_hi)) * per_v
                - self.j_engine * ratio / (dt * r))
        for t_slope in (self.slope_all, None):
            if t_slope is None:
                t_slope = self.engine.max_torque_slope(w_lo, w_hi)
            if t_slope is None:
                return False
            cap_slope = self.multiplication[gear] * max(t_slope * per_v + rest, 0.0)
            fall = demand_slope - cap_slope * (1 + 1e-9)
            if fall * spacing > blur:
                return True
        return False


FREE_START = (0.0, 0.0, None, 0.0)      # a start that costs nothing (no inertia, no start fuel)


class ChainStarter:
    """What an engine start costs in a parallel hybrid (``simulation.starts``): the
    machine cranks the engine from its storage, or the engine's own fuel where the
    storage cannot."""

    def __init__(self, graph: ModelGraph, ep: SourcePath, drive, strategy):
        eng = ep.source
        self.inertia = graph.shaft_inertia.get(eng.shaft, 0.0)
        self.start_fuel = getattr(eng, "start_fuel_kg", 0.0)
        self.lhv = eng.model.lhv_j_per_kg
        self.fuel_efficiency = strategy.equivalent_fuel_conversion_efficiency
        clutch = ep.clutch
        self.launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
        self.idle = eng.idle_speed
        self.drive = drive
        self.electric = isinstance(drive, ElectricDrive)
        self.accessory_power = graph.chassis.accessory_power_w
        self.free = self.inertia <= 0.0 and self.start_fuel <= 0.0

    def engine_speed(self, w_in: float, t_e: float) -> float:
        """The running engine's speed in the interval, as the engine path's evaluation
        finds it: the clutch input's, or below the launch speed the launch speed while
        it slips to drive and idle while it drives nothing."""
        if w_in >= self.launch:
            return w_in
        return self.launch if t_e > 0 else self.idle

    def fuel_only(self, e_mech: float) -> tuple:
        fuel = self.start_fuel + fuel_crank_kg(e_mech, self.lhv, self.fuel_efficiency)
        return fuel * self.lhv, 0.0, None, fuel

    def cost(self, res: tuple, state: float, dt: float, w_m: float, w_in: float):
        """(energy charged J, extra terminal power W, gas volume after the draw or None,
        start fuel kg) of a start with decision ``res`` (``decide_interval``); None
        where the battery cannot also crank within its discharge limit (the caller
        decides again with the cranking power kept back)."""
        e_mech = crank_energy(self.inertia, self.engine_speed(w_in, res[0]))
        penalty = self.start_fuel * self.lhv
        drive = self.drive
        if e_mech <= 0.0:
            return penalty, 0.0, None, self.start_fuel
        if self.electric:
            e_el = electric_crank_energy(drive.machine, self.engine_speed(w_in, res[0]), e_mech, dt)
            p_c = e_el / dt
            t_m = res[2]
            p_el = drive.machine.electric_power(w_m, t_m) if t_m != 0.0 else 0.0
            p_dis = drive.battery.power_limits(state, dt)[0]
            if p_el + p_c > p_dis + 1e-6 * max(1.0, p_dis):
                return None
            return e_el + penalty, p_c, None, self.start_fuel
        applied = res[6]
        v_gas = applied[0] if applied is not None else state
        e_gas = hydraulic_crank_energy(drive.pm, drive.acc, v_gas, self.engine_speed(w_in, res[0]), e_mech, dt)
        v_after = gas_volume_after_draw(drive.acc, v_gas, e_gas) if e_gas is not None else None
        if v_after is None:
            return self.fuel_only(e_mech)
        return e_gas + penalty, 0.0, v_after, self.start_fuel


def step_decision(strategy, drive, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, weigh=None):
    """One interval: (t_engine_wheel, t_machine_wheel, t_machine_shaft, t_brake_wheel, feasible, engine_on)."""
    return decide_interval(strategy, drive, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, weigh)[:6]


def _wheel(t_m, r_m, eta_m):
    return t_m * r_m * eta_m if t_m > 0 else t_m * r_m / eta_m


def decide_interval(strategy, drive, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, weigh=None):
    """``step_decision`` and, for an accumulator, what ``HydraulicDrive.apply`` did with
    the machine torque asked (None otherwise): the storage moves by that, once.

    ``weigh``: for a strategy that weighs candidate controls (``needs_step_model``),
    (step model, interval index, w_e, te0, te_slope, whether the engine ran in the
    interval before): its ``split_traction`` is given
    a ``parallel_step.TractionStep`` and may also have the machine generate while the
    bus drives (a negative machine share: the engine charges the storage)."""
    level = drive.level_of(state)
    if demand > 0:
        machine_ok = strategy.machine_may_drive(level)
        if weigh is None:
            cap_m = drive.traction_cap(w_m, state, dt) * r_m * eta_m if machine_ok else 0.0
            t_e, t_mw = strategy.split_traction(vm, demand, w_wheel, cap_e, cap_m, machine_ok)
        else:
            model, i, w_e, te0, slope, was_on = weigh
            step = TractionStep(model, i, state, dt, demand, cap_e, r_m, eta_m, w_m, w_e, te0, slope,
                                was_on is not False)
            # the machine's cap as the step's, worked out where the strategy asks for it
            # (``TractionStep.machine_cap``: a weighing strategy's fallback only)
            t_e, t_mw = strategy.split_traction(vm, demand, w_wheel, cap_e, None, machine_ok, step)
            if t_e <= TOL:
                # the machine alone (the candidate's engine share is round-off): the engine stays off
                t_e, t_mw = 0.0, t_mw + t_e
        t_m = (t_mw / (r_m * eta_m) if t_mw > 0 else t_mw * eta_m / r_m) if t_mw != 0 else 0.0
        applied = _applied(drive, w_m, t_m, state, dt)
        if applied is not None and applied[5] != t_m:
            # the accumulator runs empty (or, charging, full) within the step: the engine
            # makes up the difference
            t_m = applied[5]
            t_done = _wheel(t_m, r_m, eta_m)
            t_e += t_mw - t_done
            t_mw = t_done
        feasible = t_e <= cap_e * (1 + 1e-9) + TOL and t_e + t_mw >= demand - TOL
        return t_e, t_mw, t_m, 0.0, feasible, t_e > 0, applied
    if demand < 0 and vm > 0 and strategy.regeneration_allowed(vm, level):
        cap = drive.regen_cap(w_m, state, dt)
        t_mw = max(demand, -cap * r_m / eta_m)
        t_m = t_mw * eta_m / r_m
        applied = _applied(drive, w_m, t_m, state, dt)
        if applied is not None:
            t_m = applied[5]                  # a full accumulator takes less
        # only where this torque returns energy: at a small braking torque the machine's
        # own losses (a pump's leakage, a motor's no-load loss) can exceed what it takes in
        returns = (applied[1] < 0) if applied is not None else (t_m < 0 and drive.returns_power(w_m, t_m))
        if returns:
            t_mw = t_m * r_m / eta_m
            return 0.0, t_mw, t_m, demand - t_mw, True, False, applied
    return 0.0, 0.0, 0.0, min(demand, 0.0), True, False, None


def decide_step(strategy, drive, starter, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, w_in,
                was_on, weigh=None):
    """``decide_interval``, whether the engine runs this step (``strategy.engine_runs``)
    and, where it starts (on now, off in the interval before: ``was_on`` False), what
    the start costs (``start_step``): (t_engine_wheel, t_machine_wheel, t_machine_shaft,
    t_brake_wheel, feasible, engine_on, applied, start), ``start`` None where the engine
    does not start.  ``chain.ChainRun`` runs the same steps inline."""
    res = decide_interval(strategy, drive, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, weigh)
    on = strategy.engine_runs(res[5], drive.level_of(state), starter.accessory_power, starter.electric)
    if not on or was_on:
        return res[:5] + (on, res[6], None)
    return start_step(strategy, drive, starter, res, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, w_in,
                      weigh)


def start_step(strategy, drive, starter, res, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, w_in,
               weigh=None):
    """An interval in which the engine starts, from its decision ``res``
    (``decide_interval``): (t_engine_wheel, t_machine_wheel, t_machine_shaft,
    t_brake_wheel, feasible, True, applied, start), ``start`` = (energy charged J, extra
    terminal power W, gas volume after the draw or None, start fuel kg).

    Where the battery cannot crank on top of what the machine gives, the machine
    gives less (the cranking power kept back from its traction) and the engine the
    rest; where it cannot even so, the engine's own fuel cranks."""
    if starter.free:
        return res[:5] + (True, res[6], FREE_START)
    start = starter.cost(res, state, dt, w_m, w_in)
    if start is None:
        # keep the cranking power back from the machine's traction, and decide again
        w_e = starter.engine_speed(w_in, res[0])
        e_mech = crank_energy(starter.inertia, w_e)
        first = res
        drive.reserve = electric_crank_energy(drive.machine, w_e, e_mech, dt) / dt
        try:
            res = decide_interval(strategy, drive, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m, weigh)
        finally:
            drive.reserve = 0.0
        start = starter.cost(res, state, dt, w_m, w_in)
        if start is None:
            res = first
            start = starter.fuel_only(crank_energy(starter.inertia, starter.engine_speed(w_in, res[0])))
    return res[:5] + (True, res[6], start)


def _applied(drive, w_m, t_m, state, dt):
    """What an accumulator does with this machine torque this step (it may fill or
    empty within it: ``apply``'s last value is the torque achieved); None for a
    battery, whose limits are in its caps."""
    if t_m == 0.0 or not isinstance(drive, HydraulicDrive):
        return None
    return drive.apply(w_m, t_m, state, dt, True)


def candidate_rows(graph, ep, mp, lumped, v0, cand, dt, grade, gear_before=0, tables=None, model=None):
    """``precompute`` of one interval from ``v0`` ending at each candidate speed; each
    candidate's gear follows from the gear before it (hysteresis), not from first gear.
    Row j is what the cycle's own precompute gives the interval if it ends at cand[j]
    (the interval's start speed, length and grade broadcast, element by element the
    same arithmetic; ``tables``: the path's ``GearTables``, where the caller keeps them)."""
    gb = ep.gearbox_index
    m = len(cand)
    states = ep.constant_states(m, 0)
    if gb is not None:
        states[gb] = ep.elements[gb].next_gears(gear_before, 0.5 * (v0 + cand))
    rows = precompute(graph, ep, mp, lumped, float(v0), cand, float(dt), float(grade), states, tables=tables,
                      model=model)
    rows["dt"] = np.full(m, float(dt))
    return rows


def engine_path_possible(demand, cap):
    """Which candidates the engine path alone can deliver at all: the wheel torque at most
    the full load (within ``decide_interval``'s tolerances and a margin for rounding),
    judged on the whole arrays, or on one candidate's floats (``chain.ChainRun._walk``)."""
    return demand - TOL <= cap * (1 + 1e-9) + 2 * TOL + 1e-9 * abs(demand)


def candidate_rows_blocks(graph, ep, mp, lumped, blocks, tables=None, model=None):
    """``candidate_rows`` of several intervals in one evaluation: ``blocks`` a list of
    (v0, cand, dt, grade, gear_before), the rows of each block one after the other, each
    row what ``candidate_rows`` gives it alone (its start speed, length and grade repeated
    over the block's candidates instead of broadcast, element by element the same
    arithmetic)."""
    gb = ep.gearbox_index
    cand = np.concatenate([b[1] for b in blocks]).astype(float, copy=False)
    sizes = [len(b[1]) for b in blocks]
    m = len(cand)
    v0, dt, grade = (np.repeat(np.array([float(b[pos]) for b in blocks]), sizes) for pos in (0, 2, 3))
    states = ep.constant_states(m, 0)
    if gb is not None:
        # each candidate's gear from its block's gear before: one look-up per gear before
        gear_before = np.repeat(np.array([int(b[4]) for b in blocks], np.intp), sizes)
        vm = 0.5 * (v0 + cand)
        gears = np.empty(m, np.intp)
        for g in set(gear_before.tolist()):
            at = gear_before == g
            gears[at] = ep.elements[gb].next_gears(g, vm[at])
        states[gb] = gears
    rows = precompute(graph, ep, mp, lumped, v0, cand, dt, grade, states, tables=tables, model=model)
    rows["dt"] = dt
    return rows


def candidate_feasible(graph, ep, mp, drive, lumped, strategy, state, v0, cand, dt, grade, gear_before=0,
                       starter=None, was_on=True, rows=None, model=None, i=0):
    """Whether the interval could end at each candidate speed, from this storage state
    (``rows``: its ``candidate_rows``, computed here where not given); an engine that
    was off in the interval before (``was_on`` False) starts at the ``starter``'s cost
    where it runs."""
    pre = rows if rows is not None else candidate_rows(graph, ep, mp, lumped, v0, cand, dt, grade, gear_before,
                                                       model=model)
    cols = [pre[c] for c in ("vm", "t_wheel", "w_wheel", "cap_e", "r_m", "eta_m", "w_m", "w_in")]
    eng = [pre[c] for c in ("w_e", "te0", "te_slope")] if model is not None else None
    possible = None
    if not strategy.machine_may_drive(drive.level_of(state)):
        # The machine may not drive: its share is at most its cap, nothing, and the
        # engine's at most the engine path's full load (``decide_interval``'s test), so
        # a candidate whose wheel torque exceeds that (with a margin for rounding) is
        # not deliverable whatever the strategy's split, and is not decided.
        possible = engine_path_possible(pre["t_wheel"], pre["cap_e"])

    def feasible(j):
        vm, dem, ww, cap_e, r_m, eta_m, w_m, w_in = (float(c[j]) for c in cols)
        weigh = (model, i, float(eng[0][j]), float(eng[1][j]), float(eng[2][j]), was_on) if eng is not None else None
        if starter is None:
            return step_decision(strategy, drive, state, vm, dt, dem, ww, cap_e, r_m, eta_m, w_m, weigh)[4]
        return decide_step(strategy, drive, starter, state, vm, dt, dem, ww, cap_e, r_m, eta_m, w_m, w_in,
                           was_on, weigh)[4]

    return highest_first(feasible, len(cand), possible)


def trace_intervals(graph: ModelGraph, cycle, strategy):
    """A parallel hybrid's step model and the precompute of every interval of ``cycle``
    as its trace gives them (the gears by the schedule from first gear), what a run
    evaluates where the forward check corrects nothing: for a strategy that plans
    or tabulates before the loop (``core.Strategy.prepare``)."""
    ep, mp = graph.engine_path, graph.machine_paths()[0]
    drive = make_drive(graph, mp, strategy)
    model = ParallelStepModel(graph, ep, mp, drive, strategy.equivalent_fuel_conversion_efficiency)
    v = cycle.speed_mps.astype(float)
    pre = precompute(graph, ep, mp, lumped_shafts(graph, ep, mp), v[:-1], v[1:], np.diff(cycle.time_s),
                     0.5 * (cycle.grade[1:] + cycle.grade[:-1]), model=model)
    return model, pre


def braking_returns(graph: ModelGraph, strategy, deceleration_mps2: float, top_speed_mps: float,
                    samples: int = 200):
    """What a stop returns to the storage: the stored energy [J] a stop from each speed of
    a grid (0 .. ``top_speed_mps``) at a steady ``deceleration_mps2`` on the level gives
    the machine's storage, from the storage at the middle of the strategy's window
    (the machine regenerating as much as it and the storage take, above the
    strategy's regeneration speed; the road load and the friction brake the rest):
    (speeds, energies), increasing.  Each interval is the run's own
    (``precompute``, the drive's ``regen_cap`` and ``apply``)."""
    ep, mp = graph.engine_path, graph.machine_paths()[0]
    drive = make_drive(graph, mp, strategy)
    speeds = np.linspace(0.0, top_speed_mps, samples)
    dt = (speeds[1] - speeds[0]) / deceleration_mps2
    v = speeds[::-1].copy()
    pre = precompute(graph, ep, mp, lumped_shafts(graph, ep, mp), v[:-1], v[1:], np.full(samples - 1, dt),
                     np.zeros(samples - 1))
    mid = 0.5 * (strategy.machine_off_below + strategy.regeneration_off_above)
    state = drive.state_of(mid)
    e0 = float(drive.energy_array(state))
    gained = np.zeros(samples - 1)
    for i, (vm, dem, r_m, eta_m, w_m) in enumerate(zip(*(pre[k].tolist() for k in ("vm", "t_wheel", "r_m", "eta_m",
                                                                                    "w_m")))):
        if dem >= 0 or vm < strategy.regeneration_min_speed or w_m <= 0:
            continue
        cap = drive.regen_cap(w_m, state, dt)
        t_m = max(dem, -cap * r_m / eta_m) * eta_m / r_m
        if t_m >= 0:
            continue
        applied = _applied(drive, w_m, t_m, state, dt)
        returns = (applied[1] < 0) if applied is not None else drive.returns_power(w_m, t_m)
        if not returns:
            continue                          # as the run: no regeneration that returns nothing
        new = applied[0] if applied is not None else drive.apply(w_m, t_m, state, dt, False)[0]
        gained[i] = float(drive.energy_array(new)) - e0
    # a stop from speeds[k] runs the intervals below it: from the bottom up
    energy = np.concatenate([[0.0], np.cumsum(gained[::-1])])
    return speeds, np.maximum(energy, 0.0)
