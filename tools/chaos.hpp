#pragma once
// `tribo chaos --stall`: a busy host, reproduced on a quiet one. It stops tribo's real-time processes (SIGSTOP)
// for a random 1-40 ms at random intervals and lets them go on (SIGCONT), as a shared VM's stalls do (a timer
// 0.2-0.7 ms late on average and 20-49 ms at worst, issue 25). The processes are found by name in /proc at every
// stall, so it follows them through restarts and through a whole test suite.
#include <cstdint>
#include <string>
#include <vector>

namespace tribo::chaos {

struct StallOptions {
  double duration_s = 0.0;       // 0: until SIGINT or SIGTERM
  double min_stall_ms = 1.0;     // each stall lasts a uniform draw in [min, max]
  double max_stall_ms = 40.0;
  double min_gap_ms = 50.0;      // between the end of one stall and the next, a uniform draw in [min, max]
  double max_gap_ms = 500.0;
  std::uint64_t seed = 1;
  bool all_at_once = false;      // stall every process found together (a host stall) instead of one at a time
  // Process names (as /proc/PID/comm shows them, at most 15 characters) to stall.
  std::vector<std::string> names{"tribo-plant-sim", "tribo-controlle", "tribo-drive-bri", "tribo-virtual-d"};
};

struct StallCounts {
  std::uint64_t stalls = 0;        // SIGSTOPs sent
  double stalled_ms = 0.0;         // their total length
  double longest_ms = 0.0;
};

// Runs until the duration or a stop; every SIGSTOP is followed by its SIGCONT, also on a stop. Prints a summary.
StallCounts run_stalls(const StallOptions& options);

}  // namespace tribo::chaos
