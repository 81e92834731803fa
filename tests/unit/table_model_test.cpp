#include <gtest/gtest.h>

#include <cmath>

#include "tribo/control/axis_controller.hpp"
#include "tribo/control/trajectory.hpp"
#include "tribo/plant/emulator.hpp"
#include "tribo/sim/offline.hpp"
#include "tribo/plant/table_model.hpp"

using namespace tribo;
using tribo::plant::TableModel;
using tribo::plant::TableParams;

namespace {
ProfileSet flat(double f) { return ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {f})); }
}  // namespace

TEST(TableModel, StaysStuckWhileTheForceIsBelowTheBreakawayForceThere) {
  TableModel t(TableParams{1.0, 1.0, 1.2}, flat(50.0), 0.3);
  t.advance(1.0, 59.9);  // breakaway = 1.2 * 1.0 * 50 = 60 N
  EXPECT_DOUBLE_EQ(t.position_m(), 0.3);
  EXPECT_DOUBLE_EQ(t.velocity_mps(), 0.0);
  EXPECT_DOUBLE_EQ(t.friction_force_n(59.9), 59.9) << "static friction balances the force";
  t.advance(1.0, -59.9);
  EXPECT_DOUBLE_EQ(t.position_m(), 0.3);
}

TEST(TableModel, BreaksAwayAndAcceleratesAgainstSlidingFriction) {
  const double m = 2.0, c = 0.5, f = 40.0, u = 30.0;  // sliding 20 N, breakaway 20 N
  TableModel t(TableParams{m, c, 1.0}, flat(f), 0.0);
  const double a = (u - c * f) / m;
  t.advance(0.1, u);
  EXPECT_NEAR(t.velocity_mps(), a * 0.1, 1e-12);
  EXPECT_NEAR(t.position_m(), 0.5 * a * 0.01, 1e-12);
  EXPECT_NEAR(t.friction_force_n(u), c * f, 1e-12);
}

TEST(TableModel, CrossesASegmentBoundaryIntoItsFriction) {
  // Segment 0 (x < 0.5): 10 N, segment 1: 30 N. u = 40 N, m = 1: a0 = 30, a1 = 10 m/s^2.
  TableModel t(TableParams{1.0, 1.0, 1.0}, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {10.0, 30.0})), 0.0);
  const double t_cross = std::sqrt(2.0 * 0.5 / 30.0);
  const double v_cross = 30.0 * t_cross;
  t.advance(0.2, 40.0);  // ends at x = 0.6, inside segment 1 (the profile repeats at x = 1)
  const double tau = 0.2 - t_cross;
  EXPECT_NEAR(t.velocity_mps(), v_cross + 10.0 * tau, 1e-12);
  EXPECT_NEAR(t.position_m(), 0.5 + v_cross * tau + 0.5 * 10.0 * tau * tau, 1e-12);
}

TEST(TableModel, CoastsToAStopAndSticks) {
  TableParams p{1.0, 1.0, 1.0};
  p.travel_max_m = 10.0;  // the coast ends at 2 m, short of the end stop
  TableModel t(p, flat(50.0), 0.0);
  t.advance(0.2, 100.0);  // accelerate at 50 m/s^2 to 10 m/s
  const double x1 = t.position_m(), v1 = t.velocity_mps();
  t.advance(1.0, 0.0);  // decelerate at 50 m/s^2: stops after v1 / 50 s, v1^2 / 100 m further
  EXPECT_DOUBLE_EQ(t.velocity_mps(), 0.0);
  EXPECT_NEAR(t.position_m(), x1 + v1 * v1 / 100.0, 1e-9);
}

TEST(TableModel, ReversesWhenTheForceExceedsBreakawayTheOtherWay) {
  TableModel t(TableParams{1.0, 1.0, 1.0}, flat(10.0), 0.0);
  t.advance(0.1, 20.0);  // a = 10: v = 1 m/s
  t.advance(0.2, -20.0); // a = -30 until stop at 1/30 s, then a = -10 backward
  const double ts = 1.0 / 30.0, x_stop = 0.05 + 1.0 * ts - 0.5 * 30.0 * ts * ts, tau = 0.2 - ts;
  EXPECT_NEAR(t.velocity_mps(), -10.0 * tau, 1e-9);
  EXPECT_NEAR(t.position_m(), x_stop - 0.5 * 10.0 * tau * tau, 1e-9);
}

TEST(TableModel, UsesTheBackwardProfileWhenMovingBackward) {
  const ProfileSet set{FrictionProfile(1.0, 0.0, {10.0}), FrictionProfile(1.0, 0.0, {30.0}), true};
  TableModel t(TableParams{1.0, 1.0, 1.0}, set, 0.0);
  t.advance(0.1, -50.0);  // backward: a = -(50 - 30) = -20
  EXPECT_NEAR(t.velocity_mps(), -2.0, 1e-12);
  EXPECT_NEAR(t.friction_force_n(-50.0), -30.0, 1e-12);
}

// --- cross-check against an independent integrator --------------------------------------------------------------
// A fine fixed-step integrator with its own segment lookup and stick handling, sharing no code with TableModel.
namespace {
class FineStepTable {
 public:
  FineStepTable(double m, double c, const std::vector<double>& values, double period, double step_s)
      : m_(m), c_(c), values_(values), segment_(period / static_cast<double>(values.size())), h_(step_s) {}

  void advance(double dt, double u) {
    const long n = std::lround(dt / h_);
    for (long i = 0; i < n; ++i) step(u);
  }
  double x = 0.0, v = 0.0;

 private:
  double f(double pos) const {
    const long n = static_cast<long>(values_.size());
    long i = static_cast<long>(std::floor(pos / segment_)) % n;
    if (i < 0) i += n;
    return values_[static_cast<std::size_t>(i)];
  }
  void step(double u) {
    if (v == 0.0) {
      if (std::fabs(u) <= c_ * f(x)) return;
      const double s = u > 0 ? 1.0 : -1.0;
      const double a = (u - c_ * s * f(x)) / m_;
      v = a * h_;
      x += 0.5 * v * h_;
      return;
    }
    const double s = v > 0 ? 1.0 : -1.0;
    const double a = (u - c_ * s * f(x)) / m_;
    const double vn = v + a * h_;
    if (vn * s <= 0.0) {  // stops inside this step
      x += 0.5 * v * (-v / a);
      v = 0.0;
    } else {
      x += 0.5 * (v + vn) * h_;
      v = vn;
    }
  }
  double m_, c_;
  std::vector<double> values_;
  double segment_, h_;
};
}  // namespace

// One cycle of the control core alone on the plant interface: read -> step -> write.
static bool cycle(PlantInterface& plant, control::AxisController& controller, const control::Setpoint& setpoint,
                  PlantReading& sample, control::CycleInput& in, control::CycleOutput& out) {
  if (!plant.read(sample, 0.0)) return false;
  in = control::CycleInput{sample.seq, sample.sample_time_ns, sample.position_m, sample.velocity_mps,
                           sample.applied_force_n, setpoint.position_m, setpoint.velocity_mps,
                           setpoint.acceleration_mps2};
  out = controller.step(in);
  plant.write(out.command_n, out.input_valid);
  return true;
}

TEST(TableModelCrossCheck, ExactEventDrivenAgreesWithFineFixedStepOverThePapersExperiment) {
  const ProfileSet truth = paper_profile(1);
  control::AxisConfig cfg;  // position-dependent observer, the paper's gains
  control::AxisController ctl_exact(cfg, truth), ctl_fine(cfg, truth);
  plant::VirtualPlant exact(plant::EmulatorConfig{}, truth, 0.0, 0.0);
  FineStepTable fine(1.0, 1.0, truth.forward.values_n(), 1.0, 1e-7);
  const control::SquareWave ref{0.0, 1.1, 4.0};
  double u_fine = 0.0, max_diff = 0.0, travelled = 0.0, last_x = 0.0;
  PlantReading s;
  control::CycleInput in;
  control::CycleOutput out;
  for (int k = 1; k <= 20000; ++k) {
    const double xd = ref.at((k - 1) * 1e-3);
    ASSERT_TRUE(cycle(exact, ctl_exact, control::Setpoint{xd, 0.0, 0.0}, s, in, out));

    fine.advance(1e-3, u_fine);
    const double applied = u_fine;
    const auto out_f = ctl_fine.step({s.seq, s.sample_time_ns, fine.x, fine.v, applied, xd});
    u_fine = out_f.command_n;

    max_diff = std::max(max_diff, std::fabs(s.position_m - fine.x));
    travelled += std::fabs(s.position_m - last_x);
    last_x = s.position_m;
  }
  EXPECT_LT(max_diff, 1e-4) << "largest position difference over 20 s, m";
  EXPECT_GT(travelled, 8.0) << "the experiment must actually move the table (10 strokes of 1.1 m)";
  EXPECT_GT(exact.emulator().table().events(), 1000u) << "many segment crossings and stops were integrated";
}

TEST(TableModel, StribeckAndViscousFrictionSetTheTerminalSpeed) {
  // Flat 50 N breakaway, Coulomb 80 % at speed, b = 100 N s/m: u = 60 N settles where 40 + 100 v = 60, v = 0.2 m/s
  // (the Stribeck term is e^-(100^2) there); m = 5 kg, time constant m / b = 50 ms.
  TableParams p{5.0, 1.0, 1.0};
  p.coulomb_ratio = 0.8;
  p.stribeck_velocity_mps = 0.002;
  p.viscous_n_s_per_m = 100.0;
  TableModel t(p, flat(50.0), 0.0);
  t.advance(0.049, 50.0);
  EXPECT_EQ(t.velocity_mps(), 0.0) << "the breakaway force is the full 50 N";
  for (int i = 0; i < 1000; ++i) t.advance(0.001, 60.0);
  EXPECT_NEAR(t.velocity_mps(), 0.2, 1e-6);
  EXPECT_NEAR(t.friction_force_n(60.0), 60.0, 1e-4);
  // The Stribeck dip: just after breakaway friction falls towards 40 N, so 51 N accelerates the table at once
  // faster than the 1 N excess alone would.
  TableModel s(p, flat(50.0), 0.0);
  s.advance(0.05, 51.0);
  EXPECT_GT(s.velocity_mps(), 5.0 * (1.0 / 5.0) * 0.05);
}

TEST(TableModel, StopsDeadAtTheEndStopAndStaysWhilePushedIntoIt) {
  TableParams p{1.0, 1.0, 1.0};
  p.travel_min_m = 0.0;
  p.travel_max_m = 0.3;
  TableModel t(p, flat(10.0), 0.1);
  t.advance(1.0, 30.0);  // a = 20 m/s^2 would carry it 10 m
  EXPECT_DOUBLE_EQ(t.position_m(), 0.3);
  EXPECT_EQ(t.velocity_mps(), 0.0);
  EXPECT_EQ(t.friction_force_n(30.0), 0.0) << "the stop takes the push";
  t.advance(0.1, -30.0);
  EXPECT_LT(t.position_m(), 0.3) << "it leaves the stop when pulled back";
  EXPECT_THROW(TableModel(p, flat(10.0), 0.5), std::invalid_argument);
}
