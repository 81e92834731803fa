#pragma once
// One axis of the controller: PD (eq. (18)) + friction observer + compensation u = u_pd + F^, saturated.
// The whole cycle is step(): pure, allocation-free, no middleware. The node around it only converts.
#include <cstdint>
#include <optional>

#include "tribo/common/profile.hpp"
#include "tribo/control/observer.hpp"
#include "tribo/control/pd.hpp"

namespace tribo::control {

struct AxisConfig {
  Scheme scheme = Scheme::position;
  PdGains gains;
  ObserverParams observer;
  double force_limit_n = 400.0;
  double period_s = 0.001;  // nominal sample period; intervals outside (0, 10 periods] break the observer's pairing
};

struct CycleInput {
  std::uint64_t seq = 0;           // plant sample sequence number
  std::int64_t sample_time_ns = 0; // plant sample time, ns
  double position_m = 0.0;
  double velocity_mps = 0.0;
  double applied_force_n = 0.0;    // force applied over the interval that ends at this sample
  double setpoint_m = 0.0;
};

struct CycleOutput {
  double command_n = 0.0;          // what goes to the motor: finite and |u| <= force_limit_n, always
  double pd_force_n = 0.0;
  double friction_estimate_n = 0.0;
  double c_hat = 0.0;              // NaN for Scheme::none
  bool saturated = false;
  bool input_valid = false;        // false: non-finite input, the safe action (zero force) was taken
  bool gap = false;                // the sample did not follow the previous one; the observer re-primed
};

class AxisController {
 public:
  // Setup: builds the observer for the scheme (allocates the profile copy) and validates. Throws.
  AxisController(const AxisConfig& config, const ProfileSet& model_profile);

  // RT-safe: no allocation, no locks, no syscalls, no exceptions.
  CycleOutput step(const CycleInput& in) noexcept;

  const AxisConfig& config() const noexcept { return config_; }

 private:
  static FrictionShape shape_for(Scheme scheme, const ProfileSet& profiles);

  AxisConfig config_;
  std::optional<FrictionObserver> observer_;  // empty for Scheme::none
  std::uint64_t last_seq_ = 0;
  std::int64_t last_time_ns_ = 0;
  bool have_last_ = false;
};

}  // namespace tribo::control
