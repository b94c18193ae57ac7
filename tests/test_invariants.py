"""Physical invariants over many random but physical buses and cycles (hypothesis).

Each bundled bus with its mass, rolling resistance and accessory load drawn
from a band around its file's, over cycles built from random stop-go segments on a random grade:
the energy audit closes, the storages stay inside their limits, no interval
burns negative fuel; a higher rolling resistance never burns less; a heavier TV
burns more (and every bus on every bundled cycle); a steeper grade never raises
the top speed; a larger battery never lasts fewer cycles under the same current.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hesbus_cli.analyses.fuel import summary
from hesbus_cli.analyses.performance import top_speed
from hesbus_cli.components.electric import Battery, battery_life_cycles, severity_factor
from hesbus_cli.components.hydraulic import Accumulator
from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run

BUSES = {b: load_vehicle(b) for b in ("tv", "hhv", "hev", "hesv")}
# How many examples: the hypothesis profile (tests/conftest.py; HESBUS_HYPOTHESIS=hunt searches harder)


@st.composite
def cycles(draw, lowest_grade=-0.03):
    """Stop-go segments: stand, accelerate to a speed, cruise, brake to a stop; 1 s steps."""
    grade = draw(st.floats(lowest_grade, 0.04))
    v, trace = 0.0, [0.0]
    for _ in range(draw(st.integers(1, 4))):
        trace += [0.0] * draw(st.integers(0, 15))
        top = draw(st.floats(8.0, 70.0)) / 3.6
        accel = draw(st.floats(0.3, 1.0))
        while v < top:
            v = min(top, v + accel)
            trace.append(v)
        trace += [v] * draw(st.integers(0, 60))
        decel = draw(st.floats(0.4, 1.5))
        while v > 0:
            v = max(0.0, v - decel)
            trace.append(v)
    trace += [0.0] * 5
    t = np.arange(len(trace), dtype=float)
    return Cycle(name="random", time_s=t, speed_mps=np.array(trace), grade=np.full(len(t), grade))


def variant(graph, mass_factor=1.0, rolling_factor=1.0, accessory_kw=None):
    ch = graph.chassis
    rl = dataclasses.replace(ch.road_load, b0=ch.road_load.b0 * rolling_factor)
    acc = ch.accessory_power_w if accessory_kw is None else accessory_kw * 1000.0
    return dataclasses.replace(graph, chassis=dataclasses.replace(ch, mass_kg=ch.mass_kg * mass_factor,
                                                                  road_load=rl, accessory_power_w=acc))


def fuel_of(result) -> float:
    """The fuel a bus is judged by: equivalent fuel where it has a storage (Table 5)."""
    s = summary(result)
    return s.get("equivalent_fuel_kg", s["fuel_kg"])


def storage_levels(result):
    """(storage, levels over the cycle) for every storage of the run: SOC [-] or pressure [Pa]."""
    return [(t.component, t.level) for t in result.storages.values()]


def fuel_rates(result):
    return result.series["fuel_rate"]


@given(bus=st.sampled_from(sorted(BUSES)), cycle=cycles(), mass=st.floats(0.8, 1.3),
       rolling=st.floats(0.7, 1.5), accessories=st.sampled_from([None, 0.0, 3.0, 8.0]))
def test_audit_closes_storages_stay_inside_fuel_never_negative(bus, cycle, mass, rolling, accessories):
    res = run(variant(BUSES[bus], mass, rolling, accessories), cycle, balance=False)
    audit = res.audit
    assert abs(audit.residual_fraction) < 0.005
    assert np.all(fuel_rates(res) >= 0)
    for storage, levels in storage_levels(res):
        if isinstance(storage, Battery):
            assert np.all(levels >= storage.soc_min - 1e-9) and np.all(levels <= storage.soc_max + 1e-9)
        else:
            assert np.all(levels >= storage.min_pressure * (1 - 1e-9))
            assert np.all(levels <= storage.max_pressure * (1 + 1e-9))


@given(cycle=cycles(lowest_grade=0.0), more=st.floats(0.05, 0.3))
# most random uphill trips are more than the TV can follow (the assume below drops them);
# hypothesis's filtering health check then fails or not by what ran before in the session
# (the same 60 examples, the same results), so it is not asked here
@settings(suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
def test_heavier_bus_burns_more(cycle, more):
    """The TV on random trips on the flat or uphill (downhill gravity does the work).

    Not the hybrids on short random trips: hypothesis found their rule-based strategies
    burning less when heavier there, for reasons that are the strategies', not a fault
    of the model: a heavier HHV (12.5 %) regenerated a little more, crossed the machine's
    p1 threshold and spared an engine start the lighter one needed (9 s trip, 0.3 %
    less); a heavier HESV (25 %) ran its engine at a better load instead of draining
    its storage, which equivalent fuel counts at a fixed 30 % conversion (38 s climb,
    2.1 % less).  On every bundled cycle every bus is strictly monotone (next test)."""
    g = BUSES["tv"]
    light = run(g, cycle, balance=False)
    heavy = run(variant(g, 1 + more), cycle, balance=False)
    assume(not light.corrected_steps and not heavy.corrected_steps)   # one that falls behind drives another cycle
    assert fuel_of(heavy) > fuel_of(light)


@pytest.mark.parametrize("bus", sorted(BUSES))
def test_heavier_and_higher_rolling_resistance_burn_more_on_every_bundled_cycle(bus):
    from hesbus_cli import bundled
    from hesbus_cli.io.cycle_files import load_cycle
    g = BUSES[bus]
    for name in bundled.names("cycles"):
        c = load_cycle(name)
        base = fuel_of(run(g, c, balance=False))
        assert fuel_of(run(variant(g, 1.1), c, balance=False)) > base, name
        assert fuel_of(run(variant(g, 1.0, 1.2), c, balance=False)) > base, name


@given(bus=st.sampled_from(sorted(BUSES)), cycle=cycles(), more=st.floats(0.05, 0.5))
def test_higher_rolling_resistance_never_lowers_fuel(bus, cycle, more):
    g = BUSES[bus]
    low = run(g, cycle, balance=False)
    high = run(variant(g, 1.0, 1 + more), cycle, balance=False)
    assume(not low.corrected_steps and not high.corrected_steps)
    assert fuel_of(high) >= fuel_of(low)


@given(bus=st.sampled_from(sorted(BUSES)), grade=st.floats(0.0, 0.08), steeper=st.floats(0.002, 0.05),
       mass=st.floats(0.8, 1.3))
def test_steeper_grade_never_raises_top_speed(bus, grade, steeper, mass):
    g = variant(BUSES[bus], mass)
    assert top_speed(g, grade=grade + steeper)[0] <= top_speed(g, grade=grade)[0] + 1e-9


@given(current=st.lists(st.floats(-400, 400, allow_subnormal=False), min_size=10, max_size=200),
       capacity=st.floats(5, 100), larger=st.floats(1.01, 3.0))
def test_larger_battery_never_lasts_fewer_cycles(current, capacity, larger):
    i = np.abs(np.array(current))
    assume(i.sum() > 1e-3)          # a battery that never carries current lasts for ever either way

    def life(q):
        return battery_life_cycles(float(np.sum(severity_factor(i / q) * i)), q)
    assert life(capacity * larger) > life(capacity)


@pytest.mark.parametrize("bus", ["hev", "hesv"])
def test_battery_life_grows_with_capacity_in_a_run(bus):
    """The same bus and cycle with a larger pack: the C-rate severity falls, so the pack lasts longer."""
    from hesbus_cli.io.cycle_files import load_cycle
    g = BUSES[bus]
    name, batt = next((k, s) for k, s in g.storages.items() if isinstance(s, Battery))
    big = dataclasses.replace(g, storages={**g.storages, name: dataclasses.replace(batt, capacity_ah=batt.capacity_ah * 2)})
    c = load_cycle("ccbc")
    base = summary(run(g, c, balance=False))["battery_life_cycles"]
    assert summary(run(big, c, balance=False))["battery_life_cycles"] > base
