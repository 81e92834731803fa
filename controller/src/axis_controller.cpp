#include "tribo/control/axis_controller.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "tribo/common/time.hpp"

namespace tribo::control {
namespace {

// Setup: the controller's own checks, before the stages check theirs.
const AxisConfig& checked(const AxisConfig& config, const ProfileSet& model_profile) {
  if (!(config.period_s > 0.0)) throw std::invalid_argument("controller: period must be > 0");
  if (!(std::isfinite(config.gains.kp_n_per_m) && std::isfinite(config.gains.kd_n_s_per_m))) {
    throw std::invalid_argument("controller: PD gains must be finite");
  }
  if ((config.scheme == Scheme::position || config.scheme == Scheme::asymmetric) && model_profile.forward.empty()) {
    throw std::invalid_argument(std::string("controller: scheme '") + scheme_name(config.scheme) +
                                "' needs a friction profile");
  }
  if (!(config.velocity_deadband_mps >= 0.0 && std::isfinite(config.velocity_deadband_mps))) {
    throw std::invalid_argument("controller: velocity deadband must be >= 0");
  }
  if (!(std::isfinite(config.lookup.predict_s) && std::fabs(config.lookup.predict_s) <= 1.0)) {
    throw std::invalid_argument("controller: prediction time must be finite, at most 1 s");
  }
  return config;
}

}  // namespace

AxisController::AxisController(const AxisConfig& config, const ProfileSet& model_profile)
    : config_(checked(config, model_profile)),
      estimator_(config.estimator, config.scheme, model_profile, config.output.force_limit_n),
      compensator_(config.compensation, config.presliding, model_profile, config.estimator.observer.mass_kg,
                   config.velocity_deadband_mps),
      standstill_(config.standstill),
      shaper_(config.output),
      notch_(config.notch, config.period_s) {}

const char* AxisController::check(const Tuning& t, bool have_profile) noexcept {
  if (!(std::isfinite(t.gains.kp_n_per_m) && t.gains.kp_n_per_m >= 0.0 && std::isfinite(t.gains.kd_n_s_per_m) &&
        t.gains.kd_n_s_per_m >= 0.0)) {
    return "PD gains must be finite and >= 0";
  }
  if (!(t.k > 0.0 && std::isfinite(t.k))) return "observer k must be finite and > 0";
  if (!(t.mu >= 1.0 && std::isfinite(t.mu))) return "observer mu must be finite and >= 1";
  if ((t.scheme == Scheme::position || t.scheme == Scheme::asymmetric) && !have_profile) {
    return "the position-dependent schemes need a friction profile";
  }
  return "";
}

Tuning AxisController::tuning() const noexcept {
  Tuning t;
  t.scheme = config_.scheme;
  t.gains = config_.gains;
  t.k = config_.estimator.observer.k;
  t.mu = config_.estimator.observer.mu;
  return t;
}

// RT-safe.
void AxisController::start(bool reset_observer, double applied_force_n) noexcept {
  have_last_ = false;
  reversals_.reset();
  estimator_.start(reset_observer);
  compensator_.start();
  standstill_.start();
  shaper_.blend_from(applied_force_n);
  notch_.reset();
}

// RT-safe.
void AxisController::retune(const Tuning& t) noexcept {
  // The bristle is kept in the old scheme's shape units: into the new one's (1 for constant, f_s in N otherwise).
  const bool was_constant = config_.scheme == Scheme::constant, now_constant = t.scheme == Scheme::constant;
  const double mean_n = estimator_.mean_shape_n();
  if (was_constant != now_constant) compensator_.rescale(now_constant ? 1.0 / mean_n : mean_n);
  estimator_.retune(t.scheme, t.k, t.mu);
  config_.scheme = t.scheme;
  config_.gains = t.gains;
  config_.estimator.observer.k = t.k;
  config_.estimator.observer.mu = t.mu;
  shaper_.blend();
}

// RT-safe: no allocation, no locks, no syscalls, no exceptions.
CycleOutput AxisController::step(const CycleInput& in) noexcept {
  CycleOutput out;
  out.c_hat = estimator_.c_hat();
  const bool finite = std::isfinite(in.position_m) && std::isfinite(in.velocity_mps) &&
                      std::isfinite(in.applied_force_n) && std::isfinite(in.setpoint_m) &&
                      std::isfinite(in.setpoint_velocity_mps) && std::isfinite(in.setpoint_acceleration_mps2);
  if (!finite) {
    // Safe action: zero force; the next good sample starts a fresh interval.
    estimator_.break_interval();
    have_last_ = false;
    shaper_.safe();
    notch_.reset();
    return out;
  }
  out.input_valid = true;

  const double dt_s = ns_to_s(in.sample_time_ns - last_time_ns_);
  out.gap = !have_last_ || in.seq != last_seq_ + 1 || !(dt_s > 0.0) || dt_s > kGapPeriods * config_.period_s;
  last_seq_ = in.seq;
  last_time_ns_ = in.sample_time_ns;
  have_last_ = true;

  const double v = std::fabs(in.velocity_mps) <= config_.velocity_deadband_mps ? 0.0 : in.velocity_mps;
  if (out.gap) reversals_.reset();
  reversals_.update(in.position_m, v);
  const StageSample sample{in.position_m, v, observer_input_n(config_.estimator.input, in.applied_force_n,
                                                            shaper_.last_command_n()),
                           dt_s, out.gap};

  // 1. Estimate: within the presliding travel the model does not hold, and the observer neither learns nor
  // forgets.
  const std::uint64_t resets_before = estimator_.resets();
  estimator_.update(sample, reversals_.may_adapt(config_.presliding));
  out.c_hat = estimator_.c_hat();
  out.observer_reset = estimator_.resets() != resets_before;
  // 2. Look up, 3. compensate, 4. push at rest.
  // The friction feedforward takes its sign from the reference, so the deadband has nothing to guard there: the
  // speed along the map is the encoder's own. Inside the deadband (1.1 mm/s on the ballscrew) the map read rest,
  // the breakaway, one count below it 9 % less: a 5 N step inside the Stribeck dip at every quadrant of a circle.
  const bool feedforward = config_.lookup.rest_direction == RestDirection::feedforward;
  const LookupPoint at = lookup(config_.lookup, in.position_m, feedforward ? in.velocity_mps : v,
                                in.setpoint_velocity_mps);
  Compensation c = compensator_.compute(estimator_, at, sample, reversals_.fade(config_.presliding),
                                        in.setpoint_acceleration_mps2);
  standstill_.apply(estimator_, in.position_m, v, in.setpoint_m, c);
  out.friction_estimate_n = c.friction_estimate_n;
  out.compensation_n = c.compensation_n;
  out.pd_force_n = notch_.step(pd_force_n(config_.gains, in.position_m, in.setpoint_m + c.lead_m, in.velocity_mps,
                                          in.setpoint_velocity_mps)) +
                   config_.estimator.observer.mass_kg * in.setpoint_acceleration_mps2;
  // 5. Saturate, slew, and limit the speed.
  const Shaped u = shaper_.shape(out.pd_force_n + out.compensation_n, in.velocity_mps);
  out.command_n = u.command_n;
  out.saturated = u.saturated;
  out.blending = u.blending;
  out.input_valid = u.finite;
  return out;
}

}  // namespace tribo::control
