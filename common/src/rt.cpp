#include "tribo/common/rt.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace tribo {

RtOutcome apply_realtime(const RtRequest& request) {
  RtOutcome out;
  if (request.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      out.locked = true;
    } else {
      out.warnings.push_back(std::string("mlockall refused (") + std::strerror(errno) +
                             "): page faults may stall the cycle; run as root or raise the limit "
                             "(ulimit -l unlimited, or 'memlock' in /etc/security/limits.conf)");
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
  if (request.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = request.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      out.fifo = true;
    } else {
      out.warnings.push_back("SCHED_FIFO priority " + std::to_string(request.fifo_priority) + " refused (" +
                             std::strerror(errno) +
                             "): running as SCHED_OTHER with worse latency; run as root, or grant "
                             "CAP_SYS_NICE (setcap cap_sys_nice+ep), or set 'rtprio' in "
                             "/etc/security/limits.conf");
    }
  }
  return out;
}

void make_thread_normal() {
  sched_param sp{};
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
}

void sleep_until_ns(std::int64_t t_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace tribo
