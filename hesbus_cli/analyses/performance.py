"""Performance checks of Table 3: 0–40 km/h time, maximum grade at 15 km/h,
top speed.  Full load through the vehicle's own graph and shift logic."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hesbus_cli.graph.model_graph import ModelGraph, SourcePath

KMH = 1 / 3.6


@dataclass
class Performance:
    vehicle: str
    accel_0_40_s: float
    max_grade_15kmh_pct: float
    max_grade_gear: int
    top_speed_kmh: float
    top_speed_gear: int
    top_speed_limited_by: str
    accel_trace: dict

    def as_dict(self) -> dict:
        return {"vehicle": self.vehicle, "accel_0_40_s": self.accel_0_40_s,
                "max_grade_15kmh_pct": self.max_grade_15kmh_pct,
                "max_grade_gear": self.max_grade_gear,
                "top_speed_kmh": self.top_speed_kmh, "top_speed_gear": self.top_speed_gear,
                "top_speed_limited_by": self.top_speed_limited_by}


def _gears(path: SourcePath) -> int:
    gb = path.gearbox
    return gb.n_states if gb is not None else 1


def full_load_force(graph: ModelGraph, path: SourcePath, v_mps, gear: int, *, allow_slip=True,
                    grade=0.0):
    """Steady drive force [N] at full load in one gear; 0 where the engine
    would exceed its maximum speed (or fall below launch speed, if no slip)."""
    v = np.atleast_1d(np.asarray(v_mps, dtype=float))
    states = path.constant_states(len(v), gear)
    r = graph.wheels.radius_m
    eng = path.source
    w_e = path.overall_ratio(states) * v / r
    clutch = path.clutch
    launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
    slipping = w_e < launch
    w_run = np.where(slipping, launch, w_e)
    t_e = eng.max_torque(w_run) - graph.chassis.accessory_power_w / w_run
    f = path.forward_torque(t_e, states) / r
    ok = w_e <= eng.speed_max * (1 + 1e-9)
    if not allow_slip or clutch is None:
        ok &= ~slipping
    f = np.minimum(f, graph.chassis.adhesion_limit(grade))
    return np.where(ok, f, 0.0)


def machine_force(graph: ModelGraph, v_mps) -> np.ndarray:
    """Largest steady drive force [N] of the machines at full storage: the
    strategy lets them assist at every speed while storage is above its
    lowest level; here the storage stands at the highest level the strategy
    allows (regeneration_off_above)."""
    v = np.atleast_1d(np.asarray(v_mps, dtype=float))
    out = np.zeros(len(v))
    r = graph.wheels.radius_m
    for mp in graph.machine_paths():
        drive = _performance_drive(graph, mp)
        states = mp.constant_states(len(v), 0)
        w_m = mp.overall_ratio(states) * v / r
        t = np.array([drive[0].traction_cap(w, drive[1], 1.0) for w in w_m.tolist()])
        out = out + mp.forward_torque(t, states) / r
    return out


def _performance_drive(graph, mp):
    from hesbus_cli.simulation.hybrid import make_drive
    drive = make_drive(graph, mp)
    level = graph.strategy.regeneration_off_above if graph.strategy is not None else graph.initial_levels[mp.source.storage]
    return drive, drive.state_of(level)


def total_force(graph, path, v, gear, *, allow_slip=True, grade=0.0):
    f = full_load_force(graph, path, v, gear, allow_slip=allow_slip, grade=grade)
    f = f + machine_force(graph, v)
    return np.minimum(f, graph.chassis.adhesion_limit(grade))


def top_speed(graph: ModelGraph, path: SourcePath | None = None, grade: float = 0.0):
    """Highest steady speed on the flat, or on a ``grade`` (rise over run):
    (km/h, gear index, limiting factor)."""
    if graph.powertrain == "planetary_hybrid":
        v, limit = planetary_top_speed(graph, grade)
        return v * 3.6, None, limit
    path = path or graph.primary
    r = graph.wheels.radius_m
    best = (0.0, 0, "none")
    for g in range(_gears(path)):
        ratio = float(path.overall_ratio(path.constant_states(1, g))[0])
        v_lim = path.source.speed_max * r / ratio
        v = np.linspace(0.1, v_lim, 2000)
        surplus = (total_force(graph, path, v, g, allow_slip=False, grade=grade)
                   - graph.chassis.road_force(v, grade) - graph.chassis.grade_force(grade))
        if surplus[-1] >= 0:
            cand = (v_lim, g, "engine speed")
        else:
            ok = np.flatnonzero(surplus >= 0)
            if len(ok) == 0:
                continue
            lo, hi = v[ok[-1]], v[ok[-1] + 1]
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                s = (total_force(graph, path, mid, g, allow_slip=False, grade=grade)
                     - graph.chassis.road_force(mid, grade) - graph.chassis.grade_force(grade))[0]
                lo, hi = (mid, hi) if s >= 0 else (lo, mid)
            cand = (lo, g, "power")
        if cand[0] > best[0]:
            best = cand
    return float(best[0]) * 3.6, best[1], best[2]


def max_grade(graph: ModelGraph, speed_kmh: float = 15.0, path: SourcePath | None = None):
    """Steepest grade [%] climbable at a steady speed with the clutch engaged."""
    path = path or graph.primary
    ch = graph.chassis
    v = speed_kmh * KMH
    best = (0.0, -1)
    for g in range(_gears(path)):
        def surplus(alpha):
            grade = math.tan(alpha)
            f = total_force(graph, path, v, g, allow_slip=False, grade=grade)[0]
            return f - ch.road_force(v, grade) - ch.grade_force(grade)
        if surplus(0.0) <= 0:
            continue
        lo, hi = 0.0, math.radians(60)
        if surplus(hi) > 0:
            lo = hi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if surplus(mid) > 0 else (lo, mid)
        pct = 100 * math.tan(lo)
        if pct > best[0]:
            best = (pct, g)
    return best


def acceleration(graph: ModelGraph, v_end_kmh: float = 40.0, dt: float = 0.01,
                 t_max: float = 120.0, path: SourcePath | None = None):
    """Full-load launch from standstill on the flat with the vehicle's shift
    schedule, shift time (no drive torque) and engine torque lag (Eq. 2).
    Returns (seconds, trace dict)."""
    path = path or graph.primary
    ch = graph.chassis
    r = graph.wheels.radius_m
    eng = path.source
    gb = path.gearbox
    clutch = path.clutch
    launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
    n_gears = _gears(path)
    upshift = gb.upshift_mps if gb is not None else np.array([])
    shift_time = gb.shift_time_s if gb is not None else 0.0
    tau = eng.time_constant_s
    machines = [(mp, *_performance_drive(graph, mp)) for mp in graph.machine_paths()]
    t_mach = [0.0] * len(machines)
    mass_cache = {}
    v, t, gear, shift_left, t_act = 0.0, 0.0, 0, 0.0, 0.0
    trace = {"time_s": [], "speed_kmh": [], "gear": [], "engine_speed_rpm": [], "engine_torque_nm": []}
    v_end = v_end_kmh * KMH
    while t < t_max:
        if shift_left <= 0 and gear < n_gears - 1 and v > upshift[gear]:
            shift_left = shift_time
            if shift_left <= 0:
                gear += 1
        states = path.constant_states(1, gear)
        w_in = float(path.overall_ratio(states)[0]) * v / r
        shifting = shift_left > 0
        slipping = w_in < launch
        w_e = launch if slipping or shifting else w_in
        t_cmd = 0.0 if shifting else float(eng.max_torque(np.array([w_e]))[0]) - ch.accessory_power_w / w_e
        t_act = t_cmd if tau <= 0 else t_act + (t_cmd - t_act) * min(1.0, dt / tau)
        if slipping and clutch is not None and clutch.slip_torque is not None:
            t_act = min(t_act, clutch.slip_torque)     # Eq. (12): what the slipping clutch can carry
        t_wheel = float(path.forward_torque(np.array([t_act]), states)[0]) if not shifting else 0.0
        for j, (mp, drive, level) in enumerate(machines):
            # behind the gearbox the machines keep driving through the shifts (Eq. 3 lag)
            mst = mp.constant_states(1, 0)
            w_m = float(mp.overall_ratio(mst)[0]) * v / r
            cmd = drive.traction_cap(w_m, level, dt)
            tau_m = getattr(mp.source, "time_constant_s", 0.0)
            t_mach[j] = cmd if tau_m <= 0 else t_mach[j] + (cmd - t_mach[j]) * min(1.0, dt / tau_m)
            t_wheel += float(mp.forward_torque(np.array([t_mach[j]]), mst)[0])
        f = min(t_wheel / r, float(ch.adhesion_limit()))
        decoupled = 1 if (slipping or shifting) else 0
        key = (gear, decoupled)
        if key not in mass_cache:
            mass_cache[key] = float(graph.equivalent_mass(path, states, decoupled)[0])
        a = (f - float(ch.road_force(v))) / mass_cache[key]
        trace["time_s"].append(t)
        trace["speed_kmh"].append(v * 3.6)
        trace["gear"].append(gear + 1)
        trace["engine_speed_rpm"].append(w_e * 30 / math.pi)
        trace["engine_torque_nm"].append(t_act)
        v_new = max(0.0, v + a * dt)
        if v_new >= v_end:
            return t + dt * (v_end - v) / (v_new - v), trace
        v = v_new
        t += dt
        if shifting:
            shift_left -= dt
            if shift_left <= 1e-12:
                gear += 1
                shift_left = 0.0
    return float("inf"), trace


def _planetary_context(graph):
    from hesbus_cli.simulation.drives import ElectricDrive, HydraulicDrive
    from hesbus_cli.simulation.planetary import _setup
    eng, mg, pm, battery, acc, reports, gear_of, fd = _setup(graph)
    st = graph.strategy
    return {"eng": eng, "mg": mg, "pm": pm, "reports": reports, "fd": fd, "st": st,
            "ele": ElectricDrive(mg, battery), "hyd": HydraulicDrive(pm, acc),
            "soc": graph.initial_levels[mg.storage], "vgas": acc.gas_volume(min(st.p_h, acc.full_pressure)),
            "eta_mg": gear_of["mg"].efficiency if "mg" in gear_of else 1.0,
            "eta_pm": gear_of["pm"].efficiency if "pm" in gear_of else 1.0}


def planetary_drive_force(graph, v_mps, grade=0.0, ctx=None):
    """Largest steady drive force [N] of a planetary hybrid over its traction
    modes (the strategy's parallel mode 1 with all sources, parallel mode 2,
    power split), the storages as full as the strategy lets them be."""
    ctx = ctx or _planetary_context(graph)
    eng, mg, reports, fd, st = ctx["eng"], ctx["mg"], ctx["reports"], ctx["fd"], ctx["st"]
    ele, hyd, soc, vgas, eta_mg, eta_pm = (ctx[k] for k in ("ele", "hyd", "soc", "vgas", "eta_mg", "eta_pm"))
    w_d = v_mps / graph.wheels.radius_m * fd.ratio
    best = 0.0
    for role in ("electric_with_engine", "direct", "power_split"):
        rep = reports[st.modes[role]]
        if role == "power_split":
            a, b = rep.speed_relations[mg.name]
            tb = rep.torque_balance
            w = np.linspace(eng.idle_speed, eng.speed_max, 60)
            w_sun = a * w_d + b * w
            t_e = np.minimum(eng.max_torque(w), np.array([mg.max_torque(x) for x in w_sun]) / abs(tb[mg.name]))
            t_d = float(np.max(t_e)) * tb["output"]
        else:
            t_d = 0.0
            kinds = {eng.name: "engine", mg.name: "motor_generator", ctx["pm"].name: "pump_motor"}
            for name, ratio in rep.ratios.items():
                src = kinds.get(name)
                w_s = abs(ratio) * w_d
                if src == "engine":
                    if ratio * w_d <= eng.speed_max:
                        t_d += float(eng.max_torque(np.array([max(ratio * w_d, eng.idle_speed)]))[0]) * ratio
                elif src == "motor_generator":
                    t_d += ele.traction_cap(w_s, soc, 1.0) * abs(ratio) * eta_mg
                elif src == "pump_motor":
                    t_d += hyd.traction_cap(w_s, vgas, 1.0) * abs(ratio) * eta_pm
        best = max(best, t_d)
    f = best * fd.ratio * fd.efficiency / graph.wheels.radius_m
    return min(f, float(graph.chassis.adhesion_limit(grade)))


def planetary_performance(graph) -> Performance:
    ch = graph.chassis
    j = graph.shaft_inertia.get(graph.wheel_shaft, 0.0)
    m_eff = ch.mass_kg * (ch.rotating_mass_factor or 1.0) + (0.0 if ch.rotating_mass_factor else j / graph.wheels.radius_m ** 2)
    ctx = _planetary_context(graph)
    # 0-40 km/h at full load (modes switch at once; no gearbox, so no shift interruption)
    v, t, dt = 0.0, 0.0, 0.01
    trace = {"time_s": [], "speed_kmh": []}
    while v < 40 * KMH and t < 120:
        a = (planetary_drive_force(graph, v, 0.0, ctx) - float(ch.road_force(v))) / m_eff
        trace["time_s"].append(t)
        trace["speed_kmh"].append(v * 3.6)
        v_new = v + a * dt
        if v_new >= 40 * KMH:
            t += dt * (40 * KMH - v) / (v_new - v)
            break
        v, t = v_new, t + dt
    vg = 15 * KMH
    lo, hi = 0.0, math.radians(60)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g = math.tan(mid)
        ok = planetary_drive_force(graph, vg, g, ctx) > ch.road_force(vg, g) + ch.grade_force(g)
        lo, hi = (mid, hi) if ok else (lo, mid)
    top, limited = planetary_top_speed(graph, 0.0, ctx)
    return Performance(graph.name, t, 100 * math.tan(lo), None, top * 3.6, None, limited, trace)


def planetary_top_speed(graph, grade: float = 0.0, ctx=None):
    """Highest steady speed of a planetary hybrid [m/s] on a grade, and what limits it."""
    ctx = ctx or _planetary_context(graph)
    ch = graph.chassis
    fd_ratio = next(c.ratio for c in graph.components.values() if getattr(c, "output", None) == graph.wheel_shaft)
    eng = next(c for c in graph.components.values() if c.__class__.__name__ == "Engine")
    v_lim = eng.speed_max * graph.wheels.radius_m / fd_ratio      # the engine at full speed, 1:1
    vs = np.linspace(1.0, v_lim, 400)
    ok = [planetary_drive_force(graph, x, grade, ctx) >= float(ch.road_force(x, grade)) + float(ch.grade_force(grade))
          for x in vs]
    if not any(ok):
        return 0.0, "power"
    top = float(vs[max(i for i, o in enumerate(ok) if o)])
    return top, ("engine speed" if ok[-1] else "power")


def performance(graph: ModelGraph) -> Performance:
    if graph.powertrain == "planetary_hybrid":
        return planetary_performance(graph)
    t40, trace = acceleration(graph)
    grade, g_grade = max_grade(graph)
    v_top, g_top, limit = top_speed(graph)
    return Performance(graph.name, t40, grade, g_grade + 1, v_top, g_top + 1, limit, trace)
