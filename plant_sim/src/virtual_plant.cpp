#include "tribo/plant/virtual_plant.hpp"

#include <cmath>
#include <stdexcept>

#include "tribo/common/time.hpp"

namespace tribo::plant {

VirtualPlant::VirtualPlant(const EmulatorConfig& config, const ProfileSet& truth, double x0_m, double delay_s)
    : emulator_(config, truth, x0_m, 0),
      period_ns_(s_to_ns(config.period_s)),
      delay_ns_(s_to_ns(delay_s)) {
  if (!(period_ns_ > 0)) throw std::invalid_argument("virtual plant: the period must be > 0 s");
  // A command must arrive before the sample after the next is taken (the emulator runs forward only).
  if (!(delay_ns_ >= 0 && delay_ns_ <= period_ns_)) {
    throw std::invalid_argument("virtual plant: the command delay must be within [0, one period]");
  }
}

// RT-safe.
bool VirtualPlant::read(PlantReading& s, double) noexcept {
  clock_ns_ += period_ns_;
  last_ = emulator_.sample(clock_ns_);
  s.seq = last_.seq;
  s.sample_time_ns = last_.sample_time_ns;
  s.position_m = last_.position_m;
  s.velocity_mps = last_.velocity_mps;
  s.applied_force_n = last_.applied_force_n;
  s.true_friction_n = last_.true_friction_n;
  s.fault_flags = last_.fault_flags;
  s.commands_missed = last_.commands_missed;
  s.latched = emulator_.latched();
  s.foreign_commands = false;  // nobody else writes to it
  return true;
}

// RT-safe.
void VirtualPlant::skip(std::uint32_t periods) noexcept {
  for (std::uint32_t i = 0; i < periods; ++i) {
    clock_ns_ += period_ns_;
    last_ = emulator_.sample(clock_ns_);
  }
}

// RT-safe.
void VirtualPlant::write(double force_n, bool enable) noexcept {
  emulator_.command(guard::CommandEvent{last_.sample_time_ns + delay_ns_, ++command_seq_, last_.seq, force_n, enable});
}

std::optional<std::pair<ProfileSet, double>> VirtualPlant::truth() {
  return std::make_pair(emulator_.table().profile(), emulator_.table().params().c);
}

}  // namespace tribo::plant
