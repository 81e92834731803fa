#pragma once
// The pitch run (paper, section 2, Figures 2 and 3): the table driven at "constant voltage" in each direction,
// the velocity resampled from time to position, and the period of its position-dependent part estimated.
//
// A DC motor at constant voltage V gives the force k_t (V - k_e v) / R: a constant force less a damping term.
// The run commands u = direction (drive_n - damping_n_s_per_m |v|) (damping 0: a constant force), first waiting
// 50 ms at rest, then ramping from zero to find the breakaway at the start so that drive_n and damping can default from it, then records
// (t, x, v) until it has covered `distance_m` or reached a soft travel limit, and stops at zero force.
#include <cstdint>
#include <vector>

namespace tribo::calibrate {

struct PitchRunConfig {
  int direction = 1;                 // +1 forward, -1 backward
  double distance_m = 0.05;          // covered at constant voltage, m
  double drive_n = 0.0;              // 0: 1.5 x the breakaway found at the start
  double damping_n_s_per_m = -1.0;   // < 0: 0.5 x breakaway / target_speed; 0: constant force
  double target_speed_mps = 0.025;   // for the default damping
  double ramp_n_per_s = 200.0;       // the breakaway ramp at the start
  double force_limit_n = 300.0;
  double motion_threshold_m = 2e-6;
  double timeout_s = 20.0;
  double travel_min_m = -1e3;
  double travel_max_m = 1e3;
  std::size_t max_samples = 200000;  // reserved at setup
};

struct PitchSample {
  double t_s, x_m, v_mps, force_n;
  // The run was disturbed over the interval that ends here: a gap in the sample times (the plant, or the host,
  // stalled) or a force applied other than the one commanded (a command late or lost, the plant's watchdog). The
  // analysis leaves out what follows until the table has recovered its constant-voltage speed.
  bool disturbed = false;
};

class PitchRun {
 public:
  explicit PitchRun(const PitchRunConfig& config);  // Setup: validates, reserves. Throws std::invalid_argument.
  // RT-safe: one plant sample in, the force to command out.
  double step(double t_s, double position_m, double velocity_mps, double applied_force_n) noexcept;
  void abort(const char* reason) noexcept;
  bool finished() const noexcept { return phase_ == Phase::done || phase_ == Phase::failed; }
  bool failed() const noexcept { return phase_ == Phase::failed; }
  const char* failure() const noexcept { return failure_; }
  double progress() const noexcept;
  double breakaway_n() const noexcept { return breakaway_n_; }
  double drive_n() const noexcept { return drive_n_; }
  double damping() const noexcept { return damping_; }
  // The constant-voltage stretch (after the breakaway ramp). Read after finished().
  const std::vector<PitchSample>& samples() const noexcept { return samples_; }

 private:
  enum class Phase { settle, ramp, drive, done, failed };
  PitchRunConfig config_;
  Phase phase_ = Phase::settle;
  const char* failure_ = "";
  bool have_t0_ = false;
  double t0_ = 0.0, x0_ = 0.0, settle_since_ = 0.0, ramp_t0_ = 0.0, breakaway_n_ = 0.0, drive_n_ = 0.0, damping_ = 0.0;
  double last_t_ = 0.0, last_command_n_ = 0.0, period_s_ = 0.0;  // the previous sample's, the shortest interval
  std::vector<PitchSample> samples_;
};

// The period of the position-dependent part of v(x) in one or more runs: each run's moving stretch (after
// `skip_m`, so the acceleration is left out) resampled onto a grid of `grid_m` in position, detrended, then its
// autocorrelation; the period is fitted through the autocorrelation's peaks near multiples of the first one.
// After a disturbed sample the run is left out for five of its time constants (the time the start took to reach
// 63 % of the run's median speed), the autocorrelation taken over the pairs both kept.
struct PitchEstimate {
  double period_m = 0.0;        // the estimate
  double stderr_m = 0.0;        // standard error of the fit through the peaks (0 with one peak)
  double peak_correlation = 0.0;  // the autocorrelation at the first peak: 1 = perfectly periodic, ~0 = none
  int peaks = 0;
  double length_m = 0.0;        // position span analysed
  int disturbances = 0;         // disturbances (runs of disturbed samples; each leaves out a stretch)
  double left_out_m = 0.0;      // the part of length_m left out after them
};
constexpr double kMinPeakCorrelation = 0.3;
// Setup/non-RT. Throws std::invalid_argument when the record is too short (less than three periods of
// `max_period_m`) or has no periodic part (first peak below kMinPeakCorrelation).
PitchEstimate estimate_pitch(const std::vector<PitchSample>& run, double grid_m, double skip_m, double max_period_m);

// v(x) of a run on a uniform grid (what the estimate analyses), NaN where a disturbance left it out. Setup/non-RT.
std::vector<std::pair<double, double>> velocity_by_position(const std::vector<PitchSample>& run, double grid_m,
                                                            double skip_m);
// The time after a disturbed sample that the analysis leaves out, s (see estimate_pitch). Setup/non-RT.
double recovery_time_s(const std::vector<PitchSample>& run);

}  // namespace tribo::calibrate
