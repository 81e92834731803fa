// tribo-sim --compare on a circle (reference.shape = circle): the circular test of each scheme, read by a ballbar on
// the tables (docs/circle.md).
#include "tools/sim_circle.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tribo/common/data_dir.hpp"
#include "tribo/monitor/circle.hpp"
#include "tribo/monitor/report.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/sim/offline.hpp"
#include "tools/sim_variants.hpp"

namespace tribo::tools {
namespace fs = std::filesystem;
using sim::OfflineLoop;

// The circular test (ISO 230-4) of each scheme of the comparison on the base parameters' circle: one table
// (circle.md) and one ballbar plot of them all (circle.png), each command delay_s after its sample (--delay-us).
// The base's gains and friction map serve every scheme; its feedforward and lead (tribo tune's for a two-mass
// axis) only the last, tribo's best for the circle.
int compare_circle(const Params& base, const std::string& out_dir, double delay_s) {
  const std::string robust = "@" + tribo::data_file("controller-robust.yaml").string();
  auto without_feedforward = [](std::vector<std::string> v) {
    for (const char* s : {"controller.rest_direction=velocity", "controller.feedforward_band_mps=0",
                          "controller.lead_stiffness_n_per_m=0"}) {
      v.insert(v.begin(), s);
    }
    return v;
  };
  const std::vector<Variant> variants = {
      {"none", without_feedforward({"controller.scheme=none"})},
      {"constant", without_feedforward({"controller.scheme=constant", "controller.observer_input=command"})},
      {"paper (position)", without_feedforward(paper_method())},
      {"reference direction at rest", without_feedforward(paper_method({"controller.rest_direction=reference"}))},
      {"standstill breakaway", without_feedforward(paper_method({"controller.standstill=breakaway"}))},
      {"both", without_feedforward(
                   paper_method({"controller.rest_direction=reference", "controller.standstill=breakaway"}))},
      {"phase tracking", without_feedforward(paper_method({"controller.phase_candidates=200"}))},
      {"robust preset", without_feedforward({"controller.scheme=position", robust})},
      {"paper with feedforward",
       without_feedforward(paper_method({"controller.rest_direction=feedforward",
                                         "controller.feedforward_band_mps=1e-4"}))},
      // config/controller-feedforward.yaml: the reference's direction, each direction's profile, no standstill
      // push, no phase tracking; the screw's wind-up led by the base's lead_stiffness_n_per_m (tuned.yaml's).
      {"friction feedforward", {"@" + tribo::data_file("controller-feedforward.yaml").string()}},
  };
  fs::create_directories(out_dir);
  std::string table =
      "| scheme | circular deviation G, um | G at the encoder, um | quadrant glitch, mean, um | max, um | "
      "at 0 / 90 / 180 / 270 deg, um | width, deg | glitch / uncompensated | mean \\|F^-F\\| moving, N |\n"
      "|---|---:|---:|---:|---:|---|---|---:|---:|\n";
  nlohmann::json all = nlohmann::json::array();
  std::vector<monitor::PolarTrace> traces;
  double worst_um = 0.0, none_glitch = std::nan("");
  for (std::size_t i = 0; i < variants.size(); ++i) {
    Params run = base;
    for (const auto& s : variants[i].sets) apply_setting(s, run);
    validate(run);
    // The record, and the same rows as a ballbar on the table reads them: a two-mass axis read at the motor has
    // its screw's wind-up between the encoder and the table, which the encoder's circle does not show.
    std::vector<monitor::RecordRow> rows;
    rows.reserve(static_cast<std::size_t>(run.run.axes * run.run.duration_s / run.rt.period_s) + 1);
    OfflineLoop loop(run, plant_profile(run.plant), controller_profile(run), delay_s);
    loop.run([&](const monitor::RecordRow& r, const control::AxisController&) { rows.push_back(r); });
    std::string why;
    const auto table_rows = monitor::rows_at_table(rows);  // the twin knows the table's position: never nullopt
    const auto test = monitor::circle_test(*table_rows, why);
    const auto at_encoder = monitor::circle_test(rows, why);
    if (!test || !at_encoder) {
      throw std::invalid_argument("circle comparison: " + why + " (reference.shape=circle, run.axes >= 2)");
    }
    monitor::RunInfo info;
    info.c_true = run.plant.c;
    info.true_profile = plant_profile(run.plant);
    info.has_true_profile = true;
    const nlohmann::json summary = monitor::summarize_record(rows, info);
    double fe = 0.0;
    for (const auto& r : summary["runs"]) fe += r["friction_error_moving_n"]["mean"].get<double>();
    fe /= static_cast<double>(summary["runs"].size());
    if (i == 0) none_glitch = test->glitch_mean_m;
    std::string at, widths;
    for (const auto& g : test->glitches) {
      char b[64];
      std::snprintf(b, sizeof b, "%s%.1f", at.empty() ? "" : " / ", 1e6 * g.height_m);
      at += b;
      std::snprintf(b, sizeof b, "%s%.1f", widths.empty() ? "" : " / ", g.width_deg);
      widths += b;
    }
    char line[640];
    std::snprintf(line, sizeof line, "| %s | %.1f | %.1f | %.1f | %.1f | %s | %s | %.2f | %.2f |\n", variants[i].name,
                  1e6 * test->circular_deviation_m, 1e6 * at_encoder->circular_deviation_m, 1e6 * test->glitch_mean_m,
                  1e6 * test->glitch_max_m, at.c_str(), widths.c_str(), test->glitch_mean_m / none_glitch, fe);
    table += line;
    const std::string csv = "circle_" + std::to_string(i) + ".csv";
    monitor::write_polar_csv((fs::path(out_dir) / csv).string(), *test);
    traces.push_back({csv, variants[i].name});
    worst_um = std::max({worst_um, -1e6 * test->radial_error_min_m, 1e6 * test->radial_error_max_m});
    all.push_back({{"scheme", variants[i].name},
                   {"settings", variants[i].sets},
                   {"circle", monitor::circle_json(*test)},
                   {"circle_at_encoder", monitor::circle_json(*at_encoder)},
                   {"friction_error_moving_n", fe}});
  }
  std::ofstream(fs::path(out_dir) / "circle.json") << all.dump(2) << "\n";
  std::ofstream(fs::path(out_dir) / "circle.md") << table;
  nlohmann::json warnings = nlohmann::json::array();
  if (monitor::have_gnuplot()) {
    fs::remove(fs::path(out_dir) / "plots.gp");
    const std::string title = "Circular test: R " + std::to_string(std::lround(1e3 * base.reference.radius_m)) +
                              " mm, feed " + std::to_string(std::lround(6e4 * base.reference.feed_mps)) + " mm/min";
    monitor::run_gnuplot(out_dir, "plots.gp",
                         monitor::polar_plot("circle.png", title, traces, monitor::polar_scale_um(worst_um)), warnings);
  }
  for (const auto& w : warnings) spdlog::warn("{}", w.get<std::string>());
  std::printf("%s", table.c_str());
  std::printf("circle comparison: %s\n", (fs::path(out_dir) / "circle.md").string().c_str());
  return 0;
}

}  // namespace tribo::tools
