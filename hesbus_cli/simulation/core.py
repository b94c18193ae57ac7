"""The simulation core's contracts: what a powertrain, one of its runs and a strategy provide.

Every bus runs through one time loop (``engine.simulate``) and one charge
sustaining search (``balance``); neither knows any powertrain.  A powertrain
is one module under ``simulation/powertrains/``, registered there by its
file's ``powertrain`` type; a strategy is one module under ``strategies/``,
registered by its file's ``strategy.type``.

- ``Powertrain``: built once from the model graph.  ``start`` begins a run
  over a cycle with a strategy and initial storage levels; ``max_drive_force``
  is the largest steady drive force at the wheels at a speed and grade (what
  the grade and top-speed checks ask); ``launch`` gives a full-demand stepper
  from standstill, with the vehicle's own inertias, torque lags, gear-shift or
  mode-change times (what the 0–40 km/h check integrates).
- ``PowertrainRun``: one run over one cycle, stepped interval by interval by
  the time loop, with the forward check where an interval cannot be
  delivered.
- ``Strategy``: ``prepare`` once before each run (``simulation.run``: a
  strategy that looks at the whole cycle, such as dynamic programming, plans
  there from the run's initial storage levels; the ECMS tabulates its
  candidates and starts its feedback's integral; a rule-based one returns itself), then at each step the decisions
  its powertrain's runs ask for, from the step's inputs and the storage
  levels: each powertrain names those calls (``Powertrain.strategy_calls``;
  the parallel hybrid's ``split_traction``, ``machine_may_drive``, ...), and
  the loader refuses a strategy that lacks one.  Named calls with plain
  arguments, not one ``decide(dict)``: the per-step loop is the hot path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

STANDSTILL = "standstill"


class PowertrainRun(Protocol):
    """One run of one powertrain over one cycle."""

    v: np.ndarray                 # speed at each sample [m/s]; the loop lowers it where needed
    candidates: int               # end speeds tried per correction

    def run_from(self, k: int) -> int | None:
        """Evaluate intervals k, k+1, ... in order; the index of the first one that
        cannot be delivered, or None when the cycle is done."""

    def feasible_at(self, k: int, end_speeds: np.ndarray) -> list:
        """Whether interval k could end at each of these speeds, from its state (the
        speeds an array, or what the run's optional ``candidate_grid(lo, hi, m)`` gives in
        its place: ``forward_check.LazyGrid`` for a run that judges them one at a time)."""

    def cannot_follow(self, k: int) -> str:
        """The message where not even a coast-down can be delivered."""

    def result(self, corrected_steps: int):
        """The run's result."""


@dataclass(frozen=True)
class DriveForce:
    """The largest steady drive force at the wheels [N] at one speed and grade, and
    the mode (gear, Table 1 row) that gives it; ``mode`` None where no mode can run
    at that speed (every source beyond its speed limit)."""

    force_n: float
    mode: str | None


@dataclass(frozen=True)
class LaunchStep:
    """One step of a full-demand launch: the drive force at the wheels [N] (before
    the adhesion limit), the vehicle's equivalent mass in that state [kg], and what
    the trace records."""

    force_n: float
    mass_kg: float
    record: dict


class Launch(Protocol):
    """Full demand from standstill, step by step, with the powertrain's own dynamics."""

    def step(self, speed_mps: float, dt_s: float) -> LaunchStep:
        """The drive force and equivalent mass at this speed; advances the internal
        state (gear and shift timer, lagged torques, mode) by ``dt_s``."""


class Powertrain(Protocol):
    """A powertrain built once from a model graph."""

    type: ClassVar[str]           # the vehicle file's ``powertrain`` value
    strategy_calls: ClassVar[tuple]   # the strategy methods its runs call at each step

    def start(self, cycle, strategy=None, initial_levels: dict | None = None) -> PowertrainRun:
        """A run over ``cycle`` with ``strategy`` (the file's when None) and the
        storages' initial levels by storage name (SOC, or pressure in Pa)."""

    def max_drive_force(self, speed_mps: float, grade: float = 0.0) -> DriveForce:
        """Largest steady drive force at the wheels, adhesion included."""

    def launch(self) -> Launch:
        """A full-demand launch from standstill."""

    def speed_limit_mps(self) -> float:
        """The highest vehicle speed any mode can run at (sources within their speed limits)."""


class Strategy(Protocol):
    """Energy management, described by a section of the vehicle file."""

    type: ClassVar[str]                 # the file's ``strategy.type``
    powertrains: ClassVar[tuple]        # the powertrain types it can drive

    def prepare(self, cycle, initial_levels: dict | None = None) -> "Strategy":
        """Before the loop: the strategy to run on this cycle from these storage levels
        (storage name -> level; the vehicle's own where a storage is not named):
        itself for rules, a plan for dynamic programming."""

    def cyclic_start(self, level: float) -> float:
        """Where a search for an accumulator's cyclic steady state starts, from the
        vehicle's initial level (the ECMS: the level its feedback holds)."""

    # and each method its powertrains' ``strategy_calls`` name, called at each step


def mode_time_s(modes, dt) -> dict:
    """Seconds spent in each mode, in order of first use."""
    out: dict = {}
    for m, d in zip(modes, np.asarray(dt).tolist()):
        out[m] = out.get(m, 0.0) + d
    return out


def mode_switches(modes) -> int:
    return sum(1 for a, b in zip(modes, modes[1:]) if a != b)
