#include "tribo/plant/config.hpp"

namespace tribo::plant {

TableParams table_params_from(const Params& p) {
  TableParams t;
  t.mass_kg = p.plant.mass_kg;
  t.c = p.plant.c;
  t.static_ratio = p.plant.static_ratio;
  t.coulomb_ratio = p.plant.coulomb_ratio;
  t.stribeck_velocity_mps = p.plant.stribeck_velocity_mps;
  t.viscous_n_s_per_m = p.plant.viscous_n_s_per_m;
  t.friction_model = p.plant.friction_model == "lugre" ? FrictionModel::lugre : FrictionModel::coulomb;
  t.lugre_sigma0_n_per_m = p.plant.lugre_sigma0_n_per_m;
  t.lugre_sigma1_n_s_per_m = p.plant.lugre_sigma1_n_s_per_m;
  t.lugre_damping_speed_mps = p.plant.lugre_damping_speed_mps;
  t.travel_min_m = p.plant.travel_min_m;
  t.travel_max_m = p.plant.travel_max_m;
  return t;
}

double presliding_distance_m(const PlantParams& plant) {
  return plant.c * plant_profile(plant).forward.mean_n() / plant.lugre_sigma0_n_per_m;
}

EmulatorConfig emulator_config_from(const Params& p, unsigned axis) {
  EmulatorConfig c;
  c.table = table_params_from(p);
  c.sensor.encoder_resolution_m = p.plant.encoder_resolution_m;
  c.sensor.position_noise_m = p.plant.position_noise_m;
  c.sensor.noise_seed = p.plant.seed * 1000003u + axis;
  c.period_s = p.rt.period_s;
  c.max_speed_mps = p.plant.max_speed_mps;
  c.guard.force_limit_n = p.plant.force_limit_n;
  c.guard.latch_faults = p.plant.latch_faults == "on";
  return c;
}

}  // namespace tribo::plant
