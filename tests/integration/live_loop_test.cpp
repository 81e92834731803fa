// The real three processes over DDS on this host (`tribo up`), checked against the offline twin on the same
// scenario and seed. Asserts invariants of the recorded run, not a stored copy of it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "tribo/monitor/record.hpp"
#include "tribo/monitor/report.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
std::string bin(const char* name) { return (fs::path(TRIBO_BIN_DIR) / name).string(); }

json read_json(const fs::path& p) {
  std::ifstream in(p);
  json j;
  in >> j;
  return j;
}

const json& run_of(const json& summary, const std::string& scheme) {
  for (const auto& r : summary["runs"]) {
    if (r["scheme"] == scheme) return r;
  }
  throw std::runtime_error("no run of scheme " + scheme);
}

constexpr double kDurationS = 12.0;
}  // namespace

TEST(LiveLoop, ThreeProcessesOverDdsRecordALosslessConvergingRunThatMatchesTheOfflineTwin) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_live_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string live = (dir / "live").string(), offline = (dir / "offline").string();
  // resume: a VM stall longer than the 3 ms deadline must not end the run (the latch has its own tests). The
  // observer takes the force the plant applied: live, a command acts some 100 us after its sample, which the
  // paper's input (our previous command, the default) pairs with the wrong interval (23 % more friction error than
  // the undelayed twin in one run here, 2026-12-17); this test compares the transport, not that pairing.
  const std::string domain = "--set run.domain_id=" + std::to_string(40 + ::getpid() % 100) +
                             " --set controller.plant_loss=resume --set controller.observer_input=applied";
  ASSERT_EQ(std::system((bin("tribo") + " up --duration " + std::to_string(kDurationS) + " --out " + live + " " +
                         domain + " > " + (dir.string() + ".log") + " 2>&1")
                            .c_str()),
            0)
      << "tribo up failed; see " << dir.string() << ".log";
  ASSERT_EQ(std::system((bin("tribo-sim") + " --out " + offline + " --set run.duration_s=" +
                         std::to_string(kDurationS) + " --set controller.observer_input=applied > /dev/null 2>&1")
                            .c_str()),
            0);

  const json s_live = read_json(fs::path(live) / "summary.json");
  const json s_off = read_json(fs::path(offline) / "summary.json");
  const auto rows = tribo::monitor::read_record((fs::path(live) / "record.csv").string());

  // Loss-free: every status sample from the first to the last is in the record.
  ASSERT_FALSE(rows.empty()) << "see " << dir.string() << ".log";
  EXPECT_EQ(s_live["record"]["samples_lost"], 0);
  EXPECT_EQ(s_live["record"]["out_of_order_or_duplicate"], 0);
  for (std::size_t i = 1; i < rows.size(); ++i) ASSERT_EQ(rows[i].seq, rows[i - 1].seq + 1) << i;
  // tribo up started the plant once the monitor said it was ready (it matched the controller's status): the record
  // starts at the controller's first tick.
  EXPECT_EQ(rows.front().seq, 1u);
  std::ifstream log(dir.string() + ".log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("[tribo] tribo-monitor ready after"), std::string::npos) << "see " << dir.string() << ".log";

  // Nothing unsafe reached the motor: every command finite and within the controller's limit.
  for (const auto& r : rows) {
    ASSERT_TRUE(std::isfinite(r.command_n));
    ASSERT_LE(std::fabs(r.command_n), 400.0 + 1e-9);
  }

  // The real cycle (DDS take, control core, DDS write) allocated nothing, counted inside the running controller.
  EXPECT_EQ(rows.back().cycle_allocations, 0u);

  // The loop answers the plant's states (how many a stall of the host cost is a figure: the benches measure it).
  const double not_answered = s_live["record"]["plant_states_not_answered"].get<double>();
  std::cout << "[figure] plant states not answered: " << not_answered << " of " << rows.size() << "\n";
  EXPECT_LT(not_answered, 0.5 * rows.size());
  EXPECT_TRUE(s_live["timing_us"]["sample_age"].is_object());

  // It converged: c^ near the plant's c. How close its friction error comes to the twin's depends on this host's
  // stalls (a figure here; in lockstep it is the twin's, row for row: LockstepTwin.*).
  const json& lr = run_of(s_live, "position");
  const json& orr = run_of(s_off, "position");
  EXPECT_NEAR(lr["c_hat_final"].get<double>(), 1.0, 0.05);
  const double e_live = lr["friction_error_moving_n"]["mean"].get<double>();
  const double e_off = orr["friction_error_moving_n"]["mean"].get<double>();
  std::cout << "[figure] mean friction error while moving: live " << e_live << " N, offline " << e_off << " N\n";

  // The report exists: plots like the paper's Figures 5 and 7.
  EXPECT_TRUE(fs::exists(fs::path(live) / "fig5_profile.png"));
  EXPECT_TRUE(fs::exists(fs::path(live) / "response_0_position.png"));
  if (!HasFailure()) fs::remove_all(dir);
}

// The XY circle over DDS in lockstep (issue 15; lockstep since issue 25): two axes of one plant, each tick's pair in
// the record, the report's circular test like the offline twin's on the same scenario.
TEST(LiveLoop, TwoAxesFollowTheCircleTickByTickAndTheReportGivesItsCircularTestLikeTheOfflineTwin) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_circle_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string live = (dir / "live").string(), offline = (dir / "offline").string();
  const std::string src = TRIBO_SOURCE_DIR;
  // A faster feed than the scenario's (6 m/min: 1.6 s per revolution) so that 5 s hold the lead-in and a whole
  // revolution; resume: a VM stall must not end the run.
  const std::string scenario = " --config " + src + "/config/ballscrew.yaml --config " + src +
                               "/config/xy-circle.yaml --set reference.feed_mps=0.1 --set run.duration_s=5";
  const std::string domain =
      " --set run.domain_id=" + std::to_string(150 + ::getpid() % 10) + " --set controller.plant_loss=resume";
  ASSERT_EQ(std::system((bin("tribo") + " up --lockstep --out " + live + scenario + domain + " > " + dir.string() + ".log 2>&1")
                            .c_str()),
            0)
      << "tribo up failed; see " << dir.string() << ".log";
  ASSERT_EQ(std::system((bin("tribo-sim") + " --out " + offline + scenario + " > /dev/null 2>&1").c_str()), 0);

  const auto rows = tribo::monitor::read_record((fs::path(live) / "record.csv").string());
  const json s_live = read_json(fs::path(live) / "summary.json");
  const json s_off = read_json(fs::path(offline) / "summary.json");
  EXPECT_EQ(s_live["record"]["axes"], 2);
  EXPECT_EQ(s_live["record"]["samples_lost"], 0);
  // Each plant tick the controller answered holds both axes: as many rows of axis 0 as of axis 1, on the same ticks.
  std::map<std::int64_t, int> per_tick;
  for (const auto& r : rows) per_tick[r.state_sample_time_ns] |= 1 << r.axis;
  std::size_t both = 0;
  for (const auto& kv : per_tick) both += kv.second == 3;
  EXPECT_GE(both, per_tick.size() - 2) << "ticks with one axis only (the first and last may be cut)";
  ASSERT_TRUE(s_live.contains("circle")) << "no circular test in " << live << "/summary.json";
  const json& c = s_live["circle"];
  EXPECT_NEAR(c["reference"]["radius_m"].get<double>(), 0.05, 1e-6);
  EXPECT_EQ(c["glitches"].size(), 4u);
  EXPECT_TRUE(fs::exists(fs::path(live) / "circle.png"));
  // A rigid table: its encoder reads the table itself, up to its counts and noise (the plant's own position of the
  // table, the report's circle at the table, is without them).
  ASSERT_TRUE(s_live.contains("circle_at_table"));
  const double g_table = s_live["circle_at_table"]["circular_deviation_um"];
  EXPECT_NEAR(g_table, c["circular_deviation_um"].get<double>(), 2.0);
  // Like the offline twin: the same scenario, in lockstep so this host's stalls do not count (the sensor's noise
  // draws differ: the live run samples before it drives); a wrong axis or a missing feedforward is many times off.
  const double g_live = c["circular_deviation_um"], g_off = s_off["circle"]["circular_deviation_um"];
  std::cout << "[figure] circular deviation live " << g_live << " um, offline " << g_off << " um; quadrant glitch "
            << c["quadrant_glitch_um"]["mean"] << " vs " << s_off["circle"]["quadrant_glitch_um"]["mean"] << " um\n";
  EXPECT_GT(g_live, 0.5 * g_off);
  EXPECT_LT(g_live, 2.0 * g_off);
  if (!HasFailure()) fs::remove_all(dir);
}
