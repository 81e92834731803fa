// What the systemd watchdog is fed on (common/liveness.hpp): a loop that beat since the last look, and no cycle
// stuck inside, on a virtual clock.
#include <gtest/gtest.h>

#include "tribo/common/liveness.hpp"

namespace {
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kStall = 100 * kMs;
}

TEST(CycleLiveness, AliveOnlyWhenTheLoopBeatSinceTheLastLook) {
  tribo::CycleLiveness live;
  EXPECT_FALSE(live.check(0, kStall)) << "a loop that never ran is not alive";
  live.beat();
  EXPECT_TRUE(live.check(10 * kMs, kStall));
  EXPECT_FALSE(live.check(20 * kMs, kStall)) << "no beat since the last look: the loop stopped";
  for (int i = 0; i < 1000; ++i) live.beat();
  EXPECT_TRUE(live.check(30 * kMs, kStall)) << "it runs again";
}

TEST(CycleLiveness, ACycleStuckInsideIsNotAliveThoughTheLoopBeats) {
  tribo::CycleLiveness live;
  live.enter(0);
  live.beat();
  EXPECT_TRUE(live.check(kStall, kStall)) << "inside for exactly the stall limit: still alive";
  live.beat();
  EXPECT_FALSE(live.check(kStall + 1, kStall)) << "inside for longer: stuck, whatever the other loop does";
  live.leave();
  live.beat();
  EXPECT_TRUE(live.check(kStall + 2, kStall)) << "it left the cycle";
  live.enter(5 * kStall);
  live.beat();
  EXPECT_TRUE(live.check(5 * kStall + kMs, kStall)) << "a cycle that has just begun";
}
