"""A bus day is many hours: the CCBC driven several times back to back
simulates like the single cycle, repeat after repeat, and evaluating the
intervals window by window ahead of the run (``chain.WINDOW``) gives what
evaluating them all at once would (issue 10).  Speed is measured by
benchmarks/bench_core.py, not here."""

import numpy as np
import pytest

from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import chain, run

from conftest import assert_same_run

BUSES = ("tv", "hev", "hhv", "hesv")


def repeated_cycle(cycle: Cycle, n: int) -> Cycle:
    """The cycle driven ``n`` times back to back (its last sample is the next repeat's first)."""
    duration_s = cycle.time_s[-1] - cycle.time_s[0]

    def joined(a, shift=0.0):
        return np.concatenate([a] + [a[1:] + i * shift for i in range(1, n)])
    return Cycle(name=f"{cycle.name}_x{n}", time_s=joined(cycle.time_s, duration_s),
                 speed_mps=joined(cycle.speed_mps), grade=joined(cycle.grade), source=cycle.source)


def repeat_distances_m(result, n: int) -> list:
    v, dt = result.achieved_speed, np.diff(result.time_s)
    d = 0.5 * (v[1:] + v[:-1]) * dt
    return [float(np.sum(part)) for part in np.split(d, n)]


@pytest.mark.parametrize("bus", BUSES)
def test_ccbc_three_times_is_three_ccbc(bus):
    graph = load_vehicle(bus)
    ccbc = load_cycle("ccbc")
    one = run(graph, ccbc, balance=False)
    three = run(graph, repeated_cycle(ccbc, 3), balance=False)
    n = len(ccbc.time_s) - 1
    assert len(three.time_s) == 3 * n + 1
    assert three.time_s[-1] == pytest.approx(3 * ccbc.duration_s)
    # the run is causal: its first repeat is the single run, sample for sample
    assert np.array_equal(three.achieved_speed[:n + 1], one.achieved_speed)
    if one.storages:
        assert np.array_equal(three.level[:n + 1], one.level)
    # every later repeat drives the cycle too; the forward check may lower a few speeds
    # where the storage has reached its floor
    for d in repeat_distances_m(three, 3):
        assert d == pytest.approx(one.distance_m, rel=2e-3)
    assert three.distance_m == pytest.approx(3 * one.distance_m, rel=2e-3)
    assert three.fuel_kg > 2 * one.fuel_kg


@pytest.mark.parametrize("bus", ("tv", "hev", "hhv"))
def test_windows_change_no_result(bus, monkeypatch):
    """Tiny windows (the gears carried from window to window, the precompute
    redone from each correction on) give the default windows' results bit for bit;
    the NYC truck cycle makes each of these buses correct tens of times."""
    graph = load_vehicle(bus)
    cycle = load_cycle("nyc_truck")
    default = run(graph, cycle, balance=False)
    monkeypatch.setattr(chain, "WINDOW", 5)
    monkeypatch.setattr(chain, "FIRST_WINDOW", 2)
    small = run(graph, cycle, balance=False)
    assert_same_run(default, small)


def test_the_cyclic_search_keeps_only_its_closest_run():
    """A day-long or forward run holds tens of MB: the accumulator's cyclic search keeps the
    closest run only, the others let go once judged (here a search that never converges)."""
    import gc
    import weakref

    from hesbus_cli.simulation.balance import cyclic_accumulator

    class Run:
        pass

    alive, most = [], []

    def run_from(p0):
        gc.collect()
        most.append(sum(ref() is not None for ref in alive))     # runs held when the next starts
        r = Run()
        alive.append(weakref.ref(r))
        return r, p0 + 5e5 + 1e-3 * p0 ** 0.5       # always ends above its start: no steady state

    result, record = cyclic_accumulator(run_from, 100e5, 300e5, 150e5)
    assert record["converged"] is False and record["runs"] > 3
    assert max(most) <= 1
    assert isinstance(result, Run)


def _schedule_one_by_one(gearbox, speeds, gear):
    out = []
    for v in speeds:
        gear = gearbox.next_gear(gear, v)
        out.append(gear)
    return np.array(out, np.intp)


def test_the_gear_schedule_on_arrays_is_the_one_by_one_schedule():
    """An ordered schedule is worked out on whole arrays (each shift point a hysteresis,
    the gear the count of those set); it must be ``next_gear`` applied speed by speed,
    on random speeds, on speeds exactly at the shift points and from every start gear,
    and an unordered schedule (downshift speeds not rising) falls back to the loop."""
    import dataclasses

    from hesbus_cli.components import driveline
    gearbox = load_vehicle("tv").primary.gearbox
    assert gearbox.ordered
    rng = np.random.default_rng(7)
    points = np.concatenate([gearbox.upshift_mps, gearbox.downshift_mps])
    for trial in range(200):
        n = int(rng.integers(driveline.SCHEDULE_LOOP_BELOW, 3000))
        top = float(gearbox.upshift_mps[-1]) * 1.3
        v = (np.abs(np.cumsum(rng.normal(0.0, 0.8, n))) % top) if trial % 2 else rng.uniform(0.0, top, n)
        at = rng.random(n) < 0.1
        v[at] = rng.choice(points, int(at.sum()))
        start = int(rng.integers(0, gearbox.n_states))
        assert np.array_equal(gearbox.schedule(v, start), _schedule_one_by_one(gearbox, v, start)), trial
        assert np.array_equal(gearbox.next_gears(start, v), [gearbox.next_gear(start, x) for x in v])
    odd = dataclasses.replace(gearbox, downshift_mps=gearbox.downshift_mps[[0, 2, 1, 3, 4]])
    assert not odd.ordered
    v = rng.uniform(0.0, 25.0, 500)
    assert np.array_equal(odd.schedule(v, 0), _schedule_one_by_one(odd, v, 0))
    assert np.array_equal(odd.next_gears(2, v), [odd.next_gear(2, x) for x in v])


@pytest.mark.parametrize("bus", ("tv", "hev", "hhv"))
def test_evaluating_in_blocks_changes_no_result(bus, monkeypatch):
    """A long day's intervals are evaluated a block at a time
    (``quasi_static.evaluate_in_blocks``: the diesel bus's first pass, a parallel
    hybrid's result); tiny blocks, the gears carried from block to block, give the
    whole-array evaluation's run bit for bit."""
    from hesbus_cli.simulation import quasi_static
    graph = load_vehicle(bus)
    cycle = load_cycle("nyc_truck")
    monkeypatch.setattr(quasi_static, "EVALUATE_BLOCK", 10 ** 9)
    whole = run(graph, cycle, balance=False)
    monkeypatch.setattr(quasi_static, "EVALUATE_BLOCK", 7)
    blocks = run(graph, cycle, balance=False)
    assert_same_run(whole, blocks)
