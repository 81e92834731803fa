#pragma once
// Stage 4 of the cycle (stages.hpp): the stand-still push, the breakaway force towards the setpoint at rest.
#include <array>

#include "tribo/common/param_registry.hpp"
#include "tribo/control/compensator.hpp"
#include "tribo/control/estimator.hpp"

namespace tribo::control {

// ---- 4. stand-still push --------------------------------------------------------------------------------------

// controller.standstill: no push (the paper's), or the breakaway push.
enum class StandstillMode { off, breakaway };
constexpr std::array<const char*, 2> choice_names(StandstillMode) { return {"off", "breakaway"}; }

struct StandstillConfig {
  // At rest (|v| within the deadband) and farther than tolerance_m from the setpoint (once within it, not again
  // until the setpoint moves or the error exceeds twice the tolerance), the compensation is the breakaway force
  // scale f_s(x) towards the setpoint, so the table breaks away and the PD loop can take the error to the
  // tolerance (with sgn(0) = 0 the paper's compensation vanishes at rest and the table sticks short). f_s is the
  // measured breakaway profile, so the scale is 1 for a measured profile. Below speed_mps (but moving) the
  // compensation is that breakaway force too, so the PD loop alone takes the last of the error (creeping,
  // friction is still near its breakaway level); 0 = only at rest. mode = off: the paper's.
  // Presliding (docs/presliding.md): the velocity is zero for a sample or two at every reversal, where the
  // contact's friction is still swinging through zero, and a breakaway push there is a kick that drives a limit
  // cycle about the setpoint. wait_s: the push starts only once the table has been at rest this long (in whole
  // samples; 0: at once, as before); ramp_s: it rises from the compensation the table rested with to the
  // breakaway force over this time, so the contact deflects elastically and the table creeps off where
  // it gives, instead of jumping (0: a step, as before).
  // A contact that yields elastically before it slides (presliding) is a spring under the push: a ramp to the
  // breakaway force throws the table through it, and a push that ends as soon as the table moves lets the spring
  // take it back (docs/presliding.md). elastic_m > 0, the contact's presliding travel (tribo calibrate breakaway
  // --steps): once begun at rest, the push stays in charge of the compensation through the dwell and integrates
  // the error, from the force the table rested with: at an error of elastic_m or more its force changes at the
  // ramp's rate (the breakaway force over ramp_s), nearer the setpoint in proportion, never past the breakaway
  // force (which grows while the table does not give, as the rigid push's does). Against a contact of stiffness k
  // the error falls as exp(-t / tau), tau = ramp time x elastic_m k / breakaway, slowly beside the contact's own
  // resonance, so the table moves quasi-statically: the spring neither throws it nor lets it slide. Within the
  // tolerance it holds the force (released, the spring would take the table off again). It hands back, as the
  // rigid push does, when the setpoint moves or the table slides: farther than elastic_m from where the push began,
  // or faster than kElasticSpeedShare x elastic_m per ramp time.
  // rest_speed_mps: below it the table counts as at rest (0: exactly 0, after the velocity deadband).
  StandstillMode mode = StandstillMode::off;
  double tolerance_m = 1e-6;
  double scale = 1.0;
  double speed_mps = 0.01;
  double wait_s = 0.0;
  double ramp_s = 0.0;
  double elastic_m = 0.0;
  double rest_speed_mps = 0.0;
  double period_s = 0.001;  // rt.period_s: the sample period (the wait's and the ramp's unit)

  static param::Section<StandstillConfig> param_specs() {
    using S = StandstillConfig;
    return {
        param::choice(&S::mode, "standstill",
            "breakaway: at rest and off the setpoint, push with the breakaway force f_s(x) towards the setpoint"),
        param::number(&S::tolerance_m, "standstill_tolerance_m", "m", 0.0, 1.0,
            "no breakaway push within this distance of the setpoint"),
        param::number(&S::scale, "standstill_scale", "1", 0.0, 10.0,
            "the breakaway push is this times f_s(x) (1 for a measured breakaway profile)"),
        param::number(&S::speed_mps, "standstill_speed_mps", "m/s", 0.0, 10.0,
            "standstill=breakaway: below this speed the compensation stays at the breakaway force (creeping to the "
            "setpoint); 0 = only at rest"),
        param::number(&S::wait_s, "standstill_wait_s", "s", 0.0, 1.0,
            "standstill=breakaway: push only once the table has been at rest this long, so that the velocity's "
            "zero crossing at a reversal (where a presliding contact's friction is swinging through zero) is no "
            "kick; 0 = at once"),
        param::number(&S::ramp_s, "standstill_ramp_s", "s", 0.0, 1.0,
            "standstill=breakaway: the push rises from the compensation the table rested with to the breakaway "
            "force over this time, so a presliding contact deflects and gives instead of the table jumping; "
            "0 = a step"),
        param::number(&S::elastic_m, "standstill_elastic_m", "m", 0.0, 1.0,
            "standstill=breakaway on a contact that yields elastically over this travel before it slides (its "
            "presliding travel, from tribo calibrate breakaway --steps): once begun at rest, the push integrates "
            "the error (the ramp's rate at this error, in proportion nearer) so the table moves quasi-statically "
            "inside the contact's spring, holds its force within the tolerance, and hands back when the setpoint "
            "moves or the table slides; 0 = off (the push ends as soon as the table moves)"),
        param::number(&S::rest_speed_mps, "standstill_rest_speed_mps", "m/s", 0.0, 10.0,
            "standstill=breakaway: below this speed the table counts as at rest for the push (a table settling "
            "against a contact's spring without an encoder to quantise its position never reaches exactly 0); "
            "0 = only at exactly 0 (or within the velocity deadband)"),
    };
  }
};

class StandstillPush {
 public:
  // Setup. Throws std::invalid_argument on a negative or non-finite tolerance, scale, wait, ramp, elastic travel or
  // rest speed, or a period that is not positive.
  explicit StandstillPush(const StandstillConfig& config);
  // RT-safe. Replaces the compensation by the push where it applies (nothing without an observer or disabled).
  void apply(const FrictionEstimator& estimator, double x_m, double v_mps, double setpoint_m,
             Compensation& c) noexcept;
  // RT-safe. A (re)start: no push under way, none held (the contact has relaxed since).
  void start() noexcept {
    phase_ = Phase::moving;
    settled_ = false;
    stuck_cycles_ = 0;
  }

 private:
  // Where the push stands. Off the setpoint and not settled:
  //   moving --at rest--> waiting (wait_s in samples) --waited--> pushing (the rigid push), or
  //                                                             holding (the elastic push, elastic_m > 0);
  //   moving <--moving again, settled or disabled-- waiting, pushing;
  //   holding --slid--> moving; holding --setpoint moved or disabled--> waiting, already waited.
  // Settling (the hysteresis above) stops any push but a holding one, which holds its force.
  enum class Phase { moving, waiting, pushing, holding };

  // The breakaway force at x for a push in `direction`: scale f_s(x) (scale c^ for the constant observer).
  double breakaway_n(const FrictionEstimator& estimator, double x_m, double direction) const noexcept;
  // RT-safe. The elastic push's sample (StandstillConfig::elastic_m), once begun.
  void hold_elastic(const FrictionEstimator& estimator, double x_m, double v_mps, double setpoint_m,
                    Compensation& c) noexcept;

  // A push that has not moved the table in kStuckCycles grows by kStuckGrowth per cycle, up to kStuckMaxGrowth.
  static constexpr int kStuckCycles = 20;
  static constexpr double kStuckGrowth = 0.002;
  static constexpr double kStuckMaxGrowth = 1.5;
  // The elastic push's slide speed, as a share of elastic_m per ramp time: under the integral the contact gives at
  // most its presliding distance d per ramp time, and the staircase's travel is 6-12 d (docs/presliding.md).
  static constexpr double kElasticSpeedShare = 0.1;
  // The push's breakaway force is f_s just ahead of x in its direction (a table resting on a segment boundary
  // pushes against the segment it will enter), this far ahead, m.
  static constexpr double kAheadM = 1e-9;
  StandstillConfig config_;
  int wait_cycles_;       // wait_s and ramp_s in samples
  int ramp_cycles_;
  int stuck_cycles_ = 0;
  Phase phase_ = Phase::moving;
  int rest_cycles_ = 0;   // waiting: consecutive samples at rest, off the setpoint
  double push_n_ = 0.0;   // pushing: the ramped push's magnitude so far (towards the setpoint), N
  bool settled_ = false;
  // holding: the elastic push's force (signed), N; where it began, m.
  double elastic_n_ = 0.0;
  double elastic_from_m_ = 0.0;
  double last_setpoint_m_ = 0.0;
};

}  // namespace tribo::control
