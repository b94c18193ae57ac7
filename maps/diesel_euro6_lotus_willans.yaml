# yaml-language-server: $schema=../schemas/map.schema.json
# Fitted physical model of a diesel engine: written by tools/fit_engine_willans.py.
# Do not edit by hand; re-run the script (it reads ../shared/data) instead.
kind: engine_model
name: diesel_euro6_lotus_willans
description: >-
  Extended Willans-line fuel model (mean-effective-pressure form, Guzzella & Onder)
  with full-load and closed-throttle torque curves, fitted to the TU Munich LOTUS Euro VI truck-diesel map (2231 N*m).
  Scale it in a vehicle file (engine.scaling) to another rating.
reference:
  map: TUMFTM/LOTUS engineMap_Diesel_Euro_VI.mat (shared/data/maps/engine_lotus_tumftm_diesel_euro6_2231nm_*.csv)
  source: TU Munich Institute of Automotive Technology, LOTUS truck model (LGPL-3.0)
  geometry: "assumption: a 12.4 L six with 156 mm stroke (22.6 bar BMEP at 2231 N*m); the source names no engine. The closed-throttle curve is the model's own friction line."
  rated_power_kw: 374.1
  min_bsfc_g_per_kwh: 186.6
  min_bsfc_at_rpm_nm: [1100, 1525]
geometry:
  displacement_l: 12.400
  stroke_m: 0.156
  strokes_per_cycle: 4
fuel:
  name: diesel
  lower_heating_value_mj_per_kg: 42.8
  density_kg_per_l: 0.839
speed_range_rpm: [575.000, 2004.000]
full_load:
  model: min_linear_quadratic   # torque [N*m] = min(r0 + r1*n, f0 + f1*n + f2*n^2), n [rpm]
  rising_nm: [-782.4814501, 3.104259461]
  falling_nm: [998.6287753, 2.158435635, -0.0008999848444]
  max_error_pct: 5.67
closed_throttle:
  model: quadratic              # torque [N*m] = c0 + c1*n + c2*n^2, n [rpm]; 2 % below the model's zero-fuel (friction) line; the source gives no curve
  torque_nm: [-53.02786935, 0.04437341251, -0.0001109486993]
  max_error_nm: 3.52
fuel_model:
  model: willans_mep
  # p_mf = (p_me + sum(friction_mep_pa[k] c_m^k)) * sum(inverse_efficiency[k] c_m^k)
  #        + sum(curvature_per_pa[k] c_m^k) * p_me^2        p in Pa, c_m = mean piston speed in m/s
  friction_mep_pa: [32804.67928, 0, 3199.721639]
  inverse_efficiency: [2.656188406, -0.2088196656, 0.01308727672, -0.0001229429521]
  curvature_per_pa: [3.678936724e-08, 6.790019347e-10, 2.509084307e-09]
fit:
  method: nonlinear least squares (scipy) on relative fuel flow, points inside full load with torque >= 15% of full load
  why_not_below: the same load floor as the Cat fit, for comparable models
  # Relative BSFC error (= relative fuel error at the same speed and torque), model vs reference:
  bsfc_error:
    load_15pct_and_above: {points: 3929, mean_abs_pct: 0.52, rms_pct: 0.71, p95_abs_pct: 1.51, max_abs_pct: 4.53}
    load_25pct_and_above: {points: 3468, mean_abs_pct: 0.49, rms_pct: 0.66, p95_abs_pct: 1.41, max_abs_pct: 3.16}
    load_50pct_and_above: {points: 2320, mean_abs_pct: 0.44, rms_pct: 0.63, p95_abs_pct: 1.42, max_abs_pct: 3.16}
    all_inside_full_load: {points: 4599, mean_abs_pct: 1.06, rms_pct: 2.36, p95_abs_pct: 4.5, max_abs_pct: 22.92}
  model_min_bsfc_g_per_kwh: 186.7
  model_min_bsfc_at_rpm_nm: [1025, 1425]
  zero_load_fuel_g_per_s_at_lowest_mid_highest_speed: [0.183, 0.994, 3.242]
  # -- begin: written by tools/measure_cycle_region.py from ../shared/data; re-run it, do not edit --
  # Issue 11's standard where the buses run: BSFC (= relative fuel-flow) error of this model vs its
  # reference map scaled alike (speed / s_n, torque / s_t, fuel x s_n*s_t), over the CCBC steps with the
  # engine on and positive brake power of the tv, hhv, hev and hesv fitted with this engine; mean
  # weighted by the reference fuel x step length; cycle_fuel_error_pct = model / reference fuel summed
  # over the points, signed; off_map = points outside the reference grid, left out;
  # pooled_load_15pct_and_above: the pooled points at 15 % of the model's full load and above (the fit's floor).
  ccbc_operating_points:
    buses: [tv, hhv, hev, hesv]
    weighting: reference fuel x step length
    tv: {points: 618, off_map: 3, mean_abs_pct: 0.53, max_abs_pct: 17.96, cycle_fuel_error_pct: -0.11}
    hhv: {points: 509, off_map: 6, mean_abs_pct: 0.52, max_abs_pct: 14.75, cycle_fuel_error_pct: -0.04}
    hev: {points: 414, off_map: 2, mean_abs_pct: 0.4, max_abs_pct: 17.5, cycle_fuel_error_pct: -0.23}
    hesv: {points: 391, off_map: 0, mean_abs_pct: 0.37, max_abs_pct: 17.08, cycle_fuel_error_pct: -0.12}
    pooled: {points: 1932, off_map: 11, mean_abs_pct: 0.46, max_abs_pct: 17.96, cycle_fuel_error_pct: -0.12}
    pooled_load_15pct_and_above: {points: 1649, off_map: 0, mean_abs_pct: 0.39, max_abs_pct: 5.25, cycle_fuel_error_pct: -0.11}
  # -- end of tools/measure_cycle_region.py's block --
