"""The Python API (issue 14): the README's example runs, the command line gives what the
API gives, and --set on every command that loads buses (applied before validation)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hesbus_cli as hb
from hesbus_cli.errors import InputError, collecting_warnings

README = Path(__file__).resolve().parents[1] / "README.md"
BATTERY_20 = ("--set", "components.battery.capacity_kwh=20")


def readme_example() -> str:
    section = README.read_text().split("## Python API", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs_and_gives_what_the_command_line_gives(cli):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(readme_example(), "README.md", "exec"), {})
    lines = out.getvalue().splitlines()
    r = cli("simulate", "hev", "--cycle", "ccbc", *BATTERY_20, "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert float(lines[0]) == pytest.approx(doc["equivalent_fuel_l_per_100km"], rel=1e-12)
    assert float(lines[1]) == pytest.approx(doc["soc_final"], rel=1e-12)
    plain = json.loads(cli("simulate", "hev", "--cycle", "ccbc", "--json").stdout)
    assert doc["equivalent_fuel_l_per_100km"] != plain["equivalent_fuel_l_per_100km"]
    assert doc["set"] == {"components.battery.capacity_kwh": 20}
    assert len(lines) == 4


def test_simulate_summary_and_columns_are_the_json_and_the_csv(cli, tmp_path):
    run = hb.simulate("hhv", "ccbc")
    r = cli("simulate", "hhv", "--cycle", "ccbc", "--json", "--out", tmp_path / "run.csv")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    cli_only = {"hesbus_version", "inputs", "warnings"}
    assert set(doc) - cli_only == set(run.summary)
    assert doc["equivalent_fuel_l_per_100km"] == run.summary["equivalent_fuel_l_per_100km"]
    rows = list(csv.reader((tmp_path / "run.csv").open()))
    assert rows[0] == list(run.columns)
    assert all(isinstance(v, np.ndarray) and len(v) == len(rows) - 1 for v in run.columns.values())
    col = rows[0].index("pressure_end_bar")
    assert float(rows[-1][col]) == pytest.approx(run.columns["pressure_end_bar"][-1], rel=1e-5)
    assert run.result.fuel_kg == run.summary["fuel_kg"]


def test_performance_and_compare_are_the_commands(cli):
    perf = json.loads(cli("performance", "tv", "--set", "chassis.mass_kg=18000", "--json").stdout)
    api = hb.performance("tv", set={"chassis.mass_kg": 18000})
    assert {k: perf[k] for k in api} == api
    assert api["accel_0_40_s"] > hb.performance("tv")["accel_0_40_s"]
    doc = hb.compare(["tv", hb.load_vehicle("hev")], hb.load_cycle("ccbc"))
    assert [r["vehicle"] for r in doc["vehicles"]] == ["tv", "hev"]


def test_set_applies_to_each_bus_that_has_the_section(cli, tmp_path):
    r = cli("compare", "tv", "hev", *BATTERY_20, "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    hev = next(row for row in doc["vehicles"] if row["vehicle"] == "hev")
    assert hev["equivalent_fuel_l_per_100km"] == pytest.approx(
        hb.simulate("hev", "ccbc", set={"components.battery.capacity_kwh": 20}).summary[
            "equivalent_fuel_l_per_100km"], rel=1e-12)
    w = [x for x in doc["warnings"] if x["code"] == "set_not_applicable"]
    assert len(w) == 1 and "'tv'" in w[0]["message"] and w[0]["file"].endswith("tv.yaml")
    assert cli("compare", "tv", "hev", *BATTERY_20, "--strict").returncode == 2
    c = cli("cost", "tv", "hev", *BATTERY_20, "--json")
    assert c.returncode == 0 and "set_not_applicable" in c.stderr
    with collecting_warnings() as found:
        pairs = hb.load_vehicles(["tv", "hev"], set={"components.battery.capacity_kwh": 20})
    assert [w.code for w in found] == ["set_not_applicable"] and [n for n, _ in pairs] == ["tv", "hev"]


@pytest.mark.parametrize("args, expected", [
    (("simulate", "hev", "--cycle", "ccbc", "--set", "components.batery.capacity_kwh=20"),
     "closest: components.battery"),
    (("simulate", "hev", "--cycle", "ccbc", "--set", "chassis.mas_kg=18000"), "did you mean 'mass_kg'"),
    (("simulate", "hev", "--cycle", "ccbc", "--set", "chassis.mass_kg=heavy"), "chassis.mass_kg: Input should be"),
    (("simulate", "hev", "--cycle", "ccbc", "--set", "strategy.machine_first_below_kmh=[1]"),
     "strategy.machine_first_below_kmh"),
    (("performance", "tv", "hesv", "--set", "chasis.mass_kg=1"), "closest: chassis"),
    (("compare", "tv", "hev", "--set", "components.batery.capacity_kwh=20"), "closest: components.battery"),
    (("cost", "tv", "hev", "--set", "chassis.mass_kg=heavy"), "chassis.mass_kg"),
    (("performance", "tv", "--set", "components.battery.capacity_kwh=20"), "no key 'battery'"),
    (("simulate", "tv", "--cycle", "ccbc", "--set", "chassis.mass_kg"), "expected PATH=VALUE"),
])
def test_a_bad_set_exits_2_naming_the_path(cli, args, expected):
    r = cli(*args)
    assert r.returncode == 2, r.stderr
    assert expected in r.stderr and "Traceback" not in r.stderr


def test_set_changes_what_the_file_would(cli):
    run = hb.simulate("hev", "ccbc", set={"strategy.machine_first_below_kmh": 20})
    assert run.summary["vehicle"] == "hev"
    with pytest.raises(InputError, match="mass_kg"):
        hb.load_vehicle("tv", set={"chassis.mass_kg": "heavy"})
    with pytest.raises(InputError, match="loaded bus"):
        hb.load_vehicle(hb.load_vehicle("tv"), set={"chassis.mass_kg": 1})


def test_importing_the_package_stays_light():
    code = "import sys, hesbus_cli; hesbus_cli.__version__; print(sorted(sys.modules))"
    mods = {m.split(".")[0] for m in json.loads(subprocess.run(
        [sys.executable, "-c", code.replace("print(", "import json; print(json.dumps(")+ ")"],
        capture_output=True, text=True, check=True).stdout)}
    assert not mods & {"numpy", "pydantic", "yaml", "typer"}, mods
    assert "simulate" in dir(hb) and hb.simulate is hb.api.simulate
