# The paper's scenario (config/paper.yaml) on a table with presliding: LuGre friction (Canudas de Wit et al. 1995)
# on the same position-dependent level f_s(x). Every key not set here keeps the paper's value.
# Use: build/tribo-sim --config config/paper-lugre.yaml --compare-robust, build/tribo up --config config/paper-lugre.yaml
plant:
  friction_model: lugre
  lugre_sigma0_n_per_m: 1.0e5    # presliding: 0.3-0.8 mm at the 30-80 N of the profile (a metre-long toy table)
  lugre_sigma1_n_s_per_m: 316    # bristle damping ratio 0.5 on the 1 kg table: 2 * 0.5 * sqrt(sigma0 m)
  lugre_damping_speed_mps: 0.01  # the bristle damping fades above 1 cm/s (passivity)
  coulomb_ratio: 1.0             # the paper's Coulomb level: no Stribeck dip, so only presliding is new
  viscous_n_s_per_m: 0.0
