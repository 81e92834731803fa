#include "tools/bench_floors.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "tribo.h"
#include "tribo/common/data_dir.hpp"
#include "tribo/params/params.hpp"

extern char** environ;

namespace tribo::bench {
namespace fs = std::filesystem;
using nlohmann::json;

fs::path bin_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

std::string quote(const std::string& s) { return "'" + s + "'"; }

// Runs a shell command, returns its stdout; throws if it fails.
std::string capture(const std::string& command) {
  std::FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) throw std::runtime_error("cannot run: " + command);
  std::string out;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int rc = pclose(p);
  if (rc != 0) throw std::runtime_error("failed (status " + std::to_string(rc) + "): " + command);
  return out;
}

// Starts `command` under /bin/sh; callers prefix it with `exec` so that the pid is the program's own.
pid_t start(const std::string& command) {
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = -1;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) {
    throw std::runtime_error("cannot start: " + command);
  }
  return pid;
}

void stop(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  int status = 0;
  for (int i = 0; i < 100 && waitpid(pid, &status, WNOHANG) == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (waitpid(pid, &status, WNOHANG) == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
}

namespace {
json from_histogram(const std::vector<std::pair<double, double>>& bins) {
  double total = 0.0;
  for (const auto& b : bins) total += b.second;
  if (total <= 0.0) return nullptr;
  auto at = [&](double p) {
    const double rank = std::ceil(p / 100.0 * total);
    double seen = 0.0;
    for (const auto& b : bins) {
      seen += b.second;
      if (seen >= rank) return b.first;
    }
    return bins.back().first;
  };
  double max = 0.0;
  for (const auto& b : bins) {
    if (b.second > 0) max = b.first;
  }
  return json{{"p50", at(50)}, {"p99", at(99)}, {"p99_9", at(99.9)}, {"max", max}, {"count", total}};
}
}  // namespace

// cyclictest -h: one line per 1 us bin ("000012 000345"), then "# Max Latencies: 00123".
json run_cyclictest(double seconds, int priority, int cpu, int period_us) {
  std::ostringstream cmd;
  cmd << "cyclictest -m -q -p " << priority << " -a " << cpu << " -t 1 -i " << period_us << " -D "
      << static_cast<int>(std::ceil(seconds)) << " -h 10000 2>/dev/null";
  const std::string out = capture(cmd.str());
  std::vector<std::pair<double, double>> bins;
  double max_us = -1.0, overflows = 0.0;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("# Max Latencies:", 0) == 0) max_us = std::stod(line.substr(16));
    if (line.rfind("# Histogram Overflows:", 0) == 0) overflows = std::stod(line.substr(22));
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double bin = 0, count = 0;
    if (ls >> bin >> count && count > 0) bins.emplace_back(bin, count);
  }
  if (overflows > 0 && max_us > 0) bins.emplace_back(max_us, overflows);
  json j = from_histogram(bins);
  if (j.is_object() && max_us >= 0) j["max"] = max_us;
  return j;
}

json run_pingpong(double seconds, int priority, int cpu, int domain, const std::string& qos) {
  const std::string exe = (bin_dir() / "tribo-pingpong").string();
  std::ostringstream common;
  common << " --priority " << priority << " --cpu " << cpu << " --domain " << domain;
  if (!qos.empty()) common << " --qos " << quote(qos);
  const pid_t pong = start("exec " + quote(exe) + " pong" + common.str() + " 2>/dev/null");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::string out;
  try {
    out = capture(quote(exe) + " ping --duration " + std::to_string(seconds) + common.str() + " 2>/dev/null");
  } catch (...) {
    stop(pong);
    throw;
  }
  stop(pong);
  return json::parse(out.substr(out.find('{')));
}

// ddsperf -X prints per-second lines "... 50% 15.4us 90% 16.2us 99% 18.5us max 109.6us cnt 1000". It gives no
// p99.9; the bench reports the median over seconds of p50 and p99 and the largest max.
json run_ddsperf(double seconds, int priority, int cpu, int domain, std::size_t payload) {
  std::ostringstream pre;
  pre << "taskset -c " << cpu << " chrt -f " << priority << " ddsperf -u -i " << domain;
  const int secs = static_cast<int>(std::ceil(seconds));
  const pid_t pong = start("exec " + pre.str() + " -D " + std::to_string(secs + 3) + " pong >/dev/null 2>&1");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::string out;
  try {
    out = capture(pre.str() + " -D " + std::to_string(secs) + " -X ping 1000Hz size " + std::to_string(payload) +
                  " 2>&1");
  } catch (...) {
    stop(pong);
    throw;
  }
  stop(pong);
  std::vector<double> p50, p99;
  double max = 0.0, count = 0.0;
  std::istringstream in(out);
  std::string line;
  auto value_after = [](const std::string& l, const std::string& key) {
    const auto k = l.find(key);
    if (k == std::string::npos) return std::nan("");
    return std::stod(l.substr(k + key.size()));
  };
  while (std::getline(in, line)) {
    if (line.find(" 50% ") == std::string::npos) continue;
    p50.push_back(value_after(line, " 50% "));
    p99.push_back(value_after(line, " 99% "));
    max = std::max(max, value_after(line, " max "));
    count += value_after(line, " cnt ");
  }
  if (p50.empty()) return nullptr;
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  return json{{"p50", median(p50)}, {"p99", median(p99)}, {"p99_9", nullptr}, {"max", max}, {"count", count}};
}

}  // namespace tribo::bench
