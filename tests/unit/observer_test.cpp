#include <gtest/gtest.h>

#include <cmath>

#include "tribo/control/axis_controller.hpp"
#include "tribo/control/trajectory.hpp"
#include "tribo/params/params.hpp"
#include "tribo/sim/offline.hpp"

using namespace tribo;
using namespace tribo::control;

TEST(PdLaw, IsEquation18) {
  const PdGains g{200.0, 20.0};
  EXPECT_DOUBLE_EQ(pd_force_n(g, 0.3, 1.1, 0.5), -200.0 * (0.3 - 1.1) - 20.0 * 0.5);
  EXPECT_DOUBLE_EQ(pd_force_n(g, 1.1, 1.1, 0.0), 0.0);
}

TEST(SquareWaveReference, IsHighForTheFirstHalfOfEachPeriod) {
  const SquareWave r{0.0, 1.1, 4.0};
  EXPECT_DOUBLE_EQ(r.at(0.0), 1.1);
  EXPECT_DOUBLE_EQ(r.at(1.99), 1.1);
  EXPECT_DOUBLE_EQ(r.at(2.0), 0.0);
  EXPECT_DOUBLE_EQ(r.at(5.0), 1.1);
}

// At constant velocity v on a flat profile f with w = c f (so the plant's v' = 0), eq. (15) gives
// e' = -k mu |v|^(mu-1) f e / m: e(t) = e0 exp(-lambda t). The discrete update is its Euler step, exactly.
TEST(PositionObserver, ErrorDecaysAtRateKMuVFOverM) {
  const double k = 1.0, mu = 2.0, m = 2.0, v = 0.5, f = 50.0, c = 1.3, dt = 1e-3;
  const double lambda = k * mu * std::pow(v, mu - 1.0) * f / m;  // 25 1/s
  FrictionObserver obs(ObserverParams{k, mu, m, 0.0}, FrictionShape::symmetric(FrictionProfile(1.0, 0.0, {f, f})));
  double x = 0.0;
  obs.update(x, v, c * f, dt);
  const double e0 = c - obs.c_hat();
  for (int i = 1; i <= 200; ++i) {
    x += v * dt;
    obs.update(x, v, c * f, dt);
    const double e = c - obs.c_hat();
    ASSERT_NEAR(e / e0, std::pow(1.0 - lambda * dt, i), 1e-12) << "step " << i;
  }
  // 0.2 s: the continuous decay exp(-5) and the Euler product agree to within the step's O(lambda dt) error.
  EXPECT_NEAR((c - obs.c_hat()) / e0, std::exp(-lambda * 0.2), 0.1 * std::exp(-lambda * 0.2));
}

TEST(PositionObserver, ErrorRateScalesWithTheLocalProfileValue) {
  // Two segments, 20 N and 80 N: the per-step contraction is 1 - dt k mu v f / m with f of the segment.
  const double v = 1.0, dt = 1e-3, c = 1.0;
  const FrictionProfile p(1.0, 0.0, {20.0, 80.0});
  FrictionObserver obs(ObserverParams{1.0, 2.0, 1.0, 0.0}, FrictionShape::symmetric(p));
  obs.update(0.1, v, c * 20.0, dt);
  const double e_a = c - obs.c_hat();
  obs.update(0.101, v, c * 20.0, dt);
  EXPECT_NEAR((c - obs.c_hat()) / e_a, 1.0 - dt * 2.0 * v * 20.0, 1e-12);
  obs.update(0.6, v, c * 80.0, dt);  // a gap in x changes nothing but x_bar; keep it inside segment 1
  obs.break_interval();
  obs.update(0.7, v, c * 80.0, dt);
  const double e_b = c - obs.c_hat();
  obs.update(0.701, v, c * 80.0, dt);
  EXPECT_NEAR((c - obs.c_hat()) / e_b, 1.0 - dt * 2.0 * v * 80.0, 1e-12);
}

TEST(PositionObserver, LearnsNothingAtRest) {
  FrictionObserver obs(ObserverParams{1.0, 2.0, 1.0, 0.4}, FrictionShape::symmetric(FrictionProfile(1.0, 0.0, {50})));
  for (int i = 0; i < 100; ++i) obs.update(0.3, 0.0, 37.0, 1e-3);
  EXPECT_DOUBLE_EQ(obs.c_hat(), 0.4);
  EXPECT_DOUBLE_EQ(obs.friction_estimate_n(0.3, 0.0), 0.0) << "sgn(0) = 0";
}

TEST(PositionObserver, IsExactForMuTwoWhenTheTableAccelerates) {
  // Constant force on a flat profile: v grows linearly. The update uses the interval's mean velocity, so
  // k (v_k^2 - v_{k-1}^2) is matched exactly and the error obeys e_k = (1 - dt k mu |v_bar| f / m) e_{k-1}.
  const double m = 1.0, f = 40.0, c = 0.8, u = 100.0, dt = 1e-3;
  FrictionObserver obs(ObserverParams{1.0, 2.0, m, 0.0}, FrictionShape::symmetric(FrictionProfile(1.0, 0.0, {f})));
  double x = 0.0, v = 0.2;
  obs.update(x, v, u, dt);
  double predicted = c - obs.c_hat();
  for (int i = 0; i < 300; ++i) {
    const double a = (u - c * f) / m;
    const double v_next = v + a * dt;
    x += 0.5 * (v + v_next) * dt;
    predicted *= 1.0 - dt * 2.0 * 0.5 * (v + v_next) * f / m;
    v = v_next;
    obs.update(x, v, u, dt);
    ASSERT_NEAR(c - obs.c_hat(), predicted, 1e-9) << "step " << i;
  }
}

TEST(ConstantObserver, EstimatesTheCoulombLevelInNewtons) {
  // eq. (4): f_s = 1, so c^ = b^; at constant speed with w = b it converges to b.
  FrictionObserver obs(ObserverParams{1.0, 2.0, 1.0, 0.0}, FrictionShape::unit());
  double x = 0.0;
  for (int i = 0; i < 20000; ++i) {
    x += 1e-3;
    obs.update(x, 1.0, 55.0, 1e-3);
  }
  EXPECT_NEAR(obs.c_hat(), 55.0, 1e-6);
  EXPECT_DOUBLE_EQ(obs.friction_estimate_n(x, -2.0), -obs.c_hat());
}

TEST(AsymmetricObserver, UsesTheBackwardProfileWhenMovingBackward) {
  const ProfileSet set{FrictionProfile(1.0, 0.0, {40.0}), FrictionProfile(1.0, 0.0, {60.0}), true};
  FrictionObserver obs(ObserverParams{1.0, 2.0, 1.0, 0.0}, FrictionShape::by_direction(set));
  const double c = 1.2, v = -0.5, dt = 1e-3;
  obs.update(0.5, v, -c * 60.0, dt);
  const double e0 = c - obs.c_hat();
  obs.update(0.5 + v * dt, v, -c * 60.0, dt);
  EXPECT_NEAR((c - obs.c_hat()) / e0, 1.0 - dt * 2.0 * 0.5 * 60.0, 1e-12);
  EXPECT_NEAR(obs.friction_estimate_n(0.3, -1.0), -obs.c_hat() * 60.0, 1e-12);
  EXPECT_NEAR(obs.friction_estimate_n(0.3, +1.0), obs.c_hat() * 40.0, 1e-12);
}

TEST(AxisControllerCycle, CompensatesWithTheEstimateAndSaturates) {
  AxisConfig cfg;
  cfg.scheme = Scheme::constant;
  cfg.estimator.observer.c_hat_initial = 30.0;
  cfg.output.force_limit_n = 100.0;
  AxisController ctl(cfg, ProfileSet{});
  CycleInput in{1, 1'000'000, 0.5, 0.2, 0.0, 0.6};
  CycleOutput out = ctl.step(in);
  EXPECT_TRUE(out.input_valid);
  EXPECT_DOUBLE_EQ(out.pd_force_n, -200.0 * (0.5 - 0.6) - 20.0 * 0.2);
  EXPECT_DOUBLE_EQ(out.friction_estimate_n, 30.0);
  EXPECT_DOUBLE_EQ(out.command_n, out.pd_force_n + 30.0);
  EXPECT_FALSE(out.saturated);
  in = CycleInput{2, 2'000'000, 0.0, 0.2, 0.0, 10.0};
  out = ctl.step(in);
  EXPECT_DOUBLE_EQ(out.command_n, 100.0);
  EXPECT_TRUE(out.saturated);
}

TEST(AxisControllerCycle, NonFiniteInputGivesZeroForce) {
  AxisController ctl(AxisConfig{}, paper_profile(1));
  for (double bad : {NAN, INFINITY, -INFINITY}) {
    const CycleOutput out = ctl.step(CycleInput{1, 1'000'000, bad, 0.0, 0.0, 1.0});
    EXPECT_FALSE(out.input_valid);
    EXPECT_DOUBLE_EQ(out.command_n, 0.0);
    const CycleOutput out2 = ctl.step(CycleInput{2, 2'000'000, 0.1, bad, 0.0, 1.0});
    EXPECT_DOUBLE_EQ(out2.command_n, 0.0);
  }
}

TEST(AxisControllerCycle, ASequenceGapRestartsTheObserverInterval) {
  AxisController ctl(AxisConfig{}, paper_profile(1));
  EXPECT_TRUE(ctl.step(CycleInput{1, 1'000'000, 0.0, 0.0, 0.0, 1.0}).gap);
  EXPECT_FALSE(ctl.step(CycleInput{2, 2'000'000, 0.0, 0.1, 10.0, 1.0}).gap);
  EXPECT_TRUE(ctl.step(CycleInput{4, 4'000'000, 0.0, 0.1, 10.0, 1.0}).gap);
}

TEST(AxisControllerCycle, RefusesAPositionSchemeWithoutAProfile) {
  EXPECT_THROW(AxisController(AxisConfig{}, ProfileSet{}), std::invalid_argument);
}

// The paper's experiment, closed loop on the exact table: the position-dependent observer converges to the
// plant's c within the first stroke and its friction error while moving ends far below the constant observer's.
namespace {
struct LoopResult {
  double c_hat;
  double friction_error_late_n;  // mean |F^ - F| while moving over the last 10 s
};

LoopResult run_paper_loop(Scheme scheme, double seconds) {
  Params p;  // the paper's experiment: its profile (seed 1), table and square wave
  p.controller.axis.scheme = scheme;
  p.run.duration_s = seconds;
  double err_sum = 0.0, c_hat = 0.0;
  int err_n = 0;
  const double late_s = seconds - 10.0;
  sim::run_offline(p, plant_profile(p.plant), controller_profile(p), 0.0,
                   [&](const monitor::RecordRow& r, const AxisController&) {
                     c_hat = r.c_hat;
                     if (r.time_s >= late_s && r.velocity_mps != 0.0) {
                       err_sum += std::fabs(r.friction_estimate_n - r.true_friction_n);
                       ++err_n;
                     }
                   });
  return LoopResult{c_hat, err_sum / err_n};
}
}  // namespace

TEST(PaperExperiment, PositionObserverFindsCAndBeatsTheConstantObserverSeveralTimes) {
  const LoopResult pos = run_paper_loop(Scheme::position, 20.0);
  const LoopResult con = run_paper_loop(Scheme::constant, 20.0);
  EXPECT_NEAR(pos.c_hat, 1.0, 0.05);
  EXPECT_GT(con.c_hat, 30.0);
  EXPECT_LT(con.c_hat, 80.0) << "the constant observer finds a level inside the profile's range";
  EXPECT_LT(pos.friction_error_late_n * 3.0, con.friction_error_late_n)
      << "position " << pos.friction_error_late_n << " N vs constant " << con.friction_error_late_n << " N";
}
