// Swapping the plant under a running controller (issue 4, item 1), with real processes and kill -9: the
// controller notices the loss within 3 periods through the DDS deadline, drives its output to zero and records
// the fault; the new plant (another DDS writer) is latched out until `tribo enable controller`, which is accepted
// once its samples are consistent; the observer resumes from its last c^, and the first commands slew by at most
// controller.bumpless_step_n. Run with controller.plant_loss=resume, so that a stall of this shared VM longer
// than the deadline does not end the run early; a new plant needs the enable in either mode (the latch on loss
// itself is in the unit tests).
#include <signal.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using tribo::ControllerState;
using namespace tribo::test;


TEST(PlantSwap, TheControllerLatchesOnALostPlantAndTakesTheNextOnlyAfterAnEnableBumplessly) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_swap_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const double step_n = 5.0;
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(150 + ::getpid() % 40), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied", "--set", "controller.bumpless_step_n=5"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "12.5",
                                    "--out", dir.string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "11"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant_a = spawn(with({bin + "/tribo-plant-sim"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));  // the table is moving: the stroke is 2 s long
  const std::int64_t kill_ns = now_ns();
  const double kill_s = time_of_day_s();
  kill(plant_a, SIGKILL);
  wait_for(plant_a);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t plant_b = spawn(with({bin + "/tribo-plant-sim", "--duration", "5.5"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  const std::int64_t enable_ns = now_ns();
  const pid_t enable = spawn(with({bin + "/tribo", "enable", "controller"}), log);
  EXPECT_EQ(wait_for(enable), 0) << "tribo enable controller failed; see " << log;
  EXPECT_EQ(wait_for(plant_b), 0);
  EXPECT_EQ(wait_for(controller), 0) << "the controller ran through the swap and stopped cleanly";
  EXPECT_EQ(wait_for(monitor), 0);

  // Detection, from the controller's own account (the deadline callback measures the silence).
  const double detect_ms = loss_detection_ms(log, kill_s - 0.002);
  ASSERT_GE(detect_ms, 0.0) << "the controller did not report the lost plant; see " << log;
  std::cout << "[figure] plant loss detected after " << detect_ms << " ms of silence\n";
  // How soon is a timing figure of this VM (3.03 ms in four runs; a stall makes it longer), printed, not asserted:
  // the invariant is that the controller detected the loss itself and, below, drove nothing until the enable.

  const auto rows = tribo::monitor::read_record((dir / "record.csv").string());
  ASSERT_FALSE(rows.empty()) << "see " << log;
  // Plant A's rows end at the kill; plant B's start after it. The last driven row on A before the kill:
  std::size_t last_a = 0;
  for (std::size_t i = 0; i < rows.size() && rows[i].state_sample_time_ns < kill_ns; ++i) {
    if (rows[i].state == ControllerState::active) last_a = i;
  }
  ASSERT_GT(last_a, 0u) << "the controller never drove plant A";
  const double c_hat_before = rows[last_a].c_hat;
  // Plant B's first row: its sequence starts again (plant A may have sampled once or twice after kill_ns).
  std::size_t first_b = last_a + 1;
  while (first_b < rows.size() && rows[first_b].state_seq > rows[first_b - 1].state_seq) ++first_b;
  ASSERT_LT(first_b, rows.size()) << "no cycle on plant B";
  std::size_t driven_b = first_b;
  for (; driven_b < rows.size() && rows[driven_b].state != ControllerState::active; ++driven_b) {
    ASSERT_EQ(rows[driven_b].command_n, 0.0) << "plant B is not driven before the enable";
    // Once the enable may have come, the supervisor may wait for its consistent samples first (a stall just
    // before it broke their run: the stall injector's run of 2026-12-22); before, the axis is latched, and why.
    if (rows[driven_b].state_sample_time_ns >= enable_ns && rows[driven_b].state == ControllerState::waiting) continue;
    ASSERT_EQ(rows[driven_b].state, ControllerState::latched) << "row " << driven_b;
    ASSERT_EQ(rows[driven_b].faults & 3u, 3u) << "the reasons: plant lost, another plant";
  }
  ASSERT_LT(driven_b, rows.size()) << "the enable never took plant B";
  EXPECT_GE(rows[driven_b].state_sample_time_ns, enable_ns) << "latched until the enable";
  const auto& first = rows[driven_b];
  std::cout << "[figure] plant swap: the controller drove plant B "
            << (static_cast<double>(first.state_sample_time_ns) - static_cast<double>(enable_ns)) * 1e-6
            << " ms after `tribo enable controller` was started\n";
  // Resume: the observer carries on from its last c^ on plant A.
  EXPECT_DOUBLE_EQ(first.c_hat, c_hat_before);
  // Bumpless: from zero, at most step_n per cycle, until the law's own value is reached.
  double last = 0.0;
  std::size_t i = driven_b;
  for (; i < rows.size() && (i == driven_b || rows[i].blending); ++i) {
    ASSERT_LE(std::fabs(rows[i].command_n - last), step_n + 1e-9) << "row " << i;
    last = rows[i].command_n;
  }
  EXPECT_LT(i, rows.size()) << "the blend ended";

  // What plant B applied: zero force until the controller's first enabled command.
  const Table states(dir / "plant_state.csv");
  const auto& t = states["sample_time_ns"];
  const auto& f = states["applied_force_n"];
  const auto& seq = states["seq"];
  std::size_t b_start = 1;  // plant B's first sample: the sequence starts again after the kill
  while (b_start < states.rows() && !(t[b_start] > static_cast<double>(kill_ns) && seq[b_start] < seq[b_start - 1])) {
    ++b_start;
  }
  std::size_t checked = 0;
  for (std::size_t k = b_start; k < states.rows(); ++k) {
    if (t[k] < static_cast<double>(first.state_sample_time_ns)) {
      ASSERT_EQ(f[k], 0.0) << "plant B moved before the enable, at sample " << k;
      ++checked;
    }
  }
  EXPECT_GT(checked, 0u);
  if (!HasFailure()) fs::remove_all(dir);
}
