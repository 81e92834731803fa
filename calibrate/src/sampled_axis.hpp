#pragma once
// The sampled axis of tuning.hpp, shared by the tuner (tuning.cpp) and the model's own responses
// (sampled_axis.cpp): internal to the calibration library.
#include <Eigen/Dense>

#include <cmath>
#include <complex>

#include "tribo/calibrate/tuning.hpp"

namespace tribo::calibrate::detail {

inline bool positive(double v) { return std::isfinite(v) && v > 0.0; }

// Throws std::invalid_argument for a model that is none.
void check(const AxisModel& a);

// The axis sampled: x_{k+1} = Phi x_k + G0 u_k + G1 u_{k-1} (u_k takes effect tau after sample k and holds to the
// next one's tau), its encoder's position y = Cy x and velocity Cv x. States: [x, v] rigid, [x1, v1, x2, v2],
// [x1, v1] the two masses with the table stuck.
// gf: a force on the table (friction's), held over the period from the sample on; ct: the table's position.
struct Sampled {
  Eigen::MatrixXd phi;
  Eigen::VectorXd g0, g1, gf;
  Eigen::RowVectorXd cy, cv, ct;
};
Sampled sample(const AxisModel& a);

// The sampled axis's response at z = e^{jwT}: the state (zI - Phi)^{-1} (G0 + G1 / z) per unit command, and from
// it the encoder's position y and the model's velocity v.
struct AtZ {
  std::complex<double> z, y, v;
};
AtZ sampled_response(const AxisModel& a, const Sampled& d, double w);

// L(z): (Kp Cy + Kd Cv) (zI - Phi)^{-1} (G0 + G1 / z), with Kd (1 - 1/z) / T Cy for differences, through the notch.
std::complex<double> sampled_loop(const AxisModel& a, const Sampled& d, const Gains& g, double w);

// The table's position over a force on it, with the loop closed, at z = e^{jwT}, m/N:
// Ct (zI - Phi + (G0 + G1 / z) K(z))^{-1} Gf, K(z) the PD through the notch of sampled_loop, as a row on the state.
std::complex<double> sampled_disturbance(const AxisModel& a, const Sampled& d, const Gains& g, double w);

}  // namespace tribo::calibrate::detail
