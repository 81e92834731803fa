#pragma once
// The processes of `tribo up`: started in order, each when the one before it is ready, and stopped plants first,
// monitors last.
// Readiness is systemd's notify protocol (sd_notify(3)), which every tribo process speaks (dds/service.hpp): each
// child gets NOTIFY_SOCKET, a datagram socket of ours of its own, and says READY=1 there once it is ready (the
// monitor once a controller's status matched, the virtual drive once its port is bound, ...).
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

namespace tribo::up {

struct Child {
  std::string name;
  pid_t pid = -1;
  bool running = false;
  int status = 0;
  int notify_fd = -1;  // our end of its NOTIFY_SOCKET
  bool ready = false;
  bool ok() const;     // exited with status 0
};

class Supervisor {
 public:
  Supervisor() = default;
  ~Supervisor();  // kills what still runs
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Every child started from now on writes its stdout and stderr to `path` (appending) instead of ours.
  void log_to(const std::string& path) { log_path_ = path; }
  // Starts the executable `name` beside this one with args. Throws std::runtime_error with what to fix.
  Child& start(const std::string& name, const std::vector<std::string>& args);
  // Stops one child: SIGTERM, then SIGKILL after timeout_s. Returns whether it ended with status 0.
  bool stop(Child& child, double timeout_s);
  // Waits for a child that was sent a signal that ends it (SIGKILL).
  void wait_exit(Child& child);
  // Waits until the child says READY=1, up to timeout_s; false if it exited first or the time ran out.
  bool wait_ready(Child& child, double timeout_s);
  // The first child that has exited since the last call, or nullptr. Non-blocking.
  Child* exited();
  // Stops every child: the plants and drives, then the controllers (each in reverse start order), then all monitors
  // together; SIGTERM, then SIGKILL after timeout_s (monitor_timeout_s for a monitor, which writes its report).
  // Returns whether every child ended with status 0; names the others.
  bool stop_all(double timeout_s, double monitor_timeout_s);

 private:
  std::vector<std::unique_ptr<Child>> children_;
  std::string log_path_;
};

}  // namespace tribo::up
