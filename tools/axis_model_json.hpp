#pragma once
// The axis model (calibrate/tuning.hpp) of a simulated plant, and as JSON: one list of keys for the file that writes
// it (identify.json of `tribo calibrate identify`, tune.json) and the one that reads it back (`tribo tune --model`).
// Setup only.
#include <nlohmann/json.hpp>

#include "tribo/calibrate/tuning.hpp"
#include "tribo/params/params.hpp"

namespace tribo::tools {

// The axis of plant.*, with the delay given: in a simulation the table's own values (identification, `tribo
// calibrate identify`, is the way to them on a real axis).
inline calibrate::AxisModel axis_of_plant(const Params& p, double delay_s) {
  calibrate::AxisModel a;
  a.table_mass_kg = p.plant.mass_kg;
  a.motor_mass_kg = p.plant.motor_mass_kg;
  a.stiffness_n_per_m = p.plant.screw_stiffness_n_per_m;
  a.damping_n_s_per_m = p.plant.screw_damping_n_s_per_m;
  a.viscous_n_s_per_m = p.plant.viscous_n_s_per_m;
  a.encoder_at_table = p.plant.feedback == plant::Feedback::table;
  a.encoder_resolution_m = p.plant.encoder_resolution_m;
  a.period_s = p.rt.period_s;
  a.delay_s = delay_s;
  return a;
}

inline nlohmann::json axis_model_json(const calibrate::AxisModel& a) {
  return {{"motor_mass_kg", a.motor_mass_kg},         {"table_mass_kg", a.table_mass_kg},
          {"stiffness_n_per_m", a.stiffness_n_per_m}, {"damping_n_s_per_m", a.damping_n_s_per_m},
          {"viscous_n_s_per_m", a.viscous_n_s_per_m}, {"encoder_at_table", a.encoder_at_table},
          {"encoder_resolution_m", a.encoder_resolution_m}, {"period_s", a.period_s},
          {"delay_s", a.delay_s}};
}

// Throws nlohmann::json::exception for a key missing or of another type.
inline calibrate::AxisModel axis_model_from_json(const nlohmann::json& j) {
  calibrate::AxisModel a;
  a.motor_mass_kg = j.at("motor_mass_kg");
  a.table_mass_kg = j.at("table_mass_kg");
  a.stiffness_n_per_m = j.at("stiffness_n_per_m");
  a.damping_n_s_per_m = j.at("damping_n_s_per_m");
  a.viscous_n_s_per_m = j.at("viscous_n_s_per_m");
  a.encoder_at_table = j.at("encoder_at_table");
  a.encoder_resolution_m = j.at("encoder_resolution_m");
  a.period_s = j.at("period_s");
  a.delay_s = j.at("delay_s");
  return a;
}

}  // namespace tribo::tools
