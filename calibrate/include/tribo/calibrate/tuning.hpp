#pragma once
// The position loop's gains from a model of the axis (issue 28, `tribo tune`): its frequency response, the loop's
// margins, and the highest bandwidth that keeps them.
//
// The axis (force u on the motor side; the encoder on the motor side x_1, or on the table x_2):
//   m_1 x_1'' = u - F_s,   m_2 x_2'' = F_s - b x_2',   F_s = k (x_1 - x_2) + d (x_1' - x_2')
//   x_1 / u = (m_2 s^2 + (b + d) s + k) / D(s),   x_2 / u = (d s + k) / D(s)
//   D(s) = s [m_1 m_2 s^3 + (m_1 (b + d) + m_2 d) s^2 + (k (m_1 + m_2) + b d) s + k b]
// and k = 0 the rigid table 1 / (s (m s + b)), m = m_1 + m_2 (friction enters as viscous b; the observer takes
// the rest). The loop around it runs every period T, and is taken as it runs, sampled: the command of sample k
// takes effect a delay tau after it (its transport, below a period) and holds until the next one does; the state
// is carried over the period exactly (the matrix exponential of the model), so the loop gain L(z) on the unit
// circle, z = e^{jwT}, is the sampled loop's up to the Nyquist frequency, aliasing of the mode included. The PD law
// of pd.hpp, u = -Kp y - Kd v (the feedforward lies outside the loop), with y the encoder's position and v its
// velocity: the model's own, or the difference over the period, (1 - 1/z) y / T, where the encoder quantises.
// The closed loop's spectral radius (its poles, the delay's and the velocity difference's states among them) says
// whether it is stable at all; the margins say by how much.
//
// The rule: the PD's zero at w_c / alpha (Kd / Kp = alpha / w_c), Kp from |L(j w_c)| = 1 on the rigid mass; for
// each alpha in 1.5 .. 5 the highest w_c whose closed loop is stable with every crossover's phase margin and every
// -180 degree crossing's gain margin kept, and the command noise of one encoder count below its share of the force
// limit; the best of them. On a two-mass axis so for the PD alone and with each of eight notches at the mode, and
// of those the one whose loop amplifies a force on the table least (friction's, disturbance_peak): at the highest
// bandwidth (47 Hz on the ballscrew) the loop had a hump at 60-70 Hz that let a Stribeck dip's table slip there,
// and the circle's G was 12.4 um where the least amplification's (38.9 Hz) was 7.6 (docs/circle.md). What stopped
// w_c from rising is the limit reported: the resonance (the margin lost at or near the axial mode, or one a rigid
// table of the same mass would keep), the delay (the phase margin a rigid table loses too), or the encoder's noise.
// Setup only: pure functions, may allocate.
#include <complex>
#include <string>
#include <vector>

#include "tribo/common/notch.hpp"

namespace tribo::calibrate {

struct AxisModel {
  double motor_mass_kg = 0.0;      // m_1 (0 with stiffness 0: the rigid table of mass table_mass_kg)
  double table_mass_kg = 1.0;      // m_2
  double stiffness_n_per_m = 0.0;  // k, 0 = rigid
  double damping_n_s_per_m = 0.0;  // d
  double viscous_n_s_per_m = 0.0;  // b
  bool encoder_at_table = false;   // a linear scale (x_2), else the motor's encoder (x_1)
  double period_s = 1e-3;          // T
  double delay_s = 0.0;            // tau: sample to command applied
  double encoder_resolution_m = 0.0;  // 0: exact position and velocity; else velocity by differences
  // The table held by friction (at rest, at each reversal): the motor side alone on the screw, m_1 x_1'' =
  // u - k x_1 - d x_1'. A loop on the motor's encoder must keep its margins so too, or it hunts at rest.
  bool table_stuck = false;
  double moving_mass_kg() const noexcept { return motor_mass_kg + table_mass_kg; }
  bool two_mass() const noexcept { return stiffness_n_per_m > 0.0; }
  // The axial mode's frequency, rad/s (0 on a rigid table), of the free axis (table_stuck ignored).
  double resonance_rad_s() const noexcept;
};

struct Gains {
  double kp_n_per_m = 0.0;
  double kd_n_s_per_m = 0.0;
  NotchConfig notch;  // on the PD's output (common/notch.hpp); off by default
};

// x / u at s = jw, m/N (the encoder's side).
std::complex<double> plant_response(const AxisModel& axis, double w_rad_s);
// The sampled loop's gain L(e^{jwT}) of the PD on the axis. Throws std::invalid_argument for a model that is none.
std::complex<double> loop_response(const AxisModel& axis, const Gains& gains, double w_rad_s);
// The sampled axis alone: the encoder's y_k over the command u_k of the same sample (taking effect tau later and
// held), at z = e^{jwT}; what an identification measures.
std::complex<double> sampled_plant_response(const AxisModel& axis, double w_rad_s);
// The closed loop's largest pole magnitude: below 1 it is stable.
double spectral_radius(const AxisModel& axis, const Gains& gains);

// A force on the table (friction's, at the nut and the guides) with the loop closed: the table's response against
// a free mass of the axis's whole moving mass, |x_2 / f| m w^2 at w (0 at rest under the PD's stiffness; above the
// loop's bandwidth 1, and m / m_2 above a two-mass axis's mode, where the table moves alone). Its peak is how much
// the loop amplifies the friction that the compensation leaves: a hump above 1 near where a Stribeck dip's negative
// damping would excite the table.
double disturbance_amplification(const AxisModel& axis, const Gains& gains, double w_rad_s);
struct Amplification {
  double peak = 0.0;
  double hz = 0.0;
};
// The peak over 1 Hz .. the Nyquist frequency.
Amplification disturbance_peak(const AxisModel& axis, const Gains& gains);

struct Margins {
  double crossover_hz = 0.0;         // the first gain crossover (|L| falls through 1)
  double phase_margin_deg = 0.0;     // the least over every gain crossover
  double phase_margin_hz = 0.0;      // where
  double gain_margin_db = 1e9;       // the least |dB| over every -180 degree point up to Nyquist (1e9: none)
  double gain_margin_hz = 0.0;
  double spectral_radius = 0.0;      // of the closed loop's poles (stable below 1)
  bool stable_shape = false;         // |L| falls through 1 at least once
};
Margins margins(const AxisModel& axis, const Gains& gains);

struct TuneGoals {
  double phase_margin_deg = 45.0;
  double gain_margin_db = 6.0;
  double force_limit_n = 1000.0;     // the controller's
  double noise_share = 0.05;         // one encoder count may move the command by this share of the limit
  bool notch = true;                 // on a two-mass axis also try a notch at its mode (common/notch.hpp)
  // Of the notches, each at its highest bandwidth, the one whose loop amplifies a force on the table least
  // (disturbance_peak); false: the one with the highest bandwidth.
  bool least_amplification = true;
};

struct Tuning {
  Gains gains;
  double alpha = 0.0;                // the PD zero at w_c / alpha
  Margins margins;                   // of the gains chosen, on the model
  bool stuck_checked = false;        // a two-mass axis on its motor's encoder: also kept with the table stuck
  Margins stuck_margins;             // ... there (its gain margin and poles; a crossover only near the mode)
  std::string limit;                 // "resonance", "delay" or "encoder noise"
  std::string why;                   // a sentence: what the next step up would have broken, by how much
  double noise_n = 0.0;              // the command's step for one encoder count, N (0 without an encoder)
  Amplification amplification;       // of the gains chosen (disturbance_peak)
  std::string choice;                // with notches to choose from: which one and why, beside the widest
};
// Throws std::invalid_argument for a model that is not one (non-positive masses, negative stiffness, ...).
Tuning tune(const AxisModel& axis, const TuneGoals& goals);

// The response as a table for the plot: frequency, |L| dB, phase deg, |G| dB (G scaled to the rigid mass at 1 Hz).
struct BodePoint {
  double hz, loop_db, loop_deg, plant_db, plant_deg;
};
std::vector<BodePoint> bode(const AxisModel& axis, const Gains& gains, int points = 600);

}  // namespace tribo::calibrate
