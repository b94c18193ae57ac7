"""hesbus sweep (issue 14): designs, rows, failures, workers, kill and resume, Dask."""

from __future__ import annotations

import csv
import importlib.util
import json
import re
import os
import signal
import subprocess
import sys
import time

import pytest

from hesbus_cli.analyses.sweep import SEED, design_points, run_sweep
from hesbus_cli.errors import InputError
from hesbus_cli.io.sweep_files import load_sweep


def write(tmp_path, text, name="sweep.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def rows(out):
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


MIXED = """kind: sweep
vehicles: [tv, hev]
cycles: [ccbc]
parameters:
  chassis.mass_kg: [-5, 13000, 16000]
  components.battery.capacity_kwh: [5, 10]
outputs: [fuel_l_per_100km, equivalent_fuel_l_per_100km, battery_life_cycles]
"""


def test_rows_failures_and_skipped_parameters(tmp_path):
    spec = write(tmp_path, MIXED)
    s = run_sweep(spec, tmp_path / "out", workers=1)
    r = rows(tmp_path / "out")
    # tv: the battery parameter skipped, its 3 masses once each; hev: 3 x 2
    assert s["runs"] == len(r) == 9
    assert [x["run"] for x in r] == [str(i) for i in range(9)]
    tv = [x for x in r if x["vehicle"] == "tv"]
    assert len(tv) == 3 and all(x["skipped"] == "components.battery.capacity_kwh" for x in tv)
    assert all(x["components.battery.capacity_kwh"] == "" for x in tv)
    # a failing combination is a row with its error, and the sweep goes on
    bad = [x for x in r if x["chassis.mass_kg"] == "-5"]
    assert len(bad) == 3 and all(x["status"] == "failed" and "mass_kg" in x["error"] for x in bad)
    assert all(x["fuel_l_per_100km"] == "" for x in bad)
    good = [x for x in r if x["status"] == "ok"]
    assert len(good) == 6 and all(x["error"] == "" and float(x["fuel_l_per_100km"]) > 0 for x in good)
    assert s["failed"] == 3 and s["ok"] == 6
    rec = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert rec["hesbus_version"] and rec["runs"] == 9 and rec["failed"] == 3 and rec["complete"]
    assert rec["skipped_parameters"] == {"tv": ["components.battery.capacity_kwh"]}
    assert rec["spec"]["vehicles"] == ["tv", "hev"]


def test_one_worker_and_two_give_identical_rows(tmp_path):
    spec = write(tmp_path, MIXED.replace("[5, 10]", "[5, 10, 15]"))
    run_sweep(spec, tmp_path / "one", workers=1)
    run_sweep(spec, tmp_path / "two", workers=2)

    def rows(folder):
        # a bundled file's path in an error names where this process found the package (the
        # source tree or an installed copy: a test run can have both), not a difference of rows
        return re.sub(r"\S*/(vehicles/\w+\.yaml)", r"\1", (folder / "results.csv").read_text())
    assert rows(tmp_path / "one") == rows(tmp_path / "two")
    assert "vehicles/hev.yaml:" in rows(tmp_path / "one")


KILLED = """kind: sweep
vehicles: [tv]
cycles: [ccbc, manhattan_bus]
parameters:
  chassis.mass_kg: {from: 12000, to: 19000, step: 25}
"""


def test_killed_and_resumed_gives_every_row_once(tmp_path):
    spec = write(tmp_path, KILLED)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "hesbus_cli", "sweep", str(spec), "--out", str(out),
                             "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    results = out / "results.csv"
    deadline = time.time() + 60
    while time.time() < deadline and not (results.exists() and results.stat().st_size > 4000):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = rows(out)
    total = len(load_sweep(spec).values("chassis.mass_kg")) * 2
    assert 0 < len(partial) < total
    # a write cut in the middle of a line: dropped on resume
    with open(results, "a") as f:
        f.write("99999,abc,tv,cc")
    s = run_sweep(spec, out, workers=2, resume=True)
    assert s["resumed"] == len(partial) and s["ran"] == total - len(partial)
    r = rows(out)
    assert sorted(int(x["run"]) for x in r) == list(range(total))
    assert len({x["run_id"] for x in r}) == total
    run_sweep(spec, tmp_path / "whole", workers=1)
    assert results.read_bytes() == (tmp_path / "whole" / "results.csv").read_bytes()


def test_cli_summary_refusals_and_resume(tmp_path, cli):
    spec = write(tmp_path, MIXED)
    out = tmp_path / "out"
    r = cli("sweep", spec, "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "9 runs: 6 ok, 3 failed" in r.stdout and "skipped" in r.stdout
    assert "\x1b" not in r.stdout                      # no progress bar off a terminal
    r = cli("sweep", spec, "--out", out)
    assert r.returncode == 2 and "--resume" in r.stderr
    r = cli("sweep", spec, "--out", out, "--resume")
    assert r.returncode == 0 and "9 from before, 0 run now" in r.stdout
    # a parameter no vehicle has: exit 2 with the file, its line and the key path
    bad = write(tmp_path, MIXED.replace("components.battery", "components.nothing"), "bad.yaml")
    r = cli("sweep", bad, "--out", tmp_path / "o2")
    assert r.returncode == 2 and "bad.yaml:6: parameters.components.nothing.capacity_kwh" in r.stderr
    # the spec validated like every other file
    bad = write(tmp_path, MIXED.replace("design", "x").replace("outputs:", "design: sobol\noutputs:"), "b3.yaml")
    r = cli("sweep", bad, "--out", tmp_path / "o3")
    assert r.returncode == 2 and "b3.yaml" in r.stderr and "samples" in r.stderr


@pytest.mark.skipif(importlib.util.find_spec("dask") is not None, reason="dask is installed here")
def test_dask_missing_says_how_to_install(tmp_path, cli):
    r = cli("sweep", write(tmp_path, MIXED), "--out", tmp_path / "out", "--dask", "local")
    assert r.returncode == 2 and "pip install 'hesbus[distributed]'" in r.stderr


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="dask.distributed is not installed (pip install 'hesbus[distributed]')")
def test_dask_gives_the_same_rows(tmp_path):
    spec = write(tmp_path, MIXED)
    run_sweep(spec, tmp_path / "one", workers=1)
    run_sweep(spec, tmp_path / "dask", dask="local")
    assert (tmp_path / "one" / "results.csv").read_bytes() == (tmp_path / "dask" / "results.csv").read_bytes()


@pytest.mark.parametrize("design", ["sobol", "latin_hypercube"])
def test_sampled_designs_are_seeded_and_within_bounds(tmp_path, design):
    spec = load_sweep(write(tmp_path, f"""kind: sweep
vehicles: [tv]
cycles: [ccbc]
parameters:
  chassis.mass_kg: {{from: 12000, to: 19000, step: 1000}}
  chassis.frontal_area_m2: [6, 8]
design: {design}
samples: 20
"""))
    a, b = design_points(spec), design_points(spec)
    assert a == b and len(a) == 20 and SEED == 14
    assert all(12000 <= p["chassis.mass_kg"] <= 19000 and 6 <= p["chassis.frontal_area_m2"] <= 8 for p in a)


def test_one_at_a_time_starts_from_the_files(tmp_path):
    spec = load_sweep(write(tmp_path, """kind: sweep
vehicles: [tv]
cycles: [ccbc]
parameters:
  chassis.mass_kg: [12000, 14000]
  chassis.frontal_area_m2: [6]
design: one_at_a_time
"""))
    assert design_points(spec) == [{}, {"chassis.mass_kg": 12000}, {"chassis.mass_kg": 14000},
                                   {"chassis.frontal_area_m2": 6}]


def test_another_sweeps_folder_is_not_resumed(tmp_path):
    spec = write(tmp_path, MIXED)
    run_sweep(spec, tmp_path / "out", workers=1)
    other = write(tmp_path, MIXED.replace("16000", "17000"), "other.yaml")
    with pytest.raises(InputError, match="another sweep file"):
        run_sweep(other, tmp_path / "out", workers=1, resume=True)


def test_a_hybrid_that_cannot_be_balanced_is_a_failed_row(tmp_path):
    spec = write(tmp_path, "kind: sweep\nvehicles: [hesv]\ncycles: [cbd_bus_sae_j1376]\n")
    s = run_sweep(spec, tmp_path / "out", workers=1)
    (r,) = rows(tmp_path / "out")
    assert s["failed"] == 1 and r["status"] == "failed"
    assert r["error"].startswith("charge balance not reached") and "--no-balance" in r["error"]
