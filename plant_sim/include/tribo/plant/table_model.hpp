#pragma once
// The ballscrew table (paper, eq. (16)-(17), with mass m):
//   x' = v,   m v' = u - F_r,   F_r = c sgn(v) f_s(x) while moving (f_s by direction if asymmetric).
// At rest the table sticks: it stays while |u| <= F_break(x) = static_ratio * c * f_s(x) (the breakaway force
// at that position, section 2) and friction balances u exactly; once |u| exceeds it the table breaks away in
// the direction of u.
//
// f_s is piecewise constant and u is constant over a call, so between events the acceleration is constant.
// advance() integrates exactly from event to event (segment boundary crossed, velocity reaching zero, breakaway)
// by solving the constant-acceleration kinematics in closed form: there is no step size.
#include <cstdint>

#include "tribo/common/profile.hpp"

namespace tribo::plant {

struct TableParams {
  double mass_kg = 1.0;
  double c = 1.0;
  double static_ratio = 1.0;  // >= 1: breakaway at least the sliding friction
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

 private:
  // Index of the segment the table is in when moving in `direction` from x (a boundary point belongs to the
  // segment ahead of it). RT-safe.
  std::int64_t segment_ahead(double x_m, double direction) const noexcept;

  TableParams params_;
  ProfileSet truth_;
  double x_m_;
  double v_mps_ = 0.0;
  std::uint64_t events_ = 0;
};

}  // namespace tribo::plant
