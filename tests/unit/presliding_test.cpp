// Presliding (controller/presliding.hpp, issue 17): each piece alone, then the loop on the LuGre scenarios, where the
// paper's scheme hunts at every stroke end and forgets c^ during the dwell.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "closed_loop.hpp"
#include "tribo/params/params.hpp"
#include "tribo/control/presliding.hpp"
#include "tribo/plant/config.hpp"
#include "tribo/monitor/strokes.hpp"

using namespace tribo;
using tribo::control::Bristle;
using tribo::control::PreslidingParams;
using tribo::control::ReversalTracker;

TEST(ReversalTracker, MeasuresTheTravelSinceTheLastReversalAndGatesAndFadesByIt) {
  ReversalTracker r;
  const PreslidingParams p{0.002, 0.001, 0.0};
  r.update(0.0, 0.0);
  EXPECT_EQ(r.travel_since_reversal_m(), 0.0);
  r.update(0.0005, 0.1);  // the first motion counts as a reversal, from here
  EXPECT_EQ(r.travel_since_reversal_m(), 0.0);
  r.update(0.0015, 0.1);
  EXPECT_DOUBLE_EQ(r.travel_since_reversal_m(), 0.001);
  EXPECT_TRUE(r.may_adapt(p));
  EXPECT_DOUBLE_EQ(r.fade(p), 0.5);
  r.update(0.0016, 0.0);  // at rest: no reversal, the travel holds its reference
  r.update(0.0030, 0.1);
  EXPECT_DOUBLE_EQ(r.fade(p), 1.0);
  r.update(0.0029, -0.1);  // a reversal
  EXPECT_EQ(r.travel_since_reversal_m(), 0.0);
  EXPECT_FALSE(r.may_adapt(p));
  EXPECT_EQ(r.fade(p), 0.0) << "the compensation starts from zero after a reversal";
  EXPECT_EQ(r.fade(PreslidingParams{}), 1.0) << "without fading: the paper's switch";
  EXPECT_TRUE(r.may_adapt(PreslidingParams{})) << "without the gate: always";
}

TEST(Bristle, SlidesAtTheLevelSwingsThroughZeroAfterAReversalAndNeverJumps) {
  Bristle b;
  const double l = 1e-3;  // at the mean level
  for (int i = 0; i < 100; ++i) b.update(1e-4, 50.0, 50.0, l);  // 10 mm forward
  EXPECT_NEAR(b.value(), 50.0 * (1.0 - std::exp(-10.0)), 1e-9) << "sliding: towards the level, as c^ sgn(v) f_s";
  // Back: beta = -50 + 100 exp(-s / l) crosses zero at s = l ln 2, like the contact's force.
  const double start = b.value();
  double travelled = 0.0, zero_at = -1.0, previous = b.value();
  for (int i = 0; i < 5000; ++i) {
    b.update(-1e-6, 50.0, 50.0, l);
    travelled += 1e-6;
    EXPECT_LE(std::fabs(b.value() - previous), 50.0 * 2e-6 / l * 1.01) << "continuous, no switch";
    if (zero_at < 0.0 && b.value() <= 0.0) zero_at = travelled;
    previous = b.value();
  }
  EXPECT_NEAR(zero_at, l * std::log(1.0 + start / 50.0), 2e-6);
  EXPECT_NEAR(b.value(), -50.0 + (start + 50.0) * std::exp(-5.0), 1e-6) << "exact for any step: 5 mm in 1 um steps";
  // Into a segment of another level: it relaxes there over the travel instead of jumping.
  const double before = b.value();
  b.update(-1e-6, 70.0, 50.0, l);
  EXPECT_LT(std::fabs(b.value() - before), 0.05) << "c^ sgn(v) f_s(x) would jump by 20 N here";
  for (int i = 0; i < 10000; ++i) b.update(-1e-6, 70.0, 50.0, l);
  EXPECT_NEAR(b.value(), -70.0, 0.1);
  const double held = b.value();
  b.update(0.0, 70.0, 50.0, l);
  EXPECT_EQ(b.value(), held) << "at rest it holds";
}

namespace {

Params scenario(const char* file) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/" + file, p);
  validate(p);
  return p;
}

struct Ends : test::LoopRun::Ends {
  double friction_error_n = 0.0;
};

Ends ends_of(const Params& p) {
  const test::LoopRun run = test::closed_loop(p, plant_profile(p.plant), controller_profile(p));
  Ends e;
  static_cast<test::LoopRun::Ends&>(e) = run.ends();
  e.friction_error_n = run.figures().friction_error_moving_n;
  return e;
}

}  // namespace

// The paper's method on the paper's table with presliding: a limit cycle at every stroke end and c^ collapsing in
// the dwell (what the issue reported from a plant written elsewhere). The remedy, with the presliding distance d of
// the table: the observer gated 5 d past each reversal and the compensation carried by a bristle of 1.25 d.
TEST(PreslidingLoop, OnThePaperTableWithLuGreTheRemedyEndsTheHuntingAndKeepsCHat) {
  Params paper = scenario("paper-lugre.yaml");
  paper.controller.axis.estimator.input = control::ObserverInput::command;  // the paper's method (tribo-sim --compare's "paper (position)")
  const Ends today = ends_of(paper);
  ASSERT_GT(today.strokes, 8u);
  EXPECT_EQ(today.hunting, today.strokes) << "the paper's scheme hunts at every stroke end";
  EXPECT_GT(today.mean_reversals, 20.0);
  EXPECT_GT(today.worst_drift, 0.5) << "and c^ collapses during the dwell";

  const double d = plant::presliding_distance_m(paper.plant);
  Params remedy = paper;
  remedy.controller.axis.presliding.adapt_after_m = 5.0 * d;
  remedy.controller.axis.presliding.bristle_m = 1.25 * d;
  const Ends fixed = ends_of(remedy);
  EXPECT_EQ(fixed.hunting, 0u) << "at rest through the second half of every dwell";
  EXPECT_LT(fixed.worst_drift, 0.10) << "c^ at the end of each dwell within 10 % of its value at the arrival";
  Params constant = paper;
  constant.controller.axis.scheme = Scheme::constant;
  const Ends constant_ends = ends_of(constant);
  EXPECT_LT(fixed.friction_error_n, constant_ends.friction_error_n / 3.0)
      << "the position-dependent scheme at most a third of the constant one's friction error";
  EXPECT_GT(today.friction_error_n, constant_ends.friction_error_n) << "where today it is worse (the issue's finding)";
}

// The recommended preset on the realistic ballscrew with presliding: every stroke ends within 10 um, c^ within
// 10 % over each dwell, a third of the constant scheme's friction error.
TEST(PreslidingLoop, ThePresetOnTheBallscrewWithLuGreEndsEachStrokeWithinTenMicrometresWithoutHunting) {
  Params p = scenario("ballscrew-lugre.yaml");
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/controller-robust.yaml", p);
  validate(p);
  const Ends preset = ends_of(p);
  ASSERT_GT(preset.strokes, 8u);
  EXPECT_LT(preset.worst_end_error_m, 10e-6);
  EXPECT_LT(preset.worst_drift, 0.10);
  // The stand-still push waits 2 ms at rest and ramps: without the wait it kicked at every reversal's zero
  // velocity and three of the ten dwells hunted (1, 5 and 16 reversals).
  EXPECT_EQ(preset.hunting, 0u) << preset.mean_reversals << " reversals per dwell";
  Params kicking = p;
  kicking.controller.axis.standstill.wait_s = 0.0;
  kicking.controller.axis.standstill.ramp_s = 0.0;
  EXPECT_GT(ends_of(kicking).hunting, 0u) << "the wait is what ends the hunting";
  Params constant = scenario("ballscrew-lugre.yaml");
  constant.controller.axis.scheme = Scheme::constant;
  EXPECT_LT(preset.friction_error_n, ends_of(constant).friction_error_n / 3.0);
}
