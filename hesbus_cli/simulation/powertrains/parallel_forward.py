"""The forward plant of a parallel hybrid (HEV, HHV): the conventional bus's engine,
clutch and gearbox (``chain_forward``) with a machine and its storage joining the
chain at the machine's shaft, shared by the bus's own strategy from the driver's
demand.

Each step the strategy (``hybrid.decide_interval``, the backward run's own call)
splits the driver's wheel torque between the engine, within its full load in the
present gear, and the machine, within what it and its storage give; it says whether
the engine runs (``engine_runs``).  The engine's share drives the conventional
plant's engine (lag, clutch, shifts); the machine's torque follows its request
through Eq. (3)'s first-order lag (exact over a step) within its traction or
regeneration limits this step, and joins the chain at its shaft (behind the
gearbox on the bundled buses, so it drives through shifts).  The storage moves by
the drive's own step (``ElectricDrive.apply``, ``HydraulicDrive.apply``: an
accumulator running empty or full within the step gives less torque, which the
vehicle then gets).

A strategy that weighs candidate controls (the ECMS, the dynamic programme) decides once
per interval of the cycle, from the plant's state and the driver's demand then, through
the backward method's step model (``parallel_step``); the machine holds its torque until
the next decision and the engine follows the driver around it (``ParallelForward._weighed``).

An engine that stops opens its clutch and stands; one that starts is cranked for
``CRANK_TIME_S`` (the starter's torque held, its speed rising linearly from rest to idle and
the cranking power with it) from the storage as the backward run charges a start
(``hybrid.ChainStarter``: the battery through the M/G, the accumulator through the
P/M, or the engine's own fuel where the storage cannot), then idles and closes its
clutch as the conventional plant does (its speed controller brings it to the
clutch's output, or it launches through slip).  The crank's energy is the start's
(the audit's ``engine_start``); the spin energy a stopping engine loses was counted
where it was given.
"""

from __future__ import annotations

import math

import numpy as np

from hesbus_cli.errors import InputError
from hesbus_cli.simulation.audit import Ledger, electric_terms, hydraulic_terms
from hesbus_cli.simulation.core import STANDSTILL
from hesbus_cli.simulation.drives import ElectricDrive
from hesbus_cli.simulation.forward import ForwardResult, lag_share
from hesbus_cli.simulation.hybrid import ChainStarter, decide_interval, make_drive
from hesbus_cli.simulation.parallel_step import ParallelStepModel
from hesbus_cli.simulation.powertrains.chain_forward import LOCKED, OFF, OPEN, ChainForward
from hesbus_cli.simulation.result import accumulator_trace, battery_trace
from hesbus_cli.simulation.starts import crank_energy

CRANK_TIME_S = 0.3        # a start: the engine brought from rest to idle in this long
ENGINE_STOP_DELAY_S = 1.0  # an engine not needed stops after this long (the cycle's decision step)


class ParallelForward(ChainForward):
    """Forward plant of a parallel hybrid (see the module docstring)."""

    def __init__(self, pt, ref, strategy=None, initial_levels=None):
        super().__init__(pt, ref)
        graph, path = self.graph, self.path
        self.strategy = strategy = strategy if strategy is not None else graph.strategy
        mp = self.mp = graph.machine_paths()[0]
        self.drive = drive = make_drive(graph, mp, strategy)
        # a strategy that weighs candidate controls (ECMS, dynamic programming) sees them through the
        # backward method's own step model, from the plant's state at the moment it decides
        self.model = (ParallelStepModel(graph, path, mp, drive, strategy.equivalent_fuel_conversion_efficiency)
                      if strategy.needs_step_model else None)
        self._held = None                      # the weighed decision held: (interval, t_machine, engine on)
        self.electric = isinstance(drive, ElectricDrive)
        self.storage = mp.source.storage
        level0 = (initial_levels or {}).get(self.storage, graph.initial_levels[self.storage])
        self.st = drive.state_of(level0)
        shared = next(k for k, s in enumerate(mp.shafts) if s in path.shafts)
        self.kj = path.shafts.index(mp.shafts[shared])
        if self.kj <= self.ci:
            raise InputError(f"{graph.name}: the forward method does not yet model a machine on the engine's "
                             "side of the clutch")
        m_els = mp.elements[:shared]
        states = mp.constant_states(1, 0)[:shared]
        ratio = [float(np.asarray(e.ratio_of(s))[0]) for e, s in zip(m_els, states)]
        eff = [float(np.asarray(e.efficiency_of(s))[0]) for e, s in zip(m_els, states)]
        self.m_ratio = math.prod(ratio)
        self.cmp = math.prod(a * b for a, b in zip(ratio, eff))
        self.cmn = math.prod(a / b for a, b in zip(ratio, eff))
        self.m_gear_name = m_els[0].name if m_els else None
        r = self.r
        # the machine side's rotors, as one rotor on the machine's shaft
        ch = graph.chassis
        if ch.rotating_mass_factor is not None:
            j_m = 0.0
        else:
            ratios, acc = [], 1.0
            for k in range(shared - 1, -1, -1):
                acc *= ratio[k]
                ratios.insert(0, acc)          # shaft k's speed over the junction's
            j_m = sum(graph.shaft_inertia.get(s, 0.0) * (x / self.m_ratio) ** 2
                      for s, x in zip(mp.shafts[:shared], ratios))
        self.rho_m = [self.m_ratio * rho[self.kj] for rho in self.rho]          # per gear
        # the machine's rotors turn with shaft kj: a lock keeps their momentum too
        if self.kj < self.n_el:
            self.j_lock[self.kj] += j_m * self.m_ratio ** 2
        else:
            self.j_lock_wheel += j_m * self.m_ratio ** 2
        self.qm = [j_m * rm / r for rm in self.rho_m]
        for g, rm in enumerate(self.rho_m):
            self.m_eq[g] = [m + j_m * (rm / r) ** 2 for m in self.m_eq[g]]
        # the strategy's view: the machine's ratio and efficiency to the wheels, per gear
        self.eta_m = [self.cmp * math.prod(self.cpos[g][self.kj:]) / rm for g, rm in enumerate(self.rho_m)]
        self.starter = ChainStarter(graph, path, drive, strategy)
        tau_m = getattr(mp.source, "time_constant_s", 0.0)
        self.lag_m = lag_share(tau_m, self.h)
        self._tm = self._tm_cmd = 0.0
        self._state_now = None
        self.crank_left, self.crank_power, self.cranked = 0.0, 0.0, False
        self.unneeded_s = 0.0
        self.m_loss = 0.0
        engine_on = strategy.engine_runs(False, level0, self.p_acc, self.electric)
        self.clutch_state = OPEN if engine_on else OFF
        if not engine_on:
            self.w_e = 0.0
        n = ref.steps
        self.mrec = {k: [0.0] * n for k in ("w_m", "t_m", "i", "p_el", "p_term", "q", "p_gas", "p_port",
                                            "start_energy", "start_fuel", "regen_power", "crank_speed")}
        self.mrec["engine_on"] = [True] * n
        self.mrec["engine_start"] = [False] * n
        self.levels = [self.st] * (n + 1)
        self._applied = None

    # ------------------------------------------------------------------ the machine in the chain
    def _join(self, t, d, a0, g):
        tm = self._tm - self.qm[g] * a0
        dm = -self.qm[g]
        cm = self.cmp if tm >= 0 else self.cmn
        return t + tm * cm, d + dm * cm, (tm, dm, cm)

    def _side_holds(self, side, da) -> bool:
        tm, dm, cm = side
        return self.cmp == self.cmn or ((tm + dm * da) >= 0) == (cm == self.cmp)

    def _record_side(self, side, da, a, vm, g):
        tm, dm, cm = side
        t_in = tm + dm * da
        self.m_loss += t_in * (self.rho_m[g] - cm * self.rho[g][self.kj]) * vm / self.r * self.h

    # ------------------------------------------------------------------ the strategy's split
    def _engine_cap(self, v0, g, shifting) -> float:
        """The engine's full load at the wheels in gear g [N·m] (0 while it shifts)."""
        if shifting:
            return 0.0
        eng = self.engine
        w_e = max(self.launch_speed, self.rho[g][0] * v0 / self.r)
        if w_e > eng.speed_max * (1 + 1e-9):
            return 0.0
        t = self.t_max(w_e) - self.p_acc / w_e
        for cp, cn in zip(self.cpos[g], self.cneg[g]):
            t *= cp if t >= 0 else cn
        return max(t, 0.0)

    def _share(self, i, v0, t_dem, g, state, shifting):
        h, r = self.h, self.r
        drive, strategy = self.drive, self.strategy
        w_m = self.rho_m[g] * v0 / r
        args = (v0, h, t_dem, v0 / r)
        if self.model is not None and t_dem > 0.0:
            res = self._weighed(i, v0, t_dem, g, state, w_m)
        else:
            res = decide_interval(strategy, drive, self.st, *args, self._engine_cap(v0, g, shifting),
                                  self.rho_m[g], self.eta_m[g], w_m)
        level = drive.level_of(self.st)
        needed = strategy.engine_runs(res[5], level, self.p_acc, self.electric)
        # the engine stops once it has not been needed for ENGINE_STOP_DELAY_S (the cycle's own
        # decision step: the driver's torque flickers within a second, a start costs its crank)
        self.unneeded_s = 0.0 if needed else self.unneeded_s + h
        on = needed or (state != OFF and self.unneeded_s < ENGINE_STOP_DELAY_S)
        t_eng = res[0]
        syncing = state == OPEN and self.rho[g][self.ci + 1] * v0 / r >= self.launch_speed
        if on and (state == OFF or shifting or syncing) and t_eng > 0.0:
            # the engine asked for cannot drive yet (it is being cranked, brought to its clutch's
            # speed, or the gearbox shifts):
            # the machine gives what it can of the whole demand meanwhile
            res = (self._machine_alone(t_dem, g, w_m) if self.model is not None else
                   decide_interval(strategy, drive, self.st, *args, 0.0, self.rho_m[g], self.eta_m[g], w_m))
        self._tm_cmd = res[2]
        if state == OFF and self.cranked:
            self.cranked = False
            self.w_e, self.t_e = self.engine.idle_speed, 0.0
            state = OPEN                                   # running at idle, its clutch to close
        elif state == OFF and self.crank_left > 0.0:
            pass                                           # cranking
        elif state == OFF and on:
            self._crank(i, res, w_m)
        elif state != OFF and not on and not shifting:
            state, self.w_e, self.t_e = OFF, 0.0, 0.0     # the engine stops, its clutch open
        self._state_now = state
        return (t_eng if state != OFF else 0.0), state

    # ------------------------------------------------------------------ a strategy that weighs
    def _machine_cap_wheel(self, g, w_m) -> float:
        """The machine's largest drive torque at the wheels this step, within the strategy's window."""
        if not self.strategy.machine_may_drive(self.drive.level_of(self.st)):
            return 0.0
        return self.drive.traction_cap(w_m, self.st, self.h) * self.rho_m[g] * self.eta_m[g]

    def _machine_alone(self, t_dem, g, w_m) -> tuple:
        """The machine gives what it can of the wheel torque ``t_dem``: a ``decide_interval`` tuple."""
        t_mw = min(t_dem, self._machine_cap_wheel(g, w_m))
        t_m = t_mw / (self.rho_m[g] * self.eta_m[g]) if t_mw > 0.0 else 0.0
        return 0.0, t_mw, t_m, 0.0, t_mw >= t_dem - 1e-9, False, None

    def _weighed(self, i, v0, t_dem, g, state, w_m) -> tuple:
        """A weighing strategy's split of the driver's positive wheel torque ``t_dem``.

        It decides as a supervisory controller does, once per interval of the cycle (the
        backward method's decision step, by which its memory or its plan is kept): at the
        interval's first step with traction, for the rest of the interval, from the plant's
        state then (its speed, gear, storage, whether the engine runs) and the driver's demand
        then, through ``hybrid.decide_interval`` with the backward method's own step model.
        Until the next decision the machine holds the torque it chose and the engine, if it
        was to run, follows the driver's demand around it within its full load (the machine
        making up what the engine cannot); if the engine was to stand, the machine follows the
        demand alone, and a demand beyond it is decided again at once.  A run with no cycle
        behind it (``performance``: the driver's demand flat out) takes the engine's full load
        and the machine's for the rest, as the strategy's own choice where nothing is feasible."""
        r_m, eta_m = self.rho_m[g], self.eta_m[g]
        cap_e = self._engine_cap(v0, g, False)
        ref = self.ref
        if ref.interval is None:
            t_e = min(t_dem, cap_e)
            t_mw = min(t_dem - t_e, self._machine_cap_wheel(g, w_m))
            return t_e, t_mw, (t_mw / (r_m * eta_m) if t_mw > 0.0 else 0.0), 0.0, True, t_e > 0.0, None
        k = int(ref.interval[i])
        held = self._held
        if held is not None and held[0] == k:
            _, t_m_held, on = held
            if on:
                t_mw = t_m_held * r_m * eta_m if t_m_held > 0 else t_m_held * r_m / eta_m
                t_e = min(max(t_dem - t_mw, 0.0), cap_e)
                t_mw = min(t_dem - t_e, self._machine_cap_wheel(g, w_m))
                t_m = t_mw / (r_m * eta_m) if t_mw > 0 else t_mw * eta_m / r_m
                return t_e, t_mw, t_m, 0.0, t_e + t_mw >= t_dem - 1e-9, True, None
            alone = self._machine_alone(t_dem, g, w_m)
            if alone[4]:
                return alone
        # a decision for the rest of interval k, from now
        dt = ref.interval_left_s(i)
        cols = self.model.engine_columns(np.array([v0]), np.array([v0 + self.a_last * dt]), np.array([dt]),
                                         np.array([self.ref.grade[i]]), self.path.constant_states(1, g))
        # an engine being cranked has started (its start is paid): it runs in the interval before
        weigh = (self.model, k, float(cols["w_e"][0]), float(cols["te0"][0]), float(cols["te_slope"][0]),
                 state != OFF or self.crank_left > 0.0)
        res = decide_interval(self.strategy, self.drive, self.st, v0, dt, t_dem, v0 / self.r, cap_e, r_m, eta_m,
                              w_m, weigh)
        self._held = (k, res[2], bool(res[5]))
        return res

    def _crank(self, i, res, w_m):
        """An engine start: its cost as the backward run charges it, spread over the crank."""
        starter, m = self.starter, self.mrec
        # the accumulator's draw from its state now (the machine's step follows, from what is left)
        cost = starter.cost(res[:6] + (None,), self.st, CRANK_TIME_S, w_m, self.engine.idle_speed)
        if cost is None:
            cost = starter.fuel_only(crank_energy(starter.inertia, self.engine.idle_speed))
        energy, p_extra, v_after, fuel = cost
        if v_after is not None:
            self.st = v_after                              # the accumulator gave up the cranking energy
        # a whole number of steps, the cranking power drawn over them the start's energy exactly
        steps = max(1, round(CRANK_TIME_S / self.h))
        self.crank_left = steps * self.h
        self.crank_steps, self.crank_k = steps, 0
        self.crank_energy = p_extra * CRANK_TIME_S
        self.crank_power = self._crank_power(0)
        m["engine_start"][i] = True
        m["start_energy"][i] = energy
        m["start_fuel"][i] = fuel

    def _crank_power(self, k: int) -> float:
        """The storage's cranking power [W] over the crank's step k: the starter's torque held
        (J ω_idle / crank time), so the engine's speed rises linearly from rest to idle and the
        power it takes with it; the steps' energies sum to the start's."""
        n = self.crank_steps
        return self.crank_energy * (2 * k + 1) / (n * n * self.h)

    def _machine(self, i, v0, g, saturated) -> bool:
        h, r = self.h, self.r
        drive, strategy = self.drive, self.strategy
        w_m = self.rho_m[g] * v0 / r
        level = drive.level_of(self.st)
        cmd = self._tm_cmd
        tm = self._tm + (cmd - self._tm) * self.lag_m
        # the command is within this step's limits (the strategy asked them); a torque still
        # lagging down from beyond it may not be
        if tm > 0.0 and tm > cmd:
            cap = drive.traction_cap(w_m, self.st, h) if strategy.machine_may_drive(level) else 0.0
            if tm > cap:
                tm = cap
        if tm > 0.0:
            # with the engine's side (a clutch closing after a shift hands the bus its spin energy),
            # no more drive than the tyres carry
            grip = max(self.grip_left, 0.0) / (self.rho_m[g] * self.eta_m[g])
            if tm > grip:
                tm = grip
        elif tm < 0.0 and tm < cmd:
            cap = drive.regen_cap(w_m, self.st, h) if strategy.regeneration_allowed(v0, level) else 0.0
            if tm < -cap:
                tm = -cap
        if not self.electric:
            self._applied = drive.apply(w_m, tm, self.st, h, self._state_now != OFF)
            tm = self._applied[5]                          # an accumulator running empty or full gives less
        self._tm = tm
        return saturated or (self._tm_cmd > 0.0 and tm < self._tm_cmd - 1e-9)

    def _after(self, i, v0, vm, g, state):
        m, h = self.mrec, self.h
        w_m = self.rho_m[g] * vm / self.r
        m["w_m"][i], m["t_m"][i] = w_m, self._tm
        m["engine_on"][i] = state != OFF
        if self.electric:
            # the battery at the step's mean machine speed; the accessories on it while the engine stands
            app = self.drive.apply(w_m, self._tm, self.st, h, state != OFF, self.crank_power)
            self.st, m["i"][i], m["p_el"][i], m["p_term"][i] = app[0], app[1], app[2], app[3]
            if state == OFF:
                self.acc_j += self.p_acc * h                # the battery powers the accessories
            into = -app[3] if (self._tm < 0 and app[3] < 0) else 0.0
        else:
            app = self._applied
            self.st, m["q"][i], m["p_gas"][i], m["p_port"][i] = app[0], app[1], app[3], app[4]
            into = -app[1] * app[4] if (self._tm < 0 and app[1] < 0) else 0.0
        m["regen_power"][i] = into
        self.levels[i + 1] = self.st
        if self.crank_left > 0.0:
            # the engine spun up from rest: its speed at the step's middle
            m["crank_speed"][i] = self.engine.idle_speed * (self.crank_k + 0.5) / self.crank_steps
            self.crank_k += 1
            self.crank_left -= h
            if self.crank_left <= 1e-9:
                self.crank_left, self.crank_power, self.cranked = 0.0, 0.0, True
            else:
                self.crank_power = self._crank_power(self.crank_k)

    # ------------------------------------------------------------------ full load
    def full_load_acceleration(self, v: float, grade: float):
        """The conventional plant's steady full load with the machine at its traction limit
        from the storage as this plant holds it, both within the grip."""
        g = self.gearbox.next_gear(0, v) if self.gearbox is not None else 0
        r = self.r
        w_m = self.rho_m[g] * v / r
        cap = self.drive.traction_cap(w_m, self.st, 1.0) if self.strategy.machine_may_drive(
            self.drive.level_of(self.st)) else 0.0
        saved = self._tm
        self._tm = cap
        try:
            return super().full_load_acceleration(v, grade)
        finally:
            self._tm = saved

    # ------------------------------------------------------------------ the result
    def result(self, cycle, ref, speeds, driver):
        base = super().result(cycle, ref, speeds, driver)
        m = {k: np.asarray(v) for k, v in self.mrec.items()}
        s = dict(base.series)
        on = m["engine_on"].astype(bool)
        dt = s["dt"]
        s["fuel_rate"] = np.where(on, s["fuel_rate"], 0.0) + m["start_fuel"] / dt
        s["engine_speed"] = np.where(on, s["engine_speed"], m["crank_speed"])    # cranked up, or standing
        s["engine_torque"] = np.where(on, s["engine_torque"], 0.0)
        s["engine_on"] = on
        s["engine_idle"] = on & (np.asarray(self.rec_clutch) == OPEN)
        s["engine_start"] = m["engine_start"].astype(bool)
        s["engine_start_energy"] = m["start_energy"]
        terms = dict(base.ledger.terms)
        mach = self.mp.source
        shaft_power = m["t_m"] * m["w_m"]
        if self.m_gear_name is not None:
            terms[f"{self.m_gear_name}_loss"] = terms.get(f"{self.m_gear_name}_loss", 0.0) + self.m_loss
        level = np.asarray([self.drive.level_of(x) for x in self.levels])
        if self.electric:
            e_terms, released = electric_terms(mach.name, self.drive.battery, m["i"], m["p_el"], shaft_power, dt)
            terms.update(e_terms)
            terms["accessories"] = self.acc_j
            storages = {self.storage: battery_trace(self.storage, self.drive.battery, level, m["i"], m["p_term"],
                                                    m["regen_power"])}
        else:
            terms.update(hydraulic_terms(mach, m["q"], m["p_gas"], m["p_port"], shaft_power, dt))
            acc = self.drive.acc
            released = acc.stored_energy(self.levels[0]) - acc.stored_energy(self.levels[-1])
            storages = {self.storage: accumulator_trace(self.storage, acc, level, m["q"], m["regen_power"])}
        vm = s["vm"]
        modes = [STANDSTILL if v <= 0 else (mode if e else "machine_alone")
                 for v, mode, e in zip(vm.tolist(), base.modes, on.tolist())]
        return ForwardResult(self.graph, cycle, ref, speeds, s,
                             Ledger(terms, released, float(np.sum(m["start_fuel"]))), modes,
                             strategy=self.strategy, storages=storages,
                             machines={mach.name: (m["w_m"], m["t_m"])},
                             fuel_properties=base.fuel_properties, extra=base.extra_columns(),
                             clutch_slip_j=base.clutch_slip_j, driver=driver)
