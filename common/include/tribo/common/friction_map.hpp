#pragma once
// The friction map F(x, v) (issue 27): the one model the controller compensates, the calibration measures and the
// twin's tables are drawn from, with the paper's model as its special case.
//
//   F(x, v) = sgn(v) c [f_s(x, sgn v) s(|v|) + b |v|],   s(v) = r + (1 - r) exp(-(v / v_s)^2)
//
// f_s: the position-dependent level where sliding starts (a forward and a backward profile, profile.hpp);
// s: the speed curve (Stribeck), from 1 at rest down to r, the sliding-to-breakaway ratio, above the Stribeck speed
// v_s; b: viscous friction, in newtons per m/s of the profile's unit (c = 1 on a calibrated table); c: the scale the
// observer adapts. The paper's model F = c sgn(v) f_s(x) is r = 1, b = 0 (s = 1). The plant's LuGre friction
// (plant_sim/table_model.hpp) settles on this curve at constant speed; below breakaway its contact is elastic over
// the presliding travel, which the presliding options (control/presliding.hpp) take from the measured map.
#include <cmath>

#include "tribo/common/param_registry.hpp"

namespace tribo {

struct SpeedCurve {
  double sliding_ratio = 1.0;         // r in (0, 1]
  double stribeck_speed_mps = 0.01;   // v_s > 0
  double viscous_n_s_per_m = 0.0;     // b >= 0

  // The paper's model: no speed dependence.
  bool is_flat() const noexcept { return sliding_ratio == 1.0 && viscous_n_s_per_m == 0.0; }
  // RT-safe. The map's level at speed |v| for a profile level f_s(x) of level_n: f_s s(|v|) + b |v|. Exactly
  // level_n for the paper's model (no exp() taken).
  double level_n(double level_n, double speed_mps) const noexcept {
    if (is_flat()) return level_n;
    return level_n * factor(speed_mps) + viscous_n_s_per_m * speed_mps;
  }
  // RT-safe. s(|v|), the Stribeck factor alone.
  double factor(double speed_mps) const noexcept {
    if (sliding_ratio == 1.0) return 1.0;
    const double q = speed_mps / stribeck_speed_mps;
    return sliding_ratio + (1.0 - sliding_ratio) * std::exp(-q * q);
  }

  // The controller's keys.
  static param::Section<SpeedCurve> param_specs() {
    using S = SpeedCurve;
    return {
        param::number(&S::sliding_ratio, "sliding_ratio", "1", 1e-3, 1.0,
            "friction map: sliding friction at speed over the profile's level (Stribeck dip), r in s(v) = r + "
            "(1 - r) exp(-(v / v_s)^2); 1 = the paper's model (docs/friction-map.md)"),
        param::number(&S::stribeck_speed_mps, "stribeck_speed_mps", "m/s", 1e-6, 10.0,
            "friction map: the Stribeck speed v_s over which the profile's level falls to r of it"),
        param::number(&S::viscous_n_s_per_m, "viscous_n_s_per_m", "N s/m", 0.0, 1e6,
            "friction map: viscous friction b |v| added to the level (scaled by c^ with it); 0 = the paper's"),
    };
  }
};

}  // namespace tribo
