# yaml-language-server: $schema=../schemas/strategy_file.schema.json
kind: strategy
name: hev_dp
vehicle: hev
description: >
  The fuel optimum of the hybrid electric bus over the whole cycle (dynamic
  programming), the benchmark for the rule-based strategy and the ECMS.
strategy:
  type: dynamic_programming
  machine: motor_generator
  grid: 401                          # SOC levels 0.5 .. 0.7: a step of 0.0005
  grid_half_width: {soc: 0.1}        # the grid spans the start SOC +- 0.1
  candidates: 24
  machine_off_below: {soc: 0.35}     # the same window as the other strategies
  regeneration_off_above: {soc: 0.85}
  regeneration_min_speed_kmh: 5
  equivalent_fuel_conversion_efficiency: 0.30
