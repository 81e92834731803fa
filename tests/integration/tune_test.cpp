// `tribo tune` on the two-mass ballscrew (config/ballscrew-two-mass.yaml), end to end: the gains it writes keep the
// margins asked on the model with the resonance named as the limit, the controller takes its tuned.yaml, the
// simulated axis (tribo-sim, the two-mass table model) follows a smooth stroke with them closer than with the
// scenario's hand-set gains, with no envelope stop, and with the preset it comes to rest after each move without
// hunting.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {
// The RMS position error of a 3 s sine stroke (10 mm, period 2 s) on the two-mass axis, and whether any cycle
// had a controller fault.
std::pair<double, bool> follow(const fs::path& dir, const std::vector<std::string>& extra, const std::string& log) {
  const std::string src = TRIBO_SOURCE_DIR;
  std::vector<std::string> args{std::string(TRIBO_BIN_DIR) + "/tribo-sim", "--no-report", "--schemes", "none",
                                "--out", dir.string(), "--config", src + "/config/ballscrew.yaml", "--config",
                                src + "/config/ballscrew-two-mass.yaml"};
  args.insert(args.end(), extra.begin(), extra.end());
  for (const char* s : {"reference.shape=sine", "reference.period_s=2", "run.duration_s=3"}) {
    args.insert(args.end(), {"--set", s});
  }
  EXPECT_EQ(wait_for(spawn(args, log)), 0) << "see " << log;
  double sum = 0.0;
  std::size_t n = 0;
  bool fault = false;
  for (const auto& r : tribo::monitor::read_record((dir / "record.csv").string())) {
    if (r.time_s < 0.5) continue;  // the start: the supervisor's first samples and the loop taking hold
    sum += r.error_m * r.error_m;
    ++n;
    fault = fault || r.faults != 0;
  }
  return {n > 0 ? std::sqrt(sum / n) : NAN, fault};
}
}  // namespace

TEST(Tune, TheTunedGainsKeepTheMarginsAndTheTwoMassAxisFollowsCloserAndRestsAfterEachMove) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_tune_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string log = dir.string() + ".log", src = TRIBO_SOURCE_DIR;
  ASSERT_EQ(wait_for(spawn({std::string(TRIBO_BIN_DIR) + "/tribo", "tune", "--config", src + "/config/ballscrew.yaml",
                            "--config", src + "/config/ballscrew-two-mass.yaml", "--delay-us", "0", "--out",
                            (dir / "tune").string()}, log)),
            0) << "see " << log;
  std::ifstream in(dir / "tune" / "tune.json");
  const auto t = nlohmann::json::parse(in);
  const auto& m = t["tuned"]["margins"];
  EXPECT_GE(m["phase_margin_deg"].get<double>(), 45.0);
  EXPECT_GE(m["gain_margin_db"].get<double>(), 6.0);
  EXPECT_LT(m["closed_loop_pole_radius"].get<double>(), 1.0);
  // The notch at the mode lets the loop past where the mode held the PD alone; what holds it then is the sampling.
  const double mode_hz = 150.0;
  EXPECT_NEAR(t["tuned"]["notch"]["hz"].get<double>(), mode_hz, 0.01 * mode_hz) << "a notch at the axial mode";
  EXPECT_NE(t["tuned"]["limit"], "encoder noise") << t["tuned"]["why"];
  EXPECT_GT(t["tuned"]["kp_n_per_m"].get<double>(), t["configured"]["kp_n_per_m"].get<double>());
  ASSERT_TRUE(fs::exists(dir / "tune" / "tuned.yaml"));

  const auto [configured_m, configured_fault] = follow(dir / "configured", {}, log);
  const auto [tuned_m, tuned_fault] = follow(dir / "tuned", {"--config", (dir / "tune" / "tuned.yaml").string()}, log);
  EXPECT_FALSE(configured_fault);
  EXPECT_FALSE(tuned_fault) << "no envelope stop with the tuned gains";
  EXPECT_LT(tuned_m, 0.5 * configured_m) << "tuned " << tuned_m << " m RMS against " << configured_m;

  // With the feedforward preset and tuned.yaml (its lead, no standstill push), on point-to-point moves: each
  // stroke at rest within 100 ms of arriving, no reversal in any dwell.
  const fs::path moves = dir / "moves";
  std::vector<std::string> args{std::string(TRIBO_BIN_DIR) + "/tribo-sim", "--out", moves.string()};
  for (const std::string& c : {src + "/config/ballscrew.yaml", src + "/config/ballscrew-two-mass.yaml",
                              src + "/config/controller-feedforward.yaml", (dir / "tune" / "tuned.yaml").string()}) {
    args.insert(args.end(), {"--config", c});
  }
  for (const char* s : {"reference.shape=move", "reference.move_speed_mps=0.05", "reference.move_accel_mps2=1",
                        "run.duration_s=8"}) {
    args.insert(args.end(), {"--set", s});
  }
  ASSERT_EQ(wait_for(spawn(args, log)), 0) << "see " << log;
  std::ifstream summary_in(moves / "summary.json");
  const auto ends = nlohmann::json::parse(summary_in)["runs"][0]["stroke_ends"];
  ASSERT_GE(ends.size(), 4u);
  for (std::size_t k = 1; k < ends.size(); ++k) {  // the first: the start, before any move
    SCOPED_TRACE("stroke " + std::to_string(k));
    EXPECT_TRUE(ends[k]["arrived"].get<bool>());
    EXPECT_LE(ends[k]["settle_s"].get<double>(), 0.1);
    EXPECT_EQ(ends[k]["dwell_reversals"], 0);
  }
  // The same strokes read at the table (a two-mass axis read at its motor: tribo-sim writes table/): the motor's
  // encoder runs ahead of the table by the screw's wind-up while the compensation leads it, the table does not.
  std::ifstream table_in(moves / "table" / "summary.json");
  ASSERT_TRUE(table_in.good()) << "tribo-sim reads a two-mass axis at its table too";
  const auto table_ends = nlohmann::json::parse(table_in)["runs"][0]["stroke_ends"];
  ASSERT_EQ(table_ends.size(), ends.size());
  double encoder_overshoot = 0.0, table_overshoot = 0.0;
  for (std::size_t k = 1; k < ends.size(); ++k) {
    encoder_overshoot = std::max(encoder_overshoot, ends[k]["overshoot_m"].get<double>());
    table_overshoot = std::max(table_overshoot, table_ends[k]["overshoot_m"].get<double>());
  }
  std::printf("[figure] two-mass moves, worst overshoot at the encoder %.1f um, at the table %.1f um\n",
              1e6 * encoder_overshoot, 1e6 * table_overshoot);
  EXPECT_LT(table_overshoot, encoder_overshoot);
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(Tune, TheIdentifiedTwoMassAxisIsTheTrueOneWithinFivePercentAndItsTunedGainsKeepTheMarginsOnTheTrueAxis) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_identify_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string log = dir.string() + ".log", src = TRIBO_SOURCE_DIR, tribo = std::string(TRIBO_BIN_DIR) + "/tribo";
  const std::vector<std::string> axis{"--config", src + "/config/ballscrew.yaml", "--config",
                                      src + "/config/ballscrew-two-mass.yaml"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), axis.begin(), axis.end());
    return args;
  };
  // Offline: the multisine on the scenario's PD along a 20 mm/s run of the two-mass ballscrew (8 + 12 kg, 150 Hz).
  ASSERT_EQ(wait_for(spawn(with({tribo, "calibrate", "identify", "--offline", "--out", (dir / "id").string()}), log)),
            0) << "see " << log;
  std::ifstream in(dir / "id" / "identify.json");
  const auto id = nlohmann::json::parse(in);
  EXPECT_EQ(id["chosen"], "two-mass");
  const auto& fit = id["two_mass"];
  EXPECT_NEAR(fit["moving_mass_kg"].get<double>(), 20.0, 0.05 * 20.0);
  EXPECT_NEAR(fit["resonance_hz"].get<double>(), 150.0, 0.05 * 150.0);
  EXPECT_LT(fit["delay_s"].get<double>(), 1e-3) << "within a period";
  // Tuned on the model identified; the margins of those gains on the true axis (tune's "configured" ones).
  ASSERT_EQ(wait_for(spawn(with({tribo, "tune", "--model", (dir / "id" / "identify.json").string(), "--delay-us", "100",
                                "--out", (dir / "tuned").string()}), log)), 0) << "see " << log;
  std::vector<std::string> check = with({tribo, "tune", "--out", (dir / "check").string()});
  check.insert(check.end(), {"--config", (dir / "tuned" / "tuned.yaml").string()});  // last: its gains win
  ASSERT_EQ(wait_for(spawn(check, log)), 0) << "see " << log;
  std::ifstream check_in(dir / "check" / "tune.json");
  const auto checked = nlohmann::json::parse(check_in);
  std::ifstream tuned_in(dir / "tuned" / "tune.json");
  const double tuned_kp = nlohmann::json::parse(tuned_in)["tuned"]["kp_n_per_m"];
  EXPECT_NEAR(checked["configured"]["kp_n_per_m"].get<double>(), tuned_kp, 1e-5 * tuned_kp)
      << "the gains checked are the ones tuned on the model identified (tuned.yaml keeps 6 digits)";
  const auto on_true = checked["configured"]["margins"];
  EXPECT_GE(on_true["phase_margin_deg"].get<double>(), 44.0) << "45 asked on the model identified";
  EXPECT_GE(on_true["gain_margin_db"].get<double>(), 6.0);
  EXPECT_LT(on_true["closed_loop_pole_radius"].get<double>(), 1.0);
  EXPECT_LT(checked["configured"]["table_stuck_margins"]["closed_loop_pole_radius"].get<double>(), 1.0)
      << "and with the true axis's table stuck";
  std::cout << "[figure] tuned on the identified model, on the true axis: " << on_true["phase_margin_deg"] << " deg, "
            << on_true["gain_margin_db"] << " dB; table stuck: poles within "
            << checked["configured"]["table_stuck_margins"]["closed_loop_pole_radius"] << "\n";
  if (!HasFailure()) fs::remove_all(dir);
}

// The circle (ISO 230-4) on two two-mass ballscrew axes, from scratch as a machine builder commissions them:
// tribo calibrate breakaway on each axis (its threshold above the screw's wind-up), tribo calibrate speed,
// tribo tune, then tribo-sim's circle comparison with the files they wrote. Read by a ballbar on the tables:
// the feedforward preset cuts the quadrant glitch to a tenth of the uncompensated one and the circular deviation
// to a quarter of the robust preset's, every glitch has a width, and the motor's encoder misses the screw's
// wind-up that the ballbar sees.
TEST(Tune, OnTheTwoMassCircleCalibratedAndTunedFromScratchTheFeedforwardPresetCutsTheGlitchToATenth) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_circle_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string log = dir.string() + ".log", src = TRIBO_SOURCE_DIR, tribo = std::string(TRIBO_BIN_DIR) + "/tribo";
  const std::vector<std::string> axes{"--config", src + "/config/ballscrew.yaml", "--config",
                                      src + "/config/ballscrew-two-mass.yaml", "--config",
                                      src + "/config/xy-circle.yaml"};
  // The command and its subcommands, the axes' files, then the rest (later files override earlier ones).
  auto with_axes = [&](std::vector<std::string> head, const std::vector<std::string>& rest) {
    head.insert(head.end(), axes.begin(), axes.end());
    head.insert(head.end(), rest.begin(), rest.end());
    return head;
  };
  for (const char* axis : {"0", "1"}) {
    ASSERT_EQ(wait_for(spawn(with_axes({tribo, "calibrate", "breakaway"},
                                       {"--offline", "--axis", axis, "--motion-threshold", "3e-5", "--out",
                                        (dir / ("cal-" + std::string(axis))).string()}), log)), 0) << "see " << log;
  }
  const std::string profiles = "controller.profile=" + (dir / "cal-{axis}" / "profile.csv").string();
  ASSERT_EQ(wait_for(spawn(with_axes({tribo, "calibrate", "speed"},
                                     {"--offline", "--set", profiles, "--out", (dir / "speed").string()}), log)), 0)
      << "see " << log;
  ASSERT_EQ(wait_for(spawn(with_axes({tribo, "tune"}, {"--out", (dir / "tune").string()}), log)), 0) << "see " << log;
  ASSERT_EQ(wait_for(spawn(with_axes({std::string(TRIBO_BIN_DIR) + "/tribo-sim"},
                                     {"--config", (dir / "speed" / "friction.yaml").string(), "--config",
                                      (dir / "tune" / "tuned.yaml").string(), "--set", profiles, "--delay-us", "100",
                                      "--compare", "--out", (dir / "circle").string()}), log)), 0) << "see " << log;
  std::ifstream in(dir / "circle" / "circle.json");
  std::map<std::string, nlohmann::json> by_scheme;
  for (const auto& v : nlohmann::json::parse(in)) by_scheme[v["scheme"].get<std::string>()] = v;
  ASSERT_TRUE(by_scheme.count("none") && by_scheme.count("robust preset") && by_scheme.count("friction feedforward"));
  auto glitch_um = [&](const char* s) { return by_scheme[s]["circle"]["quadrant_glitch_um"]["mean"].get<double>(); };
  auto g_um = [&](const char* s, const char* at = "circle") {
    return by_scheme[s][at]["circular_deviation_um"].get<double>();
  };
  std::cout << "[figure] two-mass circle from scratch: G " << g_um("none") << " / " << g_um("robust preset") << " / "
            << g_um("friction feedforward") << " um (none / robust preset / feedforward), glitch "
            << glitch_um("none") << " / " << glitch_um("robust preset") << " / " << glitch_um("friction feedforward")
            << " um\n";
  EXPECT_LT(glitch_um("friction feedforward"), 0.1 * glitch_um("none"));
  EXPECT_LT(g_um("friction feedforward"), 0.25 * g_um("robust preset"));
  for (const auto& g : by_scheme["friction feedforward"]["circle"]["glitches"]) {
    EXPECT_GT(g["width_deg"].get<double>(), 0.0) << "at " << g["angle_deg"];
    EXPECT_LT(g["width_deg"].get<double>(), 40.0) << "within the window, at " << g["angle_deg"];
  }
  EXPECT_GT(std::fabs(g_um("friction feedforward", "circle_at_encoder") - g_um("friction feedforward")), 1.0)
      << "the screw's wind-up lies between the encoder and the ballbar";
  if (!HasFailure()) fs::remove_all(dir);
}
