#include "tribo/monitor/report.hpp"

#include "report_parts.hpp"
#include "tribo/monitor/circle.hpp"
#include "tribo/monitor/strokes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace tribo::monitor {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

void write_profile_file(const fs::path& p, const ProfileSet& set) {
  std::ofstream out(p);
  write_profile_csv(out, set);
}

}  // namespace

void write_run_info(const std::string& dir, const RunInfo& info) {
  fs::create_directories(dir);
  json j{{"kind", info.kind}, {"c_true", number_or_null(info.c_true)}};
  if (!info.streams.is_null()) j["streams"] = info.streams;
  if (!info.live_view.is_null()) j["live_view"] = info.live_view;
  if (info.has_true_profile) {
    write_profile_file(fs::path(dir) / "profile_true.csv", info.true_profile);
    j["true_profile"] = "profile_true.csv";
  }
  if (info.has_model_profile) {
    write_profile_file(fs::path(dir) / "profile_model.csv", info.model_profile);
    j["model_profile"] = "profile_model.csv";
  }
  std::ofstream(fs::path(dir) / "run.json") << j.dump(2) << "\n";
}

RunInfo read_run_info(const std::string& dir) {
  RunInfo info;
  std::ifstream in(fs::path(dir) / "run.json");
  if (!in) return info;  // a record without run.json still gets a summary, without truth
  json j;
  try {
    in >> j;
  } catch (const json::exception& e) {
    throw std::runtime_error(dir + "/run.json: " + e.what());
  }
  info.kind = j.value("kind", "offline");
  if (j.contains("c_true") && j["c_true"].is_number()) info.c_true = j["c_true"].get<double>();
  if (j.contains("streams")) info.streams = j["streams"];
  if (j.contains("live_view")) info.live_view = j["live_view"];
  if (j.contains("true_profile")) {
    info.true_profile = load_profile_csv((fs::path(dir) / j["true_profile"].get<std::string>()).string());
    info.has_true_profile = true;
  }
  if (j.contains("model_profile")) {
    info.model_profile = load_profile_csv((fs::path(dir) / j["model_profile"].get<std::string>()).string());
    info.has_model_profile = true;
  }
  return info;
}

json write_report(const std::string& dir_str) {
  const fs::path dir(dir_str);
  const auto rows = read_record((dir / "record.csv").string());
  if (rows.empty()) throw std::runtime_error((dir / "record.csv").string() + ": no rows recorded");
  const RunInfo info = read_run_info(dir_str);
  json summary = summarize_record(rows, info);
  // A record of two axes on a circle: its circular test (circle.hpp), its data and, below, its ballbar plot.
  std::string why;
  const std::optional<CircleTest> circle =
      summary["record"]["axes"].get<std::size_t>() >= 2 ? circle_test(rows, why) : std::nullopt;
  if (circle) {
    summary["circle"] = circle_json(*circle);
    write_polar_csv((dir / "circle.csv").string(), *circle);
    // A simulated plant knows its table's own position: the circle as a ballbar on the table reads it, beside the
    // encoder's.
    std::string table_why;
    const auto table = rows_at_table(rows);
    const std::optional<CircleTest> at_table = table ? circle_test(*table, table_why) : std::nullopt;
    if (at_table) summary["circle_at_table"] = circle_json(*at_table);
  }
  json warnings = json::array();
  if (have_gnuplot()) {
    fs::remove(dir / "plots.gp");
    if (info.has_true_profile || info.has_model_profile) {
      run_gnuplot(dir.string(), "plots.gp", profile_plot(info), warnings);
    }
    // One response figure per stretch of one scheme on axis 0 (rows of other axes interleave and are skipped).
    std::size_t index = 0, b = rows.size();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (rows[i].axis != 0) continue;
      if (b == rows.size()) b = i;
      std::size_t next = i + 1;
      while (next < rows.size() && rows[next].axis != 0) ++next;
      if (next == rows.size() || rows[next].scheme != rows[b].scheme) {
        run_gnuplot(dir.string(), "plots.gp", response_plot(scheme_name(rows[b].scheme), b, i, index++), warnings);
        b = rows.size();
      }
    }
    if (info.kind == "live") run_gnuplot(dir.string(), "plots.gp", timing_histogram(dir, rows), warnings);
    if (circle) {
      // The ballbar plot: the radial error, its scale the largest error rounded up.
      const double worst_um = 1e6 * std::max(std::fabs(circle->radial_error_min_m), std::fabs(circle->radial_error_max_m));
      const std::string title = std::string("Circular test, ") + scheme_name(rows.front().scheme) + ": R " +
                                std::to_string(std::lround(1e3 * circle->reference.r_m)) + " mm";
      run_gnuplot(dir.string(), "plots.gp",
                  polar_plot("circle.png", title, {{"circle.csv", "path"}}, polar_scale_um(worst_um)), warnings);
    }
  } else {
    warnings.push_back("gnuplot not found: no plots (apt-get install gnuplot-nox)");
  }
  summary["warnings"] = warnings;
  std::ofstream(dir / "summary.json") << summary.dump(2) << "\n";
  return summary;
}

std::string summary_table(const json& summary) {
  std::ostringstream os;
  char line[512];
  std::snprintf(line, sizeof line, "| %4s | %-10s | %9s | %8s | %8s | %14s | %13s | %14s | %14s |\n", "axis", "scheme", "c^ end",
                "t5% (s)", "t1% (s)", "|F^-F| mean N", "|F^-F| max N", "RMS last cyc m", "end error m");
  os << line << "|------|------------|-----------|----------|----------|----------------|---------------|----------------|----------------|\n";
  auto fmt = [](const json& v, const char* f) {
    char b[64];
    if (v.is_number()) {
      std::snprintf(b, sizeof b, f, v.get<double>());
    } else {
      std::snprintf(b, sizeof b, "-");
    }
    return std::string(b);
  };
  for (const auto& r : summary["runs"]) {
    const json fe = r["friction_error_moving_n"];
    const json rms = r["tracking_rms_per_cycle_m"];
    const json ends = r["stroke_end_error_m"];
    std::snprintf(line, sizeof line, "| %4d | %-10s | %9s | %8s | %8s | %14s | %13s | %14s | %14s |\n",
                  r.value("axis", 0), r["scheme"].get<std::string>().c_str(), fmt(r["c_hat_final"], "%.4f").c_str(),
                  fmt(r["time_to_5pct_s"], "%.3f").c_str(), fmt(r["time_to_1pct_s"], "%.3f").c_str(),
                  fmt(fe.is_object() ? fe["mean"] : json(), "%.3f").c_str(),
                  fmt(fe.is_object() ? fe["max"] : json(), "%.2f").c_str(),
                  fmt(rms.empty() ? json() : rms.back(), "%.5f").c_str(),
                  fmt(ends.empty() ? json() : ends.back(), "%.5f").c_str());
    os << line;
  }
  return os.str();
}

}  // namespace tribo::monitor
