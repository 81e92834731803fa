#include "tools/tune.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "tools/axis_model_json.hpp"
#include "tribo/calibrate/tuning.hpp"
#include "tribo/monitor/report.hpp"
#include "tribo/params/params.hpp"

namespace tribo::tune_tool {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// The axis `tribo calibrate identify` fitted (identify.json's "model").
calibrate::AxisModel model_of(const std::string& path, std::optional<double> delay_us) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("--model: cannot read " + path);
  json j;
  try {
    j = json::parse(in).at("model");
    calibrate::AxisModel a = tools::axis_model_from_json(j);
    if (delay_us) a.delay_s = *delay_us * 1e-6;
    return a;
  } catch (const json::exception& e) {
    throw std::invalid_argument("--model: " + path + " is not an identify.json with a model (" + e.what() + ")");
  }
}

json margins_json(const calibrate::Margins& m) {
  return {{"crossover_hz", m.crossover_hz},       {"phase_margin_deg", m.phase_margin_deg},
          {"phase_margin_hz", m.phase_margin_hz}, {"gain_margin_db", m.gain_margin_db},
          {"gain_margin_hz", m.gain_margin_hz},   {"closed_loop_pole_radius", m.spectral_radius}};
}

std::string describe(const calibrate::Margins& m) {
  char s[256];
  std::snprintf(s, sizeof s, "crossover %.1f Hz, phase margin %.1f deg at %.1f Hz, gain margin %.1f dB at %.1f Hz, "
                "closed-loop poles within %.3f%s", m.crossover_hz, m.phase_margin_deg, m.phase_margin_hz,
                m.gain_margin_db, m.gain_margin_hz, m.spectral_radius, m.spectral_radius < 1.0 ? "" : " (UNSTABLE)");
  return s;
}

std::string bode_plot() {
  return "set terminal pngcairo size 1000,750\nset output 'bode.png'\nset datafile separator ','\n"
         "set multiplot layout 2,1 title 'Loop gain L(e^{jwT}) of the PD on the axis model (tribo tune)'\n"
         "set logscale x\nset grid\nset ylabel '|L|, dB'\nset key outside right\n"
         "plot 'bode.csv' using 1:2 with lines lw 2 title 'tuned', '' using 1:6 with lines title 'configured', "
         "0 with lines lc rgb 'black' notitle\n"
         "set ylabel 'phase, deg'\nset xlabel 'frequency, Hz'\n"
         "plot 'bode.csv' using 1:3 with lines lw 2 title 'tuned', '' using 1:7 with lines title 'configured', "
         "-180 with lines lc rgb 'black' notitle\nunset multiplot\n";
}
}  // namespace

int run(const Options& o) {
  Params p;
  for (const auto& file : o.configs) load_params_yaml(file, p);
  for (const auto& s : o.sets) set_param(s, p);
  validate(p);
  if (o.delay_us && (!(*o.delay_us >= 0.0) || !std::isfinite(*o.delay_us))) {
    throw std::invalid_argument("--delay-us: give microseconds >= 0");
  }
  calibrate::AxisModel axis = tools::axis_of_plant(p, o.delay_us.value_or(100.0) * 1e-6);
  if (!o.model.empty()) axis = model_of(o.model, o.delay_us);
  calibrate::TuneGoals goals;
  goals.phase_margin_deg = o.phase_margin_deg;
  goals.gain_margin_db = o.gain_margin_db;
  goals.noise_share = o.noise_share;
  goals.notch = !o.no_notch;
  goals.least_amplification = !o.highest_bandwidth;
  goals.force_limit_n = p.controller.axis.output.force_limit_n;
  const calibrate::Tuning t = calibrate::tune(axis, goals);
  const calibrate::Gains configured{p.controller.axis.gains.kp_n_per_m, p.controller.axis.gains.kd_n_s_per_m,
                                     p.controller.axis.notch};
  const calibrate::Margins before = calibrate::margins(axis, configured);
  calibrate::AxisModel stuck = axis;
  stuck.table_stuck = true;
  const json before_stuck = t.stuck_checked ? margins_json(calibrate::margins(stuck, configured)) : json(nullptr);

  // A two-mass axis read at the motor: the screw's wind-up before the table breaks away, F_b / k.
  double breakaway_n = 0.0, windup_m = 0.0;
  if (axis.two_mass() && !axis.encoder_at_table) {
    const ProfileSet model = controller_profile(p);
    for (const FrictionProfile* f : {&model.forward, &model.backward}) {
      for (const double v : f->values_n()) breakaway_n = std::max(breakaway_n, std::fabs(v));
    }
    windup_m = breakaway_n / axis.stiffness_n_per_m;
  }
  fs::create_directories(o.out_dir);
  const fs::path out(o.out_dir);
  char when[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  const double wr_hz = axis.resonance_rad_s() / (2.0 * M_PI);
  std::ostringstream model;
  if (axis.two_mass()) {
    model << "two masses, " << axis.motor_mass_kg << " + " << axis.table_mass_kg << " kg, axial mode "
          << std::round(wr_hz * 10) / 10 << " Hz, encoder on the " << (axis.encoder_at_table ? "table" : "motor");
  } else {
    model << "rigid, " << axis.moving_mass_kg() << " kg";
  }
  model << ", period " << axis.period_s * 1e3 << " ms, delay " << axis.delay_s * 1e6 << " us"
        << (o.model.empty() ? " (plant.*)" : " (identified: " + o.model + ")");
  {
    std::ofstream y(out / "tuned.yaml");
    y << "# tribo tune, " << when << ": the PD gains for the axis (" << model.str() << ")\n"
      << "# " << describe(t.margins) << "\n"
      << "# limited by the " << t.limit << ": " << t.why << "\n"
      << (t.choice.empty() ? "" : "# " + t.choice + "\n")
      << "# Use: --config <the scenario> --config " << (out / "tuned.yaml").string() << "\n"
      << "controller:\n";
    char line[1024];
    std::snprintf(line, sizeof line, "  kp_n_per_m: %.6g\n  kd_n_s_per_m: %.6g\n  mass_kg: %.6g\n",
                  t.gains.kp_n_per_m, t.gains.kd_n_s_per_m, axis.moving_mass_kg());
    y << line;
    if (t.gains.notch.on()) {
      std::snprintf(line, sizeof line,
                    "  # A notch at the axial mode on the PD's force: without it the mode holds the loop lower.\n"
                    "  notch_hz: %.6g\n  notch_zeta: %.6g\n  notch_depth: %.6g\n",
                    t.gains.notch.hz, t.gains.notch.zeta, t.gains.notch.depth);
    } else {
      std::snprintf(line, sizeof line, "  notch_hz: 0\n");
    }
    y << line;
    if (windup_m > 0.0) {
      std::snprintf(line, sizeof line,
                    "  # The motor winds the screw up %.3g um before the table moves (the model profile's largest "
                    "breakaway, %.4g N,\n  # over the stiffness): the setpoint leads the reference by the "
                    "compensation over it, and by the table's\n  # inertia (its mass times the reference's "
                    "acceleration) over it too, and no standstill push (at these\n  # gains it hunts). With "
                    "controller-feedforward.yaml before this file (docs/tuning.md).\n"
                    "  lead_stiffness_n_per_m: %.6g\n  lead_mass_kg: %.6g\n  standstill: off\n",
                    windup_m * 1e6, breakaway_n, axis.stiffness_n_per_m, axis.table_mass_kg);
      y << line;
    }
    if (!y) throw std::runtime_error("cannot write " + (out / "tuned.yaml").string());
  }
  const auto tuned_bode = calibrate::bode(axis, t.gains), before_bode = calibrate::bode(axis, configured);
  {
    std::ofstream csv(out / "bode.csv");
    csv << "hz,tuned_db,tuned_deg,plant_db,plant_deg,configured_db,configured_deg\n";
    for (std::size_t i = 0; i < tuned_bode.size(); ++i) {
      const auto& a = tuned_bode[i];
      csv << a.hz << ',' << a.loop_db << ',' << a.loop_deg << ',' << a.plant_db << ',' << a.plant_deg << ','
          << before_bode[i].loop_db << ',' << before_bode[i].loop_deg << '\n';
    }
  }
  json warnings = json::array();
  if (tribo::monitor::have_gnuplot()) tribo::monitor::run_gnuplot(o.out_dir, "bode.gp", bode_plot(), warnings);
  json axis_json = tools::axis_model_json(axis);
  axis_json["resonance_hz"] = wr_hz;
  const json result = {
      {"model", axis_json},
      {"goals", {{"phase_margin_deg", goals.phase_margin_deg}, {"gain_margin_db", goals.gain_margin_db},
                 {"noise_share", goals.noise_share}, {"force_limit_n", goals.force_limit_n},
                 {"least_amplification", goals.least_amplification}}},
      {"tuned", {{"kp_n_per_m", t.gains.kp_n_per_m}, {"kd_n_s_per_m", t.gains.kd_n_s_per_m}, {"alpha", t.alpha},
                 {"notch", {{"hz", t.gains.notch.hz}, {"zeta", t.gains.notch.zeta}, {"depth", t.gains.notch.depth}}},
                 {"margins", margins_json(t.margins)},
                 {"table_stuck_margins", t.stuck_checked ? margins_json(t.stuck_margins) : json(nullptr)},
                 {"limit", t.limit}, {"why", t.why}, {"choice", t.choice},
                 {"amplification", {{"peak", t.amplification.peak}, {"hz", t.amplification.hz}}},
                 {"encoder_count_force_n", t.noise_n}}},
      {"windup", {{"breakaway_n", breakaway_n}, {"screw_windup_m", windup_m},
                  {"lead_stiffness_n_per_m", windup_m > 0.0 ? axis.stiffness_n_per_m : 0.0},
                  {"lead_mass_kg", windup_m > 0.0 ? axis.table_mass_kg : 0.0}}},
      {"configured", {{"kp_n_per_m", configured.kp_n_per_m}, {"kd_n_s_per_m", configured.kd_n_s_per_m},
                      {"margins", margins_json(before)}, {"table_stuck_margins", before_stuck}}},
      {"warnings", warnings}};
  std::ofstream(out / "tune.json") << result.dump(2) << "\n";
  std::printf("axis: %s\n", model.str().c_str());
  std::printf("configured: Kp %.6g N/m, Kd %.6g N s/m: %s\n", configured.kp_n_per_m, configured.kd_n_s_per_m,
              describe(before).c_str());
  std::printf("tuned:      Kp %.6g N/m, Kd %.6g N s/m%s: %s\n", t.gains.kp_n_per_m, t.gains.kd_n_s_per_m,
              t.gains.notch.on() ? (", notch at " + std::to_string(std::lround(t.gains.notch.hz)) + " Hz").c_str()
                                 : "",
              describe(t.margins).c_str());
  if (t.stuck_checked) {
    std::printf("table stuck: %s\n", describe(t.stuck_margins).c_str());
  }
  if (!t.choice.empty()) std::printf("chosen: %s\n", t.choice.c_str());
  std::printf("limited by the %s: %s\nwritten: %s (tune.json, bode.csv%s)\n", t.limit.c_str(), t.why.c_str(),
              (out / "tuned.yaml").c_str(), warnings.empty() && tribo::monitor::have_gnuplot() ? ", bode.png" : "");
  return 0;
}

}  // namespace tribo::tune_tool
