#include "tools/calibrate.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <type_traits>

#include "tools/calibrate_output.hpp"
#include "tools/calibrate_run.hpp"
#include "tools/calibrate_plant.hpp"
#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/pitch.hpp"
#include "tribo/calibrate/run.hpp"
#include "tribo/params/params.hpp"
#include "tribo/common/plant_interface.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/monitor/report.hpp"

namespace tribo::calibrate_tool {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

std::string fmt_s(double s) {
  if (!std::isfinite(s)) return "?";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f s", s);
  return b;
}

calibrate::BreakawayConfig breakaway_config(const Params& p, const Options& o, double start_m) {
  calibrate::BreakawayConfig c;
  c.start_m = start_m;
  c.period_m = o.period_m > 0.0 ? o.period_m : p.drive.pitch_m;
  c.positions = o.positions;
  c.repeats = o.repeats;
  c.ramp_n_per_s = o.ramp_n_per_s;
  c.force_limit_n = o.force_limit_n > 0.0 ? o.force_limit_n : p.controller.axis.output.force_limit_n;
  c.motion_threshold_m = o.motion_threshold_m;
  c.step_hold_s = o.step_hold_s;
  c.creep_speed_mps = o.creep_speed_mps;
  c.move_timeout_s = o.move_timeout_s;
  c.kv_n_s_per_m = 100.0 * p.controller.axis.estimator.observer.mass_kg;
  c.travel_min_m = o.travel_min_m.value_or(p.plant.travel_min_m);
  c.travel_max_m = o.travel_max_m.value_or(p.plant.travel_max_m);
  return c;
}

// The measured profile's files, its spread and its error against the truth, into the summary.
void report_profile(const Options& o, const calibrate::BreakawayScan& scan,
                    const std::optional<std::pair<ProfileSet, double>>& truth, json& summary) {
  const ProfileSet measured = scan.profile();
  {
    std::ofstream out(fs::path(o.out_dir) / "profile.csv");
    out << "# measured by tribo calibrate breakaway: " << o.positions << " positions, " << o.repeats
        << " ramps each way, median breakaway per segment, taken to zero ramp rate\n";
    write_profile_csv(out, measured);
  }
  const calibrate::BreakawayScan::LevelBias bias = scan.level_bias();
  summary["level_bias_n"] = {{"forward", bias.forward_n}, {"backward", bias.backward_n}, {"checks", bias.checks},
                             {"plausible", bias.plausible}};
  if (!bias.plausible) {
    spdlog::warn("the slow ramps read more than a quarter of the breakaway below the scan's: the ramp does not "
                 "read a breakaway here (a contact that gives elastically; --steps 0.05), the level is left as read");
    summary["warnings"].push_back("the level's rate check is implausible: the level is left as read");
  }
  const Spread spread = worst_spread(scan, o.positions);
  summary["spread_worst_sd_n"] = {{"forward", spread.forward_n}, {"backward", spread.backward_n}};
  const double worst_rel =
      std::max(spread.forward_n / measured.forward.mean_n(), spread.backward_n / measured.backward.mean_n());
  if (worst_rel > 0.05) {
    spdlog::warn("the repeats at one position spread by up to {:.1f} % (standard deviation): a noisy measurement; "
                 "more --repeats or a slower --ramp", 100 * worst_rel);
    summary["warnings"].push_back("repeats spread by up to " + std::to_string(100 * worst_rel) + " %");
  }
  if (scan.creeps() > 0 && o.step_hold_s == 0.0) {
    spdlog::warn("{} of {} ramps crossed the motion threshold while the position still crept (under 1 mm/s, over "
                 "20 ms after it left its noise band): the contact, or a screw between the encoder and the table, "
                 "gives elastically before it slides, and these read below the breakaway. Raise --motion-threshold "
                 "above that travel ({} m now), or measure it with --steps 0.05",
                 scan.creeps(), scan.count(), o.motion_threshold_m);
    summary["warnings"].push_back(std::to_string(scan.creeps()) + " ramps crept before the threshold");
  }
  summary["ramps_crept"] = scan.creeps();
  summary["profile_mean_n"] = {{"forward", measured.forward.mean_n()}, {"backward", measured.backward.mean_n()}};
  // The staircase's presliding travel (median over every breakaway) and the controller settings it gives.
  const double travel = calibrate::median_presliding_m(scan);
  if (std::isfinite(travel)) {
    summary["presliding_travel_m"] = travel;
    std::printf("presliding: the table deflected a median %.3g m before it broke away\n", travel);
    // The contact's own distance, from the loading curve of the ramps that climbed from low force (issue 27; the
    // settings below still follow the travel's rule, which was fitted to the travel).
    const double contact = calibrate::median_contact_m(scan);
    if (std::isfinite(contact)) {
      summary["presliding_distance_m"] = contact;
      std::printf("presliding: the contact's presliding distance (its loading curve) %.3g m\n", contact);
    }
    const calibrate::PreslidingSettings s =
        calibrate::presliding_settings(travel, o.motion_threshold_m, o.step_hold_s);
    const fs::path fragment = fs::path(o.out_dir) / "presliding.yaml";
    std::ofstream y(fragment);
    y.precision(3);
    y << "# From tribo calibrate breakaway --steps: a median presliding travel of " << travel
      << " m before breakaway.\n# Use after the preset: --config controller-robust.yaml --config presliding.yaml "
         "(docs/presliding.md)\n";
    if (s.rigid) {
      y << "# Below the motion threshold: a rigid contact, whose friction switches with sgn(v): no bristle, no "
           "elastic push.\n";
    } else {
      y << "# The gate is the travel / 1.7, the bristle the travel / 4; the stand-still push positions inside the "
           "travel,\n# at rest below the motion threshold per held step, and does not push while creeping.\n";
    }
    if (std::isfinite(contact)) y << "# The contact's presliding distance from its loading curve: " << contact << " m.\n";
    y << "controller:\n";
    summary["presliding_settings"] = json::object();
    for (const auto& [key, value] : s.controller_keys()) {
      y << "  " << key << ": " << value << "\n";
      summary["presliding_settings"][key] = value;
    }
    std::printf("presliding: controller settings for this contact (%s) in %s\n", s.rigid ? "rigid" : "elastic",
                fragment.string().c_str());
  }
  if (truth) {
    const calibrate::ProfileError e = calibrate::compare_profiles(measured, truth->first, truth->second);
    summary["rms_error_vs_true"] = {{"forward", e.forward_rms_rel}, {"backward", e.backward_rms_rel}};
    write_true_breakaway((fs::path(o.out_dir) / "profile_true_breakaway.csv").string(), measured, truth->first,
                         truth->second);
    std::printf("measured profile against the true one: RMS error %.2f %% forward, %.2f %% backward\n",
                100 * e.forward_rms_rel, 100 * e.backward_rms_rel);
  }
}

}  // namespace

int run_breakaway(const Options& o) {
  const Params params = load(o);
  fs::create_directories(o.out_dir);
  std::ofstream csv(fs::path(o.out_dir) / "breakaway.csv");
  csv << "position,direction,repeat,x_m,force_n,t_s,presliding_m,contact_m,ramp_n_per_s\n";
  csv.precision(9);
  std::size_t written = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  if (o.offline) restore_default_stop_handlers();  // offline polls no stop; live, main()'s handlers stay
  CalibrationPlant plant(params, o);
  // The first state, within 5 s, with or without --start: the scan's own reads allow a period or two.
  const double x_now = position_now(plant.plant());
  calibrate::BreakawayScan scan(breakaway_config(params, o, o.start_m.value_or(x_now)));
  spdlog::info("breakaway scan: {} positions over {} mm from {} mm, {} ramps each way; Ctrl-C stops at zero force",
               o.positions, scan.config().period_m * 1e3, scan.config().start_m * 1e3, o.repeats);
  const double table_s = run_with_progress(scan, plant, 1e5, [&](auto& p) {
    write_breakaway_rows(csv, scan, written, p.count.load(std::memory_order_acquire));
    progress_bar(p.fraction.load(), "position " + std::to_string(p.position.load() + 1) + "/" +
                                        std::to_string(o.positions) + ", " + fmt_s(p.elapsed_s.load()) +
                                        " of table time, about " + fmt_s(p.remaining_s.load()) + " to go");
  });
  write_breakaway_rows(csv, scan, written, scan.count());  // the cycle has finished: the scan is ours now
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
  if (plant.live()) std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the plant's true profile
  auto truth = plant.plant().truth();
  if (truth) truth->second *= params.plant.static_ratio;  // breakaway = static_ratio c f_s (same config assumed)
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  json summary{{"kind", "breakaway"},
               {"mode", o.offline ? "offline" : "live"},
               {"positions", o.positions},
               {"repeats", o.repeats},
               {"period_m", scan.config().period_m},
               {"start_m", scan.config().start_m},
               {"ramp_n_per_s", o.ramp_n_per_s},
               {"breakaways", scan.count()},
               {"table_time_s", table_s},
               {"wall_time_s", wall_s}};
  int rc = 0;
  if (scan.failed()) {
    summary["failure"] = scan.failure();
    spdlog::error("breakaway scan stopped at zero force at position {}/{}: {}; the {} breakaways measured are in {}",
                  scan.current_position() + 1, o.positions, scan.failure(), scan.count(),
                  (fs::path(o.out_dir) / "breakaway.csv").string());
    rc = 2;
  } else {
    report_profile(o, scan, truth, summary);
    if (o.publish) plant.plant().publish_measured(scan.profile());
    std::printf("breakaway scan: %d positions x %d repeats in %.1f s of table time (%.1f s wall); profile: %s\n",
                o.positions, o.repeats, table_s, wall_s, (fs::path(o.out_dir) / "profile.csv").string().c_str());
    if (tribo::monitor::have_gnuplot()) {
      json warnings = json::array();
      tribo::monitor::run_gnuplot(o.out_dir, "calibration.gp", profile_plot(truth.has_value()), warnings);
      for (const auto& w : warnings) summary["warnings"].push_back(w);
    }
  }
  std::ofstream(fs::path(o.out_dir) / "calibration.json") << summary.dump(2) << "\n";
  return rc;
}

int run_pitch(const Options& o) {
  const Params params = load(o);
  fs::create_directories(o.out_dir);
  const double pitch_cfg = o.period_m > 0.0 ? o.period_m : params.drive.pitch_m;
  std::ofstream csv(fs::path(o.out_dir) / "pitch_runs.csv");
  csv << "run,direction,t_s,x_m,v_mps,force_n,disturbed\n";
  csv.precision(9);
  if (o.offline) restore_default_stop_handlers();  // offline polls no stop; live, main()'s handlers stay
  CalibrationPlant plant(params, o);
  const double x0 = position_now(plant.plant());
  if (o.start_m) spdlog::warn("--start has no effect on the pitch runs: they start where the table is");
  spdlog::info("pitch runs of {} mm each way from {} mm; Ctrl-C stops at zero force", o.distance_m * 1e3, x0 * 1e3);
  json summary{{"kind", "pitch"}, {"mode", o.offline ? "offline" : "live"}, {"configured_pitch_m", pitch_cfg}};
  json runs = json::array();
  std::vector<calibrate::PitchEstimate> estimates;
  int rc = 0;
  int run_index = 0;
  std::size_t recorded = 0;
  for (int dir : {1, -1}) {
    calibrate::PitchRunConfig c;
    c.direction = dir;
    c.distance_m = o.distance_m;
    c.drive_n = o.drive_n;
    c.damping_n_s_per_m = o.damping_n_s_per_m;
    c.target_speed_mps = o.target_speed_mps;
    c.force_limit_n = o.force_limit_n > 0.0 ? o.force_limit_n : params.controller.axis.output.force_limit_n;
    c.motion_threshold_m = o.motion_threshold_m;
    c.travel_min_m = o.travel_min_m.value_or(params.plant.travel_min_m);
    c.travel_max_m = o.travel_max_m.value_or(params.plant.travel_max_m);
    calibrate::PitchRun run(c);
    // The second run goes on from where the first stopped.
    run_with_progress(run, plant, c.timeout_s + 1.0, [&](auto& p) {
      if (plant.live()) progress_bar((run_index + p.fraction.load()) / 2.0, dir > 0 ? "forward run" : "backward run");
    });
    for (const auto& s : run.samples()) {
      csv << run_index << ',' << dir << ',' << s.t_s << ',' << s.x_m << ',' << s.v_mps << ',' << s.force_n << ','
          << (s.disturbed ? 1 : 0) << '\n';
    }
    csv.flush();
    recorded += run.samples().size();
    json r{{"direction", dir}, {"breakaway_n", run.breakaway_n()}, {"drive_n", run.drive_n()},
           {"damping_n_s_per_m", run.damping()}, {"samples", run.samples().size()}};
    if (run.failed()) {
      r["failure"] = run.failure();
      spdlog::error("{} pitch run stopped at zero force: {}", dir > 0 ? "forward" : "backward", run.failure());
      rc = 2;
    } else {
      try {
        const calibrate::PitchEstimate e = calibrate::estimate_pitch(run.samples(), pitch_cfg / 1000.0, pitch_cfg,
                                                                     1.5 * pitch_cfg);
        r["pitch_m"] = e.period_m;
        r["stderr_m"] = e.stderr_m;
        r["peak_correlation"] = e.peak_correlation;
        r["peaks"] = e.peaks;
        r["length_m"] = e.length_m;
        r["disturbances"] = e.disturbances;
        r["left_out_m"] = e.left_out_m;
        estimates.push_back(e);
        std::printf("%s run: period %.4f mm +- %.4f mm (autocorrelation peak %.2f, %d peaks over %.1f mm; %d "
                    "disturbances left out %.1f mm)\n",
                    dir > 0 ? "forward" : "backward", e.period_m * 1e3, e.stderr_m * 1e3, e.peak_correlation, e.peaks,
                    e.length_m * 1e3, e.disturbances, e.left_out_m * 1e3);
      } catch (const std::invalid_argument& e) {
        r["failure"] = e.what();
        spdlog::error("{} pitch run: {}", dir > 0 ? "forward" : "backward", e.what());
        rc = 2;
      }
    }
    runs.push_back(r);
    ++run_index;
    if (rc != 0) break;
  }
  if (isatty(STDERR_FILENO) && plant.live()) std::fprintf(stderr, "\n");
  summary["runs"] = runs;
  if (!estimates.empty()) {
    double s = 0.0;
    for (const auto& e : estimates) s += e.period_m;
    const double pitch = s / static_cast<double>(estimates.size());
    double spread = 0.0;
    for (const auto& e : estimates) spread = std::max(spread, std::fabs(e.period_m - pitch));
    summary["pitch_m"] = pitch;
    summary["difference_from_configured"] = pitch / pitch_cfg - 1.0;
    std::printf("pitch %.4f mm (directions within %.4f mm); configured %.4f mm: %+.2f %%\n", pitch * 1e3,
                spread * 1e3, pitch_cfg * 1e3, 100.0 * (pitch / pitch_cfg - 1.0));
  }
  if (recorded > 0 && tribo::monitor::have_gnuplot()) {
    json warnings = json::array();
    tribo::monitor::run_gnuplot(o.out_dir, "pitch.gp", pitch_plot(), warnings);
    if (!warnings.empty()) summary["warnings"] = warnings;
  }
  std::ofstream(fs::path(o.out_dir) / "pitch.json") << summary.dump(2) << "\n";
  return rc;
}

}  // namespace tribo::calibrate_tool
