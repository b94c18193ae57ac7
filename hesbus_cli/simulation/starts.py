"""Engine starts (issue 11): what each one costs, the same rules for every hybrid.

A start is an interval in which the engine runs after one in which it did
not.  The first interval of a run is never a start: an engine running there
is taken as running already (the run's initial state, as its storage levels
are), so only off → on transitions within the run count.

Each start costs

- the energy to bring the engine shaft's rotating inertia (the engine and the
  clutch half that spins with it: ``graph.shaft_inertia[engine.shaft]``) from
  the speed it had in the interval before (rest, or the speed a dragged,
  fuel-cut engine turned at) to the speed it runs at in the interval it
  starts, ½ J (ω² − ω_before²), taken from the source that cranks it:

  * a battery through the motor/generator: the electric energy at the
    battery terminals is the shaft energy over the machine's own motoring
    efficiency, evaluated at the crank's speed and the mean cranking power over
    the interval (``electric_crank_energy``); the battery's current carries it,
    so the SOC moves by it and its R I² counts;
  * an accumulator through the pump/motor: the energy the gas gives up is the
    shaft energy over the pump/motor's efficiency at the crank's speed, the
    mean cranking torque and the accumulator's port pressure, and over the
    port's √η (``hydraulic_crank_energy``); the gas volume moves by it;
  * where the storage cannot give it within its limits (the battery's
    discharge power this step, what the accumulator holds) or the bus has no
    machine that could, the engine's own fuel through a starter and the
    charging that restores it, at the strategy's fuel → stored energy
    conversion efficiency (``equivalent_fuel_conversion_efficiency``);

- plus the start fuel the engine component declares (``start_fuel_g``, 0 by
  default), burned in the start interval.

The energy audit carries the whole of it as one loss, ``engine_start``: the
energy drawn from the cranking source (at the battery terminals, from the
gas, or as fuel energy) plus the start fuel's energy.  The inertia's energy
is dissipated when the engine stops again, so nothing of it comes back.
"""

from __future__ import annotations

import math

import numpy as np


def crank_energy(j: float, w: float, w_before: float = 0.0) -> float:
    """Shaft energy [J] to bring inertia j from w_before to w [rad/s]."""
    return 0.5 * j * (w * w - w_before * w_before) if w > w_before else 0.0


def _crank_torque(e_mech: float, w: float, dt: float) -> float:
    """The mean torque that gives the shaft energy over the interval at the crank's speed."""
    return e_mech / (w * dt) if w > 0 and dt > 0 else 0.0


def electric_crank_energy(machine, w: float, e_mech: float, dt: float) -> float:
    """Electric energy [J] a motor/generator draws to put ``e_mech`` into the crank:
    e_mech over its motoring efficiency at the crank's speed and mean cranking torque
    (within its envelope)."""
    if e_mech <= 0.0:
        return 0.0
    t = _crank_torque(e_mech, w, dt)
    env = machine.max_torque(w)
    if env > 0:
        t = min(t, env)
    if t <= 0.0:
        return e_mech
    return e_mech * machine.electric_power(w, t) / (t * w)


def electric_crank_energy_array(machine, w, e_mech, dt):
    """``electric_crank_energy`` on arrays of crank speeds and shaft energies (an optimiser's
    candidates), element by element its numbers: the same operations in the same order."""
    w = np.asarray(w, dtype=float)
    e = np.asarray(e_mech, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where((w > 0) & (dt > 0), e / (np.where(w > 0, w, 1.0) * dt), 0.0)     # ``_crank_torque``
        env = machine.max_torque_array(w)
        t = np.where(env > 0, np.minimum(t, env), t)
        drawn = e * machine.electric_power_array(w, t) / (t * w)
    return np.where(e <= 0.0, 0.0, np.where(t <= 0.0, e, drawn))


def crank_energy_array(j: float, w, w_before: float = 0.0):
    """``crank_energy`` on an array of speeds."""
    w = np.asarray(w, dtype=float)
    return np.where(w > w_before, 0.5 * j * (w * w - w_before * w_before), 0.0)


def hydraulic_crank_energy(pm, acc, v_gas: float, w: float, e_mech: float, dt: float) -> float | None:
    """Energy [J] the gas gives up for a pump/motor to put ``e_mech`` into the crank
    (its efficiency at the crank's speed, the mean cranking torque within its limits
    and the port pressure, and the port's √η), or None where it cannot motor."""
    if e_mech <= 0.0:
        return 0.0
    p = acc.pressure(v_gas)
    dp = p * math.sqrt(acc.efficiency) - pm.reservoir_pressure
    t_mot, _ = pm.torque_limits(w, dp)
    if t_mot <= 0.0 or dp <= 0.0:
        return None
    t = min(_crank_torque(e_mech, w, dt), t_mot)
    if t <= 0.0:
        return None
    _, q = pm.operate(w, t, dp)
    if q <= 0.0:
        return None
    # fluid out at q against the gas pressure: the gas gives q p per unit time for shaft power t w
    return e_mech * q * p / (t * w)


def gas_volume_after_draw(acc, v_gas: float, energy: float) -> float | None:
    """The gas volume after the gas gives up ``energy`` [J] from ``v_gas`` (the stored
    energy (p V − p0 V0)/(n − 1) falls by exactly that), or None where it holds less."""
    if energy <= 0.0:
        return v_gas
    n = acc.polytropic_index
    p0v0 = acc.precharge_pressure * acc.gas_volume_max
    pv = acc.pressure(v_gas) * v_gas - (n - 1.0) * energy
    if pv < p0v0:
        return None
    c = p0v0 * acc.gas_volume_max ** (n - 1.0)          # p V^n
    return min(acc.gas_volume_max, (pv / c) ** (1.0 / (1.0 - n)))


def fuel_crank_kg(e_mech: float, lhv_j_per_kg: float, efficiency: float) -> float:
    """Fuel [kg] for cranking from the engine's own fuel at a fuel → shaft efficiency."""
    return e_mech / (lhv_j_per_kg * efficiency) if e_mech > 0.0 else 0.0
