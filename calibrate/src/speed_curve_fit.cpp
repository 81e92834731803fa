#include "tribo/calibrate/speed_curve_fit.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <set>
#include <stdexcept>

namespace tribo::calibrate {
namespace {

// Which terms a fit has: the level A always, the dip B exp(-(v / v_s)^2), the viscous b v.
struct Terms {
  bool dip = true;
  bool viscous = true;
};

struct Linear {
  double a = 0.0, b = 0.0, visc = 0.0;  // A, B, b
  double sse = 0.0;
};

Eigen::MatrixXd design(const std::vector<SpeedPoint>& pts, double vs, Terms t) {
  const auto n = static_cast<Eigen::Index>(pts.size());
  Eigen::MatrixXd m(n, 1 + (t.dip ? 1 : 0) + (t.viscous ? 1 : 0));
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = pts[static_cast<std::size_t>(i)].speed_mps;
    Eigen::Index c = 0;
    m(i, c++) = 1.0;
    if (t.dip) m(i, c++) = std::exp(-(v / vs) * (v / vs));
    if (t.viscous) m(i, c++) = v;
  }
  return m;
}

// Least squares in the linear terms for a fixed v_s.
Linear solve(const std::vector<SpeedPoint>& pts, double vs, Terms t) {
  const Eigen::MatrixXd m = design(pts, vs, t);
  Eigen::VectorXd f(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) f(i) = pts[static_cast<std::size_t>(i)].force_n;
  const Eigen::VectorXd p = m.colPivHouseholderQr().solve(f);
  Linear l;
  Eigen::Index c = 0;
  l.a = p(c++);
  if (t.dip) l.b = p(c++);
  if (t.viscous) l.visc = p(c++);
  l.sse = (m * p - f).squaredNorm();
  return l;
}

// The best v_s in [lo, hi]: a log grid, then golden section around its best.
double best_stribeck_speed(const std::vector<SpeedPoint>& pts, double lo, double hi, Terms t) {
  const int grid = 240;
  const double u0 = std::log(lo), u1 = std::log(hi), du = (u1 - u0) / grid;
  double best_u = u0, best_sse = INFINITY;
  for (int i = 0; i <= grid; ++i) {
    const double sse = solve(pts, std::exp(u0 + i * du), t).sse;
    if (sse < best_sse) best_sse = sse, best_u = u0 + i * du;
  }
  double a = std::max(u0, best_u - du), b = std::min(u1, best_u + du);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int it = 0; it < 60; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (solve(pts, std::exp(c), t).sse < solve(pts, std::exp(d), t).sse) {
      b = d;
    } else {
      a = c;
    }
  }
  return std::exp(0.5 * (a + b));
}

}  // namespace

SpeedCurveFit fit_speed_curve(const std::vector<SpeedPoint>& points, double v_min_mps, double v_max_mps) {
  std::set<double> speeds;
  for (const auto& p : points) {
    if (!(std::isfinite(p.speed_mps) && std::isfinite(p.force_n))) {
      throw std::invalid_argument("speed curve: a run's speed or force is not finite");
    }
    if (!(p.speed_mps > 0.0)) throw std::invalid_argument("speed curve: every run's speed must be > 0 (one direction)");
    speeds.insert(p.speed_mps);
  }
  if (speeds.size() < 5) {
    throw std::invalid_argument("speed curve: needs runs at 5 or more distinct speeds (got " +
                                std::to_string(speeds.size()) + ")");
  }
  if (!(v_min_mps > 0.0 && v_max_mps > v_min_mps)) throw std::invalid_argument("speed curve: bad v_s search range");
  // v_s within the runs' speeds (half the slowest to the fastest): outside them the data cannot tell it.
  const double lo = std::max(v_min_mps, 0.5 * *speeds.begin()), hi = std::min(v_max_mps, *speeds.rbegin());
  if (!(hi > lo)) throw std::invalid_argument("speed curve: the runs' speeds lie outside the v_s search range");

  // The full model first; a dip that is not there (B < 0, or under two standard errors) or a viscous term below
  // zero is dropped and the rest fitted again: r = 1, b = 0 are the boundaries of the family.
  const auto n = static_cast<Eigen::Index>(points.size());
  Terms t;
  double vs = 0.0;
  Linear l;
  Eigen::MatrixXd cov;
  for (int attempt = 0; attempt < 4; ++attempt) {
    vs = t.dip ? best_stribeck_speed(points, lo, hi, t) : SpeedCurve{}.stribeck_speed_mps;
    l = solve(points, vs, t);
    // The Jacobian in (A, [B], [b], [v_s]) and the covariance sigma^2 (J^T J)^-1.
    const Eigen::Index k = 1 + (t.dip ? 2 : 0) + (t.viscous ? 1 : 0);
    Eigen::MatrixXd j(n, k);
    j.leftCols(k - (t.dip ? 1 : 0)) = design(points, vs, t);
    if (t.dip) {
      for (Eigen::Index i = 0; i < n; ++i) {
        const double q = points[static_cast<std::size_t>(i)].speed_mps / vs;
        j(i, k - 1) = l.b * std::exp(-q * q) * 2.0 * q * q / vs;
      }
    }
    const double sigma2 = n > k ? l.sse / static_cast<double>(n - k) : 0.0;
    cov = sigma2 * (j.transpose() * j).completeOrthogonalDecomposition().pseudoInverse();
    const double b_se = t.dip ? std::sqrt(std::max(0.0, cov(1, 1))) : 0.0;
    if (t.dip && (l.b < 0.0 || l.b < 2.0 * b_se)) {
      t.dip = false;
      continue;
    }
    if (t.viscous && l.visc < 0.0) {
      t.viscous = false;
      continue;
    }
    break;
  }
  const double level = l.a + l.b;
  if (!(l.a > 0.0) || !(level > 0.0)) {
    throw std::invalid_argument("speed curve: the runs give no positive friction level (fitted " +
                                std::to_string(l.a) + " N at speed): check the runs' speeds and forces");
  }
  SpeedCurveFit fit;
  fit.curve = SpeedCurve{l.a / level, vs, l.visc};
  fit.level_n = level;
  fit.rms_residual_n = std::sqrt(l.sse / static_cast<double>(n));
  // Standard errors; r = A / (A + B) and F0 = A + B by the delta method.
  const auto se = [&cov](Eigen::Index i) { return std::sqrt(std::max(0.0, cov(i, i))); };
  Eigen::VectorXd dr = Eigen::VectorXd::Zero(cov.rows()), dl = Eigen::VectorXd::Zero(cov.rows());
  dr(0) = l.b / (level * level);
  dl(0) = 1.0;
  if (t.dip) {
    dr(1) = -l.a / (level * level);
    dl(1) = 1.0;
    fit.stribeck_speed_se_mps = se(cov.rows() - 1);
  }
  if (t.viscous) fit.viscous_se_n_s_per_m = se(t.dip ? 2 : 1);
  fit.sliding_ratio_se = std::sqrt(std::max(0.0, dr.dot(cov * dr)));
  fit.level_se_n = std::sqrt(std::max(0.0, dl.dot(cov * dl)));
  return fit;
}

}  // namespace tribo::calibrate
