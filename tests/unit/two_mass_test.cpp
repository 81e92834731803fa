// The ballscrew as two masses (plant/table_model.hpp, two_mass.cpp): its axial mode where the masses and the
// stiffness put it, its damping, the table sticking behind the screw, momentum kept, and the rigid table as the
// stiff limit.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "tribo/plant/table_model.hpp"

using namespace tribo;
using tribo::plant::Feedback;
using tribo::plant::TableModel;
using tribo::plant::TableParams;

namespace {
ProfileSet flat(double f) { return ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {f})); }

// 8 kg of motor side and 12 kg of table (20 kg, as config/ballscrew.yaml), the mode at 150 Hz.
TableParams axis(double damping_n_s_per_m = 0.0, double c = 0.0) {
  TableParams p;
  p.mass_kg = 12.0;
  p.c = c;
  p.motor_mass_kg = 8.0;
  const double w = 2.0 * M_PI * 150.0;
  p.screw_stiffness_n_per_m = w * w / (1.0 / 8.0 + 1.0 / 12.0);
  p.screw_damping_n_s_per_m = damping_n_s_per_m;
  p.travel_min_m = -1.0;
  p.travel_max_m = 1.0;
  return p;
}

// The screw's deflection after a 1 ms push of 1 kN, every 10 us for 0.2 s.
std::vector<double> ring(TableModel& t) {
  t.advance(1e-3, 1000.0);
  std::vector<double> deflection;
  for (int i = 0; i < 20000; ++i) {
    t.advance(1e-5, 0.0);
    deflection.push_back(t.position_m() - t.table_position_m());  // feedback = motor: position_m() is the motor's
  }
  return deflection;
}
}  // namespace

TEST(TwoMass, RingsAtItsAxialModeAndKeepsTheMomentumOfThePush) {
  TableModel t(axis(), flat(1.0), 0.0);
  ASSERT_TRUE(t.two_mass());
  EXPECT_NEAR(t.resonance_rad_s(), 2.0 * M_PI * 150.0, 1e-6);
  const std::vector<double> d = ring(t);
  // Its zero crossings, the mean deflection (the screw unloaded: zero) between: the frequency within 0.5 %.
  std::vector<double> crossings;
  for (std::size_t i = 1; i < d.size(); ++i) {
    if ((d[i - 1] < 0.0) != (d[i] < 0.0)) crossings.push_back(1e-5 * (i - 1 + d[i - 1] / (d[i - 1] - d[i])));
  }
  ASSERT_GT(crossings.size(), 40u);
  const double half_periods = static_cast<double>(crossings.size() - 1);
  const double hz = half_periods / (2.0 * (crossings.back() - crossings.front()));
  EXPECT_NEAR(hz, 150.0, 0.75);
  // No force from outside after the push: 1 N s shared by the two masses, whatever the spring did.
  const double momentum = 8.0 * (t.velocity_mps()) + 12.0 * t.table_velocity_mps();
  EXPECT_NEAR(momentum, 1.0, 1e-9);
}

TEST(TwoMass, ItsDampingDecaysTheModeAtTheRatioItGives) {
  const double zeta = 0.03;
  const double mu = 8.0 * 12.0 / 20.0, k = axis().screw_stiffness_n_per_m;
  TableModel t(axis(2.0 * zeta * std::sqrt(k * mu)), flat(1.0), 0.0);
  const std::vector<double> d = ring(t);
  // The peaks of one period after another: the logarithmic decrement 2 pi zeta / sqrt(1 - zeta^2).
  std::vector<double> peaks;
  for (std::size_t i = 1; i + 1 < d.size(); ++i) {
    if (d[i] > d[i - 1] && d[i] >= d[i + 1] && d[i] > 0.0) peaks.push_back(d[i]);
  }
  ASSERT_GT(peaks.size(), 10u);
  const double decrement = std::log(peaks[2] / peaks[7]) / 5.0;
  EXPECT_NEAR(decrement / (2.0 * M_PI * zeta / std::sqrt(1.0 - zeta * zeta)), 1.0, 0.05);
}

TEST(TwoMass, TheTableSticksWhileTheScrewPushesItBelowItsBreakawayForce) {
  TableParams p = axis(400.0, 1.0);
  TableModel t(p, flat(50.0), 0.0);
  // Slowly: a step of 40 N would ring the screw up to 80 N, past the 50 N the table holds (and it does slide then).
  for (int i = 0; i < 1000; ++i) t.advance(1e-3, 40.0 * std::min(1.0, i / 500.0));
  EXPECT_EQ(t.table_position_m(), 0.0) << "the table has not moved";
  EXPECT_NEAR(t.position_m(), 40.0 / p.screw_stiffness_n_per_m, 1e-9) << "the motor side wound the screw up";
  EXPECT_NEAR(t.friction_force_n(40.0), 40.0, 1e-6) << "friction holds the screw's force";
  for (int i = 0; i < 100; ++i) t.advance(1e-3, 60.0);
  EXPECT_GT(t.table_position_m(), 1e-3) << "above its breakaway force it slides";
  TableModel stepped(p, flat(50.0), 0.0);
  for (int i = 0; i < 20; ++i) stepped.advance(1e-3, 40.0);
  EXPECT_GT(stepped.table_position_m(), 0.0) << "the step's ring pushes it past 50 N";
}

TEST(TwoMass, AStiffScrewMovesTheTableAsTheRigidTableOfTheSameMass) {
  TableParams stiff = axis(0.0, 1.0);
  stiff.screw_stiffness_n_per_m = 1e9;
  stiff.screw_damping_n_s_per_m = 2.0 * 0.1 * std::sqrt(1e9 * 4.8);
  TableParams rigid;
  rigid.mass_kg = 20.0;
  rigid.travel_min_m = -1.0;
  rigid.travel_max_m = 1.0;
  TableModel two(stiff, flat(50.0), 0.0), one(rigid, flat(50.0), 0.0);
  for (int i = 0; i < 200; ++i) {
    const double u = 100.0 * std::sin(2.0 * M_PI * i / 200.0) + 20.0;  // breaks away, slows, sticks, reverses
    two.advance(1e-3, u);
    one.advance(1e-3, u);
  }
  EXPECT_GT(std::fabs(one.position_m()), 1e-3);
  EXPECT_NEAR(two.table_position_m(), one.position_m(), 2e-3 * std::fabs(one.position_m()));
}

TEST(TwoMass, ALinearScaleReadsTheTableAndAMissingMotorMassIsRefusedWithWhatToSet) {
  TableParams p = axis();
  p.feedback = Feedback::table;
  TableModel t(p, flat(1.0), 0.0);
  t.advance(2e-3, 1000.0);
  EXPECT_EQ(t.position_m(), t.table_position_m());
  p.motor_mass_kg = 0.0;
  try {
    TableModel bad(p, flat(1.0), 0.0);
    FAIL() << "a two-mass axis without a motor side was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("motor_mass_kg"), std::string::npos) << e.what();
  }
}
