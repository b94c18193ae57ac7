"""The HESV over drive cycles: mode choice, the power split's balance, charge
balancing, the energy audit, and the paper's tables."""

import numpy as np
import pytest

from hesbus_cli.analyses.fuel import summary
from hesbus_cli.analyses.performance import performance
from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run

KMH = 1 / 3.6


@pytest.fixture(scope="module")
def hesv_ccbc(hesv, ccbc):
    return run(hesv, ccbc)


def _run(graph, cycle, soc, pressure_pa):
    """A single pass of a planetary hybrid from given battery SOC and accumulator pressure."""
    mg, pm = graph.components["motor_generator"], graph.components["pump_motor"]
    return run(graph, cycle, balance=False, initial_levels={mg.storage: soc, pm.storage: pressure_pa})


def _cycle(points, name="synthetic"):
    t = np.arange(0, points[-1][0] + 1.0)
    knots = np.array(points, float)
    v = np.interp(t, knots[:, 0], knots[:, 1]) * KMH
    return Cycle(name, t, v, np.zeros_like(t))


def _modes_between(result, t0, t1):
    return set(result.modes[int(t0):int(t1)])


def test_mode_choice(hesv):
    st = hesv.strategy
    c = _cycle([(0, 0), (10, 10), (20, 10), (40, 30), (70, 30), (100, 62), (130, 62), (150, 20), (175, 0), (185, 0)])
    r = _run(hesv, c, 0.6, 250e5)
    assert _modes_between(r, 1, 8) <= {"parallel_1_electric", "parallel_1"}            # start-up, below v1
    assert _modes_between(r, 45, 68) == {"power_split"}                                # cruise between v1 and v2
    assert _modes_between(r, 105, 128) == {"parallel_2"}                               # above v2
    assert _modes_between(r, 131, 149) <= {"regeneration_1", "regeneration_2"}
    # below 5 km/h the friction brake alone: no flow into the accumulator, no charge into the battery
    low_braking = (r.rec["vm"] > 0) & (r.rec["vm"] < st.regen_min_speed) & (r.rec["t_wheel"] < 0)
    assert low_braking.any()
    assert np.all(r.rec["p_mg_el"][low_braking] == 0)
    assert np.all(r.rec["q_pm"][(r.rec["vm"] > 0) & (r.rec["vm"] < st.regen_min_speed) & (r.rec["t_wheel"] < 0)] == 0)
    assert r.corrected_steps == 0


def test_parking_charge_when_accumulator_low(hesv):
    c = _cycle([(0, 0), (30, 0)])
    r = _run(hesv, c, 0.6, 130e5)
    assert "parking_accumulator" in set(r.modes)
    assert r.pressure[-1] > r.pressure[0]
    assert r.fuel_kg > 0
    r2 = _run(hesv, c, 0.6, 200e5)
    assert set(r2.modes) == {"standstill"} and r2.fuel_kg == 0
    assert abs(r.audit.residual_fraction) < 0.005


def test_pump_motor_regeneration_off_above_p_h(hesv):
    c = _cycle([(0, 30), (20, 10), (21, 10)])
    r = _run(hesv, c, 0.6, hesv.strategy.p_h + 2e5)
    assert np.all(r.rec["q_pm"] >= 0)           # no flow into a full accumulator
    assert np.any(r.rec["p_mg_el"] < 0)         # the M/G takes the braking instead


def test_power_split_balance_and_generation(hesv_ccbc, hesv):
    r = hesv_ccbc
    rec = r.rec
    split = np.array([m == "power_split" for m in r.modes])
    assert split.sum() > 50
    fd = next(c for c in hesv.components.values() if getattr(c, "output", None) == hesv.wheel_shaft)
    w_d = rec["w_wheel"] * fd.ratio
    p_engine = rec["w_e"] * rec["t_e"]
    p_out = rec["t_drive_src"] * w_d
    p_mg_shaft = rec["w_mg"] * rec["t_mg"]
    # engine + M/G (its shaft power through the 98 % gear pair) = output + what the
    # rotors take (Lagrange: their kinetic energy changes with the engine and drive speeds)
    # + what the planetary meshes lose, at every step
    member = np.where(p_mg_shaft < 0, p_mg_shaft / 0.98, p_mg_shaft * 0.98)
    p_rotors = rec["inertia_power"]
    mesh = rec["mesh_loss"]
    np.testing.assert_allclose((p_engine + member - p_out - p_rotors - mesh)[split], 0.0,
                               atol=1e-6 * np.max(np.abs(p_engine)))
    # the meshes: PG1 carries T_e (w_e - w_d) in the carrier's frame (tests/test_kinematics.py)
    # and loses 2 % of it, which the engine makes up on top of its lossless torque
    assert np.all(mesh[split] > 0)
    t_lossless = rec["t_e"] - mesh / np.where(rec["w_e"] > 0, rec["w_e"], 1.0)
    np.testing.assert_allclose(mesh[split], 0.02 * np.abs(t_lossless * (rec["w_e"] - w_d))[split], rtol=1e-6)
    assert np.count_nonzero(np.abs(p_rotors[split]) > 100) > 10
    # the rotors' power is ω·J·α summed over the engine (1.2 kg m², ω_e) and M/G (0.2 kg m²,
    # 3.6 ω_d − 2.6 ω_e) sides and the P/M (0.03 kg m², ω_d): check one interval by hand
    k = next(i for i in range(1, len(split)) if split[i] and split[i - 1] and abs(p_rotors[i]) > 100)
    dt = r.time_s[k + 1] - r.time_s[k]
    al_e = (rec["w_e"][k] - rec["w_e"][k - 1]) / dt
    al_d = (r.achieved_speed[k + 1] - r.achieved_speed[k]) / dt / hesv.wheels.radius_m * fd.ratio
    w_mg, al_mg = 3.6 * w_d[k] - 2.6 * rec["w_e"][k], 3.6 * al_d - 2.6 * al_e
    hand = 1.2 * rec["w_e"][k] * al_e + 0.2 * w_mg * al_mg + 0.03 * w_d[k] * al_d
    assert p_rotors[k] == pytest.approx(hand, rel=1e-9)
    # the M/G generates wherever the engine turns faster than 3.6/2.6 of the output
    fast = split & (rec["w_e"] > 3.6 / 2.6 * w_d * 1.01)
    assert fast.sum() > 10
    assert np.all(p_mg_shaft[fast] < 0)
    # and returns electrical power where it turns fast enough for its losses
    assert np.all(rec["p_mg_el"][fast & (np.abs(rec["w_mg"]) > 50)] < 0)


def test_balanced_and_audited(hesv_ccbc):
    r = hesv_ccbc
    assert abs(r.soc[-1] - r.soc[0]) <= 0.005
    assert abs(r.audit.residual_fraction) < 0.005
    b = r.graph.storages["battery"]
    acc = r.graph.storages["accumulator"]
    assert r.soc.min() >= b.soc_min - 1e-9 and r.soc.max() <= b.soc_max + 1e-9
    assert r.pressure.min() >= acc.min_pressure - 1 and r.pressure.max() <= acc.full_pressure + 1
    assert r.audit.terms_kwh["friction_brake"] >= 0


def test_table5_hesv(hesv_ccbc):
    s = summary(hesv_ccbc)
    for key in ("engine_fuel_l_per_100km", "equivalent_fuel_l_per_100km", "battery_life_cycles",
                "mode_time_s", "mode_switches", "soc_final", "pressure_final_bar"):
        assert key in s
    assert s["battery_life_cycles"] == pytest.approx(14_269, rel=0.25)     # issue 11's band
    assert sum(s["mode_time_s"].values()) == pytest.approx(1313)
    # the accumulator in cyclic steady state: it ends within 1 bar of where it began
    assert abs(s["pressure_final_bar"] - s["pressure_initial_bar"]) <= 1.0
    assert s["accumulator_steady_state"]["converged"]


def test_table5_hesv_fuel_within_twelve_percent(hesv_ccbc):
    """Issue 11's band, met once the planetary sets lose what their meshes lose (it was
    -13 % with lossless sets: 19.2 and 19.0 L/100 km)."""
    s = summary(hesv_ccbc)
    assert s["engine_fuel_l_per_100km"] == pytest.approx(21.7, rel=0.12)
    assert s["equivalent_fuel_l_per_100km"] == pytest.approx(21.9, rel=0.12)


def test_table3_hesv(hesv, tv):
    """With Table 2's 7.46 final drive parallel mode 2 (1:1) stops at 85 km/h (3300 rpm);
    the power split goes on, its engine power limiting it below the M/G's speed limit."""
    p = performance(hesv)
    assert p.top_speed_mode == "power_split" and p.top_speed_limited_by == "power"
    assert 85.0 < p.top_speed_kmh < 110.0
    assert p.accel_0_40_s < performance(tv).accel_0_40_s
    assert 10 < p.max_grade_15kmh_pct < 30


def test_cli_hesv(cli, tmp_path):
    import csv
    import json
    out = tmp_path / "hesv.csv"
    r = cli("simulate", "hesv", "--cycle", "ccbc", "--json", "--out", out)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"mode_time_s", "mode_switches", "engine_fuel_l_per_100km", "equivalent_fuel_l_per_100km",
            "soc_initial", "soc_final", "pressure_initial_bar", "pressure_final_bar"} <= set(d)
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    row = rows[0]
    for col in ("mode", "clutch_1_engaged", "clutch_3_engaged", "brake_engaged", "engine_speed_rpm",
                "motor_generator_speed_rpm", "pump_motor_speed_rpm", "drive_shaft_speed_rpm"):
        assert col in row
    # every shaft's speed, from its mode's kinematics (Eq. 14)
    from hesbus_cli.loader.vehicle_files import load_vehicle
    shafts = load_vehicle("hesv").shafts
    assert {f"{s}_speed_rpm" for s in shafts} <= set(row)

    def speeds(mode):
        return [{k: float(v) for k, v in r.items() if k.endswith("_speed_rpm")} for r in rows
                if r["mode"] == mode and float(r["drive_shaft_speed_rpm"]) > 50]
    for r in speeds("parallel_1_electric"):
        assert r["ring1_sun2_speed_rpm"] == pytest.approx(2.35 * r["drive_shaft_speed_rpm"], rel=1e-4)
        assert r["sun1_speed_rpm"] == pytest.approx(-2.51 * r["drive_shaft_speed_rpm"], rel=1e-4)
        assert r["ring2_speed_rpm"] == 0 and r["crankshaft_speed_rpm"] == 0
    split = speeds("power_split")
    assert split
    for r in split:
        assert r["sun1_speed_rpm"] == pytest.approx(3.6 * r["drive_shaft_speed_rpm"] - 2.6 * r["ring1_sun2_speed_rpm"],
                                                    rel=1e-4, abs=0.1)
        assert r["crankshaft_speed_rpm"] == pytest.approx(r["ring1_sun2_speed_rpm"], rel=1e-4)
    for r in speeds("parallel_2"):
        assert r["crankshaft_speed_rpm"] == pytest.approx(r["drive_shaft_speed_rpm"], rel=1e-4)
        assert r["sun1_speed_rpm"] == pytest.approx(r["drive_shaft_speed_rpm"], rel=1e-4)
    r = cli("performance", "hesv", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["top_speed_kmh"] > 95


def test_component_names_are_the_users(tmp_path, hesv_ccbc, ccbc):
    # nothing in the simulation depends on what the file calls its components
    from hesbus_cli import bundled
    from hesbus_cli.loader.vehicle_files import read_vehicle
    text = (bundled.folder("vehicles") / "hesv.yaml").read_text()
    import re
    for old, new in (("motor_generator", "mg_a"), ("pump_motor", "hyd_unit"), ("engine", "diesel")):
        text = re.sub(rf"(?<![\w]){old}(?![\w])", new, text)
    path = tmp_path / "renamed.yaml"
    path.write_text(text)
    r = run(read_vehicle(path), ccbc)
    assert r.fuel_kg == pytest.approx(hesv_ccbc.fuel_kg, rel=1e-12)


def test_accessories_cost_fuel_and_close_the_audit(tmp_path, ccbc, hesv_ccbc):
    from hesbus_cli import bundled
    from hesbus_cli.loader.vehicle_files import read_vehicle
    text = (bundled.folder("vehicles") / "hesv.yaml").read_text()
    path = tmp_path / "hesv_acc.yaml"
    path.write_text(text.replace("accessory_power_kw: 0.0", "accessory_power_kw: 8.0"))
    r = run(read_vehicle(path), ccbc, balance=False)
    assert r.fuel_kg > 1.2 * hesv_ccbc.fuel_kg
    assert r.audit.terms_kwh["accessories"] == pytest.approx(8.0 * 1313 / 3600, rel=1e-9)
    assert abs(r.audit.residual_fraction) < 0.005
    assert r.soc.min() >= r.graph.storages["battery"].soc_min - 1e-9


def test_bad_synergy_strategy_roles(tmp_path):
    from hesbus_cli import bundled
    from hesbus_cli.errors import InputError
    from hesbus_cli.loader.vehicle_files import read_vehicle
    text = (bundled.folder("vehicles") / "hesv.yaml").read_text()
    for old, new, expect in [
        ("regeneration_low_speed: regeneration_2", "regeneration_low_speed: parking_accumulator", "does not drive"),
        ("parking_charge: parking_accumulator", "parking_charge: regeneration_1", "drives the wheels"),
        ("direct: parallel_2", "direct: parallel_1_electric", "needs Engine on"),
        ("parking_engine_speed_rpm: 1500", "parking_engine_speed_rpm: 9000", "speed range"),
        ("parking_charge: parking_accumulator", "parking_charge: parking_battery", "cannot be used"),
    ]:
        path = tmp_path / "bad.yaml"
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(InputError, match=expect) as exc:
            read_vehicle(path)
        assert exc.value.where.startswith("strategy") and exc.value.line is not None


def test_engine_clutch_slip_torque_eq12(tmp_path):
    from hesbus_cli import bundled
    from hesbus_cli.loader.vehicle_files import read_vehicle
    text = (bundled.folder("vehicles") / "hesv.yaml").read_text()
    text = text.replace("    shafts: [crankshaft, ring1_sun2]\n", "    shafts: [crankshaft, ring1_sun2]\n    slip: {plates: 2, "
                        "friction_coefficient: 0.3, effective_area_m2: 0.05, engagement_pressure_pa: 1.0e5, "
                        "mean_friction_radius_m: 0.2}\n", 1)
    path = tmp_path / "hesv_slip.yaml"
    path.write_text(text)
    g = read_vehicle(path)
    assert g.components["clutch_1"].slip_torque == pytest.approx(2 * 0.3 * 0.05 * 1e5 * 0.2)   # z mu A p r_m = 600 N*m
    # a steep launch with empty storage: the slipping engine clutch limits what the engine adds
    c = _cycle([(0, 0), (8, 12), (10, 12)])
    weak = _run(g, c, 0.3, 130e5)
    strong = _run(read_vehicle(bundled.folder("vehicles") / "hesv.yaml"), c, 0.3, 130e5)
    assert weak.rec["t_e"].max() <= 600.0 + 1e-6
    assert weak.achieved_speed[-1] <= strong.achieved_speed[-1] + 1e-9


@pytest.mark.parametrize("v1", [0.0, 10.0])
def test_power_split_never_charges_past_the_battery_window(hesv, v1):
    """With the power split from standstill up, the M/G generates most of the cycle; the
    battery stops taking charge at its window (the split's check once read the M/G's
    power with the wrong sign where it turns backwards, and the SOC ran past 1)."""
    from hesbus_cli.io.cycle_files import load_cycle
    bat = hesv.storages[hesv.components["motor_generator"].storage]
    for name in ("ccbc", "manhattan_bus", "orange_county_bus"):
        r = run(hesv, load_cycle(name), balance=False, strategy=hesv.strategy.with_threshold("electric_below_kmh", v1))
        assert r.soc.max() <= bat.soc_max + 1e-9, name


def test_parking_charge_acts_at_a_stop(hesv):
    """Section 2.5: standing with the accumulator below the parking threshold (above p1),
    the engine charges it through the P/M (Table 1's first parking row)."""
    c = _cycle([(0, 0), (30, 0)])
    r = _run(hesv, c, 0.6, 160e5)
    assert r.modes[0] == hesv.strategy.modes["parking_charge"]
    assert r.pressure[-1] >= 180e5 - 1e3 and r.fuel_kg > 0       # charged up to the threshold, then stops
    assert r.modes[-1] == "standstill"
    assert abs(r.audit.residual_fraction) < 0.005


def test_mesh_losses_cost_fuel_and_close_the_audit(hesv_ccbc, ccbc):
    """The planetary meshes' loss is in the audit (which still closes), and the same bus
    with lossless sets (mesh_efficiency 1) burns less on the same cycle, its accumulator
    and battery started alike, and loses nothing in them."""
    audit = hesv_ccbc.audit
    assert audit.terms_kwh["planetary_mesh_loss"] > 0.05
    assert abs(audit.residual_fraction) < 1e-9
    levels = {"battery": float(hesv_ccbc.level[0]),
              "accumulator": float(hesv_ccbc.storages["accumulator"].level[0])}
    overrides = {"components.pg1.mesh_efficiency": 1.0, "components.pg2.mesh_efficiency": 1.0}
    lossless = run(load_vehicle("hesv", overrides), ccbc, balance=False, initial_levels=levels)
    lossy = run(load_vehicle("hesv"), ccbc, balance=False, initial_levels=levels)
    assert lossless.audit.terms_kwh["planetary_mesh_loss"] == pytest.approx(0.0, abs=1e-12)
    assert summary(lossless)["equivalent_fuel_kg"] < summary(lossy)["equivalent_fuel_kg"]
