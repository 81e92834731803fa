// The observers beyond the paper (issue 8): each property pinned on the loop that tribo-sim runs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "closed_loop.hpp"
#include "tribo/control/observer.hpp"

using namespace tribo;
using namespace tribo::control;

namespace {
Params paper(std::vector<std::string> sets = {}) {
  Params p;
  for (const auto& s : sets) set_param(s, p);
  validate(p);
  return p;
}
Params ballscrew(std::vector<std::string> sets = {}) {
  Params p;
  load_params_yaml(std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml", p);
  for (const auto& s : sets) set_param(s, p);
  validate(p);
  return p;
}
test::LoopRun run(const Params& p, double delay_s = 0.0) {
  return test::closed_loop(p, plant_profile(p.plant), controller_profile(p), delay_s);
}
// |c^ - c| after n samples at constant speed v over a flat 80 N profile, the force balancing friction (c = 1).
// The paper's observer, unprojected (c^ free in R), at constant speed v for n samples: |c^ - c|.
double error_at_speed(ObserverUpdate update, double v, int n) {
  ObserverParams op{1.0, 2.0, 1.0, 0.0};
  op.update = update;
  op.c_hat_min = -std::numeric_limits<double>::infinity();
  FrictionObserver obs(op, FrictionShape::symmetric(FrictionProfile(1.0, 0.0, {80.0})));
  for (int k = 0; k <= n; ++k) obs.update(v * k * 1e-3, v, 80.0, 1e-3);
  return std::fabs(obs.c_hat() - 1.0);
}
}  // namespace

TEST(ExactObserverUpdate, ConvergesAtSpeedsWhereTheEulerStepDiverges) {
  // k mu |v| f_s / m dt = 2 x 20 x 80 x 1e-3 = 3.2 > 2 at 20 m/s: the paper's Euler step is unstable.
  EXPECT_GT(error_at_speed(ObserverUpdate::euler, 20.0, 20), 1e6);
  EXPECT_LT(error_at_speed(ObserverUpdate::exact, 20.0, 20), 1e-9);
  // At low speed the two agree to first order.
  EXPECT_NEAR(error_at_speed(ObserverUpdate::euler, 0.01, 50), error_at_speed(ObserverUpdate::exact, 0.01, 50), 1e-4);
  // On the paper's scenario with 3.3 m strokes (21 m/s) the Euler step is unstable. Unprojected it blew up (friction
  // error 5329 N before the projection existed); projected onto [0, c_hat_max] it stays bounded but swings between
  // the ends of the range (19 N measured), while the exact update converges.
  const auto fast = [](const char* update) {
    return run(paper({"reference.high_m=3.3", "plant.travel_max_m=3.6", "plant.max_speed_mps=40",
                      "controller.travel_max_m=3.5", "controller.following_error_m=4", "controller.max_speed_mps=30",
                      std::string("controller.observer_update=") + update}))
        .figures();
  };
  const double euler = fast("euler").friction_error_moving_n, exact = fast("exact").friction_error_moving_n;
  EXPECT_GT(euler, 3.0 * exact);
  EXPECT_LT(euler, 4.0 * 80.0) << "projected: never more than c_hat_max times the largest f_s";
  EXPECT_LT(exact, 5.0);
}

TEST(StandstillBreakaway, EndsEveryStrokeOfThePaperScenarioAtTheSetpointWithoutALimitCycle) {
  const test::LoopRun without = run(paper());
  const test::LoopRun with = run(paper({"controller.standstill=breakaway"}));
  double worst_without = 0.0;
  for (double e : without.stroke_end_errors()) worst_without = std::max(worst_without, std::fabs(e));
  EXPECT_GT(worst_without, 0.01) << "the paper's method sticks centimetres short";
  for (double e : with.stroke_end_errors()) EXPECT_LE(std::fabs(e), 1e-6);
  // No limit cycle: once at rest within the tolerance, the table does not move again until the setpoint changes.
  bool settled = false;
  int moves_after_settling = 0;
  for (std::size_t i = 1; i < with.samples.size(); ++i) {
    const test::LoopSample& s = with.samples[i];
    if (s.setpoint_m != with.samples[i - 1].setpoint_m) settled = false;
    if (settled && s.v_mps != 0.0) ++moves_after_settling;
    if (s.v_mps == 0.0 && std::fabs(s.x_m - s.setpoint_m) <= 1e-6) settled = true;
  }
  EXPECT_EQ(moves_after_settling, 0);
}

TEST(StandstillBreakaway, OnTheRealisticScenarioStopsWithinTheToleranceOfFourCounts) {
  for (double e : run(ballscrew({"controller.standstill=breakaway"})).stroke_end_errors()) EXPECT_LE(std::fabs(e), 2.5e-6);
}

TEST(PhaseTracking, RecoversTheAdvantageAfterTheProfileShifts) {
  const double unshifted = run(paper()).figures().friction_error_moving_n;
  for (int segments : {1, 2, 5}) {
    const std::string shift = "plant.profile_shift_m=" + std::to_string(0.01 * segments);
    const double lost = run(paper({shift})).figures().friction_error_moving_n;
    const test::LoopRun tracked = run(paper({shift, "controller.phase_candidates=200"}));
    std::printf("[figure] shift of %d segment(s): friction error %.2f N untracked, %.2f N tracked (%.2f N unshifted); "
                "offset found %.4f m\n", segments, lost, tracked.figures().friction_error_moving_n, unshifted,
                tracked.phase_offset_m);
    EXPECT_GT(lost, 5.0 * unshifted) << "a shift removes the method's advantage";
    EXPECT_LT(tracked.figures().friction_error_moving_n, 1.3 * unshifted);
    EXPECT_NEAR(tracked.phase_offset_m, 0.01 * segments, 0.005 + 1e-9) << "within one candidate spacing";
  }
  // A fraction of the lead on the realistic scenario.
  const double screw = run(ballscrew()).figures().friction_error_moving_n;
  const double screw_lost = run(ballscrew({"plant.profile_shift_m=0.0003"})).figures().friction_error_moving_n;
  const double screw_tracked =
      run(ballscrew({"plant.profile_shift_m=0.0003", "controller.phase_candidates=200"})).figures().friction_error_moving_n;
  std::printf("[figure] ballscrew shifted 0.3 mm: %.2f N untracked, %.2f N tracked (%.2f N unshifted)\n", screw_lost,
              screw_tracked, screw);
  EXPECT_GT(screw_lost, 1.2 * screw);
  EXPECT_LT(screw_tracked, screw);
}

TEST(DelayAware, PairsTheForceWithItsIntervalUnderAOnePeriodDelay) {
  const Params naive = paper({"controller.observer_input=command"});
  const Params aware = paper({"controller.observer_input=applied", "controller.predict_s=0.0015"});
  const double e_naive = run(naive, 1e-3).figures().friction_error_moving_n;
  const double e_aware = run(aware, 1e-3).figures().friction_error_moving_n;
  std::printf("[figure] 1-period delay: friction error %.2f N naive, %.2f N delay-aware\n", e_naive, e_aware);
  EXPECT_LT(e_aware, 0.2 * e_naive);
}

TEST(OnlineLearning, LearnsTheProfileWithoutAScan) {
  const double constant = run(paper({"controller.scheme=constant"})).figures().friction_error_moving_n;
  const double learnt =
      run(paper({"controller.scheme=constant", "controller.learn_bins=100", "controller.learn_period_m=1"}))
          .figures()
          .friction_error_moving_n;
  std::printf("[figure] no profile: friction error %.2f N constant observer, %.2f N learning\n", constant, learnt);
  EXPECT_LT(learnt, 0.25 * constant);
}
