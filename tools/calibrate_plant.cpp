#include "tools/calibrate_plant.hpp"

#include "tribo/adapters/dds_plant.hpp"
#include "tribo/dds/node.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/virtual_plant.hpp"

namespace tribo::calibrate_tool {

CalibrationPlant::CalibrationPlant(const Params& params, const Options& o)
    : live_(!o.offline),
      rt_{params.rt.controller_priority, params.rt.controller_cpu, true, true, params.rt.memory_lock == MemoryLock::all} {
  const auto axis = static_cast<unsigned>(o.axis);
  if (!live_) {
    // The command 100 us after its sample, about what it takes over DDS here.
    plant_ = std::make_unique<plant::VirtualPlant>(plant::emulator_config_from(params.plant, params.rt.period_s, axis),
                                                   plant_profile(params.plant, axis), params.plant.initial_position_m,
                                                   100e-6);
    return;
  }
  outcome_ = apply_realtime(rt_);
  make_thread_normal();  // this thread prints and writes files
  adapters::DdsPlantConfig c;
  c.domain_id = params.run.domain_id;
  c.network = params.run.network;
  c.qos_file = o.qos;
  c.name = "tribo-calibrate";
  c.security = dds::Security{o.secure_dir, "calibrate", ""};
  c.machine = static_cast<std::uint32_t>(params.run.machine);
  c.axis = axis;
  plant_ = std::make_unique<adapters::DdsPlant>(c);
}

CalibrationPlant::~CalibrationPlant() {
  if (live_) demote_threads();
}

void CalibrationPlant::promote_cycle_thread() {
  if (!live_) return;
  promote_threads(rt_, outcome_);
  if (!logged_) dds::log_realtime_outcome(outcome_, rt_);
  logged_ = true;
}

}  // namespace tribo::calibrate_tool
