# yaml-language-server: $schema=../schemas/vehicle.schema.json
# The paper's hydraulic hybrid bus (HHV), Section 3.2: the TV with a 222 kW /
# 642 N·m hydraulic pump/motor behind the gearbox, joined to the propeller shaft
# by a fixed-ratio gear, and a 127 L (gas) bladder accumulator.
kind: vehicle
name: hhv
description: Parallel hydraulic hybrid bus, 199 kW engine, 222 kW pump/motor behind the 6-speed AMT (paper Section 3.2)
powertrain: parallel_hybrid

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
      rated_power_kw: 199
      max_speed_rpm: 3300
      reason: Section 3.2 keeps the TV's 199 kW engine (the accumulator stores too little
        to downsize it).
    inertia_kg_m2: 1.5
    time_constant_s: 0.3
    start_fuel_g: 0                  # the paper counts no fuel for starts beyond cranking (MODEL.md)
  clutch:
    type: friction_clutch
    input: crankshaft
    output: gearbox_input
  gearbox:
    type: gearbox
    input: gearbox_input
    output: propeller_shaft
    ratios: [6.765, 3.794, 2.26, 1.424, 1.0, 0.879]
    efficiencies: [0.95, 0.95, 0.95, 0.95, 0.98, 0.96]
    shift_schedule:
      upshift_speed_kmh: [9.5, 17.0, 28.5, 45.2, 64.4]
      downshift_speed_kmh: [8.1, 13.7, 21.7, 30.9, 35.2]
    shift_time_s: 0.6
    input_inertia_kg_m2: 0.1
  pump_motor:
    type: hydraulic_pump_motor
    shaft: pm_shaft
    model: pump_motor_pourmovahed_107cc   # maps/pump_motor_pourmovahed_107cc.yaml (Pourmovahed et al. 1992)
    displacement_cm3_per_rev: 135
    max_torque_nm: 642                    # Section 3.2
    max_power_kw: 222                     # Section 3.2 (base speed 3302 rpm)
    max_speed_rpm: 3600                   # assumption: rated speed of a 135 cm3/rev axial-piston unit
    reservoir_pressure_bar: 1.0
    storage: accumulator
    inertia_kg_m2: 0.05
    notes: 135 cm3/rev gives 642 N*m at the full accumulator's port pressure (about 323 bar)
      after the unit's own torque losses; Eq. (9) alone would need 122 cm3/rev at 33 MPa (MODEL.md).
  coupling_gear:
    type: fixed_gear
    input: pm_shaft
    output: propeller_shaft
    ratio: 1.0
    efficiency: 0.97
    inertia_kg_m2: 0.0               # assumption: a gear pair's inertia is small beside the shafts' it joins
    notes: Ratio 1 -- Table 3's 31.13 % grade at 15 km/h is the TV's 24.48 % plus about 9 kN
      at the wheels, 642 N*m x 7.46 / 0.51 m at ratio 1.
  final_drive:
    type: fixed_gear
    input: propeller_shaft
    output: axle
    ratio: 7.46
    efficiency: 0.96
    inertia_kg_m2: 0.1
  wheels:
    type: wheels
    shaft: axle
    radius_m: 0.51
    inertia_kg_m2: 70.0
  brake:
    type: friction_brake
    shaft: axle
  accumulator:
    type: hydraulic_accumulator
    precharge_pressure_bar: 125          # Section 3.2
    gas_volume_max_l: 127                # Section 3.2
    gas_volume_min_l: 63.5               # Section 3.2 (fluid capacity 63.5 L)
    polytropic_index: 1.4                # Eq. (10), adiabatic
    efficiency: 0.96                     # Section 3.2, round trip
    max_pressure_bar: 360                # Section 3.2
    initial_pressure_bar: 150            # starts at p1, the level the strategy drains it to

strategy:
  type: parallel_rule_based              # Section 5.1
  machine: pump_motor
  machine_alone_above_kmh: 0             # unused: the HHV has no P0 rule (machine_alone_below_kw)
  # machine_first_below_kmh omitted: the P/M drives first at every speed until p1
  machine_off_below: {pressure_bar: 150}     # p1; assumption (the paper gives no value): 25 bar above
                                             # the precharge, so the P/M stops before the gas is empty
  regeneration_off_above: {pressure_bar: 325}  # p_h; assumption, just below the full 329.9 bar
  regeneration_min_speed_kmh: 5
  stop_engine_when_not_needed: true
  equivalent_fuel_conversion_efficiency: 0.30
