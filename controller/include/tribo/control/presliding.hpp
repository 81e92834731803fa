#pragma once
// Presliding (beyond the paper). Real contacts change the sign of their friction over a small travel after a
// reversal, not at the instant the velocity does: below about a micrometre to a millimetre the contact is a spring
// (Dahl; LuGre, Canudas de Wit et al. 1995). Then the paper's model c sgn(v) f_s(x) fails there twice:
//   - its compensation switches the whole +-F^ with sgn(v), a relay on the velocity which, against the contact's
//     spring, is negative damping: at every stroke end the table hunts about the setpoint in a limit cycle;
//   - during that hunting the observer compares w with c^ sgn(v) f_s(x) while the friction is the bristle's, of
//     either sign and smaller: the data say c is small, and c^ collapses during the dwell.
// Both remedies use the travel since the last reversal, s_r = |x - x_r| (x_r where the velocity last changed sign,
// or where motion began):
//   - fade: the compensation is c^ sgn(v) f_s(x) min(1, s_r / fade_m), zero at the reversal and full after the
//     presliding distance, continuous through it (the contact's force grows over that distance too);
//   - bristle_m: the compensation carries a bristle state as the Dahl and LuGre models do, with f_s(x) as its
//     level: c^ f_s(x) b, where b in [-1, 1] follows db/dx = (sgn(dx) - b) / bristle_m (b = sgn(v) in steady
//     sliding; after a reversal it swings through 0 to the other sign over the presliding distance, like the
//     contact's force, which at first still pushes along the new motion); at rest it holds. Per sample it is
//     updated exactly for the travel dx since the last one: b <- s + (b - s) exp(-|dx| / bristle_m), s = sgn(dx),
//     so it never leaves [-1, 1] whatever the step;
//   - adapt_after_m: the observer learns only while s_r >= adapt_after_m, where the model holds (gross sliding);
//     in presliding, at a reversal and while hunting it learns nothing and forgets nothing.
// All 0: the paper's. Pure and allocation-free.
#include <algorithm>
#include <cmath>

#include "tribo/common/param_registry.hpp"

namespace tribo::control {

struct PreslidingParams {
  double fade_m = 0.0;         // the compensation fades in over this travel after a reversal; 0 = switch (paper)
  double adapt_after_m = 0.0;  // the observer learns only this far past a reversal; 0 = always (paper)
  double bristle_m = 0.0;      // compensation by a bristle state of this presliding distance; 0 = off (paper)

  static param::Section<PreslidingParams> param_specs() {
    using P = PreslidingParams;
    return {
        param::number(&P::fade_m, "presliding_fade_m", "m", 0.0, 1.0,
            "presliding: the compensation fades in over this travel after each reversal instead of switching with "
            "sgn(v) (no limit cycle against the contact's spring); 0 = the paper's switch"),
        param::number(&P::adapt_after_m, "presliding_adapt_after_m", "m", 0.0, 1.0,
            "presliding: the observer learns only once the table is this far past its last reversal, where "
            "c sgn(v) f_s(x) holds; 0 = always (the paper's)"),
        param::number(&P::bristle_m, "presliding_bristle_m", "m", 0.0, 1.0,
            "presliding: the compensation carries a bristle state (Dahl, LuGre) of this presliding distance with "
            "f_s(x) as its level, instead of sgn(v); it holds at rest; 0 = the paper's sgn(v)"),
    };
  }
};

class ReversalTracker {
 public:
  // RT-safe. Each sample, with the velocity the observer sees (0 within the deadband).
  void update(double x_m, double v_mps) noexcept {
    const int direction = v_mps > 0.0 ? 1 : (v_mps < 0.0 ? -1 : 0);
    if (direction != 0 && direction != direction_) {
      reversal_m_ = x_m;  // a reversal, or the first motion
      direction_ = direction;
    }
    travel_m_ = direction_ == 0 ? 0.0 : std::fabs(x_m - reversal_m_);  // no motion since a reset: at a reversal
  }
  // RT-safe. After a gap in the data (or a start): the next motion counts as a reversal.
  void reset() noexcept {
    direction_ = 0;
    travel_m_ = 0.0;
  }
  double travel_since_reversal_m() const noexcept { return travel_m_; }

  // RT-safe. The compensation's scale: min(1, s_r / fade_m), 1 without fading.
  double fade(const PreslidingParams& p) const noexcept {
    return p.fade_m > 0.0 ? std::min(1.0, travel_m_ / p.fade_m) : 1.0;
  }
  // RT-safe. Whether the observer may learn from this sample.
  bool may_adapt(const PreslidingParams& p) const noexcept { return travel_m_ >= p.adapt_after_m; }

 private:
  int direction_ = 0;
  double reversal_m_ = 0.0;
  double travel_m_ = 0.0;
};

// The compensation's bristle (PreslidingParams::bristle_m): a state beta in the units of the observer's shape
// (newtons of f_s for the profile schemes, 1 for the constant one) that relaxes, over the travel, towards the
// shape's level in the direction of motion, as LuGre's sigma_0 z does towards g: d beta / d|x| = (s f - beta) / l,
// with l = bristle_m f / f_mean, the presliding distance at that level (bristle_m at the profile's mean level: a
// constant stiffness). The compensation is c^ beta. Per sample it is updated exactly for the travel dx since the
// last one (f held over it): beta <- s f + (beta - s f) exp(-|dx| / l), so |beta| never exceeds the largest level;
// unlike c^ sgn(v) f_s(x) it does not jump when the table enters a segment of another level either: the contact's
// force does not.
class Bristle {
 public:
  // RT-safe. dx: travel since the last sample; level: the shape at x in the direction of dx (> 0).
  void update(double dx, double level, double mean_level, double bristle_m) noexcept {
    if (dx == 0.0 || !(level > 0.0) || !(bristle_m > 0.0)) return;
    const double target = dx > 0.0 ? level : -level;
    beta_ = target + (beta_ - target) * std::exp(-std::fabs(dx) * mean_level / (bristle_m * level));
  }
  double value() const noexcept { return beta_; }
  // RT-safe. Into other units (a switch between the constant scheme's shape 1 and a profile's newtons).
  void rescale(double factor) noexcept { beta_ *= factor; }

 private:
  double beta_ = 0.0;
};

}  // namespace tribo::control
