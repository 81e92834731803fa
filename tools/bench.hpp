#pragma once
// `tribo bench latency`: the live system's timing beside the machine's own floors, measured in one run with the
// same priority, period and core: cyclictest (timer floor), tribo-pingpong (bare Fast DDS round trip with
// tribo's types and QoS) and ddsperf ping/pong (Cyclone DDS, a peer DDS). Prints one table with ratios. With
// --secure and --live-client, tribo runs again with DDS-Security, or with a Foxglove client watching every channel
// (tools/live_client.hpp), and the table sets each beside the plain run.
#include <string>
#include <vector>

namespace tribo::bench {

struct LatencyBenchOptions {
  double duration_s = 30.0;        // the tribo run
  double floor_duration_s = -1.0;  // each floor; < 0: same as duration_s
  bool load = false;               // stress-ng on the other core during every measurement
  std::string out_dir = "runs/bench";
  std::string qos_file;            // passed to tribo and to the ping-pong
  std::vector<std::string> sets;   // --set for tribo up
  std::string label;               // a name for this configuration in the table
  std::vector<std::string> secure_dirs;  // latency: also run tribo with DDS-Security from each key directory
  bool live_client = false;  // latency: also run tribo with a client of the live view subscribed to every channel
  int live_rounds = 1;       // latency --live-client: alternating runs without and with the client
};

// Returns the process exit code; writes out_dir/bench.json and prints the table.
int run_latency_bench(const LatencyBenchOptions& options);

// `tribo bench axes`: the live system with N axes in one controller, for each N: per-axis compute, the whole
// round of a tick (plant publishes the first axis -> last axis's command arrives), CPU, misses and losses.
// Prints the table and the largest N whose round p99.9 stays under half a period.
int run_axes_bench(const LatencyBenchOptions& options, const std::vector<int>& axes);

// `tribo bench lockstep`: the whole loop (plant, controller, monitor) in lockstep with N axes, for each N: plant
// ticks per second of wall time, how many ticks timed out without their command, status rows lost.
int run_lockstep_bench(const LatencyBenchOptions& options, const std::vector<int>& axes);

// `tribo bench fleet`: N machines of `axes` axes on this host (tribo up --machines N: each its own plant and
// controller, one monitor for all), for each N, between two runs of one machine alone: each machine's tick round
// against the alone runs' (their mean p50), its misses and its status rows lost. Prints the table, whether every
// machine's round p50 stayed within 1.3 times the alone one's with no status row lost (when the two alone runs
// differ by more than 15 %, only what holds against each), and what a hand-off between threads and between
// processes costs on the plant's CPU (run_switch_floor), the price two machines on one core pay.
int run_fleet_bench(const LatencyBenchOptions& options, const std::vector<int>& machines, int axes);

}  // namespace tribo::bench
