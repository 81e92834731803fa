#include <algorithm>
#include <cmath>
#include <map>

#include "golden_section.hpp"
#include "tribo/calibrate/speed_sweep.hpp"

namespace tribo::calibrate {
namespace {

constexpr double kBinRatio = 1.25;  // the speed bins' width, a ratio
constexpr std::size_t kBinSamples = 5;

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

std::vector<SpeedPoint> slip_points(const SpeedSweep& sweep, int direction, const FrictionProfile* profile) {
  const SpeedSweepConfig& c = sweep.config();
  const std::vector<SweepSample>& s = sweep.samples();
  const bool shaped = profile != nullptr && !profile->empty();
  const double level = shaped ? window_mean_n(*profile, c.window_start_m, c.window_end_m) : 1.0;
  std::map<long, std::pair<std::vector<double>, std::vector<double>>> bins;  // by log speed: speeds, frictions
  for (const SpeedRunResult& r : sweep.runs()) {
    if (r.steady || r.direction != direction || r.end_sample > s.size()) continue;
    for (std::size_t k = std::max<std::size_t>(r.first_sample, 1); k + 1 < r.end_sample; ++k) {
      const SweepSample &a = s[k - 1], &b = s[k], &n = s[k + 1];
      if (b.x_m < c.window_start_m || b.x_m > c.window_end_m) continue;
      const double d1 = direction * (b.x_m - a.x_m), d2 = direction * (n.x_m - b.x_m);
      const double t1 = b.t_s - a.t_s, t2 = n.t_s - b.t_s;
      if (!(d1 > 0.0 && d2 > 0.0 && t1 > 0.0 && t2 > 0.0)) continue;  // stuck on a side: static, not sliding
      const double v = (d1 + d2) / (t1 + t2), acc = 2.0 * (d2 / t2 - d1 / t1) / (t1 + t2);
      // b's force spans the period before it, n's the one after: the change of speed between their middles.
      double f = direction * 0.5 * (b.force_n + n.force_n) - c.mass_kg * acc;
      if (shaped) f *= level / profile->at(b.x_m);
      auto& bin = bins[std::lround(std::floor(std::log(v) / std::log(kBinRatio)))];
      bin.first.push_back(v);
      bin.second.push_back(f);
    }
  }
  std::vector<SpeedPoint> points;
  for (const auto& [key, bin] : bins) {
    if (bin.first.size() >= kBinSamples) points.push_back({median(bin.first), median(bin.second)});
  }
  return points;
}

SpeedCurveFit fit_sweep_runs(const SpeedSweep& sweep, int direction, const FrictionProfile* profile) {
  const SpeedSweepConfig& c = sweep.config();
  std::vector<SpeedPoint> steady;
  for (const SpeedRunResult& r : sweep.runs()) {
    if (r.steady && r.direction == direction) steady.push_back({r.speed_mps, r.force_n});
  }
  const bool shaped = profile != nullptr && !profile->empty();
  SpeedCurveFit fit = fit_speed_curve(steady, shaped ? window_mean_n(*profile, c.window_start_m, c.window_end_m) : 0.0);
  if (fit.stribeck_at_edge >= 0 || !(fit.curve.sliding_ratio < 1.0)) return fit;
  double slowest = INFINITY;
  for (const SpeedPoint& p : steady) slowest = std::min(slowest, p.speed_mps);
  std::vector<SpeedPoint> slips;
  for (const SpeedPoint& p : slip_points(sweep, direction, profile)) {
    if (p.speed_mps < slowest) slips.push_back(p);
  }
  if (slips.size() < 3) return fit;
  const double f0 = fit.level_n, r = fit.curve.sliding_ratio, b = fit.curve.viscous_n_s_per_m;
  auto cost = [&](double vs) {
    double sse = 0.0;
    for (const SpeedPoint& p : slips) {
      const double q = p.speed_mps / vs, e = p.force_n - f0 * (r + (1.0 - r) * std::exp(-q * q)) - b * p.speed_mps;
      sse += e * e;
    }
    return sse;
  };
  // Over [a quarter of the slowest slip, the slowest steady run].
  const double lo = 0.25 * slips.front().speed_mps, vs = best_on_log_grid(lo, slowest, 60, cost);
  fit.curve.stribeck_speed_mps = vs;
  fit.stribeck_speed_se_mps = 0.0;
  fit.stribeck_at_edge = vs <= 1.01 * lo ? -1 : 0;
  fit.slip_points = static_cast<int>(slips.size());
  return fit;
}

}  // namespace tribo::calibrate
