#pragma once
// Real-time set-up of a process: SCHED_FIFO, CPU affinity, locked memory. Set it before the DDS participant
// is created: Fast DDS 2.9 has no per-thread scheduling settings, and the threads it creates inherit the
// policy of the thread that creates them (DESIGN.md).
#include <cstdint>
#include <ctime>
#include <string>
#include <vector>

namespace tribo {

struct RtRequest {
  int fifo_priority = 0;   // 0: stay SCHED_OTHER
  int cpu = -1;            // -1: any CPU
  bool lock_memory = true; // mlockall(MCL_CURRENT | MCL_FUTURE)
};

struct RtOutcome {
  bool fifo = false;
  bool pinned = false;
  bool locked = false;
  std::vector<std::string> warnings;  // each says what was refused and how to fix it
};

// Setup only: applies what it can and reports the rest; never aborts the run.
RtOutcome apply_realtime(const RtRequest& request);
// Returns the calling thread to SCHED_OTHER (for helper threads created by an RT thread).
void make_thread_normal();

// RT-safe: a vDSO clock read.
inline std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// RT-safe: sleeps until an absolute CLOCK_MONOTONIC time, ns.
void sleep_until_ns(std::int64_t t_ns) noexcept;

}  // namespace tribo
