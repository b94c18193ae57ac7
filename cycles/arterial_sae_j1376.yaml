# yaml-language-server: $schema=../schemas/cycle.schema.json
# Drive cycle description written by `hesbus cycles simplify`: straight lines
# between knots; every sample of the reference trace lies within tolerance_kmh.
kind: drive_cycle
name: arterial_sae_j1376
title: "Arterial phase of SAE J1376"
source: "NREL ADVISOR 2003 data file via huckl3b3rry87/ADVISOR_555 (ADVISOR licence); see shared/data/PROVENANCE.md 1.2 CYC_ARTERIAL"
sample_period_s: 1
tolerance_kmh: 0.5
reference:
  file: "arterial_sae_j1376.csv"
  samples: 292
  distance_km: 3.22057
  positive_kinetic_energy_m_per_s2: 0.39714
  max_speed_kmh: 64.374
simplified:
  knots: 58
  distance_km: 3.21764
  positive_kinetic_energy_m_per_s2: 0.39750
  max_deviation_kmh: 0.4292
  distance_error_pct: -0.0909
knots_time_s_speed_kmh:
  - [0, 0]
  - [19, 0]
  - [20, 0.643738]
  - [23, 11.7482]
  - [26, 21.5652]
  - [30, 32.5087]
  - [33, 39.5899]
  - [37, 47.6366]
  - [40, 52.7865]
  - [44, 58.5801]
  - [49, 64.3738]
  - [71, 64.3738]
  - [72, 62.7644]
  - [80, 5.47177]
  - [81, 0]
  - [87, 0]
  - [88, 1.44841]
  - [91, 12.5529]
  - [94, 22.048]
  - [97, 30.4166]
  - [101, 40.0727]
  - [105, 47.9585]
  - [108, 53.1084]
  - [114, 61.316]
  - [117, 64.3738]
  - [139, 64.3738]
  - [140, 61.316]
  - [148, 4.18429]
  - [149, 0]
  - [155, 0]
  - [156, 2.25308]
  - [159, 13.1966]
  - [162, 22.6917]
  - [165, 31.0603]
  - [168, 38.3024]
  - [172, 46.51]
  - [175, 51.8209]
  - [182, 61.6379]
  - [185, 64.3738]
  - [207, 64.3738]
  - [208, 59.8676]
  - [216, 2.73589]
  - [217, 0]
  - [223, 0]
  - [224, 3.05775]
  - [226, 10.4607]
  - [230, 23.3355]
  - [235, 36.3712]
  - [238, 42.9695]
  - [243, 52.1427]
  - [249, 60.6723]
  - [252, 64.0519]
  - [253, 64.3738]
  - [275, 64.3738]
  - [276, 58.4192]
  - [284, 1.28747]
  - [285, 0]
  - [291, 0]
