"""Driveline elements between a power source and the wheels.

Each two-port element joins an input shaft to an output shaft with a speed
ratio ``i = ω_in / ω_out`` and an efficiency η.  Power flowing towards the
wheels loses (1 − η); power flowing back (engine braking, later regeneration)
loses the same fraction on its way::

    backward (torque needed at the input):  T_in = T_out / (i η)  if T_out ≥ 0
                                            T_in = T_out η / i    if T_out < 0
    forward (torque delivered at output):   T_out = T_in i η      if T_in ≥ 0
                                            T_out = T_in i / η    if T_in < 0

so that the loss ``T_in ω_in − T_out ω_out`` is never negative.  Elements
with several states (a gearbox's gears) take the state as an integer array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _backward(t_out, ratio, eta):
    return np.where(t_out >= 0, t_out / (ratio * eta), t_out * eta / ratio)


def _forward(t_in, ratio, eta):
    return np.where(t_in >= 0, t_in * ratio * eta, t_in * ratio / eta)


@dataclass
class FixedGear:
    """A gear pair or final drive with one ratio."""

    name: str
    input: str
    output: str
    ratio: float
    efficiency: float
    inertia_kg_m2: float = 0.0   # referred to the input shaft

    n_states = 1

    def ratio_of(self, state):
        return np.full(np.shape(state), self.ratio)

    def efficiency_of(self, state):
        return np.full(np.shape(state), self.efficiency)

    def backward(self, t_out, state):
        return _backward(t_out, self.ratio, self.efficiency)

    def forward(self, t_in, state):
        return _forward(t_in, self.ratio, self.efficiency)


@dataclass
class Gearbox:
    """A stepped gearbox with a speed-based shift schedule with hysteresis
    (Table 4): shift up from gear g when the vehicle speed exceeds
    ``upshift[g]``, down when it falls below ``downshift[g-1]``."""

    name: str
    input: str
    output: str
    ratios: np.ndarray
    efficiencies: np.ndarray
    upshift_mps: np.ndarray
    downshift_mps: np.ndarray
    shift_time_s: float = 0.0
    input_inertia_kg_m2: float = 0.0

    @property
    def n_states(self):
        return len(self.ratios)

    def ratio_of(self, gear):
        return self.ratios[gear]

    def efficiency_of(self, gear):
        return self.efficiencies[gear]

    def backward(self, t_out, gear):
        return _backward(t_out, self.ratios[gear], self.efficiencies[gear])

    def forward(self, t_in, gear):
        return _forward(t_in, self.ratios[gear], self.efficiencies[gear])

    def next_gear(self, gear: int, speed_mps: float) -> int:
        up, dn = self.upshift_mps, self.downshift_mps
        while gear < len(up) and speed_mps > up[gear]:
            gear += 1
        while gear > 0 and speed_mps < dn[gear - 1]:
            gear -= 1
        return gear

    @property
    def ordered(self) -> bool:
        """Whether the schedule is ordered: upshift and downshift speeds rising from
        gear to gear, each downshift below its upshift.  Then the gear is the count of
        the shift points whose hysteresis is set (see ``schedule``), and arrays of
        speeds are scheduled without a loop in Python."""
        up, dn = self.upshift_mps, self.downshift_mps
        known = self.__dict__.get("_ordered")
        if known is None or known[0] is not up or known[1] is not dn:
            a, b = np.asarray(up, float), np.asarray(dn, float)
            flag = (len(a) == len(b) and bool(np.all(np.diff(a) > 0)) and bool(np.all(np.diff(b) > 0))
                    and bool(np.all(b < a)))
            known = self.__dict__["_ordered"] = (up, dn, flag)
        return known[2]

    def next_gears(self, gear_before: int, speeds) -> np.ndarray:
        """``next_gear(gear_before, v)`` for each speed v of an array.  Where the schedule
        is ordered the shifts up from ``gear_before`` are the upshift speeds it passes and
        the shifts down the downshift speeds it is under, counted on whole arrays;
        otherwise speed by speed."""
        speeds = np.asarray(speeds, float)
        if not self.ordered:
            return np.array([self.next_gear(gear_before, x) for x in speeds.tolist()], np.intp)
        up, dn = self.upshift_mps, self.downshift_mps
        g0 = int(gear_before)
        ups = np.searchsorted(up[g0:], speeds, side="left")            # up[j] < v, j >= g0
        downs = g0 - np.searchsorted(dn[:g0], speeds, side="right")     # dn[j] > v, j < g0
        return np.where(ups > 0, g0 + ups, g0 - downs).astype(np.intp)

    def schedule(self, speed_mps, start_gear: int = 0) -> np.ndarray:
        """Gear index (0 = first) for each entry of a speed sequence, each from the one
        before it (``next_gear``; ``start_gear`` before the first).

        An ordered schedule is worked out on whole arrays: the shift point between
        gears j and j+1 is a hysteresis, set where the speed is above ``upshift[j]``,
        reset where it is below ``downshift[j]`` and otherwise as it was; the gear is
        the number of points set.  (From gear g, ``next_gear`` passes the rising
        upshift speeds it is above, or else falls past the rising downshift speeds
        it is under: just the points that set or reset, so the two agree.)"""
        speed_mps = np.asarray(speed_mps, dtype=float)
        n = len(speed_mps)
        if not self.ordered or n < SCHEDULE_LOOP_BELOW:
            gears = np.empty(n, dtype=np.intp)
            g = start_gear
            nxt = self.next_gear
            for k, v in enumerate(speed_mps.tolist()):
                g = nxt(g, v)
                gears[k] = g
            return gears
        up, dn = self.upshift_mps, self.downshift_mps
        steps = np.arange(n)
        gears = np.zeros(n, dtype=np.intp)
        for j in range(len(up)):
            set_ = speed_mps > up[j]
            event = set_ | (speed_mps < dn[j])
            last = np.maximum.accumulate(np.where(event, steps, -1))
            on = set_[np.maximum(last, 0)]
            on[last < 0] = j < start_gear
            gears += on
        return gears


SCHEDULE_LOOP_BELOW = 32     # speeds; fewer are scheduled one by one (the arrays' set-up costs more)


@dataclass
class FrictionClutch:
    """A dry clutch next to the engine.  Engaged when its output turns at
    least as fast as the engine's launch speed; below that it slips with the
    engine held at the launch speed and passes the torque it carries, at most
    its slip torque of Eq. (12), T = z μ A p r_m, where the file gives the plates
    (the performance launch resolves it; at the cycle's 1 s steps the
    controlled slip torque is what the wheels ask); with no drive torque
    wanted it opens."""

    name: str
    input: str
    output: str
    launch_speed: float | None = None   # rad/s; the engine's idle speed if None
    slip_torque: float | None = None    # N·m, Eq. (12) z μ A p r_m; unlimited if None

    n_states = 1
    efficiency = 1.0

    def ratio_of(self, state):
        return np.ones(np.shape(state))

    def efficiency_of(self, state):
        return np.ones(np.shape(state))

    def backward(self, t_out, state):
        return t_out

    def forward(self, t_in, state):
        return t_in


@dataclass
class Wheels:
    name: str
    shaft: str
    radius_m: float
    inertia_kg_m2: float = 0.0


@dataclass
class FrictionBrake:
    name: str
    shaft: str
