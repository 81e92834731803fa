// `tribo bench fleet`'s floor: what this host charges a CPU for handing it from one process to another, against
// handing it between two threads of one process. Machines that share a core pay it on every tick: one machine
// alone keeps a CPU's hand-offs between its plant and its controller, two machines on it cycle through four
// address spaces. On a VM without PCID (its TLB flushed on every change of address space) the difference is
// large (docs/timing.md).
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "tools/bench_floors.hpp"
#include "tribo/common/rt.hpp"

namespace tribo::bench {
using nlohmann::json;

namespace {

// The ring: member i reads the token from pipe i and passes it on to pipe i+1 (mod members); member 0 starts it.
struct Ring {
  int members = 0;
  int rounds = 0;  // timed rounds; as many again untimed first
  int cpu = 0;
  int priority = 0;     // SCHED_FIFO; 0: as the caller runs
  std::vector<int> fd;  // fd[2i] reads pipe i, fd[2i+1] writes it
  int in(int i) const { return fd[2 * i]; }
  int out(int i) const { return fd[2 * ((i + 1) % members) + 1]; }
};

// Pins the calling thread and, if asked, makes it SCHED_FIFO. Returns whether it runs at SCHED_FIFO. Calls
// nothing but syscalls: it may run in a forked child.
bool place(const Ring& r) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(r.cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  if (r.priority <= 0) return false;
  sched_param sp{};
  sp.sched_priority = r.priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

// Member i's part; member 0 returns ns a hop over the timed rounds, the others 0; < 0: the ring broke (a read
// or write failed, or a member's pipe closed). Calls nothing but syscalls.
double pass_token(const Ring& r, int i) {
  char token = 't';
  std::int64_t start = 0;
  for (int round = 0; round < 2 * r.rounds; ++round) {
    if ((i != 0 || round != 0) && read(r.in(i), &token, 1) != 1) return -1.0;
    if (i == 0 && round == r.rounds) start = tribo::now_ns();  // the token home r.rounds times; r.rounds laps to go
    if (write(r.out(i), &token, 1) != 1) return -1.0;
  }
  if (i != 0) return 0.0;
  if (read(r.in(0), &token, 1) != 1) return -1.0;  // the last round home
  return static_cast<double>(tribo::now_ns() - start) / (static_cast<double>(r.rounds) * r.members);
}

void close_all(const Ring& r) {
  for (int f : r.fd) close(f);
}

Ring make_ring(int members, int rounds, int cpu, int priority) {
  Ring r{members, rounds, cpu, priority, std::vector<int>(2 * static_cast<std::size_t>(members), -1)};
  for (int i = 0; i < members; ++i) {
    if (pipe2(&r.fd[2 * i], O_CLOEXEC) != 0) {
      close_all(r);
      throw std::runtime_error("switch floor: cannot make a pipe");
    }
  }
  return r;
}

// One lap of the ring with its members as threads of this process: ns a hop, and whether they ran at SCHED_FIFO.
// Closes the ring's pipes.
std::pair<double, bool> lap_threads(const Ring& r) {
  std::vector<double> result(r.members, 0.0);
  std::vector<char> fifo(r.members, 0);
  std::vector<std::thread> members;
  try {
    for (int i = 0; i < r.members; ++i) {
      members.emplace_back([&, i] {
        fifo[i] = place(r) ? 1 : 0;
        result[i] = pass_token(r, i);
      });
    }
  } catch (const std::system_error&) {
    for (int i = 0; i < r.members; ++i) close(r.fd[2 * i + 1]);  // the last writer gone: every reader sees EOF
    for (auto& t : members) t.join();
    for (int i = 0; i < r.members; ++i) close(r.in(i));
    return {-1.0, false};
  }
  for (auto& t : members) t.join();
  close_all(r);
  const bool broke = std::any_of(result.begin(), result.end(), [](double v) { return v < 0; });
  return {broke ? -1.0 : result[0], std::all_of(fifo.begin(), fifo.end(), [](char f) { return f != 0; })};
}

// The same with each member a process of its own (forked: each keeps only its two ends of the ring, so that a
// member that dies closes its pipe and the ring ends instead of hanging). Member 0 reports through a pipe.
// Closes the ring's pipes.
std::pair<double, bool> lap_processes(const Ring& r) {
  int report[2];
  if (pipe2(report, O_CLOEXEC) != 0) throw std::runtime_error("switch floor: cannot make a pipe");
  std::vector<pid_t> pids;
  for (int i = 0; i < r.members; ++i) {
    const pid_t pid = fork();
    if (pid < 0) break;
    if (pid == 0) {
      for (int f = 0; f < 2 * r.members; ++f) {
        if (r.fd[f] != r.in(i) && r.fd[f] != r.out(i)) close(r.fd[f]);
      }
      close(report[0]);
      const bool on_fifo = place(r);
      const double hop[2] = {pass_token(r, i), on_fifo ? 1.0 : 0.0};
      if (i == 0 && write(report[1], hop, sizeof hop) != sizeof hop) _exit(2);
      _exit(hop[0] < 0 ? 1 : 0);
    }
    pids.push_back(pid);
  }
  close(report[1]);
  close_all(r);
  double hop[2] = {-1.0, 0.0};
  const bool reported =
      pids.size() == static_cast<std::size_t>(r.members) && read(report[0], hop, sizeof hop) == sizeof hop;
  close(report[0]);
  bool clean = reported;
  for (pid_t pid : pids) {
    int status = 0;
    waitpid(pid, &status, 0);
    clean = clean && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  }
  return {clean ? hop[0] : -1.0, hop[1] != 0.0};
}

}  // namespace

json run_switch_floor(int cpu, int priority, int rounds, int laps) {
  if (rounds < 1 || laps < 1) throw std::invalid_argument("switch floor: rounds and laps must be at least 1");
  if (cpu < 0 || cpu >= CPU_SETSIZE) throw std::invalid_argument("switch floor: no CPU " + std::to_string(cpu));
  json out{{"cpu", cpu}};
  bool fifo = priority > 0;
  struct Case {
    const char* key;
    int members;
    bool processes;
  };
  for (const Case c : {Case{"threads_2", 2, false}, Case{"processes_2", 2, true}, Case{"processes_4", 4, true}}) {
    std::vector<double> us;
    for (int lap = 0; lap < laps; ++lap) {
      const Ring ring = make_ring(c.members, rounds, cpu, priority);
      const auto [ns, on_fifo] = c.processes ? lap_processes(ring) : lap_threads(ring);
      if (ns < 0) throw std::runtime_error(std::string("switch floor: the ring of ") + c.key + " broke");
      fifo = fifo && on_fifo;
      us.push_back(ns * 1e-3);
    }
    std::sort(us.begin(), us.end());
    out[c.key] = us[us.size() / 2];  // the median lap
  }
  out["fifo"] = fifo;
  return out;
}

}  // namespace tribo::bench
