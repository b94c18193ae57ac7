# yaml-language-server: $schema=../schemas/strategy_file.schema.json
kind: strategy
name: hesv_ecms
vehicle: hesv
description: >
  Adaptive ECMS for the hydraulic/electric synergy bus: each traction step the
  mode (parallel 1 with or without the engine, parallel 2, the power split) and
  the split between the engine, the M/G and the P/M that cost least in fuel plus
  equivalence-weighted battery and gas energy, each of the two equivalence
  factors held by a PI feedback on its own storage. Braking and standing as the
  rule-based strategy.
strategy:
  type: synergy_ecms
  modes:                             # the vehicle's Table 1 rows, as the rule-based strategy
    electric: parallel_1_electric
    electric_with_engine: parallel_1
    power_split: power_split
    direct: parallel_2
    regeneration_low_speed: regeneration_2
    regeneration_high_speed: regeneration_1
    parking_charge: parking_accumulator
    parking_battery_charge: parking_battery_clutch_3   # Section 2.5: the engine charges the battery standing
  regeneration_1_above_kmh: 50       # as the rule-based strategy: regeneration 2 (M/G x2.51) below
  regeneration_min_speed_kmh: 5      # Section 5.3: friction brake alone below 5 km/h
  pump_motor_off_below_bar: 150      # p1, as the rule-based strategy (25 bar above the precharge)
  pump_motor_regeneration_off_above_bar: 320   # p_h, as the rule-based strategy (just below 329.9 bar full)
  machine_off_below_soc: 0.35        # as the rule-based strategy: 0.05 above soc_min
  regeneration_off_above_soc: 0.85   # 0.05 below soc_max
  parking_charge_below_bar: 180      # as the rule-based strategy (Section 2.5's parking charge)
  parking_engine_speed_rpm: 1500
  battery_equivalence_factor: 2.5    # s_b0 ~ 1 / (engine ~40 % x M/G, gear and battery round trip ~0.8)
  battery_feedback_gain: 30          # s_b rises 0.3 when the SOC is 1 % of its 0.35..0.85 window (0.005) below target
  battery_integral_gain_per_s: 0.1   # and 0.001 more for every second it stays 1 % of its window below
  battery_standstill_integral_gain_per_s: 0.2   # and 0.002 more per second while the SOC at the last standstill was 1 % of its window below
  battery_integral_limit_s: 30       # anti-windup: the integrals add at most 3 and 6 to s_b (the bundled cycles the bus can drive reach 25 s, the CCBC x4; the WVU interstate's 500 s at the SOC floor 265 s, overcharging the battery by 0.11 after)
  target_soc: 0.6                    # the battery's initial SOC
  parking_battery_charge_below_soc: 0.57   # Section 2.5: standing, the engine charges the battery below 0.57 (0.03 under the target, 6 % of the window) up to the target; where the deficit is smaller the split recharges it more cheaply while driving
  accumulator_equivalence_factor: 2.0   # s_a0 ~ 1 / (engine ~40 % x P/M round trip ~0.8 x 0.96 storage)
  accumulator_feedback_gain: 2       # the gas energy is small (~0.1 kWh between p1 and p_h): a gentle feedback
  accumulator_integral_gain_per_s: 0
  target_pressure_bar: 250           # where the P/M works efficiently and a stop's energy still fits in
  stop_return_share: 0.36            # assumption: about a third of the kinetic energy comes back from a stop (the rule-based CCBC run returns 1.85 kWh over its stops); the feedbacks count it as stored, so the storages end near their targets where the bus stops
  start_cost_horizon_s: 10           # a start's cranking energy spread over 10 s of running (a stop sooner pays the rest)
  torque_candidates: 9               # shares per machine and mode (parallel mode 1: 9 x 9 with the engine)
  split_candidates: 16               # engine speeds in the power split
  equivalent_fuel_conversion_efficiency: 0.30   # as the rule-based strategy, for the SOC correction
