#include <gtest/gtest.h>

#include <cmath>

#include "tribo/plant/emulator.hpp"

using namespace tribo;
using namespace tribo::plant;
using namespace tribo::guard;

namespace {
constexpr std::int64_t kMs = 1'000'000;
PlantEmulator make(double force_limit = 1000.0, bool latch = true) {  // latching on: the safe mode
  EmulatorConfig cfg;
  cfg.guard.force_limit_n = force_limit;
  cfg.guard.latch_faults = latch;
  // High friction so that the table stays put and only the force bookkeeping is tested.
  return PlantEmulator(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {900.0})), 0.0, 0);
}
}  // namespace

TEST(PlantEmulator, ReportsTheMeanForceAppliedOverThePeriodAndTheArrivalInstant) {
  PlantEmulator emu = make();
  PlantSample s0 = emu.sample(1 * kMs);
  EXPECT_EQ(s0.seq, 0u);
  emu.command({1 * kMs + kMs / 4, 1, s0.seq, 100.0, true});  // arrives a quarter period late
  const PlantSample s1 = emu.sample(2 * kMs);
  EXPECT_NEAR(s1.applied_force_n, 75.0, 1e-9);
  EXPECT_EQ(s1.answered_seq, 0u);
  EXPECT_EQ(s1.fault_flags, 0u);
}

TEST(PlantEmulator, WatchdogZeroesTheForceThreePeriodsAfterTheLastFreshCommand) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, s.seq, 100.0, true});
  for (int k = 2; k <= 4; ++k) {
    s = emu.sample(k * kMs);
    EXPECT_NEAR(s.applied_force_n, 100.0, 1e-9) << k;
  }
  s = emu.sample(5 * kMs);  // the force stopped at 4 ms
  EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
  EXPECT_TRUE(s.fault_flags & kFaultCommandStale);
  EXPECT_GE(s.commands_missed, 3u);
}

TEST(PlantEmulator, WithoutLatchingRefusesNonFiniteOutOfRangeAndRegressingCommandsOneByOne) {
  PlantEmulator emu = make(200.0, /*latch=*/false);
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 5, s.seq, 50.0, true});
  s = emu.sample(2 * kMs);
  EXPECT_NEAR(s.applied_force_n, 50.0, 1e-9);
  const CommandEvent bad[] = {{2 * kMs, 6, s.seq, NAN, true},
                              {2 * kMs, 7, s.seq, INFINITY, true},
                              {2 * kMs, 8, s.seq, 250.0, true},
                              {2 * kMs, 4, s.seq, 10.0, true},     // sequence regressed
                              {2 * kMs, 9, s.seq + 5, 10.0, true}}; // answers a state not yet sampled
  std::uint64_t rejected = 0;
  for (const auto& ev : bad) {
    emu.command(ev);
    EXPECT_DOUBLE_EQ(emu.force_n(), 0.0);
    s = emu.sample(s.sample_time_ns + kMs);
    EXPECT_EQ(s.commands_rejected, ++rejected);
    EXPECT_TRUE(s.fault_flags & kFaultCommandRejected);
    EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
  }
  emu.command({s.sample_time_ns, 10, s.seq, 20.0, true});
  s = emu.sample(s.sample_time_ns + kMs);
  EXPECT_NEAR(s.applied_force_n, 20.0, 1e-9);
  EXPECT_FALSE(s.fault_flags & kFaultCommandRejected);
}

TEST(PlantEmulator, ABadCommandLatchesZeroForceWithItsReasonUntilCleared) {
  struct Case {
    CommandEvent bad;
    std::uint32_t reason;
  };
  for (const Case& c : {Case{{2 * kMs, 6, 1, NAN, true}, kFaultNonFinite},
                        Case{{2 * kMs, 6, 1, 250.0, true}, kFaultOutOfRange},
                        Case{{2 * kMs, 4, 1, 10.0, true}, kFaultSequence},
                        Case{{2 * kMs, 6, 9, 10.0, true}, kFaultSequence}}) {
    PlantEmulator emu = make(200.0);
    PlantSample s = emu.sample(1 * kMs);
    emu.command({1 * kMs, 5, s.seq, 50.0, true});
    s = emu.sample(2 * kMs);
    emu.command(c.bad);
    emu.command({2 * kMs + 1000, 7, s.seq, 30.0, true});  // a good command does not undo the latch
    s = emu.sample(3 * kMs);
    EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
    EXPECT_TRUE(s.fault_flags & kFaultLatched);
    EXPECT_TRUE(s.fault_flags & c.reason) << s.fault_flags;
    emu.clear_fault(3 * kMs);
    emu.command({3 * kMs, 8, s.seq, 30.0, true});
    s = emu.sample(4 * kMs);
    EXPECT_NEAR(s.applied_force_n, 30.0, 1e-9);
    EXPECT_FALSE(s.fault_flags & (kFaultLatched | c.reason));
  }
}

TEST(PlantEmulator, AStreamThatStopsLatchesAndResumingDoesNotUnlatch) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, s.seq, 100.0, true});
  for (int k = 2; k <= 6; ++k) s = emu.sample(k * kMs);  // no command for 5 periods (controller frozen)
  EXPECT_TRUE(s.fault_flags & kFaultLatched);
  EXPECT_TRUE(s.fault_flags & kFaultCommandStale);
  emu.command({6 * kMs, 2, s.seq, 100.0, true});  // the controller thaws
  s = emu.sample(7 * kMs);
  EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
  EXPECT_EQ(s.answered_seq, 5u) << "the command is tracked though not applied";
  emu.clear_fault(7 * kMs);
  s = emu.sample(8 * kMs);
  EXPECT_FALSE(s.fault_flags & kFaultLatched) << "the watchdog starts afresh at the clear";
  for (int k = 9; k <= 11; ++k) s = emu.sample(k * kMs);  // but no command follows within 3 samples
  EXPECT_TRUE(s.fault_flags & kFaultLatched);
}

TEST(PlantEmulator, ThePlantsOwnOverrunDoesNotCountAgainstTheCommandStream) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, s.seq, 100.0, true});
  s = emu.sample(7 * kMs);  // the plant's clock woke 5 periods late and published nothing meanwhile
  EXPECT_FALSE(s.fault_flags & kFaultLatched);
  EXPECT_NEAR(s.applied_force_n, 100.0, 1e-9);
}

TEST(PlantEmulator, ANewWriterStartsItsOwnSequence) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 500, s.seq, 10.0, true, /*source=*/1});
  s = emu.sample(2 * kMs);
  emu.command({2 * kMs, 1, s.seq, 20.0, true, /*source=*/2});  // a restarted controller counts from 1
  s = emu.sample(3 * kMs);
  EXPECT_NEAR(s.applied_force_n, 20.0, 1e-9);
  EXPECT_EQ(s.commands_rejected, 0u);
  emu.command({3 * kMs, 1, s.seq, 30.0, true, /*source=*/2});  // but may not repeat itself
  s = emu.sample(4 * kMs);
  EXPECT_EQ(s.commands_rejected, 1u);
}

// Issue 25: a plant that no stranger keeps. A writer that announced no controller of this machine is refused at its
// first command, whoever drove before: zero force at once, latched with its reason, its id kept for the log, until
// an operator's enable; a writer discovery has not described yet is not obeyed (nor latched).
TEST(PlantEmulator, AStrangersFirstCommandLatchesZeroForceAndTheControllersNextIsHeldUntilAnEnable) {
  PlantEmulator emu = make(1000.0, /*latch=*/false);  // the stranger latches even where bad values would not
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, s.seq, 50.0, true, /*source=*/7});
  s = emu.sample(2 * kMs);
  EXPECT_NEAR(s.applied_force_n, 50.0, 1e-9);
  CommandEvent stranger{2 * kMs, 1, s.seq, 100.0, true, /*source=*/9};
  stranger.trust = WriterTrust::stranger;
  emu.command(stranger);
  s = emu.sample(3 * kMs);
  EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0) << "refused at the instant it arrived";
  EXPECT_TRUE(s.fault_flags & kFaultStranger);
  EXPECT_TRUE(s.fault_flags & kFaultLatched);
  EXPECT_EQ(emu.guard().refused_source(), 9u);
  EXPECT_EQ(emu.command_source(), 7u) << "the stranger's command was never applied";
  emu.command({3 * kMs, 2, s.seq, 50.0, true, /*source=*/7});  // the controller again: held off
  s = emu.sample(4 * kMs);
  EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
  emu.clear_fault(4 * kMs);
  emu.command({4 * kMs, 3, s.seq, 50.0, true, /*source=*/7});
  s = emu.sample(5 * kMs);
  EXPECT_NEAR(s.applied_force_n, 50.0, 1e-9) << "after the enable the controller drives";
  EXPECT_FALSE(s.fault_flags & kFaultStranger);
}

TEST(PlantEmulator, AWriterDiscoveryHasNotDescribedIsNotObeyedNorLatched) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  CommandEvent early{1 * kMs, 1, s.seq, 50.0, true, /*source=*/7};
  early.trust = WriterTrust::unknown;
  emu.command(early);
  s = emu.sample(2 * kMs);
  EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
  EXPECT_FALSE(s.fault_flags & kFaultLatched);
  EXPECT_EQ(emu.guard().commands_unannounced(), 1u);
  emu.command({2 * kMs, 2, s.seq, 50.0, true, /*source=*/7});  // described now
  s = emu.sample(3 * kMs);
  EXPECT_NEAR(s.applied_force_n, 50.0, 1e-9);
}

// The emulator's own stall (its clock thread woke 9 periods late) does not stop the table: the force in effect acts
// until the watchdog would have run out, 3 periods after the last sample, and is zero from then on, as a drive's
// would be; the next fresh command drives again.
TEST(PlantEmulator, AStallOfThePlantsClockCutsTheForceWhereTheWatchdogWouldHave) {
  PlantEmulator emu = make(1000.0, /*latch=*/false);
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, s.seq, 90.0, true});
  s = emu.sample(2 * kMs);
  EXPECT_NEAR(s.applied_force_n, 90.0, 1e-9);
  EXPECT_EQ(emu.watchdog_end_ns(), 5 * kMs);
  emu.expire_watchdog();  // the clock thread wakes at 11 ms
  s = emu.sample(11 * kMs);
  EXPECT_NEAR(s.applied_force_n, 90.0 * 3.0 / 9.0, 1e-9) << "90 N for 3 of the 9 ms, then none";
  EXPECT_TRUE(s.fault_flags & kFaultCommandStale);
  EXPECT_FALSE(s.fault_flags & kFaultLatched);
  emu.command({11 * kMs + kMs / 10, 2, s.seq, 90.0, true});
  s = emu.sample(12 * kMs);
  EXPECT_NEAR(s.applied_force_n, 81.0, 1e-9) << "a fresh command drives again";
  EXPECT_FALSE(s.fault_flags & kFaultCommandStale);
}

TEST(PlantEmulator, DisabledCommandsApplyZeroForce) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, s.seq, 80.0, false});
  s = emu.sample(2 * kMs);
  EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0);
  EXPECT_TRUE(s.fault_flags & kFaultDisabled);
}

TEST(PlantEmulator, MeasuresCommandLatencyFromThePublishTime) {
  PlantEmulator emu = make();
  PlantSample s = emu.sample(1 * kMs);
  emu.note_published(s.seq, 1 * kMs + 10'000);
  emu.command({1 * kMs + 55'000, 1, s.seq, 1.0, true});
  s = emu.sample(2 * kMs);
  EXPECT_EQ(s.command_latency_ns, 45'000);
}

TEST(PlantEmulator, TheEncoderQuantisesAndTheVelocityIsThePositionDifference) {
  EmulatorConfig cfg;
  cfg.sensor.encoder_resolution_m = 1e-6;
  PlantEmulator emu(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {10.0})), 0.0, 0);
  emu.sample(1 * kMs);
  emu.command({1 * kMs, 1, 0, 30.0, true});  // a = 20 m/s^2
  double last = 0.0;
  for (int k = 2; k <= 20; ++k) {
    const PlantSample s = emu.sample(k * kMs);
    emu.command({k * kMs, static_cast<std::uint64_t>(k), s.seq, 30.0, true});
    const double counts = s.position_m / 1e-6;
    EXPECT_NEAR(counts, std::round(counts), 1e-6) << "whole counts";
    EXPECT_NEAR(std::fabs(s.position_m - emu.table().position_m()), 0.0, 0.5e-6 + 1e-12);
    EXPECT_NEAR(s.velocity_mps, (s.position_m - last) / 1e-3, 1e-9);
    last = s.position_m;
  }
}

TEST(PlantEmulator, PositionNoiseHasTheConfiguredSpreadAndIsReproducible) {
  EmulatorConfig cfg;
  cfg.sensor.position_noise_m = 1e-6;
  auto run = [&cfg] {
    PlantEmulator emu(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {10.0})), 0.5, 0);
    double sum = 0.0, sum2 = 0.0;
    const int n = 20000;
    for (int k = 1; k <= n; ++k) {
      const double e = emu.sample(k * kMs).position_m - 0.5;
      sum += e;
      sum2 += e * e;
    }
    return std::make_pair(sum / n, std::sqrt(sum2 / n));
  };
  const auto [mean, sd] = run();
  EXPECT_NEAR(mean, 0.0, 4.0 * 1e-6 / std::sqrt(20000.0));
  EXPECT_NEAR(sd, 1e-6, 0.03e-6);
  EXPECT_EQ(run().second, sd) << "seeded: the same noise every run";
}

// Issue 14: the table's overspeed trip, as a drive's. 200 N on 1 kg against 30 N of friction accelerates the
// table at 170 m/s^2; with the trip at 1 m/s it latches within the period the speed passes 1 m/s (about 6 ms in),
// whether or not plant.latch_faults is on, and the force is zero from then until an operator enable.
TEST(PlantEmulator, AnOverspeedLatchesZeroForceUntilCleared) {
  EmulatorConfig cfg;
  cfg.guard.latch_faults = false;
  cfg.max_speed_mps = 1.0;
  PlantEmulator emu(cfg, ProfileSet::symmetric(FrictionProfile(1.0, 0.0, {30.0})), 0.0, 0);
  PlantSample s = emu.sample(1 * kMs);
  std::uint64_t seq = 1;
  int tripped_at = -1;
  for (int k = 2; k <= 20; ++k) {
    emu.command({(k - 1) * kMs, seq++, s.seq, 200.0, true});
    s = emu.sample(k * kMs);
    if (tripped_at < 0 && (s.fault_flags & kFaultOverspeed)) tripped_at = k;
    if (tripped_at < 0) {
      EXPECT_LE(std::fabs(emu.table().velocity_mps()), 1.0 + 170.0 * 1e-3) << k;
    } else {
      EXPECT_TRUE(s.fault_flags & kFaultLatched) << k;
      EXPECT_DOUBLE_EQ(emu.force_n(), 0.0) << k;
      if (k > tripped_at) {
        EXPECT_DOUBLE_EQ(s.applied_force_n, 0.0) << "a whole period after the trip, " << k;
      }
    }
  }
  ASSERT_GT(tripped_at, 0) << "never tripped";
  EXPECT_LE(tripped_at, 8);
  // Friction stops the table; an enable clears the trip and the next command drives again.
  for (int k = 21; k <= 60; ++k) s = emu.sample(k * kMs);
  ASSERT_EQ(emu.table().velocity_mps(), 0.0);
  emu.clear_fault(60 * kMs);
  emu.command({60 * kMs, seq++, s.seq, 20.0, true});
  s = emu.sample(61 * kMs);
  EXPECT_EQ(s.fault_flags & (kFaultOverspeed | kFaultLatched), 0u);
  EXPECT_NEAR(s.applied_force_n, 20.0, 1e-9);
}
