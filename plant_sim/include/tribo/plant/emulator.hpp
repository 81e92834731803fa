#pragma once
// The plant side of the loop around the table model, shared by tribo-plant-sim (live, on its own clock) and
// tribo-sim (offline, on a virtual clock): commands take effect at the instant they arrive, the force applied
// over each period is reported with the sample that ends it, and a watchdog zeroes the force when no fresh,
// valid command has arrived for `watchdog_periods` periods.
//
// Time is in ns on one clock; command() and sample() must be called in nondecreasing time order. The watchdog
// counts the plant's own samples: no valid command answering one of the last watchdog_periods states means
// zero force from the next sample on.
#include <array>
#include <cstdint>

#include "tribo/plant/table_model.hpp"

namespace tribo::plant {

// PlantSample.fault_flags, mirrored in the IDL (PLANT_FAULT_*).
inline constexpr std::uint32_t kFaultCommandStale = 1;
inline constexpr std::uint32_t kFaultCommandRejected = 2;
inline constexpr std::uint32_t kFaultDisabled = 4;
inline constexpr std::uint32_t kFaultLatched = 8;        // zero force until clear_fault(), whatever arrives
inline constexpr std::uint32_t kFaultNonFinite = 16;     // reason: a command was NaN or infinite
inline constexpr std::uint32_t kFaultOutOfRange = 32;    // reason: a command exceeded the force limit
inline constexpr std::uint32_t kFaultSequence = 64;      // reason: a command's sequence regressed or answered the future

struct EmulatorConfig {
  TableParams table;
  double period_s = 0.001;
  double force_limit_n = 1000.0;  // commands beyond this are refused
  int watchdog_periods = 3;
  bool latch_faults = false;  // a stale or bad command stream latches zero force until clear_fault()
};

struct CommandEvent {
  std::int64_t arrival_ns = 0;
  std::uint64_t seq = 0;
  std::uint64_t answers_seq = 0;
  double force_n = 0.0;
  bool enable = false;
  std::uint64_t source = 0;  // identifies the writer: sequence numbers are checked per writer
  std::uint32_t axis = 0;    // which axis's emulator it is for (the node routes it)
};

struct PlantSample {
  std::uint64_t seq = 0;
  std::int64_t sample_time_ns = 0;
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;   // mean over (previous sample, this sample]
  double true_friction_n = 0.0;
  std::uint32_t fault_flags = 0;
  std::uint64_t answered_seq = 0;
  std::int64_t command_latency_ns = -1;
  std::uint64_t commands_missed = 0;
  std::uint64_t commands_rejected = 0;
};

class PlantEmulator {
 public:
  // Setup. Throws std::invalid_argument on bad parameters.
  PlantEmulator(const EmulatorConfig& config, const ProfileSet& truth, double x0_m, std::int64_t t0_ns);

  // RT-safe. A command that arrived at ev.arrival_ns: validated, then applied from that instant.
  void command(const CommandEvent& ev) noexcept;
  // RT-safe. Integrates to t_ns and returns the sample taken then (seq increments by one per call).
  PlantSample sample(std::int64_t t_ns) noexcept;
  // RT-safe. Clears a latched fault at t_ns: the force stays zero until the next valid command, and the watchdog
  // starts afresh.
  void clear_fault(std::int64_t t_ns) noexcept;
  // RT-safe. An operator's disable: zero force from t_ns, latched until clear_fault().
  void hold(std::int64_t t_ns) noexcept {
    advance_to(std::max(t_ns, t_ns_));
    force_n_ = 0.0;
    flags_ |= kFaultLatched | kFaultDisabled;
  }
  bool latched() const noexcept { return (flags_ & kFaultLatched) != 0; }
  std::uint32_t fault_flags() const noexcept { return flags_; }

  // RT-safe. When a sample was actually published, for the command latency.
  void note_published(std::uint64_t seq, std::int64_t publish_ns) noexcept {
    published_ns_[seq % published_ns_.size()] = {seq, publish_ns};
  }

  double force_n() const noexcept { return force_n_; }
  // The writer of the last command applied, 0 before the first.
  std::uint64_t command_source() const noexcept { return ever_commanded_ ? last_source_ : 0; }
  const TableModel& table() const noexcept { return table_; }

 private:
  void advance_to(std::int64_t t_ns) noexcept;

  struct Published {
    std::uint64_t seq = ~0ULL;
    std::int64_t t_ns = 0;
  };

  EmulatorConfig config_;
  TableModel table_;
  std::int64_t t_ns_;               // model time
  std::int64_t last_sample_ns_;
  double impulse_n_s_ = 0.0;        // integral of the force since the last sample
  double force_n_ = 0.0;            // force in effect now
  std::uint64_t fresh_from_seq_ = 0;  // after clear_fault(): the watchdog counts from this sample
  bool ever_commanded_ = false;
  std::uint64_t last_command_seq_ = 0;
  std::uint64_t last_source_ = 0;
  std::uint64_t next_seq_ = 0;
  std::uint32_t flags_ = kFaultCommandStale;
  std::uint64_t answered_seq_ = 0;
  std::int64_t latency_ns_ = -1;
  std::uint64_t missed_ = 0;
  std::uint64_t rejected_ = 0;
  std::array<Published, 16> published_ns_{};
};

}  // namespace tribo::plant
