# Several mistakes in one file (issue 15): all are reported in one run.
# Every value is either the paper's (cited) or a stated assumption.
kind: vehicle
name: tv
description: Conventional diesel city bus, 199 kW / 3300 rpm engine, 6-speed AMT (paper Table 2)
powertrain: conventional

chassis:
  mass_kg: heavy                 # Table 2 gross weight
  gravity_m_per_s2: 9.81
  road_load:
    model: psi_polynomial        # Eq. (1), read as MODEL.md does (b0 rolling, b2 on u²)
    b0: 6.6295406e-3
    b1_per_kmh: 1.96293e-4
    b2_per_kmh2: 4.80351e-7
    notes: The paper prints these against b2, b1, b0; read literally the bus would meet
      sixteen times its weight at 50 km/h, so the order is reversed (MODEL.md).
  # Rotating masses come from the inertias declared on the components below.
  driven_axle_load_fraction: 0.63  # assumption: rear drive axle of a two-axle 12 m bus
  adhesion_coeficient: 0.7        # assumption: dry asphalt
  accessory_power_kw: 0.0          # the paper models no accessories (MODEL.md); a real bus draws 5-15 kW

acknowledged:                    # the paper's assumptions this bus follows (plausibility warnings)
  accessory_power_zero: the paper models no accessories (MODEL.md); a real bus draws 5-15 kW

components:
  engine:
    type: diesel_engine
    shaft: crankshaft
    # the engine: a Euro VI-era diesel, as a 2018-2019 China V/VI city bus has (MODEL.md,
    # decisions 2026-12); maps/diesel_cat3126e_willans.yaml (1999-2003, ~246 g/kWh on the CCBC)
    # stays bundled as the alternative; `hesbus reproduce` shows both
    model: diesel_euro6_lotus_willans   # maps/diesel_euro6_lotus_willans.yaml, fitted to the LOTUS Euro VI map
    scaling:
      rated_power_kw: 199
      max_speed_rpm: 3300
      reason: Table 2 gives 199 kW / 3300 rpm; the top speed of Table 3 (96.69 km/h) is
        3300 rpm in sixth gear, so 3300 rpm is the maximum engine speed. The model's
        map (374 kW, 2004 rpm) is scaled in speed and torque to that rating, as ADVISOR does.
    # idle_speed_rpm defaults to the model's lowest speed after scaling (575 rpm x 1.647 = 947 rpm)
    inertia_kg_m2: 1.5               # assumption: crankshaft and flywheel of a 6-8 L bus diesel
    time_constant_s: 0.3             # Eq. (2) torque lag; assumption for a turbocharged diesel
    start_fuel_g: 0                  # the paper counts no fuel for starts beyond cranking (MODEL.md)
  clutch:
    type: friction_clutch
    input: crankshaft
    output: gearbox_input
  gearbox:
    type: gearbox
    input: gearbox_input
    output: propeller_shaft
    ratios: [6.765, 3.794, 2.26, 1.424, 1.0, 0.879]          # Table 2
    efficiencies: [0.95, 0.95, 0.95, 0.95, 0.98, 0.96]       # assumption: indirect gears 95 %, direct 98 %
    shift_schedule:                                          # Table 4 (engine near 2500 rpm up, 1200 rpm down)
      upshift_speed_kmh: [9.5, 17.0, 28.5, 45.2, 64.4]
      downshift_speed_kmh: [8.1, 13.7, 21.7, 30.9, 35.2]
    shift_time_s: 0.6                # assumption: torque interruption of an AMT shift
    input_inertia_kg_m2: 0.1         # assumption: clutch disc and input shaft
  final_drive:
    type: fixed_gear
    input: propeller_shaft
    output: axle
    ratio: 7.46                      # Table 2
    efficiency: 1.4                  # assumption: hypoid rear axle
    inertia_kg_m2: 0.1               # assumption: propeller shaft and pinion
  wheels:
    type: wheels
    shaft: axle
    radius_m: -0.51                   # Table 2
    inertia_kg_m2: 70.0              # assumption: six 22.5-inch wheels with tyres, drums and axle shafts
  brake:
    type: friction_brake
    shaft: axle
