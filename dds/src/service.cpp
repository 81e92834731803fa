#include "tribo/dds/service.hpp"

#include <pthread.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>

#include "tribo/common/rt.hpp"

namespace tribo::dds {

namespace {
constexpr std::int64_t kPollNs = 20'000'000;  // readiness poll, and the watchdog check's granularity
}

ServiceNotifier::ServiceNotifier(CycleLiveness& cycle, std::function<bool()> ready, std::string waiting,
                                 std::string running)
    : cycle_(cycle), ready_(std::move(ready)), waiting_(std::move(waiting)), running_(std::move(running)) {
  if (std::getenv("NOTIFY_SOCKET") == nullptr) return;
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_ns_ = static_cast<std::int64_t>(usec) * 1000;
  if (const char* pid = std::getenv("TRIBO_SUPERVISOR_PID")) supervisor_pid_ = std::atoi(pid);
  sd_notifyf(0, "STATUS=%s", waiting_.c_str());
  spdlog::info("service manager (systemd, or tribo up): notifying readiness{}", watchdog_ns_ > 0 ? fmt::format(", watchdog every {} ms while the "
                                                                                "real-time loop runs",
                                                                                watchdog_ns_ / 2'000'000)
                                                                  : std::string());
  thread_ = std::thread([this] { run(); });
}

ServiceNotifier::~ServiceNotifier() {
  if (!thread_.joinable()) return;
  done_.store(true);
  thread_.join();
  sd_notify(0, "STOPPING=1");
}

// Non-RT helper thread.
void ServiceNotifier::run() {
  make_thread_normal();
  pthread_setname_np(pthread_self(), "tribo-notify");
  bool ready = false, fed = true;
  std::int64_t next_feed = now_ns();
  const std::int64_t feed_every = watchdog_ns_ / 2;
  // A cycle inside for longer than this has stalled: the feed interval, at least 100 periods of 1 ms.
  const std::int64_t stall_ns = std::max<std::int64_t>(feed_every, 100'000'000);
  while (!done_.load()) {
    const std::int64_t now = now_ns();
    if (!ready && ready_()) {
      ready = true;
      sd_notifyf(0, "READY=1\nSTATUS=%s", running_.c_str());
      spdlog::info("ready ({})", running_);
    }
    if (supervisor_pid_ > 0 && getppid() != supervisor_pid_) {
      // `tribo up` is gone (killed, or its terminal closed): nobody would stop this process, so it stops itself,
      // as if told to.
      spdlog::warn("tribo up (process {}) is gone: stopping", supervisor_pid_);
      supervisor_pid_ = 0;
      std::raise(SIGTERM);
    }
    if (watchdog_ns_ > 0 && now >= next_feed) {
      next_feed = now + feed_every;
      const bool alive = cycle_.check(now, stall_ns);
      if (alive) sd_notify(0, "WATCHDOG=1");
      if (alive != fed) {
        if (alive) {
          spdlog::info("systemd: the real-time loop runs again; feeding the watchdog");
        } else {
          spdlog::error("systemd: the real-time loop has not run for {} ms: not feeding the watchdog (WatchdogSec={} "
                        "ms), which restarts this service", feed_every / 1'000'000, watchdog_ns_ / 1'000'000);
        }
        fed = alive;
      }
    }
    std::this_thread::sleep_for(std::chrono::nanoseconds(kPollNs));
  }
}

}  // namespace tribo::dds
