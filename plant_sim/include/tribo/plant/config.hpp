#pragma once
// Parameters (common/params.hpp) -> the plant emulator's configuration. Setup only.
#include "tribo/common/params.hpp"
#include "tribo/plant/emulator.hpp"

namespace tribo::plant {

TableParams table_params_from(const Params& params);
// The emulator of one axis (its sensor noise is seeded per axis).
EmulatorConfig emulator_config_from(const Params& params, unsigned axis = 0);

}  // namespace tribo::plant
