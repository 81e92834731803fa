// Lockstep time (issue 25, items 1 and 2), with real processes over DDS: `tribo up --lockstep` runs its duration on
// the plant's clock, so the record holds exactly one row per tick and axis however busy the host is, and every row
// is the offline twin's (tribo-sim, which runs the same session) row for row: the start after the supervisor's
// consistent samples, the states, the positions, forces and c^ to the last bit. The columns that differ are the
// timing, the resources, the writer ids and the plant's sequence numbers and clock (docs/lockstep.md).
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using tribo::ControllerState;
using namespace tribo::test;
using tribo::monitor::RecordRow;

namespace {

struct Scenario {
  const char* name;
  std::vector<std::string> args;  // --config and --set for both runs
  unsigned axes;
  bool two_mass = false;           // read at its motor: the table's own position is not the encoder's
};
void PrintTo(const Scenario& s, std::ostream* os) { *os << s.name; }

class LockstepTwin : public ::testing::TestWithParam<Scenario> {};

}  // namespace

TEST_P(LockstepTwin, ALockstepRunOverDdsRecordsEveryTickAndIsTheOfflineTwinRowForRow) {
  const Scenario sc = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("tribo_lockstep_" + std::string(sc.name) + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const double duration_s = 6.0;
  std::vector<std::string> args = sc.args;
  for (auto& a : args) {
    if (a.rfind("config/", 0) == 0) a = std::string(TRIBO_SOURCE_DIR) + "/" + a;
  }
  std::vector<std::string> live{bin + "/tribo", "up", "--lockstep", "--duration", "6", "--out", (dir / "live").string(),
                                "--set", "run.domain_id=" + std::to_string(100 + ::getpid() % 40)};
  live.insert(live.end(), args.begin(), args.end());
  ASSERT_EQ(wait_for(spawn(live, log)), 0) << "see " << log;
  std::vector<std::string> twin{bin + "/tribo-sim", "--no-report", "--out", (dir / "twin").string(), "--set",
                                "run.duration_s=6"};
  twin.insert(twin.end(), args.begin(), args.end());
  ASSERT_EQ(wait_for(spawn(twin, log)), 0) << "see " << log;

  const auto rows = tribo::monitor::read_record((dir / "live" / "record.csv").string());
  const auto twin_rows = tribo::monitor::read_record((dir / "twin" / "record.csv").string());
  // Every tick of the plant's 6 s (states 0 .. 6000), every axis, no row lost, none twice: the count is the
  // duration's on the plant's clock, not what the host's wall time yielded.
  const std::size_t ticks = static_cast<std::size_t>(std::llround(duration_s / 1e-3)) + 1;
  ASSERT_EQ(rows.size(), ticks * sc.axes) << "see " << log;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].state_seq, i / sc.axes) << "row " << i;
    ASSERT_EQ(rows[i].axis, i % sc.axes) << "row " << i;
    ASSERT_EQ(rows[i].seq, i / sc.axes + 1) << "row " << i;
  }
  EXPECT_TRUE(log_has(log, "after 6000 lockstep ticks (6 s of plant time)")) << log;

  std::size_t k0 = 0;
  while (k0 < rows.size() && rows[k0].state != ControllerState::active) ++k0;
  ASSERT_LT(k0, rows.size()) << "the controller never drove";
  ASSERT_EQ(k0 % sc.axes, 0u) << "every axis starts on one tick";
  for (std::size_t i = 0; i < k0; ++i) {
    ASSERT_EQ(rows[i].command_n, 0.0) << "row " << i << ": no force before the controller drives";
  }
  std::cout << "[figure] the controller drove from state " << rows[k0].state_seq << "\n";
  const std::size_t n = std::min(rows.size(), twin_rows.size());
  ASSERT_GE(n, ticks * sc.axes) << "the twin's rows cover the live run's";
  auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  auto num = [](auto v) { return static_cast<double>(v); };
  std::size_t compared = 0;
  bool table_apart = false;
  for (std::size_t j = 0; j < n; ++j) {
    const RecordRow& l = rows[j];
    const RecordRow& t = twin_rows[j];
    ASSERT_EQ(l.axis, t.axis) << "row " << j;
    if (j >= k0) {
      ASSERT_EQ(l.state, ControllerState::active) << "live row " << j << ": nothing latched or lost in lockstep";
    }
    const std::pair<const char*, std::pair<double, double>> columns[] = {
        {"setpoint_m", {l.setpoint_m, t.setpoint_m}},
        {"position_m", {l.position_m, t.position_m}},
        {"velocity_mps", {l.velocity_mps, t.velocity_mps}},
        {"error_m", {l.error_m, t.error_m}},
        {"pd_force_n", {l.pd_force_n, t.pd_force_n}},
        {"friction_estimate_n", {l.friction_estimate_n, t.friction_estimate_n}},
        {"command_n", {l.command_n, t.command_n}},
        {"c_hat", {l.c_hat, t.c_hat}},
        {"applied_force_n", {l.applied_force_n, t.applied_force_n}},
        {"true_friction_n", {l.true_friction_n, t.true_friction_n}},
        {"true_position_m", {l.true_position_m, t.true_position_m}},
        {"saturated", {num(l.saturated), num(t.saturated)}},
        {"input_valid", {num(l.input_valid), num(t.input_valid)}},
        {"plant_fault_flags", {num(l.plant_fault_flags), num(t.plant_fault_flags)}},
        {"scheme", {num(l.scheme), num(t.scheme)}},
        {"controller_state", {num(l.state), num(t.state)}},
        {"controller_faults", {num(l.faults), num(t.faults)}},
        {"consistent_samples", {num(l.consistent_samples), num(t.consistent_samples)}},
        {"in_control", {num(l.in_control), num(t.in_control)}},
        {"config_revision", {num(l.config_revision), num(t.config_revision)}},
        {"blending", {num(l.blending), num(t.blending)}},
    };
    for (const auto& [name, v] : columns) {
      ASSERT_TRUE(same(v.first, v.second)) << name << " of row " << j << " (axis " << l.axis << ", state "
                                           << l.state_seq << ") is " << v.first << " live, " << v.second
                                           << " in the twin";
    }
    ++compared;
    if (sc.two_mass && j >= k0) table_apart = table_apart || l.true_position_m != l.position_m;
  }
  std::cout << "[figure] " << compared << " rows equal to the twin's, bit for bit, in 21 columns\n";
  // The report reads the circle at the table as well where the plant knows the table's own position apart from the
  // encoder's (a simulated two-mass axis read at its motor); on a rigid table they are one.
  EXPECT_EQ(table_apart, sc.two_mass);
  if (sc.two_mass) {
    std::ifstream in(dir / "live" / "summary.json");
    const auto summary = nlohmann::json::parse(in);
    ASSERT_TRUE(summary.contains("circle"));
    ASSERT_TRUE(summary.contains("circle_at_table"));
    EXPECT_NE(summary["circle_at_table"]["circular_deviation_um"], summary["circle"]["circular_deviation_um"]);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Scenarios, LockstepTwin,
    ::testing::Values(Scenario{"paper", {}, 1},
                      // With the sensor's noise: its generator draws once per sample from the start, in both.
                      Scenario{"circle", {"--config", "config/ballscrew.yaml", "--config", "config/xy-circle.yaml"}, 2},
                      Scenario{"two_mass_circle",
                               {"--config", "config/ballscrew.yaml", "--config", "config/ballscrew-two-mass.yaml",
                                // 0.1 m/s: a whole revolution in the 6 s
                                "--config", "config/xy-circle.yaml", "--set", "reference.feed_mps=0.1"},
                               2, true}),
    [](const ::testing::TestParamInfo<Scenario>& i) { return std::string(i.param.name); });
