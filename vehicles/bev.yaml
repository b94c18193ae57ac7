# yaml-language-server: $schema=../schemas/vehicle.schema.json
# A battery-electric 12 m city bus on the paper's chassis and road load, for comparison
# with the paper's four buses.  Not in the paper: every value is a cited figure or a
# stated assumption.
kind: vehicle
name: bev
description: Battery-electric city bus, 200 kW traction machine on a fixed 12:1 reduction, 300 kWh Li-ion pack
powertrain: battery_electric

chassis:
  mass_kg: 18000
  # 15 500 kg (the paper's bus, Table 2) + 2 500 kg for the pack: 300 kWh at 120 Wh/kg at
  # pack level (LFP bus packs, cells, modules, cooling and casing together: 100-150 Wh/kg).
  # The diesel engine, gearbox and fuel the pack replaces (about 1 t) are not taken off:
  # the paper's 15.5 t does not say what it contains, and a heavier bus errs on the safe side.
  gravity_m_per_s2: 9.81
  road_load:
    model: psi_polynomial        # Eq. (1), read as MODEL.md does; the paper's coefficients
    b0: 6.6295406e-3
    b1_per_kmh: 1.96293e-4
    b2_per_kmh2: 4.80351e-7
  driven_axle_load_fraction: 0.63
  adhesion_coefficient: 0.7
  accessory_power_kw: 0.0        # as the paper's buses (it models no accessories)

acknowledged:                    # the paper's assumptions this bus follows (plausibility warnings)
  accessory_power_zero: as the paper's buses (they model no accessories), to compare like with like; a real bus draws 5-15 kW

components:
  traction_machine:
    type: electric_machine
    shaft: machine_shaft
    model: machine_ac187_losses      # maps/machine_ac187_losses.yaml, the fitted 187 kW bus traction machine
    scaling:
      max_power_kw: 200
      max_torque_nm: 1200
      reason: A central traction machine of a 12 m bus, about 200 kW peak (e.g. 160-250 kW in
        today's 12 m buses); 1200 N*m gives, through 12:1, about 27 kN at the wheels, 15 %
        grade for 18 t. Base speed 1592 rpm, speed limit 8790 rpm after scaling.
    storage: battery
    inertia_kg_m2: 0.6               # assumption: rotor of a 200 kW machine
    time_constant_s: 0.05            # Eq. (3) 1/lambda_m, as the paper's M/G (assumption)
  reduction:
    type: fixed_gear
    input: machine_shaft
    output: propeller_shaft
    ratio: 1.609
    efficiency: 0.97
    inertia_kg_m2: 0.0               # assumption: a gear pair's inertia is small beside the shafts' it joins
    notes: Ratio 1.609 with the 7.46 final drive gives 12.0 overall; 80 km/h puts the
      machine at 5000 rpm.
  final_drive:
    type: fixed_gear
    input: propeller_shaft
    output: axle
    ratio: 7.46                      # the paper's final drive (Table 2)
    efficiency: 0.96
    inertia_kg_m2: 0.1
  wheels:
    type: wheels
    shaft: axle
    radius_m: 0.51                   # Table 2
    inertia_kg_m2: 70.0              # as the paper's buses
  brake:
    type: friction_brake
    shaft: axle
  battery:
    type: battery
    open_circuit_voltage_v: 600      # the paper's battery voltage (Section 3.3)
    capacity_kwh: 300
    # 12 m depot-charged buses carry 240 kWh (Solaris Urbino 12 electric for Berlin's BVG,
    # Railway Gazette 2018) to about 400 kWh (a typical 40-foot bus, CUTRIC's testimony to
    # Canada's House of Commons transport committee, 2023); 300 kWh lies between (500 Ah).
    max_c_rate: 2                    # assumption: energy cells, 1000 A; the machine needs at most ~400 A
    internal_resistance_ohm: 0.03
    # assumption: the HEV's cells (0.3 ohm for 16.7 Ah) scaled to 500 Ah would give 0.01 ohm;
    # energy cells have about three times the specific resistance of power cells
    soc_min: 0.1
    soc_max: 0.95
    initial_soc: 0.9                 # assumption: leaves the depot charged, as in service

strategy:
  type: regenerative_braking
  regeneration_min_speed_kmh: 5      # as the paper's strategies (Sections 5.1-5.3): friction only below 5 km/h
