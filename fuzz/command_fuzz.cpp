// libFuzzer target: the plant's command validator (CommandGuard). The input is a stream of commands and samples
// (sequence numbers, forces including NaN, infinities and huge values, writers, enable flags, clears, holds);
// whatever arrives, the force in effect must be finite and within the limit, and zero while latched.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "tribo/guard/command_guard.hpp"

namespace {
template <typename T>
T take(const std::uint8_t*& p, const std::uint8_t* end) {
  T v{};
  if (static_cast<std::size_t>(end - p) >= sizeof(T)) {
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
  } else {
    p = end;
  }
  return v;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::uint8_t* p = data;
  const std::uint8_t* end = data + size;
  tribo::guard::GuardConfig cfg;
  cfg.force_limit_n = 400.0;
  cfg.latch_faults = (size > 0 && (data[0] & 1) != 0);
  tribo::guard::CommandGuard guard(cfg);
  std::uint64_t next_seq = 0;
  std::int64_t t = 0;
  while (p < end) {
    const std::uint8_t op = take<std::uint8_t>(p, end);
    switch (op % 5) {
      case 0: {
        tribo::guard::CommandEvent ev;
        ev.arrival_ns = (t += take<std::uint16_t>(p, end));
        ev.seq = take<std::uint64_t>(p, end);
        ev.answers_seq = take<std::uint64_t>(p, end);
        ev.force_n = take<double>(p, end);
        ev.enable = (take<std::uint8_t>(p, end) & 1) != 0;
        ev.source = take<std::uint8_t>(p, end) % 3;
        guard.command(ev, next_seq);
        break;
      }
      case 1: guard.on_sample(next_seq++); break;
      case 2: guard.clear_fault(next_seq); break;
      case 3: guard.hold(); break;
      default: guard.note_published(next_seq, t); break;
    }
    const double f = guard.force_n();
    if (!std::isfinite(f) || std::fabs(f) > cfg.force_limit_n) std::abort();
    if (guard.latched() && f != 0.0) std::abort();
  }
  return 0;
}
