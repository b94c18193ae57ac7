"""The forward plant of a bus whose engine drives through a clutch, a gearbox and a
final drive (the TV): the dynamics the backward method leaves out.

States, integrated at the driver loop's fixed step (``simulation.forward``):
the vehicle's speed; the engine's torque behind its Eq. (2) lag (exact over a
step: ``T += (T_cmd - T) (1 - exp(-h / tau))``); the clutch (locked, slipping,
open); the gear and the time left in a shift; the engine's speed whenever the
clutch is not locked.

- Locked: the engine turns with the wheels in the present gear and is torque
  controlled: it is asked for the driver's wheel torque carried back through
  the gear (the elements' own ratios and efficiencies), within its
  closed-throttle and full-load torque at its speed; the friction brake gives
  what the engine's closed throttle cannot.
- A launch (the clutch's output below the engine's launch speed, drive torque
  wanted): the clutch slips and carries what the driver asks, at most its
  Eq. (12) slip torque and what the engine gives while its speed controller
  holds the launch speed; the clutch loses ``T_c (w_engine - w_clutch_out)``.
  When the driveline reaches the engine's speed the clutch locks.
- A shift (Table 4's schedule, the gearbox's own ``next_gear``): the clutch opens
  for the declared shift time, no engine torque reaches the wheels, the
  gearbox's synchroniser brings its input shaft to the new gear's speed, and
  the engine's speed controller brings the engine there (within its torque
  limits); then the clutch closes through slip, carrying what the driver asks
  and the torque that brings its two sides together in ``SYNC_TIME_S`` (at
  most its Eq. (12) slip torque where the file gives one), until the speeds
  meet.  An open clutch rolling above the launch speed closes once the engine
  is within ``SYNC_SHARE`` of its output's speed.
- Slowing below the launch speed with no drive torque wanted: the clutch opens
  and the engine idles under its speed controller.  The friction brake acts
  only where the driver brakes, and holds a standing bus whose trace stands.

Where shafts lock at once (a synchroniser, the last few percent of a clutch's
closing), angular momentum is kept and the kinetic energy the lock destroys
is counted as that element's loss, so the energy audit still closes.  Fuel is the
engine's own fuel rate at each step's mean engine speed and torque.

The element torques are solved each step for the acceleration they give
(each shaft's inertia counted where it turns with the wheels): a few Newton
steps on a piecewise-linear equation, exact once the signs of the torques
(which choose each gear's efficiency) settle.
"""

from __future__ import annotations

import math

import numpy as np

from hesbus_cli.components.driveline import FrictionClutch, Gearbox
from hesbus_cli.errors import InputError
from hesbus_cli.simulation.audit import Ledger
from hesbus_cli.simulation.forward import (ForwardPlant, ForwardResult, driver_demand, lag_share, road_coefficients,
                                         standing)

LOCKED, SLIPPING, OPEN, OFF = "engaged", "slipping", "open", "off"   # OFF: the engine stopped, its clutch open
SPEED_CONTROL_TIME_S = 0.2       # the engine's speed controller: a speed error closes in about this long
SYNC_TIME_S = 0.1                # ... and while the clutch waits on it to reach the clutch output's speed
UNLOCK_SHARE = 0.95             # a locked clutch opens once the engine would turn this far below its launch speed
SYNC_SHARE = 0.03               # an open clutch closes once the engine is this close to its output's speed
SYNC_TOL_RAD_S = 1.0           # the clutch locks once its two sides turn within this of each other
TABLE_STEP_RAD_S = 0.05          # the engine's torque limits tabulated at this speed step (error < 0.05 N·m at a kink)


class _Curve:
    """An engine torque curve sampled from the component on a uniform speed grid and
    read by linear interpolation in plain Python (the step loop calls it twice a step;
    a numpy call costs more than the step)."""

    def __init__(self, fn, w_max: float):
        n = int(math.ceil(w_max / TABLE_STEP_RAD_S)) + 2
        self.step = TABLE_STEP_RAD_S
        self.w = np.arange(n) * TABLE_STEP_RAD_S
        self.y = np.asarray(fn(self.w), float).tolist()
        self.last = n - 2

    def __call__(self, w: float) -> float:
        x = w / self.step
        k = int(x)
        if k < 0:
            return self.y[0]
        if k > self.last:
            k = self.last
        f = x - k
        return self.y[k] + (self.y[k + 1] - self.y[k]) * f


Curve = _Curve                   # public for the other forward plants (``planetary_forward``)


def engine_response(eng, h: float) -> tuple:
    """What a forward plant reads of its engine each step of h: the full-load and the
    closed-throttle torque curves (``Curve``), the share of Eq. (2)'s lag a step closes, and
    the time its speed controller takes (``SPEED_CONTROL_TIME_S``, slower behind a slow lag)."""
    w_top = eng.speed_max * 1.2
    tau = eng.time_constant_s
    return (Curve(eng.max_torque, w_top), Curve(eng.closed_throttle_torque, w_top), lag_share(tau, h),
            max(SPEED_CONTROL_TIME_S, 2 * tau))


class ChainForward(ForwardPlant):
    """Forward plant of a conventional bus (see the module docstring)."""

    def __init__(self, pt, ref, strategy=None, initial_levels=None):
        graph, path = pt.graph, pt.path
        self.graph, self.path, self.ref = graph, path, ref
        ch = graph.chassis
        els = path.elements
        self.n_el = n = len(els)
        self.ci = next((k for k, e in enumerate(els) if isinstance(e, FrictionClutch)), None)
        if self.ci is None:
            raise InputError(f"{graph.name}: the forward method launches through a clutch; the engine's "
                             "path has none")
        self.gi = next((k for k, e in enumerate(els) if isinstance(e, Gearbox)), None)
        self.clutch = els[self.ci]
        self.gearbox = els[self.gi] if self.gi is not None else None
        eng = self.engine = path.source
        self.r = r = graph.wheels.radius_m
        self.h = h = ref.step_s
        delta = ch.rotating_mass_factor
        j = [0.0 if delta is not None else graph.shaft_inertia.get(s, 0.0) for s in path.shafts]
        self.j = j
        # the rotors a lock keeps the momentum of, per shaft (a hybrid's machine joins its own,
        # ``j_lock_wheel`` the wheel shaft's beyond m_kin)
        self.j_lock, self.j_lock_wheel = list(j), 0.0
        self.grip_left = math.inf                # what the tyres carry besides the engine's side (a hybrid's)
        self.m_kin = ch.mass_kg * delta if delta is not None else ch.mass_kg + j[-1] / r ** 2
        gears = self.gearbox.n_states if self.gearbox is not None else 1
        self.rho, self.cpos, self.cneg = [], [], []
        for g in range(gears):
            states = path.constant_states(1, g)
            self.rho.append([float(x[0]) for x in path.ratio_to_wheel(states)])
            ratio = [float(np.asarray(e.ratio_of(s))[0]) for e, s in zip(els, states)]
            eff = [float(np.asarray(e.efficiency_of(s))[0]) for e, s in zip(els, states)]
            self.cpos.append([a * b for a, b in zip(ratio, eff)])
            self.cneg.append([a / b for a, b in zip(ratio, eff)])
        # per gear: each shaft's inertia as a torque per unit acceleration of the vehicle at its
        # own shaft (J ρ / r), and the equivalent mass with the shafts from k on
        self.jq = [[jk * rk / r for jk, rk in zip(j, rho)] for rho in self.rho]
        self.m_eq = [[self.m_kin + sum(j[m] * (rho[m] / r) ** 2 for m in range(k, n)) for k in range(n + 1)]
                     for rho in self.rho]
        self.launch_speed = self.clutch.launch_speed or eng.idle_speed
        self.slip_torque = self.clutch.slip_torque
        self.shift_time = self.gearbox.shift_time_s if self.gearbox is not None else 0.0
        self.p_acc = ch.accessory_power_w
        self.t_max, self.t_ct, self.lag, self.tau_speed = engine_response(eng, h)
        tau = eng.time_constant_s
        self.j_e = sum(j[: self.ci + 1])          # the shafts on the engine's side of the clutch
        if self.j_e <= 0:
            # with delta declared no rotor is counted apart from the vehicle (as the backward method
            # does), the free engine's flywheel neither, where its torque follows its speed
            # controller at once; a lagging engine keeps its own, without which no controller
            # could hold its speed against the accessories or a closing clutch
            self.j_e = 1e-3 if (delta is not None and tau <= 0) else max(eng.inertia_kg_m2, 1e-3)
        c0, c1, c2, fg = road_coefficients(graph, ref.grade)
        self.c0, self.c1, self.c2, self.fg = c0.tolist(), c1.tolist(), c2.tolist(), fg.tolist()
        self.f_ff = driver_demand(graph, ref).tolist()
        self.stand = standing(ref)
        # traction control: the driver's wheel torque held to what the driven axle's grip carries
        self.t_grip = (np.asarray(ch.adhesion_limit(ref.grade), float) * r).tolist()
        # the plant's state
        self.gear = self.gearbox.next_gear(0, float(ref.speed_mps[0])) if self.gearbox is not None else 0
        self.clutch_state = OPEN
        self.shift_left = 0.0
        self.w_e = eng.idle_speed
        self.t_e = 0.0
        self.a_last = 0.0
        self.kj = None                           # the shaft a machine joins at (a parallel hybrid)
        steps = ref.steps
        self.rec = {k: [0.0] * steps for k in ("vm", "accel", "f_road", "f_grade", "t_wheel", "w_wheel",
                                               "brake_torque", "engine_speed", "engine_torque", "gear")}
        self.rec_clutch = [OPEN] * steps
        self.loss = [0.0] * n                    # J, per element
        self.inertia_j = 0.0                     # J into rotors other than the wheels
        self.acc_j = 0.0                         # J to the accessories

    # ------------------------------------------------------------------ the chain
    def _pass(self, tau, a0, k0, g):
        """The chain from ``tau`` applied to shaft ``k0`` (every shaft from k0 on turning with
        the wheels) at the acceleration ``a0``: the torque at the wheel shaft and its slope
        in the acceleration, and each element's input torque, its slope and the factor
        (ratio × or / efficiency, by the torque's sign) it passes it on with."""
        rho, q, cp, cn = self.rho[g], self.jq[g], self.cpos[g], self.cneg[g]
        n, kj = self.n_el, self.kj
        t = tau - q[k0] * a0
        d = -q[k0]
        ts, ds, cs = [], [], []
        side = None
        if kj == k0:
            t, d, side = self._join(t, d, a0, g)
        for k in range(k0, n):
            ts.append(t)
            ds.append(d)
            c = cp[k] if t >= 0 else cn[k]
            cs.append(c)
            t *= c
            d *= c
            if k + 1 < n:
                t -= q[k + 1] * a0
                d -= q[k + 1]
                if k + 1 == kj:
                    t, d, side = self._join(t, d, a0, g)
        return t, d, ts, ds, cs, a0, k0, g, side

    def _join(self, t, d, a0, g):
        """A machine's torque joining the chain at its shaft (none on a conventional bus)."""
        return t, d, None

    def _holds(self, pas, a) -> bool:
        """Whether the torques' signs (so the efficiencies) of a pass hold at ``a``: then its
        linear form is exact there."""
        _, _, ts, ds, cs, a0, k0, g, side = pas
        cp, cn = self.cpos[g], self.cneg[g]
        for m, (t, d, c) in enumerate(zip(ts, ds, cs)):
            k = k0 + m
            if cp[k] != cn[k] and ((t + d * (a - a0)) >= 0) != (c == cp[k]):
                return False
        return side is None or self._side_holds(side, a - a0)

    def _side_holds(self, side, da) -> bool:
        return True

    def _wheel_torque(self, pas, a) -> float:
        t, d, *_ = pas
        return t + d * (a - pas[5])

    def _steady(self, tau, k0, g):
        """Torque at the wheels from ``tau`` at shaft k0, no shaft accelerating."""
        if self.kj is not None:
            return self._pass(tau, 0.0, k0, g)[0]
        return self._engine_side_at_wheels(tau, k0, g)

    def _engine_side_at_wheels(self, tau, k0, g):
        """Torque at the wheels from ``tau`` at shaft k0 alone, steady (a machine's left out)."""
        t = tau
        cp, cn = self.cpos[g], self.cneg[g]
        for k in range(k0, self.n_el):
            t *= cp[k] if t >= 0 else cn[k]
        return t

    def _back(self, t_wheel, k0, g):
        """Torque at shaft k0 that gives ``t_wheel`` at the wheels, steady."""
        t = t_wheel
        cp, cn = self.cpos[g], self.cneg[g]
        for k in range(self.n_el - 1, k0 - 1, -1):
            t /= cp[k] if t >= 0 else cn[k]
        return t

    def _solve(self, tau, k0, g, t_brake, f_res, a0, first=None):
        """Acceleration of the vehicle with ``tau`` at shaft k0 and the brake's torque, and the
        chain's pass that is exact at it: ``m a = (T_wheel(a) + T_brake) / r - F``, T_wheel
        piecewise linear in a (a Newton step per piece, usually one).  ``first``: a pass
        already made (at its own acceleration) to start from."""
        r, m = self.r, self.m_kin
        a = a0 if first is None else first[5]
        for it in range(8):
            pas = first if (it == 0 and first is not None) else self._pass(tau, a, k0, g)
            t, d = pas[0], pas[1]
            a = (t - d * a + t_brake - r * f_res) / (r * m - d)
            if self._holds(pas, a):
                return a, pas
        return a, self._pass(tau, a, k0, g)

    def equivalent_mass(self, k0, g) -> float:
        """The vehicle's mass with every rotor from shaft k0 on seen at the wheels [kg]."""
        return self.m_eq[g][k0]

    # ------------------------------------------------------------------ locks
    def _lock(self, v, joining, k_coupled, g):
        """Shafts ``joining`` ((index, speed)) lock at once to the wheels in gear g, where
        shafts k_coupled .. n-1 already turn with them: angular momentum kept. Returns
        (speed after, rotors' energy change, energy the lock destroyed) [m/s, J, J]."""
        rho, j, r = self.rho[g], self.j_lock, self.r
        n = self.n_el
        big = (self.m_kin * r * r + self.j_lock_wheel
               + sum(j[k] * rho[k] ** 2 for k in range(k_coupled, n) if k not in dict(joining)))
        omega = v / r
        mom = big * omega + sum(j[k] * rho[k] * w for k, w in joining)
        inert = big + sum(j[k] * rho[k] ** 2 for k, _ in joining)
        omega2 = mom / inert
        e_before = 0.5 * big * omega ** 2 + sum(0.5 * j[k] * w * w for k, w in joining)
        e_after = 0.5 * inert * omega2 ** 2
        rotors = 0.5 * (big - self.m_kin * r * r) * (omega2 ** 2 - omega ** 2) + sum(
            0.5 * j[k] * ((rho[k] * omega2) ** 2 - w * w) for k, w in joining)
        return omega2 * r, rotors, e_before - e_after

    def _change_gear(self, v, g_new):
        """The synchroniser brings the shafts between the clutch and the gearbox to gear
        g_new's speed (their energy change against the vehicle is the gearbox's loss)."""
        g_old = self.gear
        self.gear = g_new
        if self.gi is None:
            return v
        r = self.r
        joining = [(k, self.rho[g_old][k] * v / r) for k in range(self.ci + 1, self.gi + 1)]
        v2, rotors, lost = self._lock(v, joining, self.gi + 1, g_new)
        self.inertia_j += rotors
        self.loss[self.gi] += lost
        return v2

    # ------------------------------------------------------------------ one step
    def step(self, i, v0, a_cmd):
        """Advance one step from speed ``v0`` with the driver asking for ``a_cmd``:
        (speed at the step's end, whether the powertrain gave its all)."""
        h, r, ci = self.h, self.r, self.ci
        eng = self.engine
        gb = self.gearbox
        # the gear: the schedule's, a shift interrupting the drive where the clutch is locked
        if gb is not None and self.shift_left <= 0.0:
            g_new = gb.next_gear(self.gear, v0)
            if g_new != self.gear:
                if self.clutch_state == LOCKED:
                    self.clutch_state = OPEN
                    self.shift_left = self.shift_time if self.shift_time > 0 else h
                    self.w_e = self.rho[self.gear][0] * v0 / r
                v0 = self._change_gear(v0, g_new)
        g = self.gear
        rho = self.rho[g]
        moving = v0 > 0.0
        f_road = self.c0[i] + v0 * (self.c1[i] + self.c2[i] * v0)
        f_grade = self.fg[i]
        k_out = ci + 1                                  # the clutch's output shaft
        w_out = rho[k_out] * v0 / r
        shifting = self.shift_left > 0.0
        state = self.clutch_state
        # the driver's wheel torque: feed-forward road side + mass x asked acceleration
        k0 = 0 if state == LOCKED else k_out
        t_dem = (self.f_ff[i] + self.equivalent_mass(k0, g) * a_cmd) * r
        if t_dem > self.t_grip[i]:
            t_dem = self.t_grip[i]
        launching = w_out < self.launch_speed
        # the engine's share of the wheel torque (a hybrid's strategy splits it, and may stop
        # or start the engine); the rest is the machine's, or the brake's
        t_eng, state = self._share(i, v0, t_dem, g, state, shifting)
        if state == LOCKED and w_out < UNLOCK_SHARE * self.launch_speed:
            self.w_e = rho[0] * v0 / r
            state = SLIPPING if t_eng > 0.0 else OPEN
        elif state in (OPEN, SLIPPING) and not shifting and launching:
            state = SLIPPING if t_eng > 0.0 else OPEN
        # a launch slips as the controller asks; above the launch speed a slipping clutch is
        # closing after a shift
        controlled = launching
        closing = state == SLIPPING and not launching
        # open while rolling above the launch speed: the engine is brought to the clutch's output first
        syncing = state == OPEN and not shifting and not launching
        saturated = shifting or ((syncing or closing) and t_eng > 0.0)
        w_e0 = rho[0] * v0 / r if state == LOCKED else self.w_e
        t_max, t_ct = self.t_max(w_e0), self.t_ct(w_e0)
        t_acc = self.p_acc / w_e0 if w_e0 > 0 else 0.0
        t_c = want_c = ask = 0.0
        if state == OFF:
            t_cmd = t_max = t_ct = t_acc = 0.0
        elif state == LOCKED:
            t_cmd = self._back(t_eng, 0, g) + t_acc
            if t_cmd >= t_max:
                t_cmd, saturated = t_max, True
            elif t_cmd < t_ct:
                t_cmd = t_ct
        else:
            # speed control: the launch speed while launching, the clutch output's in a shift
            # and while the clutch closes after it, idle with the clutch open
            if state == OPEN and not shifting and not syncing:
                w_target = eng.idle_speed
            else:
                w_target = max(self.launch_speed, w_out)
            if state == SLIPPING:
                if controlled:
                    want_c = max(0.0, self._back(t_eng, k_out, g)) if w_e0 > w_out else 0.0
                    if self.slip_torque is not None and want_c > self.slip_torque:
                        want_c, saturated = self.slip_torque, True
                else:
                    # closing after a shift: the clutch carries what the driver asks of the engine
                    # and the torque that brings the two sides together in SYNC_TIME_S, the faster
                    # side driving, at most its Eq. (12) slip torque where the file gives one
                    dw = w_e0 - w_out
                    ask = max(0.0, self._back(t_eng, k_out, g)) if dw > 0 else 0.0
                    want_c = math.copysign(ask + self.j_e * abs(dw) / SYNC_TIME_S, dw)
                    if self.slip_torque is not None and abs(want_c) > self.slip_torque:
                        want_c = math.copysign(self.slip_torque, dw)
                    # and no more than the tyres carry (what the clutch gives reaches the wheels)
                    grip = abs(self._back(math.copysign(self.t_grip[i], dw), k_out, g))
                    if abs(want_c) > grip:
                        want_c = math.copysign(grip, dw)
            # holding a speed (idle, a launch) it is gentle; bringing the engine to its clutch's
            # output (a shift, an open clutch closing, a slipping one after a shift) it is quick
            tau_speed = SYNC_TIME_S if (shifting or syncing or closing) else self.tau_speed
            t_cmd = t_acc + (ask if closing else want_c) + self.j_e * (w_target - w_e0) / tau_speed
            t_cmd = min(max(t_cmd, t_ct), t_max)
        # Eq. (2): the torque rises behind the lag (the boost builds); cutting fuel drops it at once
        t_e = self.t_e + (t_cmd - self.t_e) * self.lag if t_cmd > self.t_e else t_cmd
        t_e = min(max(t_e, t_ct), t_max)
        self.t_e = t_e
        # what reaches the wheels, the brake, the acceleration
        if state == LOCKED:
            tau, k0 = t_e - t_acc, 0
        else:
            k0 = k_out
            if state == SLIPPING and controlled:
                # the clutch carries what is asked, at most what the engine gives while it
                # holds its speed (its speed above the launch speed lends its inertia's energy)
                avail = t_e - t_acc + self.j_e * (w_e0 - self.launch_speed) / self.tau_speed
                t_c = min(want_c, max(0.0, avail))
                if t_c < want_c - 1e-9:
                    saturated = True
            elif state == SLIPPING:
                t_c = want_c
            tau = t_c
        if self.kj is not None:
            # what the tyres still carry besides the engine's side: a machine's drive within it
            self.grip_left = self.t_grip[i] - self._engine_side_at_wheels(tau, k0, g)
        saturated = self._machine(i, v0, g, saturated)
        if self.kj is None:
            t_drive, first = self._steady(tau, k0, g), None
        else:
            first = self._pass(tau, 0.0, k0, g)             # steady: the drive torque, and the solve's start
            t_drive = first[0]
        # the friction brake only where the driver brakes (a drive above what is asked is left to
        # the driver's next step, not braked away)
        t_brake = min(0.0, t_dem - t_drive) if t_dem < 0.0 else 0.0
        a, pas = self._solve(tau, k0, g, t_brake, f_road + f_grade, self.a_last, first)
        if not moving and (a <= 0.0 or t_dem <= 0.0 or self.stand[i]):
            # standing and asked to stand (or unable to move off): the brake holds the bus, on a
            # downhill too; no road load on a standing bus
            a, f_road, f_grade = 0.0, 0.0, 0.0
            pas = pas if self._holds(pas, a) else self._pass(tau, a, k0, g)
            t_brake = -self._wheel_torque(pas, a)
        elif v0 + a * h < 0.0:
            # the bus stops within the step: the brake eases off to stop it at its end
            a = -v0 / h
            pas = pas if self._holds(pas, a) else self._pass(tau, a, k0, g)
            t_brake = min(0.0, r * (self.m_kin * a + f_road + f_grade) - self._wheel_torque(pas, a))
        self.a_last = a
        v1 = v0 + a * h
        vm = 0.5 * (v0 + v1)
        # engine speed, the clutch's loss and the rotors' energy over the step
        if state == LOCKED:
            w_em = rho[0] * vm / r
        elif state == OFF:
            w_em = 0.0
        else:
            alpha_e = (t_e - t_acc - t_c) / self.j_e
            w_e1 = self.w_e + alpha_e * h
            if w_e1 < 0.5 * eng.idle_speed:          # the controller would never let it stall
                w_e1 = 0.5 * eng.idle_speed
                alpha_e = (w_e1 - self.w_e) / h
            w_em = 0.5 * (self.w_e + w_e1)
            self.w_e = w_e1
            self.loss[ci] += t_c * (w_em - rho[k_out] * vm / r) * h
            self.inertia_j += self.j_e * alpha_e * w_em * h
        self.acc_j += t_acc * w_em * h
        self._record_chain(pas, a, vm)
        rec = self.rec
        rec["vm"][i], rec["accel"][i], rec["f_road"][i], rec["f_grade"][i] = vm, a, f_road, f_grade
        rec["t_wheel"][i], rec["w_wheel"][i], rec["brake_torque"][i] = t_dem, vm / r, t_brake
        rec["engine_speed"][i], rec["engine_torque"][i], rec["gear"][i] = w_em, t_e, g + 1
        self.rec_clutch[i] = "shifting" if shifting else state
        self._after(i, v0, vm, g, state)
        # the clutch's next state
        w_out1 = rho[k_out] * v1 / r
        if shifting:
            self.shift_left -= h
            if self.shift_left <= 1e-12:
                self.shift_left = 0.0
                if abs(self.w_e - w_out1) <= max(SYNC_TOL_RAD_S, SYNC_SHARE * w_out1):
                    v1, state = self._lock_engine(v1, g), LOCKED
                else:
                    state = SLIPPING                             # the clutch closes through slip
        elif syncing and abs(self.w_e - w_out1) <= max(SYNC_TOL_RAD_S, SYNC_SHARE * w_out1):
            v1, state = self._lock_engine(v1, g), LOCKED        # synchronised: the clutch closes
        elif state == SLIPPING:
            before, after = w_e0 - w_out, self.w_e - w_out1
            if (after <= SYNC_TOL_RAD_S if controlled
                    else (before * after <= 0.0 or abs(after) <= max(SYNC_TOL_RAD_S, SYNC_SHARE * w_out1))):
                v1, state = self._lock_engine(v1, g), LOCKED    # the speeds have met
        self.clutch_state = state
        return v1, saturated

    # ------------------------------------------------------------------ a hybrid's hooks
    def _share(self, i, v0, t_dem, g, state, shifting):
        """(The engine's share of the wheel torque, the clutch's state): all of it."""
        return t_dem, state

    def _machine(self, i, v0, g, saturated) -> bool:
        """Set the machine's torque for this step (none here); returns ``saturated``."""
        return saturated

    def _after(self, i, v0, vm, g, state):
        """After the step: a hybrid moves its storage."""

    def full_load_acceleration(self, v: float, grade: float):
        """Steady state at speed ``v`` on ``grade`` with the driver asking for all there is:
        the clutch locked in the gear the schedule holds at that speed (reached from first
        gear), the engine's torque settled at full load (its lag done), the wheel torque
        within the grip.  Returns (acceleration [m/s²], mode: gear_N) or (None, mode) where
        the engine would leave its speed range."""
        g = self.gearbox.next_gear(0, v) if self.gearbox is not None else 0
        rho, r = self.rho[g], self.r
        w_e = rho[0] * v / r
        eng = self.engine
        if w_e > eng.speed_max * (1 + 1e-9) or rho[self.ci + 1] * v / r < self.launch_speed:
            return None, f"gear_{g + 1}"
        ch = self.graph.chassis
        tau = float(eng.max_torque(np.array([w_e]))[0]) - self.p_acc / w_e
        grip = float(ch.adhesion_limit(grade)) * r
        f_res = float(ch.road_force(v, grade)) + float(ch.grade_force(grade))
        if self._steady(tau, 0, g) > grip:
            # the wheels at their grip: the rotors accelerate with the vehicle
            return (grip / r - f_res) / self.m_eq[g][0], f"gear_{g + 1}"
        return self._solve(tau, 0, g, 0.0, f_res, 0.0)[0], f"gear_{g + 1}"

    def _lock_engine(self, v, g):
        """The clutch locks: the engine's side joins the wheels (momentum kept)."""
        joining = [(k, self.w_e) for k in range(self.ci + 1)]
        v2, rotors, lost = self._lock(v, joining, self.ci + 1, g)
        self.inertia_j += rotors
        self.loss[self.ci] += lost
        return v2

    def _record_chain(self, pas, a, vm):
        """Each element's loss and the rotors' energy over the step, at the mean speed, from
        the chain's pass that is exact at ``a``."""
        _, _, ts, ds, cs, a0, k0, g, side = pas
        rho, h, r = self.rho[g], self.h, self.r
        scale = vm / r * h
        loss = self.loss
        for m, (t, d, c) in enumerate(zip(ts, ds, cs)):
            k = k0 + m
            t_in = t + d * (a - a0)
            loss[k] += t_in * (rho[k] - c * rho[k + 1]) * scale
        self.inertia_j += (self.m_eq[g][k0] - self.m_kin) * a * vm * h
        if side is not None:
            self._record_side(side, a - a0, a, vm, g)

    def _record_side(self, side, da, a, vm, g):
        """A joining machine's gear loss and rotor energy (none on a conventional bus)."""
    # ------------------------------------------------------------------ the result
    def result(self, cycle, ref, speeds, driver):
        rec = {k: np.asarray(v, float) for k, v in self.rec.items()}
        eng = self.engine
        n = ref.steps
        w_e, t_e = rec["engine_speed"], rec["engine_torque"]
        fuel = np.asarray(eng.fuel_rate(np.minimum(w_e, eng.speed_max), t_e), float)
        clutch = np.asarray(self.rec_clutch)
        series = {
            "dt": np.full(n, ref.step_s), "vm": rec["vm"], "accel": rec["accel"], "grade": ref.grade,
            "f_road": rec["f_road"], "f_grade": rec["f_grade"], "t_wheel": rec["t_wheel"],
            "w_wheel": rec["w_wheel"], "brake_torque": rec["brake_torque"], "engine_speed": w_e,
            "engine_torque": t_e, "fuel_rate": fuel, "engine_on": np.ones(n, bool),
            "engine_idle": clutch == OPEN, "engine_start": np.zeros(n, bool), "engine_start_energy": np.zeros(n),
        }
        terms = {"accessories": self.acc_j}
        for e, loss in zip(self.path.elements, self.loss):
            terms[f"{e.name}_loss"] = loss
        terms["driveline_inertia"] = self.inertia_j
        gear = rec["gear"].astype(int)
        modes = [("standstill" if vm <= 0 else f"gear_{g}") for vm, g in zip(rec["vm"].tolist(), gear.tolist())]
        m = eng.model
        return ForwardResult(self.graph, cycle, ref, speeds, series, Ledger(terms), modes,
                             fuel_properties=(m.lhv_j_per_kg, m.density_kg_per_m3),
                             extra={"gear": gear, "clutch": clutch.tolist()},
                             clutch_slip_j=self.loss[self.ci], driver=driver)
