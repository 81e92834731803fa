// The plant protects itself (issue 4, item 4), with real processes: with plant.latch_faults=on, killing the
// controller with SIGKILL zeroes the force within 3 periods, latches, a new controller's commands do not move
// the table while the latch holds, and `tribo enable plant` lets them through. Checked on the plant's own
// published states (plant_state.csv).
#include <signal.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "harness.hpp"
namespace fs = std::filesystem;

namespace {
using tribo::test::spawn;
using tribo::test::wait_for;

struct StateRow {
  std::uint64_t seq;
  std::int64_t sample_time_ns;
  double applied_force_n;
  std::uint32_t flags;
  std::uint64_t answered_seq;
};

std::vector<StateRow> read_states(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // header: seq,sample_time_ns,position_m,velocity_mps,applied_force_n,...,fault_flags,answered_seq
  std::vector<StateRow> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    if (c.size() < 8) continue;
    rows.push_back({std::stoull(c[0]), std::stoll(c[1]), std::stod(c[4]), static_cast<std::uint32_t>(std::stoul(c[6])),
                    std::stoull(c[7])});
  }
  return rows;
}

constexpr std::uint32_t kLatched = 8, kStale = 1;
}  // namespace

TEST(PlantProtection, KillingTheControllerZeroesTheForceWithinThreePeriodsAndLatchesUntilAnOperatorEnables) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_protect_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(190 + ::getpid() % 40),
                                        "--set", "plant.latch_faults=on", "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  // No process runs for a span of wall time: each is stopped once the steps it serves are done (a busy host took
  // over a second to start a `tribo enable`, and a plant of --duration 9 ended before it came).
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--no-report", "--out", dir.string()}),
                              log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  // A stall of this VM may have latched the plant already (the same protection at work); clear it, so that the
  // latch after the kill is the kill's, and kill at once: `tribo enable plant` returns when the plant's states
  // say it accepts commands again. (With half a second between the two, one CI run met a stall that latched the
  // plant 217 ms before the kill.)
  const pid_t early = spawn(with({bin + "/tribo", "enable", "plant"}), log);
  EXPECT_EQ(wait_for(early), 0);
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);  // the plant stamps its samples on this clock too
  const std::int64_t kill_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  kill(controller, SIGKILL);
  wait_for(controller);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const pid_t second = spawn(with({bin + "/tribo-controller"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::int64_t enable_ns = tribo::test::now_ns();
  const pid_t enable = spawn(with({bin + "/tribo", "enable", "plant"}), log);
  EXPECT_EQ(wait_for(enable), 0) << "tribo enable plant failed; see " << log;
  // As an operator would: enable again twice, 300 ms apart. A stall of this VM's controller (3 periods) at the
  // enable latches the plant anew before any command came (the watchdog counts from the clear; seen under the
  // stall injector and beside a soak), and then nothing after "the enable" could drive; an enable of a plant that
  // is not latched changes nothing.
  for (int again = 0; again < 2; ++again) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(wait_for(spawn(with({bin + "/tribo", "enable", "plant", "--timeout", "5"}), log)), 0) << "see " << log;
  }
  // Some driving after the last enable, then the plant, the controller and the monitor stop (each with status 0).
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  for (const pid_t p : {plant, second, monitor}) {
    ::kill(p, SIGTERM);
    EXPECT_EQ(wait_for(p), 0) << "see " << log;
  }

  const auto rows = read_states(dir / "plant_state.csv");
  ASSERT_FALSE(rows.empty()) << "see " << log;
  // The start of the latched stretch that holds after the kill; before it the loop was driving the table.
  std::size_t after_kill = 0;
  while (after_kill < rows.size() && rows[after_kill].sample_time_ns < kill_ns + 10'000'000) ++after_kill;
  ASSERT_LT(after_kill, rows.size()) << "no plant state after the kill; see " << log;
  ASSERT_TRUE(rows[after_kill].flags & kLatched) << "not latched 10 ms after the controller was killed";
  std::size_t latch = after_kill;
  while (latch > 0 && (rows[latch - 1].flags & kLatched)) --latch;
  ASSERT_GT(latch, 0u) << "the loop never ran unlatched before the kill";
  // A stall of this VM between the enable and the kill can starve the command stream and latch the plant just
  // before the kill (a CI run: 76 ms before it): the same watchdog on the same stale stream, so the latch that holds
  // at the kill is checked below whichever came first; which one it was is printed, not asserted.
  if (rows[latch].sample_time_ns < kill_ns) {
    std::cout << "[note] a stall latched the plant " << static_cast<double>(kill_ns - rows[latch].sample_time_ns) * 1e-6
              << " ms before the kill; the latch that held at the kill is the one checked\n";
  }
  EXPECT_TRUE(rows[latch].flags & kStale) << "the reason reported is a stale stream";
  // The last command applied answered state j = answered_seq before the latch, so it arrived after state j was
  // published; the watchdog zeroes the force at sample j + 3, within 3 periods of that arrival. Every period from
  // sample j + 4 on lies wholly after it and must carry zero force.
  const std::uint64_t j = rows[latch - 1].answered_seq;
  std::size_t released = rows.size();
  bool new_commands_tracked = false;
  for (std::size_t i = latch; i < rows.size(); ++i) {
    if (!(rows[i].flags & kLatched)) {
      released = i;
      break;
    }
    if (rows[i].seq >= j + 4) {
      ASSERT_EQ(rows[i].applied_force_n, 0.0) << "state " << rows[i].seq << ", last command answered " << j;
    }
    new_commands_tracked = new_commands_tracked || rows[i].answered_seq > j + 100;
  }
  EXPECT_TRUE(new_commands_tracked) << "the second controller's commands arrived and were held off";
  // The figure: from the kill to the first plant sample whose period carried no force.
  for (std::size_t i = latch; i < rows.size(); ++i) {
    if (rows[i].sample_time_ns > kill_ns && rows[i].applied_force_n == 0.0) {
      std::cout << "[figure] controller killed: the plant's force was zero from the period ending "
                << static_cast<double>(rows[i].sample_time_ns - kill_ns) * 1e-6 << " ms after the kill (state "
                << rows[i].seq << "; last command answered state " << j << ")\n";
      break;
    }
  }
  ASSERT_LT(released, rows.size()) << "tribo enable plant did not clear the latch";
  EXPECT_GE(rows[released].sample_time_ns, enable_ns) << "held until the enable";
  // After the enables the second controller drives the table again. (A stall of the controller of 3 periods
  // latches the plant anew, as it should; this test does not count on the VM never stalling.)
  bool driven = false;
  for (std::size_t i = released; i < rows.size() && !driven; ++i) driven = rows[i].applied_force_n != 0.0;
  EXPECT_TRUE(driven) << "no force after the enable";
  if (!HasFailure()) fs::remove_all(dir);
}
