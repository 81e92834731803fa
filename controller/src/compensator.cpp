#include "tribo/control/compensator.hpp"

#include <cmath>
#include <stdexcept>

namespace tribo::control {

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
Compensation Compensator::compute(const FrictionEstimator& estimator, const LookupPoint& at, const StageSample& s,
                                  double fade, double reference_acceleration_mps2) noexcept {
  Compensation c;
  // The screw's wind-up the setpoint leads by: it carries the table's inertia as well as its friction, (F^ + m x_d'')
  // / k (a CNC's lost-motion compensation).
  const double inertia_n = config_.lead_mass_kg * reference_acceleration_mps2;
  auto lead_m = [&](double force_n) {
    return config_.lead_stiffness_n_per_m > 0.0 ? force_n / config_.lead_stiffness_n_per_m : 0.0;
  };
  const FrictionObserver* obs = estimator.observer();
  if (!obs) {
    c.lead_m = lead_m(inertia_n);
    return c;
  }
  c.friction_estimate_n = obs->friction_estimate_n(at.x_m, at.direction);
  c.compensation_n = obs->friction_estimate_n(at.x_ahead_m, at.direction);
  if (learner_) {
    if (s.gap) learner_->break_interval();
    learner_->update(at.x_m, s.v_mps, s.w_n, s.dt_s);
    const double sign = sgn(at.direction);
    double f = 0.0;
    if (sign != 0.0 && learner_->at(at.x_m, sign, f)) c.friction_estimate_n = sign * f;
    if (sign != 0.0 && learner_->at(at.x_ahead_m, sign, f)) c.compensation_n = sign * f;
  }
  if (bristle_m_ > 0.0) {
    // The bristle state instead of sgn(v) f_s(x): c^ beta.
    const double dx = bristle_primed_ ? at.x_m - bristle_x_m_ : 0.0;
    bristle_.update(dx, obs->shape_at(at.x_m, sgn(dx), std::fabs(s.v_mps)), estimator.shape_mean(), bristle_m_);
    bristle_x_m_ = at.x_m;
    bristle_primed_ = true;
    c.friction_estimate_n = obs->c_hat() * bristle_.value();
    c.compensation_n = c.friction_estimate_n;
  }
  // Fading in after a reversal: the contact's force grows over the presliding travel too.
  c.friction_estimate_n *= fade * at.weight;
  c.compensation_n *= fade * at.weight;
  c.lead_m = lead_m(c.compensation_n + inertia_n);
  return c;
}

}  // namespace tribo::control
