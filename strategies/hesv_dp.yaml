# yaml-language-server: $schema=../schemas/strategy_file.schema.json
kind: strategy
name: hesv_dp
vehicle: hesv
description: >
  The fuel optimum of the hydraulic/electric synergy bus over the whole cycle
  (dynamic programming over the battery's SOC x the accumulator's pressure x the
  engine's on/off state), both storages back where they began: the benchmark for
  the rule-based strategy and the ECMS. Braking and standing as the rule-based
  strategy.
strategy:
  type: synergy_dynamic_programming
  modes:                             # the vehicle's Table 1 rows, as the rule-based strategy
    electric: parallel_1_electric
    electric_with_engine: parallel_1
    power_split: power_split
    direct: parallel_2
    regeneration_low_speed: regeneration_2
    regeneration_high_speed: regeneration_1
    parking_charge: parking_accumulator
    parking_battery_charge: parking_battery_clutch_3   # Section 2.5: standing, the engine may charge the battery (a control of the sweep)
  regeneration_1_above_kmh: 50       # as the rule-based strategy
  regeneration_min_speed_kmh: 5      # Section 5.3: friction brake alone below 5 km/h
  pump_motor_off_below_bar: 150      # p1, as the rule-based strategy
  pump_motor_regeneration_off_above_bar: 320   # p_h, as the rule-based strategy
  machine_off_below_soc: 0.35        # as the rule-based strategy
  regeneration_off_above_soc: 0.85
  parking_charge_below_bar: 180      # as the rule-based strategy (Section 2.5's parking charge)
  parking_engine_speed_rpm: 1500
  soc_grid: 81                       # SOC 0.52 .. 0.68 from a start at 0.6: a step of 0.002
  soc_half_width: 0.08
  pressure_grid: 30                  # 125 (precharge) .. 320 bar: a step of 6.7 bar
  torque_candidates: 7               # shares per machine and mode (parallel mode 1 with the engine: 7 x 8)
  split_candidates: 10               # engine speeds of the power split, idle to 3300 rpm (each a state of the engine)
  equivalent_fuel_conversion_efficiency: 0.30   # as the rule-based strategy
