// What a breakaway scan's results give: the profile (each segment's median, its level taken to zero ramp rate),
// the controller's presliding settings, the travel's and the contact distance's medians, and the comparison with a
// true profile (breakaway.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tribo/calibrate/breakaway.hpp"

namespace tribo::calibrate {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

PreslidingSettings presliding_settings(double travel_m, double rigid_below_m, double step_hold_s) {
  PreslidingSettings s;
  if (!(travel_m >= rigid_below_m) || !std::isfinite(travel_m)) return s;
  s.rigid = false;
  s.adapt_after_m = travel_m / 1.7;
  s.bristle_m = travel_m / 4.0;
  s.elastic_m = travel_m;
  s.rest_speed_mps = step_hold_s > 0.0 ? rigid_below_m / step_hold_s : 0.0;
  return s;
}

PreslidingSettings contact_settings(double distance_m, double rigid_below_m) {
  PreslidingSettings s;
  if (!(distance_m >= rigid_below_m) || !std::isfinite(distance_m)) return s;
  s.rigid = false;
  s.adapt_after_m = 1.5 * distance_m;
  s.bristle_m = distance_m;
  s.elastic_m = distance_m;
  return s;
}

std::vector<std::pair<std::string, double>> PreslidingSettings::controller_keys() const {
  if (rigid) return {{"presliding_bristle_m", 0.0}, {"standstill_elastic_m", 0.0}};
  return {{"presliding_adapt_after_m", adapt_after_m}, {"presliding_bristle_m", bristle_m},
          {"standstill_elastic_m", elastic_m},         {"standstill_rest_speed_mps", rest_speed_mps},
          {"standstill_speed_mps", standstill_speed_mps}};
}

double median_presliding_m(const BreakawayScan& scan) {
  std::vector<double> travel;
  for (std::size_t i = 0; i < scan.count(); ++i) {
    if (std::isfinite(scan.measurements()[i].presliding_m)) travel.push_back(scan.measurements()[i].presliding_m);
  }
  if (travel.empty()) return kNaN;
  std::nth_element(travel.begin(), travel.begin() + static_cast<std::ptrdiff_t>(travel.size() / 2), travel.end());
  return travel[travel.size() / 2];
}

double median_contact_m(const BreakawayScan& scan) {
  // The contact's stiffness F_b / d of each ramp that has a distance, its median, and the table's mean breakaway
  // over it: the distance at the mean level, as the map's d (plant: mean f_s / sigma0).
  std::vector<double> stiffness;
  double sum = 0.0;
  for (std::size_t i = 0; i < scan.count(); ++i) {
    const Breakaway& b = scan.measurements()[i];
    sum += std::fabs(b.force_n);
    if (std::isfinite(b.contact_m) && b.contact_m > 0.0) stiffness.push_back(std::fabs(b.force_n) / b.contact_m);
  }
  if (stiffness.empty()) return kNaN;
  std::nth_element(stiffness.begin(), stiffness.begin() + static_cast<std::ptrdiff_t>(stiffness.size() / 2),
                   stiffness.end());
  return sum / static_cast<double>(scan.count()) / stiffness[stiffness.size() / 2];
}

ProfileError compare_profiles(const ProfileSet& measured, const ProfileSet& truth, double scale) {
  const int n = 1000;
  const double period = measured.forward.period_m();
  ProfileError e;
  for (int d = 0; d < 2; ++d) {
    const FrictionProfile& m = d ? measured.forward : measured.backward;
    const FrictionProfile& t = d ? truth.forward : truth.backward;
    double sq = 0.0, mean = 0.0;
    for (int j = 0; j < n; ++j) {
      const double x = m.origin_m() + (j + 0.5) * period / n;
      const double diff = m.at(x) - scale * t.at(x);
      sq += diff * diff;
      mean += scale * t.at(x);
    }
    const double rel = std::sqrt(sq / n) / (mean / n);
    (d ? e.forward_rms_rel : e.backward_rms_rel) = rel;
  }
  return e;
}

std::vector<std::vector<double>> BreakawayScan::segment_medians() const {
  if (phase_ != Phase::done) throw std::logic_error("breakaway scan: the profile exists only once the scan is done");
  const auto n = static_cast<std::size_t>(config_.positions);
  std::vector<std::vector<double>> forces[2] = {std::vector<std::vector<double>>(n),
                                                std::vector<std::vector<double>>(n)};
  for (std::size_t i = 0; i < count_; ++i) {
    const Breakaway& b = results_[i];
    if (b.ramp_n_per_s != config_.ramp_n_per_s) continue;  // a rate check
    forces[b.direction > 0 ? 1 : 0][static_cast<std::size_t>(b.position)].push_back(std::fabs(b.force_n));
  }
  // The median of each segment's ramps, not their mean: on an elastic axis a ramp that started with a step rang
  // the screw's mode and broke the table away 10-14 N early (one of three, on the two-mass ballscrew, in 8 of its
  // 50 forward segments, before the ramp rose to its start); the median of three drops such a one.
  std::vector<std::vector<double>> value(2, std::vector<double>(n));
  for (int d = 0; d < 2; ++d) {
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<double>& f = forces[d][i];
      if (f.empty()) throw std::logic_error("breakaway scan: a segment has no measurement");
      std::sort(f.begin(), f.end());
      const std::size_t m = f.size() / 2;
      value[d][i] = f.size() % 2 == 1 ? f[m] : 0.5 * (f[m - 1] + f[m]);
    }
  }
  return value;
}

BreakawayScan::LevelBias BreakawayScan::level_bias() const { return level_bias(segment_medians()); }

BreakawayScan::LevelBias BreakawayScan::level_bias(const std::vector<std::vector<double>>& median) const {
  std::vector<double> excess[2];
  for (std::size_t i = 0; i < count_; ++i) {
    const Breakaway& b = results_[i];
    if (b.ramp_n_per_s == config_.ramp_n_per_s) continue;
    const int d = b.direction > 0 ? 1 : 0;
    excess[d].push_back(median[d][static_cast<std::size_t>(b.position)] - std::fabs(b.force_n));
  }
  LevelBias bias;
  bias.checks = static_cast<int>(std::min(excess[0].size(), excess[1].size()));
  if (bias.checks < 3) return bias;
  const double per_excess = 1.0 / (1.0 - std::pow(config_.rate_check_fraction, 2.0 / 3.0));
  for (int d = 0; d < 2; ++d) {
    std::vector<double>& e = excess[d];
    std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
    const double b = per_excess * e[e.size() / 2];
    bias.plausible = bias.plausible && std::fabs(b) <= 0.25 * *std::min_element(median[d].begin(), median[d].end());
    (d ? bias.forward_n : bias.backward_n) = b;
  }
  if (!bias.plausible) bias.forward_n = bias.backward_n = 0.0;
  return bias;
}

ProfileSet BreakawayScan::profile() const {
  std::vector<std::vector<double>> value = segment_medians();
  const LevelBias bias = level_bias(value);
  for (int d = 0; d < 2; ++d) {
    for (double& v : value[static_cast<std::size_t>(d)]) v -= d ? bias.forward_n : bias.backward_n;
  }
  const double origin = config_.start_m - 0.5 * segment_m();
  return ProfileSet{FrictionProfile(config_.period_m, origin, value[1]),
                    FrictionProfile(config_.period_m, origin, value[0]), true};
}

}  // namespace tribo::calibrate
