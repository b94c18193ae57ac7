"""Diesel engine: fuel flow, full-load and closed-throttle torque.

Two kinds of engine model share one interface (SI, vectorised):

- ``WillansEngineModel``: the extended Willans line in mean-effective-pressure
  form (Guzzella & Onder, *Introduction to Modeling and Control of Internal
  Combustion Engine Systems*, ch. 2.3): the fuel mean effective pressure
  ``p_mf`` is linear in the brake mean effective pressure ``p_me`` plus the
  friction mean effective pressure ``p_me0``, with a slope (the inverse of the
  indicated efficiency) and a small curvature that depend on the mean piston
  speed ``c_m``::

      p_mf = (p_me + p_me0(c_m)) · e⁻¹(c_m) + k(c_m) · p_me²

  so the fuel flow is zero at ``p_me = −p_me0`` and the zero-load (idle) fuel
  is the friction work divided by the efficiency.  When the engine is driven
  harder than that (overrun) the fuel is cut and it absorbs up to its
  closed-throttle torque.  Coefficients are fitted by
  ``tools/fit_engine_willans.py`` and live in ``maps/*.yaml``.
- ``MapEngineModel``: a measured fuel map from CSV (a user's own engine).

``ScaledEngineModel`` applies linear scaling as ADVISOR and TU Munich's LOTUS
do: the speed axis by ``s_n``, the torque axis by ``s_t``, fuel by
``s_n·s_t`` (brake specific fuel consumption unchanged at corresponding
points; in mean-effective-pressure terms, a displacement scaled by ``s_t``
and a stroke by ``1/s_n``).

``Engine`` is the component in the vehicle: a model plus idle speed, inertia,
the torque time constant of Eq. (2) and the fuel each start burns beyond its
cranking energy (``simulation.starts``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from hesbus_cli.components.maps import Grid2D


def _poly(coeffs, x):
    """Σ c_k x^k (ascending coefficients), Horner's scheme, vectorised (plain
    floats stay plain floats: the per-step loops of the hybrids call it)."""
    if isinstance(x, float):
        out = coeffs[-1]
        for c in reversed(coeffs[:-1]):
            out = out * x + c
        return out
    out = np.zeros_like(np.asarray(x, dtype=float)) + coeffs[-1]
    for c in reversed(coeffs[:-1]):
        out = out * x + c
    return out


class EngineModel(ABC):
    """Interface: all speeds in rad/s, torques in N·m, fuel in kg/s."""

    name: str
    lhv_j_per_kg: float
    density_kg_per_m3: float
    speed_min: float
    speed_max: float

    @abstractmethod
    def max_torque(self, w):
        """See the class docstring."""

    @abstractmethod
    def closed_throttle_torque(self, w):
        """See the class docstring."""

    @abstractmethod
    def fuel_rate(self, w, torque):
        """See the class docstring."""

    def max_torque_slope(self, w_lo: float, w_hi: float):
        """An upper bound of the full-load torque's slope d(max_torque)/dw [N·m per rad/s]
        over the speeds w_lo .. w_hi, or None where the model cannot say (the forward
        check then judges every candidate: ``hybrid.CandidateRow.falls``)."""
        return None

    def fuel_curve(self, w):
        """``fuel_rate`` at these speeds for torques given later, what depends on the speed
        alone worked out once (a caller that asks at many torques a speed):
        ``curve(torque, rows)``, ``rows`` a slice of w's first axis."""
        w = np.asarray(w, dtype=float)
        return lambda torque, rows: self.fuel_rate(w[rows], torque)

    def rated_power(self, samples: int = 2001) -> tuple[float, float]:
        """Peak of full-load power over the speed range: (power W, speed rad/s)."""
        w = np.linspace(self.speed_min, self.speed_max, samples)
        p = self.max_torque(w) * w
        k = int(np.argmax(p))
        return float(p[k]), float(w[k])


@dataclass
class WillansEngineModel(EngineModel):
    name: str
    displacement_m3: float
    stroke_m: float
    strokes_per_cycle: int
    lhv_j_per_kg: float
    density_kg_per_m3: float
    speed_min: float
    speed_max: float
    full_load_rising: tuple      # N·m, [a0, a1 per rpm]
    full_load_falling: tuple     # N·m, [b0, b1 per rpm, b2 per rpm²]
    closed_throttle: tuple       # N·m, [c0, c1 per rpm, c2 per rpm²]
    friction_mep_pa: tuple       # [Pa], ascending powers of c_m [m/s]
    inverse_efficiency: tuple    # [-], ascending powers of c_m
    curvature_per_pa: tuple      # [1/Pa], ascending powers of c_m

    @property
    def _mep_per_nm(self) -> float:
        # p_me = 2π n_r T / V_d, n_r = 2 revolutions per cycle for four strokes.
        return 2.0 * math.pi * (self.strokes_per_cycle / 2) / self.displacement_m3

    def mean_piston_speed(self, w):
        return self.stroke_m * w / math.pi

    def max_torque(self, w):
        n = w * (30.0 / math.pi)
        if isinstance(n, float):
            return min(_poly(self.full_load_rising, n), _poly(self.full_load_falling, n))
        return np.minimum(_poly(self.full_load_rising, n), _poly(self.full_load_falling, n))

    def max_torque_slope(self, w_lo: float, w_hi: float):
        """The larger slope of the rising and the falling curve over the range (their minimum's
        slope is one of the two's everywhere); each curve's slope is linear in the speed for
        the quadratic curves the files give, so largest at an end; None for a higher degree."""
        k = 30.0 / math.pi
        out = -math.inf
        for coeffs in (self.full_load_rising, self.full_load_falling):
            d = [j * c for j, c in enumerate(coeffs)][1:]        # d/dn, ascending
            if len(d) > 2:
                return None
            if not d:
                out = max(out, 0.0)
                continue
            out = max(out, *(k * _poly(d, n * k) for n in (float(w_lo), float(w_hi))))
        return out

    def closed_throttle_torque(self, w):
        return _poly(self.closed_throttle, w * (30.0 / math.pi))

    def fuel_mep(self, w, torque):
        """Fuel mean effective pressure p_mf [Pa] (negative below the zero-fuel line)."""
        cm = self.mean_piston_speed(w)
        pme = self._mep_per_nm * torque
        out = (pme + _poly(self.friction_mep_pa, cm)) * _poly(self.inverse_efficiency, cm)
        if self.curvature_per_pa:
            out = out + _poly(self.curvature_per_pa, cm) * pme * pme
        return out

    def fuel_curve(self, w):
        """``EngineModel.fuel_curve``: the friction, efficiency and curvature terms of the
        mean piston speed once, the same numbers as ``fuel_rate``."""
        w = np.asarray(w, dtype=float)
        cm = self.mean_piston_speed(w)
        friction, inverse = _poly(self.friction_mep_pa, cm), _poly(self.inverse_efficiency, cm)
        curvature = _poly(self.curvature_per_pa, cm) if self.curvature_per_pa else None
        per_s = w / (2.0 * math.pi * (self.strokes_per_cycle / 2))
        k, displacement, lhv = self._mep_per_nm, self.displacement_m3, self.lhv_j_per_kg

        def curve(torque, rows):
            pme = k * torque
            out = (pme + friction[rows]) * inverse[rows]
            if curvature is not None:
                out = out + curvature[rows] * pme * pme
            return np.maximum(out, 0.0) * displacement * per_s[rows] / lhv
        return curve

    def fuel_rate(self, w, torque):
        """Fuel mass flow [kg/s]; zero at and below the zero-fuel (friction) line."""
        if isinstance(w, float) and isinstance(torque, float):
            pmf = max(self.fuel_mep(w, torque), 0.0)
            return pmf * self.displacement_m3 * w / (2.0 * math.pi * (self.strokes_per_cycle / 2)) / self.lhv_j_per_kg
        pmf = np.maximum(self.fuel_mep(w, torque), 0.0)
        cycles_per_s = w / (2.0 * math.pi * (self.strokes_per_cycle / 2))
        return pmf * self.displacement_m3 * cycles_per_s / self.lhv_j_per_kg


class MapEngineModel(EngineModel):
    """A measured engine: fuel map and full-load/closed-throttle curves from CSV."""

    def __init__(self, name, speed_rpm, torque_nm, fuel_g_per_s, curve_speed_rpm,
                 max_torque_nm, closed_throttle_nm, lhv_j_per_kg, density_kg_per_m3):
        self.name = name
        w = np.asarray(speed_rpm, dtype=float) * math.pi / 30.0
        self._fuel = Grid2D(w, torque_nm, np.asarray(fuel_g_per_s) / 1000.0)
        self._cw = np.asarray(curve_speed_rpm, dtype=float) * math.pi / 30.0
        self._tmax = np.asarray(max_torque_nm, dtype=float)
        self._tct = np.asarray(closed_throttle_nm, dtype=float)
        self.lhv_j_per_kg = lhv_j_per_kg
        self.density_kg_per_m3 = density_kg_per_m3
        self.speed_min = float(max(w[0], self._cw[0]))
        self.speed_max = float(min(w[-1], self._cw[-1]))

    def max_torque(self, w):
        return np.interp(w, self._cw, self._tmax)

    def max_torque_slope(self, w_lo: float, w_hi: float):
        """The steepest segment of the full-load curve that the range touches (flat beyond its ends)."""
        cw, tm = self._cw, self._tmax
        slopes = [0.0] if w_lo < cw[0] or w_hi > cw[-1] else []
        for j in range(len(cw) - 1):
            if cw[j] <= w_hi and cw[j + 1] >= w_lo and cw[j + 1] > cw[j]:
                slopes.append(float((tm[j + 1] - tm[j]) / (cw[j + 1] - cw[j])))
        return max(slopes) if slopes else 0.0

    def closed_throttle_torque(self, w):
        return np.interp(w, self._cw, self._tct)

    def fuel_rate(self, w, torque):
        """Map value at T ≥ 0; linear from zero at the motoring line up to the
        zero-torque value below (the Willans line between measured points)."""
        f0 = self._fuel(w, np.zeros_like(np.asarray(torque, dtype=float)))
        tct = self.closed_throttle_torque(w)
        pos = self._fuel(w, np.maximum(torque, 0.0))
        frac = np.clip((torque - tct) / np.maximum(-tct, 1e-9), 0.0, 1.0)
        return np.where(torque >= 0, pos, f0 * frac)


class ScaledEngineModel(EngineModel):
    """Linear speed/torque scaling of a base model (ADVISOR/LOTUS style)."""

    def __init__(self, base: EngineModel, speed_factor: float, torque_factor: float):
        self.base = base
        self.s_n = speed_factor
        self.s_t = torque_factor
        self.name = base.name
        self.lhv_j_per_kg = base.lhv_j_per_kg
        self.density_kg_per_m3 = base.density_kg_per_m3
        self.speed_min = base.speed_min * speed_factor
        self.speed_max = base.speed_max * speed_factor

    @classmethod
    def to_rating(cls, base: EngineModel, rated_power_w: float, max_speed_rad_s: float):
        s_n = max_speed_rad_s / base.speed_max
        p_base, _ = base.rated_power()
        return cls(base, s_n, rated_power_w / (p_base * s_n))

    def max_torque(self, w):
        return self.s_t * self.base.max_torque(w / self.s_n)

    def max_torque_slope(self, w_lo: float, w_hi: float):
        base = self.base.max_torque_slope(w_lo / self.s_n, w_hi / self.s_n)
        return None if base is None else self.s_t / self.s_n * base

    def closed_throttle_torque(self, w):
        return self.s_t * self.base.closed_throttle_torque(w / self.s_n)

    def fuel_rate(self, w, torque):
        return self.s_n * self.s_t * self.base.fuel_rate(w / self.s_n, torque / self.s_t)

    def fuel_curve(self, w):
        base = self.base.fuel_curve(np.asarray(w, dtype=float) / self.s_n)
        return lambda torque, rows: self.s_n * self.s_t * base(torque / self.s_t, rows)


@dataclass
class Engine:
    """The engine as a component: model + idle + inertia + Eq. (2) time constant."""

    name: str
    shaft: str
    model: EngineModel
    idle_speed: float          # rad/s
    inertia_kg_m2: float
    time_constant_s: float
    scaling_note: str = ""
    start_fuel_kg: float = 0.0     # burned at each start beyond the cranking energy

    @property
    def speed_max(self) -> float:
        return self.model.speed_max

    def max_torque(self, w):
        return self.model.max_torque(w)

    def max_torque_slope(self, w_lo: float, w_hi: float):
        return self.model.max_torque_slope(w_lo, w_hi)

    def closed_throttle_torque(self, w):
        return self.model.closed_throttle_torque(w)

    def fuel_rate(self, w, torque):
        return self.model.fuel_rate(w, torque)

    def fuel_curve(self, w):
        return self.model.fuel_curve(w)

    def bsfc_g_per_kwh(self, w, torque):
        p = np.asarray(w) * np.asarray(torque)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(p > 0, self.fuel_rate(w, torque) * 3.6e9 / p, np.nan)


def optimal_operating_line(engine: Engine, speeds: int = 60, powers: int = 60):
    """The minimum-BSFC line: for each power, the speed and torque that burn the
    least fuel (derived from the engine's own map).  Returns arrays
    (power W, speed rad/s, torque N·m), power rising."""
    w = np.linspace(engine.idle_speed, engine.speed_max, speeds)
    t_max = engine.max_torque(w)
    p_max = float(np.max(w * t_max))
    p = np.linspace(0.03, 0.98, powers) * p_max
    ww = np.repeat(w[None, :], powers, axis=0)
    tt = p[:, None] / ww
    ok = tt <= np.repeat(t_max[None, :], powers, axis=0)
    fuel = np.where(ok, engine.fuel_rate(ww, np.minimum(tt, t_max[None, :])), np.inf)
    k = np.argmin(fuel, axis=1)
    w_best = w[k]
    t_best = p / w_best
    # keep it monotone in torque, so that a torque picks one point
    t_best = np.maximum.accumulate(t_best)
    return p, w_best, t_best
