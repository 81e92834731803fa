#pragma once
// A scan (BreakawayScan, PitchRun) against a plant behind the plant interface (common/plant_interface.hpp):
// read -> step -> write until the scan finishes, then the axis disabled at zero force. The same loop runs against
// the emulator on a virtual clock (plant::VirtualPlant: the unit tests, `tribo calibrate --offline`) and against
// the plant over DDS (adapters::DdsPlant: `tribo calibrate`).
//
// The scan is stopped at zero force, with the reason as its failure, when the plant gives no sample (silent, or
// Ctrl-C), when it is latched at zero force, or when another writer's commands drive it (a controller: its
// ownership strength is above the calibration's). RT-safe if the plant's read() and write() are, and the scan's
// step(). Returns the table time taken, s.
#include <cstdint>
#include <type_traits>
#include <utility>

#include "tribo/common/plant_interface.hpp"
#include "tribo/common/time.hpp"

namespace tribo::calibrate {

namespace detail {
// A scan that looks at the whole sample before its step (IdentifyRun: whether the plant kept its clock and its
// commands) has observe(const PlantReading&).
template <typename S, typename = void>
struct observes : std::false_type {};
template <typename S>
struct observes<S, std::void_t<decltype(std::declval<S&>().observe(std::declval<const PlantReading&>()))>>
    : std::true_type {};
}  // namespace detail

struct RunLimits {
  double max_s = 1e5;             // table time after which the scan is stopped, s
  double read_timeout_s = 0.1;    // a plant silent this long stops the scan, s
  std::uint64_t grace_samples = 300;  // samples before commands from another writer count (ownership settles)
};

template <typename Scan>
double run_scan(Scan& scan, PlantInterface& plant, const RunLimits& limits = {}) {
  PlantReading s;
  std::int64_t t0_ns = 0, last_ns = 0;
  std::uint64_t n = 0;
  while (!scan.finished()) {
    if (!plant.read(s, limits.read_timeout_s)) {
      scan.abort(plant.why_not());
      break;
    }
    if (n++ == 0) t0_ns = s.sample_time_ns;
    last_ns = s.sample_time_ns;
    if (s.latched) {
      scan.abort("the plant is latched at zero force: clear it with `tribo enable plant`");
    } else if (n > limits.grace_samples && s.foreign_commands) {
      scan.abort("another writer owns the plant's commands (a controller?): stop it before calibrating");
    } else if (ns_to_s(last_ns - t0_ns) > limits.max_s) {
      scan.abort("the run reached its time limit");
    }
    if constexpr (detail::observes<Scan>::value) scan.observe(s);
    const double u = scan.step(ns_to_s(s.sample_time_ns), s.position_m, s.velocity_mps,
                               s.applied_force_n);
    plant.write(u, !scan.finished());
  }
  // The axis disabled at zero force, answering a few more samples (the command topic is best effort); at least
  // once, even to a plant gone silent or after Ctrl-C (it then answers the last sample read).
  for (int i = 0; i < 20; ++i) {
    const bool fresh = plant.read(s, limits.read_timeout_s);
    plant.write(0.0, false);
    if (!fresh) break;
  }
  return ns_to_s(last_ns - t0_ns);
}

}  // namespace tribo::calibrate
