"""The ECMS and the dynamic-programming optimum (issue 12): right before fast.

- DP against an exhaustive search over every control sequence on a tiny cycle
  (the same candidates, the states followed exactly, no grid);
- halving the grid step changes the optimum by less than 0.5 %;
- the DP's controls replayed through ``simulate`` give its fuel within 0.5 %;
- the optimum is never above any simulated strategy on the same bus and cycle;
- the ECMS: the equivalence factor moves the storage the way it must, its
  tabulated candidates decide as the step-by-step ones do, its runs close the
  energy audit with the engine charging the storage;
- strategy files and ``--strategy`` / ``optimize`` / ``compare --strategy`` from
  the command line, bad files refused with exit 2.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hesbus_cli import bundled
from hesbus_cli.analyses.fuel import summary
from hesbus_cli.analyses.optimize import optimize
from hesbus_cli.errors import InputError
from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.loader.strategy_files import load_strategy, with_strategy
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run
from hesbus_cli.simulation.hybrid import trace_intervals
from hesbus_cli.simulation.parallel_step import candidate_torques
from hesbus_cli.strategies import dynamic_programming as dpm

from conftest import run_cli


TINY = Cycle(name="tiny", time_s=np.arange(7.0), speed_mps=np.array([0.0, 1.2, 2.4, 3.4, 4.0, 3.0, 1.8]),
             grade=np.zeros(7))


def _exhaustive(strategy, cycle, level0):
    """The least fuel (the DP's objective: fuel plus the priced end shortfall) over every
    sequence of the DP's candidate controls, the storage state followed exactly."""
    graph = strategy.graph
    model, pre = trace_intervals(graph, cycle, strategy)
    drive = model.drive
    col = {k: np.asarray(pre[k], dtype=float).tolist() for k in
           ("vm", "dt", "t_wheel", "cap_e", "r_m", "eta_m", "w_m", "w_e", "te0", "te_slope")}
    n = len(col["dt"])
    state0 = drive.state_of(level0)
    e0 = float(model.stored_energy(state0))
    acc_w = graph.chassis.accessory_power_w if drive.kind == "soc" else 0.0
    leaves = [0]

    def rec(i, state, was_on, fuel):
        if i == n:
            leaves[0] += 1
            return fuel + max(0.0, e0 - float(model.stored_energy(state))) * dpm.END_PRICE / model.lhv
        vm, dt, dem = col["vm"][i], col["dt"][i], col["t_wheel"][i]
        r_m, eta_m, w_m = col["r_m"][i], col["eta_m"][i], col["w_m"][i]
        level = drive.level_of(state)
        regen_ok = level < strategy.regeneration_off_above and vm >= strategy.regeneration_min_speed
        best = math.inf
        if dem > 0 and vm > 0:
            lo, hi = drive.torque_range_array(w_m, state)
            t_m = candidate_torques(lo, hi, dem, col["cap_e"][i], r_m, eta_m, strategy.candidates)
            f, s_new, ok, _, _, on, start_fuel = model.traction(
                state, dt, dem, col["cap_e"][i], r_m, eta_m, w_m, col["w_e"][i], col["te0"][i], col["te_slope"][i],
                t_m, starting=not was_on)
            start_fuel = np.broadcast_to(start_fuel, t_m.shape)
            for j in range(len(t_m)):
                if not ok[j] or (t_m[j] > 0 and level <= strategy.machine_off_below) or (t_m[j] < 0 and not regen_ok):
                    continue
                best = min(best, rec(i + 1, float(s_new[j]), bool(on[j]),
                                     fuel + float(f[j]) * dt + float(start_fuel[j])))
            return best
        if dem < 0 and vm > 0 and w_m > 0:
            lo, _ = drive.torque_range_array(w_m, state)
            lo = max(float(lo), dem * eta_m / r_m) if regen_ok else 0.0
            t_m = lo * np.linspace(1.0, 0.0, strategy.candidates)
            s_new, ok, _ = model.braking(state, dt, dem, r_m, eta_m, w_m, t_m)
            for j in range(len(t_m)):
                if ok[j]:
                    best = min(best, rec(i + 1, float(s_new[j]), False, fuel))
            return best
        s_new, _, _ = drive.apply_array(w_m, 0.0, state, dt, acc_w)
        return rec(i + 1, float(s_new), False, fuel)

    return rec(0, state0, True, 0.0), leaves[0]


@pytest.mark.parametrize("name,level0,band", [("hev", 0.6, 0.01), ("hhv", 250e5, 30e5)])
def test_dp_equals_exhaustive_search_on_a_tiny_cycle(name, level0, band):
    graph = with_strategy(load_vehicle(name), "dp")
    strat = dataclasses.replace(graph.strategy, candidates=3, grid=1201, band=band)
    storage = graph.machine_paths()[0].source.storage
    plan = strat.prepare(TINY, {storage: level0}).plan
    best, leaves = _exhaustive(strat, TINY, level0)
    assert leaves > 200                       # the feasible ones of 6 x 6 x 6 x 6 x 3 x 3 sequences
    assert math.isfinite(best) and best > 0
    assert plan.fuel_kg == pytest.approx(best, rel=2e-3)


def test_dp_grid_halving_changes_the_optimum_by_under_half_a_percent(hev, ccbc):
    dp = load_strategy("dp", hev)
    coarse = dataclasses.replace(dp, grid=(dp.grid + 1) // 2).prepare(ccbc).plan.fuel_kg
    fine = dp.prepare(ccbc).plan.fuel_kg
    assert abs(coarse - fine) / fine < 0.005
    assert fine <= coarse * (1 + 1e-9) + 1e-6        # a finer grid finds no worse


@pytest.fixture(scope="module")
def hev_optimum(hev, ccbc):
    return optimize(hev, ccbc)


@pytest.fixture(scope="module")
def hhv_optimum(hhv, ccbc):
    return optimize(hhv, ccbc)


@pytest.mark.parametrize("which", ["hev_optimum", "hhv_optimum"])
def test_dp_replayed_through_simulate_gives_its_fuel(which, request):
    doc, result = request.getfixturevalue(which)
    assert doc["replay_fuel_l_per_100km"] == pytest.approx(doc["fuel_l_per_100km"], rel=0.005)
    assert result.max_speed_error_kmh < 1e-9          # the optimum follows the trace
    assert abs(result.audit.residual_kwh) < 1e-9


@pytest.mark.parametrize("which", ["hev_optimum", "hhv_optimum"])
def test_dp_is_never_above_a_simulated_strategy(which, request):
    doc, _ = request.getfixturevalue(which)
    best = doc["fuel_l_per_100km"]
    assert doc["rule_based_fuel_l_per_100km"] >= best
    assert doc["ecms_fuel_l_per_100km"] >= best


def test_dp_hhv_ends_at_or_above_its_start(hhv_optimum):
    doc, _ = hhv_optimum
    assert doc["pressure_final_bar"] >= doc["pressure_initial_bar"] - 1.0
    assert doc["start_level"] == "the rule-based run's cyclic steady state"


def test_optimising_strategies_refuse_accessories_an_accumulator_cannot_power():
    for kind in ("ecms", "dp"):
        p = run_cli("simulate", "hhv", "--cycle", "ccbc", "--strategy", kind, "--set", "chassis.accessory_power_kw=8")
        assert p.returncode == 2 and "accessories" in p.stderr and "Traceback" not in p.stderr


def test_dp_keys_and_end_level(hev_optimum):
    doc, _ = hev_optimum
    for key in ("vehicle", "cycle", "method", "fuel_l_per_100km", "soc_initial", "soc_final", "grid", "runtime_s",
                "rule_based_fuel_l_per_100km", "ecms_fuel_l_per_100km", "rule_based_gap_pct", "ecms_gap_pct"):
        assert key in doc
    assert doc["method"] == "dp"
    assert abs(doc["soc_final"] - doc["soc_initial"]) <= 0.005


# ---------------------------------------------------------------------------- ECMS
def _ecms(graph, **kw):
    return dataclasses.replace(load_strategy("ecms", graph), **kw)


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_engine_fuel_curve_is_fuel_rate(name, request):
    """``Engine.fuel_curve`` (the speed's terms once) gives ``fuel_rate``'s numbers."""
    engine = request.getfixturevalue(name).engine_path.source
    rng = np.random.default_rng(3)
    w = rng.uniform(engine.idle_speed, engine.speed_max, (9, 1))
    torque = rng.uniform(-200.0, 900.0, (4, 7))
    curve = engine.fuel_curve(w)
    assert np.array_equal(curve(torque, slice(2, 6)), engine.fuel_rate(w[2:6], torque))


def test_a_higher_equivalence_factor_leaves_more_charge(hev, ccbc):
    """Pure ECMS (no feedback): the dearer battery energy is, the less of it is used."""
    ends = []
    for s0 in (1.8, 2.2, 2.6):
        r = run(hev, ccbc, balance=False, strategy=_ecms(hev, equivalence_factor=s0, feedback_gain=0.0,
                                                          integral_gain=0.0))
        ends.append(float(r.level[-1]))
    assert ends[0] < ends[1] < ends[2]


@pytest.mark.parametrize("name,cycles", [("hev", ["ccbc"]), ("hhv", ["ccbc", "manhattan_bus", "commuter_sae_j1376"])])
def test_ecms_table_decides_as_the_step_by_step_candidates(name, cycles, request):
    """The candidates tabulated before the run (``prepare``: a battery's all at once, an
    accumulator's blocks of intervals from one gas volume) against the same candidates
    evaluated at each step; the accumulator's are the same numbers, so its run is too."""
    graph = request.getfixturevalue(name)
    strat = _ecms(graph)

    class Untabled(type(strat)):
        def prepare(self, cycle, initial_levels=None):
            return dataclasses.replace(super().prepare(cycle, initial_levels), table=None)

    plain_strategy = Untabled(**{f.name: getattr(strat, f.name) for f in dataclasses.fields(strat)})
    for cycle in cycles:
        cycle = load_cycle(cycle)
        tabled = run(graph, cycle, balance=False, strategy=strat)
        plain = run(graph, cycle, balance=False, strategy=plain_strategy)
        assert tabled.fuel_kg == pytest.approx(plain.fuel_kg, rel=1e-6)
        assert tabled.level[-1] == pytest.approx(plain.level[-1], abs=1e-6)
        if name == "hhv":
            assert np.array_equal(tabled.machine["torque"], plain.machine["torque"])
            assert np.array_equal(tabled.level, plain.level)


def test_accumulator_apply_from_one_gas_volume_is_apply_array(hhv):
    """``HydraulicDrive.apply_from`` (one gas volume, rows of intervals) gives the numbers of
    ``apply_array`` (to 1e-12: the start's pressure, below), and ``limits_from`` the
    candidates' range to the bit."""
    from hesbus_cli.simulation.hybrid import make_drive

    drive = make_drive(hhv, hhv.machine_paths()[0], hhv.strategy)
    rng = np.random.default_rng(12)
    for trial in range(60):
        v = drive.acc.gas_volume(rng.uniform(126e5, 330e5))
        w = rng.uniform(0.0, 300.0, (4, 1))
        w[0, 0] = 0.0 if trial % 5 == 0 else w[0, 0]
        dt = rng.choice([0.5, 1.0, 2.0], (4, 1))
        lo, hi = drive.torque_range_array(w, v)
        limits = drive.limits_from(w, v)
        assert np.array_equal(-limits[5], np.broadcast_to(lo, w.shape))
        assert np.array_equal(limits[3], np.broadcast_to(hi, w.shape))
        t = np.concatenate([lo + (hi - lo) * np.linspace(0.0, 1.0, 12), np.zeros((4, 1)),
                            rng.uniform(-900.0, 900.0, (4, 2))], axis=1)
        for corrections in (0, 1, 2):
            expected = drive.apply_array(w, t, v, dt, corrections=corrections)
            got = drive.apply_from(w, t, v, dt, corrections=corrections)
            # the pressure at the start is a float power in apply_from (Python's **, as
            # torque_range_array's for one gas volume) and numpy's on an array in apply_array:
            # numpy 2.4 on AVX-512 CPUs rounds about one power in twenty otherwise in the last
            # bit, so the gas volume and the torque agree to 1e-12 there, the feasibility exactly
            v_a, t_a, ok_a = (np.broadcast_to(a, t.shape) for a in expected)
            v_b, t_b, ok_b = got
            assert np.array_equal(ok_a, ok_b)
            assert np.allclose(v_b, v_a, rtol=1e-12, atol=0.0) and np.allclose(t_b, t_a, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_ecms_runs_close_the_audit_and_charge_from_the_engine(name, request, ccbc):
    graph = request.getfixturevalue(name)
    # stored energy dear (s0 = 4): the engine charges the storage while the bus drives
    r = run(graph, ccbc, balance=False, strategy=_ecms(graph, equivalence_factor=4.0))
    assert abs(r.audit.residual_kwh) < 1e-9
    assert r.max_speed_error_kmh < 1e-9
    m = r.machine
    charging_while_driving = (m["wheel_torque"] < 0) & (r.steps.t_wheel > 0)
    assert charging_while_driving.any()           # load-point shifting: the engine charges the storage
    s = summary(r)
    assert s["equivalent_fuel_l_per_100km"] > 0


def test_ecms_integral_is_taken_up_where_the_check_goes_back():
    from hesbus_cli.strategies.ecms import ErrorIntegral

    a = ErrorIntegral(np.arange(6.0))
    assert a.at(0, 1.0) == 0.0
    assert a.at(2, 1.0) == pytest.approx(2.0)
    assert a.at(4, -1.0) == pytest.approx(4.0)
    # the forward check runs interval 3 again: the integral from interval 2's
    assert a.at(3, 0.5) == pytest.approx(3.0)
    assert a.at(5, 0.0) == pytest.approx(4.0)


# ---------------------------------------------------------------------------- files and command line
def test_strategy_file_refusals(tmp_path, hev, tv):
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: strategy\nname: x\nstrategy:\n  type: ecms\n  machine: motor_generator\n"
                   "  equivalence_factor: -1\n  feedback_gain: 3\n  machine_off_below: {soc: 0.35}\n"
                   "  regeneration_off_above: {soc: 0.85}\n  equivalent_fuel_conversion_efficiency: 0.3\n"
                   "  stop_deceleration_mps2: 1.0\n  unknown_key: 1\n")
    with pytest.raises(InputError) as e:
        load_strategy(str(bad), hev)
    text = e.value.render()
    assert "bad.yaml" in text and "equivalence_factor" in text and "unknown_key" in text
    hev_file = str(bundled.folder("strategies") / "hev_ecms.yaml")
    with pytest.raises(InputError, match="conventional"):
        with_strategy(tv, hev_file)
    with pytest.raises(InputError, match="pump_motor"):            # the HEV's file names its machine
        with_strategy(load_vehicle("hhv"), hev_file)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text(bad.read_text().replace("motor_generator", "pump_motor").replace("equivalence_factor: -1",
                                                                                       "equivalence_factor: 2")
                     .replace("  unknown_key: 1\n", ""))
    with pytest.raises(InputError, match="give pressure_bar"):       # an accumulator's levels are pressures
        with_strategy(load_vehicle("hhv"), str(wrong))


def test_cli_strategy_and_optimize(tmp_path):
    p = run_cli("simulate", "hev", "--cycle", "ccbc", "--strategy", "ecms", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["strategy"] == "ecms" and any(i["role"] == "strategy" for i in doc["inputs"])
    p = run_cli("simulate", "hev", "--cycle", "ccbc", "--strategy", "nonesuch")
    assert p.returncode == 2 and "unknown strategy" in p.stderr and "Traceback" not in p.stderr
    p = run_cli("compare", "hev", "--cycle", "ccbc", "--strategy", "rule,ecmss")
    assert p.returncode == 2 and "did you mean 'ecms'" in p.stderr
    p = run_cli("performance", "tv", "--strategy", "ecms")
    assert p.returncode == 2 and "no strategy to swap" in p.stderr
    p = run_cli("optimize", "tv", "--cycle", "ccbc")
    assert p.returncode == 2 and "built for the hybrids" in p.stderr
    out = tmp_path / "dp.csv"
    p = run_cli("optimize", "hev", "--cycle", "ccbc", "--grid", "101", "--no-compare", "--json", "--out", str(out))
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["grid"]["levels"] >= 101 and doc["rule_based_fuel_l_per_100km"] is None
    assert out.read_text().startswith("time_s")


def test_cli_compare_under_several_strategies():
    p = run_cli("compare", "tv", "hev", "hesv", "--cycle", "ccbc", "--strategy", "rule,ecms", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    rows = [(r["vehicle"], r.get("strategy")) for r in doc["vehicles"]]
    assert rows == [("tv", None), ("hev", "rule"), ("hev", "ecms"), ("hesv", "rule"), ("hesv", "ecms")]
    assert not any(w["code"] == "strategy_not_available" for w in doc["warnings"])
    p = run_cli("compare", "tv", "hesv", "--cycle", "ccbc", "--strategy", "rule,dp", "--json",   # the TV has none
                timeout=900)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert [(r["vehicle"], r.get("strategy")) for r in doc["vehicles"]] == [("tv", None), ("hesv", "rule"),
                                                                             ("hesv", "dp")]


def test_optimize_takes_set_like_every_command():
    """``--set`` on ``optimize`` (issue 14): applied before validation, a heavier bus burns
    more at its optimum; a misspelt path and a wrong type exit 2 naming the path."""
    base = run_cli("optimize", "hev", "--cycle", "ccbc", "--grid", "51", "--no-compare", "--json")
    heavy = run_cli("optimize", "hev", "--cycle", "ccbc", "--grid", "51", "--no-compare", "--json",
                    "--set", "chassis.mass_kg=17500")
    assert base.returncode == 0 and heavy.returncode == 0, heavy.stderr
    assert json.loads(heavy.stdout)["fuel_l_per_100km"] > json.loads(base.stdout)["fuel_l_per_100km"]
    assert json.loads(heavy.stdout)["set"] == {"chassis.mass_kg": 17500}
    bad = run_cli("optimize", "hev", "--cycle", "ccbc", "--set", "chassis.mass_kgg=17500")
    assert bad.returncode == 2 and "mass_kg" in bad.stderr and "Traceback" not in bad.stderr
    wrong = run_cli("optimize", "hev", "--cycle", "ccbc", "--set", "chassis.mass_kg=heavy")
    assert wrong.returncode == 2 and "chassis.mass_kg" in wrong.stderr


@pytest.mark.parametrize("cycle", ["ccbc", "nyc_truck"])
def test_hhv_ecms_leaves_out_only_start_costs_that_cannot_decide(cycle, hhv, monkeypatch):
    """Where the engine was stopped, the ECMS works out an accumulator's start costs only
    where they could change its choice (``ecms._start_cannot_decide``): the runs are, to the
    bit, those that work them out at every such step."""
    from conftest import run_arrays
    from hesbus_cli.strategies import ecms

    graph = with_strategy(hhv, "ecms")
    cyc = load_cycle(cycle)
    left_out = []
    judge = ecms._start_cannot_decide
    monkeypatch.setattr(ecms, "_start_cannot_decide", lambda *a: left_out.append(judge(*a)) or left_out[-1])
    # each run with a strategy of its own: one strategy keeps the choices of its runs of a trace
    fast = run(graph, cyc, balance=False, strategy=dataclasses.replace(graph.strategy, kept={}))
    monkeypatch.setattr(ecms, "_start_cannot_decide", lambda *a: False)
    full = run(graph, cyc, balance=False, strategy=dataclasses.replace(graph.strategy, kept={}))
    assert any(left_out) and not all(left_out)
    assert fast.modes == full.modes
    want, have = run_arrays(full), run_arrays(fast)
    assert sorted(have) == sorted(want)
    for key in want:
        assert want[key].tobytes() == have[key].tobytes(), key


def test_hhv_ecms_runs_of_one_trace_share_their_choices(hhv, ccbc):
    """An accumulator's ECMS without memory (no integral term, no learned returns) keeps the
    choices of its runs of a trace (``Ecms._accumulator_table``): the runs of a search for the
    cyclic steady state, each from another start, join where the accumulator first fills and
    weigh the same steps from there.  Each run is, to the bit, the run of a strategy of its
    own; a strategy with other parameters takes none of them."""
    from conftest import run_arrays

    graph = with_strategy(hhv, "ecms")
    strat = graph.strategy
    storage = hhv.machine_paths()[0].source.storage
    starts = (250e5, 274e5, 250e5)
    shared = [run(graph, ccbc, balance=False, initial_levels={storage: p}) for p in starts]
    choices = strat.kept["table"].choices
    steps = int(np.count_nonzero(np.asarray(shared[0].series["t_wheel"]) > 0))
    assert steps < len(choices) < 2 * steps       # the second run took some, the third all of its own
    other = dataclasses.replace(strat, feedback_gain=strat.feedback_gain * 2)
    runs = [(p, r, strat) for p, r in zip(starts, shared)]
    runs.append((starts[0], run(graph, ccbc, balance=False, initial_levels={storage: starts[0]}, strategy=other),
                 other))
    for p, r, s in runs:
        alone = run(graph, ccbc, balance=False, initial_levels={storage: p}, strategy=dataclasses.replace(s, kept={}))
        want, have = run_arrays(alone), run_arrays(r)
        assert sorted(have) == sorted(want)
        for key in want:
            assert want[key].tobytes() == have[key].tobytes(), (p, key)
    assert strat.kept["owner"] is other        # rebuilt for the other parameters
