// `tribo calibrate speed`: the speed sweep (calibrate/speed_sweep.hpp) and the friction map's speed curve from it
// (speed_curve_fit.hpp), and the contact's presliding distance at its slowest reversals: speed_runs.csv (each run's
// means), speed_samples.csv (every sample), speed.json (the fits with their standard errors, the contact),
// friction.yaml (the controller's map keys and the contact's settings), speed.png and, where the window spans the
// screw's lead, the profile the slowest runs slid over (profile_runs.csv).
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tools/calibrate.hpp"
#include "tools/calibrate_run.hpp"
#include "tribo/calibrate/breakaway.hpp"
#include "tribo/calibrate/speed_curve_fit.hpp"
#include "tribo/calibrate/speed_sweep.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/monitor/report.hpp"

namespace tribo::calibrate_tool {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// gnuplot: the mean friction of each run against its speed, each direction, with its fitted curve.
std::string speed_plot(const json& fits) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1000,600\nset output 'speed.png'\nset datafile separator ','\nset grid\n"
        "set logscale x\nset xlabel 'speed, mm/s'\nset ylabel 'friction, N'\n"
        "set title 'Friction against speed at constant speed: the map F0 [r + (1 - r) exp(-(v/v_s)^2)] + b v'\n";
  int k = 0;
  for (const auto& [name, f] : fits.items()) {
    if (!f.contains("sliding_ratio")) continue;
    const double r = f["sliding_ratio"].get<double>(), vs_mm = 1e3 * f["stribeck_speed_mps"].get<double>();
    gp << "f" << k << "(v) = " << f["level_n"].get<double>() << " * (" << r << " + (1 - " << r << ") * exp(-(v / "
       << vs_mm << ")**2)) + " << 1e-3 * f["viscous_n_s_per_m"].get<double>() << " * v\n";
    ++k;
  }
  gp << "set samples 400\nplot ";
  k = 0;
  for (const auto& [name, f] : fits.items()) {
    if (!f.contains("sliding_ratio")) continue;
    const int dir = name == "forward" ? 1 : -1;
    gp << (k ? ", " : "") << "'speed_runs.csv' skip 1 using ($2 == " << dir << " && $8 == 1 ? $4*1e3 : NaN):5 "
       << "with points pt 7 title '" << name << " runs', f" << k << "(x) with lines lw 2 title '" << name << " fit'";
    ++k;
  }
  gp << ", 'speed_runs.csv' skip 1 using ($8 == 0 ? $4*1e3 : NaN):5 with points pt 6 title 'unsteady (left out)'\n";
  return gp.str();
}

}  // namespace

int run_speed(const Options& o) {
  const Params params = load(o);
  fs::create_directories(o.out_dir);
  if (o.offline) restore_default_stop_handlers();  // offline polls no stop; live, main()'s handlers stay
  CalibrationPlant plant(params, o);
  const double x0 = o.start_m.value_or(position_now(plant.plant()));
  calibrate::SpeedSweepConfig c;
  const double top = o.speed_max_mps > 0.0 ? o.speed_max_mps
                                           : std::min(0.3, 0.8 * params.controller.envelope.max_speed_mps);
  if (!(o.speed_min_mps > 0.0 && top > o.speed_min_mps) || o.speed_count < 5) {
    throw std::invalid_argument("speed sweep: needs 0 < --speed-min < --speed-max and --speeds >= 5");
  }
  c.speeds_mps = calibrate::log_spaced_speeds(o.speed_min_mps, top, o.speed_count);
  c.window_start_m = x0 - 0.5 * o.window_m;
  c.window_end_m = x0 + 0.5 * o.window_m;
  c.accel_mps2 = o.accel_mps2;
  c.bandwidth_hz = o.bandwidth_hz;
  c.mass_kg = params.controller.axis.estimator.observer.mass_kg;
  c.force_limit_n = o.force_limit_n > 0.0 ? o.force_limit_n : params.controller.axis.output.force_limit_n;
  c.travel_min_m = o.travel_min_m.value_or(params.plant.travel_min_m);
  c.travel_max_m = o.travel_max_m.value_or(params.plant.travel_max_m);
  calibrate::SpeedSweep sweep(c, position_now(plant.plant()));
  spdlog::info("speed sweep: {} speeds from {:.1f} to {:.1f} mm/s each way over {:.1f} .. {:.1f} mm (moves over {:.1f} "
               ".. {:.1f} mm); Ctrl-C stops at zero force", c.speeds_mps.size(), 1e3 * c.speeds_mps.front(),
               1e3 * c.speeds_mps.back(), 1e3 * c.window_start_m, 1e3 * c.window_end_m, 1e3 * sweep.region_start_m(),
               1e3 * sweep.region_end_m());
  run_with_progress(sweep, plant, 1e5, [&](auto& p) {
    if (plant.live()) progress_bar(p.fraction.load(), "speed sweep");
  });
  if (isatty(STDERR_FILENO) && plant.live()) std::fprintf(stderr, "\n");
  std::ofstream samples(fs::path(o.out_dir) / "speed_samples.csv");
  samples.precision(9);
  samples << "t_s,x_m,v_mps,force_n,reference_m\n";
  for (const auto& s : sweep.samples()) {
    samples << s.t_s << ',' << s.x_m << ',' << s.v_mps << ',' << s.force_n << ',' << s.reference_m << '\n';
  }
  std::ofstream runs(fs::path(o.out_dir) / "speed_runs.csv");
  runs.precision(9);
  runs << "run,direction,target_mps,speed_mps,force_n,speed_cv,samples,steady,slowest_mps\n";
  json summary{{"kind", "speed"}, {"mode", o.offline ? "offline" : "live"},
               {"window_m", {c.window_start_m, c.window_end_m}}, {"runs", json::array()}, {"warnings", json::array()}};
  std::size_t unsteady = 0;  // runs left out of the fits
  for (std::size_t i = 0; i < sweep.runs().size(); ++i) {
    const auto& r = sweep.runs()[i];
    runs << i << ',' << r.direction << ',' << r.target_mps << ',' << r.speed_mps << ',' << r.force_n << ','
         << (std::isfinite(r.speed_cv) ? r.speed_cv : -1.0) << ',' << r.samples << ',' << (r.steady ? 1 : 0) << ','
         << r.slowest_mps << '\n';
    summary["runs"].push_back({{"direction", r.direction}, {"target_mps", r.target_mps}, {"speed_mps", r.speed_mps},
                               {"force_n", r.force_n}, {"samples", r.samples}, {"steady", r.steady}});
    unsteady += r.steady ? 0 : 1;
  }
  runs.flush();
  int rc = 0;
  if (sweep.failed()) {
    spdlog::error("speed sweep stopped at zero force: {}", sweep.failure());
    summary["failure"] = sweep.failure();
    rc = 2;
  }
  if (unsteady > 0 && !sweep.failed()) {
    const std::string w = std::to_string(unsteady) + " runs did not slide steadily (the table came near a stop in the "
                          "window, or missed the run's speed by 10 %: stick-slip in the Stribeck dip) and are left out "
                          "of the fit (where the dip lies below every steady run, their slips give its Stribeck "
                          "speed); a higher --bandwidth damps it";
    spdlog::warn("{}", w);
    summary["warnings"].push_back(w);
  }
  // Anchored to the profile the controller uses (its level over the window, by direction), so that r is what the
  // map multiplies that profile by; without one, F0 is fitted too.
  const ProfileSet model = controller_profile(params);
  auto level = [&](const FrictionProfile& p) {
    return p.empty() ? 0.0 : calibrate::window_mean_n(p, c.window_start_m, c.window_end_m);
  };
  summary["profile_level_n"] = {{"forward", level(model.forward)}, {"backward", level(model.backward)}};
  json fits = json::object();
  std::vector<calibrate::SpeedCurveFit> got;
  for (const char* name : {"forward", "backward"}) {
    try {
      const bool fwd = std::string(name) == "forward";
      const FrictionProfile& shape = fwd ? model.forward : model.backward;
      const calibrate::SpeedCurveFit f = calibrate::fit_sweep_runs(sweep, fwd ? 1 : -1, &shape);
      got.push_back(f);
      fits[name] = {{"sliding_ratio", f.curve.sliding_ratio}, {"sliding_ratio_se", f.sliding_ratio_se},
                    {"stribeck_speed_mps", f.curve.stribeck_speed_mps},
                    {"stribeck_speed_se_mps", f.stribeck_speed_se_mps},
                    {"viscous_n_s_per_m", f.curve.viscous_n_s_per_m}, {"viscous_se_n_s_per_m", f.viscous_se_n_s_per_m},
                    {"level_n", f.level_n}, {"level_se_n", f.level_se_n}, {"rms_residual_n", f.rms_residual_n},
                    {"stribeck_at_edge", f.stribeck_at_edge}, {"stribeck_slip_points", f.slip_points}};
      char vs[96];
      if (f.slip_points > 0) {  // no standard error: the slips' medians are not independent runs
        std::snprintf(vs, sizeof vs, "%.2f mm/s (from the unsteady runs' slips, %d speed bins)",
                      1e3 * f.curve.stribeck_speed_mps, f.slip_points);
      } else {
        std::snprintf(vs, sizeof vs, "%.2f +- %.2f mm/s", 1e3 * f.curve.stribeck_speed_mps,
                      1e3 * f.stribeck_speed_se_mps);
      }
      std::printf("%s: ratio %.3f +- %.3f, Stribeck speed %s, viscous %.2f +- %.2f N s/m, level %.2f N (RMS residual "
                  "%.2f N)\n", name, f.curve.sliding_ratio, f.sliding_ratio_se, vs, f.curve.viscous_n_s_per_m,
                  f.viscous_se_n_s_per_m, f.level_n, f.rms_residual_n);
      if (f.stribeck_at_edge != 0) {
        char w[360];
        std::snprintf(w, sizeof w, "%s: the Stribeck speed sits on the edge of what the runs tell, %.2f mm/s: it is "
                      "at %s that, not a value (%s)", name, 1e3 * f.curve.stribeck_speed_mps,
                      f.stribeck_at_edge < 0 ? "most" : "least",
                      f.stribeck_at_edge < 0 ? "the dip lies below the slowest run that slid steadily; slower steady "
                                               "runs need a stiffer --bandwidth, where the table allows"
                                             : "the dip reaches past the fastest run: a higher --speed-max");
        spdlog::warn("{}", w);
        summary["warnings"].push_back(std::string(w));
      }
    } catch (const std::invalid_argument& e) {
      fits[name] = {{"failure", e.what()}};
      spdlog::error("{}: {}", name, e.what());
      rc = 2;
    }
  }
  summary["fits"] = fits;
  // The contact's presliding distance at the reversals of the slowest runs, quoted at the fits' level (or the
  // profile's): the settings it gives go into friction.yaml with the map.
  double level_n = 0.0;
  for (const auto& f : got) level_n += f.level_n / static_cast<double>(got.size());
  if (got.empty()) level_n = 0.5 * (level(model.forward) + level(model.backward));
  const double contact_m = level_n > 0.0 ? calibrate::contact_distance_m(sweep, level_n, &model) : NAN;
  json readings = json::array();
  for (std::size_t i = 0; i < sweep.runs().size(); ++i) {
    if (sweep.runs()[i].target_mps != sweep.runs().front().target_mps) continue;
    const double d = calibrate::reversal_distance_m(sweep, i, &model);
    readings.push_back(std::isfinite(d) ? json(d) : json(nullptr));
  }
  summary["contact"] = {{"distance_m", std::isfinite(contact_m) ? json(contact_m) : json(nullptr)},
                        {"level_n", level_n}, {"reversal_distances_m", readings},
                        {"speed_mps", sweep.runs().front().target_mps}};
  // A distance the reversals resolve gives the contact's settings; below that it is rigid or too stiff to tell
  // here, and friction.yaml leaves the contact's keys as they are (the staircase's presliding.yaml, or none).
  const double resolution_m = calibrate::reversal_resolution_m(sweep, params.rt.period_s);
  const bool resolved = std::isfinite(contact_m) && contact_m >= resolution_m;
  summary["contact"]["resolution_m"] = resolution_m;
  const calibrate::PreslidingSettings contact = calibrate::contact_settings(resolved ? contact_m : 0.0, resolution_m);
  if (resolved) {
    std::printf("contact: presliding distance %.4g mm at %.1f N from the reversals at %.1f mm/s\n", 1e3 * contact_m,
                level_n, 1e3 * sweep.runs().front().target_mps);
  } else {
    char w[400];
    if (std::isfinite(contact_m)) {
      std::snprintf(w, sizeof w, "the contact's presliding distance is below what the reversals at the slowest speed "
                    "resolve (%.3g um of %.3g um): a rigid contact, or one for the staircase (tribo calibrate "
                    "breakaway --steps 0.05); friction.yaml has no contact settings", 1e6 * contact_m,
                    1e6 * resolution_m);
    } else {
      std::snprintf(w, sizeof w, "no reversal of the slowest runs swung the force: friction.yaml has no contact "
                    "settings");
    }
    std::printf("contact: %s\n", w);
    summary["warnings"].push_back(std::string(w));
  }
  if (got.size() == 2) {
    const SpeedCurve map = calibrate::mean_of_directions(got[0], got[1]);
    const double r = map.sliding_ratio, vs = map.stribeck_speed_mps, b = map.viscous_n_s_per_m;
    summary["map"] = {{"sliding_ratio", r}, {"stribeck_speed_mps", vs}, {"viscous_n_s_per_m", b}};
    std::ofstream y(fs::path(o.out_dir) / "friction.yaml");
    y.precision(4);
    y << "# From tribo calibrate speed: the friction map's speed curve, the mean of the two directions' fits\n"
         "# (speed.json has each with its standard errors), and the settings of the contact's presliding distance\n"
         "# read at the slowest runs' reversals. Use after the table's file and the preset:\n"
         "#   --config controller-robust.yaml --config friction.yaml (docs/friction-map.md)\n";
    if (got[0].stribeck_at_edge != 0 || got[1].stribeck_at_edge != 0) {
      y << "# The Stribeck speed is a bound, not a value: the runs do not tell it (speed.json's warnings).\n";
    } else if (got[0].slip_points > 0 || got[1].slip_points > 0) {
      y << "# The Stribeck speed is the unsteady runs' slips': the dip lies below every steady run (speed.json).\n";
    }
    y << "controller:\n  sliding_ratio: " << r << "\n  stribeck_speed_mps: " << vs << "\n  viscous_n_s_per_m: " << b
      << "\n";
    y.precision(6);
    if (resolved) {
      for (const auto& [key, value] : contact.controller_keys()) y << "  " << key << ": " << value << "\n";
    }
    std::printf("friction map: ratio %.3f, Stribeck speed %.2f mm/s, viscous %.2f N s/m in %s\n", r, 1e3 * vs, b,
                (fs::path(o.out_dir) / "friction.yaml").string().c_str());
    // Where the window spans the screw's lead: the profile the slowest runs slid over (profile_runs.csv), beside
    // the breakaway scan's profile.csv for a contact where the scan cannot read it (docs/friction-map.md).
    const double lead_m = params.drive.pitch_m;
    if (c.window_end_m - c.window_start_m >= lead_m) {
      try {
        const ProfileSet runs_profile = calibrate::profile_from_runs(
            sweep, lead_m, c.window_start_m, 50, got[0].curve, got[1].curve, resolved ? contact_m : 0.0, level_n);
        std::ofstream csv(fs::path(o.out_dir) / "profile_runs.csv");
        write_profile_csv(csv, runs_profile);
        summary["profile_runs"] = {{"period_m", lead_m}, {"origin_m", c.window_start_m}, {"segments", 50},
                                   {"mean_n", {runs_profile.forward.mean_n(), runs_profile.backward.mean_n()}}};
        std::printf("profile from the runs over the %.1f mm lead: %.2f / %.2f N mean in %s "
                    "(controller.profile=...)\n", 1e3 * lead_m, runs_profile.forward.mean_n(), runs_profile.backward.mean_n(),
                    (fs::path(o.out_dir) / "profile_runs.csv").string().c_str());
        if (o.offline) {
          const calibrate::ProfileError e = calibrate::compare_profiles(runs_profile, plant_profile(params.plant),
                                                                        params.plant.c);
          summary["profile_runs"]["rms_error_vs_true"] = {e.forward_rms_rel, e.backward_rms_rel};
          std::printf("profile from the runs against the true one: RMS error %.2f %% forward, %.2f %% backward\n",
                      100 * e.forward_rms_rel, 100 * e.backward_rms_rel);
        }
      } catch (const std::invalid_argument& e) {
        const std::string w = std::string("no profile from the runs: ") + e.what();
        spdlog::warn("{}", w);
        summary["warnings"].push_back(w);
      }
    }
  }
  if (!got.empty() && tribo::monitor::have_gnuplot()) {
    json warnings = json::array();
    tribo::monitor::run_gnuplot(o.out_dir, "speed.gp", speed_plot(fits), warnings);
    for (const auto& w : warnings) summary["warnings"].push_back(w);
  }
  std::ofstream(fs::path(o.out_dir) / "speed.json") << summary.dump(2) << "\n";
  return rc;
}

}  // namespace tribo::calibrate_tool
