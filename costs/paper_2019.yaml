# yaml-language-server: $schema=../schemas/cost.schema.json
# The five-year ownership cost of the paper's Section 6.2 (Eq. 15).
# Every price is the paper's; the free axes x and y (the hydraulic system and
# the motor system, thousand USD per 100 kW of rated power) are the map's axes.
kind: costs
name: paper_2019
description: Five years at 80 000 km a year, Chinese diesel price, the paper's engine and cell prices
source: Paper Section 6.2 (80 000 km/year, 0.93 USD/L, 6000 USD for 199 kW, 4500 USD for 150 kW, 140 USD/kWh)
period_years: 5
distance_km_per_year: 80000
fuel_price_usd_per_l: 0.93
# Not in the paper (its buses burn diesel): for a battery-electric bus. Jiangxi's price
# bureau capped e-bus charging at 1.36 CNY/kWh, electricity and charging service included
# (Xinhua, December 2014), under NDRC's rule that bus charging stations pay the
# large-industry tariff; at 6.9 CNY/USD (2019) that is 0.197 USD/kWh. An operator charging
# at its own depot pays the tariff alone, less: this is an upper bound.
electricity_price_usd_per_kwh: 0.197
electricity_price_source: Jiangxi e-bus charging cap 1.36 CNY/kWh incl. service (Xinhua 2014), 6.9 CNY/USD
engine_prices:                     # linear between ratings, refused outside them
  - {rated_power_kw: 150, price_usd: 4500}
  - {rated_power_kw: 199, price_usd: 6000}
battery_cell_price_usd_per_kwh: 140
battery_packs: fractional          # packs worn out over the period, as Eq. (15) counts them; "whole" buys whole packs
fuel_reference: lowest             # fuel costed relative to the bus that burns least; "none" for the whole fuel bill
fuel_basis: equivalent             # equivalent fuel (the battery's SOC change counted), as Table 5's improvement
system_power_unit_kw: 100
map:
  x_max_thousand_usd_per_100kw: 10
  y_max_thousand_usd_per_100kw: 10
  points: 201
