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
controller:
  scheme: position      # none | constant | position | asymmetric
  kp_n_per_m: 200       # eq. (18)
  kd_n_s_per_m: 20
  k: 1                  # eq. (19)
  mu: 2
  mass_kg: 1.0
  c_hat_initial: 0.0
  force_limit_n: 400
  profile: plant        # the observer uses the plant's profile, as if measured exactly
reference:
  low_m: 0.0
  high_m: 1.1           # 1.1 m, slightly more than the 1 m period
  period_s: 4.0         # not given in the paper: 2 s per stroke lets each stroke settle
run:
  duration_s: 20
