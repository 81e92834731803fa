// Switching scheme and gains at runtime (issue 4, item 2), with real processes: `tribo configure` switches the
// running controller from the position-dependent observer to the constant one at a cycle boundary, bumpless,
// the status carries the new scheme and revision, a bad request is refused with the reason, and a monitor that
// joins later learns the configuration in effect (transient local).
#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

TEST(RuntimeConfiguration, TriboConfigureSwitchesTheSchemeAtACycleBoundaryBumplesslyAndALateMonitorLearnsIt) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_configure_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string(), late_log = (dir / "late.log").string();
  const double step_n = 5.0;
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(140 + ::getpid() % 10), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied", "--set", "controller.bumpless_step_n=5",
                                        // strokes every 0.3 s: the table is moving most of the time
                                        "--set", "reference.period_s=0.6"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  const pid_t monitor =
      spawn(with({bin + "/tribo-monitor", "--duration", "11.5", "--out", (dir / "run").string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "11"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "9"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(2100));  // early in the stroke back: the table moves
  EXPECT_EQ(wait_for(spawn(with({bin + "/tribo", "configure", "--scheme", "constant"}), log)), 0) << "see " << log;
  EXPECT_NE(wait_for(spawn(with({bin + "/tribo", "configure", "--k", "0", "--timeout", "1"}), log)), 0)
      << "k = 0 must be refused";
  const pid_t late = spawn(with({bin + "/tribo-monitor", "--no-report", "--duration", "1.5", "--out",
                                 (dir / "late").string()}), late_log);
  EXPECT_EQ(wait_for(late), 0);
  EXPECT_EQ(wait_for(plant), 0);
  EXPECT_EQ(wait_for(controller), 0);
  EXPECT_EQ(wait_for(monitor), 0);

  EXPECT_TRUE(log_has(log, "configuration request for axis 0 refused: observer k must be finite and > 0"))
      << "the refusal and its reason are in the controller's log; see " << log;
  EXPECT_TRUE(log_has(late_log, "controller configuration (machine 0, axis 0, revision 1): scheme constant"))
      << "the late monitor learnt the configuration in effect; see " << late_log;

  const auto rows = tribo::monitor::read_record((dir / "run" / "record.csv").string());
  ASSERT_FALSE(rows.empty()) << "see " << log;
  std::size_t sw = 1;
  while (sw < rows.size() && rows[sw].scheme == rows[sw - 1].scheme) ++sw;
  ASSERT_LT(sw, rows.size()) << "the scheme never changed";
  EXPECT_EQ(rows[sw - 1].scheme, tribo::Scheme::position);
  EXPECT_EQ(rows[sw].scheme, tribo::Scheme::constant);
  // At a cycle boundary: scheme and revision change in the same cycle, and no cycle is missing around it.
  EXPECT_EQ(rows[sw - 1].config_revision, 0u);
  EXPECT_EQ(rows[sw].config_revision, 1u);
  EXPECT_EQ(rows[sw].seq, rows[sw - 1].seq + 1);
  for (std::size_t i = sw; i < rows.size(); ++i) ASSERT_EQ(rows[i].scheme, tribo::Scheme::constant) << "row " << i;
  // Bumpless: from the last command on, at most step_n per cycle while blending.
  std::size_t i = sw;
  do {
    ASSERT_LE(std::fabs(rows[i].command_n - rows[i - 1].command_n), step_n + 1e-9) << "row " << i;
    ++i;
  } while (i < rows.size() && rows[i - 1].blending);
  std::cout << "[figure] scheme switch at v = " << rows[sw].velocity_mps << " m/s: " << (i - sw)
            << " cycles of slew; the compensation went from " << rows[sw - 1].friction_estimate_n << " N to "
            << rows[sw].friction_estimate_n << " N\n";
  if (!HasFailure()) fs::remove_all(dir);
}
