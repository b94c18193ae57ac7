"""Performance checks of Table 3: 0–40 km/h time, maximum grade at 15 km/h,
top speed, for any registered powertrain.

One implementation for every bus, through its powertrain
(``simulation.core.Powertrain``): the launch integrates the vehicle's motion
with the drive force and equivalent mass its powertrain gives at each step
(inertias, torque lags, gear-shift or mode-change times, clutch slip are the
powertrain's own physics), the adhesion limit and the road load; the grade
and the top speed come from the largest steady drive force at a speed and
grade.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hesbus_cli.graph.model_graph import ModelGraph
from hesbus_cli.errors import InputError
from hesbus_cli.simulation.powertrains import POWERTRAINS, powertrain_of

KMH = 1 / 3.6


@dataclass
class Performance:
    vehicle: str
    accel_0_40_s: float
    max_grade_15kmh_pct: float
    max_grade_mode: str | None
    top_speed_kmh: float
    top_speed_mode: str | None
    top_speed_limited_by: str
    accel_trace: dict

    @property
    def max_grade_gear(self) -> int | None:
        return _gear_number(self.max_grade_mode)

    @property
    def top_speed_gear(self) -> int | None:
        return _gear_number(self.top_speed_mode)

    def as_dict(self) -> dict:
        return {"vehicle": self.vehicle, "accel_0_40_s": self.accel_0_40_s,
                "max_grade_15kmh_pct": self.max_grade_15kmh_pct,
                "max_grade_gear": self.max_grade_gear, "max_grade_mode": self.max_grade_mode,
                "top_speed_kmh": self.top_speed_kmh, "top_speed_gear": self.top_speed_gear,
                "top_speed_mode": self.top_speed_mode, "top_speed_limited_by": self.top_speed_limited_by}


def _gear_number(mode):
    if mode is not None and mode.startswith("gear_"):
        return int(mode[5:])
    return None


def _surplus(pt, ch, v, grade):
    """Drive force left over the road load and the grade [N], and the mode that gives it."""
    d = pt.max_drive_force(v, grade)
    return d.force_n - float(ch.road_force(v, grade)) - float(ch.grade_force(grade)), d.mode


def top_speed(graph: ModelGraph, grade: float = 0.0, powertrain=None):
    """Highest steady speed on the flat, or on a ``grade`` (rise over run):
    (km/h, mode, limiting factor: 'engine speed' where the best mode runs out of
    speed, 'power' where the drive force falls below the road load)."""
    pt = powertrain or powertrain_of(graph)
    ch = graph.chassis
    v_max = pt.speed_limit_mps()
    vs = np.linspace(0.1, v_max, 400)
    rows = [_surplus(pt, ch, float(v), grade) for v in vs]
    ok = [s >= 0 and m is not None for s, m in rows]
    if not any(ok):
        return 0.0, None, "power"
    i = max(k for k, o in enumerate(ok) if o)
    if i == len(vs) - 1:
        return v_max * 3.6, rows[i][1], "engine speed"
    lo, hi = float(vs[i]), float(vs[i + 1])
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        s, m = _surplus(pt, ch, mid, grade)
        lo, hi = (mid, hi) if s >= 0 and m is not None else (lo, mid)
    mode = _surplus(pt, ch, lo, grade)[1]
    above = _surplus(pt, ch, hi, grade)[1]
    return lo * 3.6, mode, ("engine speed" if above != mode else "power")


def max_grade(graph: ModelGraph, speed_kmh: float = 15.0, powertrain=None):
    """Steepest grade [%] climbable at a steady speed, and the mode that climbs it."""
    pt = powertrain or powertrain_of(graph)
    ch = graph.chassis
    v = speed_kmh * KMH

    def surplus(alpha):
        return _surplus(pt, ch, v, math.tan(alpha))

    if surplus(0.0)[0] <= 0:
        return 0.0, None
    lo, hi = 0.0, math.radians(60)
    if surplus(hi)[0] > 0:
        lo = hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if surplus(mid)[0] > 0 else (lo, mid)
    return 100 * math.tan(lo), surplus(lo)[1]


def acceleration(graph: ModelGraph, v_end_kmh: float = 40.0, dt: float = 0.01,
                 t_max: float = 120.0, powertrain=None):
    """Full-demand launch from standstill on the flat: (seconds to ``v_end_kmh``, trace).

    Each step the powertrain's launch gives the drive force and the equivalent
    mass in its present state and advances that state; the force is held to the
    adhesion limit, the road load taken off, and the speed integrated (explicit
    Euler at ``dt``, the crossing of ``v_end_kmh`` interpolated)."""
    pt = powertrain or powertrain_of(graph)
    ch = graph.chassis
    launch = pt.launch()
    adhesion = float(ch.adhesion_limit())
    v, t = 0.0, 0.0
    trace: dict = {"time_s": [], "speed_kmh": []}
    v_end = v_end_kmh * KMH
    while t < t_max:
        step = launch.step(v, dt)
        f = min(step.force_n, adhesion)
        a = (f - float(ch.road_force(v))) / step.mass_kg
        trace["time_s"].append(t)
        trace["speed_kmh"].append(v * 3.6)
        for key, value in step.record.items():
            trace.setdefault(key, []).append(value)
        v_new = max(0.0, v + a * dt)
        if v_new >= v_end:
            return t + dt * (v_end - v) / (v_new - v), trace
        v = v_new
        t += dt
    return float("inf"), trace


def performance(graph: ModelGraph) -> Performance:
    if POWERTRAINS[graph.powertrain].needs_strategy and graph.strategy is None:
        raise InputError(f"{graph.name}: a {graph.powertrain} needs a strategy section: its performance "
                         "follows the modes and storage levels the strategy names")
    pt = powertrain_of(graph)
    t40, trace = acceleration(graph, powertrain=pt)
    grade, grade_mode = max_grade(graph, powertrain=pt)
    v_top, top_mode, limit = top_speed(graph, powertrain=pt)
    return Performance(graph.name, t40, grade, grade_mode, v_top, top_mode, limit, trace)


# ---------------------------------------------------------------------- the forward method
FULL_DEMAND_MPS2 = 50.0      # what "full demand" asks of a forward plant: more than any grip gives


def _forward_plant(graph, ref):
    """The forward plant of the bus's registered powertrain over ``ref``."""
    pt = powertrain_of(graph)
    plant_class = pt.forward_plant()
    if plant_class is None:
        raise InputError(f"{graph.name}: the forward method (--method forward) is not built yet for a "
                         f"{graph.powertrain} (its powertrain module gives no forward plant; the backward method runs it)")
    return plant_class(pt, ref, graph.strategy, pt.performance_levels())


def forward_acceleration(graph, v_end_kmh: float = 40.0, dt_s: float = 0.01, t_max: float = 120.0):
    """0 to ``v_end_kmh`` from a standing start on the flat at full demand, through the
    forward plant (launch slip, shifts, lags, grip): (seconds, trace)."""
    from hesbus_cli.simulation.forward import Reference

    n = int(round(t_max / dt_s))
    t = np.arange(n + 1) * dt_s
    zeros = np.zeros(n)
    v, v_end = 0.0, v_end_kmh * KMH
    # the driver asks for all there is towards the end speed (a trace that never stands)
    plant = _forward_plant(graph, Reference(t, np.full(n + 1, v_end), zeros, zeros))
    trace: dict = {"time_s": [0.0], "speed_kmh": [0.0]}
    for i in range(n):
        v_new, _ = plant.step(i, v, FULL_DEMAND_MPS2)
        trace["time_s"].append(t[i + 1])
        trace["speed_kmh"].append(v_new * 3.6)
        if v_new >= v_end:
            return t[i] + dt_s * (v_end - v) / (v_new - v), trace
        v = v_new
    return float("inf"), trace


def forward_performance(graph, dt_s: float = 0.01) -> Performance:
    """Table 3 by the forward method: 0-40 km/h as the forward plant launches and shifts;
    the grade at 15 km/h and the top speed as its steady state at full demand sustains
    them (the gear its schedule holds, the engine's torque settled)."""
    from hesbus_cli.simulation.forward import Reference

    t40, trace = forward_acceleration(graph, dt_s=dt_s)
    plant = _forward_plant(graph, Reference(np.array([0.0, dt_s]), np.zeros(2), np.zeros(1), np.zeros(1)))
    v15 = 15.0 * KMH

    def holds(v, grade):
        """(whether the plant holds speed v on grade at full demand, its mode)."""
        a, mode = plant.full_load_acceleration(v, grade)
        return a is not None and a >= 0.0, mode

    grade, grade_mode = 0.0, None
    if holds(v15, 0.0)[0]:
        lo, hi = 0.0, math.radians(60)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if holds(v15, math.tan(mid))[0] else (lo, mid)
        grade, grade_mode = 100 * math.tan(lo), holds(v15, math.tan(lo))[1]
    # top speed: the highest speed the plant holds on the flat
    v_max = powertrain_of(graph).speed_limit_mps()
    vs = np.linspace(0.5, v_max, 400)
    held = [holds(float(v), 0.0) for v in vs]
    idx = [k for k, (ok, _) in enumerate(held) if ok]
    if not idx:
        return Performance(graph.name, t40, grade, grade_mode, 0.0, None, "power", trace)
    k = max(idx)
    if k == len(vs) - 1:
        return Performance(graph.name, t40, grade, grade_mode, v_max * 3.6, held[k][1], "engine speed", trace)
    lo, hi = float(vs[k]), float(vs[k + 1])
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid, 0.0)[0] else (lo, mid)
    a_hi, _ = plant.full_load_acceleration(hi, 0.0)
    mode = holds(lo, 0.0)[1]
    return Performance(graph.name, t40, grade, grade_mode, lo * 3.6, mode,
                       "engine speed" if a_hi is None else "power", trace)
