#include "tribo/plant/config.hpp"

namespace tribo::plant {

TableParams table_params_from(const PlantParams& plant) {
  TableParams t;
  t.mass_kg = plant.mass_kg;
  t.c = plant.c;
  t.static_ratio = plant.static_ratio;
  t.coulomb_ratio = plant.coulomb_ratio;
  t.stribeck_velocity_mps = plant.stribeck_velocity_mps;
  t.viscous_n_s_per_m = plant.viscous_n_s_per_m;
  t.friction_model = plant.friction_model;
  t.lugre_sigma0_n_per_m = plant.lugre_sigma0_n_per_m;
  t.lugre_sigma1_n_s_per_m = plant.lugre_sigma1_n_s_per_m;
  t.lugre_damping_speed_mps = plant.lugre_damping_speed_mps;
  t.travel_min_m = plant.travel_min_m;
  t.travel_max_m = plant.travel_max_m;
  return t;
}

double presliding_distance_m(const PlantParams& plant) {
  return plant.c * plant_profile(plant).forward.mean_n() / plant.lugre_sigma0_n_per_m;
}

EmulatorConfig emulator_config_from(const PlantParams& plant, double period_s, unsigned axis) {
  EmulatorConfig c;
  c.table = table_params_from(plant);
  c.sensor.encoder_resolution_m = plant.encoder_resolution_m;
  c.sensor.position_noise_m = plant.position_noise_m;
  c.sensor.noise_seed = plant.seed * 1000003u + axis;
  c.period_s = period_s;
  c.max_speed_mps = plant.max_speed_mps;
  c.guard.force_limit_n = plant.force_limit_n;
  c.guard.latch_faults = plant.latch_faults == param::OnOff::on;
  return c;
}

}  // namespace tribo::plant
