#include "tribo/control/estimator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tribo::control {

namespace {

FrictionShape shape_for(Scheme scheme, const ProfileSet& profiles, const SpeedCurve& map) {
  switch (scheme) {
    case Scheme::position: return FrictionShape::symmetric(profiles.forward).along(map);
    case Scheme::asymmetric: return FrictionShape::by_direction(profiles).along(map);
    case Scheme::constant:
    case Scheme::none: break;
  }
  return FrictionShape::unit();
}

}  // namespace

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
  const SpeedCurve& m = config.map;
  const bool ratio_ok = m.sliding_ratio > 0.0 && m.sliding_ratio <= 1.0;
  const bool speed_ok = m.stribeck_speed_mps > 0.0 && std::isfinite(m.stribeck_speed_mps);
  if (!ratio_ok || !speed_ok || !(m.viscous_n_s_per_m >= 0.0 && std::isfinite(m.viscous_n_s_per_m))) {
    throw std::invalid_argument("controller: the friction map needs sliding_ratio in (0, 1], stribeck_speed_mps > 0 "
                                "and viscous_n_s_per_m >= 0, all finite");
  }
  const bool have_profile = !profiles.forward.empty();
  if (have_profile) mean_shape_n_ = profiles.forward.mean_n();
  for (Scheme s : {Scheme::constant, Scheme::position, Scheme::asymmetric}) {
    if (s != Scheme::constant && !have_profile) continue;
    tracks_[index(s)].single.emplace(observer_params(s, profiles, force_limit_n), shape_for(s, profiles, config.map));
  }
  if (config.phase_candidates > 0 && have_profile) {
    const int k = config.phase_candidates;
    const double period = profiles.forward.period_m();
    for (Scheme s : {Scheme::position, Scheme::asymmetric}) {
      Track& t = tracks_[index(s)];
      const FrictionShape shape = shape_for(s, profiles, config.map);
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
  // The memory runs with the sliding: a creep far below kTrackSpeedMps (a contact settling at rest, micrometres a
  // second) counts in proportion, as its residual is the holding force's, not the sliding friction's.
  const double sliding = std::min(1.0, std::fabs(v_mps) / kTrackSpeedMps);
  const double keep = std::exp(-dt_s * sliding / config_.phase_memory_s);
  std::size_t best = t.best;
  for (std::size_t j = 0; j < t.candidates.size(); ++j) {
    t.candidates[j].update(x_m, v_mps, w_n, dt_s);
    if (sliding > 0.0) {
      const double r = t.candidates[j].last_residual_n();
      t.costs[j] = keep * t.costs[j] + (1.0 - keep) * r * r;
    }
    if (t.costs[j] < t.costs[best]) best = j;
  }
  if (t.costs[best] < kSwitchCostRatio * t.costs[t.best]) t.best = best;
}

// RT-safe.
void FrictionEstimator::update(const StageSample& s, bool learn) noexcept {
  Track& t = track();
  if (s.gap || !learn) {
    if (t.single) t.single->break_interval();
    for (auto& o : t.candidates) o.break_interval();
  }
  if (!learn) return;
  if (!t.candidates.empty()) {
    track_phase(t, s.x_m, s.v_mps, s.w_n, s.dt_s);
  } else if (t.single) {
    t.single->update(s.x_m, s.v_mps, s.w_n, s.dt_s);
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

}  // namespace tribo::control
