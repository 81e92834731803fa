#include "tribo/control/profile_learner.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tribo::control {

ProfileLearner::ProfileLearner(const LearnerConfig& c) : config_(c) {
  if (!(c.period_m > 0.0 && std::isfinite(c.period_m))) throw std::invalid_argument("learner: period must be > 0");
  if (c.bins < 1 || c.bins > 100000) throw std::invalid_argument("learner: bins must be 1..100000");
  if (!(c.mass_kg > 0.0)) throw std::invalid_argument("learner: mass must be > 0");
  if (c.max_weight < 1) throw std::invalid_argument("learner: max weight must be >= 1");
  for (int d = 0; d < 2; ++d) {
    value_[d].assign(static_cast<std::size_t>(c.bins), 0.0);
    weight_[d].assign(static_cast<std::size_t>(c.bins), 0u);
  }
}

// RT-safe.
std::size_t ProfileLearner::bin(double x_m) const noexcept {
  const double u = (x_m - config_.origin_m) / config_.period_m;
  const double frac = u - std::floor(u);
  return std::min(static_cast<std::size_t>(frac * config_.bins), static_cast<std::size_t>(config_.bins - 1));
}

// RT-safe: no allocation.
void ProfileLearner::update(double x_m, double v_mps, double w_n, double dt_s) noexcept {
  if (primed_ && dt_s > 0.0) {
    const double v_bar = 0.5 * (v_prev_ + v_mps);
    // Learn only while moving one way through the whole interval.
    if (std::fabs(v_bar) > config_.min_speed_mps && v_prev_ * v_mps > 0.0) {
      const double friction = w_n - config_.mass_kg * (v_mps - v_prev_) / dt_s;
      const int d = v_bar > 0.0 ? 1 : 0;
      const std::size_t b = bin(0.5 * (x_prev_ + x_m));
      std::uint32_t& n = weight_[d][b];
      n = std::min<std::uint32_t>(n + 1, static_cast<std::uint32_t>(config_.max_weight));
      value_[d][b] += ((v_bar > 0.0 ? friction : -friction) - value_[d][b]) / n;
    }
  }
  x_prev_ = x_m;
  v_prev_ = v_mps;
  primed_ = true;
}

// RT-safe.
bool ProfileLearner::at(double x_m, double direction, double& value_n) const noexcept {
  const int d = direction < 0.0 ? 0 : 1;
  const std::size_t b = bin(x_m);
  if (weight_[d][b] == 0) return false;
  value_n = value_[d][b];
  return true;
}

bool ProfileLearner::learnt(double direction) const noexcept {
  const auto& w = weight_[direction < 0.0 ? 0 : 1];
  return std::any_of(w.begin(), w.end(), [](std::uint32_t n) { return n > 0; });
}

ProfileSet ProfileLearner::profile() const {
  if (!learnt(1.0) && !learnt(-1.0)) throw std::logic_error("learner: nothing learnt yet");
  std::vector<double> out[2];
  for (int d = 0; d < 2; ++d) {
    // A direction not travelled yet takes the other's table.
    const int src = learnt(d ? 1.0 : -1.0) ? d : 1 - d;
    double sum = 0.0;
    int n = 0;
    for (std::size_t b = 0; b < value_[src].size(); ++b) {
      if (weight_[src][b] > 0) {
        sum += value_[src][b];
        ++n;
      }
    }
    out[d] = value_[src];
    for (std::size_t b = 0; b < out[d].size(); ++b) {
      if (weight_[src][b] == 0 || !(out[d][b] > 0.0)) out[d][b] = std::max(sum / n, 1e-9);
    }
  }
  return ProfileSet{FrictionProfile(config_.period_m, config_.origin_m, out[1]),
                    FrictionProfile(config_.period_m, config_.origin_m, out[0]), true};
}

}  // namespace tribo::control
