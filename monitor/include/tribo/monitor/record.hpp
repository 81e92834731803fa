#pragma once
// The record of a run: one CSV row per controller cycle and axis, the same for the live monitor and the offline
// twin, readable by pandas (read_csv), MATLAB (readtable) and gnuplot (separator ','). The columns are the
// fields below, in order, under the same names (record.cpp holds the one list of them).
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace tribo::monitor {

struct RecordRow {
  double time_s = 0.0;                 // state sample time since the first recorded sample, s
  std::int64_t state_sample_time_ns = 0;
  std::uint32_t axis = 0;
  std::uint64_t status_seq = 0;        // contiguous per axis: a gap is a lost row
  std::uint64_t state_seq = 0;
  std::string scheme;
  double setpoint_m = 0.0;
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double error_m = 0.0;
  double pd_force_n = 0.0;
  double friction_estimate_n = 0.0;
  double command_n = 0.0;
  double c_hat = 0.0;
  double applied_force_n = 0.0;
  double true_friction_n = 0.0;
  int saturated = 0;
  int input_valid = 1;
  // Timing, us; -1: not measured (offline).
  double wake_latency_us = -1.0;       // plant publish of the state -> controller cycle start
  double sample_age_us = -1.0;         // plant sample time -> controller cycle start
  double compute_us = -1.0;            // controller cycle start -> command written
  double plant_command_latency_us = -1.0;  // plant publish of a state -> arrival of its command
  double plant_wake_latency_us = -1.0; // plant clock: actual wake-up - due tick
  std::uint64_t states_skipped = 0;
  std::uint64_t status_dropped = 0;
  std::uint64_t deadline_misses = 0;   // controller's MachineState reader, so far
  std::uint64_t cycle_allocations = 0; // heap allocations inside the controller's cycles so far
  std::uint64_t plant_commands_missed = 0;
  std::uint32_t plant_fault_flags = 0;
  // Resources of the processes (sampled every 100 ms by a helper thread); -1 offline.
  double cpu_time_ms = -1.0;           // controller process CPU time so far
  double rss_kib = -1.0;               // controller resident memory
  double minor_faults = -1.0;          // controller minor page faults so far
  double plant_cpu_time_ms = -1.0;
  double plant_rss_kib = -1.0;
  double plant_minor_faults = -1.0;
  // What the controller did with the sample (live runs; offline: always active).
  std::string controller_state = "active";  // waiting | active | latched | standby
  std::uint32_t controller_faults = 0;      // CONTROLLER_FAULT_* bits (idl/tribo.idl)
  int in_control = 1;                       // the plant applied this controller's commands
  std::uint64_t config_revision = 0;        // configuration revision in effect (tribo configure)
  int blending = 0;                         // the command was slewing (bumpless transfer)
  std::uint64_t controller_id = 0;          // which controller wrote the row; status_seq counts per controller
};

// The header line of record.csv.
std::string record_header();
// 1-based index of a column (for gnuplot); throws std::out_of_range for an unknown name.
std::size_t record_column(const std::string& name);

// Appends rows to a CSV file; flush() pushes them to the kernel so a kill -9 of the writer loses at most what
// was written since the last flush.
class RecordWriter {
 public:
  explicit RecordWriter(const std::string& path);  // throws std::runtime_error naming the path
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;

  void write(const RecordRow& row);
  void flush();
  std::uint64_t rows() const noexcept { return rows_; }

 private:
  std::FILE* file_;
  std::uint64_t rows_ = 0;
};

// Reads a record back. Throws std::runtime_error naming the file and line of a malformed row; a last line cut
// short (a writer killed mid-line) is dropped.
std::vector<RecordRow> read_record(const std::string& path);

}  // namespace tribo::monitor
