#pragma once
// A scan (BreakawayScan, PitchRun) against the plant emulator on a virtual clock: each sample's command arrives
// delay_s later, as over DDS. Deterministic and much faster than real time: the unit tests, and
// `tribo calibrate ... --offline`. Returns the table time taken, s.
#include <cmath>
#include <cstdint>

#include "tribo/plant/emulator.hpp"

namespace tribo::calibrate {

template <typename Scan>
double run_offline(Scan& scan, plant::PlantEmulator& emu, double period_s, double delay_s, double max_s) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(period_s * 1e9));
  const auto delay_ns = static_cast<std::int64_t>(std::llround(delay_s * 1e9));
  const auto cycles = static_cast<std::uint64_t>(max_s / period_s);
  const std::int64_t t0_ns = emu.time_ns();  // successive runs on one emulator continue its clock
  std::uint64_t k = 1;
  for (; k <= cycles && !scan.finished(); ++k) {
    const std::int64_t t_ns = t0_ns + static_cast<std::int64_t>(k) * period_ns;
    const plant::PlantSample s = emu.sample(t_ns);
    const double u = scan.step(static_cast<double>(t_ns) * 1e-9, s.position_m, s.velocity_mps, s.applied_force_n);
    // Commands are numbered by the state they answer, so successive runs on one emulator keep increasing.
    emu.command(plant::CommandEvent{t_ns + delay_ns, s.seq + 1, s.seq, u, true});
  }
  if (!scan.finished()) scan.abort("the offline run reached its time limit");
  return static_cast<double>(k - 1) * period_s;
}

}  // namespace tribo::calibrate
