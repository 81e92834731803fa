// The loop's gains from the axis model (calibrate/tuning.hpp): the margins against their closed form on a rigid
// table, and on the two-mass ballscrew the gains tune() picks keep them, with the limit it names; the margins are
// the true model's: the simulated axis (plant/table_model.hpp) settles with the gains scaled to 0.8 of the gain
// margin and rings up at 1.25 of it.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "tribo/calibrate/tuning.hpp"
#include "tribo/control/pd.hpp"
#include "tribo/plant/table_model.hpp"

using namespace tribo;
using tribo::calibrate::AxisModel;
using tribo::calibrate::Gains;

namespace {
// config/ballscrew-two-mass.yaml's axis, without friction.
AxisModel ballscrew() {
  AxisModel a;
  a.motor_mass_kg = 8.0;
  a.table_mass_kg = 12.0;
  const double w = 2.0 * M_PI * 150.0;
  a.stiffness_n_per_m = w * w / (1.0 / 8.0 + 1.0 / 12.0);
  a.damping_n_s_per_m = 2.0 * 0.03 * std::sqrt(a.stiffness_n_per_m * 4.8);
  a.period_s = 1e-3;
  return a;
}

// The same as tribo tune takes it: 100 us of delay, the velocity by differences of a 0.5 um encoder.
AxisModel ballscrew_as_tuned() {
  AxisModel a = ballscrew();
  a.delay_s = 100e-6;
  a.encoder_resolution_m = 0.5e-6;
  return a;
}

// The largest |x - target| over the last 0.2 s of 1.5 s, the loop run every period on the simulated axis (its
// command taking effect the model's delay after the sample and held, as the lockstep plant does; the velocity the
// model's own, or the position's difference over the period for a model with an encoder), from a 1 mm step.
double residual_m(const AxisModel& a, const Gains& g, bool stuck = false) {
  plant::TableParams p;
  p.mass_kg = a.table_mass_kg;
  p.motor_mass_kg = a.motor_mass_kg;
  p.screw_stiffness_n_per_m = a.stiffness_n_per_m;
  p.screw_damping_n_s_per_m = a.damping_n_s_per_m;
  p.c = stuck ? 1e6 : 0.0;  // stuck: a breakaway of 1 MN holds the table whatever the screw pushes
  p.travel_min_m = -10.0;
  p.travel_max_m = 10.0;
  plant::TableModel t(p, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {1.0})), 0.0);
  control::NotchFilter notch(g.notch, a.period_s);  // the controller's own filter
  double worst = 0.0, u_before = 0.0, x_before = 0.0;
  for (int i = 0; i < 1500; ++i) {
    const double x = t.position_m();
    const double v = a.encoder_resolution_m > 0.0 ? (x - x_before) / a.period_s : t.velocity_mps();
    x_before = x;
    const double u = std::clamp(notch.step(-g.kp_n_per_m * (x - 1e-3) - g.kd_n_s_per_m * v), -1e6, 1e6);
    if (a.delay_s > 0.0) t.advance(a.delay_s, u_before);
    t.advance(a.period_s - a.delay_s, u);
    u_before = u;
    // Free, the axis settles at the target; stuck, the motor where the PD's pull balances the screw's.
    const double target = stuck ? 1e-3 * g.kp_n_per_m / (g.kp_n_per_m + a.stiffness_n_per_m) : 1e-3;
    const double off = std::fabs(t.position_m() - target);
    if (!std::isfinite(off)) return INFINITY;  // it rang up past what a double holds
    if (i >= 1300) worst = std::max(worst, off);
  }
  return worst;
}
}  // namespace

TEST(Tuning, TheSampledLoopOfAPdOnARigidTableIsItsClosedForm) {
  // Zero delay, the velocity exact: the hold equivalent of 1 / (m s^2) gives
  // L(z) = Kp T^2 (z + 1) / (2 m (z - 1)^2) + Kd T / (m (z - 1)).
  AxisModel a;
  a.table_mass_kg = 20.0;
  const double m = 20.0, T = a.period_s;
  const Gains g{200000.0, 3000.0, {}};
  auto closed = [&](double w) {
    const std::complex<double> z = std::exp(std::complex<double>(0.0, w * T));
    return g.kp_n_per_m * T * T * (z + 1.0) / (2.0 * m * (z - 1.0) * (z - 1.0)) + g.kd_n_s_per_m * T / (m * (z - 1.0));
  };
  for (const double hz : {0.1, 3.0, 17.0, 80.0, 310.0, 499.0}) {
    const std::complex<double> got = calibrate::loop_response(a, g, 2.0 * M_PI * hz), want = closed(2.0 * M_PI * hz);
    EXPECT_NEAR(std::abs(got - want) / std::abs(want), 0.0, 1e-9) << hz << " Hz";
  }
  // The margins from it: the crossover by bisection, the -180 degree point at Nyquist, where L = -Kd T / (2 m).
  double lo = 1.0, hi = M_PI / T;
  for (int i = 0; i < 200; ++i) {
    const double w = 0.5 * (lo + hi);
    (std::abs(closed(w)) > 1.0 ? lo : hi) = w;
  }
  const calibrate::Margins got = calibrate::margins(a, g);
  EXPECT_NEAR(got.crossover_hz, lo / (2.0 * M_PI), 1e-3 * lo / (2.0 * M_PI));
  EXPECT_NEAR(got.phase_margin_deg, 180.0 + std::arg(closed(lo)) * 180.0 / M_PI, 0.05);
  EXPECT_NEAR(got.gain_margin_db, -20.0 * std::log10(g.kd_n_s_per_m * T / (2.0 * m)), 1e-6);
  EXPECT_NEAR(got.gain_margin_hz, 500.0, 1e-9);
  EXPECT_LT(got.spectral_radius, 1.0);
}

TEST(Tuning, OnTheTwoMassBallscrewItKeepsTheMarginsAndTheTrueAxisAgrees) {
  const AxisModel a = ballscrew();
  const calibrate::Tuning t = calibrate::tune(a, {});
  EXPECT_GE(t.margins.phase_margin_deg, 45.0);
  EXPECT_GE(t.margins.gain_margin_db, 6.0);
  EXPECT_EQ(t.limit, "resonance") << t.why;
  std::printf("tuned: Kp %.0f N/m, Kd %.0f N s/m (alpha %.1f): crossover %.2f Hz, phase margin %.1f deg at %.1f Hz, "
              "gain margin %.2f dB at %.1f Hz; limit %s: %s\n", t.gains.kp_n_per_m, t.gains.kd_n_s_per_m, t.alpha,
              t.margins.crossover_hz, t.margins.phase_margin_deg, t.margins.phase_margin_hz, t.margins.gain_margin_db,
              t.margins.gain_margin_hz, t.limit.c_str(), t.why.c_str());
  EXPECT_GT(t.margins.crossover_hz, 10.0) << "above the hand-set 4 and 10 Hz loops";
  // The simulated axis: settled with the gains tuned, and where the model's closed loop turns unstable (its poles'
  // radius through 1, scaling both gains), so does the axis: settled at 0.9 of that scale, ringing up at 1.1.
  auto scaled = [&](double f) { return Gains{t.gains.kp_n_per_m * f, t.gains.kd_n_s_per_m * f, t.gains.notch}; };
  double lo = 1.0, hi = 100.0;
  ASSERT_GT(calibrate::spectral_radius(a, scaled(hi)), 1.0);
  for (int i = 0; i < 60; ++i) {
    const double f = std::sqrt(lo * hi);
    (calibrate::spectral_radius(a, scaled(f)) < 1.0 ? lo : hi) = f;
  }
  EXPECT_NEAR(20.0 * std::log10(lo), t.margins.gain_margin_db, 0.1) << "the gain margin is where it turns unstable";
  EXPECT_LT(residual_m(a, t.gains), 1e-9);
  EXPECT_LT(residual_m(a, scaled(0.9 * lo)), 1e-6);
  EXPECT_GT(residual_m(a, scaled(1.1 * lo)), 1e-3);
}

// A notch at the mode lets the PD's bandwidth past where the mode held it, and the tuner keeps the loop stable
// with the table stuck too (the motor alone on the screw, as at rest and at each reversal): a notch that takes
// the free axis's margin can still ring the stuck one up. The stuck model's stability boundary is the simulated
// stuck axis's: settled at 0.9 of it, ringing at 1.1.
TEST(Tuning, ANotchAtTheModeRaisesTheBandwidthAndTheLoopStaysStableWithTheTableStuck) {
  const AxisModel a = ballscrew_as_tuned();
  calibrate::TuneGoals pd_alone;
  pd_alone.notch = false;
  const calibrate::Tuning with = calibrate::tune(a, {}), without = calibrate::tune(a, pd_alone);
  std::printf("PD alone %.1f Hz, with the notch (%.0f Hz, zeta %.2f, depth %.2f) %.1f Hz; stuck: poles within %.3f, "
              "gain margin %.1f dB\n", without.margins.crossover_hz, with.gains.notch.hz, with.gains.notch.zeta,
              with.gains.notch.depth, with.margins.crossover_hz, with.stuck_margins.spectral_radius,
              with.stuck_margins.gain_margin_db);
  EXPECT_FALSE(without.gains.notch.on());
  ASSERT_TRUE(with.gains.notch.on());
  EXPECT_NEAR(with.gains.notch.hz, a.resonance_rad_s() / (2.0 * M_PI), 1e-9);
  EXPECT_GT(with.margins.crossover_hz, 1.5 * without.margins.crossover_hz);
  ASSERT_TRUE(with.stuck_checked);
  EXPECT_LT(with.stuck_margins.spectral_radius, 1.0);
  EXPECT_GE(with.stuck_margins.gain_margin_db, 6.0);
  EXPECT_LT(residual_m(a, with.gains), 1e-9) << "free";
  EXPECT_LT(residual_m(a, with.gains, true), 1e-9) << "stuck";
  AxisModel stuck = a;
  stuck.table_stuck = true;
  auto scaled = [&](double f) {
    return Gains{with.gains.kp_n_per_m * f, with.gains.kd_n_s_per_m * f, with.gains.notch};
  };
  double lo = 1.0, hi = 100.0;
  ASSERT_GT(calibrate::spectral_radius(stuck, scaled(hi)), 1.0);
  for (int i = 0; i < 60; ++i) {
    const double f = std::sqrt(lo * hi);
    (calibrate::spectral_radius(stuck, scaled(f)) < 1.0 ? lo : hi) = f;
  }
  EXPECT_LT(residual_m(a, scaled(0.9 * lo), true), 1e-6);
  EXPECT_GT(residual_m(a, scaled(1.1 * lo), true), 1e-3);
}

namespace {
// The table's steady response to a force on it, f_k = sin(w kT) held over each period, the PD closed around the
// axis every period (the command taking effect the model's delay late, velocity by differences of the encoder's
// position as tribo tune takes it): the two masses integrated with RK4 at 20 us, the controller's notch, the
// response's amplitude at w by correlation over the last whole periods, against a free mass: |x_2| m w^2.
double simulated_amplification(const AxisModel& a, const Gains& g, double hz) {
  const double w = 2.0 * M_PI * hz, m1 = a.motor_mass_kg, m2 = a.table_mass_kg, k = a.stiffness_n_per_m,
               c = a.damping_n_s_per_m;
  double x1 = 0, v1 = 0, x2 = 0, v2 = 0, u_before = 0.0, y_before = 0.0, re = 0.0, im = 0.0;
  control::NotchFilter notch(g.notch, a.period_s);
  auto integrate = [&](double dt, double u, double f) {
    const int n = std::max(1, static_cast<int>(std::ceil(dt / 20e-6)));
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
      auto d = [&](const std::array<double, 4>& s) {
        const double screw = k * (s[0] - s[2]) + c * (s[1] - s[3]);
        return std::array<double, 4>{s[1], (u - screw) / m1, s[3], (screw + f - a.viscous_n_s_per_m * s[3]) / m2};
      };
      const std::array<double, 4> s0{x1, v1, x2, v2};
      auto plus = [](std::array<double, 4> s, const std::array<double, 4>& ds, double t) {
        for (int j = 0; j < 4; ++j) s[j] += t * ds[j];
        return s;
      };
      const auto k1 = d(s0), k2 = d(plus(s0, k1, h / 2)), k3 = d(plus(s0, k2, h / 2)), k4 = d(plus(s0, k3, h));
      for (int j = 0; j < 4; ++j) {
        const double step = h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        (j == 0 ? x1 : j == 1 ? v1 : j == 2 ? x2 : v2) += step;
      }
    }
  };
  const int samples = 4000;
  const int periods_kept = static_cast<int>(std::floor(2000 * a.period_s * hz));  // whole periods of the last 2 s
  const int first_kept = samples - static_cast<int>(std::lround(periods_kept / (hz * a.period_s)));
  for (int i = 0; i < samples; ++i) {
    const double t = i * a.period_s, y = x1;
    const double v = (y - y_before) / a.period_s;
    y_before = y;
    const double u = notch.step(-g.kp_n_per_m * y - g.kd_n_s_per_m * v);
    const double f = std::sin(w * t);
    if (i >= first_kept) {
      re += x2 * std::cos(w * t);
      im += x2 * std::sin(w * t);
    }
    integrate(a.delay_s, u_before, f);
    integrate(a.period_s - a.delay_s, u, f);
    u_before = u;
  }
  const double amplitude = 2.0 * std::hypot(re, im) / (samples - first_kept);
  return amplitude * a.moving_mass_kg() * w * w;
}
}  // namespace

// The loop's amplification of a force on the table (friction's) is the simulated axis's, below the loop's
// bandwidth, at its hump and at the mode.
TEST(Tuning, TheAmplificationOfAForceOnTheTableIsTheSimulatedAxiss) {
  const AxisModel a = ballscrew_as_tuned();
  const calibrate::Tuning t = calibrate::tune(a, {});
  for (const double hz : {5.0, 30.0, 65.0, 120.0, 165.0}) {
    const double model = calibrate::disturbance_amplification(a, t.gains, 2.0 * M_PI * hz);
    const double simulated = simulated_amplification(a, t.gains, hz);
    std::printf("%.0f Hz: model %.4f, simulated %.4f\n", hz, model, simulated);
    EXPECT_NEAR(model, simulated, 0.02 * simulated) << hz << " Hz";
  }
  const calibrate::Amplification peak = calibrate::disturbance_peak(a, t.gains);
  EXPECT_NEAR(peak.peak, t.amplification.peak, 1e-12);
  EXPECT_GE(peak.peak, calibrate::disturbance_amplification(a, t.gains, 2.0 * M_PI * peak.hz * 1.05));
  EXPECT_GE(peak.peak, calibrate::disturbance_amplification(a, t.gains, 2.0 * M_PI * peak.hz / 1.05));
}

// Of the notches, each at its highest bandwidth, tune() takes the one whose loop amplifies a force on the table
// least; asked for the highest bandwidth, the widest. On a rigid table there is nothing to choose.
TEST(Tuning, OnATwoMassAxisTheNotchIsTheOneThatAmplifiesAForceOnTheTableLeast) {
  const AxisModel a = ballscrew_as_tuned();
  calibrate::TuneGoals widest_goals;
  widest_goals.least_amplification = false;
  const calibrate::Tuning least = calibrate::tune(a, {}), widest = calibrate::tune(a, widest_goals);
  std::printf("least: %.1f Hz, zeta %.2f depth %.2f, peak %.3f at %.0f Hz; widest: %.1f Hz, zeta %.2f depth %.2f, "
              "peak %.3f at %.0f Hz\n%s\n", least.margins.crossover_hz, least.gains.notch.zeta, least.gains.notch.depth,
              least.amplification.peak, least.amplification.hz, widest.margins.crossover_hz, widest.gains.notch.zeta,
              widest.gains.notch.depth, widest.amplification.peak, widest.amplification.hz, least.choice.c_str());
  ASSERT_TRUE(least.gains.notch.on());
  EXPECT_LT(least.amplification.peak, widest.amplification.peak);
  EXPECT_LE(least.margins.crossover_hz, widest.margins.crossover_hz);
  EXPECT_GE(least.margins.phase_margin_deg, 45.0);
  EXPECT_GE(least.margins.gain_margin_db, 6.0);
  EXPECT_GE(least.stuck_margins.gain_margin_db, 6.0);
  EXPECT_NE(least.choice.find("least"), std::string::npos) << least.choice;
  // The PD alone, each notch's own best: none amplifies less than the one taken.
  calibrate::TuneGoals pd_alone;
  pd_alone.notch = false;
  EXPECT_LT(least.amplification.peak, calibrate::tune(a, pd_alone).amplification.peak);

  AxisModel rigid;
  rigid.table_mass_kg = 20.0;
  rigid.delay_s = 100e-6;
  const calibrate::Tuning r_least = calibrate::tune(rigid, {}), r_widest = calibrate::tune(rigid, widest_goals);
  EXPECT_EQ(r_least.gains.kp_n_per_m, r_widest.gains.kp_n_per_m);
  EXPECT_EQ(r_least.gains.kd_n_s_per_m, r_widest.gains.kd_n_s_per_m);
  EXPECT_TRUE(r_least.choice.empty());
}

TEST(Tuning, ARigidTableIsLimitedByTheDelayAndACoarseEncoderByItsNoise) {
  AxisModel a;
  a.table_mass_kg = 20.0;
  a.delay_s = 0.5e-3;
  EXPECT_EQ(calibrate::tune(a, {}).limit, "delay");
  a.encoder_resolution_m = 50e-6;
  const calibrate::Tuning coarse = calibrate::tune(a, {});
  EXPECT_EQ(coarse.limit, "encoder noise") << coarse.why;
  EXPECT_LE(coarse.noise_n, 0.05 * 1000.0);
}

TEST(Tuning, AModelThatIsNoneIsRefusedWithWhatIsWrong) {
  AxisModel a = ballscrew();
  a.motor_mass_kg = 0.0;
  EXPECT_THROW(calibrate::tune(a, {}), std::invalid_argument);
  a = ballscrew();
  a.period_s = -1.0;
  EXPECT_THROW(calibrate::margins(a, {1.0, 1.0, {}}), std::invalid_argument);
}
