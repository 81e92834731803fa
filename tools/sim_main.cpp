// tribo-sim: the offline twin. The same control core and plant emulator as the live processes, in one process
// on a virtual clock: deterministic and much faster than real time. Writes the same record and report as the
// monitor, so a live run can be compared with it row for row.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/common/data_dir.hpp"
#include "tribo/params/params.hpp"
#include "tribo/monitor/circle.hpp"
#include "tribo/monitor/report.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/sim/offline.hpp"
#include "tools/sim_circle.hpp"
#include "tools/sim_family.hpp"
#include "tools/sim_variants.hpp"

namespace {
using namespace tribo;
using tribo::sim::run_offline;
using tribo::tools::apply_setting;
using tribo::tools::paper_method;
using tribo::tools::Variant;
namespace fs = std::filesystem;

// The comparison of issue 8: variants of the observer x scenarios, each figure from the report's summary.
struct Scenario {
  const char* name;
  std::vector<std::string> sets;
  double delay_s;
};
// The learnt profile against the one a breakaway scan measures on the same plant, after 1, 5 and 20 strokes:
// RMS of the difference once the learnt table is scaled to the scan's mean (shape), and the ratio of the means
// (the table learns sliding friction at stroke speed, the scan breakaway).
std::string learning_table(const Params& base_params, const std::string& ballscrew) {
  std::string out = "| scenario | strokes | shape RMS error forward / backward | learnt mean / scanned mean |\n"
                    "|---|---:|---:|---:|\n";
  for (int screw = 0; screw < 2; ++screw) {
    Params p = base_params;
    if (screw) load_params_yaml(ballscrew, p);
    p.controller.axis.scheme = Scheme::constant;
    p.controller.axis.compensation.learn_period_m = screw ? p.plant.ballscrew_pitch_m : p.plant.paper_period_m;
    p.controller.axis.compensation.learn_bins = screw ? 50 : p.plant.paper_segments;
    p.run.duration_s = 20 * 0.5 * p.reference.levels.period_s;
    validate(p);
    const ProfileSet truth = plant_profile(p.plant);
    // The scan, as `tribo calibrate breakaway --offline` runs it.
    calibrate::BreakawayConfig bc;
    bc.period_m = p.controller.axis.compensation.learn_period_m;
    bc.positions = p.controller.axis.compensation.learn_bins;
    bc.start_m = p.plant.initial_position_m + 0.5 * bc.period_m / bc.positions;
    bc.repeats = 2;
    bc.kv_n_s_per_m = 100.0 * p.controller.axis.estimator.observer.mass_kg;
    bc.travel_min_m = p.plant.travel_min_m;
    bc.travel_max_m = p.plant.travel_max_m;
    bc.force_limit_n = p.controller.axis.output.force_limit_n;
    calibrate::BreakawayScan scan(bc);
    plant::VirtualPlant plant(plant::emulator_config_from(p.plant, p.rt.period_s), truth, p.plant.initial_position_m, 0.0);
    calibrate::run_scan(scan, plant);
    if (scan.failed()) {
      return out + "(the scan failed at position " + std::to_string(scan.current_position()) + " after " +
             std::to_string(scan.elapsed_s()) + " s: " + scan.failure() + ")\n";
    }
    const ProfileSet scanned = scan.profile();
    const auto stroke_cycles = static_cast<std::uint64_t>(std::llround(0.5 * p.reference.levels.period_s / p.rt.period_s));
    std::uint64_t cycle = 0;
    run_offline(p, truth, ProfileSet{}, 0.0, [&](const monitor::RecordRow&, const control::AxisController& c) {
      ++cycle;
      const std::uint64_t stroke = cycle / stroke_cycles;
      if (cycle % stroke_cycles != 0 || (stroke != 1 && stroke != 5 && stroke != 20)) return;
      const ProfileSet learnt = c.learner()->profile();
      const double level = c.learner()->learnt(-1.0) ? 0.5 * (learnt.forward.mean_n() / scanned.forward.mean_n() +
                                                              learnt.backward.mean_n() / scanned.backward.mean_n())
                                                     : learnt.forward.mean_n() / scanned.forward.mean_n();
      const calibrate::ProfileError e = calibrate::compare_profiles(learnt, scanned, level);
      char line[256];
      char bwd[32] = "- (not travelled)";
      if (c.learner()->learnt(-1.0)) std::snprintf(bwd, sizeof bwd, "%.2f %%", 100 * e.backward_rms_rel);
      std::snprintf(line, sizeof line, "| %s | %llu | %.2f %% / %s | %.3f |\n", screw ? "ballscrew" : "paper",
                    static_cast<unsigned long long>(stroke), 100 * e.forward_rms_rel, bwd, level);
      out += line;
    });
  }
  return out;
}

int compare(const Params& base_params, const std::string& out_dir) {
  const std::string ballscrew = tribo::data_file("ballscrew.yaml").string();
  const std::string robust = "@" + tribo::data_file("controller-robust.yaml").string();
  const std::vector<Scenario> scenarios = {
      {"paper, LuGre", {"@" + tribo::data_file("paper-lugre.yaml").string()}, 0.0},
      {"ballscrew, LuGre", {"@" + tribo::data_file("ballscrew-lugre.yaml").string()}, 0.0},
      {"paper", {}, 0.0},
      {"ballscrew", {"@" + ballscrew}, 0.0},
      {"1-period delay", {}, 1e-3},
      {"profile shift 1 segment", {"plant.profile_shift_m=0.01"}, 0.0},
      {"profile shift 5 segments", {"plant.profile_shift_m=0.05"}, 0.0},
      {"ballscrew, shift 0.3 mm", {"@" + ballscrew, "plant.profile_shift_m=0.0003"}, 0.0},
      {"high speed", {"reference.high_m=3.3", "plant.travel_max_m=3.6", "plant.max_speed_mps=40",
                      "controller.travel_max_m=3.5", "controller.following_error_m=4", "controller.max_speed_mps=30"},
       0.0},
  };
  const std::vector<Variant> variants = {
      {"none", {"controller.scheme=none"}},
      {"constant", {"controller.scheme=constant", "controller.observer_input=command"}},
      {"paper (position)", paper_method()},
      {"exact update", paper_method({"controller.observer_update=exact"})},
      {"delay-aware", paper_method({"controller.observer_input=applied", "PREDICT"})},
      {"standstill breakaway", paper_method({"controller.standstill=breakaway"})},
      {"phase tracking", paper_method({"controller.phase_candidates=200"})},
      {"online learning, no profile", {"controller.scheme=constant", "controller.observer_input=applied", "LEARN"}},
      {"all together", paper_method({"controller.observer_update=exact", "controller.observer_input=applied", "PREDICT",
                             "controller.standstill=breakaway", "controller.phase_candidates=200"})},
      // Presliding (presliding.hpp), with d = c mean(f_s) / sigma_0 the scenario's presliding distance (on the
      // Coulomb scenarios sigma_0 is plant.lugre_sigma0_n_per_m's default, which only sets the distance).
      {"presliding gate (5 d)", paper_method({"ADAPT"})},
      {"gate + bristle (1.25 d)", paper_method({"ADAPT", "BRISTLE"})},
      {"robust preset", {"controller.scheme=position", robust}},
  };
  nlohmann::json all = nlohmann::json::array();
  std::string table = "| scenario | scheme | mean \\|F^-F\\| moving, N | tracking RMS, last cycle, mm | "
                      "\\|end-of-stroke error\\|, mean, mm | \\|c^ - c\\| at end | dwell reversals, mean | "
                      "at rest after arrival, max, ms | \\|c^ drift\\| over a dwell, max |\n"
                      "|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const Scenario& sc : scenarios) {
    Params scenario = base_params;
    for (const auto& s : sc.sets) apply_setting(s, scenario);
    const double predict = sc.delay_s + 0.5 * scenario.rt.period_s;
    const double presliding_m = plant::presliding_distance_m(scenario.plant);
    for (const Variant& va : variants) {
      Params run = scenario;
      for (const auto& s : va.sets) {
        if (s == "PREDICT") {
          run.controller.axis.lookup.predict_s = predict;
        } else if (s == "ADAPT") {
          run.controller.axis.presliding.adapt_after_m = 5.0 * presliding_m;
        } else if (s == "BRISTLE") {
          run.controller.axis.presliding.bristle_m = 1.25 * presliding_m;
        } else if (s == "LEARN") {
          // As many bins per pitch as the scenario's profile has segments (100 over 1 m; 50 over the 5 mm lead).
          const bool screw = run.plant.profile == "ballscrew";
          run.controller.axis.compensation.learn_period_m = screw ? run.plant.ballscrew_pitch_m : run.plant.paper_period_m;
          run.controller.axis.compensation.learn_bins = screw ? 50 : run.plant.paper_segments;
        } else {
          apply_setting(s, run);
        }
      }
      validate(run);
      const ProfileSet truth = plant_profile(run.plant);
      const ProfileSet model = controller_profile(run);
      std::vector<monitor::RecordRow> rows;
      rows.reserve(static_cast<std::size_t>(run.run.duration_s / run.rt.period_s) + 1);
      const auto t0 = std::chrono::steady_clock::now();
      run_offline(run, truth, model, sc.delay_s, [&rows](const monitor::RecordRow& r, const control::AxisController&) { rows.push_back(r); });
      const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      monitor::RunInfo info;
      info.c_true = run.plant.c;
      info.true_profile = truth;
      info.has_true_profile = true;
      const nlohmann::json r = monitor::summarize(rows, 0, rows.size(), info);
      double end_err = 0.0;
      for (const auto& e : r["stroke_end_error_m"]) end_err += std::fabs(e.get<double>());
      if (!r["stroke_end_error_m"].empty()) end_err /= static_cast<double>(r["stroke_end_error_m"].size());
      const double fe = r["friction_error_moving_n"]["mean"].get<double>();
      const double rms = r["tracking_rms_per_cycle_m"].back().get<double>();
      const double c_hat = r["c_hat_final"].is_number() ? r["c_hat_final"].get<double>() : std::nan("");
      double reversals = 0.0, settle = 0.0, drift = 0.0;
      std::size_t strokes = 0;
      for (const auto& se : r["stroke_ends"]) {
        if (!se["arrived"].get<bool>()) continue;
        ++strokes;
        reversals += se["dwell_reversals"].get<double>();
        if (se["settle_s"].is_number()) settle = std::max(settle, se["settle_s"].get<double>());
        if (se["c_hat_drift"].is_number()) drift = std::max(drift, std::fabs(se["c_hat_drift"].get<double>()));
      }
      if (strokes > 0) reversals /= static_cast<double>(strokes);
      char line[640];
      std::snprintf(line, sizeof line, "| %s | %s | %.3f | %.3f | %.4f | %s | %.1f | %.0f | %s |\n", sc.name, va.name,
                    fe, 1e3 * rms, 1e3 * end_err,
                    std::isfinite(c_hat) && run.controller.axis.scheme != Scheme::constant
                        ? (std::to_string(std::fabs(c_hat - run.plant.c)).substr(0, 6)).c_str()
                        : "-",
                    reversals, 1e3 * settle,
                    run.controller.axis.scheme == Scheme::none ? "-" : (std::to_string(100.0 * drift).substr(0, 5) + " %").c_str());
      table += line;
      all.push_back({{"scenario", sc.name}, {"scheme", va.name}, {"settings", va.sets}, {"summary", r},
                     {"wall_s", wall_s}});
    }
  }
  table += "\n" + learning_table(base_params, ballscrew);
  fs::create_directories(out_dir);
  std::ofstream(fs::path(out_dir) / "comparison.json") << all.dump(2) << "\n";
  std::ofstream(fs::path(out_dir) / "comparison.md") << table;
  std::printf("%s", table.c_str());
  std::printf("comparison: %s\n", (fs::path(out_dir) / "comparison.json").string().c_str());
  return 0;
}

std::vector<std::string> split(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tribo-sim: the offline twin (control core + table model, deterministic, faster than real time)"};
  std::vector<std::string> config_files;
  std::string out_dir, schemes;
  std::vector<std::string> overrides;
  double delay_us = 0.0;
  bool no_report = false, comparison = false;
  int family = 0;
  std::uint64_t family_seed = 1;
  app.add_option("--config", config_files,
                 "YAML parameter file (see `tribo params`); repeatable, later files override earlier ones (a scenario, "
                 "then a controller preset)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides, "override one parameter: section.key=value (repeatable)");
  app.add_option("--schemes", schemes, "comma-separated schemes to run one after another (default: controller.scheme)");
  app.add_option("--out", out_dir, "output directory (default: run.out_dir); one sub-directory per scheme if several");
  app.add_option("--delay-us", delay_us, "measurement-to-actuation delay, us (live runs measure theirs)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--no-report", no_report, "write the records only");
  app.add_flag("--compare", comparison,
               "the observers (paper's and each improvement) on every scenario: one table (comparison.md); with "
               "reference.shape=circle, the circular test of each on the given scenario (circle.md, circle.png)");
  app.add_option("--family", family, "N tables of a family beyond the paper's model, each scheme on each: family.md "
                 "(tools/sim_family.hpp)")->check(CLI::Range(1, 1000));
  app.add_option("--seed", family_seed, "with --family: the seed the tables are drawn with (default 1)");
  CLI11_PARSE(app, argc, argv);

  try {
    if (family > 0) return tribo::family::run(family, family_seed, out_dir.empty() ? "runs/family" : out_dir);
    Params params;
    for (const auto& file : config_files) load_params_yaml(file, params);
    for (const auto& s : overrides) set_param(s, params);
    if (params.run.duration_s <= 0.0) throw std::invalid_argument("run.duration_s must be > 0 offline");
    validate(params);
    if (out_dir.empty()) out_dir = params.run.out_dir;
    if (comparison) {
      return params.reference.shape == control::Shape::circle ? tools::compare_circle(params, out_dir, delay_us * 1e-6)
                                                              : compare(params, out_dir);
    }
    const std::vector<std::string> list = schemes.empty() ? std::vector<std::string>{param::choice_name(params.controller.axis.scheme)}
                                                          : split(schemes);
    const ProfileSet truth = plant_profile(params.plant);

    nlohmann::json comparison = nlohmann::json::array();
    for (const auto& scheme : list) {
      Params run = params;
      set_param("controller.scheme=" + scheme, run);
      const ProfileSet model = controller_profile(run);
      const std::string dir = list.size() == 1 ? out_dir : (fs::path(out_dir) / scheme).string();
      fs::create_directories(dir);
      std::ofstream(fs::path(dir) / "params.yaml") << params_to_yaml(run);
      const auto t0 = std::chrono::steady_clock::now();
      // A two-mass axis read at its motor is read at its table too, as a machine builder measures a stroke's end
      // (a laser or a linear scale at the table): table/record.csv, the same rows with each table's own position
      // and velocity, and its report. The motor's encoder leads the table by the screw's wind-up.
      sim::OfflineLoop loop(run, truth, model, delay_us * 1e-6);
      const bool at_motor = loop.plant(0).emulator().table().read_at_motor();
      const fs::path table_dir = fs::path(dir) / "table";
      std::uint64_t cycles = 0;
      {
        monitor::RecordWriter record((fs::path(dir) / "record.csv").string());
        std::optional<monitor::RecordWriter> at_table;
        if (at_motor) {
          fs::create_directories(table_dir);
          at_table.emplace((table_dir / "record.csv").string());
        }
        cycles = loop.run([&](const monitor::RecordRow& r, const control::AxisController&) {
          record.write(r);
          if (!at_table) return;
          monitor::RecordRow t = r;
          t.position_m = loop.table_position_m(r.axis);
          t.velocity_mps = loop.table_velocity_mps(r.axis);
          at_table->write(t);
        });
      }
      const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      monitor::RunInfo info;
      info.kind = "offline";
      info.c_true = run.plant.c;
      info.true_profile = truth;
      info.has_true_profile = true;
      info.model_profile = model;
      info.has_model_profile = true;
      monitor::write_run_info(dir, info);
      if (at_motor) {
        monitor::write_run_info(table_dir.string(), info);
        std::ofstream(table_dir / "params.yaml") << params_to_yaml(run);
      }
      spdlog::info("{}: {} cycles ({} s of table time) in {:.3f} s wall, {:.0f}x real time", scheme, cycles,
                   run.run.duration_s, wall_s, run.run.duration_s / wall_s);
      if (!no_report) {
        nlohmann::json summary = monitor::write_report(dir);
        for (const auto& w : summary["warnings"]) spdlog::warn("{}", w.get<std::string>());
        if (at_motor) {
          monitor::write_report(table_dir.string());
          spdlog::info("{}: the same run read at the tables (their stroke ends, the circle): {}", scheme,
                       table_dir.string());
        }
        summary["dir"] = dir;
        comparison.push_back(summary);
      }
    }
    if (!no_report) {
      nlohmann::json table{{"runs", nlohmann::json::array()}};
      for (const auto& s : comparison) {
        for (const auto& r : s["runs"]) table["runs"].push_back(r);
      }
      std::printf("%s", monitor::summary_table(table).c_str());
      if (list.size() > 1) std::ofstream(fs::path(out_dir) / "comparison.json") << table.dump(2) << "\n";
      std::printf("report: %s\n", out_dir.c_str());
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
