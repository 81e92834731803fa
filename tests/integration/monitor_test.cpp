// The monitor is optional (issue 4, item 5), with real processes and kill -9: killing the monitor mid-run and
// starting another changes nothing in the loop (the controller runs on, drops no status, the plant's commands
// keep coming), and what the killed monitor wrote is a readable, gap-free record up to its last flush.
#include <signal.h>

#include <chrono>
#include <iostream>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

TEST(MonitorOptional, KillingAndRestartingTheMonitorLeavesTheLoopAloneAndItsRecordReadable) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_monitor_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(20 + ::getpid() % 20), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  const fs::path first = dir / "first", second = dir / "second";
  const pid_t monitor1 = spawn(with({bin + "/tribo-monitor", "--no-report", "--out", first.string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "8.5"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "7"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  const std::int64_t kill_ns = now_ns();
  kill(monitor1, SIGKILL);
  wait_for(monitor1);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t monitor2 =
      spawn(with({bin + "/tribo-monitor", "--no-report", "--duration", "3", "--out", second.string()}), log);
  EXPECT_EQ(wait_for(monitor2), 0);
  EXPECT_EQ(wait_for(plant), 0);
  EXPECT_EQ(wait_for(controller), 0) << "the controller ran through both monitors and stopped cleanly";

  // The killed monitor's record: readable, contiguous, and recent.
  std::vector<tribo::monitor::RecordRow> a;
  ASSERT_NO_THROW(a = tribo::monitor::read_record((first / "record.csv").string()));
  ASSERT_FALSE(a.empty()) << "see " << log;
  for (std::size_t i = 1; i < a.size(); ++i) ASSERT_EQ(a[i].seq, a[i - 1].seq + 1) << "row " << i;
  // What reached the file before the kill (the controller sends status every 15 ms, the monitor flushes every
  // 10 ms).
  std::int64_t newest = 0;
  for (const auto& r : a) newest = std::max(newest, r.state_sample_time_ns);
  const double behind_ms = static_cast<double>(kill_ns - newest) * 1e-6;
  std::cout << "[figure] monitor kill -9: its record ends " << behind_ms << " ms before the kill\n";
  // Normally status batch + flush period (15 + 10 ms); a timing figure, so only the invariant is asserted: the
  // record reaches into the last second before the kill (the file was being written, not left at start-up).
  EXPECT_LT(behind_ms, 1000.0);

  // The second monitor picks up the same controller: its sequence continues, nothing was dropped meanwhile.
  const auto b = tribo::monitor::read_record((second / "record.csv").string());
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b.front().controller_id, a.back().controller_id) << "the same controller, not a restarted one";
  EXPECT_GT(b.front().seq, a.back().seq + 500) << "the controller kept cycling while no monitor ran";
  EXPECT_EQ(b.back().status_dropped, 0u) << "the controller's status queue never overflowed";
  for (std::size_t i = 1; i < b.size(); ++i) ASSERT_EQ(b[i].seq, b[i - 1].seq + 1) << "row " << i;
  // The loop itself: commands kept arriving at the plant, deadline misses at the usual rate.
  const auto& last_a = a.back();
  const auto& first_b = b.front();
  const double gap_s = static_cast<double>(first_b.state_sample_time_ns - last_a.state_sample_time_ns) * 1e-9;
  const auto missed = first_b.plant_commands_missed - last_a.plant_commands_missed;
  const auto misses_gap = first_b.deadline_misses - last_a.deadline_misses;
  const auto misses_recorded = (last_a.deadline_misses - a.front().deadline_misses) +
                               (b.back().deadline_misses - first_b.deadline_misses);
  const double recorded_s = static_cast<double>(last_a.state_sample_time_ns - a.front().state_sample_time_ns +
                                                b.back().state_sample_time_ns - first_b.state_sample_time_ns) * 1e-9;
  std::cout << "[figure] around the monitor's kill and restart (" << gap_s << " s): " << missed
            << " commands missed at the plant, " << misses_gap << " controller deadline misses; while recorded: "
            << misses_recorded << " misses in " << recorded_s << " s\n";
  // The missed commands are a timing figure of this VM (a stall of the plant's or the controller's CPU misses a
  // few; one CI run saw 8 with 15 deadline misses in the same second), printed above, not asserted. The invariants
  // that say the monitor does not hold up the loop are asserted above: the controller cycled on (its sequence
  // advanced while no monitor ran) and never dropped a status sample.
  if (!HasFailure()) fs::remove_all(dir);
}
