"""Forward dynamic simulation, as the paper built its models (Sections 5 and 6.1).

A driver follows the cycle's speed trace: a PI controller on the speed error
plus a feed-forward from the trace (the road load of Eq. 1 and the grade at the
reference speed, and the trace's acceleration times the powertrain's present
equivalent mass), which together ask for an acceleration ``a_cmd``.  The
powertrain's forward plant (``Powertrain.forward``) turns that into torques
through its own dynamics (the engine's Eq. (2) lag, clutch slip by Eq. (12),
gear shifts that interrupt the torque, engine speed control while the clutch
is not locked) and gives the vehicle's acceleration; the vehicle's speed and
the plant's states are integrated with a fixed step.

Integration: explicit in the forces (each step's torques and road load are
taken at the step's start), the speed advanced by the acceleration they give
(``v1 = v0 + a h``), every energy of the step evaluated at the step's mean
speed.  So the work of every force is exactly the kinetic energy it changes:
the energy audit closes by construction, at any step, and the error the
scheme makes is one of timing (of order ``h`` against lags of 0.3 s and
shifts of 0.6 s), which halving the step measures.  The engine's lag is
integrated exactly over each step (``1 - exp(-h / tau)``).  A stiffer scheme
is not needed: no state here is faster than the 10 ms step.

The physics of every component is the definition the backward method uses
(the engine's torque limits and fuel rate, the driveline's ratios and
efficiencies, the chassis's road load, Eq. (13) at the reference); the forward
method adds only the dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hesbus_cli.errors import InputError
from hesbus_cli.simulation.quasi_static import wheel_demand
from hesbus_cli.simulation.result import RunResult

DEFAULT_DT_S = 0.01          # the 10 ms: a tenth of the fastest lag of the bundled buses
MAX_DT_S = 0.1               # above this the engine's 0.3 s lag and the 0.6 s shifts are not resolved


def lag_share(time_constant_s: float, step_s: float) -> float:
    """Eqs. (2) and (3): the share of the gap to its command a first-order lagged torque closes
    over one step, exact (``1 - exp(-h / tau)``; 1 for no lag)."""
    return 1.0 if time_constant_s <= 0 else 1.0 - math.exp(-step_s / time_constant_s)


@dataclass(frozen=True)
class Driver:
    """PI driver with feed-forward: ``a_cmd = a_ref + e / T_p + (∫ e dt) / (T_p T_i)``,
    e the speed error [m/s].  The gains are accelerations, so the same driver
    drives a 15 t bus and a 19 t bus alike (the plant multiplies by its mass)."""

    response_time_s: float = 0.5      # T_p: an error of 1 km/h asks for 0.56 m/s² more
    integral_time_s: float = 4.0      # T_i: the integral removes a steady error in about T_i
    preview_s: float = 0.0            # the driver aims at the trace this far ahead (the paper's: none); what it asks for
                                      # arrives late (the engine's lag, a shift's interruption)


@dataclass(frozen=True)
class Reference:
    """The trace at the simulation's steps: time and speed per sample, acceleration and
    grade per step (the grade at the step's middle, as the backward method's
    interval mean); for a cycle's trace, the cycle's interval each step lies in (a strategy
    that plans or keeps its memory by the cycle's intervals decides by them)."""

    time_s: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray
    grade: np.ndarray
    interval: np.ndarray | None = None     # per step: k with cycle.time_s[k] <= t < cycle.time_s[k + 1]
    interval_end_s: np.ndarray | None = None   # per step: cycle.time_s[k + 1]

    @property
    def step_s(self) -> float:
        return float(self.time_s[1] - self.time_s[0])

    @property
    def steps(self) -> int:
        return len(self.time_s) - 1

    def interval_left_s(self, i: int) -> float:
        """What is left of step i's interval of the cycle from the step's start (at least one
        step): the time a decision taken there is for."""
        return max(float(self.interval_end_s[i]) - float(self.time_s[i]), self.step_s)


def reference(cycle, dt_s: float) -> Reference:
    """The cycle's trace at a fixed step no longer than ``dt_s`` that divides its duration
    (linear between the cycle's samples)."""
    if not (0 < dt_s <= MAX_DT_S):
        raise InputError(f"--dt {dt_s:g}: the forward method's step must be above 0 and at most "
                         f"{MAX_DT_S:g} s (the engine's lag and the gear shifts must be resolved)")
    t0, t1 = float(cycle.time_s[0]), float(cycle.time_s[-1])
    n = max(1, int(np.ceil((t1 - t0) / dt_s - 1e-9)))
    t = np.linspace(t0, t1, n + 1)
    v = np.interp(t, cycle.time_s, cycle.speed_mps)
    h = (t1 - t0) / n
    grade = np.interp(0.5 * (t[1:] + t[:-1]), cycle.time_s, cycle.grade)
    ct = np.asarray(cycle.time_s, float)
    k = np.clip(np.searchsorted(ct, t[:-1] + 1e-9 * h, side="right") - 1, 0, len(ct) - 2)
    return Reference(t, v, np.diff(v) / h, grade, k, ct[k + 1])


def road_coefficients(graph, grade: np.ndarray):
    """Road load (Eq. 1 on a grade) as ``c0 + c1 v + c2 v²`` per step, and the grade force
    per step [N]: the chassis's own ``road_force`` sampled at three speeds (every road
    load model is quadratic in speed; a fourth speed checks it)."""
    ch = graph.chassis
    f = [np.asarray(ch.road_force(np.full(len(grade), s), grade), float) for s in (0.0, 10.0, 20.0, 30.0)]
    c0 = f[0]
    c2 = (f[2] - 2 * f[1] + f[0]) / 200.0
    c1 = (f[1] - f[0]) / 10.0 - 10.0 * c2
    check = c0 + 30.0 * c1 + 900.0 * c2
    if not np.allclose(check, f[3], rtol=1e-9, atol=1e-9):
        raise InputError(f"{graph.name}: the forward method needs a road load quadratic in speed")
    return c0, c1, c2, np.asarray(ch.grade_force(grade), float)


def simulate_forward(powertrain, cycle, *, dt_s: float = DEFAULT_DT_S, driver: Driver | None = None,
                     strategy=None, initial_levels: dict | None = None) -> "ForwardResult":
    """The forward run of ``powertrain`` (a registered ``Powertrain``; its class's
    ``forward_plant()`` gives its dynamics) over
    ``cycle``: the driver's loop at a fixed step, the plant's dynamics."""
    driver = driver if driver is not None else Driver()
    ref = reference(cycle, dt_s)
    plant_class = powertrain.forward_plant()
    if plant_class is None:
        raise InputError(f"{powertrain.graph.name}: the forward method (--method forward) is not built yet for a "
                         f"{powertrain.type} (its powertrain module gives no forward plant; the backward method runs it)")
    strategy = strategy if strategy is not None else powertrain.graph.strategy
    why = plant_class.refusal(powertrain.graph, strategy)
    if why is not None:
        raise InputError(why)
    if strategy is not None:
        # as every backward run's strategy, it sees the whole cycle first (``core.Strategy.prepare``):
        # the dynamic programme its plan, the ECMS a fresh memory of its feedback
        strategy = strategy.prepare(cycle, initial_levels)
    plant = plant_class(powertrain, ref, strategy, initial_levels)
    h = ref.step_s
    ahead = np.minimum(ref.time_s + driver.preview_s, ref.time_s[-1])
    vr = np.interp(ahead, ref.time_s, ref.speed_mps).tolist()
    ar = np.interp(ahead[:-1], ref.time_s[:-1], ref.accel_mps2).tolist()
    kp = 1.0 / driver.response_time_s
    ki = kp / driver.integral_time_s
    step = plant.step
    v = vr[0]
    speeds = [v] * (ref.steps + 1)
    integral = 0.0
    for i in range(ref.steps):
        e = vr[i] - v
        if vr[i] <= 0.0 and v <= 0.0:
            integral = 0.0            # standing, held by the brake: nothing to correct
        a_cmd = ar[i] + kp * e + ki * integral
        v, saturated = step(i, v, a_cmd)
        if not (saturated and e > 0):
            integral += e * h        # conditional integration: no wind-up while the plant gives its all
        speeds[i + 1] = v
    return plant.result(cycle, ref, np.asarray(speeds), driver)


class ForwardPlant:
    """What ``simulate_forward`` asks of every forward plant besides its ``step`` and ``result``."""

    @staticmethod
    def refusal(graph, strategy) -> str | None:
        """Why this plant cannot run ``strategy`` (None: it can), asked before the strategy
        prepares (a dynamic programme's plan takes tens of seconds)."""
        return None


class ForwardResult(RunResult):
    """A forward run: per step of ``dt_s`` (``series``), the standard views of every result.

    ``series``, ``ledger``, ``storages``, ``machines``, ``fuel_properties`` and
    ``extra_columns`` come from the plant; the summary, the energy audit and the
    time series read them as they read a backward run's."""

    method = "forward"
    corrected_steps = 0
    balance = None

    def __init__(self, graph, cycle, ref: Reference, speeds, series: dict, ledger, modes, *, strategy=None,
                 storages=None, machines=None, fuel_properties=None, extra=None, clutch_slip_j=0.0,
                 driver: Driver | None = None):
        self.graph, self.vehicle, self.cycle = graph, graph.name, cycle.name
        self.strategy = strategy
        self.time_s = ref.time_s
        self.target_speed = ref.speed_mps
        self.achieved_speed = np.asarray(speeds, float)
        self.dt_s = ref.step_s
        self._series = series
        self._ledger = ledger
        self.modes = modes
        self._storages = storages or {}
        self._machines = machines or {}
        self._fuel = fuel_properties
        self._extra = extra or {}
        self.clutch_slip_j = clutch_slip_j
        self.driver = driver

    @property
    def series(self) -> dict:
        return self._series

    @property
    def ledger(self):
        return self._ledger

    @property
    def storages(self) -> dict:
        return self._storages

    @property
    def machines(self) -> dict:
        return self._machines

    @property
    def fuel_properties(self):
        return self._fuel

    def extra_columns(self) -> dict:
        return self._extra

    @cached_property
    def dt(self) -> np.ndarray:
        return self._series["dt"]


def driver_demand(graph, ref: Reference):
    """The feed-forward's road side per step [N]: rolling and aerodynamic resistance at the
    reference speed (Eq. 13 without its inertia term, which the plant gives with its
    present equivalent mass) and the grade's force, also where the reference stands (a bus
    still rolling to its stop on a grade meets it)."""
    w = wheel_demand(graph, ref.speed_mps[:-1], ref.speed_mps[1:], np.full(ref.steps, ref.step_s), ref.grade)
    return w["f_road"] + np.asarray(graph.chassis.grade_force(ref.grade), float)


def standing(ref: Reference) -> list:
    """Per step: whether the trace stands through it (the driver then holds the bus on its brake)."""
    v = ref.speed_mps
    return ((v[:-1] <= 0.0) & (v[1:] <= 0.0)).tolist()
