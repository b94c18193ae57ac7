"""Provenance and consistent outputs (issue 15): the version and the files behind every
JSON document, one policy for a hybrid that cannot be charge balanced, tables that do
not cut what a user types back, and messages that name the way out."""

import hashlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

import hesbus_cli
from hesbus_cli import bundled

# a cycle on which the bundled HESV's strategy cannot sustain its charge (the HEV's can)
UNBALANCEABLE = "cbd_bus_sae_j1376"


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_version(cli):
    r = cli("--version")
    assert r.returncode == 0 and r.stdout == f"hesbus {hesbus_cli.__version__}\n"


def test_simulate_json_names_the_version_and_every_file_read(cli):
    r = cli("simulate", "hev", "--cycle", "ccbc", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["hesbus_version"] == hesbus_cli.__version__
    files = {Path(i["path"]): i for i in doc["inputs"]}
    # the command's own copy of the bundled files (the source tree's or an installed one's:
    # a test run can import both), named by folder and file, with the bytes it read
    by_name = {(p.parent.name, p.name): i for p, i in files.items()}
    assert by_name[("vehicles", "hev.yaml")]["role"] == "vehicle"
    assert by_name[("cycles", "china_city_bus_ccbc.yaml")]["role"] == "cycle"
    assert by_name[("vehicles", "hev.yaml")]["sha256"] == sha256(bundled.folder("vehicles") / "hev.yaml")
    maps = [p for p, i in files.items() if i["role"] == "map"]
    assert len(maps) >= 2 and all(p.parent.name == "maps" for p in maps)
    for path, item in files.items():
        assert path.is_absolute() and item["sha256"] == sha256(path)
    assert len(doc["inputs"]) == len(files)          # each file once


def test_every_json_document_carries_its_provenance(cli, tmp_path):
    profile = tmp_path / "p.yaml"
    profile.write_bytes((bundled.folder("profiles") / "paper_idealised.yaml").read_bytes())
    runs = {
        "performance": cli("performance", "tv", "--profile", profile, "--json"),
        "check": cli("check", "hhv", "--json"),
        "cycles": cli("cycles", "--json"),
        "cost": cli("cost", "--results", "paper_table5", "--json"),
    }
    for name, r in runs.items():
        assert r.returncode == 0, (name, r.stderr)
        doc = json.loads(r.stdout)
        assert isinstance(doc, dict) and doc["hesbus_version"] == hesbus_cli.__version__, name
        assert doc["inputs"], name
    roles = {i["role"] for i in json.loads(runs["cost"].stdout)["inputs"]}
    assert {"cost", "results", "vehicle"} <= roles
    prof = [i for i in json.loads(runs["performance"].stdout)["inputs"] if i["role"] == "profile"]
    assert prof == [{"role": "profile", "what": "profile", "path": str(profile.resolve()), "sha256": sha256(profile)}]
    assert len(json.loads(runs["cycles"].stdout)["cycles"]) == len(bundled.names("cycles"))


def test_a_compare_document_with_its_provenance_is_read_back_by_cost(cli, tmp_path):
    r = cli("compare", "tv", "hev", "--json")
    assert r.returncode == 0, r.stderr
    results = tmp_path / "table5.json"
    results.write_text(r.stdout)
    c = cli("cost", "--results", results, "--json")
    assert c.returncode == 0, c.stderr
    assert {"path": str(results.resolve()), "sha256": sha256(results)}.items() <= \
        next(i for i in json.loads(c.stdout)["inputs"] if i["role"] == "results").items()


def test_one_balance_policy_in_simulate_compare_and_cost(cli):
    """A hybrid that cannot be balanced: every command gives its single pass, marked
    ``balanced: false``, with a warning naming the ways out, and exits 0."""
    sim = cli("simulate", "hesv", "--cycle", UNBALANCEABLE, "--json")
    cmp_ = cli("compare", "--cycle", UNBALANCEABLE, "--json")
    cost = cli("cost", "--cycle", UNBALANCEABLE, "--json")
    for r in (sim, cmp_, cost):
        assert r.returncode == 0, r.stderr
        assert "hesbus: warning: hesv" in r.stderr and "--no-balance" in r.stderr
        warnings = json.loads(r.stdout)["warnings"]
        # one for the bus that could not be balanced (a storage ending away from its start
        # warns too, with by how much)
        bal = [w for w in warnings if w["code"] == "balance_not_reached"]
        assert len(bal) == 1 and {w["code"] for w in warnings} <= {"balance_not_reached", "storage_end_differs"}
        w = bal[0]
        assert w["path"] == "hesv.strategy.balance"
        for way_out in ("--no-balance", "widen the ranges", "another strategy"):
            assert way_out in w["message"]
    s = json.loads(sim.stdout)
    assert s["balanced"] is False and "could not be balanced" in s["balance_note"] and s["balance"] is None
    rows = {v["vehicle"]: v for v in json.loads(cmp_.stdout)["vehicles"]}
    assert rows["hesv"]["balanced"] is False and rows["hev"]["balanced"] is True
    # the single pass is the same run in each command
    assert rows["hesv"]["equivalent_fuel_l_per_100km"] == pytest.approx(s["equivalent_fuel_l_per_100km"], rel=1e-12)
    assert json.loads(cost.stdout)["not_balanced"] == ["hesv"]
    ok = json.loads(cli("simulate", "hev", "--cycle", UNBALANCEABLE, "--json").stdout)
    assert ok["balanced"] is True and "balance_not_reached" not in {w["code"] for w in ok["warnings"]}
    plain = json.loads(cli("simulate", "hesv", "--cycle", UNBALANCEABLE, "--json", "--no-balance").stdout)
    assert "balanced" not in plain and "balance_not_reached" not in {w["code"] for w in plain["warnings"]}


def test_cycles_of_a_users_own_files(cli, tmp_path):
    trace = tmp_path / "route.csv"
    trace.write_text("time_s,speed_kmh\n0,0\n10,36\n20,36\n30,0\n40,0\n")
    r = cli("cycles", trace, "ccbc", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    rows = {c["cycle"]: c for c in doc["cycles"]}
    assert set(rows) == {"route", "ccbc"}
    assert rows["route"]["duration_s"] == 40 and rows["route"]["distance_km"] == pytest.approx(0.2)
    assert str(trace.resolve()) in [i["path"] for i in doc["inputs"]]
    text = cli("cycles", trace)
    assert text.returncode == 0 and "route" in text.stdout
    simplify = cli("cycles", "simplify", trace, "--out", tmp_path / "route.yaml")
    assert simplify.returncode == 0, simplify.stderr


def test_a_semicolon_separated_cycle_gets_a_message_about_the_separator(cli, tmp_path):
    trace = tmp_path / "route.csv"
    trace.write_text("time_s;speed_kmh\n0;0\n10;36,5\n")
    for args in (("cycles", trace), ("simulate", "tv", "--cycle", trace)):
        r = cli(*args)
        assert r.returncode == 2 and "separated by semicolons" in r.stderr and "','" in r.stderr, r.stderr
        assert "unit" not in r.stderr


def test_a_cost_file_without_the_engines_rating_says_how_to_add_it(cli, tmp_path):
    text = (bundled.folder("costs") / "paper_2019.yaml").read_text()
    start = text.index("engine_prices:")
    end = text.index("battery_cell_price")
    costs = tmp_path / "costs.yaml"
    costs.write_text(text[:start] + "engine_prices:\n  - {rated_power_kw: 100, price_usd: 3000}\n"
                     "  - {rated_power_kw: 120, price_usd: 3500}\n" + text[end:])
    r = cli("cost", "--results", "paper_table5", "--costs", costs)
    assert r.returncode == 2, r.stderr
    assert "paper_2019.yaml" in r.stderr and "--costs" in r.stderr and "copy" in r.stderr


def narrow(*args, columns=60):
    env = {**os.environ, "COLUMNS": str(columns)}
    return subprocess.run([sys.executable, "-m", "hesbus_cli", *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=120)


def test_narrow_tables_and_help_do_not_cut_what_a_user_types_back():
    r = narrow("cycles")
    assert r.returncode == 0
    for name in bundled.names("cycles"):
        assert name in r.stdout, name
    m = narrow("maps")
    for name in ("machine_ac187_losses", "pump_motor_pourmovahed_107cc", "diesel_euro6_lotus_willans"):
        assert name in m.stdout, name
    h = narrow("simulate", "--help", columns=50)
    for option in ("--initial-pressure-bar", "--balance", "--no-balance", "--profile"):
        assert option in h.stdout, option
    c = narrow("compare", "tv", "hev", columns=80)
    assert c.returncode == 0 and "machine_first_below_kmh" in c.stdout, c.stdout
    assert "…" not in r.stdout + m.stdout + h.stdout + c.stdout


def test_console_eq15_prints_equations_as_the_report():
    from rich.console import Console

    from hesbus_cli.cli import render

    rep = SimpleNamespace(table3=[], table5=[], eq15=[{
        "vehicle": "hesv", "paper_a_x": 2.22, "paper_b_y": 1.5, "paper_c": 28.54,
        "from_paper_table5_a_x": 2.2, "from_paper_table5_b_y": 1.48, "from_paper_table5_c": 28.0,
        "hesbus_a_x": 2.21, "hesbus_b_y": 0.0, "hesbus_c": -3.5}])
    saved, out = render.console, io.StringIO()
    render.console = Console(file=out, width=160)
    try:
        render.reproduction_tables(rep, [])
    finally:
        render.console = saved
    text = out.getvalue()
    assert "2.22x + 1.5y + 28.54" in text and "2.21x - 3.50" in text


def modules_imported(tmp_path, *args) -> set:
    """The top-level packages a command imports, run as ``hesbus ARGS`` in a fresh process."""
    listing = tmp_path / "modules.txt"
    code = ("import sys\nsys.argv = ['hesbus', *sys.argv[2:]]\nfrom hesbus_cli.cli.app import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            f"open({str(listing)!r}, 'w').write('\\n'.join(sorted(sys.modules)))\n")
    r = subprocess.run([sys.executable, "-c", code, "--", *map(str, args)], capture_output=True, text=True,
                       timeout=120)
    assert listing.exists(), r.stderr
    return {m.split(".")[0] for m in listing.read_text().split()}


def test_a_fast_start_imports_only_what_the_command_needs(tmp_path):
    """Start-up (issue 15): `hesbus --help` imports neither numpy, pydantic nor rich;
    `hesbus simulate --json` no figures (matplotlib), no tables (rich) and no scipy."""
    help_ = modules_imported(tmp_path, "--help")
    assert not help_ & {"numpy", "pydantic", "rich", "matplotlib", "scipy", "yaml"}, help_
    sim = modules_imported(tmp_path, "simulate", "tv", "--cycle", "ccbc", "--json")
    assert "numpy" in sim and not sim & {"matplotlib", "rich", "scipy", "PIL"}, sim
