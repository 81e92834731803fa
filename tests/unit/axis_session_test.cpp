// The controller's per-axis policy (control/axis_session.hpp), sample by sample: how it starts, where the reference
// resumes, what a standby follows, when it trips. These decisions used to live inline in the node and could only
// be tested with processes and timing.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tribo/control/axis_session.hpp"

using namespace tribo;
using namespace tribo::control;

namespace {
constexpr std::uint64_t kOwn = 11, kOther = 22, kPlantA = 1, kPlantB = 2;
constexpr std::int64_t kPeriodNs = 1'000'000;

struct Options {
  bool auto_start = true;
  bool resume = false;
  bool standby = false;
  Scheme scheme = Scheme::none;
};

AxisSession make(const Options& o) {
  AxisConfig c;
  c.scheme = o.scheme;
  c.gains = PdGains{1000.0, 0.0};
  c.output.force_limit_n = 400.0;
  c.output.bumpless_step_n = 5.0;
  c.estimator.observer.c_hat_initial = 0.5;
  SupervisorConfig sup;
  sup.consistent_samples = 3;
  sup.start = o.auto_start ? Start::automatic : Start::enable;
  sup.plant_loss = o.resume ? PlantLoss::resume : PlantLoss::latch;
  EnvelopeLimits env;
  env.travel_min_m = -1.0;
  env.travel_max_m = 1.0;
  Trajectory ref;  // square: 0.1 m for the first 2 s of each 4 s, then 0
  ref.levels = SquareWave{0.0, 0.1, 4.0};
  const ProfileSet flat{FrictionProfile(1.0, 0.0, std::vector<double>(10, 10.0)),
                        FrictionProfile(1.0, 0.0, std::vector<double>(10, 10.0)), false};
  AxisSession s(0, c, o.scheme == Scheme::none ? ProfileSet{} : flat, sup, env, ref,
                SessionConfig{OnEnable::resume, o.standby ? Role::standby : Role::active});
  s.set_own_id(kOwn);
  return s;
}

// A plant that writes samples of one writer, one per period, on its own clock.
struct Plant {
  std::uint64_t source;
  std::int64_t t_ns;
  std::uint64_t seq = 0;
  double x = 0.0;
  double applied = 0.0;
  std::uint64_t applying = kOwn;  // whose commands it applies
  SessionSample next() {
    SessionSample s;
    s.source = source;
    s.seq = ++seq;
    t_ns += kPeriodNs;
    s.sample_time_ns = t_ns;
    s.arrival_ns = t_ns;
    s.position_m = x;
    s.applied_force_n = applied;
    s.command_source = applying;
    return s;
  }
};
}  // namespace

TEST(AxisSession, TheFirstPlantTakenOnItsOwnGetsTheLawAtOnceAfterTheConsistentSamples) {
  AxisSession s = make({});
  Plant p{kPlantA, 0};
  p.applying = 0;  // nobody's commands yet
  std::vector<SessionStep> steps;
  for (int k = 0; k < 5; ++k) steps.push_back(s.step(p.next()));
  EXPECT_FALSE(steps[0].enable);
  EXPECT_FALSE(steps[1].enable);
  ASSERT_TRUE(steps[2].enable) << "driven at the third consistent sample";
  EXPECT_EQ(steps[1].out.command_n, 0.0) << "the safe action before";
  EXPECT_DOUBLE_EQ(steps[2].out.command_n, 1000.0 * 0.1) << "the law at once, as in the paper's experiment";
  EXPECT_FALSE(steps[2].out.blending);
  EXPECT_TRUE(steps[2].origin_changed);
  EXPECT_EQ(s.origin_ns(), 3 * kPeriodNs) << "the reference starts at the first driven sample";
}

TEST(AxisSession, AStartAnOperatorEnabledSlewsFromWhatThePlantApplies) {
  Options o;
  o.auto_start = false;
  AxisSession s = make(o);
  Plant p{kPlantA, 0};
  p.applied = 40.0;
  for (int k = 0; k < 10; ++k) EXPECT_FALSE(s.step(p.next()).enable) << "start = enable: waits";
  EXPECT_EQ(s.enable(), EnableResult::enabled);
  const SessionStep first = s.step(p.next());
  ASSERT_TRUE(first.enable);
  EXPECT_TRUE(first.out.blending);
  EXPECT_DOUBLE_EQ(first.out.command_n, 40.0 + 5.0) << "one bumpless step from the applied 40 N towards 100 N";
}

TEST(AxisSession, AfterATransientTheSamePlantKeepsItsTimelineAndTheCommandResumesFromTheLastOne) {
  Options o;
  o.resume = true;
  AxisSession s = make(o);
  Plant p{kPlantA, 0};
  SessionStep r;
  for (int k = 0; k < 100; ++k) r = s.step(p.next());
  ASSERT_TRUE(r.enable);
  const double last = r.out.command_n;
  const std::int64_t origin = s.origin_ns();
  s.on_loss();
  p.x = 0.05;  // the law now asks for 50 N; the plant applied `last` until the loss
  p.t_ns += 10 * kPeriodNs;  // silent for 10 periods, then consistent again
  p.seq += 10;
  std::vector<SessionStep> after;
  for (int k = 0; k < 6; ++k) after.push_back(s.step(p.next()));
  std::size_t first = 0;
  while (first < after.size() && !after[first].enable) ++first;
  ASSERT_LT(first, after.size()) << "the same plant resumes without an enable";
  EXPECT_DOUBLE_EQ(after[first].out.command_n, last - 5.0) << "one step from the last command, towards 50 N";
  EXPECT_EQ(s.origin_ns(), origin) << "the same plant keeps its timeline";
  EXPECT_FALSE(after[first].origin_changed);
}

TEST(AxisSession, ANewPlantOnAnotherClockResumesTheReferenceWhereItStopped) {
  AxisSession s = make({});
  Plant a{kPlantA, 0};
  for (int k = 0; k < 1500; ++k) s.step(a.next());  // the reference ran to 1.497 s
  Plant b{kPlantB, 100'000'000'000};                 // another host's clock, at 100 s
  SessionStep r = s.step(b.next());
  EXPECT_FALSE(r.enable) << "another plant always needs an enable";
  for (int k = 0; k < 3; ++k) s.step(b.next());
  EXPECT_EQ(s.enable(), EnableResult::enabled);
  r = s.step(b.next());
  ASSERT_TRUE(r.enable);
  EXPECT_TRUE(r.origin_changed);
  EXPECT_NEAR(static_cast<double>(b.t_ns - s.origin_ns()) * 1e-9, 1.497, 1e-9) << "resumes at 1.497 s";
  EXPECT_EQ(r.in.setpoint_m, 0.1);
  for (int k = 0; k < 600; ++k) r = s.step(b.next());
  EXPECT_EQ(r.in.setpoint_m, 0.0) << "past 2 s of reference time the square wave is low; restarted it would be high";
}

TEST(AxisSession, AStandbyFollowsTheActiveControllersOriginAndCHatUntilThePlantAppliesItsCommands) {
  Options o;
  o.standby = true;
  o.scheme = Scheme::position;
  AxisSession s = make(o);
  Plant p{kPlantA, 0};
  p.applying = kOther;  // the active controller drives
  p.x = 0.01;
  SessionStep r;
  for (int k = 0; k < 20; ++k) {
    SessionSample in = p.next();
    in.followed_origin_ns = 7 * kPeriodNs;
    in.followed_c_hat = 0.8;
    r = s.step(in);
  }
  EXPECT_FALSE(r.in_control);
  EXPECT_EQ(s.origin_ns(), 7 * kPeriodNs);
  EXPECT_DOUBLE_EQ(s.core().c_hat(), 0.8);
  EXPECT_EQ(r.trip, 0u) << "a standby never counts the active controller as a foreign writer";
  EXPECT_TRUE(r.enable) << "it computes and sends every cycle, at its lower strength";
  p.applying = kOwn;  // the active one died: the plant applies the standby's commands
  SessionSample in = p.next();
  in.followed_c_hat = 0.3;
  r = s.step(in);
  EXPECT_TRUE(r.in_control);
  EXPECT_NE(s.core().c_hat(), 0.3) << "in control it learns on its own";
}

TEST(AxisSession, AnotherWritersCommandsAppliedForFiveDrivenSamplesStopTheAxis) {
  AxisSession s = make({});
  Plant p{kPlantA, 0};
  for (int k = 0; k < 10; ++k) ASSERT_EQ(s.step(p.next()).trip, 0u);
  p.applying = kOther;
  for (std::uint32_t k = 1; k < kForeignSamples; ++k) EXPECT_EQ(s.step(p.next()).trip, 0u) << k;
  const SessionStep r = s.step(p.next());
  EXPECT_EQ(r.trip, kFaultForeignWriter);
  EXPECT_FALSE(r.enable);
  EXPECT_EQ(r.out.command_n, 0.0);
  EXPECT_EQ(s.supervisor().state(), LinkState::latched);
  p.applying = kOwn;
  EXPECT_FALSE(s.step(p.next()).enable) << "latched until an enable";
}

// A stall of the active controller lets the plant apply its hot standby's commands (DDS ownership: the standby's
// are applied while the active one is silent); the active one keeps driving and takes the plant back when its
// commands come again, instead of tripping on "another writer" and leaving the table undriven.
TEST(AxisSession, TheStandbyCoveringAStallOfTheActiveOneIsAPeerNotAForeignWriter) {
  AxisSession s = make({});
  Plant p{kPlantA, 0};
  for (int k = 0; k < 10; ++k) ASSERT_EQ(s.step(p.next()).trip, 0u);
  p.applying = kOther;
  for (std::uint32_t k = 0; k < 3 * kForeignSamples; ++k) {
    SessionSample in = p.next();
    in.command_source_is_peer = true;
    const SessionStep r = s.step(in);
    ASSERT_EQ(r.trip, 0u) << k;
    EXPECT_FALSE(r.in_control);
    EXPECT_TRUE(r.enable) << "it goes on computing and sending: the plant takes its commands when they come";
  }
  p.applying = kOwn;
  EXPECT_TRUE(s.step(p.next()).in_control);
  EXPECT_EQ(s.supervisor().state(), LinkState::active);
}

TEST(AxisSession, LeavingTheTravelStopsTheAxisAndAnEnableWaitsUntilItIsBackInside) {
  AxisSession s = make({});
  Plant p{kPlantA, 0};
  for (int k = 0; k < 10; ++k) s.step(p.next());
  p.x = 1.2;
  SessionStep r = s.step(p.next());
  EXPECT_EQ(r.trip, kFaultTravel);
  EXPECT_EQ(r.envelope.value, 1.2);
  EXPECT_EQ(r.out.command_n, 0.0);
  EXPECT_EQ(s.enable(), EnableResult::outside_envelope);
  p.x = 0.5;
  s.step(p.next());
  EXPECT_EQ(s.enable(), EnableResult::enabled);
  r = s.step(p.next());
  EXPECT_TRUE(r.enable);
  EXPECT_TRUE(r.out.blending) << "an enabled restart slews";
}

TEST(AxisSession, ANonFiniteSampleGetsZeroForceWithoutATripAndKeepsAnEnableWaiting) {
  AxisSession s = make({});
  Plant p{kPlantA, 0};
  for (int k = 0; k < 10; ++k) s.step(p.next());
  SessionSample bad = p.next();
  bad.position_m = std::nan("");
  const SessionStep r = s.step(bad);
  EXPECT_EQ(r.trip, 0u);
  EXPECT_FALSE(r.enable);
  EXPECT_FALSE(r.out.input_valid);
  EXPECT_EQ(r.out.command_n, 0.0);
  EXPECT_FALSE(s.last_check().inside());
}
