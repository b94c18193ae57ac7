# A second topology for the model graph: a single planetary power split like
# Toyota's (engine on the carrier, generator on the sun, output on the ring,
# the traction motor on the ring through a gear).  Values are illustrative.
kind: vehicle
name: prius_like
description: Single planetary power split (THS-like), a test of the general model graph
powertrain: planetary_hybrid
ratio_reference_shaft: ring_shaft
chassis:
  mass_kg: 1400
  road_load: {model: rolling_and_aero, rolling_resistance_coefficient: 0.009, drag_coefficient: 0.26, frontal_area_m2: 2.2}
components:
  engine: {type: diesel_engine, shaft: carrier_shaft, model: diesel_cat3126e_willans,
           scaling: {rated_power_kw: 73, max_speed_rpm: 5200}}
  psd: {type: planetary_gear_set, sun: mg1_shaft, carrier: carrier_shaft, ring: ring_shaft,
        ring_to_sun_teeth_ratio: 2.6}            # 78 / 30 teeth
  mg1: {type: electric_machine, shaft: mg1_shaft, model: machine_ac187_losses,
        scaling: {max_power_kw: 42, max_torque_nm: 145}, storage: battery}
  mg2: {type: electric_machine, shaft: mg2_shaft, model: machine_ac187_losses,
        scaling: {max_power_kw: 60, max_torque_nm: 207}, storage: battery}
  reduction: {type: fixed_gear, input: mg2_shaft, output: ring_shaft, ratio: 2.636, efficiency: 0.98}
  final_drive: {type: fixed_gear, input: ring_shaft, output: axle, ratio: 3.267, efficiency: 0.97}
  wheels: {type: wheels, shaft: axle, radius_m: 0.3}
  brake: {type: friction_brake, shaft: axle}
  battery: {type: battery, open_circuit_voltage_v: 200, capacity_kwh: 1.3, max_c_rate: 20,
            internal_resistance_ohm: 0.3, soc_min: 0.4, soc_max: 0.8, initial_soc: 0.6}
modes:
  power_split: {engaged: [], sources_on: [engine, mg1, mg2]}
  electric: {engaged: [], sources_on: [mg2]}
