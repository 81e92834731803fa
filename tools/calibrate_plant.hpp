#pragma once
// The plant a calibration runs against, behind the plant interface: the emulator on a virtual clock (--offline)
// or the plant over DDS, with the real-time set-up the live cycle needs. The only part of `tribo calibrate` that
// knows the backends.
#include <memory>

#include "tools/calibrate.hpp"
#include "tribo/params/params.hpp"
#include "tribo/common/plant_interface.hpp"
#include "tribo/common/rt.hpp"

namespace tribo::calibrate_tool {

class CalibrationPlant {
 public:
  // Setup: offline, the emulator of options.axis at plant.initial_position_m; live, memory locked and the DDS
  // plant (the caller's thread stays SCHED_OTHER: it prints and writes files). Throws with what to fix.
  CalibrationPlant(const Params& params, const Options& options);
  ~CalibrationPlant();
  CalibrationPlant(const CalibrationPlant&) = delete;
  CalibrationPlant& operator=(const CalibrationPlant&) = delete;

  PlantInterface& plant() { return *plant_; }
  bool live() const { return live_; }
  // Called first by the cycle thread: SCHED_FIFO for it and the middleware's threads (live only).
  void promote_cycle_thread();

 private:
  bool live_;
  RtRequest rt_;
  RtOutcome outcome_;
  bool logged_ = false;
  std::unique_ptr<PlantInterface> plant_;
};

}  // namespace tribo::calibrate_tool
