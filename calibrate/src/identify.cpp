#include "tribo/calibrate/identify.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tribo::calibrate {
namespace {
using cd = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

double sigmoid(double t) { return 1.0 / (1.0 + std::exp(-t)); }
double logit(double p) { return std::log(p / (1.0 - p)); }

// The fit's parameters and the axis they make.
struct Parameters {
  bool two_mass;
  double delay_max_s;
  AxisModel given;

  AxisModel axis(const Eigen::VectorXd& t) const {
    AxisModel a = given;
    const double mass = std::exp(t(0));
    a.viscous_n_s_per_m = std::max(0.0, std::exp(t(1)) - 1.0);
    a.delay_s = delay_max_s * sigmoid(t(2));
    if (!two_mass) {
      a.motor_mass_kg = 0.0;
      a.table_mass_kg = mass;
      a.stiffness_n_per_m = a.damping_n_s_per_m = 0.0;
      return a;
    }
    a.motor_mass_kg = mass * sigmoid(t(3));
    a.table_mass_kg = mass - a.motor_mass_kg;
    const double w = 2.0 * kPi * std::exp(t(4));
    a.stiffness_n_per_m = w * w / (1.0 / a.motor_mass_kg + 1.0 / a.table_mass_kg);
    const double mu = a.motor_mass_kg * a.table_mass_kg / mass;
    a.damping_n_s_per_m = 2.0 * std::exp(t(5)) * std::sqrt(a.stiffness_n_per_m * mu);
    return a;
  }
};

Eigen::VectorXd residuals(const Parameters& p, const Eigen::VectorXd& t, const std::vector<FrfPoint>& r) {
  const AxisModel a = p.axis(t);
  Eigen::VectorXd out(2 * static_cast<Eigen::Index>(r.size()));
  try {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const cd ratio = std::log(sampled_plant_response(a, 2.0 * kPi * r[i].hz) / r[i].g);
      out(2 * static_cast<Eigen::Index>(i)) = ratio.real();
      out(2 * static_cast<Eigen::Index>(i) + 1) = ratio.imag();
    }
  } catch (const std::invalid_argument&) {
    // A step that took a parameter past what a double holds (exp of a large one): no model, so no better fit.
    out.setConstant(std::numeric_limits<double>::infinity());
  }
  return out;
}

Eigen::MatrixXd jacobian(const Parameters& p, const Eigen::VectorXd& t, const std::vector<FrfPoint>& r,
                         const Eigen::VectorXd& at) {
  Eigen::MatrixXd j(at.size(), t.size());
  for (Eigen::Index c = 0; c < t.size(); ++c) {
    Eigen::VectorXd s = t;
    const double h = 1e-6 * std::max(1.0, std::fabs(t(c)));
    s(c) += h;
    j.col(c) = (residuals(p, s, r) - at) / h;
  }
  return j;
}

// The start: the mass from the mass line of the lowest lines; the mode from the response's peak over it and the
// antiresonance below.
Eigen::VectorXd start(const std::vector<FrfPoint>& r, bool two_mass, const AxisModel& given) {
  std::vector<double> masses;
  for (std::size_t i = 0; i < std::min<std::size_t>(5, r.size()); ++i) {
    const double w = 2.0 * kPi * r[i].hz;
    masses.push_back(1.0 / (std::abs(r[i].g) * w * w));
  }
  std::sort(masses.begin(), masses.end());
  const double mass = masses[masses.size() / 2];
  Eigen::VectorXd t(two_mass ? 6 : 3);
  t(0) = std::log(mass);
  t(1) = 0.0;  // no viscous friction
  t(2) = 0.0;  // half the delay's range
  if (!two_mass) return t;
  std::size_t peak = 0;
  std::vector<double> norm(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    const double w = 2.0 * kPi * r[i].hz;
    norm[i] = std::abs(r[i].g) * w * w * mass;  // 1 on the mass line
    if (norm[i] > norm[peak]) peak = i;
  }
  std::size_t dip = 0;
  for (std::size_t i = 0; i < peak; ++i) {
    if (norm[i] < norm[dip]) dip = i;
  }
  const double ratio = r[dip].hz / r[peak].hz;
  const bool antiresonance = !given.encoder_at_table && dip > 0 && norm[dip] < 0.7 && ratio < 0.95;
  t(3) = logit(antiresonance ? std::clamp(ratio * ratio, 0.05, 0.95) : 0.4);
  t(4) = std::log(r[peak].hz);
  t(5) = std::log(0.05);
  return t;
}
}  // namespace

Multisine::Multisine(int period_samples, double period_s, double lo_hz, double hi_hz, int count, double peak_n)
    : period_(period_samples), period_s_(period_s) {
  if (period_samples < 8 || !(period_s > 0.0)) throw std::invalid_argument("multisine: a period of 8 samples or more");
  const double resolution_hz = 1.0 / (period_samples * period_s), nyquist_hz = 0.5 / period_s;
  if (!(lo_hz > 0.0 && lo_hz < hi_hz && hi_hz < nyquist_hz) || count < 1 || !(peak_n > 0.0)) {
    throw std::invalid_argument("multisine: the band must lie within (0, Nyquist), with a line or more and a peak "
                                "force > 0");
  }
  const int k_lo = std::max(1, static_cast<int>(std::ceil(lo_hz / resolution_hz)));
  const int k_hi = static_cast<int>(std::floor(hi_hz / resolution_hz));
  for (int i = 0; i < count && k_hi >= k_lo; ++i) {
    const double f = count == 1 ? 0.0 : static_cast<double>(i) / (count - 1);
    const int k = static_cast<int>(std::lround(k_lo * std::pow(static_cast<double>(k_hi) / k_lo, f)));
    if (lines_.empty() || k > lines_.back()) lines_.push_back(k);
  }
  if (lines_.empty()) throw std::invalid_argument("multisine: no line of 1 / (N T) within the band");
  const auto n = static_cast<double>(lines_.size());
  for (std::size_t i = 0; i < lines_.size(); ++i) phases_.push_back(-kPi * i * (i + 1.0) / n);  // Schroeder
  cosines_.assign(static_cast<std::size_t>(period_samples), 0.0);
  double peak = 0.0;
  for (int s = 0; s < period_samples; ++s) {
    double v = 0.0;
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      v += std::cos(2.0 * kPi * lines_[i] * s / period_samples + phases_[i]);
    }
    cosines_[static_cast<std::size_t>(s)] = v;
    peak = std::max(peak, std::fabs(v));
  }
  for (double& v : cosines_) v *= peak_n / peak;
}

// RT-safe.
double Multisine::at(long n) const noexcept {
  const long p = period_;
  return cosines_[static_cast<std::size_t>(((n % p) + p) % p)];
}

std::vector<FrfPoint> measure_response(const Multisine& e, const std::vector<double>& u, const std::vector<double>& y,
                                       int skip_periods, const std::vector<char>& keep) {
  const int n = e.period_samples();
  const std::size_t periods = std::min(u.size(), y.size()) / static_cast<std::size_t>(n);
  const std::size_t first = static_cast<std::size_t>(std::max(1, skip_periods));
  auto kept = [&](std::size_t p) { return p >= first && (p >= keep.size() || keep[p] != 0); };
  std::size_t used = 0;
  for (std::size_t p = first; p < periods; ++p) used += kept(p) ? 1 : 0;
  if (used < 2) {
    throw std::invalid_argument("identify: at least two whole periods of the excitation to average after the "
                                "transient (" + std::to_string(used) + " of " +
                                std::to_string(periods > first ? periods - first : 0) +
                                "): run again with more --periods");
  }
  std::vector<FrfPoint> out;
  for (std::size_t li = 0; li < e.lines().size(); ++li) {
    const int k = e.lines()[li];
    const cd back = 1.0 - std::exp(cd(0.0, -2.0 * kPi * k / n));  // the difference's response at the line
    cd u_sum = 0.0, y_sum = 0.0;
    std::vector<cd> each;
    for (std::size_t p = first; p < periods; ++p) {
      if (!kept(p)) continue;
      cd up = 0.0, dy = 0.0;
      for (int s = 0; s < n; ++s) {
        const std::size_t at = p * static_cast<std::size_t>(n) + static_cast<std::size_t>(s);
        const cd turn = std::exp(cd(0.0, -2.0 * kPi * k * s / n));
        up += u[at] * turn;
        dy += (y[at] - y[at - 1]) * turn;
      }
      const cd yp = dy / back;
      u_sum += up;
      y_sum += yp;
      each.push_back(yp / up);
    }
    FrfPoint f;
    f.hz = e.line_hz(li);
    f.g = y_sum / u_sum;
    double spread = 0.0;
    for (const cd& g : each) spread += std::norm((g - f.g) / f.g);
    f.spread = std::sqrt(spread / static_cast<double>(used));
    out.push_back(f);
  }
  return out;
}

std::vector<char> averaged_periods(const std::vector<int>& disturbance, int skip_periods) {
  const std::size_t first = static_cast<std::size_t>(std::max(1, skip_periods));
  std::vector<char> keep(disturbance.size(), 0);
  if (disturbance.size() <= first) return keep;
  std::vector<int> sorted(disturbance.begin() + static_cast<std::ptrdiff_t>(first), disturbance.end());
  std::sort(sorted.begin(), sorted.end());
  const int most = sorted.size() >= 2 ? sorted[1] : sorted[0];  // 0 when two or more are undisturbed
  for (std::size_t p = first; p < disturbance.size(); ++p) keep[p] = disturbance[p] <= most ? 1 : 0;
  return keep;
}

AxisFit fit_axis(const std::vector<FrfPoint>& response, const AxisModel& given, bool two_mass) {
  const Eigen::Index np = two_mass ? 6 : 3;
  if (2 * static_cast<Eigen::Index>(response.size()) <= np) {
    throw std::invalid_argument("identify: fewer measured lines than the model has parameters");
  }
  const Parameters p{two_mass, 0.999 * given.period_s, given};
  Eigen::VectorXd t = start(response, two_mass, given);
  Eigen::VectorXd r = residuals(p, t, response);
  double cost = r.squaredNorm(), lambda = 1e-3;
  AxisFit fit;
  Eigen::MatrixXd j = jacobian(p, t, response, r);
  for (fit.iterations = 0; fit.iterations < 200; ++fit.iterations) {
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const Eigen::VectorXd g = j.transpose() * r;
    Eigen::MatrixXd a = jtj;
    a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
    const Eigen::VectorXd step = a.ldlt().solve(-g);
    const Eigen::VectorXd t_new = t + step;
    const Eigen::VectorXd r_new = residuals(p, t_new, response);
    const double c_new = r_new.squaredNorm();
    if (std::isfinite(c_new) && c_new < cost) {
      const bool done = cost - c_new < 1e-12 * cost;
      t = t_new;
      r = r_new;
      cost = c_new;
      lambda = std::max(lambda / 3.0, 1e-9);
      j = jacobian(p, t, response, r);
      if (done) break;
    } else {
      lambda *= 4.0;
      if (lambda > 1e12) break;
    }
  }
  fit.model = p.axis(t);
  const Eigen::Index lines = static_cast<Eigen::Index>(response.size());
  const double s2 = cost / std::max<double>(1.0, static_cast<double>(2 * lines - np));
  // The covariance over the parameters the data move: one at a bound (no viscous friction: its clamp flat) has a
  // zero column, and inverting with it would make every other error meaningless; its own error is NaN.
  std::vector<Eigen::Index> free;
  for (Eigen::Index c = 0; c < j.cols(); ++c) {
    if (j.col(c).norm() > 1e-9 * j.norm()) free.push_back(c);
  }
  Eigen::MatrixXd jf(j.rows(), static_cast<Eigen::Index>(free.size()));
  for (std::size_t c = 0; c < free.size(); ++c) jf.col(static_cast<Eigen::Index>(c)) = j.col(free[c]);
  const Eigen::MatrixXd cov_free = s2 * (jf.transpose() * jf).inverse();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(np, np, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t a = 0; a < free.size(); ++a) {
    for (std::size_t b = 0; b < free.size(); ++b) {
      cov(free[a], free[b]) = cov_free(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b));
    }
  }
  // sqrt of a variance: NaN (no estimate) where the parameter is at its bound or the fit's curvature is not one.
  auto se = [&](Eigen::Index c) { return cov(c, c) >= 0.0 ? std::sqrt(cov(c, c)) : std::nan(""); };
  const double mass = fit.model.moving_mass_kg();
  fit.moving_mass_se_kg = mass * se(0);
  const double sg = sigmoid(t(2));
  fit.delay_se_s = p.delay_max_s * sg * (1.0 - sg) * se(2);
  if (!std::isfinite(fit.delay_se_s)) fit.delay_se_s = std::nan("");
  if (two_mass) {
    fit.resonance_hz = std::exp(t(4));
    fit.resonance_se_hz = fit.resonance_hz * se(4);
    fit.damping_ratio = std::exp(t(5));
  }
  double db = 0.0, deg = 0.0;
  for (Eigen::Index i = 0; i < lines; ++i) {
    db += std::pow(20.0 / std::log(10.0) * r(2 * i), 2);
    deg += std::pow(180.0 / kPi * r(2 * i + 1), 2);
  }
  fit.rms_db = std::sqrt(db / static_cast<double>(lines));
  fit.rms_deg = std::sqrt(deg / static_cast<double>(lines));
  return fit;
}

IdentifyRun::IdentifyRun(const IdentifyConfig& c, const Multisine& excitation, double period_s, double start_m)
    : config_(c), excitation_(excitation), period_s_(period_s), start_m_(start_m) {
  if (!(c.kp_n_per_m > 0.0 && c.kd_n_s_per_m >= 0.0 && c.speed_mps > 0.0 && c.accel_mps2 > 0.0 && c.periods >= 3 &&
        c.force_limit_n > 0.0 && period_s > 0.0)) {
    throw std::invalid_argument("identify: needs Kp > 0, Kd >= 0, a speed and an acceleration > 0, 3 periods or "
                                "more and a force limit > 0");
  }
  t_accel_s_ = c.speed_mps / c.accel_mps2;
  t_cruise_s_ = c.periods * excitation.period_samples() * period_s;
  const double length = c.speed_mps * (t_accel_s_ + t_cruise_s_) + 0.01;  // both ramps, and 10 mm of room
  if (start_m + length <= c.travel_max_m) {
    direction_ = 1;
  } else if (start_m - length >= c.travel_min_m) {
    direction_ = -1;
  } else {
    throw std::invalid_argument("identify: the run needs " + std::to_string(length) + " m of travel (" +
                                std::to_string(c.periods) + " periods of the excitation at the speed): lower --speed "
                                "or --periods, or start where there is room");
  }
  samples_ = static_cast<long>(c.periods) * excitation.period_samples();
  u_.reserve(static_cast<std::size_t>(samples_));
  y_.reserve(static_cast<std::size_t>(samples_));
  disturbance_.assign(static_cast<std::size_t>(c.periods), 0);
}

// RT-safe: no allocation (disturbance_ sized at setup).
void IdentifyRun::observe(const PlantReading& s) noexcept {
  const bool excited = excited_ > 0 && excited_ < samples_;  // the period this sample's step records into
  if (seen_ && excited) {
    const double dt_s = 1e-9 * static_cast<double>(s.sample_time_ns - last_.sample_time_ns);
    // Ticks lost since the last sample: skipped by the clock, samples lost on the way, or commands the plant missed
    // (a tick skipped is also a command missed: the most of the three, not their sum).
    const double skipped = std::round(dt_s / period_s_) - 1.0;
    const double lost_samples = s.seq > last_.seq ? static_cast<double>(s.seq - last_.seq - 1) : 0.0;
    const double missed = s.commands_missed > last_.commands_missed
                              ? static_cast<double>(s.commands_missed - last_.commands_missed) : 0.0;
    const double lost = std::max({0.0, skipped, lost_samples, missed});
    if (lost > 0.0) {
      int& d = disturbance_[static_cast<std::size_t>(excited_ / excitation_.period_samples())];
      d = static_cast<int>(std::min(1e6, d + lost));
    }
  }
  seen_ = true;
  last_ = s;
}

// RT-safe.
void IdentifyRun::abort(const char* reason) noexcept {
  if (finished()) return;
  failed_ = true;
  failure_ = reason;
}

double IdentifyRun::progress() const noexcept { return progress_; }

// RT-safe: no allocation (the record reserved at setup), no throw.
double IdentifyRun::step(double t_s, double x_m, double v_mps, double) noexcept {
  if (finished()) return 0.0;
  if (!started_) {
    started_ = true;
    t0_s_ = t_s;
  }
  if (!std::isfinite(x_m) || !std::isfinite(v_mps) || x_m < config_.travel_min_m || x_m > config_.travel_max_m) {
    abort("the table left the travel (or its position is not finite)");
    return 0.0;
  }
  // The reference: accelerate, cruise (excited), decelerate, stop; along direction_ from the start.
  const double t = t_s - t0_s_, a = config_.accel_mps2, v = config_.speed_mps, ta = t_accel_s_;
  const double end = 2.0 * ta + t_cruise_s_;
  // The PD alone carries the ramps: no mass is assumed before it is measured.
  double s = v * (ta + t_cruise_s_), sv = 0.0;
  if (t < ta) {
    s = 0.5 * a * t * t;
    sv = a * t;
  } else if (t < ta + t_cruise_s_) {
    s = 0.5 * a * ta * ta + v * (t - ta);
    sv = v;
  } else if (t < end) {
    const double left = end - t;
    s -= 0.5 * a * left * left;
    sv = a * left;
  }
  const double d = direction_;
  double u = -config_.kp_n_per_m * (x_m - (start_m_ + d * s)) - config_.kd_n_s_per_m * (v_mps - d * sv);
  const bool excited = t >= ta && excited_ < samples_;
  if (excited) u += excitation_.at(excited_);
  u = std::clamp(u, -config_.force_limit_n, config_.force_limit_n);
  if (excited) {
    u_.push_back(u);
    y_.push_back(x_m);
    ++excited_;
  }
  progress_ = std::min(1.0, t / (end + 0.3));
  if (t >= end + 0.3) {  // at rest at the end
    done_ = true;
    return 0.0;
  }
  return u;
}

}  // namespace tribo::calibrate
