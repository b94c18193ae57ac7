"""A parallel hybrid's interval on arrays of candidate controls: what an optimising
strategy weighs (the ECMS at each step, dynamic programming over a grid of storage
levels), from the same components and the same engine path as the run.

A control of one interval is the machine's shaft torque ``t_m`` (> 0 driving,
< 0 generating, charging its storage from the engine while the bus drives or from
the wheels while it brakes); the engine gives the rest of the wheel torque through
its gear, and runs where that rest is positive.  ``ParallelStepModel.traction``
gives, for every candidate (and every storage state, broadcast against them), the
engine's fuel rate, the storage's state after the interval, and whether the
engine, the machine and the storage can do it; ``braking`` the same with the
engine stopped and the friction brake taking what the machine does not.

The engine's torque is affine in its wheel share while the share is positive
(every element's backward torque is ``t / (ratio η)``, the engine shaft's inertia
and the accessories add a constant): ``engine_columns`` finds the two
coefficients of each interval by evaluating the engine path itself
(``quasi_static.evaluate``) at two shares, so nothing of the path is modelled
twice.  The storages answer with the array twins of the drives' own step
(``drives.ElectricDrive.apply_array``, ``drives.HydraulicDrive.apply_array``).
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.simulation.quasi_static import evaluate
from hesbus_cli.simulation.starts import crank_energy, electric_crank_energy_array, fuel_crank_kg

TOL = 1e-6
SHARES = (500.0, 1500.0)        # two positive engine wheel torques [N·m] the affine fit goes through


class ParallelStepModel:
    """The interval physics of one parallel hybrid, on arrays."""

    def __init__(self, graph, ep, mp, drive, fuel_crank_efficiency: float = 0.3):
        """``fuel_crank_efficiency``: the strategy's fuel -> stored energy conversion, at
        which a start the storage cannot crank costs fuel (``simulation.starts``)."""
        self.graph = graph
        self.ep = ep
        self.mp = mp
        self.drive = drive
        self.engine = ep.source
        self.lhv = self.engine.model.lhv_j_per_kg
        self.fuel_crank_efficiency = fuel_crank_efficiency
        self.inertia = graph.shaft_inertia.get(self.engine.shaft, 0.0)
        self.declared_start_fuel = getattr(self.engine, "start_fuel_kg", 0.0)

    # ------------------------------------------------------------------ per interval, once
    def engine_columns(self, v0, v1, dt, grade, states) -> dict:
        """Per interval: the running engine's speed ``w_e`` with a positive share (the
        clutch slipping at its launch speed below it), and ``te0`` and ``te_slope``:
        its torque is ``te0 + te_slope · share`` for a wheel share > 0."""
        inertia = set(self.ep.shafts[:1])
        a, b = (evaluate(self.graph, self.ep, v0, v1, dt, grade, states,
                         t_wheel_share=np.full(len(v0), s), inertia_shafts=inertia) for s in SHARES)
        slope = (b.engine_torque_demand - a.engine_torque_demand) / (SHARES[1] - SHARES[0])
        return {"w_e": a.engine_speed, "te0": a.engine_torque_demand - slope * SHARES[0], "te_slope": slope}

    # ------------------------------------------------------------------ candidates
    def wheel_torque(self, t_m, r_m, eta_m):
        """The machine's torque at the wheels for shaft torque t_m."""
        at_ratio = t_m * r_m
        return np.where(t_m > 0, at_ratio * eta_m, at_ratio / eta_m)

    def engine_fuel_rate(self, w_e, te0, slope, t_share, bounds=None, curve=None):
        """Fuel [kg/s] of the running engine giving ``t_share`` at the wheels; ``bounds``:
        ``engine_bounds(w_e)``, and ``curve``: its fuel rate as a function of the torque at
        their speed (``Engine.fuel_curve``), where the caller keeps them."""
        eng = self.engine
        t_ct, t_max, w = bounds if bounds is not None else self.engine_bounds(w_e)
        t = te0 + slope * t_share
        t = np.minimum(np.maximum(t, t_ct), t_max)
        return curve(t) if curve is not None else eng.fuel_rate(w, t)

    def engine_bounds(self, w_e):
        """The running engine's closed-throttle and full-load torque at w_e, and the speed
        its fuel rate is read at (``engine_fuel_rate``)."""
        eng = self.engine
        return eng.closed_throttle_torque(w_e), eng.max_torque(w_e), np.minimum(w_e, eng.speed_max)

    def traction(self, state, dt, demand, cap_e, r_m, eta_m, w_m, w_e, te0, slope, t_m, starting=False,
                 corrections: int = 2, memo=None):
        """For candidate shaft torques ``t_m`` (broadcast against ``state``) of an interval
        with a positive wheel torque demand: (fuel rate kg/s, state after, feasible, the
        machine's wheel torque, the engine's wheel share, engine on, start fuel kg).

        ``starting``: the engine was stopped in the interval before, so a candidate that
        runs it starts it, as the run does (``hybrid.start_step``): a battery gives the
        crank's electric power on top of the machine's, within its discharge limit; an
        accumulator's gas gives the crank energy after the machine's step, or, where it
        cannot, fuel cranks; the declared start fuel burns in either case.  ``corrections``:
        an accumulator's mean-pressure corrections (``HydraulicDrive.apply_array``).
        ``memo`` (a dict, a battery only): what does not depend on ``starting`` (the
        machine's electric power, the engine's side: a battery does the torque asked),
        kept there for a second call with the same intervals and candidates."""
        drive = self.drive
        if drive.kind == "soc":
            # the torque asked is the torque done (the battery's limits are feasibility);
            # a stopped engine leaves the accessories to the battery
            t_e = demand - self.wheel_torque(t_m, r_m, eta_m)
            running = t_e > TOL
            extra = np.where(running, 0.0, self.graph.chassis.accessory_power_w)
            if starting:
                extra = extra + np.where(running, self.crank_power_w(w_e, dt), 0.0)
            state_new, t_done, ok_s = drive.apply_array(w_m, t_m, state, dt, extra, memo=memo)
        else:
            memo = None
            state_new, t_done, ok_s = drive.apply_array(w_m, t_m, state, dt, corrections=corrections)
        if memo is not None and "engine" in memo:
            fuel, ok_e, t_mw, t_e, on = memo["engine"]
        else:
            fuel, ok_e, t_mw, t_e, on = self._engine_side(t_done, demand, cap_e, r_m, eta_m, w_e, te0, slope)
            if memo is not None:
                memo["engine"] = (fuel, ok_e, t_mw, t_e, on)
        ok = ok_s & ok_e
        start_fuel = 0.0
        if starting:
            start_fuel = np.where(on, self.declared_start_fuel, 0.0)
            if drive.kind != "soc":
                after = self.state_after_start(w_e, dt, state_new)
                cranked = after != state_new
                start_fuel = start_fuel + np.where(on & ~cranked, self.crank_fuel_kg(w_e), 0.0)
                state_new = np.where(on, after, state_new)
        return fuel, state_new, ok, t_mw, t_e, on, start_fuel

    def _engine_side(self, t_done, demand, cap_e, r_m, eta_m, w_e, te0, slope, bounds=None, curve=None):
        """What the engine gives beside the machine's torque done: (fuel rate, within the
        engine's reach, the machine's wheel torque, the engine's wheel share, engine on)."""
        t_mw = self.wheel_torque(t_done, r_m, eta_m)
        t_e = demand - t_mw
        on = t_e > TOL
        ok = (t_e >= -TOL) & (t_e <= cap_e * (1 + 1e-9) + TOL)
        fuel = np.where(on, self.engine_fuel_rate(w_e, te0, slope, np.maximum(t_e, 0.0), bounds, curve), 0.0)
        return fuel, ok, t_mw, t_e, on

    def trace_rows(self, pre: dict, rows, n: int) -> dict:
        """What of the traction intervals ``rows`` of a precompute ``pre`` does not depend on
        an accumulator's state, for ``traction_from``: the inputs as columns, the speeds,
        the candidates that do not depend on it (the engine alone, the machine alone, the
        engine at full load), the engine's bounds and fuel curve (``Engine.fuel_curve``)
        and, for an accumulator, the unit's speed terms (``PumpMotor.speed_terms_array``)."""
        col = {k: np.asarray(pre[k], dtype=float)[rows][:, None]
               for k in ("dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m", "w_e", "te0", "te_slope")}
        zero = np.zeros(len(rows))
        fixed = candidate_torques(zero, zero, col["t_wheel"][:, 0], col["cap_e"][:, 0], col["r_m"][:, 0],
                                  col["eta_m"][:, 0], 1)[:, 1:]
        col["fixed"] = fixed
        col["u"] = np.linspace(0.0, 1.0, n)
        col["w"] = col["w_m"][:, 0]
        col["bounds"] = self.engine_bounds(col["w_e"])
        col["fuel_curve"] = self.engine.fuel_curve(col["bounds"][2])
        if self.drive.kind != "soc":
            col["terms"] = self.drive.pm.speed_terms_array(col["w"])
            # each interval's inputs, engine bounds and unit's speed terms as floats
            # (``traction_interval_from``)
            keys = ("dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m", "w_e", "te0", "te_slope")
            inputs = zip(*(col[k][:, 0].tolist() for k in keys))
            bounds = zip(*(np.broadcast_to(b, col["w_e"].shape)[:, 0].tolist() for b in col["bounds"]))
            terms = zip(*(np.asarray(x).tolist() for x in col["terms"]))
            col["interval"] = [(*x, b, t) for x, b, t in zip(inputs, bounds, terms)]
        return col

    def traction_from(self, v_gas: float, rows: dict, a: int, b: int, corrections: int = 2):
        """An accumulator's ``candidate_torques`` and their ``traction`` (an engine that ran
        in the interval before) from one gas volume (a float), for the intervals a .. b - 1
        of ``trace_rows``, element by element the numbers the two give, with less work
        (``HydraulicDrive.apply_from``; what does not depend on the state, once): (candidates,
        fuel rate, gas volume after, feasible, the machine's wheel torque, the engine's
        wheel share), intervals as rows."""
        drive = self.drive
        p, dp_m, dp_p, t_mot, t_pump, t_pump_range = drive.limits_from(rows["w"][a:b], v_gas,
                                                                       tuple(x[a:b] for x in rows["terms"]))
        lo = -t_pump_range[:, None]
        t_m = np.concatenate([lo + (t_mot[:, None] - lo) * rows["u"], rows["fixed"][a:b]], axis=1)
        dt, demand, cap_e, r_m, eta_m, w_m, w_e, te0, slope = (rows[k][a:b] for k in (
            "dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m", "w_e", "te0", "te_slope"))
        state_new, t_done, ok_s = drive.apply_from(w_m, t_m, v_gas, dt, corrections,
                                                   (p, dp_m, dp_p, t_mot[:, None], t_pump[:, None], None))
        bounds = tuple(x[a:b] for x in rows["bounds"])
        curve, block = rows["fuel_curve"], slice(a, b)
        fuel, ok_e, t_mw, t_e, _ = self._engine_side(t_done, demand, cap_e, r_m, eta_m, w_e, te0, slope, bounds,
                                                     lambda t: curve(t, block))
        return t_m, fuel, state_new, ok_s & ok_e, t_mw, t_e

    def traction_interval_from(self, v_gas: float, rows: dict, r: int, corrections: int = 2):
        """``traction_from`` of the one interval r of ``trace_rows`` (its candidates one row,
        each array one-dimensional), element by element the same numbers with fewer array
        operations: the interval's terms as floats (``HydraulicDrive.limits_of_interval``,
        ``apply_interval_from``), where an optimiser evaluates one interval from each gas
        volume the run reaches."""
        drive = self.drive
        dt, demand, cap_e, r_m, eta_m, w_m, w_e, te0, slope, bounds, terms = rows["interval"][r]
        limits = drive.limits_of_interval(terms, v_gas)
        t_mot, lo = limits[3], -limits[5]
        t_m = np.concatenate([lo + (t_mot - lo) * rows["u"], rows["fixed"][r]])
        state_new, t_done, ok_s = drive.apply_interval_from(w_m, t_m, v_gas, dt, corrections, limits)
        curve = rows["fuel_curve"]
        fuel, ok_e, t_mw, t_e, _ = self._engine_side(t_done, demand, cap_e, r_m, eta_m, w_e, te0, slope, bounds,
                                                     lambda t: curve(t, r))
        return t_m, fuel, state_new, ok_s & ok_e, t_mw, t_e

    def crank_power_w(self, w_e, dt):
        """The electric power [W] a battery gives over an interval to crank the engine to
        w_e (``starts.electric_crank_energy`` on arrays of intervals)."""
        w = np.asarray(w_e, dtype=float)
        dt = np.asarray(dt, dtype=float)
        e_mech = 0.5 * self.inertia * w * w
        with np.errstate(divide="ignore", invalid="ignore"):
            e_el = electric_crank_energy_array(self.drive.machine, w, e_mech, dt)
        return np.where(e_mech > 0, e_el / dt, 0.0)

    def crank_fuel_kg(self, w_e: float) -> float:
        """Fuel [kg] cranking from the engine's own fuel (``starts.fuel_crank_kg``)."""
        return fuel_crank_kg(crank_energy(self.inertia, w_e), self.lhv, self.fuel_crank_efficiency)

    def braking(self, state, dt, demand, r_m, eta_m, w_m, t_m):
        """Candidate generating torques ``t_m`` <= 0 of an interval with a braking demand
        (the engine stopped): (state after, feasible, the machine's wheel torque)."""
        extra = self.graph.chassis.accessory_power_w if self.drive.kind == "soc" else 0.0
        state_new, t_done, ok_s = self.drive.apply_array(w_m, t_m, state, dt, extra)
        t_mw = self.wheel_torque(t_done, r_m, eta_m)
        ok = ok_s & (t_mw >= demand - TOL)
        return state_new, ok, t_mw

    def state_after_start(self, w_e: float, dt: float, state):
        """An accumulator's gas volume after it cranks the engine to ``w_e`` from gas
        volumes ``state`` (``starts.hydraulic_crank_energy`` and ``gas_volume_after_draw``
        on arrays); unchanged where it cannot (too little pressure to motor, or holds
        too little), where fuel cranks instead."""
        drive = self.drive
        state = np.asarray(state, dtype=float)
        e_mech = crank_energy(self.inertia, w_e)
        if e_mech <= 0.0 or drive.kind == "soc":
            return state
        acc, pm = drive.acc, drive.pm
        p = acc.pressure_array(state)
        dp = p * drive.sqrt_eta - pm.reservoir_pressure
        # it cranks where the unit motors and moves fluid out: t > 0 (so its largest motoring
        # torque > 0, so dp > 0), where ``operate_array``'s flow is the motoring one
        t, q = pm.motoring_at_most(float(w_e), dp, e_mech / (w_e * dt) if w_e > 0 and dt > 0 else 0.0)
        can = (t > 0.0) & (q > 0.0)
        e_gas = np.where(can, e_mech * q * p / np.where(can, t * w_e, 1.0), 0.0)
        n = acc.polytropic_index
        p0v0 = acc.precharge_pressure * acc.gas_volume_max
        pv = p * state - (n - 1.0) * e_gas
        c = p0v0 * acc.gas_volume_max ** (n - 1.0)
        holds = can & (pv >= p0v0)
        after = np.minimum(acc.gas_volume_max, (np.maximum(pv, p0v0) / c) ** (1.0 / (1.0 - n)))
        return np.where(holds, after, state)

    def stored_energy(self, state):
        """Energy in the storage [J] at these states (for an equivalence factor)."""
        return self.drive.energy_array(state)


def candidate_torques(lo, hi, demand, cap_e, r_m, eta_m, n: int):
    """Candidate machine shaft torques of a traction interval with wheel torque ``demand``:
    ``n`` from ``lo`` (the largest generating torque, <= 0) to ``hi`` (the largest driving
    one), then 0 (the engine alone), the machine alone (the whole demand) and the engine
    at its largest wheel torque ``cap_e`` with the machine giving the rest (or, where the
    engine could give more, taking the surplus into the storage); broadcast over leading
    dimensions (storage states, intervals), candidates last."""
    lo, hi, demand, cap_e, r_m, eta_m = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                                            for x in (lo, hi, demand, cap_e, r_m, eta_m)))
    alone = demand / (r_m * eta_m)
    rest = demand - cap_e
    full = np.where(rest > 0, rest / (r_m * eta_m), rest * eta_m / r_m)
    u = np.linspace(0.0, 1.0, n)
    grid = lo[..., None] + (hi - lo)[..., None] * u
    return np.concatenate([grid, np.zeros(lo.shape + (1,)), alone[..., None], full[..., None]], axis=-1)


class TractionStep:
    """What an optimising strategy sees of one traction interval of a run: the step
    model, the interval's index and inputs, the storage state, the engine's largest
    wheel torque ``cap_e`` this step, and whether the engine ran in the interval before."""

    __slots__ = ("model", "i", "state", "dt", "demand", "cap_e", "r_m", "eta_m", "w_m",
                 "w_e", "te0", "slope", "was_on")

    def __init__(self, model, i, state, dt, demand, cap_e, r_m, eta_m, w_m, w_e, te0, slope, was_on=True):
        self.model, self.i, self.state, self.dt, self.demand = model, i, state, dt, demand
        self.was_on = was_on
        self.cap_e = cap_e
        self.r_m, self.eta_m, self.w_m, self.w_e, self.te0, self.slope = r_m, eta_m, w_m, w_e, te0, slope

    def machine_cap(self, machine_ok: bool) -> float:
        """The machine's largest wheel torque this step, where it may drive
        (``HydraulicDrive.traction_cap`` or ``ElectricDrive.traction_cap``), else 0."""
        return self.model.drive.traction_cap(self.w_m, self.state, self.dt) * self.r_m * self.eta_m if machine_ok \
            else 0.0

    def candidates(self, n: int) -> np.ndarray:
        """``candidate_torques`` between the machine's limits at this speed and storage state."""
        lo, hi = self.model.drive.torque_range_array(self.w_m, self.state)
        return candidate_torques(lo, hi, self.demand, self.cap_e, self.r_m, self.eta_m, n)

    def evaluate(self, t_m, starting: bool | None = None, corrections: int = 2):
        """``ParallelStepModel.traction`` of these candidates from this step's state; a
        start where the engine was stopped in the interval before (unless ``starting``
        says otherwise)."""
        return self.model.traction(self.state, self.dt, self.demand, self.cap_e, self.r_m, self.eta_m, self.w_m,
                                   self.w_e, self.te0, self.slope, t_m,
                                   starting=not self.was_on if starting is None else starting,
                                   corrections=corrections)


def traction_table(model: ParallelStepModel, pre: dict, n: int, state, starting: bool = False,
                   memo: dict | None = None) -> dict:
    """Every interval's traction candidates at once, from a battery state ``state`` where
    its window does not bind (the battery's outcome of a torque is the same at any SOC;
    only the window's bounds are not: ``window_ok`` checks them for a run's SOC):
    the candidates (intervals × n + 3), the fuel rate, the SOC a candidate takes
    (``dsoc``), feasibility apart from the window, the wheel shares and the start fuel,
    for an engine that ran in the interval before or (``starting``) did not (each
    interval's crank power its own).  ``memo``: a dict shared by the calls for the same
    intervals (with and without ``starting``): what they share is worked out once."""
    if model.drive.kind != "soc":
        raise ValueError("a table of traction candidates holds for a battery only")
    col = {k: np.asarray(pre[k], dtype=float)[:, None] for k in ("dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m",
                                                                  "w_e", "te0", "te_slope")}
    lo, hi = model.drive.torque_range_array(pre["w_m"], state)
    t_m = candidate_torques(lo, hi, pre["t_wheel"], pre["cap_e"], pre["r_m"], pre["eta_m"], n)
    fuel, state_new, ok, t_mw, t_e, on, start_fuel = model.traction(
        state, col["dt"], col["t_wheel"], col["cap_e"], col["r_m"], col["eta_m"], col["w_m"], col["w_e"],
        col["te0"], col["te_slope"], t_m, starting=starting, memo=memo)
    start_fuel = np.broadcast_to(start_fuel, t_m.shape)
    return {"t_m": t_m, "fuel": fuel, "dsoc": state - state_new, "ok": ok, "t_mw": t_mw, "t_e": t_e,
            "start_fuel": start_fuel, "demand": np.asarray(pre["t_wheel"], dtype=float),
            "w_m": np.asarray(pre["w_m"], dtype=float), "dt": np.asarray(pre["dt"], dtype=float)}


def window_ok(battery, soc, soc_new):
    """Whether a move from ``soc`` to ``soc_new`` stays within the battery's window (what
    ``Battery.power_limits`` bounds by the charge a step may move)."""
    return (soc_new >= min(soc, battery.soc_min) - 1e-12) & (soc_new <= max(soc, battery.soc_max) + 1e-12)
