#include "tribo/control/envelope.hpp"

#include <stdexcept>
#include <string>

namespace tribo::control {

MotionEnvelope::MotionEnvelope(const EnvelopeLimits& limits) : limits_(limits) {
  if (!(limits.following_error_m > 0.0) || std::isnan(limits.following_error_m)) {
    throw std::invalid_argument("envelope: the following-error limit must be > 0 m");
  }
  if (!(limits.following_error_per_speed_s >= 0.0 && std::isfinite(limits.following_error_per_speed_s))) {
    throw std::invalid_argument("envelope: the following error's growth with speed must be finite and >= 0 s");
  }
  if (!(limits.travel_min_m < limits.travel_max_m)) {
    throw std::invalid_argument("envelope: the soft travel limits must satisfy min < max (got " +
                                std::to_string(limits.travel_min_m) + " .. " + std::to_string(limits.travel_max_m) +
                                " m)");
  }
  if (!(limits.max_speed_mps > 0.0) || std::isnan(limits.max_speed_mps)) {
    throw std::invalid_argument("envelope: the maximum speed must be > 0 m/s");
  }
}

}  // namespace tribo::control
