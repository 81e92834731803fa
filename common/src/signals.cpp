#include "tribo/common/signals.hpp"

#include <pthread.h>

#include <csignal>

namespace tribo {
namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true, std::memory_order_relaxed); }

// SIGINT and SIGTERM.
sigset_t stop_signals() {
  sigset_t stops;
  sigemptyset(&stops);
  sigaddset(&stops, SIGINT);
  sigaddset(&stops, SIGTERM);
  return stops;
}

void set_stop_action(void (*action)(int)) {
  struct sigaction sa {};
  sa.sa_handler = action;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void unblock_stop_signals() {
  const sigset_t stops = stop_signals();
  pthread_sigmask(SIG_UNBLOCK, &stops, nullptr);
}
}  // namespace

void install_stop_handlers() {
  set_stop_action(on_stop_signal);
  // A starter that blocked them (StopSafeSpawn) kept a stop that came while this process loaded: it is delivered to
  // the handler now.
  unblock_stop_signals();
}

void StopSafeSpawn::init(posix_spawnattr_t& attr) {
  posix_spawnattr_init(&attr);
  const sigset_t stops = stop_signals();
  posix_spawnattr_setsigmask(&attr, &stops);     // blocked until the child's install_stop_handlers()
  posix_spawnattr_setsigdefault(&attr, &stops);  // never inherited as ignored
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
}

void restore_default_stop_handlers() {
  set_stop_action(SIG_DFL);
  if (g_stop.load(std::memory_order_relaxed)) raise(SIGTERM);  // one came while the handlers were ours
  unblock_stop_signals();
}

bool stop_requested() noexcept { return g_stop.load(std::memory_order_relaxed); }
void request_stop() noexcept { g_stop.store(true, std::memory_order_relaxed); }

}  // namespace tribo
