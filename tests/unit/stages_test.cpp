// The stages of the controller cycle (control/stages.hpp), each alone, then the pipeline's defaults against the
// paper's method written out by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "tribo/params/params.hpp"
#include "tribo/control/axis_controller.hpp"
#include "tribo/control/stages.hpp"

using namespace tribo;
using namespace tribo::control;

namespace {

// Two segments of 40 and 60 N over a 1 m period: mean 50 N.
ProfileSet two_segments() { return ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {40.0, 60.0})); }

// Slides the estimator at v against c f_s(x) (w = the friction: no acceleration) for n samples of 1 ms from x.
void slide(FrictionEstimator& e, const ProfileSet& truth, double c, double v, int n, double& x) {
  for (int k = 0; k < n; ++k) {
    x += v * 1e-3;
    e.update(StageSample{x, v, c * sgn(v) * truth.at(x, sgn(v)), 1e-3, k == 0}, true);
  }
}

// The position scheme's estimator (k = 20) after 3 s at 0.5 m/s against c f_s(x); x is where the table ended.
FrictionEstimator slid_estimator(double c, double& x) {
  EstimatorConfig cfg;
  cfg.observer.k = 20.0;
  FrictionEstimator e(cfg, Scheme::position, two_segments(), 400.0);
  x = 0.0;
  slide(e, two_segments(), c, 0.5, 3000, x);
  return e;
}

}  // namespace

TEST(ObserverInput, ThePapersInputIsThePreviousCommand) {
  EXPECT_EQ(observer_input_n(ObserverInput::command, 7.0, 3.0), 3.0);
  EXPECT_EQ(observer_input_n(ObserverInput::applied, 7.0, 3.0), 7.0);
  EXPECT_EQ(EstimatorConfig{}.input, ObserverInput::command) << "the default is the paper's";
}

TEST(FrictionEstimator, LearnsTheFrictionScaleWhileSliding) {
  double x = 0.0;
  EXPECT_NEAR(slid_estimator(1.3, x).c_hat(), 1.3, 0.01);
}

TEST(FrictionEstimator, WithTheGateClosedItNeitherLearnsNorForgets) {
  double x = 0.0;
  FrictionEstimator e = slid_estimator(1.3, x);
  const double learnt = e.c_hat();
  for (int k = 0; k < 500; ++k) {  // data that say c = 0 (no force), while the gate is closed
    x += 0.5e-3;
    e.update(StageSample{x, 0.5, 0.0, 1e-3, false}, false);
  }
  EXPECT_EQ(e.c_hat(), learnt);
}

// The phase tracker's memory runs with the sliding: a contact settling at rest creeps at micrometres a second with
// the holding force on it, which says nothing of where the profile lies, and it must not switch candidates (and
// c^) there. The family's paper table with 4.8 mm of presliding switched 36 ms into a dwell: c^ 1.168 -> 1.037;
// here, counted in full, the creep moves it 0.35 m and c^ from 1.30 to 1.36.
TEST(FrictionEstimator, ThePhaseTrackerHoldsItsCandidateWhileTheTableCreepsAtRest) {
  const ProfileSet steps = ProfileSet::symmetric(
      FrictionProfile(1.0, 0.0, {40.0, 60.0, 45.0, 70.0, 35.0, 55.0, 65.0, 50.0, 42.0, 58.0}));
  EstimatorConfig cfg;
  cfg.observer.k = 2.0;
  cfg.phase_candidates = 20;
  FrictionEstimator e(cfg, Scheme::position, steps, 400.0);
  double x = 0.0, v = 0.5;
  for (int k = 0; k < 8000; ++k) {  // 8 s at 0.5 m/s against 1.3 f_s(x), then stopped at 2 m/s^2 (m = 1 kg)
    x += v * 1e-3;
    e.update(StageSample{x, v, 1.3 * steps.at(x, 1.0), 1e-3, k == 0}, true);
  }
  for (int k = 0; k < 250; ++k) {
    v -= 2e-3;
    x += v * 1e-3;
    e.update(StageSample{x, v, 1.3 * steps.at(x, 1.0) - 2.0, 1e-3, false}, true);
  }
  const double offset = e.phase_offset_m(), learnt = e.c_hat();
  ASSERT_NEAR(offset, 0.0, 1e-9);
  ASSERT_NEAR(learnt, 1.3, 0.01);
  for (int k = 0; k < 2000; ++k) {  // 2 s creeping at 2 um/s, held by 20 N
    x += 2e-6 * 1e-3;
    e.update(StageSample{x, 2e-6, 20.0, 1e-3, false}, true);
  }
  EXPECT_EQ(e.phase_offset_m(), offset);
  EXPECT_NEAR(e.c_hat(), learnt, 1e-3 * learnt);
}

TEST(FrictionEstimator, ASchemeSwitchCarriesTheLevelInNewtons) {
  double x = 0.0;
  FrictionEstimator e = slid_estimator(1.2, x);
  ASSERT_NEAR(e.c_hat(), 1.2, 0.01);
  e.retune(Scheme::constant, 20.0, 2.0);
  EXPECT_NEAR(e.c_hat(), 1.2 * 50.0, 0.5) << "the constant scheme's c^ is a force: scale times mean f_s";
  e.retune(Scheme::none, 20.0, 2.0);
  EXPECT_EQ(e.observer(), nullptr);
  EXPECT_TRUE(std::isnan(e.c_hat()));
}

TEST(FrictionEstimator, RefusesAnInitialEstimateOutsideItsProjection) {
  EstimatorConfig cfg;
  cfg.c_hat_max = 2.0;
  cfg.observer.c_hat_initial = 2.5;
  EXPECT_THROW(FrictionEstimator(cfg, Scheme::position, two_segments(), 400.0), std::invalid_argument);
}

TEST(Lookup, TheDefaultIsTheSampleAndItsVelocity) {
  const LookupPoint p = lookup(LookupConfig{}, 0.3, -0.2, 1.0);
  EXPECT_EQ(p.x_m, 0.3);
  EXPECT_EQ(p.x_ahead_m, 0.3);
  EXPECT_EQ(p.direction, -0.2);
}

TEST(Lookup, PredictionLooksAheadAndAtRestTheReferenceGivesTheDirection) {
  LookupConfig c;
  c.predict_s = 0.002;
  c.rest_direction = RestDirection::reference;
  const LookupPoint moving = lookup(c, 0.3, -0.5, 1.0);
  EXPECT_DOUBLE_EQ(moving.x_ahead_m, 0.3 - 0.001);
  EXPECT_EQ(moving.direction, -0.5) << "moving, the velocity decides";
  const LookupPoint resting = lookup(c, 0.3, 0.0, 0.25);
  EXPECT_EQ(resting.direction, 0.25) << "at rest, the reference's direction";
  EXPECT_DOUBLE_EQ(resting.x_ahead_m, 0.3 + 0.0005);
}

TEST(Lookup, FeedforwardTakesTheReferencesDirectionTheMeasuredSpeedAndNothingWhileTheReferenceHolds) {
  LookupConfig c;
  c.predict_s = 0.002;
  c.rest_direction = RestDirection::feedforward;
  const LookupPoint against = lookup(c, 0.3, -0.5, 1.0);
  EXPECT_EQ(against.direction, 0.5) << "the reference's sign, the measured speed along the map";
  EXPECT_DOUBLE_EQ(against.x_ahead_m, 0.3 - 0.001) << "looked up where the table will be";
  EXPECT_EQ(against.weight, 1.0);
  const LookupPoint resting = lookup(c, 0.3, 0.0, -0.25);
  EXPECT_LT(resting.direction, 0.0);
  EXPECT_LT(std::fabs(resting.direction), 1e-6) << "at rest: the map's breakaway end";
  EXPECT_EQ(lookup(c, 0.3, 0.2, 0.0).direction, 0.0) << "the reference holding (a dwell, the square wave): none";
  c.feedforward_band_mps = 1e-3;
  EXPECT_DOUBLE_EQ(lookup(c, 0.3, 0.0, 2.5e-4).weight, 0.25) << "a quarter through the band";
  EXPECT_EQ(lookup(c, 0.3, 0.0, -5e-3).weight, 1.0) << "beyond the band: the whole friction";
}

TEST(Compensator, TheLeadIsTheCompensationOverTheScrewsStiffness) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.5;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  CompensationConfig cc;
  const StageSample s{0.7, -0.1, 0.0, 1e-3, false};
  Compensator rigid(cc, PreslidingParams{}, two_segments(), 1.0, 0.0);
  EXPECT_EQ(rigid.compute(e, lookup(LookupConfig{}, 0.7, -0.1, 0.0), s, 1.0).lead_m, 0.0) << "off by default";
  cc.lead_stiffness_n_per_m = 4e6;
  Compensator screw(cc, PreslidingParams{}, two_segments(), 1.0, 0.0);
  const Compensation c = screw.compute(e, lookup(LookupConfig{}, 0.7, -0.1, 0.0), s, 1.0);
  EXPECT_DOUBLE_EQ(c.lead_m, c.compensation_n / 4e6);
  EXPECT_LT(c.lead_m, 0.0) << "moving backward the motor leads backward";
}

TEST(Compensator, ThePapersCompensationIsTheEstimateAtTheSample) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.5;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  Compensator comp(CompensationConfig{}, PreslidingParams{}, two_segments(), 1.0, 0.0);
  const Compensation c = comp.compute(e, lookup(LookupConfig{}, 0.7, -0.1, 0.0),
                                      StageSample{0.7, -0.1, 0.0, 1e-3, false}, 1.0);
  EXPECT_DOUBLE_EQ(c.friction_estimate_n, -1.5 * 60.0);
  EXPECT_DOUBLE_EQ(c.compensation_n, c.friction_estimate_n);
  const Compensation half = comp.compute(e, lookup(LookupConfig{}, 0.7, -0.1, 0.0),
                                         StageSample{0.7, -0.1, 0.0, 1e-3, false}, 0.5);
  EXPECT_DOUBLE_EQ(half.compensation_n, -0.5 * 1.5 * 60.0) << "faded in after a reversal";
}

TEST(Compensator, WithoutAnObserverItAddsNothing) {
  const FrictionEstimator e(EstimatorConfig{}, Scheme::none, two_segments(), 400.0);
  Compensator comp(CompensationConfig{}, PreslidingParams{}, two_segments(), 1.0, 0.0);
  const Compensation c = comp.compute(e, lookup(LookupConfig{}, 0.2, 1.0, 0.0),
                                      StageSample{0.2, 1.0, 50.0, 1e-3, false}, 1.0);
  EXPECT_EQ(c.compensation_n, 0.0);
  EXPECT_EQ(c.friction_estimate_n, 0.0);
}

TEST(Compensator, TheLearntTableTakesOverWhereItsBinHasASample) {
  const FrictionEstimator e(EstimatorConfig{}, Scheme::constant, ProfileSet{}, 400.0);  // c^ = 0: F^ = 0
  CompensationConfig cc;
  cc.learn_bins = 10;
  cc.learn_period_m = 1.0;
  Compensator comp(cc, PreslidingParams{}, ProfileSet{}, 1.0, 0.0);
  double x = 0.0;
  Compensation c;
  for (int k = 0; k < 450; ++k) {  // 0.45 m at 1 m/s against 30 N, w = 30 N
    x += 1e-3;
    comp.compute(e, lookup(LookupConfig{}, x, 1.0, 0.0), StageSample{x, 1.0, 30.0, 1e-3, k == 0}, 1.0);
  }
  c = comp.compute(e, lookup(LookupConfig{}, 0.25, 1.0, 0.0), StageSample{0.25, 1.0, 30.0, 1e-3, true}, 1.0);
  EXPECT_NEAR(c.compensation_n, 30.0, 1e-6);
  const Compensation unlearnt = comp.compute(e, lookup(LookupConfig{}, 0.9, 1.0, 0.0),
                                             StageSample{0.9, 1.0, 30.0, 1e-3, true}, 1.0);
  EXPECT_EQ(unlearnt.compensation_n, 0.0) << "a bin without a sample keeps the estimator's F^";
  EXPECT_THROW(Compensator(CompensationConfig{10, 0.0, 200}, PreslidingParams{}, ProfileSet{}, 1.0, 0.0),
               std::invalid_argument)
      << "learning without a period to learn over";
}

TEST(StandstillPush, OffItChangesNothing) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.0;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  StandstillPush push{StandstillConfig{}};
  Compensation c{0.0, 0.0};
  push.apply(e, 0.2, 0.0, 0.3, c);
  EXPECT_EQ(c.compensation_n, 0.0);
}

TEST(StandstillPush, AtRestOffTheSetpointItPushesWithTheBreakawayForceUntilSettled) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.0;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  StandstillConfig sc;
  sc.mode = StandstillMode::breakaway;
  sc.tolerance_m = 1e-6;
  StandstillPush push(sc);
  Compensation c{0.0, 0.0};
  push.apply(e, 0.7, 0.0, 0.2, c);  // at rest at 0.7, the setpoint behind: push backwards with f_s(0.7) = 60 N
  EXPECT_DOUBLE_EQ(c.compensation_n, -60.0);
  EXPECT_EQ(c.friction_estimate_n, c.compensation_n);
  c = Compensation{0.0, 0.0};
  push.apply(e, 0.2 + 5e-7, 0.0, 0.2, c);  // arrived within the tolerance: settled
  EXPECT_EQ(c.compensation_n, 0.0);
  push.apply(e, 0.2 + 1.5e-6, 0.0, 0.2, c);  // noise beyond the tolerance but within twice it: still settled
  EXPECT_EQ(c.compensation_n, 0.0);
  EXPECT_THROW(StandstillPush(StandstillConfig{StandstillMode::breakaway, -1.0, 1.0, 0.0}), std::invalid_argument);
}

TEST(StandstillPush, WithAWaitAZeroCrossingIsNoKickAndWithARampThePushRisesFromTheRestingCompensation) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.0;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  StandstillConfig sc;
  sc.mode = StandstillMode::breakaway;
  sc.speed_mps = 0.0;
  sc.wait_s = 3 * sc.period_s;
  sc.ramp_s = 10 * sc.period_s;
  StandstillPush push(sc);
  // A reversal: one or two samples at v = 0 between motions. No push: the compensation stays what it was.
  for (int round = 0; round < 2; ++round) {
    Compensation c{-12.0, -12.0};
    push.apply(e, 0.7, 0.0, 0.2, c);
    EXPECT_EQ(c.compensation_n, -12.0);
    push.apply(e, 0.7, 0.0, 0.2, c);
    EXPECT_EQ(c.compensation_n, -12.0);
    Compensation moving{-30.0, -30.0};
    push.apply(e, 0.7, -0.002, 0.2, moving);  // moving again: the count starts over
    EXPECT_EQ(moving.compensation_n, -30.0);
  }
  // Stuck at 0.7 with the setpoint behind: after 3 samples the push starts from the -12 N it rested with and
  // rises by 60 N / 10 per sample to f_s(0.7) = 60 N, never beyond.
  Compensation c{-12.0, -12.0};
  for (int k = 0; k < 3; ++k) push.apply(e, 0.7, 0.0, 0.2, c);
  EXPECT_EQ(c.compensation_n, -12.0);
  std::vector<double> pushes;
  for (int k = 0; k < 12; ++k) {
    Compensation now{-12.0, -12.0};
    push.apply(e, 0.7, 0.0, 0.2, now);
    pushes.push_back(now.compensation_n);
  }
  EXPECT_DOUBLE_EQ(pushes[0], -18.0);
  EXPECT_DOUBLE_EQ(pushes[1], -24.0);
  EXPECT_DOUBLE_EQ(pushes[6], -54.0);
  EXPECT_DOUBLE_EQ(pushes[7], -60.0);
  EXPECT_DOUBLE_EQ(pushes[11], -60.0);
  EXPECT_THROW(StandstillPush(StandstillConfig{StandstillMode::breakaway, 1e-6, 1.0, 0.0, -0.001, 0.0}), std::invalid_argument);
}

namespace {

// A presliding contact, quasi-static and linear: the table sits where the spring of stiffness k balances the
// force, x = x0 + (F - F0) / k, as long as |F| stays below the breakaway force; past it the table slides at v.
struct Spring {
  double k, x0, f0, breakaway_n;
  double x_m(double force_n) const { return x0 + (force_n - f0) / k; }
};

// The elastic push on the spring: each sample the push sees the table where the last force put it, and its
// velocity over the sample. The compensator's value is the force the table rested with (f0).
struct ElasticRun {
  std::vector<double> force_n, position_m;
};
ElasticRun run_elastic(StandstillPush& push, const FrictionEstimator& e, const Spring& spring, double setpoint_m,
                       int samples) {
  ElasticRun r;
  double x = spring.x0, v = 0.0;
  for (int k = 0; k < samples; ++k) {
    Compensation c{spring.f0, spring.f0};
    push.apply(e, x, v, setpoint_m, c);
    r.force_n.push_back(c.compensation_n);
    r.position_m.push_back(x);
    const double next = spring.x_m(c.compensation_n);
    v = (next - x) / 1e-3;
    x = next;
  }
  return r;
}

StandstillConfig elastic_config(double elastic_m) {
  StandstillConfig sc;
  sc.mode = StandstillMode::breakaway;
  sc.speed_mps = 0.0;
  sc.wait_s = 2 * sc.period_s;
  sc.ramp_s = 10 * sc.period_s;
  sc.elastic_m = elastic_m;
  sc.rest_speed_mps = 1e-4;
  return sc;
}

}  // namespace

// The table came to rest 0.5 mm past the setpoint against a contact of 10^5 N/m that still holds it with +45 N
// (the compensation of the way it came). The elastic push takes it back inside the spring: from +45 N down, the
// error falling without overshoot, to within the tolerance, and then it holds the force the spring needs there
// (45 - 10^5 x 0.5 mm = -5 N) instead of letting go.
TEST(StandstillPush, OnAnElasticContactItPositionsInsideTheSpringAndHoldsTheForce) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.0;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  StandstillPush push(elastic_config(4e-3));
  const Spring spring{1e5, 0.7005, 45.0, 60.0};
  const ElasticRun r = run_elastic(push, e, spring, 0.7, 600);
  EXPECT_EQ(r.force_n[0], 45.0) << "the wait: the zero crossing of a reversal is no reason to push";
  EXPECT_NEAR(r.force_n[2], 45.0 - 60.0 / 10.0 * (0.5e-3 / 4e-3), 1e-9) << "from the resting force, at the ramp's rate scaled "
                                                                  "by the error over the elastic travel";
  for (std::size_t k = 1; k < r.position_m.size(); ++k) {
    EXPECT_LE(r.position_m[k], r.position_m[k - 1] + 1e-12) << "sample " << k << ": no overshoot, no hunting";
    EXPECT_GE(r.position_m[k], 0.7 - 1e-6) << "sample " << k;
  }
  EXPECT_LT(std::fabs(r.position_m.back() - 0.7), 1e-6) << "within the tolerance";
  EXPECT_NEAR(r.force_n.back(), -5.0, 0.1) << "the spring's force at the setpoint, held";
  EXPECT_EQ(r.force_n[599], r.force_n[500]) << "settled: the force no longer changes";
  // The same contact without the elastic travel: the push ramps to the breakaway force (-60 N) and hands back at
  // the first motion, so the spring takes the table back the next sample (the hunting of docs/presliding.md).
  StandstillConfig rigid = elastic_config(0.0);
  StandstillPush rigid_push(rigid);
  const ElasticRun rr = run_elastic(rigid_push, e, spring, 0.7, 60);
  int back = 0, within = 0;
  for (std::size_t k = 30; k < rr.position_m.size(); ++k) {
    back += rr.position_m[k] == spring.x0 ? 1 : 0;
    within += std::fabs(rr.position_m[k] - 0.7) <= 1e-6 ? 1 : 0;
  }
  EXPECT_GE(back, 3) << "the spring takes the table back where it rested after every push";
  EXPECT_EQ(within, 0) << "and it never settles";
  EXPECT_THROW(StandstillPush(elastic_config(-1e-3)), std::invalid_argument);
  StandstillConfig no_period = elastic_config(4e-3);
  no_period.period_s = 0.0;
  EXPECT_THROW(StandstillPush{no_period}, std::invalid_argument) << "the elastic rate needs the sample period";
}

// Sliding ends the elastic push: the table leaving faster than a contact gives (here a slide at 50 mm/s, beyond a
// tenth of 4 mm per 10 ms) hands the compensation back to the sliding one's, and so do a new setpoint and a restart.
TEST(StandstillPush, TheElasticPushHandsBackWhenTheTableSlidesTheSetpointMovesOrTheLoopRestarts) {
  EstimatorConfig ec;
  ec.observer.c_hat_initial = 1.0;
  const FrictionEstimator e(ec, Scheme::position, two_segments(), 400.0);
  StandstillPush push(elastic_config(4e-3));
  double x = 0.7005;
  for (int k = 0; k < 5; ++k) {
    Compensation c{45.0, 45.0};
    push.apply(e, x, 0.0, 0.7, c);
  }
  Compensation pushing{45.0, 45.0};
  push.apply(e, x, 0.0, 0.7, pushing);
  EXPECT_LT(pushing.compensation_n, 45.0) << "in charge";
  Compensation sliding{-40.0, -40.0};
  push.apply(e, x - 5e-5, -0.05, 0.7, sliding);
  EXPECT_EQ(sliding.compensation_n, -40.0) << "slid: the compensator's value";
  // In charge again after a rest; then the setpoint moves away: the hold ends at once.
  for (int k = 0; k < 5; ++k) {
    Compensation c{45.0, 45.0};
    push.apply(e, x, 0.0, 0.7, c);
  }
  Compensation moved{12.0, 12.0};
  push.apply(e, x, 0.01, 0.8, moved);
  EXPECT_EQ(moved.compensation_n, 12.0);
  // And a restart (after the plant was lost, say): the contact has relaxed, the held force is stale.
  for (int k = 0; k < 5; ++k) {
    Compensation c{45.0, 45.0};
    push.apply(e, x, 0.0, 0.8, c);
  }
  push.start();
  Compensation restarted{45.0, 45.0};
  push.apply(e, x, 0.0, 0.8, restarted);
  EXPECT_EQ(restarted.compensation_n, 45.0) << "waiting again, as at a new rest";
}

TEST(CommandShaper, SaturatesAndReplacesANonFiniteLawBySafeZero) {
  CommandShaper s(ShaperConfig{100.0, 5.0});
  const Shaped high = s.shape(250.0, 0.0);
  EXPECT_EQ(high.command_n, 100.0);
  EXPECT_TRUE(high.saturated);
  const Shaped bad = s.shape(std::nan(""), 0.0);
  EXPECT_EQ(bad.command_n, 0.0);
  EXPECT_FALSE(bad.finite);
  EXPECT_EQ(s.last_command_n(), 0.0);
  EXPECT_THROW(CommandShaper(ShaperConfig{0.0, 5.0}), std::invalid_argument);
}

TEST(CommandShaper, AfterABlendItSlewsByAtMostTheStep) {
  CommandShaper s(ShaperConfig{400.0, 5.0});
  s.blend_from(10.0);
  EXPECT_DOUBLE_EQ(s.shape(100.0, 0.0).command_n, 15.0);
  EXPECT_TRUE(s.shape(100.0, 0.0).blending);
  for (int k = 0; k < 20; ++k) s.shape(100.0, 0.0);
  const Shaped done = s.shape(100.0, 0.0);
  EXPECT_EQ(done.command_n, 100.0);
  EXPECT_FALSE(done.blending);
}

// Issue 25: a torque-mode drive's speed limit. Above 9 m/s the force along the motion tapers to zero at the
// envelope's 10 m/s; a braking force passes, and below the limit nothing changes.
TEST(CommandShaper, NearTheEnvelopesSpeedTheForceAlongTheMotionTapersAndBrakingPasses) {
  ShaperConfig c{400.0, 5.0};
  c.speed_limit_fraction = 0.9;
  c.max_speed_mps = 10.0;
  CommandShaper s(c);
  EXPECT_EQ(s.shape(100.0, 8.9).command_n, 100.0);
  EXPECT_FALSE(s.shape(100.0, 8.9).saturated);
  EXPECT_NEAR(s.shape(100.0, 9.5).command_n, 50.0, 1e-9);
  EXPECT_TRUE(s.shape(100.0, 9.5).saturated);
  EXPECT_NEAR(s.shape(-100.0, -9.75).command_n, -25.0, 1e-9) << "moving backwards, pushing backwards";
  EXPECT_EQ(s.shape(100.0, 10.5).command_n, 0.0) << "beyond the envelope's speed no push along the motion";
  EXPECT_EQ(s.shape(-100.0, 9.9).command_n, -100.0) << "braking is never cut";
  EXPECT_EQ(s.last_command_n(), -100.0);
  c.speed_limit_fraction = 1.0;
  EXPECT_THROW(CommandShaper{c}, std::invalid_argument) << "a limit at the trip would never act before it";
}

// The pipeline with every default against the paper written out: u = -Kp (x - x_d) - Kd v + c^ sgn(v) f_s(x),
// with c^ from eq. (7), (8) fed the previous command.
TEST(Pipeline, TheDefaultsAreThePapersMethod) {
  const ProfileSet profile = two_segments();
  AxisController core(AxisConfig{}, profile);
  ObserverParams with_projection;  // the paper's observer, projected onto [0, 4] as every observer of tribo is
  with_projection.c_hat_max = AxisConfig{}.estimator.c_hat_max;
  FrictionObserver paper(with_projection, FrictionShape::symmetric(profile.forward));
  const PdGains gains;
  double last_u = 0.0;
  for (std::uint64_t k = 1; k <= 3000; ++k) {
    CycleInput in;
    in.seq = k;
    in.sample_time_ns = static_cast<std::int64_t>(k) * 1'000'000;
    in.position_m = 0.3 + 0.4 * std::sin(1e-3 * static_cast<double>(k));
    in.velocity_mps = 0.4 * std::cos(1e-3 * static_cast<double>(k));
    in.applied_force_n = 1e3;  // not the paper's input: must not reach the observer
    in.setpoint_m = 0.5;
    const CycleOutput out = core.step(in);
    const double c_hat = paper.update(in.position_m, in.velocity_mps, last_u, 1e-3);
    const double u = std::clamp(pd_force_n(gains, in.position_m, in.setpoint_m, in.velocity_mps) +
                                    paper.friction_estimate_n(in.position_m, in.velocity_mps),
                                -400.0, 400.0);
    ASSERT_DOUBLE_EQ(out.c_hat, c_hat) << "sample " << k;
    ASSERT_DOUBLE_EQ(out.command_n, u) << "sample " << k;
    last_u = u;
  }
}


TEST(Notch, PassesDcTakesItsDepthAtItsFrequencyAndStartsWithoutAStep) {
  NotchConfig n;
  n.hz = 150.0;
  const double T = 1e-3;
  const Biquad q = notch_biquad(n, T);
  EXPECT_NEAR(std::abs(q.at(0.0, T)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(q.at(2.0 * M_PI * 150.0, T)), n.depth, 1e-9) << "prewarped: the depth at 150 Hz exactly";
  EXPECT_NEAR(std::abs(q.at(2.0 * M_PI * 10.0, T)), 1.0, 0.01) << "a decade below: through";
  NotchFilter f(n, T);
  EXPECT_DOUBLE_EQ(f.step(40.0), 40.0) << "primed at its first input: no step into the filter";
  double y = 0.0;
  for (int i = 0; i < 200; ++i) y = f.step(i < 100 ? 40.0 : -40.0);
  EXPECT_NEAR(y, -40.0, 1e-6) << "a held input comes through";
  // A 150 Hz input at the depth.
  double peak = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double out = f.step(std::sin(2.0 * M_PI * 150.0 * i * T));
    if (i > 1500) peak = std::max(peak, std::fabs(out));
  }
  EXPECT_NEAR(peak, n.depth, 0.01);
  EXPECT_TRUE(std::isnan(f.step(std::nan("")))) << "a bad input passes to the shaper, which refuses it";
  NotchFilter off(NotchConfig{}, T);
  EXPECT_EQ(off.step(12.5), 12.5);
  n.hz = 500.0;
  EXPECT_THROW(NotchFilter(n, T), std::invalid_argument) << "at the Nyquist frequency";
}
