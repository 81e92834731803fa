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
//
// Presliding (friction_model = lugre; Canudas de Wit, Olsson, Astrom and Lischinsky 1995). The contact is a
// bristle of deflection z:
//   z' = v - sigma_0 |v| z / g(v),   F_r = sigma_0 z + sigma_1(v) z' + sigma_2 v,   m v' = u - F_r
//   g(v) = c f_s(x) [r + (static_ratio - r) exp(-(v / v_s)^2)],   sigma_1(v) = sigma_1 exp(-(v / v_d)^2)
// with f_s by the direction of motion (of the deflection at rest) and sigma_2 = viscous_n_s_per_m. At constant speed
// z settles at sgn(v) g(v) / sigma_0, so the steady friction is the Stribeck curve of the model above,
// sgn(v) g(v) + sigma_2 v; below breakaway the table moves elastically by about F / sigma_0 and springs back on
// release. sigma_1 fades with speed so that the model stays passive (Olsson's condition). The bristle is stiff
// (sqrt(sigma_0 / m) of 1e3 rad/s on the paper's table): advance() takes fixed sub-steps of
//   h = min(kMaxSubstepS, 0.05 / sqrt(sigma_0 / m), 0.2 m / (sigma_1 + sigma_2))
// (dt split evenly), each updating z by backward Euler, which for a frozen v is exact at steady state and never
// overshoots the bound |z| <= g / sigma_0, then v and x by semi-implicit Euler with the friction of the new z.
// The step bound keeps the spring-mass-damper of the bristle well inside the stable range of that scheme; the
// tests show the trajectory converging at first order as h shrinks.
//
// The ballscrew as two masses (screw_stiffness_n_per_m k > 0; Erkorkmaz and Altintas 2001, Varanasi and Nayfeh
// 2004): the motor side m_m (rotor and screw inertia reflected through the lead) takes the motor force u, the
// table m_t (mass_kg) the friction, and the screw's axial stiffness and damping join them:
//   m_m x_m'' = u - F_s,   m_t x_t'' = F_s - F_r(x_t, x_t'),   F_s = k (x_m - x_t) + d (x_m' - x_t')
// with F_r either friction model above (a Coulomb table sticks while |F_s| <= its breakaway force). The axial mode
// is at w_r = sqrt(k (1/m_m + 1/m_t)). advance() takes fixed sub-steps h = min(kMaxSubstepS, 0.05 / w_r,
// 0.2 / (d (1/m_m + 1/m_t)), the LuGre step), semi-implicit Euler (both velocities from the forces of the
// positions, then the positions): stable and accurate well inside w_r h < 2. position_m() and velocity_mps() are
// the side plant.feedback names (the motor's encoder, or a linear scale on the table); table_position_m() is the
// table's, whatever the encoder.
#include <cstdint>

#include "tribo/common/profile.hpp"
#include "tribo/plant/params.hpp"

namespace tribo::plant {

class TableModel {
 public:
  // Setup: validates and copies the profile. Throws std::invalid_argument.
  TableModel(const TableParams& params, const ProfileSet& truth, double x0_m);

  // RT-safe: advances by dt_s with constant motor force u_n. No allocation.
  void advance(double dt_s, double u_n) noexcept;

  // What the encoder reads: the table's position, or on a two-mass axis read at the motor, the motor side's.
  double position_m() const noexcept { return at_motor_ ? motor_x_m_ : x_m_; }
  double velocity_mps() const noexcept { return at_motor_ ? motor_v_mps_ : v_mps_; }
  double table_position_m() const noexcept { return x_m_; }
  double table_velocity_mps() const noexcept { return v_mps_; }
  bool two_mass() const noexcept { return two_mass_; }
  // A two-mass axis whose encoder reads the motor side: position_m() is not the table's.
  bool read_at_motor() const noexcept { return at_motor_; }
  // Two-mass axis: the axial mode's frequency, rad/s (0 on a rigid table); the sub-step it takes, s.
  double resonance_rad_s() const noexcept { return resonance_rad_s_; }
  double two_mass_step_s() const noexcept { return two_mass_step_s_; }
  // Friction force acting now, with motor force u_n: c sgn(v) f_s(x) while moving; at rest the reaction
  // that balances u_n, up to the breakaway force. RT-safe.
  double friction_force_n(double u_n) const noexcept;
  // Breakaway force at x for a push in `direction`. RT-safe.
  double breakaway_n(double x_m, double direction) const noexcept;
  const TableParams& params() const noexcept { return params_; }
  const ProfileSet& profile() const noexcept { return truth_; }
  std::uint64_t events() const noexcept { return events_; }
  // Sub-step over which the speed-dependent friction is held, s (and the LuGre integration's longest).
  static constexpr double kMaxSubstepS = 50e-6;
  // The LuGre bristle deflection z, m (0 for the Coulomb model).
  double bristle_m() const noexcept { return z_m_; }
  // The LuGre integration's sub-step, s (0 for the Coulomb model).
  double lugre_step_s() const noexcept { return lugre_step_s_; }

 private:
  // Index of the segment the table is in when moving in `direction` from x (a boundary point belongs to the
  // segment ahead of it). RT-safe.
  std::int64_t segment_ahead(double x_m, double direction) const noexcept;
  // Sliding friction magnitude at speed |v| in the segment seg of direction s. RT-safe.
  double sliding_n(std::int64_t seg, double s, double speed_mps) const noexcept;
  // LuGre: g(v) at x, and the friction force of the state (x, v, z). RT-safe.
  double lugre_g_n(double x_m, double v_mps, double z_m) const noexcept;
  double lugre_force_n(double x_m, double v_mps, double z_m) const noexcept;
  // LuGre: advance by dt with sub-steps of lugre_step_s_. RT-safe.
  void advance_lugre(double dt_s, double u_n) noexcept;
  // Two-mass axis (two_mass.cpp): setup of its step, and advance by dt. RT-safe (advance).
  void setup_two_mass();
  void advance_two_mass(double dt_s, double u_n) noexcept;
  // The screw's force on the table, F_s. RT-safe.
  double screw_force_n() const noexcept;

  TableParams params_;
  ProfileSet truth_;
  double x_m_;
  double v_mps_ = 0.0;
  double z_m_ = 0.0;
  double lugre_step_s_ = 0.0;
  bool speed_dependent_ = false;
  bool two_mass_ = false, at_motor_ = false;
  double motor_x_m_ = 0.0, motor_v_mps_ = 0.0;  // two-mass: the motor side, reflected to the table's travel
  double resonance_rad_s_ = 0.0, two_mass_step_s_ = 0.0;
  std::uint64_t events_ = 0;
};

}  // namespace tribo::plant
