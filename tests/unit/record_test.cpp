#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "tribo/monitor/record.hpp"
#include "tribo/monitor/report.hpp"

using namespace tribo::monitor;
namespace fs = std::filesystem;

namespace {
RecordRow row(std::uint64_t seq, double t, double c_hat, tribo::Scheme scheme = tribo::Scheme::position) {
  RecordRow r;
  r.time_s = t;
  r.seq = seq;
  r.state_seq = seq;
  r.scheme = scheme;
  r.c_hat = c_hat;
  r.velocity_mps = 0.5;
  r.friction_estimate_n = 10.0;
  r.true_friction_n = 12.0;
  r.setpoint_m = t < 1.0 ? 1.0 : 0.0;
  r.error_m = 0.01;
  r.state = tribo::ControllerState::active;
  r.in_control = true;
  return r;
}
fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("tribo_record_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(Record, RoundTripsEveryColumn) {
  const fs::path d = temp_dir();
  RecordRow r = row(7, 0.25, 0.987654321);
  r.true_friction_n = NAN;
  r.plant_fault_flags = 3;
  r.sample_age_ns = 42500;
  {
    RecordWriter w((d / "record.csv").string());
    w.write(r);
  }
  const auto rows = read_record((d / "record.csv").string());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].seq, 7u);
  EXPECT_NEAR(rows[0].c_hat, 0.987654321, 1e-9);
  EXPECT_TRUE(std::isnan(rows[0].true_friction_n));
  EXPECT_EQ(rows[0].plant_fault_flags, 3u);
  EXPECT_EQ(rows[0].sample_age_ns, 42500);
  fs::remove_all(d);
}

TEST(Record, ReadsBackANumberTooSmallForADoublesFullPrecision) {
  const fs::path d = temp_dir();
  RecordRow r = row(3, 0.5, 0.5);
  r.true_friction_n = -1.0302e-308;  // subnormal: a LuGre force decaying to nothing wrote this
  {
    RecordWriter w((d / "record.csv").string());
    w.write(r);
  }
  const auto rows = read_record((d / "record.csv").string());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].true_friction_n, -1.0302e-308);
  fs::remove_all(d);
}

TEST(Record, AReadKeepsEverythingBeforeALineCutByAKill) {
  const fs::path d = temp_dir();
  {
    RecordWriter w((d / "record.csv").string());
    w.write(row(1, 0.0, 0.1));
    w.write(row(2, 0.001, 0.2));
  }
  std::ofstream(d / "record.csv", std::ios::app) << "0.002,2000000,3,3,posi";
  const auto rows = read_record((d / "record.csv").string());
  EXPECT_EQ(rows.size(), 2u);
  fs::remove_all(d);
}

TEST(Summary, CountsLostSamplesFromSequenceGaps) {
  std::vector<RecordRow> rows{row(1, 0.0, 0.5), row(2, 0.001, 0.6), row(5, 0.004, 0.7), row(6, 0.005, 0.8)};
  const auto s = summarize_record(rows, RunInfo{});
  EXPECT_EQ(s["record"]["samples_recorded"], 4);
  EXPECT_EQ(s["record"]["samples_lost"], 2);
}

TEST(Summary, MissesAreSplitByWhetherThePlantsOwnClockWasLate) {
  std::vector<RecordRow> rows;
  for (std::uint64_t k = 1; k <= 30; ++k) {
    RecordRow r = row(k, static_cast<double>(k) * 1e-3, 0.5);
    r.state_sample_time_ns = static_cast<std::int64_t>(k) * 1000000;
    r.plant_wake_latency_ns = 40000;
    r.plant_commands_missed = k >= 10 ? (k >= 20 ? 3 : 1) : 0;
    rows.push_back(r);
  }
  rows[8].plant_wake_latency_ns = 800000;  // state 9 sampled 0.8 ms late: the miss found at state 10
  const MissesByPlantClock m = misses_by_plant_clock(rows);
  EXPECT_EQ(m.plant_late, 1u);
  EXPECT_EQ(m.plant_on_time, 2u) << "the two found at state 20, with the plant on time";
  const auto s = summarize_record(rows, [] {
    RunInfo i;
    i.kind = "live";
    return i;
  }());
  EXPECT_EQ(s["timing_us"]["plant_commands_missed"], 3);
  EXPECT_EQ(s["timing_us"]["plant_commands_missed_plant_late"], 1);
  EXPECT_EQ(s["timing_us"]["plant_commands_missed_plant_on_time"], 2);
}

TEST(Summary, ConvergenceTimesAreFirstReachAndStayingWithinTheBand) {
  RunInfo info;
  info.c_true = 1.0;
  std::vector<RecordRow> rows;
  // c^ enters the 5 % band at 0.3 s, leaves at 0.5 s, re-enters for good at 0.7 s; never within 1 %.
  for (int i = 0; i <= 100; ++i) {
    const double t = i * 0.01;
    const double c = t < 0.3 ? 0.5 : (t < 0.5 ? 0.97 : (t < 0.7 ? 0.9 : 0.98));
    rows.push_back(row(i + 1, t, c));
  }
  const auto s = summarize(rows, 0, rows.size(), info);
  EXPECT_NEAR(s["time_to_5pct_s"].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(s["stays_within_5pct_after_s"].get<double>(), 0.7, 1e-9);
  EXPECT_TRUE(s["time_to_1pct_s"].is_null());
  EXPECT_TRUE(s["stays_within_1pct_after_s"].is_null());
  EXPECT_NEAR(s["friction_error_moving_n"]["mean"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(s["stroke_end_error_m"].size(), 2u) << "one switch at 1.0 s, plus the end";
}

TEST(Summary, SplitsARecordIntoOneRunPerScheme) {
  std::vector<RecordRow> rows{row(1, 0.0, 1.0, tribo::Scheme::constant), row(2, 0.001, 1.0, tribo::Scheme::constant),
                              row(3, 0.002, 1.0, tribo::Scheme::position)};
  const auto s = summarize_record(rows, RunInfo{});
  ASSERT_EQ(s["runs"].size(), 2u);
  EXPECT_EQ(s["runs"][0]["scheme"], "constant");
  EXPECT_TRUE(s["runs"][0]["time_to_5pct_s"].is_null()) << "the constant observer estimates no c";
  EXPECT_EQ(s["runs"][1]["samples"], 1);
}
