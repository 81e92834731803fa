#pragma once
// The parts of the report (report.hpp) that its files share: the timing measures a live record carries
// (metrics.cpp summarises them, plots.cpp draws their histograms) and the gnuplot scripts of plots.cpp that
// write_report (report.cpp) runs.
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tribo/monitor/record.hpp"
#include "tribo/monitor/report.hpp"

namespace tribo::monitor {

// A number, or null where it is not finite (JSON has no NaN).
inline nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

struct TimingMeasure {
  const char* name;
  std::int64_t RecordRow::*field;  // ns
  const char* title;
  // us, or -1 if the row did not measure it.
  double us(const RecordRow& r) const noexcept {
    const std::int64_t ns = r.*field;
    return ns == kNotMeasuredNs ? -1.0 : static_cast<double>(ns) * 1e-3;
  }
};
// The per-cycle timings a live record carries, us.
const std::vector<TimingMeasure>& timing_measures();

// The model and true profiles (Figure 5 of the paper).
std::string profile_plot(const RunInfo& info);
// Figures 6 and 7 of the paper for the rows [first_row, last_row] of one scheme: position vs reference above, true
// vs estimated friction below (axis 0).
std::string response_plot(const std::string& scheme, std::size_t first_row, std::size_t last_row, std::size_t index);
// Latency histograms: writes timing_histogram.csv into dir and returns the script that plots it.
std::string timing_histogram(const std::filesystem::path& dir, const std::vector<RecordRow>& rows);

}  // namespace tribo::monitor
