#include "tribo/sim/offline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tribo/plant/config.hpp"

namespace tribo::sim {

OfflineLoop::OfflineLoop(const Params& params, const ProfileSet& truth, const ProfileSet& model, double delay_s,
                         std::vector<OfflineEvent> events)
    : ticks_(static_cast<std::uint64_t>(std::llround(params.run.duration_s / params.rt.period_s)) +
             static_cast<std::uint64_t>(params.controller.supervisor.consistent_samples - 1)),
      loss_periods_(static_cast<std::uint32_t>(params.controller.supervisor.loss_periods)),
      events_(std::move(events)) {
  std::stable_sort(events_.begin(), events_.end(),
                   [](const OfflineEvent& a, const OfflineEvent& b) { return a.tick < b.tick; });
  const auto axes = static_cast<unsigned>(params.run.axes);
  const double period_s = params.rt.period_s;
  const control::AxisConfig core = params.controller.axis_config(period_s);
  const control::SupervisorConfig supervision = params.controller.supervisor_config(period_s);
  sessions_.reserve(axes);
  plants_.reserve(axes);
  for (unsigned a = 0; a < axes; ++a) {
    const ProfileSet& axis_model = a == 0 || model.forward.empty() ? model : controller_profile(params, a);
    sessions_.emplace_back(a, core, axis_model, supervision, params.controller.envelope, params.reference,
                           params.controller.session);
    sessions_.back().set_own_id(kTwinControllerId);
    plants_.emplace_back(plant::emulator_config_from(params.plant, period_s, a),
                         a == 0 ? truth : plant_profile(params.plant, a), params.plant.initial_position_m, delay_s);
  }
  lost_.assign(axes, 0);
  written_.assign(axes, 0);
  table_m_.assign(axes, params.plant.initial_position_m);
  table_v_.assign(axes, 0.0);
}

// RT-safe.
void OfflineLoop::apply(const OfflineEvent& e) noexcept {
  for (unsigned a = 0; a < plants_.size(); ++a) {
    switch (e.kind) {
      case OfflineEvent::Kind::enable: sessions_[a].enable(); break;
      case OfflineEvent::Kind::disable: sessions_[a].disable(); break;
      case OfflineEvent::Kind::plant_gap:
        plants_[a].skip(e.periods);
        // The controller's watchdog watches a driven axis: silent for loss_periods, the plant is lost.
        if (e.periods >= loss_periods_ && sessions_[a].supervisor().state() == control::LinkState::active) {
          lost_[a] = 1;
        }
        break;
    }
  }
}

// RT-safe.
const control::SessionStep& OfflineLoop::cycle(unsigned a) noexcept {
  control::AxisSession& session = sessions_[a];
  plant::VirtualPlant& plant = plants_[a];
  if (lost_[a] != 0) {
    session.on_loss();
    lost_[a] = 0;
  }
  plant.read(sample_, 0.0);
  table_m_[a] = plant.emulator().table().table_position_m();
  table_v_[a] = plant.emulator().table().table_velocity_mps();
  control::SessionSample s;
  s.source = kTwinPlantId;
  s.seq = sample_.seq;
  s.sample_time_ns = sample_.sample_time_ns;
  s.arrival_ns = sample_.sample_time_ns;  // the plant's clock is the loop's only clock, as in lockstep
  s.position_m = sample_.position_m;
  s.velocity_mps = sample_.velocity_mps;
  s.applied_force_n = sample_.applied_force_n;
  s.command_source = written_[a] != 0 ? kTwinControllerId : 0;
  s.true_friction_n = sample_.true_friction_n;
  s.true_position_m = table_m_[a];
  s.commands_missed = sample_.commands_missed;
  s.plant_fault_flags = sample_.fault_flags;
  step_ = session.step(s);
  plant.write(step_.out.command_n, step_.enable);
  written_[a] = 1;
  return step_;
}

}  // namespace tribo::sim
