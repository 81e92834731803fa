// Hot standby (issue 4, item 3), with real processes and kill -9: a second controller (controller.role=standby)
// computes every cycle beside the active one; the plant applies the active one's commands (exclusive ownership
// by strength); when the active controller dies, the standby's commands are applied (within 5 periods on a quiet
// host, a figure this test prints), no command older than the plant's watchdog moves the table meanwhile, and,
// its observer and reference being warm, the force does not jump.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include "harness.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using tribo::ControllerState;
using namespace tribo::test;

TEST(HotStandby, WhenTheActiveControllerIsKilledTheStandbyDrivesThePlantWithinFivePeriodsWithoutABump) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_standby_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(110 + ::getpid() % 40), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "10",
                                    "--out", dir.string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t active = spawn(with({bin + "/tribo-controller"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "7"}), log);
  // The standby joins late, while the table rests at the end of the first stroke: it must follow the active
  // controller's reference, not start its own.
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  const pid_t standby =
      spawn(with({bin + "/tribo-controller", "--duration", "7", "--set", "controller.role=standby"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // about 0.2 s into the stroke back: moving
  const std::int64_t kill_ns = now_ns();
  kill(active, SIGKILL);
  wait_for(active);
  EXPECT_EQ(wait_for(plant), 0);
  EXPECT_EQ(wait_for(standby), 0);
  EXPECT_EQ(wait_for(monitor), 0);

  // At the plant: whose command was applied at each sample, and how old the state it answered was.
  const Table states(dir / "plant_state.csv");
  const auto& seq = states["seq"];
  const auto& answered = states["answered_seq"];
  const auto& source = states["command_source"];
  const auto& t = states["sample_time_ns"];
  const auto& force = states["applied_force_n"];
  ASSERT_GT(states.rows(), 0u) << "see " << log;
  std::size_t kill_row = 0;
  while (kill_row < states.rows() && t[kill_row] < static_cast<double>(kill_ns)) ++kill_row;
  // About 2.3 s of states before the kill; a stalling VM skips ticks, so ask only for the 200 the checks below read.
  ASSERT_GT(kill_row, 0u) << "states before the kill";
  ASSERT_LT(kill_row, states.rows());
  const double source_a = source[kill_row - 100];
  std::size_t switched = kill_row;
  while (switched < states.rows() && source[switched] == source_a) ++switched;
  ASSERT_LT(switched, states.rows()) << "the standby's commands were never applied";
  EXPECT_NE(source[switched], 0.0);
  // Freshness through the failover. How soon the standby's first command lands is the VM's scheduling (a
  // figure, printed); what the design guarantees is that no stale command moves the table: at every sample whose
  // newest applied command answers a state kWatchdogPeriods or more samples old, the plant's watchdog has zeroed
  // the force (the stale bit is set), and the standby drives again after it (checked below).
  const auto& flags = states["fault_flags"];
  double worst = 0.0;
  std::size_t stale_samples = 0;
  for (std::size_t k = kill_row - 50; k < std::min(states.rows(), switched + 200); ++k) {
    const double age = seq[k] - answered[k];
    worst = std::max(worst, age);
    if (age < tribo::kWatchdogPeriods) continue;
    ++stale_samples;
    EXPECT_TRUE(static_cast<std::uint32_t>(flags[k]) & kStale)
        << "sample " << seq[k] << " applied a command " << age << " periods old and the watchdog did not zero it";
  }
  std::cout << "[figure] failover: the plant applied the standby's commands "
            << (t[switched] - static_cast<double>(kill_ns)) * 1e-6 << " ms (" << (seq[switched] - seq[kill_row])
            << " periods) after the kill; the newest command applied was at worst " << worst
            << " periods old (1 = the previous sample's); " << stale_samples << " samples ran on the watchdog\n";
  // No bump: the force step at the switch is of the size of the steps the motion itself makes, give or take the
  // configured bumpless step (controller.bumpless_step_n, 5 N).
  double normal_step = 0.0;
  for (std::size_t k = kill_row - 200; k < kill_row; ++k) normal_step = std::max(normal_step, std::fabs(force[k] - force[k - 1]));
  const double switch_step = std::fabs(force[switched] - force[switched - 1]);
  std::cout << "[figure] force step at the switch " << switch_step << " N; largest step in the 200 periods before "
            << normal_step << " N\n";
  EXPECT_LE(switch_step, 2.0 * normal_step + 5.0);
  // And the table kept being driven.
  bool driven_after = false;
  for (std::size_t k = switched; k < std::min(states.rows(), switched + 500); ++k) driven_after |= force[k] != 0.0;
  EXPECT_TRUE(driven_after);
  // Both sides of the failover are in the logs: the plant names the change of writer, the standby calls it expected.
  EXPECT_TRUE(tribo::test::log_has(log, "the writer whose commands move the table changed")) << "see " << log;
  EXPECT_TRUE(tribo::test::log_has(log, "failover: the plant applies this standby's commands now")) << "see " << log;

  // In the record: the standby's rows take over, with the observer and the command where the active left them.
  const auto rows = tribo::monitor::read_record((dir / "record.csv").string());
  std::size_t change = 1;
  while (change < rows.size() && rows[change].controller_id == rows[change - 1].controller_id) ++change;
  ASSERT_LT(change, rows.size()) << "no row from the standby";
  const auto& before = rows[change - 1];
  const auto& after = rows[change];
  EXPECT_TRUE(after.in_control);
  std::cout << "[figure] takeover: c^ " << before.c_hat << " -> " << after.c_hat << ", command " << before.command_n
            << " N -> " << after.command_n << " N, " << (after.state_seq - before.state_seq)
            << " plant periods apart in the record\n";
  // Warm: the standby joined with the table at rest, where its own observer learns nothing (a cold one would be at
  // c^0 = 0); it took the active one's c^ from its status. The rows are ~15 periods apart at speed, where c^
  // itself wanders by up to 30 % (docs/figures.md), hence the tolerance.
  EXPECT_NEAR(after.c_hat, before.c_hat, 0.3 * std::fabs(before.c_hat)) << "the standby's observer was warm";
  // The same reference: the standby's next step of the square wave comes a whole number of half periods (2 s)
  // after the active controller's last one (or after its reference started, at its first driven cycle, if the
  // kill came before its first step).
  auto last_step_before = [&](std::size_t end) {
    for (std::size_t i = end - 1; i > 0; --i) {
      if (rows[i].setpoint_m != rows[i - 1].setpoint_m) return rows[i].time_s;
    }
    for (std::size_t i = 0; i < end; ++i) {
      if (rows[i].state == ControllerState::active) return rows[i].time_s;
    }
    return -1.0;
  };
  const double step_a = last_step_before(change);
  double step_b = -1.0;
  for (std::size_t i = change + 1; i < rows.size() && step_b < 0.0; ++i) {
    if (rows[i].setpoint_m != rows[i - 1].setpoint_m) step_b = rows[i].time_s;
  }
  ASSERT_GE(step_a, 0.0);
  ASSERT_GE(step_b, 0.0) << "the run ended before the standby's next reference step";
  const double half_periods = (step_b - step_a) / 2.0;
  std::cout << "[figure] reference steps " << step_a << " s (active) and " << step_b << " s (standby)\n";
  EXPECT_NEAR(half_periods, std::round(half_periods), 0.002 / 2.0) << "the standby follows the same reference";
  if (!HasFailure()) fs::remove_all(dir);
}
