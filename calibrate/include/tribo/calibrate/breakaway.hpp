#pragma once
// The breakaway scan (paper, section 2 and Figure 4; Phillips and Ballou's method): f_s(x) measured as the force
// at which the table starts to move, at each of N positions over one period of the profile, in each direction,
// repeated. It only sees what a controller sees (position, velocity, the force the plant applied) and only
// commands force, so it runs the same against the plant-sim, the drive bridge or the offline emulator.
//
// At position i (centre of segment i: start + i h, h = period / N):
//   settle   zero force until the table has not moved for settle_s
//   ramp     force from a start value towards the direction of this repeat at ramp_n_per_s, until the position
//            leaves the hold by motion_threshold_m; the breakaway force is the force applied in the period where
//            the table began to move (the last sample still within the noise band, plus one)
//   release  zero force, settle again; the next ramp pushes the other way (forward, backward, forward, ...)
//   move     after `repeats` ramps each way: a velocity loop at creep_speed_mps (force = the breakaway just
//            measured plus kv (v_ref - v)) to the next centre, zero force once the stopping distance seen on
//            the last move remains, settle; again while farther than position_tolerance_m
// The first ramp starts from zero; later ones from start_fraction of the last breakaway in that direction, reached
// smoothly over rise_s.
// A contact with presliding (docs/presliding.md) deflects elastically by micrometres to millimetres before it
// slides, which the ramp's first motion_threshold_m of displacement takes for the breakaway. With step_hold_s > 0
// the ramp is a staircase instead (steps of ramp_n_per_s x step_hold_s, each held step_hold_s): a step after which
// the table comes to rest again is elastic (it moves less in the step's second half than in its first, as a spring
// settles), and the breakaway is the first step during whose second half the table moves as much as in its first
// or more (and beyond half the motion threshold): a slide. It is taken at the middle of that step and the one
// before; the displacement from the hold at the last elastic step is the contact's presliding travel
// (Breakaway::presliding_m). The table breaks away that far from where it was held, so each staircase is held
// where the last travel that way ends at the segment's centre (a move there first, when farther than
// position_tolerance_m; at most half a segment back): it reads its own segment's level, not a neighbour's. A slide
// needs no step's end where the table has gone half a segment from the hold (and four times the last elastic
// travel), or half a segment within one step (and more than all the steps before), or past the far edge of the
// segment it was held in (where the last travel is under half a segment): a table that slid into a segment of a
// higher level sticks there, which a step's end would take for rest.
// Failures stop the scan at zero force and keep every measurement: no motion up to force_limit_n, a soft travel
// limit crossed, position noise at rest larger than motion_threshold_m / 2, a move that does not arrive in
// move_timeout_s.
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "tribo/common/profile.hpp"

namespace tribo::calibrate {

struct BreakawayConfig {
  double start_m = 0.0;              // centre of the first segment, m
  double period_m = 0.005;           // the profile's period (the screw lead), m
  int positions = 50;                // N: segments measured over one period
  int repeats = 3;                   // ramps per direction and position
  double ramp_n_per_s = 40.0;        // force ramp rate, N/s
  double start_fraction = 0.8;       // a ramp starts at this fraction of the last breakaway that way ...
  double rise_s = 0.05;              // ... reached over this long, as a raised cosine: a step there rings an
                                     // elastic axis's mode (a screw between motor and table) up to twice the step
                                     // and breaks the table away early (0: a step)
  double force_limit_n = 300.0;      // no breakaway up to here: the scan stops
  double motion_threshold_m = 2e-6;  // displacement from the hold that counts as motion, m
  double settle_s = 0.03;            // at rest this long before a ramp, s
  double creep_speed_mps = 0.0;      // speed of the moves between positions, m/s; 0: a segment in 0.2 s, at least
                                     // 5 mm/s
  double kv_n_s_per_m = 2000.0;      // velocity gain of the moves, N s/m (about mass x 100 /s)
  double position_tolerance_m = 0.0; // 0: a quarter of a segment
  double move_timeout_s = 2.0;       // at least 10 segments at the creep speed
  double travel_min_m = -1e3;        // soft limits: crossing one stops the scan
  double travel_max_m = 1e3;
  double step_hold_s = 0.0;          // > 0: a staircase of steps held this long (a contact with presliding)
  // The ramp reads late: the table shows motion only once it has moved its noise band (or from the screw's wind-up
  // to the threshold), and just past breakaway it accelerates with the ramp's excess alone, so the force read is
  // high by C r^(2/3) at the rate r (x = r t^3 / 6 m). At every rate_check_every-th position (0, N, 2N, ...;
  // closer on a scan of fewer than 3 N positions, so that it has three) one more ramp each way at
  // rate_check_fraction of the rate measures C, and the profile is taken to zero rate (level_bias()). 0: none (a
  // ramp's profile as the paper reads it). Not with the staircase.
  int rate_check_every = 5;
  double rate_check_fraction = 0.25;
};

// One breakaway.
struct Breakaway {
  int position = 0;       // segment index
  int direction = 1;      // +1 forward (+x), -1 backward
  int repeat = 0;
  double x_m = 0.0;       // where the table was held
  double force_n = 0.0;   // force applied when it began to move (signed: negative backward)
  double t_s = 0.0;       // table time of the detection
  double ramp_n_per_s = 0.0;  // the ramp's rate (rate_check_fraction of ramp_n_per_s at a rate check)
  double presliding_m = std::nan("");  // staircase only: elastic displacement at the last step at rest, m
  // Staircase only: the contact's presliding distance d = F_b / sigma0 here, from the elastic steps, m (NaN with
  // fewer than two steps up to half the breakaway, or a ramp that started above a tenth of it). The steps'
  // displacements follow LuGre's loading curve x(F) = -d ln(1 - F / F_b) (z' = v (1 - sigma0 z / g) from rest to
  // breakaway), so d is its least-squares fit through them; presliding_m, the travel at the last step, is several
  // d (the curve diverges as F nears F_b: 6 to 12 d on the LuGre scenarios).
  double contact_m = std::nan("");
};

class BreakawayScan {
 public:
  // Setup: validates (throws std::invalid_argument naming the parameter) and reserves every buffer.
  explicit BreakawayScan(const BreakawayConfig& config);

  // RT-safe: one plant sample in (time on the plant's clock, s), the force to command out. No allocation.
  double step(double t_s, double position_m, double velocity_mps, double applied_force_n) noexcept;
  // RT-safe. Stops at zero force with `reason` (a string literal), keeping the measurements (operator stop,
  // plant lost).
  void abort(const char* reason) noexcept;

  bool finished() const noexcept { return phase_ == Phase::done || phase_ == Phase::failed; }
  bool failed() const noexcept { return phase_ == Phase::failed; }
  const char* failure() const noexcept { return failure_; }
  // Fraction of the ramps done, and table time spent so far.
  double progress() const noexcept;
  double elapsed_s() const noexcept { return have_t0_ ? t_last_ - t0_ : 0.0; }
  // Table time still needed at the pace so far, s (NaN before the first ramp).
  double remaining_s() const noexcept;
  int current_position() const noexcept { return index_; }
  // Every breakaway so far, in order. Safe to read from another thread only after finished() (or use count()).
  const std::vector<Breakaway>& measurements() const noexcept { return results_; }
  std::size_t count() const noexcept { return count_; }
  // Ramps that crossed the motion threshold while still creeping elastically (a contact's presliding, a screw
  // winding up between the encoder and the table), read below the breakaway: the threshold is inside that travel.
  std::size_t creeps() const noexcept { return creeps_; }
  const BreakawayConfig& config() const noexcept { return config_; }
  double segment_m() const noexcept { return config_.period_m / config_.positions; }

  // Setup/non-RT: the profile from the measurements (the median magnitude of each segment's ramps at the scan's
  // rate, per direction, less level_bias()). Throws std::logic_error if the scan did not finish.
  ProfileSet profile() const;
  // Setup/non-RT: what the scan's rate adds to the breakaway read, per direction, N: the median over the rate
  // checks of (the segment's median - the slow ramp), over 1 - fraction^(2/3); 0 with fewer than 3 checks, and 0
  // (plausible = false) where it would exceed a quarter of the direction's smallest median: there the ramp does
  // not read a breakaway that the law describes (a contact that gives elastically: docs/calibration.md).
  struct LevelBias {
    double forward_n = 0.0, backward_n = 0.0;
    int checks = 0;  // positions with a rate check, each way
    bool plausible = true;
  };
  LevelBias level_bias() const;

 private:
  enum class Phase { settle, ramp, move, coast, done, failed };
  void fail(const char* reason) noexcept;
  void begin_settle(double t_s, double x_m) noexcept;
  void begin_ramp(double t_s, double x_m) noexcept;
  void after_settled(double t_s, double x_m) noexcept;
  bool record(double t_s, double force, double dt, double presliding_m) noexcept;
  bool staircase(double t_s, double x_m, double d) noexcept;
  double ramp_force_n(double elapsed_s) const noexcept;
  int rate_check_spacing() const noexcept;
  bool rate_check_here() const noexcept;
  std::vector<std::vector<double>> segment_medians() const;  // [direction][position], at the scan's rate
  LevelBias level_bias(const std::vector<std::vector<double>>& medians) const;

  BreakawayConfig config_;
  std::vector<Breakaway> results_;  // reserved for every ramp
  std::size_t count_ = 0;
  Phase phase_ = Phase::settle;
  const char* failure_ = "";
  bool have_t0_ = false;
  double t0_ = 0.0, t_last_ = 0.0;
  int index_ = 0, ramp_ = 0;  // position, ramp number at this position (0 .. 2 repeats - 1)
  double direction_ = 1.0;
  // settle
  double settle_since_ = 0.0, settle_window_start_ = 0.0, band_lo_ = 0.0, band_hi_ = 0.0, noise_p2p_m_ = 0.0;
  // ramp
  double hold_x_ = 0.0, ramp_t0_ = 0.0, ramp_f0_ = 0.0, command_ = 0.0, rate_ = 0.0;
  double last_still_force_ = 0.0;  // force of the period after the last sample still in the noise band
  bool armed_ = false;             // the previous sample was still in the band
  double left_band_s_ = 0.0;       // when it left the band
  std::size_t creeps_ = 0;
  // staircase (step_hold_s > 0)
  long step_ = 0;                  // the step held now, 0 = the ramp's start force
  double step_start_x_ = 0.0;      // position at the start of this step
  double step_mid_x_ = 0.0;        // position at the middle of this step
  bool step_mid_taken_ = false;
  double elastic_m_ = 0.0;         // displacement from the hold at the end of the last step at rest
  static constexpr int kMaxSteps = 256;  // the elastic steps of a ramp kept for the contact's fit
  double step_force_[kMaxSteps] = {};
  double step_x_[kMaxSteps] = {};
  int steps_kept_ = 0;
  double last_break_[2] = {0.0, 0.0};  // last breakaway magnitude backward, forward
  double last_travel_[2] = {0.0, 0.0}; // staircase: the last presliding travel backward, forward
  bool aiming_ = false;                // moving to where the next ramp's travel ends at the centre
  // move
  double target_ = 0.0, move_t0_ = 0.0, release_distance_ = 0.0, coast_from_ = 0.0;
  double move_integral_ = 0.0;
};

// The controller's presliding settings from the staircase's presliding travel T (the median of
// Breakaway::presliding_m): the observer gated T / 1.7 past each reversal and a bristle of T / 4. The rule of thumb
// is from the LuGre scenarios (docs/presliding.md): T came out 6 to 12 times the contact's presliding distance
// d = F / sigma0 (the elastic line bends as the force nears breakaway), the gate of 5 d is what kept c^ on the
// paper's table, and the bristle must not be shorter than d (0.46 and 0.55 mm hunted there with d = 0.55 mm, 0.65
// to 1.4 mm did not): T / 4 is at least 1.5 d. The stand-still push positions inside T (standstill_elastic_m = T),
// counts as at rest what the staircase did (less than the motion threshold over a held step: rest speed =
// threshold / hold), and does not push while creeping (standstill_speed_mps = 0: against a spring the table
// creeps at any speed, and a breakaway force in the direction of motion there is a relay). T below rigid_below_m
// (the motion threshold: nothing the scan can tell from noise) is a rigid contact: no bristle, so the compensation
// switches with sgn(v) as the contact does (a 2.5 um bristle cost the rigid ballscrew 5.6 against 3.3 N), no
// elastic push, and the gate is left as it is.
struct PreslidingSettings {
  bool rigid = true;
  double adapt_after_m = 0.0;        // controller.presliding_adapt_after_m (not rigid)
  double bristle_m = 0.0;            // controller.presliding_bristle_m
  double elastic_m = 0.0;            // controller.standstill_elastic_m
  double rest_speed_mps = 0.0;       // controller.standstill_rest_speed_mps (not rigid)
  double standstill_speed_mps = 0.0; // controller.standstill_speed_mps (not rigid)
  // Non-RT (allocates): the controller.* keys to set, in the order of a presliding.yaml.
  std::vector<std::pair<std::string, double>> controller_keys() const;
};
// Non-RT (after the scan). step_hold_s: the staircase's hold.
PreslidingSettings presliding_settings(double travel_m, double rigid_below_m, double step_hold_s);
// Non-RT. The settings for a contact whose presliding distance d = F / sigma0 is known (the friction map's, or the
// speed sweep's reversals, calibrate::contact_distance_m; not the staircase's travel T): the observer gated 1.5 d
// past each reversal, the bristle d (the contact's own), the stand-still push positioning inside d. The rule is from
// the family of tables at tuned gains (tribo-sim --family 20, seeds 1-4, docs/friction-map.md), with the distance
// the sweep reads: every goal met on the 80 tables with gates of 1 and 1.5 d (2 and 2.5 d: 2 and 5 tables missed
// one, gating the learning off where d is half the 10 mm stroke), and with the 1.5 d gate bristles of 0.85, 1 and
// 1.15 d (0.7 d: one); 1 d the highest mean ratio to the constant scheme (geometric mean 10.1x; 0.85 d 9.7x) and
// worst (3.9x; 3.5x). d below rigid_below_m: rigid.
PreslidingSettings contact_settings(double distance_m, double rigid_below_m);
// Non-RT (allocates): the median presliding travel of the scan's breakaways; NaN if none has one (the ramp).
double median_presliding_m(const BreakawayScan& scan);
// Non-RT (allocates): the contact's presliding distance at the table's mean breakaway: the scan's mean breakaway
// over the median contact stiffness F_b / contact_m; NaN if no breakaway has a contact distance.
double median_contact_m(const BreakawayScan& scan);

// Setup/non-RT: compares a measured profile with the true one over one period, on a fine grid (1000 points):
// RMS of the difference over the true profile's mean, per direction.
struct ProfileError {
  double forward_rms_rel = 0.0;
  double backward_rms_rel = 0.0;
};
ProfileError compare_profiles(const ProfileSet& measured, const ProfileSet& truth, double scale = 1.0);

}  // namespace tribo::calibrate
