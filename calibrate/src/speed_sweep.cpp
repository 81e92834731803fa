#include "tribo/calibrate/speed_sweep.hpp"

#include "contact.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace tribo::calibrate {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("speed sweep: " + what);
}

// The trapezoid of a move over distance d at speed v with acceleration a: its ramp time, top speed, duration.
struct Trapezoid {
  double ramp_s, top_mps, total_s;
};
Trapezoid trapezoid(double d, double v, double a) {
  const double ramp_m = 0.5 * v * v / a;
  if (2.0 * ramp_m >= d) {
    const double top = std::sqrt(a * d);
    return {top / a, top, 2.0 * top / a};
  }
  return {v / a, v, 2.0 * v / a + (d - 2.0 * ramp_m) / v};
}

}  // namespace

SpeedSweep::SpeedSweep(const SpeedSweepConfig& c, double start_m) : config_(c) {
  require(!c.speeds_mps.empty(), "no speeds");
  for (std::size_t i = 0; i < c.speeds_mps.size(); ++i) {
    require(c.speeds_mps[i] > 0.0 && std::isfinite(c.speeds_mps[i]), "every speed must be > 0 and finite");
    require(i == 0 || c.speeds_mps[i] > c.speeds_mps[i - 1], "the speeds must ascend");
  }
  require(c.window_end_m > c.window_start_m, "the window must have a length (window end > start)");
  require(c.accel_mps2 > 0.0 && c.mass_kg > 0.0 && c.bandwidth_hz > 0.0 && c.force_limit_n > 0.0,
          "acceleration, mass, bandwidth and force limit must be > 0");
  require(c.settle_s >= 0.0 && c.positioning_speed_mps > 0.0, "settle time >= 0 and positioning speed > 0");
  require(std::isfinite(start_m), "the table's position is not finite");
  const double w = 2.0 * M_PI * c.bandwidth_hz;
  kp_ = 3.0 * c.mass_kg * w * w;
  kd_ = 3.0 * c.mass_kg * w;
  ki_ = c.mass_kg * w * w * w;
  const double vmax = c.speeds_mps.back();
  const double margin = 0.5 * vmax * vmax / c.accel_mps2 + 3.0 * vmax / w;
  region_lo_ = c.window_start_m - margin;
  region_hi_ = c.window_end_m + margin;
  if (region_lo_ < c.travel_min_m || region_hi_ > c.travel_max_m) {
    char b[320];
    std::snprintf(b, sizeof b, "it needs %.4f .. %.4f m (the window and %.1f mm on each side to reach %.3f m/s and "
                  "settle) inside the travel %.4f .. %.4f m: a shorter window, a lower top speed or a higher "
                  "acceleration", region_lo_, region_hi_, margin * 1e3, vmax, c.travel_min_m, c.travel_max_m);
    throw std::invalid_argument(std::string("speed sweep: ") + b);
  }
  require(start_m >= c.travel_min_m && start_m <= c.travel_max_m, "the table is outside the travel");
  moves_.push_back({start_m, region_lo_, std::min(c.positioning_speed_mps, vmax), -1});
  double planned_s = trapezoid(std::max(std::fabs(region_lo_ - start_m), 1e-9), moves_[0].v_mps, c.accel_mps2).total_s;
  for (double v : c.speeds_mps) {
    for (int dir : {1, -1}) {
      runs_.push_back(SpeedRunResult{dir, v});
      moves_.push_back({dir > 0 ? region_lo_ : region_hi_, dir > 0 ? region_hi_ : region_lo_, v,
                        static_cast<int>(runs_.size()) - 1});
      planned_s += trapezoid(region_hi_ - region_lo_, v, c.accel_mps2).total_s + c.settle_s;
    }
  }
  samples_.reserve(std::min(c.max_samples, static_cast<std::size_t>(planned_s * 1100.0) + 1000));
}

double SpeedSweep::progress() const noexcept {
  if (phase_ == Phase::done) return 1.0;
  return static_cast<double>(move_) / static_cast<double>(moves_.size());
}

// RT-safe.
void SpeedSweep::abort(const char* reason) noexcept {
  if (finished()) return;
  phase_ = Phase::failed;
  failure_ = reason;
}

// RT-safe.
void SpeedSweep::start_move(std::size_t index, double t_s) noexcept {
  move_ = index;
  move_t0_ = t_s;
  const Move& m = moves_[index];
  const double d = std::fabs(m.b_m - m.a_m);
  move_len_s_ = d > 0.0 ? trapezoid(d, m.v_mps, config_.accel_mps2).total_s : 0.0;
  w_n_ = w_v_ = w_v2_ = w_force_ = w_weight_ = w_time_ = w_work_ = w_distance_ = w_energy_ = 0.0;
  in_window_ = on_path_ = false;
  if (m.run >= 0) runs_[static_cast<std::size_t>(m.run)].first_sample = samples_.size();
}

// RT-safe.
void SpeedSweep::reference(double tau, double& x, double& v, double& a) const noexcept {
  const Move& m = moves_[move_];
  const double d = std::fabs(m.b_m - m.a_m), s = m.b_m >= m.a_m ? 1.0 : -1.0;
  x = m.b_m;
  v = a = 0.0;
  if (d == 0.0 || tau >= move_len_s_) return;
  const Trapezoid z = trapezoid(d, m.v_mps, config_.accel_mps2);
  const double acc = config_.accel_mps2;
  if (tau < z.ramp_s) {
    x = m.a_m + s * 0.5 * acc * tau * tau;
    v = s * acc * tau;
    a = s * acc;
  } else if (tau < z.total_s - z.ramp_s) {
    x = m.a_m + s * (0.5 * z.top_mps * z.ramp_s + z.top_mps * (tau - z.ramp_s));
    v = s * z.top_mps;
  } else {
    const double r = z.total_s - tau;
    x = m.b_m - s * 0.5 * acc * r * r;
    v = s * acc * r;
    a = -s * acc;
  }
}

// RT-safe: the table's speed at samples()[k], the slope of a straight line through the positions within
// kSlopeHalfWidth samples each side (the encoder's own speed moves in counts per period: 0.5 mm/s on a 0.5 um
// encoder at 1 kHz, 0.1 N of m dv / T on 20 kg over a 0.1 s window, the viscous term's size at the fastest runs).
// Without the record (past max_samples), the sample's own speed.
double SpeedSweep::speed_at(std::size_t k, double fallback_mps) const noexcept {
  if (k >= samples_.size()) return fallback_mps;
  const std::size_t lo = k >= kSlopeHalfWidth ? k - kSlopeHalfWidth : 0;
  const std::size_t hi = std::min(samples_.size() - 1, k + kSlopeHalfWidth);
  if (hi <= lo) return fallback_mps;
  double st = 0.0, sx = 0.0, n = 0.0;
  for (std::size_t i = lo; i <= hi; ++i) st += samples_[i].t_s, sx += samples_[i].x_m, n += 1.0;
  const double tm = st / n, xm = sx / n;
  double stt = 0.0, stx = 0.0;
  for (std::size_t i = lo; i <= hi; ++i) {
    const double dt = samples_[i].t_s - tm;
    stt += dt * dt;
    stx += dt * (samples_[i].x_m - xm);
  }
  return stt > 0.0 ? stx / stt : fallback_mps;
}

// RT-safe: sample k of the window's path (recorded, k >= 1) in the run's mean: its force, the mean over the period
// before it, weighed by the distance the table covered over that period (the speed there, the mean of the slopes of
// the positions at the step's two ends, times the period) and by the taper at the step's middle; and the change of
// kinetic energy the taper's step weighs. Over the tapered window, the force's work less the friction's is
// -sum(m v^2 / 2 x its change of taper), so the mean friction is (work + that) / distance, all weighed by the taper.
// Why each part: a plain mean of the samples weighs each position by the time spent there, and the table is slower
// where friction is higher (at 0.2 m/s a ballscrew lead's 9 N ripple passes at 40 Hz, near the sweep loop's
// bandwidth: the fastest runs read 0.09-0.13 N high, 0.6 N s/m of viscous friction between the fastest two).
// Weighed by the encoder's own steps, the force answers the counts it weighs by (0.13 N high at 2 mm/s). And
// without the taper the change of speed is that between two instants, each a slope over 15 ms that misses the
// speed's jitter under the loop's force: the fast runs still scattered 0.04-0.06 N about the curve; the taper's
// quarters make it the change between the mean speeds over them.
void SpeedSweep::add_distance(std::size_t k) noexcept {
  const SweepSample& a = samples_[k - 1];
  const SweepSample& b = samples_[k];
  const double direction = runs_[static_cast<std::size_t>(moves_[move_].run)].direction;
  // The slope at k - 1 is the one the sample before took at its own end.
  const double before = k - 1 == w_speed_k_ ? w_speed_ : speed_at(k - 1, a.v_mps);
  w_speed_ = speed_at(k, b.v_mps);
  w_speed_k_ = k;
  const double v = std::max(0.0, direction * 0.5 * (before + w_speed_));
  const double w0 = config_.window_start_m, w1 = config_.window_end_m;
  const double ds = v * (b.t_s - a.t_s), w = window_taper(0.5 * (a.x_m + b.x_m), w0, w1);
  w_work_ += w * direction * b.force_n * ds;
  w_distance_ += w * ds;
  w_energy_ += 0.5 * config_.mass_kg * v * v * (window_taper(b.x_m, w0, w1) - window_taper(a.x_m, w0, w1));
}

// RT-safe: the run's means from the window's sums.
void SpeedSweep::close_window() noexcept {
  const int run = moves_[move_].run;
  if (run < 0) return;
  SpeedRunResult& r = runs_[static_cast<std::size_t>(run)];
  r.end_sample = samples_.size();
  r.samples = static_cast<std::size_t>(w_n_);
  if (w_n_ < 2.0 || !(w_t1_ > w_t0_) || !(w_weight_ > 0.0 && w_time_ > 0.0)) return;
  const double mean_v = w_v_ / w_n_;
  r.speed_mps = mean_v;
  r.speed_cv = mean_v > 0.0 ? std::sqrt(std::max(0.0, w_v2_ / w_n_ - mean_v * mean_v)) / mean_v : INFINITY;
  // The mean over the window's positions (add_distance). Without the record (past max_samples), the mean over its
  // time, each sample weighed by the part of its step inside, less m dv / T from the samples' own speeds.
  const bool recorded = w_recorded_ && w_k0_ > 0;
  if (recorded) {
    while (w_done_ < w_k1_) add_distance(++w_done_);
  }
  if (recorded && w_distance_ > 0.0) {
    r.force_n = (w_work_ + w_energy_) / w_distance_;
  } else {
    r.force_n = r.direction * (w_force_ / w_weight_ - config_.mass_kg * (w_v1_ - w_v0_) / w_time_);
  }
  r.slowest_mps = w_min_;
  r.steady = r.samples >= 20 && w_min_ >= 0.25 * r.target_mps && std::fabs(mean_v - r.target_mps) <= 0.1 * r.target_mps;
}

// RT-safe: no allocation (the record is reserved), no locks, no syscalls.
double SpeedSweep::step(double t_s, double x_m, double v_mps, double applied_n) noexcept {
  if (finished()) return 0.0;
  if (!(std::isfinite(t_s) && std::isfinite(x_m) && std::isfinite(v_mps) && std::isfinite(applied_n))) {
    abort("the plant reported a non-finite time, position, velocity or force");
    return 0.0;
  }
  if (x_m < config_.travel_min_m || x_m > config_.travel_max_m) {
    abort("the table left the travel: check --travel-min / --travel-max and the force limit");
    return 0.0;
  }
  if (!started_) {
    started_ = true;
    last_t_ = t_s;
    x_last_ = x_m;
    start_move(0, t_s);
  }
  const double tau = t_s - move_t0_;
  double xr = 0.0, vr = 0.0, ar = 0.0;
  reference(tau, xr, vr, ar);
  const double e = xr - x_m;
  if (std::fabs(e) > std::max(0.01, 0.2 * (region_hi_ - region_lo_))) {
    abort("the table does not follow the sweep's move: blocked, or raise --force-limit");
    return 0.0;
  }
  const double dt = std::max(0.0, t_s - last_t_);
  last_t_ = t_s;
  const double u = kp_ * e + kd_ * (vr - v_mps) + ki_ * integral_ + config_.mass_kg * ar;
  if (std::fabs(u) < config_.force_limit_n) integral_ += e * dt;  // no wind-up at the limit
  const bool recorded = samples_.size() < samples_.capacity();
  if (recorded) samples_.push_back(SweepSample{t_s, x_m, v_mps, applied_n, xr});
  // The window: the cruise of a measured run. Its speed from the samples inside the window's positions; its
  // friction from the samples whose path since the one before reaches into it (add_distance).
  const Move& m = moves_[move_];
  const bool cruise = m.run >= 0 && ar == 0.0 && tau < move_len_s_;
  const double w0 = config_.window_start_m, w1 = config_.window_end_m;
  if (cruise && x_m >= w0 && x_m <= w1) {
    if (!in_window_) {
      in_window_ = true;
      w_t0_ = t_s;
      w_min_ = std::fabs(v_mps);
    }
    w_min_ = std::min(w_min_, std::fabs(v_mps));
    w_t1_ = t_s;
    w_n_ += 1.0;
    w_v_ += std::fabs(v_mps);
    w_v2_ += v_mps * v_mps;
  }
  const double lo = std::max(std::min(x_last_, x_m), w0), hi = std::min(std::max(x_last_, x_m), w1);
  if (cruise && hi > lo) {
    if (!on_path_) {
      on_path_ = true;
      w_v0_ = v_mps;
      w_k0_ = samples_.size() - 1;
      w_done_ = w_k0_ - 1;
      w_recorded_ = recorded;
    }
    const double inside = (hi - lo) / std::fabs(x_m - x_last_);
    w_recorded_ = w_recorded_ && recorded;
    w_k1_ = samples_.size() - 1;
    w_v1_ = v_mps;
    w_force_ += inside * applied_n;
    w_weight_ += inside;
    w_time_ += inside * dt;
  }
  x_last_ = x_m;
  // Each path sample's distance once the positions around it are in.
  if (on_path_ && w_recorded_ && w_k0_ > 0 && samples_.size() > kSlopeHalfWidth) {
    const std::size_t ready = std::min(samples_.size() - 1 - kSlopeHalfWidth, w_k1_);
    while (w_done_ < ready) add_distance(++w_done_);
  }
  if (tau >= move_len_s_ + config_.settle_s) {
    close_window();
    if (move_ + 1 == moves_.size()) {
      phase_ = Phase::done;
      return 0.0;
    }
    start_move(move_ + 1, t_s);
  }
  return std::clamp(u, -config_.force_limit_n, config_.force_limit_n);
}

ProfileSet profile_from_runs(const SpeedSweep& sweep, double period_m, double origin_m, int segments,
                             const SpeedCurve& forward, const SpeedCurve& backward, double contact_m,
                             double contact_level_n) {
  const SpeedSweepConfig& c = sweep.config();
  require(period_m > 0.0 && std::isfinite(period_m) && segments >= 1 && std::isfinite(origin_m),
          "profile from the runs: a period > 0 and one segment or more");
  if (c.window_end_m - c.window_start_m < period_m) {
    char b[200];
    std::snprintf(b, sizeof b, "profile from the runs: the window (%.1f mm) is shorter than the profile's period "
                  "(%.1f mm): a longer window", 1e3 * (c.window_end_m - c.window_start_m), 1e3 * period_m);
    throw std::invalid_argument(b);
  }
  const double seg = period_m / segments, v = c.speeds_mps.front();
  std::vector<double> sum[2] = {std::vector<double>(segments, 0.0), std::vector<double>(segments, 0.0)};
  std::vector<int> count[2] = {std::vector<int>(segments, 0), std::vector<int>(segments, 0)};
  // The samples' own noise, from their second differences (a slowly varying friction drops out): var = E[d2^2] / 6.
  double d2_sum[2] = {0.0, 0.0}, d2_count[2] = {0.0, 0.0};
  const auto& runs = sweep.runs();
  for (const SpeedRunResult& r : runs) {
    if (r.target_mps != v || r.end_sample > sweep.samples().size()) continue;
    const int d = r.direction > 0 ? 0 : 1;
    const SpeedCurve& curve = d == 0 ? forward : backward;
    double f1 = NAN, f2 = NAN;  // the two samples before, NaN outside the window
    for (std::size_t i = r.first_sample; i < r.end_sample; ++i) {
      const SweepSample& x = sweep.samples()[i];
      if (x.x_m < c.window_start_m || x.x_m > c.window_end_m || !(r.direction * x.v_mps > 0.0)) {
        f1 = f2 = NAN;
        continue;
      }
      const double f = (r.direction * x.force_n - curve.viscous_n_s_per_m * v) / curve.factor(v);
      const auto k = static_cast<std::size_t>(
          ((static_cast<long>(std::floor((x.x_m - origin_m) / seg)) % segments) + segments) % segments);
      sum[d][k] += f;
      ++count[d][k];
      if (std::isfinite(f2)) {
        d2_sum[d] += (f - 2.0 * f1 + f2) * (f - 2.0 * f1 + f2);
        d2_count[d] += 1.0;
      }
      f2 = f1;
      f1 = f;
    }
  }
  std::vector<double> values[2] = {std::vector<double>(segments), std::vector<double>(segments)};
  for (int d = 0; d < 2; ++d) {
    for (int k = 0; k < segments; ++k) {
      require(count[d][k] > 0, "profile from the runs: segment " + std::to_string(k) + (d == 0 ? " forward" :
              " backward") + " was crossed by no run at the slowest speed");
      values[d][k] = sum[d][k] / count[d][k];
    }
    // The noise of each harmonic of the segments' means: the samples' variance over each segment's count, summed.
    double noise2 = 0.0;
    const double var = d2_count[d] > 0.0 ? d2_sum[d] / d2_count[d] / 6.0 : 0.0;
    for (int k = 0; k < segments; ++k) noise2 += var / count[d][k];
    // At the runs' speed the contact relaxes over d s(v): LuGre's level there is the profile's times s(v).
    const double at_speed_m = contact_m * (d == 0 ? forward : backward).factor(v);
    undo_bristle(values[d], period_m, at_speed_m, d == 0 ? 1.0 : -1.0, std::sqrt(noise2), contact_level_n);
    for (double& value : values[d]) value = std::max(1e-9, value);
  }
  return ProfileSet{FrictionProfile(period_m, origin_m, values[0]), FrictionProfile(period_m, origin_m, values[1]),
                    true};
}

std::vector<double> log_spaced_speeds(double lo_mps, double hi_mps, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(lo_mps * std::pow(hi_mps / lo_mps, n > 1 ? i / (n - 1.0) : 0.0));
  return v;
}

// RT-safe.
double window_taper(double x_m, double a_m, double b_m) {
  return std::clamp(std::min(x_m - a_m, b_m - x_m) / (kWindowTaper * (b_m - a_m)), 0.0, 1.0);
}

double window_mean_n(const FrictionProfile& profile, double a_m, double b_m) {
  double sum = 0.0, weight = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a_m + (i + 0.5) * (b_m - a_m) / 1000.0, w = window_taper(x, a_m, b_m);
    sum += w * profile.at(x);
    weight += w;
  }
  return sum / weight;
}

}  // namespace tribo::calibrate
