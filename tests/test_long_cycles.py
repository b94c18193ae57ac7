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
