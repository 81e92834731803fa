#pragma once
// Identifying the axis (issue 28, item 2): a periodic excitation added to the command in closed loop, the frequency
// response measured from it, and the axis model (tuning.hpp) fitted to that response.
//
// The excitation is a multisine: `count` lines at whole multiples of 1 / (N T), log-spaced from lo_hz to hi_hz,
// with Schroeder's phases (a low crest factor: the peak stays near the RMS), scaled to a peak force. Over whole
// periods of it the response of a linear axis is periodic too, so each excited line's DFT, averaged over the
// periods, measures the axis there while what is not periodic in that period (the encoder's quantisation, noise)
// averages out and a constant friction along a constant-speed run reaches DC only. Friction's position ripple is a
// disturbance at the speed over the lead and its harmonics (whole hertz at 20 mm/s on a 5 mm lead: it does not
// average out) and, below about 10 Hz, a spring of dF/dx in the loop: the tool's lines start at 10 Hz
// (docs/tuning.md). The position is taken through its differences
// (the run's constant speed then only reaches DC); the response is G = Y / U at each line, with U the command the
// axis was given (the loop's and the excitation's), as the sampled plant sees it: y_k over u_k.
//
// The fit: the model's sampled response (sampled_plant_response) against the measured one, least squares on
// log(G_model / G_measured) (the log of the magnitude ratio and the phase difference, at every line), Levenberg-
// Marquardt over the total moving mass, the motor side's share of it, the axial mode's frequency and damping ratio,
// the viscous friction and the delay (below a period); rigid axes over the mass, the viscous friction and the
// delay. Its start: the mass from the lowest lines' mass line, the mode from the response's peak over that line and
// the antiresonance below it. The standard errors come from the fit's Jacobian and residual.
// Setup only (pure functions, may allocate), but for what is marked RT-safe.
#include <complex>
#include <vector>

#include "tribo/calibrate/tuning.hpp"
#include "tribo/common/plant_interface.hpp"

namespace tribo::calibrate {

class Multisine {
 public:
  // Throws std::invalid_argument for a period below 8 samples, a band outside (0, Nyquist) or no line in it.
  Multisine(int period_samples, double period_s, double lo_hz, double hi_hz, int count, double peak_n);
  // RT-safe: the force at sample n (any n; periodic in period_samples).
  double at(long n) const noexcept;
  int period_samples() const noexcept { return period_; }
  const std::vector<int>& lines() const noexcept { return lines_; }  // k: f = k / (N T)
  double line_hz(std::size_t i) const noexcept { return lines_[i] / (period_ * period_s_); }

 private:
  int period_;
  double period_s_;
  std::vector<int> lines_;
  std::vector<double> phases_;
  std::vector<double> cosines_;  // one period of the signal, precomputed
};

struct FrfPoint {
  double hz = 0.0;
  std::complex<double> g;  // y / u, m/N
  double spread = 0.0;     // the relative spread of the periods' estimates at this line (noise, nonlinearity)
};

// u and y: the command and the encoder's position of each sample, from the first sample of a period of the
// excitation; the first `skip_periods` (the transient) are left out, and each period p with kept[p] == 0 (where kept
// has one: averaged_periods()). Throws std::invalid_argument with fewer than two periods left.
std::vector<FrfPoint> measure_response(const Multisine& excitation, const std::vector<double>& u,
                                       const std::vector<double>& y, int skip_periods,
                                       const std::vector<char>& kept = {});
// Which periods to average, from each period's disturbance (IdentifyRun::disturbance(): ticks the plant skipped or
// commands it missed in it): after the first skip_periods, the undisturbed ones if there are two or more, else the
// two least disturbed and every one no more disturbed than the second of them.
std::vector<char> averaged_periods(const std::vector<int>& disturbance, int skip_periods);

struct AxisFit {
  AxisModel model;              // the axis fitted (the period and the encoder flags as given)
  double moving_mass_se_kg = 0.0;
  double resonance_hz = 0.0, resonance_se_hz = 0.0;  // 0 for a rigid fit
  double damping_ratio = 0.0;
  double delay_se_s = 0.0;
  double rms_db = 0.0;          // the fit's residual: RMS of the magnitude's log ratio, dB
  double rms_deg = 0.0;         // and of the phase difference
  int iterations = 0;
};

// given: the period, the delay's upper bound (below one period), the encoder side and resolution; two_mass: fit the
// two-mass model (else rigid). Throws std::invalid_argument for fewer lines than parameters.
AxisFit fit_axis(const std::vector<FrfPoint>& response, const AxisModel& given, bool two_mass);

// The identification run (`tribo calibrate identify`): the table accelerated to a constant speed, and over
// `periods` whole periods of the multisine at that speed the excitation added to a PD's command (the controller's
// gains, the run's speed as the velocity reference), every sample's command and position recorded; then it
// decelerates to rest. The constant speed keeps friction on one side (a constant force and its position ripple,
// which the averaging removes); the first period is the transient. RT-safe step(); run by calibrate::run_scan.
struct IdentifyConfig {
  double speed_mps = 0.05;
  double accel_mps2 = 0.5;
  int periods = 7;                 // of the excitation at speed, the first left out
  double kp_n_per_m = 0.0, kd_n_s_per_m = 0.0;
  double force_limit_n = 300.0;
  double travel_min_m = -1e3, travel_max_m = 1e3;  // the run must lie inside
};

class IdentifyRun {
 public:
  // Setup: validates (gains, speed, the run's length within the travel from start_m, forward or, where there is no
  // room, backward) and reserves. Throws std::invalid_argument saying what to fix.
  IdentifyRun(const IdentifyConfig& config, const Multisine& excitation, double period_s, double start_m);

  // RT-safe: the whole sample, before its step: each tick the plant's clock jumped (skipped ticks: its sample time
  // past the period by half of one or more, or its sequence number past the next one) and each command it missed
  // (commands_missed) disturbs the period of the excitation it falls in: its sampled response is not the axis's.
  void observe(const PlantReading& sample) noexcept;
  // RT-safe: one plant sample in, the force to command out.
  double step(double t_s, double position_m, double velocity_mps, double applied_force_n) noexcept;
  void abort(const char* reason) noexcept;
  bool finished() const noexcept { return done_ || failed_; }
  bool failed() const noexcept { return failed_; }
  const char* failure() const noexcept { return failure_; }
  double progress() const noexcept;
  int direction() const noexcept { return direction_; }

  // Read after finished(): the command and position of every sample at speed, from the excitation's first.
  const std::vector<double>& commands() const noexcept { return u_; }
  const std::vector<double>& positions() const noexcept { return y_; }
  // Per period of the excitation: the ticks the plant skipped and the commands it missed in it (observe()).
  const std::vector<int>& disturbance() const noexcept { return disturbance_; }
  const Multisine& excitation() const noexcept { return excitation_; }

 private:
  IdentifyConfig config_;
  Multisine excitation_;
  double period_s_, start_m_;
  int direction_ = 1;
  double t_accel_s_ = 0.0, t_cruise_s_ = 0.0;  // the acceleration's and the excited cruise's durations
  double t0_s_ = 0.0;
  bool started_ = false, done_ = false, failed_ = false;
  const char* failure_ = "";
  long excited_ = 0;       // samples of the excitation so far
  long samples_ = 0;       // of the whole excited cruise
  double progress_ = 0.0;
  std::vector<double> u_, y_;
  std::vector<int> disturbance_;  // per period of the excitation
  bool seen_ = false;            // a sample observed before this one
  PlantReading last_;
};

}  // namespace tribo::calibrate
