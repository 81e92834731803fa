#pragma once
// PD law of the paper, eq. (18): u_pd = -Kp (x - x_d) - Kd v, defaults Kp = 200 N/m, Kd = 20 N s/m.
// As in the paper the damping acts on the velocity error v - x_d', which is v itself for its square wave
// (x_d' = 0 between steps); a moving reference (trajectory.hpp: sine, circle) adds its own x_d' here and the
// feedforward m^ x_d'' in the controller (axis_controller.hpp), both zero for the square wave.
#include <cmath>
#include <stdexcept>

#include "tribo/common/notch.hpp"
#include "tribo/common/param_registry.hpp"

namespace tribo::control {

struct PdGains {
  double kp_n_per_m = 200.0;
  double kd_n_s_per_m = 20.0;

  static param::Section<PdGains> param_specs() {
    return {
        param::number(&PdGains::kp_n_per_m, "kp_n_per_m", "N/m", 0.0, 1e7, "PD position gain, eq. (18)"),
        param::number(&PdGains::kd_n_s_per_m, "kd_n_s_per_m", "N s/m", 0.0, 1e6, "PD velocity gain, eq. (18)"),
    };
  }
};

// RT-safe: pure arithmetic.
constexpr double pd_force_n(const PdGains& g, double x_m, double setpoint_m, double v_mps,
                            double setpoint_velocity_mps = 0.0) noexcept {
  return -g.kp_n_per_m * (x_m - setpoint_m) - g.kd_n_s_per_m * (v_mps - setpoint_velocity_mps);
}

// The PD's feedback force through a notch (common/notch.hpp), direct form I: off, it passes the force as it is.
class NotchFilter {
 public:
  // Setup. Throws std::invalid_argument for a notch at or above the Nyquist frequency.
  NotchFilter(const NotchConfig& config, double period_s) : q_(notch_biquad(config, period_s)), on_(config.on()) {
    if (on_ && !(config.hz < 0.5 / period_s)) {
      throw std::invalid_argument("controller: notch_hz must be below the Nyquist frequency, half the sampling rate");
    }
  }
  // RT-safe. A non-finite input restarts the filter and passes through (the shaper refuses it).
  double step(double x) noexcept {
    if (!on_) return x;
    if (!std::isfinite(x)) {
      reset();
      return x;
    }
    if (!primed_) {  // from rest at this input: no step into the filter at the start
      x1_ = x2_ = y1_ = y2_ = x;
      primed_ = true;
    }
    const double y = q_.b0 * x + q_.b1 * x1_ + q_.b2 * x2_ - q_.a1 * y1_ - q_.a2 * y2_;
    x2_ = x1_;
    x1_ = x;
    y2_ = y1_;
    y1_ = y;
    return y;
  }
  // RT-safe.
  void reset() noexcept { primed_ = false; }

 private:
  Biquad q_;
  bool on_ = false;
  bool primed_ = false;
  double x1_ = 0.0, x2_ = 0.0, y1_ = 0.0, y2_ = 0.0;
};

}  // namespace tribo::control
