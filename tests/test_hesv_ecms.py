"""The HESV's optimising strategy (issue 12): its array step model holds the run's physics,
its ECMS sustains both storages.

- ``PlanetaryStepModel.traction``, given the control the rule-based strategy chose in
  each traction interval of its CCBC run (the mode, the machines' drive-shaft shares or
  the split's engine speed, read back from the run's record), gives the run's fuel rate,
  SOC and gas volume after the interval, and calls it feasible;
- an ECMS run does, in every traction interval, what the step model said the chosen
  control would do (one definition of the physics);
- each equivalence factor rises as its own storage falls below its target;
- a stop within the start cost's horizon owes the rest of its on-period's start, and a
  forward check's going back discards what later intervals recorded;
- on the CCBC the ECMS ends with the battery near its start and the accumulator in
  cyclic steady state, burning less equivalent fuel than the rule-based strategy;
- ``compare`` and ``performance`` take ``--strategy ecms`` for the HESV; a bad strategy
  file exits 2 naming the file and the field.
"""

from __future__ import annotations

import numpy as np
import pytest

from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.simulation import run
from hesbus_cli.simulation.planetary_step import ROLES, PlanetaryStepModel, controls

from conftest import run_cli


def _drive_share(model, j, src, w_shaft, t_shaft, eta, w_d):
    """The drive-shaft torque a machine's recorded shaft power stands for in mode j."""
    ratio = model.ratio[src][j]
    if not ratio or w_d <= 0:
        return 0.0
    p_shaft = t_shaft * w_shaft
    p_member = p_shaft * eta if p_shaft > 0 else p_shaft / eta
    mesh = model.mesh[src][j]
    return (p_member * mesh if p_member > 0 else p_member / mesh) / w_d


def test_step_model_holds_the_runs_step_for_the_rule_based_choice(hesv, ccbc):
    r = run(hesv, ccbc, balance=False)
    model = PlanetaryStepModel(hesv, r.strategy)
    role_of = {model.reports[x].name: x for x in ROLES}
    rec, accel = r.rec, r.series["accel"]
    checked = set()
    for k in range(len(rec["vm"])):
        role = role_of.get(r.modes[k])
        if rec["vm"][k] <= 0 or rec["t_drive_src"][k] <= 0 or rec["t_brake"][k] < 0 or role is None:
            continue
        j = ROLES.index(role)
        dem = (rec["vm"][k], accel[k], rec["t_wheel"][k])
        w_d = model.drive_shaft(dem)[0]
        if role == "power_split":
            c = controls(role, engine_speed=rec["w_e"][k])
        else:
            w_mg = rec["w_mg"][k]
            c = controls(role, _drive_share(model, j, "pump_motor", rec["w_pm"][k], rec["t_pm"][k], model.eta_pm, w_d),
                         _drive_share(model, j, "motor_generator", abs(w_mg), rec["t_mg"][k] * (1 if w_mg >= 0 else -1),
                                      model.eta_mg, w_d))
        out = model.traction(c, dem, r.soc[k], r.gas_volume[k], r.dt[k], k == 0 or rec["engine_on"][k - 1] > 0,
                             rec["w_e"][k - 1] if k else 0.0, k > 0 and r.modes[k - 1] == r.modes[k])
        assert out["ok"][0], (k, role)
        assert out["fuel_rate"][0] == pytest.approx(rec["fuel_rate"][k], rel=1e-9, abs=1e-12), (k, role)
        assert out["soc"][0] == pytest.approx(r.soc[k + 1], rel=0, abs=1e-12), (k, role)
        assert out["gas_volume"][0] == pytest.approx(r.gas_volume[k + 1], rel=1e-12), (k, role)
        checked.add(role)
        if out["starting"][0]:
            checked.add("start")
    # every traction role and an engine start were met
    assert checked >= {"electric", "electric_with_engine", "direct", "power_split", "start"}, checked


# ---------------------------------------------------------------- the ECMS
@pytest.fixture(scope="module")
def hesv_ecms(hesv):
    from hesbus_cli.loader.strategy_files import with_strategy
    return with_strategy(hesv, "ecms")


def test_ecms_choices_are_what_the_run_does(hesv_ecms, ccbc):
    """Every traction interval of an ECMS run does what the step model said its chosen
    control would do: the same fuel rate, SOC and gas volume (one definition of the physics)."""
    from hesbus_cli.strategies import synergy_ecms as se

    seen = {}
    choose = se.SynergyEcms.choose_traction

    def record(self, k, dem, dt, soc, v_gas, before):
        chosen = choose(self, k, dem, dt, soc, v_gas, before)
        if chosen is not None:
            was_on, w_before, mode_before = before
            out = self.model.traction(controls(chosen[0], chosen[1], chosen[2], chosen[3]), dem, soc, v_gas, dt,
                                      was_on, w_before, mode_before == self.model.reports["power_split"].name)
            seen[k] = (float(out["fuel_rate"][0]), float(out["soc"][0]), float(out["gas_volume"][0]))
        return chosen

    se.SynergyEcms.choose_traction = record
    try:
        r = run(hesv_ecms, ccbc, balance=False)
    finally:
        se.SynergyEcms.choose_traction = choose
    assert r.corrected_steps == 0 and len(seen) > 500
    for k, (fuel, soc, v_gas) in seen.items():
        assert r.rec["fuel_rate"][k] == pytest.approx(fuel, rel=1e-9, abs=1e-12), k
        assert r.soc[k + 1] == pytest.approx(soc, abs=1e-12), k
        assert r.gas_volume[k + 1] == pytest.approx(v_gas, rel=1e-12), k


def test_ecms_equivalence_factors_follow_their_storages(hesv_ecms, ccbc):
    """Each factor rises as its own storage falls below its target (and the other's stays)."""
    st = hesv_ecms.strategy.prepare(ccbc)
    acc = st.model.acc
    v = acc.gas_volume(st.target_pressure)
    sb_lo, sa_same = st.equivalence(st.target_soc - 0.05, v)
    sb_hi, sa_same2 = st.equivalence(st.target_soc + 0.05, v)
    assert sb_lo > st.battery_equivalence_factor > sb_hi and sa_same == sa_same2
    _, sa_lo = st.equivalence(st.target_soc, acc.gas_volume(st.target_pressure - 30e5))
    _, sa_hi = st.equivalence(st.target_soc, acc.gas_volume(st.target_pressure + 30e5))
    assert sa_lo > st.accumulator_equivalence_factor > sa_hi


def test_the_standstill_integral_takes_the_error_only_where_the_bus_stands():
    """The battery's second integral: the SOC error taken at a launch from a standstill of the
    trace and held until the next one, whatever the errors while the bus drives; a forward
    check going back to an interval discards what came after it."""
    from hesbus_cli.strategies.ecms import ErrorIntegral
    t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    v = [0.0, 5.0, 8.0, 0.0, 0.0, 4.0, 0.0]
    mem = ErrorIntegral(t, v)
    assert mem.at_standstill(0, 0.2) == 0.0          # a launch: 0.2 taken
    assert mem.at_standstill(1, 9.0) == pytest.approx(0.2)     # driving: 9 ignored, 0.2 held
    assert mem.at_standstill(2, -9.0) == pytest.approx(0.4)
    assert mem.at_standstill(4, -0.1) == pytest.approx(0.8)    # a launch two seconds later
    assert mem.at_standstill(5, 5.0) == pytest.approx(0.7)
    # the check goes back to interval 4 with another error: the same integral there, the new
    # error held from it
    assert mem.at_standstill(4, 0.3) == pytest.approx(0.8)
    assert mem.at_standstill(5, 5.0) == pytest.approx(1.1)
    # without the trace's speeds nothing is taken
    blind = ErrorIntegral(t)
    blind.at_standstill(0, 0.2)
    assert blind.at_standstill(1, 0.0) == 0.0


def test_the_integrals_are_held_within_their_limit_and_unwind_at_once():
    """Anti-windup: the integral never leaves +-limit, and an error of the other sign brings
    it back from the limit at once (not from where an unbounded integral would stand)."""
    from hesbus_cli.strategies.ecms import ErrorIntegral
    t = list(range(0, 12))
    mem, free = ErrorIntegral(t, limit=3.0), ErrorIntegral(t)
    errors = [1.0] * 6 + [-1.0] * 6
    held = [mem.at(i, e) for i, e in enumerate(errors)]
    unbounded = [free.at(i, e) for i, e in enumerate(errors)]
    assert held == pytest.approx([0, 1, 2, 3, 3, 3, 3, 2, 1, 0, -1, -2])
    assert unbounded == pytest.approx([0, 1, 2, 3, 4, 5, 6, 5, 4, 3, 2, 1])
    # the forward check going back finds the held value
    assert mem.at(5, 1.0) == pytest.approx(3.0)
    # and the standstill integral is held the same way
    still = ErrorIntegral(t, [0.0] * 12, limit=2.0)
    assert [still.at_standstill(i, 1.0) for i in range(5)] == pytest.approx([0, 1, 2, 2, 2])


def test_a_long_stretch_the_bus_cannot_drive_on_the_engine_does_not_overcharge_the_battery_after():
    """The WVU interstate: about 500 s above 85 km/h, where every control draws the battery
    (``test_above_parallel_mode_2s_top_speed_...``), take the SOC to its floor.  With the
    integrals unbounded they wound up to 265 s and the battery ended 0.115 above its start
    (31.51 L/100 km); held within the bundled 30 s it ends within 0.005 (measured +0.0015,
    31.19 L/100 km), the accumulator within 2 bar."""
    import json
    out = run_cli("simulate", "hesv", "--cycle", "wvu_interstate", "--strategy", "ecms", "--json")
    assert out.returncode == 0, out.stderr
    e = json.loads(out.stdout)
    assert abs(e["soc_final"] - e["soc_initial"]) <= 0.005
    assert abs(e["pressure_final_bar"] - e["pressure_initial_bar"]) <= 2.0


@pytest.mark.parametrize("cycle, runs_at_most", [("cbd_bus_sae_j1376", 15), ("manhattan_bus", 13)])
def test_ecms_holds_the_battery_where_the_bus_stops_and_goes(cycle, runs_at_most):
    """The stop-and-go cycles on which the SOC at every stop sat 0.005-0.01 above the target
    before the standstill integral (CBD +0.0077, Manhattan +0.0055 at the end): now within
    0.005 (measured +0.0018 and +0.0002), both storages held."""
    import json
    out = run_cli("simulate", "hesv", "--cycle", cycle, "--strategy", "ecms", "--json")
    assert out.returncode == 0, out.stderr
    e = json.loads(out.stdout)
    assert abs(e["soc_final"] - e["soc_initial"]) <= 0.005
    assert abs(e["pressure_final_bar"] - e["pressure_initial_bar"]) <= 2.0
    assert e["accumulator_steady_state"]["converged"] and e["accumulator_steady_state"]["runs"] <= runs_at_most


def test_a_stop_within_the_horizon_owes_the_rest_of_its_start():
    from hesbus_cli.strategies.synergy_ecms import StartLedger

    ledger = StartLedger(np.arange(0.0, 30.0))
    assert ledger.owed(3, False, 10.0) == 0.0            # stopped before: nothing owed
    ledger.record(3, True, True, 100.0)                   # started in interval 3 at 100 J
    for i in range(4, 16):
        assert ledger.owed(i, True, 10.0) == pytest.approx(100.0 * max(0.0, 1.0 - (i - 3) / 10.0)), i
        ledger.record(i, True, False, 0.0)                # still running
    # the forward check goes back to interval 6: what came after is gone, what came before holds
    assert ledger.owed(6, True, 10.0) == pytest.approx(70.0)
    assert ledger.since[7:16] == [None] * 9
    ledger.record(6, False, False, 0.0)                   # stopped in interval 6
    assert ledger.owed(7, False, 10.0) == 0.0
    # an on-period the ECMS did not start (the run began with the engine on) owes nothing
    fresh = StartLedger(np.arange(0.0, 5.0))
    assert fresh.owed(0, True, 10.0) == 0.0
    fresh.record(0, True, False, 0.0)
    assert fresh.owed(1, True, 10.0) == 0.0


def test_ecms_sustains_both_storages_on_the_ccbc_and_saves_fuel():
    rule = run_cli("simulate", "hesv", "--cycle", "ccbc", "--json")
    ecms = run_cli("simulate", "hesv", "--cycle", "ccbc", "--strategy", "ecms", "--json")
    assert rule.returncode == 0 and ecms.returncode == 0, ecms.stderr
    import json
    r, e = json.loads(rule.stdout), json.loads(ecms.stdout)
    assert e["strategy"] == "ecms" and e["corrected_steps"] == 0
    assert abs(e["soc_final"] - e["soc_initial"]) <= 0.02
    assert abs(e["pressure_final_bar"] - e["pressure_initial_bar"]) <= 2.0
    assert e["equivalent_fuel_l_per_100km"] < r["equivalent_fuel_l_per_100km"]
    assert abs(e["energy_audit_error"]) < 1e-6
    # a stop within the horizon pays the rest of its start: 31 starts, 19.038 L/100 km (19.108
    # with 34 before the standstill integral, 43 and 19.232 with the rest forgiven; the DP's
    # optimum 18.667 with 17, 18.639 since it may charge the battery standing): within 3 % of it
    assert e["engine_starts"] <= 34
    assert e["equivalent_fuel_l_per_100km"] < 18.639 * 1.03


def test_ecms_from_the_command_line_and_bad_files(tmp_path):
    p = run_cli("compare", "hesv", "--cycle", "ccbc", "--strategy", "rule,ecms", "--json")
    assert p.returncode == 0, p.stderr
    p = run_cli("performance", "hesv", "--strategy", "ecms", "--json")
    assert p.returncode == 0, p.stderr
    from hesbus_cli import bundled
    text = bundled.resolve("strategies", "hesv_ecms", what="strategy").read_text()
    for old, new, field in (("target_pressure_bar: 250", "target_pressure_bar: 340", "target_pressure_bar"),
                            ("battery_equivalence_factor: 2.5", "battery_equivalence_factor: -1",
                             "battery_equivalence_factor"),
                            ("target_soc: 0.6", "target_soc: 0.9", "target_soc"),
                            ("torque_candidates: 9", "torque_candidates: 9\n  unknown_key: 1", "unknown_key")):
        assert old in text
        bad = tmp_path / "bad_ecms.yaml"
        bad.write_text(text.replace(old, new))
        p = run_cli("simulate", "hesv", "--cycle", "ccbc", "--strategy", str(bad))
        assert p.returncode == 2 and "bad_ecms.yaml" in p.stderr and field in p.stderr, (field, p.stderr)
        assert "Traceback" not in p.stderr


def test_above_parallel_mode_2s_top_speed_every_traction_control_draws_the_battery(hesv_ecms, ccbc):
    """Why no causal controller holds the HESV's charge on the commuter (its 88.5 km/h cruise)
    and the UDDS (above 85 km/h for 110 s): above parallel mode 2's top speed only the power
    split and the machines alone are left, and the split's torque ratio fixes the engine's torque
    by the demand, so even at the engine's top speed (3300 rpm) the M/G must motor for the rest.
    Every control the ECMS may weigh, at a steady speed on the level with the battery at 0.6 and
    the accumulator at its 250 bar target, is measured; below the top speed some charge."""
    from hesbus_cli.simulation.quasi_static import wheel_demand
    strategy = hesv_ecms.strategy.prepare(ccbc)
    m = strategy.model
    v_gas = m.acc.gas_volume(250e5)
    least_draw_kw = {}
    for kmh in (80.0, 84.0, 86.0, 88.5, 95.0):
        v = kmh / 3.6
        d = wheel_demand(hesv_ecms, np.array([v]), np.array([v]), np.array([1.0]), np.array([0.0]))
        dem = (v, 0.0, float(d["t_wheel"][0]))
        c = strategy.candidates(dem, 0.6, v_gas, 1.0)
        out = m.traction(c, dem, 0.6, v_gas, 1.0, True, 3000 * np.pi / 30, True)
        ok = np.asarray(out["ok"], dtype=bool)
        assert ok.any(), kmh          # the bus can drive it, from its storages
        p_battery = m.battery.energy_j * (0.6 - np.asarray(out["soc"])) / 1.0
        least_draw_kw[kmh] = float(p_battery[ok].min()) / 1e3
        has_direct = ROLES.index("direct") in set(np.asarray(c.role)[ok].tolist())
        assert has_direct == (kmh < 85.0), kmh
    assert least_draw_kw[80.0] < -20 and least_draw_kw[84.0] < -20       # parallel mode 2 charges
    # measured 27.95, 31.80 and 42.96 kW: the commuter's 190 s at 88.5 km/h alone takes at least
    # 1.7 kWh, a third of the 5 kWh pack: from its 0.6 start the battery reaches the strategy's
    # 0.35 floor (1.25 kWh down) within the cruise unless the 110 s before it, a launch to 85 km/h
    # at nearly full power, had stored 0.45 kWh more than they drew
    assert 25.0 < least_draw_kw[86.0] < least_draw_kw[88.5] < least_draw_kw[95.0]
    assert least_draw_kw[88.5] * 190 / 3600 > 0.3 * 5.0


def test_a_standing_battery_charge_is_what_the_step_model_says(hesv_ecms):
    """Section 2.5's battery charge where the bus stands (the UDDS, whose stretch above 85 km/h
    leaves the SOC at 0.36): each standing interval in which the engine charges the battery
    does what ``PlanetaryStepModel.parking_battery`` says of its engine torque (one definition
    of the physics), the M/G generating, within the engine's full load; the charge begins only
    below ``parking_battery_charge_below_soc`` and never takes the SOC past the target by more
    than one interval's charge."""
    from hesbus_cli.io.cycle_files import load_cycle

    r = run(hesv_ecms, load_cycle("udds_hdv"))
    st = r.strategy
    m = st.model if st.model is not None else PlanetaryStepModel(hesv_ecms, st)
    park = st.modes["parking_battery_charge"]
    k_all = [k for k, mode in enumerate(r.modes) if mode == park]
    assert len(k_all) >= 30
    dt = np.diff(r.time_s)
    for k in k_all:
        assert r.achieved_speed[k] == 0.0 and r.achieved_speed[k + 1] == 0.0
        was_on = bool(r.rec["engine_on"][k - 1])
        out = m.parking_battery(st, r.rec["t_e"][k], r.soc[k], r.gas_volume[k], dt[k], was_on, r.rec["w_e"][k - 1])
        assert bool(out["ok"]) and r.rec["t_mg"][k] * r.rec["w_mg"][k] < 0 < r.rec["t_e"][k]   # the M/G generates
        assert r.rec["fuel_rate"][k] == pytest.approx(float(out["fuel_rate"]), rel=1e-9), k
        assert r.soc[k + 1] == pytest.approx(float(out["soc"]), abs=1e-12), k
        assert r.gas_volume[k + 1] == r.gas_volume[k]
        if r.modes[k - 1] != park:
            assert r.soc[k] < st.parking_battery_charge_below
    assert max(r.soc[k + 1] for k in k_all) <= st.target_soc + 0.004


def test_a_standing_battery_charge_holds_the_udds():
    """Before it the UDDS ended 0.15 below its start (the 110 s above 85 km/h come late and the
    250 s after give back 0.14 of the 0.29); with it the battery ends within 0.005 (measured
    -0.0037; 33.47 -> 33.14 L/100 km), the accumulator in cyclic steady state, the audit closed."""
    import json
    out = run_cli("simulate", "hesv", "--cycle", "udds_hdv", "--strategy", "ecms", "--json")
    assert out.returncode == 0, out.stderr
    e = json.loads(out.stdout)
    assert abs(e["soc_final"] - e["soc_initial"]) <= 0.005
    assert abs(e["pressure_final_bar"] - e["pressure_initial_bar"]) <= 2.0
    assert e["mode_time_s"]["parking_battery_clutch_3"] > 30
    assert abs(e["energy_audit_error"]) < 1e-6


def test_the_rules_refuse_a_standing_battery_charge(tmp_path):
    """The rule-based strategy has no rule for how hard to charge: naming the mode is refused
    at load (exit 2, the file and the field), and Table 1's row as printed cannot be used."""
    from hesbus_cli import bundled
    text = (bundled.folder("vehicles") / "hesv.yaml").read_text()
    old = "    parking_charge: parking_accumulator\n"
    assert old in text
    for mode, says in (("parking_battery_clutch_3", "synergy_ecms"), ("parking_battery", "cannot be used")):
        bad = tmp_path / "hesv_bad.yaml"
        bad.write_text(text.replace(old, old + f"    parking_battery_charge: {mode}\n", 1))
        p = run_cli("simulate", str(bad), "--cycle", "ccbc")
        assert p.returncode == 2 and "hesv_bad.yaml" in p.stderr and "parking_battery_charge" in p.stderr, p.stderr
        assert says in p.stderr and "Traceback" not in p.stderr
