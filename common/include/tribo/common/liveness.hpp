#pragma once
// Whether a real-time loop is still running, as a supervising thread sees it (the systemd watchdog feed,
// dds/service.hpp). The loop beats at every iteration; a cycle that runs in a thread that is not ours (the
// controller's cycle in Fast DDS's receive thread) marks when it is inside, so a cycle stuck inside is seen too.
// Lock-free: the loop's side is two relaxed atomic stores.
#include <atomic>
#include <cstdint>
#include <limits>

namespace tribo {

class CycleLiveness {
 public:
  // RT-safe: at every iteration of the loop.
  void beat() noexcept { beats_.fetch_add(1, std::memory_order_relaxed); }
  // RT-safe: around a cycle (now_ns: its start, CLOCK_MONOTONIC).
  void enter(std::int64_t now_ns) noexcept { inside_since_ns_.store(now_ns, std::memory_order_relaxed); }
  void leave() noexcept { inside_since_ns_.store(kOutside, std::memory_order_relaxed); }

  std::uint64_t beats() const noexcept { return beats_.load(std::memory_order_relaxed); }

  // The supervising thread only, once per check interval: true when the loop beat since the previous call and
  // no cycle has been inside for longer than stall_ns.
  bool check(std::int64_t now_ns, std::int64_t stall_ns) noexcept {
    const std::uint64_t b = beats();
    const bool beat_since = b != seen_;
    seen_ = b;
    const std::int64_t inside = inside_since_ns_.load(std::memory_order_relaxed);
    return beat_since && (inside == kOutside || now_ns - inside <= stall_ns);
  }

 private:
  static constexpr std::int64_t kOutside = std::numeric_limits<std::int64_t>::min();
  std::atomic<std::uint64_t> beats_{0};
  std::atomic<std::int64_t> inside_since_ns_{kOutside};
  std::uint64_t seen_ = 0;  // the supervising thread's
};

}  // namespace tribo
