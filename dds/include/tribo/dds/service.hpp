#pragma once
// systemd's service protocol (sd_notify(3)) for a tribo process run as a Type=notify unit (packaging/systemd/).
// A helper thread (SCHED_OTHER) sends READY=1 once the process is ready (its DDS entities matched the peers it
// needs: `ready` says when), then WATCHDOG=1 every half WatchdogSec= for as long as the real-time loop runs
// (common/liveness.hpp): a stuck cycle stops the feed and systemd restarts the service, not only a dead process.
// STATUS= says what it waits for. `tribo up` speaks the same protocol to order its start-up (tools/supervisor.hpp).
// Without $NOTIFY_SOCKET (started by neither) the thread never starts. Started by `tribo up`
// ($TRIBO_SUPERVISOR_PID), the process stops itself (SIGTERM) once its parent is no longer that process.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "tribo/common/liveness.hpp"

namespace tribo::dds {

class ServiceNotifier {
 public:
  // Setup. `ready` is polled from the helper thread every 20 ms until it returns true; `waiting` is the STATUS=
  // until then, `running` after.
  ServiceNotifier(CycleLiveness& cycle, std::function<bool()> ready, std::string waiting, std::string running);
  ~ServiceNotifier();  // STOPPING=1, then joins
  ServiceNotifier(const ServiceNotifier&) = delete;
  ServiceNotifier& operator=(const ServiceNotifier&) = delete;

  // Whether systemd asked for notifications ($NOTIFY_SOCKET set).
  bool active() const { return thread_.joinable(); }

 private:
  void run();

  CycleLiveness& cycle_;
  std::function<bool()> ready_;
  std::string waiting_, running_;
  std::int64_t watchdog_ns_ = 0;  // WatchdogSec=, 0 if off
  int supervisor_pid_ = 0;        // $TRIBO_SUPERVISOR_PID, 0 if not started by tribo up
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace tribo::dds
