// The parameters of section `plant`: the table model's (tribo-plant-sim, tribo-sim, tribo-virtual-drive). Part of the one registry (params.hpp).
#include "param_spec.hpp"

namespace tribo::param_specs {

std::vector<ParamSpec> plant_params() {
  return {
      TRIBO_NUMBER(plant, mass_kg, "kg", 1e-3, 1e4, "table mass m"),
      TRIBO_NUMBER(plant, c, "1", 0.0, 100.0, "true friction scale c, eq. (5)"),
      TRIBO_NUMBER(plant, static_ratio, "1", 1.0, 10.0,
          "breakaway friction / sliding friction at a position (>= 1)"),
      TRIBO_TEXT(plant, profile, "",
          "'paper', 'ballscrew' (the realistic scenario) or a profile CSV path: the plant's true f_s(x)"),
      TRIBO_NUMBER(plant, seed, "1", 0, 1.8e19, "seed of the paper profile"),
      TRIBO_NUMBER(plant, paper_segments, "1", 1, 1024, "segments of the paper profile"),
      TRIBO_NUMBER(plant, paper_period_m, "m", 1e-4, 100.0, "period of the paper profile"),
      TRIBO_NUMBER(plant, paper_min_n, "N", 1e-6, 1e6, "lowest paper segment value"),
      TRIBO_NUMBER(plant, paper_max_n, "N", 1e-6, 1e6, "highest paper segment value"),
      TRIBO_NUMBER(plant, ballscrew_pitch_m, "m", 1e-4, 1.0, "ballscrew profile: period (lead)"),
      TRIBO_NUMBER(plant, ballscrew_segments, "1", 1, 1024, "ballscrew profile: segments per pitch"),
      TRIBO_NUMBER(plant, ballscrew_forward_n, "N", 1e-3, 1e6,
          "ballscrew profile: mean breakaway friction moving +x"),
      TRIBO_NUMBER(plant, ballscrew_backward_n, "N", 1e-3, 1e6,
          "ballscrew profile: mean breakaway friction moving -x"),
      TRIBO_NUMBER(plant, ballscrew_ripple, "1", 0.0, 0.49,
          "ballscrew profile: relative amplitude of the first harmonic (each next one halves, 4 harmonics)"),
      TRIBO_NUMBER(plant, coulomb_ratio, "1", 0.01, 1.0,
          "Stribeck: Coulomb friction at speed / breakaway friction at rest (1 = no Stribeck effect)"),
      TRIBO_NUMBER(plant, stribeck_velocity_mps, "m/s", 1e-6, 10.0, "Stribeck velocity"),
      TRIBO_NUMBER(plant, viscous_n_s_per_m, "N s/m", 0.0, 1e6, "viscous friction"),
      TRIBO_TEXT(plant, friction_model, "coulomb|lugre",
          "coulomb: the table sticks below breakaway and slides at the Stribeck curve; lugre: Canudas de Wit's "
          "bristle model on the same curve, with presliding (an elastic contact below breakaway)"),
      TRIBO_NUMBER(plant, lugre_sigma0_n_per_m, "N/m", 1.0, 1e10,
          "LuGre bristle stiffness sigma_0: presliding displacement = friction / sigma_0"),
      TRIBO_NUMBER(plant, lugre_sigma1_n_s_per_m, "N s/m", 0.0, 1e8,
          "LuGre bristle damping sigma_1 at rest"),
      TRIBO_NUMBER(plant, lugre_damping_speed_mps, "m/s", 1e-9, 10.0,
          "LuGre: sigma_1 fades as exp(-(v / this)^2), which keeps the model passive"),
      TRIBO_NUMBER(plant, travel_min_m, "m", -1e3, 1e3, "end stop at the low end (hard: the table stops dead)"),
      TRIBO_NUMBER(plant, travel_max_m, "m", -1e3, 1e3, "end stop at the high end"),
      TRIBO_NUMBER(plant, max_speed_mps, "m/s", 1e-6, 1e4,
          "overspeed trip, as a drive's: a faster table latches zero force until `tribo enable plant`"),
      TRIBO_NUMBER(plant, encoder_resolution_m, "m", 0.0, 1e-2,
          "position quantum of the encoder, 0 = exact; with it the velocity is the position difference per period"),
      TRIBO_NUMBER(plant, position_noise_m, "m", 0.0, 1e-2,
          "standard deviation of the position measurement noise (before quantisation)"),
      TRIBO_NUMBER(plant, profile_shift_m, "m", -100.0, 100.0,
          "the true profile moved along x after it was measured (re-homing, thermal growth); the controller's "
          "'plant' profile is the unshifted one"),
      TRIBO_NUMBER(plant, force_limit_n, "N", 1e-3, 1e6,
          "the plant refuses commands beyond this force"),
      TRIBO_NUMBER(plant, initial_position_m, "m", -1e3, 1e3, "table position at start"),
      TRIBO_TEXT(plant, clock, "realtime|lockstep",
          "realtime: a tick every period of wall time; lockstep: a tick as soon as the command answering the state "
          "came (or after plant.lockstep_timeout_s), as a simulator's lockstep (idl/tribo.idl, PlantClock)"),
      TRIBO_NUMBER(plant, lockstep_timeout_s, "s", 1e-4, 60.0,
          "lockstep: wall time a tick waits for its command before it counts as a period without one"),
      TRIBO_NUMBER(plant, lockstep_delay_s, "s", 0.0, 0.1,
          "lockstep: a command takes effect this long after the sample it answers, in the plant's time (below a "
          "period; tribo-sim --delay-us is the same)"),
      TRIBO_TEXT(plant, lockstep_pace, "off|on",
          "lockstep: on = no faster than one tick per period of wall time (tribo up --realtime-pace)"),
      TRIBO_TEXT(plant, latch_faults, "on|off",
          "on: a stale, non-finite, out-of-range or out-of-sequence command latches zero force (off until an "
          "operator enable exists to clear it)"),
  };
}

}  // namespace tribo::param_specs
