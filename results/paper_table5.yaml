# yaml-language-server: $schema=../schemas/results.schema.json
# The paper's Table 5 as printed (CCBC), to cost the paper's own buses with
# hesbus cost --results paper_table5, and to set hesbus's results beside them.
kind: results
name: paper_table5
source: Paper Table 5 (Simulink/Driveline, Chinese urban bus cycle)
notes: >
  The paper gives no equivalent fuel for the TV and the HHV; their engine fuel
  stands for it.  The cycle distance is MODEL.md's 5.8976 km
  (80 000 km x 5 years = 67 824 cycles).
cycle: ccbc
cycle_distance_km: 5.8976
# Table 5 prints one decimal: two buses 0.1 L/100 km apart (HEV 22.0, HESV 21.9) are
# within its rounding, so a cost counts no fuel difference between them (the paper's own
# Eq. 15 does not either: its HEV constant is engine + packs alone)
fuel_resolution_l_per_100km: 0.1
reference: tv
vehicles:
  - vehicle: tv
    engine_fuel_l_per_100km: 31.8
  - vehicle: hhv
    engine_fuel_l_per_100km: 22.7
    fuel_economy_improvement_pct: 28.8
  - vehicle: hev
    engine_fuel_l_per_100km: 22.0
    equivalent_fuel_l_per_100km: 22.0
    battery_life_cycles: 22591
    fuel_economy_improvement_pct: 30.9
  - vehicle: hesv
    engine_fuel_l_per_100km: 21.7
    equivalent_fuel_l_per_100km: 21.9
    battery_life_cycles: 14269
    fuel_economy_improvement_pct: 31.3
