#pragma once
// The paper's loop on the plant emulator, as tribo-sim runs it (no delay unless given), for tests that need the
// whole loop: every sample's position, velocity, setpoint and friction, and the controller at the end.
#include <cmath>
#include <cstdint>
#include <vector>

#include "tribo/common/params.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/control/config.hpp"
#include "tribo/plant/config.hpp"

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

inline LoopRun closed_loop(const Params& p, const ProfileSet& truth, const ProfileSet& model, double delay_s = 0.0) {
  control::AxisController c(control::axis_config_from(p), model);
  const control::Trajectory ref = control::reference_from(p);
  plant::PlantEmulator emu(plant::emulator_config_from(p), truth, p.plant.initial_position_m, 0);
  const auto period_ns = static_cast<std::int64_t>(std::llround(p.rt.period_s * 1e9));
  const auto delay_ns = static_cast<std::int64_t>(std::llround(delay_s * 1e9));
  const int cycles = static_cast<int>(p.run.duration_s / p.rt.period_s);
  LoopRun run;
  run.stroke_s = 0.5 * p.reference.period_s;
  run.samples.reserve(static_cast<std::size_t>(cycles));
  for (int k = 1; k <= cycles; ++k) {
    const std::int64_t t_ns = k * period_ns;
    const plant::PlantSample s = emu.sample(t_ns);
    const double t_s = (k - 1) * p.rt.period_s;
    const control::Setpoint sp = ref.at(t_s, 0);
    control::CycleInput in{s.seq,          s.sample_time_ns, s.position_m,     s.velocity_mps, s.applied_force_n,
                           sp.position_m, sp.velocity_mps,  sp.acceleration_mps2};
    const control::CycleOutput out = c.step(in);
    emu.command(plant::CommandEvent{t_ns + delay_ns, static_cast<std::uint64_t>(k), s.seq, out.command_n,
                                    out.input_valid});
    run.samples.push_back({t_s, s.position_m, s.velocity_mps, in.setpoint_m, out.friction_estimate_n,
                           s.true_friction_n, out.command_n, out.c_hat});
  }
  run.phase_offset_m = c.phase_offset_m();
  return run;
}

}  // namespace tribo::test
