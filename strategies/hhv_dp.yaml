# yaml-language-server: $schema=../schemas/strategy_file.schema.json
kind: strategy
name: hhv_dp
vehicle: hhv
description: >
  The fuel optimum of the hydraulic hybrid bus over the whole cycle (dynamic
  programming), the benchmark for the rule-based strategy and the ECMS.
strategy:
  type: dynamic_programming
  machine: pump_motor
  grid: 201                          # pressures 150 .. 325 bar: a step of 0.9 bar
  candidates: 24
  machine_off_below: {pressure_bar: 150}     # the same window as the other strategies
  regeneration_off_above: {pressure_bar: 325}
  regeneration_min_speed_kmh: 5
  equivalent_fuel_conversion_efficiency: 0.30
