#include "sampled_axis.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <stdexcept>

namespace tribo::calibrate {
namespace {
using cd = std::complex<double>;
using detail::Sampled;

using detail::positive;
bool non_negative(double v) { return std::isfinite(v) && v >= 0.0; }

// The continuous model x' = A x + B u + Bf f carried over the period, u_k acting from tau on, f_k from the sample.
Sampled discretised(const AxisModel& a, const Eigen::MatrixXd& A, const Eigen::VectorXd& B, const Eigen::VectorXd& Bf) {
  const auto n = A.rows();
  // exp([[A, B], [0, 0]] t) = [[e^{At}, int_0^t e^{As} ds B], [0, 1]]
  auto hold = [&](double t, const Eigen::VectorXd& input, Eigen::MatrixXd& e, Eigen::VectorXd& integral) {
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + 1, n + 1);
    M.topLeftCorner(n, n) = A * t;
    M.topRightCorner(n, 1) = input * t;
    const Eigen::MatrixXd E = M.exp();
    e = E.topLeftCorner(n, n);
    integral = E.topRightCorner(n, 1);
  };
  Eigen::MatrixXd e_rest, e_delay, e_period;
  Eigen::VectorXd int_rest, int_delay;
  hold(a.period_s - a.delay_s, B, e_rest, int_rest);  // u_k from tau to T
  hold(a.delay_s, B, e_delay, int_delay);             // u_{k-1} over the first tau
  Sampled d;
  d.phi = e_rest * e_delay;
  d.g0 = int_rest;
  d.g1 = e_rest * int_delay;
  hold(a.period_s, Bf, e_period, d.gf);               // f_k over the period
  d.cy = Eigen::RowVectorXd::Zero(n);
  d.cv = Eigen::RowVectorXd::Zero(n);
  d.ct = Eigen::RowVectorXd::Zero(n);
  return d;
}

}  // namespace

namespace detail {

void check(const AxisModel& a) {
  if (!positive(a.table_mass_kg)) throw std::invalid_argument("tune: the table's mass must be > 0 kg");
  if (!non_negative(a.motor_mass_kg)) throw std::invalid_argument("tune: the motor side's mass must be >= 0 kg");
  if (!non_negative(a.stiffness_n_per_m) || !non_negative(a.damping_n_s_per_m) || !non_negative(a.viscous_n_s_per_m)) {
    throw std::invalid_argument("tune: stiffness, damping and viscous friction must be >= 0");
  }
  if (a.two_mass() && !positive(a.motor_mass_kg)) {
    throw std::invalid_argument("tune: a two-mass axis (stiffness > 0) needs the motor side's mass > 0");
  }
  if (!positive(a.period_s) || !non_negative(a.delay_s) || !non_negative(a.encoder_resolution_m)) {
    throw std::invalid_argument("tune: the period must be > 0 s, the delay and the encoder's resolution >= 0");
  }
  if (a.delay_s >= a.period_s) {
    throw std::invalid_argument("tune: the delay from the sample to the command must be below one period");
  }
}


Sampled sample(const AxisModel& a) {
  const double b = a.viscous_n_s_per_m;
  if (!a.two_mass()) {
    const double m = a.moving_mass_kg();
    Eigen::MatrixXd A(2, 2);
    A << 0, 1, 0, -b / m;
    Eigen::VectorXd B(2);
    B << 0, 1 / m;
    Sampled d = discretised(a, A, B, B);
    d.cy(0) = 1;
    d.cv(1) = 1;
    d.ct(0) = 1;
    return d;
  }
  const double m1 = a.motor_mass_kg, m2 = a.table_mass_kg, k = a.stiffness_n_per_m, c = a.damping_n_s_per_m;
  if (a.table_stuck) {  // the motor side on the screw, the table held; a linear scale reads nothing moving
    Eigen::MatrixXd A(2, 2);
    A << 0, 1, -k / m1, -c / m1;
    Eigen::VectorXd B(2);
    B << 0, 1 / m1;
    Sampled d = discretised(a, A, B, Eigen::VectorXd::Zero(2));  // the held table takes the force
    if (!a.encoder_at_table) {
      d.cy(0) = 1;
      d.cv(1) = 1;
    }
    return d;
  }
  Eigen::MatrixXd A(4, 4);
  A << 0, 1, 0, 0,  //
      -k / m1, -c / m1, k / m1, c / m1,  //
      0, 0, 0, 1,  //
      k / m2, c / m2, -k / m2, -(c + b) / m2;
  Eigen::VectorXd B(4), Bf(4);
  B << 0, 1 / m1, 0, 0;
  Bf << 0, 0, 0, 1 / m2;
  Sampled d = discretised(a, A, B, Bf);
  const int at = a.encoder_at_table ? 2 : 0;
  d.cy(at) = 1;
  d.cv(at + 1) = 1;
  d.ct(2) = 1;
  return d;
}

AtZ sampled_response(const AxisModel& a, const Sampled& d, double w) {
  const cd z = std::exp(cd(0.0, w * a.period_s));
  const auto n = d.phi.rows();
  const Eigen::MatrixXcd zi = z * Eigen::MatrixXcd::Identity(n, n) - d.phi.cast<cd>();
  const Eigen::VectorXcd x = zi.partialPivLu().solve((d.g0.cast<cd>() + d.g1.cast<cd>() / z).eval());
  return {z, (d.cy.cast<cd>() * x)(0), (d.cv.cast<cd>() * x)(0)};
}

std::complex<double> sampled_loop(const AxisModel& a, const Sampled& d, const Gains& g, double w) {
  const auto [z, y, v] = sampled_response(a, d, w);
  const cd velocity = a.encoder_resolution_m > 0.0 ? y * (1.0 - 1.0 / z) / a.period_s : v;
  return (g.kp_n_per_m * y + g.kd_n_s_per_m * velocity) * notch_biquad(g.notch, a.period_s).at(w, a.period_s);
}

std::complex<double> sampled_disturbance(const AxisModel& a, const Sampled& d, const Gains& g, double w) {
  const cd z = std::exp(cd(0.0, w * a.period_s));
  const auto n = d.phi.rows();
  const Eigen::RowVectorXcd velocity =
      a.encoder_resolution_m > 0.0 ? (d.cy.cast<cd>() * ((1.0 - 1.0 / z) / a.period_s)).eval() : d.cv.cast<cd>();
  const Eigen::RowVectorXcd k = (g.kp_n_per_m * d.cy.cast<cd>() + g.kd_n_s_per_m * velocity) *
                                notch_biquad(g.notch, a.period_s).at(w, a.period_s);
  const Eigen::MatrixXcd closed = z * Eigen::MatrixXcd::Identity(n, n) - d.phi.cast<cd>() +
                                  (d.g0.cast<cd>() + d.g1.cast<cd>() / z) * k;
  const Eigen::VectorXcd x = closed.partialPivLu().solve(d.gf.cast<cd>().eval());
  return (d.ct.cast<cd>() * x)(0);
}

}  // namespace detail

using detail::check;
using detail::sample;
using detail::Sampled;
using detail::sampled_loop;
using detail::sampled_response;

double AxisModel::resonance_rad_s() const noexcept {
  if (!two_mass()) return 0.0;
  return std::sqrt(stiffness_n_per_m * (1.0 / motor_mass_kg + 1.0 / table_mass_kg));
}

std::complex<double> plant_response(const AxisModel& a, double w) {
  const cd s(0.0, w);
  const double b = a.viscous_n_s_per_m;
  if (!a.two_mass()) return 1.0 / (s * (a.moving_mass_kg() * s + b));
  const double m1 = a.motor_mass_kg, m2 = a.table_mass_kg, k = a.stiffness_n_per_m, d = a.damping_n_s_per_m;
  if (a.table_stuck) return a.encoder_at_table ? cd(0.0) : 1.0 / ((m1 * s + d) * s + k);
  const cd den = s * (((m1 * m2 * s + (m1 * b + (m1 + m2) * d)) * s + ((m1 + m2) * k + b * d)) * s + k * b);
  const cd num = a.encoder_at_table ? d * s + k : (m2 * s + (b + d)) * s + k;
  return num / den;
}

std::complex<double> loop_response(const AxisModel& a, const Gains& g, double w) {
  check(a);
  const Sampled d = sample(a);
  return sampled_loop(a, d, g, w);
}

std::complex<double> sampled_plant_response(const AxisModel& a, double w) {
  check(a);
  return sampled_response(a, sample(a), w).y;
}

double spectral_radius(const AxisModel& a, const Gains& g) {
  check(a);
  const Sampled d = sample(a);
  // Closed loop on s = [x; u_{k-1}; y_{k-1}; e_{k-1}; e_{k-2}; u_{k-2}]: the PD's force e_k = -Kp y_k - Kd v_k,
  // v_k = Cv x_k or (y_k - y_{k-1}) / T, through the notch u_k = b0 e_k + b1 e_{k-1} + b2 e_{k-2} - a1 u_{k-1}
  // - a2 u_{k-2} (without one: b0 = 1, the rest 0, and the last three states stay at zero).
  const auto n = d.phi.rows();
  const bool differences = a.encoder_resolution_m > 0.0;
  Eigen::RowVectorXd kx = -g.kp_n_per_m * d.cy;
  double ky = 0.0;  // the gain on y_{k-1}
  if (differences) {
    kx -= g.kd_n_s_per_m / a.period_s * d.cy;
    ky = g.kd_n_s_per_m / a.period_s;
  } else {
    kx -= g.kd_n_s_per_m * d.cv;
  }
  const Biquad q = notch_biquad(g.notch, a.period_s);
  const auto U1 = n, Y1 = n + 1, E1 = n + 2, E2 = n + 3, U2 = n + 4;
  // u_k as a row over the state.
  Eigen::RowVectorXd u = Eigen::RowVectorXd::Zero(n + 5);
  u.head(n) = q.b0 * kx;
  u(Y1) = q.b0 * ky;
  u(E1) = q.b1;
  u(E2) = q.b2;
  u(U1) = -q.a1;
  u(U2) = -q.a2;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + 5, n + 5);
  M.topRows(n) = d.g0 * u;
  M.topLeftCorner(n, n) += d.phi;
  M.block(0, U1, n, 1) += d.g1;
  M.row(U1) = u;
  M.block(Y1, 0, 1, n) = d.cy;
  M.block(E1, 0, 1, n) = kx;
  M(E1, Y1) = ky;
  M(E2, E1) = 1.0;
  M(U2, U1) = 1.0;
  return M.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace tribo::calibrate
