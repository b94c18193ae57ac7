# yaml-language-server: $schema=../schemas/strategy_file.schema.json
kind: strategy
name: hhv_ecms
vehicle: hhv
description: >
  Adaptive ECMS for the hydraulic hybrid bus: each step the pump/motor torque
  that costs least in fuel plus equivalence-weighted gas energy (the engine may
  pump fluid into the accumulator while the bus drives), the equivalence factor
  held by a PI feedback on the gas energy plus what the next stop will return.
strategy:
  type: ecms
  machine: pump_motor
  equivalence_factor: 2.0            # s0 ~ fuel energy per unit of gas energy (engine ~40 %, pump/motor ~85 %)
  feedback_gain: 3                   # the accumulator's energy is small: a gentle feedback holds it
  integral_gain_per_s: 0
  stop_deceleration_mps2: 1.5        # the feedback counts what a stop at 1.5 m/s2 returns
  target: {pressure_bar: 250}        # where the pump/motor works efficiently and a stop still fits in
  machine_off_below: {pressure_bar: 150}
  regeneration_off_above: {pressure_bar: 325}
  regeneration_min_speed_kmh: 5
  start_cost_horizon_s: 10
  candidates: 24
  equivalent_fuel_conversion_efficiency: 0.30
