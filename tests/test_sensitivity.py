"""hesbus sensitivity (issue 14): one value at a time, sorted by effect, CSV and tornado chart."""

from __future__ import annotations

import csv
import json

import pytest

import hesbus_cli as hb
from hesbus_cli.analyses.sensitivity import parse_varies
from hesbus_cli.errors import InputError
from hesbus_cli.figures.plots import sensitivity_figure

TV_VARY = ["chassis.accessory_power_kw=0:1", "chassis.mass_kg=12000:19000"]


@pytest.fixture(scope="module")
def tv_doc():
    return hb.sensitivity("tv", "ccbc", TV_VARY)


def test_heavier_tv_burns_more_and_accelerates_slower(tv_doc):
    mass = next(p for p in tv_doc["parameters"] if p["path"] == "chassis.mass_kg")
    assert mass["file_value"] == 15500
    r = mass["results"]
    assert r["fuel"]["at_low"] < tv_doc["baseline"]["fuel"] < r["fuel"]["at_high"]
    assert r["accel_0_40_s"]["at_low"] < tv_doc["baseline"]["accel_0_40_s"] < r["accel_0_40_s"]["at_high"]
    assert r["max_grade_15kmh_pct"]["at_low"] > r["max_grade_15kmh_pct"]["at_high"]
    assert r["fuel"]["change_low_pct"] < 0 < r["fuel"]["change_high_pct"]
    assert r["fuel"]["effect_pct"] == max(abs(r["fuel"]["change_low_pct"]), abs(r["fuel"]["change_high_pct"]))


def test_tv_table_is_sorted_by_effect_mass_before_accessories(tv_doc):
    assert tv_doc["fuel_output"] == "fuel_l_per_100km"
    assert tv_doc["outputs"] == ["fuel", "accel_0_40_s", "max_grade_15kmh_pct"]   # no battery
    assert [p["path"] for p in tv_doc["parameters"]] == ["chassis.mass_kg", "chassis.accessory_power_kw"]
    effects = [p["results"]["fuel"]["effect_pct"] for p in tv_doc["parameters"]]
    assert effects == sorted(effects, reverse=True)
    acc = tv_doc["parameters"][1]["results"]["fuel"]
    assert acc["change_low_pct"] == pytest.approx(0.0) and acc["change_high_pct"] > 0   # 0 kW is the file's


def test_sort_by_another_output():
    doc = hb.sensitivity("hev", "ccbc", {"components.battery.capacity_kwh": (5, 30),
                                         "chassis.mass_kg": (14000, 19000)}, sort="battery_life_cycles")
    assert doc["fuel_output"] == "equivalent_fuel_l_per_100km"
    assert "battery_life_cycles" in doc["outputs"]
    assert doc["parameters"][0]["path"] == "components.battery.capacity_kwh"
    life = doc["parameters"][0]["results"]["battery_life_cycles"]
    assert life["at_low"] < life["at_high"]
    assert doc["baseline_balanced"] is True
    with pytest.raises(InputError, match="--sort"):
        hb.sensitivity("hev", "ccbc", ["chassis.mass_kg=14000:19000"], sort="speed")


def test_bev_fuel_is_electricity():
    doc = hb.sensitivity("bev", "ccbc", ["chassis.mass_kg=14000:19000"])
    assert doc["fuel_output"] == "electricity_kwh_per_100km"
    assert doc["baseline_balanced"] is None


@pytest.mark.parametrize("item", ["chassis.mass_kg", "chassis.mass_kg=12000", "chassis.mass_kg=:1",
                                  "=1:2", "chassis..mass_kg=1:2"])
def test_vary_syntax(item):
    with pytest.raises(InputError, match="--vary"):
        parse_varies([item])


def test_refused_value_names_the_path():
    with pytest.raises(InputError, match=r"--vary chassis.mass_kg=-5:19000: LOW -5 is refused"):
        hb.sensitivity("tv", "ccbc", ["chassis.mass_kg=-5:19000"])


def test_figure_one_panel_per_output(tv_doc):
    import matplotlib.pyplot as plt

    fig = sensitivity_figure(tv_doc)
    try:
        visible = [ax for ax in fig.axes if ax.get_visible()]
        assert len(visible) == 3
        assert "TV" in fig._suptitle.get_text() and "ccbc" in fig._suptitle.get_text()
    finally:
        plt.close(fig)


def test_cli_writes_csv_and_png_and_json(cli, tmp_path):
    out = tmp_path / "sens"
    args = ["sensitivity", "tv", "--cycle", "ccbc", *sum((["--vary", v] for v in TV_VARY), []), "--out", out]
    r = cli(*args)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[3].startswith("chassis.mass_kg")       # sorted: mass first
    with open(out / "sensitivity.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [row["parameter"] for row in rows][:3] == ["chassis.mass_kg"] * 3
    assert rows[0]["output"] == "fuel_l_per_100km" and float(rows[0]["change_high_pct"]) > 0
    assert (out / "sensitivity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = cli(*args[:-2], "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {"vehicle", "cycle", "fuel_output", "outputs", "sort", "baseline", "parameters",
            "hesbus_version", "inputs", "warnings"} <= set(doc)
    assert set(doc["parameters"][0]) >= {"path", "file_value", "low", "high", "results",
                                         "balanced_low", "balanced_high"}


@pytest.mark.parametrize("vary, words", [("chassis.mas_kg=1:2", "mass_kg"),
                                         ("chassis.mass_kg=-5:19000", "chassis.mass_kg")])
def test_cli_bad_vary_exits_2_and_writes_nothing(cli, tmp_path, vary, words):
    out = tmp_path / "sens"
    r = cli("sensitivity", "tv", "--cycle", "ccbc", "--vary", vary, "--out", out)
    assert r.returncode == 2
    assert words in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_cli_strict_refuses_a_warning_and_writes_nothing(cli, tmp_path):
    out = tmp_path / "sens"
    # 19 t: the TV misses the trace by more than 1 km/h (speed_not_followed)
    r = cli("sensitivity", "tv", "--cycle", "ccbc", "--vary", "chassis.mass_kg=12000:19000", "--out", out, "--strict")
    assert r.returncode == 2, r.stderr
    assert not out.exists()
