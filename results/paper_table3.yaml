# yaml-language-server: $schema=../schemas/results.schema.json
# The paper's Table 3 (dynamic performance of the four buses), as printed.
kind: performance_results
name: paper_table3
source: Paper Table 3
vehicles:
  - {vehicle: tv, accel_0_40_s: 8.03, max_grade_15kmh_pct: 24.48, top_speed_kmh: 96.69}
  - {vehicle: hhv, accel_0_40_s: 4.78, max_grade_15kmh_pct: 31.13, top_speed_kmh: 96.69}
  - {vehicle: hev, accel_0_40_s: 5.87, max_grade_15kmh_pct: 24.22, top_speed_kmh: 96.69}
  - {vehicle: hesv, accel_0_40_s: 5.69, max_grade_15kmh_pct: 25.71, top_speed_kmh: 96.69}
