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

}  // namespace tribo
