#!/usr/bin/env python3
"""Fit the bundled diesel engine models to public reference maps.

``diesel_cat3126e_willans`` (the alternative engine) from the
Caterpillar 3126E map, ADVISOR ``FC_CI205cat3126_emis``, the best-supported
~200 kW map in ``../shared/data`` (PROVENANCE.md §2.1); and
``diesel_euro6_lotus_willans`` from TU Munich's LOTUS Euro VI truck map
(PROVENANCE.md §2.2), a current-technology engine: the bundled vehicles'.  Each is
written to ``maps/NAME.yaml`` with its coefficients and its error:

1. closed-throttle (motoring) torque: a quadratic in speed, least squares
   (LOTUS gives none: the model's own friction line is used);
2. full-load torque: min(rising line, falling parabola), the breakpoint chosen
   to minimise the largest relative error;
3. fuel: the extended Willans line of ``hesbus_cli.components.engine``
   (fuel mean effective pressure = (brake + friction mean effective pressure)
   × inverse efficiency + curvature × brake mep², friction ``f0 + f2·c_m²``
   with f0, f2 ≥ 0, slope and curvature polynomial in mean piston speed),
   nonlinear least squares (scipy) on the relative fuel error, over the map's
   points inside full load at 15 % load and above.  Below that the Cat map is
   a fill, not data: its 1 N·m row is 0.149 g/s at every speed and its
   21–81 N·m rows a constant 421 g/kWh, so those rows are reported but not fitted.

The file is written whole; the error over the buses' CCBC operating points
(``fit.ccbc_operating_points``) is measured by ``tools/measure_cycle_region.py``:
re-run that after this.

Usage:  python tools/fit_engine_willans.py [--data ../shared/data] [--engine NAME] [--out-dir maps]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FIT_MIN_LOAD = 0.15
INV_EFF_ORDER = 3   # powers of c_m 0..3
CURV_ORDER = 2      # powers of c_m 0..2

# The reference maps fitted.  Geometry and fuel are the engines' own where known.
ENGINES = {
    "diesel_cat3126e_willans": {
        "stem": "engine_advisor_fc_ci205_cat3126e_205kw", "format": "advisor",
        "displacement_m3": 7.24e-3, "stroke_m": 0.127, "lhv": 42.78e6, "density": 0.839,
        "title": "the Caterpillar 3126E 7.2 L 205 kW map",
        "map": "ADVISOR FC_CI205cat3126_emis",
        "source": "Caterpillar 3126E specification sheet and 13-mode ESC test data (Battelle), via NREL ADVISOR 2003",
        "geometry_source": "Caterpillar 3126E: 7.2 L, bore 110 mm x stroke 127 mm",
        "why_not_below": "the reference map below ~15 % load is a fill (0.149 g/s at 1 N*m at every speed, "
                         "421 g/kWh flat at 21-81 N*m), not data",
    },
    "diesel_euro6_lotus_willans": {
        "stem": "engine_lotus_tumftm_diesel_euro6_2231nm", "format": "lotus",
        "displacement_m3": 12.4e-3, "stroke_m": 0.156, "lhv": 42.8e6, "density": 0.839,
        "title": "the TU Munich LOTUS Euro VI truck-diesel map (2231 N*m)",
        "map": "TUMFTM/LOTUS engineMap_Diesel_Euro_VI.mat",
        "source": "TU Munich Institute of Automotive Technology, LOTUS truck model (LGPL-3.0)",
        "geometry_source": "assumption: a 12.4 L six with 156 mm stroke (22.6 bar BMEP at 2231 N*m); the "
                           "source names no engine. The closed-throttle curve is the model's own friction line.",
        "why_not_below": "the same load floor as the Cat fit, for comparable models",
    },
}


def load(data: Path, cfg: dict):
    stem = cfg["stem"]
    if cfg["format"] == "advisor":
        fuel = np.genfromtxt(data / "maps" / f"{stem}_fuel.csv", delimiter=",", names=True)
        fl = np.genfromtxt(data / "maps" / f"{stem}_full_load.csv", delimiter=",", names=True)
        return fuel["speed_rpm"], fuel["torque_nm"], fuel["fuel_g_per_s"] / 1000.0, fuel["bsfc_g_per_kwh"], fl
    b = np.genfromtxt(data / "maps" / f"{stem}_bsfc.csv", delimiter=",", names=True)
    fl = np.genfromtxt(data / "maps" / f"{stem}_full_load.csv", delimiter=",", names=True)
    lo, hi = b["speed_rpm"].min(), b["speed_rpm"].max()
    keep = (fl["speed_rpm"] >= lo - 1e-9) & (fl["speed_rpm"] <= hi + 1e-9)
    n_fl = np.r_[lo, fl["speed_rpm"][keep], hi]
    t_fl = np.interp(n_fl, fl["speed_rpm"], fl["max_torque_nm"])
    n_fl, idx = np.unique(n_fl, return_index=True)
    fl2 = np.zeros(len(n_fl), dtype=[("speed_rpm", float), ("max_torque_nm", float)])
    fl2["speed_rpm"], fl2["max_torque_nm"] = n_fl, t_fl[idx]
    return b["speed_rpm"], b["torque_nm"], b["fuel_g_per_s"] / 1000.0, b["bsfc_g_per_kwh"], fl2


def fit_closed_throttle(n, tct):
    c = np.polynomial.polynomial.polyfit(n, tct, 2)
    err = np.max(np.abs(np.polynomial.polynomial.polyval(n, c) - tct))
    return c, float(err)


def fit_full_load(n, tmax):
    best = None
    P = np.polynomial.polynomial
    for k in range(1, len(n) - 2):
        rise = P.polyfit(n[:k + 1], tmax[:k + 1], 1) if k >= 1 else None
        fall = P.polyfit(n[k:], tmax[k:], 2)
        pred = np.minimum(P.polyval(n, rise), P.polyval(n, fall))
        err = float(np.max(np.abs(pred - tmax) / tmax))
        if best is None or err < best[0]:
            best = (err, rise, fall)
    return best


def fuel_mep(p, cm, pme):
    """p = [f0 bar, f2 bar/(m/s)², e0..e3, k0..k2 (×1e-7 /Pa)] -> p_mf [Pa]."""
    f = p[0] * 1e5 + p[1] * 1e5 * cm ** 2
    e = sum(p[2 + i] * cm ** i for i in range(INV_EFF_ORDER + 1))
    k = sum(p[3 + INV_EFF_ORDER + i] * 1e-7 * cm ** i for i in range(CURV_ORDER + 1))
    return (pme + f) * e + k * pme * pme


def fit_fuel(cm, pme, pmf):
    n = 2 + INV_EFF_ORDER + 1 + CURV_ORDER + 1
    p0 = np.zeros(n)
    p0[0], p0[1], p0[2] = 1.0, 0.01, 3.0
    lower = np.full(n, -np.inf)
    lower[:2] = 0.0   # friction cannot be negative
    res = least_squares(lambda p: fuel_mep(p, cm, pme) / pmf - 1.0, p0,
                        bounds=(lower, np.full(n, np.inf)), x_scale="jac")
    p = res.x
    friction = [p[0] * 1e5, 0.0, p[1] * 1e5]
    inv_eff = list(p[2:3 + INV_EFF_ORDER])
    curv = [c * 1e-7 for c in p[3 + INV_EFF_ORDER:]]
    return p, friction, inv_eff, curv


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--engine", choices=sorted(ENGINES), action="append",
                    help="which model to fit (default: all)")
    ap.add_argument("--out-dir", type=Path, default=ROOT / "maps")
    args = ap.parse_args(argv)
    for name in args.engine or sorted(ENGINES):
        fit_one(name, ENGINES[name], args.data, args.out_dir / f"{name}.yaml")


def fit_one(name: str, cfg: dict, data: Path, out: Path):
    DISPLACEMENT_M3, STROKE_M, LHV, DENSITY = cfg["displacement_m3"], cfg["stroke_m"], cfg["lhv"], cfg["density"]
    n, T, mf, bsfc_ref, fl = load(data, cfg)
    P = np.polynomial.polynomial
    fl_err, rise, fall = fit_full_load(fl["speed_rpm"], fl["max_torque_nm"])

    w = n * math.pi / 30
    kmep = 4 * math.pi / DISPLACEMENT_M3
    pme = kmep * T
    with np.errstate(divide="ignore", invalid="ignore"):
        pmf = LHV * mf * 4 * math.pi / (DISPLACEMENT_M3 * w)
    cm = STROKE_M * w / math.pi
    tmax_ref = np.interp(n, fl["speed_rpm"], fl["max_torque_nm"])
    inside = (T <= tmax_ref + 1e-9) & (mf > 0)
    fit = inside & (T >= FIT_MIN_LOAD * tmax_ref)
    p, friction, inv_eff, curv = fit_fuel(cm[fit], pme[fit], pmf[fit])
    if "closed_throttle_torque_nm" in (fl.dtype.names or ()):
        ct_coef, ct_err = fit_closed_throttle(fl["speed_rpm"], fl["closed_throttle_torque_nm"])
        ct_note = "fitted to the reference's closed-throttle curve"
    else:
        # No curve in the source: motoring torque = the model's own zero-fuel line
        # (friction), found per speed and fitted by a quadratic, 2 % below it.
        ns = np.linspace(fl["speed_rpm"][0], fl["speed_rpm"][-1], 40)
        zero = []
        for x in ns:
            cmx = np.array([STROKE_M * x / 30])
            lo_t, hi_t = -5000.0, 0.0
            for _ in range(80):
                mid = 0.5 * (lo_t + hi_t)
                if fuel_mep(p, cmx, np.array([kmep * mid]))[0] > 0:
                    hi_t = mid
                else:
                    lo_t = mid
            zero.append(lo_t)
        ct_coef = P.polyfit(ns, 1.02 * np.array(zero), 2)
        ct_err = float(np.max(np.abs(P.polyval(ns, ct_coef) - 1.02 * np.array(zero))))
        ct_note = "2 % below the model's zero-fuel (friction) line; the source gives no curve"

    pred = np.maximum(fuel_mep(p, cm, pme), 0.0)
    rel = pred / pmf - 1.0   # relative fuel error = relative BSFC error at the same point

    def stats(mask):
        r = np.abs(rel[mask]) * 100
        return {"points": int(mask.sum()), "mean_abs_pct": round(float(r.mean()), 2),
                "rms_pct": round(float(np.sqrt(np.mean(r ** 2))), 2),
                "p95_abs_pct": round(float(np.percentile(r, 95)), 2),
                "max_abs_pct": round(float(r.max()), 2)}

    regions = {
        "load_15pct_and_above": stats(fit),
        "load_25pct_and_above": stats(inside & (T >= 0.25 * tmax_ref)),
        "load_50pct_and_above": stats(inside & (T >= 0.5 * tmax_ref)),
        "all_inside_full_load": stats(inside & (T > 1.5)),
    }
    bsfc_ref = np.where(np.isfinite(bsfc_ref), bsfc_ref, np.inf)
    p_kw = T * w / 1000
    bsfc_model = pred * DISPLACEMENT_M3 * w / (4 * math.pi) / LHV * 3.6e6 / np.where(p_kw > 0, p_kw, np.nan)
    i_ref = int(np.nanargmin(np.where(inside, bsfc_ref, np.nan)))
    i_mod = int(np.nanargmin(np.where(inside & (T > 1.5), bsfc_model, np.nan)))
    zero_load = [float(np.maximum(fuel_mep(p, np.array([STROKE_M * x / 30]), np.array([0.0])), 0)[0]
                       * DISPLACEMENT_M3 * x * math.pi / 30 / (4 * math.pi) / LHV * 1000)
                 for x in (float(fl["speed_rpm"][0]), float(np.mean(fl["speed_rpm"][[0, -1]])),
                           float(fl["speed_rpm"][-1]))]

    def fmt(values):
        return "[" + ", ".join(f"{v:.10g}" for v in values) + "]"

    ref_power = float(np.max(fl["max_torque_nm"] * fl["speed_rpm"] * math.pi / 30) / 1000)
    text = f"""# Fitted physical model of a diesel engine: written by tools/fit_engine_willans.py.
# Do not edit by hand; re-run the script (it reads ../shared/data) instead.
kind: engine_model
name: {name}
description: >-
  Extended Willans-line fuel model (mean-effective-pressure form, Guzzella & Onder)
  with full-load and closed-throttle torque curves, fitted to {cfg['title']}.
  Scale it in a vehicle file (engine.scaling) to another rating.
reference:
  map: {cfg['map']} (shared/data/maps/{cfg['stem']}_*.csv)
  source: {cfg['source']}
  geometry: "{cfg['geometry_source']}"
  rated_power_kw: {ref_power:.1f}
  min_bsfc_g_per_kwh: {bsfc_ref[i_ref]:.1f}
  min_bsfc_at_rpm_nm: [{n[i_ref]:.0f}, {T[i_ref]:.0f}]
geometry:
  displacement_l: {DISPLACEMENT_M3 * 1000:.3f}
  stroke_m: {STROKE_M}
  strokes_per_cycle: 4
fuel:
  name: diesel
  lower_heating_value_mj_per_kg: {LHV / 1e6}
  density_kg_per_l: {DENSITY}
speed_range_rpm: [{fl['speed_rpm'][0]:.3f}, {fl['speed_rpm'][-1]:.3f}]
full_load:
  model: min_linear_quadratic   # torque [N*m] = min(r0 + r1*n, f0 + f1*n + f2*n^2), n [rpm]
  rising_nm: {fmt(rise)}
  falling_nm: {fmt(fall)}
  max_error_pct: {fl_err * 100:.2f}
closed_throttle:
  model: quadratic              # torque [N*m] = c0 + c1*n + c2*n^2, n [rpm]; {ct_note}
  torque_nm: {fmt(ct_coef)}
  max_error_nm: {ct_err:.2f}
fuel_model:
  model: willans_mep
  # p_mf = (p_me + sum(friction_mep_pa[k] c_m^k)) * sum(inverse_efficiency[k] c_m^k)
  #        + sum(curvature_per_pa[k] c_m^k) * p_me^2        p in Pa, c_m = mean piston speed in m/s
  friction_mep_pa: {fmt(friction)}
  inverse_efficiency: {fmt(inv_eff)}
  curvature_per_pa: {fmt(curv)}
fit:
  method: nonlinear least squares (scipy) on relative fuel flow, points inside full load with torque >= {FIT_MIN_LOAD:.0%} of full load
  why_not_below: {cfg['why_not_below']}
  # Relative BSFC error (= relative fuel error at the same speed and torque), model vs reference:
  bsfc_error:
"""
    for key, st in regions.items():
        text += f"    {key}: {{" + ", ".join(f"{k}: {v}" for k, v in st.items()) + "}\n"
    text += f"""  model_min_bsfc_g_per_kwh: {bsfc_model[i_mod]:.1f}
  model_min_bsfc_at_rpm_nm: [{n[i_mod]:.0f}, {T[i_mod]:.0f}]
  zero_load_fuel_g_per_s_at_lowest_mid_highest_speed: [{zero_load[0]:.3f}, {zero_load[1]:.3f}, {zero_load[2]:.3f}]
"""
    out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
