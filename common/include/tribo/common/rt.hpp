#pragma once
// Real-time set-up of a process: SCHED_FIFO, CPU affinity, locked memory. Fast DDS 2.9 has no per-thread
// scheduling settings and its threads inherit the policy of the thread that creates them (DESIGN.md). Set up at
// SCHED_FIFO, a process that starts beside a running loop on the same CPU stalled that loop for up to 63 ms while
// Fast DDS allocated and faulted in its pools (a standby controller starting beside plant and controller). So the
// controller defers (defer_fifo): memory lock and CPU placement first, the DDS set-up at SCHED_OTHER, then
// promote_threads() gives every thread of the process SCHED_FIFO (but those that made themselves normal); every
// node calls demote_threads() before its teardown. (The plant-sim deferred, a waiting controller matched it after
// 0.6 s instead of 50 ms; it still sets SCHED_FIFO first.)
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <string>
#include <vector>

namespace tribo {

struct RtRequest {
  int fifo_priority = 0;   // 0: stay SCHED_OTHER
  int cpu = -1;            // -1: any CPU
  bool lock_memory = true; // mlockall(MCL_CURRENT | MCL_FUTURE [| MCL_ONFAULT]), and threads created from here on get stacks of
                           // kLockedThreadStackBytes (under MCL_FUTURE a thread's whole stack is resident)
  bool defer_fifo = false; // true: SCHED_FIFO only at promote_threads() (a process started at SCHED_FIFO, by
                           // systemd's CPUSchedulingPolicy=fifo, runs its set-up at SCHED_OTHER all the same)
  // Which pages are locked (rt.memory_lock): false = each page once the process first touches it (MCL_ONFAULT:
  // what the set-up and the warm-up use stays resident, the libraries' untouched code does not, 25 MB for the
  // controller here); true = every page mapped, resident from the start (40 MB), so that not even a path first
  // taken late faults (seen with false: the controller's watchdog thread writing its first zero command after a
  // plant loss faulted in a page of Fast DDS's code, a minor fault; the other was a malloc, which the cycles
  // never call).
  bool lock_all_now = false;
};

// The stack of each thread a process with locked memory creates (its own, Fast DDS's, spdlog's). mlockall's
// MCL_FUTURE makes every new mapping resident in full, so glibc's default (RLIMIT_STACK, 8 MiB here) cost 8 MiB
// of locked memory per thread: 72 of the controller's 117 MB with its nine threads. The deepest of them, Fast
// DDS's, used at most 20 KiB (the monitor's 32 KiB), measured with the lock refused (docs/timing.md).
inline constexpr std::size_t kLockedThreadStackBytes = 512 * 1024;

struct RtOutcome {
  bool fifo = false;
  bool pinned = false;
  bool locked = false;
  std::vector<std::string> warnings;  // each says what was refused and how to fix it
};

// Setup only: applies what it can and reports the rest; never aborts the run.
RtOutcome apply_realtime(const RtRequest& request);
// Setup: SCHED_FIFO at request.fifo_priority for every thread of this process that has not made itself normal
// and does not sleep until notified (a condition variable's wait with no deadline: Fast DDS's flow controllers,
// which spin at times and so stay SCHED_OTHER, rt.cpp); updates outcome (fifo, warnings). Takes a few ms.
void promote_threads(const RtRequest& request, RtOutcome& outcome);
// Teardown: every thread of this process back to SCHED_OTHER.
void demote_threads();
// Returns the calling thread to SCHED_OTHER, now and at promote_threads() (for helper threads).
void make_thread_normal();

// RT-safe: a vDSO clock read.
inline std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Not RT: local time of day, s, as the processes' log lines are stamped (spdlog's [%H:%M:%S.%e]).
inline double time_of_day_s() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  localtime_r(&t, &tm);
  const double frac = std::chrono::duration<double>(now.time_since_epoch()).count() - static_cast<double>(t);
  return tm.tm_hour * 3600.0 + tm.tm_min * 60.0 + tm.tm_sec + frac;
}

// RT-safe: sleeps until an absolute CLOCK_MONOTONIC time, ns.
void sleep_until_ns(std::int64_t t_ns) noexcept;

}  // namespace tribo
