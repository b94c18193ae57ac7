"""A day of service is charge balanced from its first quarter (issue 10,
``simulation.balance.prefix_of``): a cycle under four hours is searched exactly as
before; on a longer one the search starts from the balance of its first quarter,
and the answer meets the same tolerance on the whole day, or, where the start
brackets nothing, the day is searched as it would have been without it."""

import numpy as np
import pytest

from hesbus_cli import bundled
from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.simulation import balance as B
from hesbus_cli.simulation import run


def joined(names, n=1):
    """The cycles driven one after another, ``n`` times over (each starts and ends standing)."""
    t, v, g = [np.zeros(1)], [np.zeros(1)], [np.zeros(1)]
    end = 0.0
    for _ in range(n):
        for name in names:
            c = load_cycle(name)
            t.append(c.time_s[1:] - c.time_s[0] + end)
            v.append(c.speed_mps[1:])
            g.append(c.grade[1:])
            end = float(t[-1][-1])
    return Cycle(name="+".join(names) + f"_x{n}", time_s=np.concatenate(t), speed_mps=np.concatenate(v),
                 grade=np.concatenate(g))


def test_no_bundled_cycle_is_split():
    # every standard cycle (5-55 minutes), and the CCBC four times over, keeps its search
    for name in bundled.names("cycles"):
        assert B.prefix_of(load_cycle(name)) is None, name
    assert B.prefix_of(joined(["ccbc"], 4)) is None


def test_the_prefix_is_the_first_quarter_to_a_standstill():
    day = joined(["ccbc", "manhattan_bus", "orange_county_bus", "wvu_suburban"], 3)
    assert day.duration_s >= 4 * B.MIN_PREFIX_S
    p = B.prefix_of(day)
    k = len(p.time_s)
    assert p.duration_s >= B.PREFIX_SHARE * day.duration_s
    assert p.speed_mps[-1] == 0.0 and np.all(day.speed_mps[np.flatnonzero(
        day.time_s >= day.time_s[0] + B.PREFIX_SHARE * day.duration_s)[0]:k - 1] > 0.0)
    assert np.array_equal(p.time_s, day.time_s[:k]) and np.array_equal(p.grade, day.grade[:k])
    # a day that never stops after its first quarter is not split
    moving = Cycle(name="no stop", time_s=day.time_s, speed_mps=np.where(day.time_s > 3600.0, 10.0, day.speed_mps),
                   grade=day.grade)
    assert B.prefix_of(moving) is None


class _Run:
    """What the search reads of a run: its level over time."""

    def __init__(self, fx):
        self.level = np.array([0.0, fx])
        self.time_s = np.array([0.0, 1.0])


class _Spec:
    soc_tolerance = 0.005
    max_iterations = 40


def _counted(fun):
    xs = []

    def f(x):
        xs.append(x)
        fx = fun(x)
        return fx, _Run(fx)
    return f, xs


def stairs(x):
    """A staircase falling through zero: a narrow balanced step at [18.820, 18.824)."""
    return 0.05 if x < 18.820 else (-0.0001 if x < 18.824 else (-0.0234 if x < 18.84 else -0.07))


def test_near_search_accepts_its_start():
    f, xs = _counted(stairs)
    (x, _), bracket = B._search_near(f, (0.0, 44.0), 18.8228, -4.0, _Spec)
    assert xs == [18.8228] and x == 18.8228 and bracket is None


def test_near_search_widens_then_refines_to_the_tolerance():
    f, xs = _counted(stairs)
    (x, _), bracket = B._search_near(f, (0.0, 44.0), 18.70, -4.0, _Spec)
    assert 18.820 <= x < 18.824 and len(xs) <= 8
    assert bracket is not None and bracket[1] * bracket[3] < 0


@pytest.mark.parametrize("slope", [None, 4.0])
def test_near_search_gives_up_without_a_direction_or_the_wrong_one(slope):
    f, xs = _counted(stairs)
    found, _ = B._search_near(f, (0.0, 44.0), 18.70, slope, _Spec)
    assert found is None and len(xs) <= B.MAX_WIDENINGS + 2


def test_a_start_that_brackets_nothing_leaves_the_ordinary_search(hev, ccbc):
    # the start's slope points away from the balance: the near search gives up and the
    # ordinary search runs, to the very answer it gives without a start
    plain = lambda s: run(hev, ccbc, balance=False, strategy=s)
    name = hev.strategy.balance.threshold
    without = B.balanced_run(plain, hev.strategy, "hev", "ccbc")
    start = B.Start(threshold=name, value=5.0, slope=+1.0, also={}, cyclic_start=None, record={})
    with_start = B.balanced_run(plain, hev.strategy, "hev", "ccbc", start)
    assert with_start.balance["value"] == without.balance["value"]
    assert with_start.balance["evaluations"] > without.balance["evaluations"]
    assert "prefix" not in with_start.balance and "prefix" not in without.balance


def test_a_long_day_balances_from_its_first_quarter(hev):
    day = joined(["ccbc"], 16)
    r = run(hev, day)
    tol = hev.strategy.balance.soc_tolerance
    assert abs(r.level[-1] - r.level[0]) <= tol
    p = r.balance["prefix"]
    assert p["duration_s"] == pytest.approx(day.duration_s / 4)
    assert p["soc_tolerance"] == pytest.approx(tol * p["duration_s"] / day.duration_s)
    assert r.balance["evaluations"] <= 3


def test_a_long_day_unlike_its_first_quarter_still_balances(hev):
    # the first quarter (the CCBC, Manhattan and Orange County) balances far from the day's
    # threshold: the near search widens to it, and the answer holds on the whole day
    day = joined(["ccbc", "manhattan_bus", "orange_county_bus", "wvu_suburban", "nyc_composite", "wvu_city",
                  "cbd_bus_sae_j1376", "udds_hdv", "denver_16th_st_mall_bus"], 2)
    r = run(hev, day)
    assert abs(r.level[-1] - r.level[0]) <= hev.strategy.balance.soc_tolerance
    assert abs(r.balance["prefix"]["value"] - r.balance["value"]) > 1.0


def test_the_hesv_day_balances_both_storages_from_its_first_quarter(hesv):
    r = run(hesv, joined(["ccbc"], 16))
    assert abs(r.level[-1] - r.level[0]) <= hesv.strategy.balance.soc_tolerance
    assert r.accumulator_cycle["converged"] and r.balance["prefix"]["evaluations"] >= 1
    assert r.balance["evaluations"] <= 3


def test_the_cyclic_search_takes_the_run_it_is_given():
    calls = []

    def run_from(p0):
        calls.append(p0)
        return f"run from {p0}", p0 + 0.5e5      # ends within 1 bar of where it began

    r, record = B.cyclic_accumulator(run_from, 100e5, 300e5, 200e5, first=("given", 200e5))
    assert calls == [] and r == "given" and record["runs"] == 1 and record["converged"]
    # the given run ends 50 bar above its start: the next from there, where it ended
    r, record = B.cyclic_accumulator(run_from, 100e5, 300e5, 200e5, first=("given", 250e5))
    assert r != "given" and calls[0] == 250e5 and record["runs"] >= 2


def test_the_hesv_balance_is_not_run_again_for_the_accumulator(hesv, ccbc, monkeypatch):
    # the accumulator's cyclic search after the balance starts from the balance's accepted
    # run (same threshold, same start): taken, not run again, and the very run a fresh one gives
    import hesbus_cli.simulation as S
    calls = []
    simulate = S.simulate
    monkeypatch.setattr(S, "simulate", lambda state: calls.append(1) or simulate(state))
    r = run(hesv, ccbc)
    assert len(calls) == r.balance["evaluations"] + 2     # the file's start (two cyclic runs) + the search
    p0 = r.accumulator_cycle["initial_pressure_bar"] * 1e5
    again = run(hesv, ccbc, balance=False, strategy=r.strategy, initial_levels={"accumulator": p0})
    assert np.array_equal(again.level, r.level)
    assert np.array_equal(again.storages["accumulator"].level, r.storages["accumulator"].level)


class _TwoThresholds:
    """A strategy with a threshold that cannot balance (a) and a fallback that can (b)."""

    class balance:
        threshold, range = "a", (0.0, 1.0)
        fallback_threshold, fallback_range = "b", (0.0, 60.0)
        soc_tolerance, max_iterations = 0.005, 40

    def __init__(self, a=0.5, b=30.0):
        self.a, self.b = a, b

    def with_threshold(self, name, value):
        return _TwoThresholds(**{"a": self.a, "b": self.b, name: value})

    def threshold_value(self, name):
        return getattr(self, name)


def test_a_start_on_the_fallback_holds_the_first_threshold_where_the_prefix_did():
    seen = []

    def run_with(s):
        seen.append((s.a, s.b))
        r = _Run(0.2 - 0.01 * s.b)       # balanced at b = 20 whatever a is
        r.strategy = s
        return r

    start = B.Start(threshold="b", value=19.9, slope=-0.01, also={"a": 0.25}, cyclic_start=None, record={"x": 1})
    r = B.balanced_run(run_with, _TwoThresholds(), "bus", "day", start)
    assert seen == [(0.25, 19.9)] and r.balance["also"] == {"a": 0.25} and r.balance["prefix"] == {"x": 1}
    assert r.balance["threshold"] == "b" and r.balance["evaluations"] == 1


def test_a_failed_start_leaves_the_fallback_where_it_would_be():
    # the near search's runs do not move the value the fallback holds the first threshold at
    seen = []

    def run_with(s):
        seen.append((s.a, s.b))
        r = _Run((0.35 if s.a != 0.9 else 0.32) - 0.01 * s.b)   # a never balances; its run at 0.9 is the closest
        r.strategy = s
        return r

    start = B.Start(threshold="a", value=0.9, slope=+1.0, also={}, cyclic_start=None, record={})
    r = B.balanced_run(run_with, _TwoThresholds(), "bus", "day", start)
    plain = B.balanced_run(lambda s: run_with(s), _TwoThresholds(), "bus", "day")
    assert r.balance["also"] == plain.balance["also"] and r.balance["value"] == plain.balance["value"]
    assert "prefix" not in r.balance and r.balance["also"] == {"a": 0.5} and (0.9, 30.0) in seen
