#pragma once
// Stage 1 of the cycle (stages.hpp): the friction estimate c^, the scheme's observer or its best phase candidate.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "tribo/common/param_registry.hpp"
#include "tribo/common/profile.hpp"
#include "tribo/control/observer.hpp"

namespace tribo::control {

// The observer's force input w (eq. (8)).
enum class ObserverInput {
  command,  // the controller's previous command: the paper's (its simulation applies u at once; right without delay)
  applied,  // the force the plant reports applied over the sample's interval (beyond the paper: right with delay)
};
constexpr std::array<const char*, 2> choice_names(ObserverInput) { return {"command", "applied"}; }

// What the stages learn from, of one sample: the sample's position, its velocity as the stages see it (0 within
// the velocity deadband), the force w applied over the interval that ends at it (observer_input_n) and that
// interval; gap: the sample does not follow the previous one (the observers and the learner only prime on it).
struct StageSample {
  double x_m = 0.0;
  double v_mps = 0.0;
  double w_n = 0.0;
  double dt_s = 0.0;
  bool gap = false;
};

// RT-safe. w for the observer and the learner.
constexpr double observer_input_n(ObserverInput input, double applied_n, double last_command_n) noexcept {
  return input == ObserverInput::applied ? applied_n : last_command_n;
}

struct EstimatorConfig {
  ObserverParams observer;
  ObserverInput input = ObserverInput::command;
  // The observers' c^ is projected onto [0, c_hat_max] (observer.hpp). For the profile schemes c^ is the ratio of
  // the friction to the model profile f_s(x), so the bound is dimensionless; the constant scheme's c^ is a force,
  // bounded by c_hat_max times the profile's mean (or by the force limit without a profile: friction the motor
  // could not overcome is not a plausible estimate).
  double c_hat_max = 4.0;
  // Phase tracking (Phillips and Ballou's problem: the profile's phase relative to the table shifts). With
  // phase_candidates = K > 0 the profile schemes run K observers on the profile moved by (j - K/2) period / K
  // each, score each by its friction residual (exponentially weighted over phase_memory_s of motion: a sample
  // slower than kTrackSpeedMps counts in proportion, a contact creeping at rest not at all) and use the best;
  // 0 = off (the paper's).
  int phase_candidates = 0;
  double phase_memory_s = 0.5;
  // The friction map's speed curve (common/friction_map.hpp) the profile schemes' shape follows: flat (the paper's)
  // unless set, from a calibration's friction.yaml or by hand.
  SpeedCurve map;

  static param::Section<EstimatorConfig> param_specs() {
    using E = EstimatorConfig;
    return param::Section<E>()
        .with(&E::observer, ObserverParams::param_specs())
        .with(&E::map, SpeedCurve::param_specs())
        .add(param::number(&E::c_hat_max, "c_hat_max", "1", 1e-3, 1e6,
            "projection of the observer: c^ stays in [0, c_hat_max] (the friction over the model profile; the "
            "constant scheme's c^, a force, in [0, c_hat_max x mean f_s]); a non-finite state resets it and faults"))
        .add(param::choice(&E::input, "observer_input",
            "the observer's force input w: the controller's previous command (the paper's, right only without "
            "delay) or what the plant reports applied over the sample's interval (right with delay)"))
        .add(param::number(&E::phase_candidates, "phase_candidates", "1", 0, 4096,
            "phase tracking: K observers on the profile shifted by (j - K/2) period / K, the best by its friction "
            "residual is used; 0 = off"))
        .add(param::number(&E::phase_memory_s, "phase_memory_s", "s", 1e-3, 1e3,
            "phase tracking: residuals are weighted over this much time in motion"));
  }
};

class FrictionEstimator {
 public:
  // Setup: one observer per scheme (a scheme switch allocates nothing; none for the profile schemes without a
  // profile) and the phase candidates. Throws std::invalid_argument with what to fix.
  FrictionEstimator(const EstimatorConfig& config, Scheme scheme, const ProfileSet& profiles, double force_limit_n);

  // RT-safe. The sample at the end of an interval (StageSample). learn false (the presliding gate closed): the
  // observer neither learns nor forgets, and the next sample that may learn starts a fresh interval.
  void update(const StageSample& s, bool learn) noexcept;

  // RT-safe. The observer in use (the scheme's, or the best phase candidate); nullptr for Scheme::none.
  const FrictionObserver* observer() const noexcept;
  // RT-safe. c^ of the observer in use, NaN for Scheme::none.
  double c_hat() const noexcept {
    const FrictionObserver* o = observer();
    return o ? o->c_hat() : std::numeric_limits<double>::quiet_NaN();
  }
  // RT-safe. Non-finite states of the observers in use that were reset to c^0, so far.
  std::uint64_t resets() const noexcept;
  Scheme scheme() const noexcept { return scheme_; }
  // Mean of f_s over the model profile, N (1 without a profile): converts c^ between the constant and profile
  // schemes.
  double mean_shape_n() const noexcept { return mean_shape_n_; }
  // The unit of the scheme's shape in newtons of the profile's mean: 1 for constant (shape 1), mean f_s otherwise.
  double shape_mean() const noexcept { return scheme_ == Scheme::constant ? 1.0 : mean_shape_n_; }
  // The profile's offset the phase tracker uses now, m (0 without tracking).
  double phase_offset_m() const noexcept {
    const FrictionObserver* o = observer();
    return o ? o->shape().offset_m() : 0.0;
  }

  // RT-safe. Driving (re)starts: every observer re-primes and keeps its c^, or restarts from c^0.
  void start(bool reset_to_initial) noexcept;
  // RT-safe. The next sample starts a fresh interval (a non-finite sample was refused).
  void break_interval() noexcept;
  // RT-safe. Switch scheme and observer gains, bumpless: the new scheme's observers start from the friction level
  // in newtons the old one had learnt.
  void retune(Scheme scheme, double k, double mu) noexcept;
  // RT-safe. Take another controller's c^ (a hot standby); the next update() re-primes. Ignores a non-finite c^.
  void adopt(double c_hat) noexcept;

 private:
  // One scheme's observers: the single one, and (profile schemes with phase tracking) its candidates.
  struct Track {
    std::optional<FrictionObserver> single;
    std::vector<FrictionObserver> candidates;
    std::vector<double> costs;
    std::size_t best = 0;
    FrictionObserver* in_use() noexcept { return candidates.empty() ? (single ? &*single : nullptr) : &candidates[best]; }
    const FrictionObserver* in_use() const noexcept {
      return candidates.empty() ? (single ? &*single : nullptr) : &candidates[best];
    }
  };
  static std::size_t index(Scheme s) noexcept { return static_cast<std::size_t>(s); }
  Track& track() noexcept { return tracks_[index(scheme_)]; }
  const Track& track() const noexcept { return tracks_[index(scheme_)]; }
  ObserverParams observer_params(Scheme scheme, const ProfileSet& profiles, double force_limit_n) const;
  // Updates the candidates of the scheme in use and picks the best. RT-safe.
  void track_phase(Track& t, double x_m, double v_mps, double w_n, double dt_s) noexcept;
  template <typename F>
  void for_each_observer(F f) noexcept {
    for (auto& t : tracks_) {
      if (t.single) f(*t.single);
      for (auto& o : t.candidates) f(o);
    }
  }

  // A candidate takes over from the one in use only below this share of its cost: a little hysteresis, so that two
  // candidates of equal cost do not take turns.
  static constexpr double kSwitchCostRatio = 0.98;
  // The speed from which the phase tracker's memory counts a sample in full (below it in proportion): sliding.
  static constexpr double kTrackSpeedMps = 1e-3;
  EstimatorConfig config_;
  Scheme scheme_;
  Scheme configured_scheme_;  // the scheme c^0 is given in
  double mean_shape_n_ = 1.0;
  std::array<Track, 4> tracks_;  // by Scheme
};

}  // namespace tribo::control
