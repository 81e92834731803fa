# A controller preset for a machine's moves and contours (point-to-point strokes, the circle), measured no further
# than its breakaway profile (tribo calibrate breakaway, both directions) and its speed curve (tribo calibrate
# speed): only controller.* keys, so it goes after the table's own file, before tribo tune's tuned.yaml:
#   build/tribo-sim --config <axis>.yaml --config config/controller-feedforward.yaml --config friction.yaml \
#                   --config tuned.yaml --set controller.profile=runs/cal-{axis}/profile.csv
# Each setting with its reason; docs/circle.md compares it with the other schemes on the two-mass circle.
controller:
  scheme: asymmetric            # each direction its own measured profile: the ballscrew's 60 N forward and 52 N
                                # backward differ by more than c^ can take up at each reversal
  observer_update: exact        # as the robust preset: cannot go unstable at speed
  observer_input: applied       # ... right under any loop delay
  presliding_adapt_after_m: 2.0e-5  # ... learn only 20 um past a reversal
  rest_direction: feedforward   # the compensation takes the reference's direction whenever it moves (a CNC's
                                # friction feedforward on the commanded velocity), none while it holds: at a
                                # reversal it swings with the reference instead of waiting for the table to move
                                # (the quadrant glitch), and at rest it does not switch with the encoder's counts
  feedforward_band_mps: 1.0e-4  # ... turning through 0.1 mm/s of the reference's speed: 9 ms at the circle's
                                # reversal (2 m/min on R 50 mm), so the swing of twice the friction does not kick
                                # a screw's axial mode (G on the two-mass circle: a step 49 um, 0.03 mm/s 38,
                                # 0.1 31, 1 mm/s 37; docs/circle.md)
  standstill: off               # no push at rest: with the reference holding the table rests where friction holds
                                # it, and every push tried at a tuned loop's gains hunts (docs/tuning.md)
  phase_candidates: 0           # no phase tracking: on the two-mass circle it cost G 31 against 24 um with the
                                # true profile, 67 against 42 um with the scans' (2026-12-24, at 0 delay)
# The screw's wind-up (controller.lead_stiffness_n_per_m) is the axis's: tribo tune writes it for a two-mass axis
# read at the motor.
