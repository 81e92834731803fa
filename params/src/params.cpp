#include "tribo/params/params.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace tribo {

const param::Registry<Params>& registry() {
  static const param::Registry<Params> r(
      param::Section<Params>()
          .with(&Params::plant, PlantParams::param_specs(), "plant.")
          .with(&Params::controller, ControllerParams::param_specs(), "controller.")
          .with(&Params::drive, DriveParams::param_specs(), "drive.")
          .with(&Params::reference, control::Trajectory::param_specs(), "reference.")
          .with(&Params::rt, RtParams::param_specs(), "rt.")
          .with(&Params::run, RunParams::param_specs(), "run."));
  return r;
}

void load_params_yaml(const std::string& path, Params& params) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("configuration file '" + path + "' cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  parse_params_yaml(text.str(), path, params);
}

void parse_params_yaml(const std::string& text, const std::string& source_name, Params& params) {
  registry().parse_yaml(text, source_name, params);
}

void set_param(const std::string& assignment, Params& params) { registry().set(assignment, params); }

Params load_params(const std::vector<std::string>& config_files, const std::vector<std::string>& overrides) {
  Params p;
  for (const auto& file : config_files) load_params_yaml(file, p);
  for (const auto& s : overrides) set_param(s, p);
  validate(p);
  return p;
}

void print_param_table(std::ostream& out) { registry().print_table(out); }

std::string params_to_yaml(const Params& params) { return registry().to_yaml(params); }

void validate(const Params& p) {
  std::vector<std::string> problems;
  if (p.plant.paper_max_n < p.plant.paper_min_n) problems.push_back("plant.paper_max_n must be >= plant.paper_min_n");
  if (!(p.plant.travel_min_m < p.plant.travel_max_m)) problems.push_back("plant.travel_min_m must be < plant.travel_max_m");
  if (p.plant.initial_position_m < p.plant.travel_min_m || p.plant.initial_position_m > p.plant.travel_max_m) {
    problems.push_back("plant.initial_position_m must lie within plant.travel_min_m .. plant.travel_max_m");
  }
  const auto& ref = p.reference.levels;
  const double radius_m = p.reference.radius_m;
  const bool circle = p.reference.shape == control::Shape::circle;
  if (!circle && ref.high_m == ref.low_m) problems.push_back("reference.high_m must differ from reference.low_m");
  // Where the reference goes: its two levels, or the circle's extent (X in [low, low + 2R], Y in [low - R, low + R]).
  const std::pair<const char*, double> setpoints[] = {
      {circle ? "reference.low_m - reference.radius_m (the circle's lowest Y)" : "reference.low_m",
       circle ? ref.low_m - radius_m : ref.low_m},
      {circle ? "reference.low_m + 2 reference.radius_m (the circle's highest X)" : "reference.high_m",
       circle ? ref.low_m + 2.0 * radius_m : ref.high_m}};
  for (const auto& [key, x] : setpoints) {
    if (x < p.plant.travel_min_m || x > p.plant.travel_max_m) {
      problems.push_back(std::string(key) + " = " + std::to_string(x) +
                         " m is a setpoint beyond the end stops: it must lie within plant.travel_min_m .. "
                         "plant.travel_max_m (" + std::to_string(p.plant.travel_min_m) + " .. " +
                         std::to_string(p.plant.travel_max_m) + " m)");
    }
  }
  const auto& c = p.controller.envelope;
  if (!(c.travel_min_m < c.travel_max_m)) problems.push_back("controller.travel_min_m must be < controller.travel_max_m");
  for (const auto& [key, x] : setpoints) {
    if (x < c.travel_min_m || x > c.travel_max_m) {
      problems.push_back(std::string(key) + " = " + std::to_string(x) + " m is outside the controller's soft travel "
                         "limits controller.travel_min_m .. controller.travel_max_m (" + std::to_string(c.travel_min_m) +
                         " .. " + std::to_string(c.travel_max_m) + " m): the axis would trip at once");
    }
  }
  const double step_m = std::fabs(ref.high_m - ref.low_m);
  if (p.reference.shape == control::Shape::square && c.following_error_m <= step_m) {
    problems.push_back("controller.following_error_m = " + std::to_string(c.following_error_m) +
                       " m must exceed the reference's step of " + std::to_string(step_m) +
                       " m (the square wave jumps by that much): the axis would trip at every step");
  }
  if (p.controller.axis.estimator.observer.c_hat_initial < 0.0) problems.push_back("controller.c_hat_initial must be >= 0 (c^ is a friction scale)");
  if (p.controller.axis.output.force_limit_n > p.plant.force_limit_n) {
    problems.push_back("controller.force_limit_n must not exceed plant.force_limit_n (the plant would refuse it)");
  }
  if (ref.period_s < 4.0 * p.rt.period_s) problems.push_back("reference.period_s must span >= 4 periods");
  if (p.controller.axis.notch.on() && !(p.controller.axis.notch.hz < 0.5 / p.rt.period_s)) {
    problems.push_back("controller.notch_hz must be below the Nyquist frequency, half of 1 / rt.period_s (" +
                       std::to_string(0.5 / p.rt.period_s) + " Hz)");
  }
  if (p.reference.shape == control::Shape::move && p.reference.move_s() > 0.5 * ref.period_s) {
    problems.push_back("reference.move: a stroke takes " + std::to_string(p.reference.move_s()) + " s at "
                       "reference.move_speed_mps and move_accel_mps2, longer than half of reference.period_s: raise "
                       "them or the period");
  }
  if (!(p.plant.lockstep_delay_s < p.rt.period_s)) {
    problems.push_back("plant.lockstep_delay_s must be below rt.period_s: a command takes effect before the next sample");
  }
  if (!problems.empty()) {
    std::string msg = "invalid parameters:";
    for (const auto& s : problems) msg += "\n  " + s;
    throw std::invalid_argument(msg);
  }
}

ProfileSet controller_profile(const Params& params, unsigned axis) {
  if (params.controller.profile == "plant") return plant_profile(params.plant, axis, false);
  std::string path = params.controller.profile;
  // Each axis its own scan: "{axis}" in the path is the axis number (runs/cal-{axis}/profile.csv).
  for (std::size_t at = path.find("{axis}"); at != std::string::npos; at = path.find("{axis}", at)) {
    path.replace(at, 6, std::to_string(axis));
  }
  return load_profile_csv(path);
}

}  // namespace tribo
