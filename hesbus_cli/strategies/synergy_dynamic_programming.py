"""Dynamic programming for the hydraulic/electric synergy bus (the HESV): the fuel optimum
over a whole cycle with both storages back where they started, as a strategy.

The benchmark the rule-based strategy and the ECMS of the HESV are measured against
(Sundström and Guzzella's DPM; Bellman's principle), as ``dynamic_programming`` is
for the parallel hybrids, with two storages:

- States: the battery's SOC × the accumulator's gas volume on a grid (the SOC evenly
  over the start ± ``soc_half_width``, kept above the SOC the M/G stops driving at; the
  gas volume spaced evenly in pressure from the precharge, or the start ±
  ``pressure_half_width``, to p_h), the start a node of both; × the engine's state in the
  interval before: stopped (a start costs what the run counts: the M/G cranking the
  engine shaft from the battery, from the speed a dragged engine turned at), running in
  parallel mode 1 or 2 (its speed follows from the trace), or in the power split at one of
  ``split_candidates`` engine speeds (idle to top speed): the run counts the split's
  engine acceleration from the interval before, so its speed is a state.
- Controls of a traction interval: Table 1's traction modes with their split, the
  candidates the ECMS weighs (``SynergyEcms.candidates``: parallel mode 1 without the
  engine, the P/M's share; parallel mode 1 with it, the P/M's × the M/G's share and the
  rules' split; parallel mode 2, the M/G's share; the power split, the engine speed),
  here one set for every state of the grid: the shares span the widest range the
  machines and the storages give over the grid, and where a state cannot do one the
  step model says so (``ok``); the split's engine speeds are the fixed ones of its
  state.  The strategy's storage limits are the ECMS's (the P/M drives above p1 and
  charges below p_h, the M/G between its SOC limits).
- Braking and standing are the rules' (``SynergyRuleBased``: the P/M first, then the
  M/G; the parking charge below its threshold), on the grid too: their step is
  ``PlanetaryStepModel.coast``.
- The step model is the run's own (``simulation.planetary_step``: the run's mode
  kinematics and the drives' array twins; ``tests/test_hesv_ecms.py`` and
  ``tests/test_hesv_dp.py`` hold it equal to the run's step).  The sweep evaluates
  every grid state against every candidate at once: each storage's next state
  follows from its own (an SOC column, a gas-volume row, the candidates along the
  last axis), the cost-to-go is interpolated bilinearly on the grid.
- The end: each storage's energy short of its start is priced at ``END_PRICE`` (5)
  times its fuel energy, above what making it with the engine costs, so the optimum ends
  where it began on both (cyclic), a surplus unpriced (a linear price rather than a wall,
  which interpolated would creep back a cell a step; no steeper, since the cost-to-go's
  kink at the start level, interpolated, biases the optimum by about the price).
- The run does not count the jump of the engine speed where the mode changes into or out
  of the split (``planetary``); a sweep that knows the speed would take such jumps up for
  free and the speed's energy back within the split.  The sweep counts them
  (``step_cost``), so the run burns no more than the sweep counts.
- Where no candidate can follow the trace from a state (the bus is slower than the
  cycle asks; the run's forward check lowers the speed there), parallel mode 1's
  candidates as if the engine could give the rest (``FALLBACK_KG``); where the whole
  trace cannot be followed from the start, the sweep runs on the speed the bus's own
  rule-based strategy achieves (as ``hesbus optimize`` plans).

``prepare`` runs the backward sweep; the run then takes, in each traction interval at
the state it is really in, the candidate of least fuel now plus cost-to-go after it
(``choose_traction``), so the optimum is replayed through ``simulate`` with every
output a run has, its forward check included.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal, Optional

import numpy as np
from pydantic import Field

from hesbus_cli.errors import SimulationError
from hesbus_cli.io.schema import Spec
from hesbus_cli.io.specs import Efficiency, Notes, Positive
from hesbus_cli.simulation.planetary_step import ROLES, SPLIT, Controls, PlanetaryStepModel, controls, grid_controls
from hesbus_cli.strategies.dynamic_programming import BIG
from hesbus_cli.strategies.synergy_ecms import ROLE_FALLBACK, share_grid
from hesbus_cli.strategies.synergy_rule_based import KMH, RPM, SynergyRuleBased, SynergyWindowsSpec, check_modes

# fuel energy per unit of stored energy an end level is short of its start: above what making it
# with the engine costs (about 2.5-3), so the optimum ends where it began; no more, since the
# cost-to-go's kink at the start level, interpolated, biases the optimum by about the price
END_PRICE = 5.0
# where no candidate can follow the trace from a state (the bus is slower than the trace asks:
# the run's forward check lowers its speed there), the sweep takes parallel mode 1's candidates
# as if the engine could give the rest, each at this much more fuel [kg], so that a state from
# which some candidate can follow is preferred
FALLBACK_KG = 1e-3
# an optimum above this [kg] leans, however little, on states no sequence can leave (BIG times a
# small interpolation weight): no feasible plan on this grid
UNREACHABLE_KG = 1e6


class SynergyDynamicProgrammingSpec(SynergyWindowsSpec):
    """The fuel optimum over the whole cycle (dynamic programming) for the hydraulic/electric
    synergy bus: SOC × accumulator pressure; braking and standing as the rule-based strategy."""

    type: Literal["synergy_dynamic_programming"]
    soc_grid: int = Field(default=81, ge=3, le=801, description="SOC levels on the grid")
    soc_half_width: float = Field(default=0.08, gt=0, le=0.5,
                                  description="the SOC grid spans the start SOC ± this (above machine_off_below_soc)")
    pressure_grid: int = Field(default=30, ge=3, le=801, description="accumulator levels on the grid (evenly in "
                                                                      "pressure)")
    pressure_half_width_bar: Optional[Positive] = Field(
        default=None, description="the pressure grid spans the start ± this (within the precharge .. p_h); "
                                  "omitted: the whole range")
    torque_candidates: int = Field(default=7, ge=2, le=40, description="shares weighed per machine and mode")
    split_candidates: int = Field(default=10, ge=2, le=40, description="engine speeds of the split, idle to top "
                                  "speed (each a state of the engine in the sweep)")
    start_pressure_bar: Optional[Positive] = Field(
        default=None, description="where a search for the accumulator's cyclic steady state starts "
                                  "(simulate); omitted: p_h")
    equivalent_fuel_conversion_efficiency: Efficiency
    notes: Notes = None


@dataclass(frozen=True)
class SynergyDynamicProgramming(SynergyRuleBased):
    """The rule-based strategy's braking and standing; its traction the Bellman choice of a
    backward sweep over SOC × gas volume × the engine's state.  The traction bands' fields
    (v1, v2, hysteresis, dwell) are unused."""

    type: ClassVar[str] = "synergy_dynamic_programming"
    Spec: ClassVar[type] = SynergyDynamicProgrammingSpec
    needs_step_model: ClassVar[bool] = True      # its traction weighs candidates (``planetary_step``)

    soc_grid: int = 81
    soc_band: float = 0.08
    pressure_grid: int = 30
    pressure_band: float | None = None        # Pa; None: precharge .. p_h
    torque_candidates: int = 7
    split_candidates: int = 10
    start_pressure: float | None = None       # Pa
    graph: object = field(default=None, repr=False, compare=False)
    model: object = field(default=None, repr=False, compare=False)      # prepare's step model
    plan: object = field(default=None, repr=False, compare=False)       # prepare's ``SynergyPlan``
    plans: dict = field(default_factory=dict, repr=False, compare=False)  # sweeps done, by cycle and start

    @classmethod
    def build(cls, spec: SynergyDynamicProgrammingSpec, graph, doc) -> "SynergyDynamicProgramming":
        check_modes(spec, graph, doc, "synergy_dynamic_programming")
        p_h = spec.pump_motor_regeneration_off_above_bar
        if spec.start_pressure_bar is not None and not (spec.pump_motor_off_below_bar <= spec.start_pressure_bar <= p_h):
            raise doc.error(["strategy", "start_pressure_bar"], f"must lie between pump_motor_off_below_bar and "
                            f"pump_motor_regeneration_off_above_bar ({spec.pump_motor_off_below_bar:g} .. {p_h:g} "
                            f"bar), not {spec.start_pressure_bar:g}")
        return cls(modes={k: v for k, v in spec.modes.model_dump().items() if v is not None},
                   v1=0.0, v2=0.0, hysteresis=0.0, min_dwell_s=0.0,
                   v_regen_1=spec.regeneration_1_above_kmh * KMH, regen_min_speed=spec.regeneration_min_speed_kmh * KMH,
                   p1=spec.pump_motor_off_below_bar * 1e5, p_h=p_h * 1e5,
                   soc_off=spec.machine_off_below_soc, soc_full=spec.regeneration_off_above_soc,
                   parking_charge_below=None if spec.parking_charge_below_bar is None
                   else spec.parking_charge_below_bar * 1e5,
                   parking_engine_speed=spec.parking_engine_speed_rpm * RPM,
                   equivalent_fuel_conversion_efficiency=spec.equivalent_fuel_conversion_efficiency,
                   balance=None, soc_grid=spec.soc_grid, soc_band=spec.soc_half_width,
                   pressure_grid=spec.pressure_grid,
                   pressure_band=None if spec.pressure_half_width_bar is None else spec.pressure_half_width_bar * 1e5,
                   torque_candidates=spec.torque_candidates, split_candidates=spec.split_candidates,
                   start_pressure=None if spec.start_pressure_bar is None else spec.start_pressure_bar * 1e5,
                   graph=graph)

    def with_threshold(self, name, value):
        raise KeyError(name)      # its optimum ends where it began: no threshold to search

    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: ``start_pressure``
        (p_h where omitted: where the rule-based run and the ECMS are in steady state on the
        CCBC).  The optimum ends where it starts, so the search's first run holds."""
        return self.start_pressure if self.start_pressure is not None else self.p_h

    def storages(self) -> tuple[str, str]:
        """(the battery's name, the accumulator's name)."""
        g = self.graph
        mg = next(c for c in g.components.values() if c.__class__.__name__ == "ElectricMachine")
        pm = next(c for c in g.components.values() if c.__class__.__name__ == "PumpMotor")
        return mg.storage, pm.storage

    def prepare(self, cycle, initial_levels: dict | None = None) -> "SynergyDynamicProgramming":
        """The backward sweep over ``cycle`` from the storages' initial levels (the vehicle's
        unless ``initial_levels`` names them); the strategy that replays it.  A sweep done
        before for the same cycle and start is taken again."""
        b, a = self.storages()
        levels = initial_levels or {}
        soc0 = float(levels.get(b, self.graph.initial_levels[b]))
        p0 = float(levels.get(a, self.graph.initial_levels[a]))
        model = self.model if self.model is not None else PlanetaryStepModel(self.graph, self)
        key = (cycle.name, len(cycle.time_s), float(np.sum(cycle.speed_mps)), float(np.sum(cycle.time_s)), soc0, p0,
               self.soc_grid, self.soc_band, self.pressure_grid, self.pressure_band, self.torque_candidates,
               self.split_candidates)
        plan = self.plans.get(key)
        if plan is None:
            plan = backward_sweep(replace(self, model=model), cycle, soc0, p0)
            own = self.graph.strategy
            if plan.fuel_kg >= UNREACHABLE_KG and type(own) is SynergyRuleBased:
                # the cycle asks more than the bus gives somewhere (no control follows its trace
                # there): planned on the speed the bus's own rule-based run follows (its forward
                # check's), as ``hesbus optimize`` plans; the replay's forward check lowers the
                # speed where the cycle's asks too much
                from hesbus_cli.simulation.engine import simulate
                from hesbus_cli.simulation.powertrains import powertrain_of

                r = simulate(powertrain_of(self.graph).start(cycle, own, {b: soc0, a: p0}))
                if r.corrected_steps > 0:
                    plan = backward_sweep(replace(self, model=model), replace(cycle, speed_mps=r.achieved_speed.copy()),
                                          soc0, p0)
            self.plans.clear()          # one sweep kept: a search moves the start, each is large
            self.plans[key] = plan
        if plan.fuel_kg >= UNREACHABLE_KG:
            raise SimulationError(f"{self.graph.name} on {cycle.name}: from SOC {soc0:.3f} and {p0 / 1e5:.1f} bar no "
                                  "sequence of controls follows the cycle within the storages' windows on a grid of "
                                  f"{self.soc_grid} SOC x {self.pressure_grid} pressure levels (on a coarse grid "
                                  "the interpolation next to the states a launch cannot leave makes every path "
                                  "infeasible: give more levels)")
        return replace(self, model=model, plan=plan)

    # ------------------------------------------------------------------ what the runs ask
    def traction_roles(self, speed: float, dt: float, band_state: tuple):
        """Where no candidate is feasible: parallel mode 1 with every source, then parallel
        mode 2, then the split (as the ECMS)."""
        return ROLE_FALLBACK, band_state

    def choose_traction(self, k: int, dem, dt: float, soc: float, v_gas: float, before: tuple):
        """The Bellman choice at the run's own state: fuel now plus the cost-to-go after."""
        m, plan = self.model, self.plan
        was_on, w_e_before, mode_before = before
        c = interval_candidates(m, self, dem, dt, plan.socs, plan.gas_volumes)
        if not len(c):
            return None
        kind = "off" if not was_on else ("split" if mode_before == m.reports["power_split"].name else "running")
        fuel, out = step_cost(m, self, c, dem, soc, v_gas, dt, kind, w_e_before)
        ok = out["ok"] & allowed(self, m, c, soc, v_gas, out["soc"])
        if not ok.any():
            return None
        e = next_engine_state(m, c, out["engine_on"], plan.split_speeds)
        cost = fuel + plan.cost_to_go(k + 1, out["soc"], out["gas_volume"], e)
        cost = np.where(ok, cost, np.inf)
        if cost.min() >= 0.5 * BIG:
            # every candidate leaves the grid (a run from off it): back towards it, the energy
            # beyond the grid's edge priced as the end's shortfall
            cost = np.where(ok, fuel + plan.clamped_cost_to_go(
                k + 1, out["soc"], out["gas_volume"], e, m), np.inf)
        return c.at(int(np.argmin(cost)))


    def parking_battery_torque(self, k: int, soc: float, v_gas: float, dt: float, before: tuple):
        """Standing (the accumulator's parking charge not wanted): the Bellman choice between the
        engine stopped (or as the rules leave it) and charging the battery at each candidate
        torque (``standing_charge``): fuel now plus the cost-to-go after."""
        m, plan = self.model, self.plan
        standing = (0.0, 0.0, 0.0, 0.0, 0.0)
        charge = standing_charge(m, self, standing, dt, np.array([soc]), np.array([v_gas]))
        if charge is None:
            return None
        was_on, w_before, _ = before
        torques, free = charge[0][0, 0], bool(charge[1][0, 0, 0])
        if not free or torques[-1] <= 0.0:
            return None
        out = m.parking_battery(self, torques, soc, v_gas, dt, was_on, w_before)
        val = np.where(out["ok"], out["fuel_rate"] * dt + plan.cost_to_go(k + 1, out["soc"], out["gas_volume"], 1),
                       np.inf)
        rest = m.coast(self, standing, np.array(soc), np.array(v_gas), dt, was_on, w_before)
        stay = float(rest["fuel_rate"] * dt + plan.cost_to_go(k + 1, rest["soc"], rest["gas_volume"],
                                                              np.where(rest["engine_on"], 1, 0)))
        j = int(np.argmin(val))
        return float(torques[j]) if val[j] < min(stay, 0.5 * BIG) else None


# ---------------------------------------------------------------------------- the sweep's parts
def interval_candidates(m: PlanetaryStepModel, st, dem, dt: float, socs, gas_volumes) -> Controls:
    """One set of candidate controls of a traction interval for every state of the grid:
    the ECMS's candidates (``SynergyEcms.candidates``) over the widest range of each
    machine's shares the grid's states give (its drive and charge caps at the grid's
    lowest and highest SOC and at four of its accumulator states: the fullest, the fullest
    below p_h where the P/M may still charge, the middle one, the emptiest above p1), and
    the rules' split of parallel mode 1 at each of these states' caps."""
    w_d, al_d, t_road = m.drive_shaft(dem)
    n = st.torque_candidates
    # the fullest accumulator, the fullest below p_h (where the P/M may charge), the middle one and
    # the emptiest above p1 (where the P/M may still drive)
    above_p1 = np.flatnonzero(m.acc.pressure(gas_volumes) > st.p1)
    picks = sorted({0, min(1, len(gas_volumes) - 1), len(gas_volumes) // 2,
                    int(above_p1[-1]) if len(above_p1) else len(gas_volumes) - 1})
    probes = [(float(s), float(gas_volumes[k])) for s in (socs[0], socs[-1]) for k in picks]
    parts = []
    caps_of = {}
    probe_caps = {}
    for role in ("electric", "electric_with_engine", "direct"):
        j = ROLES.index(role)
        t_d = t_road + m.j_role[j] * al_d
        key = tuple(float(m.ratio[src][j] * m.mesh[src][j]) for src in ("pump_motor", "motor_generator"))
        if key not in caps_of:
            widest = {}
            for s, v in probes:
                for src, (lo, hi) in m.source_caps(role, dem, s, v, dt).items():
                    a, b = widest.get(src, (0.0, 0.0))
                    widest[src] = (min(a, lo), max(b, hi))
            caps_of[key] = widest
            probe_caps[key] = [m.source_caps(role, dem, s, v, dt) for s, v in probes]
        caps = caps_of[key]
        pm_lo, pm_hi = caps.get("pump_motor", (0.0, 0.0))
        mg_lo, mg_hi = caps.get("motor_generator", (0.0, 0.0))
        if m.engine_drive_cap(role, dem) + pm_hi + mg_hi < t_d * (1 - 1e-9) - 1e-6:
            continue      # the mode cannot give the demand whatever its split
        if role == "electric":
            pm = share_grid(0.0, min(pm_hi, t_d), n)
            parts.append(controls(role, pm, t_d - pm))
        elif role == "electric_with_engine":
            parts.append(grid_controls(role, share_grid(pm_lo, min(pm_hi, t_d), n), share_grid(mg_lo, mg_hi, n)))
            # the rules' split (the P/M first, then the M/G, the engine the rest) at each probe's caps
            rules = set()
            for pc in probe_caps[key]:
                p = min(pc.get("pump_motor", (0.0, 0.0))[1], t_d)
                rules.add((p, min(pc.get("motor_generator", (0.0, 0.0))[1], t_d - p)))
            for p, g in sorted(rules):
                parts.append(controls(role, p, g))
        else:
            parts.append(controls(role, 0.0, share_grid(mg_lo, min(mg_hi, t_d), n)))
    lo, hi = m.split_speeds(dem)
    split_max = m.engine_peak_torque * m.reports["power_split"].torque_balance["output"]
    speeds = split_speeds(m, st)
    speeds = speeds[(speeds >= lo) & (speeds <= hi)]
    if len(speeds) and t_road + m.j_role[SPLIT] * al_d <= split_max:
        parts.append(controls("power_split", engine_speed=speeds))
    return Controls.join(parts)


def standing_charge(m: PlanetaryStepModel, st, dem, dt: float, socs, gas_volumes):
    """The standing battery charge's candidates of an interval (Section 2.5; the strategy's
    ``parking_battery_charge`` mode) for every grid state: (engine torques, SOC nodes × 1 ×
    ``torque_candidates`` up to what the M/G and the battery take at each SOC; where it may
    charge, SOC nodes × gas nodes × 1: below the strategy's highest SOC and where the
    accumulator's parking charge is not wanted, which the run does first); None where the bus
    does not stand or the strategy names no such mode."""
    if dem[0] > 0 or "parking_battery_charge" not in m.coast_reports:
        return None
    n = st.torque_candidates
    caps = np.array([m.parking_battery_cap(st, float(x), dt) for x in np.atleast_1d(socs)])
    torques = caps[:, None, None] * (np.arange(1, n + 1) / n)[None, None, :]
    free = (socs[:, None, None] < st.soc_full) \
        & ~np.array([st.parking_charge_wanted(float(p)) for p in m.acc.pressure(gas_volumes)])[None, :, None]
    return torques, free


def split_speeds(m: PlanetaryStepModel, st) -> np.ndarray:
    """The power split's engine speeds [rad/s], the same in every interval (idle to the
    engine's top speed): its engine speed is a state of the sweep, since the run counts the
    engine's acceleration from the interval before where that was in the split too."""
    return np.linspace(m.eng.idle_speed, m.eng.speed_max, st.split_candidates)


def next_engine_state(m: PlanetaryStepModel, c: Controls, on, speeds: np.ndarray) -> np.ndarray:
    """The engine's state after each candidate: 0 stopped, 1 running in parallel mode 1 (or the
    parking charge), 2 running in parallel mode 2, 3 + j in the power split at ``speeds[j]``."""
    split = c.role == SPLIT
    j = np.clip(np.searchsorted(speeds, c.engine_speed - 1e-9), 0, len(speeds) - 1)
    return np.where(split, 3 + j, np.where(on, np.where(c.role == ROLES.index("direct"), 2, 1), 0))


def step_cost(m: PlanetaryStepModel, st, c: Controls, dem, soc, v_gas, dt: float, kind: str, w_before):
    """(fuel [kg] the sweep counts for each candidate, the step model's ``traction``) from the
    engine's state before: ``kind`` "off" (a start, cranked from ``w_before``), "running"
    outside the split at ``w_before``, or "split" at ``w_before``.

    The run counts the split's engine acceleration within the split, not the jump of its
    speed where the mode changes (``planetary``); a sweep that knows the engine speed would
    take such jumps up for free (into the split at a high speed, the speed's energy then
    credited as it falls within the split, again and again).  So the sweep counts a jump up
    where the engine enters the split as its acceleration over the interval (the step
    model's, from ``w_before``), and a jump up where it leaves the split as its kinetic
    energy priced as stored energy is in the equivalent fuel (1 / conversion efficiency); a
    jump down is not credited.  The run burns no more than the sweep counts."""
    split = c.role == SPLIT
    if kind == "off":
        out = m.traction(c, dem, soc, v_gas, dt, False, w_before, False)
        return out["fuel_rate"] * dt, out
    if kind == "running":
        out = m.traction(c, dem, soc, v_gas, dt, True, np.minimum(w_before, c.engine_speed), True)
        return out["fuel_rate"] * dt, out
    out = m.traction(c, dem, soc, v_gas, dt, True, w_before, True)
    return out["fuel_rate"] * dt + np.where(split | ~out["engine_on"], 0.0,
                                            exit_jump_kg(m, st, out["engine_speed"], w_before)), out


def exit_jump_kg(m: PlanetaryStepModel, st, w_new, w_split: float):
    """The fuel a jump up of the engine speed out of the split stands for (``step_cost``)."""
    e = 0.5 * m.j_crank * np.maximum(0.0, np.asarray(w_new, dtype=float) ** 2 - w_split ** 2)
    return e / (st.equivalent_fuel_conversion_efficiency * m.lhv)


def subset(c: Controls, mask) -> Controls:
    return Controls(c.role[mask], c.pump_motor_nm[mask], c.motor_generator_nm[mask], c.engine_speed[mask])


def allowed(st, m: PlanetaryStepModel, c: Controls, soc, v_gas, soc_new):
    """The strategy's storage limits on each candidate (the ECMS's): the P/M drives above p1
    and charges below p_h, the M/G drives above its lowest SOC and charges below its
    highest; the split's M/G power, which follows from the engine speed, likewise.  ``soc``
    and ``v_gas`` broadcast against the candidates (the last axis)."""
    role = c.role.astype(int)
    split = role == SPLIT
    pm = np.where(split | (m.ratio["pump_motor"][role] == 0), 0.0, c.pump_motor_nm)
    mg = np.where(split | (m.ratio["motor_generator"][role] == 0), 0.0, c.motor_generator_nm)
    p = m.acc.pressure(np.asarray(v_gas, dtype=float))
    soc = np.asarray(soc, dtype=float)
    ok = ((pm <= 0) | (p > st.p1)) & ((pm >= 0) | (p < st.p_h)) \
        & ((mg <= 0) | (soc > st.soc_off)) & ((mg >= 0) | (soc < st.soc_full))
    return ok & ~(split & (((soc_new < soc) & (soc <= st.soc_off)) | ((soc_new > soc) & (soc >= st.soc_full))))


def _axis(nodes: np.ndarray, x):
    """Where x lies on the increasing ``nodes``: (cell index k, weight w of node k + 1, inside)."""
    span = nodes[-1] - nodes[0]
    k = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    lo, hi = nodes[k], nodes[k + 1]
    w = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    inside = (x >= nodes[0] - 1e-9 * span) & (x <= nodes[-1] + 1e-9 * span)
    return k, w, inside


def bilinear(cost: np.ndarray, socs, gas_volumes, soc_new, v_new, e):
    """The cost-to-go ``cost`` (engine state, SOC, gas volume) at the states after a step,
    bilinear between grid nodes; BIG outside the grid.  ``soc_new``, ``v_new`` and the engine
    state ``e`` (``next_engine_state``) broadcast against each other."""
    ns, nv = len(socs), len(gas_volumes)
    ks, ws, ins = _axis(socs, soc_new)
    kv, wv, inv = _axis(gas_volumes, v_new)
    flat = cost.reshape(-1)
    base = np.asarray(e, dtype=np.int64) * (ns * nv) + ks * nv + kv
    val = (1.0 - ws) * ((1.0 - wv) * flat[base] + wv * flat[base + 1]) \
        + ws * ((1.0 - wv) * flat[base + nv] + wv * flat[base + nv + 1])
    return np.where(ins & inv, val, BIG)


def bilinear_grid(cost: np.ndarray, socs, gas_volumes, soc_new, v_new, e):
    """``bilinear`` for every grid state against every candidate at once, where the SOC after
    depends on the SOC and the candidate only (``soc_new``: SOC nodes × 1 × candidates) and the
    gas volume on the gas volume and the candidate (``v_new``: 1 × gas nodes × candidates), as
    in ``PlanetaryStepModel.traction``: each candidate's interpolation is two sparse matrices,
    P_s J_e P_vᵀ, a batched matrix product instead of four gathers of every state and
    candidate.  Returns SOC nodes × gas nodes × candidates."""
    ns, nv = len(socs), len(gas_volumes)
    s_new, g_new = soc_new[:, 0, :], v_new[0, :, :]
    m, nc = s_new.shape[0], s_new.shape[1]
    ks, ws, ins = _axis(socs, s_new)             # (SOC states, candidates)
    kv, wv, inv = _axis(gas_volumes, g_new)      # (gas states, candidates)
    cols = np.arange(nc)[None, :]
    q = g_new.shape[0]
    p_v = np.zeros((nc, nv, q), dtype=cost.dtype)
    rows = np.arange(q)[:, None]
    p_v[cols, kv, rows] = 1.0 - wv
    p_v[cols, kv + 1, rows] += wv
    # along the SOC: two rows of J_e for each state (whole rows, contiguous), then along the gas
    # volume: the sparse matrix as a product
    j_e = cost[np.asarray(e, dtype=np.int64)]                     # (candidates, SOC nodes, gas nodes)
    c_i, k_t, w_t = np.arange(nc)[:, None], ks.T, ws.T[..., None].astype(cost.dtype)
    rows_s = (1.0 - w_t) * j_e[c_i, k_t] + w_t * j_e[c_i, k_t + 1]    # (candidates, SOC states, gas nodes)
    val = np.matmul(rows_s, p_v)                                   # (candidates, SOC, gas)
    return np.where(ins[:, None, :] & inv[None, :, :], val.transpose(1, 2, 0), BIG)


@dataclass
class SynergyPlan:
    """The backward sweep's result: the grid and the cost-to-go J[i, engine, soc, gas] [kg] from
    interval i on, the engine in interval i - 1 stopped (0), running in parallel mode 1 or
    charging the accumulator standing (1), in parallel mode 2 (2), or in the power split at
    ``split_speeds[j]`` (3 + j)."""

    socs: np.ndarray            # SOC nodes, increasing
    gas_volumes: np.ndarray     # gas-volume nodes [m³], increasing (pressure falling)
    pressures: np.ndarray       # their pressures [Pa]
    cost: np.ndarray            # (intervals + 1, 3 + split speeds, soc nodes, gas nodes), float32; None: not kept
    split_speeds: np.ndarray    # the power split's engine speeds [rad/s]
    soc0: float
    v0: float
    fuel_kg: float              # the optimum from the start (the engine ran "before" interval 0)
    runtime_s: float
    candidates: int             # the most candidates of a traction interval

    def cost_to_go(self, i: int, soc_new, v_new, e):
        """J[i] at the states after a step, for the engine's state in it."""
        return bilinear(self.cost[i], self.socs, self.gas_volumes, soc_new, v_new, e)

    def clamped_cost_to_go(self, i: int, soc_new, v_new, e, m):
        """J[i] at the nearest grid states, plus the stored energy beyond the grid priced at
        ``END_PRICE`` (a run that has left the grid steers back)."""
        s = np.clip(soc_new, self.socs[0], self.socs[-1])
        v = np.clip(v_new, self.gas_volumes[0], self.gas_volumes[-1])
        away = m.battery.energy_j * np.abs(s - soc_new) \
            + np.abs(m.acc.stored_energy_array(v) - m.acc.stored_energy_array(v_new))
        return bilinear(self.cost[i], self.socs, self.gas_volumes, s, v, e) + away * END_PRICE / m.lhv


def state_grid(st, m: PlanetaryStepModel, soc0: float, p0: float) -> tuple:
    """(SOC nodes, gas-volume nodes increasing, their pressures): the SOC over soc0 ± the band
    within the battery's window and above the SOC the M/G stops driving at (where the run
    would idle the engine for the accessories), the pressure evenly from the precharge
    (or p0 − band) to p_h (or p0 + band); the start a node of each."""
    b, acc = m.battery, m.acc
    lo = max(soc0 - st.soc_band, st.soc_off + 1e-3, b.soc_min)
    hi = min(soc0 + st.soc_band, b.soc_max)
    socs = np.linspace(lo, hi, st.soc_grid)
    socs[int(np.argmin(np.abs(socs - soc0)))] = soc0
    p_lo, p_hi = acc.min_pressure * (1 + 1e-9), st.p_h
    if st.pressure_band is not None:
        p_lo, p_hi = max(p_lo, p0 - st.pressure_band), min(p_hi, p0 + st.pressure_band)
    ps = np.linspace(p_lo, p_hi, st.pressure_grid)
    ps[int(np.argmin(np.abs(ps - p0)))] = p0
    ps = np.unique(ps)[::-1]                          # gas volume increasing
    vs = np.array([acc.gas_volume(float(p)) for p in ps])
    return np.unique(socs), vs, ps


def trace(st, cycle) -> tuple:
    """Each interval's wheel demand (``planetary.DEMAND_KEYS``) on the cycle's trace, as the
    run computes it before its loop, and the intervals' lengths."""
    from hesbus_cli.simulation.planetary import PlanetaryRun

    r = PlanetaryRun(st.graph, cycle, strategy=st)
    r._precompute(0, r.n)
    return list(zip(*r.demand)), r.dt


def backward_sweep(st: SynergyDynamicProgramming, cycle, soc0: float, p0: float, keep: bool = True) -> SynergyPlan:
    """The cost-to-go of every interval of ``cycle`` on the SOC × gas-volume grid × the engine's
    state, backwards (``keep``: every interval's, for a run to replay; else the optimum only)."""
    t0 = time.perf_counter()
    m = st.model
    dem, dts = trace(st, cycle)
    socs, vs, ps = state_grid(st, m, soc0, p0)
    speeds = split_speeds(m, st)
    v0 = m.acc.gas_volume(p0)
    ns, nv, n, ne = len(socs), len(vs), len(dts), 3 + len(speeds)
    S2, V2 = socs[:, None], vs[None, :]
    S3, V3 = socs[:, None, None], vs[None, :, None]
    # the end: each storage's energy short of its start, priced (cyclic on both)
    e_b = m.battery.energy_j * np.maximum(0.0, soc0 - socs)
    e_a = np.maximum(0.0, m.acc.stored_energy(v0) - m.acc.stored_energy_array(vs))
    kept = np.empty((n + 1, ne, ns, nv), dtype=np.float32) if keep else None
    # single precision on the grid (a cost-to-go of about a kilogram to 1e-7 of it): half the
    # memory traffic of the interpolation, which is most of the sweep's time
    nxt = np.empty((ne, ns, nv), dtype=np.float32)
    nxt[:] = (e_b[:, None] + e_a[None, :]) * END_PRICE / m.lhv
    if keep:
        kept[n] = nxt
    traction = [d[0] > 0 and d[2] > 0 for d in dem]
    # the engine's speed in each interval where it does not run (a dragged engine's, from which
    # a start in the next interval cranks), and where it runs in parallel mode 1 (or charges
    # the accumulator standing) and in parallel mode 2: the rules and the trace decide them
    w_off = [0.0 if traction[i] else float(np.max(m.coast(st, dem[i], socs[:1], vs[-1:], dts[i])["engine_speed"]))
             for i in range(n)]
    idle = m.eng.idle_speed
    run_speed = {}
    for state, role in ((1, "electric_with_engine"), (2, "direct")):
        r_e = m.ratio["engine"][ROLES.index(role)]
        run_speed[state] = [max(r_e * m.drive_shaft(d)[0], idle) if d[0] > 0 else st.parking_engine_speed
                            for d in dem]
    most = 0
    charges = {}         # the standing battery charge's candidates, by interval length
    standing = {}        # and its step, by (interval length, engine running before, its speed)

    ewe = ROLES.index("electric_with_engine")

    def least(c, fuel, out):
        al = allowed(st, m, c, S3, V3, out["soc"])
        ok = out["ok"] & al
        j = bilinear_grid(nxt, socs, vs, out["soc"], out["gas_volume"], next_engine_state(m, c, out["engine_on"], speeds))
        val = np.asarray(fuel, dtype=np.float32) + j
        strict = np.where(ok, val, BIG)
        none = ~ok.any(axis=-1)
        if none.any() and (c.role == ewe).any():
            loose = np.where(al & (c.role == ewe) & (j < 0.5 * BIG), val + FALLBACK_KG, BIG)
            strict = np.where(none[..., None], loose, strict)
        return strict

    for i in range(n - 1, -1, -1):
        d, dt = dem[i], float(dts[i])
        cur = np.empty((ne, ns, nv), dtype=np.float32)
        if traction[i]:
            c = interval_candidates(m, st, d, dt, socs, vs)
            most = max(most, len(c))
            if not len(c):
                cur[:] = BIG
            else:
                sp = c.role == SPLIT
                csp, cns = subset(c, sp), subset(c, ~sp)
                fuel, out = step_cost(m, st, c, d, S3, V3, dt, "off", w_off[i - 1] if i > 0 else 0.0)
                cur[0] = np.minimum(least(c, fuel, out).min(axis=-1), BIG)
                # outside the split (running or not), from any running state: no start, and
                # the same whatever the engine's speed before (its inertia turns with the wheels)
                fuel, out = step_cost(m, st, cns, d, S3, V3, dt, "running", idle)
                tot = least(cns, fuel, out)
                on = out["engine_on"]
                w_new = out["engine_speed"]
                best_off = tot[..., ~on].min(axis=-1, initial=BIG)
                groups = [(w, tot[..., on & (w_new == w)].min(axis=-1)) for w in np.unique(w_new[on]).tolist()]
                rest = np.minimum(best_off, np.min([g for _, g in groups], axis=0, initial=BIG))
                # into the split from parallel mode 1 or 2 (its engine accelerating from their
                # speed, a jump down not credited), and within it from each of its speeds: every
                # such start of the split's candidates at once
                into = np.full((ns, nv, 2 + len(speeds)), BIG)
                if len(csp):
                    starts = [np.minimum(run_speed[state][i - 1] if i > 0 else idle, csp.engine_speed)
                              for state in (1, 2)] + [np.full(len(csp), w) for w in speeds.tolist()]
                    reps = len(starts)
                    cb = Controls(*(np.tile(getattr(csp, f), reps) for f in ("role", "pump_motor_nm",
                                                                             "motor_generator_nm", "engine_speed")))
                    out = m.traction(cb, d, S3, V3, dt, True, np.concatenate(starts), True)
                    into = least(cb, out["fuel_rate"] * dt, out).reshape(ns, nv, reps, len(csp)).min(axis=-1)
                cur[1] = np.minimum(np.minimum(rest, into[..., 0]), BIG)
                cur[2] = np.minimum(np.minimum(rest, into[..., 1]), BIG)
                for j, w_split in enumerate(speeds.tolist()):
                    # out of the split, a jump up priced (``step_cost``)
                    best = np.minimum(best_off, into[..., 2 + j])
                    for w, g in groups:
                        best = np.minimum(best, g + float(exit_jump_kg(m, st, w, w_split)))
                    cur[3 + j] = np.minimum(best, BIG)
        else:
            w_before = w_off[i - 1] if i > 0 else 0.0
            charge = None
            if d[0] <= 0:
                if dt not in charges:
                    charges[dt] = standing_charge(m, st, d, dt, socs, vs)
                charge = charges[dt]
            for was in (1, 0):
                out = m.coast(st, d, S2, V2, dt, bool(was), w_before)
                e_next = np.where(out["engine_on"], 1, 0)
                cur[was] = np.minimum(out["fuel_rate"] * dt + bilinear(nxt, socs, vs, out["soc"], out["gas_volume"],
                                                                         e_next), BIG)
                if charge is not None:
                    # or the engine charges the battery standing (running after it: state 1); the
                    # same step wherever the bus stands as long and the engine turned as fast
                    key = (dt, was, w_before)
                    if key not in standing:
                        torques, free = charge
                        c_out = m.parking_battery(st, torques, S3, V3, dt, bool(was), w_before)
                        standing[key] = (c_out["fuel_rate"] * dt, c_out["soc"], c_out["gas_volume"],
                                         c_out["ok"] & free)
                    fuel_c, soc_c, gas_c, ok_c = standing[key]
                    val = np.where(ok_c, fuel_c + bilinear(nxt, socs, vs, soc_c, gas_c, 1), BIG).min(axis=-1)
                    cur[was] = np.minimum(cur[was], val)
                if not out["engine_on"].any() and charge is None:
                    cur[0] = cur[1]
                    break
            cur[2:] = cur[1]
        nxt = cur
        if keep:
            kept[i] = cur
    k_s, k_v = int(np.argmin(np.abs(socs - soc0))), int(np.argmin(np.abs(vs - v0)))
    return SynergyPlan(socs=socs, gas_volumes=vs, pressures=ps, cost=kept, split_speeds=speeds, soc0=soc0, v0=v0,
                       fuel_kg=float(nxt[1, k_s, k_v]), runtime_s=time.perf_counter() - t0, candidates=most)
