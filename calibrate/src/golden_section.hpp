#pragma once
// A one-dimensional minimum by golden section over [exp(a), exp(b)], searched in the logarithm (the fits' scales:
// a Stribeck speed, a presliding distance). Setup/non-RT.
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

}  // namespace tribo::calibrate
