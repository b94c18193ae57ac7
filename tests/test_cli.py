"""The command line is a contract: exit codes, JSON keys, files written whole."""

import csv
import json

import pytest

from conftest import reference_file

SIM_KEYS = {"vehicle", "cycle", "distance_km", "fuel_l_per_100km", "fuel_kg",
            "max_speed_error_kmh", "energy_audit_error"}


def test_simulate_json_and_csv(cli, tmp_path):
    out = tmp_path / "run.csv"
    r = cli("simulate", "tv", "--cycle", "ccbc", "--json", "--out", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert SIM_KEYS <= set(data)
    assert data["vehicle"] == "tv" and data["cycle"] == "ccbc"
    assert abs(data["energy_audit_error"]) < 0.005
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1313
    for col in ("time_start_s", "target_speed_kmh", "achieved_speed_kmh", "gear", "engine_speed_rpm",
                "engine_torque_nm", "fuel_rate_g_per_s", "brake_power_kw"):
        assert col in rows[0]
    fuel_kg = sum(float(r["fuel_rate_g_per_s"]) * (float(r["time_end_s"]) - float(r["time_start_s"]))
                  for r in rows) / 1000
    assert fuel_kg == pytest.approx(data["fuel_kg"], rel=1e-4)


def test_simulate_table(cli):
    r = cli("simulate", "tv", "--cycle", "ccbc")
    assert r.returncode == 0 and "L/100 km" in r.stdout and "energy audit" in r.stdout


def test_simulate_by_path(cli, tmp_path):
    from hesbus_cli import bundled
    ref = reference_file("cycles", "manhattan_bus.csv")
    r = cli("simulate", bundled.folder("vehicles") / "tv.yaml", "--cycle", ref, "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["cycle"] == "manhattan_bus"


def test_performance_json(cli):
    r = cli("performance", "tv", "--json")
    assert r.returncode == 0
    data = json.loads(r.stdout)
    assert {"vehicle", "accel_0_40_s", "max_grade_15kmh_pct", "top_speed_kmh"} <= set(data)


def test_cycles_json(cli):
    r = cli("cycles", "--json")
    assert r.returncode == 0
    rows = json.loads(r.stdout)["cycles"]
    names = {row["cycle"] for row in rows}
    assert {"ccbc", "manhattan_bus", "orange_county_bus", "cbd_bus_sae_j1376"} <= names
    for row in rows:
        assert {"duration_s", "distance_km", "max_speed_kmh", "mean_speed_kmh", "idle_fraction", "stops"} <= set(row)


@pytest.mark.parametrize("args,expect", [
    (("simulate", "tvv", "--cycle", "ccbc"), "unknown vehicle 'tvv'"),
    (("simulate", "tv", "--cycle", "cbbc"), "bundled cycles:"),
    (("simulate", "tv", "--cycle", "missing.csv"), "does not exist"),
    (("performance", "nope.yaml"), "does not exist"),
])
def test_bad_input_exit_2_without_traceback(cli, tmp_path, args, expect):
    r = cli(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert expect in r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_bad_file_leaves_no_output(cli, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_kmh\n0,0\n1,5\n0.5,3\n")
    out = tmp_path / "run.csv"
    r = cli("simulate", "tv", "--cycle", bad, "--out", out)
    assert r.returncode == 2
    assert f"{bad}:4" in r.stderr and "time must increase" in r.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]


def test_unwritable_output_refused_before_work(cli, tmp_path):
    r = cli("simulate", "tv", "--cycle", "ccbc", "--out", tmp_path / "no_dir" / "run.csv")
    assert r.returncode == 2 and "does not exist" in r.stderr
    r = cli("simulate", "tv", "--cycle", "ccbc", "--out", tmp_path)
    assert r.returncode == 2 and "is a directory" in r.stderr


def test_usage_error_is_exit_2(cli):
    r = cli("simulate")
    assert r.returncode == 2


def test_cycles_simplify_command(cli, tmp_path):
    ref = reference_file("cycles", "china_city_bus_ccbc.csv")
    out = tmp_path / "ccbc.yaml"
    r = cli("cycles", "simplify", ref, "--out", out, "--name", "ccbc2", "--json")
    assert r.returncode == 0, r.stderr
    figures = json.loads(r.stdout)
    assert figures["max_deviation_kmh"] <= 0.5
    assert abs(figures["distance_error_pct"]) < 0.3
    r = cli("simulate", "tv", "--cycle", out, "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["cycle"] == "ccbc2"


HEV_KEYS = {"engine_fuel_l_per_100km", "equivalent_fuel_l_per_100km", "soc_initial", "soc_final",
            "battery_life_cycles", "battery_ah_eff_per_cycle", "regen_energy_kwh"}


def test_simulate_hev_json_and_series(cli, tmp_path):
    out = tmp_path / "hev.csv"
    r = cli("simulate", "hev", "--cycle", "ccbc", "--json", "--out", out)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert HEV_KEYS | SIM_KEYS <= set(data)
    assert abs(data["soc_final"] - data["soc_initial"]) <= 0.005
    with open(out) as fh:
        row = next(csv.DictReader(fh))
    for col in ("soc_start", "battery_current_a", "motor_generator_speed_rpm", "motor_generator_torque_nm", "engine_on"):
        assert col in row


def test_simulate_hhv_json(cli):
    r = cli("simulate", "hhv", "--cycle", "ccbc", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert {"pressure_initial_bar", "pressure_final_bar", "engine_fuel_l_per_100km",
            "equivalent_fuel_l_per_100km"} <= set(data)


def test_balance_flags_and_initial_soc(cli):
    r = cli("simulate", "hev", "--cycle", "ccbc", "--json", "--no-balance", "--initial-soc", "0.5")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["soc_initial"] == 0.5 and data["balance"] is None
    for args, expect in [(("--initial-soc", "1.5"), "outside the battery's window"),
                         (("--initial-pressure-bar", "200"), "use --initial-soc")]:
        r = cli("simulate", "hev", "--cycle", "ccbc", *args)
        assert r.returncode == 2 and expect in r.stderr and "Traceback" not in r.stderr
    r = cli("simulate", "tv", "--cycle", "ccbc", "--balance")
    assert r.returncode == 2 and "no storage" in r.stderr


@pytest.mark.parametrize("vehicle", ["tv", "hev", "hesv"])
def test_same_inputs_give_byte_identical_outputs(cli, tmp_path, vehicle):
    outs = []
    for k in range(2):
        csv_path = tmp_path / f"run{k}.csv"
        r = cli("simulate", vehicle, "--cycle", "ccbc", "--json", "--out", csv_path)
        assert r.returncode == 0, r.stderr
        outs.append((r.stdout, csv_path.read_bytes()))
    assert outs[0] == outs[1]


def test_compare_and_cost_give_byte_identical_outputs(cli, tmp_path):
    runs = []
    for k in range(2):
        table = tmp_path / f"table{k}.csv"
        folder = tmp_path / f"cost{k}"
        a = cli("compare", "--json", "--out", table)
        b = cli("cost", "--json", "--out", folder, "--results", "paper_table5")
        assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
        runs.append((a.stdout, table.read_bytes(), b.stdout,
                     {p.name: p.read_bytes() for p in sorted(folder.iterdir())}))
    assert runs[0] == runs[1]


def test_maps_lists_every_bundled_model_with_its_fit(cli):
    r = cli("maps", "--json")
    assert r.returncode == 0, r.stderr
    rows = {m["name"]: m for m in json.loads(r.stdout)["maps"]}
    assert {m["kind"] for m in rows.values()} == {"engine", "machine", "pump_motor"}
    e = rows["diesel_euro6_lotus_willans"]
    assert 0 < e["bsfc_error_pct_mean"] <= e["bsfc_error_pct_max"] and e["reference"]
    m = rows["machine_ac187_losses"]
    # issue 11's standard for the machine: at most 2 points mean and 5 points max
    assert m["efficiency_error_points_mean"] <= 2.0 and m["efficiency_error_points_max"] <= 5.0
    # the engines where the buses run them (issue 11): every engine has its CCBC figures and their region
    for e in (r for r in rows.values() if r["kind"] == "engine"):
        assert 0 < e["bsfc_error_pct_mean_ccbc"] <= e["bsfc_error_pct_max_ccbc"], e["name"]
        assert 0 < e["bsfc_error_pct_mean_ccbc_load_15pct_and_above"] <= e["bsfc_error_pct_max_ccbc_load_15pct_and_above"]
        assert abs(e["cycle_fuel_error_pct_ccbc"]) <= 2.0
        assert "CCBC" in e["ccbc_region"] and "tv, hhv, hev, hesv" in e["ccbc_region"]
    p = rows["pump_motor_pourmovahed_107cc"]
    assert 0 < p["efficiency_error_points_mean"] <= p["efficiency_error_points_max"] <= 1.0
    assert p["efficiency_error_points_mean_grid"] <= p["efficiency_error_points_max_grid"]
    assert p["formula_check_points_max"] < 1e-9
    assert "CCBC" in p["fit_region"] and "rpm" in p["grid_region"]
    assert p["alternative_set"] == "uw_madison_107cc"
    assert 0 < p["alternative_set_efficiency_difference_points_mean"] <= p["alternative_set_efficiency_difference_points_max"]
    assert p["alternative_set_hhv_ccbc_fuel_change_pct"] is not None
    text = cli("maps")
    assert text.returncode == 0 and "uw_madison_107cc" in text.stdout and "CCBC" in text.stdout
