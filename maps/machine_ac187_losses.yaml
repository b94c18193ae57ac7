# yaml-language-server: $schema=../schemas/map.schema.json
# Fitted loss model of an electric machine: written by tools/fit_machine_losses.py.
# Do not edit by hand; re-run the script (it reads ../shared/data) instead.
kind: machine_model
name: machine_ac187_losses
description: >-
  Loss model P_loss = k_c T^2 + k_s w |T| / (1 + w / w_s) + k_h w + k_e w^2 (w in rad/s, T in N*m;
  k_c and k_s by quadrant) of a 187 kW AC induction bus traction machine with its inverter, fitted
  to ADVISOR MC_AC187 (BAE HybriDrive, Orion VI hybrid bus). Scale it in a vehicle file (scaling)
  to another rating.
reference:
  map: ADVISOR MC_AC187 (shared/data/maps/motor_advisor_mc_ac187_bae_hybridrive_orion6_187kw_*.csv)
  why: the only public map of a bus traction machine of the paper's torque class (658 vs 642 N*m)
  caveat: its efficiency table is the Westinghouse 75 kW table on rescaled axes ("best guess based on limited data"); its zero-speed row and zero-torque column are a 0.7 placeholder
envelope:
  max_torque_nm: 657.995
  max_power_kw: 187.008
  max_speed_rpm: 15000.0
loss_model:
  copper_w_per_nm_squared: {motoring: 0.0105631, generating: 0.004512}
  load_share: {motoring: 0.358842, generating: 0.301693}
  load_knee_speed_rpm: 1903.62
  no_load_w_per_rad_s: 3.20689
  no_load_w_per_rad_s_squared: 0
fit:
  method: bounded least squares on the efficiency error (points), over the grid points with speed > 0 and |T| >= 5 % of the maximum inside the torque envelope (weight 1) and the map as read (bilinear toward its zero-speed row) at 500, 1000 rpm below its first measured speed (weight 0.5)
  efficiency_error_points_pct: {points: 80, mean_abs: 0.90, p95_abs: 2.75, max_abs: 3.39}
  by_quadrant: {motoring: {points: 40, mean_abs: 0.93, p95_abs: 2.53, max_abs: 3.06}, generating: {points: 40, mean_abs: 0.87, p95_abs: 2.76, max_abs: 3.39}}
  low_speed: {as_read_below_1500_rpm: {points: 40, mean_abs: 1.18, p95_abs: 2.35, max_abs: 2.81}, hev_300_rpm_minus_642_nm_generating: {model: 0.6980, reference_map: 0.7263}}
  outside_envelope_unreachable: {points: 120, mean_abs: 12.24, p95_abs: 17.54, max_abs: 17.93}
  peak_efficiency_model: 0.9339
  peak_efficiency_reference: 0.9200
  hev_ccbc_kg:  # engine fuel, equivalent fuel; with this model and with the reference map by path
    single_pass: {model: [0.8536, 1.2724], reference_map: [0.8538, 1.2756], equivalent_fuel_error_pct: -0.25, machine_loss_kwh: {model: 1.092, reference_map: 1.109}}
    balanced: {model: [1.0803, 1.0783], reference_map: [1.0803, 1.0781], equivalent_fuel_error_pct: 0.02, machine_loss_kwh: {model: 0.812, reference_map: 0.817}}
