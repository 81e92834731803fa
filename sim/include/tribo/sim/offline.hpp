#pragma once
// The offline twin's loop: the controller's sessions (control/axis_session.hpp: the supervisor, the envelope, the
// core) and the table model on a virtual clock (plant::VirtualPlant, behind the plant interface), axis by axis each
// tick, in one process: tribo-sim, and every test that needs the whole loop. Deterministic and much faster than
// real time. Its rows are the live record's: the session's status row of each axis under the tick's, the timing
// and resources "not measured". As live, the session starts after the supervisor's consistent samples, trips on
// the envelope, latches when the plant's samples jump (plant_gap) and drives again after an operator's enable.
#include <cstdint>
#include <vector>

#include "tribo/common/plant_interface.hpp"
#include "tribo/common/status_row.hpp"
#include "tribo/common/time.hpp"
#include "tribo/control/axis_session.hpp"
#include "tribo/monitor/record.hpp"
#include "tribo/params/params.hpp"
#include "tribo/plant/virtual_plant.hpp"

namespace tribo::sim {

// The writer ids of the twin (live: hashes of the DDS writers' GUIDs).
inline constexpr std::uint64_t kTwinPlantId = 1;
inline constexpr std::uint64_t kTwinControllerId = 2;

// What happens to the loop before a tick's samples are read, besides the cycle.
struct OfflineEvent {
  enum class Kind {
    enable,     // tribo enable controller (every axis)
    disable,    // tribo disable controller
    plant_gap,  // the plant's next `periods` samples are lost (live: a stalled plant or network)
  };
  std::uint64_t tick = 0;
  Kind kind = Kind::enable;
  std::uint32_t periods = 0;  // plant_gap
};

// One run of one scheme on run.axes axes (one table each; the trajectory gives each axis its own reference: the
// circle's X and Y), each command arriving delay_s after its sample. Offline, run.duration_s is the time the loop
// may drive: the run lasts the session's start-up (controller.consistent_samples - 1 samples at rest) longer.
class OfflineLoop {
 public:
  // Setup: the sessions and the plants. Axis 0 takes the caller's profiles; each other axis its own, as the
  // plant-sim and the controller give it. Throws std::invalid_argument.
  OfflineLoop(const Params& params, const ProfileSet& truth, const ProfileSet& model, double delay_s,
              std::vector<OfflineEvent> events = {});

  // Runs every tick; each row goes to sink(row, core of its axis). With a sink that does not allocate,
  // allocation-free. Returns the number of ticks.
  template <typename Sink>
  std::uint64_t run(Sink&& sink) {
    monitor::RecordRow row;
    row.controller_id = kTwinControllerId;
    std::size_t next_event = 0;
    for (std::uint64_t k = 1; k <= ticks_; ++k) {
      for (; next_event < events_.size() && events_[next_event].tick <= k; ++next_event) apply(events_[next_event]);
      row.seq = k;
      for (unsigned a = 0; a < plants_.size(); ++a) {
        const control::SessionStep& r = cycle(a);
        row.state_seq = r.in.seq;
        row.state_sample_time_ns = r.in.sample_time_ns;
        if (k == 1 && a == 0) t0_ns_ = r.in.sample_time_ns;
        static_cast<AxisRow&>(row) = r.row;
        row.time_s = ns_to_s(row.state_sample_time_ns - t0_ns_);
        sink(static_cast<const monitor::RecordRow&>(row), sessions_[a].core());
      }
    }
    return ticks_;
  }

  control::AxisSession& session(unsigned axis) { return sessions_.at(axis); }
  control::AxisController& controller(unsigned axis) { return sessions_.at(axis).core(); }
  plant::VirtualPlant& plant(unsigned axis) { return plants_.at(axis); }
  // Where the table itself was at the last sample of `axis` (not the encoder's reading of it): what a ballbar on
  // the table measures. The same as the true position the encoder reads unless the axis is two masses read at the
  // motor, whose screw winds up between the encoder and the table.
  double table_position_m(unsigned axis) const { return table_m_.at(axis); }
  // ... and its own velocity then (the encoder's reading differences two positions of the motor).
  double table_velocity_mps(unsigned axis) const { return table_v_.at(axis); }

 private:
  // RT-safe: one cycle of one axis, read -> session -> write.
  const control::SessionStep& cycle(unsigned axis) noexcept;
  // RT-safe.
  void apply(const OfflineEvent& e) noexcept;

  std::uint64_t ticks_;
  std::uint32_t loss_periods_;
  std::vector<OfflineEvent> events_;  // by tick
  std::vector<control::AxisSession> sessions_;
  std::vector<plant::VirtualPlant> plants_;
  std::vector<std::uint8_t> lost_;     // the controller's watchdog saw the plant of this axis silent
  std::vector<std::uint8_t> written_;  // the plant has a command of this controller
  std::vector<double> table_m_;        // the table's own position at the last sample, per axis
  std::vector<double> table_v_;        // ... and its velocity
  PlantReading sample_;
  control::SessionStep step_;
  std::int64_t t0_ns_ = 0;
};

// One run, set up and run at once (tribo-sim's comparison, the tests).
template <typename Sink>
std::uint64_t run_offline(const Params& params, const ProfileSet& truth, const ProfileSet& model, double delay_s,
                          Sink&& sink) {
  OfflineLoop loop(params, truth, model, delay_s);
  return loop.run(sink);
}

}  // namespace tribo::sim
