#pragma once
// A one-dimensional minimum by golden section over [exp(a), exp(b)], searched in the logarithm (the fits' scales:
// a Stribeck speed, a presliding distance). Setup/non-RT.
#include <algorithm>
#include <cmath>

namespace tribo::calibrate {

template <typename Cost>
double golden_section_log(double a, double b, int iterations, Cost cost) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int it = 0; it < iterations; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (cost(std::exp(c)) < cost(std::exp(d))) {
      b = d;
    } else {
      a = c;
    }
  }
  return std::exp(0.5 * (a + b));
}

// The minimum of cost over [lo, hi] (> 0): a log grid of `grid` steps, then golden section around its best (the
// Stribeck speed of the steady runs' fit, and of the slips'). Setup/non-RT.
template <typename Cost>
double best_on_log_grid(double lo, double hi, int grid, Cost cost) {
  const double u0 = std::log(lo), u1 = std::log(hi), du = (u1 - u0) / grid;
  double best_u = u0, best = INFINITY;
  for (int i = 0; i <= grid; ++i) {
    const double e = cost(std::exp(u0 + i * du));
    if (e < best) best = e, best_u = u0 + i * du;
  }
  return golden_section_log(std::max(u0, best_u - du), std::min(u1, best_u + du), 60, cost);
}

}  // namespace tribo::calibrate
