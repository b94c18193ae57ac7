"""Electric drive: motor/generator and battery (paper Section 4.2).

``ElectricMachine``: torque envelope (constant torque to the base speed, then
constant power) and the loss model
``P_loss = k_c T² + k_s ω|T| / (1 + ω/ω_s) + k_h ω + k_e ω²`` with k_c and k_s
by quadrant (fitted by ``tools/fit_machine_losses.py``), scaled to a rating like the engine
(speed by ``s_n``, torque by ``s_t``, losses by ``s_n s_t`` at corresponding
points, so efficiency is unchanged there).  Electrical power at the DC bus:
``P_el = T ω + P_loss`` (positive drawing from the battery).

``Battery``: internal-resistance model at a constant open-circuit voltage
(600 V in the paper); SOC by Ah counting, Eq. (4); the current limit (10 C).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np


@dataclass
class MachineLossModel:
    """P_loss = k_c T² + k_s ω|T| / (1 + ω/ω_s) + k_h ω + k_e ω² with a
    torque/power/speed envelope; k_c and k_s by quadrant (T > 0 motoring, T < 0
    generating).  At a given speed the loss is A T² + B |T| + C, so the
    electric power is a quadratic in the torque on either side of zero."""

    name: str
    max_torque: float            # N·m
    max_power: float             # W
    max_speed: float             # rad/s
    copper_motoring: float       # k_c, W per (N·m)²
    copper_generating: float
    load_motoring: float         # k_s, share of the shaft power at low speed
    load_generating: float
    load_knee_speed: float       # ω_s, rad/s (> 0)
    no_load_linear: float        # k_h, W per rad/s
    no_load_quadratic: float     # k_e, W per (rad/s)²

    def scaled(self, max_power: float, max_torque: float) -> "MachineLossModel":
        s_t = max_torque / self.max_torque
        s_n = (max_power / max_torque) / (self.max_power / self.max_torque)
        return MachineLossModel(self.name, max_torque, max_power, self.max_speed * s_n,
                                self.copper_motoring * s_n / s_t, self.copper_generating * s_n / s_t,
                                self.load_motoring, self.load_generating, self.load_knee_speed * s_n,
                                self.no_load_linear * s_t, self.no_load_quadratic * s_t / s_n)

    def envelope(self, w: float) -> float:
        w = abs(w)
        if w > self.max_speed * (1 + 1e-9):
            return 0.0
        return self.max_torque if w <= 1e-9 else min(self.max_torque, self.max_power / w)

    def _load(self, w: float, share: float) -> float:
        """B: k_s ω / (1 + ω/ω_s), w ≥ 0."""
        return share * w / (1.0 + w / self.load_knee_speed)

    def loss(self, w: float, t: float) -> float:
        w = abs(w)
        if t >= 0:
            a, b = self.copper_motoring, self._load(w, self.load_motoring)
        else:
            a, b, t = self.copper_generating, self._load(w, self.load_generating), -t
        return (a * t + b) * t + (self.no_load_linear + self.no_load_quadratic * w) * w

    def torque_for_power(self, w: float, p_el: float) -> float:
        """The torque whose electric power T ω + P_loss is p_el, on the efficient
        root (nearest zero): motoring above the no-load loss C, generating below it;
        0 if the machine cannot reach that power at this speed."""
        w = abs(w)
        c = (self.no_load_linear + self.no_load_quadratic * w) * w
        if p_el >= c:
            # A T² + (ω + B) T − (P − C) = 0
            a, b, d = self.copper_motoring, w + self._load(w, self.load_motoring), p_el - c
            den = b + math.sqrt(b * b + 4 * a * d)
            return 2 * d / den if den > 0 else 0.0
        # braking torque τ = −T: A τ² − (ω − B) τ + (C − P) = 0
        a, b, d = self.copper_generating, w - self._load(w, self.load_generating), c - p_el
        disc = b * b - 4 * a * d
        if b <= 0 or disc < 0:
            return 0.0
        return -2 * d / (b + math.sqrt(disc))

    def best_regen_torque(self, w: float) -> float:
        """Braking torque (positive) that returns the most power: (ω − B) / (2 A)
        (0 where braking returns nothing beyond the loss it causes)."""
        w = abs(w)
        b = w - self._load(w, self.load_generating)
        if b <= 0:
            return 0.0
        return b / (2 * self.copper_generating) if self.copper_generating > 0 else self.envelope(w)

    # ------------------------------------------------------------------ on arrays
    def loss_array(self, w, t):
        w, t = np.abs(w), np.asarray(t, dtype=float)
        motoring = t >= 0
        a = np.where(motoring, self.copper_motoring, self.copper_generating)
        share = np.where(motoring, self.load_motoring, self.load_generating)
        tau = np.abs(t)
        return (a * tau + share * w / (1.0 + w / self.load_knee_speed)) * tau \
            + (self.no_load_linear + self.no_load_quadratic * w) * w

    def envelope_array(self, w):
        w = np.abs(w)
        env = np.minimum(self.max_torque, self.max_power / np.maximum(w, 1e-9))
        return np.where(w > self.max_speed * (1 + 1e-9), 0.0, np.where(w <= 1e-9, self.max_torque, env))

    def best_regen_torque_array(self, w):
        w = np.abs(w)
        b = w - self.load_generating * w / (1.0 + w / self.load_knee_speed)
        if self.copper_generating > 0:
            best = b / (2 * self.copper_generating)
        else:
            best = self.envelope_array(w)
        return np.where(b > 0, best, 0.0)

    def regen_torque_for_power_array(self, w, p_returned):
        """Braking torque (positive) whose electric power is −p_returned (> 0 returned),
        the efficient root; 0 where it cannot be reached."""
        w = np.abs(w)
        b = w - self.load_generating * w / (1.0 + w / self.load_knee_speed)
        d = (self.no_load_linear + self.no_load_quadratic * w) * w + p_returned
        disc = b * b - 4 * self.copper_generating * d
        ok = (b > 0) & (disc >= 0)
        return np.where(ok, 2 * d / np.where(ok, b + np.sqrt(np.maximum(disc, 0.0)), 1.0), 0.0)


class MachineMap:
    """A measured machine: efficiency over speed × torque (both signs) and the
    torque envelope, from CSV.  Bilinear, exact at the grid points, held at the
    edges outside; scaled like the loss model."""

    def __init__(self, name, speed_rpm, torque_nm, efficiency, env_speed_rpm, env_torque_nm,
                 s_n=1.0, s_t=1.0):
        from hesbus_cli.components.maps import Grid2D
        self.name = name
        self._grid = Grid2D(np.asarray(speed_rpm) * math.pi / 30, torque_nm, efficiency)
        self._env_w = np.asarray(env_speed_rpm, dtype=float) * math.pi / 30
        self._env_t = np.asarray(env_torque_nm, dtype=float)
        self.s_n, self.s_t = s_n, s_t
        p = self._env_w * self._env_t
        self.max_torque = float(self._env_t.max()) * s_t
        self.max_power = float(p.max()) * s_t * s_n
        self.max_speed = float(self._env_w[-1]) * s_n
        self._args = (name, speed_rpm, torque_nm, efficiency, env_speed_rpm, env_torque_nm)

    def scaled(self, max_power: float, max_torque: float) -> "MachineMap":
        s_t = max_torque / (self.max_torque / self.s_t)
        base_speed = (self.max_power / self.s_t / self.s_n) / (self.max_torque / self.s_t)
        s_n = (max_power / max_torque) / base_speed
        return MachineMap(*self._args, s_n=s_n, s_t=s_t)

    def envelope(self, w: float) -> float:
        w = abs(w) / self.s_n
        if w > self._env_w[-1] * (1 + 1e-9):
            return 0.0
        if not hasattr(self, "_env_l"):
            self._env_l = (self._env_w.tolist(), self._env_t.tolist())
        xs, ys = self._env_l
        k = min(max(bisect_right(xs, w) - 1, 0), len(xs) - 2)
        f = min(max((w - xs[k]) / (xs[k + 1] - xs[k]), 0.0), 1.0)
        return (ys[k] + f * (ys[k + 1] - ys[k])) * self.s_t

    def efficiency(self, w: float, t: float) -> float:
        return float(self._grid(float(abs(w) / self.s_n), float(t / self.s_t)))

    def loss(self, w: float, t: float) -> float:
        p = abs(t * w)
        if p == 0:
            return 0.0
        eta = min(max(self.efficiency(w, t), 1e-3), 1.0)
        return p * (1 / eta - 1) if t * w > 0 else p * (1 - eta)

    def loss_array(self, w, t):
        """``loss`` on arrays (the same bilinear map, the same clamps)."""
        w, t = np.asarray(w, dtype=float), np.asarray(t, dtype=float)
        p = np.abs(t * w)
        eta = np.clip(self._grid(np.abs(w) / self.s_n, t / self.s_t), 1e-3, 1.0)
        return np.where(p == 0, 0.0, np.where(t * w > 0, p * (1 / eta - 1), p * (1 - eta)))

    def best_regen_torque_array(self, w):
        """``best_regen_torque`` at each speed (a search per speed, not per torque)."""
        w = np.asarray(w, dtype=float)
        return np.array([self.best_regen_torque(x) for x in w.ravel().tolist()]).reshape(w.shape)

    def envelope_array(self, w):
        w = np.abs(np.asarray(w, dtype=float)) / self.s_n
        env = np.interp(w, self._env_w, self._env_t) * self.s_t
        return np.where(w > self._env_w[-1] * (1 + 1e-9), 0.0, env)

    def _p_el(self, w, t):
        return t * abs(w) + self.loss(w, t)

    def torque_for_power(self, w: float, p_el: float) -> float:
        """Bisection on the efficient side of the envelope."""
        env = self.envelope(w)
        if env <= 0 or w == 0:
            return 0.0
        if p_el >= 0:
            lo, hi = 0.0, env
            if self._p_el(w, hi) <= p_el:
                return hi
        else:
            lo, hi = -self.best_regen_torque(w), 0.0
            if self._p_el(w, lo) >= p_el:
                return 0.0
        # the electric power rises with the torque on both sides: keep p(lo) < p_el <= p(hi)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self._p_el(w, mid) < p_el:
                lo = mid
            else:
                hi = mid
        # motoring: at least the power asked; generating: at most the power returned that was asked
        return hi

    def best_regen_torque(self, w: float) -> float:
        env = self.envelope(w)
        if env <= 0:
            return 0.0
        ts = np.linspace(0.0, env, 41)
        p = [self._p_el(w, -t) for t in ts]
        return float(ts[int(np.argmin(p))])


@dataclass
class ElectricMachine:
    name: str
    shaft: str
    model: object          # MachineLossModel or MachineMap
    storage: str
    inertia_kg_m2: float = 0.0
    time_constant_s: float = 0.0

    @property
    def base_speed(self) -> float:
        return self.model.max_power / self.model.max_torque

    def max_torque(self, w: float) -> float:
        """Largest torque magnitude at a speed (motoring or generating) [N·m]."""
        return self.model.envelope(w)

    def loss(self, w: float, t: float) -> float:
        return self.model.loss(w, t)

    def electric_power(self, w: float, t: float) -> float:
        """DC power drawn (> 0) or returned (< 0) for shaft torque t at speed w."""
        if t == 0.0 and w == 0.0:
            return 0.0
        return t * abs(w) + self.model.loss(w, t)

    def torque_for_power(self, w: float, p_el: float) -> float:
        return self.model.torque_for_power(w, p_el)

    # on arrays: the same equations for many candidate torques (or speeds) at once
    def max_torque_array(self, w):
        return self.model.envelope_array(w)

    def electric_power_array(self, w, t):
        """``electric_power`` on arrays."""
        w, t = np.asarray(w, dtype=float), np.asarray(t, dtype=float)
        return np.where((t == 0.0) & (w == 0.0), 0.0, t * np.abs(w) + self.model.loss_array(w, t))

    def best_regen_torque(self, w: float) -> float:
        return self.model.best_regen_torque(w)


@dataclass
class Battery:
    name: str
    open_circuit_voltage: float   # V
    capacity_ah: float
    internal_resistance: float    # Ω
    max_current: float            # A (both directions)
    soc_min: float
    soc_max: float

    @property
    def energy_j(self) -> float:
        return self.open_circuit_voltage * self.capacity_ah * 3600.0

    def current(self, p_terminal: float) -> float:
        """Current for a terminal power (> 0 discharging): V_oc I − R I² = P."""
        v, r = self.open_circuit_voltage, self.internal_resistance
        if r <= 0:
            return p_terminal / v
        disc = v * v - 4 * r * p_terminal
        if disc < 0:
            return v / (2 * r)
        return (v - math.sqrt(disc)) / (2 * r)

    def current_array(self, p_terminal):
        """``current`` on arrays."""
        p = np.asarray(p_terminal, dtype=float)
        v, r = self.open_circuit_voltage, self.internal_resistance
        if r <= 0:
            return p / v
        disc = v * v - 4 * r * p
        return np.where(disc < 0, v / (2 * r), (v - np.sqrt(np.maximum(disc, 0.0))) / (2 * r))

    def power_limits(self, soc: float, dt: float) -> tuple[float, float]:
        """(largest discharge, largest charge) terminal power [W] this step, from the
        current limit and the SOC window (the charge a step may move); a discharge
        never above the battery's largest terminal power V_oc² / 4R (at V_oc / 2R:
        more current gives less power)."""
        v, r, q = self.open_circuit_voltage, self.internal_resistance, self.capacity_ah * 3600.0
        i_dis = min(self.max_current, max(0.0, (soc - self.soc_min) * q / dt))
        if r > 0:
            i_dis = min(i_dis, v / (2 * r))
        i_chg = min(self.max_current, max(0.0, (self.soc_max - soc) * q / dt))
        return v * i_dis - r * i_dis * i_dis, v * i_chg + r * i_chg * i_chg


def severity_factor(c_rate):
    """Eq. (6): σ = 1.6/625 · I_c² + 1, I_c the C-rate (A per Ah)."""
    return 1.6 / 625.0 * c_rate * c_rate + 1.0


def battery_life_cycles(ah_eff_as: float, capacity_ah: float) -> float:
    """Eq. (8): L = Γ / Ah_eff = 20000·3600·Q / (2.3·Ah_eff), Ah_eff in A·s per cycle."""
    return 20000.0 * 3600.0 * capacity_ah / (2.3 * ah_eff_as) if ah_eff_as > 0 else math.inf
