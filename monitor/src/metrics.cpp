#include "report_parts.hpp"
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

// The per-cycle timings a live record carries, us.
const std::vector<TimingMeasure>& timing_measures() {
  static const std::vector<TimingMeasure> m = {
      {"controller_wake_latency", static_cast<std::int64_t RecordRow::*>(&RecordRow::wake_latency_ns), "controller wake-up (state published -> cycle start)"},
      {"sample_age", static_cast<std::int64_t RecordRow::*>(&RecordRow::sample_age_ns), "sample age (state sampled -> cycle start)"},
      {"compute", static_cast<std::int64_t RecordRow::*>(&RecordRow::compute_ns), "controller compute (cycle start -> command written)"},
      {"sensor_to_actuator", static_cast<std::int64_t RecordRow::*>(&RecordRow::plant_command_latency_ns), "sensor to actuator (state published -> command in)"},
      {"plant_wake_latency", static_cast<std::int64_t RecordRow::*>(&RecordRow::plant_wake_latency_ns), "plant clock wake-up (due tick -> awake)"},
  };
  return m;
}

namespace {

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

}  // namespace

// A cycle in which the controller computed its law (not waiting for, or latched out of, a plant): only those
// say anything about the estimate.
bool driven(const RecordRow& r) { return r.state == ControllerState::active || r.state == ControllerState::standby; }

json summarize(const std::vector<RecordRow>& rows, std::size_t b, std::size_t e, const RunInfo& info) {
  json s;
  s["scheme"] = scheme_name(rows[b].scheme);
  s["samples"] = e - b;
  s["start_s"] = rows[b].time_s;
  s["duration_s"] = rows[e - 1].time_s - rows[b].time_s;
  const bool estimates_c = rows[b].scheme == Scheme::position || rows[b].scheme == Scheme::asymmetric;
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

  // Reference cycles start at each rising stroke of the setpoint; strokes end where the next one starts
  // (strokes.hpp: where the setpoint moves after it held still).
  const std::vector<std::size_t> switches = stroke_starts(rows, b, e);
  json stroke_end = json::array();
  for (std::size_t sw : switches) stroke_end.push_back(rows[sw - 1].error_m);
  stroke_end.push_back(rows[e - 1].error_m);
  s["stroke_end_error_m"] = stroke_end;
  // How each stroke ends: at rest or hunting, and what the dwell did to c^ (strokes.hpp).
  json ends = json::array();
  for (const StrokeEnd& se : stroke_ends(rows, b, e)) {
    ends.push_back({{"arrived", se.arrived}, {"settle_s", number_or_null(se.settle_s)},
                    {"dwell_reversals", se.dwell_reversals}, {"c_hat_drift", number_or_null(se.c_hat_drift)},
                    {"end_error_m", number_or_null(se.end_error_m)},
                    {"overshoot_m", number_or_null(se.overshoot_m)}});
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
      const bool late = 0.001 * static_cast<double>(std::max(p->plant_wake_latency_ns, r.plant_wake_latency_ns)) > half_period_us;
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
      } else if (rows[i].seq > rows[i - 1].seq) {
        lost += rows[i].seq - rows[i - 1].seq - 1;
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
    rec["first_status_seq"] = all.front().seq;
    rec["last_status_seq"] = all.back().seq;
  }
  out["record"] = rec;
  if (!info.streams.is_null()) out["streams"] = info.streams;
  if (!info.live_view.is_null()) out["live_view"] = info.live_view;

  if (info.kind == "live" && !all.empty()) {
    json timing;
    for (const auto& m : timing_measures()) {
      std::vector<double> v;
      v.reserve(all.size());
      for (const auto& r : all) v.push_back(m.us(r));
      timing[m.name] = percentiles(v);
    }
    const RecordRow& first = all.front();
    const RecordRow& last = all.back();
    if (axes.size() > 1) {
      // The whole round of one tick: the latest command of all axes answering the same plant tick.
      std::map<std::uint64_t, double> round;
      for (const auto& r : all) {
        if (r.plant_command_latency_ns < 0) continue;
        double& worst = round[r.state_seq];
        worst = std::max(worst, 0.001 * static_cast<double>(r.plant_command_latency_ns));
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

}  // namespace tribo::monitor
