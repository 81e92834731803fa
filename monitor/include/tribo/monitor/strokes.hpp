#pragma once
// How each stroke of a run ends (issue 17: presliding): from the arrival at the setpoint (the first sample within
// 1 % of the stroke of it) to the next setpoint change, whether the table comes to rest and stays there, or hunts.
//   settle_s           from the arrival to the last sample faster than rest_speed_mps
//   dwell_reversals    velocity reversals (beyond rest_speed_mps) in the second half of that dwell: 0 at rest, a
//                      limit cycle keeps reversing
//   c_hat_drift        c^ at the end of the dwell / c^ at the arrival - 1 (what the dwell taught the observer)
//   end_error_m        x - x_d at the end of the stroke
// Pure: the record in, numbers out.
#include <cstddef>
#include <vector>

#include "tribo/monitor/record.hpp"

namespace tribo::monitor {

struct StrokeEnd {
  bool arrived = false;
  double settle_s = 0.0;
  std::size_t dwell_reversals = 0;
  double c_hat_drift = 0.0;  // NaN when c^ is not estimated (scheme none) or was 0 at the arrival
  double end_error_m = 0.0;
};

// rows[b, e) of one axis; rest_speed_mps: slower than this is at rest (above the encoder's velocity quantum).
std::vector<StrokeEnd> stroke_ends(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e,
                                   double rest_speed_mps = 1e-3);

}  // namespace tribo::monitor
