#include "tribo/control/stages.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace tribo::control {
namespace {

FrictionShape shape_for(Scheme scheme, const ProfileSet& profiles) {
  switch (scheme) {
    case Scheme::position: return FrictionShape::symmetric(profiles.forward);
    case Scheme::asymmetric: return FrictionShape::by_direction(profiles);
    case Scheme::constant:
    case Scheme::none: break;
  }
  return FrictionShape::unit();
}

}  // namespace

// ---- 1. estimate ----------------------------------------------------------------------------------------------

FrictionEstimator::FrictionEstimator(const EstimatorConfig& config, Scheme scheme, const ProfileSet& profiles,
                                     double force_limit_n)
    : config_(config), scheme_(scheme), configured_scheme_(scheme) {
  if (!(config.c_hat_max > 0.0 && std::isfinite(config.c_hat_max))) {
    throw std::invalid_argument("controller: c_hat_max must be a positive finite bound");
  }
  if (config.phase_candidates < 0 || config.phase_candidates > 4096) {
    throw std::invalid_argument("controller: phase candidates must be 0..4096");
  }
  if (!(config.phase_memory_s > 0.0)) throw std::invalid_argument("controller: phase memory must be > 0 s");
  const bool have_profile = !profiles.forward.empty();
  if (have_profile) mean_shape_n_ = profiles.forward.mean_n();
  for (Scheme s : {Scheme::constant, Scheme::position, Scheme::asymmetric}) {
    if (s != Scheme::constant && !have_profile) continue;
    tracks_[index(s)].single.emplace(observer_params(s, profiles, force_limit_n), shape_for(s, profiles));
  }
  if (config.phase_candidates > 0 && have_profile) {
    const int k = config.phase_candidates;
    const double period = profiles.forward.period_m();
    for (Scheme s : {Scheme::position, Scheme::asymmetric}) {
      Track& t = tracks_[index(s)];
      const FrictionShape shape = shape_for(s, profiles);
      t.candidates.reserve(static_cast<std::size_t>(k));
      for (int j = 0; j < k; ++j) {
        t.candidates.emplace_back(observer_params(s, profiles, force_limit_n), shape.shifted((j - k / 2) * period / k));
      }
      t.costs.assign(static_cast<std::size_t>(k), 0.0);
      t.best = static_cast<std::size_t>(k / 2);  // offset 0: the profile as measured
    }
  }
}

// Setup: the observer parameters of a scheme, with its projection range.
ObserverParams FrictionEstimator::observer_params(Scheme scheme, const ProfileSet& profiles,
                                                  double force_limit_n) const {
  ObserverParams p = config_.observer;
  p.c_hat_min = 0.0;
  if (scheme == Scheme::constant) {
    p.c_hat_max = profiles.forward.empty() ? force_limit_n : config_.c_hat_max * mean_shape_n_;
  } else {
    p.c_hat_max = config_.c_hat_max;
  }
  // c_hat_initial is in the configured scheme's unit (N for constant, 1 otherwise): checked for that scheme,
  // clamped for the others (a retune carries the learnt level over anyway).
  if (scheme != configured_scheme_) {
    p.c_hat_initial = std::clamp(p.c_hat_initial, p.c_hat_min, p.c_hat_max);
  } else if (!(p.c_hat_initial >= 0.0 && p.c_hat_initial <= p.c_hat_max)) {
    throw std::invalid_argument("controller: c_hat_initial = " + std::to_string(p.c_hat_initial) + " is outside the " +
                                scheme_name(scheme) + " observer's range [0, " + std::to_string(p.c_hat_max) +
                                "] (controller.c_hat_max)");
  }
  return p;
}

// RT-safe: K observer updates, no allocation.
void FrictionEstimator::track_phase(Track& t, double x_m, double v_mps, double w_n, double dt_s) noexcept {
  const double keep = std::exp(-dt_s / config_.phase_memory_s);
  std::size_t best = t.best;
  for (std::size_t j = 0; j < t.candidates.size(); ++j) {
    t.candidates[j].update(x_m, v_mps, w_n, dt_s);
    if (v_mps != 0.0) {
      const double r = t.candidates[j].last_residual_n();
      t.costs[j] = keep * t.costs[j] + (1.0 - keep) * r * r;
    }
    if (t.costs[j] < t.costs[best]) best = j;
  }
  // A little hysteresis, so that two candidates of equal cost do not take turns.
  if (t.costs[best] < 0.98 * t.costs[t.best]) t.best = best;
}

// RT-safe.
void FrictionEstimator::update(double x_m, double v_mps, double w_n, double dt_s, bool gap, bool learn) noexcept {
  Track& t = track();
  if (gap || !learn) {
    if (t.single) t.single->break_interval();
    for (auto& o : t.candidates) o.break_interval();
  }
  if (!learn) return;
  if (!t.candidates.empty()) {
    track_phase(t, x_m, v_mps, w_n, dt_s);
  } else if (t.single) {
    t.single->update(x_m, v_mps, w_n, dt_s);
  }
}

// RT-safe.
const FrictionObserver* FrictionEstimator::observer() const noexcept { return track().in_use(); }

// RT-safe.
std::uint64_t FrictionEstimator::resets() const noexcept {
  const Track& t = track();
  std::uint64_t n = t.single ? t.single->resets() : 0;
  for (const auto& o : t.candidates) n += o.resets();
  return n;
}

// RT-safe.
void FrictionEstimator::start(bool reset_to_initial) noexcept {
  for_each_observer([&](FrictionObserver& o) {
    if (reset_to_initial) {
      o.reset(config_.observer.c_hat_initial);
    } else {
      o.break_interval();
    }
  });
}

// RT-safe.
void FrictionEstimator::break_interval() noexcept {
  Track& t = track();
  if (t.single) t.single->break_interval();
  for (auto& o : t.candidates) o.break_interval();
}

// RT-safe.
void FrictionEstimator::retune(Scheme scheme, double k, double mu) noexcept {
  const FrictionObserver* const old = observer();
  // The friction level in newtons the old observer had learnt, as c^ of the new one.
  double level_n = std::numeric_limits<double>::quiet_NaN();
  if (old) level_n = scheme_ == Scheme::constant ? old->c_hat() : old->c_hat() * mean_shape_n_;
  scheme_ = scheme;
  config_.observer.k = k;
  config_.observer.mu = mu;
  for_each_observer([&](FrictionObserver& o) { o.set_gains(k, mu); });
  if (const FrictionObserver* now = observer(); now && old != now && std::isfinite(level_n)) {
    adopt(scheme == Scheme::constant ? level_n : level_n / mean_shape_n_);
  }
}

// RT-safe.
void FrictionEstimator::adopt(double c_hat) noexcept {
  if (!std::isfinite(c_hat)) return;
  Track& t = track();
  if (t.single) t.single->reset(c_hat);
  for (auto& o : t.candidates) o.reset(c_hat);
}

// ---- 3. compensate --------------------------------------------------------------------------------------------

Compensator::Compensator(const CompensationConfig& config, const PreslidingParams& presliding,
                         const ProfileSet& profiles, double mass_kg, double min_speed_mps)
    : config_(config), bristle_m_(presliding.bristle_m) {
  for (double d : {presliding.fade_m, presliding.adapt_after_m, presliding.bristle_m}) {
    if (!(d >= 0.0 && std::isfinite(d))) {
      throw std::invalid_argument("controller: presliding distances must be finite and >= 0 m");
    }
  }
  if (config.learn_bins > 0) {
    LearnerConfig lc;
    lc.period_m = config.learn_period_m > 0.0 ? config.learn_period_m
                                              : (profiles.forward.empty() ? 0.0 : profiles.forward.period_m());
    if (!(lc.period_m > 0.0)) {
      throw std::invalid_argument("controller: learning needs its period (controller.learn_period_m)");
    }
    lc.bins = config.learn_bins;
    lc.mass_kg = mass_kg;
    lc.max_weight = config.learn_max_weight;
    lc.min_speed_mps = min_speed_mps;
    learner_.emplace(lc);
  }
}

// RT-safe.
Compensation Compensator::compute(const FrictionEstimator& estimator, const LookupPoint& at, double v_mps, double w_n,
                                  double dt_s, bool gap, double fade) noexcept {
  Compensation c;
  const FrictionObserver* obs = estimator.observer();
  if (!obs) return c;
  c.friction_estimate_n = obs->friction_estimate_n(at.x_m, at.direction);
  c.compensation_n = obs->friction_estimate_n(at.x_ahead_m, at.direction);
  if (learner_) {
    if (gap) learner_->break_interval();
    learner_->update(at.x_m, v_mps, w_n, dt_s);
    const double s = sgn(at.direction);
    double f = 0.0;
    if (s != 0.0 && learner_->at(at.x_m, s, f)) c.friction_estimate_n = s * f;
    if (s != 0.0 && learner_->at(at.x_ahead_m, s, f)) c.compensation_n = s * f;
  }
  if (bristle_m_ > 0.0) {
    // The bristle state instead of sgn(v) f_s(x): c^ beta.
    const double dx = bristle_primed_ ? at.x_m - bristle_x_m_ : 0.0;
    bristle_.update(dx, obs->shape_at(at.x_m, sgn(dx)), estimator.shape_mean(), bristle_m_);
    bristle_x_m_ = at.x_m;
    bristle_primed_ = true;
    c.friction_estimate_n = obs->c_hat() * bristle_.value();
    c.compensation_n = c.friction_estimate_n;
  }
  // Fading in after a reversal: the contact's force grows over the presliding travel too.
  c.friction_estimate_n *= fade;
  c.compensation_n *= fade;
  return c;
}

// ---- 4. stand-still push --------------------------------------------------------------------------------------

StandstillPush::StandstillPush(const StandstillConfig& config) : config_(config) {
  if (!(config.tolerance_m >= 0.0 && config.scale >= 0.0 && std::isfinite(config.tolerance_m) &&
        std::isfinite(config.scale))) {
    throw std::invalid_argument("controller: standstill tolerance and scale must be finite and >= 0");
  }
  if (config.wait_cycles < 0 || config.ramp_cycles < 0) {
    throw std::invalid_argument("controller: standstill wait and ramp must be >= 0 periods");
  }
  if (!(config.elastic_m >= 0.0 && config.rest_speed_mps >= 0.0 && std::isfinite(config.elastic_m) &&
        std::isfinite(config.rest_speed_mps))) {
    throw std::invalid_argument("controller: standstill elastic travel and rest speed must be finite and >= 0");
  }
  if (!(config.period_s > 0.0 && std::isfinite(config.period_s))) {
    throw std::invalid_argument("controller: the standstill push needs a positive sample period");
  }
}

// RT-safe.
double StandstillPush::breakaway_n(const FrictionEstimator& estimator, double x_m, double direction) const noexcept {
  const FrictionObserver& obs = *estimator.observer();
  if (estimator.scheme() == Scheme::constant) return config_.scale * obs.c_hat();
  return config_.scale * obs.shape_at(x_m, direction);
}

// RT-safe.
void StandstillPush::apply(const FrictionEstimator& estimator, double x_m, double v_mps, double setpoint_m,
                           Compensation& c) noexcept {
  // Hysteresis: once at rest within the tolerance the axis is settled, and stays so (no push) until the setpoint
  // moves or the error exceeds twice the tolerance, so that encoder noise at the edge of the tolerance does not
  // switch the push on and off every cycle.
  const double off_by = std::fabs(x_m - setpoint_m);
  const bool at_rest = std::fabs(v_mps) <= config_.rest_speed_mps;
  if (setpoint_m != last_setpoint_m_) holding_ = false;
  if (setpoint_m != last_setpoint_m_ || off_by > 2.0 * config_.tolerance_m) settled_ = false;
  if (at_rest && off_by <= config_.tolerance_m) settled_ = true;
  last_setpoint_m_ = setpoint_m;
  if (!config_.enabled || !estimator.observer()) holding_ = false;
  if (holding_) {
    hold_elastic(estimator, x_m, v_mps, setpoint_m, c);
    if (holding_) return;
  }
  if (!config_.enabled || settled_ || !estimator.observer()) {
    stuck_cycles_ = 0;
    rest_cycles_ = 0;
    return;
  }
  if (at_rest && rest_cycles_ < config_.wait_cycles) {
    ++rest_cycles_;  // a zero crossing at a reversal, or the start of a stop: not stuck yet
    return;
  }
  if (at_rest && config_.elastic_m > 0.0) {
    // On an elastic contact: from the force the table rested with, in charge until the setpoint moves or it slides.
    holding_ = true;
    elastic_n_ = c.compensation_n;
    elastic_from_m_ = x_m;
    stuck_cycles_ = 0;
    hold_elastic(estimator, x_m, v_mps, setpoint_m, c);
    return;
  }
  if (at_rest) {
    // Towards the setpoint (the PD force's sign would follow the velocity noise of a table at rest), with f_s of
    // the segment the push moves into (a table stopped on a boundary breaks away into the one ahead). A profile is
    // never exact (the phase tracker's candidate fits the sliding friction, which need not lie where the breakaway
    // profile does): a push that has not moved the table in kStuckCycles grows until it does.
    const double s = sgn(setpoint_m - x_m);
    const double growth =
        std::min(kStuckMaxGrowth, 1.0 + kStuckGrowth * static_cast<double>(std::max(0, stuck_cycles_ - kStuckCycles)));
    if (growth < kStuckMaxGrowth) ++stuck_cycles_;
    const double breakaway = growth * breakaway_n(estimator, x_m + s * 1e-9, s);
    if (config_.ramp_cycles > 0) {
      // From what the table rested with (its component towards the setpoint), up by breakaway / ramp per sample.
      if (rest_cycles_ == config_.wait_cycles) push_n_ = std::max(0.0, s * c.compensation_n);
      push_n_ = std::min(breakaway, push_n_ + breakaway / static_cast<double>(config_.ramp_cycles));
    } else {
      push_n_ = breakaway;
    }
    rest_cycles_ = config_.wait_cycles + 1;  // pushing: the ramp goes on from push_n_
    c.compensation_n = s * push_n_;
    c.friction_estimate_n = c.compensation_n;  // the friction the command expects to meet
    return;
  }
  stuck_cycles_ = 0;
  rest_cycles_ = 0;
  if (std::fabs(v_mps) < config_.speed_mps) {
    // Creeping towards the setpoint: friction is still the breakaway level (Stribeck), not c^ f_s.
    c.compensation_n = sgn(v_mps) * breakaway_n(estimator, x_m, sgn(v_mps));
    c.friction_estimate_n = c.compensation_n;
  }
}

// RT-safe.
void StandstillPush::hold_elastic(const FrictionEstimator& estimator, double x_m, double v_mps, double setpoint_m,
                                  Compensation& c) noexcept {
  // Farther than the contact yields, or faster than it gives under the integral below: it slid, and the
  // compensation is the sliding one's.
  const double ramp_s = static_cast<double>(std::max(1, config_.ramp_cycles)) * config_.period_s;
  if (std::fabs(x_m - elastic_from_m_) > config_.elastic_m ||
      std::fabs(v_mps) > kElasticSpeedShare * config_.elastic_m / ramp_s) {
    holding_ = false;
    rest_cycles_ = 0;
    stuck_cycles_ = 0;
    return;
  }
  if (!settled_) {
    // The integral of the error (StandstillConfig): the ramp's rate at elastic_m of error, in proportion nearer.
    const double error = setpoint_m - x_m;
    const double s = sgn(error);
    const double rate =
        breakaway_n(estimator, x_m + s * 1e-9, s) / static_cast<double>(std::max(1, config_.ramp_cycles));
    elastic_n_ += s * rate * std::min(1.0, std::fabs(error) / config_.elastic_m);
    // At most the breakaway force, which grows as the rigid push's does while the table does not give: a force
    // past it would break the table away with a kick.
    const double growth =
        std::min(kStuckMaxGrowth, 1.0 + kStuckGrowth * static_cast<double>(std::max(0, stuck_cycles_ - kStuckCycles)));
    const double limit = growth * breakaway_n(estimator, x_m, sgn(elastic_n_));
    if (std::fabs(elastic_n_) >= limit && growth < kStuckMaxGrowth) ++stuck_cycles_;
    elastic_n_ = std::clamp(elastic_n_, -limit, limit);
  }
  c.compensation_n = elastic_n_;
  c.friction_estimate_n = elastic_n_;  // the friction the command expects to meet: the contact's spring force
}

// ---- 5. saturate and slew -------------------------------------------------------------------------------------

CommandShaper::CommandShaper(const ShaperConfig& config) : config_(config) {
  if (!(config.force_limit_n > 0.0 && std::isfinite(config.force_limit_n))) {
    throw std::invalid_argument("controller: force limit must be a positive finite force");
  }
  if (!(config.bumpless_step_n > 0.0 && std::isfinite(config.bumpless_step_n))) {
    throw std::invalid_argument("controller: bumpless step must be > 0 N");
  }
  if (!(config.speed_limit_mps > 0.0 && config.speed_limit_mps < config.max_speed_mps) &&
      !(std::isinf(config.speed_limit_mps) && std::isinf(config.max_speed_mps))) {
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
  if (speed > config_.speed_limit_mps && s.command_n * v_mps > 0.0) {
    const double keep = std::clamp((config_.max_speed_mps - speed) / (config_.max_speed_mps - config_.speed_limit_mps),
                                   0.0, 1.0);
    s.command_n *= keep;
    s.saturated = true;
  }
  last_command_n_ = s.command_n;
  return s;
}

}  // namespace tribo::control
