// The plant protects itself from bad commands (issue 4, item 4), with real processes: a controller that turns
// bad (tribo-test-commander) after 1.5 s of good commands gets the force zeroed within 3 periods, the plant
// latched, and the reason reported in the state's fault bits; a controller frozen with SIGSTOP gets the same
// from the watchdog, and waking it up does not release the latch.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <regex>
#include <thread>

#include "harness.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {

struct Case {
  const char* mode;
  std::uint32_t reason;
};

// The state whose answer was the first bad command, from the commander's log.
std::uint64_t first_bad_state(const std::string& log) {
  std::ifstream in(log);
  std::string line;
  const std::regex re("bad commands \\([\\w-]+\\) from the answer to state (\\d+)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, re)) return std::stoull(m[1]);
  }
  return 0;
}

// A latching plant and a commander that turns bad (--mode) after 1.5 s of good commands, 4 s in all, in `dir`
// (processes.log, states.csv). Returns the state whose answer was the first bad command, 0 if it never turned.
// The plant runs in lockstep, paced at the period (issue 25): its watchdog counts ticks, and a tick waits up to
// 0.1 s for its answer, so a stall of this host in the good stretch is no stale command (beside a chaos soak, a
// realtime plant latched stale at its third state). It is stopped once the commander has finished.
std::uint64_t run_bad_commander(const fs::path& dir, const std::string& mode) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string log = (dir / "processes.log").string();
  const std::string domain = std::to_string(60 + ::getpid() % 40);
  const pid_t plant = spawn({std::string(TRIBO_BIN_DIR) + "/tribo-plant-sim", "--duration", "60", "--set",
                             "run.domain_id=" + domain, "--set", "plant.latch_faults=on", "--set",
                             "plant.clock=lockstep", "--set", "plant.lockstep_pace=on"}, log);
  // The commander runs SCHED_FIFO as a controller does (chrt; its DDS threads inherit it): a commander stalled by the
  // VM for 3 periods in its good stretch would latch the plant as stale before its bad commands, and the test
  // would check nothing.
  const pid_t commander = spawn({"/usr/bin/chrt", "-f", "70", std::string(TRIBO_TEST_BIN_DIR) + "/tribo-test-commander", "--mode", mode, "--good",
                                 "1.5", "--duration", "4", "--domain", domain, "--out", (dir / "states.csv").string()},
                                log);
  EXPECT_EQ(wait_for(commander), 0);
  ::kill(plant, SIGINT);
  EXPECT_EQ(wait_for(plant), 0);
  return first_bad_state(log);
}
}  // namespace

class BadCommands : public ::testing::TestWithParam<Case> {};

TEST_P(BadCommands, ZeroTheForceWithinThreePeriodsLatchAndSayWhy) {
  const Case c = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("tribo_bad_" + std::string(c.mode) + std::to_string(::getpid()));
  const std::string log = (dir / "processes.log").string();
  const std::uint64_t n = run_bad_commander(dir, c.mode);
  ASSERT_GT(n, 0u) << "the commander never turned bad after its good stretch; see " << log;
  const Table s(dir / "states.csv");
  const auto& seq = s["seq"];
  const auto& force = s["applied_force_n"];
  const auto& flags = s["fault_flags"];
  bool drove = false, saw_reason = false, rejected = false;
  double latched_early = -1.0;
  std::size_t after = 0;
  for (std::size_t k = 0; k < s.rows(); ++k) {
    if (seq[k] < static_cast<double>(n)) {
      drove = drove || std::fabs(force[k] - 1.0) < 1e-9;  // the good commands were applied
      if (!drove && (static_cast<std::uint32_t>(flags[k]) & kLatched)) latched_early = seq[k];
      continue;
    }
    const auto f = static_cast<std::uint32_t>(flags[k]);
    if (seq[k] >= static_cast<double>(n + 3)) {
      ++after;
      ASSERT_EQ(force[k], 0.0) << c.mode << ": state " << seq[k] << ", first bad command answered " << n;
      ASSERT_TRUE(f & kLatched) << c.mode << ": state " << seq[k];
      // When the first bad command arrives is the commander's timing (one CI run: 4 periods late, after a stall
      // had latched the plant as stale); once the plant has refused one, the latch keeps the reason.
      if (rejected) {
        ASSERT_TRUE(f & kRejected) << c.mode << ": the reason was dropped at state " << seq[k];
      }
    }
    rejected = rejected || (f & kRejected);
    saw_reason = saw_reason || (f & c.reason);
  }
  EXPECT_TRUE(drove) << "the plant applied the good commands first"
                     << (latched_early >= 0 ? " (it latched at state " + std::to_string(latched_early) + ")" : "");
  EXPECT_GT(after, 0u) << "the plant sampled on after the bad stream began";
  EXPECT_TRUE(saw_reason) << c.mode << ": the reason bit " << c.reason << " was reported";
  EXPECT_TRUE(rejected) << c.mode << ": the plant reported the refusal";
  if (!HasFailure()) fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Plant, BadCommands,
                         ::testing::Values(Case{"nan", kNonFinite}, Case{"inf", kNonFinite},
                                           Case{"huge", kOutOfRange}, Case{"regress", kSequence}),
                         [](const auto& info) { return std::string(info.param.mode); });

// A whole machine command that is not this plant's is never applied: one with another axis count is refused whole
// (the plant counts it and says which); one for another machine never reaches the plant at all (its command reader
// takes its own machine's only: on a domain of several machines the others' commands are not its business). In
// both its watchdog takes the safe action (stale).
class ForeignMachineCommands : public ::testing::TestWithParam<const char*> {};

TEST_P(ForeignMachineCommands, AreNeverAppliedAndTheWatchdogZeroesTheForce) {
  const std::string mode = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("tribo_machine_" + mode + std::to_string(::getpid()));
  const std::string log = (dir / "processes.log").string();
  const std::uint64_t n = run_bad_commander(dir, mode);
  ASSERT_GT(n, 0u) << "the commander never turned bad after its good stretch; see " << log;
  const Table s(dir / "states.csv");
  const auto& seq = s["seq"];
  const auto& force = s["applied_force_n"];
  const auto& flags = s["fault_flags"];
  const auto& refused = s["commands_refused"];
  bool drove = false;
  std::size_t after = 0;
  double refused_before = -1.0, refused_last = 0.0, latched_early = -1.0;
  for (std::size_t k = 0; k < s.rows(); ++k) {
    if (seq[k] < static_cast<double>(n)) {
      drove = drove || std::fabs(force[k] - 1.0) < 1e-9;
      if (!drove && (static_cast<std::uint32_t>(flags[k]) & kLatched)) latched_early = seq[k];
      refused_before = refused[k];
      continue;
    }
    refused_last = refused[k];
    if (seq[k] < static_cast<double>(n + 4)) continue;
    ++after;
    ASSERT_EQ(force[k], 0.0) << mode << ": state " << seq[k] << ", first foreign command answered " << n;
    ASSERT_TRUE(static_cast<std::uint32_t>(flags[k]) & kLatched) << mode << ": state " << seq[k];
    ASSERT_TRUE(static_cast<std::uint32_t>(flags[k]) & kStale) << mode << ": the safe action's reason, state " << seq[k];
  }
  EXPECT_TRUE(drove) << "the plant applied the good commands first"
                     << (latched_early >= 0 ? " (it latched at state " + std::to_string(latched_early) + ")" : "");
  EXPECT_EQ(refused_before, 0.0) << "no good command was refused";
  EXPECT_GT(after, 0u) << "the plant sampled on after the foreign stream began";
  if (mode == "other-machine") {
    EXPECT_EQ(refused_last, 0.0) << "another machine's commands never reached the plant";
    EXPECT_FALSE(log_has(log, "refused")) << "see " << log;
  } else {
    // One command per state after the switch (the commander answers each; in lockstep none of them is an answer,
    // so each tick waits its timeout): all of them counted, the last state's own answer not yet.
    EXPECT_GE(refused_last - refused_before, static_cast<double>(after))
        << mode << ": the plant counts what it refused";
    EXPECT_TRUE(log_has(log, "commands with 2 axes refused")) << "the plant's log says which; see " << log;
  }
  if (!HasFailure()) fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Plant, ForeignMachineCommands, ::testing::Values("other-machine", "axis-count"),
                         [](const auto& info) { return std::string(info.param) == "other-machine" ? "OtherMachine"
                                                                                                   : "AxisCount"; });

TEST(PlantProtection, AControllerFrozenWithSigstopGetsTheForceZeroedAndStaysLatchedWhenItWakes) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_sigstop_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(100 + ::getpid() % 10), "--set",
                                        "plant.latch_faults=on", "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "9",
                                    "--out", dir.string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "8"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "6"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  const std::int64_t stop_ns = now_ns();
  kill(controller, SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  kill(controller, SIGCONT);
  EXPECT_EQ(wait_for(plant), 0);
  EXPECT_EQ(wait_for(controller), 0);
  EXPECT_EQ(wait_for(monitor), 0);

  const Table s(dir / "plant_state.csv");
  const auto& t = s["sample_time_ns"];
  const auto& seq = s["seq"];
  const auto& answered = s["answered_seq"];
  const auto& force = s["applied_force_n"];
  const auto& flags = s["fault_flags"];
  std::size_t k = 0;
  while (k < s.rows() && t[k] < static_cast<double>(stop_ns)) ++k;
  ASSERT_GT(k, 0u) << "see " << log;
  ASSERT_LT(k, s.rows());
  // The last command that arrived before the stop answered state j; from sample j + 4 on the watchdog has
  // zeroed the force (as in the kill -9 test), and the plant stays latched to the end, SIGCONT or not.
  const double j = answered[k];
  std::size_t checked = 0;
  for (std::size_t i = k; i < s.rows(); ++i) {
    if (seq[i] < j + 4) continue;
    ASSERT_EQ(force[i], 0.0) << "state " << seq[i] << ", last command before the stop answered " << j;
    ASSERT_TRUE(static_cast<std::uint32_t>(flags[i]) & kLatched) << "state " << seq[i];
    ++checked;
  }
  EXPECT_GT(checked, 0u) << "latched from the stop to the end of the run, through the SIGCONT";
  bool stale = false;
  for (std::size_t i = k; i < s.rows() && i < k + 20; ++i) stale = stale || (static_cast<std::uint32_t>(flags[i]) & kStale);
  EXPECT_TRUE(stale) << "the reason reported is a stale stream";
  if (!HasFailure()) fs::remove_all(dir);
}
