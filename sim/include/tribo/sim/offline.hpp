#pragma once
// The offline twin's loop: the control core and the table model on a virtual clock (plant::VirtualPlant, behind
// the plant interface), axis by axis each tick, in one process: tribo-sim, and every test that needs the whole
// loop. Deterministic and much faster than real time; its rows are the live record's (monitor/record.hpp).
#include <cmath>
#include <cstdint>
#include <vector>

#include "tribo/common/plant_interface.hpp"
#include "tribo/common/time.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/monitor/record.hpp"
#include "tribo/params/params.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/virtual_plant.hpp"

namespace tribo::sim {

// RT-safe if the plant's read() and write() are: one cycle of one axis, read -> step -> write. false: the plant
// gave no sample (nothing was written).
inline bool cycle(PlantInterface& plant, control::AxisController& controller, const control::Setpoint& setpoint,
                  PlantReading& sample, control::CycleInput& in, control::CycleOutput& out) noexcept {
  if (!plant.read(sample, 0.0)) return false;
  in.seq = sample.seq;
  in.sample_time_ns = sample.sample_time_ns;
  in.position_m = sample.position_m;
  in.velocity_mps = sample.velocity_mps;
  in.applied_force_n = sample.applied_force_n;
  in.setpoint_m = setpoint.position_m;
  in.setpoint_velocity_mps = setpoint.velocity_mps;
  in.setpoint_acceleration_mps2 = setpoint.acceleration_mps2;
  out = controller.step(in);
  plant.write(out.command_n, out.input_valid);
  return true;
}

// One run of one scheme on run.axes axes (one table each; the trajectory gives each axis its own reference: the
// circle's X and Y), each command arriving delay_s after its sample.
class OfflineLoop {
 public:
  // Setup: the controllers and the plants. Axis 0 takes the caller's profiles; each other axis its own, as the
  // plant-sim and the controller give it. Throws std::invalid_argument.
  OfflineLoop(const Params& params, const ProfileSet& truth, const ProfileSet& model, double delay_s)
      : axis_(params.controller.axis_config(params.rt.period_s)),
        reference_(params.reference),
        cycles_(static_cast<std::uint64_t>(std::llround(params.run.duration_s / params.rt.period_s))),
        period_ns_(s_to_ns(params.rt.period_s)) {
    const auto axes = static_cast<unsigned>(params.run.axes);
    controllers_.reserve(axes);
    plants_.reserve(axes);
    for (unsigned a = 0; a < axes; ++a) {
      controllers_.emplace_back(axis_, a == 0 ? model : (model.forward.empty() ? model : controller_profile(params, a)));
      plants_.emplace_back(plant::emulator_config_from(params.plant, params.rt.period_s, a), a == 0 ? truth : plant_profile(params.plant, a),
                           params.plant.initial_position_m, delay_s);
    }
  }

  // Runs every cycle of run.duration_s; each row goes to sink(row, controller of its axis). With a sink that does
  // not allocate, allocation-free. Returns the number of cycles.
  template <typename Sink>
  std::uint64_t run(Sink&& sink) {
    monitor::RecordRow row;
    row.scheme = control::scheme_name(axis_.scheme);
    PlantReading s;
    control::CycleInput in;
    control::CycleOutput out;
    for (std::uint64_t k = 1; k <= cycles_; ++k) {
      // The reference's time as the live session reckons it: the sample times' difference in ns, in s.
      const double t_ref_s = ns_to_s(static_cast<std::int64_t>(k - 1) * period_ns_);
      for (unsigned a = 0; a < plants_.size(); ++a) {
        cycle(plants_[a], controllers_[a], reference_.at(t_ref_s, a), s, in, out);
        row.time_s = t_ref_s;
        row.state_sample_time_ns = s.sample_time_ns;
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
        sink(row, controllers_[a]);
      }
    }
    return cycles_;
  }

  control::AxisController& controller(unsigned axis) { return controllers_.at(axis); }
  plant::VirtualPlant& plant(unsigned axis) { return plants_.at(axis); }

 private:
  control::AxisConfig axis_;
  control::Trajectory reference_;
  std::uint64_t cycles_;
  std::int64_t period_ns_;
  std::vector<control::AxisController> controllers_;
  std::vector<plant::VirtualPlant> plants_;
};

// One run, set up and run at once (tribo-sim's comparison, the tests).
template <typename Sink>
std::uint64_t run_offline(const Params& params, const ProfileSet& truth, const ProfileSet& model, double delay_s,
                          Sink&& sink) {
  OfflineLoop loop(params, truth, model, delay_s);
  return loop.run(sink);
}

}  // namespace tribo::sim
