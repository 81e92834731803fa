#pragma once
// Drive units <-> table units through the ballscrew (drive.* parameters): the encoder counts motor revolutions
// (counts_per_rev), the motor turns gear_ratio times per screw revolution, the screw advances pitch_m per
// revolution, and torque is in per mille of the rated torque. Force on the table from motor torque T (losses
// neglected): F = T * 2 pi * gear_ratio / pitch. RT-safe arithmetic.
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tribo::drive {

struct DriveScaling {
  double counts_per_rev = 10000.0;
  double pitch_m = 0.005;
  double gear_ratio = 1.0;
  double rated_torque_nm = 0.1;

  double counts_per_m() const noexcept { return counts_per_rev * gear_ratio / pitch_m; }
  double newton_per_permille() const noexcept {
    return rated_torque_nm * 1e-3 * 2.0 * M_PI * gear_ratio / pitch_m;
  }
  std::int32_t counts(double x_m) const noexcept {
    return static_cast<std::int32_t>(std::llround(std::clamp(x_m * counts_per_m(), -2.1e9, 2.1e9)));
  }
  double meters(std::int32_t counts) const noexcept { return static_cast<double>(counts) / counts_per_m(); }
  // Nearest per-mille value, saturated to the INTEGER16 range (the guard has checked the force limit).
  std::int16_t permille(double force_n) const noexcept {
    const double p = std::round(force_n / newton_per_permille());
    return static_cast<std::int16_t>(std::clamp(p, -32767.0, 32767.0));
  }
  double newtons(std::int32_t permille) const noexcept { return static_cast<double>(permille) * newton_per_permille(); }
};

}  // namespace tribo::drive
