#pragma once
// A notch filter at a screw's axial mode (issue 28): the drives of machine tools put one on the torque command,
// so that the position loop's gain can rise past where the mode would take its margins. The analog prototype
//   N(s) = (s^2 + 2 depth zeta w s + w^2) / (s^2 + 2 zeta w s + w^2),   w = 2 pi hz
// is 1 away from w and `depth` at it; zeta sets its width (the poles' damping ratio). Discretised by the bilinear
// transform, prewarped so that the sampled notch sits at hz exactly. One set of coefficients serves the
// controller's filter (control/pd.hpp) and the tuner's loop model (calibrate/tuning.hpp).
#include <cmath>
#include <complex>

#include "tribo/common/param_registry.hpp"

namespace tribo {

struct NotchConfig {
  double hz = 0.0;       // 0 = off
  double zeta = 0.3;     // the width: the poles' damping ratio
  double depth = 0.15;   // |N| at hz (0: a zero there, 1: no notch)

  bool on() const noexcept { return hz > 0.0; }

  static param::Section<NotchConfig> param_specs() {
    using N = NotchConfig;
    return {
        param::number(&N::hz, "notch_hz", "Hz", 0.0, 1e5,
            "a notch on the PD's feedback force at this frequency (a two-mass axis's mode; tribo tune sets it); "
            "0 = off"),
        param::number(&N::zeta, "notch_zeta", "1", 0.01, 2.0, "the notch's width: its poles' damping ratio"),
        param::number(&N::depth, "notch_depth", "1", 0.0, 1.0, "the notch's gain at notch_hz (0: none passes)"),
    };
  }
};

// y_k = b0 x_k + b1 x_{k-1} + b2 x_{k-2} - a1 y_{k-1} - a2 y_{k-2}
struct Biquad {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;

  // The response at z = e^{jwT}.
  std::complex<double> at(double w_rad_s, double period_s) const {
    const std::complex<double> zi = std::exp(std::complex<double>(0.0, -w_rad_s * period_s));
    return (b0 + (b1 + b2 * zi) * zi) / (1.0 + (a1 + a2 * zi) * zi);
  }
};

// The notch's coefficients for sampling period T; the identity when off. Valid for 0 < hz < 1 / (2T) (validate
// before: a notch at or above the Nyquist frequency is none).
inline Biquad notch_biquad(const NotchConfig& n, double period_s) {
  if (!n.on()) return Biquad{};
  const double w = 2.0 * M_PI * n.hz;
  const double k = w / std::tan(0.5 * w * period_s);  // prewarped: the digital notch at w exactly
  const double zz = n.depth * n.zeta, zp = n.zeta;
  const double d0 = k * k + 2.0 * zp * w * k + w * w;
  Biquad q;
  q.b0 = (k * k + 2.0 * zz * w * k + w * w) / d0;
  q.b1 = 2.0 * (w * w - k * k) / d0;
  q.b2 = (k * k - 2.0 * zz * w * k + w * w) / d0;
  q.a1 = q.b1;
  q.a2 = (k * k - 2.0 * zp * w * k + w * w) / d0;
  return q;
}

}  // namespace tribo
