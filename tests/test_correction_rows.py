"""The forward check's corrections cost little on a long day (issue 10): the candidate
rows a correction evaluates ahead on arrays (``chain.SPECULATED`` grids of its last pass,
and the first grid of the next interval at the end speeds it will likely reach,
``chain.AHEAD``) are the very rows each interval alone would give, and where the machine
may not drive the check judges its candidates in plain floats instead
(``chain.ChainRun._walk``), skipping those a falling margin rules out, with the same
answers; so the work saved changes no result."""

import numpy as np
import pytest

from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import chain, run
from hesbus_cli.simulation.forward_check import grid
from hesbus_cli.simulation.hybrid import (CandidateRow, GearTables, candidate_rows, candidate_rows_blocks,
                                          lumped_shafts)

from conftest import assert_same_run


def _speed_ranges(seed: int, n: int):
    """n random (lowest, highest end speed, candidates) of a forward check's pass: some
    from standstill, some empty, spans from tiny to 30 m/s."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        lo = float(rng.uniform(0, 30)) * (rng.random() < 0.9)
        hi = lo if rng.random() < 0.05 else lo + float(rng.uniform(0, 1)) ** 4 * 30
        yield lo, hi, int(rng.choice([2, 3, 48, 64]))


def test_grid_is_linspace():
    for lo, hi, m in _speed_ranges(3, 20000):
        assert np.array_equal(grid(lo, hi, m), np.linspace(lo, hi, m))


@pytest.mark.parametrize("bus", ("hev", "hhv"))
def test_blocks_give_each_interval_its_own_rows(bus):
    graph = load_vehicle(bus)
    ep, mp = graph.engine_path, graph.machine_paths()[0]
    lumped = lumped_shafts(graph, ep, mp)
    tables = GearTables(graph, ep, mp, lumped)
    gears = len(ep.gearbox.ratios) if ep.gearbox is not None else 1
    rng = np.random.default_rng(5)
    for _ in range(50):
        blocks = []
        for _ in range(int(rng.integers(1, 6))):
            v0 = float(rng.uniform(0, 25))
            lo = float(rng.uniform(0, v0 + 2))
            cand = grid(lo, lo + float(rng.uniform(0, 3)), int(rng.choice([2, 48])))
            blocks.append((v0, cand, float(rng.choice([0.5, 1.0, 2.0])), float(rng.uniform(-0.06, 0.06)),
                           int(rng.integers(0, gears))))
        together = candidate_rows_blocks(graph, ep, mp, lumped, blocks, tables)
        at = 0
        for v0, cand, dt, grade, gear in blocks:
            alone = candidate_rows(graph, ep, mp, lumped, v0, cand, dt, grade, gear, tables)
            part = slice(at, at + len(cand))
            assert sorted(alone) == sorted(together)
            for key, value in alone.items():
                if key == "states":
                    for a, b in zip(value, together[key]):
                        assert np.array_equal(a, b[part]), key
                else:
                    assert np.array_equal(value, together[key][part]), key
            at += len(cand)


def _repeated(cycle: Cycle, n: int) -> Cycle:
    duration_s = cycle.time_s[-1] - cycle.time_s[0]

    def joined(a, shift=0.0):
        return np.concatenate([a] + [a[1:] + i * shift for i in range(1, n)])
    return Cycle(name=f"{cycle.name}_x{n}", time_s=joined(cycle.time_s, duration_s),
                 speed_mps=joined(cycle.speed_mps), grade=joined(cycle.grade), source=cycle.source)


@pytest.mark.parametrize("bus, cycle, repeats", [("hev", "ccbc", 4), ("hev", "nyc_truck", 1),
                                                 ("hhv", "nyc_truck", 1)])
def test_rows_evaluated_ahead_change_no_result(bus, cycle, repeats, monkeypatch):
    """On the CCBC four times the HEV's battery reaches its floor and the check corrects
    tens of times where the machine may not drive, the case the rows ahead serve; the
    same runs without them agree bit for bit (the check on arrays throughout: the rows ahead
    serve a strategy that weighs candidates, whose rows are arrays only)."""
    monkeypatch.setattr(chain.ChainRun, "FLOAT_ROWS", False)
    graph = load_vehicle(bus)
    c = load_cycle(cycle)
    c = _repeated(c, repeats) if repeats > 1 else c
    default = run(graph, c, balance=False)
    evaluated = []
    monkeypatch.setattr(chain, "candidate_rows_blocks",
                        lambda *a, **k: evaluated.append(len(a[4])) or candidate_rows_blocks(*a, **k))
    default = run(graph, c, balance=False)
    if repeats > 1:       # the battery at its floor: the next interval's grids came along
        assert evaluated and max(evaluated) > 3
    monkeypatch.setattr(chain.ChainRun, "_next_grids", lambda self, *a: ([], None))
    plain = run(graph, c, balance=False)
    assert_same_run(default, plain)


@pytest.mark.parametrize("bus, cycle, repeats", [("hev", "ccbc", 4), ("hev", "orange_county_bus", 2),
                                                 ("hhv", "nyc_truck", 2), ("hev", "manhattan_bus", 2)])
def test_float_rows_change_no_result(bus, cycle, repeats, monkeypatch):
    """Where the machine may not drive, the check judges candidates in plain floats and,
    where the margin provably falls (``CandidateRow.falls``), only the few around where it
    crosses; the runs agree bit for bit with the check on arrays."""
    graph = load_vehicle(bus)
    c = load_cycle(cycle)
    c = _repeated(c, repeats) if repeats > 1 else c
    judged, skipped = [], []
    falls = CandidateRow.falls

    def counted(self, lo, hi, dt, spacing):
        out = falls(self, lo, hi, dt, spacing)
        skipped.append(out)
        return out
    monkeypatch.setattr(CandidateRow, "falls", counted)
    walk = chain.ChainRun._walk
    monkeypatch.setattr(chain.ChainRun, "_walk", lambda self, i, cand: judged.append(i) or walk(self, i, cand))
    floats = run(graph, c, balance=False)
    monkeypatch.setattr(chain.ChainRun, "FLOAT_ROWS", False)
    arrays = run(graph, c, balance=False)
    assert judged and any(skipped)
    assert_same_run(arrays, floats)


def test_lazy_grid_is_grid():
    from hesbus_cli.simulation.forward_check import LazyGrid
    for lo, hi, m in _speed_ranges(4, 5000):
        lazy, want = LazyGrid(lo, hi, m), grid(lo, hi, m)
        assert [lazy[j] for j in range(m)] == want.tolist() and np.array_equal(np.asarray(lazy), want)
        assert lazy[-1] == want[-1] and len(lazy) == m
