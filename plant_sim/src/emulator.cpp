#include "tribo/plant/emulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tribo::plant {

PlantEmulator::PlantEmulator(const EmulatorConfig& config, const ProfileSet& truth, double x0_m, std::int64_t t0_ns)
    : config_(config),
      table_(config.table, truth, x0_m),
      t_ns_(t0_ns),
      last_sample_ns_(t0_ns) {
  if (!(config.period_s > 0.0)) throw std::invalid_argument("plant: period must be > 0");
  if (config.watchdog_periods < 1) throw std::invalid_argument("plant: watchdog needs at least one period");
  if (!(config.force_limit_n > 0.0)) throw std::invalid_argument("plant: force limit must be > 0");
}

// RT-safe.
void PlantEmulator::advance_to(std::int64_t t_ns) noexcept {
  if (t_ns <= t_ns_) return;
  const double dt_s = static_cast<double>(t_ns - t_ns_) * 1e-9;
  table_.advance(dt_s, force_n_);
  impulse_n_s_ += force_n_ * dt_s;
  t_ns_ = t_ns;
}

// RT-safe.
void PlantEmulator::clear_fault(std::int64_t t_ns) noexcept {
  advance_to(std::max(t_ns, t_ns_));
  flags_ &= ~(kFaultLatched | kFaultNonFinite | kFaultOutOfRange | kFaultSequence | kFaultCommandRejected |
              kFaultCommandStale);
  // Fresh again from the next sample: a stream that does not resume within the watchdog latches anew.
  fresh_from_seq_ = next_seq_;
}

// RT-safe.
void PlantEmulator::command(const CommandEvent& ev) noexcept {
  advance_to(std::max(ev.arrival_ns, t_ns_));
  // A new writer (a restarted or replacement controller) starts its own sequence.
  const bool in_sequence = !ever_commanded_ || ev.source != last_source_ || ev.seq > last_command_seq_;
  const bool answers_known_state = ev.answers_seq < next_seq_;
  std::uint32_t reason = 0;
  if (!std::isfinite(ev.force_n)) reason |= kFaultNonFinite;
  if (std::isfinite(ev.force_n) && std::fabs(ev.force_n) > config_.force_limit_n) reason |= kFaultOutOfRange;
  if (!in_sequence || !answers_known_state) reason |= kFaultSequence;
  if (reason != 0) {
    force_n_ = 0.0;  // safe action; the watchdog is not refreshed by a bad command
    flags_ |= kFaultCommandRejected | reason;
    if (config_.latch_faults) flags_ |= kFaultLatched;
    ++rejected_;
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
PlantSample PlantEmulator::sample(std::int64_t t_ns) noexcept {
  advance_to(t_ns);
  PlantSample s;
  s.seq = next_seq_++;
  // Watchdog, counted in the plant's own samples (so that an overrun of the plant's clock, during which it
  // published nothing to answer, is not blamed on the command stream): stale once the newest valid command
  // answers a state watchdog_periods samples old. The force is zero from this sample's instant: within
  // watchdog_periods periods of the last command's arrival, which came after the state it answers.
  const std::uint64_t fresh_from = std::max(ever_commanded_ ? answered_seq_ : 0, fresh_from_seq_);
  if (ever_commanded_ && fresh_from + static_cast<std::uint64_t>(config_.watchdog_periods) <= s.seq) {
    force_n_ = 0.0;
    flags_ |= kFaultCommandStale;
    if (config_.latch_faults) flags_ |= kFaultLatched;
  }
  s.sample_time_ns = t_ns;
  s.position_m = table_.position_m();
  s.velocity_mps = table_.velocity_mps();
  const double span_s = static_cast<double>(t_ns - last_sample_ns_) * 1e-9;
  s.applied_force_n = span_s > 0.0 ? impulse_n_s_ / span_s : force_n_;
  s.true_friction_n = table_.friction_force_n(force_n_);
  // The command answering the previous sample should have arrived by now.
  if (ever_commanded_ && s.seq >= 1 && answered_seq_ + 1 < s.seq) ++missed_;
  s.fault_flags = flags_;
  s.answered_seq = answered_seq_;
  s.command_latency_ns = latency_ns_;
  s.commands_missed = missed_;
  s.commands_rejected = rejected_;
  impulse_n_s_ = 0.0;
  last_sample_ns_ = t_ns;
  return s;
}

}  // namespace tribo::plant
