"""Adaptive ECMS of the hydraulic/electric synergy bus (two storages, two equivalence factors).

Paganelli et al. (2002); the adaptation by feedback on the storage level after Onori,
Serrao and Rizzoni, *Hybrid Electric Vehicles: Energy Management Strategies* (Springer
2016), ch. 5, here with one factor per storage.  Each traction interval it weighs, on
arrays (``simulation.planetary_step``: the run's own mode kinematics and drives), every
candidate control of Table 1's traction modes

- parallel mode 1 without the engine: the P/M's share, the M/G the rest;
- parallel mode 1 with the engine: the P/M's share × the M/G's share (either may charge
  its storage from the engine), the engine the rest;
- parallel mode 2: the M/G's share (driving or charging), the engine the rest;
- the power split: the engine speed (the M/G's power follows from it)

by

    fuel power + s_b · battery power + s_a · accumulator power,
    s_x = s_x0 + k_x · e_x + k_x,i · ∫ e_x dt,   e_x = (E_x,target − E_x − R_x(v)) / (E_x,high − E_x,low)
    s_b += k_b,st · ∫ e_b,st dt,   e_b,st = (SOC_target − SOC) / window at the last launch from a standstill

the fuel power the engine's fuel rate × its lower heating value, a storage's power the
rate its energy E falls (the battery's open-circuit voltage × charge, the accumulator's
gas energy), R_x(v) what a stop from this speed would return to it, the window its
strategy levels (machine off .. regeneration off), and takes the cheapest.  Each factor's
PI feedback on its own storage holds that storage near its target on every cycle with one
parameter set.  The battery's second integral acts on its level where the bus stands, free
of R's estimate, which on the stop-and-go cycles is off by a steady amount (the CBD's stops
return 72 % of their energy to the battery, R gives the accumulator all it can take first):
without it the SOC at every stop of the CBD sat 0.005-0.01 above the target, with it within
0.005 (measured across parameter sets in ``benchmarks/bench_optimize.py``).  A start's cranking (the M/G
from the battery) and start fuel are spread over ``start_cost_horizon_s`` of running, and
a stop before the horizon is up pays what the running has not yet paid (``StartLedger``):
the price a start is weighed at assumes the engine then runs that long, and an on-period
pays its whole start however short it is.  (With the rest forgiven at a stop, every start
was weighed at a tenth of its cost however soon the engine stopped again: on the CCBC the
ECMS started the engine 43 times, 27 of its runs shorter than the horizon and 10 of 3 s or
less, the DP 17 times.  Seven of the short runs were the split charging the battery at
14-31 kW net at a launch below 12 km/h, stopped as soon as a second's charge had lowered
s_b below 1 / that path's efficiency again; the rest a few seconds of engine between
electric stretches.  A start to about 1400 rpm draws some 16 kJ from the battery, about
1 g of fuel.  With the stop paying the rest: 34 starts, 19.23 -> 19.11 L/100 km.)

Braking, standing and the limits of the storages are the rule-based strategy's
(``synergy_rule_based``: P/M first, then the M/G, then friction; regeneration 1 or 2 by
speed; the parking charge of the accumulator): this class is that strategy with its
traction rules replaced.  Where no candidate is feasible the run falls back to parallel
mode 1 with every source, then parallel mode 2 (``traction_roles``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Annotated, ClassVar, Literal, Optional

import numpy as np
from pydantic import Field

from hesbus_cli.components.electric import MachineLossModel
from hesbus_cli.components.engine import optimal_operating_line
from hesbus_cli.io.schema import Spec
from hesbus_cli.io.specs import Efficiency, NonNegative, Notes, Positive
from hesbus_cli.simulation.planetary_step import ROLES, Controls, PlanetaryStepModel, controls, grid_controls
from hesbus_cli.strategies.ecms import ErrorIntegral
from hesbus_cli.strategies.synergy_rule_based import KMH, RPM, SynergyRuleBased, SynergyWindowsSpec, check_modes

Soc = Annotated[float, Field(ge=0, le=1)]


class SynergyEcmsSpec(SynergyWindowsSpec):
    """Adaptive ECMS of the hydraulic/electric synergy bus: two equivalence factors, each
    with PI feedback on its own storage; braking and standing as the rule-based strategy."""

    type: Literal["synergy_ecms"]
    battery_equivalence_factor: Positive = Field(
        description="s_b0: fuel energy per unit of battery energy at the target (about 1 / (engine x "
                    "M/G path efficiency), 2-4)")
    battery_feedback_gain: NonNegative = Field(
        description="k_b: how much s_b rises per unit of SOC error, the error as a share of the window "
                    "machine_off_below_soc .. regeneration_off_above_soc")
    battery_integral_gain_per_s: NonNegative = Field(
        default=0.0, description="k_b,i: how much s_b rises per second per unit of the SOC error (the error as a "
                                 "share of the window)")
    battery_integral_limit_s: Optional[Positive] = Field(
        default=None, description="anti-windup: each integral of the SOC error (k_b,i's and k_b,st's) is held "
                                  "within plus or minus this [s]; where the bus cannot help draining the battery "
                                  "(a long stretch above what it can drive on the engine alone) an unbounded "
                                  "integral winds up and overcharges the battery long after; omitted: unbounded")
    battery_standstill_integral_gain_per_s: NonNegative = Field(
        default=0.0, description="k_b,st: how much s_b rises per second per unit of the SOC error where the bus "
                                 "stands (taken at each launch from a standstill, held to the next one; the "
                                 "error as a share of the window): the level a cycle ending at a stop ends at")
    target_soc: Optional[Soc] = Field(default=None, description="the SOC the feedback holds; omitted: the "
                                                                 "battery's initial SOC")
    parking_battery_charge_below_soc: Optional[Soc] = Field(
        default=None, description="standing, the engine charges the battery through the mode "
                                  "modes.parking_battery_charge where the SOC is below this (Section 2.5, as "
                                  "parking_charge_below_bar for the accumulator), on up to the target SOC while "
                                  "the bus stands, at the engine torque the ECMS weighs least; omitted: never")
    accumulator_equivalence_factor: Positive = Field(
        description="s_a0: fuel energy per unit of gas energy at the target (about 1 / (engine x P/M "
                    "path efficiency))")
    accumulator_feedback_gain: NonNegative = Field(
        description="k_a: how much s_a rises per unit of energy error, the error as a share of the gas "
                    "energy between pump_motor_off_below_bar and pump_motor_regeneration_off_above_bar")
    accumulator_integral_gain_per_s: NonNegative = 0.0
    target_pressure_bar: Positive = Field(description="the gas pressure the feedback holds")
    stop_return_share: Efficiency = Field(
        default=0.5, description="the share of the bus's kinetic energy a stop returns to the storages (the "
                                 "P/M's accumulator first, up to p_h from the target, the battery the rest): "
                                 "each feedback holds its storage's energy plus what a stop from the present "
                                 "speed would return at its target, so a cycle ending at a stop ends there")
    start_cost_horizon_s: Positive = Field(
        default=10.0, description="a start's cost is spread over this long (how long the engine runs once "
                                  "started): weighed in one step it would keep a stopped engine off too long; "
                                  "a stop before the horizon is up pays what the running has not yet paid")
    torque_candidates: int = Field(default=9, ge=3, le=60, description="shares weighed per machine and mode")
    split_candidates: int = Field(default=16, ge=3, le=100, description="engine speeds weighed in the split")
    equivalent_fuel_conversion_efficiency: Efficiency
    notes: Notes = None


ROLE_FALLBACK = ("electric_with_engine", "direct", "power_split")


@dataclass(frozen=True)
class SynergyEcms(SynergyRuleBased):
    """The rule-based strategy's braking and standing, its traction weighed (ECMS).  The
    traction bands' fields (v1, v2, hysteresis, dwell) are unused: traction is chosen."""

    type: ClassVar[str] = "synergy_ecms"
    Spec: ClassVar[type] = SynergyEcmsSpec
    needs_step_model: ClassVar[bool] = True      # its traction weighs candidates (``planetary_step``)

    battery_equivalence_factor: float = 2.5
    battery_feedback_gain: float = 0.0
    battery_integral_gain: float = 0.0      # 1/s
    battery_standstill_integral_gain: float = 0.0   # 1/s
    battery_integral_limit: float | None = None     # s: each battery integral held within ± this
    target_soc: float = 0.6
    parking_battery_charge_below: float = 0.0       # SOC
    accumulator_equivalence_factor: float = 2.0
    accumulator_feedback_gain: float = 0.0
    accumulator_integral_gain: float = 0.0  # 1/s
    target_pressure: float = 250e5          # Pa
    stop_return_share: float = 0.5          # of the kinetic energy, returned by a stop
    start_cost_horizon: float = 10.0        # s
    torque_candidates: int = 9
    split_candidates: int = 16
    graph: object = field(default=None, repr=False, compare=False)
    model: object = field(default=None, repr=False, compare=False)          # prepare's step model
    integrals: tuple = field(default=(), repr=False, compare=False)         # prepare's (battery, accumulator, battery at standstill)
    starts: object = field(default=None, repr=False, compare=False)         # prepare's ``StartLedger``
    _memo: dict = field(default_factory=dict, repr=False, compare=False)    # derived once (the OOL)

    @classmethod
    def build(cls, spec: SynergyEcmsSpec, graph, doc) -> "SynergyEcms":
        check_modes(spec, graph, doc, "synergy_ecms")
        where = ["strategy"]
        mg_storage = next(c.storage for c in graph.components.values() if c.__class__.__name__ == "ElectricMachine")
        target_soc = spec.target_soc if spec.target_soc is not None else graph.initial_levels[mg_storage]
        if not (spec.machine_off_below_soc <= target_soc <= spec.regeneration_off_above_soc):
            raise doc.error(where + ["target_soc"], f"the target SOC must lie between machine_off_below_soc and "
                            f"regeneration_off_above_soc ({spec.machine_off_below_soc:g} .. "
                            f"{spec.regeneration_off_above_soc:g}), not {target_soc:g}")
        if not (spec.pump_motor_off_below_bar <= spec.target_pressure_bar <= spec.pump_motor_regeneration_off_above_bar):
            raise doc.error(where + ["target_pressure_bar"], f"the target pressure must lie between "
                            f"pump_motor_off_below_bar and pump_motor_regeneration_off_above_bar "
                            f"({spec.pump_motor_off_below_bar:g} .. {spec.pump_motor_regeneration_off_above_bar:g} "
                            f"bar), not {spec.target_pressure_bar:g}")
        return cls(modes={k: v for k, v in spec.modes.model_dump().items() if v is not None},
                   v1=0.0, v2=0.0, hysteresis=0.0, min_dwell_s=0.0,
                   v_regen_1=spec.regeneration_1_above_kmh * KMH, regen_min_speed=spec.regeneration_min_speed_kmh * KMH,
                   p1=spec.pump_motor_off_below_bar * 1e5, p_h=spec.pump_motor_regeneration_off_above_bar * 1e5,
                   soc_off=spec.machine_off_below_soc, soc_full=spec.regeneration_off_above_soc,
                   parking_charge_below=None if spec.parking_charge_below_bar is None
                   else spec.parking_charge_below_bar * 1e5,
                   parking_engine_speed=spec.parking_engine_speed_rpm * RPM,
                   equivalent_fuel_conversion_efficiency=spec.equivalent_fuel_conversion_efficiency,
                   balance=None,
                   battery_equivalence_factor=spec.battery_equivalence_factor,
                   battery_feedback_gain=spec.battery_feedback_gain,
                   battery_integral_gain=spec.battery_integral_gain_per_s,
                   battery_standstill_integral_gain=spec.battery_standstill_integral_gain_per_s,
                   battery_integral_limit=spec.battery_integral_limit_s,
                   target_soc=target_soc,
                   parking_battery_charge_below=spec.parking_battery_charge_below_soc or 0.0,
                   accumulator_equivalence_factor=spec.accumulator_equivalence_factor,
                   accumulator_feedback_gain=spec.accumulator_feedback_gain,
                   accumulator_integral_gain=spec.accumulator_integral_gain_per_s,
                   target_pressure=spec.target_pressure_bar * 1e5, start_cost_horizon=spec.start_cost_horizon_s,
                   stop_return_share=spec.stop_return_share,
                   torque_candidates=spec.torque_candidates, split_candidates=spec.split_candidates, graph=graph)

    def with_threshold(self, name, value):
        raise KeyError(name)      # it holds its storages by feedback: no threshold to search

    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: the target the
        feedback holds (a run from it ends near it)."""
        return self.target_pressure

    def prepare(self, cycle, initial_levels: dict | None = None) -> "SynergyEcms":
        """The step model, and a fresh integral of each feedback's error over this run."""
        model = self.model if self.model is not None else PlanetaryStepModel(self.graph, self)
        return replace(self, model=model, integrals=(ErrorIntegral(cycle.time_s, limit=self.battery_integral_limit),
                                                     ErrorIntegral(cycle.time_s),
                                                     ErrorIntegral(cycle.time_s, cycle.speed_mps,
                                                                   limit=self.battery_integral_limit)),
                       starts=StartLedger(cycle.time_s))

    # ------------------------------------------------------------------ what the runs ask
    def traction_roles(self, speed: float, dt: float, band_state: tuple):
        """Where no weighed candidate is feasible: parallel mode 1 with every source, then
        parallel mode 2, then the split (the rules' sources in their order)."""
        return ROLE_FALLBACK, band_state

    def equivalence(self, soc: float, v_gas: float, speed: float = 0.0, i: int | None = None,
                    record: bool = True) -> tuple[float, float]:
        """(s_b, s_a) with this SOC and gas volume at this speed [m/s] at the start of interval i
        (never below 0).  What a stop from this speed returns (``stop_return_share`` of the
        kinetic energy, the accumulator first up to p_h from its target) counts as stored.
        ``record``: interval i is a traction interval, whose errors the integrals take (a
        standing interval's decision only reads them)."""
        m = self.model
        b, acc = m.battery, m.acc
        e_lo, e_hi = acc.stored_energy(acc.gas_volume(self.p1)), acc.stored_energy(acc.gas_volume(self.p_h))
        e_target = acc.stored_energy(acc.gas_volume(self.target_pressure))
        coming = self.stop_return_share * 0.5 * m.graph.chassis.mass_kg * speed * speed
        coming_a = min(coming, e_hi - e_target)
        coming_b = coming - coming_a
        e_b = (b.energy_j * (self.target_soc - soc) - coming_b) / (b.energy_j * (self.soc_full - self.soc_off))
        e_a = (e_target - acc.stored_energy(v_gas) - coming_a) / (e_hi - e_lo)
        s_b = self.battery_equivalence_factor + self.battery_feedback_gain * e_b
        s_a = self.accumulator_equivalence_factor + self.accumulator_feedback_gain * e_a
        if self.integrals and i is not None and not record:
            s_b += self.battery_integral_gain * self.integrals[0].peek(i) \
                + self.battery_standstill_integral_gain * self.integrals[2].peek(i)
            s_a += self.accumulator_integral_gain * self.integrals[1].peek(i)
        elif self.integrals and i is not None:
            if self.battery_integral_gain > 0:
                s_b += self.battery_integral_gain * self.integrals[0].at(i, e_b)
            if self.battery_standstill_integral_gain > 0:
                # where the bus stands the SOC error is the bare one (nothing is yet to come back)
                s_b += self.battery_standstill_integral_gain * self.integrals[2].at_standstill(
                    i, (self.target_soc - soc) / (self.soc_full - self.soc_off))
            if self.accumulator_integral_gain > 0:
                s_a += self.accumulator_integral_gain * self.integrals[1].at(i, e_a)
        return max(0.0, s_b), max(0.0, s_a)

    def candidates(self, dem, soc: float, v_gas: float, dt: float) -> Controls:
        """Every role's candidate splits at this interval, within each machine's range (its
        drive and charge caps) and the strategy's storage limits."""
        m = self.model
        w_d, al_d, t_road = m.drive_shaft(dem)
        n = self.torque_candidates
        parts = []
        for role, t_d, pm_lo, pm_hi, mg_lo, mg_hi in self._role_ranges(dem, soc, v_gas, dt):
            if role == "electric":
                pm = share_grid(0.0, min(pm_hi, t_d), n)
                parts.append(controls(role, pm, t_d - pm))
            elif role == "electric_with_engine":
                pm = share_grid(pm_lo, min(pm_hi, t_d), n)
                mg = share_grid(mg_lo, mg_hi, n)
                parts.append(grid_controls(role, pm, mg))
                # the rules' split: the P/M first, then the M/G, the engine the rest
                p = min(pm_hi, t_d)
                parts.append(controls(role, p, min(mg_hi, t_d - p)))
            else:
                parts.append(controls(role, 0.0, share_grid(mg_lo, min(mg_hi, t_d), n)))
        lo, hi = m.split_speeds(dem)
        split_max = m.engine_peak_torque * m.reports["power_split"].torque_balance["output"]
        if hi > lo and t_road + m.j_role[ROLES.index("power_split")] * al_d <= split_max:
            speeds = np.append(np.linspace(lo, hi, self.split_candidates), min(hi, max(lo, m.split_zero_speed(dem))))
            parts.append(controls("power_split", engine_speed=speeds))
        return Controls.join(parts)

    def _role_ranges(self, dem, soc: float, v_gas: float, dt: float):
        """The one-degree-of-freedom roles whose sources together can give this interval's
        demand whatever their split (in the order ``candidates`` weighs them), each as (role,
        its drive-shaft torque demand, the P/M's and the M/G's drive-shaft torque ranges within
        their drive and charge caps and the strategy's storage limits), lazily."""
        m = self.model
        w_d, al_d, t_road = m.drive_shaft(dem)
        pressure = m.acc.pressure(v_gas)
        caps_of = {}          # modes that couple the machines alike (ratio and meshes) have the same caps
        for role in ("electric", "electric_with_engine", "direct"):
            j = ROLES.index(role)
            t_d = t_road + m.j_role[j] * al_d
            key = tuple((float(m.ratio[src][j]), float(m.mesh[src][j])) for src in ("pump_motor", "motor_generator"))
            if key not in caps_of:
                caps_of[key] = m.source_caps(role, dem, soc, v_gas, dt)
            caps = caps_of[key]
            pm_lo, pm_hi = caps.get("pump_motor", (0.0, 0.0))
            mg_lo, mg_hi = caps.get("motor_generator", (0.0, 0.0))
            if not self.may_drive("pump_motor", pressure):
                pm_hi = 0.0
            if not self.may_drive("motor_generator", soc):
                mg_hi = 0.0
            if not self.may_regenerate("pump_motor", pressure):
                pm_lo = 0.0
            if not self.may_regenerate("motor_generator", soc):
                mg_lo = 0.0
            if m.engine_drive_cap(role, dem) + pm_hi + mg_hi < t_d * (1 - 1e-9) - 1e-6:
                continue      # the mode cannot give the demand whatever its split
            yield role, t_d, pm_lo, pm_hi, mg_lo, mg_hi

    def traction_possible(self, k: int, dems: list, dt: float, soc: float, v_gas: float, before: tuple):
        """For each of several wheel demands of interval k (``dems``: the forward check's
        candidate end speeds, ``planetary.DEMAND_KEYS`` each) from this state, whether the
        run's step may deliver it: a necessary condition, cheap beside weighing the
        candidates.  False only where no path of the step can deliver it: no candidate
        this strategy would weigh (``candidates``: a one-degree-of-freedom role whose
        sources together can give the demand, or a split speed) and no fallback role
        (``traction_roles``: parallel mode 1 and 2 within the same caps, the rules' split at
        its minimum-BSFC or zero-M/G-power speed) could: every such path needs a role that
        ``_role_ranges`` gives, or a split speed among those at which the engine's full
        load, the M/G's envelope and the battery's discharge limit hold the torque balance
        (``planetary._split_traction``'s operating point, with a margin for rounding).
        A demand that is no traction (standing, braking) is always possible.

        An indexable, judged on first use (``forward_check.highest_first`` asks from the top
        down): the split's speeds, and bounds of the roles' caps (the engine's full load, the
        M/G's envelope and, for a machine whose losses are not negative, the battery's
        discharge power over its speed, the P/M's motoring limit), on arrays for every demand
        at once; the caps themselves one demand at a time, only where those bounds allow it and
        no split speed holds.  ``planetary.PlanetaryRun.feasible_at`` then runs the step only
        where this says it may: the same answer as running it at every candidate, the step
        weighing every candidate control, at a fraction of the work."""
        m = self.model
        eng, mg = m.eng, m.mg
        rep = m.reports["power_split"]
        a_mg, b_mg = rep.speed_relations[mg.name]
        out_ratio = rep.torque_balance["output"]
        j_a, j_b, j_c = m.split_inertia
        d = np.asarray(dems, dtype=float).reshape(len(dems), -1)
        vm, acc, t_w = d[:, 0], d[:, 1], d[:, 2]
        traction = (vm > 0) & (t_w > 0)
        w_d = vm / m.r * m.i_fd
        al_d = acc / m.r * m.i_fd
        t_road = t_w / (m.i_fd * m.eta_fd)
        t_d = t_road + m.j_role[ROLES.index("power_split")] * al_d
        # the split's speeds: the rules' (minimum-BSFC line, at least the M/G's standstill) and
        # the M/G's standstill, and this strategy's where it weighs the split
        idle, top = eng.idle_speed, eng.speed_max
        w_zero = np.minimum(top, np.maximum(idle, -a_mg * w_d / b_mg))
        w_rule = np.minimum(top, np.maximum(np.maximum(idle, np.interp(t_d / out_ratio, *self._ool())), w_zero))
        w_max = mg.model.max_speed
        b1, b2 = (w_max - a_mg * w_d) / b_mg, (-w_max - a_mg * w_d) / b_mg
        lo, hi = np.maximum(idle, np.minimum(b1, b2)), np.minimum(top, np.maximum(b1, b2))
        weighed = (hi > lo) & (t_d <= m.engine_peak_torque * out_ratio)
        n = self.split_candidates
        ecms = lo[:, None] + (hi - lo)[:, None] * (np.arange(n) / (n - 1))[None, :]
        speeds = np.column_stack([w_zero, w_rule, ecms, np.minimum(hi, np.maximum(lo, w_zero))])
        use = np.ones(speeds.shape, dtype=bool)
        use[:, 2:] = weighed[:, None]
        speeds = np.where(use, speeds, idle)
        split_before = before[2] == rep.name
        al_e = (speeds - before[1]) / dt if split_before else 0.0
        q_d, q_e = j_a * al_d[:, None] + j_b * al_e, j_b * al_d[:, None] + j_c * al_e
        t_sun = (t_d[:, None] + q_d) / a_mg
        t_e = q_e - b_mg * t_sun
        w_sun = a_mg * w_d[:, None] + b_mg * speeds
        t_e = t_e + rep.split_mesh_loss(t_e, w_d[:, None], speeds) / speeds
        p_member = t_sun * w_sun
        p_shaft = np.where(p_member > 0, p_member / m.eta_mg, p_member * m.eta_mg)
        aw = np.abs(w_sun)
        turning = aw > 1e-3
        p_el = mg.electric_power_array(aw, np.where(turning, p_shaft / np.where(turning, aw, 1.0), 0.0))
        p_dis = m.battery.power_limits(soc, dt)[0]
        t_max, t_env = eng.max_torque(speeds), mg.max_torque_array(aw)
        margin = 1e-6
        held = use & (t_e <= t_max + np.abs(t_max) * margin + 1e-3) \
            & (np.abs(t_sun) <= t_env + np.abs(t_env) * margin + 1e-3) \
            & (~turning | (p_el <= p_dis + (abs(p_dis) + np.abs(p_el)) * margin + 1.0))
        split = (~traction | held.any(axis=1)).tolist()
        # the one-degree-of-freedom roles, first within bounds of the caps on arrays (the engine's
        # full load, the M/G's envelope, the P/M's motoring limit at the gas pressure: each cap
        # is at most its bound), then where those allow it by the caps themselves
        pressure = m.acc.pressure(v_gas)
        pm_on = self.may_drive("pump_motor", pressure)
        p_mg = p_dis - m.ele.accessory_power          # the M/G's traction cap: this power at most
        mg_on = self.may_drive("motor_generator", soc) and p_mg > 0
        loose = np.zeros(len(dems), dtype=bool)
        for role in ("electric", "electric_with_engine", "direct"):
            j = ROLES.index(role)
            t_role = t_road + m.j_role[j] * al_d
            cap = np.zeros(len(dems))
            r_e = float(m.ratio["engine"][j])
            if r_e:
                w_in = r_e * w_d
                c = eng.max_torque(np.maximum(w_in, idle))
                if m.clutch_slip is not None:
                    c = np.where(w_in < idle, np.minimum(c, m.clutch_slip), c)
                cap += np.where(w_in > top, 0.0, c * r_e * float(m.mesh["engine"][j]))
            for src, on, eta in (("pump_motor", pm_on, m.eta_pm), ("motor_generator", mg_on, m.eta_mg)):
                ratio = abs(float(m.ratio[src][j]))
                if not ratio or not on:
                    continue
                w_s = ratio * w_d
                if src == "pump_motor":
                    c = m.hyd.torque_range_array(w_s, v_gas)[1]
                else:
                    c = mg.max_torque_array(w_s)
                    if _losses_not_negative(mg):
                        # a machine that loses power draws at least its shaft power
                        with np.errstate(divide="ignore"):
                            c = np.minimum(c, np.where(w_s > 0, p_mg / w_s, np.inf))
                cap += np.maximum(0.0, c * ratio * eta * float(m.mesh[src][j]))
            loose |= cap + np.abs(cap) * margin + 1e-3 >= t_role * (1 - 1e-9) - 1e-6
        loose = loose.tolist()

        def judge(j):
            return split[j] or (loose[j] and next(self._role_ranges(dems[j], soc, v_gas, dt), None) is not None)
        return _Judged(judge, len(dems))

    def _ool(self) -> tuple:
        """The engine's minimum-BSFC line as (torques, speeds), as the run's split reads it."""
        if "ool" not in self._memo:
            _, ool_w, ool_t = optimal_operating_line(self.model.eng)
            self._memo["ool"] = (ool_t, ool_w)
        return self._memo["ool"]

    def choose_traction(self, k: int, dem, dt: float, soc: float, v_gas: float, before: tuple):
        """The candidate control of least fuel power + s_b · battery power + s_a · accumulator
        power (a start's cost spread over the horizon, a stop within the horizon paying the rest
        of the present on-period's start: ``StartLedger``); None where none is feasible."""
        m = self.model
        was_on, w_e_before, mode_before = before
        c = self.candidates(dem, soc, v_gas, dt)
        if not len(c):
            return None
        out = m.traction(c, dem, soc, v_gas, dt, was_on, w_e_before,
                         mode_before == m.reports["power_split"].name)
        s_b, s_a = self.equivalence(soc, v_gas, dem[0], k)
        p_b = m.battery.energy_j * (soc - out["soc"]) / dt
        p_a = (m.acc.stored_energy(v_gas) - m.acc.stored_energy_array(out["gas_volume"])) / dt
        cost = out["fuel_rate"] * m.lhv + s_b * p_b + s_a * p_a
        start_w = np.zeros(len(c))
        if not was_on:
            # a start's cranking energy and fuel, weighed as spread over the horizon
            start_w = s_b * out["crank_power_w"] + m.start_fuel / dt * m.lhv
            cost = cost + np.where(out["starting"], start_w * (dt / self.start_cost_horizon - 1.0), 0.0)
        owed = self.starts.owed(k, was_on, self.start_cost_horizon) if self.starts is not None else 0.0
        if owed > 0.0:
            # stopping within the horizon: the part of the start's cost the running has not yet paid
            # (the start was weighed as if the engine would run the whole horizon)
            cost = cost + np.where(out["engine_on"], 0.0, owed / dt)
        # the split's M/G power follows from the engine speed: within the strategy's SOC window,
        # as the rules' split (``_split_traction``) keeps it
        split = c.role == ROLES.index("power_split")
        ok = out["ok"] & ~(split & (((p_b > 0) & (soc <= self.soc_off)) | ((p_b < 0) & (soc >= self.soc_full))))
        cost = np.where(ok, cost, np.inf)
        j = int(np.argmin(cost))
        if not np.isfinite(cost[j]):
            return None
        if self.starts is not None:
            self.starts.record(k, bool(out["engine_on"][j]), bool(out["starting"][j]), float(start_w[j]) * dt)
        return c.at(j)


    def parking_battery_torque(self, k: int, soc: float, v_gas: float, dt: float, before: tuple):
        """Standing (Section 2.5's battery charge), begun below ``parking_battery_charge_below_soc``
        and kept up to the target SOC: the engine torque of least fuel power + s_b ·
        battery power among ``torque_candidates`` up to what the M/G and the battery take (a
        start's cost spread over the horizon, as in traction), against the engine stopped and
        the battery carrying the accessories; None where stopped costs least, at or above the
        target SOC, where no charge is under way and the SOC is not below the threshold, or where
        the strategy names no such mode.  ``before``: (the engine ran, its speed, the mode) in the
        interval before.  While it charges, the integrals of the SOC error are held at 0."""
        m = self.model
        was_on, w_before, mode_before = before
        rep = m.coast_reports.get("parking_battery_charge")
        if rep is None or soc >= self.target_soc \
                or not (mode_before == rep.name or soc < self.parking_battery_charge_below):
            return None
        cap = m.parking_battery_cap(self, soc, dt)
        if cap <= 0.0:
            return None
        n = self.torque_candidates
        torques = np.array([cap * (j + 1) / n for j in range(n)])
        out = m.parking_battery(self, torques, soc, v_gas, dt, was_on, w_before)
        s_b, _ = self.equivalence(soc, v_gas, 0.0, k, record=False)
        e_b = m.battery.energy_j
        cost = out["fuel_rate"] * m.lhv + s_b * e_b * (soc - out["soc"]) / dt
        if not was_on:
            # a start's cranking energy and fuel, weighed as spread over the horizon
            start_w = s_b * out["crank_power_w"] + m.start_fuel / dt * m.lhv
            cost = cost - start_w * (1.0 - dt / self.start_cost_horizon)
        cost = np.where(out["ok"], cost, np.inf)
        j = int(np.argmin(cost))
        soc_stopped = float(m.ele.apply_array(0.0, 0.0, soc, dt, m.p_acc)[0])
        if not cost[j] < s_b * e_b * (soc - soc_stopped) / dt:
            return None
        if self.integrals:
            # the deficit the integrals remember is being paid directly: kept, it would carry the
            # charging on past the target once the bus drives again
            self.integrals[0].reset(k)
            self.integrals[2].reset(k)
        return float(torques[j])


def _losses_not_negative(machine) -> bool:
    """Whether every loss coefficient of the machine's loss model is at least 0 (it then draws at
    least its shaft power: ``ElectricDrive.traction_cap`` at power P is at most P / ω)."""
    model = machine.model
    if not isinstance(model, MachineLossModel):
        return False
    return min(model.copper_motoring, model.copper_generating, model.load_motoring, model.load_generating,
               model.no_load_linear, model.no_load_quadratic) >= 0 and model.load_knee_speed > 0


class StartLedger:
    """The engine's on-periods as the ECMS chose them, kept by traction interval: for interval
    i whose chosen control runs the engine, the time its on-period began and the cost [J of
    fuel energy] its start was weighed at (in full, before spreading), so that a stop within the
    horizon pays the unpaid rest.  An on-period that began outside the ECMS's choice (the
    engine running at the run's start, a parking charge, a fallback role) owes nothing.  Entering
    interval i discards what later intervals recorded (the forward check runs intervals again),
    as ``ErrorIntegral``, so a run gets the same decisions however often the check goes back."""

    def __init__(self, time_s):
        self.t = np.asarray(time_s, dtype=float).tolist()
        self.since = [None] * len(self.t)     # (start time, start cost) where the engine runs after i
        self.last = -1

    def _enter(self, i: int):
        j = self.last
        while j >= i:
            self.since[j] = None
            j -= 1
        self.last = i

    def owed(self, i: int, was_on: bool, horizon: float) -> float:
        """What stopping in interval i leaves unpaid of the start of the present on-period: its
        cost less what the time run since amortises at cost / horizon (all of it after one
        horizon)."""
        self._enter(i)
        prev = self.since[i - 1] if was_on and i > 0 else None
        if prev is None:
            return 0.0
        t0, cost = prev
        return cost * max(0.0, 1.0 - (self.t[i] - t0) / horizon)

    def record(self, i: int, on: bool, starting: bool, cost: float):
        """Interval i's chosen control: the engine running after it (started in it at ``cost``)."""
        self._enter(i)
        if not on:
            self.since[i] = None
        elif starting:
            self.since[i] = (self.t[i], cost)
        else:
            self.since[i] = self.since[i - 1] if i > 0 else None


class _Judged:
    """A sequence of booleans, each judged on first use."""

    __slots__ = ("judge", "values")

    def __init__(self, judge, n: int):
        self.judge, self.values = judge, [None] * n

    def __len__(self):
        return len(self.values)

    def __getitem__(self, j: int) -> bool:
        v = self.values[j]
        if v is None:
            v = self.values[j] = bool(self.judge(j))
        return v


def share_grid(lo: float, hi: float, n: int) -> np.ndarray:
    """n machine shares from lo to hi, and 0 besides where it lies between."""
    if hi <= lo:
        return np.array([max(lo, min(hi, 0.0))])
    g = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    if lo < 0.0 < hi:
        g.append(0.0)
    return np.array(g)
