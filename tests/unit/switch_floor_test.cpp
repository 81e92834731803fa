// The fleet bench's floor (tools/bench_switch.cpp): a token round a ring of threads or of processes on one CPU.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "tools/bench_floors.hpp"

namespace {

TEST(SwitchFloor, EveryRingCarriesItsTokenRoundAndTimesEachHop) {
  const nlohmann::json floor = tribo::bench::run_switch_floor(0, 0, 200, 3);
  for (const char* ring : {"threads_2", "processes_2", "processes_4"}) {
    ASSERT_TRUE(floor.contains(ring)) << ring;
    const double us = floor[ring].get<double>();
    EXPECT_TRUE(std::isfinite(us) && us > 0.0) << ring << ": " << us << " us a hop";
  }
  EXPECT_EQ(floor["cpu"], 0);
  EXPECT_FALSE(floor["fifo"].get<bool>());  // priority 0: the rings run as the test does
}

TEST(SwitchFloor, ABadCpuOrCountIsRefused) {
  EXPECT_THROW(tribo::bench::run_switch_floor(-1, 0, 10, 1), std::invalid_argument);
  EXPECT_THROW(tribo::bench::run_switch_floor(0, 0, 0, 1), std::invalid_argument);
  EXPECT_THROW(tribo::bench::run_switch_floor(0, 0, 10, 0), std::invalid_argument);
}

}  // namespace
