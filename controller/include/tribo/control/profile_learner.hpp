#pragma once
// Learning f_s without a scan (issue 8, item 5): a position-indexed table per direction, adapted while the table
// moves, like the repetitive control of the paper's reference [7]. Over each sample interval the friction the
// table met is measured from the data, F = w - m (v_k - v_{k-1}) / dt (w: the force applied over that interval),
// and the bin of the interval's mid-position, in the direction of motion, moves towards it:
//   n_b = min(n_b + 1, max_weight),   f_b += (sgn(v) F - f_b) / n_b
// an exact mean of the first samples, then an exponential memory of about max_weight samples per bin, so it
// follows a profile that changes. The table learns the friction at the speeds the strokes have (Stribeck and
// viscous terms included), not the breakaway force a scan measures: compare shapes, and levels separately.
#include <cstdint>
#include <vector>

#include "tribo/common/profile.hpp"

namespace tribo::control {

struct LearnerConfig {
  double period_m = 1.0;    // the screw pitch, m
  double origin_m = 0.0;
  int bins = 100;           // per period and direction
  double mass_kg = 1.0;
  int max_weight = 200;     // memory per bin, samples
  double min_speed_mps = 0.0;  // below this speed nothing is learnt
};

class ProfileLearner {
 public:
  // Setup: validates and sizes the table. Throws std::invalid_argument.
  explicit ProfileLearner(const LearnerConfig& config);

  // RT-safe. One sample at the end of an interval of dt_s with force w_n applied over it.
  void update(double x_m, double v_mps, double w_n, double dt_s) noexcept;
  // RT-safe. Forget the previous sample (after a gap); the table is kept.
  void break_interval() noexcept { primed_ = false; }
  // RT-safe. The learnt friction magnitude at x for motion in `direction`; false if that bin has no sample yet.
  bool at(double x_m, double direction, double& value_n) const noexcept;

  // Whether any bin of that direction has a sample. RT-safe.
  bool learnt(double direction) const noexcept;
  // Setup/non-RT: the table as a profile (bins without a sample take the mean of those with one; a direction not
  // travelled yet, the other's table). Throws std::logic_error before any sample.
  ProfileSet profile() const;
  const LearnerConfig& config() const noexcept { return config_; }

 private:
  std::size_t bin(double x_m) const noexcept;

  LearnerConfig config_;
  std::vector<double> value_[2];     // backward, forward
  std::vector<std::uint32_t> weight_[2];
  double x_prev_ = 0.0, v_prev_ = 0.0;
  bool primed_ = false;
};

}  // namespace tribo::control
