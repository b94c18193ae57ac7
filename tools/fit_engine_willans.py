#!/usr/bin/env python3
"""Fit the bundled diesel engine model to the Caterpillar 3126E reference map.

Reads ``../shared/data/maps/engine_advisor_fc_ci205_cat3126e_205kw_{fuel,full_load}.csv``
(ADVISOR ``FC_CI205cat3126_emis``, the best-supported ~200 kW map there; see
``shared/data/PROVENANCE.md`` §2.1) and writes ``maps/diesel_cat3126e_willans.yaml``:

1. closed-throttle (motoring) torque: a quadratic in speed, least squares;
2. full-load torque: min(rising line, falling parabola), the breakpoint chosen
   to minimise the largest relative error;
3. fuel: the extended Willans line of ``hesbus_cli.components.engine``
   (fuel mean effective pressure = (brake + friction mean effective pressure)
   × inverse efficiency + curvature × brake mep², friction ``f0 + f2·c_m²``
   with f0, f2 ≥ 0, slope and curvature polynomial in mean piston speed),
   nonlinear least squares (scipy) on the relative fuel error, over the map's
   points inside full load at 15 % load and above.
   Below that the reference map is a fill, not data: its 1 N·m row is 0.149 g/s
   at every speed and its 21–81 N·m rows a constant 421 g/kWh, so those rows
   are reported but not fitted.

Engine data: 7.2 L (displacement 7.24 L), bore 110 mm × stroke 127 mm, four
strokes (Caterpillar 3126E specification).  Fuel: LHV 42.78 MJ/kg and
0.839 kg/L, the values ADVISOR's Cat files carry.

Usage:  python tools/fit_engine_willans.py [--data ../shared/data] [--out maps/...]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STEM = "engine_advisor_fc_ci205_cat3126e_205kw"
DISPLACEMENT_M3 = 7.24e-3
STROKE_M = 0.127
LHV = 42.78e6
DENSITY = 0.839
FIT_MIN_LOAD = 0.15
INV_EFF_ORDER = 3   # powers of c_m 0..3
CURV_ORDER = 2      # powers of c_m 0..2


def load(data: Path):
    fuel = np.genfromtxt(data / "maps" / f"{STEM}_fuel.csv", delimiter=",", names=True)
    fl = np.genfromtxt(data / "maps" / f"{STEM}_full_load.csv", delimiter=",", names=True)
    return fuel, fl


def fit_closed_throttle(n, tct):
    c = np.polynomial.polynomial.polyfit(n, tct, 2)
    err = np.max(np.abs(np.polynomial.polynomial.polyval(n, c) - tct))
    return c, float(err)


def fit_full_load(n, tmax):
    best = None
    P = np.polynomial.polynomial
    for k in range(3, len(n) - 3):
        rise = P.polyfit(n[:k + 1], tmax[:k + 1], 1)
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
    ap.add_argument("--out", type=Path, default=ROOT / "maps" / "diesel_cat3126e_willans.yaml")
    args = ap.parse_args(argv)
    fuel, fl = load(args.data)
    P = np.polynomial.polynomial

    ct_coef, ct_err = fit_closed_throttle(fl["speed_rpm"], fl["closed_throttle_torque_nm"])
    fl_err, rise, fall = fit_full_load(fl["speed_rpm"], fl["max_torque_nm"])

    n, T, mf = fuel["speed_rpm"], fuel["torque_nm"], fuel["fuel_g_per_s"] / 1000.0
    w = n * math.pi / 30
    kmep = 4 * math.pi / DISPLACEMENT_M3
    pme = kmep * T
    pmf = LHV * mf * 4 * math.pi / (DISPLACEMENT_M3 * w)
    cm = STROKE_M * w / math.pi
    tmax_ref = np.interp(n, fl["speed_rpm"], fl["max_torque_nm"])
    inside = T <= tmax_ref + 1e-9
    fit = inside & (T >= FIT_MIN_LOAD * tmax_ref)
    p, friction, inv_eff, curv = fit_fuel(cm[fit], pme[fit], pmf[fit])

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
        "all_inside_full_load_incl_fill": stats(inside & (T > 1.5)),
    }
    bsfc_ref = fuel["bsfc_g_per_kwh"]
    p_kw = T * w / 1000
    bsfc_model = pred * DISPLACEMENT_M3 * w / (4 * math.pi) / LHV * 3.6e6 / np.where(p_kw > 0, p_kw, np.nan)
    i_ref = int(np.nanargmin(np.where(inside, bsfc_ref, np.nan)))
    i_mod = int(np.nanargmin(np.where(inside & (T > 1.5), bsfc_model, np.nan)))
    zero_load = [float(np.maximum(fuel_mep(p, np.array([STROKE_M * x / 30]), np.array([0.0])), 0)[0]
                       * DISPLACEMENT_M3 * x * math.pi / 30 / (4 * math.pi) / LHV * 1000)
                 for x in (700.0, 1500.0, 2400.0)]

    def fmt(values):
        return "[" + ", ".join(f"{v:.10g}" for v in values) + "]"

    text = f"""# Fitted physical model of a diesel engine: written by tools/fit_engine_willans.py.
# Do not edit by hand; re-run the script (it reads ../shared/data) instead.
kind: engine_model
name: diesel_cat3126e_willans
description: >-
  Extended Willans-line fuel model (mean-effective-pressure form, Guzzella & Onder)
  with full-load and closed-throttle torque curves, fitted to the Caterpillar 3126E
  7.2 L 205 kW map.  Scale it in a vehicle file (engine.scaling) to another rating.
reference:
  map: ADVISOR FC_CI205cat3126_emis (shared/data/maps/{STEM}_*.csv)
  source: Caterpillar 3126E specification sheet and 13-mode ESC test data (Battelle), via NREL ADVISOR 2003
  rated_power_kw: {float(np.max(fl['max_torque_nm'] * fl['speed_rpm'] * math.pi / 30) / 1000):.1f}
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
  model: min_linear_quadratic   # torque [N·m] = min(r0 + r1·n, f0 + f1·n + f2·n²), n [rpm]
  rising_nm: {fmt(rise)}
  falling_nm: {fmt(fall)}
  max_error_pct: {fl_err * 100:.2f}
closed_throttle:
  model: quadratic              # torque [N·m] = c0 + c1·n + c2·n², n [rpm]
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
  why_not_below: the reference map below ~15 % load is a fill (0.149 g/s at 1 N·m at every speed, 421 g/kWh flat at 21-81 N·m), not data
  # Relative BSFC error (= relative fuel error at the same speed and torque), model vs reference:
  bsfc_error:
"""
    for key, st in regions.items():
        text += f"    {key}: {{" + ", ".join(f"{k}: {v}" for k, v in st.items()) + "}\n"
    text += f"""  model_min_bsfc_g_per_kwh: {bsfc_model[i_mod]:.1f}
  model_min_bsfc_at_rpm_nm: [{n[i_mod]:.0f}, {T[i_mod]:.0f}]
  zero_load_fuel_g_per_s_at_700_1500_2400_rpm: [{zero_load[0]:.3f}, {zero_load[1]:.3f}, {zero_load[2]:.3f}]
"""
    args.out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
