#include "tribo/guard/command_guard.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tribo::guard {

CommandGuard::CommandGuard(const GuardConfig& config) : config_(config) {
  if (config.watchdog_periods < 1) throw std::invalid_argument("plant: watchdog needs at least one period");
  if (!(config.force_limit_n > 0.0)) throw std::invalid_argument("plant: force limit must be > 0");
}

// RT-safe.
void CommandGuard::clear_fault(std::uint64_t next_seq) noexcept {
  flags_ &= ~(kFaultLatched | kFaultNonFinite | kFaultOutOfRange | kFaultSequence | kFaultCommandRejected |
              kFaultCommandStale | kFaultDrive | kFaultOverspeed | kFaultStranger);
  // Fresh again from the next sample: a stream that does not resume within the watchdog latches anew.
  fresh_from_seq_ = next_seq;
}

// RT-safe.
void CommandGuard::command(const CommandEvent& ev, std::uint64_t next_seq) noexcept {
  // A writer discovery has not described yet: as if its command had not come (the watchdog counts on). A
  // controller's first commands can come a moment before its discovery has been read.
  if (ev.trust == WriterTrust::unknown) {
    ++unannounced_;
    return;
  }
  // A stranger (no controller of this machine announced itself on this writer): never obeyed, and the plant
  // holds zero force until an operator's enable, whoever writes next (a stranger that outranks the controller's
  // ownership strength keeps the controller's commands from arriving at all).
  if (ev.trust == WriterTrust::stranger) {
    force_n_ = 0.0;
    flags_ |= kFaultCommandRejected | kFaultStranger | kFaultLatched;
    ++rejected_;
    refused_source_ = ev.source;
    return;
  }
  // A new writer (a restarted or replacement controller) starts its own sequence.
  const bool in_sequence = !ever_commanded_ || ev.source != last_source_ || ev.seq > last_command_seq_;
  const bool answers_known_state = ev.answers_seq < next_seq;
  std::uint32_t reason = 0;
  if (!std::isfinite(ev.force_n)) reason |= kFaultNonFinite;
  if (std::isfinite(ev.force_n) && std::fabs(ev.force_n) > config_.force_limit_n) reason |= kFaultOutOfRange;
  if (!in_sequence || !answers_known_state) reason |= kFaultSequence;
  if (reason != 0) {
    force_n_ = 0.0;  // safe action; the watchdog is not refreshed by a bad command
    flags_ |= kFaultCommandRejected | reason;
    if (config_.latch_faults) flags_ |= kFaultLatched;
    ++rejected_;
    refused_source_ = ev.source;
    return;
  }
  ever_commanded_ = true;
  last_command_seq_ = ev.seq;
  last_source_ = ev.source;
  answered_seq_ = std::max(answered_seq_, ev.answers_seq);
  const Published& p = published_ns_[ev.answers_seq % published_ns_.size()];
  latency_ns_ = p.seq == ev.answers_seq ? ev.arrival_ns - p.t_ns : -1;
  if (flags_ & kFaultLatched) {
    force_n_ = 0.0;  // tracked but not applied: the latch holds zero force until clear_fault()
    return;
  }
  flags_ &= ~(kFaultCommandStale | kFaultCommandRejected | kFaultDisabled);
  if (ev.enable) {
    force_n_ = ev.force_n;
  } else {
    force_n_ = 0.0;
    flags_ |= kFaultDisabled;
  }
}

// RT-safe.
void CommandGuard::on_sample(std::uint64_t seq) noexcept {
  // Watchdog, counted in the plant's own samples (so that an overrun of the plant's clock, during which it
  // published nothing to answer, is not blamed on the command stream): stale once the newest valid command
  // answers a state watchdog_periods samples old. The force is zero from this sample's instant: within
  // watchdog_periods periods of the last command's arrival, which came after the state it answers.
  const std::uint64_t fresh_from = std::max(ever_commanded_ ? answered_seq_ : 0, fresh_from_seq_);
  if (ever_commanded_ && fresh_from + static_cast<std::uint64_t>(config_.watchdog_periods) <= seq) {
    force_n_ = 0.0;
    flags_ |= kFaultCommandStale;
    if (config_.latch_faults) flags_ |= kFaultLatched;
  }
  // The command answering the previous sample should have arrived by now.
  if (ever_commanded_ && seq >= 1 && answered_seq_ + 1 < seq) ++missed_;
}

}  // namespace tribo::guard
