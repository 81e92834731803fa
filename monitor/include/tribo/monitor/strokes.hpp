#pragma once
// How each stroke of a run ends (issue 17: presliding): from the arrival at the setpoint (the first sample within
// 1 % of the stroke of it, once the setpoint has stopped) to the next stroke, whether the table comes to rest and stays there, or hunts.
//   settle_s           from the arrival to the last sample faster than rest_speed_mps
//   dwell_reversals    velocity reversals (beyond rest_speed_mps) in the second half of that dwell: 0 at rest, a
//                      limit cycle keeps reversing
//   c_hat_drift        c^ at the end of the dwell / c^ at the arrival - 1 (what the dwell taught the observer)
//   end_error_m        x - x_d at the end of the stroke
//   overshoot_m        the furthest the table went past the setpoint in the stroke's direction once the setpoint
//                      stopped (0 if it never did): a machine's "no overshoot beyond 1 um"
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
  double overshoot_m = 0.0;
};

// Where the strokes of rows[b, e) start (after b): where the setpoint changes after it held still (a square
// wave's step, a move's first sample away from its dwell). A reference that never rests (sine, circle) has one.
std::vector<std::size_t> stroke_starts(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e);

// rows[b, e) of one axis; rest_speed_mps: slower than this is at rest (above the encoder's velocity quantum). The
// arrival is looked for from where the setpoint itself came to rest (a move's end; a step's first sample).
std::vector<StrokeEnd> stroke_ends(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e,
                                   double rest_speed_mps = 1e-3);

}  // namespace tribo::monitor
