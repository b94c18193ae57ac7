#!/usr/bin/env python3
"""Measure the bundled map models where the buses use them, and write the figures
into the map files (issue 11's standard: fit errors against the reference data).

Engines (``maps/diesel_euro6_lotus_willans.yaml``, ``maps/diesel_cat3126e_willans.yaml``):
the BSFC error (= relative fuel-flow error at the same speed and torque) of the
model against its reference map (``../shared/data/maps``, PROVENANCE.md §2) over
the CCBC operating points of the four paper buses (tv, hhv, hev, hesv) fitted with
that engine (the bundled buses have the Euro VI model; the Cat 3126E goes in by the
override ``components.engine.model``).  A point is one CCBC step with the engine on
and positive brake power; the model's fuel there is the engine model's own fuel
rate (no start fuel), the reference's the map read bilinearly at the point scaled
back to the map (speed / s_n, torque / s_t) times s_n·s_t, as the scaled model
does.  Points off the map's grid are counted and left out.  Given per bus and
pooled over the four: points, mean absolute error weighted by the reference fuel
(× step length), the largest, and the cycle fuel error (model fuel over reference
fuel summed over the points, signed).  Written as ``fit.ccbc_operating_points``.

Pump/motor (``maps/pump_motor_pourmovahed_107cc.yaml``): no measured map is
public, so the reference is the published coefficient set
(``hydraulic_pm_107cc_pourmovahed1992_loss_coefficients.csv``, manufacturer_107cc)
with the model of PROVENANCE.md §4, evaluated here independently of
``hesbus_cli.components.hydraulic``.  The source evaluates a unit of another size
by multiplying the 107 cm³/rev unit's ideal flow, torque and every loss by the
size factor D/107; hesbus keeps the coefficients and puts the unit's own
displacement into the formulas, which is the same for every loss term linear in
d but not for the hydrodynamic torque loss (d^(5/3)) or turbulent slip (d^(2/3)).
So two figures, both in efficiency points (100 × |η_hesbus − η_ref|), for the
HHV's 135 and the HESV's 67.5 cm³/rev units:

* ``efficiency_error_points``: against the source's evaluation (size factor);
* ``formula_check_at_unit_displacement``: against the same formulas at the unit's
  own displacement (what hesbus means to compute: ~0 when it is exact);

each over a grid (displacement fraction 0.2-1.0, 300-3600 rpm, 50-350 bar,
motoring and pumping; points where the reference unit delivers nothing are left
out) and over the HHV's and HESV's CCBC pump/motor operating points (steps with
torque ≠ 0 and speed > 0; the pressure is the gas pressure at the step's start
seen through the accumulator's port loss, the displacement fraction the model's
own for that torque).  Model uncertainty: how far the other published set
(uw_madison_107cc) moves the efficiency at the same CCBC points (same speed,
torque and pressure, each set its own displacement fraction), and the HHV's
CCBC fuel with that set (a temporary model file, by override).

The block each file gets sits between two marker comments at the end of its
``fit:`` section; re-running replaces just that block, so the rest of the file
(the coefficients) stays byte-identical.  ``tools/fit_engine_willans.py`` rewrites
an engine file whole: re-run this after it.  ``tests/test_engine_cycle_region.py``
and ``tests/test_pump_motor_reference.py`` recompute the figures and hold the
files to them.

Usage:  python tools/measure_cycle_region.py [--data ../shared/data] [--maps-dir maps] [--dry-run]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RPM = math.pi / 30
BUSES = ("tv", "hhv", "hev", "hesv")
PM_BUSES = ("hhv", "hesv")
ENGINE_MAPS = {   # model name -> the reference fuel map (speed_rpm, torque_nm, fuel_g_per_s on a full grid)
    "diesel_euro6_lotus_willans": "engine_lotus_tumftm_diesel_euro6_2231nm_bsfc.csv",
    "diesel_cat3126e_willans": "engine_advisor_fc_ci205_cat3126e_205kw_fuel.csv",
}
FIT_MIN_LOAD = 0.15   # tools/fit_engine_willans.py's floor: below it the Cat map is a fill, not data
PUMP_MODEL = "pump_motor_pourmovahed_107cc"
PUMP_CSV = "hydraulic_pm_107cc_pourmovahed1992_loss_coefficients.csv"
BUNDLED_SET, ALTERNATIVE_SET = "manufacturer_107cc", "uw_madison_107cc"
GRID = {"displacement_fraction": [0.2, 0.4, 0.6, 0.8, 1.0],
        "speed_rpm": list(range(300, 3601, 300)),
        "pressure_bar": list(range(50, 351, 50))}
BEGIN = "  # -- begin: written by tools/measure_cycle_region.py from ../shared/data; re-run it, do not edit --"
END = "  # -- end of tools/measure_cycle_region.py's block --"


# ---- engines ---------------------------------------------------------------------------------

def reference_fuel_map(path: Path):
    """Bilinear interpolant of a full-grid fuel map: (rpm, N·m) -> g/s, NaN off the grid."""
    from scipy.interpolate import RegularGridInterpolator
    d = np.genfromtxt(path, delimiter=",", names=True)
    ns, ts = np.unique(d["speed_rpm"]), np.unique(d["torque_nm"])
    grid = np.full((len(ns), len(ts)), np.nan)
    grid[np.searchsorted(ns, d["speed_rpm"]), np.searchsorted(ts, d["torque_nm"])] = d["fuel_g_per_s"]
    if np.isnan(grid).any():
        raise ValueError(f"{path}: not a full speed x torque grid")
    return RegularGridInterpolator((ns, ts), grid, bounds_error=False, fill_value=np.nan)


def engine_points(bus: str, engine: str):
    """(model fuel kg/s, reference fuel kg/s or NaN off the map, step length s) at the bus's
    CCBC operating points with ``engine`` fitted."""
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run
    g = load_vehicle(bus, overrides={"components.engine.model": engine})
    m = g.engine_component().model
    if m.base.name != engine:
        raise RuntimeError(f"{bus}: the override gave {m.base.name}, not {engine}")
    s = run(g, load_cycle("ccbc")).series
    on = (s["engine_speed"] * s["engine_torque"] > 0) & s["engine_on"]
    w, t, dt = s["engine_speed"][on], s["engine_torque"][on], s["dt"][on]
    return m, w, t, dt


def _engine_stats(model, ref, dt) -> dict:
    inside = ~np.isnan(ref)
    mod, ref, dt = model[inside], ref[inside], dt[inside]
    rel = np.abs(mod / ref - 1) * 100
    weight = ref * dt
    return {"points": int(inside.sum()), "off_map": int((~inside).sum()),
            "mean_abs_pct": round(float(np.sum(rel * weight) / np.sum(weight)), 2),
            "max_abs_pct": round(float(rel.max()), 2),
            "cycle_fuel_error_pct": round(float((np.sum(mod * dt) / np.sum(weight) - 1) * 100), 2)}


def engine_ccbc_region(engine: str, data: Path) -> dict:
    """Per bus and pooled: {bus or 'pooled': {points, off_map, mean_abs_pct, max_abs_pct, cycle_fuel_error_pct}}."""
    interp = reference_fuel_map(data / "maps" / ENGINE_MAPS[engine])
    out, pooled = {}, []
    for bus in BUSES:
        m, w, t, dt = engine_points(bus, engine)
        ref = interp(np.c_[w / m.s_n / RPM, t / m.s_t]) * m.s_n * m.s_t / 1000.0   # kg/s at the bus's rating
        model = m.fuel_rate(w, t)
        out[bus] = _engine_stats(model, ref, dt)
        pooled.append((model, ref, dt, t >= FIT_MIN_LOAD * m.max_torque(w)))
    model, ref, dt, loaded = (np.concatenate(c) for c in zip(*pooled))
    out["pooled"] = _engine_stats(model, ref, dt)
    out["pooled_load_15pct_and_above"] = _engine_stats(model[loaded], ref[loaded], dt[loaded])
    return out


def engine_block(figures: dict) -> str:
    lines = [
        "  # Issue 11's standard where the buses run: BSFC (= relative fuel-flow) error of this model vs its",
        "  # reference map scaled alike (speed / s_n, torque / s_t, fuel x s_n*s_t), over the CCBC steps with the",
        "  # engine on and positive brake power of the tv, hhv, hev and hesv fitted with this engine; mean",
        "  # weighted by the reference fuel x step length; cycle_fuel_error_pct = model / reference fuel summed",
        "  # over the points, signed; off_map = points outside the reference grid, left out;",
        "  # pooled_load_15pct_and_above: the pooled points at 15 % of the model's full load and above (the fit's floor).",
        "  ccbc_operating_points:",
        f"    buses: [{', '.join(BUSES)}]",
        "    weighting: reference fuel x step length",
    ]
    lines += [f"    {k}: {_flow(v)}" for k, v in figures.items()]
    return "\n".join(lines)


# ---- pump/motor ------------------------------------------------------------------------------

def published_sets(path: Path) -> tuple[dict, dict]:
    """({set name: {D, d, Cf, Ch, Cv, Cs, Cst}}, {mu, B, rho}) from the coefficients CSV."""
    sets, fluid = {}, {}
    with open(path, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            target = fluid if row["parameter_set"] == "fluid" else sets.setdefault(row["parameter_set"], {})
            target[row["parameter"]] = float(row["value"])
    return sets, fluid


def reference_efficiency(c: dict, fluid: dict, unit_cm3: float, x, w, dp, motoring, size_factor: bool):
    """Total efficiency of PROVENANCE.md §4's model (numpy, independent of hesbus): a unit of
    ``unit_cm3`` either as the source scales it (the 107 cm3/rev unit's flows and torques, ideal
    and lost, times D/107) or with its own displacement in the formulas; 0 where it delivers nothing."""
    mu, bulk, rho = fluid["mu"], fluid["B"], fluid["rho"]
    if size_factor:
        d, k = c["d"], unit_cm3 / c["D"]
    else:
        d, k = unit_cm3 * 1e-6 / (2 * math.pi), 1.0
    x, w, dp, motoring = (np.asarray(a, dtype=float) for a in (x, w, dp, motoring))
    qi, ti = k * x * d * w, k * x * d * dp
    ql = k * (np.abs(c["Cs"] * d * dp / mu) + np.abs(x * d * w * dp / bulk)
              + np.abs(c["Cst"] * d ** (2 / 3) * np.sqrt(2 * dp / rho)))
    tl = k * (np.abs(c["Cv"] * mu * d * w) + np.abs(c["Cf"] * d * dp) + np.abs(c["Ch"] * x * rho * d ** (5 / 3) * w ** 2 / 2))
    mot = motoring.astype(bool)
    q, t = np.where(mot, qi + ql, qi - ql), np.where(mot, ti - tl, ti + tl)
    with np.errstate(divide="ignore", invalid="ignore"):
        vol = np.where(np.abs(q) >= np.abs(qi), qi / q, q / qi)
        mech = np.where(np.abs(t) >= np.abs(ti), ti / t, t / ti)
    return np.maximum(np.nan_to_num(vol * mech), 0.0)


def _pm_of(graph):
    pm = graph.components["pump_motor"]
    return pm, graph.components[pm.storage]


def pump_ccbc_points(bus: str):
    """(pump/motor, x, w, t, dp, motoring) at the bus's CCBC steps with the unit working."""
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run
    g = load_vehicle(bus)
    pm, acc = _pm_of(g)
    r = run(g, load_cycle("ccbc"))
    w, t = r.machines["pump_motor"]
    p = r.storages[acc.name].level[:-1]
    on = (t != 0) & (w > 0)
    w, t, p = w[on], t[on], p[on]
    motoring = t > 0
    dp = np.where(motoring, p * acc.port_factor, p / acc.port_factor) - pm.reservoir_pressure
    x = np.array([pm.operate(wi, ti, di)[0] for wi, ti, di in zip(w, t, dp)])
    return pm, x, w, t, dp, motoring


def _hesbus_efficiency(pm, x, w, dp, motoring):
    return np.array([pm.efficiency(*a) for a in zip(x, w, dp, motoring)])


def _figure(v: float) -> float:
    """Three decimals, or two significant figures below 0.001 (an exact check shows as ~1e-14, not 0)."""
    return round(v, 3) if abs(v) >= 1e-3 else float(f"{v:.2g}")


def _points(diff) -> dict:
    d = np.abs(diff) * 100
    return {"points": int(d.size), "mean_abs": _figure(float(d.mean())), "max_abs": _figure(float(d.max()))}


def _with_set(pm, c: dict, fluid: dict):
    losses = dataclasses.replace(pm.losses, name=ALTERNATIVE_SET, cf=c["Cf"], ch=c["Ch"], cv=c["Cv"],
                                 cs=c["Cs"], cst=c["Cst"], mu=fluid["mu"], bulk=fluid["B"], rho=fluid["rho"])
    return dataclasses.replace(pm, losses=losses)


def pump_motor_figures(data: Path, fuel: bool = True) -> dict:
    """The pump/motor block's figures (see the module docstring); ``fuel=False`` skips the
    HHV's CCBC runs with the alternative set."""
    sets, fluid = published_sets(data / "maps" / PUMP_CSV)
    ref, alt = sets[BUNDLED_SET], sets[ALTERNATIVE_SET]
    xg, ng, pg, mg = np.meshgrid(GRID["displacement_fraction"], GRID["speed_rpm"], GRID["pressure_bar"],
                                 [True, False], indexing="ij")
    xg, wg, dpg, mg = xg.ravel(), ng.ravel() * RPM, pg.ravel() * 1e5, mg.ravel()
    err = {"grid": {"sized": [], "own": []}, "ccbc": {"sized": [], "own": []}}
    alt_diff, alt_beyond = [], 0
    for bus in PM_BUSES:
        pm, x, w, t, dp, mot = pump_ccbc_points(bus)
        unit = pm.displacement_m3_per_rad * 2 * math.pi * 1e6
        for where, (xs, ws, dps, ms) in (("grid", (xg, wg, dpg, mg)), ("ccbc", (x, w, dp, mot))):
            model = _hesbus_efficiency(pm, xs, ws, dps, ms)
            for how, sized in (("sized", True), ("own", False)):
                eta = reference_efficiency(ref, fluid, unit, xs, ws, dps, ms, sized)
                keep = eta > 0 if where == "grid" else np.ones(eta.size, bool)
                err[where][how].append(model[keep] - eta[keep])
        other = _with_set(pm, alt, fluid)
        x_alt = np.array([other.operate(*a)[0] for a in zip(w, t, dp)])
        alt_beyond += int(np.sum(x_alt > 1 + 1e-9))
        alt_diff.append(_hesbus_efficiency(other, x_alt, w, dp, mot) - _hesbus_efficiency(pm, x, w, dp, mot))
    cat = {where: {how: np.concatenate(v) for how, v in d.items()} for where, d in err.items()}
    out = {
        "efficiency_error_points": {"grid": _points(cat["grid"]["sized"]), "ccbc": _points(cat["ccbc"]["sized"])},
        "formula_check_at_unit_displacement": {"grid": _points(cat["grid"]["own"]),
                                               "ccbc": _points(cat["ccbc"]["own"])},
        "alternative_set": {"set": ALTERNATIVE_SET, "ccbc": _points(np.concatenate(alt_diff))},
    }
    alt_ccbc = out["alternative_set"]["ccbc"]
    alt_ccbc["mean_signed"] = _figure(float(np.mean(np.concatenate(alt_diff)) * 100))
    alt_ccbc["beyond_full_displacement"] = alt_beyond
    if fuel:
        out["alternative_set"].update(hhv_ccbc_fuel(data))
    return out


def hhv_ccbc_fuel(data: Path) -> dict:
    """The HHV's CCBC fuel [kg] with the bundled coefficients and with the alternative set
    (a temporary copy of the model file, by override; the bundled file is untouched)."""
    from hesbus_cli import bundled
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run
    sets, _ = published_sets(data / "maps" / PUMP_CSV)
    alt = sets[ALTERNATIVE_SET]
    names = {"coulomb_friction": "Cf", "hydrodynamic": "Ch", "viscous": "Cv", "laminar_slip": "Cs",
             "turbulent_slip": "Cst"}
    lines = []
    for line in (bundled.folder("maps") / f"{PUMP_MODEL}.yaml").read_text(encoding="utf-8").splitlines():
        key = line.strip().split(":")[0]
        lines.append(f"  {key}: {alt[names[key]]!r}" if key in names and line.startswith("  ") else line)
    cycle = load_cycle("ccbc")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{PUMP_MODEL}_{ALTERNATIVE_SET}.yaml"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        alt_kg = run(load_vehicle("hhv", overrides={"components.pump_motor.model": str(path)}), cycle).fuel_kg
    base_kg = run(load_vehicle("hhv"), cycle).fuel_kg
    return {"hhv_ccbc_fuel_kg": round(float(base_kg), 4), "hhv_ccbc_fuel_kg_with_set": round(float(alt_kg), 4),
            "hhv_ccbc_fuel_change_pct": round(float((alt_kg / base_kg - 1) * 100), 2)}


def pump_block(f: dict) -> str:
    g = GRID
    grid = (f"displacement fraction {g['displacement_fraction']}, {g['speed_rpm'][0]}-{g['speed_rpm'][-1]} rpm "
            f"every {g['speed_rpm'][1] - g['speed_rpm'][0]}, {g['pressure_bar'][0]}-{g['pressure_bar'][-1]} bar "
            f"every {g['pressure_bar'][1] - g['pressure_bar'][0]}, motoring and pumping, for the hhv's and "
            "hesv's units; points where the reference delivers nothing left out")
    ccbc = ("the hhv's and hesv's CCBC steps with the unit working (torque != 0, speed > 0): gas pressure at "
            "the step's start through the accumulator's port loss, the model's own displacement fraction")
    lines = [
        "  # Efficiency error in points (100 x |eta_hesbus - eta_ref|) of hesbus_cli.components.hydraulic.PumpMotor",
        "  # as the hhv (135 cm3/rev) and hesv (67.5) scale it, against PROVENANCE.md section 4's formulas with the",
        "  # published manufacturer_107cc set, evaluated independently. efficiency_error_points: the source's",
        "  # scaling (the 107 cm3/rev unit's flows and torques times D/107); formula_check_at_unit_displacement: the",
        "  # same formulas with the unit's own displacement (hesbus's scaling; ~0 if it is exact). The two differ",
        "  # in the hydrodynamic torque loss (d^(5/3), not linear in d). alternative_set: how far the other",
        "  # published set moves the efficiency at the same CCBC speed, torque and pressure (model uncertainty;",
        "  # mean_signed > 0: that set is the more efficient; beyond_full_displacement: points it needs x > 1 for,",
        "  # evaluated as they are), and the hhv's CCBC fuel with it.",
        f"  grid: {_quoted(grid)}",
        f"  ccbc_operating_points: {_quoted(ccbc)}",
    ]
    for key, value in f.items():
        lines.append(f"  {key}:")
        lines += [f"    {k}: {_flow(v)}" for k, v in value.items()]
    return "\n".join(lines)


# ---- writing ---------------------------------------------------------------------------------

def _flow(v) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {x}" for k, x in v.items()) + "}"
    return str(v)


def _quoted(s: str) -> str:
    return '"' + s.replace('"', "'") + '"'


def with_block(text: str, block: str) -> str:
    """``text`` with the marked block replaced by ``block``, or, where it has none, ``block``
    added at the end of the file's ``fit:`` section (its last section; made where missing)."""
    wrapped = f"{BEGIN}\n{block}\n{END}\n"
    if BEGIN in text:
        head, rest = text.split(BEGIN + "\n", 1)
        return head + wrapped + rest.split(END + "\n", 1)[1]
    lines = text.splitlines(keepends=True)
    tops = [i for i, line in enumerate(lines) if line[:1].strip() and not line.startswith("#")]
    fit = [i for i in tops if lines[i].startswith("fit:")]
    if not fit:
        return text + ("" if text.endswith("\n") else "\n") + "fit:\n" + wrapped
    after = [i for i in tops if i > fit[0]]
    if after:
        raise ValueError("fit: is not the file's last section")
    return text + ("" if text.endswith("\n") else "\n") + wrapped


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--maps-dir", type=Path, default=ROOT / "maps")
    ap.add_argument("--dry-run", action="store_true", help="print the blocks, write nothing")
    args = ap.parse_args(argv)
    blocks = {name: engine_block(engine_ccbc_region(name, args.data)) for name in ENGINE_MAPS}
    blocks[PUMP_MODEL] = pump_block(pump_motor_figures(args.data))
    for name, block in blocks.items():
        path = args.maps_dir / f"{name}.yaml"
        print(f"{path}:\n{block}\n")
        if not args.dry_run:
            path.write_text(with_block(path.read_text(encoding="utf-8"), block), encoding="utf-8")


if __name__ == "__main__":
    main()
