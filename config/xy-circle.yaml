# The circular test (ISO 230-4, the ballbar test) on an XY table of two realistic ballscrew axes: an overlay on
# config/ballscrew.yaml (each axis is that stage, with its own profile: plant.seed + axis).
# Use: build/tribo-sim --config config/ballscrew.yaml --config config/xy-circle.yaml --schemes none,constant,position
#      build/tribo up --config config/ballscrew.yaml --config config/xy-circle.yaml
# The report (report.md, summary.json "circle", circle.png) gives the circular deviation, the quadrant glitch at
# each axis reversal and the polar plot of the radial error.
run:
  axes: 2                   # axis 0 = X, axis 1 = Y
  duration_s: 20            # the lead-in and two revolutions
reference:
  shape: circle
  low_m: 0.1                # both axes start here (plant.initial_position_m): the circle's 180 deg point
  radius_m: 0.05            # 50 mm: X in [0.1, 0.2] m, Y in [0.05, 0.15] m
  feed_mps: 0.0333333333    # 2 m/min, a typical ballbar feed: 9.4 s per revolution
  lead_in_s: 1.0
controller:
  # A machine tool's position loop: 10 Hz on the 20 kg axis (the single-axis scenario's 4 Hz loop would need
  # 60 N / 12 500 N/m = 4.8 mm of error to break an axis away at each reversal).
  kp_n_per_m: 79000         # m (2 pi 10 Hz)^2
  kd_n_s_per_m: 2000        # damping ratio 0.8
