"""Hydraulic drive: pump/motor (Eq. 9) and gas accumulator (Eq. 10).

``PumpMotor``: a displacement-controlled axial-piston unit.  Ideal torque
``x·d·Δp`` (Eq. 9 with η folded into the losses), ideal flow ``x·d·ω``, and
the Wilson-type losses of Pourmovahed et al. (1992)::

    flow loss   Q_L = Cs·d·Δp/μ + x·d·ω·Δp/B + Cst·d^(2/3)·√(2Δp/ρ)
    torque loss T_L = Cv·μ·d·ω + Cf·d·Δp + Ch·x·ρ·d^(5/3)·ω²/2

motoring: T = x d Δp − T_L, Q = x d ω + Q_L;  pumping: |T| = x d Δp + T_L,
Q = x d ω − Q_L.  d is the displacement per radian; the dimensionless
coefficients are the same for a larger unit, so the losses grow with d.

``Accumulator``: adiabatic gas spring p·V^n = p0·V0^n with the gas volume
between its maximum (precharge) and minimum; the paper's 96 % efficiency is a
lumped port loss, √η each way (discharging the unit sees p·√η, charging it
pushes against p/√η), so a full round trip returns 96 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class PumpMotorLosses:
    name: str
    cf: float
    ch: float
    cv: float
    cs: float
    cst: float
    mu: float      # Pa·s
    bulk: float    # Pa
    rho: float     # kg/m³


@dataclass
class PumpMotor:
    name: str
    shaft: str
    displacement_m3_per_rad: float
    losses: PumpMotorLosses
    max_speed: float            # rad/s
    max_torque: float           # N·m (rating)
    max_power: float            # W (rating)
    storage: str
    reservoir_pressure: float = 1e5
    inertia_kg_m2: float = 0.0

    def _torque_loss(self, x, w, dp):
        m, d = self.losses, self.displacement_m3_per_rad
        return m.cv * m.mu * d * abs(w) + m.cf * d * dp + m.ch * x * m.rho * d ** (5 / 3) * w * w / 2

    def _flow_loss(self, x, w, dp):
        m, d = self.losses, self.displacement_m3_per_rad
        return (m.cs * d * dp / m.mu + x * d * abs(w) * dp / m.bulk
                + m.cst * d ** (2 / 3) * math.sqrt(2 * max(dp, 0.0) / m.rho))

    def torque_limits(self, w: float, dp: float) -> tuple[float, float]:
        """(largest motoring torque, largest braking torque as a positive number) at x = 1,
        also within the rating (torque and power)."""
        if abs(w) > self.max_speed * (1 + 1e-9) or dp <= 0:
            return 0.0, 0.0
        d = self.displacement_m3_per_rad
        rating = self.max_torque if abs(w) < 1e-9 else min(self.max_torque, self.max_power / abs(w))
        t_mot = max(0.0, d * dp - self._torque_loss(1.0, w, dp))
        t_pump = max(0.0, d * dp + self._torque_loss(1.0, w, dp))
        return min(t_mot, rating), min(t_pump, rating)

    def operate(self, w: float, t: float, dp: float) -> tuple[float, float]:
        """Displacement fraction x and flow Q [m³/s] (> 0 out of the accumulator)
        for shaft torque t (> 0 motoring, < 0 pumping) at speed w and pressure dp."""
        if t == 0.0 or dp <= 0:
            return 0.0, 0.0
        m, d = self.losses, self.displacement_m3_per_rad
        hyd = m.ch * m.rho * d ** (5 / 3) * w * w / 2
        fixed = m.cv * m.mu * d * abs(w) + m.cf * d * dp
        w = abs(w)
        if t > 0:
            x = (t + fixed) / (d * dp - hyd)
            return x, x * d * w + self._flow_loss(x, w, dp)
        x = max(0.0, (-t - fixed) / (d * dp + hyd))
        return x, -(x * d * w - self._flow_loss(x, w, dp))

    def _array_constants(self):
        """The loss coefficients folded for the array twins (computed once)."""
        c = self.__dict__.get("_c")
        if c is None:
            m, d = self.losses, self.displacement_m3_per_rad
            c = self.__dict__["_c"] = (d, m.cv * m.mu * d, m.cf * d, m.ch * m.rho * d ** (5 / 3) / 2, m.cs * d / m.mu,
                                       d / m.bulk, m.cst * d ** (2 / 3) * math.sqrt(2 / m.rho))
        return c

    def speed_terms_array(self, w) -> tuple:
        """What of ``torque_limits_array`` depends on the speed alone, for a caller that asks
        at several pressures: (|w|, the rating, the speed's torque loss, within the speed limit)."""
        _, c_v, _, c_h, _, _, _ = self._array_constants()
        w = np.abs(w)
        rating = np.minimum(self.max_torque, self.max_power / np.maximum(w, 1e-9))
        return w, rating, (c_v + c_h * w) * w, w <= self.max_speed * (1 + 1e-9)

    def speed_terms(self, w: float) -> tuple:
        """``speed_terms_array`` of one speed in plain floats, the same numbers (numpy's
        minimum: the rating where it is not above the power's torque)."""
        _, c_v, _, c_h, _, _, _ = self._array_constants()
        w = abs(w)
        at_power = self.max_power / (w if w >= 1e-9 else 1e-9)
        rating = self.max_torque if self.max_torque <= at_power else at_power
        return w, rating, (c_v + c_h * w) * w, w <= self.max_speed * (1 + 1e-9)

    def torque_limits_array(self, w, dp, terms=None):
        """``torque_limits`` on arrays (w and dp broadcast); ``terms``: ``speed_terms_array(w)``."""
        d, _, c_f, _, _, _, _ = self._array_constants()
        w, rating, loss_w, fast_ok = terms if terms is not None else self.speed_terms_array(w)
        dp = np.asarray(dp, dtype=float)
        loss = loss_w + c_f * dp
        ok = fast_ok & (dp > 0)
        t_mot = np.where(ok, np.minimum(np.maximum(0.0, d * dp - loss), rating), 0.0)
        t_pump = np.where(ok, np.minimum(d * dp + loss, rating), 0.0)
        return t_mot, t_pump

    def operate_array(self, w, t, dp):
        """``operate`` on arrays (w, t and dp broadcast): (x, Q)."""
        d, c_v, c_f, c_h, c_s, c_b, c_st = self._array_constants()
        w, t, dp = np.abs(w), np.asarray(t, dtype=float), np.asarray(dp, dtype=float)
        hyd = c_h * w * w
        fixed = c_v * w + c_f * dp
        motoring = t > 0
        den = d * dp - hyd
        x = np.where(motoring, (t + fixed) / np.where(den != 0, den, np.inf),
                     np.maximum(0.0, (-t - fixed) / (d * dp + hyd)))
        dpp = np.maximum(dp, 0.0)
        q_loss = (c_s + x * c_b * w) * dp + c_st * np.sqrt(dpp)
        dw = x * d * w
        q = np.where(motoring, dw + q_loss, q_loss - dw)
        off = (t == 0.0) | (dp <= 0)
        return np.where(off, 0.0, x), np.where(off, 0.0, q)

    def motoring_at_most(self, w: float, dp, t_asked: float) -> tuple:
        """The motoring torque t = min(t_asked, the largest at port pressures dp) at one speed w
        (``torque_limits_array``'s first, ``np.minimum``) and ``operate_array``'s flow at it
        where t > 0 (elsewhere not its value): the same operations on those elements, those the
        two share (d dp, Cf d dp) once, for a caller that asks one torque (an engine's crank)."""
        d, c_v, c_f, c_h, c_s, c_b, c_st = self._array_constants()
        w, rating, loss_w, fast_ok = self.speed_terms(w)
        d_dp, f_dp = d * dp, c_f * dp
        t_mot = (np.where(dp > 0.0, np.minimum(np.maximum(0.0, d_dp - (loss_w + f_dp)), rating), 0.0) if fast_ok
                 else np.zeros(np.shape(dp)))
        t = np.minimum(t_asked, t_mot)
        den = d_dp - c_h * w * w
        x = (t + (c_v * w + f_dp)) / np.where(den != 0, den, np.inf)
        return t, x * d * w + ((c_s + x * c_b * w) * dp + c_st * np.sqrt(np.maximum(dp, 0.0)))

    def torque_for_flow(self, w: float, q: float, dp: float) -> float:
        """Shaft torque at which the unit passes flow q (> 0 out of the
        accumulator, motoring; < 0 into it, pumping): operate() inverted."""
        m, d = self.losses, self.displacement_m3_per_rad
        w = abs(w)
        if w <= 0 or dp <= 0:
            return 0.0
        q_l0 = m.cs * d * dp / m.mu + m.cst * d ** (2 / 3) * math.sqrt(2 * dp / m.rho)
        if q > 0:
            x = max(0.0, (q - q_l0) / (d * w * (1 + dp / m.bulk)))
            return max(0.0, x * d * dp - self._torque_loss(x, w, dp))
        x = max(0.0, (-q + q_l0) / (d * w * (1 - dp / m.bulk)))
        return -(x * d * dp + self._torque_loss(x, w, dp))

    def efficiency(self, x: float, w: float, dp: float, motoring: bool) -> float:
        """Overall efficiency at displacement fraction x (volumetric × mechanical)."""
        d = self.displacement_m3_per_rad
        qi, ti = x * d * w, x * d * dp
        ql, tl = self._flow_loss(x, w, dp), self._torque_loss(x, w, dp)
        if motoring:
            t, q = ti - tl, qi + ql
            return max(0.0, t * w / (q * dp)) if q > 0 else 0.0
        t, q = ti + tl, qi - ql
        return max(0.0, q * dp / (t * w)) if t * w > 0 else 0.0


@dataclass
class Accumulator:
    name: str
    precharge_pressure: float    # Pa, at the largest gas volume
    gas_volume_max: float        # m³
    gas_volume_min: float        # m³
    polytropic_index: float
    efficiency: float            # round trip
    max_pressure: float          # Pa

    def pressure(self, gas_volume: float) -> float:
        """Eq. (10): p V^n = p0 V0^n."""
        return self.precharge_pressure * (self.gas_volume_max / gas_volume) ** self.polytropic_index

    def gas_volume(self, pressure: float) -> float:
        return self.gas_volume_max * (self.precharge_pressure / pressure) ** (1 / self.polytropic_index)

    def stored_energy(self, gas_volume: float) -> float:
        """Work done on the gas from precharge: (p V − p0 V0) / (n − 1) [J]."""
        n = self.polytropic_index
        return (self.pressure(gas_volume) * gas_volume - self.precharge_pressure * self.gas_volume_max) / (n - 1)

    def pressure_array(self, gas_volume):
        return self.precharge_pressure * (self.gas_volume_max / np.asarray(gas_volume, dtype=float)) ** self.polytropic_index

    def stored_energy_array(self, gas_volume):
        v = np.asarray(gas_volume, dtype=float)
        n = self.polytropic_index
        return (self.pressure_array(v) * v - self.precharge_pressure * self.gas_volume_max) / (n - 1)

    @property
    def port_factor(self) -> float:
        return math.sqrt(self.efficiency)

    @property
    def min_pressure(self) -> float:
        return self.precharge_pressure

    @property
    def full_pressure(self) -> float:
        """Pressure at the smallest gas volume (the file is refused where it exceeds max_pressure)."""
        return self.pressure(self.gas_volume_min)
