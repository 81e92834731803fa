// `tribo calibrate identify`: a multisine added to the controller's PD along a constant-speed run
// (calibrate/identify.hpp), the axis's frequency response from it, and the rigid and the two-mass model fitted:
// response.csv (measured and fitted), identify.json (the model with its standard errors, both fits' residuals; `tribo
// tune --model` reads it) and identify.png.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tools/axis_model_json.hpp"
#include "tools/calibrate.hpp"
#include "tools/calibrate_run.hpp"
#include "tribo/calibrate/identify.hpp"
#include "tribo/common/signals.hpp"
#include "tribo/monitor/report.hpp"

namespace tribo::calibrate_tool {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

json fit_json(const calibrate::AxisFit& f) {
  return {{"model", tools::axis_model_json(f.model)}, {"moving_mass_kg", f.model.moving_mass_kg()},
          {"moving_mass_se_kg", f.moving_mass_se_kg}, {"resonance_hz", f.resonance_hz},
          {"resonance_se_hz", f.resonance_se_hz}, {"damping_ratio", f.damping_ratio}, {"delay_s", f.model.delay_s},
          {"delay_se_s", f.delay_se_s}, {"rms_db", f.rms_db}, {"rms_deg", f.rms_deg}, {"iterations", f.iterations}};
}

std::string plot() {
  return "set terminal pngcairo size 1000,750\nset output 'identify.png'\nset datafile separator ','\n"
         "set multiplot layout 2,1 title 'The axis measured (multisine in closed loop) and the model fitted'\n"
         "set logscale x\nset grid\nset key outside right\nset ylabel '|x / u|, dB re 1 m/N'\n"
         "plot 'response.csv' skip 1 using 1:2 with points pt 7 ps 0.6 title 'measured', '' skip 1 using 1:5 "
         "with lines lw 2 title 'fitted'\nset ylabel 'phase, deg'\nset xlabel 'frequency, Hz'\n"
         "plot 'response.csv' skip 1 using 1:3 with points pt 7 ps 0.6 title 'measured', '' skip 1 using 1:6 "
         "with lines lw 2 title 'fitted'\nunset multiplot\n";
}
}  // namespace

int run_identify(const Options& o) {
  const Params params = load(o);
  fs::create_directories(o.out_dir);
  if (o.offline) restore_default_stop_handlers();
  CalibrationPlant plant(params, o);
  const double period_s = params.rt.period_s;
  const double force_limit = o.force_limit_n > 0.0 ? o.force_limit_n : params.controller.axis.output.force_limit_n;
  const calibrate::Multisine excitation(static_cast<int>(std::lround(1.0 / period_s)), period_s, o.lo_hz,
                                        o.hi_hz > 0.0 ? o.hi_hz : 0.45 / period_s, o.lines,
                                        o.excitation_n > 0.0 ? o.excitation_n : 0.1 * force_limit);
  calibrate::IdentifyConfig c;
  c.speed_mps = o.identify_speed_mps;
  c.accel_mps2 = o.accel_mps2;
  c.periods = o.identify_periods;
  c.kp_n_per_m = params.controller.axis.gains.kp_n_per_m;
  c.kd_n_s_per_m = params.controller.axis.gains.kd_n_s_per_m;
  c.force_limit_n = force_limit;
  c.travel_min_m = o.travel_min_m.value_or(params.plant.travel_min_m);
  c.travel_max_m = o.travel_max_m.value_or(params.plant.travel_max_m);
  const double x0 = o.start_m.value_or(position_now(plant.plant()));
  calibrate::IdentifyRun run(c, excitation, period_s, x0);
  spdlog::info("identify: {} lines from {:.1f} to {:.1f} Hz, {:.1f} N peak, on the PD (Kp {}, Kd {}) at {:.1f} mm/s "
               "{} for {} s; Ctrl-C stops at zero force", excitation.lines().size(), excitation.line_hz(0),
               excitation.line_hz(excitation.lines().size() - 1), o.excitation_n > 0.0 ? o.excitation_n : 0.1 *
               force_limit, c.kp_n_per_m, c.kd_n_s_per_m, 1e3 * c.speed_mps, run.direction() > 0 ? "forward" :
               "backward", c.periods);
  run_with_progress(run, plant, 1e4, [&](auto& p) {
    if (plant.live()) progress_bar(p.fraction.load(), "identify");
  });
  if (isatty(STDERR_FILENO) && plant.live()) std::fprintf(stderr, "\n");
  json summary{{"kind", "identify"}, {"mode", o.offline ? "offline" : "live"}};
  if (run.failed()) {
    spdlog::error("identify stopped at zero force: {}", run.failure());
    summary["failure"] = run.failure();
    std::ofstream(fs::path(o.out_dir) / "identify.json") << summary.dump(2) << "\n";
    return 2;
  }
  // The periods in which the plant skipped a tick or missed a command are left out of the averaging (all but the
  // least disturbed, if fewer than two were not).
  const std::vector<int>& disturbance = run.disturbance();
  const std::vector<char> kept = calibrate::averaged_periods(disturbance, 1);
  const auto left_out = static_cast<int>(std::count(kept.begin() + 1, kept.end(), 0));
  const auto disturbed_kept = static_cast<int>(
      std::count_if(disturbance.begin() + 1, disturbance.end(), [](int d) { return d > 0; })) - left_out;
  if (left_out > 0) {
    spdlog::warn("identify: {} of {} periods left out: the plant skipped a tick or missed a command in them", left_out,
                 c.periods - 1);
  }
  if (disturbed_kept > 0) {
    spdlog::warn("identify: {} disturbed periods averaged all the same (fewer than two were not): the fit may be off; "
                 "run again on a quieter host", disturbed_kept);
  }
  const auto response = calibrate::measure_response(excitation, run.commands(), run.positions(), 1, kept);
  calibrate::AxisModel given;
  given.period_s = period_s;
  given.encoder_at_table = params.plant.feedback == plant::Feedback::table;
  given.encoder_resolution_m = params.plant.encoder_resolution_m;
  const calibrate::AxisFit rigid = calibrate::fit_axis(response, given, false);
  const calibrate::AxisFit two = calibrate::fit_axis(response, given, true);
  // The two-mass model where it explains the response clearly better (a mode within the band), else the rigid one.
  const bool two_mass = two.rms_db < 0.5 * rigid.rms_db && two.resonance_hz < excitation.line_hz(response.size() - 1);
  const calibrate::AxisFit& chosen = two_mass ? two : rigid;
  std::ofstream csv(fs::path(o.out_dir) / "response.csv");
  csv << "hz,measured_db,measured_deg,spread,fitted_db,fitted_deg\n";
  std::complex<double> last_m = 0.0, last_f = 0.0;
  double unwrap_m = 0.0, unwrap_f = 0.0;
  for (std::size_t i = 0; i < response.size(); ++i) {
    const auto& r = response[i];
    const std::complex<double> f = calibrate::sampled_plant_response(chosen.model, 2.0 * M_PI * r.hz);
    if (i > 0) {  // the phases unwrapped along the lines
      unwrap_m += std::arg(r.g / last_m);
      unwrap_f += std::arg(f / last_f);
    } else {
      unwrap_m = std::arg(r.g);
      unwrap_f = std::arg(f);
    }
    last_m = r.g;
    last_f = f;
    csv << r.hz << ',' << 20.0 * std::log10(std::abs(r.g)) << ',' << unwrap_m * 180.0 / M_PI << ',' << r.spread << ','
        << 20.0 * std::log10(std::abs(f)) << ',' << unwrap_f * 180.0 / M_PI << '\n';
  }
  csv.flush();
  summary["chosen"] = two_mass ? "two-mass" : "rigid";
  summary["model"] = tools::axis_model_json(chosen.model);
  summary["two_mass"] = fit_json(two);
  summary["rigid"] = fit_json(rigid);
  summary["excitation"] = {{"lines", excitation.lines().size()}, {"lo_hz", excitation.line_hz(0)},
                           {"hi_hz", excitation.line_hz(excitation.lines().size() - 1)}, {"periods", c.periods},
                           {"speed_mps", c.speed_mps}, {"periods_left_out", left_out},
                           {"disturbed_periods_averaged", disturbed_kept}};
  json warnings = json::array();
  if (tribo::monitor::have_gnuplot()) tribo::monitor::run_gnuplot(o.out_dir, "identify.gp", plot(), warnings);
  summary["warnings"] = warnings;
  std::ofstream(fs::path(o.out_dir) / "identify.json") << summary.dump(2) << "\n";
  // A standard error the fit could not give (a parameter at its bound: the Jacobian singular there) says so.
  auto pm = [](double value, double se, const char* format) {
    char b[64];
    std::snprintf(b, sizeof b, format, value);
    std::string out = b;
    if (std::isfinite(se)) {
      std::snprintf(b, sizeof b, format, se);
      out += std::string(" +- ") + b;
    } else {
      out += " (no error estimate: at its bound)";
    }
    return out;
  };
  std::printf("rigid:    %s kg, delay %s us, viscous %.1f N s/m (residual %.2f dB, %.1f deg)\n",
              pm(rigid.model.moving_mass_kg(), rigid.moving_mass_se_kg, "%.3f").c_str(),
              pm(1e6 * rigid.model.delay_s, 1e6 * rigid.delay_se_s, "%.0f").c_str(), rigid.model.viscous_n_s_per_m,
              rigid.rms_db, rigid.rms_deg);
  std::printf("two-mass: %s kg (%.2f motor side + %.2f table), mode %s Hz, damping ratio %.3f, delay %s us "
              "(residual %.2f dB, %.1f deg)\n", pm(two.model.moving_mass_kg(), two.moving_mass_se_kg, "%.3f").c_str(),
              two.model.motor_mass_kg, two.model.table_mass_kg, pm(two.resonance_hz, two.resonance_se_hz, "%.2f").c_str(),
              two.damping_ratio, pm(1e6 * two.model.delay_s, 1e6 * two.delay_se_s, "%.0f").c_str(), two.rms_db,
              two.rms_deg);
  std::printf("chosen: %s, in %s (tribo tune --model reads it)\n", two_mass ? "two-mass" : "rigid",
              (fs::path(o.out_dir) / "identify.json").c_str());
  return 0;
}

}  // namespace tribo::calibrate_tool
