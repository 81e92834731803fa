// Where strokes start and how they end (monitor/strokes.hpp) on a square wave's steps and on a machine's moves,
// whose setpoint travels before it rests: a move is one stroke, and its arrival is looked for once it has stopped.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tribo/monitor/strokes.hpp"

using namespace tribo;

namespace {
// 1 ms rows: the setpoint given, the table following it `lag` rows late.
std::vector<monitor::RecordRow> record(const std::vector<double>& setpoint, std::size_t lag) {
  std::vector<monitor::RecordRow> rows(setpoint.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    rows[i].time_s = 1e-3 * static_cast<double>(i);
    rows[i].setpoint_m = setpoint[i];
    rows[i].position_m = setpoint[i >= lag ? i - lag : 0];
    rows[i].velocity_mps = i > 0 ? (rows[i].position_m - (i >= lag + 1 ? setpoint[i - lag - 1] : setpoint[0])) / 1e-3
                                 : 0.0;
  }
  return rows;
}
}  // namespace

TEST(Strokes, ASquareWaveStrokeStartsAtEachStep) {
  std::vector<double> sp(300, 0.0);
  for (std::size_t i = 100; i < 200; ++i) sp[i] = 0.01;
  const auto rows = record(sp, 5);
  EXPECT_EQ(monitor::stroke_starts(rows, 0, rows.size()), (std::vector<std::size_t>{100, 200}));
  const auto ends = monitor::stroke_ends(rows, 0, rows.size());
  ASSERT_EQ(ends.size(), 3u);
  EXPECT_TRUE(ends[1].arrived);
  EXPECT_NEAR(ends[1].settle_s, 0.0, 1e-12) << "the table steps when it moves: no motion after its arrival";
}

TEST(Strokes, AMoveIsOneStrokeAndArrivesAfterItsSetpointStopped) {
  // Out over rows 100-149 (0.2 mm each), resting to 250, back over 250-299.
  std::vector<double> sp(400, 0.0);
  for (std::size_t i = 100; i < 400; ++i) {
    if (i < 150) sp[i] = 2e-4 * static_cast<double>(i - 99);
    else if (i < 250) sp[i] = 0.01;
    else if (i < 300) sp[i] = 0.01 - 2e-4 * static_cast<double>(i - 249);
  }
  const auto rows = record(sp, 10);
  EXPECT_EQ(monitor::stroke_starts(rows, 0, rows.size()), (std::vector<std::size_t>{100, 250}))
      << "one stroke per move, not one per row it travels";
  const auto ends = monitor::stroke_ends(rows, 0, rows.size(), 1e-3);
  ASSERT_EQ(ends.size(), 3u);
  EXPECT_TRUE(ends[1].arrived);
  // The table comes within 1 % of the 10 mm (the move's, not one row's 0.2 mm) at row 159, 10 rows after the
  // setpoint stopped, and rests from there.
  EXPECT_NEAR(ends[1].settle_s, 0.0, 1e-12);
  EXPECT_NEAR(ends[1].end_error_m, 0.0, 1e-15);
}

TEST(Strokes, AnOvershootIsHowFarTheTablePassedTheSetpointInTheStrokesDirection) {
  std::vector<double> sp(300, 0.0);
  for (std::size_t i = 100; i < 300; ++i) sp[i] = 0.01;
  auto rows = record(sp, 5);
  // Past the target by 3 um at row 130, back by 200; and behind it by 8 um at 250 (not an overshoot).
  rows[130].position_m += 3e-6;
  rows[250].position_m -= 8e-6;
  auto ends = monitor::stroke_ends(rows, 0, rows.size());
  ASSERT_EQ(ends.size(), 2u);
  EXPECT_NEAR(ends[1].overshoot_m, 3e-6, 1e-15);
  // The same stroke backward: past the target is below it.
  for (auto& r : rows) {
    r.setpoint_m = -r.setpoint_m;
    r.position_m = -r.position_m;
    r.velocity_mps = -r.velocity_mps;
  }
  ends = monitor::stroke_ends(rows, 0, rows.size());
  EXPECT_NEAR(ends[1].overshoot_m, 3e-6, 1e-15);
  EXPECT_EQ(monitor::stroke_ends(record(sp, 5), 0, 300)[1].overshoot_m, 0.0) << "a table that only lags";
}

// At rest an encoder's count flickers: p + c, p - c, p + c, p gives velocities by differences of +-2 counts a
// period, which on the ballscrew's 0.5 um encoder is the 1 mm/s rest speed itself, give or take the rounding of the
// positions' difference (1.0000000000006 mm/s here). That is at rest; three counts each way are motion.
TEST(Strokes, ACountsFlickerAtExactlyTheRestSpeedIsNoReversal) {
  std::vector<double> sp(400, 0.0);
  for (std::size_t i = 100; i < 400; ++i) sp[i] = 0.1121375;
  auto flicker = [&](double c) {
    auto rows = record(sp, 5);
    for (std::size_t i = 260; i + 3 < 400; i += 20) {
      rows[i].position_m += c;
      rows[i + 1].position_m -= c;
      rows[i + 2].position_m += c;
      for (std::size_t k = i; k < i + 4; ++k) {
        rows[k].velocity_mps = (rows[k].position_m - rows[k - 1].position_m) / 1e-3;
      }
    }
    EXPECT_GT(std::fabs(rows[262].velocity_mps), 2.0 * c / 1e-3 - 1e-12);
    return monitor::stroke_ends(rows, 0, rows.size(), 1e-3)[1].dwell_reversals;
  };
  EXPECT_EQ(flicker(0.5e-6), 0) << "two counts a period: the rest speed";
  EXPECT_GT(flicker(0.75e-6), 0) << "three counts a period reverse";
}
