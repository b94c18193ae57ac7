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
  the losses scale with it (linearly, as the source does).
reference:
  paper: Pourmovahed A., Beachley N.H., Fronczak F.J., J. Dyn. Sys. Meas. Control 114 (1992)
  parameter_set: manufacturer_107cc
displacement_cm3_per_rev: 107
coefficients:
  coulomb_friction: 0.0537        # Cf, torque loss Cf*d*dP
  hydrodynamic: 53.6              # Ch, torque loss Ch*x*rho*d^(5/3)*w^2/2
  viscous: 23500                  # Cv, torque loss Cv*mu*d*w
  laminar_slip: "small"          # Cs, flow loss Cs*d*dP/mu
  turbulent_slip: 0.0             # Cst, flow loss Cst*d^(2/3)*sqrt(2 dP/rho)
fluid:
  dynamic_viscosity_pa_s: 0.02784 # 32e-6 m2/s * 870 kg/m3
  bulk_modulus_pa: 1.7e9
  density_kg_per_m3: 870
