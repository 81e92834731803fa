#include "tools/chaos.hpp"

#include <signal.h>
#include <sys/types.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <thread>

#include "tribo/common/signals.hpp"

namespace tribo::chaos {
namespace {

// The process is stopped (state T in /proc/PID/stat, after the parenthesised name).
bool stopped(const std::filesystem::path& proc) {
  std::ifstream stat(proc / "stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] == 'T';
}

// The pids whose /proc/PID/comm is one of `names` and that are not stopped, never this process.
std::vector<pid_t> find(const std::vector<std::string>& names) {
  std::vector<pid_t> pids;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string pid_text = entry.path().filename().string();
    if (pid_text.empty() || !std::all_of(pid_text.begin(), pid_text.end(), ::isdigit)) continue;
    std::ifstream comm(entry.path() / "comm");
    std::string name;
    if (!std::getline(comm, name)) continue;
    if (std::find(names.begin(), names.end(), name) == names.end()) continue;
    if (stopped(entry.path())) continue;  // stopped by someone else (a test's own SIGSTOP): theirs to resume
    const pid_t pid = static_cast<pid_t>(std::stol(pid_text));
    if (pid != ::getpid()) pids.push_back(pid);
  }
  return pids;
}

void sleep_ms(double ms) { std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(ms)); }

}  // namespace

StallCounts run_stalls(const StallOptions& o) {
  if (!(o.min_stall_ms > 0.0 && o.max_stall_ms >= o.min_stall_ms && o.min_gap_ms >= 0.0 &&
        o.max_gap_ms >= o.min_gap_ms && o.duration_s >= 0.0)) {
    throw std::invalid_argument("chaos: give 0 < --min-ms <= --max-ms, 0 <= --min-gap-ms <= --max-gap-ms and "
                                "--duration >= 0");
  }
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> stall(o.min_stall_ms, o.max_stall_ms), gap(o.min_gap_ms, o.max_gap_ms);
  StallCounts n;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.duration_s);
  while (!stop_requested() && (o.duration_s <= 0.0 || std::chrono::steady_clock::now() < end)) {
    sleep_ms(gap(rng));
    std::vector<pid_t> victims = find(o.names);
    if (victims.empty()) continue;
    if (!o.all_at_once) victims = {victims[std::uniform_int_distribution<std::size_t>(0, victims.size() - 1)(rng)]};
    const double ms = stall(rng);
    for (pid_t p : victims) ::kill(p, SIGSTOP);
    sleep_ms(ms);
    for (pid_t p : victims) ::kill(p, SIGCONT);  // also after a stop: nothing is left stopped
    ++n.stalls;
    n.stalled_ms += ms;
    n.longest_ms = std::max(n.longest_ms, ms);
  }
  std::fprintf(stderr, "[chaos] %llu stalls of %.0f-%.0f ms (%.0f ms in all, the longest %.1f ms), %.0f-%.0f ms "
               "apart, seed %llu\n", static_cast<unsigned long long>(n.stalls), o.min_stall_ms, o.max_stall_ms,
               n.stalled_ms, n.longest_ms, o.min_gap_ms, o.max_gap_ms, static_cast<unsigned long long>(o.seed));
  return n;
}

}  // namespace tribo::chaos
