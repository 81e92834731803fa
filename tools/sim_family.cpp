#include "tools/sim_family.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>

#include "tools/axis_model_json.hpp"
#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/calibrate/speed_curve_fit.hpp"
#include "tribo/calibrate/speed_sweep.hpp"
#include "tribo/calibrate/tuning.hpp"
#include "tribo/common/data_dir.hpp"
#include "tribo/monitor/report.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/plant/virtual_plant.hpp"
#include "tribo/sim/offline.hpp"

namespace tribo::family {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// What a run is judged by (the issue's goals): friction error while moving, the worst stroke end, the worst dwell's
// reversals and the largest drift of c^ over a dwell.
struct Score {
  double friction_error_n = 0.0;
  double worst_end_m = 0.0;
  double worst_dwell_reversals = 0.0;
  double worst_drift = 0.0;
};

Score score(const json& r) {
  Score s;
  s.friction_error_n = r["friction_error_moving_n"]["mean"].get<double>();
  for (const auto& e : r["stroke_end_error_m"]) s.worst_end_m = std::max(s.worst_end_m, std::fabs(e.get<double>()));
  for (const auto& se : r["stroke_ends"]) {
    if (!se["arrived"].get<bool>()) continue;
    s.worst_dwell_reversals = std::max(s.worst_dwell_reversals, se["dwell_reversals"].get<double>());
    if (se["c_hat_drift"].is_number()) {
      s.worst_drift = std::max(s.worst_drift, std::fabs(se["c_hat_drift"].get<double>()));
    }
  }
  return s;
}

// Setup: the table with the variant's settings ("key=value" or "@file.yaml").
Params with(const Params& table, const std::vector<std::string>& sets) {
  Params run = table;
  for (const auto& s : sets) {
    if (!s.empty() && s[0] == '@') {
      load_params_yaml(s.substr(1), run);
    } else {
      set_param(s, run);
    }
  }
  validate(run);
  return run;
}

// Setup: one offline run of a table with the variant's settings.
json run_one(const Params& table, const std::vector<std::string>& sets) {
  const Params run = with(table, sets);
  const ProfileSet truth = plant_profile(run.plant);
  std::vector<monitor::RecordRow> rows;
  rows.reserve(static_cast<std::size_t>(run.run.duration_s / run.rt.period_s) + 16);
  sim::run_offline(run, truth, controller_profile(run), 0.0,
                   [&rows](const monitor::RecordRow& r, const control::AxisController&) { rows.push_back(r); });
  monitor::RunInfo info;
  info.c_true = run.plant.c;
  info.true_profile = truth;
  info.has_true_profile = true;
  return monitor::summarize(rows, 0, rows.size(), info);
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// The speed sweep on the table, as `tribo calibrate speed --offline --bandwidth 32` runs it (sweep_config), and its
// map: the mean of the two directions' fits, or nothing when a direction cannot be fitted (what failed, in `out`);
// and the contact's distance at its reversals.
std::optional<SpeedCurve> swept_map(const Params& table, json& out, double& contact_m, double& resolution_m,
                                    std::optional<ProfileSet>& profile) {
  contact_m = NAN;
  const calibrate::SpeedSweepConfig c = sweep_config(table);
  plant::VirtualPlant emu(plant::emulator_config_from(table.plant, table.rt.period_s), plant_profile(table.plant),
                          table.plant.initial_position_m, 100e-6);
  calibrate::SpeedSweep sweep(c, table.plant.initial_position_m);
  calibrate::run_scan(sweep, emu, calibrate::RunLimits{5000.0});
  resolution_m = calibrate::reversal_resolution_m(sweep, table.rt.period_s);
  if (sweep.failed()) {
    out["failure"] = sweep.failure();
    return std::nullopt;
  }
  std::vector<calibrate::SpeedPoint> dir[2];
  int unsteady = 0;
  for (const auto& r : sweep.runs()) {
    if (r.steady) dir[r.direction > 0 ? 0 : 1].push_back({r.speed_mps, r.force_n});
    unsteady += r.steady ? 0 : 1;
  }
  out["unsteady_runs"] = unsteady;
  try {
    // The profile from scratch: where the window spans the profile's period (the ballscrew's lead, four times), the
    // slowest runs slid over it; elsewhere (the paper's 1 m) one run each way over a whole period at 50 mm/s, 20 s a
    // direction (at 2 mm/s it would be 500 s), in segments of 10 mm at most. Either taken to rest through a first
    // fit of the curve with its level free and back through the contact's bristle; then the fit again on that
    // profile's level.
    const ProfileSet truth = controller_profile(table);
    const double period = truth.forward.period_m(), origin = truth.forward.origin_m();
    const calibrate::SpeedCurveFit f0 = calibrate::fit_speed_curve(dir[0]), b0 = calibrate::fit_speed_curve(dir[1]);
    const double level = 0.5 * (f0.level_n + b0.level_n), d = calibrate::contact_distance_m(sweep, level);
    const double bristle = std::isfinite(d) && d >= resolution_m ? d : 0.0;
    const int segments = std::max(50, static_cast<int>(std::ceil(period / 0.01 - 1e-9)));
    if (c.window_end_m - c.window_start_m >= period) {
      profile = calibrate::profile_through_contact(sweep, sweep, period, origin, 50, f0.curve, b0.curve, bristle,
                                                   level, resolution_m);
    } else if (bristle == 0.0) {
      // A rigid contact (no presliding the reversals resolve): the breakaway scan's ramps read it at rest, where the
      // runs at speed miss a Stribeck dip they cannot resolve (the 1 kg table sticks and slips in the slow runs).
      calibrate::BreakawayConfig bc;
      bc.start_m = origin + 0.5 * period / segments;
      bc.period_m = period;
      bc.positions = segments;
      bc.repeats = 1;
      bc.force_limit_n = table.controller.axis.output.force_limit_n;
      bc.kv_n_s_per_m = 100.0 * table.controller.axis.estimator.observer.mass_kg;
      bc.travel_min_m = table.plant.travel_min_m;
      bc.travel_max_m = table.plant.travel_max_m;
      plant::VirtualPlant fresh(plant::emulator_config_from(table.plant, table.rt.period_s), plant_profile(table.plant),
                                table.plant.initial_position_m, 100e-6);
      calibrate::BreakawayScan scan(bc);
      calibrate::run_scan(scan, fresh, calibrate::RunLimits{5000.0});
      if (scan.failed()) throw std::invalid_argument(std::string("breakaway scan: ") + scan.failure());
      profile = scan.profile();
    } else {
      calibrate::SpeedSweepConfig pc = c;
      pc.speeds_mps = {0.05};
      pc.window_start_m = origin;
      pc.window_end_m = origin + period;
      pc.max_samples = static_cast<std::size_t>(4.0 * (period + 0.1) / 0.05 / table.rt.period_s) + 100000;
      plant::VirtualPlant fresh(plant::emulator_config_from(table.plant, table.rt.period_s), plant_profile(table.plant),
                                table.plant.initial_position_m, 100e-6);
      calibrate::SpeedSweep runs(pc, table.plant.initial_position_m);
      calibrate::run_scan(runs, fresh, calibrate::RunLimits{5000.0});
      if (runs.failed()) throw std::invalid_argument(std::string("profile runs: ") + runs.failure());
      profile = calibrate::profile_through_contact(runs, sweep, period, origin, segments, f0.curve, b0.curve, bristle,
                                                   level, resolution_m);
    }
    const calibrate::ProfileError e = calibrate::compare_profiles(*profile, plant_profile(table.plant));
    out["profile_rms_error"] = {e.forward_rms_rel, e.backward_rms_rel};
    const auto f = calibrate::fit_sweep_runs(sweep, 1, &profile->forward);
    const auto b = calibrate::fit_sweep_runs(sweep, -1, &profile->backward);
    const SpeedCurve map = calibrate::mean_of_directions(f, b);
    contact_m = calibrate::contact_distance_m(sweep, 0.5 * (f.level_n + b.level_n), &*profile);
    out["sweep_contact_m"] = std::isfinite(contact_m) ? contact_m : -1.0;
    out["sliding_ratio"] = map.sliding_ratio;
    out["stribeck_speed_mps"] = map.stribeck_speed_mps;
    out["viscous_n_s_per_m"] = map.viscous_n_s_per_m;
    return map;
  } catch (const std::invalid_argument& e) {
    out["failure"] = e.what();
    return std::nullopt;
  }
}

std::vector<std::string> map_keys(const SpeedCurve& m, double c) {
  return {"controller.sliding_ratio=" + number(m.sliding_ratio),
          "controller.stribeck_speed_mps=" + number(m.stribeck_speed_mps),
          "controller.viscous_n_s_per_m=" + number(m.viscous_n_s_per_m / c)};
}

// The issue's goals for one scheme over the family: 3x the constant scheme's friction error, no reversal in a
// dwell, c^ within 10 % over every dwell, every stroke end within 10 um on a ballscrew and 0.1 mm on the paper's.
struct Goals {
  int tables = 0, wins = 0, still = 0, steady = 0, ends = 0;
  void add(const Score& s, double ratio, bool ballscrew) {
    ++tables;
    wins += ratio >= 3.0 ? 1 : 0;
    still += s.worst_dwell_reversals == 0.0 ? 1 : 0;
    steady += s.worst_drift <= 0.1 ? 1 : 0;
    ends += s.worst_end_m <= (ballscrew ? 10e-6 : 1e-4) ? 1 : 0;
  }
  std::string describe() const {
    const std::string of = " of " + std::to_string(tables);
    return "3x the constant scheme on " + std::to_string(wins) + of + ", no dwell reversal on " +
           std::to_string(still) + of + ", c^ within 10 % over every dwell on " + std::to_string(steady) + of +
           ", every stroke end within its bound on " + std::to_string(ends) + of;
  }
};

std::string family_plot() {
  return "set terminal pngcairo size 1200,600\nset output 'family.png'\nset datafile separator ','\n"
         "set title 'The family of tables: mean |F^ - F| while moving, each scheme (tribo-sim --family)'\n"
         "set style data histograms\nset style histogram clustered gap 1\nset style fill solid 0.8 border -1\n"
         "set logscale y\nset grid y\nset ylabel 'N'\nset xlabel 'table (even: the paper table, odd: the ballscrew)'\n"
         "set key outside right noenhanced\nplot for [i=2:7] 'family.csv' using i:xtic(1) title columnheader(i)\n";
}

}  // namespace

std::vector<Table> draw(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto log_uniform = [&](double lo, double hi) { return lo * std::pow(hi / lo, unit(rng)); };
  std::vector<Table> tables;
  for (int i = 0; i < n; ++i) {
    Table t;
    t.index = i;
    t.ballscrew = i % 2 == 1;
    t.sliding_ratio = 0.6 + 0.4 * unit(rng);
    t.stribeck_speed_mps = log_uniform(0.005, 0.1);
    t.viscous_n_s_per_m = 20.0 * unit(rng);
    const bool rigid = unit(rng) < 0.2;
    const double travel = log_uniform(1e-4, 5e-3);
    t.presliding_m = rigid ? 0.0 : travel;
    tables.push_back(t);
  }
  return tables;
}

calibrate::SpeedSweepConfig sweep_config(const Params& table) {
  calibrate::SpeedSweepConfig c;
  const double top = std::min(0.3, 0.8 * table.controller.envelope.max_speed_mps);
  c.speeds_mps = calibrate::log_spaced_speeds(0.002, top, 12);
  c.window_start_m = table.plant.initial_position_m - 0.01;
  c.window_end_m = table.plant.initial_position_m + 0.01;
  c.mass_kg = table.controller.axis.estimator.observer.mass_kg;
  // `--bandwidth 32`: at the default 16 Hz the paper's 1 kg tables stick and slip in 4-13 of the 24 runs (one of
  // seed 1 too many to fit), at 64 Hz the ballscrew's do; 32 Hz is a rigid table's setting (the two-mass ballscrew's
  // 150 Hz mode on its motor's encoder takes 16 Hz, not 32: docs/tuning.md).
  c.bandwidth_hz = 32.0;
  c.force_limit_n = table.controller.axis.output.force_limit_n;
  c.travel_min_m = table.plant.travel_min_m;
  c.travel_max_m = table.plant.travel_max_m;
  return c;
}

Params plant_of(const Table& t) {
  Params p;
  load_params_yaml(data_file(t.ballscrew ? "ballscrew-lugre.yaml" : "paper-lugre.yaml").string(), p);
  p.plant.static_ratio = 1.0;  // the profile is the breakaway level; the map's curve takes it down with speed
  p.plant.coulomb_ratio = t.sliding_ratio;
  p.plant.stribeck_velocity_mps = t.stribeck_speed_mps;
  p.plant.viscous_n_s_per_m = t.viscous_n_s_per_m;
  if (t.presliding_m > 0.0) {
    p.plant.friction_model = plant::FrictionModel::lugre;
    // The contact's stiffness for its travel at the mean breakaway, and the bristle's damping ratio 0.5.
    p.plant.lugre_sigma0_n_per_m = p.plant.c * plant_profile(p.plant).forward.mean_n() / t.presliding_m;
    p.plant.lugre_sigma1_n_s_per_m = std::sqrt(p.plant.lugre_sigma0_n_per_m * p.plant.mass_kg);
  } else {
    p.plant.friction_model = plant::FrictionModel::coulomb;
  }
  // The strokes as a machine moves them, a trapezoidal velocity (reference.move_*): square steps at the tuned
  // gains ask more than the force limit for most of a stroke (the paper's 1.1 m at 200 kN/m) or leave the speed
  // envelope (the ballscrew's 10 mm at 1.1 MN/m). The ballscrew at 50 mm/s and 1 m/s^2, the paper's table at 2 m/s
  // and 20 m/s^2 (its square steps peaked at 7.5 m/s): 1.1 m in 0.65 s of its 2 s half period.
  p.reference.shape = control::Shape::move;
  if (!t.ballscrew) {
    p.reference.move_speed_mps = 2.0;
    p.reference.move_accel_mps2 = 20.0;
  }
  validate(p);
  return p;
}

int run(int n, std::uint64_t seed, const std::string& out_dir) {
  const std::string robust = "@" + data_file("controller-robust.yaml").string();
  const std::vector<Table> tables = draw(n, seed);
  std::string md = "| table | ratio | Stribeck mm/s | viscous N s/m | presliding mm | scheme | "
                   "mean \\|F^-F\\| moving, N | worst stroke end, mm | dwell reversals, worst | "
                   "\\|c^ drift\\| over a dwell, max | constant / this |\n|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|\n";
  std::string calib = "| table | ratio, true / swept | Stribeck mm/s, true / swept | viscous N s/m, true / swept | "
                      "presliding mm, true / reversals | profile RMS error fwd / bwd | unsteady runs | failure |\n"
                      "|---:|---|---|---|---|---|---:|---|\n";
  std::string csv = "table,none,constant,paper,constant_tuned,best_true,best_measured\n";
  json all = json::array();
  Goals met_true, met_measured;
  for (const Table& t : tables) {
    const Params table = plant_of(t);
    // tribo's best: the preset, the table's friction map, the settings its contact's presliding distance gives,
    // and the position loop's gains tuned for the axis (calibrate/tuning.hpp, as `tribo tune` picks them).
    // Twice: with the true map, distance and profile, and with the ones measured on the table from scratch
    // (swept_map). A measured distance the reversals do not resolve is a rigid contact.
    calibrate::TuneGoals goals;
    goals.force_limit_n = table.controller.axis.output.force_limit_n;
    const calibrate::Tuning gains = calibrate::tune(tools::axis_of_plant(table, 100e-6), goals);
    const std::vector<std::string> tuned = {"controller.kp_n_per_m=" + number(gains.gains.kp_n_per_m),
                                            "controller.kd_n_s_per_m=" + number(gains.gains.kd_n_s_per_m)};
    auto best = [&](const std::optional<SpeedCurve>& map, double distance_m, double rigid_below_m) {
      std::vector<std::string> v = {"controller.scheme=position", robust};
      if (map) {
        for (const auto& k : map_keys(*map, table.plant.c)) v.push_back(k);
      }
      for (const auto& [key, value] : calibrate::contact_settings(distance_m, rigid_below_m).controller_keys()) {
        v.push_back("controller." + key + "=" + number(value));
      }
      v.insert(v.end(), tuned.begin(), tuned.end());
      return v;
    };
    json calibration;
    double contact = NAN, resolution = 0.0;
    std::optional<ProfileSet> profile;
    const std::optional<SpeedCurve> swept = swept_map(table, calibration, contact, resolution, profile);
    fs::create_directories(out_dir);
    const std::string stem = (fs::path(out_dir) / ("table-" + std::to_string(t.index))).string();
    if (profile) {
      std::ofstream csv_out(stem + "-profile.csv");
      write_profile_csv(csv_out, *profile);
    }
    calib += "| " + std::to_string(t.index) + " | " + number(t.sliding_ratio) + " / " +
             (swept ? number(swept->sliding_ratio) : "-") + " | " + number(1e3 * t.stribeck_speed_mps) + " / " +
             (swept ? number(1e3 * swept->stribeck_speed_mps) : "-") + " | " + number(t.viscous_n_s_per_m) + " / " +
             (swept ? number(swept->viscous_n_s_per_m) : "-") + " | " + number(1e3 * t.presliding_m) + " / " +
             (std::isfinite(contact) ? number(1e3 * contact) : "-") + " | " +
             (calibration.contains("profile_rms_error")
                  ? number(100 * calibration["profile_rms_error"][0].get<double>()) + " / " +
                        number(100 * calibration["profile_rms_error"][1].get<double>()) + " %"
                  : "(true profile)") + " | " +
             std::to_string(calibration.value("unsteady_runs", 0)) + " | " +
             calibration.value("failure", std::string()) + " |\n";
    const std::vector<std::string> constant = {"controller.scheme=constant", "controller.observer_input=command"};
    std::vector<std::string> constant_tuned = constant;
    constant_tuned.insert(constant_tuned.end(), tuned.begin(), tuned.end());
    const std::vector<std::pair<const char*, std::vector<std::string>>> variants = {
        {"none", {"controller.scheme=none"}},
        {"constant", constant},
        {"paper (position)", {"controller.scheme=position", "controller.observer_update=euler",
                              "controller.observer_input=command"}},
        {"constant, tuned gains", constant_tuned},
        {"tribo's best, true map", best(SpeedCurve{t.sliding_ratio, t.stribeck_speed_mps, t.viscous_n_s_per_m},
                                         t.presliding_m, 1e-9)},
        {"tribo's best, measured", [&] {
           std::vector<std::string> v = best(swept, std::isfinite(contact) ? contact : 0.0, resolution);
           if (profile) v.push_back("controller.profile=" + stem + "-profile.csv");
           return v;
         }()},
    };
    double constant_fe = std::nan("");
    char name[64];
    std::snprintf(name, sizeof name, "%d (%s)", t.index, t.ballscrew ? "ballscrew" : "paper");
    csv += std::to_string(t.index);
    // Each table as a scenario a live run takes whole, with the constant scheme and with tribo's best as measured:
    // tribo up --config table-N-best.yaml
    std::ofstream(stem + "-constant.yaml") << params_to_yaml(with(table, constant));
    std::ofstream(stem + "-best.yaml") << params_to_yaml(with(table, variants.back().second));
    for (const auto& [label, sets] : variants) {
      const json summary = run_one(table, sets);
      const Score s = score(summary);
      const std::string l = label;
      if (l == "constant") constant_fe = s.friction_error_n;
      const double ratio = constant_fe / s.friction_error_n;
      if (l == "tribo's best, true map") met_true.add(s, ratio, t.ballscrew);
      if (l == "tribo's best, measured") met_measured.add(s, ratio, t.ballscrew);
      char line[512];
      std::snprintf(line, sizeof line, "| %s | %.2f | %.1f | %.1f | %s | %s | %.2f | %.4f | %.0f | %s | %s |\n", name,
                    t.sliding_ratio, 1e3 * t.stribeck_speed_mps, t.viscous_n_s_per_m,
                    t.presliding_m > 0.0 ? number(1e3 * t.presliding_m).c_str() : "rigid", label, s.friction_error_n,
                    1e3 * s.worst_end_m, s.worst_dwell_reversals,
                    l == "none" ? "-" : (number(100.0 * s.worst_drift) + " %").c_str(),
                    std::isfinite(ratio) && l != "none" ? number(ratio).c_str() : "-");
      md += line;
      csv += "," + number(s.friction_error_n);
      all.push_back({{"table", t.index}, {"ballscrew", t.ballscrew}, {"sliding_ratio", t.sliding_ratio},
                     {"stribeck_speed_mps", t.stribeck_speed_mps}, {"viscous_n_s_per_m", t.viscous_n_s_per_m},
                     {"presliding_m", t.presliding_m}, {"scheme", label}, {"settings", sets},
                     {"friction_error_moving_n", s.friction_error_n}, {"worst_stroke_end_m", s.worst_end_m},
                     {"worst_dwell_reversals", s.worst_dwell_reversals}, {"worst_c_hat_drift", s.worst_drift},
                     {"summary", summary}});
      if (l == "tribo's best, measured") all.back()["calibration"] = calibration;
    }
    csv += "\n";
  }
  md += "\nIssue 27's goals for tribo's best (seed " + std::to_string(seed) + ", " + std::to_string(n) +
        " tables), with the true map: " + met_true.describe() + "; measured: " + met_measured.describe() +
        "\n\nWhat the speed sweep reads, against the truth:\n\n" + calib;
  fs::create_directories(out_dir);
  std::ofstream(fs::path(out_dir) / "family.json") << all.dump(2) << "\n";
  std::ofstream(fs::path(out_dir) / "family.md") << md;
  std::ofstream(fs::path(out_dir) / "family.csv") << csv;
  if (monitor::have_gnuplot()) {
    json warnings = json::array();
    monitor::run_gnuplot(out_dir, "family.gp", family_plot(), warnings);
    for (const auto& w : warnings) std::fprintf(stderr, "family plot: %s\n", w.get<std::string>().c_str());
  }
  std::printf("%s", md.c_str());
  std::printf("family: %s\n", (fs::path(out_dir) / "family.json").string().c_str());
  return 0;
}

}  // namespace tribo::family
