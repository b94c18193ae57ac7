#!/usr/bin/env bash
# Regenerate the bundled cycle descriptions in cycles/ from the reference traces
# in ../shared/data/cycles with `hesbus cycles simplify` (tolerance 0.5 km/h).
# The reference traces stay in ../shared; only the knots are committed.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
data=${1:-$here/../shared/data/cycles}
tol=0.5
advisor="NREL ADVISOR 2003 data file via huckl3b3rry87/ADVISOR_555 (ADVISOR licence); see shared/data/PROVENANCE.md 1.2"
while IFS='|' read -r stem name title source; do
  [ -z "$stem" ] && continue
  hesbus cycles simplify "$data/$stem.csv" --out "$here/cycles/$stem.yaml" --name "$name" \
    --title "$title" --source "$source" --tolerance-kmh "$tol"
  # the bundled files name their schema for editors (hesbus_cli/loader/file_schemas.py)
  sed -i '1i # yaml-language-server: $schema=../schemas/cycle.schema.json' "$here/cycles/$stem.yaml"
done <<LIST
china_city_bus_ccbc|ccbc|China city bus cycle (CCBC), GB/T 19754, 1314 s|lryz0612/DRL-Energy-Management Standard_ChinaCity.mat (1 Hz, m/s); see shared/data/PROVENANCE.md 1.1
manhattan_bus|manhattan_bus|Manhattan bus cycle, WVU (Clark et al. 2000)|$advisor CYC_MANHATTAN
orange_county_bus|orange_county_bus|Orange County (OCTA) bus cycle, WVU via CARB|$advisor CYC_OCC
cbd_bus_sae_j1376|cbd_bus_sae_j1376|Central Business District bus cycle (SAE J1376), 1 Hz|$advisor CYC_CBDBUS
new_york_bus|new_york_bus|New York bus cycle, WVU|$advisor CYC_NewYorkBus
nyc_composite|nyc_composite|New York City composite schedule, WVU|$advisor CYC_NYCCOMP
arterial_sae_j1376|arterial_sae_j1376|Arterial phase of SAE J1376|$advisor CYC_ARTERIAL
commuter_sae_j1376|commuter_sae_j1376|Commuter phase of SAE J1376|$advisor CYC_COMMUTER
denver_16th_st_mall_bus|denver_16th_st_mall_bus|Denver 16th Street Mall bus route (NREL)|$advisor CYC_BUSRTE
nuremberg_bus_route36|nuremberg_bus_route36|Nuremberg bus route 36 (Siemens)|$advisor CYC_NurembergR36
london_bus_ukbus6|london_bus_ukbus6|London bus route (Cranfield/Newbus, UKBUS6)|$advisor CYC_UKBUS6
wvu_city|wvu_city|West Virginia University city cycle (heavy vehicles)|$advisor CYC_WVUCITY
wvu_suburban|wvu_suburban|West Virginia University suburban cycle|$advisor CYC_WVUSUB
wvu_interstate|wvu_interstate|West Virginia University interstate cycle|$advisor CYC_WVUINTER
udds_hdv|udds_hdv|EPA urban dynamometer driving schedule for heavy-duty vehicles|$advisor CYC_UDDSHDV
nyc_truck|nyc_truck|New York City truck schedule|$advisor CYC_NYCTRUCK
LIST
