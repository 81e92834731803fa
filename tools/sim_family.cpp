#include "tools/sim_family.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "tribo/calibrate/breakaway.hpp"
#include "tribo/common/data_dir.hpp"
#include "tribo/monitor/report.hpp"
#include "tribo/plant/config.hpp"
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

// Setup: one offline run of a table with the variant's settings ("key=value" or "@file.yaml").
json run_one(const Params& table, const std::vector<std::string>& sets) {
  Params run = table;
  for (const auto& s : sets) {
    if (!s.empty() && s[0] == '@') {
      load_params_yaml(s.substr(1), run);
    } else {
      set_param(s, run);
    }
  }
  validate(run);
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
  validate(p);
  return p;
}

int run(int n, std::uint64_t seed, const std::string& out_dir) {
  const std::string robust = "@" + data_file("controller-robust.yaml").string();
  const std::vector<Table> tables = draw(n, seed);
  std::string md = "| table | ratio | Stribeck mm/s | viscous N s/m | presliding mm | scheme | "
                   "mean \\|F^-F\\| moving, N | worst stroke end, mm | dwell reversals, worst | "
                   "\\|c^ drift\\| over a dwell, max | constant / this |\n|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|\n";
  json all = json::array();
  int wins = 0;
  for (const Table& t : tables) {
    const Params table = plant_of(t);
    // tribo's best: the preset, the table's friction map and the settings its contact's travel gives (the true
    // values here; a calibration from scratch is the next step of issue 27).
    std::vector<std::string> best = {"controller.scheme=position", robust,
                                     "controller.sliding_ratio=" + number(t.sliding_ratio),
                                     "controller.stribeck_speed_mps=" + number(t.stribeck_speed_mps),
                                     "controller.viscous_n_s_per_m=" + number(t.viscous_n_s_per_m / table.plant.c)};
    const auto contact = calibrate::contact_settings(t.presliding_m, 1e-9);
    for (const auto& [key, value] : contact.controller_keys()) {
      best.push_back("controller." + key + "=" + number(value));
    }
    const std::vector<std::pair<const char*, std::vector<std::string>>> variants = {
        {"none", {"controller.scheme=none"}},
        {"constant", {"controller.scheme=constant", "controller.observer_input=command"}},
        {"paper (position)", {"controller.scheme=position", "controller.observer_update=euler",
                              "controller.observer_input=command"}},
        {"tribo's best, true map", best},
    };
    double constant_fe = std::nan("");
    char name[64];
    std::snprintf(name, sizeof name, "%d (%s)", t.index, t.ballscrew ? "ballscrew" : "paper");
    for (const auto& [label, sets] : variants) {
      const json summary = run_one(table, sets);
      const Score s = score(summary);
      if (std::string(label) == "constant") constant_fe = s.friction_error_n;
      const double ratio = constant_fe / s.friction_error_n;
      const bool is_best = std::string(label).rfind("tribo", 0) == 0;
      if (is_best && ratio >= 3.0) ++wins;
      char line[512];
      std::snprintf(line, sizeof line, "| %s | %.2f | %.1f | %.1f | %s | %s | %.2f | %.4f | %.0f | %s | %s |\n", name,
                    t.sliding_ratio, 1e3 * t.stribeck_speed_mps, t.viscous_n_s_per_m,
                    t.presliding_m > 0.0 ? number(1e3 * t.presliding_m).c_str() : "rigid", label, s.friction_error_n,
                    1e3 * s.worst_end_m, s.worst_dwell_reversals,
                    std::string(label) == "none" ? "-" : (number(100.0 * s.worst_drift) + " %").c_str(),
                    std::isfinite(ratio) && std::string(label) != "none" ? number(ratio).c_str() : "-");
      md += line;
      all.push_back({{"table", t.index}, {"ballscrew", t.ballscrew}, {"sliding_ratio", t.sliding_ratio},
                     {"stribeck_speed_mps", t.stribeck_speed_mps}, {"viscous_n_s_per_m", t.viscous_n_s_per_m},
                     {"presliding_m", t.presliding_m}, {"scheme", label}, {"settings", sets},
                     {"friction_error_moving_n", s.friction_error_n}, {"worst_stroke_end_m", s.worst_end_m},
                     {"worst_dwell_reversals", s.worst_dwell_reversals}, {"worst_c_hat_drift", s.worst_drift},
                     {"summary", summary}});
    }
  }
  char verdict[160];
  std::snprintf(verdict, sizeof verdict,
                "\ntribo's best beats the constant scheme's friction error by 3x or more on %d of %d tables "
                "(seed %llu)\n",
                wins, n, static_cast<unsigned long long>(seed));
  md += verdict;
  fs::create_directories(out_dir);
  std::ofstream(fs::path(out_dir) / "family.json") << all.dump(2) << "\n";
  std::ofstream(fs::path(out_dir) / "family.md") << md;
  std::printf("%s", md.c_str());
  std::printf("family: %s\n", (fs::path(out_dir) / "family.json").string().c_str());
  return 0;
}

}  // namespace tribo::family
