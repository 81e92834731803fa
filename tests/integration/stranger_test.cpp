// The table never runs away (issue 14), with real processes: while `tribo up` runs without DDS-Security, a
// stranger (tribo-test-commander --mode stranger) answers every MachineState with +100 N, enabled, in sequence and at
// ownership strength 1000, for 3 s, then leaves. Before issue 14 the plant applied it silently, the table went to
// x = 197 m, the observer diverged (c^ = -1e200) and, once the stranger left, the saturated controller drove the
// table into the far end stop. Now: the plant logs the change of writer with the stranger's name, the controller
// stops the axis and says why, the plant applies nothing but zero force after the stranger has gone, the table
// stays within its end stops, an enable is refused while the table is beyond the soft travel limit, and every
// figure of the run is finite (summary.json strict JSON).
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"
namespace fs = std::filesystem;

namespace {
using tribo::test::log_has;
using tribo::test::spawn;
using tribo::test::Table;
using tribo::test::wait_for;

constexpr std::uint32_t kForeignWriter = 256, kEnvelope = 16 | 32 | 64;  // CONTROLLER_FAULT_*
}  // namespace

TEST(Stranger, AnInsecureRunLogsTheStrangerStopsTheAxisAndNeverDrivesTheTableAfterItLeaves) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_stranger_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR, test_bin = TRIBO_TEST_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::string domain = std::to_string(210 + ::getpid() % 20);
  const pid_t up = spawn({bin + "/tribo", "up", "--duration", "12", "--raw-topics", "--out", (dir / "run").string(),
                          "--set", "run.domain_id=" + domain,
                          // A VM stall of the plant before the stranger comes must not latch the controller first.
                          "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied",
                          // No overspeed trip: the stranger pushes the table all the way into the end stop at 1.4 m,
                          // beyond the soft travel limit (1.3 m), where an enable must be refused.
                          "--set", "plant.max_speed_mps=1000"},
                         log);
  std::this_thread::sleep_for(std::chrono::seconds(5));
  const pid_t stranger = spawn({test_bin + "/tribo-test-commander", "--mode", "stranger", "--force", "100",
                                "--strength", "1000", "--duration", "3", "--domain", domain, "--out",
                                (dir / "stranger_states.csv").string()},
                               log);
  EXPECT_EQ(wait_for(stranger), 0) << "see " << log;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // The operator tries to enable the axis the stranger left beyond the soft travel limit: refused, saying why.
  const int enable = wait_for(spawn({bin + "/tribo", "enable", "controller", "--timeout", "1.5", "--set",
                                     "run.domain_id=" + domain}, log));
  EXPECT_NE(enable, 0) << "an axis outside its envelope was enabled; see " << log;
  EXPECT_TRUE(log_has(log, "enable refused: the axis is outside its envelope (position x = 1.4 m beyond the soft "
                           "travel limit 1.3 m (controller.travel_max_m))")) << log;
  EXPECT_EQ(wait_for(up), 0) << "see " << log;

  // Who drove each period, from the plant's own states.
  const Table states(dir / "run" / "plant_state.csv");
  const auto record = tribo::monitor::read_record((dir / "run" / "record.csv").string());
  ASSERT_GT(states.rows(), 5000u) << "see " << log;
  ASSERT_GT(record.size(), 5000u) << "see " << log;
  const double controller = static_cast<double>(record.front().controller_id);
  std::size_t first_foreign = states.rows(), last_foreign = 0;
  for (std::size_t i = 0; i < states.rows(); ++i) {
    const double src = states["command_source"][i];
    if (src != 0.0 && src != controller) {
      first_foreign = std::min(first_foreign, i);
      last_foreign = i;
    }
  }
  ASSERT_LT(first_foreign, states.rows()) << "the stranger never drove the plant: the test proves nothing; see " << log;
  EXPECT_GT(first_foreign, 1000u) << "the loop ran before the stranger came";

  // The trace: the plant names the stranger; the controller stops the axis, saying why.
  EXPECT_TRUE(log_has(log, "the writer whose commands move the table changed")) << log;
  EXPECT_TRUE(log_has(log, "'tribo-commander'")) << "the plant names the stranger's participant; see " << log;
  EXPECT_TRUE(log_has(log, "STOPPED")) << log;
  std::uint32_t faults = 0;
  for (const auto& r : record) faults |= r.controller_faults;
  EXPECT_TRUE(faults & (kForeignWriter | kEnvelope)) << "faults seen: " << faults;
  EXPECT_EQ(record.back().controller_state, "latched") << "the axis stays latched until an operator enables it";

  // After the stranger's last period the table is never driven: every period from 4 samples on (the plant's own
  // watchdog bound) carries zero force, and the controller's record says it did not drive.
  const double stranger_gone_seq = states["seq"][last_foreign];
  std::size_t after = 0;
  for (std::size_t i = last_foreign + 1; i < states.rows(); ++i) {
    if (states["seq"][i] < stranger_gone_seq + 4) continue;
    EXPECT_EQ(states["applied_force_n"][i], 0.0) << "state " << states["seq"][i];
    ++after;
  }
  EXPECT_GT(after, 1000u) << "the run went on long enough after the stranger left; see " << log;
  for (std::size_t i = 0; i < states.rows(); ++i) {
    ASSERT_GE(states["position_m"][i], -0.3) << "beyond the paper table's end stop";
    ASSERT_LE(states["position_m"][i], 1.4) << "beyond the paper table's end stop";
  }
  EXPECT_EQ(states["position_m"].back(), 1.4) << "the stranger pushed the table into the end stop, and it stayed";

  // Nothing non-finite in what the controller computed and recorded.
  for (const auto& r : record) {
    for (double v : {r.c_hat, r.friction_estimate_n, r.command_n, r.pd_force_n, r.error_m}) {
      ASSERT_TRUE(std::isfinite(v)) << "status row " << r.status_seq;
    }
    ASSERT_GE(r.c_hat, 0.0) << "status row " << r.status_seq;
    ASSERT_LE(r.c_hat, 4.0) << "controller.c_hat_max; status row " << r.status_seq;
  }
  // summary.json is strict JSON (nlohmann refuses NaN and Infinity tokens).
  std::ifstream summary(dir / "run" / "summary.json");
  ASSERT_TRUE(summary.good());
  nlohmann::json parsed;
  EXPECT_NO_THROW(parsed = nlohmann::json::parse(summary)) << "summary.json is not strict JSON";
  EXPECT_TRUE(parsed.is_object());
  if (!HasFailure()) fs::remove_all(dir);
}
