"""The forward dynamic simulation of the planetary hybrid (issue 13, the HESV): its dual
planetary set by Eq. (11)'s dynamics, the engine's speed free in the power split and
declutched, the rule-based strategy (and the ECMS and the DP, weighing on the backward
method's step model) deciding from the driver's demand.

What is held: the energy audit closes (by the scheme's construction, mode changes and
their locks included); halving the step moves the fuel by little; the forward run's fuel
beside the backward method's on the CCBC, within what was measured (the forward run spends
more of its battery: see the README's forward section); the speed is followed; the
command line's keys and columns are the backward run's and the forward run's; the
performance figures share the backward method's steady physics; a mode change that locks
shafts keeps angular momentum.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import fuel_difference
from hesbus_cli import api
from hesbus_cli.analyses.fuel import summary
from hesbus_cli.analyses.performance import forward_performance, performance
from hesbus_cli.io.cycle_files import load_cycle
from hesbus_cli.io.profile_files import load_profile
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run, run_forward
from hesbus_cli.simulation.forward import reference
from hesbus_cli.simulation.powertrains import powertrain_of
from hesbus_cli.simulation.powertrains.planetary_forward import FREE, LOCKED, PARK, SPLIT, PlanetaryForward
from hesbus_cli.simulation.result import STANDARD_SERIES


@pytest.fixture(scope="module")
def forward_hesv(hesv, ccbc):
    return run_forward(hesv, ccbc, dt_s=0.01)


@pytest.fixture(scope="module")
def backward_hesv(hesv, ccbc):
    """The backward method's single pass: the same strategy from the same storage levels."""
    return run(hesv, ccbc, balance=False)


def test_energy_audit_closes_through_mode_changes(forward_hesv):
    audit = forward_hesv.audit
    assert abs(audit.residual_fraction) < 1e-8
    terms = audit.terms_kwh
    # the planetary meshes, the gear pairs, both machines and both storages lose their share
    for key in ("planetary_mesh_loss", "gear_pair_loss", "motor_generator_loss", "pump_motor_loss",
                "battery_loss", "final_drive_loss"):
        assert terms[key] > 0.0
    # the clutches and the brake that engage at mode changes, and the launch's slip, lose energy
    assert terms["clutch_loss"] > 0.0
    assert forward_hesv.clutch_slip_j / 3.6e6 == pytest.approx(terms["clutch_loss"])


def test_every_standard_series_per_step(forward_hesv):
    s = forward_hesv.series
    n = len(forward_hesv.time_s) - 1
    assert set(STANDARD_SERIES) <= set(s)
    assert all(len(np.atleast_1d(s[k])) == n for k in STANDARD_SERIES)
    assert np.allclose(np.diff(forward_hesv.time_s), 0.01)


def test_every_mode_of_the_strategy_is_driven(forward_hesv):
    """Table 1's rows the strategy names, each for a while: the split, both parallel modes, both
    regenerations, the parking charge."""
    times = forward_hesv.mode_time_s
    for mode in ("parallel_1_electric", "parallel_1", "power_split", "parallel_2", "regeneration_1",
                 "regeneration_2", "parking_accumulator"):
        assert times.get(mode, 0.0) > 1.0, mode


def test_fuel_beside_the_backward_method(forward_hesv, backward_hesv, ccbc):
    """Measured (10 ms, CCBC, both from SOC 0.60 and 150 bar): engine fuel 18.10 L/100 km forward
    against 18.86 backward (−4.0 %), equivalent fuel 22.61 against 21.28 (+6.2 %): the forward
    run's battery ends at SOC 0.44 against 0.51 (the M/G drives while the engine is started and
    locked, the engine's spin energy goes with it at its stops: see the README).  Held within
    what was measured, not the 2 % target."""
    fwd, back = summary(forward_hesv), summary(backward_hesv)
    assert abs(fwd["engine_fuel_l_per_100km"] / back["engine_fuel_l_per_100km"] - 1) < 0.06
    ratio = fwd["equivalent_fuel_l_per_100km"] / back["equivalent_fuel_l_per_100km"]
    assert 1.0 < ratio < 1.10
    assert forward_hesv.distance_m == pytest.approx(ccbc.distance_m, rel=5e-3)
    # the accumulator: the strategy's own limit p_h is never passed
    assert np.max(forward_hesv.pressure) <= hesv_p_h(forward_hesv) * (1 + 1e-6)


def hesv_p_h(result):
    return result.strategy.p_h


def test_halving_the_step_moves_fuel_by_less_than_half_a_percent(hesv, ccbc, forward_hesv):
    """Measured: halving the step to 5 ms moves the engine's fuel by 0.1 % and the equivalent
    fuel by 0.05 % (doubling it to 20 ms: 0.7 % and 0.15 %, the mode changes' timing)."""
    half = run_forward(hesv, ccbc, dt_s=0.005)
    f, c = summary(forward_hesv), summary(half)
    assert abs(c["equivalent_fuel_l_per_100km"] / f["equivalent_fuel_l_per_100km"] - 1) < 0.005
    assert abs(half.fuel_kg / forward_hesv.fuel_kg - 1) < 0.005


def test_speed_followed_within_two_kmh(forward_hesv):
    """Measured 1.68 km/h at most (the engine's start and lock at the CCBC's steepest launches),
    0.08 km/h rms."""
    assert forward_hesv.max_speed_error_kmh < 2.0
    assert forward_hesv.rms_speed_error_kmh < 0.2


@pytest.mark.xfail(strict=True, reason="issue 13's target: when the trace leaves the electric band the "
                   "engine is started (0.3 s) and brought to its clutch's speed before it drives, and the "
                   "bus falls up to 1.7 km/h behind")
def test_speed_followed_within_one_kmh(forward_hesv):
    assert forward_hesv.max_speed_error_kmh < 1.0


# ---------------------------------------------------------------------- charge balanced, both methods
@pytest.fixture(scope="module")
def default_runs():
    """Each method's default run on the CCBC: the battery's threshold balanced by the same
    search (each forward step of it a forward pass), the accumulator in cyclic steady state."""
    return api.simulate("hesv", "ccbc", method="forward").summary, api.simulate("hesv", "ccbc").summary


def test_both_methods_balance_both_storages(default_runs, hesv):
    fwd, back = default_runs
    tol = hesv.strategy.balance.soc_tolerance
    for s in default_runs:
        assert s["balanced"] is True and s["balance"]["threshold"] == "electric_below_kmh"
        assert abs(s["soc_final"] - s["soc_initial"]) <= tol
        assert s["accumulator_steady_state"]["converged"] is True
    # measured: 20.18 L/100 km forward against 19.63 backward (+2.8 %), where the single passes
    # from the file's levels differ by +6.2 % (the battery's end priced by the equivalence)
    ratio = fwd["equivalent_fuel_l_per_100km"] / back["equivalent_fuel_l_per_100km"]
    assert 1.0 < ratio < 1.05


@pytest.mark.xfail(strict=True, reason="issue 13's target: balanced +2.8 %: each engine join (~1 s of crank and "
                   "sync on the battery) the backward intervals give no time (README)")
def test_balanced_within_two_percent(default_runs):
    """Under paper_idealised the balanced runs agree within 0.7 % (tested below)."""
    assert abs(fuel_difference(*default_runs)) < 0.02


def test_balanced_under_the_papers_assumptions_within_two_percent():
    """``paper_idealised`` (delta = 1, no shift time, no torque lag), both methods charge
    balanced, the accumulator cyclic: measured 19.38 L/100 km forward against 19.25 (+0.70 %)."""
    prof = load_profile("paper_idealised")[0]
    fwd = api.simulate("hesv", "ccbc", method="forward", profile=prof).summary
    back = api.simulate("hesv", "ccbc", profile=prof).summary
    assert fwd["balanced"] is True and back["balanced"] is True
    assert abs(fwd["equivalent_fuel_l_per_100km"] / back["equivalent_fuel_l_per_100km"] - 1) < 0.02


def test_the_engine_runs_where_the_backward_run_runs_it(forward_hesv, backward_hesv):
    """Starts and engine time of the same order as the backward run's (the forward engine idles
    declutched for 1 s before it stops and is cranked 0.3 s before it drives)."""
    fwd, back = summary(forward_hesv), summary(backward_hesv)
    assert 0.8 < fwd["engine_starts"] / back["engine_starts"] < 1.6
    assert 0.9 < fwd["engine_on_s"] / back["engine_on_s"] < 1.3


def test_a_mode_change_keeps_angular_momentum(hesv, ccbc):
    """A lock from the split into parallel mode 2 at an engine speed off the lock's: the
    drive shaft's and the rotors' angular momentum (in the lock's coordinate) is kept, and
    the energy it destroys is positive."""
    plant = PlanetaryForward(powertrain_of(hesv), reference(ccbc, 0.01))
    v, w_e = 10.0, 260.0
    plant.config, plant.mode, plant.on, plant.w_e = SPLIT, plant.m_split, True, w_e
    w_d = plant.k * v
    before = plant._omega(SPLIT, plant.m_split, w_d, w_e)
    direct = plant.st.modes["direct"]
    v2, rotors, lost = plant._change(v, LOCKED, direct)
    w_d2 = plant.k * v2
    after = plant._omega(LOCKED, direct, w_d2, plant.w_e)
    rows = [plant.coef[direct][s][0] if s != plant.crank else plant.rho_e[direct] for s, _ in plant.rot]
    p0 = plant.j_vehicle_d * w_d + sum(j * r * om for (_, j), r, om in zip(plant.rot, rows, before))
    p1 = plant.j_vehicle_d * w_d2 + sum(j * r * om for (_, j), r, om in zip(plant.rot, rows, after))
    assert p1 == pytest.approx(p0, rel=1e-12)
    assert lost > 0.0
    e0 = 0.5 * plant.j_vehicle_d * w_d ** 2 + sum(0.5 * j * om * om for (_, j), om in zip(plant.rot, before))
    e1 = 0.5 * plant.j_vehicle_d * w_d2 ** 2 + sum(0.5 * j * om * om for (_, j), om in zip(plant.rot, after))
    assert e0 - e1 == pytest.approx(lost, rel=1e-9)
    assert rotors == pytest.approx(e1 - 0.5 * plant.j_vehicle_d * w_d2 ** 2
                                   - (e0 - 0.5 * plant.j_vehicle_d * w_d ** 2), rel=1e-9)


def _idealised():
    return load_vehicle("hesv", profile=load_profile("paper_idealised")[0])


def test_with_delta_declared_a_release_into_the_split_keeps_the_engine_turning(ccbc):
    """With delta declared no shaft's inertia is counted apart from the vehicle but the free
    engine's own flywheel, which carries its angular momentum through every change of
    kinematics: leaving a lock for the split, or idling declutched for the parking charge,
    changes no speed (before, the momentum balance had no inertia on the engine's degree of
    freedom and stopped the engine and the bus: the split was entered at w_e = 0)."""
    plant = PlanetaryForward(powertrain_of(_idealised()), reference(ccbc, 0.01))
    assert plant.rot == [] and plant.j_free > 0.0
    v = 6.08
    p1 = plant.m_p1
    plant.config, plant.mode, plant.on = LOCKED, p1, True
    plant.w_e = plant.rho_e[p1] * plant.k * v
    w_lock = plant.w_e
    v2, rotors, lost = plant._change(v, SPLIT, plant.m_split)
    assert (plant.config, v2) == (SPLIT, pytest.approx(v, rel=1e-12))
    assert plant.w_e == pytest.approx(w_lock, rel=1e-12)
    assert rotors == pytest.approx(0.0, abs=1e-6) and lost == pytest.approx(0.0, abs=1e-6)
    # the engine idling declutched goes into the parking charge at its own speed
    idle = plant.eng.idle_speed
    plant.config, plant.mode, plant.w_e = FREE, plant.m_elec, idle
    v3, _, lost = plant._change(0.0, PARK, plant.m_park)
    assert plant.w_e == pytest.approx(idle, rel=1e-12) and lost == pytest.approx(0.0, abs=1e-6)


@pytest.fixture(scope="module")
def idealised_runs(ccbc):
    graph = _idealised()
    return run_forward(graph, ccbc, dt_s=0.01), run(graph, ccbc, balance=False)


def test_under_the_papers_assumptions(idealised_runs):
    """``paper_idealised`` (delta = 1, no shift time, no torque lag) on the CCBC, both from SOC
    0.60 and 150 bar.  Measured: equivalent fuel 21.23 L/100 km forward against 20.85 backward
    (+1.8 %), engine fuel 18.17 against 18.45 (−1.5 %), SOC 0.492 against 0.515, the speed within
    0.80 km/h, the audit to 1e-11.  The paper's 0.5 % is not met, for a measured cause the profile
    does not take out: each mode change of the forward plant takes time the backward run's
    intervals give none (the engine cranked 0.3 s at each of its 24 starts, brought to its
    clutch's speed and locked before the split), 13.5 s in all in which the M/G drives alone
    (0.10 kWh from the battery) and the engine burns 0.029 kg spinning up its own flywheel,
    whose spin energy goes at its stops (0.034 kWh into the rotors); 13 s less in the split
    (248 s against 261 s), the battery carrying the difference (0.41 kWh into the M/G against
    0.19 kWh backward)."""
    fwd_r, back_r = idealised_runs
    fwd, back = summary(fwd_r), summary(back_r)
    assert abs(fwd_r.audit.residual_fraction) < 1e-6
    assert fwd["max_speed_error_kmh"] < 1.0
    ratio = fwd["equivalent_fuel_l_per_100km"] / back["equivalent_fuel_l_per_100km"]
    assert 1.0 < ratio < 1.03
    assert 0.97 < fwd["engine_fuel_l_per_100km"] / back["engine_fuel_l_per_100km"] < 1.0
    # the engine is never in the split, nor running at all, below its idle
    eng = next(c for c in fwd_r.graph.components.values() if hasattr(c, "idle_speed"))
    on = fwd_r.rec["engine_on"] > 0
    assert np.min(fwd_r.rec["w_e"][on]) > 0.95 * eng.idle_speed


def test_with_delta_declared_and_the_lags_kept(ccbc):
    """``chassis.rotating_mass_factor = 1.1`` alone (the lags and shift time kept): it runs, its
    audit closes and the running engine never sits at its stall floor.  Measured: equivalent
    fuel 22.75 L/100 km against 21.71 backward, the engine at 98.4 rad/s at the least (idle
    99.2), 1.72 km/h at most."""
    graph = load_vehicle("hesv", overrides={"chassis.rotating_mass_factor": 1.1})
    fwd = run_forward(graph, ccbc, dt_s=0.01)
    assert abs(fwd.audit.residual_fraction) < 1e-6
    eng = next(c for c in graph.components.values() if hasattr(c, "idle_speed"))
    on = fwd.rec["engine_on"] > 0
    assert np.min(fwd.rec["w_e"][on]) > 0.95 * eng.idle_speed
    assert fwd.max_speed_error_kmh < 2.0


def test_forward_performance_shares_the_steady_physics(hesv):
    """The grade at 15 km/h and the top speed are the backward method's steady states of the same
    modes; 0-40 km/h through the engine's start, its clutch's slip below idle, the mode changes
    and the lags (measured 10.13 s against 9.50 s backward)."""
    back = performance(hesv)
    fwd = forward_performance(hesv)
    assert fwd.max_grade_15kmh_pct == pytest.approx(back.max_grade_15kmh_pct, rel=1e-9)
    assert fwd.top_speed_kmh == pytest.approx(back.top_speed_kmh, rel=1e-9)
    assert 1.0 < fwd.accel_0_40_s / back.accel_0_40_s < 1.12


def test_api_forward_keys_and_columns_are_the_backward_runs(hesv):
    fwd = api.simulate("hesv", "ccbc", method="forward", balance=False)
    back = api.simulate("hesv", "ccbc", balance=False)
    s = fwd.summary
    for key in ("method", "dt_s", "max_speed_error_kmh", "rms_speed_error_kmh", "clutch_slip_energy_kwh"):
        assert key in s
    assert s["method"] == "forward" and s["dt_s"] == pytest.approx(0.01)
    assert set(back.summary) - {"balanced", "balance_note"} <= set(s)
    assert list(fwd.columns) == list(back.columns)
    cols = fwd.columns
    assert len(cols["time_start_s"]) == 1313                # one row per second
    fuel_g = float(np.sum(cols["fuel_rate_g_per_s"] * (cols["time_end_s"] - cols["time_start_s"])))
    assert fuel_g == pytest.approx(s["fuel_kg"] * 1000, rel=1e-9)


def test_cli_forward(cli, tmp_path):
    out = tmp_path / "run.csv"
    res = cli("simulate", "hesv", "--cycle", "ccbc", "--method", "forward", "--no-balance", "--json", "--out",
              str(out))
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["method"] == "forward"
    for key in ("dt_s", "max_speed_error_kmh", "rms_speed_error_kmh", "clutch_slip_energy_kwh",
                "equivalent_fuel_l_per_100km", "soc_final", "pressure_final_bar", "engine_starts"):
        assert key in doc
    assert len(out.read_text().splitlines()) == 1314
    res = cli("performance", "hesv", "--method", "forward", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["method"] == "forward"


# ---------------------------------------------------------------------- strategies that weigh candidates
@pytest.fixture(scope="module", params=["ecms", "dp"])
def weighed_hesv(request, ccbc):
    """The HESV's ECMS and DP optimum forward beside the same strategy's backward single pass."""
    graph = api.load_vehicle("hesv", strategy=request.param)
    return request.param, graph, run_forward(graph, ccbc, dt_s=0.01), run(graph, ccbc, balance=False)


def test_a_weighing_strategy_runs_the_hesv_forward(weighed_hesv):
    """The ECMS and the DP decide once per interval of the cycle from the plant's state and the
    driver's demand through the backward method's step model (``PlanetaryForward._weighed``).
    Measured on the CCBC (single passes from the file's levels, L/100 km equivalent): ECMS
    20.63 forward against 19.60 backward (+5.3 %, SOC 0.597 against 0.601, 29 starts against
    32, 1.59 km/h), DP 20.38 against 19.08 (+6.9 %, 20 starts against 17, 1.44 km/h).  The difference is the
    forward mode changes' dynamics, which the backward step model the strategies weigh on
    does not see (the README's forward section): the M/G's losses +0.14 kWh (it drives alone
    while the engine is cranked and synchronised, and brings its own rotor to each declutched
    mode's speed), the rotors' energy at mode changes +0.08 kWh, the cranks +0.06 kWh."""
    strategy, graph, fwd, back = weighed_hesv
    s, b = summary(fwd), summary(back)
    assert s["method"] == "forward" and abs(s["energy_audit_error"]) < 1e-8
    assert s["max_speed_error_kmh"] < 2.0
    k = "equivalent_fuel_l_per_100km"
    assert 0.0 < s[k] / b[k] - 1 < 0.08
    assert s["soc_final"] == pytest.approx(b["soc_final"], abs=0.01)


def test_a_declutched_engine_joins_within_its_speed_range(weighed_hesv, ccbc):
    """The ECMS and the DP start the engine at any speed: above about 36 km/h Clutch 1's ring in
    the electric mode turns faster than the engine may (2.35 times the drive shaft), so the
    engine joins parallel mode 2 at the drive shaft's speed instead, the M/G first brought free
    of the set to that mode's speed (``_join_base``).  Before, the engine was spun towards the
    ring, to 4707 rpm at 60 km/h."""
    strategy, graph, fwd, back = weighed_hesv
    pt = powertrain_of(graph)
    eng = pt.forward_plant()(pt, reference(ccbc, 0.01), graph.strategy).eng
    s = fwd.series
    assert s["engine_speed"].max() <= 1.005 * eng.speed_max
    starts = np.flatnonzero(s["engine_start"])
    assert (fwd.achieved_speed[starts] * 3.6 > 36.0).any()       # joins above the ring's reach


def test_the_ecms_charges_the_battery_standing_forward():
    """Section 2.5's standing battery charge, a control of the ECMS (``parking_battery_torque``):
    forward too the engine drives the M/G through Clutch 1 and Clutch 3 while the bus stands, at
    the torque the ECMS weighs least, under its speed controller.  On the UDDS (single passes
    from SOC 0.6) the forward run charges standing 83 s, the backward 62 s, and both end within
    0.01 of SOC 0.6 (measured 0.5907 forward, 0.5959 backward: the bus misses this trace by
    14.6 km/h forward, 6.9 backward, so the two drive it differently); the audit closes."""
    graph = api.load_vehicle("hesv", strategy="ecms")
    cyc = load_cycle("udds_hdv")
    fwd, back = summary(run_forward(graph, cyc, dt_s=0.01)), summary(run(graph, cyc, balance=False))
    mode = graph.strategy.modes["parking_battery_charge"]
    assert fwd["mode_time_s"][mode] > 30.0 and back["mode_time_s"][mode] > 30.0
    assert abs(fwd["energy_audit_error"]) < 1e-8
    assert abs(fwd["soc_final"] - 0.6) < 0.01
    assert fwd["soc_final"] == pytest.approx(back["soc_final"], abs=0.01)


def test_the_join_route_follows_the_drive_shaft_speed(hesv, ccbc):
    pt = powertrain_of(hesv)
    plant = PlanetaryForward(pt, reference(ccbc, 0.01), hesv.strategy)
    k, top = plant.k, plant.eng.speed_max
    ring_limit = 0.95 * top / plant.rho_ring / k            # m/s
    assert 9.0 < ring_limit * 3.6 < 36.0                      # about 34 km/h
    assert plant._join_base(k * 0.99 * ring_limit) == plant.m_elec
    assert plant._join_base(k * 1.01 * ring_limit) == plant.m_direct
    # with hysteresis: once on its way through parallel mode 2 the route is kept down to 85 %
    plant.config, plant.mode = FREE, plant.m_direct
    assert plant._join_base(k * 0.95 * ring_limit) == plant.m_direct
    assert plant._join_base(k * 0.85 * ring_limit) == plant.m_elec
    plant.config, plant.mode = FREE, plant.m_elec
    assert plant._lock_from(plant.m_elec) == plant.m_p1
    assert plant._lock_from(plant.m_direct) == plant.m_direct
    # the engine's clutch ring turns at each declutched mode's lock ratio
    assert plant.ring_of[plant.m_elec] == pytest.approx(plant.rho_e[plant.m_p1])
    assert plant.ring_of[plant.m_direct] == pytest.approx(plant.rho_e[plant.m_direct])


def test_the_split_gives_no_more_than_the_battery_lets_it(hesv, ccbc):
    """Where no mode gives the driver all he asks, the plant takes the one that gives the most;
    the split's most is at the engine's full load, which needs the M/G to motor at most speeds:
    with the battery at the strategy's floor only at the speed of no M/G power (none where that
    is beyond the engine's range).  Measured: the ECMS on the WVU interstate, whose battery
    reaches its floor above 85 km/h, followed within 60.9 km/h before, 13.1 after (13.0
    backward)."""
    pt = powertrain_of(hesv)
    plant = PlanetaryForward(pt, reference(ccbc, 0.01), hesv.strategy)
    eng, k = plant.eng, plant.k
    w_d = k * 40 / 3.6
    full = plant._split_most(w_d)
    assert full == pt.split_engine(w_d)              # the battery may give: full load
    plant.soc = hesv.strategy.soc_off - 0.01
    t_e, w_e = plant._split_most(w_d)
    assert plant.a_mg * w_d + plant.b_mg * w_e == pytest.approx(0.0, abs=1e-9)     # no M/G power
    assert t_e == pytest.approx(float(eng.max_torque(w_e)))
    assert plant._split_most(k * 84 / 3.6)[0] == 0.0   # its speed of no M/G power beyond the engine's


def test_cli_runs_the_hesv_ecms_forward(cli):
    res = cli("simulate", "hesv", "--cycle", "ccbc", "--method", "forward", "--strategy", "ecms", "--json",
              "--no-balance")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["method"] == "forward" and doc["strategy"] == "ecms"


def test_the_driver_does_not_wind_up_at_the_engine_governor(hesv):
    """On the SAE commuter cycle (88.5 km/h cruise) the rule-based HESV holds parallel mode 2
    at the engine's top speed, about 85 km/h, as the backward run does (its forward check
    lowers the same speeds).  The plant reports that the mode's sources cannot give the
    driver's demand, so the driver's integral does not wind up there (before: 21.7 km/h
    ahead of the trace at the next stop)."""
    cyc = load_cycle("commuter_sae_j1376")
    fwd = run_forward(hesv, cyc, dt_s=0.01)
    back = summary(run(hesv, cyc, balance=False))
    s = summary(fwd)
    assert abs(s["energy_audit_error"]) < 1e-9
    assert np.max(fwd.achieved_speed - fwd.target_speed) * 3.6 < 1.5         # never far ahead
    assert s["max_speed_error_kmh"] < back["max_speed_error_kmh"] + 0.5      # behind: as the backward run
    assert s["distance_km"] == pytest.approx(back["distance_km"], rel=0.01)
