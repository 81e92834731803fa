// A plant that no stranger keeps (issues 14 and 25), with real processes: while `tribo up` runs without
// DDS-Security, a stranger (tribo-test-commander --mode stranger, which announces no controller on its writer)
// answers every MachineState with +100 N, enabled, in sequence and at ownership strength 1000, for 3 s, then leaves.
// Before issue 14 the plant applied it silently and the table went to x = 197 m; before issue 25 it still obeyed
// it, and the table ran into the end stop. Now the plant refuses the stranger's first command: zero force at once,
// latched, the stranger named in its log, the table at rest inside its soft travel; after the stranger has gone the
// plant stays latched until `tribo enable plant`, and then the controller drives again. The run is in lockstep paced
// at the period (tribo up --lockstep --realtime-pace): a stall of this host pauses the table instead of letting it
// overshoot into the speed envelope before the stranger comes (CI, 2026-12-21). Every figure is finite.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"
namespace fs = std::filesystem;

namespace {
using tribo::test::log_has;
using tribo::test::spawn;
using tribo::test::Table;
using tribo::test::wait_for;

constexpr std::uint32_t kStranger = 512, kLatched = 8;  // PLANT_FAULT_*
}  // namespace

TEST(Stranger, APlantRefusesAStrangerAtOnceHoldsTheTableAtRestAndObeysItsControllerOnlyAfterAnEnable) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_stranger_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR, test_bin = TRIBO_TEST_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::string domain = std::to_string(210 + ::getpid() % 20);
  const pid_t up = spawn({bin + "/tribo", "up", "--lockstep", "--realtime-pace", "--duration", "12", "--raw-topics",
                          "--out", (dir / "run").string(), "--set", "run.domain_id=" + domain,
                          "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied"},
                         log);
  std::this_thread::sleep_for(std::chrono::seconds(5));
  const pid_t stranger = spawn({test_bin + "/tribo-test-commander", "--mode", "stranger", "--force", "100",
                                "--strength", "1000", "--duration", "3", "--domain", domain, "--out",
                                (dir / "stranger_states.csv").string()},
                               log);
  EXPECT_EQ(wait_for(stranger), 0) << "see " << log;
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_EQ(wait_for(spawn({bin + "/tribo", "enable", "plant", "--set", "run.domain_id=" + domain}, log)), 0)
      << "the operator's enable after the stranger left; see " << log;
  EXPECT_EQ(wait_for(up), 0) << "see " << log;

  // Who drove each period, from the plant's own states.
  const Table states(dir / "run" / "plant_state.csv");
  const auto record = tribo::monitor::read_record((dir / "run" / "record.csv").string());
  ASSERT_GT(states.rows(), 0u) << "see " << log;
  ASSERT_FALSE(record.empty()) << "see " << log;
  const double controller = static_cast<double>(record.front().controller_id);
  std::size_t refused = states.rows();
  for (std::size_t i = 0; i < states.rows(); ++i) {
    ASSERT_TRUE(states["command_source"][i] == 0.0 || states["command_source"][i] == controller)
        << "state " << states["seq"][i] << ": the plant applied another writer's command";
    const auto flags = static_cast<std::uint32_t>(states["fault_flags"][i]);
    if ((flags & kStranger) && refused == states.rows()) refused = i;
  }
  ASSERT_LT(refused, states.rows()) << "the plant never saw the stranger: the test proves nothing; see " << log;
  bool drove_before = false;
  for (std::size_t i = 0; i < refused; ++i) drove_before = drove_before || states["applied_force_n"][i] != 0.0;
  EXPECT_TRUE(drove_before) << "the controller drove before the stranger came";

  // From the refusal on, zero force and latched until the enable; the stranger was refused at its first command,
  // so the period that ends with the first state flagged is the last that can carry the controller's force.
  std::size_t released = states.rows();
  for (std::size_t i = refused + 1; i < states.rows(); ++i) {
    const auto flags = static_cast<std::uint32_t>(states["fault_flags"][i]);
    if (!(flags & kLatched)) {
      released = i;
      break;
    }
    ASSERT_EQ(states["applied_force_n"][i], 0.0) << "state " << states["seq"][i] << " while latched";
  }
  ASSERT_LT(released, states.rows()) << "tribo enable plant did not clear the latch; see " << log;
  // Not released while the stranger wrote: the last state it answered came before the release (in the plant's own
  // count of ticks).
  const Table seen(dir / "stranger_states.csv");
  ASSERT_GT(seen.rows(), 0u) << "the stranger saw no state; see " << log;
  const double stranger_last = *std::max_element(seen["seq"].begin(), seen["seq"].end());
  EXPECT_GT(states["seq"][released], stranger_last) << "released only after the stranger had gone";
  // The table came to rest inside its soft travel (controller.travel_*: -0.2 .. 1.3 m on the paper's table).
  const double x_rest = states["position_m"][released - 1], v_rest = states["velocity_mps"][released - 1];
  std::cout << "[figure] the stranger was refused at state " << states["seq"][refused] << "; the table at rest at x = "
            << x_rest << " m (v = " << v_rest << " m/s) when the enable released it at state "
            << states["seq"][released] << "\n";
  EXPECT_EQ(v_rest, 0.0) << "at rest";
  EXPECT_GT(x_rest, -0.2);
  EXPECT_LT(x_rest, 1.3);
  bool drove_after = false;
  for (std::size_t i = released; i < states.rows(); ++i) drove_after = drove_after || states["applied_force_n"][i] != 0.0;
  EXPECT_TRUE(drove_after) << "after the enable the controller drives again; see " << log;

  // The trace: the plant names the stranger it refused.
  EXPECT_TRUE(log_has(log, "commands refused")) << log;
  EXPECT_TRUE(log_has(log, "the last from 'tribo-commander'")) << "the plant names the stranger; see " << log;
  EXPECT_TRUE(log_has(log, "STRANGER")) << log;

  // Nothing non-finite in what the controller computed and recorded.
  for (const auto& r : record) {
    for (double v : {r.c_hat, r.friction_estimate_n, r.command_n, r.pd_force_n, r.error_m}) {
      ASSERT_TRUE(std::isfinite(v)) << "status row " << r.seq;
    }
    ASSERT_GE(r.c_hat, 0.0) << "status row " << r.seq;
    ASSERT_LE(r.c_hat, 4.0) << "controller.c_hat_max; status row " << r.seq;
  }
  // summary.json is strict JSON (nlohmann refuses NaN and Infinity tokens).
  std::ifstream summary(dir / "run" / "summary.json");
  ASSERT_TRUE(summary.good());
  nlohmann::json parsed;
  EXPECT_NO_THROW(parsed = nlohmann::json::parse(summary)) << "summary.json is not strict JSON";
  EXPECT_TRUE(parsed.is_object());
  if (!HasFailure()) fs::remove_all(dir);
}
