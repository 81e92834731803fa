#pragma once
// SIGINT / SIGTERM end a process's main loop cleanly; nothing else is done in the handler. A process installs the
// handlers first thing in main(), before it parses its command line: a stop that comes during the set-up (a
// service manager's, or Ctrl-C right after the start, or one inherited as ignored from a shell's background job)
// is then kept and honoured when the main loop starts, never lost.
#include <spawn.h>

#include <atomic>

namespace tribo {

// Spawn attributes for a child that is a tribo process: SIGINT and SIGTERM reset to their default action and
// blocked, so a stop sent while the child still loads its libraries (5-10 ms for the DDS processes, before main()
// runs) waits, pending, until its install_stop_handlers() unblocks it. Without this, a stop in that window kills
// the child uncleanly, or is lost when the starter ignored SIGINT (a shell's background job).
class StopSafeSpawn {
 public:
  StopSafeSpawn() { init(attr_); }
  ~StopSafeSpawn() { posix_spawnattr_destroy(&attr_); }
  StopSafeSpawn(const StopSafeSpawn&) = delete;
  StopSafeSpawn& operator=(const StopSafeSpawn&) = delete;
  const posix_spawnattr_t* get() const { return &attr_; }
  static void init(posix_spawnattr_t& attr);

 private:
  posix_spawnattr_t attr_;
};

void install_stop_handlers();
// Back to the default action (a command that does not poll stop_requested()); a stop that already came is
// raised again, so it ends the process now.
void restore_default_stop_handlers();
bool stop_requested() noexcept;
void request_stop() noexcept;

}  // namespace tribo
