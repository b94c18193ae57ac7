# yaml-language-server: $schema=../schemas/map.schema.json
# Fitted physical model of a diesel engine: written by tools/fit_engine_willans.py.
# Do not edit by hand; re-run the script (it reads ../shared/data) instead.
kind: engine_model
name: diesel_cat3126e_willans
description: >-
  Extended Willans-line fuel model (mean-effective-pressure form, Guzzella & Onder)
  with full-load and closed-throttle torque curves, fitted to the Caterpillar 3126E 7.2 L 205 kW map.
  Scale it in a vehicle file (engine.scaling) to another rating.
reference:
  map: ADVISOR FC_CI205cat3126_emis (shared/data/maps/engine_advisor_fc_ci205_cat3126e_205kw_*.csv)
  source: Caterpillar 3126E specification sheet and 13-mode ESC test data (Battelle), via NREL ADVISOR 2003
  geometry: "Caterpillar 3126E: 7.2 L, bore 110 mm x stroke 127 mm"
  rated_power_kw: 205.7
  min_bsfc_g_per_kwh: 202.8
  min_bsfc_at_rpm_nm: [1620, 1041]
geometry:
  displacement_l: 7.240
  stroke_m: 0.127
  strokes_per_cycle: 4
fuel:
  name: diesel
  lower_heating_value_mj_per_kg: 42.78
  density_kg_per_l: 0.839
speed_range_rpm: [699.963, 2399.740]
full_load:
  model: min_linear_quadratic   # torque [N*m] = min(r0 + r1*n, f0 + f1*n + f2*n^2), n [rpm]
  rising_nm: [977.3486818, 0.07489951691]
  falling_nm: [790.4805832, 0.4869257496, -0.000202507053]
  max_error_pct: 1.27
closed_throttle:
  model: quadratic              # torque [N*m] = c0 + c1*n + c2*n^2, n [rpm]; fitted to the reference's closed-throttle curve
  torque_nm: [-0.0003636364202, -0.144781865, -3.878553253e-05]
  max_error_nm: 0.00
fuel_model:
  model: willans_mep
  # p_mf = (p_me + sum(friction_mep_pa[k] c_m^k)) * sum(inverse_efficiency[k] c_m^k)
  #        + sum(curvature_per_pa[k] c_m^k) * p_me^2        p in Pa, c_m = mean piston speed in m/s
  friction_mep_pa: [175040.5916, 0, 9.811654651e-13]
  inverse_efficiency: [7.829562554, -2.30248691, 0.2913482469, -0.01156358104]
  curvature_per_pa: [-5.129143036e-07, 2.220288083e-07, -1.796711547e-08]
fit:
  method: nonlinear least squares (scipy) on relative fuel flow, points inside full load with torque >= 15% of full load
  why_not_below: the reference map below ~15 % load is a fill (0.149 g/s at 1 N*m at every speed, 421 g/kWh flat at 21-81 N*m), not data
  # Relative BSFC error (= relative fuel error at the same speed and torque), model vs reference:
  bsfc_error:
    load_15pct_and_above: {points: 3676, mean_abs_pct: 1.47, rms_pct: 2.02, p95_abs_pct: 4.41, max_abs_pct: 8.51}
    load_25pct_and_above: {points: 3233, mean_abs_pct: 1.42, rms_pct: 1.94, p95_abs_pct: 4.29, max_abs_pct: 6.62}
    load_50pct_and_above: {points: 2161, mean_abs_pct: 1.44, rms_pct: 1.93, p95_abs_pct: 4.22, max_abs_pct: 6.05}
    all_inside_full_load: {points: 4267, mean_abs_pct: 7.63, rms_pct: 26.66, p95_abs_pct: 40.04, max_abs_pct: 278.78}
  model_min_bsfc_g_per_kwh: 209.2
  model_min_bsfc_at_rpm_nm: [1520, 821]
  zero_load_fuel_g_per_s_at_lowest_mid_highest_speed: [0.564, 0.765, 1.412]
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
    tv: {points: 621, off_map: 0, mean_abs_pct: 3.25, max_abs_pct: 272.05, cycle_fuel_error_pct: 1.21}
    hhv: {points: 515, off_map: 1, mean_abs_pct: 3.99, max_abs_pct: 281.84, cycle_fuel_error_pct: 1.77}
    hev: {points: 416, off_map: 0, mean_abs_pct: 2.55, max_abs_pct: 280.56, cycle_fuel_error_pct: 0.58}
    hesv: {points: 321, off_map: 0, mean_abs_pct: 1.19, max_abs_pct: 69.16, cycle_fuel_error_pct: 0.18}
    pooled: {points: 1873, off_map: 1, mean_abs_pct: 2.85, max_abs_pct: 281.84, cycle_fuel_error_pct: 1.0}
    pooled_load_15pct_and_above: {points: 1513, off_map: 0, mean_abs_pct: 1.55, max_abs_pct: 6.87, cycle_fuel_error_pct: -0.37}
  # -- end of tools/measure_cycle_region.py's block --
