# The realistic ballscrew as two masses (issue 28): an overlay on config/ballscrew.yaml. The same 20 kg axis, split
# into its motor side (rotor, coupling and screw inertia reflected through the 5 mm lead) and its table, joined by
# the screw's axial stiffness; the encoder on the motor, as on most ballscrew axes. The values are our choice of a
# typical axis, stated here and in docs/tuning.md: the split puts 40 % of the moving mass on the motor side
# (J = 8 kg / (2 pi / 5 mm)^2 = 5.1e-6 kg m^2); the stiffness puts the first axial mode at 150 Hz, in the 50-200 Hz
# range machine-tool feed drives show (issue 28); the damping gives that mode a damping ratio of 3 %.
# Use: build/tribo-sim --config config/ballscrew.yaml --config config/ballscrew-two-mass.yaml
plant:
  mass_kg: 12.0                   # the table: carriage, nut and payload
  motor_mass_kg: 8.0              # the motor side, reflected: J (2 pi / lead)^2
  screw_stiffness_n_per_m: 4.264e6  # (2 pi 150 Hz)^2 / (1 / 8 kg + 1 / 12 kg): the mode at 150 Hz
  screw_damping_n_s_per_m: 271    # 2 0.03 sqrt(k 4.8 kg): 3 % of critical damping of the mode
  feedback: motor                 # a rotary encoder through the lead (plant.feedback=table: a linear scale)
