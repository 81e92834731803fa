#pragma once
// The offline twin's loop: the control core and the table model on a virtual clock, axis by axis each tick, in
// one process (tribo-sim, and the tests that pin what it shows). Deterministic and much faster than real time;
// its rows are the live record's (monitor/record.hpp).
#include <cmath>
#include <cstdint>
#include <vector>

#include "tribo/common/params.hpp"
#include "tribo/control/config.hpp"
#include "tribo/monitor/record.hpp"
#include "tribo/plant/config.hpp"

namespace tribo::sim {

// One run of one scheme on run.axes axes (one table each; the trajectory gives each axis its own
// reference: the circle's X and Y); each row goes to `sink` with the axis' controller. Returns the number of cycles.
template <typename Sink>
std::uint64_t run_offline(const Params& params, const ProfileSet& truth, const ProfileSet& model, double delay_s,
                          Sink&& sink) {
  const control::AxisConfig axis = control::axis_config_from(params);
  const control::Trajectory reference = control::reference_from(params);
  const auto axes = static_cast<unsigned>(params.run.axes);
  std::vector<control::AxisController> controllers;
  std::vector<plant::PlantEmulator> emus;
  controllers.reserve(axes);
  emus.reserve(axes);
  for (unsigned a = 0; a < axes; ++a) {
    // Axis 0 takes the caller's profiles; each other axis its own, as the plant-sim and the controller give it.
    controllers.emplace_back(axis, a == 0 ? model : (model.forward.empty() ? model : controller_profile(params, a)));
    emus.emplace_back(plant::emulator_config_from(params, a), a == 0 ? truth : plant_profile(params.plant, a),
                      params.plant.initial_position_m, 0);
  }

  const auto period_ns = static_cast<std::int64_t>(std::llround(params.rt.period_s * 1e9));
  const auto delay_ns = static_cast<std::int64_t>(std::llround(delay_s * 1e9));
  const auto cycles = static_cast<std::uint64_t>(std::llround(params.run.duration_s / params.rt.period_s));
  monitor::RecordRow row;
  row.scheme = control::scheme_name(axis.scheme);
  for (std::uint64_t k = 1; k <= cycles; ++k) {
    const std::int64_t t_ns = static_cast<std::int64_t>(k) * period_ns;
    const double t_ref_s = static_cast<double>(t_ns - period_ns) * 1e-9;
    for (unsigned a = 0; a < axes; ++a) {
      const plant::PlantSample s = emus[a].sample(t_ns);
      const control::Setpoint sp = reference.at(t_ref_s, a);
      control::CycleInput in;
      in.seq = s.seq;
      in.sample_time_ns = s.sample_time_ns;
      in.position_m = s.position_m;
      in.velocity_mps = s.velocity_mps;
      in.applied_force_n = s.applied_force_n;
      in.setpoint_m = sp.position_m;
      in.setpoint_velocity_mps = sp.velocity_mps;
      in.setpoint_acceleration_mps2 = sp.acceleration_mps2;
      const control::CycleOutput out = controllers[a].step(in);
      emus[a].command(plant::CommandEvent{t_ns + delay_ns, k, s.seq, out.command_n, out.input_valid});

      row.time_s = t_ref_s;
      row.state_sample_time_ns = t_ns;
      row.axis = a;
      row.status_seq = k;
      row.state_seq = s.seq;
      row.setpoint_m = in.setpoint_m;
      row.position_m = s.position_m;
      row.velocity_mps = s.velocity_mps;
      row.error_m = s.position_m - in.setpoint_m;
      row.pd_force_n = out.pd_force_n;
      row.friction_estimate_n = out.friction_estimate_n;
      row.command_n = out.command_n;
      row.c_hat = out.c_hat;
      row.applied_force_n = s.applied_force_n;
      row.true_friction_n = s.true_friction_n;
      row.saturated = out.saturated;
      row.input_valid = out.input_valid;
      row.plant_commands_missed = s.commands_missed;
      row.plant_fault_flags = s.fault_flags;
      sink(row, controllers[a]);
    }
  }
  return cycles;
}

}  // namespace tribo::sim
