// The controller's plant supervision and bumpless transfer: which samples are driven, when it latches, what an
// enable needs, and how the command slews after an enable or a scheme switch.
#include <gtest/gtest.h>

#include <cmath>

#include "tribo/control/axis_controller.hpp"
#include "tribo/control/plant_supervisor.hpp"

using namespace tribo;
using namespace tribo::control;

namespace {
constexpr std::int64_t kPeriod = 1'000'000;

// A plant writer: consecutive samples one period apart, arriving 50 us after they were taken.
struct Feed {
  std::uint64_t source;
  std::uint64_t seq = 0;
  std::int64_t t_ns = 0;
  PlantSupervisor::Decision next(PlantSupervisor& s) {
    ++seq;
    t_ns += kPeriod;
    return s.on_sample(source, seq, t_ns, t_ns + 50'000);
  }
};

SupervisorConfig config(bool auto_start = true, bool resume = false) {
  SupervisorConfig c;
  c.consistent_samples = 5;
  c.start = auto_start ? Start::automatic : Start::enable;
  c.plant_loss = resume ? PlantLoss::resume : PlantLoss::latch;
  return c;
}
}  // namespace

TEST(PlantSupervisor, DrivesTheFirstPlantOnlyAfterConsistentSamples) {
  PlantSupervisor s(config());
  Feed a{1};
  for (int i = 1; i < 5; ++i) EXPECT_FALSE(a.next(s).drive) << "sample " << i;
  const auto d = a.next(s);
  EXPECT_TRUE(d.drive);
  EXPECT_TRUE(d.started);
  EXPECT_FALSE(a.next(s).started);
  EXPECT_EQ(s.state(), LinkState::active);
}

TEST(PlantSupervisor, StartEnableWaitsForTheOperator) {
  PlantSupervisor s(config(false));
  Feed a{1};
  EXPECT_EQ(s.enable(), EnableResult::not_ready);
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(a.next(s).drive);
  EXPECT_EQ(s.enable(), EnableResult::enabled);
  EXPECT_TRUE(a.next(s).started);
}

TEST(PlantSupervisor, ALostPlantLatchesAndAnotherPlantNeedsAnEnable) {
  PlantSupervisor s(config());
  Feed a{1};
  for (int i = 0; i < 10; ++i) a.next(s);
  ASSERT_EQ(s.state(), LinkState::active);
  s.on_loss();
  EXPECT_EQ(s.state(), LinkState::latched);
  EXPECT_EQ(s.faults(), kFaultPlantLost);
  Feed b{2, 0, a.t_ns + 500 * kPeriod};
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(b.next(s).drive) << "a new plant is never taken on its own";
  EXPECT_TRUE(s.ready());
  EXPECT_EQ(s.enable(), EnableResult::enabled);
  const auto d = b.next(s);
  EXPECT_TRUE(d.drive);
  EXPECT_TRUE(d.started);
  EXPECT_EQ(s.faults(), 0u);
}

TEST(PlantSupervisor, AnEnableBeforeTheSamplesAreConsistentIsRefused) {
  PlantSupervisor s(config());
  Feed a{1};
  for (int i = 0; i < 10; ++i) a.next(s);
  s.on_loss();
  Feed b{2};
  b.next(s);
  b.next(s);
  EXPECT_EQ(s.enable(), EnableResult::not_ready);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(b.next(s).drive);
}

TEST(PlantSupervisor, AnotherWriterWhileActiveLatches) {
  PlantSupervisor s(config());
  Feed a{1}, b{2};
  for (int i = 0; i < 10; ++i) a.next(s);
  b.t_ns = a.t_ns;
  EXPECT_FALSE(b.next(s).drive);
  EXPECT_EQ(s.state(), LinkState::latched);
  EXPECT_EQ(s.faults(), kFaultPlantChanged);
  EXPECT_FALSE(a.next(s).drive) << "latched: not even the old plant";
}

TEST(PlantSupervisor, ASequenceOrTimeJumpLatches) {
  PlantSupervisor s(config());
  Feed a{1};
  for (int i = 0; i < 10; ++i) a.next(s);
  a.t_ns += 5 * kPeriod;  // five periods without a sample, before the deadline said so
  EXPECT_FALSE(a.next(s).drive);
  EXPECT_EQ(s.faults(), kFaultPlantGap);
}

TEST(PlantSupervisor, ResumeDrivesTheSamePlantAgainButNotAnother) {
  PlantSupervisor s(config(true, true));
  Feed a{1};
  for (int i = 0; i < 10; ++i) a.next(s);
  s.on_loss();
  EXPECT_EQ(s.state(), LinkState::waiting);
  a.t_ns += 10 * kPeriod;
  int driven_after = 0;
  for (int i = 1; i <= 10 && driven_after == 0; ++i) {
    if (a.next(s).drive) driven_after = i;
  }
  EXPECT_EQ(driven_after, 1) << "the same plant's next sample in sequence resumes";
  a.t_ns += 5 * kPeriod;
  EXPECT_TRUE(a.next(s).drive) << "a jump of the same plant is noted and driven on";
  EXPECT_TRUE(s.faults() & kFaultPlantGap);
  s.on_loss();
  Feed b{2, 0, a.t_ns};
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(b.next(s).drive);
  EXPECT_EQ(s.state(), LinkState::latched);
}

TEST(PlantSupervisor, OperatorDisableLatchesUntilEnable) {
  PlantSupervisor s(config());
  Feed a{1};
  for (int i = 0; i < 10; ++i) a.next(s);
  s.disable();
  EXPECT_FALSE(a.next(s).drive);
  EXPECT_EQ(s.faults(), kFaultOperator);
  EXPECT_EQ(s.enable(), EnableResult::enabled);
  EXPECT_TRUE(a.next(s).drive);
}

TEST(PlantSupervisor, ALossBeforeAnyPlantIsNotAFault) {
  PlantSupervisor s(config());
  s.on_loss();
  Feed a{1};
  for (int i = 0; i < 5; ++i) a.next(s);
  EXPECT_EQ(s.state(), LinkState::active);
  EXPECT_EQ(s.faults(), 0u);
}

namespace {
AxisConfig blend_config(double step_n) {
  AxisConfig c;
  c.scheme = Scheme::constant;
  c.output.bumpless_step_n = step_n;
  c.estimator.observer.c_hat_initial = 0.0;
  c.estimator.observer.k = 100.0;  // learns within a fraction of a second at these speeds
  c.estimator.input = ObserverInput::applied;  // the samples below carry the force w as the applied force
  return c;
}
CycleInput sample(std::uint64_t seq, double x, double v, double w, double xd) {
  CycleInput in;
  in.seq = seq;
  in.sample_time_ns = static_cast<std::int64_t>(seq) * kPeriod;
  in.position_m = x;
  in.velocity_mps = v;
  in.applied_force_n = w;
  in.setpoint_m = xd;
  return in;
}
// The constant observer sliding at 0.2 m/s against 50 N for 2 s (samples 1..2000, the setpoint following x, so the
// PD force is 0): it learns c^ = 50 N. Returns the last output; x is where the table is.
CycleOutput slide_two_seconds(AxisController& core, double& x) {
  CycleOutput out;
  for (std::uint64_t k = 1; k <= 2000; ++k) {
    x += 0.2e-3;
    out = core.step(sample(k, x, 0.2, 50.0, x));
  }
  return out;
}
}  // namespace

TEST(BumplessTransfer, AfterStartTheCommandSlewsFromZeroByAtMostTheStep) {
  AxisController core(blend_config(5.0), ProfileSet{});
  core.start(false);
  double last = 0.0;
  int blending = 0;
  for (std::uint64_t k = 1; k <= 100; ++k) {
    const CycleOutput out = core.step(sample(k, 0.0, 0.0, 0.0, 1.0));  // PD alone wants 200 N
    ASSERT_LE(std::fabs(out.command_n - last), 5.0 + 1e-12) << "cycle " << k;
    if (out.blending) ++blending;
    last = out.command_n;
  }
  EXPECT_EQ(blending, 39);  // 5 N per cycle up to 200 N: 39 slewed cycles, the 40th is the law's own value
  EXPECT_DOUBLE_EQ(last, 200.0);
}

TEST(BumplessTransfer, WithoutStartTheLawActsAtOnce) {
  AxisController core(blend_config(5.0), ProfileSet{});
  EXPECT_DOUBLE_EQ(core.step(sample(1, 0.0, 0.0, 0.0, 1.0)).command_n, 200.0);
}

TEST(BumplessTransfer, StartKeepsOrResetsTheObserver) {
  AxisController core(blend_config(1e6), ProfileSet{});
  double x = 0.0;
  for (std::uint64_t k = 1; k <= 2000; ++k) {  // constant speed against 40 N of Coulomb friction
    x += 0.5e-3;
    core.step(sample(k, x, 0.5, 40.0, x));
  }
  const double learnt = core.c_hat();
  ASSERT_NEAR(learnt, 40.0, 0.5);
  core.start(false);
  EXPECT_DOUBLE_EQ(core.c_hat(), learnt);
  core.start(true);
  EXPECT_DOUBLE_EQ(core.c_hat(), 0.0);
}

TEST(BumplessTransfer, ASchemeSwitchCarriesTheFrictionLevelAndSlews) {
  const FrictionProfile profile(1.0, 0.0, {40.0, 60.0});  // mean 50 N
  AxisConfig c = blend_config(2.0);
  AxisController core(c, ProfileSet::symmetric(profile));
  double x = 0.0;
  const CycleOutput out = slide_two_seconds(core, x);
  ASSERT_NEAR(core.c_hat(), 50.0, 1.0);  // constant observer: the mean level in N
  Tuning t = core.tuning();
  t.scheme = Scheme::position;
  ASSERT_STREQ(AxisController::check(t, true), "");
  core.retune(t);
  EXPECT_NEAR(core.c_hat(), 1.0, 0.02);  // the same level as a scale of f_s, whose mean is 50 N
  const double before = out.command_n;
  x += 0.2e-3;
  const CycleOutput after = core.step(sample(2001, x, 0.2, 50.0, x));
  EXPECT_LE(std::fabs(after.command_n - before), 2.0 + 1e-12);
}

TEST(BumplessTransfer, CheckRefusesBadTunings) {
  Tuning t;
  t.scheme = Scheme::position;
  EXPECT_STRNE(AxisController::check(t, false), "");
  t.scheme = Scheme::constant;
  t.k = 0.0;
  EXPECT_STRNE(AxisController::check(t, true), "");
  t.k = 1.0;
  t.gains.kp_n_per_m = std::nan("");
  EXPECT_STRNE(AxisController::check(t, true), "");
}

TEST(BumplessTransfer, ASchemeSwitchCarriesTheBristleIntoTheNewSchemesUnits) {
  const FrictionProfile profile(1.0, 0.0, {40.0, 60.0});  // mean 50 N
  AxisConfig c = blend_config(2.0);
  c.presliding.bristle_m = 1e-3;
  AxisController core(c, ProfileSet::symmetric(profile));
  double x = 0.0;
  const CycleOutput out = slide_two_seconds(core, x);
  ASSERT_NEAR(out.friction_estimate_n, 50.0, 1.0) << "constant scheme, bristle in units of 1: c^ (N) times ~1";
  Tuning t = core.tuning();
  t.scheme = Scheme::position;
  core.retune(t);
  x += 0.2e-3;
  const CycleOutput after = core.step(sample(2001, x, 0.2, 50.0, x));
  // The bristle now in newtons of f_s: c^ (about 1) times about 50 N, not 1 N (units of the old scheme).
  EXPECT_NEAR(after.friction_estimate_n, out.friction_estimate_n, 0.05 * out.friction_estimate_n);
  t.scheme = Scheme::constant;
  core.retune(t);
  x += 0.2e-3;
  const CycleOutput back = core.step(sample(2002, x, 0.2, 50.0, x));
  EXPECT_NEAR(back.friction_estimate_n, out.friction_estimate_n, 0.05 * out.friction_estimate_n)
      << "and back: not c^ (50 N) times 50";
}
