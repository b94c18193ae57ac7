# yaml-language-server: $schema=../schemas/profile.schema.json
# The simplifications the paper's Table 3 appears to make, as one overlay applied to every
# bus alike (never tuned per bus).  hesbus's own defaults are the physical values in each
# vehicle file (0.6 s AMT shifts, Eq. (2)/(3) torque lags, every rotor's inertia); this
# profile takes them out where the paper gives nothing to put in:
# - Eq. (13)'s rotating-mass coefficient delta = 1: no rotating inertia (the paper names
#   delta but gives no value);
# - no gear-shift interruption (Table 4 gives the shift speeds, not the shift time);
# - no torque lag (Eqs. 2 and 3 give the lag's form, not its time constants).
kind: profile
name: paper_idealised
description: Table 3 as the paper appears to compute it - delta = 1, no shift time, no torque lag
chassis:
  rotating_mass_factor: 1.0
components:                   # by component type: every component of that type in the bus
  gearbox: {shift_time_s: 0.0}
  diesel_engine: {time_constant_s: 0.0}
  electric_machine: {time_constant_s: 0.0}
