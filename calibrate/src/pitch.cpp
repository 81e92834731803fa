#include "tribo/calibrate/pitch.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tribo::calibrate {
namespace {
void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("pitch run: ") + what);
}
}  // namespace

PitchRun::PitchRun(const PitchRunConfig& c) : config_(c) {
  require(c.direction == 1 || c.direction == -1, "direction must be +1 or -1");
  require(c.distance_m > 0.0, "the distance must be > 0");
  require(c.drive_n >= 0.0 && c.drive_n <= c.force_limit_n, "the drive force must be in 0 .. the force limit");
  require(c.target_speed_mps > 0.0, "the target speed must be > 0");
  require(c.ramp_n_per_s > 0.0, "the ramp rate must be > 0");
  require(c.force_limit_n > 0.0, "the force limit must be > 0");
  require(c.motion_threshold_m > 0.0, "the motion threshold must be > 0");
  require(c.timeout_s > 0.0, "the timeout must be > 0");
  require(c.max_samples >= 100, "max_samples must be >= 100");
  samples_.reserve(c.max_samples);
}

double PitchRun::progress() const noexcept {
  if (phase_ == Phase::done) return 1.0;
  if (samples_.empty()) return 0.0;
  return std::clamp(std::fabs(samples_.back().x_m - samples_.front().x_m) / config_.distance_m, 0.0, 1.0);
}

// RT-safe.
void PitchRun::abort(const char* reason) noexcept {
  if (finished()) return;
  phase_ = Phase::failed;
  failure_ = reason;
}

// RT-safe: no allocation (the record is reserved), no locks, no syscalls.
double PitchRun::step(double t_s, double x_m, double v_mps, double applied_n) noexcept {
  if (finished()) return 0.0;
  const double dir = config_.direction;
  if (!have_t0_) {
    have_t0_ = true;
    t0_ = t_s;
    x0_ = x_m;
    settle_since_ = t_s;
    return 0.0;
  }
  if (!(std::isfinite(x_m) && std::isfinite(v_mps) && std::isfinite(applied_n))) {
    abort("the plant reported a non-finite position, velocity or force");
    return 0.0;
  }
  if (x_m <= config_.travel_min_m || x_m >= config_.travel_max_m) {
    // The end of the usable travel ends the run; what was recorded is kept and analysed.
    if (phase_ == Phase::drive && samples_.size() > 100) {
      phase_ = Phase::done;
    } else {
      abort("travel limit reached before the constant-voltage stretch: start farther from the end (--start)");
    }
    return 0.0;
  }
  if (t_s - t0_ > config_.timeout_s) {
    abort("the run did not cover its distance in time (--timeout): the table is too slow or stuck");
    return 0.0;
  }
  if (phase_ == Phase::settle) {
    // At rest first (the table may still coast from a previous run): x0 is where the ramp starts.
    if (std::fabs(x_m - x0_) > 0.5 * config_.motion_threshold_m) {
      x0_ = x_m;
      settle_since_ = t_s;
    } else if (t_s - settle_since_ >= 0.05) {
      phase_ = Phase::ramp;
      ramp_t0_ = t_s;
    }
    return 0.0;
  }
  if (phase_ == Phase::ramp) {
    const double f = config_.ramp_n_per_s * (t_s - ramp_t0_);
    if (dir * (x_m - x0_) > config_.motion_threshold_m) {
      breakaway_n_ = std::fabs(applied_n);
      drive_n_ = config_.drive_n > 0.0 ? config_.drive_n : std::min(1.5 * breakaway_n_, config_.force_limit_n);
      damping_ = config_.damping_n_s_per_m >= 0.0 ? config_.damping_n_s_per_m
                                                   : 0.5 * breakaway_n_ / config_.target_speed_mps;
      phase_ = Phase::drive;
    } else if (f > config_.force_limit_n) {
      abort("no breakaway up to the force limit at the start: the table is blocked, or raise --force-limit");
      return 0.0;
    } else {
      return dir * f;
    }
  }
  // Constant voltage. A disturbance: an interval over 1.5 of the shortest, or a force applied 2 % of the drive
  // force away from the one commanded (a command that came late or not at all).
  const double dt = t_s - last_t_;
  if (dt > 0.0 && (period_s_ == 0.0 || dt < period_s_)) period_s_ = dt;
  const bool disturbed = !samples_.empty() && (dt > 1.5 * period_s_ ||
                                               std::fabs(applied_n - last_command_n_) > 0.02 * drive_n_);
  if (samples_.size() < samples_.capacity()) {
    samples_.push_back(PitchSample{t_s - t0_, x_m, v_mps, applied_n, disturbed});
  }
  if (std::fabs(x_m - samples_.front().x_m) >= config_.distance_m || samples_.size() == samples_.capacity()) {
    phase_ = Phase::done;
    return 0.0;
  }
  last_t_ = t_s;
  last_command_n_ = dir * std::clamp(drive_n_ - damping_ * std::fabs(v_mps), 0.0, config_.force_limit_n);
  return last_command_n_;
}

double recovery_time_s(const std::vector<PitchSample>& run) {
  if (run.size() < 3) return 0.0;
  std::vector<double> speeds;
  speeds.reserve(run.size());
  for (const PitchSample& p : run) speeds.push_back(std::fabs(p.v_mps));
  std::nth_element(speeds.begin(), speeds.begin() + static_cast<std::ptrdiff_t>(speeds.size() / 2), speeds.end());
  const double median = speeds[speeds.size() / 2];
  // The rise from the start (or, when a disturbance came before, from the last one before) to 63 % of the median.
  double rise_s = run.back().t_s - run.front().t_s;
  double from_s = run.front().t_s;
  for (const PitchSample& p : run) {
    if (p.disturbed) {
      from_s = p.t_s;
    } else if (std::fabs(p.v_mps) >= 0.63 * median) {
      rise_s = p.t_s - from_s;
      break;
    }
  }
  const double period_s = (run.back().t_s - run.front().t_s) / static_cast<double>(run.size() - 1);
  return 5.0 * std::max(rise_s, period_s);
}

std::vector<std::pair<double, double>> velocity_by_position(const std::vector<PitchSample>& run, double grid_m,
                                                            double skip_m) {
  if (!(grid_m > 0.0)) throw std::invalid_argument("pitch: grid step must be > 0");
  std::vector<std::pair<double, double>> out;
  if (run.size() < 2) return out;
  const double dir = run.back().x_m >= run.front().x_m ? 1.0 : -1.0;
  // Along the direction of travel, s = dir (x - x_first); keep the samples where s grows, and none within the
  // recovery time after a disturbance (the next kept one starts a new stretch: no grid point between them).
  struct Point {
    double s, speed;
    bool after_gap;
  };
  std::vector<Point> pts;
  const double recovery_s = recovery_time_s(run);
  double s_max = -1e300, left_out_until = -1e300;
  bool gap = false;
  for (const PitchSample& p : run) {
    if (p.disturbed) left_out_until = p.t_s + recovery_s;
    if (p.t_s <= left_out_until) {
      gap = true;
      continue;
    }
    const double s = dir * (p.x_m - run.front().x_m);
    if (s <= s_max) continue;
    s_max = s;
    pts.push_back(Point{s, std::fabs(p.v_mps), gap});
    gap = false;
  }
  std::size_t j = 0;
  for (double s = skip_m; pts.size() >= 2 && s <= pts.back().s; s += grid_m) {
    while (j + 1 < pts.size() && pts[j + 1].s < s) ++j;
    if (j + 1 >= pts.size()) break;
    const Point& a = pts[j];
    const Point& b = pts[j + 1];
    const double w = (s - a.s) / (b.s - a.s);
    const bool kept = s >= a.s && !b.after_gap;
    out.emplace_back(run.front().x_m + dir * s, kept ? a.speed + w * (b.speed - a.speed) : std::nan(""));
  }
  return out;
}

PitchEstimate estimate_pitch(const std::vector<PitchSample>& run, double grid_m, double skip_m, double max_period_m) {
  const auto vx = velocity_by_position(run, grid_m, skip_m);
  const std::size_t n = vx.size();
  const auto max_lag = static_cast<std::size_t>(std::ceil(max_period_m / grid_m));
  if (n < 3 * max_lag || n < 16) {
    throw std::invalid_argument("pitch: the run covered too little distance at speed for the period searched (need "
                                "three periods; raise --distance)");
  }
  // Detrend: least-squares line through v(x), over the points kept.
  double sx = 0, sy = 0, sxx = 0, sxy = 0, kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(vx[i].second)) continue;
    const double x = static_cast<double>(i);
    kept += 1;
    sx += x;
    sy += vx[i].second;
    sxx += x * x;
    sxy += x * vx[i].second;
  }
  if (kept < 0.5 * static_cast<double>(n)) {
    throw std::invalid_argument("pitch: disturbances (stalls of the plant or the host, late commands) left out " +
                                std::to_string(static_cast<int>(100.0 * (1.0 - kept / static_cast<double>(n)))) +
                                " % of the run: run it again on a quieter host, or the plant in lockstep "
                                "(plant.clock=lockstep)");
  }
  const double slope = (kept * sxy - sx * sy) / (kept * sxx - sx * sx);
  const double icpt = (sy - slope * sx) / kept;
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n; ++i) r[i] = vx[i].second - (icpt + slope * static_cast<double>(i));
  // Autocorrelation (biased normalisation would favour short lags; use the unbiased one over the pairs kept).
  const std::size_t lags = std::min(n / 2, 3 * max_lag + 1);
  std::vector<double> ac(lags + 1, 0.0);
  double r0 = 0.0;
  for (double v : r) {
    if (!std::isnan(v)) r0 += v * v;
  }
  r0 /= kept;
  if (!(r0 > 0.0)) throw std::invalid_argument("pitch: the velocity has no variation to analyse");
  for (std::size_t L = 0; L <= lags; ++L) {
    double s = 0.0, pairs = 0.0;
    for (std::size_t i = 0; i + L < n; ++i) {
      if (std::isnan(r[i]) || std::isnan(r[i + L])) continue;
      s += r[i] * r[i + L];
      pairs += 1;
    }
    ac[L] = pairs > 0 ? s / pairs / r0 : 0.0;
  }
  // First peak: the largest value after the first zero crossing, up to max_period.
  std::size_t z = 1;
  while (z < lags && ac[z] > 0.0) ++z;
  std::size_t best = 0;
  for (std::size_t L = z; L <= std::min(lags - 1, max_lag); ++L) {
    if (best == 0 || ac[L] > ac[best]) best = L;
  }
  // Quantisation and noise alone leave peaks of about 0.13 here (a profile without ripple, unit test).
  if (best == 0 || ac[best] < kMinPeakCorrelation) {
    throw std::invalid_argument("pitch: no periodic part found in the velocity (autocorrelation peak " +
                                std::to_string(best == 0 ? 0.0 : ac[best]) + " < " +
                                std::to_string(kMinPeakCorrelation) + ")");
  }
  auto refine = [&ac](std::size_t L) {  // parabola through the three points around a peak
    if (L == 0 || L + 1 >= ac.size()) return static_cast<double>(L);
    const double a = ac[L - 1], b = ac[L], c = ac[L + 1];
    const double den = a - 2.0 * b + c;
    return den < 0.0 ? static_cast<double>(L) + 0.5 * (a - c) / den : static_cast<double>(L);
  };
  PitchEstimate e;
  e.peak_correlation = ac[best];
  e.length_m = static_cast<double>(n) * grid_m;
  e.left_out_m = (static_cast<double>(n) - kept) * grid_m;
  bool before = false;
  for (const PitchSample& p : run) {
    e.disturbances += p.disturbed && !before ? 1 : 0;
    before = p.disturbed;
  }
  // Peaks near k * first, refined; the period is the least-squares slope through the origin.
  std::vector<double> ks, lags_k;
  const double first = refine(best);
  for (int k = 1;; ++k) {
    const double guess = k * first;
    if (guess + 2.0 >= static_cast<double>(lags)) break;
    const auto lo = static_cast<std::size_t>(std::max(1.0, guess - 0.25 * first));
    const auto hi = static_cast<std::size_t>(std::min(static_cast<double>(lags - 1), guess + 0.25 * first));
    std::size_t p = lo;
    for (std::size_t L = lo; L <= hi; ++L) {
      if (ac[L] > ac[p]) p = L;
    }
    ks.push_back(k);
    lags_k.push_back(refine(p));
  }
  double skk = 0, skl = 0;
  for (std::size_t i = 0; i < ks.size(); ++i) {
    skk += ks[i] * ks[i];
    skl += ks[i] * lags_k[i];
  }
  const double per = skl / skk;
  double res = 0.0;
  for (std::size_t i = 0; i < ks.size(); ++i) res += std::pow(lags_k[i] - per * ks[i], 2);
  e.peaks = static_cast<int>(ks.size());
  e.period_m = per * grid_m;
  e.stderr_m = ks.size() > 1 ? std::sqrt(res / static_cast<double>(ks.size() - 1) / skk) * grid_m : 0.0;
  return e;
}

}  // namespace tribo::calibrate
