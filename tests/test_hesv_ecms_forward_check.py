"""The HESV's ECMS in the forward check: the strategy's cheap test of where its step may
deliver a candidate end speed (``SynergyEcms.traction_possible``) is a necessary condition
of the step's own feasibility, so the check runs the step only where it may and finds the
same end speeds.

- on the arterial cycle (which the bus cannot follow everywhere), at every candidate end
  speed of the first feasibility calls, the step is feasible only where the test says it
  may be;
- a single pass with the test and one without it give the same run, array by array, bit
  for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from hesbus_cli.io.cycle_files import load_cycle
from hesbus_cli.loader.strategy_files import with_strategy
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import planetary, run
from hesbus_cli.strategies.synergy_ecms import SynergyEcms

CYCLE = "arterial_sae_j1376"


@pytest.fixture(scope="module")
def hesv_ecms():
    return with_strategy(load_vehicle("hesv"), "ecms")


@pytest.fixture(scope="module")
def cycle():
    return load_cycle(CYCLE)


def test_the_test_is_a_necessary_condition(hesv_ecms, cycle, monkeypatch):
    checked = []
    original = planetary.PlanetaryRun.feasible_at

    def feasible_at(self, k, cand):
        if len(checked) < 12:
            soc, vgas, m = self.soc, self.vgas, len(cand)
            dem = list(zip(*self._wheel_demand(np.full(m, self.v[k]), cand, np.full(m, self.dt[k]),
                                               np.full(m, self.grade[k]))))
            rec = self.rec
            before = (k == 0 or bool(rec["engine_on"][k - 1]), rec["w_e"][k - 1] if k > 0 else 0.0,
                      self.mode_of[k - 1] if k > 0 else planetary.MODE_NONE)
            possible = self.strategy.traction_possible(k, dem, self.t[k + 1] - self.t[k], soc[k], vgas[k], before)
            full = [self._step(k, dem[j], soc[k], vgas[k], self.band_state)[5] for j in range(m)]
            checked.append((k, full, [possible[j] for j in range(m)]))
        return original(self, k, cand)

    monkeypatch.setattr(planetary.PlanetaryRun, "feasible_at", feasible_at)
    run(hesv_ecms, cycle, balance=False)
    assert len(checked) == 12
    wrong = [(k, j) for k, full, possible in checked for j in range(len(full)) if full[j] and not possible[j]]
    assert not wrong, f"feasible where the test says it cannot be: (interval, candidate) {wrong}"
    # the test rules out most of the infeasible candidates (what makes it worth having)
    infeasible = sum(not f for _, full, _ in checked for f in full)
    ruled_out = sum(not p for _, _, possible in checked for p in possible)
    assert infeasible > 0 and ruled_out >= 0.9 * infeasible


def test_the_same_run_with_and_without_the_test(hesv_ecms, cycle, monkeypatch):
    fast = run(hesv_ecms, cycle, balance=False)
    assert fast.corrected_steps > 10          # the forward check had work to do
    monkeypatch.setattr(SynergyEcms, "traction_possible", None)
    slow = run(hesv_ecms, cycle, balance=False)
    assert fast.corrected_steps == slow.corrected_steps
    assert fast.modes == slow.modes
    for name, a, b in [("achieved_speed", fast.achieved_speed, slow.achieved_speed), ("soc", fast.soc, slow.soc),
                       ("pressure", fast.pressure, slow.pressure), ("gas_volume", fast.gas_volume, slow.gas_volume)] \
            + [(f"rec[{k}]", fast.rec[k], slow.rec[k]) for k in slow.rec]:
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), name
