# yaml-language-server: $schema=../schemas/vehicle.schema.json
# The paper's hydraulic/electric synergy bus (HESV), Sections 2 and 3.4:
# a 150 kW engine, a dual planetary gear set (k1 = 2.6, k2 = 1.35) with three
# clutches and a brake, a halved P/M with a halved accumulator and a halved
# M/G with a 5 kWh battery.  The clutches and the brake follow MODEL.md's
# reading of Table 1; the modes below are Table 1's rows.
kind: vehicle
name: hesv
description: Hydraulic/electric synergy bus, dual planetary set, 150 kW engine, 111 kW P/M, 55.5 kW M/G (paper Section 3.4)
powertrain: planetary_hybrid
ratio_reference_shaft: drive_shaft   # the ratios of Section 5.3 (2.35, 2.51) are to this shaft

chassis:
  mass_kg: 15500
  gravity_m_per_s2: 9.81
  road_load:
    model: psi_polynomial
    b0: 6.6295406e-3
    b1_per_kmh: 1.96293e-4
    b2_per_kmh2: 4.80351e-7
  driven_axle_load_fraction: 0.63
  adhesion_coefficient: 0.7
  accessory_power_kw: 0.0

acknowledged:                    # the paper's assumptions this bus follows (plausibility warnings)
  accessory_power_zero: the paper models no accessories (MODEL.md); a real bus draws 5-15 kW

components:
  engine:
    type: diesel_engine
    shaft: crankshaft
    # the engine: a Euro VI-era diesel, as a 2018-2019 China V/VI city bus has (MODEL.md,
    # decisions 2026-12); maps/diesel_cat3126e_willans.yaml (1999-2003, ~246 g/kWh on the CCBC)
    # stays bundled as the alternative; `hesbus reproduce` shows both
    model: diesel_euro6_lotus_willans
    scaling:
      rated_power_kw: 150
      max_speed_rpm: 3300
      reason: Section 3.4 downsizes the engine to 150 kW as in the HEV.
    inertia_kg_m2: 1.2
    time_constant_s: 0.3
    start_fuel_g: 0                  # the paper counts no fuel for starts beyond cranking (MODEL.md)
  clutch_1:
    type: clutch                       # Table 1 Clutch1: engine to the ring1/sun2 shaft
    shafts: [crankshaft, ring1_sun2]
  pg1:
    type: planetary_gear_set
    sun: sun1
    carrier: carrier
    ring: ring1_sun2
    ring_to_sun_teeth_ratio: 2.6       # Section 3.4, k1; Eq. (14) n_s1 - 3.6 n_j1 + 2.6 n_r1 = 0
    sun_inertia_kg_m2: 0.0           # the paper gives no inertias for the planetary sets;
    carrier_inertia_kg_m2: 0.0       # assumption: small beside the machines' and the engine's
    ring_inertia_kg_m2: 0.0
    mesh_efficiency: 0.98              # assumption: the paper gives none; carrier-held efficiency of a
                                       # sun-planet-ring train, ~0.99 per mesh (Pennestri & Freudenstein,
                                       # ASME J. Mech. Des. 115, 1993)
  pg2:
    type: planetary_gear_set
    sun: ring1_sun2                    # Eq. (14): n_r1 = n_s2
    carrier: carrier                   # Eq. (14): n_j1 = n_j2, a common carrier
    ring: ring2
    ring_to_sun_teeth_ratio: 1.35      # Section 3.4, k2
    sun_inertia_kg_m2: 0.0           # the paper gives no inertias for the planetary sets;
    carrier_inertia_kg_m2: 0.0       # assumption: small beside the machines' and the engine's
    ring_inertia_kg_m2: 0.0
    mesh_efficiency: 0.98              # assumption: as pg1
  clutch_2:
    type: clutch                       # Table 1 Clutch2: locks PG1 (sun 1 to the carrier)
    shafts: [sun1, carrier]
  clutch_3:
    type: brake                        # Table 1 Clutch3: holds ring 2 (Eq. 14's n_r2 = 0)
    shaft: ring2
  brake:
    type: clutch                       # Table 1 Brake: carrier to the drive shaft; open while parked
    shafts: [carrier, drive_shaft]
  mg_gear:
    type: fixed_gear                   # Section 3.4: "both speed ratios of the gear pairs are 1"
    input: mg_shaft
    output: sun1
    ratio: 1.0
    efficiency: 0.98
    inertia_kg_m2: 0.0               # assumption: a gear pair's inertia is small beside the shafts' it joins
  pm_gear:
    type: fixed_gear                   # on the carrier side of the brake (MODEL.md: parking row 1)
    input: pm_shaft
    output: carrier
    ratio: 1.0
    efficiency: 0.98
    inertia_kg_m2: 0.0               # assumption: a gear pair's inertia is small beside the shafts' it joins
  motor_generator:
    type: electric_machine
    shaft: mg_shaft
    model: machine_ac187_losses
    scaling:
      max_power_kw: 55.5
      max_torque_nm: 321
      reason: Section 3.4 halves the HEV's 111 kW / 642 N*m machine (same base speed).
    storage: battery
    inertia_kg_m2: 0.2
    time_constant_s: 0.05
  pump_motor:
    type: hydraulic_pump_motor
    shaft: pm_shaft
    model: pump_motor_pourmovahed_107cc
    displacement_cm3_per_rev: 67.5     # half the HHV's unit
    max_torque_nm: 321
    max_power_kw: 111
    max_speed_rpm: 3600
    reservoir_pressure_bar: 1.0      # the low-pressure reservoir at atmospheric pressure
    storage: accumulator
    inertia_kg_m2: 0.03
  final_drive:
    type: fixed_gear
    input: drive_shaft
    output: axle
    ratio: 7.46                        # Table 2 (MODEL.md decisions, 2026-12)
    efficiency: 0.96
    inertia_kg_m2: 0.0               # assumption: a gear pair's inertia is small beside the shafts' it joins
    notes: The TV's 7.46, as Table 2 gives. Parallel mode 2 (1:1) then reaches 85 km/h at 3300 rpm;
      the power split goes faster, within the M/G's speed limit (6.557, inferred earlier from
      Table 3's top speed, is no longer used).
  wheels:
    type: wheels
    shaft: axle
    radius_m: 0.51
    inertia_kg_m2: 70.0
  friction_brake:
    type: friction_brake
    shaft: axle
  battery:
    type: battery
    open_circuit_voltage_v: 600
    capacity_kwh: 5                    # Section 3.4, halved
    max_c_rate: 10
    internal_resistance_ohm: 0.6       # half the cells in parallel of the HEV's pack: twice the resistance
    soc_min: 0.3
    soc_max: 0.9
    initial_soc: 0.6
  accumulator:
    type: hydraulic_accumulator
    precharge_pressure_bar: 125
    gas_volume_max_l: 63.5             # Section 3.4, halved
    gas_volume_min_l: 31.75
    polytropic_index: 1.4
    efficiency: 0.96
    max_pressure_bar: 360
    initial_pressure_bar: 150

modes:                                 # Table 1, one entry per row
  parallel_1_electric: {table1_row: 1, engaged: [clutch_3, brake], sources_on: [motor_generator, pump_motor]}
  parallel_1:          {table1_row: 2, engaged: [clutch_1, clutch_3, brake], sources_on: [engine, motor_generator, pump_motor]}
  parallel_2:          {table1_row: 3, engaged: [clutch_1, clutch_2, brake], sources_on: [engine, motor_generator]}
  power_split:         {table1_row: 4, engaged: [clutch_1, brake], sources_on: [engine, motor_generator]}
  regeneration_1:      {table1_row: 5, engaged: [clutch_1, clutch_2, brake], sources_on: [motor_generator, pump_motor]}
  regeneration_2:      {table1_row: 6, engaged: [clutch_3, brake], sources_on: [motor_generator, pump_motor]}
  parking_accumulator: {table1_row: 7, engaged: [clutch_1, clutch_3], sources_on: [engine, pump_motor], drives_wheels: false}
  parking_battery:     {table1_row: 8, engaged: [clutch_1], sources_on: [engine, motor_generator], drives_wheels: false}
  # Table 1's second parking row with Clutch 3 engaged as well (MODEL.md: as printed, Clutch 3 and the
  # brake both open, nothing reacts the engine's torque; ``hesbus check`` says so of the row above)
  parking_battery_clutch_3: {table1_row: 8, engaged: [clutch_1, clutch_3], sources_on: [engine, motor_generator], drives_wheels: false}

strategy:
  type: synergy_rule_based             # Section 5.3
  modes:
    electric: parallel_1_electric
    electric_with_engine: parallel_1
    power_split: power_split
    direct: parallel_2
    regeneration_low_speed: regeneration_2
    regeneration_high_speed: regeneration_1
    parking_charge: parking_accumulator
  electric_below_kmh: 20               # v1; assumption (the paper gives no value): the charge balance
                                       # searches it (Section 5.2's way of setting v0 for the HEV)
  parallel_2_above_kmh: 45             # v2; assumption: the engine at 1746 rpm in the 1:1 mode with the
                                       # 7.46 final drive, above its minimum-BSFC speeds at part load
  speed_hysteresis_kmh: 1.0            # assumption: keeps the mode from chattering around v1 and v2
  min_mode_dwell_s: 2.0                # assumption: an AMT-like minimum time in a mode
  regeneration_1_above_kmh: 50         # assumption: regeneration 1 (1:1) above, regeneration 2 below, so the
                                       # M/G turns faster (x2.51) where the wheels turn slowly
  regeneration_min_speed_kmh: 5        # Section 5.3: friction brake alone below 5 km/h
  pump_motor_off_below_bar: 150        # p1; assumption (no value given): 25 bar above the precharge, so the
                                       # P/M stops before the gas is empty
  pump_motor_regeneration_off_above_bar: 320   # p_h; assumption: just below the full 329.9 bar (MODEL.md)
  machine_off_below_soc: 0.35          # assumption: 0.05 above the battery's soc_min
  regeneration_off_above_soc: 0.85     # assumption: 0.05 below the battery's soc_max
  parking_charge_below_bar: 180        # parking charge of the accumulator below this (Section 2.5);
                                       # assumption: above p1 so that it can act (the P/M stops driving
                                       # at p1, so driving never takes the gas below it: at 140 bar the
                                       # rule never fired); an accumulator drained to p1 by launches is
                                       # recharged at the next stop
  parking_engine_speed_rpm: 1500
  equivalent_fuel_conversion_efficiency: 0.30
  balance:
    threshold: electric_below_kmh
    range: [0, 44]
    soc_tolerance: 0.005
    fallback_threshold: parallel_2_above_kmh     # a later parallel mode 2 charges more in the split
    fallback_range: [30, 80]                     # from 30, not 45: with engine starts charged (issue 11)
    # the final SOC on the CCBC jumps across its start at v1 = 19.0 km/h (+0.012 below, -0.019
    # above, with the accumulator cyclic at 320 bar), and v2 from 45 km/h up only charges more;
    # an earlier parallel mode 2 (about 39 km/h, the engine at about 1510 rpm in 1:1) closes it
