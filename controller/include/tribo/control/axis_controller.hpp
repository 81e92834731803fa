#pragma once
// One axis of the controller: PD (eq. (18)) + friction observer + compensation u = u_pd + F^, saturated.
// The whole cycle is step(): the stages of stages.hpp in their order; pure, allocation-free, no middleware. The
// session around it (axis_session.hpp) decides when it runs and reports it; the node and the twin only convert.
#include <cstdint>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"
#include "tribo/control/observer.hpp"
#include "tribo/control/pd.hpp"
#include "tribo/control/presliding.hpp"
#include "tribo/control/stages.hpp"

namespace tribo::control {

// A sample interval longer than this many periods is a gap: the observer only primes on the sample after it.
inline constexpr double kGapPeriods = 10.0;

struct AxisConfig {
  Scheme scheme = Scheme::position;
  PdGains gains;
  NotchConfig notch;        // on the PD's feedback force (a two-mass axis's mode; tribo tune sets it)
  double period_s = 0.001;  // rt.period_s: the nominal sample period; intervals outside (0, kGapPeriods
                            // periods] break the observer's pairing
  // |v| at or below this counts as rest for every stage (sgn(v) = 0): with a quantised encoder a table at rest
  // reads +-1 count per period now and then, and without it each such reading would kick a full friction force.
  // 0 = the paper's sgn.
  double velocity_deadband_mps = 0.0;
  // The stages, in the order step() runs them (stages.hpp). Every default is the paper's method.
  EstimatorConfig estimator;        // 1. the observer, its input w, projection, phase tracking
  LookupConfig lookup;              // 2. prediction, direction at rest
  CompensationConfig compensation;  // 3. the learnt table
  StandstillConfig standstill;      // 4. the breakaway push
  ShaperConfig output;              // 5. force limit, bumpless step
  // Presliding (presliding.hpp), through the travel since the last reversal: adapt_after_m gates stage 1,
  // fade_m and bristle_m shape stage 3. All 0: the paper's.
  PreslidingParams presliding;

  static param::Section<AxisConfig> param_specs() {
    using A = AxisConfig;
    return param::Section<A>{param::choice(&A::scheme, "scheme", "compensation scheme")}
        .with(&A::gains, PdGains::param_specs())
        .with(&A::notch, NotchConfig::param_specs())
        .with(&A::estimator, EstimatorConfig::param_specs())
        .with(&A::output, ShaperConfig::param_specs())
        .add(param::number(&A::velocity_deadband_mps, "velocity_deadband_mps", "m/s", 0.0, 10.0,
            "|v| at or below this is rest for the observer and the compensation (a quantised encoder's +-1 count "
            "at rest); 0 = the paper's sgn"))
        .with(&A::lookup, LookupConfig::param_specs())
        .with(&A::standstill, StandstillConfig::param_specs())
        .with(&A::compensation, CompensationConfig::param_specs())
        .with(&A::presliding, PreslidingParams::param_specs());
  }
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
  double pd_force_n = 0.0;          // -Kp (x - x_d) - Kd (v - x_d') (through the notch, if any) + m^ x_d''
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

// u = PD + compensation, through the stages of stages.hpp in their order.
class AxisController {
 public:
  // Setup: builds the stages (allocates the observers' profile copies) and validates. Throws
  // std::invalid_argument with what to fix.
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
  void adopt_c_hat(double c_hat) noexcept { estimator_.adopt(c_hat); }

  const AxisConfig& config() const noexcept { return config_; }
  Tuning tuning() const noexcept;
  // The active observer's c^, NaN for Scheme::none.
  double c_hat() const noexcept { return estimator_.c_hat(); }
  // The online learner's table (nullptr without learning).
  const ProfileLearner* learner() const noexcept { return compensator_.learner(); }
  // The profile's offset the phase tracker uses now, m (0 without tracking).
  double phase_offset_m() const noexcept { return estimator_.phase_offset_m(); }

 private:
  AxisConfig config_;
  FrictionEstimator estimator_;  // 1
  Compensator compensator_;      // 3
  StandstillPush standstill_;    // 4
  CommandShaper shaper_;         // 5
  NotchFilter notch_;            // the PD's feedback force
  ReversalTracker reversals_;
  std::uint64_t last_seq_ = 0;
  std::int64_t last_time_ns_ = 0;
  bool have_last_ = false;
};

}  // namespace tribo::control
