# yaml-language-server: $schema=../schemas/cycle.schema.json
# Drive cycle description written by `hesbus cycles simplify`: straight lines
# between knots; every sample of the reference trace lies within tolerance_kmh.
kind: drive_cycle
name: commuter_sae_j1376
title: "Commuter phase of SAE J1376"
source: "NREL ADVISOR 2003 data file via huckl3b3rry87/ADVISOR_555 (ADVISOR licence); see shared/data/PROVENANCE.md 1.2 CYC_COMMUTER"
sample_period_s: 1
tolerance_kmh: 0.5
reference:
  file: "commuter_sae_j1376.csv"
  samples: 330
  distance_km: 6.44229
  positive_kinetic_energy_m_per_s2: 0.09384
  max_speed_kmh: 88.514
simplified:
  knots: 20
  distance_km: 6.43901
  positive_kinetic_energy_m_per_s2: 0.09389
  max_deviation_kmh: 0.4598
  distance_error_pct: -0.0510
knots_time_s_speed_kmh:
  - [0, 0]
  - [19, 0]
  - [20, 0.643738]
  - [23, 11.2654]
  - [26, 20.5996]
  - [29, 28.8073]
  - [34, 40.3945]
  - [41, 53.1084]
  - [47, 61.316]
  - [51, 65.8222]
  - [60, 73.547]
  - [67, 77.8923]
  - [74, 81.1109]
  - [91, 85.939]
  - [110, 88.5139]
  - [297, 88.5139]
  - [298, 85.6171]
  - [309, 6.92018]
  - [310, 0]
  - [329, 0]
