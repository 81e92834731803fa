// The LuGre table (plant/table_model.hpp, friction_model = lugre) against the model's known properties: the steady
// friction at constant speed is the Stribeck curve, presliding below breakaway is elastic and springs back, the
// integration converges as the step shrinks, and the Coulomb model is untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "tribo/plant/table_model.hpp"

using namespace tribo;
using tribo::plant::FrictionModel;
using tribo::plant::TableModel;
using tribo::plant::TableParams;

namespace {
ProfileSet flat(double f) { return ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {f})); }

// The paper's table (m = 1 kg) with presliding of about 0.5 mm at 50 N.
TableParams lugre(double sigma0 = 1e5) {
  TableParams p;
  p.mass_kg = 1.0;
  p.friction_model = FrictionModel::lugre;
  p.lugre_sigma0_n_per_m = sigma0;
  p.lugre_sigma1_n_s_per_m = 2.0 * std::sqrt(sigma0 * p.mass_kg) * 0.5;  // bristle damping ratio 0.5
  p.lugre_damping_speed_mps = 1e-2;
  return p;
}
}  // namespace

TEST(LuGre, AtConstantSpeedTheFrictionIsTheStribeckCurve) {
  TableParams p = lugre();
  p.static_ratio = 1.25;
  p.coulomb_ratio = 0.8;
  p.stribeck_velocity_mps = 0.02;
  p.viscous_n_s_per_m = 100.0;
  const double f = 50.0;
  for (double u : {45.0, 60.0, 90.0}) {
    TableModel t(p, flat(f), 0.0);
    for (int i = 0; i < 1000; ++i) t.advance(1e-3, u);  // 1 s: the terminal speed is reached in m / sigma_2 = 10 ms
    const double v = t.velocity_mps();
    const double q = v / p.stribeck_velocity_mps;
    const double stribeck = f * (p.coulomb_ratio + (p.static_ratio - p.coulomb_ratio) * std::exp(-q * q)) +
                            p.viscous_n_s_per_m * v;
    ASSERT_GT(v, 0.0) << "u = " << u << " is above the Coulomb level: the table slides";
    EXPECT_NEAR(t.friction_force_n(u), stribeck, 1e-3 * stribeck) << "u = " << u;
    EXPECT_NEAR(t.friction_force_n(u), u, 1e-3 * u) << "at constant speed friction balances the force";
    EXPECT_NEAR(t.bristle_m() * p.lugre_sigma0_n_per_m, stribeck - p.viscous_n_s_per_m * v, 1e-3 * stribeck)
        << "the bristle holds g(v)";
  }
}

TEST(LuGre, BelowBreakawayTheTableMovesElasticallyAndSpringsBackOnRelease) {
  const TableParams p = lugre();
  const double f = 50.0;
  for (double fraction : {0.05, 0.1, 0.2}) {
    const double u = fraction * f;
    TableModel t(p, flat(f), 0.0);
    // Loaded and released slowly (ramps of 300 ms against the bristle's 20 ms period): quasi-static, so the
    // table follows the bristle's curves rather than ringing past them.
    for (int i = 0; i < 300; ++i) t.advance(1e-3, u * (i + 1) / 300.0);
    for (int i = 0; i < 100; ++i) t.advance(1e-3, u);
    const double x_loaded = t.position_m();
    // The bristle's loading curve z(x) = (g / sigma_0)(1 - exp(-sigma_0 x / g)): at rest sigma_0 z = u.
    const double expected = -(f / p.lugre_sigma0_n_per_m) * std::log(1.0 - fraction);
    EXPECT_NEAR(x_loaded, expected, 0.02 * expected) << "fraction " << fraction;
    EXPECT_NEAR(t.velocity_mps(), 0.0, 1e-6) << "settled: presliding, not sliding";
    EXPECT_NEAR(t.friction_force_n(u), u, 1e-3 * u);
    for (int i = 0; i < 300; ++i) t.advance(1e-3, u * (299 - i) / 300.0);
    for (int i = 0; i < 100; ++i) t.advance(1e-3, 0.0);
    // Unloading follows dz/dx = 1 + sigma_0 z / g: most comes back, a small part stays (the hysteresis of the
    // bristle; none for a vanishing load).
    const double returned = (x_loaded - t.position_m()) / x_loaded;
    const double expected_returned = std::log(1.0 + fraction) / -std::log(1.0 - fraction);
    EXPECT_NEAR(returned, expected_returned, 0.02) << "fraction " << fraction;
    EXPECT_GT(returned, 0.8);
  }
  // The Coulomb table does not move at all under the same force.
  TableModel coulomb(TableParams{}, flat(f), 0.0);
  coulomb.advance(0.3, 0.2 * f);
  EXPECT_EQ(coulomb.position_m(), 0.0);
}

TEST(LuGre, TheIntegrationConvergesAsTheStepShrinks) {
  // A force that breaks away, reverses and sticks again: u = 70 sin(2 pi 5 t) N against 50 N for 0.4 s.
  auto run = [](double max_step_s) {
    TableParams p = lugre();
    p.lugre_max_step_s = max_step_s;
    TableModel t(p, flat(50.0), 0.0);
    double sum = 0.0;
    for (int i = 0; i < 400; ++i) {
      t.advance(1e-3, 70.0 * std::sin(2.0 * M_PI * 5.0 * (i + 0.5) * 1e-3));
      sum += t.position_m();
    }
    return std::make_pair(t, sum);
  };
  const auto [reference, ref_sum] = run(0.25e-6);
  double previous = 0.0;
  const double default_step = run(0.0).first.lugre_step_s();
  EXPECT_EQ(default_step, TableModel::kMaxSubstepS) << "sqrt(sigma_0 / m) = 316 rad/s: the 50 us bound applies";
  for (double h : {8e-6, 4e-6, 2e-6, 1e-6}) {
    const auto [t, sum] = run(h);
    const double error = std::fabs(t.position_m() - reference.position_m()) + std::fabs(sum - ref_sum) * 1e-3;
    std::cout << "[figure] LuGre step " << h * 1e6 << " us: error " << error * 1e6 << " um\n";
    if (previous > 0.0) {
      EXPECT_LT(error, previous / 1.6) << "h = " << h << ": first order halves the error";
    }
    previous = error;
  }
  EXPECT_LT(previous, 1e-5) << "at h = 1 us the trajectory agrees within 10 um";
  const auto [coarse, coarse_sum] = run(0.0);
  EXPECT_NEAR(coarse.position_m(), reference.position_m(), 1e-3) << "the default step is within 1 mm over 0.4 s";
}

TEST(LuGre, RefusesParametersThatHaveNoMeaning) {
  TableParams p = lugre();
  p.lugre_sigma0_n_per_m = 0.0;
  EXPECT_THROW(TableModel(p, flat(50.0), 0.0), std::invalid_argument);
  p = lugre();
  p.lugre_sigma1_n_s_per_m = -1.0;
  EXPECT_THROW(TableModel(p, flat(50.0), 0.0), std::invalid_argument);
  p = lugre();
  p.lugre_damping_speed_mps = 0.0;
  EXPECT_THROW(TableModel(p, flat(50.0), 0.0), std::invalid_argument);
}
