// A stop is never lost (issue 25, item 6): a SIGINT sent while a process still loads its libraries (before main()
// runs, 5-10 ms for the DDS processes) used to be lost when the starter ignored SIGINT, or to kill the process
// without its teardown. Each process now installs its handlers first thing, and its starter (tribo up, this
// harness) spawns it with SIGINT and SIGTERM blocked until it has, so the stop waits and is honoured: the process
// runs its teardown and exits 0. Each runs with no duration, so a lost stop hangs the test until ctest's timeout.
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <thread>

#include "harness.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

TEST(Stop, ASigintSentWhileEachProcessStartsIsHonouredWithItsTeardown) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_stop_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string domain = "run.domain_id=" + std::to_string(30 + ::getpid() % 10);
  const std::vector<std::pair<std::string, std::vector<std::string>>> processes{
      {"plant-sim", {bin + "/tribo-plant-sim", "--set", domain}},
      {"controller", {bin + "/tribo-controller", "--set", domain}},
      {"monitor", {bin + "/tribo-monitor", "--no-report", "--out", (dir / "run").string(), "--set", domain}},
  };
  for (const auto& [name, args] : processes) {
    for (int delay_us : {0, 2000, 8000}) {
      const std::string log = (dir / (name + std::to_string(delay_us) + ".log")).string();
      const pid_t pid = spawn(args, log);
      std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
      ASSERT_EQ(::kill(pid, SIGINT), 0);
      const int status = wait_for(pid);
      EXPECT_FALSE(WIFSIGNALED(status)) << name << " after " << delay_us << " us: killed by signal "
                                        << WTERMSIG(status) << " instead of stopping; see " << log;
      // The monitor exits 2 when it recorded nothing, which it cannot have here; the others 0.
      EXPECT_TRUE(WIFEXITED(status) && (WEXITSTATUS(status) == 0 || (name == "monitor" && WEXITSTATUS(status) == 2)))
          << name << " after " << delay_us << " us; see " << log;
    }
  }
  if (!HasFailure()) fs::remove_all(dir);
}

// A controller (or a monitor) stopped while its plant runs on: the cycle goes on answering states until the
// participant is deleted, and its status helper used to drain that endless stream for good, so a SIGTERM (a
// service manager's stop, a restart in `tribo soak`) never ended the process (found by the soak, 2026-12-22). Now
// each stops, with status 0, while the plant keeps publishing; a hang fails at ctest's timeout.
TEST(Stop, AControllerAndAMonitorStopWhileTheirPlantRunsOn) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_stop_running_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::string domain = "run.domain_id=" + std::to_string(20 + ::getpid() % 10);
  const pid_t monitor = spawn({bin + "/tribo-monitor", "--no-report", "--out", (dir / "run").string(), "--set", domain},
                              log);
  const pid_t controller = spawn({bin + "/tribo-controller", "--set", domain}, log);
  const pid_t plant = spawn({bin + "/tribo-plant-sim", "--set", domain}, log);
  // Until the controller drives (a condition, with a generous bound for a busy host).
  for (int i = 0; i < 600 && !log_has(log, "[controller] [info] axis 0: driving the plant"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(log_has(log, "[controller] [info] axis 0: driving the plant")) << "see " << log;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(::kill(controller, SIGTERM), 0);
  const int c = wait_for(controller);
  EXPECT_TRUE(WIFEXITED(c) && WEXITSTATUS(c) == 0) << "the controller stopped cleanly; see " << log;
  ASSERT_EQ(::kill(monitor, SIGTERM), 0);
  const int m = wait_for(monitor);
  EXPECT_TRUE(WIFEXITED(m) && WEXITSTATUS(m) == 0) << "the monitor stopped cleanly; see " << log;
  ASSERT_EQ(::kill(plant, SIGTERM), 0);
  const int p = wait_for(plant);
  EXPECT_TRUE(WIFEXITED(p) && WEXITSTATUS(p) == 0) << "see " << log;
  EXPECT_TRUE(log_has(log, "[controller] [info] stopped after")) << "its teardown ran; see " << log;
  if (!HasFailure()) fs::remove_all(dir);
}

// `tribo up` killed outright (SIGKILL, its terminal closed, a pipe it wrote to gone): its children used to run on,
// the controller driving the table with nobody left to stop it. Each now stops itself, with its teardown, once its
// parent is no longer `tribo up`, and the monitor still writes its record and report.
TEST(Stop, TheProcessesOfAKilledTriboUpStopThemselvesAndTheRecordIsKept) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_stop_orphans_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string log = (dir / "up.log").string();
  const std::string domain = "run.domain_id=" + std::to_string(40 + ::getpid() % 10);
  const pid_t up = spawn({std::string(TRIBO_BIN_DIR) + "/tribo", "up", "--out", (dir / "run").string(), "--set",
                          domain, "--set", "run.foxglove_port=0"},
                         log);
  for (int i = 0; i < 600 && !log_has(log, "[controller] [info] axis 0: driving the plant"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(log_has(log, "[controller] [info] axis 0: driving the plant")) << "see " << log;
  ASSERT_EQ(::kill(up, SIGKILL), 0);
  wait_for(up);
  const std::vector<std::string> ends{"[plant-sim] [info] stopped at", "[controller] [info] stopped after",
                                      "[monitor] [info] recorded", "report: "};
  auto all_ended = [&] {
    for (const auto& e : ends) {
      if (!log_has(log, e)) return false;
    }
    return true;
  };
  for (int i = 0; i < 1200 && !all_ended(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (const auto& e : ends) EXPECT_TRUE(log_has(log, e)) << "no \"" << e << "\"; see " << log;
  for (const char* p : {"plant-sim", "controller", "monitor"}) {
    EXPECT_TRUE(log_has(log, std::string("[") + p + "] [warning] tribo up (process " + std::to_string(up) +
                                 ") is gone: stopping"))
        << p << "; see " << log;
  }
  EXPECT_TRUE(fs::exists(dir / "run" / "summary.json")) << "see " << log;
  if (!HasFailure()) fs::remove_all(dir);
}
