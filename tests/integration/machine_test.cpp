// One machine per sample (issue 15, item 1), with real processes: a controller and a plant that disagree on what
// the machine is never move it. A plant with more axes than the controller serves gets its states refused (the
// controller says how many axes it saw and serves); a plant of another machine never reaches the controller (its
// reader takes its own machine's states only), and the controller says that a plant matched but sent none of its
// machine's. In both the plant applies no
// command, its force stays zero, its fault bits say why (no fresh command), and the controller's log names the
// mismatch.
#include <chrono>
#include <thread>

#include "harness.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {

struct Mismatch {
  const char* name;
  std::vector<std::string> plant_sets;       // what the plant is
  const char* controller_says;               // the controller's log line
};
void PrintTo(const Mismatch& m, std::ostream* os) { *os << m.name; }

class MachineMismatch : public ::testing::TestWithParam<Mismatch> {};
}  // namespace

TEST_P(MachineMismatch, NothingMovesTheTableAndBothSidesSayWhy) {
  const Mismatch m = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("tribo_machine_" + std::string(m.name) + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "controller.log").string(), plant_log = (dir / "plant.log").string();
  const std::string domain = "run.domain_id=" + std::to_string(140 + ::getpid() % 10);
  // The monitor watches the plant's machine: it logs that plant's states (a monitor records one machine).
  std::vector<std::string> monitor_args{bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "4.5",
                                        "--out", dir.string(), "--set", domain};
  const pid_t controller = spawn({bin + "/tribo-controller", "--duration", "4", "--set", domain}, log);
  std::vector<std::string> plant{bin + "/tribo-plant-sim", "--duration", "3", "--set", domain};
  for (const auto& s : m.plant_sets) {
    for (auto* args : {&plant, &monitor_args}) {
      args->push_back("--set");
      args->push_back(s);
    }
  }
  const pid_t monitor = spawn(monitor_args, log);
  const pid_t p = spawn(plant, plant_log);
  EXPECT_EQ(wait_for(p), 0) << "see " << plant_log;
  EXPECT_EQ(wait_for(controller), 0) << "see " << log;
  // No tick answered a state, so none was recorded: the monitor says so and exits 2.
  EXPECT_EQ(wait_for(monitor), 2 << 8) << "see " << log;
  EXPECT_TRUE(log_has(log, "nothing was recorded")) << "see " << log;

  EXPECT_TRUE(log_has(log, m.controller_says)) << "see " << log;
  EXPECT_FALSE(log_has(plant_log, "applying the commands of")) << "the plant applied a command; see " << plant_log;
  const Table s(dir / "plant_state.csv");
  ASSERT_GT(s.rows(), 0u) << "the monitor logged the plant's states";
  for (std::size_t k = 0; k < s.rows(); ++k) {
    ASSERT_EQ(s["applied_force_n"][k], 0.0) << "row " << k;
    ASSERT_EQ(s["command_source"][k], 0.0) << "row " << k;
    ASSERT_TRUE(static_cast<std::uint32_t>(s["fault_flags"][k]) & kStale) << "row " << k;
  }
  if (!HasFailure()) fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(
    Controller, MachineMismatch,
    ::testing::Values(Mismatch{"MoreAxesThanTheControllerServes", {"run.axes=2"}, "with 2 axes refused"},
                      Mismatch{"AnotherMachine", {"run.machine=5"}, "but no state of machine 0 came"}),
    [](const auto& info) { return std::string(info.param.name); });
