# yaml-language-server: $schema=../schemas/strategy_file.schema.json
kind: strategy
name: hev_ecms
vehicle: hev
description: >
  Adaptive ECMS for the hybrid electric bus: each step the machine torque that
  costs least in fuel plus equivalence-weighted battery energy (the engine may
  charge the battery while the bus drives), the equivalence factor held by a PI
  feedback on the battery's energy plus what the next stop will return (learned from
  the run's own stops).
strategy:
  type: ecms
  machine: motor_generator
  equivalence_factor: 2.2            # s0 ~ 1 / (engine ~40 % x driveline and machine ~ 0.9 / 0.8)
  feedback_gain: 45                  # s rises 0.45 when the battery is 1 % of its window below the target
  integral_gain_per_s: 0.2           # and 0.002 more for every second it stays 1 % of its window below
  stop_deceleration_mps2: 2.0        # the feedback counts what a stop at 2 m/s2 returns (a hard one: the prior)
  learned_return_prior_kwh: 0.05     # ... times what the run's stops returned over that, the prior as 50 Wh of stops
  target: {soc: 0.6}                 # the battery's initial SOC
  machine_off_below: {soc: 0.35}     # as the rule-based strategy: 0.05 above soc_min
  regeneration_off_above: {soc: 0.85}  # 0.05 below soc_max
  regeneration_min_speed_kmh: 5      # Section 5.2: friction brake alone below 5 km/h
  start_cost_horizon_s: 10           # a start's cranking energy spread over 10 s of running
  candidates: 24
  equivalent_fuel_conversion_efficiency: 0.30   # as the rule-based strategy, for the SOC correction
