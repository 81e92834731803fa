// The contact of the speed sweep's table (speed_sweep.hpp): its presliding distance at the reversals (a first
// reading where the force has covered 1 - 1/e of its swing, then LuGre's contact run along the table's own path at
// the reversal, its stiffness fitted to the force), and its bristle undone from a profile read at speed.
#include "contact.hpp"

#include "golden_section.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "tribo/calibrate/speed_sweep.hpp"

namespace tribo::calibrate {
namespace {

// One reversal in its run's direction, from the sample held before it: the displacement u, the force y, and the
// friction g the run slides at where the table is (its mean friction over the profile's shape there).
struct Reversal {
  std::vector<double> u, y, g;
  double y0 = 0.0;
};

Reversal reversal_of(const SpeedSweep& sweep, const SpeedRunResult& r, const ProfileSet* profile) {
  const std::vector<SweepSample>& s = sweep.samples();
  const FrictionProfile* shape =
      profile == nullptr ? nullptr : (r.direction > 0 ? &profile->forward : &profile->backward);
  const double mean = shape == nullptr || shape->empty() ? 0.0
                          : window_mean_n(*shape, sweep.config().window_start_m, sweep.config().window_end_m);
  auto level = [&](double x) { return mean > 0.0 ? std::max(1e-9, shape->at(x) / mean) : 1.0; };
  const SweepSample& held = s[r.first_sample - 1];
  Reversal v;
  v.y0 = r.direction * held.force_n;
  for (std::size_t i = r.first_sample; i < r.end_sample; ++i) {
    v.u.push_back(r.direction * (s[i].x_m - held.x_m));
    v.y.push_back(r.direction * s[i].force_n);
    v.g.push_back(r.force_n * level(s[i].x_m));
  }
  return v;
}

// Where the force, taken over the profile's shape, has covered 1 - 1/e of its swing; NaN if it never does.
double crossing_m(const Reversal& v, double f_run) {
  const double y0 = v.y0 / (v.g.empty() ? 1.0 : v.g.front() / f_run), swing = f_run - y0;
  if (!(swing > 0.2 * f_run)) return NAN;
  const double target = y0 + (1.0 - std::exp(-1.0)) * swing;
  double y_prev = y0, u_prev = 0.0;
  for (std::size_t i = 0; i < v.u.size(); ++i) {
    const double y = v.y[i] * f_run / v.g[i];
    if (y >= target) return y > y_prev ? u_prev + (v.u[i] - u_prev) * (target - y_prev) / (y - y_prev) : v.u[i];
    y_prev = y;
    u_prev = v.u[i];
  }
  return NAN;
}

// The squared error of LuGre's contact of distance d (at the run's friction f_run: stiffness f_run / d) run along
// the reversal's path up to u_max: its force w = sigma0 z from the held force, dw = sigma0 (du - |du| w / g), each
// step implicit (stable for any stiffness).
double contact_sse(const Reversal& v, double f_run, double d_m, double u_max) {
  const double sigma0 = f_run / d_m;
  double w = v.y0, u_prev = 0.0, sse = 0.0;
  for (std::size_t i = 0; i < v.u.size() && v.u[i] <= u_max; ++i) {
    const double du = v.u[i] - u_prev;
    u_prev = v.u[i];
    w = (w + sigma0 * du) / (1.0 + sigma0 * std::fabs(du) / v.g[i]);
    sse += (v.y[i] - w) * (v.y[i] - w);
  }
  return sse;
}

}  // namespace

double reversal_distance_m(const SpeedSweep& sweep, std::size_t run, const ProfileSet* profile) {
  const SpeedRunResult& r = sweep.runs().at(run);
  const std::vector<SweepSample>& s = sweep.samples();
  if (r.first_sample == 0 || r.end_sample > s.size() || r.end_sample <= r.first_sample + 2 || !(r.force_n > 0.0)) {
    return NAN;
  }
  const Reversal v = reversal_of(sweep, r, profile);
  const double guess = crossing_m(v, r.force_n);
  // Under what the reversals resolve the first reading stands (a rigid contact: a count or two); else the contact's
  // own loading over five of its distances (99 % of the swing), within the run's cruise, fitted in log d around it.
  const double period_s = s[r.first_sample].t_s - s[r.first_sample - 1].t_s;
  if (!(guess > reversal_resolution_m(sweep, period_s))) return guess;
  const double u_max = std::min(5.0 * guess, 0.8 * (sweep.region_end_m() - sweep.region_start_m()));
  return golden_section_log(std::log(guess / 3.0), std::log(3.0 * guess), 50,
                            [&](double d_m) { return contact_sse(v, r.force_n, d_m, u_max); });
}

double contact_distance_m(const SpeedSweep& sweep, double level_n, const ProfileSet* profile) {
  std::vector<double> d;
  const auto& runs = sweep.runs();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].target_mps != runs.front().target_mps) continue;
    const double x = reversal_distance_m(sweep, i, profile);
    if (std::isfinite(x)) d.push_back(std::max(0.0, x) * level_n / runs[i].force_n);
  }
  if (d.empty()) return NAN;
  std::sort(d.begin(), d.end());
  return d.size() % 2 ? d[d.size() / 2] : 0.5 * (d[d.size() / 2 - 1] + d[d.size() / 2]);
}

namespace {

using Spectrum = std::vector<std::complex<double>>;

Spectrum dft(const std::vector<double>& x, double sign) {
  const std::size_t n = x.size();
  Spectrum h(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t i = 0; i < n; ++i) h[k] += x[i] * std::polar(1.0, sign * 2.0 * M_PI * double(k * i % n) / n);
  }
  return h;
}

std::vector<double> inverse_dft(const Spectrum& h) {
  const std::size_t n = h.size();
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::complex<double> sum = 0.0;
    for (std::size_t k = 0; k < n; ++k) sum += h[k] * std::polar(1.0, 2.0 * M_PI * double(k * i % n) / n);
    x[i] = sum.real() / double(n);
  }
  return x;
}

// The bins' means a contact sliding forward over levels g (one per bin of width w) reads, its distance in bin k
// d_k: within a bin the force relaxes towards its level as exp(-u / d_k) from the force it entered with (LuGre at a
// steady speed), so a bin's mean is g + (F_in - g)(d_k / w)(1 - exp(-w / d_k)). Two periods, the second recorded.
std::vector<double> contact_means(const std::vector<double>& g, const std::vector<double>& d, double w) {
  const std::size_t n = g.size();
  std::vector<double> m(n);
  double f = g[n - 1];
  for (std::size_t pass = 0; pass < 2; ++pass) {
    for (std::size_t k = 0; k < n; ++k) {
      const double e = std::exp(-w / d[k]);
      m[k] = g[k] + (f - g[k]) * d[k] / w * (1.0 - e);
      f = g[k] + (f - g[k]) * e;
    }
  }
  return m;
}

}  // namespace

// A contact of presliding distance d slides with its bristle lagging the profile: the force at u relaxes towards
// the level there as exp(-u / d) (1 / (1 + j omega d) at each harmonic of a smooth profile). Over a profile level
// on each bin of width w, a bin's mean weighs its own level by 1 - a, a = (d / w)(1 - E), E = exp(-w / d), and the
// level m bins behind it by a (1 - E) E^(m - 1): the bins' lag H. Where w << d (a ballscrew's 0.1 mm bins under a
// millimetre contact) H is the smooth lag; where w ~ d (the paper's 10 mm steps under a few millimetres) the smooth
// lag would take back a third of what the bins lost at their highest harmonic. The harmonics that stand above the
// noise (4x the samples' own noise in a harmonic of the bins' means, and 4x the median of the upper half's where
// that is lower: a smooth profile's few harmonics) are taken back through H; the rest are left as read. Then, as
// LuGre's contact has one stiffness sigma0, its distance in each bin is d g_k / level (over the paper's 30-80 N,
// 0.55-1.45 times the mean's), which H at one d does not hold: the levels are corrected through H
// until the bins' means of that contact are the ones read (contact_means; ten steps at most, each kept only if it
// brings them closer), in the harmonics H takes down to a tenth at most (beyond, a step amplifies what the model
// misses tenfold and more: a 4.8 mm contact under a 5 mm lead's 2nd-4th harmonics read 8.5 % off, 4.5 % without).
void undo_bristle(std::vector<double>& values, double period_m, double d_m, double direction, double noise,
                  double level_n) {
  const std::size_t n = values.size();
  if (!(d_m > 0.0) || n < 8) return;
  double mean = 0.0;
  for (double v : values) mean += v / double(n);
  if (!(level_n > 0.0)) level_n = mean;
  const double w = period_m / double(n), d_mean = d_m * mean / level_n;
  const double e = std::exp(-w / d_mean), a = d_mean / w * (1.0 - e);
  std::vector<double> lag(n, 0.0);  // lag[m]: the weight of the level m bins behind, periodic
  lag[0] = 1.0 - a;
  double weight = a * (1.0 - e);
  for (std::size_t m = 1; m < 64 * n && weight > 1e-15; ++m, weight *= e) lag[m % n] += weight;
  // Forward from here on: a backward run's bins taken in the order it crossed them.
  std::vector<double> read = values;
  if (direction < 0.0) std::reverse(read.begin(), read.end());
  const Spectrum lag_h = dft(lag, -1.0);
  Spectrum h = dft(read, -1.0);
  std::vector<double> upper;
  for (std::size_t k = n / 4; k <= n / 2; ++k) upper.push_back(std::abs(h[k]));
  std::nth_element(upper.begin(), upper.begin() + upper.size() / 2, upper.end());
  const double floor = 4.0 * std::min(upper[upper.size() / 2], noise > 0.0 ? noise : INFINITY);
  std::vector<bool> taken(n, false);
  std::vector<bool> refined(n, false);
  for (std::size_t k = 1; k < n; ++k) {
    taken[k] = std::abs(h[k]) > floor && std::abs(lag_h[k]) > 1e-9;
    refined[k] = taken[k] && std::abs(lag_h[k]) > 0.1;
  }
  auto through_lag = [&](Spectrum& s) {
    for (std::size_t k = 1; k < n; ++k) {
      if (taken[k]) s[k] /= lag_h[k];
    }
  };
  through_lag(h);
  std::vector<double> g = inverse_dft(h), d(n), best = g;
  double best_sse = INFINITY;
  for (int step = 0; step <= 10; ++step) {
    for (std::size_t k = 0; k < n; ++k) d[k] = d_m * std::max(0.05 * mean, g[k]) / level_n;
    const std::vector<double> model = contact_means(g, d, w);
    std::vector<double> residual(n);
    double sse = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      residual[k] = read[k] - model[k];
      sse += residual[k] * residual[k];
    }
    if (!(sse < best_sse)) break;  // no longer closer (H at one d is only near the contact's own lag): the best
    best_sse = sse;
    best = g;
    if (step == 10) break;
    Spectrum r = dft(residual, -1.0);
    for (std::size_t k = 1; k < n; ++k) {
      if (!refined[k]) r[k] = 0.0;  // a harmonic left as read stays as read
    }
    through_lag(r);
    const std::vector<double> correction = inverse_dft(r);
    for (std::size_t k = 0; k < n; ++k) g[k] += correction[k];
  }
  if (direction < 0.0) std::reverse(best.begin(), best.end());
  values = best;
}

double reversal_resolution_m(const SpeedSweep& sweep, double period_s) {
  return 10.0 * sweep.config().speeds_mps.front() * period_s;
}

ProfileSet profile_through_contact(const SpeedSweep& runs, const SpeedSweep& reversals, double period_m,
                                   double origin_m, int segments, const SpeedCurve& forward,
                                   const SpeedCurve& backward, double contact_m, double contact_level_n,
                                   double resolution_m) {
  const ProfileSet first =
      profile_from_runs(runs, period_m, origin_m, segments, forward, backward, contact_m, contact_level_n);
  const double again = contact_m > 0.0 ? contact_distance_m(reversals, contact_level_n, &first) : NAN;
  if (!(std::isfinite(again) && again >= resolution_m)) return first;
  return profile_from_runs(runs, period_m, origin_m, segments, forward, backward, again, contact_level_n);
}

}  // namespace tribo::calibrate
