# The paper's simulation (section 4), with every parameter tribo would use by default spelled out.
# Use: build/tribo up --config config/paper.yaml, build/tribo-sim --config config/paper.yaml
# Any key can also be set on the command line: --set controller.scheme=constant
plant:
  mass_kg: 1.0          # the paper's m = 1
  c: 1.0                # true friction scale; f_s is the breakaway force itself
  static_ratio: 1.0     # breakaway = sliding friction at each position
  profile: paper        # 100 equal segments over 1 m, each uniform in 30..80 N
  seed: 1
  paper_segments: 100
  paper_period_m: 1.0
  paper_min_n: 30
  paper_max_n: 80
  travel_min_m: -0.3    # end stops: the paper's table is about a metre long (strokes 0 .. 1.1 m, overshoot ~5 cm)
  travel_max_m: 1.4
  max_speed_mps: 12     # overspeed trip (the strokes peak at 7.5 m/s)
controller:
  scheme: position      # none | constant | position | asymmetric
  kp_n_per_m: 200       # eq. (18)
  kd_n_s_per_m: 20
  k: 1                  # eq. (19)
  mu: 2
  mass_kg: 1.0
  c_hat_initial: 0.0
  force_limit_n: 400
  c_hat_max: 4          # the observer's c^ stays in [0, 4]: friction up to four times the model profile
  following_error_m: 1.5            # envelope: the reference steps by 1.1 m; 1.4 steps at rest ...
  following_error_per_speed_s: 0.05 # ... plus 50 ms of travel at the measured speed
  travel_min_m: -0.2                # soft travel limits, inside the end stops
  travel_max_m: 1.3
  max_speed_mps: 10                 # the strokes peak at 7.5 m/s (tribo-sim)
  profile: plant        # the observer uses the plant's profile, as if measured exactly
reference:
  low_m: 0.0
  high_m: 1.1           # 1.1 m, slightly more than the 1 m period
  period_s: 4.0         # not given in the paper: 2 s per stroke lets each stroke settle
run:
  duration_s: 20
