#include "tribo/monitor/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tribo::monitor {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// p in [0, 100]; nearest-rank percentile of the values >= 0 (negative values mean "not measured").
json percentiles(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !(x >= 0.0); }), v.end());
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
  };
  return json{{"p50", at(50)}, {"p99", at(99)}, {"p99_9", at(99.9)}, {"max", v.back()}, {"count", v.size()}};
}

// First time |c^ - c| <= frac * c (null if never).
json reach_time(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e, double c_true, double frac) {
  if (!std::isfinite(c_true) || c_true <= 0.0) return nullptr;
  for (std::size_t i = b; i < e; ++i) {
    if (std::fabs(rows[i].c_hat - c_true) <= frac * c_true) return rows[i].time_s - rows[b].time_s;
  }
  return nullptr;
}

// Time after which |c^ - c| <= frac * c holds for every later sample (null if it never settles).
json settling_time(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e, double c_true, double frac) {
  if (!std::isfinite(c_true) || c_true <= 0.0) return nullptr;
  std::size_t last_outside = e;
  for (std::size_t i = b; i < e; ++i) {
    if (!(std::fabs(rows[i].c_hat - c_true) <= frac * c_true)) last_outside = i;
  }
  if (last_outside == e) return 0.0;
  if (last_outside + 1 >= e) return nullptr;
  return rows[last_outside + 1].time_s - rows[b].time_s;
}

void write_profile_file(const fs::path& p, const ProfileSet& set) {
  std::ofstream out(p);
  write_profile_csv(out, set);
}

}  // namespace

void write_run_info(const std::string& dir, const RunInfo& info) {
  fs::create_directories(dir);
  json j{{"kind", info.kind}, {"c_true", number_or_null(info.c_true)}};
  if (!info.streams.is_null()) j["streams"] = info.streams;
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

json summarize(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e, const RunInfo& info) {
  json s;
  s["scheme"] = rows[b].scheme;
  s["samples"] = e - b;
  s["start_s"] = rows[b].time_s;
  s["duration_s"] = rows[e - 1].time_s - rows[b].time_s;
  const bool estimates_c = rows[b].scheme == "position" || rows[b].scheme == "asymmetric";
  s["c_hat_final"] = number_or_null(rows[e - 1].c_hat);
  s["c_true"] = estimates_c ? number_or_null(info.c_true) : json(nullptr);
  s["time_to_5pct_s"] = estimates_c ? reach_time(rows, b, e, info.c_true, 0.05) : json(nullptr);
  s["time_to_1pct_s"] = estimates_c ? reach_time(rows, b, e, info.c_true, 0.01) : json(nullptr);
  s["stays_within_5pct_after_s"] = estimates_c ? settling_time(rows, b, e, info.c_true, 0.05) : json(nullptr);
  s["stays_within_1pct_after_s"] = estimates_c ? settling_time(rows, b, e, info.c_true, 0.01) : json(nullptr);
  double worst_late = 0.0;  // largest |c^ - c| / c after the first second of the run
  for (std::size_t i = b; i < e; ++i) {
    if (rows[i].time_s - rows[b].time_s >= 1.0) worst_late = std::max(worst_late, std::fabs(rows[i].c_hat - info.c_true));
  }
  s["c_hat_worst_error_after_1s"] = estimates_c && std::isfinite(info.c_true) ? json(worst_late / info.c_true) : json(nullptr);

  // Friction estimate error while moving.
  double sum = 0.0, max = 0.0;
  std::size_t moving = 0;
  for (std::size_t i = b; i < e; ++i) {
    if (rows[i].velocity_mps == 0.0 || !std::isfinite(rows[i].true_friction_n)) continue;
    const double err = std::fabs(rows[i].friction_estimate_n - rows[i].true_friction_n);
    sum += err;
    max = std::max(max, err);
    ++moving;
  }
  s["friction_error_moving_n"] =
      moving ? json{{"mean", sum / static_cast<double>(moving)}, {"max", max}, {"samples", moving}} : json(nullptr);

  // Reference cycles start at each rising edge of the setpoint; strokes end where the setpoint switches.
  std::vector<std::size_t> switches;
  for (std::size_t i = b + 1; i < e; ++i) {
    if (rows[i].setpoint_m != rows[i - 1].setpoint_m) switches.push_back(i);
  }
  json stroke_end = json::array();
  for (std::size_t sw : switches) stroke_end.push_back(rows[sw - 1].error_m);
  stroke_end.push_back(rows[e - 1].error_m);
  s["stroke_end_error_m"] = stroke_end;

  std::vector<std::size_t> cycle_starts{b};
  for (std::size_t sw : switches) {
    if (rows[sw].setpoint_m > rows[sw - 1].setpoint_m && sw != b) cycle_starts.push_back(sw);
  }
  json rms = json::array(), cycle_friction = json::array();
  for (std::size_t c = 0; c < cycle_starts.size(); ++c) {
    const std::size_t cb = cycle_starts[c];
    const std::size_t ce = c + 1 < cycle_starts.size() ? cycle_starts[c + 1] : e;
    if (ce <= cb) continue;
    double sq = 0.0, fsum = 0.0;
    std::size_t fn = 0;
    for (std::size_t i = cb; i < ce; ++i) {
      sq += rows[i].error_m * rows[i].error_m;
      if (rows[i].velocity_mps != 0.0 && std::isfinite(rows[i].true_friction_n)) {
        fsum += std::fabs(rows[i].friction_estimate_n - rows[i].true_friction_n);
        ++fn;
      }
    }
    rms.push_back(std::sqrt(sq / static_cast<double>(ce - cb)));
    cycle_friction.push_back(fn ? json(fsum / static_cast<double>(fn)) : json(nullptr));
  }
  s["tracking_rms_per_cycle_m"] = rms;
  s["friction_error_moving_per_cycle_n"] = cycle_friction;

  double max_force = 0.0;
  std::size_t saturated = 0, invalid = 0;
  for (std::size_t i = b; i < e; ++i) {
    max_force = std::max(max_force, std::fabs(rows[i].command_n));
    saturated += rows[i].saturated != 0;
    invalid += rows[i].input_valid == 0;
  }
  s["max_abs_command_n"] = max_force;
  s["saturated_cycles"] = saturated;
  s["invalid_input_cycles"] = invalid;
  return s;
}

json summarize_record(const std::vector<RecordRow>& rows, const RunInfo& info) {
  json out;
  out["kind"] = info.kind;
  json runs = json::array();
  std::size_t b = 0;
  for (std::size_t i = 1; i <= rows.size(); ++i) {
    if (i == rows.size() || rows[i].scheme != rows[b].scheme) {
      runs.push_back(summarize(rows, b, i, info));
      b = i;
    }
  }
  out["runs"] = runs;

  // Loss: status sequence numbers must be contiguous; each gap is a lost record row.
  std::uint64_t lost = 0, duplicates = 0, state_gaps = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].status_seq > rows[i - 1].status_seq) {
      lost += rows[i].status_seq - rows[i - 1].status_seq - 1;
    } else {
      ++duplicates;
    }
    if (rows[i].state_seq > rows[i - 1].state_seq) state_gaps += rows[i].state_seq - rows[i - 1].state_seq - 1;
  }
  json rec{{"samples_recorded", rows.size()},
           {"samples_lost", lost},
           {"out_of_order_or_duplicate", duplicates},
           {"plant_states_not_answered", state_gaps}};
  if (!rows.empty()) {
    rec["first_status_seq"] = rows.front().status_seq;
    rec["last_status_seq"] = rows.back().status_seq;
  }
  out["record"] = rec;
  if (!info.streams.is_null()) out["streams"] = info.streams;

  if (info.kind == "live" && !rows.empty()) {
    std::vector<double> age, compute, s2a;
    age.reserve(rows.size());
    compute.reserve(rows.size());
    s2a.reserve(rows.size());
    for (const auto& r : rows) {
      age.push_back(r.sample_age_us);
      compute.push_back(r.compute_us);
      s2a.push_back(r.plant_command_latency_us);
    }
    out["timing_us"] = json{{"sample_age", percentiles(age)},
                            {"compute", percentiles(compute)},
                            {"sensor_to_actuator", percentiles(s2a)}};
    out["timing_us"]["plant_commands_missed"] = rows.back().plant_commands_missed - rows.front().plant_commands_missed;
    out["timing_us"]["status_dropped_by_controller"] = rows.back().status_dropped;
    out["controller_cycle_allocations"] = rows.back().cycle_allocations;
  }
  return out;
}

namespace {

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

void run_gnuplot(const fs::path& dir, const std::string& script, json& warnings) {
  const fs::path script_path = dir / "plots.gp";
  {
    std::ofstream(script_path, std::ios::app) << script << "\n";
  }
  FILE* gp = popen(("cd '" + dir.string() + "' && gnuplot 2>&1").c_str(), "w");
  if (gp == nullptr) {
    warnings.push_back("cannot start gnuplot");
    return;
  }
  std::fputs(script.c_str(), gp);
  if (pclose(gp) != 0) warnings.push_back("gnuplot failed; see " + script_path.string());
}

std::string profile_plot(bool has_true, bool has_model, bool asymmetric) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,420 font ',10'\nset output 'fig5_profile.png'\n"
        "set datafile separator ','\nset title 'Friction profile f_s(x) (paper, Figure 5)'\n"
        "set xlabel 'position x (m)'\nset ylabel 'f_s (N)'\nset grid\nset key outside right\n"
        "plot ";
  std::vector<std::string> parts;
  if (has_true) {
    parts.push_back("'profile_true.csv' using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'true, forward'");
    if (asymmetric) parts.push_back("'profile_true.csv' using 1:3 with steps lw 1 lc rgb '#17becf' title 'true, backward'");
  }
  if (has_model) {
    parts.push_back("'profile_model.csv' using 1:2 with steps dt 2 lw 1.5 lc rgb '#d62728' title 'model, forward'");
  }
  for (std::size_t i = 0; i < parts.size(); ++i) gp << (i ? ", \\\n     " : "") << parts[i];
  gp << "\n";
  return gp.str();
}

// Figures 6 and 7 of the paper: position vs reference above, true vs estimated friction below.
std::string response_plot(const std::string& scheme, std::size_t first_row, std::size_t last_row,
                          std::size_t index) {
  std::ostringstream gp;
  const std::string range = "every ::" + std::to_string(first_row) + "::" + std::to_string(last_row);
  gp << "set terminal pngcairo size 1000,700 font ',10'\nset output 'response_" << index << "_" << scheme
     << ".png'\nset datafile separator ','\nunset title\nset multiplot layout 2,1 title 'scheme: " << scheme
     << "'\nset grid\nset key outside right\nset xlabel 'time (s)'\n"
     << "set ylabel 'position (m)'\n"
     << "plot 'record.csv' skip 1 " << range << " using 1:6 with lines dt 4 lc rgb '#444444' title 'reference', \\\n"
     << "     '' skip 1 " << range << " using 1:7 with lines lw 1.5 lc rgb '#1f77b4' title 'position'\n"
     << "set ylabel 'friction (N)'\n"
     << "plot 'record.csv' skip 1 " << range << " using 1:15 with lines lc rgb '#444444' title 'true', \\\n"
     << "     '' skip 1 " << range << " using 1:11 with lines lc rgb '#d62728' title 'estimated'\n"
     << "unset multiplot\n";
  return gp.str();
}

}  // namespace

json write_report(const std::string& dir_str) {
  const fs::path dir(dir_str);
  const auto rows = read_record((dir / "record.csv").string());
  if (rows.empty()) throw std::runtime_error((dir / "record.csv").string() + ": no rows recorded");
  const RunInfo info = read_run_info(dir_str);
  json summary = summarize_record(rows, info);
  json warnings = json::array();
  if (have_gnuplot()) {
    fs::remove(dir / "plots.gp");
    if (info.has_true_profile || info.has_model_profile) {
      run_gnuplot(dir, profile_plot(info.has_true_profile, info.has_model_profile, info.true_profile.asymmetric),
                  warnings);
    }
    std::size_t b = 0, index = 0;
    for (std::size_t i = 1; i <= rows.size(); ++i) {
      if (i == rows.size() || rows[i].scheme != rows[b].scheme) {
        run_gnuplot(dir, response_plot(rows[b].scheme, b, i - 1, index++), warnings);
        b = i;
      }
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
  std::snprintf(line, sizeof line, "| %-10s | %9s | %8s | %8s | %14s | %13s | %14s | %14s |\n", "scheme", "c^ end",
                "t5% (s)", "t1% (s)", "|F^-F| mean N", "|F^-F| max N", "RMS last cyc m", "end error m");
  os << line << "|------------|-----------|----------|----------|----------------|---------------|----------------|----------------|\n";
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
    std::snprintf(line, sizeof line, "| %-10s | %9s | %8s | %8s | %14s | %13s | %14s | %14s |\n",
                  r["scheme"].get<std::string>().c_str(), fmt(r["c_hat_final"], "%.4f").c_str(),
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
