"""Quasi-static (backward) evaluation of a source's path of elements, on arrays.

Over each interval of the cycle's own time steps the vehicle's speed goes
linearly from ``v0`` to ``v1``; the mean speed and the constant acceleration
give the wheel torque needed (Eq. 13: ``wheel_demand``, which every bus uses,
the parallel hybrids, the HESV and the battery-electric bus too).  The torque is carried backwards along
the source's path of elements (ratios, efficiencies, shaft inertias) to the
engine, which supplies it between its closed-throttle and full-load torque;
what the engine cannot absorb goes to the friction brake.

``evaluate`` says, for every interval, whether the path can deliver it
(torque above full load, engine above its maximum speed); the engine's
forward check (``engine.simulate``) lowers the end speed of one it cannot.
All of it runs on whole arrays (the gear schedule too, where it is ordered:
``Gearbox.schedule``); a long day's a block at a time (``evaluate_in_blocks``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hesbus_cli.components.driveline import FrictionClutch, Gearbox
from hesbus_cli.graph.model_graph import ModelGraph, SourcePath
from hesbus_cli.simulation.audit import Ledger, chain_ledger
from hesbus_cli.simulation.result import RunResult

CLUTCH_OPEN, CLUTCH_SLIP, CLUTCH_ENGAGED = 0, 1, 2
CLUTCH_NAMES = {CLUTCH_OPEN: "open", CLUTCH_SLIP: "slipping", CLUTCH_ENGAGED: "engaged"}
TORQUE_TOL = 1e-6


@dataclass
class Intervals:
    """Per-interval quantities (arrays of length steps); SI units."""

    data: dict = field(default_factory=dict)

    def __getattr__(self, key):
        try:
            return self.__dict__["data"][key]
        except KeyError:
            raise AttributeError(key) from None

    @classmethod
    def joined(cls, parts: list) -> "Intervals":
        """The intervals of ``parts`` one after the other (the same keys in each).  The
        columns of one dtype share one block of memory, a row each (a long day's columns
        one allocation, not some forty of their own)."""
        if len(parts) == 1:
            return parts[0]
        first = parts[0].data
        columns = [(key, i) for key, arr in first.items()
                   for i in (range(len(arr)) if isinstance(arr, list) else [None])]

        def piece(p, key, i):
            return np.asarray(p.data[key] if i is None else p.data[key][i])
        n = sum(len(piece(p, *columns[0])) for p in parts)
        blocks = {}
        for key, i in columns:
            blocks.setdefault(piece(parts[0], key, i).dtype, []).append((key, i))
        rows = {}
        for dtype, cols in blocks.items():
            block = np.empty((len(cols), n), dtype)
            for row, (key, i) in zip(block, cols):
                np.concatenate([piece(p, key, i) for p in parts], out=row)
                rows[key, i] = row
        return cls({key: ([rows[key, i] for i in range(len(arr))] if isinstance(arr, list) else rows[key, None])
                    for key, arr in first.items()})

    def splice(self, k: int, part: "Intervals"):
        """Intervals k, k+1, ... replaced by those of ``part``."""
        for key, arr in part.data.items():
            if isinstance(arr, list):
                for a, b in zip(self.data[key], arr):
                    a[k:k + len(b)] = b
            else:
                self.data[key][k:k + len(arr)] = arr


def evaluate(graph: ModelGraph, path: SourcePath, v0, v1, dt, grade, states, *,
             t_wheel_share=None, engine_off=None, inertia_shafts=None) -> Intervals:
    """Every quantity of the intervals (v0 → v1 over dt) for given element states.

    Alone on its path the engine supplies the whole wheel torque.  In a hybrid
    the strategy gives this path its share at the wheel shaft
    (``t_wheel_share``), says where the engine is stopped (``engine_off``:
    clutch open, no fuel), and the shafts that turn with the wheels whatever
    the clutch does are counted in the vehicle's inertia instead, so only
    ``inertia_shafts`` (the engine side of the clutch) are counted here.
    """
    ch = graph.chassis
    r = graph.wheels.radius_m
    eng = path.source
    els = path.elements
    nel = len(els)
    wheels = wheel_demand(graph, v0, v1, dt, grade)
    vm, a, t_wheel, w_wheel, al_wheel = (wheels[k] for k in ("vm", "accel", "t_wheel", "w_wheel", "al_wheel"))
    # the shafts' inertias, unless a declared δ stands for them all
    j = {} if ch.rotating_mass_factor is not None else graph.shaft_inertia
    t_path = t_wheel if t_wheel_share is None else t_wheel_share

    ratios = path.ratio_to_wheel(states)
    w = [rk * w_wheel for rk in ratios]
    al = [rk * al_wheel for rk in ratios]
    js = [j.get(s, 0.0) if inertia_shafts is None or s in inertia_shafts else 0.0 for s in path.shafts]

    # Backward: torque each element must receive at its input.
    t_in = [None] * nel
    t_out_need = [None] * nel
    t = t_path
    clutch_state = np.full(len(vm), CLUTCH_ENGAGED, np.int8)
    for k in range(nel - 1, -1, -1):
        e = els[k]
        t_out_need[k] = t
        if isinstance(e, FrictionClutch):
            launch = e.launch_speed if e.launch_speed is not None else eng.idle_speed
            below = w[k + 1] < launch
            if engine_off is not None:
                below = below | engine_off
            slip = below & (t > 0)
            if engine_off is not None:
                slip = slip & ~engine_off
            clutch_state = np.where(slip, CLUTCH_SLIP, np.where(below, CLUTCH_OPEN, CLUTCH_ENGAGED))
            t_in[k] = np.where(below & ~slip, 0.0, t)
            w[k] = np.where(slip, launch, np.where(below, eng.idle_speed, w[k]))
            al[k] = np.where(below, 0.0, al[k])
        else:
            t_in[k] = e.backward(t, states[k])
        t = t_in[k] + js[k] * al[k]

    w_e = w[0]
    t_acc = ch.accessory_power_w / w_e
    t_e_demand = t + t_acc
    t_max = eng.max_torque(w_e)
    t_ct = eng.closed_throttle_torque(w_e)
    speed_ok = w_e <= eng.speed_max * (1 + 1e-9)
    t_e = np.minimum(np.maximum(t_e_demand, t_ct), t_max)
    fuel = eng.fuel_rate(np.minimum(w_e, eng.speed_max), t_e)
    if engine_off is not None:
        # A stopped engine: no speed, no torque, no fuel, no accessories on its shaft.
        w_e = w[0] = np.where(engine_off, 0.0, w_e)
        t_e = np.where(engine_off, 0.0, t_e)
        t_acc = np.where(engine_off, 0.0, t_acc)
        t_e_demand = np.where(engine_off, 0.0, t_e_demand)
        fuel = np.where(engine_off, 0.0, fuel)

    # Forward: what actually reaches each shaft from the engine's torque.
    t = t_e - t_acc - js[0] * al[0]
    t_fwd_in, t_fwd_out, loss = [], [], []
    for k in range(nel):
        e = els[k]
        if isinstance(e, FrictionClutch):
            t_out = np.where(clutch_state == CLUTCH_OPEN, 0.0, t)
            t_in_k = np.where(clutch_state == CLUTCH_OPEN, 0.0, t)
        else:
            t_out = e.forward(t, states[k])
            t_in_k = t
        t_fwd_in.append(t_in_k)
        t_fwd_out.append(t_out)
        loss.append(t_in_k * w[k] - t_out * w[k + 1])
        t = t_out - (js[k + 1] * al[k + 1] if k + 1 < nel else 0.0)
    t_delivered = t
    t_brake = t_path - t_delivered
    feasible = speed_ok & (t_e_demand <= t_max + TORQUE_TOL) & (t_brake <= TORQUE_TOL * max(1.0, r))
    t_brake = np.minimum(t_brake, 0.0)

    return Intervals({
        "v0": v0, "v1": v1, "dt": dt, "grade": grade, "vm": vm, "accel": a,
        "states": [s.copy() for s in states],
        "f_road": wheels["f_road"], "f_grade": wheels["f_grade"], "t_wheel": t_wheel, "w_wheel": w_wheel,
        "al_wheel": al_wheel,
        "shaft_speed": w, "shaft_accel": al,
        "engine_speed": w_e, "engine_torque": t_e, "engine_torque_demand": t_e_demand,
        "engine_max_torque": t_max, "accessory_torque": t_acc,
        "fuel_rate": fuel, "clutch_state": clutch_state,
        "element_loss": loss, "brake_torque": t_brake, "delivered_torque": t_delivered,
        "feasible": feasible,
    })


EVALUATE_BLOCK = 2048     # intervals ``evaluate_in_blocks`` evaluates at once


def evaluate_in_blocks(graph: ModelGraph, path: SourcePath, v0, v1, dt, grade, states, *,
                       t_wheel_share=None, engine_off=None, inertia_shafts=None,
                       block: int | None = None) -> Intervals:
    """``evaluate`` of a long stretch of intervals, ``block`` at a time, joined: the
    same numbers (each interval's arithmetic is its own), but a long day's temporary
    arrays stay the size of the processor's caches and its columns are one block of
    memory (``Intervals.joined``), so the time grows with the length of the day (on
    the CCBC driven 16 times, 21 000 intervals, the whole-array evaluation spent more
    on mapping and zeroing fresh memory for its some 100 arrays than on computing).
    ``states``: the elements' states, or a function of (first, end) giving those of
    intervals first .. end - 1, called block after block (a gear schedule that goes
    on from the block before)."""
    n = len(v0)
    block = EVALUATE_BLOCK if block is None else block
    state_of = states if callable(states) else (lambda k, b: [s[k:b] for s in states])
    if n <= block:
        return evaluate(graph, path, v0, v1, dt, grade, state_of(0, n), t_wheel_share=t_wheel_share,
                        engine_off=engine_off, inertia_shafts=inertia_shafts)

    def cut(a, k, b):
        return None if a is None else a[k:b]
    return Intervals.joined([
        evaluate(graph, path, v0[k:b], v1[k:b], dt[k:b], grade[k:b], state_of(k, b),
                 t_wheel_share=cut(t_wheel_share, k, b), engine_off=cut(engine_off, k, b),
                 inertia_shafts=inertia_shafts)
        for k in range(0, n, block) for b in [min(n, k + block)]])


def wheel_demand(graph: ModelGraph, v0, v1, dt, grade, j_extra=0.0) -> dict:
    """The wheels' side of the intervals (v0 → v1 over dt): mean speed, acceleration,
    road and grade forces, wheel speed and acceleration, and the wheel torque of
    Eq. (13) [N·m], whatever drives them: the one implementation of Eq. (13) for
    every bus.  ``j_extra`` [kg m²] is inertia a powertrain lumps with the wheel
    shaft's own (the HESV's final-drive input shaft, seen at the wheels); a declared
    δ stands for it as for every other."""
    ch = graph.chassis
    r = graph.wheels.radius_m
    vm = 0.5 * (v0 + v1)
    a = (v1 - v0) / dt
    # A bus standing still meets no rolling resistance, and the brake holds it on a grade.
    moving = vm > 0
    f_road = np.where(moving, ch.road_force(vm, grade), 0.0)
    f_grade = np.where(moving, ch.grade_force(grade), 0.0)
    w_wheel = vm / r
    al_wheel = a / r
    if ch.rotating_mass_factor is not None:
        # A declared δ (Eq. 13) stands for every rotating inertia.
        f_acc = ch.rotating_mass_factor * ch.mass_kg * a
        j_wheel = 0.0
    else:
        f_acc = ch.mass_kg * a
        j_wheel = graph.shaft_inertia.get(graph.wheel_shaft, 0.0) + j_extra
    t_wheel = (f_road + f_grade + f_acc) * r + j_wheel * al_wheel
    return {"vm": vm, "accel": a, "f_road": f_road, "f_grade": f_grade, "w_wheel": w_wheel,
            "al_wheel": al_wheel, "t_wheel": t_wheel}


def wheel_demand_at(graph: ModelGraph, v0: float, dt: float, grade: float, j_extra=0.0):
    """``wheel_demand`` of one interval (from ``v0`` over ``dt`` on ``grade``) in plain floats:
    a function of the end speed v1 giving (vm, w_wheel, al_wheel, t_wheel), the very same
    operations in the same order (its float twin, tests/test_array_twins.py), what
    depends on the interval alone worked out once.  For a caller that weighs one end
    speed at a time (the forward check of a parallel hybrid, ``hybrid.CandidateRow``),
    where numpy's overhead per call on a handful of elements costs many times the sums."""
    ch = graph.chassis
    r = graph.wheels.radius_m
    force, mass, g = ch.road_load.force, ch.mass_kg, ch.gravity_m_per_s2
    cos_a = ch.cos_grade(grade)
    f_grade = ch.grade_force(grade)
    if ch.rotating_mass_factor is not None:
        k_acc, j_wheel = ch.rotating_mass_factor * ch.mass_kg, 0.0     # f_acc = δ m a
    else:
        k_acc, j_wheel = ch.mass_kg, graph.shaft_inertia.get(graph.wheel_shaft, 0.0) + j_extra

    def at(v1: float) -> tuple:
        vm = 0.5 * (v0 + v1)
        a = (v1 - v0) / dt
        # standing still: no rolling resistance, the brake holds the bus (as ``wheel_demand``)
        f = force(mass, g, vm, cos_a) + f_grade if vm > 0 else 0.0
        al_wheel = a / r
        return vm, vm / r, al_wheel, (f + k_acc * a) * r + j_wheel * al_wheel
    return at


@dataclass
class SimulationResult(RunResult):
    """A run along chains of elements (the conventional bus; ``hybrid.HybridResult`` adds
    the machine and its storage)."""

    vehicle: str
    cycle: str
    time_s: np.ndarray          # samples
    target_speed: np.ndarray    # samples, m/s
    achieved_speed: np.ndarray  # samples, m/s
    steps: Intervals            # per interval
    graph: ModelGraph
    path: SourcePath
    corrected_steps: int
    modes: list = None          # per interval: the implicit mode (gear_N, machine_alone, standstill)
    strategy: object = None
    balance: dict = None

    @property
    def fuel_l(self) -> float:
        return self.fuel_kg / self.path.source.model.density_kg_per_m3 * 1000.0

    @property
    def fuel_l_per_100km(self) -> float:
        d = self.distance_m
        return self.fuel_l / (d / 1e5) if d > 0 else float("nan")

    def _engine_on(self) -> np.ndarray:
        return self.steps.engine_speed > 0

    def _engine_starts(self) -> tuple:
        """(start in each interval, energy each start was charged [J]): an engine alone on
        its path runs the whole cycle."""
        n = len(self.steps.dt)
        return np.zeros(n, bool), np.zeros(n)

    @cached_property
    def series(self) -> dict:
        s = self.steps
        on = np.asarray(self._engine_on(), bool)
        starts, start_energy = self._engine_starts()
        return {"dt": s.dt, "vm": s.vm, "accel": s.accel, "grade": s.grade, "f_road": s.f_road,
                "f_grade": s.f_grade, "t_wheel": s.t_wheel, "w_wheel": s.w_wheel, "brake_torque": s.brake_torque,
                "engine_speed": s.engine_speed, "engine_torque": s.engine_torque, "fuel_rate": s.fuel_rate,
                "engine_on": on, "engine_idle": (s.clutch_state == CLUTCH_OPEN) & on,
                "engine_start": np.asarray(starts, bool), "engine_start_energy": np.asarray(start_energy)}

    @property
    def storages(self) -> dict:
        return {}

    @property
    def machines(self) -> dict:
        return {}

    @property
    def fuel_properties(self) -> tuple:
        m = self.path.source.model
        return m.lhv_j_per_kg, m.density_kg_per_m3

    def extra_columns(self) -> dict:
        """The gear (1 = first; 0 without a gearbox) and the engine clutch of each interval."""
        s = self.steps
        gear = np.zeros(len(s.dt), int)
        for e, st in zip(self.path.elements, s.states):
            if isinstance(e, Gearbox):
                gear = st + 1
        return {"gear": gear, "clutch": [CLUTCH_NAMES[int(c)] for c in s.clutch_state]}

    @cached_property
    def ledger(self) -> Ledger:
        """The powertrain's side of the energy audit (``simulation.audit``)."""
        return chain_ledger(self)
