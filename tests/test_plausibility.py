"""Plausibility warnings (issue 15): inputs that are possible but unlikely for a city
bus, and results that should not be trusted blindly, on stderr and in every JSON
document; --strict turns them into exit 2 with nothing written; bundled files warn of
nothing.  And a file with several mistakes reports them all in one run."""

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hesbus_cli import bundled
from hesbus_cli.errors import WARNING_CODES, InputError, collecting_warnings

TV = (bundled.folder("vehicles") / "tv.yaml").read_text()


def tv_file(tmp_path, name="bus.yaml", **subs):
    """The bundled TV with lines replaced (regex -> text, in the order given)."""
    text = TV
    for pattern, repl in subs.values():
        text, n = re.subn(pattern, repl, text, flags=re.M)
        assert n, pattern
    path = tmp_path / name
    path.write_text(text)
    return path


LIGHT = {"mass": (r"^  mass_kg: 15500 .*$", "  mass_kg: 15.5")}
NO_ACK = {"ack": (r"^acknowledged:.*\n  accessory_power_zero: .*\n", "")}


def codes(doc) -> list:
    return [w["code"] for w in doc["warnings"]]


def load_warnings(path):
    from hesbus_cli.loader.vehicle_files import read_vehicle
    with collecting_warnings() as found:
        read_vehicle(path)
    return found


# --- bundled files warn of nothing -----------------------------------------------------

@pytest.mark.parametrize("name", bundled.names("vehicles"))
def test_every_bundled_vehicle_gives_no_warning(name):
    from hesbus_cli.loader.vehicle_files import load_vehicle
    with collecting_warnings() as found:
        load_vehicle(name)
    assert found == []


def test_every_bundled_cycle_gives_no_warning():
    from hesbus_cli.io.cycle_files import load_cycle
    with collecting_warnings() as found:
        for name in bundled.names("cycles"):
            load_cycle(name)
    assert found == []


def test_the_paper_buses_on_the_ccbc_give_no_warning(cli):
    r = cli("compare", "--json", "--strict")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["warnings"] == [] and "warning" not in r.stderr


# --- every --json document carries its warnings --------------------------------------

@pytest.mark.parametrize("args", [
    ("simulate", "tv", "--cycle", "ccbc"),
    ("performance", "tv"),
    ("performance", "tv", "hev"),
    ("cost", "--results", "paper_table5"),
    ("check", "tv"),
])
def test_json_documents_have_an_empty_warnings_list(cli, args):
    r = cli(*args, "--json", "--strict")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["warnings"] == []


# --- each warning ----------------------------------------------------------------------

def test_mass_out_of_range(cli, tmp_path):
    """The motivating case: mass_kg 15.5 (tonnes meant) ran and printed 7.47 L/100 km."""
    path = tv_file(tmp_path, **LIGHT)
    r = cli("simulate", path, "--cycle", "ccbc", "--json")
    assert r.returncode == 0, r.stderr
    w = json.loads(r.stdout)["warnings"]
    assert [x["code"] for x in w] == ["mass_out_of_range"]
    line = path.read_text().splitlines().index("  mass_kg: 15.5") + 1
    assert w[0]["path"] == "chassis.mass_kg" and w[0]["line"] == line and w[0]["file"] == str(path)
    assert "15.5 kg" in w[0]["message"] and "3-40 t" in w[0]["message"]
    assert "hesbus: warning:" in r.stderr and "[mass_out_of_range]" in r.stderr
    for kg in ("3000", "40000"):       # the range's ends are a bus
        assert load_warnings(tv_file(tmp_path, mass=(r"^  mass_kg: 15500 .*$", f"  mass_kg: {kg}"))) == []
    assert [w.code for w in load_warnings(tv_file(tmp_path, mass=(r"^  mass_kg: 15500 .*$",
                                                                   "  mass_kg: 45000")))] == ["mass_out_of_range"]


def test_acknowledged_mass_is_silent(tmp_path):
    path = tv_file(tmp_path, **LIGHT, ack=(r"^acknowledged:.*$",
                                           "acknowledged:\n  mass_out_of_range: a scale model on a rolling road"))
    assert load_warnings(path) == []


def test_check_strict_refuses_the_light_bus(cli, tmp_path):
    path = tv_file(tmp_path, **LIGHT)
    assert cli("check", path, "--json").returncode == 0
    r = cli("check", path, "--json", "--strict")
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr
    assert "--strict" in r.stderr and "mass_out_of_range" in r.stderr


def test_accessory_power_zero(tmp_path):
    found = load_warnings(tv_file(tmp_path, **NO_ACK))
    assert [(w.code, w.where) for w in found] == [("accessory_power_zero", "chassis.accessory_power_kw")]
    assert "5-15 kW" in found[0].message
    # a bus that draws its accessories is not warned, acknowledged or not
    assert load_warnings(tv_file(tmp_path, **NO_ACK, acc=(r"^  accessory_power_kw: 0.0 .*$",
                                                          "  accessory_power_kw: 8"))) == []


def test_acknowledgement_needs_a_known_code_and_a_reason(cli, tmp_path):
    for ack in ("  speed_not_followed: it is fine", "  accessory_power_zero: ''"):
        path = tv_file(tmp_path, **NO_ACK, add=(r"^components:$", "acknowledged:\n" + ack + "\ncomponents:"))
        r = cli("check", path)
        assert r.returncode == 2 and "acknowledged" in r.stderr, r.stderr


def test_default_applied_names_the_field_and_the_value(cli, tmp_path):
    path = tv_file(tmp_path, drop=(r"^    start_fuel_g: .*\n", ""), drop2=(r"^    time_constant_s: 0.3 .*\n", ""))
    r = cli("check", path, "--json")
    assert r.returncode == 0, r.stderr
    w = json.loads(r.stdout)["warnings"]
    assert {(x["code"], x["path"]) for x in w} == {
        ("default_applied", "components.engine.start_fuel_g"),
        ("default_applied", "components.engine.time_constant_s")}
    assert all("the default 0 is used" in x["message"] for x in w)
    engine_line = path.read_text().splitlines().index("  engine:") + 1
    assert all(x["line"] == engine_line for x in w)     # the engine's line


def test_no_default_warning_for_constants_of_nature(tmp_path):
    assert load_warnings(tv_file(tmp_path, drop=(r"^  gravity_m_per_s2: .*\n", ""))) == []


def test_cycle_step_long(cli, tmp_path):
    """A logger's 61 s dropout is taken as one long deceleration: say so."""
    rows = [(t, min(30.0, 3.0 * t)) for t in range(0, 40)] + [(101, 0.0), (102, 0.0)]
    path = tmp_path / "dropout.csv"
    path.write_text("time_s,speed_kmh\n" + "".join(f"{t},{v}\n" for t, v in rows))
    r = cli("simulate", "tv", "--cycle", path, "--json")
    assert r.returncode == 0, r.stderr
    w = json.loads(r.stdout)["warnings"]
    assert [x["code"] for x in w] == ["cycle_step_long"]
    assert w[0]["line"] == 42 and w[0]["path"] == "time_s" and "62 s" in w[0]["message"]
    # a trace logged every 10 s with one 12 s step, or every 1 s with one 8 s step, is not warned
    from hesbus_cli.io.cycle_files import read_cycle_csv
    for times in ([0, 10, 20, 32, 42, 52], [0, 1, 2, 10, 11, 12]):
        p = tmp_path / "ok.csv"
        p.write_text("time_s,speed_kmh\n" + "".join(f"{t},10\n" for t in times))
        with collecting_warnings() as found:
            read_cycle_csv(p)
        assert found == [], times


def test_speed_not_followed_on_a_grade(cli, tmp_path):
    """A bus that misses the trace by several km/h on a grade says so."""
    path = tmp_path / "hill.csv"
    rows = [(t, min(50.0, 2.0 * t), 12.0) for t in range(0, 80)]
    path.write_text("time_s,speed_kmh,grade_pct\n" + "".join(f"{t},{v},{g}\n" for t, v, g in rows))
    r = cli("simulate", "tv", "--cycle", path, "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["max_speed_error_kmh"] > 1
    w = [x for x in doc["warnings"] if x["code"] == "speed_not_followed"]
    assert len(w) == 1 and w[0]["path"] == "max_speed_error_kmh"
    assert f"{doc['max_speed_error_kmh']:.2f} km/h" in w[0]["message"]


def fake_run(kind, start, end, powertrain="parallel_hybrid", error_kmh=0.0):
    trace = SimpleNamespace(name=kind, kind=kind, level=np.array([start, end]))
    speed = np.array([0.0, 10.0])
    return SimpleNamespace(vehicle="bus", cycle="c", powertrain=powertrain, time_s=np.array([0.0, 1.0]),
                           target_speed=speed, achieved_speed=speed - np.array([0, error_kmh / 3.6]),
                           speed_error_kmh=np.array([0.0, error_kmh]), storages={kind: trace})


@pytest.mark.parametrize("run,warned", [
    (fake_run("battery", 0.6, 0.605), False),           # a balanced run (tolerance 0.005)
    (fake_run("battery", 0.6, 0.589), True),
    (fake_run("battery", 0.9, 0.7, "battery_electric"), False),   # a BEV's figures are its battery's change
    (fake_run("accumulator", 274e5, 273.1e5), False),  # the cyclic steady state's 1 bar
    (fake_run("accumulator", 300e5, 273e5), True),
])
def test_storage_end_differs_thresholds(run, warned):
    from hesbus_cli.analyses.plausibility import result_warnings
    with collecting_warnings() as found:
        result_warnings(run)
    assert [w.code for w in found] == (["storage_end_differs"] if warned else [])


@pytest.mark.parametrize("error,warned", [(0.99, False), (1.01, True)])
def test_speed_error_threshold(error, warned):
    from hesbus_cli.analyses.plausibility import result_warnings
    with collecting_warnings() as found:
        result_warnings(fake_run("battery", 0.6, 0.6, error_kmh=error))
    assert [w.code for w in found] == (["speed_not_followed"] if warned else [])


def test_storage_end_differs_on_a_single_pass(cli):
    r = cli("simulate", "hhv", "--cycle", "ccbc", "--initial-pressure-bar", "300", "--json")
    assert r.returncode == 0, r.stderr
    w = [x for x in json.loads(r.stdout)["warnings"] if x["code"] == "storage_end_differs"]
    assert len(w) == 1 and w[0]["path"] == "pressure_final_bar" and "300.0 bar" in w[0]["message"]


def test_warning_codes_are_stable_snake_case():
    assert WARNING_CODES == ("mass_out_of_range", "accessory_power_zero", "default_applied",
                             "cycle_step_long", "speed_not_followed", "storage_end_differs",
                             "balance_not_reached", "set_not_applicable", "strategy_not_available")
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    for code in WARNING_CODES:
        assert re.fullmatch(r"[a-z]+(_[a-z]+)*", code) and f"`{code}`" in readme


# --- --strict: exit 2, nothing written ---------------------------------------------------

@pytest.mark.parametrize("command", ["simulate", "performance", "compare", "cost"])
def test_strict_exits_2_and_writes_nothing(cli, tmp_path, command):
    bus = tv_file(tmp_path / "..", name=f"light_{command}.yaml", **LIGHT)
    out = tmp_path / ("out" if command == "cost" else "out.csv")
    args = {"simulate": ("simulate", bus, "--cycle", "ccbc"), "performance": ("performance", bus),
            "compare": ("compare", bus), "cost": ("cost", bus)}[command]
    r = cli(*args, "--json", "--out", out, "--strict", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stdout == "" and "Traceback" not in r.stderr and "mass_out_of_range" in r.stderr
    assert list(tmp_path.iterdir()) == []
    r = cli(*args, "--json", "--out", out, cwd=tmp_path)      # without --strict: a warning, a result
    assert r.returncode == 0, r.stderr
    assert "mass_out_of_range" in codes(json.loads(r.stdout)) and out.exists()


def test_results_file_carries_its_warnings_into_cost(cli, tmp_path):
    bus = tv_file(tmp_path, **LIGHT)
    r = cli("compare", bus, "--json")
    assert r.returncode == 0, r.stderr
    results = tmp_path / "results.json"
    results.write_text(r.stdout)
    r = cli("cost", "--results", results, "--json")
    assert r.returncode == 0, r.stderr
    assert "mass_out_of_range" in codes(json.loads(r.stdout))
    assert cli("cost", "--results", results, "--strict").returncode == 2


# --- errors, all at once -------------------------------------------------------------------

def test_several_mistakes_across_sections_in_one_run(tmp_path):
    hev = (bundled.folder("vehicles") / "hev.yaml").read_text()
    hev = re.sub(r"^  mass_kg: 15500 ", "  mass_kg: -1 ", hev, flags=re.M)
    hev = re.sub(r"^    radius_m: 0.51", "    radius_m: 9", hev, flags=re.M)
    hev = re.sub(r"^  regeneration_min_speed_kmh: 5", "  regeneration_min_speed_kmh: -5", hev, flags=re.M)
    path = tmp_path / "hev.yaml"
    path.write_text(hev)
    from hesbus_cli.loader.vehicle_files import read_vehicle
    with pytest.raises(InputError) as exc:
        read_vehicle(path)
    text = str(exc.value)
    assert "3 mistakes" in text
    for key in ("chassis.mass_kg", "components.wheels.radius_m", "strategy.regeneration_min_speed_kmh"):
        assert key in text
    lines = [int(m) for m in re.findall(r"hev\.yaml:(\d+):", text)]
    assert lines == sorted(lines) and len(lines) == 3


def test_at_most_20_mistakes_are_listed(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("time_s,speed_kmh\n" + "".join(f"{t},-1\n" for t in range(50)))
    from hesbus_cli.io.cycle_files import read_cycle_csv
    with pytest.raises(InputError) as exc:
        read_cycle_csv(path)
    text = str(exc.value)
    assert text.count("must be a finite number") == 20 and "more" in text
