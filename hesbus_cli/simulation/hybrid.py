"""Quasi-static simulation of a parallel hybrid: engine path + machine path.

The vehicle's wheel torque comes from the same interval kinematics as the
conventional bus.  Every shaft that turns with the wheels whatever the clutch
does (gearbox input and output, coupling gear, machine rotor) is counted with
the vehicle's inertia; only the engine side of the clutch belongs to the
engine path.  A loop over the time steps (the storage level decides what the
rules may do) asks the strategy for the engine's and the machine's shares of
the wheel torque, within what each can give this step, and moves the storage;
the engine's path is then evaluated on whole arrays with its share.

Where the two together cannot deliver, the forward check lowers the
interval's end speed as in the conventional simulation and the loop goes on
from there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hesbus_cli.components.electric import ElectricMachine
from hesbus_cli.errors import SimulationError
from hesbus_cli.graph.model_graph import ModelGraph, SourcePath
from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
from hesbus_cli.simulation.forward_check import highest_reachable_speed
from hesbus_cli.simulation.quasi_static import SimulationResult, evaluate

TOL = 1e-6


def make_drive(graph: ModelGraph, path: SourcePath):
    m = path.source
    storage = graph.storages[m.storage]
    if isinstance(m, ElectricMachine):
        return ElectricDrive(m, storage, graph.chassis.accessory_power_w)
    return HydraulicDrive(m, storage)


@dataclass
class HybridResult(SimulationResult):
    machine_path: SourcePath = None
    drive: object = None
    strategy: object = None
    level: np.ndarray = None            # storage level at each sample (SOC or Pa)
    machine: dict = field(default_factory=dict)   # per interval arrays
    lumped_shafts: tuple = ()

    @property
    def is_electric(self) -> bool:
        return isinstance(self.drive, ElectricDrive)


def _lumped_shafts(graph: ModelGraph, ep: SourcePath, mp: SourcePath):
    """Shafts turning with the wheels whatever the clutch does, and their path for the ratio."""
    out = {}
    for path in (ep, mp):
        first = 1 if path is ep else 0
        for k in range(first, len(path.shafts) - 1):
            out.setdefault(path.shafts[k], (path, k))
    return out


def _precompute(graph, ep, mp, lumped, v0, v1, dt, grade, states=None):
    """Everything of the intervals that does not depend on the storage level
    (the gears by the schedule over these intervals, unless ``states`` gives them)."""
    ch = graph.chassis
    vm = 0.5 * (v0 + v1)
    if states is None:
        states = ep.states(vm)
    base = evaluate(graph, ep, v0, v1, dt, grade, states, inertia_shafts=set(ep.shafts[:1]))
    t_wheel = base.t_wheel.copy()
    w_wheel, al_wheel = base.w_wheel, base.al_wheel
    j_lumped = np.zeros(len(vm))
    if ch.rotating_mass_factor is None:
        for shaft, (path, k) in lumped.items():
            st = states if path is ep else mp.constant_states(len(vm), 0)
            ratio = path.ratio_to_wheel(st)[k]
            j_lumped = j_lumped + graph.shaft_inertia.get(shaft, 0.0) * ratio * ratio
    t_wheel = t_wheel + j_lumped * al_wheel
    # Engine path at full load: what it could add at the wheels (engine running).
    eng = ep.source
    clutch = ep.clutch
    launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
    w_in = ep.overall_ratio(states) * w_wheel
    slip = w_in < launch
    w_e = np.where(slip, launch, w_in)
    al_e = np.where(slip, 0.0, ep.overall_ratio(states) * al_wheel)
    t_e_max = eng.max_torque(w_e) - ch.accessory_power_w / w_e - graph.shaft_inertia.get(ep.shafts[0], 0.0) * al_e
    cap_e = np.maximum(ep.forward_torque(np.maximum(t_e_max, 0.0), states), 0.0)
    cap_e = np.where(w_e <= eng.speed_max * (1 + 1e-9), cap_e, 0.0)
    # Machine path: one fixed chain of gears.
    mst = mp.constant_states(len(vm), 0)
    r_m = mp.overall_ratio(mst)
    eta_m = np.ones(len(vm))
    for e, s in zip(mp.elements, mst):
        eta_m = eta_m * e.efficiency_of(s)
    return {"vm": vm, "dt": dt, "t_wheel": t_wheel, "w_wheel": w_wheel, "cap_e": cap_e,
            "r_m": r_m, "eta_m": eta_m, "w_m": r_m * w_wheel, "states": states, "j_lumped": j_lumped}


def step_decision(strategy, drive, state, vm, dt, demand, w_wheel, cap_e, r_m, eta_m, w_m):
    """One interval: (t_engine_wheel, t_machine_wheel, t_machine_shaft, t_brake_wheel, feasible, engine_on)."""
    level = drive.level_of(state)
    if demand > 0:
        machine_ok = level > strategy.machine_off_below
        cap_m = drive.traction_cap(w_m, state, dt) * r_m * eta_m if machine_ok else 0.0
        t_e, t_mw = strategy.split_traction(vm, demand, w_wheel, cap_e, cap_m, machine_ok)
        t_m = t_mw / (r_m * eta_m) if t_mw > 0 else 0.0
        t_m_done = _achievable(drive, w_m, t_m, state, dt)
        if t_m_done != t_m:      # the accumulator runs empty within the step: the engine makes up the rest
            t_m = t_m_done
            t_e += t_mw - t_m * r_m * eta_m
            t_mw = t_m * r_m * eta_m
        feasible = t_e <= cap_e * (1 + 1e-9) + TOL and t_e + t_mw >= demand - TOL
        return t_e, t_mw, t_m, 0.0, feasible, t_e > 0
    if demand < 0 and vm > 0 and strategy.regeneration_allowed(vm, level):
        cap = drive.regen_cap(w_m, state, dt)
        t_mw = max(demand, -cap * r_m / eta_m)
        t_m = _achievable(drive, w_m, t_mw * eta_m / r_m, state, dt)   # a full accumulator takes less
        t_mw = t_m * r_m / eta_m
        return 0.0, t_mw, t_m, demand - t_mw, True, False
    return 0.0, 0.0, 0.0, min(demand, 0.0), True, False


def _achievable(drive, w_m, t_m, state, dt):
    """The machine torque the storage can take or give this step (the accumulator
    may reach a volume limit within it); a battery's limits are in its caps."""
    if t_m == 0.0 or not isinstance(drive, HydraulicDrive):
        return t_m
    return drive.apply(w_m, t_m, state, dt, True)[5]


def simulate_hybrid(graph: ModelGraph, cycle: Cycle, *, strategy=None, initial_level: float | None = None,
                    candidates: int = 48) -> HybridResult:
    ep = graph.engine_path
    mp = graph.machine_paths()[0]
    strategy = strategy or graph.strategy
    drive = make_drive(graph, mp)
    storage_name = mp.source.storage
    level0 = graph.initial_levels[storage_name] if initial_level is None else initial_level
    lumped = _lumped_shafts(graph, ep, mp)
    t = cycle.time_s
    dt_all = np.diff(t)
    grade = 0.5 * (cycle.grade[1:] + cycle.grade[:-1])
    v = cycle.speed_mps.astype(float).copy()
    n = len(dt_all)
    pre = _precompute(graph, ep, mp, lumped, v[:-1], v[1:], dt_all, grade)
    state = np.empty(n + 1)
    state[0] = drive.state_of(level0)
    rec = {k: np.zeros(n) for k in ("t_engine_wheel", "t_machine_wheel", "t_machine", "t_brake",
                                     "rec1", "rec2", "rec3", "rec4")}
    engine_on = np.zeros(n, bool)
    corrected = 0
    acc_power = graph.chassis.accessory_power_w
    electric = isinstance(drive, ElectricDrive)
    k = 0
    while k < n:
        cols = [pre[c].tolist() for c in ("vm", "dt", "t_wheel", "w_wheel", "cap_e", "r_m", "eta_m", "w_m")]
        restart = None
        st = state[k]
        for i in range(k, n):
            vm_i, dt_i, dem, ww, cap_e, r_m, eta_m, w_m = (c[i] for c in cols)
            t_e, t_mw, t_m, t_b, ok, on = step_decision(strategy, drive, st, vm_i, dt_i, dem, ww, cap_e, r_m, eta_m, w_m)
            if not ok:
                restart = i
                break
            # the engine also runs where accessories need it: an accumulator cannot power
            # them, and a battery not below the strategy's lowest charge
            on = (on or not strategy.stop_engine_when_not_needed
                  or (acc_power > 0 and (not electric or drive.level_of(st) <= strategy.machine_off_below)))
            st_new, r1, r2, r3, *more = drive.apply(w_m, t_m, st, dt_i, on)
            rec["t_engine_wheel"][i] = t_e
            rec["t_machine_wheel"][i] = t_mw
            rec["t_machine"][i] = t_m
            rec["t_brake"][i] = t_b
            rec["rec1"][i], rec["rec2"][i], rec["rec3"][i] = r1, r2, r3
            rec["rec4"][i] = more[0] if more else 0.0
            engine_on[i] = on
            st = st_new
            state[i + 1] = st
        if restart is None:
            break
        i = restart
        corrected += 1
        gear_before = _gear_before(ep, pre["states"], i)
        best = _best_end_speed(graph, ep, mp, drive, lumped, strategy, state[i], v[i], v[i + 1],
                               dt_all[i], grade[i], candidates, gear_before)
        if best is None:
            raise SimulationError(f"{graph.name}: at t = {t[i]:g} s the powertrain cannot hold even a "
                                  f"coast-down from {v[i] * 3.6:.1f} km/h")
        v[i + 1] = best
        # the gears after i follow from the new speed (hysteresis): evaluate them all again
        pre = _precompute(graph, ep, mp, lumped, v[:-1], v[1:], dt_all, grade)
        k = i
    # The engine path with its share, on whole arrays.
    states = ep.states(pre["vm"])
    steps = evaluate(graph, ep, v[:-1], v[1:], dt_all, grade, states,
                     t_wheel_share=rec["t_engine_wheel"], engine_off=~engine_on,
                     inertia_shafts=set(ep.shafts[:1]))
    steps.data["t_wheel"] = pre["t_wheel"]
    steps.data["j_lumped"] = pre["j_lumped"]
    steps.data["brake_torque"] = np.minimum(rec["t_brake"] + np.minimum(steps.brake_torque, 0.0), 0.0)
    machine = {"speed": pre["w_m"], "torque": rec["t_machine"], "wheel_torque": rec["t_machine_wheel"],
               "r_m": pre["r_m"], "eta_m": pre["eta_m"], "engine_on": engine_on}
    if isinstance(drive, ElectricDrive):
        machine.update(current=rec["rec1"], electric_power=rec["rec2"], terminal_power=rec["rec3"])
    else:
        machine.update(flow=rec["rec1"], displacement=rec["rec2"], gas_pressure=rec["rec3"],
                       port_pressure=rec["rec4"])
    level = np.array([drive.level_of(s) for s in state.tolist()])
    return HybridResult(graph.name, cycle.name, t, cycle.speed_mps, v, steps, graph, ep, corrected,
                        machine_path=mp, drive=drive, strategy=strategy, level=level, machine=machine,
                        lumped_shafts=tuple(lumped))


def _gear_before(ep, states, i):
    """The gear of interval i − 1 (first gear at the start)."""
    gb = ep.gearbox_index
    return int(states[gb][i - 1]) if gb is not None and i > 0 else 0


def _best_end_speed(graph, ep, mp, drive, lumped, strategy, state, v0, v_target, dt, grade, n, gear_before=0):
    gb = ep.gearbox_index

    def feasible(cand):
        m = len(cand)
        states = ep.constant_states(m, 0)
        if gb is not None:
            # each candidate's gear follows from the gear before it (hysteresis), not from first gear
            gearbox = ep.elements[gb]
            states[gb] = np.array([gearbox.next_gear(gear_before, x) for x in (0.5 * (v0 + cand)).tolist()],
                                  np.intp)
        pre = _precompute(graph, ep, mp, lumped, np.full(m, v0), cand, np.full(m, dt), np.full(m, grade),
                          states)
        return [step_decision(strategy, drive, state, pre["vm"][j], dt, pre["t_wheel"][j], pre["w_wheel"][j],
                              pre["cap_e"][j], pre["r_m"][j], pre["eta_m"][j], pre["w_m"][j])[4]
                for j in range(m)]
    return highest_reachable_speed(feasible, v_target, n)
