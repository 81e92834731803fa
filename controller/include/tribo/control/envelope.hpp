#pragma once
// The motion envelope of an axis: where the controller may drive it. Every real motion controller has one and
// stops the axis by itself outside it: LinuxCNC's following-error limit (FERROR / MIN_FERROR) and soft limits,
// CiA 402's following error window (0x6065), software position limits (0x607D) and maximum profile velocity
// (0x607F), a drive's overspeed trip. tribo checks three, every cycle, on the measured state:
//
//   following error   |x - x_d| <= following_error_m + following_error_per_speed_s |v|
//   travel            travel_min_m <= x <= travel_max_m
//   speed             |v| <= max_speed_mps
//
// The following-error limit grows with speed as LinuxCNC's does (there with the commanded speed, from MIN_FERROR at
// rest to FERROR at full speed; here with the measured one: a loop lags further behind when it moves faster). The
// reference is the paper's square wave, a step, so right after a step |x - x_d| is the whole step: the limit at
// rest must exceed the largest step (config/*.yaml set it to about 1.4 steps). It catches a table pushed away from
// a still setpoint, a loop that runs away, a stuck axis; travel and speed catch the rest.
//
// Pure and allocation-free: the node checks it every cycle and latches the axis (PlantSupervisor::trip) when a
// driven axis leaves it; an operator enable is refused while the axis is still outside.
#include <cmath>
#include <cstdint>
#include <limits>

#include "tribo/common/param_registry.hpp"
#include "tribo/control/plant_supervisor.hpp"

namespace tribo::control {

struct EnvelopeLimits {
  double following_error_m = 1.5;  // must exceed the reference's step (the paper's: 1.1 m)
  double following_error_per_speed_s = 0.05;
  double travel_min_m = -0.2;      // inside the paper's table's end stops (plant.travel_min_m, max_m)
  double travel_max_m = 1.3;
  double max_speed_mps = 10.0;

  static param::Section<EnvelopeLimits> param_specs() {
    using E = EnvelopeLimits;
    return {
        param::number(&E::following_error_m, "following_error_m", "m", 1e-9, 1e3,
            "envelope: |x - x_d| beyond this (plus the growth with speed) latches zero force; the reference is a "
            "step, so this must exceed the step |reference.high_m - reference.low_m|"),
        param::number(&E::following_error_per_speed_s, "following_error_per_speed_s", "s", 0.0, 100.0,
            "envelope: the following-error limit grows by |v| times this (LinuxCNC's FERROR grows with speed)"),
        param::number(&E::travel_min_m, "travel_min_m", "m", -1e3, 1e3,
            "envelope: soft travel limit at the low end; beyond it latches zero force"),
        param::number(&E::travel_max_m, "travel_max_m", "m", -1e3, 1e3,
            "envelope: soft travel limit at the high end"),
        param::number(&E::max_speed_mps, "max_speed_mps", "m/s", 1e-6, 1e4,
            "envelope: |v| beyond this latches zero force"),
    };
  }
};

// Which limit a state breaks first, with the value and the limit it broke (for the log).
struct EnvelopeCheck {
  std::uint32_t fault = 0;  // kFaultFollowingError | kFaultTravel | kFaultSpeed, or 0: inside
  double value = 0.0;       // |x - x_d| (m), x (m) or |v| (m/s)
  double limit = 0.0;       // the limit it broke, same unit
  bool inside() const noexcept { return fault == 0; }
};

class MotionEnvelope {
 public:
  // Setup: throws std::invalid_argument naming the bad limit.
  explicit MotionEnvelope(const EnvelopeLimits& limits);

  // RT-safe: arithmetic only. A state that is not finite is outside (travel, with value NaN replaced by 0 so that
  // nothing non-finite reaches a record).
  EnvelopeCheck check(double x_m, double v_mps, double setpoint_m) const noexcept {
    EnvelopeCheck c;
    if (!(std::isfinite(x_m) && std::isfinite(v_mps) && std::isfinite(setpoint_m))) {
      c.fault = kFaultTravel;
      return c;
    }
    if (x_m < limits_.travel_min_m || x_m > limits_.travel_max_m) {
      c.fault = kFaultTravel;
      c.value = x_m;
      c.limit = x_m < limits_.travel_min_m ? limits_.travel_min_m : limits_.travel_max_m;
      return c;
    }
    const double speed = std::fabs(v_mps);
    if (speed > limits_.max_speed_mps) {
      c.fault = kFaultSpeed;
      c.value = speed;
      c.limit = limits_.max_speed_mps;
      return c;
    }
    const double error = std::fabs(x_m - setpoint_m);
    const double allowed = limits_.following_error_m + limits_.following_error_per_speed_s * speed;
    if (error > allowed) {
      c.fault = kFaultFollowingError;
      c.value = error;
      c.limit = allowed;
    }
    return c;
  }

  const EnvelopeLimits& limits() const noexcept { return limits_; }

 private:
  EnvelopeLimits limits_;
};

}  // namespace tribo::control
