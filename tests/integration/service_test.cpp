// systemd's notify protocol as tribo's services speak it (dds/service.hpp), against a socket standing in for
// systemd's: $NOTIFY_SOCKET and $WATCHDOG_USEC as systemd sets them for a Type=notify unit with WatchdogSec=.
// READY=1 only once the process is ready (the controller: once a plant matched), WATCHDOG=1 while its real-time
// loop runs, none while that loop's thread is stopped (ptrace: the one thread, not the process), and again once it
// runs; STOPPING=1 at the end. The assertions count messages; no wall-clock bound of this VM is asserted.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/ptrace.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"
namespace fs = std::filesystem;
using tribo::ControllerState;

namespace {
using tribo::test::log_has;
using tribo::test::now_ns;
using tribo::test::spawn;
using tribo::test::wait_for;

constexpr const char* kWatchdogUsec = "200000";  // WatchdogSec=200ms: a feed every 100 ms

// The socket systemd would listen on.
class NotifySocket {
 public:
  explicit NotifySocket(const fs::path& path) : path_(path.string()) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path_.copy(addr.sun_path, sizeof addr.sun_path - 1);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << path_;
  }
  ~NotifySocket() { ::close(fd_); }
  const std::string& path() const { return path_; }

  // Discards what has arrived so far.
  void drain() {
    char buf[4096];
    while (::recv(fd_, buf, sizeof buf, MSG_DONTWAIT) > 0) {
    }
  }

  // Every message received within timeout_ms, or until one contains `until`.
  std::vector<std::string> receive(int timeout_ms, const std::string& until = "") {
    std::vector<std::string> got;
    const std::int64_t end = now_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    for (std::int64_t left = end - now_ns(); left > 0; left = end - now_ns()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left / 1'000'000) + 1) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) continue;
      got.emplace_back(buf, static_cast<std::size_t>(n));
      if (!until.empty() && got.back().find(until) != std::string::npos) break;
    }
    return got;
  }

 private:
  std::string path_;
  int fd_ = -1;
};

std::size_t count(const std::vector<std::string>& messages, const std::string& text) {
  return static_cast<std::size_t>(std::count_if(messages.begin(), messages.end(), [&](const std::string& m) {
    return m.find(text) != std::string::npos;
  }));
}

// Receives until `n` messages containing `text` arrived or timeout_ms passed; returns how many did.
std::size_t wait_for_messages(NotifySocket& s, const std::string& text, std::size_t n, int timeout_ms) {
  std::size_t seen = 0;
  const std::int64_t end = now_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
  while (seen < n && now_ns() < end) seen += count(s.receive(static_cast<int>((end - now_ns()) / 1'000'000), text), text);
  return seen;
}

// A process started with the notify environment of a Type=notify unit (the test's own environment stays clean).
pid_t spawn_notified(const std::vector<std::string>& args, const std::string& log, const NotifySocket& s) {
  ::setenv("NOTIFY_SOCKET", s.path().c_str(), 1);
  ::setenv("WATCHDOG_USEC", kWatchdogUsec, 1);
  const pid_t pid = spawn(args, log);
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  return pid;
}

// The thread of `pid` whose name is `name` (pthread_setname_np), or -1.
pid_t thread_named(pid_t pid, const std::string& name) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    for (const auto& task : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
      std::ifstream comm(task.path() / "comm");
      std::string n;
      std::getline(comm, n);
      if (n == name) return static_cast<pid_t>(std::stoi(task.path().filename().string()));
    }
    ::usleep(50'000);
  }
  return -1;
}

// Stops one thread, not its process (PTRACE_INTERRUPT), until destroyed or resumed.
class StoppedThread {
 public:
  explicit StoppedThread(pid_t tid) : tid_(tid) {
    stopped_ = ::ptrace(PTRACE_SEIZE, tid_, nullptr, nullptr) == 0 &&
               ::ptrace(PTRACE_INTERRUPT, tid_, nullptr, nullptr) == 0;
    int status = 0;
    stopped_ = stopped_ && ::waitpid(tid_, &status, __WALL) == tid_ && WIFSTOPPED(status);
  }
  ~StoppedThread() { resume(); }
  bool stopped() const { return stopped_; }
  void resume() {
    if (stopped_) ::ptrace(PTRACE_DETACH, tid_, nullptr, nullptr);
    stopped_ = false;
  }

 private:
  pid_t tid_;
  bool stopped_ = false;
};

// The watchdog feed of `pid` stops while the thread `tid` is stopped (at most the feed already decided when the
// thread stopped gets through: feeding on would send about 20 in these 2 s) and comes back once it runs.
void expect_feed_follows_thread(NotifySocket& s, pid_t tid, const std::string& log) {
  ASSERT_GT(tid, 0);
  StoppedThread stop(tid);
  ASSERT_TRUE(stop.stopped()) << "could not stop thread " << tid;
  s.drain();
  const auto while_stopped = s.receive(2000);
  EXPECT_LE(count(while_stopped, "WATCHDOG=1"), 2u) << "the watchdog was fed while the real-time loop stood still";
  stop.resume();
  EXPECT_GE(wait_for_messages(s, "WATCHDOG=1", 1, 10000), 1u) << "no feed after the loop ran again; see " << log;
  // The log line follows the message it explains (the process's output reaches the file when it is flushed).
  auto logged = [&](const std::string& text) {
    for (int i = 0; i < 100 && !log_has(log, text); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return log_has(log, text);
  };
  EXPECT_TRUE(logged("the real-time loop has not run for")) << log;
  EXPECT_TRUE(logged("the real-time loop runs again")) << log;
}

struct RunDir {
  explicit RunDir(const std::string& name) : path(fs::temp_directory_path() / (name + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  fs::path path;
};

}  // namespace

TEST(Service, ThePlantIsReadyOnceItsClockRunsAndFeedsTheWatchdogOnlyWhileTheClockThreadRuns) {
  RunDir dir("tribo_service_plant_");
  const std::string bin = TRIBO_BIN_DIR, log = (dir.path / "processes.log").string();
  NotifySocket notify(dir.path / "notify");
  const pid_t plant = spawn_notified({bin + "/tribo-plant-sim", "--duration", "30", "--set",
                                      "run.domain_id=" + std::to_string(225 + ::getpid() % 8)},
                                     log, notify);
  const auto start = notify.receive(20000, "READY=1");
  ASSERT_EQ(count(start, "READY=1"), 1u) << "no READY=1; see " << log;
  EXPECT_GE(count(start, "STATUS=starting the table's clock"), 1u) << "no STATUS= before READY=1";
  EXPECT_EQ(wait_for_messages(notify, "WATCHDOG=1", 3, 10000), 3u) << "no watchdog feed while the clock runs";
  // The clock loop is the main thread.
  expect_feed_follows_thread(notify, plant, log);
  kill(plant, SIGTERM);
  EXPECT_EQ(wait_for(plant), 0);
  EXPECT_GE(count(notify.receive(500), "STOPPING=1"), 1u) << "no STOPPING=1 at the end";
  if (!HasFailure()) fs::remove_all(dir.path);
}

TEST(Service, TheControllerIsReadyOnlyOnceAPlantMatchedAndFeedsTheWatchdogWhileItsPlantWatchdogRuns) {
  RunDir dir("tribo_service_controller_");
  const std::string bin = TRIBO_BIN_DIR, log = (dir.path / "processes.log").string();
  const std::string domain = "run.domain_id=" + std::to_string(225 + ::getpid() % 8);
  NotifySocket notify(dir.path / "notify");
  const pid_t controller = spawn_notified({bin + "/tribo-controller", "--duration", "40", "--set", domain}, log, notify);
  // Alone on its domain for 3 s: its loop runs (fed), but it is not ready.
  const auto alone = notify.receive(3000);
  EXPECT_EQ(count(alone, "READY=1"), 0u) << "ready without a plant";
  EXPECT_GE(count(alone, "STATUS=waiting for a plant"), 1u);
  EXPECT_GE(count(alone, "WATCHDOG=1"), 1u) << "its plant watchdog runs without a plant: fed";
  const pid_t plant = spawn({bin + "/tribo-plant-sim", "--duration", "35", "--set", domain}, log);
  EXPECT_GE(count(notify.receive(20000, "READY=1"), "READY=1"), 1u) << "no READY=1 once the plant matched; see " << log;
  expect_feed_follows_thread(notify, thread_named(controller, "tribo-watchdog"), log);
  kill(controller, SIGTERM);
  kill(plant, SIGTERM);
  EXPECT_EQ(wait_for(controller), 0);
  EXPECT_EQ(wait_for(plant), 0);
  if (!HasFailure()) fs::remove_all(dir.path);
}

namespace {

// The ExecStart= of a generated unit as an argument list for this build tree: its binary from TRIBO_BIN_DIR, its
// /etc/tribo/tribo.yaml from packaging/etc/, without the $TRIBO_OPTIONS of /etc/default/tribo.
std::vector<std::string> unit_command(const std::string& unit) {
  std::ifstream in(std::string(TRIBO_UNIT_DIR) + "/" + unit);
  std::string line, exec;
  while (std::getline(in, line)) {
    if (line.rfind("ExecStart=", 0) == 0) exec = line.substr(10);
  }
  std::vector<std::string> args;
  std::istringstream words(exec);
  for (std::string w; words >> w;) {
    if (w == "$TRIBO_OPTIONS") continue;
    if (args.empty()) w = std::string(TRIBO_BIN_DIR) + "/" + fs::path(w).filename().string();
    if (fs::path(w).filename() == "tribo.yaml") w = std::string(TRIBO_SOURCE_DIR) + "/packaging/etc/tribo.yaml";
    args.push_back(w);
  }
  return args;
}

}  // namespace

// A controller that systemd starts, or restarts after it died (Restart=on-failure), never drives on its own: with
// the unit's own command line it waits until `tribo enable controller`, both times. Counted in the record: no
// cycle sampled before an enable was asked is driven.
TEST(Service, AControllerStartedOrRestartedByItsUnitWaitsForAnEnableBeforeItDrives) {
  RunDir dir("tribo_service_restart_");
  const std::string bin = TRIBO_BIN_DIR, log = (dir.path / "processes.log").string();
  const std::vector<std::string> domain{"--set", "run.domain_id=" + std::to_string(225 + ::getpid() % 8)};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), domain.begin(), domain.end());
    return args;
  };
  std::vector<std::string> controller_cmd = with(unit_command("tribo-controller.service"));
  ASSERT_GE(controller_cmd.size(), 4u);
  ASSERT_NE(std::find(controller_cmd.begin(), controller_cmd.end(), "controller.start=enable"), controller_cmd.end())
      << "the unit does not force controller.start=enable";
  controller_cmd.insert(controller_cmd.end(), {"--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied"});
  const pid_t monitor =
      spawn(with({bin + "/tribo-monitor", "--no-report", "--duration", "20", "--out", dir.path.string()}), log);
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "20"}), log);
  auto enable = [&] {
    const std::int64_t asked_ns = now_ns();
    EXPECT_EQ(wait_for(spawn(with({bin + "/tribo", "enable", "controller"}), log)), 0) << log;
    return asked_ns;
  };
  pid_t controller = spawn(controller_cmd, log);
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const std::int64_t first_enable_ns = enable();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  kill(controller, SIGKILL);  // dies: systemd restarts it with the same command line
  wait_for(controller);
  const std::int64_t restart_ns = now_ns();
  controller = spawn(controller_cmd, log);
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const std::int64_t second_enable_ns = enable();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  kill(controller, SIGTERM);
  EXPECT_EQ(wait_for(controller), 0);
  kill(plant, SIGTERM);
  kill(monitor, SIGTERM);
  wait_for(plant);
  EXPECT_EQ(wait_for(monitor), 0);

  // The record: each controller's rows begin where the status sequence restarts.
  const auto rows = tribo::monitor::read_record((dir.path / "record.csv").string());
  ASSERT_FALSE(rows.empty()) << log;
  std::size_t controllers = 1, waiting[2] = {0, 0}, driven_early[2] = {0, 0}, driven[2] = {0, 0};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i > 0 && rows[i].seq < rows[i - 1].seq) ++controllers;
    if (controllers > 2) break;
    const std::size_t c = controllers - 1;
    const std::int64_t enabled_ns = c == 0 ? first_enable_ns : second_enable_ns;
    if (rows[i].state == ControllerState::waiting) ++waiting[c];
    if (rows[i].state == ControllerState::active) {
      ++driven[c];
      if (rows[i].state_sample_time_ns < enabled_ns) ++driven_early[c];
    }
    if (c == 1) {
      EXPECT_GE(rows[i].state_sample_time_ns, restart_ns) << "row " << i << " is not the restarted controller's";
    }
  }
  ASSERT_EQ(controllers, 2u) << "the started and the restarted controller; see " << log;
  for (std::size_t c = 0; c < 2; ++c) {
    EXPECT_GT(waiting[c], 0u) << "controller " << c << " never waited";
    EXPECT_EQ(driven_early[c], 0u) << "controller " << c << " drove before an enable was asked";
    EXPECT_GT(driven[c], 0u) << "controller " << c << " did not drive after `tribo enable controller`; see " << log;
  }
  if (!HasFailure()) fs::remove_all(dir.path);
}
