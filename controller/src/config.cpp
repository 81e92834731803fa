#include "tribo/control/config.hpp"

#include <cmath>
#include <stdexcept>

namespace tribo::control {

AxisConfig axis_config_from(const Params& p) {
  AxisConfig c;
  const auto scheme = scheme_from_name(p.controller.scheme);
  if (!scheme) {
    throw std::invalid_argument("controller.scheme: '" + p.controller.scheme +
                                "' is not one of none|constant|position|asymmetric");
  }
  c.scheme = *scheme;
  c.gains = PdGains{p.controller.kp_n_per_m, p.controller.kd_n_s_per_m};
  c.period_s = p.rt.period_s;
  c.velocity_deadband_mps = p.controller.velocity_deadband_mps;
  EstimatorConfig& e = c.estimator;
  e.observer = ObserverParams{p.controller.k, p.controller.mu, p.controller.mass_kg, p.controller.c_hat_initial};
  e.observer.update = p.controller.observer_update == "exact" ? ObserverUpdate::exact : ObserverUpdate::euler;
  e.input = p.controller.observer_input == "applied" ? ObserverInput::applied : ObserverInput::command;
  e.c_hat_max = p.controller.c_hat_max;
  e.phase_candidates = p.controller.phase_candidates;
  e.phase_memory_s = p.controller.phase_memory_s;
  c.lookup.predict_s = p.controller.predict_s;
  c.lookup.rest_follows_reference = p.controller.rest_direction == "reference";
  c.compensation.learn_bins = p.controller.learn_bins;
  c.compensation.learn_period_m = p.controller.learn_period_m;
  c.compensation.learn_max_weight = p.controller.learn_max_weight;
  c.standstill.enabled = p.controller.standstill == "breakaway";
  c.standstill.tolerance_m = p.controller.standstill_tolerance_m;
  c.standstill.scale = p.controller.standstill_scale;
  c.standstill.speed_mps = p.controller.standstill_speed_mps;
  c.standstill.wait_cycles = static_cast<int>(std::lround(p.controller.standstill_wait_s / p.rt.period_s));
  c.standstill.ramp_cycles = static_cast<int>(std::lround(p.controller.standstill_ramp_s / p.rt.period_s));
  c.standstill.elastic_m = p.controller.standstill_elastic_m;
  c.standstill.rest_speed_mps = p.controller.standstill_rest_speed_mps;
  c.standstill.period_s = p.rt.period_s;
  c.output.force_limit_n = p.controller.force_limit_n;
  c.output.bumpless_step_n = p.controller.bumpless_step_n;
  c.output.max_speed_mps = p.controller.max_speed_mps;
  c.output.speed_limit_mps = p.controller.speed_limit_fraction * p.controller.max_speed_mps;
  c.presliding.fade_m = p.controller.presliding_fade_m;
  c.presliding.adapt_after_m = p.controller.presliding_adapt_after_m;
  c.presliding.bristle_m = p.controller.presliding_bristle_m;
  return c;
}

SupervisorConfig supervisor_config_from(const Params& p) {
  SupervisorConfig c;
  c.period_s = p.rt.period_s;
  c.consistent_samples = p.controller.consistent_samples;
  c.auto_start = p.controller.start == "auto";
  c.resume_same_plant = p.controller.plant_loss == "resume";
  return c;
}

EnvelopeLimits envelope_from(const Params& p) {
  EnvelopeLimits e;
  e.following_error_m = p.controller.following_error_m;
  e.following_error_per_speed_s = p.controller.following_error_per_speed_s;
  e.travel_min_m = p.controller.travel_min_m;
  e.travel_max_m = p.controller.travel_max_m;
  e.max_speed_mps = p.controller.max_speed_mps;
  return e;
}

Trajectory reference_from(const Params& p) {
  const auto shape = shape_from_name(p.reference.shape);
  if (!shape) throw std::invalid_argument("reference.shape: '" + p.reference.shape + "' is not one of square|sine|circle");
  Trajectory t;
  t.shape = *shape;
  t.levels = SquareWave{p.reference.low_m, p.reference.high_m, p.reference.period_s};
  t.radius_m = p.reference.radius_m;
  t.feed_mps = p.reference.feed_mps;
  t.lead_in_s = p.reference.lead_in_s;
  return t;
}

}  // namespace tribo::control
