#pragma once
// What `tribo bench` runs beside tribo: the machine's floors (cyclictest's timer wake-up, a bare Fast DDS
// ping-pong on tribo's own types, Cyclone's ddsperf), each with its percentiles as JSON, what a hand-off between
// processes costs, and the shell helpers the benches share.
#include <sys/types.h>

#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace tribo::bench {

// The directory of this executable (the other tribo programs are beside it).
std::filesystem::path bin_dir();
// s in single quotes, for a shell command.
std::string quote(const std::string& s);
// Runs a shell command, returns its stdout; throws if it fails.
std::string capture(const std::string& command);
// Starts `command` under /bin/sh (prefix it with `exec` so that the pid is the program's own); stop() ends it.
pid_t start(const std::string& command);
void stop(pid_t pid);

// Each returns {p50, p99, p99_9, max, count} in us (null where the tool does not give one).
nlohmann::json run_cyclictest(double seconds, int priority, int cpu, int period_us);
nlohmann::json run_pingpong(double seconds, int priority, int cpu, int domain, const std::string& qos);
nlohmann::json run_ddsperf(double seconds, int priority, int cpu, int domain, std::size_t payload);

// What one CPU charges for a hand-off (tools/bench_switch.cpp): a token passed round a ring of pipes on `cpu` (at
// SCHED_FIFO `priority`, 0: as the caller runs), `rounds` laps timed after as many untimed, the median of `laps`
// runs. Returns us a hop between 2 threads of one process ("threads_2"), 2 processes ("processes_2") and 4
// processes ("processes_4", two machines' plants and controllers on one core), and "fifo". Throws
// std::runtime_error if a ring cannot be made or breaks, std::invalid_argument on a bad argument.
nlohmann::json run_switch_floor(int cpu, int priority, int rounds, int laps);

}  // namespace tribo::bench
