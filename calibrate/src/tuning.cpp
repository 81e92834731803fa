#include "tribo/calibrate/tuning.hpp"

#include <Eigen/Dense>

#include "sampled_axis.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tribo::calibrate {
namespace {
using cd = std::complex<double>;
using detail::check;
using detail::sample;
using detail::Sampled;
using detail::positive;
using detail::sampled_loop;
constexpr double kPi = 3.14159265358979323846;
constexpr double kLowestHz = 0.05;

double nyquist_hz(const AxisModel& a) { return 0.5 / a.period_s; }

// The loop's frequency grid, log-spaced from kLowestHz to the Nyquist frequency (where L is real).
// A two-mass axis gets points / 4 more within 20 % of its mode, whose peak is narrower than the grid's step.
std::vector<double> grid_hz(const AxisModel& a, int points) {
  std::vector<double> f(static_cast<std::size_t>(points));
  const double lo = std::log(kLowestHz), hi = std::log(nyquist_hz(a));
  for (int i = 0; i < points; ++i) f[static_cast<std::size_t>(i)] = std::exp(lo + (hi - lo) * i / (points - 1));
  const double mode_hz = (a.table_stuck && a.two_mass() ? std::sqrt(a.stiffness_n_per_m / a.motor_mass_kg)
                                                         : a.resonance_rad_s()) / (2.0 * kPi);
  if (mode_hz > 0.0) {
    const int extra = points / 4;
    for (int i = 0; i < extra; ++i) {
      const double hz = mode_hz * (0.8 + 0.4 * i / (extra - 1));
      if (hz > kLowestHz && hz < nyquist_hz(a)) f.push_back(hz);
    }
    std::sort(f.begin(), f.end());
  }
  return f;
}

// L's phase along the grid, unwrapped from its first point's (taken in (-360, 0] degrees).
std::vector<double> unwrapped_deg(const std::vector<cd>& l) {
  std::vector<double> phase(l.size());
  double previous = 0.0;
  for (std::size_t i = 0; i < l.size(); ++i) {
    double p = std::arg(l[i]) * 180.0 / kPi;
    if (i == 0) {
      if (p > 0.0) p -= 360.0;
    } else {
      while (p - previous > 180.0) p -= 360.0;
      while (p - previous < -180.0) p += 360.0;
    }
    phase[i] = previous = p;
  }
  return phase;
}

// Where along the grid's log-frequency a quantity crosses its level, between points i and i + 1.
double crossing_hz(const std::vector<double>& f, std::size_t i, double y0, double y1, double level) {
  const double t = (level - y0) / (y1 - y0);
  return std::exp(std::log(f[i]) + t * (std::log(f[i + 1]) - std::log(f[i])));
}

Margins margins_on(const AxisModel& a, const Gains& g, int points) {
  const std::vector<double> f = grid_hz(a, points);
  const Sampled d = sample(a);
  std::vector<cd> l(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) l[i] = sampled_loop(a, d, g, 2.0 * kPi * f[i]);
  const std::vector<double> phase = unwrapped_deg(l);
  Margins m;
  m.phase_margin_deg = 1e9;
  for (std::size_t i = 0; i + 1 < f.size(); ++i) {
    const double db0 = 20.0 * std::log10(std::abs(l[i])), db1 = 20.0 * std::log10(std::abs(l[i + 1]));
    if ((db0 >= 0.0) != (db1 >= 0.0)) {  // a gain crossover
      const double t = db0 / (db0 - db1);
      const double p = phase[i] + t * (phase[i + 1] - phase[i]);
      // The first crossover's margin is 180 + its phase, unwrapped from the low end (negative: unstable). A later
      // one, where a mode's peak pokes through 0 dB, is as safe as its phase is far from -180 + 360 n either way.
      double pm = 180.0 + p;
      if (m.crossover_hz > 0.0 || a.table_stuck) {  // (a stuck table's loop starts at a spring's 0 degrees)
        const double off = std::remainder(p + 180.0, 360.0);  // in [-180, 180]
        pm = std::fabs(off);
      }
      if (m.crossover_hz == 0.0 && db1 < 0.0) m.crossover_hz = crossing_hz(f, i, db0, db1, 0.0);
      if (pm < m.phase_margin_deg) {
        m.phase_margin_deg = pm;
        m.phase_margin_hz = crossing_hz(f, i, db0, db1, 0.0);
      }
    }
    // A -180 - 360 n crossing of the phase: how much more gain (|L| < 1 there) or less (|L| > 1: a loop that a
    // lower gain would destabilise) the loop takes.
    const double n0 = std::floor((phase[i] + 180.0) / 360.0), n1 = std::floor((phase[i + 1] + 180.0) / 360.0);
    if (n0 != n1) {
      const double level = 360.0 * std::max(n0, n1) - 180.0;
      const double t = (level - phase[i]) / (phase[i + 1] - phase[i]);
      const double db = db0 + t * (db1 - db0);
      if (std::fabs(db) < m.gain_margin_db) {
        m.gain_margin_db = std::fabs(db);
        m.gain_margin_hz = crossing_hz(f, i, phase[i], phase[i + 1], level);
      }
    }
  }
  // At the Nyquist frequency L is real: on the negative axis that is a -180 degree point too.
  if (const cd last = l.back(); last.real() < 0.0) {
    const double db = 20.0 * std::log10(std::abs(last));
    if (std::fabs(db) < m.gain_margin_db) {
      m.gain_margin_db = std::fabs(db);
      m.gain_margin_hz = f.back();
    }
  }
  m.spectral_radius = spectral_radius(a, g);
  m.stable_shape = m.crossover_hz > 0.0;
  if (!m.stable_shape) m.phase_margin_deg = 0.0;
  return m;
}

Gains pd_at(const AxisModel& a, double wc, double alpha, const NotchConfig& notch) {
  Gains g;
  g.notch = notch;
  g.kp_n_per_m = a.moving_mass_kg() * wc * wc / std::sqrt(1.0 + alpha * alpha);
  g.kd_n_s_per_m = g.kp_n_per_m * alpha / wc;
  return g;
}

double noise_n(const AxisModel& a, const Gains& g) {
  return a.encoder_resolution_m * (g.kp_n_per_m + g.kd_n_s_per_m / a.period_s);
}

bool meets(const Margins& m, const TuneGoals& goals) {
  return m.stable_shape && m.spectral_radius < 1.0 && m.phase_margin_deg >= goals.phase_margin_deg &&
         m.gain_margin_db >= goals.gain_margin_db;
}

// With the table stuck the loop sees a spring: below 1 at low frequencies (Kp under k), it may cross 0 dB only
// around the mode. Stable with the gain margin kept; its phase margin is not asked (the stuck table is a state
// the axis passes through, and the ballscrew's PD keeps 41 degrees there where the goal's 45 would cost a third
// of its bandwidth), but reported.
bool meets_stuck(const Margins& m, const TuneGoals& goals) {
  return m.spectral_radius < 1.0 && m.gain_margin_db >= goals.gain_margin_db;
}

// The axis with its table stuck, where that changes what the motor's encoder sees.
bool stuck_matters(const AxisModel& a) { return a.two_mass() && !a.encoder_at_table && !a.table_stuck; }
AxisModel stuck_of(AxisModel a) {
  a.table_stuck = true;
  return a;
}

constexpr int kSearchPoints = 1500;
constexpr double kStep = 1.02;  // the bandwidth search's step
}  // namespace

double disturbance_amplification(const AxisModel& axis, const Gains& gains, double w) {
  check(axis);
  return std::abs(detail::sampled_disturbance(axis, sample(axis), gains, w)) * axis.moving_mass_kg() * w * w;
}

Amplification disturbance_peak(const AxisModel& axis, const Gains& gains) {
  check(axis);
  const Sampled d = sample(axis);
  Amplification out;
  for (const double hz : grid_hz(axis, kSearchPoints)) {
    if (hz < 1.0) continue;
    const double w = 2.0 * kPi * hz;
    const double a = std::abs(detail::sampled_disturbance(axis, d, gains, w)) * axis.moving_mass_kg() * w * w;
    if (a > out.peak) out = {a, hz};
  }
  return out;
}

Margins margins(const AxisModel& axis, const Gains& gains) {
  check(axis);
  return margins_on(axis, gains, 6000);
}

Tuning tune(const AxisModel& axis, const TuneGoals& goals) {
  check(axis);
  if (!positive(goals.force_limit_n) || !positive(goals.noise_share)) {
    throw std::invalid_argument("tune: the force limit and the noise share must be > 0");
  }
  const double top = 2.0 * kPi * 0.5 * nyquist_hz(axis);
  // Without a notch, and on a two-mass axis with one at its mode (if asked and below the Nyquist frequency), of four
  // widths and two depths: narrow ones cost the least phase below the mode, wide shallow ones the least where the
  // axis with its table stuck rings.
  std::vector<NotchConfig> notches{NotchConfig{}};
  if (goals.notch && axis.two_mass() && axis.resonance_rad_s() < 0.9 * kPi / axis.period_s) {
    for (const double zeta : {0.25, 0.4, 0.6, 1.0}) {
      for (const double depth : {0.3, 0.5}) {
        NotchConfig at_mode;
        at_mode.hz = axis.resonance_rad_s() / (2.0 * kPi);
        at_mode.zeta = zeta;
        at_mode.depth = depth;
        notches.push_back(at_mode);
      }
    }
  }
  // Each notch at its highest bandwidth, of the PD zeros alpha.
  struct Candidate {
    double wc = 0.0, alpha = 0.0;
    Gains gains;
    Amplification amplification;
  };
  std::vector<Candidate> candidates;
  for (const NotchConfig& notch : notches) {
    Candidate best_here;
    for (const double alpha : {1.5, 2.0, 2.5, 3.0, 4.0, 5.0}) {
      // Up from 0.2 Hz: the first bandwidth that keeps the goals (a low one may not cross over at all: viscous
      // friction holds the loop gain below 1), then on until one does not.
      // Five steps at a time, then one at a time from the last that kept them (the same grid).
      auto ok = [&](double w) {
        const Gains g = pd_at(axis, w, alpha, notch);
        return noise_n(axis, g) <= goals.noise_share * goals.force_limit_n &&
               meets(margins_on(axis, g, kSearchPoints), goals) &&
               (!stuck_matters(axis) || meets_stuck(margins_on(stuck_of(axis), g, kSearchPoints), goals));
      };
      const double five = std::pow(kStep, 5);
      double wc = 0.0;
      for (double w = 2.0 * kPi * 0.2; w < top; w *= five) {
        if (ok(w)) {
          wc = w;
        } else if (wc > 0.0) {
          break;
        }
      }
      for (double w = wc * kStep; wc > 0.0 && w < top && ok(w); w *= kStep) wc = w;
      if (wc == 0.0) continue;
      // The search's grid is coarser than the final one: step down until the final one agrees.
      auto keeps = [&](double at) {
        const Gains g = pd_at(axis, at, alpha, notch);
        return meets(margins(axis, g), goals) &&
               (!stuck_matters(axis) || meets_stuck(margins(stuck_of(axis), g), goals));
      };
      while (wc > 2.0 * kPi * 0.2 && !keeps(wc)) wc /= kStep;
      if (!keeps(wc)) continue;
      if (wc > best_here.wc) best_here = {wc, alpha, pd_at(axis, wc, alpha, notch), {}};
    }
    if (best_here.wc == 0.0) continue;
    best_here.amplification = disturbance_peak(axis, best_here.gains);
    candidates.push_back(best_here);
  }
  if (candidates.empty()) {
    throw std::invalid_argument("tune: no PD gains keep the margins asked even at 0.2 Hz: check the model (its "
                                "delay against its period, above all)");
  }
  // The highest bandwidth; or, of the notches (a filter, not a gain), the one whose loop amplifies a force on the
  // table least, friction's where the compensation leaves it (ties: the higher bandwidth).
  auto widest = std::max_element(candidates.begin(), candidates.end(),
                                 [](const Candidate& a, const Candidate& b) { return a.wc < b.wc; });
  auto chosen = widest;
  if (goals.least_amplification) {
    chosen = std::min_element(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
      return a.amplification.peak < b.amplification.peak ||
             (a.amplification.peak == b.amplification.peak && a.wc > b.wc);
    });
  }
  Tuning best;
  const double best_wc = chosen->wc;
  best.alpha = chosen->alpha;
  best.gains = chosen->gains;
  best.amplification = chosen->amplification;
  if (candidates.size() > 1) {
    auto notch_name = [](const NotchConfig& n) {
      char s[64];
      if (n.on()) {
        std::snprintf(s, sizeof s, "the notch of zeta %.2g, depth %.2g", n.zeta, n.depth);
      } else {
        std::snprintf(s, sizeof s, "the PD alone");
      }
      return std::string(s);
    };
    char choice[400];
    const std::size_t with_notch = static_cast<std::size_t>(std::count_if(
        candidates.begin(), candidates.end(), [](const Candidate& c) { return c.gains.notch.on(); }));
    const char* pd_alone = with_notch < candidates.size() ? "the PD alone and " : "";
    if (chosen == widest) {
      std::snprintf(choice, sizeof choice, "of %s%zu notches, each at its highest bandwidth, %s: the highest (%.1f "
                    "Hz), its loop amplifying a force on the table %.2f times a free mass's at its peak (%.0f Hz)",
                    pd_alone, with_notch, notch_name(chosen->gains.notch).c_str(),
                    margins(axis, chosen->gains).crossover_hz, chosen->amplification.peak, chosen->amplification.hz);
    } else {
      std::snprintf(choice, sizeof choice, "of %s%zu notches, each at its highest bandwidth, %s: its loop amplifies a "
                    "force on the table least, %.2f times a free mass's at its peak (%.0f Hz); the highest "
                    "bandwidth, %.1f Hz with %s, %.2f", pd_alone, with_notch, notch_name(chosen->gains.notch).c_str(),
                    chosen->amplification.peak, chosen->amplification.hz, margins(axis, widest->gains).crossover_hz,
                    notch_name(widest->gains.notch).c_str(), widest->amplification.peak);
    }
    best.choice = choice;
  }
  best.margins = margins(axis, best.gains);
  best.noise_n = noise_n(axis, best.gains);
  best.stuck_checked = stuck_matters(axis);
  if (best.stuck_checked) best.stuck_margins = margins(stuck_of(axis), best.gains);
  // What the next step up breaks.
  const Gains next = pd_at(axis, best_wc * kStep, best.alpha, best.gains.notch);
  const Margins up = margins_on(axis, next, kSearchPoints);
  const Margins up_stuck = stuck_matters(axis) ? margins_on(stuck_of(axis), next, kSearchPoints) : Margins{};
  char why[320];
  const double wr_hz = axis.resonance_rad_s() / (2.0 * kPi);
  if (best_wc * kStep >= top) {
    best.limit = "period";
    std::snprintf(why, sizeof why, "the search stops at a quarter of the sampling rate (%.0f Hz)", top / (2 * kPi));
  } else if (noise_n(axis, next) > goals.noise_share * goals.force_limit_n) {
    best.limit = "encoder noise";
    std::snprintf(why, sizeof why, "one encoder count would move the command by %.1f N, above %.0f %% of the %.0f N "
                  "limit", noise_n(axis, next), 100.0 * goals.noise_share, goals.force_limit_n);
  } else if (stuck_matters(axis) && meets(up, goals) && !meets_stuck(up_stuck, goals)) {
    const Margins& su = up_stuck;
    best.limit = "resonance";
    std::snprintf(why, sizeof why, "a step up, the axis with its table stuck (the motor on the screw, %.0f Hz) "
                  "would keep %.1f dB of gain margin at %.1f Hz%s", std::sqrt(axis.stiffness_n_per_m /
                  axis.motor_mass_kg) / (2.0 * kPi), su.gain_margin_db, su.gain_margin_hz,
                  su.spectral_radius < 1.0 ? "" : ", unstable");
  } else if (up.gain_margin_db < goals.gain_margin_db) {
    const bool at_mode = wr_hz > 0.0 && up.gain_margin_hz > 0.5 * wr_hz && up.gain_margin_hz < 2.0 * wr_hz;
    best.limit = at_mode ? "resonance" : "delay";
    std::snprintf(why, sizeof why, "a step up, the gain margin would be %.1f dB at %.1f Hz (%s)", up.gain_margin_db,
                  up.gain_margin_hz, at_mode ? "the axial mode" : "where the delay's lag reaches -180 degrees");
  } else {
    AxisModel rigid = axis;
    rigid.stiffness_n_per_m = 0.0;
    const bool rigid_fails = !meets(margins_on(rigid, next, kSearchPoints), goals);
    best.limit = rigid_fails || !axis.two_mass() ? "delay" : "resonance";
    std::snprintf(why, sizeof why, "a step up, the phase margin would be %.1f degrees at %.1f Hz (%s)",
                  up.phase_margin_deg, up.phase_margin_hz,
                  best.limit == "delay" ? "a rigid table with the same delay fails there too"
                                        : "the rigid table would keep it: the axial mode takes it");
  }
  best.why = why;
  return best;
}

std::vector<BodePoint> bode(const AxisModel& axis, const Gains& gains, int points) {
  check(axis);
  const std::vector<double> f = grid_hz(axis, std::max(points, 2));
  const Sampled d = sample(axis);
  std::vector<cd> l(f.size()), g(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    l[i] = sampled_loop(axis, d, gains, 2.0 * kPi * f[i]);
    g[i] = plant_response(axis, 2.0 * kPi * f[i]) * axis.moving_mass_kg() * (2.0 * kPi) * (2.0 * kPi);
  }
  const std::vector<double> lp = unwrapped_deg(l), gp = unwrapped_deg(g);
  std::vector<BodePoint> out(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    out[i] = {f[i], 20.0 * std::log10(std::abs(l[i])), lp[i], 20.0 * std::log10(std::abs(g[i])), gp[i]};
  }
  return out;
}

}  // namespace tribo::calibrate
