#pragma once
// PD law of the paper, eq. (18): u_pd = -Kp (x - x_d) - Kd v, defaults Kp = 200 N/m, Kd = 20 N s/m.
// As in the paper the damping acts on v itself (the reference is a square wave, so x_d' = 0 between steps).

namespace tribo::control {

struct PdGains {
  double kp_n_per_m = 200.0;
  double kd_n_s_per_m = 20.0;
};

// RT-safe: pure arithmetic.
constexpr double pd_force_n(const PdGains& g, double x_m, double setpoint_m, double v_mps) noexcept {
  return -g.kp_n_per_m * (x_m - setpoint_m) - g.kd_n_s_per_m * v_mps;
}

// Square wave reference (section 4): high for the first half of each period, low for the second.
struct SquareWave {
  double low_m = 0.0;
  double high_m = 1.1;
  double period_s = 4.0;

  // RT-safe. t_s: time since the reference started, s.
  double at(double t_s) const noexcept;
};

}  // namespace tribo::control
