#pragma once
// The record of a run: one CSV row per controller cycle, the same for the live monitor and the offline twin,
// readable by pandas (read_csv), MATLAB (readtable) and gnuplot (separator ','). Columns: kRecordHeader.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace tribo::monitor {

struct RecordRow {
  double time_s = 0.0;                 // state sample time since the first recorded sample, s
  std::int64_t state_sample_time_ns = 0;
  std::uint64_t status_seq = 0;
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
  double sample_age_us = -1.0;         // -1: not measured (offline)
  double compute_us = -1.0;
  double plant_command_latency_us = -1.0;
  std::uint64_t states_skipped = 0;
  std::uint64_t status_dropped = 0;
  std::uint64_t cycle_allocations = 0;  // heap allocations inside the controller's cycles so far
  std::uint64_t plant_commands_missed = 0;
  std::uint32_t plant_fault_flags = 0;
};

extern const char* const kRecordHeader;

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

// Reads a record back. Throws std::runtime_error naming the file and line of a malformed row.
std::vector<RecordRow> read_record(const std::string& path);

}  // namespace tribo::monitor
