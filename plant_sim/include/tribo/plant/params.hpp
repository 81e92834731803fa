#pragma once
// The plant section of the parameters (`tribo params`, keys plant.*): the table model's (tribo-plant-sim, tribo-sim,
// tribo-virtual-drive) and the plant server's (its clock, the command guard's latch), each member's initialiser
// its default. params/ composes it with the other sections into the registry; the plant's own configurations come
// from it in plant/config.hpp.
#include <array>
#include <cstdint>
#include <string>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"

namespace tribo::plant {

// plant.friction_model.
enum class FrictionModel { coulomb, lugre };
constexpr std::array<const char*, 2> choice_names(FrictionModel) { return {"coulomb", "lugre"}; }
// plant.clock (idl/tribo.idl, PlantClock): a tick every period of wall time, or once the tick's command came.
enum class ClockMode { realtime, lockstep };
constexpr std::array<const char*, 2> choice_names(ClockMode) { return {"realtime", "lockstep"}; }

// Where a two-mass axis's encoder reads (plant.feedback): the motor's (its rotary encoder through the lead, as most
// ballscrew axes) or the table's (a linear scale).
enum class Feedback { motor, table };
constexpr std::array<const char*, 2> choice_names(Feedback) { return {"motor", "table"}; }

// The table model's own parameters (plant/table_model.hpp), each initialiser the plant section's default.
struct TableParams {
  double mass_kg = 1.0;            // table mass m
  double c = 1.0;                  // true friction scale c of eq. (5)
  double static_ratio = 1.0;       // >= 1: breakaway friction / sliding friction at the same position
  double coulomb_ratio = 1.0;      // (0, 1]: Coulomb level at speed / breakaway level (Stribeck), 1 = none
  double stribeck_velocity_mps = 0.002;  // Stribeck velocity, m/s
  double viscous_n_s_per_m = 0.0;  // viscous friction b >= 0, N s/m
  double travel_min_m = -0.3;      // end stops, m: the paper's table is about a metre long
  double travel_max_m = 1.4;
  FrictionModel friction_model = FrictionModel::coulomb;  // sticks, slides at the Stribeck curve | presliding
  double lugre_sigma0_n_per_m = 1e6;       // LuGre bristle stiffness sigma_0, N/m
  double lugre_sigma1_n_s_per_m = 2e3;     // LuGre bristle damping sigma_1 at rest, N s/m
  double lugre_damping_speed_mps = 1e-3;   // sigma_1(v) = sigma_1 exp(-(v / this)^2), m/s
  double lugre_max_step_s = 0.0;  // > 0: a sub-step no longer than this (the convergence test; no parameter)
  // The ballscrew as two masses (table_model.hpp): screw_stiffness_n_per_m > 0 joins a motor side of
  // motor_mass_kg (rotor and screw inertia reflected through the lead) to the table (mass_kg) by the screw's axial
  // stiffness and damping; 0 = the rigid table of the paper.
  double motor_mass_kg = 0.0;
  double screw_stiffness_n_per_m = 0.0;
  double screw_damping_n_s_per_m = 0.0;
  Feedback feedback = Feedback::motor;
};

// The table's parameters (its keys listed here, in the table's order of `tribo params`), then the profile's, the
// sensor's, the guard's and the clock's.
struct PlantParams : TableParams {
  std::string profile = "paper";   // "paper", "ballscrew" (the realistic scenario) or a profile CSV path
  std::uint64_t seed = 1;          // seed of the paper profile
  int paper_segments = 100;        // segments of the paper profile
  double paper_period_m = 1.0;     // period of the paper profile, m
  double paper_min_n = 30.0;       // lowest segment value, N
  double paper_max_n = 80.0;       // highest segment value, N
  double ballscrew_pitch_m = 0.005;    // the ballscrew profile's period (screw lead), m
  int ballscrew_segments = 500;        // segments of the ballscrew profile per pitch
  double ballscrew_forward_n = 60.0;   // mean breakaway friction moving +x, N
  double ballscrew_backward_n = 52.0;  // mean breakaway friction moving -x, N
  double ballscrew_ripple = 0.15;      // relative amplitude of the first harmonic (each next one halves)
  double max_speed_mps = 12.0;         // overspeed trip: faster than this latches zero force, m/s
  double encoder_resolution_m = 0.0;   // position quantum, m (0: exact); velocity then from position differences
  double position_noise_m = 0.0;       // standard deviation of measurement noise added before quantisation, m
  double profile_shift_m = 0.0;        // the true profile moved along x after it was measured (re-homing), m
  double force_limit_n = 1000.0;   // commands beyond this are refused by the plant, N
  double initial_position_m = 0.0; // table position at start, m
  ClockMode clock = ClockMode::realtime;
  double lockstep_timeout_s = 0.1;    // lockstep: a tick without its command lasts at most this wall time, s
  double lockstep_delay_s = 0.0;      // lockstep: command takes effect this long after its sample (plant time), s
  param::OnOff lockstep_pace = param::OnOff::off;  // lockstep: on = no faster than the period
  param::OnOff latch_faults = param::OnOff::off;   // a stale or bad command stream latches zero force

  static param::Section<PlantParams> param_specs() {
    using P = PlantParams;
    using param::inherited;
    return {
        param::number(inherited<P>(&P::mass_kg), "mass_kg", "kg", 1e-3, 1e4, "table mass m"),
        param::number(inherited<P>(&P::c), "c", "1", 0.0, 100.0, "true friction scale c, eq. (5)"),
        param::number(inherited<P>(&P::static_ratio), "static_ratio", "1", 1.0, 10.0,
            "breakaway friction / sliding friction at a position (>= 1)"),
        param::text(&P::profile, "profile", "'paper', 'ballscrew' (the realistic scenario) or a profile CSV path: "
            "the plant's true f_s(x)"),
        param::number(&P::seed, "seed", "1", 0, 1.8e19, "seed of the paper profile"),
        param::number(&P::paper_segments, "paper_segments", "1", 1, 1024, "segments of the paper profile"),
        param::number(&P::paper_period_m, "paper_period_m", "m", 1e-4, 100.0, "period of the paper profile"),
        param::number(&P::paper_min_n, "paper_min_n", "N", 1e-6, 1e6, "lowest paper segment value"),
        param::number(&P::paper_max_n, "paper_max_n", "N", 1e-6, 1e6, "highest paper segment value"),
        param::number(&P::ballscrew_pitch_m, "ballscrew_pitch_m", "m", 1e-4, 1.0, "ballscrew profile: period (lead)"),
        param::number(&P::ballscrew_segments, "ballscrew_segments", "1", 1, 1024, "ballscrew profile: segments per "
            "pitch"),
        param::number(&P::ballscrew_forward_n, "ballscrew_forward_n", "N", 1e-3, 1e6,
            "ballscrew profile: mean breakaway friction moving +x"),
        param::number(&P::ballscrew_backward_n, "ballscrew_backward_n", "N", 1e-3, 1e6,
            "ballscrew profile: mean breakaway friction moving -x"),
        param::number(&P::ballscrew_ripple, "ballscrew_ripple", "1", 0.0, 0.49,
            "ballscrew profile: relative amplitude of the first harmonic (each next one halves, 4 harmonics)"),
        param::number(inherited<P>(&P::coulomb_ratio), "coulomb_ratio", "1", 0.01, 1.0,
            "Stribeck: Coulomb friction at speed / breakaway friction at rest (1 = no Stribeck effect)"),
        param::number(inherited<P>(&P::stribeck_velocity_mps), "stribeck_velocity_mps", "m/s", 1e-6, 10.0, "Stribeck velocity"),
        param::number(inherited<P>(&P::viscous_n_s_per_m), "viscous_n_s_per_m", "N s/m", 0.0, 1e6, "viscous friction"),
        param::choice(inherited<P>(&P::friction_model), "friction_model", "coulomb: the table sticks below breakaway and slides "
            "at the Stribeck curve; lugre: Canudas de Wit's "
            "bristle model on the same curve, with presliding (an elastic contact below breakaway)"),
        param::number(inherited<P>(&P::lugre_sigma0_n_per_m), "lugre_sigma0_n_per_m", "N/m", 1.0, 1e10,
            "LuGre bristle stiffness sigma_0: presliding displacement = friction / sigma_0"),
        param::number(inherited<P>(&P::lugre_sigma1_n_s_per_m), "lugre_sigma1_n_s_per_m", "N s/m", 0.0, 1e8,
            "LuGre bristle damping sigma_1 at rest"),
        param::number(inherited<P>(&P::lugre_damping_speed_mps), "lugre_damping_speed_mps", "m/s", 1e-9, 10.0,
            "LuGre: sigma_1 fades as exp(-(v / this)^2), which keeps the model passive"),
        param::number(inherited<P>(&P::motor_mass_kg), "motor_mass_kg", "kg", 0.0, 1e4,
            "two-mass axis: the motor side's mass, rotor and screw inertia reflected through the lead, J (2 pi / "
            "lead)^2 (with screw_stiffness_n_per_m > 0)"),
        param::number(inherited<P>(&P::screw_stiffness_n_per_m), "screw_stiffness_n_per_m", "N/m", 0.0, 1e11,
            "two-mass axis: the axial stiffness of screw, nut and bearings between motor side and table; 0 = a rigid "
            "table (the paper's)"),
        param::number(inherited<P>(&P::screw_damping_n_s_per_m), "screw_damping_n_s_per_m", "N s/m", 0.0, 1e7,
            "two-mass axis: the damping across that stiffness"),
        param::choice(inherited<P>(&P::feedback), "feedback", "two-mass axis: the position the plant reports, the "
            "motor's (a rotary encoder through the lead) or the table's (a linear scale)"),
        param::number(inherited<P>(&P::travel_min_m), "travel_min_m", "m", -1e3, 1e3, "end stop at the low end (hard: the table "
            "stops dead)"),
        param::number(inherited<P>(&P::travel_max_m), "travel_max_m", "m", -1e3, 1e3, "end stop at the high end"),
        param::number(&P::max_speed_mps, "max_speed_mps", "m/s", 1e-6, 1e4,
            "overspeed trip, as a drive's: a faster table latches zero force until `tribo enable plant`"),
        param::number(&P::encoder_resolution_m, "encoder_resolution_m", "m", 0.0, 1e-2,
            "position quantum of the encoder, 0 = exact; with it the velocity is the position difference per period"),
        param::number(&P::position_noise_m, "position_noise_m", "m", 0.0, 1e-2,
            "standard deviation of the position measurement noise (before quantisation)"),
        param::number(&P::profile_shift_m, "profile_shift_m", "m", -100.0, 100.0,
            "the true profile moved along x after it was measured (re-homing, thermal growth); the controller's "
            "'plant' profile is the unshifted one"),
        param::number(&P::force_limit_n, "force_limit_n", "N", 1e-3, 1e6,
            "the plant refuses commands beyond this force"),
        param::number(&P::initial_position_m, "initial_position_m", "m", -1e3, 1e3, "table position at start"),
        param::choice(&P::clock, "clock", "realtime: a tick every period of wall time; lockstep: a tick as soon as "
            "the command answering the state "
            "came (or after plant.lockstep_timeout_s), as a simulator's lockstep (idl/tribo.idl, PlantClock)"),
        param::number(&P::lockstep_timeout_s, "lockstep_timeout_s", "s", 1e-4, 60.0,
            "lockstep: wall time a tick waits for its command before it counts as a period without one"),
        param::number(&P::lockstep_delay_s, "lockstep_delay_s", "s", 0.0, 0.1,
            "lockstep: a command takes effect this long after the sample it answers, in the plant's time (below a "
            "period; tribo-sim --delay-us is the same)"),
        param::choice(&P::lockstep_pace, "lockstep_pace", "lockstep: on = no faster than one tick per period of "
            "wall time (tribo up --realtime-pace)"),
        param::choice(&P::latch_faults, "latch_faults", "on: a stale, non-finite, out-of-range or out-of-sequence "
            "command latches zero force (off until an "
            "operator enable exists to clear it)")
    };
  }
};

// Setup. The plant's true profile of an axis (the paper profile of axis a is drawn from seed + a, so the axes of
// an XY table differ), moved by profile_shift_m unless `shifted` is false (the profile as it was measured).
inline ProfileSet plant_profile(const PlantParams& plant, unsigned axis = 0, bool shifted = true) {
  ProfileSet p;
  if (plant.profile == "paper") {
    p = paper_profile(plant.seed + axis, plant.paper_segments, plant.paper_period_m, plant.paper_min_n,
                      plant.paper_max_n);
  } else if (plant.profile == "ballscrew") {
    BallscrewProfileSpec spec;
    spec.seed = plant.seed + axis;
    spec.pitch_m = plant.ballscrew_pitch_m;
    spec.segments = plant.ballscrew_segments;
    spec.forward_n = plant.ballscrew_forward_n;
    spec.backward_n = plant.ballscrew_backward_n;
    spec.ripple = plant.ballscrew_ripple;
    p = ballscrew_profile(spec);
  } else {
    p = load_profile_csv(plant.profile);
  }
  if (!shifted || plant.profile_shift_m == 0.0) return p;
  auto move = [&](const FrictionProfile& f) {
    return FrictionProfile(f.period_m(), f.origin_m() + plant.profile_shift_m, f.values_n());
  };
  return ProfileSet{move(p.forward), move(p.backward), p.asymmetric};
}

}  // namespace tribo::plant
