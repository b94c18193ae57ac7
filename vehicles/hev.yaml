# yaml-language-server: $schema=../schemas/vehicle.schema.json
# The paper's hybrid electric bus (HEV), Section 3.3: the TV with a downsized
# 150 kW engine and a 111 kW / 642 N·m motor/generator behind the gearbox,
# joined to the propeller shaft by a fixed-ratio gear; a 600 V, 10 kWh Li-ion battery.
kind: vehicle
name: hev
description: Parallel hybrid electric bus, 150 kW engine, 111 kW M/G behind the 6-speed AMT (paper Section 3.3)
powertrain: parallel_hybrid

chassis:
  mass_kg: 15500                 # Table 2; the paper ignores the hybrid parts' mass (Section 4.5)
  gravity_m_per_s2: 9.81
  road_load:
    model: psi_polynomial        # Eq. (1) as MODEL.md reads it
    b0: 6.6295406e-3
    b1_per_kmh: 1.96293e-4
    b2_per_kmh2: 4.80351e-7
  driven_axle_load_fraction: 0.63
  adhesion_coefficient: 0.7
  accessory_power_kw: 0.0        # the paper models no accessories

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
      reason: Section 3.3 downsizes the engine to 150 kW (the CCBC needs at most 137.1 kW);
        the same fitted model as the TV's 199 kW engine, the same 3300 rpm so that the top
        speed stays 96.7 km/h as in Table 3.
    inertia_kg_m2: 1.2               # assumption: smaller engine than the TV's (1.5)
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
  motor_generator:
    type: electric_machine
    shaft: mg_shaft
    model: machine_ac187_losses      # maps/machine_ac187_losses.yaml, fitted to the 187 kW bus traction motor
    scaling:
      max_power_kw: 111
      max_torque_nm: 642
      reason: Section 3.3 rates the M/G 111 kW, 642 N*m (base speed 1651 rpm).
    storage: battery
    inertia_kg_m2: 0.4               # assumption: rotor of a 110 kW bus machine
    time_constant_s: 0.05            # Eq. (3) 1/lambda_m; assumption
  coupling_gear:
    type: fixed_gear
    input: mg_shaft
    output: propeller_shaft
    ratio: 1.0
    efficiency: 0.97
    inertia_kg_m2: 0.0               # assumption: a gear pair's inertia is small beside the shafts' it joins
    notes: Ratio 1 -- Table 3 gives the HEV 24.22 % at 15 km/h against the TV's 24.48 % with
      a 25 % smaller engine; the M/G must make up about 9 kN at the wheels, which is
      642 N*m x 7.46 / 0.51 m = 9.4 kN at ratio 1. At 96.7 km/h the M/G then turns
      3750 rpm, inside its speed range (9125 rpm after scaling).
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
  battery:
    type: battery
    open_circuit_voltage_v: 600      # Section 3.3
    capacity_kwh: 10                 # Section 3.3 (16.67 Ah)
    max_c_rate: 10                   # Section 3.3 (166.7 A)
    internal_resistance_ohm: 0.3     # assumption: ~165 power cells of 16.7 Ah at ~1.8 mOhm in series
    soc_min: 0.3
    soc_max: 0.9
    initial_soc: 0.6

strategy:
  type: parallel_rule_based          # Section 5.2
  machine: motor_generator
  machine_first_below_kmh: 25        # v0; the paper tunes it so that the SOC ends where it began (Section
                                     # 5.2): the charge balance searches it; 25 is only the start
  machine_alone_below_kw: 15         # P0; assumption (the paper gives no value)
  machine_alone_above_kmh: 0         # where Section 5.2's "high-speed conditions" for P0 begin: above v0.
                                     # With 45 km/h (the HESV's v2) the charge balance on the CCBC fails:
                                     # the final SOC jumps across its start at v0 = 19 km/h (-0.007 below,
                                     # positive above) and P0 no longer acts below 45 km/h to close it
  machine_off_below: {soc: 0.35}     # assumption: 0.05 above the battery's soc_min
  regeneration_off_above: {soc: 0.85}  # assumption: 0.05 below the battery's soc_max
  regeneration_min_speed_kmh: 5      # Section 5.2: friction brake alone below 5 km/h
  stop_engine_when_not_needed: true
  equivalent_fuel_conversion_efficiency: 0.30
  # fuel -> battery energy: engine ~35 % x generating ~90 % x charging ~95 %
  balance:
    threshold: machine_first_below_kmh
    range: [0, 60]
    soc_tolerance: 0.005
    fallback_threshold: machine_alone_below_kw   # where v0 alone cannot balance (fast cycles)
    fallback_range: [0, 15]
