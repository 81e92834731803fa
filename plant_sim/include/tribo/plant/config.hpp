#pragma once
// Parameters (common/params.hpp) -> the plant emulator's configuration. Setup only.
#include "tribo/common/params.hpp"
#include "tribo/plant/emulator.hpp"

namespace tribo::plant {

EmulatorConfig emulator_config_from(const Params& params);

}  // namespace tribo::plant
