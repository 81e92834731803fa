#pragma once
// Stage 5 of the cycle (stages.hpp): the command, saturated, slewed after a start, and speed-limited.
#include <cmath>
#include <limits>

#include "tribo/common/param_registry.hpp"

namespace tribo::control {

// ---- 5. saturate and slew -------------------------------------------------------------------------------------

struct ShaperConfig {
  double force_limit_n = 400.0;
  double bumpless_step_n = 5.0;  // after start() or a retune the command slews at most this per cycle, N
  // The speed limit of a drive in torque mode (the envelope's trip stays behind it): above speed_limit_fraction x
  // max_speed_mps the force along the motion tapers linearly to zero at max_speed_mps, so the law never pushes the
  // axis into its overspeed trip; a force against the motion (braking) is never cut. max_speed_mps is the
  // envelope's (EnvelopeLimits); infinite: no limit.
  double speed_limit_fraction = 0.9;
  double max_speed_mps = std::numeric_limits<double>::infinity();

  double speed_limit_mps() const noexcept { return speed_limit_fraction * max_speed_mps; }

  static param::Section<ShaperConfig> param_specs() {
    using S = ShaperConfig;
    return {
        param::number(&S::force_limit_n, "force_limit_n", "N", 1e-3, 1e6, "|u| saturates here"),
        param::number(&S::speed_limit_fraction, "speed_limit_fraction", "1", 0.1, 0.999,
            "a torque-mode drive's speed limit, below the envelope's: above this fraction of max_speed_mps the "
            "force along the motion tapers linearly to zero at max_speed_mps (a braking force is never cut)"),
        param::number(&S::bumpless_step_n, "bumpless_step_n", "N", 1e-6, 1e6,
            "after an enable or a scheme/gain change the command slews at most this much per cycle"),
    };
  }
};

struct Shaped {
  double command_n = 0.0;  // finite, |u| <= force_limit_n
  bool saturated = false;  // the force limit or the speed limit cut the law's value
  bool blending = false;   // slewing towards the law's value
  bool finite = true;      // false: the law's value was not finite; the command is the safe zero force
};

class CommandShaper {
 public:
  // Setup. Throws std::invalid_argument on a limit or step that is not positive and finite.
  explicit CommandShaper(const ShaperConfig& config);
  // RT-safe. The command for the law's force u_n at the measured speed v_mps.
  Shaped shape(double u_n, double v_mps) noexcept;
  // RT-safe. Slew from `from_n` (the force applied now) until the law's value is within one step.
  void blend_from(double from_n) noexcept {
    last_command_n_ = std::isfinite(from_n) ? from_n : 0.0;
    blending_ = true;
  }
  // RT-safe. Slew from the last command (a retune).
  void blend() noexcept { blending_ = true; }
  // RT-safe. The safe action was taken: the last command was zero.
  void safe() noexcept { last_command_n_ = 0.0; }
  double last_command_n() const noexcept { return last_command_n_; }
  const ShaperConfig& config() const noexcept { return config_; }

 private:
  ShaperConfig config_;
  double last_command_n_ = 0.0;
  bool blending_ = false;
};

}  // namespace tribo::control
