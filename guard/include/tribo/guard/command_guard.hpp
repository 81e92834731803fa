#pragma once
// What stands between the command stream and the motor, for every plant (tribo-plant-sim, tribo-drive-bridge):
// each command is validated (from a writer that announced itself as a controller of this machine, finite, within
// the force limit, in sequence per writer, answering a state already sampled) and a watchdog zeroes the force when no fresh valid command has arrived for `watchdog_periods`
// samples. With latch_faults, a stale or bad stream latches zero force until clear_fault(). Reasons are kept in
// the fault bits (mirrored in the IDL as PLANT_FAULT_*).
//
// The caller owns time: command() for each command in arrival order, on_sample() once per state it samples
// (sequence 0, 1, 2, ...). Pure and allocation-free.
#include <array>
#include <cstdint>

#include "tribo/common/vocabulary.hpp"

namespace tribo::guard {

inline constexpr std::uint32_t kFaultCommandStale = 1;
inline constexpr std::uint32_t kFaultCommandRejected = 2;
inline constexpr std::uint32_t kFaultDisabled = 4;
inline constexpr std::uint32_t kFaultLatched = 8;        // zero force until clear_fault(), whatever arrives
inline constexpr std::uint32_t kFaultNonFinite = 16;     // reason: a command was NaN or infinite
inline constexpr std::uint32_t kFaultOutOfRange = 32;    // reason: a command exceeded the force limit
inline constexpr std::uint32_t kFaultSequence = 64;      // reason: a command's sequence regressed or answered the future
inline constexpr std::uint32_t kFaultDrive = 128;        // reason: the drive faulted or left operation enabled (bridge)
inline constexpr std::uint32_t kFaultOverspeed = 256;    // reason: the table moved faster than its overspeed trip
inline constexpr std::uint32_t kFaultStranger = 512;     // reason: a writer that is no controller of this machine

struct GuardConfig {
  double force_limit_n = 1000.0;  // commands beyond this are refused
  int watchdog_periods = kWatchdogPeriods;
  bool latch_faults = false;      // a stale or bad command stream latches zero force until clear_fault()
};

struct CommandEvent {
  std::int64_t arrival_ns = 0;
  std::uint64_t seq = 0;
  std::uint64_t answers_seq = 0;
  double force_n = 0.0;
  bool enable = false;
  std::uint64_t source = 0;  // identifies the writer: sequence numbers are checked per writer
  std::uint32_t axis = 0;    // which axis it is for (the node routes it)
  WriterTrust trust = WriterTrust::controller;  // what the writer announced (dds/announced.hpp); offline: ours
};

class CommandGuard {
 public:
  // Setup. Throws std::invalid_argument on a bad configuration.
  explicit CommandGuard(const GuardConfig& config);

  // RT-safe. A command, validated; next_seq is the sequence number the next sample will carry.
  void command(const CommandEvent& ev, std::uint64_t next_seq) noexcept;
  // RT-safe. The plant samples state `seq` now: the watchdog, and the count of periods that ended without the
  // command answering their state.
  void on_sample(std::uint64_t seq) noexcept;
  // RT-safe. Clears a latched fault: the force stays zero until the next valid command, and the watchdog counts
  // from state next_seq.
  void clear_fault(std::uint64_t next_seq) noexcept;
  // RT-safe. Zero force, latched until clear_fault(), for a reason the plant itself found (the bridge: kFaultDrive).
  void latch(std::uint32_t reason) noexcept {
    force_n_ = 0.0;
    flags_ |= kFaultLatched | reason;
  }
  // RT-safe. An operator's disable.
  void hold() noexcept { latch(kFaultDisabled); }
  // RT-safe. The watchdog ran out while the plant could not sample (its own stall): zero force and stale, as the
  // drive's watchdog would have made it (latched with latch_faults). The next fresh command drives again.
  void expire() noexcept {
    force_n_ = 0.0;
    flags_ |= kFaultCommandStale;
    if (config_.latch_faults) flags_ |= kFaultLatched;
  }
  int watchdog_periods() const noexcept { return config_.watchdog_periods; }
  // RT-safe. When state `seq` was published, for the command latency.
  void note_published(std::uint64_t seq, std::int64_t publish_ns) noexcept {
    published_ns_[seq % published_ns_.size()] = {seq, publish_ns};
  }

  double force_n() const noexcept { return force_n_; }  // the force in effect now
  std::uint32_t fault_flags() const noexcept { return flags_; }
  bool latched() const noexcept { return (flags_ & kFaultLatched) != 0; }
  std::uint64_t answered_seq() const noexcept { return answered_seq_; }
  std::int64_t command_latency_ns() const noexcept { return latency_ns_; }
  std::uint64_t commands_missed() const noexcept { return missed_; }
  std::uint64_t commands_rejected() const noexcept { return rejected_; }
  // The writer of the last command applied, 0 before the first.
  std::uint64_t command_source() const noexcept { return ever_commanded_ ? last_source_ : 0; }
  // The writer of the last command refused (bad or a stranger's), 0 before the first: the log names it.
  std::uint64_t refused_source() const noexcept { return refused_source_; }
  // Commands not applied because discovery had not described their writer yet.
  std::uint64_t commands_unannounced() const noexcept { return unannounced_; }

 private:
  struct Published {
    std::uint64_t seq = ~0ULL;
    std::int64_t t_ns = 0;
  };

  GuardConfig config_;
  double force_n_ = 0.0;
  std::uint64_t fresh_from_seq_ = 0;  // after clear_fault(): the watchdog counts from this sample
  bool ever_commanded_ = false;
  std::uint64_t last_command_seq_ = 0;
  std::uint64_t last_source_ = 0;
  std::uint32_t flags_ = kFaultCommandStale;
  std::uint64_t answered_seq_ = 0;
  std::int64_t latency_ns_ = -1;
  std::uint64_t missed_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t refused_source_ = 0;
  std::uint64_t unannounced_ = 0;
  std::array<Published, 16> published_ns_{};
};

}  // namespace tribo::guard
