"""`hesbus reproduce`: every table and figure of the paper, and `simulate --plot`."""

import csv
import io
import json

import pytest

FILES = ["cost_map.csv", "engine_sensitivity.csv", "eq15.csv", "fig12_soc.png", "fig13_engine_points.png", "fig14_bsfc_distribution.png",
         "fig15_cost_regions.png", "fig15_cost_regions_paper_table5.png", "report.md", "speed_trace.png",
         "table3.csv", "table3_profile.csv", "table5.csv"]


def _not_blank(path):
    image = pytest.importorskip("matplotlib.image")
    px = image.imread(path)[..., :3]
    assert px.std() > 0.05, path
    background = px[0, 0]
    assert (abs(px - background).sum(axis=-1) > 0.05).mean() > 0.02, path


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    from conftest import run_cli
    out = tmp_path_factory.mktemp("repro") / "paper"
    r = run_cli("reproduce", "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout)


def test_every_table_and_figure_is_written(reproduction):
    out, doc = reproduction
    assert sorted(p.name for p in out.iterdir()) == FILES
    assert sorted(doc["files"]) == FILES
    for name in FILES:
        if name.endswith(".png"):
            _not_blank(out / name)


def test_table3_gives_the_forward_method_beside(reproduction):
    """The forward method's Table 3 (issue 13) for every bus, the HESV's too."""
    out, doc = reproduction
    t3 = {(r["vehicle"], r["quantity"]): r for r in doc["table3"]}
    for bus in ("tv", "hhv", "hev"):
        fwd = t3[(bus, "max grade at 15 km/h [%]")]
        assert fwd["hesbus_forward"] == pytest.approx(fwd["hesbus"], rel=1e-6)     # the same steady physics
        launch = t3[(bus, "0-40 km/h [s]")]
        assert 0.85 < launch["hesbus_forward"] / launch["hesbus"] < 1.1
    hesv = t3[("hesv", "max grade at 15 km/h [%]")]
    assert hesv["hesbus_forward"] == pytest.approx(hesv["hesbus"], rel=1e-6)
    launch = t3[("hesv", "0-40 km/h [s]")]
    assert 1.0 < launch["hesbus_forward"] / launch["hesbus"] < 1.12
    rows = list(csv.DictReader(io.StringIO((out / "table3.csv").read_text())))
    assert "hesbus_forward" in rows[0]
    assert "hesbus forward" in (out / "report.md").read_text()


def test_tables_hold_the_papers_values_beside_hesbus(reproduction):
    out, doc = reproduction
    t3 = {(r["vehicle"], r["quantity"]): r for r in doc["table3"]}
    assert t3[("hesv", "0-40 km/h [s]")]["paper"] == 5.69
    assert t3[("tv", "top speed [km/h]")]["hesbus"] == pytest.approx(96.76, abs=0.01)
    t5 = {(r["vehicle"], r["quantity"]): r for r in doc["table5"]}
    assert t5[("hev", "battery life [cycles]")]["paper"] == 22591
    r = t5[("hesv", "equivalent fuel [L/100 km]")]
    assert r["difference_pct"] == pytest.approx(100 * (r["hesbus"] - 21.9) / 21.9)
    rows = list(csv.DictReader(io.StringIO((out / "table5.csv").read_text())))
    assert len(rows) == len(doc["table5"])
    for row, js in zip(rows, doc["table5"]):
        assert float(row["hesbus"]) == pytest.approx(js["hesbus"], rel=1e-5)
    eq = {r["vehicle"]: r for r in doc["eq15"]}
    assert round(eq["hhv"]["from_paper_table5_c"], 2) == 8.98
    assert round(eq["hesv"]["from_paper_table5_c"], 2) == 7.83
    report = (out / "report.md").read_text()
    for heading in ("## Table 3", "## Table 5", "## Eq. (15)", "## Fig. 14", "## Why hesbus differs"):
        assert heading in report


def test_simulate_plot(cli, tmp_path):
    png = tmp_path / "run.png"
    r = cli("simulate", "hesv", "--cycle", "ccbc", "--plot", png, "--json")
    assert r.returncode == 0, r.stderr
    _not_blank(png)
    assert [p.name for p in tmp_path.iterdir()] == ["run.png"]
    bad = cli("simulate", "tv", "--cycle", "ccbc", "--plot", tmp_path / "run.pdf")
    assert bad.returncode == 2 and "PNG" in bad.stderr


def test_engine_sensitivity_shows_both_models(reproduction):
    out, doc = reproduction
    import csv
    with open(out / "engine_sensitivity.csv") as fh:
        rows = list(csv.DictReader(fh))
    models = {r["engine_model"] for r in rows}
    assert models == {"diesel_euro6_lotus_willans", "diesel_cat3126e_willans"}
    tv = {r["engine_model"]: float(r["hesbus"]) for r in rows
          if r["vehicle"] == "tv" and r["quantity"] == "engine fuel [L/100 km]"}
    # the 1999-2003 engine burns some 25-35 % more than the Euro VI one on the same bus
    assert 1.2 < tv["diesel_cat3126e_willans"] / tv["diesel_euro6_lotus_willans"] < 1.4
    assert "Engine-model sensitivity" in (out / "report.md").read_text()


def test_claims_are_checked_with_numbers(reproduction):
    out, doc = reproduction
    claims = {c["claim"]: c for c in doc["claims"]}
    assert len(claims) == 7 and all(isinstance(c["holds"], bool) and c["values"] for c in claims.values())
    dod = claims["the depth of discharge stays below 10 % for the HEV and the HESV"]
    assert set(dod["values"]) == {"hev", "hesv"} and dod["holds"] == all(v < 10 for v in dod["values"].values())
    idle = claims["Fig. 14's no-load time equals simulate's engine idle plus fuel-cut time"]
    # where they differ, the note accounts for the difference with fuelled engine braking
    for bus, v in idle["values"].items():
        gap = v["no_load_s"] - v["engine_idle_s_plus_fuel_cut_s"]
        assert gap == pytest.approx(float(idle["note"].split(f"{bus} ")[1].split(" s")[0]), abs=1.0), bus
    assert "## Claims" in (out / "report.md").read_text()


def test_launch_against_grade_is_measured(reproduction):
    """Table 3's HEV and HHV launch times need larger machines than their own grades imply."""
    out, doc = reproduction
    ex = doc["explanations"]
    for bus in ("hev", "hhv"):
        la = ex[f"{bus}_launch_against_grade"]
        # the rated machine meets the grade within 5 % but not the launch time
        assert abs(la["max_grade_15kmh_pct"] - la["paper_max_grade_15kmh_pct"]) < 0.05 * la["paper_max_grade_15kmh_pct"]
        assert la["accel_0_40_s"] > 1.05 * la["paper_accel_0_40_s"]
        # the scaled machine launches in the paper's time and then climbs well above the paper's grade
        assert la["scale_for_paper_accel"] > 1.2
        assert la["accel_0_40_s_at_scale"] == pytest.approx(la["paper_accel_0_40_s"], abs=0.05)
        assert la["max_torque_nm_for_paper_accel"] == pytest.approx(la["scale_for_paper_accel"] * la["rated_max_torque_nm"])
        assert la["max_grade_15kmh_pct_for_paper_accel"] > 1.1 * la["paper_max_grade_15kmh_pct"]
    t3p = {(r["vehicle"], r["quantity"]): r for r in doc["table3_profile"]}
    assert ex["hev_launch_against_grade"]["accel_0_40_s"] == pytest.approx(
        t3p[("hev", "0-40 km/h [s]")]["hesbus_with_profile"])


def _closer(case, default, paper):
    return abs(case - paper) < abs(default - paper)


def test_fuel_gaps_have_measured_causes(reproduction):
    out, doc = reproduction
    ex = doc["explanations"]
    t5 = {(r["vehicle"], r["quantity"]): r for r in doc["table5"]}
    hf = ex["hesv_fuel"]
    d, cases = hf["default"], hf["cases"]
    assert d["equivalent_fuel_l_per_100km"] == pytest.approx(t5[("hesv", "equivalent fuel [L/100 km]")]["hesbus"])
    assert d["fuel_economy_improvement_pct"] == pytest.approx(t5[("hesv", "fuel economy improvement [%]")]["hesbus"])
    paper = hf["paper"]
    # the engine model moves the absolute fuel towards (past) the paper; the accumulator's start the improvement
    for key in ("engine_fuel_l_per_100km", "equivalent_fuel_l_per_100km"):
        assert _closer(cases["cat_engine"][key], d[key], paper[key])
    acc = cases["accumulator_from_file_initial_pressure"]
    assert _closer(acc["fuel_economy_improvement_pct"], d["fuel_economy_improvement_pct"],
                   paper["fuel_economy_improvement_pct"])
    assert acc["pressure_initial_bar"] < acc["pressure_final_bar"] and acc["accumulator_energy_change_kwh"] > 0
    assert d["pressure_initial_bar"] == pytest.approx(d["pressure_final_bar"], abs=1.0)
    tv = hf["tv_fuel_l_per_100km"]
    assert acc["fuel_economy_improvement_pct"] == pytest.approx(100 * (1 - acc["equivalent_fuel_l_per_100km"] / tv))
    assert hf["engine_starts"] > 0 and hf["engine_start_fuel_l_per_100km"] > 0

    hh = ex["hhv_fuel"]
    d, cases, paper = hh["default"], hh["cases"], hh["paper"]["engine_fuel_l_per_100km"]
    assert d["engine_fuel_l_per_100km"] == pytest.approx(t5[("hhv", "engine fuel [L/100 km]")]["hesbus"])
    assert _closer(cases["accumulator_full_at_p_h"]["engine_fuel_l_per_100km"], d["engine_fuel_l_per_100km"], paper)
    assert cases["accumulator_full_at_p_h"]["accumulator_energy_change_kwh"] < 0
    assert not _closer(cases["cat_engine"]["engine_fuel_l_per_100km"], d["engine_fuel_l_per_100km"], paper)
    # delta = 1 takes the HHV below the paper and the TV further from its own
    assert cases["profile"]["engine_fuel_l_per_100km"] < paper < d["engine_fuel_l_per_100km"]
    assert hh["tv_engine_fuel_with_profile_l_per_100km"] < tv < hh["paper_tv_engine_fuel_l_per_100km"]
    report = (out / "report.md").read_text()
    for text in ("HEV 0–40 km/h against its own grade", "HHV 0–40 km/h against its own grade", "- HESV fuel",
                 "- HHV engine fuel", "- HEV battery life", "- HESV battery life"):
        assert text in report


def test_battery_life_gaps_have_measured_throughput(reproduction):
    out, doc = reproduction
    ex = doc["explanations"]
    t5 = {(r["vehicle"], r["quantity"]): r for r in doc["table5"]}
    for bus in ("hev", "hesv"):
        bt = ex[f"{bus}_battery_throughput"]
        constant = 20000 * 3600 * bt["capacity_ah"] / 2.3           # Eq. (8)
        assert bt["eq8_constant_cycles_as"] == pytest.approx(constant)
        assert bt["ah_eff_as_per_cycle"] * bt["battery_life_cycles"] == pytest.approx(constant)
        assert bt["paper_ah_eff_as_per_cycle"] * bt["paper_battery_life_cycles"] == pytest.approx(constant)
        assert bt["battery_life_cycles"] == pytest.approx(t5[(bus, "battery life [cycles]")]["hesbus"])
        assert bt["paper_battery_life_cycles"] == t5[(bus, "battery life [cycles]")]["paper"]
        # Eq. (6)'s severity factor is at least 1
        assert bt["ah_eff_as_per_cycle"] >= bt["ah_throughput_as_per_cycle"] > 0
        assert bt["paper_mean_abs_c_rate"] / bt["mean_abs_c_rate"] == pytest.approx(
            bt["paper_ah_eff_as_per_cycle"] / bt["ah_eff_as_per_cycle"])
        assert 0.1 < bt["mean_abs_c_rate"] < 10 and 0 < bt["depth_of_discharge"] < 0.6
    hesv_capacity = ex["hesv_battery_throughput"]["capacity_ah"]
    assert ex["hev_battery_throughput"]["capacity_ah"] == pytest.approx(2 * hesv_capacity)   # the halved battery
    hb = ex["hev_battery"]
    paper = hb["paper"]["battery_life_cycles"]
    for name, case in hb["cases"].items():
        assert _closer(case["battery_life_cycles"], hb["default"]["battery_life_cycles"], paper), name
        assert abs(case["soc_change"]) <= 0.005 + 1e-9, name                      # still charge balanced
    hf = ex["hesv_fuel"]
    one = hf["cases"]["single_pass"]
    # the single pass meets the paper's life only with a net discharge far beyond the paper's own
    assert one["battery_life_cycles"] == pytest.approx(hf["paper"]["battery_life_cycles"], rel=0.05)
    assert one["soc_change"] < 5 * hf["paper_soc_change"] < 0
    assert hf["cases"]["battery_10_kwh"]["battery_life_cycles"] > 2 * hf["default"]["battery_life_cycles"]
    assert _closer(hf["cases"]["accumulator_from_file_initial_pressure"]["battery_life_cycles"],
                   hf["default"]["battery_life_cycles"], hf["paper"]["battery_life_cycles"])
