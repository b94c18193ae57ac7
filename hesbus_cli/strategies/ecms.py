"""Equivalent consumption minimisation (ECMS), adaptive, for a parallel hybrid.

Paganelli et al. (2002); the adaptation by feedback on the storage level after
Onori, Serrao and Rizzoni, *Hybrid Electric Vehicles: Energy Management
Strategies* (Springer 2016), ch. 5.  Each traction interval it weighs the
candidate machine torques (from the largest generating one, the engine charging
the storage, to the largest driving one; the engine alone; the machine alone; the
engine at full load with the machine giving the rest)
by

    fuel power + s · storage power,
    s = s0 + k · e + k_i · ∫ e dt,   e = (E_target − E − R(v)) / (E_high − E_low)

with the fuel power the engine's fuel rate × its lower heating value and the
storage power the rate at which the storage's energy E falls (a battery's
open-circuit voltage × current; an accumulator's gas energy), and takes the
cheapest.  s0 is the fuel energy a unit of stored energy stands for (about
1 / (engine × path efficiency)); the feedback raises s as the storage falls
below its target and lowers it above, so the same parameters hold the charge on
every cycle without tuning.  The feedback counts R(v), the energy a stop
from the present speed v would return to the storage (after Ambühl and
Guzzella, "Predictive reference signal generator for hybrid electric vehicles",
IEEE Trans. Veh. Technol. 58, 2009): at speed the storage is held lower by what
the next stop brings back, and a cycle, ending at standstill, ends with the
storage near its target.  R(v) is computed once from the bus itself
(``hybrid.braking_returns``: a stop at ``stop_deceleration_mps2`` through the
run's own intervals, the machine's and the storage's limits included), so a
small battery, a power-limited machine or an accumulator each get their own.
What a stop returns also depends on how hard the cycle brakes (a battery's charge
limit binds in a hard stop: the HEV's 10 kWh takes about 100 kW, so a stop at
2 m/s² returns about 0.8 of one at 1.5, a gentle 0.7 m/s² stop about 1.5 times
it), so one R(v) holds no cycle's end to 0.005 SOC.  With
``learned_return_prior_kwh`` the feedback counts ρ R(v) instead, ρ what the run's
own brakings have returned over what R(v) gave them (R(v) counting as that much
energy of stops before the first): the reference is learned from the cycle as it
is driven, the same parameters for every cycle.  The candidates are evaluated as
arrays by the run's own step model (``simulation.parallel_step``), tabulated by
``prepare`` on the cycle's trace: a battery's all at once (``EcmsTable``), an
accumulator's state-free part once and its candidates from each gas volume the run
reaches, one interval alone or, where the volume comes again, a block of the intervals
to come (``AccumulatorTable``), the numbers the step-by-step evaluation gives.  Where the
engine was stopped, an accumulator's start costs are worked out only where they could
change the choice (``_start_cannot_decide``).  Where the feedback keeps no memory of the
run (no integral term, no learned returns: the bundled HHV's), a choice is a function of
the step's inputs and the gas volume alone, and an accumulator's choices are kept for the
strategy's runs of the same trace (``Ecms.kept``): the runs of the search for its cyclic
steady state, each from another start, join where the accumulator first fills (on the
CCBC at interval 530 of 1314) and weigh nothing again from there, each run the same to
the bit as with a strategy of its own.

Braking is as in the rule-based strategy: the machine regenerates as much as it
and its storage take, where that returns energy (above
``regeneration_min_speed_kmh``, below ``regeneration_off_above``), the friction
brake does the rest.  The integral term is kept by interval (``ErrorIntegral``),
so where the forward check runs an interval again it gets the same decision.

A start's cranking and start fuel are weighed spread over ``start_cost_horizon_s`` of
running, and a stop pays nothing of the rest.  The HESV's rule, a stop within the horizon
paying what the running has not yet paid (``synergy_ecms.StartLedger``), was measured here
and not taken: a parallel hybrid's engine stops at every braking and standstill, where no
choice is made and so nothing is charged, and the ledger only kept a started engine running
through low-load driving up to the next braking.  On the CCBC the starts stayed 35 (HEV)
and 31 (HHV), the equivalent fuel rose 21.85 -> 22.01 and 23.13 -> 23.23 L/100 km, and the
HEV held its charge on 15 of the 17 sustaining cycles instead of 17
(``benchmarks/bench_optimize.py``).

A bus whose accumulator would have to power accessories is refused: its engine
can never stop, which this step model does not count.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal, Optional

import numpy as np
from pydantic import Field

from hesbus_cli.io.specs import NonNegative, Positive, StorageThreshold
from hesbus_cli.simulation.hybrid import braking_returns, trace_intervals
from hesbus_cli.simulation.parallel_step import traction_table, window_ok
from hesbus_cli.strategies.parallel_levels import (StorageLevels, WindowSpec, check_level_kind, cheapest,
                                                   refuse_accessories_on_accumulator, the_machine)


STOP_TOP_SPEED_MPS = 130 / 3.6      # the feedback's table of what a stop returns goes up to this speed
CORRECTIONS = 1                     # an accumulator's mean-pressure corrections in the controller's estimate
MAX_CHOICES = 100_000               # an accumulator's choices kept for runs of the same trace (``prepare``)


class EcmsSpec(WindowSpec):
    """Adaptive ECMS of a parallel hybrid: equivalence factor with feedback on the storage level."""

    type: Literal["ecms"]
    equivalence_factor: Positive = Field(
        description="s0: fuel energy per unit of storage energy at the target level (about "
                    "1 / (engine efficiency x path efficiency), 2-4)")
    feedback_gain: NonNegative = Field(
        description="k: how much s rises per unit of level error, the error as a share of the window "
                    "machine_off_below .. regeneration_off_above")
    integral_gain_per_s: NonNegative = Field(
        default=0.0, description="k_i: how much s rises per second the level error lasts (the integral "
                                 "term of a PI feedback: it removes the offset a proportional term leaves)")
    target: Optional[StorageThreshold] = Field(
        default=None, description="the level the feedback holds; omitted: the vehicle's initial level")
    stop_deceleration_mps2: Positive = Field(
        default=1.0, le=5.0,
        description="the deceleration of a typical stop: the feedback holds the storage's energy plus what a "
                    "stop at it from the present speed would return at the target, so the storage is low "
                    "while the bus is fast and ends at the target when it stops")
    learned_return_prior_kwh: Optional[Positive] = Field(
        default=None,
        description="R(v) learned from the run's own stops: the feedback counts rho R(v), rho the energy the "
                    "run's braking has returned over what R(v) gave it (each braking between two traction "
                    "intervals: R at its start speed less R at its end speed), R(v) itself counting as this "
                    "much energy of stops (the prior); a cycle's stops, gentler or harder than "
                    "stop_deceleration_mps2, then teach it what they return. Omitted: R(v) as computed")
    start_cost_horizon_s: Positive = Field(
        default=10.0, description="a start's cost is spread over this long (how long the engine runs once "
                                  "started): weighed in one step it would keep a stopped engine off too long")


@dataclass(frozen=True)
class Ecms(StorageLevels):
    type: ClassVar[str] = "ecms"
    powertrains: ClassVar[tuple] = ("parallel_hybrid",)
    Spec: ClassVar[type] = EcmsSpec
    needs_step_model: ClassVar[bool] = True      # its split weighs candidates (``parallel_step``)

    equivalence_factor: float
    feedback_gain: float
    integral_gain: float
    target: float                     # storage level (SOC [-] or pressure [Pa])
    stop_deceleration: float = 1.0    # m/s²
    start_cost_horizon: float = 10.0  # s
    stop_speeds: tuple = ()           # m/s, and what a stop from each returns to the storage [J]
    stop_returns: tuple = ()
    learned_return_prior: float = 0.0  # J; 0: R(v) as computed, not learned from the run
    energy_target: float = 0.0        # stored energy [J] at the target level
    energy_window: float = 1.0        # stored energy at regeneration_off_above less at machine_off_below [J]
    balance: object = None            # it holds the charge by feedback: nothing to search
    graph: object = field(default=None, repr=False, compare=False)
    table: object = field(default=None, repr=False, compare=False)   # prepare's candidates (a battery)
    integral: object = field(default=None, repr=False, compare=False)  # prepare's ``ErrorIntegral``
    # an accumulator's trace table and its runs' choices, kept for runs of the same cycle (``prepare``)
    kept: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def build(cls, spec: EcmsSpec, graph, doc) -> "Ecms":
        where = ["strategy"]
        machine, kind = the_machine(spec.machine, graph, doc, "ecms")
        refuse_accessories_on_accumulator(kind, graph, doc, "ecms")
        check_level_kind(spec, ("machine_off_below", "regeneration_off_above", "target"), kind, doc)

        def level(th):
            return th.soc if kind == "soc" else th.pressure_bar * 1e5
        lo, hi = level(spec.machine_off_below), level(spec.regeneration_off_above)
        if lo >= hi:
            raise doc.error(where + ["machine_off_below"], "machine_off_below must be below regeneration_off_above")
        target = level(spec.target) if spec.target is not None else graph.initial_levels.get(machine.storage)
        if target is None or not (lo <= target <= hi):
            raise doc.error(where + ["target"], f"the target level must lie between machine_off_below and "
                            f"regeneration_off_above ({_fmt(lo, kind)} .. {_fmt(hi, kind)}), "
                            f"not {_fmt(target, kind) if target is not None else 'missing'}")
        storage = graph.storages[machine.storage]
        energy = (lambda x: storage.energy_j * x) if kind == "soc" else \
            (lambda p: storage.stored_energy(storage.gas_volume(p)))
        strat = cls(machine=spec.machine, equivalence_factor=spec.equivalence_factor,
                   feedback_gain=spec.feedback_gain, integral_gain=spec.integral_gain_per_s, target=target, machine_off_below=lo,
                   regeneration_off_above=hi, regeneration_min_speed=spec.regeneration_min_speed_kmh / 3.6,
                   candidates=spec.candidates,
                   equivalent_fuel_conversion_efficiency=spec.equivalent_fuel_conversion_efficiency,
                   level_kind=kind, stop_deceleration=spec.stop_deceleration_mps2,
                   start_cost_horizon=spec.start_cost_horizon_s,
                   learned_return_prior=(spec.learned_return_prior_kwh or 0.0) * 3.6e6,
                   energy_target=energy(target), energy_window=energy(hi) - energy(lo), graph=graph)
        speeds, returns = braking_returns(graph, strat, spec.stop_deceleration_mps2, STOP_TOP_SPEED_MPS)
        return replace(strat, stop_speeds=tuple(speeds.tolist()), stop_returns=tuple(returns.tolist()))

    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: the target the
        feedback holds (a run from it ends near it)."""
        return self.target if self.level_kind == "pressure" else level

    def prepare(self, cycle, initial_levels: dict | None = None) -> "Ecms":
        """A fresh memory of the feedback (``ErrorIntegral``) over this cycle's run and the
        cycle's trace intervals tabulated: for a battery every interval's candidates at
        once (a battery's outcome of a torque does not depend on its SOC), for an
        accumulator what does not depend on its state, its candidates then evaluated from
        each gas volume the run reaches (``AccumulatorTable``).  Each step weighs
        its row, where the forward check has not changed the interval."""
        integral = ErrorIntegral(cycle.time_s, cycle.speed_mps)
        if self.graph is None:
            return replace(self, integral=integral)
        if self.level_kind == "soc":
            model, pre = trace_intervals(self.graph, cycle, self)
            return replace(self, table=EcmsTable(model, pre, self.candidates, self.start_cost_horizon),
                           integral=integral)
        return replace(self, table=self._accumulator_table(cycle), integral=integral)

    def _accumulator_table(self, cycle) -> "AccumulatorTable":
        """An accumulator's ``AccumulatorTable`` of this cycle's trace, fresh for a run.  Where
        this strategy (its parameters, its vehicle) ran the same trace before (the runs of a
        search for the accumulator's cyclic steady state, each from another start), the
        table's state-free part is taken again and, where the feedback keeps no memory of
        the run (no integral term, no learned returns: a choice is a function of the step's
        inputs and the gas volume alone), so are the choices already made
        (``AccumulatorTable.choices``: runs from different starts join where the accumulator
        first fills or empties, and from there weigh the same steps).  One trace is kept."""
        kept = self.kept
        trace = (np.asarray(cycle.time_s, dtype=float), np.asarray(cycle.speed_mps, dtype=float),
                 np.asarray(cycle.grade, dtype=float))
        same = (kept.get("owner") == self and kept["owner"].graph is self.graph
                and all(a.shape == b.shape and np.array_equal(a, b) for a, b in zip(kept["trace"], trace)))
        if not same:
            model, pre = trace_intervals(self.graph, cycle, self)
            memoryless = self.integral_gain == 0 and self.learned_return_prior == 0
            table = AccumulatorTable(model, pre, self.candidates, {} if memoryless else None)
            kept.clear()
            kept.update(owner=self, trace=tuple(a.copy() for a in trace), table=table)
        return kept["table"].fresh()

    # ------------------------------------------------------------------ what the runs ask
    def stop_return(self, speed: float) -> float:
        """R(v): what a stop from this speed returns to the storage [J] (the table's speeds
        are evenly spaced from 0: read by index, a per-step hot path)."""
        sp, ret = self.stop_speeds, self.stop_returns
        x = min(max(speed / sp[-1], 0.0), 1.0) * (len(sp) - 1)
        k = min(int(x), len(sp) - 2)
        return ret[k] + (x - k) * (ret[k + 1] - ret[k])

    def equivalence(self, stored_energy_j: float, speed: float, i: int | None = None) -> float:
        """s with this much energy stored at this speed at the start of interval i (never
        below 0); the integral term and the learned returns count where the run has its
        memory (``prepare``)."""
        coming = self.stop_return(speed)
        mem = self.integral if i is not None else None
        if mem is not None and self.learned_return_prior > 0:
            coming *= mem.return_ratio(i, stored_energy_j, speed, self.stop_return, self.learned_return_prior)
        error = (self.energy_target - stored_energy_j - coming) / self.energy_window
        s = self.equivalence_factor + self.feedback_gain * error
        if mem is not None and self.integral_gain > 0:
            s += self.integral_gain * mem.at(i, error)
        return max(0.0, s)

    def split_traction(self, speed, demand, wheel_speed, engine_cap, machine_cap, machine_ok, step=None):
        """(engine share, machine share) of a positive wheel torque demand: the cheapest
        candidate by fuel power + s · storage power (``step``: ``parallel_step.TractionStep``),
        where the engine was stopped a start's cost spread over ``start_cost_horizon_s``;
        ``machine_cap`` None: the step's, where no candidate is feasible."""
        model, state, dt, i = step.model, step.state, step.dt, step.i
        tab = self.table
        r = tab.row(i, demand, step.w_m, dt) if tab is not None else -1
        battery = isinstance(tab, EcmsTable)
        choices = None if battery or r < 0 or machine_cap is not None else tab.choices
        if choices is not None:
            # the run's interval is the trace's row r: the rest of what the choice depends on
            key = (r, state, step.was_on, machine_ok, speed, engine_cap, step.cap_e, step.r_m, step.eta_m, step.w_e,
                   step.te0, step.slope)
            chosen = choices.get(key)
            if chosen is None:
                chosen = self._split(speed, demand, engine_cap, machine_cap, machine_ok, step, tab, r, battery)
                if len(choices) < MAX_CHOICES:
                    choices[key] = chosen
            return chosen
        return self._split(speed, demand, engine_cap, machine_cap, machine_ok, step, tab, r, battery)

    def _split(self, speed, demand, engine_cap, machine_cap, machine_ok, step, tab, r: int, battery: bool):
        """``split_traction`` of the step, its table ``tab`` and row ``r`` found."""
        model, state, dt, i = step.model, step.state, step.dt, step.i
        level = model.drive.level_of(state)
        judged = False              # whether ok holds the strategy's limits on the machine already
        if battery:
            s = self.equivalence(model.drive.battery.energy_j * state, speed, i)
        else:
            s = self.equivalence(float(tab.stored_energy(state, model) if tab is not None
                                       else model.stored_energy(state)), speed, i)
        if r >= 0 and battery:
            t_m, t_e, t_mw = tab.t_m[r], tab.t_e[r], tab.t_mw[r]
            on = step.was_on
            cost = tab.fuel_w[r] + s * tab.p_storage[r]
            if not on:
                cost = cost + s * tab.start_storage_w[r] + tab.start_fuel_w[r]
            ok = (tab.ok_on if on else tab.ok_start)[r]
            d = (tab.dsoc_on if on else tab.dsoc_start)[r]
            if state - tab.dsoc_max[r] < tab.soc_min or state - tab.dsoc_min[r] > tab.soc_max:
                ok = ok & window_ok(model.drive.battery, state, state - d)
        else:
            if r >= 0:
                # an accumulator's row of the block evaluated from this gas volume
                t_m, fuel_w, plain_new, e_new, p_storage, ok, t_mw, t_e = tab.at(r, state, model)
            else:
                t_m = step.candidates(self.candidates)
                # an accumulator's mean pressure with one correction, not two: the controller's
                # estimate (the same choices on the CCBC; the run then moves the gas exactly)
                fuel, plain_new, ok, t_mw, t_e, _, _ = step.evaluate(t_m, starting=False, corrections=CORRECTIONS)
                fuel_w = fuel * model.lhv
                e_new = model.stored_energy(plain_new)
                p_storage = (model.stored_energy(state) - e_new) / dt
            cost = fuel_w + s * p_storage
            if not step.was_on:
                start_new = None
                if model.drive.kind == "soc":
                    # feasible and what it costs with the start (the crank's power on the battery's)
                    _, start_new, ok, _, _, _, start_fuel = step.evaluate(t_m, starting=True)
                else:
                    # an accumulator's candidates are as feasible with the start as without
                    ok, judged = self._allowed(ok, t_m, machine_ok, speed, level), True
                    if not _start_cannot_decide(cost, ok, t_e):
                        # the gas cranks after the machine's step (``traction(starting=True)``), or fuel
                        start_new = model.state_after_start(step.w_e, dt, plain_new)
                        start_fuel = model.declared_start_fuel + np.where(start_new != plain_new,
                                                                          0.0, model.crank_fuel_kg(step.w_e))
                if start_new is not None:
                    # an engine that was stopped must start to run: its cost (the stored energy at s,
                    # the fuel as fuel) spread over how long it then runs
                    start_w = (s * (e_new - model.stored_energy(start_new))
                               + start_fuel * model.lhv) / self.start_cost_horizon
                    cost = cost + np.where(t_e > 1e-6, start_w, 0.0)
        if not judged:
            ok = self._allowed(ok, t_m, machine_ok, speed, level)
        return cheapest(cost, ok, t_e, t_mw, demand, engine_cap,
                        machine_cap if machine_cap is not None else lambda: step.machine_cap(machine_ok))


    def _allowed(self, ok, t_m, machine_ok: bool, speed: float, level: float):
        """``ok`` where the machine may drive (``machine_ok``) and regenerate (at this speed
        and storage level) as the strategy allows."""
        if not machine_ok:
            ok = ok & (t_m <= 0.0)
        if not self.regeneration_allowed(speed, level):
            ok = ok & (t_m >= 0.0)
        return ok


START_MARGIN_W = 1e-3   # a start's cost of an accumulator's candidate is above -this (roundings only)


def _start_cannot_decide(cost, ok, t_e) -> bool:
    """Whether the costs of a start (an accumulator's candidates, ``split_traction``) cannot
    change the cheapest candidate, so that they need not be worked out: the cheapest feasible
    one before them leaves the engine stopped (t_e <= 1e-6, where no start is paid) and every
    feasible one that runs it costs more by over ``START_MARGIN_W``, or none is feasible.  A
    start costs at least that little less: the gas it draws is energy the storage loses (at
    s >= 0, exactly 0 where it cannot crank: the gas volume is the one without a start) and
    its fuel is >= 0, so only roundings of the stored energy (~1e-8 J) could make it negative."""
    c = np.where(ok, cost, np.inf)
    j = c.argmin()
    if not np.isfinite(c[j]):
        return True
    if t_e[j] > 1e-6:
        return False
    return bool(np.where(t_e > 1e-6, c, np.inf).min() > c[j] + START_MARGIN_W)


def _fmt(level, kind):
    return f"SOC {level:.3f}" if kind == "soc" else f"{level / 1e5:.1f} bar"


class ErrorIntegral:
    """The feedback's memory of a run, kept by traction interval: ∫ e dt of its error
    (the error seen at each traction interval holds until the next one) and, for the
    learned returns, the stored energy and what the brakings so far returned against
    what R(v) gave them.  Where the forward check runs intervals again from k, the
    memory is taken up from the last interval before k (what came after is
    discarded), so a run gets the same decisions however often the check goes back."""

    RATIO_RANGE = (0.3, 3.0)     # the learned ratio of what stops return to R(v) stays within these

    def __init__(self, time_s, speed_mps=None, limit: float | None = None):
        self.t = np.asarray(time_s, dtype=float).tolist()
        self.limit = limit          # anti-windup: the integral is held within ± this (None: unbounded)
        n = len(self.t)
        self.v = None if speed_mps is None else np.asarray(speed_mps, dtype=float).tolist()
        self.value = [0.0] * n      # the integral at the start of interval i
        self.error = [0.0] * n      # the error seen there
        self.energy = [0.0] * n     # the stored energy there
        self.predicted = [0.0] * n  # R(v)'s energy of the brakings before interval i
        self.returned = [0.0] * n   # what they returned
        self.seen = [False] * n
        self.last = -1

    def _enter(self, i: int) -> int:
        """Interval i entered (what came after it discarded): the last traction interval
        before it, -1 for none."""
        j = self.last
        while j >= i:
            self.seen[j] = False
            j -= 1
        while j >= 0 and not self.seen[j]:
            j -= 1
        self.seen[i] = True
        self.last = i
        return j

    def at(self, i: int, error: float) -> float:
        """The integral at the start of interval i, from the intervals before it; records
        ``error`` as the error from i on."""
        value = self._carried(self._enter(i), i)
        self.value[i], self.error[i] = value, error
        return value

    def _carried(self, j: int, i: int) -> float:
        """The integral at the start of interval i carried on from interval j's (0 for none,
        j = -1), held within the limit."""
        value = 0.0 if j < 0 else self.value[j] + self.error[j] * (self.t[i] - self.t[j])
        if self.limit is not None:
            value = max(-self.limit, min(self.limit, value))
        return value

    def peek(self, i: int) -> float:
        """The integral at the start of interval i from the intervals recorded before it,
        recording nothing (a standing interval's decision: the integrals are kept by traction
        interval)."""
        j = min(self.last, i - 1)
        while j >= 0 and not self.seen[j]:
            j -= 1
        return self._carried(j, i)

    def reset(self, i: int):
        """The integral set to 0 at the start of interval i, the error 0 from there (the storage
        brought to its target by other means: what the integral remembered is paid)."""
        self._enter(i)
        self.value[i], self.error[i] = 0.0, 0.0

    def at_standstill(self, i: int, error: float) -> float:
        """As ``at``, but the error is taken only where interval i starts from a standstill
        of the trace (``speed_mps``) and held from there to the next standstill: the integral
        of the storage's level where the bus stands, where no kinetic energy is yet to come
        back and the level is the one a cycle ending at a stop is judged by."""
        if self.v is None or self.v[i] > 0.0:
            j = self._enter(i)          # entering i again in ``at`` finds the same interval before it
            error = self.error[j] if j >= 0 else 0.0
        return self.at(i, error)

    def return_ratio(self, i: int, energy: float, speed: float, stop_return, prior: float) -> float:
        """What the run's brakings before interval i returned over what R(v) (``stop_return``)
        gave them, R(v) counting as ``prior`` J of brakings: a braking is the intervals
        between two traction ones (from the trace's speed after the earlier one to
        ``speed``), its return the stored energy gained from the earlier one's start to
        ``energy`` (the earlier traction interval's own step included)."""
        j = self._enter(i)
        predicted = returned = 0.0
        if j >= 0:
            predicted, returned = self.predicted[j], self.returned[j]
            if i > j + 1 and self.v is not None:
                gap = stop_return(self.v[j + 1]) - stop_return(speed)
                if gap > 0:
                    predicted += gap
                    returned += energy - self.energy[j]
        self.energy[i], self.predicted[i], self.returned[i] = energy, predicted, returned
        lo, hi = self.RATIO_RANGE
        return min(max((returned + prior) / (predicted + prior), lo), hi)


class _TraceRows:
    """The traction intervals of a cycle's trace as rows, and which a run's interval takes."""

    def _rows(self, pre) -> np.ndarray:
        rows = np.flatnonzero(np.asarray(pre["t_wheel"]) > 0)
        self.row_of = [-1] * len(pre["t_wheel"])
        for r, i in enumerate(rows.tolist()):
            self.row_of[i] = r
        self.demand, self.w_m, self.dt = (np.asarray(pre[k])[rows].tolist() for k in ("t_wheel", "w_m", "dt"))
        return rows

    def row(self, i: int, demand: float, w_m: float, dt: float) -> int:
        """Interval i's row, or -1 where it has none or the run's interval is not the trace's."""
        r = self.row_of[i] if i < len(self.row_of) else -1
        if r >= 0 and (self.demand[r] != demand or self.w_m[r] != w_m or self.dt[r] != dt):
            return -1
        return r


class AccumulatorTable(_TraceRows):
    """An accumulator's traction intervals of a cycle's trace, what of them does not
    depend on its state, and the rows last evaluated from one gas volume (element by
    element what the step-by-step candidates give): a run's interval takes its row where
    the gas volume is the one it was evaluated from (the engine alone or at a standstill
    moves no gas).  A gas volume met for the first time has its interval evaluated alone
    (``ParallelStepModel.traction_interval_from``: most steps move the gas, so the next
    interval meets another); one met again past it has a block of the rows to come
    evaluated (``traction_from``), up to ``BLOCK`` rows and not past the trace's next
    braking (regeneration moves the gas)."""

    BLOCK = 16                  # rows of a block (at most: it ends where the trace brakes next)

    def __init__(self, model, pre, n: int, choices: dict | None = None):
        """``choices``: a dict where the runs keep their choices (``Ecms.split_traction``, by
        row, gas volume and the step's other inputs), or None where a choice depends on the
        run's history too."""
        self.choices = choices
        rows = self._rows(pre)
        self.rows = model.trace_rows(pre, rows, n)
        # a block ends where the trace brakes next (regeneration moves the gas)
        braking = np.flatnonzero(np.asarray(pre["t_wheel"]) < 0)
        nxt = np.searchsorted(braking, rows, side="right")
        after = np.where(nxt < len(braking), braking[np.minimum(nxt, len(braking) - 1)], len(pre["t_wheel"]))
        self.cut = np.searchsorted(rows, after, side="right").tolist()
        self.block = None           # (gas volume, first row, end row, arrays: rows x candidates)
        self.single = None          # (gas volume, row, its arrays): an interval evaluated alone
        self.energy_of = (None, None)   # (gas volume, its stored energy: ``stored_energy``'s 0-d array)

    def fresh(self) -> "AccumulatorTable":
        """This table for another run: its trace's rows (and the choices) shared, the rows
        last evaluated from a gas volume not."""
        other = copy.copy(self)
        other.block = other.single = None
        other.energy_of = (None, None)
        return other

    def stored_energy(self, state: float, model):
        """``model.stored_energy(state)``, kept for the gas volume last asked (the split
        and its row ask it of the same one)."""
        if self.energy_of[0] != state:
            self.energy_of = (state, model.stored_energy(state))
        return self.energy_of[1]

    def at(self, r: int, state: float, model):
        """Row r's (candidates, fuel power W, gas volume after, its stored energy, storage
        power W, feasible, the machine's wheel torque, the engine's wheel share) from gas
        volume ``state``."""
        b = self.block
        if b is not None and b[0] == state and b[1] <= r < b[2]:
            k = r - b[1]
            return tuple(a[k] for a in b[3])
        one = self.single
        if one is not None and one[0] == state:
            if one[1] == r:
                return one[2]
            # the gas volume met again: the rows to come from it at once
            end = min(self.cut[r], r + self.BLOCK)
            t_m, fuel, new, ok, t_mw, t_e = model.traction_from(state, self.rows, r, end, corrections=CORRECTIONS)
            self.block = (state, r, end, self._costs(state, model, self.rows["dt"][r:end], t_m, fuel, new, ok, t_mw,
                                                     t_e))
            return tuple(a[0] for a in self.block[3])
        row = self._costs(state, model, self.rows["interval"][r][0],
                          *model.traction_interval_from(state, self.rows, r, corrections=CORRECTIONS))
        self.single = (state, r, row)
        return row

    def _costs(self, state, model, dt, t_m, fuel, new, ok, t_mw, t_e) -> tuple:
        e_new = model.stored_energy(new)
        p_storage = (self.stored_energy(state, model) - e_new) / dt
        return t_m, fuel * model.lhv, new, e_new, p_storage, ok, t_mw, t_e


class EcmsTable(_TraceRows):
    """A battery's traction candidates of every traction interval of a cycle's trace, at
    once (``parallel_step.traction_table``: a battery's outcome of a torque does not
    depend on its SOC, only the window's bounds do), folded for the per-step choice:
    fuel power, storage power, a start's cost spread over the horizon, feasibility with
    the engine running before or starting, and the SOC moves (to check the window only
    where it could bind).  A run's interval takes its row where the forward check has
    left it as the trace gives it."""

    def __init__(self, model, pre, n: int, horizon_s: float):
        battery = model.drive.battery
        rows = self._rows(pre)
        sub = {k: (np.asarray(v)[rows] if k != "states" else [st[rows] for st in v]) for k, v in pre.items()}
        mid = 0.5 * (battery.soc_min + battery.soc_max)
        memo = {}
        on, start = (traction_table(model, sub, n, mid, starting, memo) for starting in (False, True))
        dt = sub["dt"][:, None]
        self.t_m, self.t_e, self.t_mw = on["t_m"], on["t_e"], on["t_mw"]
        self.fuel_w = on["fuel"] * model.lhv
        self.p_storage = battery.energy_j * on["dsoc"] / dt
        runs = on["t_e"] > 1e-6
        # a start's cost spread over the horizon: the stored energy it draws (weighed at s by
        # the caller), the fuel it burns (as fuel)
        self.start_storage_w = np.where(runs, battery.energy_j * (start["dsoc"] - on["dsoc"]) / horizon_s, 0.0)
        self.start_fuel_w = np.where(runs, start["start_fuel"] * model.lhv / horizon_s, 0.0)
        self.ok_on, self.ok_start = on["ok"], start["ok"]
        self.dsoc_on, self.dsoc_start = on["dsoc"], start["dsoc"]
        both = np.concatenate([on["dsoc"], start["dsoc"]], axis=1)
        self.dsoc_max, self.dsoc_min = both.max(axis=1).tolist(), both.min(axis=1).tolist()
        self.soc_min, self.soc_max = battery.soc_min, battery.soc_max
