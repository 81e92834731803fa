#pragma once
// One axis of a plant, as a loop drives it: read its next sample, compute, write the command that answers it
// (ros2_control's read() -> update() -> write()). Two backends:
//   - plant::VirtualPlant (plant_sim/virtual_plant.hpp): the table emulator on a virtual clock, each command
//     arriving a fixed delay after its sample; deterministic and much faster than real time (tribo-sim, the tests,
//     `tribo calibrate --offline`);
//   - adapters::DdsPlant (adapters/dds_plant.hpp): the plant over DDS, a plant-sim or a drive bridge behind it
//     (`tribo calibrate`).
// What drives them (the offline twin's loop, the calibration's scans) sees only this interface.
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "tribo/common/profile.hpp"

namespace tribo {

struct PlantReading {
  std::uint64_t seq = 0;            // the plant's sample sequence number
  std::int64_t sample_time_ns = 0;  // when the plant sampled, ns
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;     // force applied over the interval that ends at this sample, N
  double true_friction_n = std::nan("");  // what a simulator knows the friction was, N; NaN for a real plant
  std::uint32_t fault_flags = 0;    // the plant's fault bits (idl/tribo.idl PLANT_FAULT_*)
  std::uint64_t commands_missed = 0;  // periods the plant applied no fresh command, so far
  bool latched = false;             // the plant holds zero force until an operator enable
  bool foreign_commands = false;    // the force applied came from another writer's commands than ours
};

class PlantInterface {
 public:
  virtual ~PlantInterface() = default;

  // The next sample. The virtual plant advances its clock by one period; the DDS plant waits up to timeout_s for
  // it. false: none came (the plant is silent, or the operator stopped the run); why_not() says which.
  virtual bool read(PlantReading& sample, double timeout_s) = 0;
  // The command answering the last sample read: force_n, and whether the axis is enabled (false: zero force).
  virtual void write(double force_n, bool enable) = 0;
  // Why the last read() returned false, in words that say what to do about it: a string literal, so that a scan
  // may keep it as its failure.
  virtual const char* why_not() const noexcept = 0;

  // The plant's true friction profile of this axis and its scale c, where the plant knows them (a simulator).
  virtual std::optional<std::pair<ProfileSet, double>> truth() = 0;
  // Tells the plant (and whoever listens to it) a profile measured on it.
  virtual void publish_measured(const ProfileSet& profile) = 0;
};

}  // namespace tribo
