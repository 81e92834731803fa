#pragma once
// The table emulator on a virtual clock, behind the plant interface (common/plant_interface.hpp): each read()
// advances the clock by one period and samples; each write() arrives delay_s after the sample it answers, as over
// DDS. Deterministic and much faster than real time. Successive users of one VirtualPlant (a calibration's scans
// one after the other) continue its clock and its command numbering.
#include <cstdint>

#include "tribo/common/plant_interface.hpp"
#include "tribo/plant/emulator.hpp"

namespace tribo::plant {

class VirtualPlant final : public PlantInterface {
 public:
  // Setup. Throws std::invalid_argument on bad parameters (the emulator's), a period that is not > 0 or a delay
  // outside [0, one period].
  VirtualPlant(const EmulatorConfig& config, const ProfileSet& truth, double x0_m, double delay_s);

  // RT-safe: never waits, always a sample.
  bool read(PlantReading& sample, double timeout_s = 0.0) noexcept override;
  // RT-safe.
  void write(double force_n, bool enable) noexcept override;
  // RT-safe. A gap: the table runs on for `periods` periods whose samples never reach the controller (no command
  // answers them; the plant's watchdog zeroes the force after 3), as when a live plant's states are lost.
  void skip(std::uint32_t periods) noexcept;
  const char* why_not() const noexcept override { return ""; }
  std::optional<std::pair<ProfileSet, double>> truth() override;
  void publish_measured(const ProfileSet& profile) override { measured_ = profile; }

  // The emulator's full sample of the last read() (the record's plant columns).
  const PlantSample& last() const noexcept { return last_; }
  // The last profile published to this plant (empty before one).
  const ProfileSet& measured() const noexcept { return measured_; }
  PlantEmulator& emulator() noexcept { return emulator_; }

 private:
  PlantEmulator emulator_;
  std::int64_t period_ns_;
  std::int64_t delay_ns_;
  std::int64_t clock_ns_ = 0;  // the last sample's time
  PlantSample last_;
  std::uint64_t command_seq_ = 0;
  ProfileSet measured_;
};

}  // namespace tribo::plant
