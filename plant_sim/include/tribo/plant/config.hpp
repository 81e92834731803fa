#pragma once
// Parameters (common/params.hpp) -> the plant emulator's configuration. Setup only.
#include "tribo/common/params.hpp"
#include "tribo/plant/emulator.hpp"

namespace tribo::plant {

TableParams table_params_from(const Params& params);
// The emulator of one axis (its sensor noise is seeded per axis).
EmulatorConfig emulator_config_from(const Params& params, unsigned axis = 0);
// The table's presliding distance at its mean friction level, c mean(f_s) / sigma_0, m (LuGre's bristle deflection
// in steady sliding; on a Coulomb table sigma_0 is the parameter's default and only sets a distance).
double presliding_distance_m(const PlantParams& plant);

}  // namespace tribo::plant
