#pragma once
// Parameters (common/params.hpp) -> the control core's configuration. Setup only; throws on a bad scheme.
#include "tribo/common/params.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/control/envelope.hpp"
#include "tribo/control/plant_supervisor.hpp"
#include "tribo/control/trajectory.hpp"

namespace tribo::control {

AxisConfig axis_config_from(const Params& params);
Trajectory reference_from(const Params& params);
EnvelopeLimits envelope_from(const Params& params);
SupervisorConfig supervisor_config_from(const Params& params);

}  // namespace tribo::control
