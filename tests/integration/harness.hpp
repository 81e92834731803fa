#pragma once
// Real processes for the integration tests: start them with their output in one log, wait for them, read the
// plant's published states back from the monitor's plant_state.csv (--raw-topics) by column name.
//
// The tests of the machinery (swaps, kills, the standby, bad input, security, the record) run the controller with
// controller.plant_loss=resume and controller.observer_input=applied. This VM stalls for milliseconds at times:
// with the paper's observer input (the previous command, the default) the commands a stall costs read as friction,
// ĉ grows, and the table can be overdriven into the speed envelope (CI, 2026-12-17: both controllers of the
// standby test stopped at 10.04 m/s). The default is exercised by the unit tests, tribo-sim and the circle test.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tribo/common/rt.hpp"
#include "tribo/common/signals.hpp"

extern char** environ;

namespace tribo::test {

// The plant's fault bits as they are on the wire (PLANT_FAULT_* in idl/tribo.idl): the tests read them from the
// records, which hold what the plant published.
constexpr std::uint32_t kStale = 1, kRejected = 2, kLatched = 8, kNonFinite = 16, kOutOfRange = 32, kSequence = 64;

inline pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  const tribo::StopSafeSpawn attributes;  // a SIGINT the test sends early is kept until the child handles it
  EXPECT_EQ(posix_spawn(&pid, argv[0], &actions, attributes.get(), argv.data(), environ), 0) << args[0];
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

inline int wait_for(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

// CLOCK_MONOTONIC, as the processes stamp their samples.
inline std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// A CSV with a header, as columns of numbers by name (a last line cut short is dropped).
class Table {
 public:
  explicit Table(const std::filesystem::path& file) {
    std::ifstream in(file);
    std::string line;
    std::getline(in, line);
    std::stringstream hs(line);
    std::string name;
    std::vector<std::string> names;
    while (std::getline(hs, name, ',')) names.push_back(name);
    for (const auto& n : names) columns_[n];
    while (std::getline(in, line)) {
      std::vector<std::string> cells;
      std::stringstream ss(line);
      std::string cell;
      while (std::getline(ss, cell, ',')) cells.push_back(cell);
      if (cells.size() != names.size()) continue;
      for (std::size_t i = 0; i < names.size(); ++i) {
        columns_[names[i]].push_back(cells[i] == "nan" ? std::nan("") : std::stod(cells[i]));
      }
      ++rows_;
    }
  }
  std::size_t rows() const { return rows_; }
  // Throws std::out_of_range for a column that is not there.
  const std::vector<double>& operator[](const std::string& name) const { return columns_.at(name); }

 private:
  std::map<std::string, std::vector<double>> columns_;
  std::size_t rows_ = 0;
};

// Whether a line of the log contains `text`.
inline bool log_has(const std::string& log, const std::string& text) {
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(text) != std::string::npos) return true;
  }
  return false;
}

// Waits until a line of the log contains `text` (polled every 20 ms) or `timeout_s` passes; whether it came. For a
// step that must follow an event (the bridge driving) rather than a fixed span of wall time, which a busy host
// may not fill.
inline bool wait_for_log(const std::string& log, const std::string& text, double timeout_s) {
  const std::int64_t until = now_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (!log_has(log, text)) {
    if (now_ns() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

// Local time of day, s, as spdlog stamps the log lines.
using tribo::time_of_day_s;

// The messages (after "[process] [level] ") of `process` logged in [from_s, until_s) (time of day), in order.
inline std::vector<std::string> logged_messages(const std::string& log, const std::string& process, double from_s,
                                                double until_s) {
  std::ifstream in(log);
  std::string line;
  const std::regex re("^\\[(\\d+):(\\d+):([0-9.]+)\\] \\[" + process + "\\] \\[[a-z]+\\] (.*)$");
  std::smatch m;
  std::vector<std::string> messages;
  while (std::getline(in, line)) {
    if (!std::regex_search(line, m, re)) continue;
    const double at_s = std::stod(m[1]) * 3600.0 + std::stod(m[2]) * 60.0 + std::stod(m[3]);
    if (at_s >= from_s && at_s < until_s) messages.push_back(m[4]);
  }
  return messages;
}

// The number X of the first log line of `process` containing `before` X `after` (e.g. "plant lost: no state
// for " X " ms"), logged at or after `from_s` (time of day); -1 if none.
inline double logged_figure(const std::string& log, double from_s, const std::string& process, const std::string& before,
                            const std::string& after) {
  const std::regex re(before + "([0-9.]+)" + after);
  std::smatch m;
  for (const std::string& message : logged_messages(log, process, from_s, std::numeric_limits<double>::infinity())) {
    if (std::regex_search(message, m, re)) return std::stod(m[1]);
  }
  return -1.0;
}

// The silence, ms, of the first "plant lost: no state for X ms" the controller logged at or after from_s.
inline double loss_detection_ms(const std::string& log, double from_s) {
  return logged_figure(log, from_s, "controller", "plant lost: no state for ", " ms");
}

}  // namespace tribo::test
