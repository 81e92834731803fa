#include "tribo/control/axis_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tribo::control {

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
  if (!(config.bumpless_step_n > 0.0)) throw std::invalid_argument("controller: bumpless step must be > 0 N");
  for (double d : {config.presliding.fade_m, config.presliding.adapt_after_m, config.presliding.bristle_m}) {
    if (!(d >= 0.0 && std::isfinite(d))) {
      throw std::invalid_argument("controller: presliding distances must be finite and >= 0 m");
    }
  }
  if (!(config.velocity_deadband_mps >= 0.0 && std::isfinite(config.velocity_deadband_mps))) {
    throw std::invalid_argument("controller: velocity deadband must be >= 0");
  }
  if (!(std::isfinite(config.predict_s) && std::fabs(config.predict_s) <= 1.0)) {
    throw std::invalid_argument("controller: prediction time must be finite, at most 1 s");
  }
  if (!(config.standstill_tolerance_m >= 0.0 && config.standstill_scale >= 0.0 &&
        std::isfinite(config.standstill_tolerance_m) && std::isfinite(config.standstill_scale))) {
    throw std::invalid_argument("controller: standstill tolerance and scale must be finite and >= 0");
  }
  if (!(config.c_hat_max > 0.0 && std::isfinite(config.c_hat_max))) {
    throw std::invalid_argument("controller: c_hat_max must be a positive finite bound");
  }
  if (!model_profile.forward.empty()) mean_shape_n_ = model_profile.forward.mean_n();
  for (Scheme s : {Scheme::constant, Scheme::position, Scheme::asymmetric}) {
    if (s != Scheme::constant && model_profile.forward.empty()) continue;
    observers_[static_cast<std::size_t>(s)].emplace(observer_params(s, model_profile), shape_for(s, model_profile));
  }
  if (config.learn_bins > 0) {
    LearnerConfig lc;
    lc.period_m = config.learn_period_m > 0.0 ? config.learn_period_m
                                              : (model_profile.forward.empty() ? 0.0 : model_profile.forward.period_m());
    if (!(lc.period_m > 0.0)) throw std::invalid_argument("controller: learning needs its period (controller.learn_period_m)");
    lc.bins = config.learn_bins;
    lc.mass_kg = config.observer.mass_kg;
    lc.max_weight = config.learn_max_weight;
    lc.min_speed_mps = config.velocity_deadband_mps;
    learner_.emplace(lc);
  }
  if (config.phase_candidates < 0 || config.phase_candidates > 4096) {
    throw std::invalid_argument("controller: phase candidates must be 0..4096");
  }
  if (!(config.phase_memory_s > 0.0)) throw std::invalid_argument("controller: phase memory must be > 0 s");
  if (config.phase_candidates > 0 && !model_profile.forward.empty()) {
    const int k = config.phase_candidates;
    const double period = model_profile.forward.period_m();
    for (Scheme s : {Scheme::position, Scheme::asymmetric}) {
      const auto i = static_cast<std::size_t>(s);
      const FrictionShape shape = shape_for(s, model_profile);
      banks_[i].reserve(static_cast<std::size_t>(k));
      for (int j = 0; j < k; ++j) {
        banks_[i].emplace_back(observer_params(s, model_profile), shape.shifted((j - k / 2) * period / k));
      }
      costs_[i].assign(static_cast<std::size_t>(k), 0.0);
      best_[i] = static_cast<std::size_t>(k / 2);  // offset 0: the profile as measured
    }
  }
}

// Setup: the observer parameters of a scheme, with its projection range (AxisConfig::c_hat_max).
ObserverParams AxisController::observer_params(Scheme scheme, const ProfileSet& profiles) const {
  ObserverParams p = config_.observer;
  p.c_hat_min = 0.0;
  if (scheme == Scheme::constant) {
    p.c_hat_max = profiles.forward.empty() ? config_.force_limit_n : config_.c_hat_max * mean_shape_n_;
  } else {
    p.c_hat_max = config_.c_hat_max;
  }
  // c_hat_initial is in the configured scheme's unit (N for constant, 1 otherwise): checked for that scheme, clamped
  // for the others (a retune carries the learnt level over anyway).
  if (scheme != config_.scheme) {
    p.c_hat_initial = std::clamp(p.c_hat_initial, p.c_hat_min, p.c_hat_max);
  } else if (!(p.c_hat_initial >= 0.0 && p.c_hat_initial <= p.c_hat_max)) {
    throw std::invalid_argument("controller: c_hat_initial = " + std::to_string(p.c_hat_initial) + " is outside the " +
                                scheme_name(scheme) + " observer's range [0, " + std::to_string(p.c_hat_max) +
                                "] (controller.c_hat_max)");
  }
  return p;
}

// RT-safe: K observer updates, no allocation.
void AxisController::track_phase(double x_m, double v_mps, double w_n, double dt_s) noexcept {
  const auto i = static_cast<std::size_t>(config_.scheme);
  auto& bank = banks_[i];
  auto& cost = costs_[i];
  const double keep = std::exp(-dt_s / config_.phase_memory_s);
  std::size_t best = best_[i];
  for (std::size_t j = 0; j < bank.size(); ++j) {
    bank[j].update(x_m, v_mps, w_n, dt_s);
    if (v_mps != 0.0) {
      const double r = bank[j].last_residual_n();
      cost[j] = keep * cost[j] + (1.0 - keep) * r * r;
    }
    if (cost[j] < cost[best]) best = j;
  }
  // A little hysteresis, so that two candidates of equal cost do not take turns.
  if (cost[best] < 0.98 * cost[best_[i]]) best_[i] = best;
}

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
  t.k = config_.observer.k;
  t.mu = config_.observer.mu;
  return t;
}

// RT-safe.
void AxisController::start(bool reset_observer, double applied_force_n) noexcept {
  have_last_ = false;
  reversals_.reset();
  bristle_primed_ = false;
  for_each_observer([&](FrictionObserver& o) {
    if (reset_observer) {
      o.reset(config_.observer.c_hat_initial);
    } else {
      o.break_interval();
    }
  });
  last_command_n_ = std::isfinite(applied_force_n) ? applied_force_n : 0.0;
  blending_ = true;
}

// RT-safe.
void AxisController::retune(const Tuning& t) noexcept {
  FrictionObserver* const old = observer();
  // The friction level in newtons the old observer had learnt, as c^ of the new one.
  double level_n = std::numeric_limits<double>::quiet_NaN();
  if (old) level_n = config_.scheme == Scheme::constant ? old->c_hat() : old->c_hat() * mean_shape_n_;
  // The bristle is kept in the old scheme's shape units: into the new one's (1 for constant, f_s in N otherwise).
  const bool was_constant = config_.scheme == Scheme::constant, now_constant = t.scheme == Scheme::constant;
  if (was_constant != now_constant) bristle_.rescale(now_constant ? 1.0 / mean_shape_n_ : mean_shape_n_);
  config_.scheme = t.scheme;
  config_.gains = t.gains;
  config_.observer.k = t.k;
  config_.observer.mu = t.mu;
  for_each_observer([&](FrictionObserver& o) { o.set_gains(t.k, t.mu); });
  if (FrictionObserver* now = observer(); now && old != now && std::isfinite(level_n)) {
    const double c = t.scheme == Scheme::constant ? level_n : level_n / mean_shape_n_;
    now->reset(c);
    for (auto& o : banks_[static_cast<std::size_t>(t.scheme)]) o.reset(c);
  }
  blending_ = true;
}

// RT-safe. The breakaway force at x for a push in `direction`: standstill_scale f_s(x) (standstill_scale c^ for
// the constant observer, whose shape is 1).
double AxisController::breakaway_n(const FrictionObserver& obs, double x_m, double direction) const noexcept {
  if (config_.scheme == Scheme::constant) return config_.standstill_scale * obs.c_hat();
  return config_.standstill_scale * obs.shape_at(x_m, direction);
}

// RT-safe: no allocation, no locks, no syscalls, no exceptions.
CycleOutput AxisController::step(const CycleInput& in) noexcept {
  CycleOutput out;
  FrictionObserver* obs = observer();
  out.c_hat = obs ? obs->c_hat() : std::numeric_limits<double>::quiet_NaN();
  const bool finite = std::isfinite(in.position_m) && std::isfinite(in.velocity_mps) &&
                      std::isfinite(in.applied_force_n) && std::isfinite(in.setpoint_m) &&
                      std::isfinite(in.setpoint_velocity_mps) && std::isfinite(in.setpoint_acceleration_mps2);
  if (!finite) {
    // Safe action: zero force; the next good sample starts a fresh interval.
    if (obs) obs->break_interval();
    have_last_ = false;
    last_command_n_ = 0.0;
    return out;
  }
  out.input_valid = true;

  const double dt_s = static_cast<double>(in.sample_time_ns - last_time_ns_) * 1e-9;
  out.gap = !have_last_ || in.seq != last_seq_ + 1 || !(dt_s > 0.0) || dt_s > 10.0 * config_.period_s;
  last_seq_ = in.seq;
  last_time_ns_ = in.sample_time_ns;
  have_last_ = true;

  const double v = std::fabs(in.velocity_mps) <= config_.velocity_deadband_mps ? 0.0 : in.velocity_mps;
  if (out.gap) reversals_.reset();
  reversals_.update(in.position_m, v);
  const std::uint64_t resets_before = obs ? observer_resets() : 0;
  if (obs) {
    // Within the presliding travel the model does not hold: the observer neither learns nor forgets, and the
    // next sample past it starts a fresh interval.
    const bool adapt = reversals_.may_adapt(config_.presliding);
    if (out.gap || !adapt) obs->break_interval();
    if (out.gap && learner_) learner_->break_interval();
    const double w = config_.observer_input_applied ? in.applied_force_n : last_command_n_;
    if (!banks_[static_cast<std::size_t>(config_.scheme)].empty()) {
      if (out.gap || !adapt) {
        for (auto& o : banks_[static_cast<std::size_t>(config_.scheme)]) o.break_interval();
      }
      if (adapt) track_phase(in.position_m, v, w, dt_s);
      obs = observer();
      out.c_hat = obs->c_hat();
    } else {
      out.c_hat = adapt ? obs->update(in.position_m, v, w, dt_s) : obs->c_hat();
    }
    // At rest, the direction the reference moves in is where friction will act (rest_follows_reference).
    const double vc = v == 0.0 && config_.rest_follows_reference ? in.setpoint_velocity_mps : v;
    out.friction_estimate_n = obs->friction_estimate_n(in.position_m, vc);
    out.compensation_n = config_.predict_s == 0.0 ? out.friction_estimate_n
                                                  : obs->friction_estimate_n(in.position_m + vc * config_.predict_s, vc);
    if (learner_) {
      learner_->update(in.position_m, v, w, dt_s);
      const double s = sgn(vc);
      double f = 0.0;
      if (s != 0.0 && learner_->at(in.position_m, s, f)) out.friction_estimate_n = s * f;
      if (s != 0.0 && learner_->at(in.position_m + v * config_.predict_s, s, f)) out.compensation_n = s * f;
    }
    if (config_.presliding.bristle_m > 0.0) {
      // The bristle state instead of sgn(v) f_s(x): c^ beta.
      const double dx = bristle_primed_ ? in.position_m - bristle_x_m_ : 0.0;
      const double mean = config_.scheme == Scheme::constant ? 1.0 : mean_shape_n_;
      bristle_.update(dx, obs->shape_at(in.position_m, sgn(dx)), mean, config_.presliding.bristle_m);
      bristle_x_m_ = in.position_m;
      bristle_primed_ = true;
      out.friction_estimate_n = obs->c_hat() * bristle_.value();
      out.compensation_n = out.friction_estimate_n;
    }
    // Fading in after a reversal: the contact's force grows over the presliding travel too.
    const double fade = reversals_.fade(config_.presliding);
    out.friction_estimate_n *= fade;
    out.compensation_n *= fade;
  }
  out.observer_reset = obs && observer_resets() != resets_before;
  out.pd_force_n = pd_force_n(config_.gains, in.position_m, in.setpoint_m, in.velocity_mps, in.setpoint_velocity_mps) +
                   config_.observer.mass_kg * in.setpoint_acceleration_mps2;
  // Hysteresis: once at rest within the tolerance the axis is settled, and stays so (no push) until the setpoint
  // moves or the error exceeds twice the tolerance, so that encoder noise at the edge of the tolerance does not
  // switch the push on and off every cycle.
  const double off_by = std::fabs(in.position_m - in.setpoint_m);
  if (in.setpoint_m != last_setpoint_m_ || off_by > 2.0 * config_.standstill_tolerance_m) settled_ = false;
  if (v == 0.0 && off_by <= config_.standstill_tolerance_m) settled_ = true;
  last_setpoint_m_ = in.setpoint_m;
  if (obs && config_.standstill_breakaway && !settled_) {
    if (v == 0.0) {
      // Towards the setpoint (the PD force's sign would follow the velocity noise of a table at rest), with f_s
      // of the segment the push moves into (a table stopped on a boundary breaks away into the one ahead). A
      // profile is never exact (the phase tracker's candidate fits the sliding friction, which need not lie where
      // the breakaway profile does): a push that has not moved the table in kStuckCycles grows by
      // kStuckGrowth per cycle until it does.
      const double s = sgn(in.setpoint_m - in.position_m);
      const double growth =
          std::min(kStuckMaxGrowth, 1.0 + kStuckGrowth * static_cast<double>(std::max(0, stuck_cycles_ - kStuckCycles)));
      if (growth < kStuckMaxGrowth) ++stuck_cycles_;
      out.compensation_n = s * growth * breakaway_n(*obs, in.position_m + s * 1e-9, s);
      out.friction_estimate_n = out.compensation_n;  // the friction the command expects to meet
    } else {
      stuck_cycles_ = 0;
      if (std::fabs(v) < config_.standstill_speed_mps) {
        // Creeping towards the setpoint: friction is still the breakaway level (Stribeck), not c^ f_s.
        out.compensation_n = sgn(v) * breakaway_n(*obs, in.position_m, sgn(v));
        out.friction_estimate_n = out.compensation_n;
      }
    }
  } else {
    stuck_cycles_ = 0;
  }
  const double u = out.pd_force_n + out.compensation_n;
  out.command_n = std::clamp(u, -config_.force_limit_n, config_.force_limit_n);
  out.saturated = out.command_n != u;
  if (!std::isfinite(out.command_n)) {
    out.command_n = 0.0;
    out.input_valid = false;
    last_command_n_ = 0.0;
    return out;
  }
  if (blending_) {
    // Bumpless transfer: slew from the last command until the law's value is within one step.
    const double step = config_.bumpless_step_n;
    const double delta = out.command_n - last_command_n_;
    if (std::fabs(delta) > step) {
      out.command_n = last_command_n_ + std::copysign(step, delta);
      out.blending = true;
    } else {
      blending_ = false;
    }
  }
  last_command_n_ = out.command_n;
  return out;
}

}  // namespace tribo::control
