#pragma once
// The plant side of the loop around the table model, shared by tribo-plant-sim (live, on its own clock) and
// tribo-sim (offline, on a virtual clock): commands take effect at the instant they arrive, the force applied
// over each period is reported with the sample that ends it, and a CommandGuard (guard/command_guard.hpp) validates
// the commands and zeroes the force when no fresh, valid command has arrived for `watchdog_periods` periods.
//
// Time is in ns on one clock; command() and sample() must be called in nondecreasing time order. The watchdog
// counts the plant's own samples: no valid command answering one of the last watchdog_periods states means
// zero force from the next sample on.
#include <cmath>
#include <cstdint>
#include <limits>

#include "tribo/common/time.hpp"
#include "tribo/guard/command_guard.hpp"
#include "tribo/plant/table_model.hpp"

namespace tribo::plant {

// The position sensor: Gaussian noise of position_noise_m (standard deviation) added to the true position, then
// quantised to encoder_resolution_m. With either set, the velocity reported is the difference of the last two
// measured positions over their interval (what a drive's velocity actual is), else the model's exact velocity.
struct SensorConfig {
  double encoder_resolution_m = 0.0;
  double position_noise_m = 0.0;
  std::uint64_t noise_seed = 1;
  bool exact() const noexcept { return encoder_resolution_m <= 0.0 && position_noise_m <= 0.0; }
};

struct EmulatorConfig {
  TableParams table;
  double period_s = 0.001;
  guard::GuardConfig guard;  // force limit, watchdog, latch
  SensorConfig sensor;
  // Overspeed trip, as a drive's: a table faster than this (the model's true speed) latches zero force until
  // clear_fault(), m/s.
  double max_speed_mps = std::numeric_limits<double>::infinity();
};

struct PlantSample {
  std::uint64_t seq = 0;
  std::int64_t sample_time_ns = 0;
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;   // mean over (previous sample, this sample]
  double true_friction_n = 0.0;
  double true_position_m = 0.0;   // the table's own (on a two-mass axis read at the motor, not the encoder's)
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
  void command(const guard::CommandEvent& ev) noexcept;
  // RT-safe. Integrates to t_ns and returns the sample taken then (seq increments by one per call).
  PlantSample sample(std::int64_t t_ns) noexcept;
  // RT-safe. Clears a latched fault at t_ns: the force stays zero until the next valid command, and the watchdog
  // starts afresh.
  void clear_fault(std::int64_t t_ns) noexcept;
  // RT-safe. An operator's disable: zero force from t_ns, latched until clear_fault().
  void hold(std::int64_t t_ns) noexcept;
  // RT-safe. The clock thread woke late and skips to the sample at next_sample_ns: the table moved all along, but
  // no state went out, so no command could answer one. The force in effect acts until the watchdog would have run
  // out (watchdog_periods after the last sample), zero from then on, as on a real drive, whose cycle does not stall
  // with the host. Commands that arrived before that instant are applied first (apply_until). Before 2026-12-22 the
  // last force acted over the whole stall, and a 200 ms stall at a reversal drove the paper's table into its end
  // stop (tribo soak) or past the speed envelope (CI, 2026-12-21).
  std::int64_t watchdog_end_ns() const noexcept {
    return last_sample_ns_ + static_cast<std::int64_t>(guard_.watchdog_periods()) *
                                 s_to_ns(config_.period_s);
  }
  void expire_watchdog() noexcept;
  bool latched() const noexcept { return guard_.latched(); }
  std::uint32_t fault_flags() const noexcept { return guard_.fault_flags(); }

  // RT-safe. When a sample was actually published, for the command latency.
  void note_published(std::uint64_t seq, std::int64_t publish_ns) noexcept { guard_.note_published(seq, publish_ns); }

  double force_n() const noexcept { return guard_.force_n(); }
  // The writer of the last command applied, 0 before the first.
  std::uint64_t command_source() const noexcept { return guard_.command_source(); }
  const guard::CommandGuard& guard() const noexcept { return guard_; }
  const TableModel& table() const noexcept { return table_; }
  // Model time, ns.
  std::int64_t time_ns() const noexcept { return t_ns_; }

 private:
  void advance_to(std::int64_t t_ns) noexcept;
  // The sensor's reading of the true position. RT-safe.
  double measure(double x_m) noexcept;
  // A standard normal draw (splitmix64 and Box-Muller, allocation-free). RT-safe.
  double gaussian() noexcept;

  EmulatorConfig config_;
  TableModel table_;
  guard::CommandGuard guard_;
  std::int64_t t_ns_;               // model time
  std::int64_t last_sample_ns_;
  double impulse_n_s_ = 0.0;        // integral of the force since the last sample
  std::uint64_t next_seq_ = 0;
  std::uint64_t rng_state_;
  double spare_gaussian_ = 0.0;
  bool have_spare_ = false;
  double last_measured_m_;
};

}  // namespace tribo::plant
