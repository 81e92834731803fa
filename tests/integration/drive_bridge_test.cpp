// The drive bridge (issue 5), with real processes: the loop controller <-> tribo-drive-bridge <-> (CANopen over
// UDP) <-> tribo-virtual-drive converges like the loop with tribo-plant-sim on the same scenario; and a drive that
// stops on its own watchdog (the bridge frozen with SIGSTOP) latches the bridge at zero force, reported, until
// `tribo enable plant` resets it and the drive is walked back to operation enabled.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <set>
#include <nlohmann/json.hpp>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using tribo::ControllerState;
using namespace tribo::test;

namespace {
// Through a drive the command acts from the drive's next SYNC, a period after the sample it answers, so the
// paper's observer input (the controller's previous command, the default) pairs the force with the wrong interval
// (11 N of friction error against 1.8 N with the plant-sim, 2026-12-17); the drive reports the torque it applied,
// and config/drive.yaml selects it. The tests here do the same.
const char* const kAppliedInput = " --set controller.observer_input=applied";

// A 12 s run of the paper's scenario. The virtual drive's own watchdog is set to 50 ms here, so that a stall of
// this VM does not quick-stop it mid-comparison (its 3-period watchdog has the test below).
nlohmann::json run_up(const fs::path& out, const std::string& plant, int domain) {
  const std::string cmd = std::string(TRIBO_BIN_DIR) + "/tribo up --duration 12 --plant " + plant + " --out " +
                          out.string() + " --set run.domain_id=" + std::to_string(domain) + kAppliedInput +
                          " --set controller.plant_loss=resume --set drive.watchdog_periods=50 > " + out.string() +
                          ".log 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "see " << out.string() << ".log";
  std::ifstream in(out / "summary.json");
  return nlohmann::json::parse(in);
}
}  // namespace

TEST(DriveBridge, TheLoopThroughTheBridgeAndAVirtualDriveConvergesLikeThePlantSim) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_bridge_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const int domain = 200 + ::getpid() % 30;
  const auto sim = run_up(dir / "sim", "sim", domain);
  const auto drv = run_up(dir / "drive", "virtual-drive", domain);
  EXPECT_EQ(drv["record"]["samples_lost"], 0);
  const auto& rs = sim["runs"][0];
  const auto& rd = drv["runs"][0];
  const double e_sim = rs["friction_error_moving_n"]["mean"], e_drv = rd["friction_error_moving_n"]["mean"];
  const double c_sim = rs["c_hat_final"], c_drv = rd["c_hat_final"];
  std::cout << "[figure] 12 s, position observer: mean |F^-F| moving " << e_sim << " N (plant-sim) vs " << e_drv
            << " N (bridge + virtual drive); c^ at end " << c_sim << " vs " << c_drv << "; sensor-to-actuator p50 "
            << sim["timing_us"]["sensor_to_actuator"]["p50"] << " vs " << drv["timing_us"]["sensor_to_actuator"]["p50"]
            << " us\n";
  // The bridge's path is longer (CANopen over UDP, the drive's own cycle): its error ran 1.02-1.23 times the
  // plant-sim's in five runs here (2026-12-12), up to 1.7 times on a loaded VM (2026-12-17) and 7.3-10.5 N on a
  // busy one (2026-12-21): how close it comes is this host's figure, printed above. What the test asserts is that
  // the path works: both converge to the same c (a wrong force scale ends far from 1), and the compensation acts
  // (uncompensated the error is about 57 N).
  EXPECT_NEAR(c_drv, c_sim, 0.1 * c_sim);
  EXPECT_LT(e_drv, 20.0) << "compensated at all (uncompensated about 57 N)";
  if (!HasFailure()) fs::remove_all(dir);
}

// Issue 25: the drive path in lockstep. The bridge sends the next SYNC only when the command answering its last
// state came (or its timeout passed), and tribo-virtual-drive moves its table one period per SYNC, so every tick is
// sampled, answered and recorded however busy the host is: the control quality is asserted here, where the
// realtime run above only prints it.
TEST(DriveBridge, InLockstepEveryTickIsAnsweredAndTheLoopConvergesLikeThePlantSims) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_bridge_lockstep_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string log = (dir / "processes.log").string();
  const std::string domain = std::to_string(222 + ::getpid() % 10);
  auto run = [&](const std::string& plant) {
    const std::string cmd = std::string(TRIBO_BIN_DIR) + "/tribo up --lockstep --duration 8 --plant " + plant +
                            " --out " + (dir / plant).string() + " --set run.domain_id=" + domain + kAppliedInput +
                            " >> " + log + " 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << "see " << log;
    std::ifstream in(dir / plant / "summary.json");
    return nlohmann::json::parse(in);
  };
  const auto sim = run("sim");
  const auto drv = run("virtual-drive");
  EXPECT_TRUE(log_has(log, "8000 lockstep ticks in")) << "the bridge ran its 8 s on its own clock; see " << log;
  const auto rows = tribo::monitor::read_record((dir / "virtual-drive" / "record.csv").string());
  ASSERT_EQ(rows.size(), 8001u) << "one row per tick: states 0 .. 8000; see " << log;
  std::size_t k0 = rows.size();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].state_seq, i) << "row " << i;
    ASSERT_EQ(rows[i].state_sample_time_ns - rows[0].state_sample_time_ns, static_cast<std::int64_t>(i) * 1000000)
        << "row " << i << ": the plant's clock, a period per tick";
    if (k0 == rows.size() && rows[i].state == ControllerState::active) k0 = i;
  }
  ASSERT_LT(k0, 1000u) << "the controller drove within the first second";
  std::size_t missed = 0;
  for (std::size_t i = k0 + 1; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].state, ControllerState::active) << "row " << i << ": nothing latched or lost in lockstep";
    missed += rows[i].plant_commands_missed - rows[i - 1].plant_commands_missed;
  }
  EXPECT_EQ(missed, 0u) << "every driven tick's command came before the next SYNC";
  const double e_sim = sim["runs"][0]["friction_error_moving_n"]["mean"];
  const double e_drv = drv["runs"][0]["friction_error_moving_n"]["mean"];
  const double c_sim = sim["runs"][0]["c_hat_final"], c_drv = drv["runs"][0]["c_hat_final"];
  std::cout << "[figure] lockstep, 8 s: mean |F^-F| moving " << e_sim << " N (plant-sim) vs " << e_drv
            << " N (bridge + virtual drive); c^ at end " << c_sim << " vs " << c_drv << "; controller drove from state "
            << k0 << "\n";
  // The drive path quantises (encoder counts, torque in per mille) and applies each command a SYNC later: close
  // to the plant-sim's, not equal.
  EXPECT_NEAR(c_drv, c_sim, 0.1 * c_sim);
  EXPECT_LT(e_drv, 1.25 * e_sim);
  if (!HasFailure()) fs::remove_all(dir);
}

// Issue 15: several drives per bridge. Two virtual drives on one bus (nodes 1 and 2) behind one bridge are one
// machine of two axes: one SYNC and one MachineState a period, both axes driven and converging, nothing lost. The
// paper's scheme ends near the true c = 1 with about 1.6 N of friction error per axis here (one run, 10 s,
// 2026-12-17); uncompensated it is about 57 N.
TEST(DriveBridge, TwoDrivesOnOneBusAreOneMachineOfTwoAxesAndBothConverge) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_bus2_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cmd = std::string(TRIBO_BIN_DIR) + "/tribo up --duration 10 --plant virtual-drive --out " +
                          (dir / "run").string() + " --set run.axes=2 --set run.domain_id=" +
                          std::to_string(210 + ::getpid() % 10) +
                          kAppliedInput + " --set controller.plant_loss=resume --set drive.watchdog_periods=50 > " +
                          (dir / "run.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "see " << dir / "run.log";
  std::ifstream in(dir / "run" / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["record"]["axes"], 2);
  EXPECT_EQ(summary["record"]["samples_lost"], 0);
  std::set<int> axes;
  for (const auto& run : summary["runs"]) {
    const int axis = run["axis"];
    axes.insert(axis);
    EXPECT_NEAR(run["c_hat_final"].get<double>(), 1.0, 0.1) << "axis " << axis;
    std::cout << "[figure] axis " << axis << ": mean |F^-F| moving " << run["friction_error_moving_n"]["mean"]
              << " N\n";
    EXPECT_LT(run["friction_error_moving_n"]["mean"].get<double>(), 20.0)
        << "axis " << axis << ": compensated at all (uncompensated about 57 N; the figure is this host's)";
  }
  EXPECT_EQ(axes, (std::set<int>{0, 1}));
  EXPECT_TRUE(log_has((dir / "run.log").string(), "nodes 1-2 listening")) << "see " << dir / "run.log";
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(DriveBridge, ADriveThatStopsOnItsOwnWatchdogLatchesTheBridgeUntilAnEnable) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_drivefault_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(170 + ::getpid() % 10), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied", "--set", "drive.virtual_port=15100", "--set",
                                        "drive.peer=127.0.0.1:15100", "--set", "drive.local_port=15101",
                                        // 10 ms: the 50 ms freeze below trips it, this VM's few-ms stalls do not
                                        "--set", "drive.watchdog_periods=10"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  const pid_t vd = spawn(with({bin + "/tribo-virtual-drive", "--duration", "13"}), log);
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "12",
                                    "--out", dir.string()}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "11"}), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t bridge = spawn(with({bin + "/tribo-drive-bridge", "--duration", "9"}), log);
  // The freeze follows the bridge's driving, not a fixed span after its start: on a busy host discovery and the
  // drive's walk to operation enabled took over 3 s once (CI, 2026-12-24).
  EXPECT_TRUE(wait_for_log(log, "applying the commands of", 6.0)) << "the bridge never drove; see " << log;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::int64_t stop_ns = now_ns();
  kill(bridge, SIGSTOP);  // the drive gets no SYNC and no RPDO: its watchdog quick-stops it (0x6007 = 3)
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  kill(bridge, SIGCONT);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::int64_t enable_ns = now_ns();
  EXPECT_EQ(wait_for(spawn(with({bin + "/tribo", "enable", "plant"}), log)), 0) << "see " << log;
  EXPECT_EQ(wait_for(bridge), 0);
  EXPECT_EQ(wait_for(controller), 0);
  EXPECT_EQ(wait_for(monitor), 0);
  EXPECT_EQ(wait_for(vd), 0);

  const Table s(dir / "plant_state.csv");
  const auto& t = s["sample_time_ns"];
  const auto& flags = s["fault_flags"];
  const auto& force = s["applied_force_n"];
  constexpr std::uint32_t kLatched = 8, kDrive = 128;
  ASSERT_GT(s.rows(), 0u) << "see " << log;
  bool driven_before = false;
  std::size_t latched = 0, driven_after = 0, relatched_after = 0;
  for (std::size_t k = 0; k < s.rows(); ++k) {
    const auto f = static_cast<std::uint32_t>(flags[k]);
    if (t[k] < static_cast<double>(stop_ns)) {
      driven_before = driven_before || force[k] != 0.0;
    } else if (t[k] > static_cast<double>(stop_ns) + 200e6 && t[k] < static_cast<double>(enable_ns)) {
      ASSERT_TRUE((f & kLatched) && (f & kDrive)) << "latched, the drive named as the reason, at row " << k;
      ASSERT_EQ(force[k], 0.0) << "zero force while latched, at row " << k;
      ++latched;
    } else if (t[k] > static_cast<double>(enable_ns)) {
      if (f & kLatched) {
        // Only a drive that stopped again may latch the bridge again, and then with zero force.
        ASSERT_TRUE(f & kDrive) << "latched again after the enable with another reason, at row " << k;
        ASSERT_EQ(force[k], 0.0) << "zero force while latched again, at row " << k;
        relatched_after += driven_after > 0;
      }
      driven_after += !(f & kLatched) && force[k] != 0.0;
    }
  }
  EXPECT_TRUE(driven_before);
  EXPECT_GT(latched, 0u) << "held from the quick stop to the enable";
  // The enable walks the drive back to operation enabled and the bridge drives it again. How long it drives until
  // the run ends is the VM's: a stall over the drive's 10 ms watchdog after the enable (a CI run: 38 ms driven)
  // quick-stops it again, which the drive counts and the bridge latches as above.
  EXPECT_GT(driven_after, 0u) << "after the enable the drive was walked back to operation enabled and driven";
  const double trips = logged_figure(log, 0.0, "virtual-drive", "SYNCs, ", " watchdog trips");
  EXPECT_GE(trips, 1.0) << "the drive counted the quick stop of its watchdog; see " << log;
  if (relatched_after > 0) {
    EXPECT_GE(trips, 2.0) << "latched again after the enable without a second watchdog trip; see " << log;
  }
  std::cout << "[figure] driven after the enable: " << driven_after << " plant periods; drive watchdog trips "
            << trips << "\n";
  if (!HasFailure()) fs::remove_all(dir);
}

// Swapping plant-sim for the bridge and a virtual drive and back under one running controller, with kill -9 of
// the bridge (the drive quick-stops within its watchdog) and of the virtual drive (the controller goes safe).
TEST(DriveBridge, SwapsWithThePlantSimUnderOneControllerAndSurvivesKill9OfBridgeAndDrive) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_driveswap_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(80 + ::getpid() % 10), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied", "--set", "drive.virtual_port=15200", "--set",
                                        "drive.peer=127.0.0.1:15200", "--set", "drive.local_port=15201"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), common.begin(), common.end());
    return args;
  };
  auto pause = [](int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); };
  // The machine named: no time spent learning which machines the domain has (this test's timing is tight).
  auto enable_controller = [&] {
    return wait_for(spawn(with({bin + "/tribo", "enable", "controller", "--machine", "0"}), log));
  };
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--no-report", "--duration", "21", "--out", dir.string()}),
                              log);
  pause(500);
  const pid_t controller = spawn(with({bin + "/tribo-controller", "--duration", "20"}), log);
  pause(1000);
  const pid_t sim_a = spawn(with({bin + "/tribo-plant-sim"}), log);
  pause(2500);
  // Plant-sim -> bridge + virtual drive.
  kill(sim_a, SIGKILL);
  wait_for(sim_a);
  const double spawn_drive1_s = time_of_day_s();
  const pid_t vd1 = spawn(with({bin + "/tribo-virtual-drive"}), log);
  pause(200);
  const pid_t bridge1 = spawn(with({bin + "/tribo-drive-bridge"}), log);
  pause(1000);
  EXPECT_EQ(enable_controller(), 0) << "the controller took the bridge; see " << log;
  pause(1500);
  // A stall of this VM longer than 3 ms may have quick-stopped the drive already (its watchdog at work): enable
  // again, so that the drive is in operation enabled when the bridge dies.
  EXPECT_EQ(wait_for(spawn(with({bin + "/tribo", "enable", "plant", "--machine", "0"}), log)), 0);
  pause(500);
  // kill -9 of the bridge: the drive quick-stops on its own.
  const double kill_bridge_s = time_of_day_s();
  kill(bridge1, SIGKILL);
  wait_for(bridge1);
  pause(300);
  const double stop_drive1_s = time_of_day_s();
  kill(vd1, SIGTERM);
  wait_for(vd1);
  // A fresh pair; then kill -9 of the virtual drive: the bridge publishes nothing, the controller goes safe.
  const pid_t vd2 = spawn(with({bin + "/tribo-virtual-drive"}), log);
  pause(200);
  const pid_t bridge2 = spawn(with({bin + "/tribo-drive-bridge"}), log);
  pause(1000);
  EXPECT_EQ(enable_controller(), 0) << "the controller took the second bridge; see " << log;
  pause(1500);
  const double kill_drive_s = time_of_day_s();
  kill(vd2, SIGKILL);
  wait_for(vd2);
  pause(300);
  kill(bridge2, SIGTERM);
  wait_for(bridge2);
  // And back to a plant-sim.
  const pid_t sim_c = spawn(with({bin + "/tribo-plant-sim", "--duration", "4"}), log);
  pause(1000);
  EXPECT_EQ(enable_controller(), 0) << "the controller took the plant-sim again; see " << log;
  EXPECT_EQ(wait_for(sim_c), 0);
  EXPECT_EQ(wait_for(controller), 0) << "one controller ran through all of it";
  EXPECT_EQ(wait_for(monitor), 0);

  // The first drive after its bridge died: not left in operation enabled, and its watchdog is what stopped it. A
  // stall of this VM may starve the SYNC between `tribo enable plant` and the kill (a CI run: 300 ms before it),
  // and then the same watchdog stopped the drive before the kill and nothing is left to stop after it; so the
  // invariant is the drive's last state, not that the trip follows the kill.
  std::string drive1_state = "none logged";
  bool drive1_watchdog = false;
  for (const auto& message : logged_messages(log, "virtual-drive", spawn_drive1_s, stop_drive1_s)) {
    if (message.rfind("state: ", 0) == 0) drive1_state = message.substr(7);
    if (message.rfind("communication lost: no SYNC for ", 0) == 0) drive1_watchdog = true;
  }
  const double quick_stop_ms =
      logged_figure(log, kill_bridge_s, "virtual-drive", "communication lost: no SYNC for ", " ms");
  const double safe_ms = loss_detection_ms(log, kill_drive_s - 0.002);
  std::cout << "[figure] kill -9 of the bridge: the drive quick-stopped after " << quick_stop_ms
            << " ms without SYNC (-1: a stall had stopped it before the kill); kill -9 of the virtual drive: the "
            << "controller noticed after " << safe_ms << " ms without a state\n";
  // How fast is a timing figure of this VM (printed above: 3.1-4.2 ms in CI runs), not asserted. The drive's
  // 3-period bound is asserted on a virtual clock in the unit tests
  // (VirtualDrive.WithoutSyncItQuickStopsOnItsOwnAndSendsAnEmergency).
  EXPECT_NE(drive1_state, "operation enabled") << "the drive kept its torque after its bridge died; see " << log;
  EXPECT_TRUE(drive1_watchdog) << "the drive did not report its watchdog; see " << log;
  ASSERT_GE(safe_ms, 0.0) << "the controller did not report the lost plant; see " << log;

  // The record: driven on plant-sim, on each bridge, and on plant-sim again (sequence restarts mark the plants).
  const auto rows = tribo::monitor::read_record((dir / "record.csv").string());
  std::vector<std::size_t> driven_per_plant{0};
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].state_seq < rows[i - 1].state_seq) driven_per_plant.push_back(0);
    if (rows[i].state == ControllerState::active) ++driven_per_plant.back();
  }
  ASSERT_EQ(driven_per_plant.size(), 4u) << "plant-sim, bridge, bridge, plant-sim";
  for (std::size_t p = 0; p < 4; ++p) EXPECT_GT(driven_per_plant[p], 0u) << "plant " << p << " was driven";
  if (!HasFailure()) fs::remove_all(dir);
}
