# yaml-language-server: $schema=../schemas/map.schema.json
# Loss-model coefficients of a variable-displacement axial-piston pump/motor.
# Numbers from Pourmovahed, Beachley & Fronczak, "Modeling of a hydraulic energy
# regeneration system", J. Dyn. Sys. Meas. Control, 1992 ("manufacturer 107cc"
# set), as used in jwills801/PTO-Comparison (see shared/data/PROVENANCE.md §4).
# No measured efficiency map is public; hesbus computes efficiency from this
# Wilson-type model in hesbus_cli/components/hydraulic.py.
kind: pump_motor_model
name: pump_motor_pourmovahed_107cc
description: >-
  Wilson-type loss model (slip flow, compressibility, viscous, Coulomb and hydrodynamic
  torque losses) of a 107 cm3/rev axial-piston unit; a vehicle scales the displacement and
  hesbus puts it into the formulas with the same coefficients, so each loss goes with its own
  power of it (linearly but for the hydrodynamic torque, d^(5/3), and turbulent slip, d^(2/3));
  the source scales every loss linearly (the difference is measured under fit).
reference:
  paper: Pourmovahed A., Beachley N.H., Fronczak F.J., J. Dyn. Sys. Meas. Control 114 (1992)
  parameter_set: manufacturer_107cc
displacement_cm3_per_rev: 107
coefficients:
  coulomb_friction: 0.0537        # Cf, torque loss Cf*d*dP
  hydrodynamic: 53.6              # Ch, torque loss Ch*x*rho*d^(5/3)*w^2/2
  viscous: 23500                  # Cv, torque loss Cv*mu*d*w
  laminar_slip: 4.26e-9           # Cs, flow loss Cs*d*dP/mu
  turbulent_slip: 0.0             # Cst, flow loss Cst*d^(2/3)*sqrt(2 dP/rho)
fluid:
  dynamic_viscosity_pa_s: 0.02784 # 32e-6 m2/s * 870 kg/m3
  bulk_modulus_pa: 1.7e9
  density_kg_per_m3: 870
fit:
  # -- begin: written by tools/measure_cycle_region.py from ../shared/data; re-run it, do not edit --
  # Efficiency error in points (100 x |eta_hesbus - eta_ref|) of hesbus_cli.components.hydraulic.PumpMotor
  # as the hhv (135 cm3/rev) and hesv (67.5) scale it, against PROVENANCE.md section 4's formulas with the
  # published manufacturer_107cc set, evaluated independently. efficiency_error_points: the source's
  # scaling (the 107 cm3/rev unit's flows and torques times D/107); formula_check_at_unit_displacement: the
  # same formulas with the unit's own displacement (hesbus's scaling; ~0 if it is exact). The two differ
  # in the hydrodynamic torque loss (d^(5/3), not linear in d). alternative_set: how far the other
  # published set moves the efficiency at the same CCBC speed, torque and pressure (model uncertainty;
  # mean_signed > 0: that set is the more efficient; beyond_full_displacement: points it needs x > 1 for,
  # evaluated as they are), and the hhv's CCBC fuel with it.
  grid: "displacement fraction [0.2, 0.4, 0.6, 0.8, 1.0], 300-3600 rpm every 300, 50-350 bar every 50, motoring and pumping, for the hhv's and hesv's units; points where the reference delivers nothing left out"
  ccbc_operating_points: "the hhv's and hesv's CCBC steps with the unit working (torque != 0, speed > 0): gas pressure at the step's start through the accumulator's port loss, the model's own displacement fraction"
  efficiency_error_points:
    grid: {points: 1680, mean_abs: 1.025, max_abs: 11.543}
    ccbc: {points: 1030, mean_abs: 0.084, max_abs: 0.837}
  formula_check_at_unit_displacement:
    grid: {points: 1679, mean_abs: 6.8e-15, max_abs: 3.3e-14}
    ccbc: {points: 1030, mean_abs: 6.8e-15, max_abs: 3.3e-14}
  alternative_set:
    set: uw_madison_107cc
    ccbc: {points: 1030, mean_abs: 12.898, max_abs: 60.271, mean_signed: 12.898, beyond_full_displacement: 244}
    hhv_ccbc_fuel_kg: 1.1803
    hhv_ccbc_fuel_kg_with_set: 1.1377
    hhv_ccbc_fuel_change_pct: -3.6
  # -- end of tools/measure_cycle_region.py's block --
