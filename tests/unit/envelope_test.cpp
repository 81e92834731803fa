// The table never runs away (issue 14): the motion envelope's limits, just inside and just outside; the latch it
// sets and the enable it refuses; the observer's projection and its reset when its state is not finite.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tribo/control/axis_controller.hpp"
#include "tribo/control/envelope.hpp"
#include "tribo/control/plant_supervisor.hpp"

using namespace tribo;
using namespace tribo::control;

namespace {
EnvelopeLimits paper_limits() {
  EnvelopeLimits l;
  l.following_error_m = 1.5;
  l.following_error_per_speed_s = 0.05;
  l.travel_min_m = -0.2;
  l.travel_max_m = 1.3;
  l.max_speed_mps = 10.0;
  return l;
}
constexpr double kTiny = 1e-9;
}  // namespace

TEST(MotionEnvelope, FollowingErrorJustInsideRunsOnJustOutsideTrips) {
  const MotionEnvelope env(paper_limits());
  EXPECT_TRUE(env.check(1.0, 0.0, 1.0 - 1.5 + kTiny).inside());
  const EnvelopeCheck out = env.check(1.0, 0.0, 1.0 - 1.5 - kTiny);
  EXPECT_EQ(out.fault, kFaultFollowingError);
  EXPECT_NEAR(out.value, 1.5, 2 * kTiny);
  EXPECT_DOUBLE_EQ(out.limit, 1.5);
}

TEST(MotionEnvelope, FollowingErrorLimitGrowsWithSpeedAsLinuxCncs) {
  const MotionEnvelope env(paper_limits());
  // At 4 m/s the limit is 1.5 + 0.05 x 4 = 1.7 m.
  EXPECT_TRUE(env.check(1.2, -4.0, 1.2 - 1.7 + kTiny).inside());
  const EnvelopeCheck out = env.check(1.2, -4.0, 1.2 - 1.7 - 1e-6);
  EXPECT_EQ(out.fault, kFaultFollowingError);
  EXPECT_NEAR(out.limit, 1.7, 1e-12);
}

TEST(MotionEnvelope, SoftTravelLimitsAtBothEnds) {
  const MotionEnvelope env(paper_limits());
  EXPECT_TRUE(env.check(1.3, 0.0, 1.1).inside());
  EXPECT_TRUE(env.check(-0.2, 0.0, 0.0).inside());
  const EnvelopeCheck high = env.check(1.3 + kTiny, 0.0, 1.1);
  EXPECT_EQ(high.fault, kFaultTravel);
  EXPECT_DOUBLE_EQ(high.limit, 1.3);
  const EnvelopeCheck low = env.check(-0.2 - kTiny, 0.0, 0.0);
  EXPECT_EQ(low.fault, kFaultTravel);
  EXPECT_DOUBLE_EQ(low.limit, -0.2);
}

TEST(MotionEnvelope, SpeedLimitInBothDirections) {
  const MotionEnvelope env(paper_limits());
  EXPECT_TRUE(env.check(0.5, 10.0, 0.5).inside());
  EXPECT_TRUE(env.check(0.5, -10.0, 0.5).inside());
  const EnvelopeCheck out = env.check(0.5, -10.0 - kTiny, 0.5);
  EXPECT_EQ(out.fault, kFaultSpeed);
  EXPECT_NEAR(out.value, 10.0, 2 * kTiny);
  EXPECT_DOUBLE_EQ(out.limit, 10.0);
}

TEST(MotionEnvelope, ANonFiniteStateIsOutsideAndReportsFiniteFigures) {
  const MotionEnvelope env(paper_limits());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const EnvelopeCheck c : {env.check(nan, 0.0, 0.0), env.check(0.0, INFINITY, 0.0), env.check(0.0, 0.0, nan)}) {
    EXPECT_FALSE(c.inside());
    EXPECT_TRUE(std::isfinite(c.value) && std::isfinite(c.limit));
  }
}

TEST(MotionEnvelope, RefusesLimitsThatCannotHold) {
  EnvelopeLimits l = paper_limits();
  l.travel_min_m = 1.3;
  EXPECT_THROW(MotionEnvelope{l}, std::invalid_argument);
  l = paper_limits();
  l.max_speed_mps = 0.0;
  EXPECT_THROW(MotionEnvelope{l}, std::invalid_argument);
  l = paper_limits();
  l.following_error_m = std::nan("");
  EXPECT_THROW(MotionEnvelope{l}, std::invalid_argument);
}

TEST(PlantSupervisor, ATripLatchesAndAnEnableWaitsUntilTheAxisIsBackInside) {
  SupervisorConfig c;
  c.consistent_samples = 3;
  c.plant_loss = PlantLoss::resume;  // a trip latches even where a loss would resume
  PlantSupervisor s(c);
  std::uint64_t seq = 0;
  std::int64_t t = 0;
  auto next = [&] {
    ++seq;
    t += 1'000'000;
    return s.on_sample(7, seq, t, t + 50'000);
  };
  for (int i = 0; i < 5; ++i) next();
  ASSERT_EQ(s.state(), LinkState::active);
  s.trip(kFaultTravel);
  EXPECT_EQ(s.state(), LinkState::latched);
  EXPECT_EQ(s.faults() & kFaultTravel, kFaultTravel);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(next().drive) << "a latched axis is never driven";
  EXPECT_EQ(s.enable(false), EnableResult::outside_envelope);
  EXPECT_EQ(s.state(), LinkState::latched);
  EXPECT_FALSE(next().drive);
  EXPECT_EQ(s.enable(true), EnableResult::enabled);
  EXPECT_EQ(s.faults(), 0u);
  EXPECT_TRUE(next().started);
}

// The paper's observer, Euler update, on a 400 m/s transient (a table pushed by a stranger): dt k mu |v| f_s / m =
// 1e-3 x 2 x 400 x 80 = 64 >> 2, so each sample multiplies the error by about -63.
TEST(ObserverProjection, KeepsCHatInItsRangeThroughA400MpsTransient) {
  const FrictionShape shape = FrictionShape::symmetric(FrictionProfile(1.0, 0.0, {30.0, 80.0, 55.0, 42.0}));
  auto run = [&](double c_min, double c_max, double& lowest, double& highest) {
    ObserverParams p{1.0, 2.0, 1.0, 0.0};
    p.c_hat_min = c_min;
    p.c_hat_max = c_max;
    FrictionObserver obs(p, shape);
    double x = 0.0, v = 0.0;
    lowest = highest = obs.c_hat();
    for (int k = 0; k < 400; ++k) {
      v = k < 200 ? 2.0 * k : 2.0 * (400 - k);  // up to 400 m/s and back, 2000 m/s^2
      x += v * 1e-3;
      const double w = 100.0 + 60.0 * (k % 3 == 0 ? 1.0 : -1.0);  // a stranger's force, the friction's sign
      obs.update(x, v, w, 1e-3);
      lowest = std::min(lowest, obs.c_hat());
      highest = std::max(highest, obs.c_hat());
    }
  };
  double lo = 0.0, hi = 0.0;
  run(-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(), lo, hi);
  EXPECT_TRUE(!std::isfinite(hi) || hi > 1e6 || lo < -1e6) << "the unprojected paper's update diverges here: " << lo
                                                            << " .. " << hi;
  run(0.0, 4.0, lo, hi);
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 4.0);
}

TEST(ObserverProjection, ANonFiniteStateResetsTheObserverToItsInitialEstimate) {
  ObserverParams p{1.0, 2.0, 1.0, 0.5};
  p.c_hat_max = 4.0;
  FrictionObserver obs(p, FrictionShape::symmetric(FrictionProfile(1.0, 0.0, {50.0})));
  obs.update(0.0, 1000.0, 0.0, 1e-3);
  obs.update(1.0, 1000.0, 1e308, 1e-3);  // z overflows: dt k mu |v| / m x 1e308 = 2e308
  EXPECT_EQ(obs.resets(), 1u);
  EXPECT_DOUBLE_EQ(obs.c_hat(), 0.5);
  EXPECT_TRUE(std::isfinite(obs.friction_estimate_n(1.0, 1.0)));
}

TEST(ObserverProjection, TheAxisControllerReportsTheResetAndCommandsOnlyFiniteForces) {
  AxisConfig cfg;
  cfg.estimator.c_hat_max = 4.0;
  cfg.estimator.input = ObserverInput::applied;  // so that the applied force below reaches the observer
  AxisController core(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {50.0})));
  CycleInput in;
  in.velocity_mps = 1000.0;
  in.setpoint_m = 0.0;
  in.seq = 1;
  in.sample_time_ns = 1'000'000;
  EXPECT_FALSE(core.step(in).observer_reset);
  in.seq = 2;
  in.sample_time_ns = 2'000'000;
  in.position_m = 1.0;
  in.applied_force_n = 1e308;
  const CycleOutput out = core.step(in);
  EXPECT_TRUE(out.observer_reset);
  EXPECT_TRUE(std::isfinite(out.command_n));
  EXPECT_LE(std::fabs(out.command_n), cfg.output.force_limit_n);
  EXPECT_DOUBLE_EQ(out.c_hat, cfg.estimator.observer.c_hat_initial);
}

TEST(ObserverProjection, TheConstantSchemesBoundIsAForce) {
  AxisConfig cfg;
  cfg.scheme = Scheme::constant;
  cfg.estimator.c_hat_max = 2.0;
  cfg.estimator.observer.c_hat_initial = 90.0;  // N: within 2 x the profile's mean of 50 N
  EXPECT_NO_THROW(AxisController(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {50.0}))));
  cfg.estimator.observer.c_hat_initial = 110.0;
  EXPECT_THROW(AxisController(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {50.0}))), std::invalid_argument);
}
