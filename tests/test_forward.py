"""The forward dynamic simulation (issue 13): the conventional bus driven by a PI driver
through its engine's lag, clutch slip and gear shifts, at a fixed step.

What is held: the energy audit closes (by construction of the scheme: every energy
at the step's mean speed); halving the step moves the fuel by less than 0.5 %; the
fuel is within 2 % of the backward method's on the CCBC; a steady cruise burns what
the backward method burns at the same point; a launch slips the clutch and a shift
interrupts the drive for the declared shift time; a lock keeps angular momentum; the
tabulated torque curves are the engine's own; the command line's keys, columns and
refusals.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import fuel_difference
from hesbus_cli import api
from hesbus_cli.analyses.fuel import summary
from hesbus_cli.analyses.performance import forward_performance, performance
from hesbus_cli.errors import InputError
from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.io.profile_files import load_profile
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run, run_forward
from hesbus_cli.simulation.forward import Reference, reference
from hesbus_cli.simulation.powertrains import powertrain_of
from hesbus_cli.simulation.powertrains.chain_forward import ChainForward
from hesbus_cli.simulation.powertrains.parallel_forward import ParallelForward
from hesbus_cli.simulation.result import STANDARD_SERIES


@pytest.fixture(scope="module")
def forward_tv(tv, ccbc):
    return run_forward(tv, ccbc, dt_s=0.01)


def test_energy_audit_closes_with_clutch_slip_and_lags(forward_tv):
    audit = forward_tv.audit
    assert abs(audit.residual_fraction) < 1e-6
    assert audit.terms_kwh["clutch_loss"] > 0.01          # launches slip the clutch
    assert forward_tv.clutch_slip_j / 3.6e6 == pytest.approx(audit.terms_kwh["clutch_loss"])


def test_every_standard_series_per_step(forward_tv):
    s = forward_tv.series
    n = len(forward_tv.time_s) - 1
    assert set(STANDARD_SERIES) <= set(s)
    assert all(len(np.atleast_1d(s[k])) == n for k in STANDARD_SERIES)
    assert np.allclose(np.diff(forward_tv.time_s), 0.01)


def test_fuel_within_two_percent_of_the_backward_method(tv, ccbc, forward_tv):
    back = summary(run(tv, ccbc))["fuel_l_per_100km"]
    fwd = summary(forward_tv)["fuel_l_per_100km"]
    assert abs(fwd / back - 1) < 0.02
    # the forward bus drives the cycle: its distance within 0.5 % of the trace's
    assert forward_tv.distance_m == pytest.approx(ccbc.distance_m, rel=5e-3)


def test_halving_the_step_moves_fuel_by_less_than_half_a_percent(tv, ccbc, forward_tv):
    half = run_forward(tv, ccbc, dt_s=0.005)
    assert abs(half.fuel_kg / forward_tv.fuel_kg - 1) < 0.005


def test_speed_followed_within_two_kmh(forward_tv):
    assert forward_tv.max_speed_error_kmh < 2.0
    assert forward_tv.rms_speed_error_kmh < 0.3


@pytest.mark.xfail(strict=True, reason="issue 13's target: the TV's 0.6 s torque interruption at each "
                   "upshift, at the CCBC's 0.8 m/s², leaves the bus 1.7 km/h behind the trace")
def test_speed_followed_within_one_kmh(forward_tv):
    assert forward_tv.max_speed_error_kmh < 1.0


@pytest.mark.parametrize("name", ["tv", "hev", "hhv", "bev"])
def test_under_the_papers_assumptions_both_targets_are_met(name, ccbc):
    """With the paper's idealisations (``paper_idealised``: no shift time, no torque lag,
    delta = 1, so no rotor's inertia anywhere) the forward method follows the CCBC within
    1 km/h and burns what the backward method burns within 0.5 %: what separates the two
    methods with the physical defaults is the dynamics the forward method adds (the 0.6 s
    torque interruptions, the lags, the rotors' spin energy at shifts), nothing else."""
    graph = load_vehicle(name, profile=load_profile("paper_idealised")[0])
    fwd = summary(run_forward(graph, ccbc, dt_s=0.01))
    back = summary(run(graph, ccbc, balance=False))
    key = "equivalent_fuel_l_per_100km" if back.get("equivalent_fuel_l_per_100km") else "energy_kwh_per_km"
    assert fwd["max_speed_error_kmh"] < 1.0
    assert fwd[key] == pytest.approx(back[key], rel=0.005)


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_under_the_papers_assumptions_the_default_runs_agree(name):
    """The same with each method's default run (the HEV's threshold balanced, the HHV's
    accumulator cyclic), as the 2 % target reads: measured HEV 20.57 forward against 20.40
    (+0.87 %), HHV 21.73 against 21.92 (-0.84 %)."""
    prof = load_profile("paper_idealised")[0]
    fwd = api.simulate(name, "ccbc", method="forward", profile=prof).summary
    back = api.simulate(name, "ccbc", profile=prof).summary
    for s in (fwd, back):
        if name == "hev":
            assert s["balanced"] is True
        else:
            assert s["accumulator_steady_state"]["converged"] is True
    assert fwd["equivalent_fuel_l_per_100km"] == pytest.approx(back["equivalent_fuel_l_per_100km"], rel=0.02)


def _cruise(speed_kmh, seconds=120.0, ramp_s=40.0):
    t = np.arange(0.0, seconds + 1.0)
    v = np.minimum(t / ramp_s, 1.0) * speed_kmh / 3.6
    return Cycle("cruise", t, v, np.zeros(len(t)))


def test_a_steady_cruise_burns_what_the_backward_method_burns(tv):
    """On the cruise's last 40 s both methods run the engine at the same steady point."""
    cyc = _cruise(40.0)
    fwd = run_forward(tv, cyc, dt_s=0.01)
    back = run(tv, cyc)
    tail_f = fwd.time_s[:-1] >= 80.0
    tail_b = back.time_s[:-1] >= 80.0
    rate_f = float(np.mean(fwd.series["fuel_rate"][tail_f]))
    rate_b = float(np.mean(back.series["fuel_rate"][tail_b]))
    assert rate_f == pytest.approx(rate_b, rel=2e-3)
    assert abs(fwd.achieved_speed[-1] - 40 / 3.6) < 0.01


def test_launch_slips_then_locks_and_a_shift_interrupts_for_the_shift_time(tv):
    fwd = run_forward(tv, _cruise(30.0), dt_s=0.01)
    clutch = fwd.extra_columns()["clutch"]
    first = {state: clutch.index(state) for state in ("slipping", "engaged", "shifting")}
    assert first["slipping"] < first["engaged"] < first["shifting"]
    # each shift: as long as the gearbox's declared shift time
    shift_time = tv.primary.gearbox.shift_time_s
    runs, count = [], 0
    for state in clutch:
        if state == "shifting":
            count += 1
        elif count:
            runs.append(count)
            count = 0
    assert runs and all(abs(c * 0.01 - shift_time) < 0.011 for c in runs)
    # while shifting no engine torque reaches the wheels: the bus coasts
    shifting = np.array([c == "shifting" for c in clutch])
    assert np.all(fwd.series["accel"][shifting] < 0.0)


def test_a_lock_keeps_angular_momentum_and_loses_energy(tv, ccbc):
    plant = ChainForward(powertrain_of(tv), reference(ccbc, 0.01))
    g, v = 1, 5.0
    rho, j, r = plant.rho[g], plant.j, plant.r
    w_engine = 1.4 * rho[0] * v / r                         # the engine 40 % faster than the driveline
    v2, rotors, lost = plant._lock(v, [(0, w_engine)], 1, g)
    big = plant.m_kin * r * r + sum(j[k] * rho[k] ** 2 for k in range(1, plant.n_el))
    before = big * v / r + j[0] * rho[0] * w_engine
    after = (big + j[0] * rho[0] ** 2) * v2 / r
    assert after == pytest.approx(before, rel=1e-12)
    assert v2 > v and lost > 0.0
    # energy: what the vehicle and the rotors gained plus what the lock destroyed is what the engine gave
    e_engine = 0.5 * j[0] * (w_engine ** 2 - (rho[0] * v2 / r) ** 2)
    e_vehicle = 0.5 * plant.m_kin * (v2 ** 2 - v ** 2)
    assert e_vehicle + (rotors + 0.5 * j[0] * (w_engine ** 2 - (rho[0] * v2 / r) ** 2)) + lost == pytest.approx(
        e_engine, rel=1e-9)


def test_the_tabulated_torque_curves_are_the_engines(tv, ccbc):
    plant = ChainForward(powertrain_of(tv), reference(ccbc, 0.01))
    eng = tv.primary.source
    w = np.linspace(eng.idle_speed, eng.speed_max, 997)
    assert np.max(np.abs([plant.t_max(x) for x in w] - eng.max_torque(w))) < 0.05
    assert np.max(np.abs([plant.t_ct(x) for x in w] - eng.closed_throttle_torque(w))) < 0.05


def test_forward_performance_shares_the_steady_physics(tv):
    back = performance(tv)
    fwd = forward_performance(tv)
    # the grade and the top speed are steady states: the same physics in the same gear
    assert fwd.max_grade_15kmh_pct == pytest.approx(back.max_grade_15kmh_pct, rel=1e-6)
    assert fwd.top_speed_kmh == pytest.approx(back.top_speed_kmh, rel=1e-6)
    # the launch: the same engine and gears, through slip, shifts and the lag
    assert 0.8 < fwd.accel_0_40_s / back.accel_0_40_s < 1.1


def test_halving_the_step_moves_the_launch_by_little(tv):
    from hesbus_cli.analyses.performance import forward_acceleration
    t1, _ = forward_acceleration(tv, dt_s=0.01)
    t2, _ = forward_acceleration(tv, dt_s=0.005)
    assert abs(t2 / t1 - 1) < 0.01


def test_reference_divides_the_cycle_and_refuses_a_coarse_step(ccbc):
    ref = reference(ccbc, 0.01)
    assert isinstance(ref, Reference)
    assert ref.time_s[0] == ccbc.time_s[0] and ref.time_s[-1] == ccbc.time_s[-1]
    assert ref.step_s <= 0.01 + 1e-12
    with pytest.raises(InputError, match="at most"):
        reference(ccbc, 0.5)


def test_api_forward_keys_and_columns():
    run1 = api.simulate("tv", "ccbc", method="forward")
    s = run1.summary
    for key in ("method", "dt_s", "max_speed_error_kmh", "rms_speed_error_kmh", "clutch_slip_energy_kwh",
                "fuel_l_per_100km", "equivalent_fuel_l_per_100km", "energy_audit_error"):
        assert key in s
    assert s["method"] == "forward" and s["dt_s"] == pytest.approx(0.01)
    cols = run1.columns
    assert len(cols["time_start_s"]) == 1313                # one row per second
    assert np.allclose(np.diff(cols["time_start_s"]), 1.0)
    # the rows' mean fuel rate over the run is the run's fuel
    fuel_g = float(np.sum(cols["fuel_rate_g_per_s"] * (cols["time_end_s"] - cols["time_start_s"])))
    assert fuel_g == pytest.approx(s["fuel_kg"] * 1000, rel=1e-9)
    assert api.simulate("tv", "ccbc").summary["method"] == "backward"


def test_cli_forward(cli, tmp_path):
    out = tmp_path / "run.csv"
    res = cli("simulate", "tv", "--cycle", "ccbc", "--method", "forward", "--json", "--out", str(out))
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["method"] == "forward"
    assert len(out.read_text().splitlines()) == 1314
    res = cli("performance", "tv", "--method", "forward", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["method"] == "forward"


@pytest.mark.parametrize("args, words", [
    (["simulate", "tv", "--cycle", "ccbc", "--dt", "0.01"], "--method forward"),
    (["simulate", "tv", "--cycle", "ccbc", "--full"], "--method forward"),
    (["simulate", "tv", "--cycle", "ccbc", "--method", "forward", "--dt", "0"], "above 0"),
    (["simulate", "tv", "--cycle", "ccbc", "--method", "forward", "--dt", "0.5"], "at most 0.1"),
    (["simulate", "tv", "--cycle", "ccbc", "--method", "sideways"], "backward, forward"),
    (["simulate", "tv", "--cycle", "ccbc", "--method", "forward", "--balance"], "no storage to balance"),
    (["simulate", "bev", "--cycle", "ccbc", "--method", "forward", "--balance"], "nothing on board recharges"),
])
def test_cli_refuses_with_exit_2(cli, tmp_path, args, words):
    out = tmp_path / "run.csv"
    res = cli(*args, "--out", str(out)) if args[0] == "simulate" else cli(*args)
    assert res.returncode == 2
    assert words in (res.stdout + res.stderr)
    assert "Traceback" not in (res.stdout + res.stderr)
    assert not out.exists()


# ---------------------------------------------------------------------- charge balanced forward
def test_the_forward_method_balances_charge_as_the_backward_does(hev):
    """By default a hybrid's forward run is charge balanced like its backward run (the same
    search, each step of it a forward pass): the HEV's battery ends within the file's
    tolerance of where it began, and its fuel is then within 2 % of the backward method's
    (measured +0.28 %: 21.86 against 21.80 L/100 km).  Single passes from the same start
    differ by +3.3 %: the forward battery gives 0.37 kWh more (the machine fills the
    engine's lag and the shifts) and the equivalence prices what the balance removes."""
    fwd, back = api.simulate("hev", "ccbc", method="forward", balance=True), api.simulate("hev", "ccbc")
    s, b = fwd.summary, back.summary
    tol = hev.strategy.balance.soc_tolerance
    assert s["method"] == "forward" and s["balanced"] is True and b["balanced"] is True
    assert s["balance"]["threshold"] == b["balance"]["threshold"]
    assert abs(s["soc_final"] - s["soc_initial"]) <= tol
    assert s["balance"]["evaluations"] >= 2
    assert s["equivalent_fuel_l_per_100km"] == pytest.approx(b["equivalent_fuel_l_per_100km"], rel=0.02)
    single = api.simulate("hev", "ccbc", method="forward", balance=False).summary
    assert abs(single["soc_final"] - single["soc_initial"]) > tol      # what the search removed


@pytest.fixture(scope="module")
def hhv_default_runs():
    """The HHV's default run by each method: its accumulator in cyclic steady state."""
    return api.simulate("hhv", "ccbc", method="forward").summary, api.simulate("hhv", "ccbc").summary


def test_a_forward_accumulator_runs_in_cyclic_steady_state(hhv_default_runs):
    """The HHV's accumulator, forward as backward, starts where the cycle leaves it."""
    s = hhv_default_runs[0]
    assert s["accumulator_steady_state"]["converged"] is True
    assert s["pressure_final_bar"] == pytest.approx(s["pressure_initial_bar"], abs=2.0)
    assert s["pressure_initial_bar"] != pytest.approx(150.0, abs=1.0)     # not the file's start


# ---------------------------------------------------------------------- strategies that weigh candidates
@pytest.fixture(scope="module", params=[("hev", "ecms", None), ("hhv", "ecms", None), ("hev", "dp", None),
                                        ("hhv", "dp", 240e5)], ids=lambda p: f"{p[0]}-{p[1]}")
def weighed(request, ccbc):
    """The ECMS and the DP optimum forward (the HHV's DP from 240 bar: from the file's 150 bar no
    sequence of controls launches the bus) beside the same strategy's backward single pass."""
    name, strategy, level = request.param
    graph = api.load_vehicle(name, strategy=strategy)
    return (name, strategy, summary(run_forward(graph, ccbc, dt_s=0.01, initial_level=level)),
            summary(run(graph, ccbc, balance=False, initial_level=level)))


def test_a_weighing_strategy_runs_forward_beside_its_backward_run(weighed):
    """The ECMS and the DP decide once per interval of the cycle from the plant's state and the
    driver's demand (their memory and their plan are kept by those intervals), through the
    backward method's step model: forward they burn what they burn backward within 2 %."""
    name, strategy, fwd, back = weighed
    assert fwd["method"] == "forward" and abs(fwd["energy_audit_error"]) < 1e-6
    assert fwd["equivalent_fuel_l_per_100km"] == pytest.approx(back["equivalent_fuel_l_per_100km"], rel=0.02)
    assert fwd["max_speed_error_kmh"] < 2.0
    if name == "hev":
        # the battery ends where the backward run leaves it, within 0.5 % SOC; its M/G fills
        # the shifts' torque gaps, so the HEV follows the CCBC within 1 km/h
        assert fwd["soc_final"] == pytest.approx(back["soc_final"], abs=0.005)
        assert fwd["max_speed_error_kmh"] < 1.0
    else:
        assert fwd["pressure_final_bar"] == pytest.approx(back["pressure_final_bar"], abs=10.0)


def test_cli_runs_the_ecms_forward(cli):
    res = cli("simulate", "hev", "--cycle", "ccbc", "--method", "forward", "--strategy", "ecms", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["method"] == "forward" and doc["strategy"] == "ecms"


# ---------------------------------------------------------------------- the battery-electric bus
@pytest.fixture(scope="module")
def bev():
    return load_vehicle("bev")


@pytest.fixture(scope="module")
def forward_bev(bev, ccbc):
    return run_forward(bev, ccbc, dt_s=0.01)


def test_bev_forward_audit_energy_and_speed(bev, ccbc, forward_bev):
    assert abs(forward_bev.audit.residual_fraction) < 1e-6
    back = summary(run(bev, ccbc))
    fwd = summary(forward_bev)
    assert fwd["method"] == "forward" and fwd["clutch_slip_energy_kwh"] == 0.0
    # the machine's lag costs little: the energy at the battery within 2 % of the backward run's
    assert abs(fwd["energy_kwh_per_km"] / back["energy_kwh_per_km"] - 1) < 0.02
    assert fwd["regen_energy_kwh"] == pytest.approx(back["regen_energy_kwh"], rel=0.03)
    # no shifts, no clutch: the driver follows the trace within 1 km/h
    assert fwd["max_speed_error_kmh"] < 1.0
    assert fwd["battery_life_cycles"] > 0


def test_bev_halving_the_step(bev, ccbc, forward_bev):
    half = run_forward(bev, ccbc, dt_s=0.005)
    e1 = summary(forward_bev)["energy_kwh_per_km"]
    e2 = summary(half)["energy_kwh_per_km"]
    assert abs(e2 / e1 - 1) < 0.005


def test_bev_forward_performance(bev):
    back = performance(bev)
    fwd = forward_performance(bev)
    assert fwd.top_speed_kmh == pytest.approx(back.top_speed_kmh, rel=1e-6)
    assert fwd.max_grade_15kmh_pct == pytest.approx(back.max_grade_15kmh_pct, rel=1e-6)
    assert fwd.accel_0_40_s == pytest.approx(back.accel_0_40_s, rel=0.02)


# ---------------------------------------------------------------------- the parallel hybrids
@pytest.fixture(scope="module", params=["hev", "hhv"])
def hybrid(request, ccbc):
    graph = load_vehicle(request.param)
    return graph, run_forward(graph, ccbc, dt_s=0.01)


def test_hybrid_forward_audit_closes_with_starts_and_the_storage(hybrid):
    graph, fwd = hybrid
    assert abs(fwd.audit.residual_fraction) < 1e-6
    s = summary(fwd)
    assert s["engine_starts"] > 0 and s["engine_start_energy_kwh"] > 0
    # the engine stands while the strategy has no work for it: no fuel, no speed
    off = ~fwd.series["engine_on"]
    assert off.any()
    assert np.all(fwd.series["fuel_rate"][off & ~fwd.series["engine_start"]] == 0.0)
    # (but for the crank after each start, which spins it up from rest)
    cranking = np.zeros(len(off), bool)
    steps = round(0.3 / fwd.series["dt"][0])
    for i in np.flatnonzero(fwd.series["engine_start"]):
        cranking[i:i + steps] = True
    assert np.all(fwd.series["engine_speed"][off & ~cranking] == 0.0)


def test_hybrid_forward_beside_the_backward_method(hybrid, ccbc):
    graph, fwd = hybrid
    back = summary(run(graph, ccbc, balance=False, initial_levels=None))
    s = summary(fwd)
    # the same strategy, the same storage start: within 5 % (the 2 % is the xfail below)
    assert abs(s["equivalent_fuel_l_per_100km"] / back["equivalent_fuel_l_per_100km"] - 1) < 0.05
    assert s["max_speed_error_kmh"] < 2.0
    assert s["regen_energy_kwh"] == pytest.approx(back["regen_energy_kwh"], rel=0.05)


@pytest.mark.xfail(strict=True, reason="issue 13's target: the HHV's default runs (the accumulator in cyclic "
                   "steady state by both methods) differ by -3.6 %: at each upshift and disengagement the backward "
                   "run loses the engine flywheel's spin energy, the forward run's slipping clutch gives part of it "
                   "to the bus (see test_the_hhv_gap_is_its_engine_flywheel)")
def test_hhv_forward_within_two_percent(hhv_default_runs):
    assert abs(fuel_difference(*hhv_default_runs)) < 0.02


def test_the_hhv_gap_is_its_engine_flywheel(hhv_default_runs):
    """The cause of the HHV's gap, measured: with the engine's inertia 1.5 -> 0.05 kg m² (the
    rest as the file says) its default runs agree within 1 % (measured -0.39 %: 21.87 forward
    against 21.96 backward, from -3.6 %: 23.00 against 23.86).  The backward run books the
    flywheel's spin energy above the next gear's speed as lost at each upshift (0.48 kWh on the
    CCBC, 8 % of its fuel); forward the clutch closes slipping and hands J Δω ω of it to the bus."""
    light = {"components.engine.inertia_kg_m2": 0.05}
    k = "equivalent_fuel_l_per_100km"
    heavy_f, heavy_b = (s[k] for s in hhv_default_runs)
    light_f, light_b = (api.simulate("hhv", "ccbc", method=m, set=light).summary[k] for m in ("forward", "backward"))
    assert heavy_f / heavy_b - 1 < -0.02
    assert abs(light_f / light_b - 1) < 0.01
    assert light_b < heavy_b and light_f < heavy_f        # the flywheel's spin costs fuel by either method


def test_hybrid_halving_the_step(hybrid, ccbc):
    graph, fwd = hybrid
    half = run_forward(graph, ccbc, dt_s=0.005)
    assert abs(summary(half)["equivalent_fuel_l_per_100km"] / summary(fwd)["equivalent_fuel_l_per_100km"] - 1) < 0.005


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_hybrid_forward_performance(name):
    graph = load_vehicle(name)
    back = performance(graph)
    fwd = forward_performance(graph)
    assert fwd.max_grade_15kmh_pct == pytest.approx(back.max_grade_15kmh_pct, rel=1e-6)
    assert fwd.top_speed_kmh == pytest.approx(back.top_speed_kmh, rel=1e-6)
    assert 0.9 < fwd.accel_0_40_s / back.accel_0_40_s < 1.1


# ---------------------------------------------------------------------- other cycles
@pytest.mark.parametrize("bus", ["tv", "hev", "hhv", "bev"])
@pytest.mark.parametrize("cycle_name", ["arterial_sae_j1376", "commuter_sae_j1376"])
def test_forward_on_other_cycles(bus, cycle_name):
    """Highway-speed cycles (up to 97 km/h): every bus that runs forward drives them with its
    audit closed, within 4 % of its backward single pass."""
    graph = load_vehicle(bus)
    cyc = load_cycle(cycle_name)
    fwd = summary(run_forward(graph, cyc, dt_s=0.01))
    back = summary(run(graph, cyc, balance=False))
    assert abs(fwd["energy_audit_error"]) < 1e-6
    key = "energy_kwh_per_km" if fwd["equivalent_fuel_l_per_100km"] is None else "equivalent_fuel_l_per_100km"
    assert abs(fwd[key] / back[key] - 1) < 0.04
    # where the TV falls behind these traces (both methods lower its speed) the distances differ a little
    assert fwd["distance_km"] == pytest.approx(back["distance_km"], rel=0.02)


# ---------------------------------------------------------------------- found in review
def _stop_on_a_hill(grade_pct):
    """Stand, to 20 km/h and back to a stop, stand 30 s; on a constant grade."""
    v = [0.0] * 5 + [min(t, 20) / 3.6 for t in range(0, 21)] + [20 / 3.6] * 10 + \
        [max(20 - 2 * t, 0) / 3.6 for t in range(1, 11)] + [0.0] * 30
    t = np.arange(len(v), dtype=float)
    return Cycle("hill", t, np.array(v), np.full(len(t), grade_pct / 100))


@pytest.mark.parametrize("bus", ["tv", "hev", "bev"])
def test_a_standing_bus_is_held_on_a_downhill(bus):
    r = run_forward(load_vehicle(bus), _stop_on_a_hill(-6.0), dt_s=0.01)
    tail = r.time_s[1:] >= r.time_s[-1] - 20.0            # the last 20 s of the stand
    assert np.all(r.achieved_speed[1:][tail] == 0.0)
    assert abs(r.audit.residual_fraction) < 1e-6


def test_a_clutch_closing_after_a_shift_does_not_jolt_the_bus(forward_tv):
    """After an upshift the clutch closes through slip (the engine's spin energy handed over
    over a few steps), not by a lock that changes the bus's speed within one step."""
    r = forward_tv
    jump = np.diff(r.achieved_speed) - r.series["accel"] * r.series["dt"]
    assert np.max(np.abs(jump)) < 0.1                      # m/s at a lock (within 3 % of the speeds)


@pytest.mark.parametrize("name", ["tv", "hev", "hhv"])
def test_a_closing_clutch_gives_no_more_than_the_tyres_carry(name, ccbc):
    """On a wet road (adhesion 0.2) the clutch closing after a shift, which hands the
    engine's spin energy to the bus, is held to the grip as the driver's torque is, and a
    hybrid's machine drives only within what the tyres carry besides: the bus never
    accelerates beyond what the grip less the road load gives (before this was enforced,
    the TV up to 4 m/s² beyond it at 281 steps of the CCBC, the HEV 0.5 m/s² at 195)."""
    graph = api.load_vehicle(name, set={"chassis.adhesion_coefficient": 0.2})
    fwd = run_forward(graph, ccbc, dt_s=0.01)
    s = fwd.series
    plant = (ChainForward if name == "tv" else ParallelForward)(powertrain_of(graph), reference(ccbc, 0.01))
    limit = (np.asarray(graph.chassis.adhesion_limit(s["grade"]), float) - s["f_road"] - s["f_grade"]) / plant.m_kin
    assert np.all(s["accel"] <= limit + 1e-6)


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_a_lock_keeps_the_momentum_of_every_rotor_the_dynamics_count(name, ccbc):
    """What a lock keeps the momentum of (``j_lock``) is what the step's dynamics accelerate
    (the equivalent mass), the machine's rotor included, in every gear."""
    graph = load_vehicle(name)
    plant = ParallelForward(powertrain_of(graph), reference(ccbc, 0.01))
    r, k = plant.r, plant.ci + 1
    for g, rho in enumerate(plant.rho):
        locked = plant.m_kin * r * r + plant.j_lock_wheel + sum(
            plant.j_lock[m] * rho[m] ** 2 for m in range(k, plant.n_el))
        assert locked == pytest.approx(plant.m_eq[g][k] * r * r, rel=1e-12)


def test_a_start_spins_the_engine_up_from_rest_to_idle(hybrid):
    """A start cranks the engine with the starter's torque held: over the crank its speed
    rises linearly from rest to idle (and only then does it fire), the storage's cranking
    power rising with it, the start's energy the backward method's."""
    graph, fwd = hybrid
    s = fwd.series
    idle = graph.primary.source.idle_speed
    steps = round(0.3 / s["dt"][0])
    starts = np.flatnonzero(s["engine_start"])
    assert len(starts) > 5
    for i in starts[1:4]:
        crank = s["engine_speed"][i:i + steps]
        assert crank == pytest.approx(idle * (np.arange(steps) + 0.5) / steps, rel=1e-9)
        assert not s["engine_on"][i:i + steps].any() and s["fuel_rate"][i + 1:i + steps].max() == 0.0
        assert s["engine_on"][i + steps]


def test_a_declared_rotating_mass_factor_with_the_engines_lag_keeps_the_audit(ccbc):
    """delta declared but the engine's lag kept (not the paper_idealised profile, which
    takes both out): the free engine keeps its own flywheel, so its speed controller holds
    it against the accessories and a closing clutch, and the audit closes (with a massless
    engine behind a lag it fell to half idle for seconds, the audit off by 2e-4)."""
    graph = api.load_vehicle("tv", set={"chassis.rotating_mass_factor": 1.1})
    fwd = run_forward(graph, ccbc, dt_s=0.01)
    assert abs(fwd.audit.residual_fraction) < 1e-6
    s = fwd.series
    idle = graph.primary.source.idle_speed
    assert np.sum(s["engine_on"] & (s["engine_speed"] < 0.8 * idle)) == 0


def test_a_weighing_strategy_decides_once_per_interval_not_per_step(ccbc, monkeypatch):
    """The ECMS forward weighs its candidates as a supervisory controller does: about once per
    traction interval of the cycle (and again only where the held choice cannot be met), not
    at every 10 ms step of the plant."""
    import hesbus_cli.simulation.powertrains.parallel_forward as pf

    weighed = []
    real = pf.decide_interval

    def counting(*args, **kwargs):
        if len(args) > 11 and args[11] is not None:
            weighed.append(args[11][1])            # the interval the decision is for
        return real(*args, **kwargs)

    monkeypatch.setattr(pf, "decide_interval", counting)
    run_forward(api.load_vehicle("hev", strategy="ecms"), ccbc, dt_s=0.01)
    traction_intervals = len(set(weighed))
    assert 300 < traction_intervals < len(ccbc.time_s)
    assert len(weighed) < 1.5 * traction_intervals        # against 131 300 steps
