#pragma once
// Time in tribo: clocks count whole nanoseconds (std::int64_t, CLOCK_MONOTONIC or a plant's own clock), the control
// law and the parameters work in seconds (double). The two conversions, one definition each. RT-safe.
#include <cmath>
#include <cstdint>

namespace tribo {

// Nanoseconds (a time or a span) in seconds.
constexpr double ns_to_s(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-9; }
// Seconds as the nearest whole nanosecond.
inline std::int64_t s_to_ns(double s) noexcept { return std::llround(s * 1e9); }

// A plant clock's first tick: at least `lead` periods after now_ns and, for a phase in [0, 1), that fraction of a
// period after a whole multiple of the period on CLOCK_MONOTONIC (the machines on one host spread their ticks over
// the period, so that no two of them wake together); a phase < 0: now_ns + lead periods, wherever that falls.
inline std::int64_t first_tick_ns(std::int64_t now_ns, std::int64_t period_ns, double phase, int lead) noexcept {
  const std::int64_t earliest = now_ns + lead * period_ns;
  if (!(phase >= 0.0) || period_ns <= 0) return earliest;
  const std::int64_t offset = std::llround(std::fmod(phase, 1.0) * static_cast<double>(period_ns));
  const std::int64_t k = (earliest - offset + period_ns - 1) / period_ns;  // the first grid tick at or after
  return k * period_ns + offset;
}

}  // namespace tribo
