#include "tribo/calibrate/breakaway.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace tribo::calibrate {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Ramp: longer than this between leaving the noise band and crossing the motion threshold is an elastic creep
// before the slide, s (a rigid contact's slide crosses 2 um within a few milliseconds).
constexpr double kCreepS = 0.02;
// ... and slower than this when it crosses the threshold, m/s, it was still creeping: no slide yet (a slide
// reaches millimetres a second within milliseconds; a screw winds up at the ramp over its stiffness, um/s).
constexpr double kSlideSpeedMps = 1e-3;
// Staircase: a step whose second half moved the table by this fraction of its first half or more is a slide.
constexpr double kSlideRatio = 0.8;
double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }
void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("breakaway scan: ") + what);
}
}  // namespace

BreakawayScan::BreakawayScan(const BreakawayConfig& c) : config_(c) {
  require(std::isfinite(c.start_m), "the start position must be finite");
  require(c.period_m > 0.0 && std::isfinite(c.period_m), "the period must be > 0");
  require(c.positions >= 2 && c.positions <= 1024, "positions must be 2..1024");
  require(c.repeats >= 1 && c.repeats <= 100, "repeats must be 1..100");
  require(c.ramp_n_per_s > 0.0 && std::isfinite(c.ramp_n_per_s), "the ramp rate must be > 0");
  require(c.start_fraction >= 0.0 && c.start_fraction < 1.0, "the start fraction must be in [0, 1)");
  require(c.force_limit_n > 0.0 && std::isfinite(c.force_limit_n), "the force limit must be > 0");
  require(c.motion_threshold_m > 0.0, "the motion threshold must be > 0");
  require(c.settle_s > 0.0, "the settle time must be > 0");
  require(c.rise_s >= 0.0 && std::isfinite(c.rise_s), "the ramp's rise time must be finite and >= 0");
  require(c.creep_speed_mps >= 0.0, "the creep speed must be >= 0");
  require(c.kv_n_s_per_m > 0.0, "the velocity gain must be > 0");
  require(c.position_tolerance_m >= 0.0, "the position tolerance must be >= 0");
  require(c.move_timeout_s > 0.0, "the move timeout must be > 0");
  require(c.step_hold_s >= 0.0 && std::isfinite(c.step_hold_s), "the step hold must be >= 0 s (0: a ramp)");
  require(c.rate_check_every >= 0, "the rate checks' spacing must be >= 0 positions (0: none)");
  require(c.rate_check_fraction > 0.0 && c.rate_check_fraction < 1.0, "the rate checks' fraction must be in (0, 1)");
  const double last_m = c.start_m + c.period_m * (c.positions - 1) / c.positions;
  require(c.start_m > c.travel_min_m && last_m < c.travel_max_m,
          "the positions to scan (start .. start + period) must lie inside the travel limits");
  if (config_.position_tolerance_m == 0.0) config_.position_tolerance_m = 0.25 * segment_m();
  if (config_.creep_speed_mps == 0.0) config_.creep_speed_mps = std::max(0.005, segment_m() / 0.2);
  config_.move_timeout_s = std::max(config_.move_timeout_s, 10.0 * segment_m() / config_.creep_speed_mps);
  const int every = rate_check_spacing();
  const int checks = every > 0 ? (c.positions + every - 1) / every : 0;
  results_.resize(static_cast<std::size_t>(c.positions) * 2u * static_cast<std::size_t>(c.repeats) +
                  2u * static_cast<std::size_t>(checks));
}

// RT-safe. Positions between two rate checks: rate_check_every, closer on a short scan so that it has three (0:
// none, and none with the staircase).
int BreakawayScan::rate_check_spacing() const noexcept {
  if (config_.rate_check_every <= 0 || config_.step_hold_s > 0.0) return 0;
  return std::max(1, std::min(config_.rate_check_every, config_.positions / 3));
}

// RT-safe. Whether this position takes a rate check after its repeats.
bool BreakawayScan::rate_check_here() const noexcept {
  const int every = rate_check_spacing();
  return every > 0 && index_ % every == 0;
}

double BreakawayScan::progress() const noexcept {
  return static_cast<double>(count_) / static_cast<double>(results_.size());
}

double BreakawayScan::remaining_s() const noexcept {
  if (count_ == 0) return kNaN;
  return elapsed_s() / static_cast<double>(count_) * static_cast<double>(results_.size() - count_);
}

// RT-safe.
void BreakawayScan::fail(const char* reason) noexcept {
  phase_ = Phase::failed;
  failure_ = reason;
  command_ = 0.0;
}

// RT-safe.
void BreakawayScan::abort(const char* reason) noexcept {
  if (!finished()) fail(reason);
}

// RT-safe.
void BreakawayScan::begin_settle(double t_s, double x_m) noexcept {
  phase_ = Phase::settle;
  settle_since_ = t_s;
  settle_window_start_ = t_s;
  band_lo_ = band_hi_ = x_m;
  command_ = 0.0;
}

// RT-safe.
void BreakawayScan::begin_ramp(double t_s, double x_m) noexcept {
  phase_ = Phase::ramp;
  hold_x_ = x_m;
  ramp_t0_ = t_s;
  const double last = last_break_[direction_ > 0.0 ? 1 : 0];
  ramp_f0_ = config_.start_fraction * last;
  rate_ = ramp_ >= 2 * config_.repeats ? config_.rate_check_fraction * config_.ramp_n_per_s : config_.ramp_n_per_s;
  armed_ = true;
  last_still_force_ = kNaN;
  step_ = 0;
  step_mid_taken_ = false;
  step_start_x_ = x_m;
  elastic_m_ = 0.0;
  steps_kept_ = 0;
  command_ = config_.step_hold_s > 0.0 || config_.rise_s <= 0.0 ? direction_ * ramp_f0_ : 0.0;
}

// RT-safe. Records a breakaway of `force` (signed) at this position, or, if it came at once at a ramp that started
// from a previous breakaway, lowers that start for another try. False if the scan failed.
bool BreakawayScan::record(double t_s, double force, double dt, double presliding_m) noexcept {
  const double early = config_.step_hold_s > 0.0 ? ramp_f0_ + config_.ramp_n_per_s * config_.step_hold_s
                                                 : ramp_f0_ + 2.5 * rate_ * std::max(dt, 1e-4);
  if (ramp_f0_ > 0.0 && std::fabs(force) <= early) {
    // It moved at once: the ramp started above this position's breakaway. Again, from lower.
    last_break_[direction_ > 0.0 ? 1 : 0] *= 0.6;
    return true;
  }
  if (count_ >= results_.size()) {
    fail("more breakaways than the scan planned (a bug): stopped");
    return false;
  }
  Breakaway& b = results_[count_++];
  b.position = index_;
  b.direction = direction_ > 0.0 ? 1 : -1;
  b.repeat = ramp_ / 2;
  b.x_m = hold_x_;
  b.force_n = force;
  b.t_s = t_s - t0_;
  b.ramp_n_per_s = rate_;
  b.presliding_m = presliding_m;
  b.contact_m = kNaN;
  if (config_.step_hold_s > 0.0 && ramp_f0_ <= 0.1 * std::fabs(force)) {
    // The loading curve x = d L, L = -ln(1 - F / F_b), through the steps up to half of F_b: d = sum x L / sum L^2.
    // Only a ramp that climbed from low force (its first step under a tenth of F_b): one that starts at a fraction
    // of the last breakaway jumps there, and the jump's overshoot leaves the contact farther than its loading curve
    // (LuGre unloads stiffer than it loads: +40 % on the paper's LuGre table from a 9.5 N jump). The higher steps
    // too creep a little further at each step's ring-down (+21 % on the paper's LuGre table fitted up to 0.9 F_b,
    // +5 % up to half).
    const double fb = std::fabs(force);
    double num = 0.0, den = 0.0;
    int used = 0;
    for (int i = 0; i < steps_kept_; ++i) {
      if (!(step_force_[i] > 0.0 && step_force_[i] <= 0.5 * fb)) continue;
      const double l = -std::log(1.0 - step_force_[i] / fb);
      num += step_x_[i] * l;
      den += l * l;
      ++used;
    }
    if (used >= 2 && den > 0.0) b.contact_m = num / den;
  }
  last_break_[direction_ > 0.0 ? 1 : 0] = std::fabs(force);
  if (std::isfinite(presliding_m)) last_travel_[direction_ > 0.0 ? 1 : 0] = presliding_m;
  ++ramp_;
  direction_ = -direction_;
  return true;
}

// RT-safe. The table has been still for settle_s: ramp, move on, or finish.
void BreakawayScan::after_settled(double t_s, double x_m) noexcept {
  noise_p2p_m_ = band_hi_ - band_lo_;
  if (phase_ == Phase::coast) {
    // Arrived after a move: close enough, or correct (the stopping distance seen becomes the release distance).
    if (std::fabs(x_m - target_) > config_.position_tolerance_m) {
      release_distance_ = std::min(std::fabs(x_m - coast_from_), 0.5 * segment_m());
      phase_ = Phase::move;
      move_t0_ = t_s;
      move_integral_ = 0.0;
      return;
    }
    if (!aiming_) {
      ramp_ = 0;
      direction_ = 1.0;
    }
    aiming_ = false;
  }
  if (ramp_ < 2 * (config_.repeats + (rate_check_here() ? 1 : 0))) {
    // Held where the last presliding travel this way ends at the centre (at most at the near edge), a staircase
    // breaks away inside its segment (the paper's LuGre table creeps 2-7 mm of 10: 17.9 % held at the centres).
    const double travel = std::min(last_travel_[direction_ > 0.0 ? 1 : 0], 0.5 * segment_m());
    const double aim = config_.start_m + index_ * segment_m() - direction_ * travel;
    const bool inside = aim - config_.position_tolerance_m > config_.travel_min_m &&
                        aim + config_.position_tolerance_m < config_.travel_max_m;
    if (travel > 0.0 && inside && std::fabs(x_m - aim) > config_.position_tolerance_m) {
      target_ = aim;
      aiming_ = true;
      phase_ = Phase::move;
      move_t0_ = t_s;
      move_integral_ = 0.0;
      return;
    }
    begin_ramp(t_s, x_m);
    return;
  }
  if (index_ + 1 >= config_.positions) {
    phase_ = Phase::done;
    command_ = 0.0;
    return;
  }
  ++index_;
  target_ = config_.start_m + index_ * segment_m();
  phase_ = Phase::move;
  move_t0_ = t_s;
  move_integral_ = 0.0;
}

// RT-safe: no allocation, no locks, no syscalls.
double BreakawayScan::step(double t_s, double x_m, double v_mps, double applied_n) noexcept {
  if (finished()) return 0.0;
  const double dt = have_t0_ ? t_s - t_last_ : 0.0;
  if (!have_t0_) {
    have_t0_ = true;
    t0_ = t_s;
    t_last_ = t_s;
    // Start at the first position: move there unless already within tolerance.
    target_ = config_.start_m;
    move_t0_ = t_s;
    begin_settle(t_s, x_m);
    phase_ = Phase::coast;
    coast_from_ = x_m;
    return 0.0;
  }
  t_last_ = t_s;
  if (!(std::isfinite(x_m) && std::isfinite(v_mps) && std::isfinite(applied_n))) {
    fail("the plant reported a non-finite position, velocity or force");
    return 0.0;
  }
  if (x_m <= config_.travel_min_m || x_m >= config_.travel_max_m) {
    fail("travel limit reached: the table crossed a soft limit (--travel-min/--travel-max)");
    return 0.0;
  }
  const double still_band = 0.5 * config_.motion_threshold_m;
  switch (phase_) {
    case Phase::settle:
    case Phase::coast: {
      band_lo_ = std::min(band_lo_, x_m);
      band_hi_ = std::max(band_hi_, x_m);
      if (band_hi_ - band_lo_ > still_band) {
        // Still moving (or noisy): start the window again from here.
        if (t_s - settle_window_start_ > std::max(1.0, 30.0 * config_.settle_s)) {
          fail("the position does not settle at zero force: its noise at rest exceeds half the motion threshold "
               "(raise --motion-threshold) or the table drifts");
          return 0.0;
        }
        settle_since_ = t_s;
        band_lo_ = band_hi_ = x_m;
      } else if (t_s - settle_since_ >= config_.settle_s) {
        after_settled(t_s, x_m);
      }
      break;
    }
    case Phase::ramp: {
      const double d = direction_ * (x_m - hold_x_);
      if (config_.step_hold_s > 0.0) {
        if (!staircase(t_s, x_m, d)) return 0.0;
        break;
      }
      const bool in_band = std::fabs(x_m - hold_x_) <= std::max(noise_p2p_m_, 1e-12);
      if (in_band) {
        armed_ = true;
      } else if (armed_) {
        armed_ = false;
        last_still_force_ = applied_n;  // the period in which it left the band
        left_band_s_ = t_s;
      }
      if (d > config_.motion_threshold_m) {
        // A slide crosses the threshold within milliseconds of leaving the band, and the force then is the one it
        // broke away at. A position that crept out of the band long before gave elastically first (a screw
        // winding up between a motor's encoder and the table, a contact's presliding): the breakaway is the force
        // at which the creep became the slide, the force now, not the one at which the creep began.
        const bool slid = std::isfinite(last_still_force_) && t_s - left_band_s_ <= kCreepS;
        const double force = slid ? last_still_force_ : applied_n;
        // Crossing the threshold still at a creep's pace: the threshold lies inside the elastic travel.
        creeps_ += !slid && std::fabs(v_mps) < kSlideSpeedMps ? 1 : 0;
        if (!record(t_s, force, dt, std::nan(""))) return 0.0;
        move_t0_ = t_s;
        begin_settle(t_s, x_m);
        break;
      }
      if (d < -config_.motion_threshold_m) {
        fail("the table moved against the push during a ramp: check the force sign and the position's direction");
        return 0.0;
      }
      const double f = ramp_force_n(t_s - ramp_t0_);
      if (f >= config_.force_limit_n) {
        if (f >= config_.force_limit_n + rate_ * config_.settle_s) {
          fail("no breakaway up to the force limit: the table is blocked, or raise --force-limit");
          return 0.0;
        }
        command_ = direction_ * config_.force_limit_n;
      } else {
        command_ = direction_ * f;
      }
      break;
    }
    case Phase::move: {
      const double e = target_ - x_m;
      if (t_s - move_t0_ > config_.move_timeout_s) {
        fail("a move between positions did not arrive in time (--move-timeout): the table sticks or the plant "
             "does not follow");
        return 0.0;
      }
      if (std::fabs(e) <= std::max(release_distance_, 0.5 * config_.position_tolerance_m)) {
        phase_ = Phase::coast;
        coast_from_ = x_m;
        settle_since_ = t_s;
        settle_window_start_ = t_s;
        band_lo_ = band_hi_ = x_m;
        command_ = 0.0;
        break;
      }
      const double s = sgn(e);
      const double ff = last_break_[s > 0.0 ? 1 : 0];
      const double v_ref = s * std::min(config_.creep_speed_mps, std::fabs(e) / 0.02);  // slow for the last 20 ms
      move_integral_ += config_.kv_n_s_per_m * 20.0 * (v_ref - v_mps) * dt;
      // The next segment may hold more than the last breakaway (the paper's profile jumps from 30 to 80 N): the
      // integral may rise to the force limit to find it.
      move_integral_ = std::clamp(move_integral_, -config_.force_limit_n, config_.force_limit_n);
      const double u = s * ff + config_.kv_n_s_per_m * (v_ref - v_mps) + move_integral_;
      command_ = std::clamp(u, -config_.force_limit_n, config_.force_limit_n);
      break;
    }
    case Phase::done:
    case Phase::failed: command_ = 0.0; break;
  }
  return command_;
}

// RT-safe. The ramp's force at `elapsed` since it began: up to its start smoothly over rise_s, then at the rate.
double BreakawayScan::ramp_force_n(double elapsed_s) const noexcept {
  const double rise = config_.rise_s;
  if (rise <= 0.0) return ramp_f0_ + rate_ * elapsed_s;
  if (elapsed_s < rise) return 0.5 * ramp_f0_ * (1.0 - std::cos(M_PI * elapsed_s / rise));
  return ramp_f0_ + rate_ * (elapsed_s - rise);
}

// RT-safe. One sample of the staircase; false if the scan failed.
bool BreakawayScan::staircase(double t_s, double x_m, double d) noexcept {
  const double hold = config_.step_hold_s;
  const double step_n = config_.ramp_n_per_s * hold;
  const long step = static_cast<long>(std::floor((t_s - ramp_t0_) / hold));
  const double still_band = 0.5 * config_.motion_threshold_m;
  if (d < -std::max(config_.motion_threshold_m, 2.0 * elastic_m_ + config_.motion_threshold_m)) {
    fail("the table moved against the push during a ramp: check the force sign and the position's direction");
    return false;
  }
  // A slide needs no step's end to tell beyond half a segment, or half a segment within one step and more than
  // every step before (LuGre's creep in the last is d ln 3), or past the far edge where the travel is under half a
  // segment: else a table slid into a higher segment and stuck, taken for rest (76 N for 58; 69 for 34, seed 6).
  const double h = segment_m(), half = std::max(0.5 * h, config_.motion_threshold_m);
  const double in_step = direction_ * (x_m - step_start_x_), travel = last_travel_[direction_ > 0.0 ? 1 : 0];
  const double from_centre = direction_ * (x_m - config_.start_m - index_ * h);  // held inside: from_centre - d
  const bool past_edge = travel > 0.0 && travel < 0.5 * h && from_centre > h / 2 && from_centre - d <= h / 2;
  const bool sliding_now = (d > half && d > 4.0 * elastic_m_) || (in_step > half && in_step > elastic_m_) || past_edge;
  if (step != step_ || sliding_now) {
    // The step held until now ends. Elastic: the table came to rest, moving in the step's second half less than
    // in its first (a spring settling). Sliding: it kept moving as fast or faster (beyond the noise band).
    const double first = direction_ * (step_mid_x_ - step_start_x_), second = direction_ * (x_m - step_mid_x_);
    const bool moved = sliding_now || (step_mid_taken_ && second > std::max(still_band, kSlideRatio * first));
    if (moved) {
      const double applied = ramp_f0_ + step_n * static_cast<double>(step_);
      const double force = step_ == 0 ? applied : applied - 0.5 * step_n;
      if (!record(t_s, direction_ * force, 0.0, elastic_m_)) return false;
      move_t0_ = t_s;
      begin_settle(t_s, x_m);
      return true;
    }
    elastic_m_ = std::max(0.0, d);
    if (steps_kept_ < kMaxSteps) {
      step_force_[steps_kept_] = ramp_f0_ + step_n * static_cast<double>(step_);
      step_x_[steps_kept_] = elastic_m_;
      ++steps_kept_;
    }
    step_ = step;
    step_mid_taken_ = false;
    step_start_x_ = x_m;
  }
  if (!step_mid_taken_ && t_s - ramp_t0_ >= (static_cast<double>(step_) + 0.5) * hold) {
    step_mid_x_ = x_m;
    step_mid_taken_ = true;
  }
  const double f = ramp_f0_ + step_n * static_cast<double>(step_);
  if (f >= config_.force_limit_n) {
    fail("no breakaway up to the force limit: the table is blocked, or raise --force-limit");
    return false;
  }
  command_ = direction_ * f;
  return true;
}

}  // namespace tribo::calibrate
