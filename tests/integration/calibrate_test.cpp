// Calibration over DDS (issue 6), with real processes: `tribo calibrate breakaway`, `pitch` and `speed`
// against tribo-plant-sim on the realistic ballscrew scenario (config/ballscrew.yaml), as a user runs them; and
// the scan refuses to run while a controller drives the plant.
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "harness.hpp"
#include "tribo/common/profile.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {
nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}
struct Scenario {
  fs::path dir;
  std::string bin = TRIBO_BIN_DIR;
  std::string log;
  std::vector<std::string> common;
  explicit Scenario(const std::string& name, int domain) {
    dir = fs::temp_directory_path() / ("tribo_calibrate_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    log = (dir / "processes.log").string();
    common = {"--config", std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml", "--set",
              "run.domain_id=" + std::to_string(domain + ::getpid() % 10)};
  }
  std::vector<std::string> with(std::vector<std::string> args) const {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  }
};
}  // namespace

TEST(CalibrateLive, BreakawayScanOverDdsMeasuresTheTrueProfileWithinThreePercent) {
  const Scenario s("breakaway", 150);
  const pid_t plant = spawn(s.with({s.bin + "/tribo-plant-sim", "--duration", "60"}), s.log);
  const int rc = wait_for(spawn(s.with({s.bin + "/tribo", "calibrate", "breakaway", "--positions", "25", "--repeats",
                                        "1", "--out", (s.dir / "cal").string()}), s.log));
  ::kill(plant, SIGINT);
  wait_for(plant);
  ASSERT_EQ(rc, 0) << "see " << s.log;
  const auto j = read_json(s.dir / "cal" / "calibration.json");
  std::printf("[figure] live breakaway scan, 25 positions x 1 repeat: %.1f s of table time, RMS error vs true "
              "%.2f %% forward, %.2f %% backward\n", j["table_time_s"].get<double>(),
              100 * j["rms_error_vs_true"]["forward"].get<double>(),
              100 * j["rms_error_vs_true"]["backward"].get<double>());
  EXPECT_LT(j["rms_error_vs_true"]["forward"].get<double>(), 0.03);
  EXPECT_LT(j["rms_error_vs_true"]["backward"].get<double>(), 0.03);
  EXPECT_EQ(j["breakaways"].get<int>(), 60) << "25 x 2, and a slow ramp each way at every fifth position";
  const tribo::ProfileSet p = tribo::load_profile_csv((s.dir / "cal" / "profile.csv").string());
  EXPECT_EQ(p.forward.values_n().size(), 25u);
  EXPECT_NEAR(p.forward.period_m(), 0.005, 1e-12);
  EXPECT_TRUE(p.asymmetric);
  Table raw((s.dir / "cal" / "breakaway.csv").string());
  EXPECT_EQ(raw.rows(), 60u) << "every ramp is in the raw record";
}

TEST(CalibrateLive, PitchRunsOverDdsFindTheScrewLeadWithinOnePercent) {
  // In lockstep (issue 25): the figure is the calibration's, not this host's stalls (the analysis leaves out the
  // stretches a stall disturbed, but a busy enough host leaves too little: unit test PitchRun.Stretches…).
  const Scenario s("pitch", 160);
  const pid_t plant = spawn(s.with({s.bin + "/tribo-plant-sim", "--duration", "30", "--set", "plant.clock=lockstep"}),
                            s.log);
  const int rc = wait_for(spawn(s.with({s.bin + "/tribo", "calibrate", "pitch", "--distance", "0.04", "--out",
                                        (s.dir / "pitch").string()}), s.log));
  ::kill(plant, SIGINT);
  wait_for(plant);
  ASSERT_EQ(rc, 0) << "see " << s.log;
  const auto j = read_json(s.dir / "pitch" / "pitch.json");
  std::printf("[figure] live pitch runs: %.4f mm (forward %.4f, backward %.4f), configured 5 mm\n",
              1e3 * j["pitch_m"].get<double>(), 1e3 * j["runs"][0]["pitch_m"].get<double>(),
              1e3 * j["runs"][1]["pitch_m"].get<double>());
  EXPECT_NEAR(j["pitch_m"].get<double>(), 0.005, 0.01 * 0.005);
  EXPECT_TRUE(fs::exists(s.dir / "pitch" / "fig3_velocity_position.png"));
}

// The speed sweep over DDS (issue 27), in lockstep as the pitch runs: the realistic ballscrew's curve (r 0.8,
// v_s 2 mm/s, b 100 N s/m) read into friction.yaml, which the offline twin then takes as it is.
TEST(CalibrateLive, TheSpeedSweepOverDdsReadsTheSpeedCurveIntoAFileTheControllerTakes) {
  const Scenario s("speed", 170);
  const pid_t plant = spawn(s.with({s.bin + "/tribo-plant-sim", "--duration", "120", "--set", "plant.clock=lockstep"}),
                            s.log);
  const int rc = wait_for(spawn(s.with({s.bin + "/tribo", "calibrate", "speed", "--speed-min", "0.002", "--speeds", "8",
                                        "--window", "0.01", "--accel", "2", "--out", (s.dir / "speed").string()}),
                                s.log));
  ::kill(plant, SIGINT);
  wait_for(plant);
  ASSERT_EQ(rc, 0) << "see " << s.log;
  const auto j = read_json(s.dir / "speed" / "speed.json");
  std::printf("[figure] live speed sweep: ratio %.3f, Stribeck speed %.2f mm/s, viscous %.1f N s/m (true 0.8, 2, "
              "100)\n", j["map"]["sliding_ratio"].get<double>(), 1e3 * j["map"]["stribeck_speed_mps"].get<double>(),
              j["map"]["viscous_n_s_per_m"].get<double>());
  EXPECT_NEAR(j["map"]["sliding_ratio"].get<double>(), 0.8, 0.05);
  EXPECT_NEAR(j["map"]["stribeck_speed_mps"].get<double>(), 0.002, 0.25 * 0.002);
  EXPECT_NEAR(j["map"]["viscous_n_s_per_m"].get<double>(), 100.0, 10.0);
  EXPECT_EQ(j["runs"].size(), 16u) << "eight speeds, each way";
  Table runs((s.dir / "speed" / "speed_runs.csv").string());
  EXPECT_EQ(runs.rows(), 16u);
  // The controller takes the file as it is.
  const int sim = wait_for(spawn({s.bin + "/tribo-sim", "--config", std::string(TRIBO_SOURCE_DIR) + "/config/ballscrew.yaml",
                                  "--config", (s.dir / "speed" / "friction.yaml").string(), "--set", "run.duration_s=2",
                                  "--no-report", "--out", (s.dir / "sim").string()}, s.log));
  EXPECT_EQ(sim, 0) << "see " << s.log;
}

TEST(CalibrateLive, RefusesWhileAControllerDrivesThePlantAndLeavesItDriving) {
  const Scenario s("refuse", 170);
  const pid_t plant = spawn(s.with({s.bin + "/tribo-plant-sim", "--duration", "30"}), s.log);
  const pid_t controller = spawn(s.with({s.bin + "/tribo-controller", "--duration", "30"}), s.log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const int rc = wait_for(spawn(s.with({s.bin + "/tribo", "calibrate", "breakaway", "--positions", "10", "--out",
                                        (s.dir / "cal").string()}), s.log));
  ::kill(plant, SIGINT);
  ::kill(controller, SIGINT);
  wait_for(plant);
  wait_for(controller);
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 2) << "exit status 2 for a scan that stopped; see " << s.log;
  EXPECT_TRUE(log_has(s.log, "another writer owns the plant's commands")) << "see " << s.log;
  EXPECT_FALSE(fs::exists(s.dir / "cal" / "profile.csv"));
  EXPECT_TRUE(fs::exists(s.dir / "cal" / "calibration.json")) << "the failure is recorded";
}
