#include "tribo/control/plant_supervisor.hpp"

#include <utility>

namespace tribo::control {

// RT-safe.
PlantSupervisor::Decision PlantSupervisor::on_sample(std::uint64_t source, std::uint64_t seq,
                                                     std::int64_t sample_time_ns, std::int64_t arrival_ns) noexcept {
  const auto limit_ns = static_cast<std::int64_t>(config_.loss_periods * config_.period_s * 1e9);
  // After a transient loss of the plant driven before (plant_loss = resume), its next sample in sequence resumes.
  const bool advanced = have_last_ && source == last_source_ && seq > last_seq_;
  const bool consistent = have_last_ && source == last_source_ && seq == last_seq_ + 1 &&
                          sample_time_ns > last_sample_ns_ && sample_time_ns - last_sample_ns_ < limit_ns &&
                          arrival_ns - last_arrival_ns_ < limit_ns;
  run_ = consistent ? run_ + 1 : 1;
  have_last_ = true;
  last_source_ = source;
  last_seq_ = seq;
  last_sample_ns_ = sample_time_ns;
  last_arrival_ns_ = arrival_ns;

  Decision d;
  d.new_plant = driven_ever_ && source != driven_source_;
  switch (state_) {
    case LinkState::active:
      if (d.new_plant) {
        fault(kFaultPlantChanged);
      } else if (!consistent && config_.resume_same_plant() && advanced) {
        faults_ |= kFaultPlantGap;  // a jump of the same plant: noted, driven on (the core re-primes on a gap)
        d.drive = true;
      } else if (!consistent) {
        fault(kFaultPlantGap);
      } else {
        d.drive = true;
      }
      break;
    case LinkState::waiting:
      if (d.new_plant) {
        fault(kFaultPlantChanged);  // another plant is never taken without an operator
      } else if (!operator_hold_ && (ready() || (driven_ever_ && advanced))) {
        state_ = LinkState::active;
        d.drive = d.started = true;
      }
      break;
    case LinkState::latched: break;
  }
  if (d.drive) {
    driven_source_ = source;
    driven_ever_ = true;
  }
  return d;
}

// RT-safe.
EnableResult PlantSupervisor::enable(bool inside_envelope) noexcept {
  if (state_ == LinkState::active) return EnableResult::already_active;
  if (!ready()) return EnableResult::not_ready;
  if (!inside_envelope) return EnableResult::outside_envelope;
  // The operator accepts whichever plant is writing now: the next consistent sample is driven.
  state_ = LinkState::waiting;
  operator_hold_ = false;
  faults_ = 0;
  driven_ever_ = false;
  return EnableResult::enabled;
}

// RT-safe.
void PlantSupervisor::fault(std::uint32_t why) noexcept {
  if (why == kFaultPlantLost || why == kFaultPlantGap) run_ = 0;
  if (state_ == LinkState::waiting && !driven_ever_ && why != kFaultPlantChanged && why != kFaultOperator) {
    return;  // nothing driven yet: a loss before the first plant is not a fault
  }
  faults_ |= why;
  const bool transient = why == kFaultPlantLost || why == kFaultPlantGap;
  if (state_ != LinkState::latched && transient && config_.resume_same_plant()) {
    state_ = LinkState::waiting;  // the same writer is driven again once consistent
    return;
  }
  state_ = LinkState::latched;
  operator_hold_ = true;
}

}  // namespace tribo::control
