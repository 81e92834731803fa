#include "tribo/monitor/report.hpp"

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

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

struct TimingMeasure {
  const char* name;
  double RecordRow::*field;
  const char* title;
};
// The per-cycle timings a live record carries, us.
const std::vector<TimingMeasure>& timing_measures() {
  static const std::vector<TimingMeasure> m = {
      {"controller_wake_latency", &RecordRow::wake_latency_us, "controller wake-up (state published -> cycle start)"},
      {"sample_age", &RecordRow::sample_age_us, "sample age (state sampled -> cycle start)"},
      {"compute", &RecordRow::compute_us, "controller compute (cycle start -> command written)"},
      {"sensor_to_actuator", &RecordRow::plant_command_latency_us, "sensor to actuator (state published -> command in)"},
      {"plant_wake_latency", &RecordRow::plant_wake_latency_us, "plant clock wake-up (due tick -> awake)"},
  };
  return m;
}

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

// A cycle in which the controller computed its law (not waiting for, or latched out of, a plant): only those
// say anything about the estimate.
bool driven(const RecordRow& r) { return r.controller_state == "active" || r.controller_state == "standby"; }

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
    if (rows[i].velocity_mps == 0.0 || !std::isfinite(rows[i].true_friction_n) || !driven(rows[i])) continue;
    const double err = std::fabs(rows[i].friction_estimate_n - rows[i].true_friction_n);
    sum += err;
    max = std::max(max, err);
    ++moving;
  }
  s["friction_error_moving_n"] =
      moving ? json{{"mean", sum / static_cast<double>(moving)}, {"max", max}, {"samples", moving}} : json(nullptr);
  s["cycles_not_driven"] = std::count_if(rows.begin() + static_cast<std::ptrdiff_t>(b),
                                         rows.begin() + static_cast<std::ptrdiff_t>(e),
                                         [](const RecordRow& r) { return !driven(r); });

  // Reference cycles start at each rising edge of the setpoint; strokes end where the setpoint switches.
  std::vector<std::size_t> switches;
  for (std::size_t i = b + 1; i < e; ++i) {
    if (rows[i].setpoint_m != rows[i - 1].setpoint_m) switches.push_back(i);
  }
  json stroke_end = json::array();
  for (std::size_t sw : switches) stroke_end.push_back(rows[sw - 1].error_m);
  stroke_end.push_back(rows[e - 1].error_m);
  s["stroke_end_error_m"] = stroke_end;
  // How each stroke ends: at rest or hunting, and what the dwell did to c^ (strokes.hpp).
  json ends = json::array();
  for (const StrokeEnd& se : stroke_ends(rows, b, e)) {
    ends.push_back({{"arrived", se.arrived}, {"settle_s", number_or_null(se.settle_s)},
                    {"dwell_reversals", se.dwell_reversals}, {"c_hat_drift", number_or_null(se.c_hat_drift)},
                    {"end_error_m", number_or_null(se.end_error_m)}});
  }
  s["stroke_ends"] = ends;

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
      if (rows[i].velocity_mps != 0.0 && std::isfinite(rows[i].true_friction_n) && driven(rows[i])) {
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

namespace {

// Rate of change of a cumulative counter after the warm-up, and its values then and at the end.
json resource(const std::vector<RecordRow>& rows, double RecordRow::*cpu_ms, double RecordRow::*rss_kib,
              double RecordRow::*faults, double warmup_s) {
  const RecordRow* first = nullptr;
  for (const auto& r : rows) {
    if (r.time_s >= warmup_s && r.*cpu_ms >= 0.0) {
      first = &r;
      break;
    }
  }
  const RecordRow& last = rows.back();
  if (first == nullptr || last.time_s <= first->time_s) return nullptr;
  double rss_max = 0.0;
  for (const auto& r : rows) {
    if (r.time_s >= warmup_s) rss_max = std::max(rss_max, r.*rss_kib);
  }
  const double span_s = last.time_s - first->time_s;
  return json{{"cpu_percent_of_one_core", 100.0 * (last.*cpu_ms - first->*cpu_ms) * 1e-3 / span_s},
              {"rss_kib_after_warmup", first->*rss_kib},
              {"rss_kib_at_end", last.*rss_kib},
              {"rss_kib_max_after_warmup", rss_max},
              {"minor_faults_after_warmup", last.*faults - first->*faults},
              {"warmup_s", warmup_s},
              {"measured_over_s", span_s}};
}

}  // namespace

MissesByPlantClock misses_by_plant_clock(const std::vector<RecordRow>& all) {
  // The period: the median sample-time step between consecutive states of an axis.
  std::vector<double> steps;
  std::map<std::uint32_t, const RecordRow*> prev;
  for (const auto& r : all) {
    const RecordRow*& p = prev[r.axis];
    if (p != nullptr && r.state_seq == p->state_seq + 1) {
      steps.push_back(static_cast<double>(r.state_sample_time_ns - p->state_sample_time_ns) * 1e-3);
    }
    p = &r;
  }
  MissesByPlantClock out;
  if (steps.empty()) return out;
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
  const double half_period_us = 0.5 * steps[steps.size() / 2];
  prev.clear();
  for (const auto& r : all) {
    const RecordRow*& p = prev[r.axis];
    if (p != nullptr && r.plant_commands_missed > p->plant_commands_missed) {
      // The plant counted, at this state or one between the two rows, a previous state left unanswered.
      const std::uint64_t n = r.plant_commands_missed - p->plant_commands_missed;
      const bool late = std::max(p->plant_wake_latency_us, r.plant_wake_latency_us) > half_period_us;
      (late ? out.plant_late : out.plant_on_time) += n;
    }
    p = &r;
  }
  return out;
}

json summarize_record(const std::vector<RecordRow>& all, const RunInfo& info) {
  json out;
  out["kind"] = info.kind;
  json runs = json::array();
  std::uint64_t lost = 0, duplicates = 0, state_gaps = 0, controller_changes = 0;
  std::vector<std::uint32_t> axes;
  for (const auto& r : all) {
    if (std::find(axes.begin(), axes.end(), r.axis) == axes.end()) axes.push_back(r.axis);
  }
  std::sort(axes.begin(), axes.end());
  for (std::uint32_t axis : axes) {
    std::vector<RecordRow> rows;
    for (const auto& r : all) {
      if (r.axis == axis) rows.push_back(r);
    }
    std::size_t b = 0;
    for (std::size_t i = 1; i <= rows.size(); ++i) {
      if (i == rows.size() || rows[i].scheme != rows[b].scheme) {
        json run = summarize(rows, b, i, info);
        run["axis"] = axis;
        runs.push_back(run);
        b = i;
      }
    }
    // Loss: status sequence numbers of an axis must be contiguous for each controller; each gap is a lost record
    // row. A change of controller (a hot standby taking over) starts a new count.
    for (std::size_t i = 1; i < rows.size(); ++i) {
      if (rows[i].controller_id != rows[i - 1].controller_id) {
        ++controller_changes;
      } else if (rows[i].status_seq > rows[i - 1].status_seq) {
        lost += rows[i].status_seq - rows[i - 1].status_seq - 1;
      } else {
        ++duplicates;
      }
      if (rows[i].state_seq > rows[i - 1].state_seq) state_gaps += rows[i].state_seq - rows[i - 1].state_seq - 1;
    }
  }
  out["runs"] = runs;
  json rec{{"samples_recorded", all.size()},
           {"axes", axes.size()},
           {"samples_lost", lost},
           {"out_of_order_or_duplicate", duplicates},
           {"plant_states_not_answered", state_gaps},
           {"controller_changes", controller_changes}};
  if (!all.empty()) {
    rec["first_status_seq"] = all.front().status_seq;
    rec["last_status_seq"] = all.back().status_seq;
  }
  out["record"] = rec;
  if (!info.streams.is_null()) out["streams"] = info.streams;

  if (info.kind == "live" && !all.empty()) {
    json timing;
    for (const auto& m : timing_measures()) {
      std::vector<double> v;
      v.reserve(all.size());
      for (const auto& r : all) v.push_back(r.*(m.field));
      timing[m.name] = percentiles(v);
    }
    const RecordRow& first = all.front();
    const RecordRow& last = all.back();
    if (axes.size() > 1) {
      // The whole round of one tick: the latest command of all axes answering the same plant tick.
      std::map<std::uint64_t, double> round;
      for (const auto& r : all) {
        if (r.plant_command_latency_us < 0) continue;
        double& worst = round[r.state_seq];
        worst = std::max(worst, r.plant_command_latency_us);
      }
      std::vector<double> v;
      v.reserve(round.size());
      for (const auto& kv : round) v.push_back(kv.second);
      timing["sensor_to_actuator_all_axes"] = percentiles(v);
    }
    timing["plant_commands_missed"] = last.plant_commands_missed - first.plant_commands_missed;
    const MissesByPlantClock misses = misses_by_plant_clock(all);
    timing["plant_commands_missed_plant_late"] = misses.plant_late;
    timing["plant_commands_missed_plant_on_time"] = misses.plant_on_time;
    timing["controller_deadline_misses"] = last.deadline_misses - first.deadline_misses;
    timing["status_dropped_by_controller"] = last.status_dropped;
    out["timing_us"] = timing;
    out["controller_cycle_allocations"] = last.cycle_allocations;
    const double warmup_s = std::min(2.0, 0.2 * last.time_s);
    out["resources"] = json{
        {"controller", resource(all, &RecordRow::cpu_time_ms, &RecordRow::rss_kib, &RecordRow::minor_faults, warmup_s)},
        {"plant", resource(all, &RecordRow::plant_cpu_time_ms, &RecordRow::plant_rss_kib,
                           &RecordRow::plant_minor_faults, warmup_s)}};
  }
  return out;
}

namespace {

// Each segment is drawn as a step and again as a horizontal bar of its length, so the last one shows too.
std::string profile_plot(const RunInfo& info) {
  const bool has_true = info.has_true_profile, has_model = info.has_model_profile;
  const bool asymmetric = has_true && info.true_profile.asymmetric;
  auto bars = [](const char* file, int column, const ProfileSet& p, const char* style) {
    std::ostringstream s;
    s << "'" << file << "' using 1:" << column << ":(" << p.forward.segment_m() << "):(0) with vectors nohead "
      << style << " notitle";
    return s.str();
  };
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,420 font ',10'\nset output 'fig5_profile.png'\n"
        "set datafile separator ','\nset title 'Friction profile f_s(x) (paper, Figure 5)'\n"
        "set xlabel 'position x (m)'\nset ylabel 'f_s (N)'\nset grid\nset key outside right\n"
        "plot ";
  std::vector<std::string> parts;
  if (has_true) {
    parts.push_back("'profile_true.csv' using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'true, forward'");
    parts.push_back(bars("profile_true.csv", 2, info.true_profile, "lw 2 lc rgb '#1f77b4'"));
    if (asymmetric) {
      parts.push_back("'profile_true.csv' using 1:3 with steps lw 1 lc rgb '#17becf' title 'true, backward'");
      parts.push_back(bars("profile_true.csv", 3, info.true_profile, "lw 1 lc rgb '#17becf'"));
    }
  }
  if (has_model) {
    parts.push_back("'profile_model.csv' using 1:2 with steps dt 2 lw 1.5 lc rgb '#d62728' title 'model, forward'");
    parts.push_back(bars("profile_model.csv", 2, info.model_profile, "dt 2 lw 1.5 lc rgb '#d62728'"));
  }
  for (std::size_t i = 0; i < parts.size(); ++i) gp << (i ? ", \\\n     " : "") << parts[i];
  gp << "\n";
  return gp.str();
}

// Figures 6 and 7 of the paper: position vs reference above, true vs estimated friction below (axis 0).
std::string response_plot(const std::string& scheme, std::size_t first_row, std::size_t last_row,
                          std::size_t index) {
  std::ostringstream gp;
  const std::string range = "every ::" + std::to_string(first_row) + "::" + std::to_string(last_row);
  auto col = [](const char* name) { return "$" + std::to_string(record_column(name)); };
  auto series = [&](const char* y) {
    return " using " + std::to_string(record_column("time_s")) + ":(" + col("axis") + " == 0 ? " + col(y) + " : NaN)";
  };
  gp << "set terminal pngcairo size 1000,700 font ',10'\nset output 'response_" << index << "_" << scheme
     << ".png'\nset datafile separator ','\nunset title\nset multiplot layout 2,1 title 'scheme: " << scheme
     << " (axis 0)'\nset grid\nset key outside right\nset xlabel 'time (s)'\n"
     << "set ylabel 'position (m)'\n"
     << "plot 'record.csv' skip 1 " << range << series("setpoint_m")
     << " with lines dt 4 lc rgb '#444444' title 'reference', \\\n"
     << "     '' skip 1 " << range << series("position_m") << " with lines lw 1.5 lc rgb '#1f77b4' title 'position'\n"
     << "set ylabel 'friction (N)'\n"
     << "plot 'record.csv' skip 1 " << range << series("true_friction_n")
     << " with lines lc rgb '#444444' title 'true', \\\n"
     << "     '' skip 1 " << range << series("friction_estimate_n")
     << " with lines lc rgb '#d62728' title 'estimated'\n"
     << "unset multiplot\n";
  return gp.str();
}

// Latency histograms with log-scale counts (as LinuxCNC's latency-histogram draws them): 2 us bins up to 2 ms,
// one overflow bin beyond. Writes timing_histogram.csv and returns the script that plots it.
std::string timing_histogram(const fs::path& dir, const std::vector<RecordRow>& rows) {
  constexpr double kBinUs = 2.0;
  constexpr std::size_t kBins = 1001;
  const auto& measures = timing_measures();
  std::vector<std::vector<std::uint64_t>> counts(measures.size(), std::vector<std::uint64_t>(kBins, 0));
  for (const auto& r : rows) {
    for (std::size_t m = 0; m < measures.size(); ++m) {
      const double v = r.*(measures[m].field);
      if (!(v >= 0.0)) continue;
      ++counts[m][std::min(kBins - 1, static_cast<std::size_t>(v / kBinUs))];
    }
  }
  std::ofstream out(dir / "timing_histogram.csv");
  out << "bin_start_us";
  for (const auto& m : measures) out << ',' << m.name;
  out << "\n";
  for (std::size_t b = 0; b < kBins; ++b) {
    out << static_cast<double>(b) * kBinUs;
    for (std::size_t m = 0; m < measures.size(); ++m) out << ',' << counts[m][b];
    out << "\n";
  }
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000," << 200 * measures.size() << " font ',9'\nset output 'timing_histograms.png'\n"
        "set datafile separator ','\nset multiplot layout " << measures.size()
     << ",1 title 'Loop timing: counts per 2 us bin, log scale (last bin: 2 ms and more)'\n"
        "set logscale y\nset yrange [0.8:*]\nset xrange [0:*]\nset ylabel 'count'\nset grid\nset key top right\n";
  for (std::size_t m = 0; m < measures.size(); ++m) {
    if (m + 1 == measures.size()) gp << "set xlabel 'us'\n";
    gp << "plot 'timing_histogram.csv' skip 1 using 1:($" << m + 2 << " > 0 ? $" << m + 2
       << " : NaN) with impulses lw 2 title '" << measures[m].title << "'\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

}  // namespace

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

void run_gnuplot(const std::string& dir, const std::string& script_name, const std::string& script, json& warnings) {
  const fs::path script_path = fs::path(dir) / script_name;
  {
    std::ofstream(script_path, std::ios::app) << script << "\n";
  }
  FILE* gp = popen(("cd '" + dir + "' && gnuplot 2>&1").c_str(), "w");
  if (gp == nullptr) {
    warnings.push_back("cannot start gnuplot");
    return;
  }
  std::fputs(script.c_str(), gp);
  if (pclose(gp) != 0) warnings.push_back("gnuplot failed; see " + script_path.string());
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
        run_gnuplot(dir.string(), "plots.gp", response_plot(rows[b].scheme, b, i, index++), warnings);
        b = rows.size();
      }
    }
    if (info.kind == "live") run_gnuplot(dir.string(), "plots.gp", timing_histogram(dir, rows), warnings);
    if (circle) {
      // The ballbar plot: the radial error, its scale the largest error rounded up.
      const double worst_um = 1e6 * std::max(std::fabs(circle->radial_error_min_m), std::fabs(circle->radial_error_max_m));
      const std::string title = "Circular test, " + rows.front().scheme + ": R " +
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
