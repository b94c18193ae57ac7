#!/usr/bin/env python3
"""Speed and memory of `hesbus sweep` (issue 14), printed as JSON.

- a 1 000-run TV sweep on the CCBC, the mass varied (target <= 10 s on 2 cores);
- a 200-run charge-balanced HEV sweep on the CCBC, mass and battery capacity
  varied (target <= 20 s);
- the peak resident memory of a 100 000-run TV sweep (target <= 300 MB: rows are
  streamed to results.csv, not held), sampled every 0.25 s: the sweep process's own
  peak and the peak of the sum over it and all its descendants (workers, forkserver);
- where dask.distributed is installed, the TV sweep again with --dask local (target:
  within 1.5 times the local pool's time; the rows are the same).

Usage: python benchmarks/bench_sweep.py [--workers N] [--memory-runs N] [--no-memory]
Times are whole `hesbus sweep` processes (interpreter start, workers' start included).

Measured (2 cores, 2 workers, commit after f3a3f8c): TV 1 000 runs 2.2 s (449 runs/s);
HEV 200 balanced runs 5.9 s; 100 000 TV runs in 294 s, peak memory 90 MB for the sweep
process and 211 MB for it, the forkserver and the two workers together.  With
dask.distributed 2026.11.0 installed (not a CI dependency), `--dask local` on the
1 000-run TV sweep: 3.89 s against the local pool's 2.81 s (medians of 3, 1.38 times),
rows byte-identical.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TV = """kind: sweep
vehicles: [tv]
cycles: [ccbc]
outputs: [fuel_l_per_100km, equivalent_fuel_l_per_100km]
parameters:
  chassis.mass_kg: {{from: 11000, to: {to}, step: {step}}}
"""
HEV = """kind: sweep
vehicles: [hev]
cycles: [ccbc]
parameters:
  chassis.mass_kg: {from: 12000, to: 19600, step: 400}
  components.battery.capacity_kwh: {from: 4, to: 40, step: 4}
outputs: [fuel_l_per_100km, equivalent_fuel_l_per_100km, battery_life_cycles]
"""


def sweep(text: str, workers: int | None, folder: Path, dask: str | None = None) -> dict:
    spec = folder / "spec.yaml"
    spec.write_text(text)
    out = folder / "out"
    cmd = [sys.executable, "-m", "hesbus_cli", "sweep", str(spec), "--out", str(out)]
    if workers:
        cmd += ["--workers", str(workers)]
    if dask:
        cmd += ["--dask", dask]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if r.returncode:
        raise SystemExit(r.stderr)
    rec = json.loads((out / "sweep.json").read_text())
    return {"seconds": round(wall, 2), "runs": rec["runs"], "ok": rec["ok"], "failed": rec["failed"],
            "runs_per_s": round(rec["runs"] / wall, 1)}


def memory(runs: int, workers: int | None, folder: Path) -> dict:
    # mass (up to 1 000 values) times the driven axle's load share (the rest)
    n_mass = min(runs, 1000)
    n_share = max(1, runs // n_mass)
    code = (
        "import json, os, sys, threading, time\n"
        "from hesbus_cli.analyses.sweep import run_sweep\n"
        "def tree_rss():\n"
        "    kids, rss = {}, {}\n"
        "    for d in os.listdir('/proc'):\n"
        "        if d.isdigit():\n"
        "            try:\n"
        "                f = open(f'/proc/{d}/stat').read().rsplit(')', 1)[1].split()\n"
        "            except OSError:\n"
        "                continue\n"
        "            kids.setdefault(int(f[1]), []).append(int(d)); rss[int(d)] = int(f[21]) * 4096\n"
        "    todo, seen = [os.getpid()], []\n"
        "    while todo:\n"
        "        p = todo.pop(); seen.append(p); todo += kids.get(p, [])\n"
        "    return rss.get(os.getpid(), 0), sum(rss.get(p, 0) for p in seen), len(seen)\n"
        "peak = [0, 0, 0]\n"
        "def sample():\n"
        "    while True:\n"
        "        own, total, n = tree_rss(); peak[0] = max(peak[0], own); peak[1] = max(peak[1], total)\n"
        "        peak[2] = max(peak[2], n); time.sleep(0.25)\n"
        "threading.Thread(target=sample, daemon=True).start()\n"
        f"t = time.perf_counter(); s = run_sweep(sys.argv[1], sys.argv[2], workers={workers!r})\n"
        "print(json.dumps({'runs': s['runs'], 'ok': s['ok'], 'seconds': time.perf_counter() - t,\n"
        "  'sweep_process_peak_mb': peak[0] / 2**20, 'all_processes_peak_mb': peak[1] / 2**20,\n"
        "  'processes': peak[2]}))\n")
    spec = folder / "big.yaml"
    spec.write_text(TV.format(to=11000 + 8 * (n_mass - 1), step=8)
                    + "  chassis.driven_axle_load_fraction: {from: 0.55, to: %r, step: 0.0001}\n"
                    % (0.55 + 0.0001 * (n_share - 1) + 0.00001))
    r = subprocess.run([sys.executable, "-c", code, str(spec), str(folder / "big")], capture_output=True,
                       text=True)
    if r.returncode:
        raise SystemExit(r.stderr)
    d = json.loads(r.stdout)
    return {k: round(v, 1) if isinstance(v, float) else v for k, v in d.items()}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--memory-runs", type=int, default=100_000)
    ap.add_argument("--no-memory", action="store_true")
    a = ap.parse_args()
    out = {"cores": os.cpu_count(), "workers": a.workers or os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "tv").mkdir(), (tmp / "hev").mkdir(), (tmp / "mem").mkdir()
        out["tv_1000_runs"] = sweep(TV.format(to=11000 + 999 * 8, step=8), a.workers, tmp / "tv")
        if importlib.util.find_spec("distributed") is not None:
            # the same sweep on a local Dask cluster (target: within 1.5 times the local pool)
            (tmp / "tv_dask").mkdir()
            d = out["tv_1000_runs_dask_local"] = sweep(TV.format(to=11000 + 999 * 8, step=8), a.workers,
                                                       tmp / "tv_dask", dask="local")
            d["ratio_to_local_pool"] = round(d["seconds"] / out["tv_1000_runs"]["seconds"], 2)
        else:
            out["tv_1000_runs_dask_local"] = "dask.distributed not installed (pip install 'hesbus[distributed]')"
        out["hev_200_balanced_runs"] = sweep(HEV, a.workers, tmp / "hev")
        if not a.no_memory:
            out[f"memory_{a.memory_runs}_runs"] = memory(a.memory_runs, a.workers, tmp / "mem")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
