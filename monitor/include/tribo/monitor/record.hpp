#pragma once
// The record of a run: one CSV row per controller cycle and axis, the same for the live monitor and the offline
// twin, readable by pandas (read_csv), MATLAB (readtable) and gnuplot (separator ','). The columns are time_s,
// then the status row's fields in the order of common/status_row.hpp, under its column names; enums by name,
// flags as 0/1, durations in us.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tribo/common/status_row.hpp"

namespace tribo::monitor {

// One row: the tick's fields and the axis's, as the loop reported them (common/status_row.hpp lists them), and
// the time since the record began. Offline the timing and the resources are kNotMeasured.
struct RecordRow : TickRow, AxisRow {
  double time_s = 0.0;  // state sample time since the first recorded sample, s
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
  std::string line_;  // the row being written, its capacity kept
};

// Reads a record back. Throws std::runtime_error naming the file and line of a malformed row; a last line cut
// short (a writer killed mid-line) is dropped.
std::vector<RecordRow> read_record(const std::string& path);

}  // namespace tribo::monitor
