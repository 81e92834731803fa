#include "tribo/common/rt.hpp"

#include <dirent.h>
#include <linux/futex.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>

namespace tribo {

RtOutcome apply_realtime(const RtRequest& request) {
  RtOutcome out;
  if (request.lock_memory) {
    // Locked memory that malloc keeps: one arena for every thread (a helper thread's first malloc would otherwise
    // map a new 64 MiB arena and fault it in, seen from the watchdog thread after warm-up), freed memory never
    // trimmed back to the kernel nor large blocks mmapped and unmapped, so a page once in stays in.
    mallopt(M_ARENA_MAX, 1);
    mallopt(M_TRIM_THRESHOLD, -1);
    mallopt(M_MMAP_MAX, 0);
    pthread_attr_t attr;
    if (pthread_attr_init(&attr) == 0) {
      if (pthread_attr_setstacksize(&attr, kLockedThreadStackBytes) != 0 || pthread_setattr_default_np(&attr) != 0) {
        out.warnings.push_back("cannot set the default thread stack size: each thread's stack stays at the "
                               "RLIMIT_STACK default (ulimit -s), all of it locked");
      }
      pthread_attr_destroy(&attr);
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE | (request.lock_all_now ? 0 : MCL_ONFAULT)) == 0) {
      out.locked = true;
    } else {
      out.warnings.push_back(std::string("mlockall refused (") + std::strerror(errno) +
                             "): page faults may stall the cycle; run as root or raise the limit "
                             "(systemd: LimitMEMLOCK=infinity; ulimit -l unlimited; 'memlock' in /etc/security/limits.conf)");
    }
  }
  if (request.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(request.cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) == 0) {
      out.pinned = true;
    } else {
      out.warnings.push_back("cannot pin to CPU " + std::to_string(request.cpu) + " (" + std::strerror(errno) +
                             "): choose a CPU this machine has (nproc) or -1 for any");
    }
  }
  if (request.defer_fifo && sched_getscheduler(0) != SCHED_OTHER) {
    // Started at a real-time policy (systemd's CPUSchedulingPolicy=, chrt): the set-up still runs at SCHED_OTHER,
    // as deferring asks; promote_threads() gives the priority back.
    sched_param sp{};
    sp.sched_priority = 0;
    sched_setscheduler(0, SCHED_OTHER, &sp);
  }
  if (request.fifo_priority > 0 && !request.defer_fifo) {
    sched_param sp{};
    sp.sched_priority = request.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      out.fifo = true;
    } else {
      out.warnings.push_back("SCHED_FIFO priority " + std::to_string(request.fifo_priority) + " refused (" +
                             std::strerror(errno) +
                             "): running as SCHED_OTHER with worse latency; run as root, or grant "
                             "CAP_SYS_NICE (setcap cap_sys_nice+ep), or raise RLIMIT_RTPRIO (systemd: "
                             "LimitRTPRIO=; /etc/security/limits.conf: rtprio)");
    }
  }
  return out;
}

namespace {
std::mutex g_normal_mutex;
std::vector<pid_t> g_normal_threads;  // threads that made themselves normal: promote_threads() leaves them

// Whether a thread sleeps until notified, in a futex wait with no deadline (a condition variable's), read from
// /proc/self/task/<tid>/syscall: "<nr> <uaddr> <op> <val> <timeout> ..." while it sleeps in a system call,
// "running" while it runs.
enum class Sleep { until_notified, otherwise, running };

Sleep how_it_sleeps(pid_t tid) {
  char path[64];
  std::snprintf(path, sizeof(path), "/proc/self/task/%d/syscall", static_cast<int>(tid));
  std::FILE* f = std::fopen(path, "r");
  if (f == nullptr) return Sleep::otherwise;
  char line[256] = {};
  const bool read = std::fgets(line, sizeof(line), f) != nullptr;
  std::fclose(f);
  if (!read) return Sleep::otherwise;
  if (std::strncmp(line, "running", 7) == 0) return Sleep::running;
  long nr = -1;
  unsigned long uaddr = 0, op = 0, val = 0, timeout = 0;
  if (std::sscanf(line, "%ld %lx %lx %lx %lx", &nr, &uaddr, &op, &val, &timeout) != 5) return Sleep::otherwise;
  const unsigned long cmd = op & FUTEX_CMD_MASK;
  const bool wait = cmd == FUTEX_WAIT || cmd == FUTEX_WAIT_BITSET;
  return nr == SYS_futex && wait && timeout == 0 ? Sleep::until_notified : Sleep::otherwise;
}

// A worker that sleeps until notified: seen so twice in up to ten looks 2 ms apart (a thread that only waits for a
// lock does not wait that long, and a worker may be at work at one look), before it is seen three times otherwise.
bool sleeps_until_notified(pid_t tid) {
  int notified = 0, otherwise = 0;
  for (int look = 0; look < 10 && notified < 2 && otherwise < 3; ++look) {
    const Sleep sleep = how_it_sleeps(tid);
    notified += sleep == Sleep::until_notified ? 1 : 0;
    otherwise += sleep == Sleep::otherwise ? 1 : 0;
    if (notified < 2 && otherwise < 3) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return notified >= 2;
}

std::vector<pid_t> process_threads() {
  std::vector<pid_t> tids;
  if (DIR* d = opendir("/proc/self/task")) {
    while (const dirent* e = readdir(d)) {
      if (e->d_name[0] != '.') tids.push_back(static_cast<pid_t>(std::atoi(e->d_name)));
    }
    closedir(d);
  }
  return tids;
}
}  // namespace

void promote_threads(const RtRequest& request, RtOutcome& out) {
  if (request.fifo_priority <= 0) return;
  std::vector<pid_t> normal;
  {
    std::lock_guard<std::mutex> lock(g_normal_mutex);
    normal = g_normal_threads;
  }
  sched_param sp{};
  sp.sched_priority = request.fifo_priority;
  bool all = true;
  const auto self = static_cast<pid_t>(syscall(SYS_gettid));
  for (pid_t tid : process_threads()) {
    if (std::find(normal.begin(), normal.end(), tid) != normal.end()) continue;
    // Fast DDS 2.9's flow-controller threads (FlowControllerImpl::run) spin while a writer is removing a sample
    // and sleep until notified otherwise. At SCHED_FIFO they never let that writer's thread run when it shares
    // their CPU and priority: a controller spun at 95 % of its CPU from its start, its plant there starved (CI,
    // 2026-12-24). Every thread that sleeps until notified stays SCHED_OTHER; one that polls, sleeps to a time
    // or receives (the receive threads, the event thread, ours) is promoted.
    // (A process that set SCHED_FIFO before its DDS set-up created them at SCHED_FIFO: they are demoted.)
    if (tid != self && sleeps_until_notified(tid)) {
      sched_param normal_sp{};
      sched_setscheduler(tid, SCHED_OTHER, &normal_sp);
      continue;
    }
    all = sched_setscheduler(tid, SCHED_FIFO, &sp) == 0 && all;
  }
  out.fifo = all;
  if (!all) {
    out.warnings.push_back("SCHED_FIFO priority " + std::to_string(request.fifo_priority) + " refused (" +
                           std::strerror(errno) + "): run as root, or grant CAP_SYS_NICE (setcap cap_sys_nice+ep), or "
                           "raise RLIMIT_RTPRIO (systemd: LimitRTPRIO=; limits.conf: rtprio)");
  }
}

void demote_threads() {
  sched_param sp{};
  sp.sched_priority = 0;
  for (pid_t tid : process_threads()) sched_setscheduler(tid, SCHED_OTHER, &sp);
}

void make_thread_normal() {
  sched_param sp{};
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  std::lock_guard<std::mutex> lock(g_normal_mutex);
  g_normal_threads.push_back(static_cast<pid_t>(syscall(SYS_gettid)));
}

void sleep_until_ns(std::int64_t t_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace tribo
