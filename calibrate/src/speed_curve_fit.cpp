#include "tribo/calibrate/speed_curve_fit.hpp"

#include <Eigen/Dense>

#include "golden_section.hpp"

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

// The best v_s in [lo, hi] by sse(v_s).
template <typename Sse>
double best_stribeck_speed(double lo, double hi, Sse sse) {
  return best_on_log_grid(lo, hi, 240, sse);
}

// The edge of [lo, hi] v_s sits on (within 1 %): -1 the lower, +1 the upper, 0 inside.
int on_edge(double vs, double lo, double hi) {
  if (vs <= 1.01 * lo) return -1;
  return vs >= hi / 1.01 ? 1 : 0;
}

// The fit with F0 known: F - F0 e = R (1 - e) + b v, R = F0 r, for the v_s in [lo, hi] that fits best; then r = 1 (R
// at F0) or b = 0 where the data would take them past the family's bounds.
SpeedCurveFit fit_with_level(const std::vector<SpeedPoint>& pts, double f0, double lo, double hi) {
  const auto n = static_cast<Eigen::Index>(pts.size());
  struct Solved {
    double r_n = 0.0, visc = 0.0, sse = 0.0;
  };
  auto solve_at = [&](double vs, bool dip, bool viscous) {
    Eigen::MatrixXd m(n, (dip ? 1 : 0) + (viscous ? 1 : 0));
    Eigen::VectorXd y(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v = pts[static_cast<std::size_t>(i)].speed_mps, e = dip ? std::exp(-(v / vs) * (v / vs)) : 0.0;
      Eigen::Index c = 0;
      if (dip) m(i, c++) = 1.0 - e;
      if (viscous) m(i, c++) = v;
      y(i) = pts[static_cast<std::size_t>(i)].force_n - (dip ? f0 * e : f0);
    }
    Solved s;
    Eigen::VectorXd p = m.cols() > 0 ? Eigen::VectorXd(m.colPivHouseholderQr().solve(y)) : Eigen::VectorXd();
    Eigen::Index c = 0;
    s.r_n = dip ? p(c++) : f0;
    if (viscous) s.visc = p(c++);
    s.sse = m.cols() > 0 ? (m * p - y).squaredNorm() : y.squaredNorm();
    return s;
  };
  bool dip = true, viscous = true;
  double vs = SpeedCurve{}.stribeck_speed_mps;
  Solved best;
  for (int attempt = 0; attempt < 4; ++attempt) {
    if (dip) vs = best_stribeck_speed(lo, hi, [&](double v) { return solve_at(v, dip, viscous).sse; });
    best = solve_at(vs, dip, viscous);
    if (dip && best.r_n >= f0) {
      dip = false;  // no dip below the profile's level: r = 1
      continue;
    }
    if (viscous && best.visc < 0.0) {
      viscous = false;
      continue;
    }
    break;
  }
  // A dip below every run (v_s on the search's lower edge, a bound): the runs see none of it, only r F0 + b v, and
  // the tail of a dip at the edge would stand in for some of b (seed 1's paper table 0, steady from 31 mm/s over a
  // 7.5 mm/s dip: b 9.75 forward for 9.02, the runs' line 9.1).
  const int edge = dip ? on_edge(vs, lo, hi) : 0;
  double vs_fitted = vs;
  if (edge < 0) {
    const Solved line = solve_at(1e-3 * lo, true, viscous);
    if (line.r_n < f0 && (!viscous || line.visc >= 0.0)) best = line, vs_fitted = 1e-3 * lo;
  }
  if (!(best.r_n > 0.0)) {
    throw std::invalid_argument("speed curve: the runs give no positive sliding level against the profile's " +
                                std::to_string(f0) + " N: check the runs and the profile");
  }
  SpeedCurveFit fit;
  fit.curve = SpeedCurve{dip ? best.r_n / f0 : 1.0, vs, viscous ? best.visc : 0.0};
  fit.stribeck_at_edge = edge;
  fit.level_n = f0;
  fit.rms_residual_n = std::sqrt(best.sse / static_cast<double>(n));
  // Standard errors from the Jacobian in (R, [b], v_s) (only the terms fitted).
  const Eigen::Index k = (dip ? 2 : 0) + (viscous ? 1 : 0);
  if (k > 0 && n > k) {
    Eigen::MatrixXd j(n, k);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v = pts[static_cast<std::size_t>(i)].speed_mps, q = v / vs_fitted, e = std::exp(-q * q);
      Eigen::Index c = 0;
      if (dip) j(i, c++) = 1.0 - e;
      if (viscous) j(i, c++) = v;
      if (dip) j(i, c++) = (f0 - best.r_n) * e * 2.0 * q * q / vs_fitted;
    }
    const Eigen::MatrixXd cov = best.sse / static_cast<double>(n - k) *
                                (j.transpose() * j).completeOrthogonalDecomposition().pseudoInverse();
    if (dip) {
      fit.sliding_ratio_se = std::sqrt(std::max(0.0, cov(0, 0))) / f0;
      fit.stribeck_speed_se_mps = std::sqrt(std::max(0.0, cov(k - 1, k - 1)));
    }
    if (viscous) fit.viscous_se_n_s_per_m = std::sqrt(std::max(0.0, cov(dip ? 1 : 0, dip ? 1 : 0)));
  }
  return fit;
}

}  // namespace

SpeedCurveFit fit_speed_curve(const std::vector<SpeedPoint>& points, double level_n, double v_min_mps,
                              double v_max_mps) {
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
  if (!(level_n >= 0.0)) throw std::invalid_argument("speed curve: the profile's level must be > 0 (or 0: fit it)");
  if (level_n > 0.0) {
    // The runs' own F0 where they resolve the dip (v_s at least twice the slowest run: some runs inside it); the
    // profile's level where the dip lies below the slowest run that slid steadily (the runs saw only its tail).
    // A soft contact reads the level a little below the profile's (the bristle averages the profile's ripple: 1.2 %
    // on a ballscrew with 1.2 mm of presliding), so the anchored fit is only for what the runs cannot show.
    SpeedCurveFit own;
    try {
      own = fit_speed_curve(points, 0.0, v_min_mps, v_max_mps);
    } catch (const std::invalid_argument&) {
      return fit_with_level(points, level_n, lo, hi);
    }
    const bool resolved = own.curve.sliding_ratio < 1.0 && own.curve.stribeck_speed_mps >= 2.0 * *speeds.begin();
    if (resolved) return own;
    // Runs above the profile's level (against it no dip, r = 1) say that level is not theirs, and their own fit
    // stands: the paper's LuGre table, whose staircase profile reads 17 % off, slides forward at 51.3 N over a
    // 49.5 N profile (anchored, b took the difference: 10 N s/m for 0).
    const SpeedCurveFit anchored = fit_with_level(points, level_n, lo, hi);
    return anchored.curve.sliding_ratio >= 1.0 ? own : anchored;
  }

  // The full model first; a dip that is not there (B < 0, under two standard errors, or under 1 % of the level:
  // runs read to a few millinewtons show a curvature too small for r to tell, as on seed 1's paper table 0 forward,
  // whose steady runs start at 31 mm/s above its 7.5 mm/s dip: r 1.000 at v_s 104 mm/s, which would have passed for
  // the runs' own dip in place of the profile's level) or a viscous term below
  // zero is dropped and the rest fitted again: r = 1, b = 0 are the boundaries of the family.
  const auto n = static_cast<Eigen::Index>(points.size());
  Terms t;
  double vs = 0.0;
  Linear l;
  Eigen::MatrixXd cov;
  for (int attempt = 0; attempt < 4; ++attempt) {
    vs = t.dip ? best_stribeck_speed(lo, hi, [&](double v) { return solve(points, v, t).sse; })
               : SpeedCurve{}.stribeck_speed_mps;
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
    if (t.dip && (l.b < 0.0 || l.b < 2.0 * b_se || l.b < 0.01 * (l.a + l.b))) {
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
  fit.stribeck_at_edge = t.dip ? on_edge(vs, lo, hi) : 0;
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

SpeedCurve mean_of_directions(const SpeedCurveFit& forward, const SpeedCurveFit& backward) {
  // A direction without a dip (r = 1) has no Stribeck speed to give: the other's stands.
  const bool f_dip = forward.curve.sliding_ratio < 1.0, b_dip = backward.curve.sliding_ratio < 1.0;
  const double vs = f_dip == b_dip ? std::sqrt(forward.curve.stribeck_speed_mps * backward.curve.stribeck_speed_mps)
                                   : (f_dip ? forward : backward).curve.stribeck_speed_mps;
  return SpeedCurve{0.5 * (forward.curve.sliding_ratio + backward.curve.sliding_ratio), vs,
                    0.5 * (forward.curve.viscous_n_s_per_m + backward.curve.viscous_n_s_per_m)};
}

}  // namespace tribo::calibrate
