"""A machine with its storage, as the hybrid simulation sees it per step.

``ElectricDrive`` (M/G + battery) and ``HydraulicDrive`` (P/M + accumulator)
answer the same questions with plain floats (they run once per time step):
the storage level (SOC, or gas pressure), the largest traction and braking
torque the machine and its storage allow this step, and what a chosen torque
does to the storage.
"""

from __future__ import annotations

import math

import numpy as np

from hesbus_cli.components.electric import Battery, ElectricMachine
from hesbus_cli.components.hydraulic import Accumulator, PumpMotor


class ElectricDrive:
    kind = "soc"

    def __init__(self, machine: ElectricMachine, battery: Battery, accessory_power: float = 0.0):
        self.machine = machine
        self.battery = battery
        self.accessory_power = accessory_power
        # terminal power kept back from traction this step (an engine start's cranking)
        self.reserve = 0.0

    def state_of(self, level: float) -> float:
        return level

    def level_of(self, state: float) -> float:
        return state

    def traction_cap(self, w: float, soc: float, dt: float) -> float:
        p_dis, _ = self.battery.power_limits(soc, dt)
        p_dis -= self.accessory_power + self.reserve   # kept for the accessories while the engine is off
        env = self.machine.max_torque(w)
        if env <= 0 or p_dis <= 0:
            return 0.0
        return max(0.0, min(env, self.machine.torque_for_power(w, p_dis)))

    def regen_cap(self, w: float, soc: float, dt: float) -> float:
        """Largest braking torque (positive number): within the envelope and the
        battery's charge limit, and no more than the torque that returns the most
        power (beyond it the copper loss eats what extra braking brings)."""
        _, p_chg = self.battery.power_limits(soc, dt)
        p_chg += self.accessory_power         # the accessories use part of what comes back
        env = self.machine.max_torque(w)
        if env <= 0 or p_chg <= 0 or w <= 0:
            return 0.0
        cap = min(env, self.machine.best_regen_torque(w))
        if -self.machine.electric_power(w, -cap) > p_chg:
            # the battery takes less than the machine could return: the torque that returns p_chg
            cap = -self.machine.torque_for_power(w, -p_chg)
        # only worth it where it returns energy
        return cap if self.machine.electric_power(w, -cap) < 0 else 0.0

    def returns_power(self, w: float, t: float) -> bool:
        """Whether braking torque t gives the battery power (more than the machine's losses)."""
        return self.machine.electric_power(w, t) < 0

    def apply(self, w: float, t: float, soc: float, dt: float, engine_on: bool, extra: float = 0.0):
        """New SOC and the step's record (current A, machine electric power W,
        terminal power W); ``extra``: terminal power drawn besides (an engine start's
        cranking), in the current and the terminal power."""
        p_el = self.machine.electric_power(w, t) if t != 0.0 else 0.0
        p_term = p_el + (0.0 if engine_on else self.accessory_power) + extra
        i = self.battery.current(p_term)
        soc_new = soc - i * dt / (self.battery.capacity_ah * 3600.0)
        return soc_new, i, p_el, p_term


    # ------------------------------------------------------------------ on arrays (an optimiser's candidates)
    def power_limits_array(self, soc, dt):
        """``Battery.power_limits`` on arrays of SOC."""
        b = self.battery
        v, r, q = b.open_circuit_voltage, b.internal_resistance, b.capacity_ah * 3600.0
        i_dis = np.minimum(b.max_current, np.maximum(0.0, (soc - b.soc_min) * q / dt))
        if r > 0:
            i_dis = np.minimum(i_dis, v / (2 * r))
        i_chg = np.minimum(b.max_current, np.maximum(0.0, (b.soc_max - soc) * q / dt))
        return v * i_dis - r * i_dis * i_dis, v * i_chg + r * i_chg * i_chg

    def apply_array(self, w, t, soc, dt, extra=0.0, memo=None):
        """``apply`` for candidate torques t (broadcast against soc): (SOC after, the
        torque done: t, feasible).  ``extra``: terminal power drawn besides (the
        accessories while the engine is stopped).  Feasible: within the machine's
        envelope, a generating torque no more than the one that returns the most power
        and returning power, the terminal power within the battery's limits.  ``memo``
        (a dict): the machine's part (its electric power, its envelope's feasibility),
        kept there for a second call with the same w and t (another ``extra``)."""
        m = self.machine
        t = np.asarray(t, dtype=float)
        if memo is not None and "machine" in memo:
            p_el, ok_m = memo["machine"]
        else:
            p_el = np.where(t == 0.0, 0.0, m.electric_power_array(w, t))    # not energised at 0, as ``apply``
            tau = np.abs(t)
            best = m.model.best_regen_torque_array(w)
            ok_m = (tau <= m.max_torque_array(w) * (1 + 1e-9) + 1e-9) \
                & (~(t < 0) | ((tau <= best * (1 + 1e-9) + 1e-9) & (p_el < 0)))
            if memo is not None:
                memo["machine"] = (p_el, ok_m)
        p_term = p_el + extra
        current = self.battery.current_array(p_term)
        soc_new = soc - current * dt / (self.battery.capacity_ah * 3600.0)
        p_dis, p_chg = self.power_limits_array(soc, dt)
        ok = ok_m & (p_term <= p_dis * (1 + 1e-9) + 1e-6) & (p_term >= -p_chg * (1 + 1e-9) - 1e-6)
        return soc_new, np.broadcast_to(t, np.shape(soc_new)), ok

    def torque_range_array(self, w, soc):
        """(largest generating torque as a negative number, largest driving torque) the
        machine's envelope allows at speed w, whatever the battery: its limits are
        ``apply_array``'s feasibility.  Generating no more than the torque that
        returns the most power, and only while turning."""
        w = np.asarray(w, dtype=float)
        env = self.machine.max_torque_array(w)
        gen = np.where(w > 0, np.minimum(env, self.machine.model.best_regen_torque_array(w)), 0.0)
        shape = np.broadcast_shapes(np.shape(w), np.shape(soc))
        return np.broadcast_to(-gen, shape), np.broadcast_to(env, shape)

    def energy_array(self, soc):
        """Energy the SOC stands for [J] (open-circuit voltage × charge)."""
        return self.battery.energy_j * np.asarray(soc, dtype=float)


class HydraulicDrive:
    kind = "pressure"

    def __init__(self, pm: PumpMotor, acc: Accumulator, fill_to_pressure: float | None = None):
        """``fill_to_pressure``: the strategy's regeneration limit (p_h); the unit pumps
        until the gas reaches it within a step and stops, instead of pumping a whole
        step from just below it."""
        self.pm = pm
        self.acc = acc
        self.sqrt_eta = math.sqrt(acc.efficiency)
        self.v_fill_min = acc.gas_volume_min
        if fill_to_pressure is not None:
            self.v_fill_min = max(acc.gas_volume_min, acc.gas_volume(fill_to_pressure))

    def state_of(self, pressure: float) -> float:
        return self.acc.gas_volume(pressure)

    def level_of(self, gas_volume: float) -> float:
        return self.acc.pressure(gas_volume)

    def traction_cap(self, w: float, v_gas: float, dt: float) -> float:
        p = self.acc.pressure(v_gas)
        dp = p * self.sqrt_eta - self.pm.reservoir_pressure
        t_mot, _ = self.pm.torque_limits(w, dp)
        if t_mot <= 0 or w <= 0:
            return t_mot
        # fluid left: the gas may expand to its largest volume this step (leakage included)
        q_max = (self.acc.gas_volume_max - v_gas) / dt
        return min(t_mot, self.pm.torque_for_flow(w, q_max, dp))

    def regen_cap(self, w: float, v_gas: float, dt: float) -> float:
        p = self.acc.pressure(v_gas)
        dp = p / self.sqrt_eta - self.pm.reservoir_pressure
        _, t_pump = self.pm.torque_limits(w, dp)
        if t_pump <= 0 or w <= 0:
            return 0.0
        if v_gas <= self.v_fill_min * (1 + 1e-12):
            return 0.0                       # full: nothing more goes in
        # pumping below the unit's own losses returns nothing; where the accumulator
        # fills within the step, ``apply`` pumps at this torque until it is full
        x, q = self.pm.operate(w, -t_pump, dp)
        return t_pump if q < 0 else 0.0

    def apply(self, w: float, t: float, v_gas: float, dt: float, engine_on: bool):
        """New gas volume and the step's record (flow m³/s out of the accumulator,
        displacement fraction, gas pressure Pa, port pressure Pa, the shaft torque
        achieved: less than t where the accumulator ran full or empty)."""
        acc = self.acc
        p = acc.pressure(v_gas)
        if t == 0.0:
            return v_gas, 0.0, 0.0, p, p, 0.0
        factor = self.sqrt_eta if t > 0 else 1.0 / self.sqrt_eta
        e0 = acc.stored_energy(v_gas)
        # The gas pressure over the step is the mean one, (E(V0) - E(V1)) / (V1 - V0):
        # a predictor with the pressure at the start, then two corrections.
        for _ in range(3):
            x, q = self.pm.operate(w, t, p * factor - self.pm.reservoir_pressure)
            if q < 0:      # fluid in: the gas shrinks, to the fill limit (p_h) at most
                v_new = min(v_gas, max(self.v_fill_min, v_gas + q * dt))
            else:          # fluid out: the gas expands, to its largest volume at most
                v_new = max(v_gas, min(acc.gas_volume_max, v_gas + q * dt))
            dv = v_new - v_gas
            if abs(dv) < 1e-15:
                break
            p = (e0 - acc.stored_energy(v_new)) / dv
        q_asked = q
        q = (v_new - v_gas) / dt
        if abs(q - q_asked) > 1e-12:
            # the gas reached a volume limit within the step: the unit works at this
            # torque and flow until then and stops, so the step's mean torque is the
            # fraction of the step it worked (not a small displacement all step long,
            # where its own losses would eat the flow)
            t = t * (q / q_asked) if q_asked != 0 else 0.0
        return v_new, q, x, p, p * factor, t

    # ------------------------------------------------------------------ on arrays (an optimiser's candidates)
    def _gas_after(self, v_gas, v_asked):
        """The gas volume after a step that would take it to ``v_asked``: fluid in (it shrinks)
        to the fill limit (p_h) at most, fluid out to its largest volume at most (``apply``)."""
        return np.where(v_asked < v_gas, np.minimum(v_gas, np.maximum(self.v_fill_min, v_asked)),
                        np.maximum(v_gas, np.minimum(self.acc.gas_volume_max, v_asked)))

    def _mean_pressure(self, v_gas, v_new, e0, p):
        """The step's mean gas pressure (E(V0) − E(V1)) / (V1 − V0), ``p`` where the gas did not move."""
        acc = self.acc
        n, v_max = acc.polytropic_index, acc.gas_volume_max
        p0v0 = acc.precharge_pressure * v_max
        dv = v_new - v_gas
        moved = np.abs(dv) >= 1e-15
        p_new = acc.precharge_pressure * (v_max / v_new) ** n
        return np.where(moved, (e0 - (p_new * v_new - p0v0) / (n - 1)) / np.where(moved, dv, 1.0), p)

    @staticmethod
    def _torque_done(t, q, q_done):
        """The step's mean torque where the gas reached a volume limit within it (``apply``)."""
        clipped = np.abs(q_done - q) > 1e-12
        return np.where(clipped, t * (q_done / np.where(q != 0, q, np.inf)), t)

    def apply_array(self, w, t, v_gas, dt, extra=0.0, corrections: int = 2):
        """``apply`` for candidate torques t (broadcast against v_gas): (gas volume after,
        the torque done, feasible): within the unit's limits at the step's starting
        pressure, and a pumping torque only where it moves fluid in (beyond the unit's
        losses); the accumulator running full or empty within the step does less, as
        ``apply`` does.  ``extra`` is unused (an accumulator powers no accessories);
        ``corrections`` of the mean pressure after the predictor (``apply``'s two; 0: the
        pressure at the start of the step, for a controller's estimate)."""
        acc, pm = self.acc, self.pm
        t, v_gas = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(v_gas, dtype=float))
        n, p0v0, v_max = acc.polytropic_index, acc.precharge_pressure * acc.gas_volume_max, acc.gas_volume_max
        p = acc.precharge_pressure * (v_max / v_gas) ** n
        motoring = t > 0
        factor = np.where(motoring, self.sqrt_eta, 1.0 / self.sqrt_eta)
        p_res = pm.reservoir_pressure
        t_mot, t_pump = pm.torque_limits_array(w, p * factor - p_res)
        e0 = (p * v_gas - p0v0) / (n - 1)
        v_new, q = v_gas, 0.0
        for _ in range(1 + corrections):
            _, q = pm.operate_array(w, t, p * factor - p_res)
            v_new = self._gas_after(v_gas, v_gas + q * dt)
            p = self._mean_pressure(v_gas, v_new, e0, p)
        t_done = self._torque_done(t, q, (v_new - v_gas) / dt)
        ok = np.where(motoring, t <= t_mot * (1 + 1e-9) + 1e-9,
                      (t >= 0) | ((-t <= t_pump * (1 + 1e-9) + 1e-9) & (q < 0)
                                  & (v_gas > self.v_fill_min * (1 + 1e-12))))
        return v_new, t_done, ok

    def limits_from(self, w, v_gas: float, terms=None) -> tuple:
        """From one gas volume (a float), at speeds w: (pressure, motoring and pumping port
        pressures as ``apply_array`` sees them, the largest motoring torque, the largest
        pumping torque as ``apply_array`` bounds it, and as ``torque_range_array`` does
        (its own rounding of the port pressure)) for ``apply_from`` and the candidates;
        ``terms``: the unit's ``speed_terms_array(w)``, where the caller keeps them."""
        acc, pm = self.acc, self.pm
        w = np.abs(np.asarray(w, dtype=float))
        terms = terms if terms is not None else pm.speed_terms_array(w)
        p = acc.precharge_pressure * (acc.gas_volume_max / float(v_gas)) ** acc.polytropic_index
        p_res = pm.reservoir_pressure
        dp_m, dp_p = p * self.sqrt_eta - p_res, p * (1.0 / self.sqrt_eta) - p_res   # apply_array's p * factor
        t_mot, _ = pm.torque_limits_array(w, dp_m, terms)
        _, t_pump = pm.torque_limits_array(w, dp_p, terms)
        dp_r = p / self.sqrt_eta - p_res
        t_pump_range = t_pump if dp_r == dp_p else pm.torque_limits_array(w, dp_r, terms)[1]
        return p, dp_m, dp_p, t_mot, t_pump, t_pump_range

    def apply_from(self, w, t, v_gas: float, dt, corrections: int = 2, limits=None):
        """``apply_array`` from one gas volume (a float) for candidate torques t (rows x
        candidates; w and dt per row, as columns), element by element the same operations,
        with less work: the pressure, the two port pressures (motoring, pumping) and the
        unit's limits at them once per row (``limits_from``, or ``limits`` where the
        caller has them), not per candidate.  Returns (gas volume after, torque done,
        feasible) as ``apply_array``.  The start's pressure is a float power here, as
        ``torque_range_array``'s for one gas volume, and numpy's on an array there: where
        numpy's array power rounds otherwise (numpy 2.4 on AVX-512, about one in twenty
        in the last bit) the numbers differ by that rounding."""
        acc, pm = self.acc, self.pm
        w = np.abs(np.asarray(w, dtype=float))
        t = np.asarray(t, dtype=float)
        n, p0v0, v_max = acc.polytropic_index, acc.precharge_pressure * acc.gas_volume_max, acc.gas_volume_max
        v = float(v_gas)
        p, dp_m, dp_p, t_mot, t_pump, _ = limits if limits is not None else self.limits_from(w, v)
        sq, inv, p_res = self.sqrt_eta, 1.0 / self.sqrt_eta, pm.reservoir_pressure
        motoring = t > 0
        e0 = (p * v - p0v0) / (n - 1)
        d, c_v, c_f, c_h, c_s, c_b, c_st = pm._array_constants()
        # the predictor: operate_array at the pressure at the start, two port pressures a row
        hyd, cvw = c_h * w * w, c_v * w
        fixed_m, fixed_p = cvw + c_f * dp_m, cvw + c_f * dp_p
        den = d * dp_m - hyd
        x = np.where(motoring, (t + fixed_m) / np.where(den != 0, den, np.inf),
                     np.maximum(0.0, (-t - fixed_p) / (d * dp_p + hyd)))
        dp = np.where(motoring, dp_m, dp_p)
        q_loss = (c_s + x * c_b * w) * dp + np.where(motoring, c_st * math.sqrt(max(dp_m, 0.0)),
                                                     c_st * math.sqrt(max(dp_p, 0.0)))
        dw = x * d * w
        q = np.where(motoring, dw + q_loss, q_loss - dw)
        off_t = t == 0.0
        off = off_t | (dp <= 0) if dp_m <= 0 or dp_p <= 0 else off_t
        q = np.where(off, 0.0, q)
        factor = None
        for k in range(1 + corrections):
            if k > 0:
                # operate_array at the mean pressures, the row's speed terms kept
                if factor is None:
                    factor = np.where(motoring, sq, inv)
                dp = p * factor - p_res
                fixed = cvw + c_f * dp
                den = d * dp - hyd
                x = np.where(motoring, (t + fixed) / np.where(den != 0, den, np.inf),
                             np.maximum(0.0, (-t - fixed) / (d * dp + hyd)))
                q_loss = (c_s + x * c_b * w) * dp + c_st * np.sqrt(np.maximum(dp, 0.0))
                dw = x * d * w
                q = np.where(off_t | (dp <= 0), 0.0, np.where(motoring, dw + q_loss, q_loss - dw))
            v_new = self._gas_after(v, v + q * dt)
            if k == corrections:
                break                       # the mean pressure after the last step is not used
            p = self._mean_pressure(v, v_new, e0, p)
        t_done = self._torque_done(t, q, (v_new - v) / dt)
        ok = np.where(motoring, t <= t_mot * (1 + 1e-9) + 1e-9,
                      (t >= 0) | ((-t <= t_pump * (1 + 1e-9) + 1e-9) & (q < 0) & (v > self.v_fill_min * (1 + 1e-12))))
        return v_new, t_done, ok

    def limits_of_interval(self, terms: tuple, v_gas: float) -> tuple:
        """``limits_from`` of one interval in plain floats: its unit's speed terms
        (``PumpMotor.speed_terms_array`` of its speed, each a float) and one gas volume
        give (pressure, the two port pressures, the largest motoring torque, the largest
        pumping torque as ``apply_array`` bounds it and as ``torque_range_array`` does),
        the very numbers the arrays give (``torque_limits_array``'s operations in its order,
        numpy's minimum and maximum by ``_np_min`` and ``_np_max``)."""
        acc, pm = self.acc, self.pm
        d, _, c_f, _, _, _, _ = pm._array_constants()
        _, rating, loss_w, fast_ok = terms
        p = acc.precharge_pressure * (acc.gas_volume_max / float(v_gas)) ** acc.polytropic_index
        p_res = pm.reservoir_pressure

        def limits(dp):
            if not (fast_ok and dp > 0):
                return 0.0, 0.0
            loss = loss_w + c_f * dp
            return _np_min(_np_max(0.0, d * dp - loss), rating), _np_min(d * dp + loss, rating)
        dp_m, dp_p = p * self.sqrt_eta - p_res, p * (1.0 / self.sqrt_eta) - p_res
        t_mot, _ = limits(dp_m)
        _, t_pump = limits(dp_p)
        dp_r = p / self.sqrt_eta - p_res
        t_pump_range = t_pump if dp_r == dp_p else limits(dp_r)[1]
        return p, dp_m, dp_p, t_mot, t_pump, t_pump_range

    def apply_interval_from(self, w: float, t, v_gas: float, dt: float, corrections: int, limits: tuple):
        """``apply_from`` of one interval (its speed w and dt floats, ``limits`` its
        ``limits_of_interval``) for candidate torques t (one row): element by element the
        same numbers with fewer and cheaper array operations.  Each candidate's branch
        (motoring where t > 0, else pumping) is one formula whose coefficients are gathered
        per candidate, with the interval's terms (numpy operates faster on two arrays than on
        an array and a float): the pumping branch's ``(-t - f) / (d dp + h)`` is
        ``(t + f) / (-d dp - h)`` and its flow ``Q_L - x d w`` is ``Q_L + x (-d) w``, negation
        being exact.  A gas volume within its limits moves as one clip, and where every
        candidate's stays strictly within them its torque is done (``_torque_done``'s test:
        the flow the step's volumes give differs from the asked one by at most a few
        roundings of v_max / dt, far below 1e-12 while v_max / dt < 1e3).  Returns (gas
        volume after, torque done, feasible) as ``apply_from``."""
        acc, pm = self.acc, self.pm
        n, v_max = acc.polytropic_index, acc.gas_volume_max
        p0v0 = acc.precharge_pressure * v_max
        v = float(v_gas)
        p, dp_m, dp_p, t_mot, t_pump = limits[:5]
        sq, inv = self.sqrt_eta, 1.0 / self.sqrt_eta
        d, c_v, c_f, c_h, c_s, c_b, c_st = pm._array_constants()
        w = abs(float(w))
        motoring = t > 0.0
        e0 = (p * v - p0v0) / (n - 1)
        hyd, cvw = c_h * w * w, c_v * w
        fixed_m, fixed_p = cvw + c_f * dp_m, cvw + c_f * dp_p
        den = d * dp_m - hyd
        c_mot, c_pump = t_mot * (1 + 1e-9) + 1e-9, t_pump * (1 + 1e-9) + 1e-9
        # arrays of the candidates' length: the constants, then per candidate (pumping, motoring)
        # the predictor's torque term, its divisor, x's floor, port pressure and leakage's root
        # term, ±d, the port factor, and the interval's terms (those names with a trailing _)
        zero, inf, one, k_s, k_b, k_f, k_st, p_res, v_top, v_fill_, p_pre, pv_pre, n_less, moved_min = \
            self._candidate_constants(len(t))
        fixed, divisor, floor, dp, root, d_signed, factor, w_, cvw_, hyd_, v_, dt_, e0_, p_, c_mot_, c_pump_ = np.array(
            [fixed_p, fixed_m, -(d * dp_p + hyd), den if den != 0 else math.inf, 0.0, -math.inf, dp_p, dp_m,
             c_st * math.sqrt(max(dp_p, 0.0)), c_st * math.sqrt(max(dp_m, 0.0)), -d, d, inv, sq, w, w, cvw, cvw,
             hyd, hyd, v, v, dt, dt, e0, e0, p, p, c_mot, c_mot, -c_pump, -c_pump]).reshape(16, 2)[:, motoring.view(np.int8)]
        x = np.maximum(floor, (t + fixed) / divisor)
        q = (k_s + x * k_b * w_) * dp + root + x * d_signed * w_
        off_t = t == zero
        q = np.where(off_t | (dp <= zero) if dp_m <= 0 or dp_p <= 0 else off_t, zero, q)
        v_fill = self.v_fill_min
        within = v_fill <= v <= v_max
        p = p_
        for k in range(1 + corrections):
            if k > 0:
                # at the mean pressures, the interval's speed terms kept
                dp = p * factor - p_res
                fixed = cvw_ + k_f * dp
                den = d_signed * dp - hyd_
                x = np.maximum(floor, (t + fixed) / np.where(den != zero, den, inf))
                q_loss = (k_s + x * k_b * w_) * dp + k_st * np.sqrt(np.maximum(dp, zero))
                q = np.where(off_t | (dp <= zero), zero, q_loss + x * d_signed * w_)
            v_asked = v_ + q * dt_
            if k == corrections:
                break
            # within its limits the gas moves to the asked volume, clipped to them (``_gas_after``)
            v_new = np.minimum(v_top, np.maximum(v_fill_, v_asked)) if within else self._gas_after(v, v_asked)
            # ``_mean_pressure``
            dv = v_new - v_
            moved = np.abs(dv) >= moved_min
            p_new = p_pre * (v_top / v_new) ** n
            p = np.where(moved, (e0_ - (p_new * v_new - pv_pre) / n_less) / np.where(moved, dv, one), p)
        if (within and v_max < 1e3 * dt and v_asked[v_asked.argmin()] > v_fill
                and v_asked[v_asked.argmax()] < v_max):
            v_new, t_done = v_asked, t
        else:
            v_new = np.minimum(v_top, np.maximum(v_fill_, v_asked)) if within else self._gas_after(v, v_asked)
            t_done = self._torque_done(t, q, (v_new - v_) / dt_)
        if not c_mot > 0:
            ok = np.where(motoring, t <= c_mot, (t >= 0) | ((-t <= c_pump) & (q < 0) & (v > v_fill * (1 + 1e-12))))
        elif v > v_fill * (1 + 1e-12):
            # t <= c_mot holds where t <= 0; t >= 0 where t > 0; -t <= c_pump is t >= -c_pump
            ok = (t <= c_mot_) & ((t >= zero) | ((t >= c_pump_) & (q < zero)))
        else:
            ok = (t <= c_mot_) & (t >= zero)
        return v_new, t_done, ok

    def _candidate_constants(self, m: int) -> np.ndarray:
        """The constants ``apply_interval_from`` operates with, each an array of m candidates."""
        c = self.__dict__.get("_constants")
        if c is None or c.shape[1] != m:
            acc, pm = self.acc, self.pm
            _, _, c_f, _, c_s, c_b, c_st = pm._array_constants()
            values = (0.0, math.inf, 1.0, c_s, c_b, c_f, c_st, pm.reservoir_pressure, acc.gas_volume_max,
                      self.v_fill_min, acc.precharge_pressure, acc.precharge_pressure * acc.gas_volume_max,
                      acc.polytropic_index - 1, 1e-15)
            c = self.__dict__["_constants"] = np.repeat(np.array(values)[:, None], m, axis=1)
        return c

    def energy_array(self, v_gas):
        """Energy stored in the gas [J] at these gas volumes."""
        return self.acc.stored_energy_array(v_gas)

    def torque_range_array(self, w, v_gas):
        """(largest pumping torque as a negative number, largest motoring torque) at speed
        w from these gas volumes (at their pressures, through the port loss)."""
        p = self.acc.pressure_array(v_gas)
        t_mot, _ = self.pm.torque_limits_array(w, p * self.sqrt_eta - self.pm.reservoir_pressure)
        _, t_pump = self.pm.torque_limits_array(w, p / self.sqrt_eta - self.pm.reservoir_pressure)
        return -t_pump, t_mot


def _np_max(a: float, b: float) -> float:
    """``np.maximum`` of two floats (a NaN in either is the result), where ``max`` would drop one."""
    return a if a >= b or a != a else b


def _np_min(a: float, b: float) -> float:
    """``np.minimum`` of two floats (a NaN in either is the result)."""
    return a if a <= b or a != a else b
