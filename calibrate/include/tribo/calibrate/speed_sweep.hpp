#pragma once
// The speed sweep (issue 27; feed-drive identification, Erkorkmaz and Altintas 2001): the table driven at constant
// speeds in both directions over one position window, the mean force there at each speed, and from those the
// friction map's speed curve (speed_curve_fit.hpp).
//
// The sweep's own position loop tracks a trapezoidal move (acceleration accel_mps2, then the run's speed) with a PID
// whose three closed-loop poles sit at -omega, omega = 2 pi bandwidth_hz, on the mass the controller assumes:
// kp = 3 m omega^2, kd = 3 m omega, ki = m omega^3, plus the move's m a as feedforward. At constant speed the
// integral supplies the friction, so the force's work over the window's positions (each sample's force times the
// distance the table covered over its period, under a taper over a quarter of the window at each end) is the
// friction's, less the change of kinetic energy the taper weighs (speeds from the slopes of the positions): the
// mean friction over the window's positions is that over its tapered length (speed_sweep.cpp, add_distance). Every
// move spans the same region: the window and, on each side, room to reach the fastest speed and settle (v_max^2 /
// 2a + 3 v_max / omega), so every run's mean covers the same positions and the runs differ by speed alone. First
// a positioning move to the region's start; then, per speed from the slowest, forward across it and back.
//
// Where the friction falls with speed faster than the loop can damp (a light table well inside its Stribeck dip),
// the table sticks and slips instead of sliding steadily: such a run is kept in the record but marked unsteady (in
// the window the table came within a quarter of the run's speed to a stop, or its mean speed is 10 % off the run's)
// and left out of the fit. A profile's steps (the paper's: 30-80 N from one 10 mm segment to the next) make the
// speed ripple without stopping the table: that run is steady.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "tribo/calibrate/speed_curve_fit.hpp"
#include "tribo/common/friction_map.hpp"
#include "tribo/common/profile.hpp"

namespace tribo::calibrate {

struct SpeedSweepConfig {
  std::vector<double> speeds_mps;  // > 0, ascending; each run forward and back
  double window_start_m = 0.0;     // the window the mean force is taken over
  double window_end_m = 0.02;
  double accel_mps2 = 0.5;
  double mass_kg = 1.0;
  double bandwidth_hz = 16.0;
  double force_limit_n = 300.0;
  double travel_min_m = -1e3;      // the region must lie inside
  double travel_max_m = 1e3;
  double settle_s = 0.2;           // held at each move's end
  double positioning_speed_mps = 0.01;
  std::size_t max_samples = 2'000'000;  // reserved at setup (the record of every run)
};

struct SpeedRunResult {
  int direction = 1;
  double target_mps = 0.0;
  double speed_mps = 0.0;    // mean |v| in the window
  double force_n = 0.0;      // mean friction over the window's positions (tapered; speed_sweep.cpp), N
  double speed_cv = 0.0;     // standard deviation of |v| over its mean
  double slowest_mps = 0.0;  // the lowest |v| in the window
  std::size_t samples = 0;
  bool steady = false;       // never near a stop, mean speed within 10 %, 20 samples or more: used by the fit
  std::size_t first_sample = 0, end_sample = 0;  // the run's move and settle in samples(): [first, end)
};

struct SweepSample {
  double t_s, x_m, v_mps, force_n, reference_m;
};

class SpeedSweep {
 public:
  // Setup: validates (speeds, window inside the travel with its margins, positive gains) and reserves. Throws
  // std::invalid_argument saying what to fix. start_m: where the table is.
  SpeedSweep(const SpeedSweepConfig& config, double start_m);

  // RT-safe: one plant sample in, the force to command out.
  double step(double t_s, double position_m, double velocity_mps, double applied_force_n) noexcept;
  void abort(const char* reason) noexcept;
  bool finished() const noexcept { return phase_ == Phase::done || phase_ == Phase::failed; }
  bool failed() const noexcept { return phase_ == Phase::failed; }
  const char* failure() const noexcept { return failure_; }
  double progress() const noexcept;

  // Read after finished(): each run's means (two per speed), and every sample.
  const std::vector<SpeedRunResult>& runs() const noexcept { return runs_; }
  const std::vector<SweepSample>& samples() const noexcept { return samples_; }
  double region_start_m() const noexcept { return region_lo_; }
  double region_end_m() const noexcept { return region_hi_; }
  const SpeedSweepConfig& config() const noexcept { return config_; }

 private:
  enum class Phase { run, done, failed };
  // The move in progress: from a to b at speed v (its trapezoid), then held for settle_s.
  struct Move {
    double a_m = 0.0, b_m = 0.0, v_mps = 0.0;
    int run = -1;  // index into runs_, -1 for the positioning move
  };
  void start_move(std::size_t index, double t_s) noexcept;
  // The reference at time tau into the move: position, velocity, acceleration. RT-safe.
  void reference(double tau, double& x, double& v, double& a) const noexcept;
  void close_window() noexcept;
  void add_distance(std::size_t k) noexcept;
  double speed_at(std::size_t k, double fallback_mps) const noexcept;
  static constexpr std::size_t kSlopeHalfWidth = 7;  // samples each side of a sample (its speed)

  SpeedSweepConfig config_;
  double kp_ = 0.0, kd_ = 0.0, ki_ = 0.0;
  double region_lo_ = 0.0, region_hi_ = 0.0;
  std::vector<Move> moves_;
  std::vector<SpeedRunResult> runs_;
  std::vector<SweepSample> samples_;
  Phase phase_ = Phase::run;
  const char* failure_ = "";
  std::size_t move_ = 0;
  bool started_ = false;
  double move_t0_ = 0.0, move_len_s_ = 0.0, integral_ = 0.0, last_t_ = 0.0;
  // The window of the run in progress: sums over its samples (speed), and over the samples whose path reaches
  // into it (friction: weighed by distance, add_distance; without the record by the part of their step inside).
  double w_n_ = 0.0, w_v_ = 0.0, w_v2_ = 0.0, w_t0_ = 0.0, w_t1_ = 0.0, w_v0_ = 0.0, w_v1_ = 0.0;
  double w_min_ = 0.0, w_force_ = 0.0, w_weight_ = 0.0, w_time_ = 0.0;
  double w_work_ = 0.0, w_distance_ = 0.0, w_energy_ = 0.0;
  std::size_t w_k0_ = 0, w_k1_ = 0;  // the first and last sample whose path reaches into the window, in samples_
  std::size_t w_done_ = 0;           // the last of them in the distance-weighted sums
  std::size_t w_speed_k_ = SIZE_MAX;  // the sample whose slope w_speed_ is (add_distance's last)
  double w_speed_ = 0.0;
  bool w_recorded_ = false;          // every sample of the window is in samples_
  bool in_window_ = false, on_path_ = false;
  double x_last_ = 0.0;              // the sample before's position
};

// The contact's presliding distance d = F / sigma0 read at a run's reversal (calibrate/src/contact_distance.cpp).
// A run starts where the one before stopped the other way, its contact loaded that way; from any such state
// LuGre's contact loads along F(s) = F_run - (F_run - F_0) exp(-s / d) over the displacement s from the run's start
// (z' = v (1 - sigma0 z / F) at a speed far below the Stribeck speed), F_0 the force held before it, F_run the run's
// friction. A first reading is the displacement at which the force has covered 1 - 1/e of that swing; a rigid
// contact swings before the table moves (d about 0, an encoder count or two), and one under what the reversals
// resolve keeps it. Otherwise that contact, z' = v - sigma0 |v| z / g(x), is run along the table's own path from
// the held force, g the run's friction over the profile's shape where the table is (a ballscrew's +-15 % over a lead
// moves the level a millimetre contact loads towards: the first reading alone was up to 20 % short), and sigma0
// fitted to the force over five of its distances. NaN for a run without a swing of a fifth of its friction, or one
// the force does not cross before the run's end. Setup/non-RT.
double reversal_distance_m(const SpeedSweep& sweep, std::size_t run, const ProfileSet* profile = nullptr);
// The median of reversal_distance_m over the runs at the slowest speed (both directions), scaled from the run's
// friction to the level F_level the distance is quoted at (d = F_level / sigma0); NaN if none reads.
double contact_distance_m(const SpeedSweep& sweep, double level_n, const ProfileSet* profile = nullptr);

// The shortest distance the reversals resolve: ten periods at the slowest run's speed (20 um at 2 mm/s and 1 kHz).
// A contact stiffer than that reads as rigid here; the staircase (`tribo calibrate breakaway --steps`) reads it.
double reversal_resolution_m(const SpeedSweep& sweep, double period_s);

// The profile the slowest runs slid over, from scratch: each direction's friction at `segments` segments of one
// period from `origin_m`, folded over the periods the window spans, and taken back to its level at rest through the
// map's curve, f_s = (F - b v) / s(v), at the run's speed. A slide at a steady speed, far past its reversal, reads
// the friction where the table is (the paper's Figure 2 and 3 runs; the breakaway scan reads it at rest), through
// the contact's bristle: with its presliding distance contact_m (at the level contact_level_n; 0: the profile's
// mean), the segments are taken back through the bristle's lag at the runs' speed (a millimetre contact smooths a
// 5 mm lead's 4th harmonic to a sixth; calibrate/src/contact.cpp). Throws std::invalid_argument for a window
// shorter than one period or a segment no run crossed. Setup/non-RT.
ProfileSet profile_from_runs(const SpeedSweep& sweep, double period_m, double origin_m, int segments,
                             const SpeedCurve& forward, const SpeedCurve& backward, double contact_m = 0.0,
                             double contact_level_n = 0.0);
// profile_from_runs over `runs` through a contact of distance contact_m (0: rigid), then once more through the
// distance the reversals of `reversals` read over the profile so found, where it resolves (resolution_m): a
// ballscrew's lead ripples the reversals of a millimetre contact. Setup/non-RT.
ProfileSet profile_through_contact(const SpeedSweep& runs, const SpeedSweep& reversals, double period_m,
                                   double origin_m, int segments, const SpeedCurve& forward,
                                   const SpeedCurve& backward, double contact_m, double contact_level_n,
                                   double resolution_m);

// The friction the runs of one direction that did not slide steadily read while they slid, by speed: each sample
// inside the window that moved the run's way over the periods on both sides gives u - m x'' (the mean force over
// those two periods less the mass times the positions' second difference) at the positions' speed, over the
// profile's relative level there (nullptr: flat); the medians of its speed bins (a ratio of 1.25, 5 samples at
// least), in N at the profile's level over the window. A light table sticks and slips through a steep dip (a 1 kHz
// loop's damping on 1 kg is bounded near m / T, and the paper's 35 % dip over 7.5 mm/s needs 2 000 N s/m): its
// slips still cross the dip, decelerating over several periods. Setup/non-RT.
std::vector<SpeedPoint> slip_points(const SpeedSweep& sweep, int direction, const FrictionProfile* profile);
// One direction's speed curve from a sweep: its steady runs' fit (fit_speed_curve), anchored to the profile's level
// over the window (nullptr: their own level); where that puts v_s on its search's lower edge (the dip lies below
// every steady run) and the runs below stuck and slipped, v_s is fitted to their slip_points below the slowest
// steady run, r, b and F0 kept (slip_points in the fit says how many bins). Throws as fit_speed_curve does.
// Setup/non-RT.
SpeedCurveFit fit_sweep_runs(const SpeedSweep& sweep, int direction, const FrictionProfile* profile);

// n speeds log-spaced from lo to hi (both included): a sweep's runs. Setup/non-RT.
std::vector<double> log_spaced_speeds(double lo_mps, double hi_mps, int n);

// The window's taper: a run's mean weighs the positions of [a, b] by 1 but over kWindowTaper of its length at each
// end, where the weight falls linearly to 0 at the window's end (speed_sweep.cpp, add_distance). RT-safe.
inline constexpr double kWindowTaper = 0.25;
double window_taper(double x_m, double a_m, double b_m);
// The mean of a profile over [a, b] under that taper (1000 points): the level a sweep's window averages, the F0 its
// fit is anchored to (speed_curve_fit.hpp). Setup/non-RT.
double window_mean_n(const FrictionProfile& profile, double a_m, double b_m);

}  // namespace tribo::calibrate
