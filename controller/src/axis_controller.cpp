#include "tribo/control/axis_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tribo::control {

double SquareWave::at(double t_s) const noexcept {
  const double phase = std::fmod(t_s, period_s);
  return (phase < 0.5 * period_s && phase >= 0.0) ? high_m : low_m;
}

FrictionShape AxisController::shape_for(Scheme scheme, const ProfileSet& profiles) {
  switch (scheme) {
    case Scheme::constant: return FrictionShape::unit();
    case Scheme::position: return FrictionShape::symmetric(profiles.forward);
    case Scheme::asymmetric: return FrictionShape::by_direction(profiles);
    case Scheme::none: break;
  }
  return FrictionShape::unit();
}

AxisController::AxisController(const AxisConfig& config, const ProfileSet& model_profile) : config_(config) {
  if (!(config.force_limit_n > 0.0 && std::isfinite(config.force_limit_n))) {
    throw std::invalid_argument("controller: force limit must be a positive finite force");
  }
  if (!(config.period_s > 0.0)) throw std::invalid_argument("controller: period must be > 0");
  if (!(std::isfinite(config.gains.kp_n_per_m) && std::isfinite(config.gains.kd_n_s_per_m))) {
    throw std::invalid_argument("controller: PD gains must be finite");
  }
  if ((config.scheme == Scheme::position || config.scheme == Scheme::asymmetric) && model_profile.forward.empty()) {
    throw std::invalid_argument(std::string("controller: scheme '") + scheme_name(config.scheme) +
                                "' needs a friction profile");
  }
  if (config.scheme != Scheme::none) observer_.emplace(config.observer, shape_for(config.scheme, model_profile));
}

// RT-safe: no allocation, no locks, no syscalls, no exceptions.
CycleOutput AxisController::step(const CycleInput& in) noexcept {
  CycleOutput out;
  out.c_hat = observer_ ? observer_->c_hat() : std::numeric_limits<double>::quiet_NaN();
  const bool finite = std::isfinite(in.position_m) && std::isfinite(in.velocity_mps) &&
                      std::isfinite(in.applied_force_n) && std::isfinite(in.setpoint_m);
  if (!finite) {
    // Safe action: zero force; the next good sample starts a fresh interval.
    if (observer_) observer_->break_interval();
    have_last_ = false;
    return out;
  }
  out.input_valid = true;

  const double dt_s = static_cast<double>(in.sample_time_ns - last_time_ns_) * 1e-9;
  out.gap = !have_last_ || in.seq != last_seq_ + 1 || !(dt_s > 0.0) || dt_s > 10.0 * config_.period_s;
  last_seq_ = in.seq;
  last_time_ns_ = in.sample_time_ns;
  have_last_ = true;

  if (observer_) {
    if (out.gap) observer_->break_interval();
    out.c_hat = observer_->update(in.position_m, in.velocity_mps, in.applied_force_n, dt_s);
    if (!std::isfinite(out.c_hat)) {
      observer_->reset(config_.observer.c_hat_initial);
      out.c_hat = observer_->c_hat();
    }
    out.friction_estimate_n = observer_->friction_estimate_n(in.position_m, in.velocity_mps);
  }
  out.pd_force_n = pd_force_n(config_.gains, in.position_m, in.setpoint_m, in.velocity_mps);
  const double u = out.pd_force_n + out.friction_estimate_n;
  out.command_n = std::clamp(u, -config_.force_limit_n, config_.force_limit_n);
  out.saturated = out.command_n != u;
  if (!std::isfinite(out.command_n)) {
    out.command_n = 0.0;
    out.input_valid = false;
  }
  return out;
}

}  // namespace tribo::control
