#include "tribo/monitor/strokes.hpp"

#include <cmath>
#include <limits>

namespace tribo::monitor {

std::vector<std::size_t> stroke_starts(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e) {
  std::vector<std::size_t> starts;
  for (std::size_t i = b + 1; i < e; ++i) {
    const bool moves = rows[i].setpoint_m != rows[i - 1].setpoint_m;
    const bool held = i < b + 2 || rows[i - 1].setpoint_m == rows[i - 2].setpoint_m;
    if (moves && held) starts.push_back(i);
  }
  return starts;
}

std::vector<StrokeEnd> stroke_ends(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e,
                                   double rest_speed_mps) {
  std::vector<std::size_t> starts{b};
  for (const std::size_t i : stroke_starts(rows, b, e)) starts.push_back(i);
  starts.push_back(e);
  // A velocity from an encoder's count differences lands on the rest speed itself (two counts a period), give or
  // take the rounding of the positions' difference (1.000000000002 mm/s): exactly the rest speed is at rest.
  rest_speed_mps *= 1.0 + 1e-9;
  std::vector<StrokeEnd> out;
  for (std::size_t k = 0; k + 1 < starts.size(); ++k) {
    const std::size_t s0 = starts[k], s1 = starts[k + 1];
    if (s1 <= s0) continue;
    StrokeEnd r;
    r.end_error_m = rows[s1 - 1].position_m - rows[s1 - 1].setpoint_m;
    std::size_t stopped = s0;  // where the setpoint came to rest
    for (std::size_t i = s0 + 1; i < s1; ++i) {
      if (rows[i].setpoint_m != rows[i - 1].setpoint_m) stopped = i;
    }
    const double from = s0 > b ? rows[s0 - 1].setpoint_m : rows[s0].position_m;
    const double band = 0.01 * std::fabs(rows[stopped].setpoint_m - from);
    const double direction = rows[stopped].setpoint_m > from ? 1.0 : (rows[stopped].setpoint_m < from ? -1.0 : 0.0);
    for (std::size_t i = stopped; i < s1; ++i) {
      r.overshoot_m = std::fmax(r.overshoot_m, direction * (rows[i].position_m - rows[i].setpoint_m));
    }
    std::size_t arrival = s1;
    for (std::size_t i = stopped; i < s1; ++i) {
      if (std::fabs(rows[i].position_m - rows[i].setpoint_m) <= band) {
        arrival = i;
        break;
      }
    }
    r.arrived = arrival < s1;
    if (r.arrived) {
      std::size_t last_motion = arrival;
      for (std::size_t i = arrival; i < s1; ++i) {
        if (std::fabs(rows[i].velocity_mps) > rest_speed_mps) last_motion = i;
      }
      r.settle_s = rows[last_motion].time_s - rows[arrival].time_s;
      int moving = 0;
      for (std::size_t i = (arrival + s1) / 2; i < s1; ++i) {
        const double v = rows[i].velocity_mps;
        const int d = v > rest_speed_mps ? 1 : (v < -rest_speed_mps ? -1 : 0);
        if (d != 0 && moving != 0 && d != moving) ++r.dwell_reversals;
        if (d != 0) moving = d;
      }
      const double c0 = rows[arrival].c_hat, c1 = rows[s1 - 1].c_hat;
      r.c_hat_drift = std::isfinite(c0) && std::isfinite(c1) && c0 != 0.0 ? c1 / c0 - 1.0
                                                                           : std::numeric_limits<double>::quiet_NaN();
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace tribo::monitor
