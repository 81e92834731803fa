#include "tribo/control/shaper.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tribo::control {

CommandShaper::CommandShaper(const ShaperConfig& config) : config_(config) {
  if (!(config.force_limit_n > 0.0 && std::isfinite(config.force_limit_n))) {
    throw std::invalid_argument("controller: force limit must be a positive finite force");
  }
  if (!(config.bumpless_step_n > 0.0 && std::isfinite(config.bumpless_step_n))) {
    throw std::invalid_argument("controller: bumpless step must be > 0 N");
  }
  if (!(config.speed_limit_fraction > 0.0 && config.speed_limit_fraction < 1.0 && config.max_speed_mps > 0.0)) {
    throw std::invalid_argument("controller: the speed limit must be > 0 and below the envelope's maximum speed "
                                "(controller.speed_limit_fraction < 1)");
  }
}

// RT-safe.
Shaped CommandShaper::shape(double u_n, double v_mps) noexcept {
  Shaped s;
  s.command_n = std::clamp(u_n, -config_.force_limit_n, config_.force_limit_n);
  s.saturated = s.command_n != u_n;
  if (!std::isfinite(s.command_n)) {
    s.command_n = 0.0;
    s.finite = false;
    last_command_n_ = 0.0;
    return s;
  }
  if (blending_) {
    // Bumpless transfer: slew from the last command until the law's value is within one step.
    const double delta = s.command_n - last_command_n_;
    if (std::fabs(delta) > config_.bumpless_step_n) {
      s.command_n = last_command_n_ + std::copysign(config_.bumpless_step_n, delta);
      s.blending = true;
    } else {
      blending_ = false;
    }
  }
  const double speed = std::fabs(v_mps);
  if (speed > config_.speed_limit_mps() && s.command_n * v_mps > 0.0) {
    const double keep = std::clamp((config_.max_speed_mps - speed) / (config_.max_speed_mps - config_.speed_limit_mps()),
                                   0.0, 1.0);
    s.command_n *= keep;
    s.saturated = true;
  }
  last_command_n_ = s.command_n;
  return s;
}

}  // namespace tribo::control
