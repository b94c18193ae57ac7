"""The HESV's two-state dynamic-programming optimum (issue 12): right before fast.

- its braking and standing step on arrays (``PlanetaryStepModel.coast``) is the run's
  step, interval by interval, on the rule-based CCBC run (with and without the parking
  charge); its traction step the run's too (a DP replay does what the step model said);
- on a tiny cycle the DP over SOC × gas volume × the engine's state equals an exhaustive
  search over every sequence of its candidate controls, the states followed exactly;
- halving the grid step changes the optimum by less than 0.5 %;
- the DP's controls replayed through ``simulate`` give its fuel within 0.5 %, and both
  storages end where they began;
- the optimum is below the rule-based strategy's and the ECMS's fuel on the CCBC, the ECMS
  within 3 % of it (issue 12);
- ``optimize hesv --json`` keys, ``simulate hesv --strategy dp``, ``compare --strategy
  rule,ecms,dp`` with the HESV, bad strategy files refused with exit 2.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hesbus_cli.analyses.optimize import optimize
from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.loader.strategy_files import load_strategy
from hesbus_cli.simulation import run
from hesbus_cli.simulation.planetary_step import PlanetaryStepModel
from hesbus_cli.strategies import synergy_dynamic_programming as sdp

from conftest import run_cli


@pytest.fixture(scope="module")
def hesv_optimum(hesv, ccbc):
    return optimize(hesv, ccbc)


# ---------------------------------------------------------------------------- one step model
@pytest.mark.parametrize("start_bar", [None, 160.0])
def test_coast_step_is_the_runs_braking_and_standing(hesv, ccbc, start_bar):
    """From its cyclic start (320 bar) and from 160 bar: the rule-based run charges the
    accumulator while standing below 180 bar (the engine started for it)."""
    levels = None if start_bar is None else {"accumulator": start_bar * 1e5}
    r = run(hesv, ccbc, balance=False, initial_levels=levels)
    model = PlanetaryStepModel(hesv, r.strategy)
    rec, accel = r.rec, r.series["accel"]
    checked = parked = 0
    for k in range(len(rec["vm"])):
        if rec["vm"][k] > 0 and rec["t_wheel"][k] > 0:
            continue
        out = model.coast(r.strategy, (rec["vm"][k], accel[k], rec["t_wheel"][k]), r.soc[k], r.gas_volume[k], r.dt[k],
                          k == 0 or rec["engine_on"][k - 1] > 0, rec["w_e"][k - 1] if k else 0.0)
        assert float(out["soc"]) == pytest.approx(r.soc[k + 1], rel=0, abs=1e-12), k
        assert float(out["gas_volume"]) == pytest.approx(r.gas_volume[k + 1], rel=1e-12), k
        assert float(out["fuel_rate"]) == pytest.approx(rec["fuel_rate"][k], rel=1e-9, abs=1e-12), k
        assert bool(out["engine_on"]) == (rec["engine_on"][k] > 0), k
        assert float(out["engine_speed"]) == pytest.approx(rec["w_e"][k], abs=1e-9), k
        checked += 1
        parked += bool(out["engine_on"])
    assert checked > 600
    assert parked > 10              # the parking charge, and its starts, among them


def test_coast_and_traction_broadcast_over_the_grid(hesv, ccbc):
    """An SOC column against a gas-volume row gives, state for state, what one state gives."""
    r = run(hesv, ccbc, balance=False)
    dp = load_strategy("dp", hesv)
    model = PlanetaryStepModel(hesv, dp)
    socs, vs = np.array([0.55, 0.6, 0.66]), model.acc.gas_volume(np.array([320e5, 250e5, 170e5]))
    rec, accel = r.rec, r.series["accel"]
    k_drive = next(k for k in range(len(rec["vm"])) if rec["vm"][k] > 8 and rec["t_wheel"][k] > 0)
    k_brake = next(k for k in range(len(rec["vm"])) if rec["vm"][k] > 8 and rec["t_wheel"][k] < 0)
    dem_d = (rec["vm"][k_drive], accel[k_drive], rec["t_wheel"][k_drive])
    dem_b = (rec["vm"][k_brake], accel[k_brake], rec["t_wheel"][k_brake])
    c = sdp.interval_candidates(model, dp, dem_d, 1.0, socs, vs)
    grid = model.traction(c, dem_d, socs[:, None, None], vs[None, :, None], 1.0, False)
    coast = model.coast(dp, dem_b, socs[:, None], vs[None, :], 1.0)
    for i in range(3):
        for j in range(3):
            one = model.traction(c, dem_d, socs[i], vs[j], 1.0, False)
            for key in ("fuel_rate", "soc", "gas_volume", "ok"):
                assert np.array_equal(np.broadcast_to(grid[key], (3, 3, len(c)))[i, j], one[key]), key
            b = model.coast(dp, dem_b, socs[i], vs[j], 1.0)
            assert float(b["soc"]) == coast["soc"][i, j] and float(b["gas_volume"]) == coast["gas_volume"][i, j]


def test_dp_replay_does_what_the_step_model_said(hesv, ccbc, monkeypatch):
    """Each traction interval of the replay: the run's fuel, SOC and gas volume are the step
    model's for the control the DP chose (its split's engine acceleration counted as the run
    counts it)."""
    chosen = {}
    original = sdp.SynergyDynamicProgramming.choose_traction

    def spy(self, k, dem, dt, soc, v_gas, before):
        c = original(self, k, dem, dt, soc, v_gas, before)
        chosen[k] = (c, dem, dt, soc, v_gas, before)
        return c

    monkeypatch.setattr(sdp.SynergyDynamicProgramming, "choose_traction", spy)
    cyc = dataclasses.replace(ccbc, time_s=ccbc.time_s[:400], speed_mps=ccbc.speed_mps[:400], grade=ccbc.grade[:400])
    dp = dataclasses.replace(load_strategy("dp", hesv), soc_grid=41, pressure_grid=15)
    r = run(dataclasses.replace(hesv, strategy=dp), cyc, balance=False, initial_levels={"accumulator": 320e5})
    m = r.strategy.model
    split_name = m.reports["power_split"].name
    roles = set()
    for k, (c, dem, dt, soc, v_gas, before) in chosen.items():
        assert c is not None
        from hesbus_cli.simulation.planetary_step import controls
        role, pm, mg, w_e = c
        ctl = controls(role, pm, mg, w_e)
        out = m.traction(ctl, dem, soc, v_gas, dt, before[0], before[1], before[2] == split_name)
        assert out["ok"][0]
        assert out["fuel_rate"][0] == pytest.approx(r.rec["fuel_rate"][k], rel=1e-9, abs=1e-12), (k, role)
        assert out["soc"][0] == pytest.approx(r.soc[k + 1], rel=0, abs=1e-12), (k, role)
        assert out["gas_volume"][0] == pytest.approx(r.gas_volume[k + 1], rel=1e-12), (k, role)
        roles.add(role)
    assert len(roles) >= 3


# ---------------------------------------------------------------------------- right
TINY = Cycle(name="tiny", time_s=np.arange(6.0), speed_mps=np.array([8.0, 8.4, 8.8, 9.2, 8.5, 7.8]),
             grade=np.zeros(6))


def _exhaustive(st, cycle, soc0, p0, socs, vs):
    """The least of the DP's objective (the fuel its step counts, ``step_cost``, plus the
    priced end shortfall of each storage) over every sequence of the DP's candidate
    controls, the states (the storages', the engine's with its speed) followed exactly,
    within the grid's range."""
    m = st.model
    dem, dts = sdp.trace(st, cycle)
    v0 = m.acc.gas_volume(p0)
    e_a0 = m.acc.stored_energy(v0)
    n = len(dts)
    split = m.reports["power_split"]
    leaves = [0]

    def inside(s, v):
        return socs[0] - 1e-12 <= s <= socs[-1] + 1e-12 and vs[0] * (1 - 1e-12) <= v <= vs[-1] * (1 + 1e-12)

    def rec(i, s, v, kind, w_prev, fuel):
        if not inside(s, v):
            return math.inf
        if i == n:
            leaves[0] += 1
            short = m.battery.energy_j * max(0.0, soc0 - s) + max(0.0, e_a0 - m.acc.stored_energy(v))
            return fuel + short * sdp.END_PRICE / m.lhv
        d, dt = dem[i], float(dts[i])
        if d[0] > 0 and d[2] > 0:
            c = sdp.interval_candidates(m, st, d, dt, socs, vs)
            cost, out = sdp.step_cost(m, st, c, d, s, v, dt, kind, w_prev)
            ok = out["ok"] & sdp.allowed(st, m, c, s, v, out["soc"])
            best = math.inf
            for j in np.flatnonzero(ok).tolist():
                nxt = "split" if c.role[j] == sdp.SPLIT else ("running" if out["engine_on"][j] else "off")
                best = min(best, rec(i + 1, float(out["soc"][j]), float(out["gas_volume"][j]), nxt,
                                     float(out["engine_speed"][j]), fuel + float(cost[j])))
            return best
        out = m.coast(st, d, s, v, dt, kind != "off", w_prev)
        return rec(i + 1, float(out["soc"]), float(out["gas_volume"]), "running" if out["engine_on"] else "off",
                   float(out["engine_speed"]), fuel + float(out["fuel_rate"]) * dt)

    assert split.name
    return rec(0, soc0, v0, "running", m.eng.idle_speed, 0.0), leaves[0]


def test_dp_equals_exhaustive_search_on_a_tiny_cycle(hesv):
    dp = dataclasses.replace(load_strategy("dp", hesv), torque_candidates=3, split_candidates=3, soc_grid=161,
                             soc_band=0.02, pressure_grid=161, pressure_band=60e5)
    graph = dataclasses.replace(hesv, strategy=dp)
    dp = dataclasses.replace(dp, graph=graph)
    prepared = dp.prepare(TINY, {"battery": 0.6, "accumulator": 250e5})
    plan = prepared.plan
    best, leaves = _exhaustive(prepared, TINY, 0.6, 250e5, plan.socs, plan.gas_volumes)
    assert leaves > 300                        # feasible sequences of 3 traction intervals' controls
    assert math.isfinite(best) and best > 0
    assert plan.fuel_kg == pytest.approx(best, rel=2e-3)


def test_dp_grid_halving_changes_the_optimum_by_under_half_a_percent(hesv, ccbc):
    dp = dataclasses.replace(load_strategy("dp", hesv), graph=hesv)
    levels = {"accumulator": 320e5}
    fine = dp.prepare(ccbc, levels).plan.fuel_kg
    coarse = dataclasses.replace(dp, soc_grid=(dp.soc_grid + 1) // 2, pressure_grid=(dp.pressure_grid + 1) // 2,
                                 plans={}).prepare(ccbc, levels).plan.fuel_kg
    assert abs(coarse - fine) / fine < 0.005


def test_dp_replayed_through_simulate_gives_its_fuel(hesv_optimum):
    doc, result = hesv_optimum
    assert doc["replay_fuel_l_per_100km"] == pytest.approx(doc["fuel_l_per_100km"], rel=0.005)
    assert result.max_speed_error_kmh < 1e-9          # the optimum follows the trace
    assert abs(result.audit.residual_kwh) < 1e-9
    # both storages back where they began (within a grid step: the SOC's 0.002, 1 bar)
    assert abs(doc["soc_final"] - doc["soc_initial"]) <= 0.003
    assert abs(doc["pressure_final_bar"] - doc["pressure_initial_bar"]) <= 1.0


def test_dp_is_never_above_a_simulated_strategy(hesv_optimum):
    doc, _ = hesv_optimum
    best = doc["fuel_l_per_100km"]
    assert doc["rule_based_fuel_l_per_100km"] >= best and doc["rule_based_gap_pct"] > 0
    assert doc["ecms_fuel_l_per_100km"] >= best and doc["ecms_gap_pct"] > 0
    # issue 12's target, the ECMS within 3 % of the optimum: 2.14 % (19.038 against 18.639 L/100 km,
    # the optimum free to charge the battery standing; 18.667 before; 3.03 % before a stop within
    # the start cost's horizon paid the rest of its start)
    assert doc["ecms_gap_pct"] <= 3.0
    assert doc["runtime_s"] <= 60.0


def test_dp_keys(hesv_optimum):
    doc, _ = hesv_optimum
    for key in ("vehicle", "cycle", "method", "fuel_l_per_100km", "soc_initial", "soc_final", "pressure_initial_bar",
                "pressure_final_bar", "grid", "runtime_s", "rule_based_fuel_l_per_100km", "ecms_fuel_l_per_100km",
                "rule_based_gap_pct", "ecms_gap_pct"):
        assert key in doc, key
    assert doc["method"] == "dp" and doc["vehicle"] == "hesv"
    assert doc["grid"]["soc_levels"] * doc["grid"]["pressure_levels"] == doc["grid"]["levels"]


# ---------------------------------------------------------------------------- the command line
def test_cli_optimize_and_simulate_hesv(tmp_path):
    out = tmp_path / "dp.csv"
    p = run_cli("optimize", "hesv", "--cycle", "ccbc", "--grid", "41", "--no-compare", "--json", "--out", str(out),
                timeout=600)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["grid"]["soc_levels"] == 41 and doc["grid"]["pressure_levels"] == 15
    assert doc["rule_based_fuel_l_per_100km"] is None and 17.0 < doc["fuel_l_per_100km"] < 20.0
    assert {"soc_initial", "soc_final", "pressure_initial_bar", "pressure_final_bar"} <= set(doc)
    assert out.read_text().startswith("time_s")
    p = run_cli("optimize", "hesv", "--cycle", "ccbc", "--strategy", "ecms")
    assert p.returncode == 2 and "synergy_dynamic_programming" in p.stderr and "Traceback" not in p.stderr


def test_cli_simulate_and_compare_with_the_hesv_dp(tmp_path):
    small = tmp_path / "small_dp.yaml"
    text = (bundled_text("hesv_dp")).replace("soc_grid: 81", "soc_grid: 41").replace("pressure_grid: 30",
                                                                                       "pressure_grid: 15")
    small.write_text(text)
    # a cycle the bus cannot follow everywhere: planned on the speed its rule-based run achieves,
    # the replay's forward check lowering the speed where the cycle asks too much
    p = run_cli("simulate", "hesv", "--cycle", "manhattan_bus", "--strategy", str(small), "--json", timeout=900)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["corrected_steps"] > 0 and "speed_not_followed" in p.stderr
    assert abs(doc["pressure_final_bar"] - doc["pressure_initial_bar"]) <= 1.0
    assert abs(doc["soc_final"] - doc["soc_initial"]) <= 0.01
    p = run_cli("compare", "hesv", "--cycle", "ccbc", "--strategy", "rule,ecms,dp", "--json", timeout=900)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    rows = {r.get("strategy"): r for r in doc["vehicles"]}
    assert list(rows) == ["rule", "ecms", "dp"] and all(r["vehicle"] == "hesv" for r in doc["vehicles"])
    assert not any(w["code"] == "strategy_not_available" for w in doc["warnings"])
    fuel = {k: r["equivalent_fuel_l_per_100km"] for k, r in rows.items()}
    assert fuel["dp"] < fuel["ecms"] < fuel["rule"]


def bundled_text(name: str) -> str:
    from hesbus_cli import bundled
    return bundled.resolve("strategies", name, what="strategy").read_text()


@pytest.mark.parametrize("edit,field", [
    (("soc_grid: 81", "soc_grid: 2"), "soc_grid"),
    (("torque_candidates: 7", "torque_candidates: 7\n  torque_candidate: 7"), "torque_candidate"),
    (("parking_engine_speed_rpm: 1500", "parking_engine_speed_rpm: 9000"), "parking_engine_speed_rpm"),
    (("electric: parallel_1_electric", "electric: power_split"), "electric"),
])
def test_bad_hesv_dp_files_are_refused(tmp_path, edit, field):
    bad = tmp_path / "bad_dp.yaml"
    bad.write_text(bundled_text("hesv_dp").replace(*edit))
    p = run_cli("simulate", "hesv", "--cycle", "ccbc", "--strategy", str(bad))
    assert p.returncode == 2 and "bad_dp.yaml" in p.stderr and field in p.stderr and "Traceback" not in p.stderr


def test_the_dp_drives_only_the_hesv_among_planetary_strategies(tmp_path):
    p = run_cli("simulate", "hev", "--cycle", "ccbc", "--strategy", "hesv_dp")
    assert p.returncode == 2 and "planetary_hybrid" in p.stderr and "Traceback" not in p.stderr
