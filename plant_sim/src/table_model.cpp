#include "tribo/plant/table_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "tribo/common/friction_map.hpp"

namespace tribo::plant {
namespace {
constexpr double kNever = std::numeric_limits<double>::infinity();
double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }
}  // namespace

TableModel::TableModel(const TableParams& params, const ProfileSet& truth, double x0_m)
    : params_(params), truth_(truth), x_m_(x0_m) {
  if (!(params.mass_kg > 0.0 && std::isfinite(params.mass_kg))) throw std::invalid_argument("table: mass must be > 0");
  if (!(params.c >= 0.0 && std::isfinite(params.c))) throw std::invalid_argument("table: c must be >= 0");
  if (!(params.static_ratio >= 1.0 && std::isfinite(params.static_ratio))) {
    throw std::invalid_argument("table: static_ratio must be >= 1 (breakaway below sliding friction would chatter)");
  }
  if (truth.forward.empty() || truth.backward.empty()) throw std::invalid_argument("table: needs a friction profile");
  if (truth.forward.period_m() != truth.backward.period_m() || truth.forward.origin_m() != truth.backward.origin_m() ||
      truth.forward.values_n().size() != truth.backward.values_n().size()) {
    throw std::invalid_argument("table: forward and backward profiles must share period, origin and segments");
  }
  if (!(params.coulomb_ratio > 0.0 && params.coulomb_ratio <= 1.0)) {
    throw std::invalid_argument("table: coulomb_ratio must be in (0, 1]");
  }
  if (!(params.stribeck_velocity_mps > 0.0 && std::isfinite(params.stribeck_velocity_mps))) {
    throw std::invalid_argument("table: stribeck_velocity_mps must be > 0");
  }
  if (!(params.viscous_n_s_per_m >= 0.0 && std::isfinite(params.viscous_n_s_per_m))) {
    throw std::invalid_argument("table: viscous_n_s_per_m must be >= 0");
  }
  if (!(params.travel_min_m < params.travel_max_m)) throw std::invalid_argument("table: travel_min_m must be < travel_max_m");
  if (!std::isfinite(x0_m)) throw std::invalid_argument("table: initial position must be finite");
  if (x0_m < params.travel_min_m || x0_m > params.travel_max_m) {
    throw std::invalid_argument("table: initial position outside the travel (plant.travel_min_m .. plant.travel_max_m)");
  }
  speed_dependent_ = params.coulomb_ratio < 1.0 || params.viscous_n_s_per_m > 0.0;
  if (params.friction_model == FrictionModel::lugre) {
    if (!(params.lugre_sigma0_n_per_m > 0.0 && std::isfinite(params.lugre_sigma0_n_per_m))) {
      throw std::invalid_argument("table: lugre_sigma0_n_per_m must be > 0");
    }
    if (!(params.lugre_sigma1_n_s_per_m >= 0.0 && std::isfinite(params.lugre_sigma1_n_s_per_m))) {
      throw std::invalid_argument("table: lugre_sigma1_n_s_per_m must be >= 0");
    }
    if (!(params.lugre_damping_speed_mps > 0.0 && std::isfinite(params.lugre_damping_speed_mps))) {
      throw std::invalid_argument("table: lugre_damping_speed_mps must be > 0");
    }
    const double omega = std::sqrt(params.lugre_sigma0_n_per_m / params.mass_kg);
    const double damping = params.lugre_sigma1_n_s_per_m + params.viscous_n_s_per_m;
    lugre_step_s_ = std::min(kMaxSubstepS, 0.05 / omega);
    if (damping > 0.0) lugre_step_s_ = std::min(lugre_step_s_, 0.2 * params.mass_kg / damping);
    if (params.lugre_max_step_s > 0.0) lugre_step_s_ = std::min(lugre_step_s_, params.lugre_max_step_s);
  }
  setup_two_mass();
}

// RT-safe.
double TableModel::lugre_g_n(double x_m, double v_mps, double z_m) const noexcept {
  const double s = v_mps != 0.0 ? sgn(v_mps) : (z_m != 0.0 ? sgn(z_m) : 1.0);
  const FrictionProfile& p = s < 0.0 ? truth_.backward : truth_.forward;
  const double level = params_.c * p.at(x_m);
  const double q = v_mps / params_.stribeck_velocity_mps;
  const double r = params_.coulomb_ratio;
  return std::max(level * (r + (params_.static_ratio - r) * std::exp(-q * q)), 1e-12);
}

// RT-safe.
double TableModel::lugre_force_n(double x_m, double v_mps, double z_m) const noexcept {
  const double g = lugre_g_n(x_m, v_mps, z_m);
  const double zdot = v_mps - params_.lugre_sigma0_n_per_m * std::fabs(v_mps) * z_m / g;
  const double d = v_mps / params_.lugre_damping_speed_mps;
  return params_.lugre_sigma0_n_per_m * z_m + params_.lugre_sigma1_n_s_per_m * std::exp(-d * d) * zdot +
         params_.viscous_n_s_per_m * v_mps;
}

// RT-safe: at most ceil(dt / h) sub-steps (bounded), no allocation.
void TableModel::advance_lugre(double dt_s, double u_n) noexcept {
  if (!(dt_s > 0.0)) return;
  const double steps = std::min(std::ceil(dt_s / lugre_step_s_ - 1e-9), 1e6);
  const int n = static_cast<int>(std::max(steps, 1.0));
  const double h = dt_s / n;
  const double s0 = params_.lugre_sigma0_n_per_m, s1 = params_.lugre_sigma1_n_s_per_m;
  const double s2 = params_.viscous_n_s_per_m, m = params_.mass_kg;
  for (int i = 0; i < n; ++i) {
    const double v = v_mps_;
    const double g = lugre_g_n(x_m_, v, z_m_);
    const double z_new = (z_m_ + h * v) / (1.0 + h * s0 * std::fabs(v) / g);
    const double zdot = (z_new - z_m_) / h;
    const double d = v / params_.lugre_damping_speed_mps;
    const double friction = s0 * z_new + s1 * std::exp(-d * d) * zdot + s2 * v;
    z_m_ = z_new;
    v_mps_ = v + h * (u_n - friction) / m;
    x_m_ += h * v_mps_;
    if (x_m_ > params_.travel_max_m || x_m_ < params_.travel_min_m) {
      x_m_ = std::clamp(x_m_, params_.travel_min_m, params_.travel_max_m);
      v_mps_ = 0.0;  // the end stop: inelastic, as for the Coulomb model
      ++events_;
    }
  }
}

// RT-safe.
double TableModel::sliding_n(std::int64_t seg, double s, double speed_mps) const noexcept {
  const FrictionProfile& p = s < 0.0 ? truth_.backward : truth_.forward;
  const double level = params_.c * p.value_of_segment(seg);
  if (!speed_dependent_) return level;
  // The friction map's speed curve (common/friction_map.hpp), with the viscous term in newtons whatever c is.
  const SpeedCurve stribeck{params_.coulomb_ratio, params_.stribeck_velocity_mps, 0.0};
  return stribeck.level_n(level, speed_mps) + params_.viscous_n_s_per_m * speed_mps;
}

std::int64_t TableModel::segment_ahead(double x_m, double direction) const noexcept {
  const FrictionProfile& p = truth_.forward;  // both directions share the segment grid
  std::int64_t i = p.segment_index(x_m);
  if (direction >= 0.0) {
    // want start(i) <= x < start(i + 1)
    while (p.segment_start_m(i + 1) <= x_m) ++i;
    while (p.segment_start_m(i) > x_m) --i;
  } else {
    // want start(i) < x <= start(i + 1)
    while (p.segment_start_m(i) >= x_m) --i;
    while (p.segment_start_m(i + 1) < x_m) ++i;
  }
  return i;
}

double TableModel::breakaway_n(double x_m, double direction) const noexcept {
  const std::int64_t i = segment_ahead(x_m, direction);
  const FrictionProfile& p = direction < 0.0 ? truth_.backward : truth_.forward;
  return params_.static_ratio * params_.c * p.value_of_segment(i);
}

double TableModel::friction_force_n(double u_n) const noexcept {
  if (params_.friction_model == FrictionModel::lugre) return lugre_force_n(x_m_, v_mps_, z_m_);
  if (two_mass_) u_n = screw_force_n();  // what pushes the table is the screw
  if (v_mps_ != 0.0) {
    const double s = sgn(v_mps_);
    return s * sliding_n(segment_ahead(x_m_, s), s, std::fabs(v_mps_));
  }
  const double push = sgn(u_n);
  // Pushed into an end stop, the stop takes the force, not friction.
  if ((push > 0.0 && x_m_ >= params_.travel_max_m) || (push < 0.0 && x_m_ <= params_.travel_min_m)) return 0.0;
  const double limit = breakaway_n(x_m_, push);
  return std::clamp(u_n, -limit, limit);
}

// RT-safe: bounded loop, no allocation.
void TableModel::advance(double dt_s, double u_n) noexcept {
  if (two_mass_) {
    advance_two_mass(dt_s, u_n);
    return;
  }
  if (params_.friction_model == FrictionModel::lugre) {
    advance_lugre(dt_s, u_n);
    return;
  }
  double remaining = dt_s;
  // A period crosses at most a few segments at the speeds a table reaches; the bound only guards against a
  // pathological input (it would need > 10^5 segments or sub-steps per call).
  for (int guard = 0; remaining > 0.0 && guard < 100000; ++guard) {
    double s = sgn(v_mps_);
    if (s == 0.0) {
      const double push = sgn(u_n);
      if (push == 0.0 || std::fabs(u_n) <= breakaway_n(x_m_, push)) return;  // stuck for the rest of dt
      if ((push > 0.0 && x_m_ >= params_.travel_max_m) || (push < 0.0 && x_m_ <= params_.travel_min_m)) return;
      s = push;  // breakaway
      ++events_;
    }
    const std::int64_t seg = segment_ahead(x_m_, s);
    const FrictionProfile& p = s < 0.0 ? truth_.backward : truth_.forward;
    // Along the direction of motion: speed >= 0, acceleration q, distance to the next boundary d > 0.
    const double speed = s * v_mps_;
    const double a = (u_n - s * sliding_n(seg, s, speed)) / params_.mass_kg;
    const double q = s * a;
    const double segment_end = s > 0.0 ? p.segment_start_m(seg + 1) : p.segment_start_m(seg);
    const double stop_at = s > 0.0 ? params_.travel_max_m : params_.travel_min_m;
    const bool end_stop_first = s * (stop_at - segment_end) <= 0.0;
    const double boundary = end_stop_first ? stop_at : segment_end;
    const double d = s * (boundary - x_m_);
    const double step = speed_dependent_ ? std::min(remaining, kMaxSubstepS) : remaining;
    const double t_stop = (q < 0.0 && speed > 0.0) ? speed / -q : (q < 0.0 ? 0.0 : kNever);
    // 0.5 q t^2 + speed t - d = 0; the smaller non-negative root in the cancellation-free form.
    const double disc = speed * speed + 2.0 * q * d;
    const double t_cross = (disc >= 0.0 && speed + std::sqrt(disc) > 0.0) ? 2.0 * d / (speed + std::sqrt(disc)) : kNever;

    const double t = std::min({step, t_stop, t_cross});
    if (t == t_cross && t <= t_stop && t <= step) {
      v_mps_ = end_stop_first ? 0.0 : s * (speed + q * t);
      x_m_ = boundary;
      if (s * v_mps_ <= 0.0) v_mps_ = 0.0;
      ++events_;
    } else if (t == t_stop && t <= step) {
      x_m_ += s * (speed * t + 0.5 * q * t * t);
      v_mps_ = 0.0;
      ++events_;
    } else {
      x_m_ += s * (speed * t + 0.5 * q * t * t);
      v_mps_ = s * (speed + q * t);
      if (s * v_mps_ < 0.0) v_mps_ = 0.0;
    }
    remaining -= t;
  }
}

}  // namespace tribo::plant
