#pragma once
// Stages 2 and 3 of the cycle (stages.hpp): where and in which direction the friction is looked up, and the
// compensation F^ from the estimate, the learnt table or the bristle state.
#include <array>
#include <cmath>
#include <optional>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"
#include "tribo/control/estimator.hpp"
#include "tribo/control/presliding.hpp"
#include "tribo/control/profile_learner.hpp"

namespace tribo::control {

// ---- 2. look up -----------------------------------------------------------------------------------------------

// The compensation's direction at rest: sgn(v) = 0 (velocity, the paper's), or the reference's x_d' (reference).
enum class RestDirection { velocity, reference, feedforward };
constexpr std::array<const char*, 3> choice_names(RestDirection) { return {"velocity", "reference", "feedforward"}; }

struct LookupConfig {
  // The compensation looks f_s up at x + v predict_s, where the force will act (delay + half a period), not where
  // the table was sampled. 0 = the paper's.
  double predict_s = 0.0;
  // reference: at rest while the reference moves, the compensation takes the reference's direction,
  // c^ sgn(x_d') f_s(x), instead of sgn(0) = 0: an axis that stops where the reference reverses (the circle's
  // quadrants) is pushed on through its breakaway instead of waiting for the PD error to grow to it (the quadrant
  // glitch). The observer still learns from sgn(v). No effect on the square wave (x_d' = 0).
  // feedforward: whenever the reference moves, its direction (and the measured speed along the friction map, the
  // velocity deadband not applied); while it holds, no compensation (config/controller-feedforward.yaml,
  // docs/circle.md).
  RestDirection rest_direction = RestDirection::velocity;
  // feedforward: the compensation's sign turns linearly through +-feedforward_band_mps of the reference's speed
  // rather than in one sample: the friction's swing at a reversal winds a screw through in a few milliseconds
  // instead of kicking its axial mode. 0 = a step.
  double feedforward_band_mps = 0.0;

  static param::Section<LookupConfig> param_specs() {
    using L = LookupConfig;
    return {
        param::number(&L::predict_s, "predict_s", "s", -1.0, 1.0,
            "the compensation looks up f_s at x + v predict_s, where the force will act (delay + half a period)"),
        param::choice(&L::rest_direction, "rest_direction",
            "velocity: at rest (|v| within the deadband) there is no compensation, sgn(0) = 0 (the paper's); "
            "reference: at rest the compensation pushes the way the reference moves, c^ sgn(x_d') f_s(x), so an "
            "axis that stops where a moving reference reverses breaks away at once (the circle's quadrant "
            "glitch); no effect on the square wave; feedforward: whenever the reference moves the compensation "
            "takes its direction (a CNC's friction feedforward on the commanded velocity), the map's speed the "
            "measured one; while the reference holds, none"),
        param::number(&L::feedforward_band_mps, "feedforward_band_mps", "m/s", 0.0, 1.0,
            "rest_direction=feedforward: the compensation turns through this band of the reference's speed at a "
            "reversal instead of in one sample; 0 = a step"),
    };
  }
};

struct LookupPoint {
  double x_m;          // where the friction the record scores is looked up: the sample's position
  double x_ahead_m;    // where the compensation's is: x + v predict_s
  double direction;    // the velocity whose sign the friction takes, m/s
  double weight = 1.0; // the share of the friction the compensation takes (below 1 inside the feedforward band)
};

// RT-safe. v: the velocity as the observer sees it (0 within the deadband; for feedforward the encoder's own, whose
// sign it does not take); v_ref: the reference's x_d'.
inline LookupPoint lookup(const LookupConfig& c, double x_m, double v_mps, double v_ref_mps) noexcept {
  if (c.rest_direction == RestDirection::feedforward) {
    if (v_ref_mps == 0.0) return LookupPoint{x_m, x_m, 0.0, 1.0};
    // The sign the reference's, the speed along the map the measured one (a tiny one at rest: the breakaway).
    const double direction = std::copysign(std::fmax(std::fabs(v_mps), 1e-9), v_ref_mps);
    const double weight = c.feedforward_band_mps > 0.0 ? std::fmin(std::fabs(v_ref_mps) / c.feedforward_band_mps, 1.0)
                                                       : 1.0;
    return LookupPoint{x_m, x_m + v_mps * c.predict_s, direction, weight};
  }
  const double direction = v_mps == 0.0 && c.rest_direction == RestDirection::reference ? v_ref_mps : v_mps;
  return LookupPoint{x_m, x_m + direction * c.predict_s, direction};
}

// ---- 3. compensate --------------------------------------------------------------------------------------------

struct CompensationConfig {
  // Learning f_s online (profile_learner.hpp): with learn_bins > 0 the compensation uses the learnt table wherever
  // its bin has a sample (the estimator's F^ elsewhere). learn_period_m: the pitch (0: the model profile's).
  int learn_bins = 0;
  double learn_period_m = 0.0;
  int learn_max_weight = 200;
  // A two-mass axis read at the motor (plant.feedback=motor): the screw winds up F / k between the encoder and the
  // table, so the motor must lead the table by the friction it carries over the screw's stiffness. With k > 0 the
  // PD's setpoint leads the reference by F^ / k (a CNC's lost-motion compensation): at a reversal the motor winds
  // the screw through on time instead of the table waiting for the error to do it. 0 = off (rigid, linear scale).
  double lead_stiffness_n_per_m = 0.0;
  // ... and the mass beyond the screw (the table's): while the reference accelerates, the screw carries its inertia
  // too, m x_d'' / k more wind-up (at a stroke's 1 m/s^2 on a 12 kg table, 2.8 um). 0 = the friction's alone.
  double lead_mass_kg = 0.0;

  static param::Section<CompensationConfig> param_specs() {
    using C = CompensationConfig;
    return {
        param::number(&C::learn_bins, "learn_bins", "1", 0, 100000,
            "online learning of f_s (no scan needed): bins per period and direction; the compensation uses the "
            "learnt table where it has data; 0 = off"),
        param::number(&C::learn_period_m, "learn_period_m", "m", 0.0, 100.0,
            "online learning: the period (screw pitch); 0 = the model profile's"),
        param::number(&C::learn_max_weight, "learn_max_weight", "1", 1, 1000000,
            "online learning: memory per bin, samples (an exact mean of the first ones)"),
        param::number(&C::lead_stiffness_n_per_m, "lead_stiffness_n_per_m", "N/m", 0.0, 1e12,
            "two-mass axis read at the motor: the screw's axial stiffness; the PD's setpoint leads the reference "
            "by the compensation over it, the wind-up that carries the friction to the table (lost motion); "
            "0 = off"),
        param::number(&C::lead_mass_kg, "lead_mass_kg", "kg", 0.0, 1e5,
            "with lead_stiffness_n_per_m: the mass beyond the screw (the table's), whose inertia the screw carries "
            "too: the setpoint leads by m x_d'' / k more while the reference accelerates; 0 = the friction's alone"),
    };
  }
};

struct Compensation {
  double friction_estimate_n = 0.0;  // the friction the command expects at the sample (what the report scores)
  double compensation_n = 0.0;       // what the command adds to the PD force
  double lead_m = 0.0;               // how far the PD's setpoint leads the reference (the screw's wind-up)
};

class Compensator {
 public:
  // Setup: sizes the learner. mass_kg and min_speed_mps are the learner's (the observer's mass, the deadband);
  // presliding: its bristle_m (fade_m and adapt_after_m act through the reversal tracker). Throws
  // std::invalid_argument.
  Compensator(const CompensationConfig& config, const PreslidingParams& presliding, const ProfileSet& profiles,
              double mass_kg, double min_speed_mps);

  // RT-safe. F^ for this sample: zero without an observer (Scheme::none). fade in [0, 1]: the reversal tracker's.
  // reference_acceleration_mps2: x_d'', whose m x_d'' the lead carries with F^ (lead_mass_kg).
  Compensation compute(const FrictionEstimator& estimator, const LookupPoint& at, const StageSample& s, double fade,
                       double reference_acceleration_mps2 = 0.0) noexcept;
  // RT-safe. Driving (re)starts: the bristle starts from where the table is.
  void start() noexcept { bristle_primed_ = false; }
  // RT-safe. The estimator's shape unit changed by this factor (a switch to or from the constant scheme).
  void rescale(double factor) noexcept { bristle_.rescale(factor); }
  const ProfileLearner* learner() const noexcept { return learner_ ? &*learner_ : nullptr; }

 private:
  CompensationConfig config_;
  double bristle_m_;
  std::optional<ProfileLearner> learner_;
  Bristle bristle_;
  double bristle_x_m_ = 0.0;  // the position the bristle last moved from
  bool bristle_primed_ = false;
};

}  // namespace tribo::control
