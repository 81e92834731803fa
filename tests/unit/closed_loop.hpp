#pragma once
// The paper's loop as tribo-sim runs it (no delay unless given), for tests that need the whole loop: every sample's
// position, velocity, setpoint and friction, and the phase tracker's offset at the end.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tribo/params/params.hpp"
#include "tribo/monitor/strokes.hpp"
#include "tribo/sim/offline.hpp"

namespace tribo::test {

struct LoopSample {
  double t_s, x_m, v_mps, setpoint_m, friction_estimate_n, true_friction_n, command_n, c_hat;
};

struct LoopRun {
  std::vector<LoopSample> samples;
  double stroke_s = 2.0;
  double phase_offset_m = 0.0;  // the phase tracker's offset at the end
  struct Figures {
    double friction_error_moving_n;  // mean |F^ - F| while the measured velocity is not zero
    double tracking_rms_m;           // over the last reference cycle
  };
  Figures figures() const {
    double err = 0.0, sq = 0.0;
    int moving = 0, last = 0;
    const double t_last = samples.back().t_s - 2.0 * stroke_s;
    for (const LoopSample& s : samples) {
      if (s.v_mps != 0.0) {
        err += std::fabs(s.friction_estimate_n - s.true_friction_n);
        ++moving;
      }
      if (s.t_s > t_last) {
        sq += std::pow(s.x_m - s.setpoint_m, 2);
        ++last;
      }
    }
    return {err / moving, std::sqrt(sq / last)};
  }
  // The stroke ends (monitor/strokes.hpp) of the strokes that arrived: how many, how many of their dwells hunt
  // (velocity reversals in the second half), the mean reversals per dwell, the worst |c^ drift| over a dwell and the
  // worst |end error|.
  struct Ends {
    std::size_t strokes = 0, hunting = 0;
    double mean_reversals = 0.0, worst_drift = 0.0, worst_end_error_m = 0.0;
  };
  Ends ends() const {
    std::vector<monitor::RecordRow> rows(samples.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      rows[i].time_s = samples[i].t_s;
      rows[i].setpoint_m = samples[i].setpoint_m;
      rows[i].position_m = samples[i].x_m;
      rows[i].velocity_mps = samples[i].v_mps;
      rows[i].c_hat = samples[i].c_hat;
    }
    Ends e;
    for (const auto& se : monitor::stroke_ends(rows, 0, rows.size())) {
      if (!se.arrived) continue;
      ++e.strokes;
      e.mean_reversals += static_cast<double>(se.dwell_reversals);
      if (se.dwell_reversals > 0) ++e.hunting;
      if (std::isfinite(se.c_hat_drift)) e.worst_drift = std::max(e.worst_drift, std::fabs(se.c_hat_drift));
      e.worst_end_error_m = std::max(e.worst_end_error_m, std::fabs(se.end_error_m));
    }
    e.mean_reversals /= static_cast<double>(std::max<std::size_t>(e.strokes, 1));
    return e;
  }
  // Position error at the end of each stroke (the last sample before each setpoint change, and the last one).
  std::vector<double> stroke_end_errors() const {
    std::vector<double> e;
    for (std::size_t i = 1; i < samples.size(); ++i) {
      if (samples[i].setpoint_m != samples[i - 1].setpoint_m) e.push_back(samples[i - 1].x_m - samples[i - 1].setpoint_m);
    }
    e.push_back(samples.back().x_m - samples.back().setpoint_m);
    return e;
  }
};

// The offline twin's loop (sim/offline.hpp) on axis 0, each command arriving delay_s after its sample.
inline LoopRun closed_loop(const Params& p, const ProfileSet& truth, const ProfileSet& model, double delay_s = 0.0) {
  LoopRun run;
  run.stroke_s = 0.5 * p.reference.levels.period_s;
  run.samples.reserve(static_cast<std::size_t>(p.run.duration_s / p.rt.period_s) + 1);
  sim::run_offline(p, truth, model, delay_s, [&](const monitor::RecordRow& r, const control::AxisController& c) {
    if (r.axis != 0) return;
    run.samples.push_back({r.time_s, r.position_m, r.velocity_mps, r.setpoint_m, r.friction_estimate_n,
                           r.true_friction_n, r.command_n, r.c_hat});
    run.phase_offset_m = c.phase_offset_m();
  });
  return run;
}

}  // namespace tribo::test
