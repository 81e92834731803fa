# The realistic ballscrew scenario (config/ballscrew.yaml) with presliding: LuGre friction (Canudas de Wit et al.
# 1995) on its position-dependent breakaway profile and Stribeck curve. tribo-sim and tribo up take one --config:
# this file repeats ballscrew.yaml's keys (keep the two in step) and adds the bristle.
# Use: build/tribo-sim --config config/ballscrew-lugre.yaml, build/tribo up --config config/ballscrew-lugre.yaml
plant:
  mass_kg: 20.0             # moving mass: table, nut, payload, and the screw and rotor inertia reflected
  c: 1.0                    # f_s below is the breakaway force itself
  static_ratio: 1.0         # breakaway = c f_s(x); the Stribeck curve takes it down with speed
  profile: ballscrew        # smooth, 4 harmonics of the lead, its own level and shape backward
  seed: 1
  ballscrew_pitch_m: 0.005  # the paper's lead
  ballscrew_segments: 500   # 10 um segments: 20 encoder counts each, the profile's mean over each
  ballscrew_forward_n: 60   # mean breakaway +x: nut preload drag plus the linear guides
  ballscrew_backward_n: 52  # mean breakaway -x: the two directions differ on real tables
  ballscrew_ripple: 0.15    # first harmonic +-15 % of the level (then 7.5, 3.75, 1.9 %): preload drag
                            # torque varies by tens of percent over a revolution
  coulomb_ratio: 0.8        # Stribeck: friction at speed falls to 80 % of breakaway
  stribeck_velocity_mps: 0.002
  viscous_n_s_per_m: 100    # 10 N at 0.1 m/s (grease)
  friction_model: lugre     # presliding: an elastic contact below breakaway
  lugre_sigma0_n_per_m: 3.0e7      # 2 um of presliding at the 60 N mean breakaway (ballscrews and guides: 1-10 um)
  lugre_sigma1_n_s_per_m: 2.4e4    # bristle damping ratio 0.5 on the 20 kg table: 2 * 0.5 * sqrt(sigma0 m)
  lugre_damping_speed_mps: 0.001   # the bristle damping fades above 1 mm/s (passivity)
  travel_min_m: 0.0         # a 300 mm stage
  travel_max_m: 0.3
  max_speed_mps: 0.3        # overspeed trip: 90 mm/s screw speed limit x 3 (the strokes peak at 0.11 m/s)
  initial_position_m: 0.1
  encoder_resolution_m: 0.5e-6  # 10 000 counts per revolution on the 5 mm lead
  position_noise_m: 0.1e-6      # vibration and interpolation noise, standard deviation
  force_limit_n: 1000
controller:
  scheme: position
  kp_n_per_m: 12500         # m (2 pi 4 Hz)^2: a 4 Hz position loop on 20 kg
  kd_n_s_per_m: 800         # damping ratio 0.8
  k: 50                     # observer: error decays at 2 k |v| f_s / m, 15 /s at 50 mm/s
  mu: 2
  mass_kg: 20.0
  c_hat_initial: 0.0
  force_limit_n: 800
  c_hat_max: 4                   # c^ in [0, 4]
  following_error_m: 0.015       # envelope: 10 mm steps, 1.5 steps at rest ...
  following_error_per_speed_s: 0.05  # ... plus 50 ms of travel at speed
  travel_min_m: 0.01             # soft limits 10 mm inside the end stops
  travel_max_m: 0.29
  max_speed_mps: 0.25            # the strokes peak at 0.11 m/s (tribo-sim)
  profile: plant            # replace by a measured file: controller.profile=runs/cal/profile.csv
  velocity_deadband_mps: 0.0011  # two counts per period: a table at rest reads +-1 count now and then
  standstill_tolerance_m: 2.0e-6 # with controller.standstill=breakaway: four counts
  standstill_speed_mps: 0.0      # friction falls 20 % within 2 mm/s (Stribeck): push at rest only
reference:
  low_m: 0.1
  high_m: 0.11              # 10 mm strokes, two leads
  period_s: 4.0
run:
  duration_s: 20
