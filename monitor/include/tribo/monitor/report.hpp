#pragma once
// The report of a run, the same for the live monitor and the offline twin: summary.json and PNG plots in the
// style of the paper's Figures 5 (profile), 6 and 7 (position, and true vs estimated friction, per scheme).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tribo/common/profile.hpp"
#include "tribo/monitor/record.hpp"

namespace tribo::monitor {

struct RunInfo {
  std::string kind = "offline";  // "offline" (tribo-sim) or "live" (tribo-monitor)
  double c_true = std::nan("");  // the plant's c when known
  bool has_true_profile = false;
  ProfileSet true_profile;
  bool has_model_profile = false;
  ProfileSet model_profile;
  nlohmann::json streams;  // live runs: samples recorded and lost on each raw topic log (plant_state.csv, ...)
  nlohmann::json live_view;  // live runs: the Foxglove server's clients and frames sent, dropped, refused
};

// Writes run.json and the profile CSVs into dir, for `tribo report DIR` to read back.
void write_run_info(const std::string& dir, const RunInfo& info);
RunInfo read_run_info(const std::string& dir);

// Summary of the rows of one scheme (one contiguous stretch of the record).
nlohmann::json summarize(const std::vector<RecordRow>& rows, std::size_t begin, std::size_t end, const RunInfo& info);
// Summary of a whole record: {"runs": [per scheme stretch], "record": {rows, lost, ...}}.
nlohmann::json summarize_record(const std::vector<RecordRow>& rows, const RunInfo& info);

// The periods that ended without their command at the plant (the rows' plant_commands_missed), split by what the
// plant's own clock did: plant_late when the plant woke more than half a period late for the state left
// unanswered or the next one, as the rows around the miss record it (the timer floor stalled: the loop had less
// than half its period); plant_on_time for the rest (the controller or the middleware was late, or the rows
// between do not say).
struct MissesByPlantClock {
  std::uint64_t plant_late = 0;
  std::uint64_t plant_on_time = 0;
};
MissesByPlantClock misses_by_plant_clock(const std::vector<RecordRow>& rows);

// Reads dir/record.csv and dir/run.json, writes dir/summary.json and the plots. Returns the summary.
// Plots need gnuplot; without it the summary is still written and a warning is returned in "warnings".
nlohmann::json write_report(const std::string& dir);

// Runs a gnuplot script in dir, appending it to dir/script_name so the plots can be redrawn by hand; a failure
// is added to `warnings`. have_gnuplot(): whether gnuplot is on the PATH.
bool have_gnuplot();
void run_gnuplot(const std::string& dir, const std::string& script_name, const std::string& script,
                 nlohmann::json& warnings);

// One line per run: scheme, c^, convergence, friction error, tracking (for terminals and docs/figures.md).
std::string summary_table(const nlohmann::json& summary);

}  // namespace tribo::monitor
