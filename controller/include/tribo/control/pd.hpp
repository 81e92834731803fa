#pragma once
// PD law of the paper, eq. (18): u_pd = -Kp (x - x_d) - Kd v, defaults Kp = 200 N/m, Kd = 20 N s/m.
// As in the paper the damping acts on the velocity error v - x_d', which is v itself for its square wave
// (x_d' = 0 between steps); a moving reference (trajectory.hpp: sine, circle) adds its own x_d' here and the
// feedforward m^ x_d'' in the controller (axis_controller.hpp), both zero for the square wave.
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

}  // namespace tribo::control
