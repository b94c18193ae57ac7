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
from hesbus_cli.simulation.starts import crank_energy, electric_crank_energy, hydraulic_crank_energy

TOL = 1e-6
SHARES = (500.0, 1500.0)        # two positive engine wheel torques [N·m] the affine fit goes through


class ParallelStepModel:
    """The interval physics of one parallel hybrid, on arrays."""

    def __init__(self, graph, ep, mp, drive):
        self.graph = graph
        self.ep = ep
        self.mp = mp
        self.drive = drive
        self.engine = ep.source
        self.lhv = self.engine.model.lhv_j_per_kg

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
        return np.where(t_m > 0, t_m * r_m * eta_m, t_m * r_m / eta_m)

    def shaft_torque(self, t_mw, r_m, eta_m):
        return np.where(t_mw > 0, t_mw / (r_m * eta_m), t_mw * eta_m / r_m)

    def engine_fuel_rate(self, w_e, te0, slope, t_share):
        """Fuel [kg/s] of the running engine giving ``t_share`` at the wheels."""
        eng = self.engine
        t = te0 + slope * t_share
        t = np.minimum(np.maximum(t, eng.closed_throttle_torque(w_e)), eng.max_torque(w_e))
        return eng.fuel_rate(np.minimum(w_e, eng.speed_max), t)

    def traction(self, state, dt, demand, cap_e, r_m, eta_m, w_m, w_e, te0, slope, t_m):
        """For candidate shaft torques ``t_m`` (broadcast against ``state``) of an interval
        with a positive wheel torque demand: (fuel rate kg/s, state after, feasible, the
        machine's wheel torque, the engine's wheel share, engine on)."""
        drive = self.drive
        if drive.kind == "soc":
            # the torque asked is the torque done (the battery's limits are feasibility);
            # a stopped engine leaves the accessories to the battery
            t_e = demand - self.wheel_torque(t_m, r_m, eta_m)
            extra = np.where(t_e > TOL, 0.0, self.graph.chassis.accessory_power_w)
            state_new, t_done, ok_s = drive.apply_array(w_m, t_m, state, dt, extra)
        else:
            state_new, t_done, ok_s = drive.apply_array(w_m, t_m, state, dt)
        t_mw = self.wheel_torque(t_done, r_m, eta_m)
        t_e = demand - t_mw
        on = t_e > TOL
        ok = ok_s & (t_e >= -TOL) & (t_e <= cap_e * (1 + 1e-9) + TOL)
        fuel = np.where(on, self.engine_fuel_rate(w_e, te0, slope, np.maximum(t_e, 0.0)), 0.0)
        return fuel, state_new, ok, t_mw, t_e, on

    def braking(self, state, dt, demand, r_m, eta_m, w_m, t_m):
        """Candidate generating torques ``t_m`` <= 0 of an interval with a braking demand
        (the engine stopped): (state after, feasible, the machine's wheel torque)."""
        extra = self.graph.chassis.accessory_power_w if self.drive.kind == "soc" else 0.0
        state_new, t_done, ok_s = self.drive.apply_array(w_m, t_m, state, dt, extra)
        t_mw = self.wheel_torque(t_done, r_m, eta_m)
        ok = ok_s & (t_mw >= demand - TOL)
        return state_new, ok, t_mw

    def start_cost_j(self, w_e: float, dt: float, state) -> float:
        """A start's cost at running speed ``w_e`` (``simulation.starts``): the energy the
        cranking storage gives up (at the battery terminals, from the gas) plus the
        declared start fuel's energy [J]; an optimiser weighs it like stored energy."""
        eng, drive = self.engine, self.drive
        e_mech = crank_energy(self.graph.shaft_inertia.get(eng.shaft, 0.0), w_e)
        fuel = getattr(eng, "start_fuel_kg", 0.0) * self.lhv
        if e_mech <= 0.0:
            return fuel
        if drive.kind == "soc":
            return fuel + electric_crank_energy(drive.machine, w_e, e_mech, dt)
        e_gas = hydraulic_crank_energy(drive.pm, drive.acc, float(state), w_e, e_mech, dt)
        return fuel + (e_gas if e_gas is not None else e_mech / 0.3)

    def stored_energy(self, state):
        """Energy in the storage [J] at these states (for an equivalence factor)."""
        return self.drive.energy_array(state)


def candidate_torques(lo, hi, alone, n: int):
    """Candidate machine shaft torques of a traction interval: ``n`` from ``lo`` (the
    largest generating torque, <= 0) to ``hi`` (the largest driving one), then 0 (the
    engine alone) and ``alone`` (the machine alone: the whole demand); broadcast over
    leading dimensions (storage states, intervals), candidates last."""
    lo, hi, alone = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (lo, hi, alone)))
    u = np.linspace(0.0, 1.0, n)
    grid = lo[..., None] + (hi - lo)[..., None] * u
    return np.concatenate([grid, np.zeros(lo.shape + (1,)), alone[..., None]], axis=-1)


class TractionStep:
    """What an optimising strategy sees of one traction interval of a run: the step
    model, the interval's index and inputs, the storage state, and the machine's
    caps this step (at the wheels: ``cap_m`` driving, ``gen_cap`` generating; 0 where
    the strategy's levels forbid)."""

    __slots__ = ("model", "i", "state", "dt", "demand", "cap_e", "cap_m", "gen_cap", "r_m", "eta_m", "w_m",
                 "w_e", "te0", "slope", "was_on")

    def __init__(self, model, i, state, dt, demand, cap_e, cap_m, gen_cap, r_m, eta_m, w_m, w_e, te0, slope,
                 was_on=True):
        self.model, self.i, self.state, self.dt, self.demand = model, i, state, dt, demand
        self.was_on = was_on
        self.cap_e, self.cap_m, self.gen_cap = cap_e, cap_m, gen_cap
        self.r_m, self.eta_m, self.w_m, self.w_e, self.te0, self.slope = r_m, eta_m, w_m, w_e, te0, slope

    def start_cost_j(self) -> float:
        """What starting the engine in this interval would cost, as stored energy and
        fuel energy [J] (0 where it ran in the interval before)."""
        return 0.0 if self.was_on else self.model.start_cost_j(self.w_e, self.dt, self.state)

    def candidates(self, n: int) -> np.ndarray:
        """``candidate_torques`` between the machine's limits at this speed and storage state."""
        lo, hi = self.model.drive.torque_range_array(self.w_m, self.state)
        return candidate_torques(lo, hi, self.demand / (self.r_m * self.eta_m), n)

    def evaluate(self, t_m):
        return self.model.traction(self.state, self.dt, self.demand, self.cap_e, self.r_m, self.eta_m, self.w_m,
                                   self.w_e, self.te0, self.slope, t_m)


def traction_table(model: ParallelStepModel, pre: dict, n: int, state) -> dict:
    """Every interval's traction candidates at once, from a battery state ``state`` where
    its window does not bind (the battery's outcome of a torque is the same at any SOC;
    only the window's bounds are not: ``window_ok`` checks them for a run's SOC):
    the candidates (intervals × n + 2), the fuel rate, the SOC a candidate takes
    (``dsoc``), feasibility apart from the window, and the wheel shares."""
    if model.drive.kind != "soc":
        raise ValueError("a table of traction candidates holds for a battery only")
    col = {k: np.asarray(pre[k], dtype=float)[:, None] for k in ("dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m",
                                                                  "w_e", "te0", "te_slope")}
    lo, hi = model.drive.torque_range_array(pre["w_m"], state)
    t_m = candidate_torques(lo, hi, pre["t_wheel"] / (pre["r_m"] * pre["eta_m"]), n)
    fuel, state_new, ok, t_mw, t_e, on = model.traction(state, col["dt"], col["t_wheel"], col["cap_e"], col["r_m"],
                                                        col["eta_m"], col["w_m"], col["w_e"], col["te0"],
                                                        col["te_slope"], t_m)
    return {"t_m": t_m, "fuel": fuel, "dsoc": state - state_new, "ok": ok, "t_mw": t_mw, "t_e": t_e,
            "demand": np.asarray(pre["t_wheel"], dtype=float), "w_m": np.asarray(pre["w_m"], dtype=float),
            "dt": np.asarray(pre["dt"], dtype=float)}


def window_ok(battery, soc, soc_new):
    """Whether a move from ``soc`` to ``soc_new`` stays within the battery's window (what
    ``Battery.power_limits`` bounds by the charge a step may move)."""
    return (soc_new >= min(soc, battery.soc_min) - 1e-12) & (soc_new <= max(soc, battery.soc_max) + 1e-12)
