#pragma once
// The ballscrew table (paper, eq. (16)-(17), with mass m):
//   x' = v,   m v' = u - F_r,   F_r = c sgn(v) f_s(x) while moving (f_s by direction if asymmetric).
// At rest the table sticks: it stays while |u| <= F_break(x) = static_ratio * c * f_s(x) (the breakaway force
// at that position, section 2) and friction balances u exactly; once |u| exceeds it the table breaks away in
// the direction of u.
//
// f_s is piecewise constant and u is constant over a call, so between events the acceleration is constant.
// advance() integrates exactly from event to event (segment boundary crossed, velocity reaching zero, breakaway,
// end stop) by solving the constant-acceleration kinematics in closed form: there is no step size.
//
// A real ballscrew's sliding friction also depends on speed (the realistic scenario, docs/calibration.md): Stribeck and
// viscous terms,
//   F_r = sgn(v) c f_s(x) [r + (1 - r) exp(-(v / v_s)^2)] + b v      (r = coulomb_ratio, v_s, b = viscous)
// so that the breakaway force is static_ratio c f_s(x) and the Coulomb level at speed r c f_s(x). With them
// the speed-dependent factor is held over sub-steps of at most kMaxSubstepS (first order in those terms; the
// events stay exact). With r = 1 and b = 0 (the paper's model) no sub-step is taken.
//
// End stops at travel_min_m / travel_max_m: the table stops dead there (an inelastic hard stop) and stays while
// pushed into it.
#include <cstdint>

#include "tribo/common/profile.hpp"

namespace tribo::plant {

struct TableParams {
  double mass_kg = 1.0;
  double c = 1.0;
  double static_ratio = 1.0;  // >= 1: breakaway at least the sliding friction
  double coulomb_ratio = 1.0;          // (0, 1]: Coulomb level at speed / level at rest (Stribeck); 1 = none
  double stribeck_velocity_mps = 0.002;  // v_s of the Stribeck curve, m/s
  double viscous_n_s_per_m = 0.0;      // b >= 0
  double travel_min_m = -1e3;          // end stops, m
  double travel_max_m = 1e3;
};

class TableModel {
 public:
  // Setup: validates and copies the profile. Throws std::invalid_argument.
  TableModel(const TableParams& params, const ProfileSet& truth, double x0_m);

  // RT-safe: advances by dt_s with constant motor force u_n. No allocation.
  void advance(double dt_s, double u_n) noexcept;

  double position_m() const noexcept { return x_m_; }
  double velocity_mps() const noexcept { return v_mps_; }
  // Friction force acting now, with motor force u_n: c sgn(v) f_s(x) while moving; at rest the reaction
  // that balances u_n, up to the breakaway force. RT-safe.
  double friction_force_n(double u_n) const noexcept;
  // Breakaway force at x for a push in `direction`. RT-safe.
  double breakaway_n(double x_m, double direction) const noexcept;
  const TableParams& params() const noexcept { return params_; }
  const ProfileSet& profile() const noexcept { return truth_; }
  std::uint64_t events() const noexcept { return events_; }
  // Sub-step over which the speed-dependent friction is held, s.
  static constexpr double kMaxSubstepS = 50e-6;

 private:
  // Index of the segment the table is in when moving in `direction` from x (a boundary point belongs to the
  // segment ahead of it). RT-safe.
  std::int64_t segment_ahead(double x_m, double direction) const noexcept;
  // Sliding friction magnitude at speed |v| in the segment seg of direction s. RT-safe.
  double sliding_n(std::int64_t seg, double s, double speed_mps) const noexcept;

  TableParams params_;
  ProfileSet truth_;
  double x_m_;
  double v_mps_ = 0.0;
  bool speed_dependent_ = false;
  std::uint64_t events_ = 0;
};

}  // namespace tribo::plant
