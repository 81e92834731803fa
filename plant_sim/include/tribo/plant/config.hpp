#pragma once
// The plant section of the parameters (plant/params.hpp) -> the table model's and the emulator's configuration.
// Setup only.
#include "tribo/plant/emulator.hpp"
#include "tribo/plant/params.hpp"

namespace tribo::plant {

// The emulator of one axis on a clock of period_s (its sensor noise is seeded per axis).
EmulatorConfig emulator_config_from(const PlantParams& plant, double period_s, unsigned axis = 0);
// The table's presliding distance at its mean friction level, c mean(f_s) / sigma_0, m (LuGre's bristle deflection
// in steady sliding; on a Coulomb table sigma_0 is the parameter's default and only sets a distance).
double presliding_distance_m(const PlantParams& plant);

}  // namespace tribo::plant
