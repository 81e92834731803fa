#include "tribo/plant/config.hpp"

namespace tribo::plant {

double presliding_distance_m(const PlantParams& plant) {
  return plant.c * plant_profile(plant).forward.mean_n() / plant.lugre_sigma0_n_per_m;
}

EmulatorConfig emulator_config_from(const PlantParams& plant, double period_s, unsigned axis) {
  EmulatorConfig c;
  c.table = plant;  // its table part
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
