// The parameters of section `controller`: the controller's (control/config.cpp turns them into the stages' configuration). Part of the one registry (params.hpp).
#include "param_spec.hpp"

namespace tribo::param_specs {

std::vector<ParamSpec> controller_params() {
  return {
      TRIBO_TEXT(controller, scheme, "none|constant|position|asymmetric",
          "compensation scheme"),
      TRIBO_NUMBER(controller, kp_n_per_m, "N/m", 0.0, 1e7, "PD position gain, eq. (18)"),
      TRIBO_NUMBER(controller, kd_n_s_per_m, "N s/m", 0.0, 1e6,
          "PD velocity gain, eq. (18)"),
      TRIBO_NUMBER(controller, k, "(s/m)^mu", 1e-9, 1e6,
          "observer gain k, eq. (7): c^ = z - k |v|^mu, so k |v|^mu has c^'s unit: 1 for the profile schemes "
          "(c^ scales f_s), N for the constant one (its c^ is a force), whose k is then in N (s/m)^mu"),
      TRIBO_NUMBER(controller, mu, "1", 1.0, 10.0,
          "observer exponent mu, eq. (7); >= 1 keeps |v|^(mu-1) finite at rest"),
      TRIBO_NUMBER(controller, mass_kg, "kg", 1e-3, 1e4, "table mass the observer assumes"),
      TRIBO_NUMBER(controller, c_hat_initial, "1", -1e6, 1e6, "c^ at start"),
      TRIBO_NUMBER(controller, force_limit_n, "N", 1e-3, 1e6, "|u| saturates here"),
      TRIBO_NUMBER(controller, c_hat_max, "1", 1e-3, 1e6,
          "projection of the observer: c^ stays in [0, c_hat_max] (the friction over the model profile; the "
          "constant scheme's c^, a force, in [0, c_hat_max x mean f_s]); a non-finite state resets it and faults"),
      TRIBO_NUMBER(controller, following_error_m, "m", 1e-9, 1e3,
          "envelope: |x - x_d| beyond this (plus the growth with speed) latches zero force; the reference is a "
          "step, so this must exceed the step |reference.high_m - reference.low_m|"),
      TRIBO_NUMBER(controller, following_error_per_speed_s, "s", 0.0, 100.0,
          "envelope: the following-error limit grows by |v| times this (LinuxCNC's FERROR grows with speed)"),
      TRIBO_NUMBER(controller, travel_min_m, "m", -1e3, 1e3,
          "envelope: soft travel limit at the low end; beyond it latches zero force"),
      TRIBO_NUMBER(controller, travel_max_m, "m", -1e3, 1e3,
          "envelope: soft travel limit at the high end"),
      TRIBO_NUMBER(controller, max_speed_mps, "m/s", 1e-6, 1e4,
          "envelope: |v| beyond this latches zero force"),
      TRIBO_NUMBER(controller, speed_limit_fraction, "1", 0.1, 0.999,
          "a torque-mode drive's speed limit, below the envelope's: above this fraction of max_speed_mps the "
          "force along the motion tapers linearly to zero at max_speed_mps (a braking force is never cut)"),
      TRIBO_TEXT(controller, profile, "",
          "'plant' (the plant's profile, as if measured exactly) or a profile CSV path"),
      TRIBO_NUMBER(controller, velocity_deadband_mps, "m/s", 0.0, 10.0,
          "|v| at or below this is rest for the observer and the compensation (a quantised encoder's +-1 count "
          "at rest); 0 = the paper's sgn"),
      TRIBO_TEXT(controller, observer_update, "euler|exact",
          "euler: the paper's discrete update; exact: the error dynamics solved over each sample (stable at any "
          "speed)"),
      TRIBO_TEXT(controller, observer_input, "command|applied",
          "the observer's force input w: the controller's previous command (the paper's, right only without "
          "delay) or what the plant reports applied over the sample's interval (right with delay)"),
      TRIBO_NUMBER(controller, predict_s, "s", -1.0, 1.0,
          "the compensation looks up f_s at x + v predict_s, where the force will act (delay + half a period)"),
      TRIBO_TEXT(controller, standstill, "off|breakaway",
          "breakaway: at rest and off the setpoint, push with the breakaway force f_s(x) towards the setpoint"),
      TRIBO_NUMBER(controller, standstill_tolerance_m, "m", 0.0, 1.0,
          "no breakaway push within this distance of the setpoint"),
      TRIBO_NUMBER(controller, standstill_scale, "1", 0.0, 10.0,
          "the breakaway push is this times f_s(x) (1 for a measured breakaway profile)"),
      TRIBO_TEXT(controller, rest_direction, "velocity|reference",
          "velocity: at rest (|v| within the deadband) there is no compensation, sgn(0) = 0 (the paper's); "
          "reference: at rest the compensation pushes the way the reference moves, c^ sgn(x_d') f_s(x), so an "
          "axis that stops where a moving reference reverses breaks away at once (the circle's quadrant "
          "glitch); no effect on the square wave"),
      TRIBO_NUMBER(controller, standstill_speed_mps, "m/s", 0.0, 10.0,
          "standstill=breakaway: below this speed the compensation stays at the breakaway force (creeping to the "
          "setpoint); 0 = only at rest"),
      TRIBO_NUMBER(controller, standstill_wait_s, "s", 0.0, 1.0,
          "standstill=breakaway: push only once the table has been at rest this long, so that the velocity's zero "
          "crossing at a reversal (where a presliding contact's friction is swinging through zero) is no kick; "
          "0 = at once"),
      TRIBO_NUMBER(controller, standstill_ramp_s, "s", 0.0, 1.0,
          "standstill=breakaway: the push rises from the compensation the table rested with to the breakaway force "
          "over this time, so a presliding contact deflects and gives instead of the table jumping; 0 = a step"),
      TRIBO_NUMBER(controller, standstill_elastic_m, "m", 0.0, 1.0,
          "standstill=breakaway on a contact that yields elastically over this travel before it slides (its "
          "presliding travel, from tribo calibrate breakaway --steps): once begun at rest, the push integrates the "
          "error (the ramp's rate at this error, in proportion nearer) so the table moves quasi-statically inside "
          "the contact's spring, holds its force within the tolerance, and hands back when the setpoint moves or "
          "the table slides; 0 = off (the push ends as soon as the table moves)"),
      TRIBO_NUMBER(controller, standstill_rest_speed_mps, "m/s", 0.0, 10.0,
          "standstill=breakaway: below this speed the table counts as at rest for the push (a table settling "
          "against a contact's spring without an encoder to quantise its position never reaches exactly 0); "
          "0 = only at exactly 0 (or within the velocity deadband)"),
      TRIBO_NUMBER(controller, phase_candidates, "1", 0, 4096,
          "phase tracking: K observers on the profile shifted by (j - K/2) period / K, the best by its friction "
          "residual is used; 0 = off"),
      TRIBO_NUMBER(controller, phase_memory_s, "s", 1e-3, 1e3,
          "phase tracking: residuals are weighted over this much time in motion"),
      TRIBO_NUMBER(controller, learn_bins, "1", 0, 100000,
          "online learning of f_s (no scan needed): bins per period and direction; the compensation uses the "
          "learnt table where it has data; 0 = off"),
      TRIBO_NUMBER(controller, learn_period_m, "m", 0.0, 100.0,
          "online learning: the period (screw pitch); 0 = the model profile's"),
      TRIBO_NUMBER(controller, learn_max_weight, "1", 1, 1000000,
          "online learning: memory per bin, samples (an exact mean of the first ones)"),
      TRIBO_NUMBER(controller, presliding_fade_m, "m", 0.0, 1.0,
          "presliding: the compensation fades in over this travel after each reversal instead of switching with "
          "sgn(v) (no limit cycle against the contact's spring); 0 = the paper's switch"),
      TRIBO_NUMBER(controller, presliding_adapt_after_m, "m", 0.0, 1.0,
          "presliding: the observer learns only once the table is this far past its last reversal, where "
          "c sgn(v) f_s(x) holds; 0 = always (the paper's)"),
      TRIBO_NUMBER(controller, presliding_bristle_m, "m", 0.0, 1.0,
          "presliding: the compensation carries a bristle state (Dahl, LuGre) of this presliding distance with "
          "f_s(x) as its level, instead of sgn(v); it holds at rest; 0 = the paper's sgn(v)"),
      TRIBO_NUMBER(controller, bumpless_step_n, "N", 1e-6, 1e6,
          "after an enable or a scheme/gain change the command slews at most this much per cycle"),
      TRIBO_TEXT(controller, start, "auto|enable",
          "auto: drive the first plant once its samples are consistent; enable: only after `tribo enable "
          "controller`"),
      TRIBO_TEXT(controller, plant_loss, "latch|resume",
          "after no plant state for 3 periods: latch zero force until `tribo enable controller`, or drive the "
          "same plant again from its next sample in sequence (a different plant always needs an enable)"),
      TRIBO_TEXT(controller, observer_on_enable, "resume|reset",
          "after an enable the observer keeps its last c^ or restarts from controller.c_hat_initial"),
      TRIBO_NUMBER(controller, consistent_samples, "1", 1, 100000,
          "consecutive consistent plant samples (same writer, next seq, fresh) before the plant may be driven"),
      TRIBO_TEXT(controller, role, "active|standby",
          "active, or hot standby: both compute every cycle, the plant applies the active one's commands "
          "(DDS exclusive ownership) and the standby's when the active one stops"),
  };
}

}  // namespace tribo::param_specs
