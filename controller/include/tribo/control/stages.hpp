#pragma once
// The stages of one controller cycle, in the order AxisController::step() runs them (this is the one place the
// order is written):
//
//   sample ─> 1 estimate ─> 2 look up ─> 3 compensate ─> 4 stand-still push ─> + PD ─> 5 saturate, slew ─> u
//             c^            where, which   F^ = c^ sgn f_s    breakaway force                 |u| <= limit,
//                           direction      (learnt, bristle)   at rest                        bumpless
//
// 1. FrictionEstimator: the scheme's observer (eq. (7), (8)), or the best of its phase candidates, fed with the
//    force w the paper's way (the controller's previous command) or as the plant reports it applied; it learns only
//    where the model c sgn(v) f_s(x) holds (the presliding gate, presliding.hpp).
// 2. lookup(): where the compensation looks the friction up (x, or x + v predict_s where the force will act) and in
//    which direction (sgn(v), or at rest the reference's).
// 3. Compensator: F^ = c^ sgn(v) f_s(x) from the estimator, or the learnt table where its bin has a sample, or the
//    bristle state; faded in after a reversal.
// 4. StandstillPush: at rest off the setpoint, the breakaway force towards it; creeping, the breakaway level.
// 5. CommandShaper: u = PD + compensation, saturated to the force limit and, after a start or a retune, slewed;
//    near the envelope's speed the force along the motion tapers off (a torque-mode drive's speed limit).
//
// Each stage is built once at configuration (setup: may allocate, throws with what to fix) and runs in the cycle
// allocation-free, without locks, exceptions or virtual calls. With every option at its default the pipeline is
// the paper's method exactly: the observer fed the last command, F^ = c^ sgn(v) f_s(x) at the sampled x, no push,
// saturation at the force limit.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "tribo/common/profile.hpp"
#include "tribo/control/observer.hpp"
#include "tribo/control/presliding.hpp"
#include "tribo/control/profile_learner.hpp"

namespace tribo::control {

// The observer's force input w (eq. (8)).
enum class ObserverInput {
  command,  // the controller's previous command: the paper's (its simulation applies u at once; right without delay)
  applied,  // the force the plant reports applied over the sample's interval (beyond the paper: right with delay)
};

// RT-safe. w for the observer and the learner.
constexpr double observer_input_n(ObserverInput input, double applied_n, double last_command_n) noexcept {
  return input == ObserverInput::applied ? applied_n : last_command_n;
}

// ---- 1. estimate ----------------------------------------------------------------------------------------------

struct EstimatorConfig {
  ObserverParams observer;
  ObserverInput input = ObserverInput::command;
  // The observers' c^ is projected onto [0, c_hat_max] (observer.hpp). For the profile schemes c^ is the ratio of
  // the friction to the model profile f_s(x), so the bound is dimensionless; the constant scheme's c^ is a force,
  // bounded by c_hat_max times the profile's mean (or by the force limit without a profile: friction the motor
  // could not overcome is not a plausible estimate).
  double c_hat_max = 4.0;
  // Phase tracking (Phillips and Ballou's problem: the profile's phase relative to the table shifts). With
  // phase_candidates = K > 0 the profile schemes run K observers on the profile moved by (j - K/2) period / K
  // each, score each by its friction residual (exponentially weighted over phase_memory_s of motion) and use the
  // best; 0 = off (the paper's).
  int phase_candidates = 0;
  double phase_memory_s = 0.5;
};

class FrictionEstimator {
 public:
  // Setup: one observer per scheme (a scheme switch allocates nothing; none for the profile schemes without a
  // profile) and the phase candidates. Throws std::invalid_argument with what to fix.
  FrictionEstimator(const EstimatorConfig& config, Scheme scheme, const ProfileSet& profiles, double force_limit_n);

  // RT-safe. The sample at the end of an interval of dt_s over which w_n was applied. gap: the sample does not
  // follow the previous one, so it only primes. learn false (the presliding gate closed): the observer neither
  // learns nor forgets, and the next sample that may learn starts a fresh interval.
  void update(double x_m, double v_mps, double w_n, double dt_s, bool gap, bool learn) noexcept;

  // RT-safe. The observer in use (the scheme's, or the best phase candidate); nullptr for Scheme::none.
  const FrictionObserver* observer() const noexcept;
  // RT-safe. c^ of the observer in use, NaN for Scheme::none.
  double c_hat() const noexcept {
    const FrictionObserver* o = observer();
    return o ? o->c_hat() : std::numeric_limits<double>::quiet_NaN();
  }
  // RT-safe. Non-finite states of the observers in use that were reset to c^0, so far.
  std::uint64_t resets() const noexcept;
  Scheme scheme() const noexcept { return scheme_; }
  // Mean of f_s over the model profile, N (1 without a profile): converts c^ between the constant and profile
  // schemes.
  double mean_shape_n() const noexcept { return mean_shape_n_; }
  // The unit of the scheme's shape in newtons of the profile's mean: 1 for constant (shape 1), mean f_s otherwise.
  double shape_mean() const noexcept { return scheme_ == Scheme::constant ? 1.0 : mean_shape_n_; }
  // The profile's offset the phase tracker uses now, m (0 without tracking).
  double phase_offset_m() const noexcept {
    const FrictionObserver* o = observer();
    return o ? o->shape().offset_m() : 0.0;
  }

  // RT-safe. Driving (re)starts: every observer re-primes and keeps its c^, or restarts from c^0.
  void start(bool reset_to_initial) noexcept;
  // RT-safe. The next sample starts a fresh interval (a non-finite sample was refused).
  void break_interval() noexcept;
  // RT-safe. Switch scheme and observer gains, bumpless: the new scheme's observers start from the friction level
  // in newtons the old one had learnt.
  void retune(Scheme scheme, double k, double mu) noexcept;
  // RT-safe. Take another controller's c^ (a hot standby); the next update() re-primes. Ignores a non-finite c^.
  void adopt(double c_hat) noexcept;

 private:
  // One scheme's observers: the single one, and (profile schemes with phase tracking) its candidates.
  struct Track {
    std::optional<FrictionObserver> single;
    std::vector<FrictionObserver> candidates;
    std::vector<double> costs;
    std::size_t best = 0;
    FrictionObserver* in_use() noexcept { return candidates.empty() ? (single ? &*single : nullptr) : &candidates[best]; }
    const FrictionObserver* in_use() const noexcept {
      return candidates.empty() ? (single ? &*single : nullptr) : &candidates[best];
    }
  };
  static std::size_t index(Scheme s) noexcept { return static_cast<std::size_t>(s); }
  Track& track() noexcept { return tracks_[index(scheme_)]; }
  const Track& track() const noexcept { return tracks_[index(scheme_)]; }
  ObserverParams observer_params(Scheme scheme, const ProfileSet& profiles, double force_limit_n) const;
  // Updates the candidates of the scheme in use and picks the best. RT-safe.
  void track_phase(Track& t, double x_m, double v_mps, double w_n, double dt_s) noexcept;
  template <typename F>
  void for_each_observer(F f) noexcept {
    for (auto& t : tracks_) {
      if (t.single) f(*t.single);
      for (auto& o : t.candidates) f(o);
    }
  }

  EstimatorConfig config_;
  Scheme scheme_;
  Scheme configured_scheme_;  // the scheme c^0 is given in
  double mean_shape_n_ = 1.0;
  std::array<Track, 4> tracks_;  // by Scheme
};

// ---- 2. look up -----------------------------------------------------------------------------------------------

struct LookupConfig {
  // The compensation looks f_s up at x + v predict_s, where the force will act (delay + half a period), not where
  // the table was sampled. 0 = the paper's.
  double predict_s = 0.0;
  // At rest while the reference moves, the compensation takes the reference's direction, c^ sgn(x_d') f_s(x),
  // instead of sgn(0) = 0: an axis that stops where the reference reverses (the circle's quadrants) is pushed on
  // through its breakaway instead of waiting for the PD error to grow to it (the quadrant glitch). The observer
  // still learns from sgn(v). No effect on the square wave (x_d' = 0). false = the paper's.
  bool rest_follows_reference = false;
};

struct LookupPoint {
  double x_m;          // where the friction the record scores is looked up: the sample's position
  double x_ahead_m;    // where the compensation's is: x + v predict_s
  double direction;    // the velocity whose sign the friction takes, m/s
};

// RT-safe. v: the velocity as the observer sees it (0 within the deadband); v_ref: the reference's x_d'.
constexpr LookupPoint lookup(const LookupConfig& c, double x_m, double v_mps, double v_ref_mps) noexcept {
  const double direction = v_mps == 0.0 && c.rest_follows_reference ? v_ref_mps : v_mps;
  return LookupPoint{x_m, x_m + direction * c.predict_s, direction};
}

// ---- 3. compensate --------------------------------------------------------------------------------------------

struct CompensationConfig {
  // Learning f_s online (profile_learner.hpp): with learn_bins > 0 the compensation uses the learnt table wherever
  // its bin has a sample (the estimator's F^ elsewhere). learn_period_m: the pitch (0: the model profile's).
  int learn_bins = 0;
  double learn_period_m = 0.0;
  int learn_max_weight = 200;
};

struct Compensation {
  double friction_estimate_n = 0.0;  // the friction the command expects at the sample (what the report scores)
  double compensation_n = 0.0;       // what the command adds to the PD force
};

class Compensator {
 public:
  // Setup: sizes the learner. mass_kg and min_speed_mps are the learner's (the observer's mass, the deadband);
  // presliding: its bristle_m (fade_m and adapt_after_m act through the reversal tracker). Throws
  // std::invalid_argument.
  Compensator(const CompensationConfig& config, const PreslidingParams& presliding, const ProfileSet& profiles,
              double mass_kg, double min_speed_mps);

  // RT-safe. F^ for this sample: zero without an observer (Scheme::none). fade in [0, 1]: the reversal tracker's.
  Compensation compute(const FrictionEstimator& estimator, const LookupPoint& at, double v_mps, double w_n,
                       double dt_s, bool gap, double fade) noexcept;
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

// ---- 4. stand-still push --------------------------------------------------------------------------------------

struct StandstillConfig {
  // At rest (|v| within the deadband) and farther than tolerance_m from the setpoint (once within it, not again
  // until the setpoint moves or the error exceeds twice the tolerance), the compensation is the breakaway force
  // scale f_s(x) towards the setpoint, so the table breaks away and the PD loop can take the error to the
  // tolerance (with sgn(0) = 0 the paper's compensation vanishes at rest and the table sticks short). f_s is the
  // measured breakaway profile, so the scale is 1 for a measured profile. Below speed_mps (but moving) the
  // compensation is that breakaway force too, so the PD loop alone takes the last of the error (creeping,
  // friction is still near its breakaway level); 0 = only at rest. enabled = false: the paper's.
  // Presliding (docs/presliding.md): the velocity is zero for a sample or two at every reversal, where the
  // contact's friction is still swinging through zero, and a breakaway push there is a kick that drives a limit
  // cycle about the setpoint. wait_cycles: the push starts only once the table has been at rest this many
  // samples (0: at once, as before); ramp_cycles: it rises from the compensation the table rested with to the
  // breakaway force over this many samples, so the contact deflects elastically and the table creeps off where
  // it gives, instead of jumping (0: a step, as before).
  // A contact that yields elastically before it slides (presliding) is a spring under the push: a ramp to the
  // breakaway force throws the table through it, and a push that ends as soon as the table moves lets the spring
  // take it back (docs/presliding.md). elastic_m > 0, the contact's presliding travel (tribo calibrate breakaway
  // --steps): once begun at rest, the push stays in charge of the compensation through the dwell and integrates
  // the error, from the force the table rested with: at an error of elastic_m or more its force changes at the
  // ramp's rate (the breakaway force over ramp_cycles), nearer the setpoint in proportion, never past the breakaway
  // force (which grows while the table does not give, as the rigid push's does). Against a contact of stiffness k
  // the error falls as exp(-t / tau), tau = ramp time x elastic_m k / breakaway, slowly beside the contact's own
  // resonance, so the table moves quasi-statically: the spring neither throws it nor lets it slide. Within the
  // tolerance it holds the force (released, the spring would take the table off again). It hands back, as the
  // rigid push does, when the setpoint moves or the table slides: farther than elastic_m from where the push began,
  // or faster than kElasticSpeedShare x elastic_m per ramp time.
  // rest_speed_mps: below it the table counts as at rest (0: exactly 0, after the velocity deadband).
  bool enabled = false;
  double tolerance_m = 1e-6;
  double scale = 1.0;
  double speed_mps = 0.01;
  int wait_cycles = 0;
  int ramp_cycles = 0;
  double elastic_m = 0.0;
  double rest_speed_mps = 0.0;
  double period_s = 0.001;  // the sample period (the ramp's time)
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
    holding_ = false;
    settled_ = false;
    rest_cycles_ = 0;
    stuck_cycles_ = 0;
  }

 private:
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
  StandstillConfig config_;
  int stuck_cycles_ = 0;
  int rest_cycles_ = 0;   // consecutive samples at rest, off the setpoint
  double push_n_ = 0.0;   // the ramped push's magnitude so far (towards the setpoint), N
  bool settled_ = false;
  // The elastic push: in charge of the compensation; its force (signed), N; where it began, m.
  bool holding_ = false;
  double elastic_n_ = 0.0;
  double elastic_from_m_ = 0.0;
  double last_setpoint_m_ = 0.0;
};

// ---- 5. saturate and slew -------------------------------------------------------------------------------------

struct ShaperConfig {
  double force_limit_n = 400.0;
  double bumpless_step_n = 5.0;  // after start() or a retune the command slews at most this per cycle, N
  // The speed limit of a drive in torque mode (the envelope's trip stays behind it): above speed_limit_mps the
  // force along the motion tapers linearly to zero at max_speed_mps, so the law never pushes the axis into its
  // overspeed trip; a force against the motion (braking) is never cut. Infinite: no limit.
  double speed_limit_mps = std::numeric_limits<double>::infinity();
  double max_speed_mps = std::numeric_limits<double>::infinity();
};

struct Shaped {
  double command_n = 0.0;  // finite, |u| <= force_limit_n
  bool saturated = false;  // the force limit or the speed limit cut the law's value
  bool blending = false;   // slewing towards the law's value
  bool finite = true;      // false: the law's value was not finite; the command is the safe zero force
};

class CommandShaper {
 public:
  // Setup. Throws std::invalid_argument on a limit or step that is not positive and finite.
  explicit CommandShaper(const ShaperConfig& config);
  // RT-safe. The command for the law's force u_n at the measured speed v_mps.
  Shaped shape(double u_n, double v_mps) noexcept;
  // RT-safe. Slew from `from_n` (the force applied now) until the law's value is within one step.
  void blend_from(double from_n) noexcept {
    last_command_n_ = std::isfinite(from_n) ? from_n : 0.0;
    blending_ = true;
  }
  // RT-safe. Slew from the last command (a retune).
  void blend() noexcept { blending_ = true; }
  // RT-safe. The safe action was taken: the last command was zero.
  void safe() noexcept { last_command_n_ = 0.0; }
  double last_command_n() const noexcept { return last_command_n_; }
  const ShaperConfig& config() const noexcept { return config_; }

 private:
  ShaperConfig config_;
  double last_command_n_ = 0.0;
  bool blending_ = false;
};

}  // namespace tribo::control
