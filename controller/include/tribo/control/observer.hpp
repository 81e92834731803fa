#pragma once
// Friction observers of the paper, generalised to a table of mass m.
//
// Plant (eq. (6), (17) with mass m):  m v' = w - F_r,   F_r = c sgn(v) f_s(x)           (5)
// Observer (eq. (7), (8)):             c^ = z - k |v|^mu
//                                      z' = (k mu |v|^(mu-1) / m) sgn(v) [w - c^ sgn(v) f_s(x)]
// (The paper prints F_r(x, v, c) inside (8); its own proof, step (12), uses the estimate c^, which is what an
// observer can compute. We implement the latter.)
//
// Convergence. Let e = c - c^ with c constant. Then
//   e' = -c^' = -z' + k mu |v|^(mu-1) sgn(v) v'
//      = (k mu |v|^(mu-1) sgn(v) / m) [m v' - w + c^ sgn(v) f_s(x)]
//      = (k mu |v|^(mu-1) sgn(v) / m) [-c sgn(v) f_s(x) + c^ sgn(v) f_s(x)]       using m v' = w - F_r
//      = -(k mu |v|^(mu-1) f_s(x) / m) e                                            since sgn(v)^2 = 1, v != 0
// f_s(x) > 0 everywhere (it is a measured breakaway force) and k, mu, m > 0, so the rate is positive
// whenever the table moves: V = e^2 / 2 has V' = -(k mu |v|^(mu-1) f_s / m) e^2 <= 0 and e decays as
// exp(-∫ k mu |v|^(mu-1) f_s(x) / m dt). At rest nothing is learnt (and nothing is forgotten). With
// separate forward and backward profiles f_s is chosen by sgn(v) in both places and the same steps hold
// (end of section 3). The constant Coulomb observer of eq. (4) is the case f_s = 1, c^ = b^ in newtons.
//
// Discrete update over one sample interval (t_{k-1}, t_k], mu = 2 as in the paper: with v_bar the mean of the
// interval's end velocities, k (v_k^2 - v_{k-1}^2) = 2 k v_bar (v_k - v_{k-1}) holds exactly, so
//   z_k = z_{k-1} + dt (k mu |v_bar|^(mu-1) / m) sgn(v_bar) [w - c^_{k-1} sgn(v_bar) f_s(x_bar)]
//   c^_k = z_k - k |v_k|^mu
// gives e_k = (1 - dt k mu |v_bar| f_s / m) e_{k-1} when the friction is constant over the interval: the
// Euler step of the error dynamics, with w the force actually applied over that same interval (DESIGN.md,
// timing hazard: pairing w with the wrong interval makes the position-dependent observer worse than the
// constant one). It is stable while dt k mu |v| f_s / m < 2.
//
// The exact update (ObserverUpdate::exact, beyond the paper). Write the Euler step as
//   c^_k = c^_{k-1} + a dt (c_obs - c^_{k-1}),   a = k mu |v_bar|^(mu-1) f_s(x_bar) / m,
// where c_obs is the c the interval's data imply (c itself when the friction is constant over it). Solving
// e' = -a e over the interval instead of stepping it gives
//   c^_k = c^_{k-1} + (1 - exp(-a dt)) (c_obs - c^_{k-1}):
// the exact solution of the error dynamics for a constant rate over the sample, with a gain in [0, 1) whatever
// the speed, so it cannot go unstable; for a dt -> 0 both agree.
//
// Projection (beyond the paper; DESIGN.md's safety model: no estimator state may grow without bound). c^ is a
// friction scale, so it lies in [c_hat_min, c_hat_max] = [0, c_max]: after each update c^ is clamped to that range
// and z moved with it so that eq. (7) still holds. The Lyapunov argument above survives: the true c lies in the
// range, and clamping towards it never increases |c - c^|. Without it, the Euler step at a speed where
// dt k mu |v| f_s / m > 2 (a table pushed at hundreds of m/s) grows c^ by that factor every sample, to 1e200 in a
// few hundred samples. A state that is not finite even so (a non-finite input slipping past the caller) resets
// the observer to c^0 and is counted (resets()).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string_view>

#include "tribo/common/friction_map.hpp"
#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"
#include "tribo/common/vocabulary.hpp"

namespace tribo::control {

using tribo::Scheme;
using tribo::scheme_from_name;
using tribo::scheme_name;

enum class ObserverUpdate { euler, exact };
constexpr std::array<const char*, 2> choice_names(ObserverUpdate) { return {"euler", "exact"}; }

struct ObserverParams {
  double k = 1.0;
  double mu = 2.0;
  double mass_kg = 1.0;
  double c_hat_initial = 0.0;
  double c_hat_min = 0.0;                                       // projection range of c^ (see above)
  double c_hat_max = std::numeric_limits<double>::infinity();
  ObserverUpdate update = ObserverUpdate::euler;  // euler: the paper's; exact: see above

  // The controller's keys (c_hat_max: the estimator's, stages.hpp).
  static param::Section<ObserverParams> param_specs() {
    using P = ObserverParams;
    return {
        param::number(&P::k, "k", "(s/m)^mu", 1e-9, 1e6,
            "observer gain k, eq. (7): c^ = z - k |v|^mu, so k |v|^mu has c^'s unit: 1 for the profile schemes "
            "(c^ scales f_s), N for the constant one (its c^ is a force), whose k is then in N (s/m)^mu"),
        param::number(&P::mu, "mu", "1", 1.0, 10.0,
            "observer exponent mu, eq. (7); >= 1 keeps |v|^(mu-1) finite at rest"),
        param::number(&P::mass_kg, "mass_kg", "kg", 1e-3, 1e4, "table mass the observer assumes"),
        param::number(&P::c_hat_initial, "c_hat_initial", "1", -1e6, 1e6, "c^ at start"),
        param::choice(&P::update, "observer_update",
            "euler: the paper's discrete update; exact: the error dynamics solved over each sample (stable at any "
            "speed)"),
    };
  }
};

// The friction shape an observer assumes: 1 (eq. (4)), f_s(x) (eq. (5)) or f_s by direction, optionally moved
// along x by an offset (the phase tracker's candidates) and taken along the friction map's speed curve
// (common/friction_map.hpp: f_s(x) s(|v|) + b |v|; flat, the paper's, unless set). Copies share the profile.
//
// With the speed curve the observer's steps above hold unchanged: they need the shape g(x, v) to be positive while
// the table moves, and f_s s + b |v| is (f_s > 0, s >= r > 0, b >= 0). So c^ adapts the whole map's scale.
class FrictionShape {
 public:
  static FrictionShape unit() { return FrictionShape(Kind::unit, nullptr); }
  static FrictionShape symmetric(const FrictionProfile& profile) {
    return FrictionShape(Kind::by_position, std::make_shared<const ProfileSet>(ProfileSet::symmetric(profile)));
  }
  static FrictionShape by_direction(const ProfileSet& profiles) {
    return FrictionShape(Kind::by_position, std::make_shared<const ProfileSet>(profiles));
  }
  // Setup: the same shape moved by offset_m along +x: f(x - offset).
  FrictionShape shifted(double offset_m) const {
    FrictionShape s = *this;
    s.offset_m_ = offset_m;
    return s;
  }
  // Setup: the same shape along a speed curve (a profile shape; the unit shape stays 1).
  FrictionShape along(const SpeedCurve& curve) const {
    FrictionShape s = *this;
    s.curve_ = curve;
    s.memo_ = std::make_shared<Memo>();
    return s;
  }

  // RT-safe. direction: > 0 forward, < 0 backward; speed_mps: |v| (0, at rest: the level where sliding starts).
  // The Stribeck factor of the last speed asked is kept, shared by the copies of this shape (the phase tracker's
  // candidates take the same sample's speed: one exp() for all of them, not one each). One thread: the cycle's.
  double at(double x_m, double direction, double speed_mps = 0.0) const noexcept {
    if (kind_ == Kind::unit) return 1.0;
    const double level = profiles_->at(x_m - offset_m_, direction);
    if (curve_.is_flat()) return level;
    if (!(memo_->speed_mps == speed_mps)) {
      memo_->speed_mps = speed_mps;
      memo_->factor = curve_.factor(speed_mps);
    }
    return level * memo_->factor + curve_.viscous_n_s_per_m * speed_mps;
  }
  double offset_m() const noexcept { return offset_m_; }
  const SpeedCurve& curve() const noexcept { return curve_; }

 private:
  enum class Kind { unit, by_position };
  FrictionShape(Kind kind, std::shared_ptr<const ProfileSet> profiles) : kind_(kind), profiles_(std::move(profiles)) {}
  Kind kind_;
  std::shared_ptr<const ProfileSet> profiles_;
  double offset_m_ = 0.0;
  SpeedCurve curve_;
  struct Memo {
    double speed_mps = std::numeric_limits<double>::quiet_NaN();
    double factor = 1.0;
  };
  std::shared_ptr<Memo> memo_;  // set with a curve (along())
};

// RT-safe: sgn with sgn(0) = 0, as in the paper.
constexpr double sgn(double v) noexcept { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

class FrictionObserver {
 public:
  // Setup: validates the parameters (k > 0, mu >= 1, m > 0, c_hat_min <= c^0 <= c_hat_max) and throws
  // std::invalid_argument.
  FrictionObserver(const ObserverParams& params, FrictionShape shape);

  // RT-safe. Takes the sample at the end of an interval of dt_s seconds over which force w_n was applied.
  // The first sample after construction or reset() only primes the observer. Returns c^.
  double update(double x_m, double v_mps, double w_n, double dt_s) noexcept;

  // RT-safe. Forget the previous sample (after a gap in the data); c^ is kept.
  void break_interval() noexcept { primed_ = false; }
  // RT-safe. Restart from a given c^, projected onto [c_hat_min, c_hat_max] (c^0 if it is not finite).
  void reset(double c_hat) noexcept {
    c_hat_ = std::isfinite(c_hat) ? std::clamp(c_hat, params_.c_hat_min, params_.c_hat_max) : params_.c_hat_initial;
    primed_ = false;
  }
  // How often a non-finite state reset the observer to c^0 (RT-safe read).
  std::uint64_t resets() const noexcept { return resets_; }

  // RT-safe. New gains k, mu (validated by the caller); c^ is kept and the next sample re-primes z.
  void set_gains(double k, double mu) noexcept {
    params_.k = k;
    params_.mu = mu;
    primed_ = false;
  }
  const ObserverParams& params() const noexcept { return params_; }

  double c_hat() const noexcept { return c_hat_; }
  // After an update() while moving: the friction the interval's data imply less the estimate before it,
  // f_s (c_obs - c^_{k-1}), N; 0 when nothing was learnt (at rest, first sample). RT-safe.
  double last_residual_n() const noexcept { return residual_n_; }
  const FrictionShape& shape() const noexcept { return shape_; }
  // RT-safe. The observer's shape (f_s, or 1) at x for motion in `direction`.
  double shape_at(double x_m, double direction, double speed_mps = 0.0) const noexcept {
    return shape_.at(x_m, direction, speed_mps);
  }
  // RT-safe. F^ = c^ sgn(v) f_s(x) (along the speed curve: c^ sgn(v) [f_s(x) s(|v|) + b |v|]): the friction the
  // compensation cancels.
  double friction_estimate_n(double x_m, double v_mps) const noexcept {
    const double s = sgn(v_mps);
    return c_hat_ * s * shape_.at(x_m, s, std::fabs(v_mps));
  }

 private:
  // |v|^p, with the paper's mu = 2 (p = 1, 2) without pow(). RT-safe.
  static double power(double speed, double p) noexcept {
    return p == 1.0 ? speed : (p == 2.0 ? speed * speed : std::pow(speed, p));
  }
  double speed_term(double v_mps) const noexcept { return params_.k * power(std::fabs(v_mps), params_.mu); }

  ObserverParams params_;
  FrictionShape shape_;
  double c_hat_ = 0.0;
  double z_ = 0.0;
  double x_prev_m_ = 0.0;
  double v_prev_mps_ = 0.0;
  double residual_n_ = 0.0;
  std::uint64_t resets_ = 0;
  bool primed_ = false;
};

}  // namespace tribo::control
