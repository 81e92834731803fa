#pragma once
// One axis of the controller: PD (eq. (18)) + friction observer + compensation u = u_pd + F^, saturated.
// The whole cycle is step(): pure, allocation-free, no middleware. The node around it only converts.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "tribo/common/profile.hpp"
#include "tribo/control/observer.hpp"
#include "tribo/control/pd.hpp"
#include "tribo/control/presliding.hpp"
#include "tribo/control/profile_learner.hpp"
#include "tribo/control/trajectory.hpp"

namespace tribo::control {

struct AxisConfig {
  Scheme scheme = Scheme::position;
  PdGains gains;
  ObserverParams observer;
  double force_limit_n = 400.0;
  // The observers' c^ is projected onto [0, c_hat_max] (observer.hpp). For the profile schemes c^ is the ratio of
  // the friction to the model profile f_s(x), so the bound is dimensionless; the constant scheme's c^ is a force,
  // bounded by c_hat_max times the profile's mean (or by force_limit_n without a profile: friction the motor could
  // not overcome is not a plausible estimate).
  double c_hat_max = 4.0;
  double period_s = 0.001;  // nominal sample period; intervals outside (0, 10 periods] break the observer's pairing
  double bumpless_step_n = 5.0;  // after start() or a change of tuning the command slews at most this per cycle, N
  // |v| at or below this counts as rest for the observer and the compensation (sgn(v) = 0): with a quantised
  // encoder a table at rest reads +-1 count per period now and then, and without it each such reading would kick
  // a full friction force. 0 = the paper's sgn.
  double velocity_deadband_mps = 0.0;
  // At rest (|v| within the deadband) while the reference moves, the compensation takes the reference's
  // direction, c^ sgn(x_d') f_s(x), instead of sgn(0) = 0: an axis that stops where the reference reverses (the
  // circle's quadrants) is pushed on through its breakaway instead of waiting for the PD error to grow to it (the
  // quadrant glitch). The observer still learns from sgn(v). No effect on the square wave (x_d' = 0). false = the
  // paper's.
  bool rest_follows_reference = false;
  // Beyond the paper (issue 8); the defaults are the paper's method.
  // The observer's input w: the force the plant reports applied over the sample's interval (true), or the
  // controller's own previous command (false: what the paper's simulation uses, right only without delay).
  bool observer_input_applied = true;
  // The compensation looks up f_s at x + v predict_s, where the force will act (delay + half a period), not
  // where the table was sampled. 0 = the paper's.
  double predict_s = 0.0;
  // At rest (|v| within the deadband) and farther than standstill_tolerance_m from the setpoint (once within it,
  // not again until the setpoint moves or the error exceeds twice the tolerance), add the
  // breakaway force standstill_scale f_s(x) towards the setpoint, so the table breaks away and the
  // PD loop can take the error to the tolerance (with sgn(0) = 0 the paper's compensation vanishes at rest and
  // the table sticks short). f_s is the measured breakaway profile, so the scale is 1 for a measured profile.
  // Below standstill_speed_mps (but moving) the compensation is that breakaway force too, so the PD loop alone
  // takes the last of the error (creeping, friction is still near its breakaway level); 0 = only at rest.
  bool standstill_breakaway = false;
  double standstill_tolerance_m = 1e-6;
  double standstill_scale = 1.0;
  double standstill_speed_mps = 0.0;
  // Phase tracking (Phillips and Ballou's problem: the profile's phase relative to the table shifts). With
  // phase_candidates = K > 0 the profile schemes run K observers on the profile moved by (j - K/2) period / K
  // each, score each by its friction residual (exponentially weighted over phase_memory_s of motion) and use
  // the best; 0 = off (the paper's).
  int phase_candidates = 0;
  double phase_memory_s = 0.5;
  // Learning f_s online (profile_learner.hpp): with learn_bins > 0 the compensation uses the learnt table
  // wherever its bin has a sample (the scheme's observer elsewhere and for c^). learn_period_m: the pitch.
  int learn_bins = 0;
  double learn_period_m = 0.0;
  int learn_max_weight = 200;
  // Presliding (presliding.hpp): the compensation fades in over presliding.fade_m after a reversal, and the
  // observer learns only presliding.adapt_after_m past one. Both 0: the paper's.
  PreslidingParams presliding;
};

// What can change while the controller runs (a ControllerConfig request), applied at a cycle boundary.
struct Tuning {
  Scheme scheme = Scheme::position;
  PdGains gains;
  double k = 1.0;   // eq. (7)
  double mu = 2.0;  // eq. (7)
};

struct CycleInput {
  std::uint64_t seq = 0;           // plant sample sequence number
  std::int64_t sample_time_ns = 0; // plant sample time, ns
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;    // force applied over the interval that ends at this sample
  double setpoint_m = 0.0;
  double setpoint_velocity_mps = 0.0;       // x_d' (trajectory.hpp); 0 for the paper's square wave
  double setpoint_acceleration_mps2 = 0.0;  // x_d'': the feedforward m^ x_d'' goes into the PD force
};

struct CycleOutput {
  double command_n = 0.0;          // what goes to the motor: finite and |u| <= force_limit_n, always
  double pd_force_n = 0.0;          // -Kp (x - x_d) - Kd (v - x_d') + m^ x_d''
  double friction_estimate_n = 0.0;  // the friction the command expects at the sample (what the report scores):
                                     // F^ = c^ sgn(v) f_s(x), or the breakaway push at rest
  double compensation_n = 0.0;       // what the command adds to the PD force: F^ at the predicted position, or
                                     // the breakaway push at rest (the paper's: F^)
  double c_hat = 0.0;              // NaN for Scheme::none
  bool saturated = false;
  bool input_valid = false;        // false: non-finite input, the safe action (zero force) was taken
  bool gap = false;                // the sample did not follow the previous one; the observer re-primed
  bool blending = false;           // command_n is slewing towards the law's value (bumpless transfer)
  bool observer_reset = false;     // an observer's state was not finite: it was reset to c^0 (the caller faults)
};

class AxisController {
 public:
  // Setup: builds the observer for the scheme (allocates the profile copy) and validates. Throws.
  AxisController(const AxisConfig& config, const ProfileSet& model_profile);

  // RT-safe: no allocation, no locks, no syscalls, no exceptions.
  CycleOutput step(const CycleInput& in) noexcept;

  // RT-safe. Driving starts (again) with the next step(): the observer re-primes and keeps its c^
  // (reset_observer = false) or restarts from c^0, and the command slews from the force the plant applies now.
  void start(bool reset_observer, double applied_force_n = 0.0) noexcept;
  // Setup or non-RT: checks a tuning; returns an empty string or what is wrong with it.
  static const char* check(const Tuning& tuning, bool have_profile) noexcept;
  // RT-safe. Switches scheme and gains at this cycle boundary, bumpless: the new observer starts from the old
  // one's friction level and the command slews from its last value. The tuning must have passed check().
  void retune(const Tuning& tuning) noexcept;

  // RT-safe. A hot standby takes the active controller's c^ (from its status) instead of learning its own; the
  // next step() after the last adopt() re-primes and learns from there.
  void adopt_c_hat(double c_hat) noexcept {
    if (!std::isfinite(c_hat)) return;
    if (FrictionObserver* o = observer()) o->reset(c_hat);
    for (auto& o : banks_[static_cast<std::size_t>(config_.scheme)]) o.reset(c_hat);
  }

  const AxisConfig& config() const noexcept { return config_; }
  Tuning tuning() const noexcept;
  // The active observer's c^, NaN for Scheme::none.
  double c_hat() const noexcept {
    const FrictionObserver* o = const_cast<AxisController*>(this)->observer();
    return o ? o->c_hat() : std::numeric_limits<double>::quiet_NaN();
  }
  // The online learner's table (nullptr without learning).
  const ProfileLearner* learner() const noexcept { return learner_ ? &*learner_ : nullptr; }
  // The profile's offset the phase tracker uses now, m (0 without tracking).
  double phase_offset_m() const noexcept {
    const FrictionObserver* o = const_cast<AxisController*>(this)->observer();
    return o ? o->shape().offset_m() : 0.0;
  }

 private:
  static FrictionShape shape_for(Scheme scheme, const ProfileSet& profiles);
  ObserverParams observer_params(Scheme scheme, const ProfileSet& profiles) const;
  // Resets so far of the observers step() updates: the scheme's, or its phase candidates. RT-safe.
  std::uint64_t observer_resets() noexcept {
    const auto i = static_cast<std::size_t>(config_.scheme);
    std::uint64_t n = observers_[i] ? observers_[i]->resets() : 0;
    for (const auto& o : banks_[i]) n += o.resets();
    return n;
  }
  double breakaway_n(const FrictionObserver& obs, double x_m, double direction) const noexcept;
  // The observer in use: the scheme's, or the best of its phase candidates. RT-safe.
  FrictionObserver* observer() noexcept {
    const auto i = static_cast<std::size_t>(config_.scheme);
    if (!banks_[i].empty()) return &banks_[i][best_[i]];
    return observers_[i] ? &*observers_[i] : nullptr;
  }
  // Applies f to every observer, the phase candidates included. RT-safe.
  template <typename F>
  void for_each_observer(F f) noexcept {
    for (auto& o : observers_) {
      if (o) f(*o);
    }
    for (auto& bank : banks_) {
      for (auto& o : bank) f(o);
    }
  }
  // Updates the phase candidates of the scheme in use and picks the best. RT-safe.
  void track_phase(double x_m, double v_mps, double w_n, double dt_s) noexcept;

  AxisConfig config_;
  // One observer per scheme, built at setup (a scheme switch allocates nothing); empty for none, and for the
  // profile schemes when there is no profile.
  std::array<std::optional<FrictionObserver>, 4> observers_;
  // Phase candidates per profile scheme (empty without tracking), their costs and the best one.
  std::array<std::vector<FrictionObserver>, 4> banks_;
  std::array<std::vector<double>, 4> costs_;
  std::array<std::size_t, 4> best_{};
  std::optional<ProfileLearner> learner_;
  ReversalTracker reversals_;
  Bristle bristle_;
  double bristle_x_m_ = 0.0;  // the position the bristle last moved from
  bool bristle_primed_ = false;
  // Standstill: cycles the push has been applied without motion, and how it then grows.
  static constexpr int kStuckCycles = 20;
  static constexpr double kStuckGrowth = 0.002;
  static constexpr double kStuckMaxGrowth = 1.5;
  int stuck_cycles_ = 0;
  bool settled_ = false;
  double last_setpoint_m_ = 0.0;
  double mean_shape_n_ = 1.0;  // mean of f_s over the profile: converts c^ between the constant and profile schemes
  std::uint64_t last_seq_ = 0;
  std::int64_t last_time_ns_ = 0;
  bool have_last_ = false;
  double last_command_n_ = 0.0;
  bool blending_ = false;
};

}  // namespace tribo::control
