#include "tribo/control/standstill.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tribo::control {

namespace {
// Setup. A time in whole samples of the period; throws on a negative or non-finite time or period.
int in_samples(double time_s, double period_s) {
  if (!(period_s > 0.0 && std::isfinite(period_s))) {
    throw std::invalid_argument("controller: the standstill push needs a positive sample period");
  }
  if (!(time_s >= 0.0 && time_s / period_s < 1e9)) {
    throw std::invalid_argument("controller: standstill wait and ramp must be finite and >= 0 s");
  }
  return static_cast<int>(std::lround(time_s / period_s));
}
}  // namespace

StandstillPush::StandstillPush(const StandstillConfig& config)
    : config_(config), wait_cycles_(in_samples(config.wait_s, config.period_s)),
      ramp_cycles_(in_samples(config.ramp_s, config.period_s)) {
  if (!(config.tolerance_m >= 0.0 && config.scale >= 0.0 && std::isfinite(config.tolerance_m) &&
        std::isfinite(config.scale))) {
    throw std::invalid_argument("controller: standstill tolerance and scale must be finite and >= 0");
  }
  if (!(config.elastic_m >= 0.0 && config.rest_speed_mps >= 0.0 && std::isfinite(config.elastic_m) &&
        std::isfinite(config.rest_speed_mps))) {
    throw std::invalid_argument("controller: standstill elastic travel and rest speed must be finite and >= 0");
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
  const bool setpoint_moved = setpoint_m != last_setpoint_m_;
  if (setpoint_moved || off_by > 2.0 * config_.tolerance_m) settled_ = false;
  if (at_rest && off_by <= config_.tolerance_m) settled_ = true;
  last_setpoint_m_ = setpoint_m;
  const bool enabled = config_.mode == StandstillMode::breakaway && estimator.observer() != nullptr;
  if (phase_ == Phase::holding && (setpoint_moved || !enabled)) {
    phase_ = Phase::waiting;  // let go; the table has waited its wait already
    rest_cycles_ = wait_cycles_;
  }
  if (phase_ == Phase::holding) {
    hold_elastic(estimator, x_m, v_mps, setpoint_m, c);
    if (phase_ == Phase::holding) return;
  }
  if (!enabled || settled_ || !at_rest) {
    stuck_cycles_ = 0;
    phase_ = Phase::moving;
    if (enabled && !settled_ && std::fabs(v_mps) < config_.speed_mps) {
      // Creeping towards the setpoint: friction is still the breakaway level (Stribeck), not c^ f_s.
      c.compensation_n = sgn(v_mps) * breakaway_n(estimator, x_m, sgn(v_mps));
      c.friction_estimate_n = c.compensation_n;
    }
    return;
  }
  // At rest and off the setpoint.
  if (phase_ == Phase::moving) {
    phase_ = Phase::waiting;
    rest_cycles_ = 0;
  }
  if (phase_ == Phase::waiting && rest_cycles_ < wait_cycles_) {
    ++rest_cycles_;  // a zero crossing at a reversal, or the start of a stop: not stuck yet
    return;
  }
  if (config_.elastic_m > 0.0) {
    // On an elastic contact: from the force the table rested with, in charge until the setpoint moves or it slides.
    phase_ = Phase::holding;
    elastic_n_ = c.compensation_n;
    elastic_from_m_ = x_m;
    stuck_cycles_ = 0;
    hold_elastic(estimator, x_m, v_mps, setpoint_m, c);
    return;
  }
  // Towards the setpoint (the PD force's sign would follow the velocity noise of a table at rest), with f_s of
  // the segment the push moves into (a table stopped on a boundary breaks away into the one ahead). A profile is
  // never exact (the phase tracker's candidate fits the sliding friction, which need not lie where the breakaway
  // profile does): a push that has not moved the table in kStuckCycles grows until it does.
  const double s = sgn(setpoint_m - x_m);
  const double growth =
      std::min(kStuckMaxGrowth, 1.0 + kStuckGrowth * static_cast<double>(std::max(0, stuck_cycles_ - kStuckCycles)));
  if (growth < kStuckMaxGrowth) ++stuck_cycles_;
  const double breakaway = growth * breakaway_n(estimator, x_m + s * kAheadM, s);
  if (ramp_cycles_ > 0) {
    // From what the table rested with (its component towards the setpoint), up by breakaway / ramp per sample.
    if (phase_ == Phase::waiting) push_n_ = std::max(0.0, s * c.compensation_n);
    push_n_ = std::min(breakaway, push_n_ + breakaway / static_cast<double>(ramp_cycles_));
  } else {
    push_n_ = breakaway;
  }
  phase_ = Phase::pushing;
  c.compensation_n = s * push_n_;
  c.friction_estimate_n = c.compensation_n;  // the friction the command expects to meet
}

// RT-safe.
void StandstillPush::hold_elastic(const FrictionEstimator& estimator, double x_m, double v_mps, double setpoint_m,
                                  Compensation& c) noexcept {
  // Farther than the contact yields, or faster than it gives under the integral below: it slid, and the
  // compensation is the sliding one's.
  const double ramp_s = static_cast<double>(std::max(1, ramp_cycles_)) * config_.period_s;
  if (std::fabs(x_m - elastic_from_m_) > config_.elastic_m ||
      std::fabs(v_mps) > kElasticSpeedShare * config_.elastic_m / ramp_s) {
    phase_ = Phase::moving;
    stuck_cycles_ = 0;
    return;
  }
  if (!settled_) {
    // The integral of the error (StandstillConfig): the ramp's rate at elastic_m of error, in proportion nearer.
    const double error = setpoint_m - x_m;
    const double s = sgn(error);
    const double rate =
        breakaway_n(estimator, x_m + s * kAheadM, s) / static_cast<double>(std::max(1, ramp_cycles_));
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

}  // namespace tribo::control
