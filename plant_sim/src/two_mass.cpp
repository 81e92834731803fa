// The ballscrew as two masses (table_model.hpp): the motor side and the table joined by the screw's axial stiffness
// and damping, with the table's friction either model of TableModel.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tribo/plant/table_model.hpp"

namespace tribo::plant {
namespace {
double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }
bool finite_at_least(double v, double low) { return std::isfinite(v) && v >= low; }
}  // namespace

void TableModel::setup_two_mass() {
  const TableParams& p = params_;
  if (!finite_at_least(p.screw_stiffness_n_per_m, 0.0)) {
    throw std::invalid_argument("table: screw_stiffness_n_per_m must be >= 0 (0: a rigid table)");
  }
  if (!finite_at_least(p.screw_damping_n_s_per_m, 0.0)) {
    throw std::invalid_argument("table: screw_damping_n_s_per_m must be >= 0");
  }
  if (p.screw_stiffness_n_per_m == 0.0) return;
  if (!(finite_at_least(p.motor_mass_kg, 0.0) && p.motor_mass_kg > 0.0)) {
    throw std::invalid_argument("table: a two-mass axis (plant.screw_stiffness_n_per_m > 0) needs plant.motor_mass_kg "
                                "> 0, the rotor and screw inertia reflected through the lead: J (2 pi / lead)^2");
  }
  two_mass_ = true;
  at_motor_ = p.feedback == Feedback::motor;
  const double inverse_mass = 1.0 / p.motor_mass_kg + 1.0 / p.mass_kg;
  resonance_rad_s_ = std::sqrt(p.screw_stiffness_n_per_m * inverse_mass);
  double h = std::min(kMaxSubstepS, 0.05 / resonance_rad_s_);
  if (p.screw_damping_n_s_per_m > 0.0) h = std::min(h, 0.2 / (p.screw_damping_n_s_per_m * inverse_mass));
  if (p.viscous_n_s_per_m > 0.0) h = std::min(h, 0.2 * p.mass_kg / p.viscous_n_s_per_m);
  if (p.friction_model == FrictionModel::lugre) h = std::min(h, lugre_step_s_);
  two_mass_step_s_ = h;
  motor_x_m_ = x_m_;  // the screw unloaded at the start
}

// RT-safe.
double TableModel::screw_force_n() const noexcept {
  return params_.screw_stiffness_n_per_m * (motor_x_m_ - x_m_) +
         params_.screw_damping_n_s_per_m * (motor_v_mps_ - v_mps_);
}

// RT-safe: at most 10^6 sub-steps (bounded), no allocation.
void TableModel::advance_two_mass(double dt_s, double u_n) noexcept {
  if (!(dt_s > 0.0)) return;
  const double steps = std::min(std::ceil(dt_s / two_mass_step_s_ - 1e-9), 1e6);
  const int n = static_cast<int>(std::max(steps, 1.0));
  const double h = dt_s / n;
  const TableParams& p = params_;
  for (int i = 0; i < n; ++i) {
    const double screw = screw_force_n();
    motor_v_mps_ += h * (u_n - screw) / p.motor_mass_kg;
    double v = v_mps_;
    if (p.friction_model == FrictionModel::lugre) {
      const double g = lugre_g_n(x_m_, v, z_m_);
      const double z_new = (z_m_ + h * v) / (1.0 + h * p.lugre_sigma0_n_per_m * std::fabs(v) / g);
      const double zdot = (z_new - z_m_) / h;
      const double d = v / p.lugre_damping_speed_mps;
      const double friction = p.lugre_sigma0_n_per_m * z_new + p.lugre_sigma1_n_s_per_m * std::exp(-d * d) * zdot +
                              p.viscous_n_s_per_m * v;
      z_m_ = z_new;
      v += h * (screw - friction) / p.mass_kg;
    } else if (v == 0.0) {
      // At rest the table stays while the screw pushes it no harder than its breakaway force (or into an end stop).
      const double push = sgn(screw);
      const bool into_stop = (push > 0.0 && x_m_ >= p.travel_max_m) || (push < 0.0 && x_m_ <= p.travel_min_m);
      if (push != 0.0 && !into_stop && std::fabs(screw) > breakaway_n(x_m_, push)) {
        v = h * (screw - push * sliding_n(segment_ahead(x_m_, push), push, 0.0)) / p.mass_kg;
        if (push * v < 0.0) v = 0.0;
        ++events_;
      }
    } else {
      const double s = sgn(v);
      const double a = (screw - s * sliding_n(segment_ahead(x_m_, s), s, std::fabs(v))) / p.mass_kg;
      v += h * a;
      if (s * v <= 0.0) {  // it stopped within the step: it sticks (and breaks away again from rest)
        v = 0.0;
        ++events_;
      }
    }
    v_mps_ = v;
    motor_x_m_ += h * motor_v_mps_;
    x_m_ += h * v_mps_;
    if (x_m_ > p.travel_max_m || x_m_ < p.travel_min_m) {
      x_m_ = std::clamp(x_m_, p.travel_min_m, p.travel_max_m);
      v_mps_ = 0.0;  // the table's end stop: inelastic; the motor side goes on into the screw's spring
      ++events_;
    }
  }
}

}  // namespace tribo::plant
