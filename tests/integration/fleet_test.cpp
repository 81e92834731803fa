// Several machines on one domain and one host (issue 29, item 2), with real processes: four machines, each its own
// plant, controller and monitor, differing in their reference and their table. Each controller drives only its
// own plant, each record holds only its machine, nothing is refused or latched that should not be, and a request
// or a configuration change for one machine reaches only that machine; a request that names no machine asks which.
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <regex>
#include <set>
#include <thread>

#include "harness.hpp"
#include "tools/live_client.hpp"
#include "tribo/common/vocabulary.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {
constexpr int kMachines = 4;
double high_m(int m) { return 0.2 + 0.2 * m; }  // each machine's stroke: its records tell it apart
double c_of(int m) { return 1.0 + 0.25 * m; }   // each table's friction scale: its true profile tells it apart
}  // namespace

TEST(Fleet, FourMachinesOnOneDomainEachDrivesRecordsAndObeysOnlyItsOwn) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_fleet_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string domain = "run.domain_id=" + std::to_string(150 + ::getpid() % 10);
  const std::string requests_log = (dir / "requests.log").string();
  auto log_of = [&](int m) { return (dir / ("machine-" + std::to_string(m) + ".log")).string(); };
  auto sets = [&](int m, std::vector<std::string> args) {
    // A timer late by a few ms on a busy host is no fault of the machines': the controllers drive on (resume).
    for (const std::string& s :
         {domain, "run.machine=" + std::to_string(m), std::string("run.foxglove_port=0"),
          std::string("controller.plant_loss=resume"), "reference.high_m=" + std::to_string(high_m(m)),
          std::string("reference.period_s=2"), "plant.c=" + std::to_string(c_of(m))}) {
      args.insert(args.end(), {"--set", s});
    }
    return args;
  };
  std::vector<pid_t> monitors, controllers, plants;
  for (int m = 0; m < kMachines; ++m) {
    monitors.push_back(spawn(sets(m, {bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "11",
                                      "--out", (dir / ("machine-" + std::to_string(m))).string()}), log_of(m)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (int m = 0; m < kMachines; ++m) {
    controllers.push_back(spawn(sets(m, {bin + "/tribo-controller", "--duration", "10.5"}), log_of(m)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  for (int m = 0; m < kMachines; ++m) {
    plants.push_back(spawn(sets(m, {bin + "/tribo-plant-sim", "--duration", "9"}), log_of(m)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  auto tribo = [&](std::vector<std::string> args) {
    args.insert(args.begin(), bin + "/tribo");
    args.insert(args.end(), {"--set", domain});
    return wait_for(spawn(args, requests_log));
  };
  // Without --machine, four machines: the request asks which and changes nothing (the records say so below). Which
  // machines it names is what discovery found in its first second, on a busy host not always all four.
  EXPECT_NE(tribo({"configure", "--scheme", "constant"}), 0);
  EXPECT_TRUE(log_has(requests_log, "which? Name one with --machine M")) << "see " << requests_log;
  EXPECT_EQ(tribo({"configure", "--machine", "2", "--scheme", "constant"}), 0) << "see " << requests_log;
  EXPECT_EQ(tribo({"disable", "plant", "--machine", "1"}), 0) << "see " << requests_log;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(tribo({"enable", "plant", "--machine", "1"}), 0) << "see " << requests_log;
  for (auto* group : {&plants, &controllers, &monitors}) {
    for (const pid_t p : *group) EXPECT_EQ(wait_for(p), 0);
  }

  std::set<std::uint64_t> controller_ids;
  for (int m = 0; m < kMachines; ++m) {
    const fs::path run = dir / ("machine-" + std::to_string(m));
    SCOPED_TRACE("machine " + std::to_string(m) + ", see " + log_of(m));
    // Each record: its machine's controller only, on its machine's stroke, with its machine's table.
    const auto rows = tribo::monitor::read_record((run / "record.csv").string());
    ASSERT_FALSE(rows.empty());
    std::set<std::uint64_t> ids;
    double top = -1.0;
    bool switched = false;
    std::size_t driven = 0;
    double rss_from_kib = -1.0, rss_end_kib = -1.0;  // the controller's resident memory after 2 s, at the end
    for (const auto& r : rows) {
      if (r.rss_kib > 0.0) {
        if (rss_from_kib < 0.0 && r.time_s >= 2.0) rss_from_kib = r.rss_kib;
        rss_end_kib = r.rss_kib;
      }
      ids.insert(r.controller_id);
      top = std::max(top, r.setpoint_m);
      switched = switched || r.scheme == tribo::Scheme::constant;
      driven += r.in_control ? 1 : 0;
      ASSERT_EQ(r.faults & (tribo::kFaultPlantChanged | tribo::kFaultForeignWriter), 0u) << "status " << r.seq;
    }
    EXPECT_EQ(ids.size(), 1u) << "one controller reported";
    // The other machines' monitors refuse this controller's status records: its history must not keep them (Fast
    // DDS 2.9 kept every one, 2.8 MB/s, when its writer filtered for them; participant.cpp).
    ASSERT_GT(rss_from_kib, 0.0) << "the record carries the controller's resident memory";
    EXPECT_LT(rss_end_kib - rss_from_kib, 8.0 * 1024) << "the controller's memory grew from " << rss_from_kib
                                                        << " KiB at 2 s to " << rss_end_kib << " KiB";
    controller_ids.insert(*ids.begin());
    EXPECT_NEAR(top, high_m(m), 1e-9) << "the record follows its machine's reference";
    EXPECT_GT(driven, 0u) << "its plant applied its commands";
    EXPECT_EQ(switched, m == 2) << "only machine 2 was configured";
    std::ifstream run_info(run / "run.json");
    const auto info = nlohmann::json::parse(run_info);
    EXPECT_NEAR(info["c_true"].get<double>(), c_of(m), 1e-12) << "its own table's profile";
    // Its plant's states only, and the operator's disable on machine 1's plant alone.
    const Table s(run / "plant_state.csv");
    ASSERT_GT(s.rows(), 0u);
    bool latched = false;
    for (std::size_t k = 0; k < s.rows(); ++k) {
      ASSERT_EQ(s["machine"][k], m) << "row " << k;
      latched = latched || (static_cast<std::uint32_t>(s["fault_flags"][k]) & kLatched) != 0;
    }
    EXPECT_EQ(latched, m == 1) << "only machine 1's plant was disabled";
    for (const char* word : {"refused", "ignored", "not recorded", "another plant", "stranger"}) {
      EXPECT_FALSE(log_has(log_of(m), word)) << "'" << word << "' in the log";
    }
    // The other machines' readers refuse this machine's samples at its writers: never with an allocation in the
    // cycle (the plant and the controller each say how many they counted when they stop).
    std::ifstream log(log_of(m));
    const std::regex counted(R"(([0-9]+) heap allocations inside cycles)");
    int stops = 0;
    for (std::string line; std::getline(log, line);) {
      std::smatch n;
      if (!std::regex_search(line, n, counted)) continue;
      ++stops;
      EXPECT_EQ(n[1], "0") << line;
    }
    EXPECT_EQ(stops, 2) << "the plant and the controller said how many";
  }
  EXPECT_EQ(controller_ids.size(), static_cast<std::size_t>(kMachines)) << "four controllers, one per record";
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(Fleet, TriboUpRecordsEveryMachineWithOneMonitorEachIntoItsOwnRecordAndLiveChannels) {
  constexpr int kUp = 3;
  const fs::path dir = fs::temp_directory_path() / ("tribo_fleet_up_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string log = dir.string() + ".log";
  const int port = 35000 + ::getpid() % 5000;
  // Lockstep, paced: every machine runs exactly 3 s of its plant's clock, and the live view is up all along.
  const pid_t up = spawn({std::string(TRIBO_BIN_DIR) + "/tribo", "up", "--machines", std::to_string(kUp), "--lockstep",
                          "--realtime-pace", "--raw-topics", "--duration", "3", "--out", dir.string(), "--set",
                          "run.domain_id=" + std::to_string(160 + ::getpid() % 10), "--set",
                          "run.foxglove_port=" + std::to_string(port)}, log);
  tribo::bench::LiveClient client(port);  // Foxglove's part: subscribes to every channel until the monitor ends
  ASSERT_EQ(wait_for(up), 0) << "see " << log;
  client.stop();
  EXPECT_TRUE(log_has(log, "recording machines 0 to 2")) << "one monitor for the three, see " << log;
  EXPECT_FALSE(log_has(log, "not recorded")) << "see " << log;

  std::set<std::uint64_t> controller_ids;
  for (int m = 0; m < kUp; ++m) {
    const fs::path run = dir / ("machine-" + std::to_string(m));
    SCOPED_TRACE(run.string());
    std::ifstream in(run / "summary.json");
    ASSERT_TRUE(in) << "each machine its report";
    const auto record = nlohmann::json::parse(in)["record"];
    // From the first cycle on, every cycle of its 3 s, none lost, one controller.
    EXPECT_EQ(record["first_status_seq"], 1);
    EXPECT_EQ(record["samples_recorded"], 3001);
    EXPECT_EQ(record["samples_lost"], 0);
    EXPECT_EQ(record["controller_changes"], 0);
    std::set<std::uint64_t> ids;
    for (const auto& r : tribo::monitor::read_record((run / "record.csv").string())) ids.insert(r.controller_id);
    ASSERT_EQ(ids.size(), 1u) << "one controller per record";
    controller_ids.insert(*ids.begin());
    const Table s(run / "plant_state.csv");
    ASSERT_GT(s.rows(), 0u);
    for (std::size_t k = 0; k < s.rows(); ++k) ASSERT_EQ(s["machine"][k], m) << "row " << k;
  }
  EXPECT_EQ(controller_ids.size(), static_cast<std::size_t>(kUp)) << "three controllers, one per record";
  // The live view: the five channels of each machine, named by it, and each machine's status on its own.
  const tribo::bench::LiveClientCounts live = client.counts();
  ASSERT_TRUE(live.connected) << live.error;
  EXPECT_EQ(live.channels, 5u * kUp);
  EXPECT_EQ(live.malformed, 0u);
  for (int m = 0; m < kUp; ++m) {
    const std::string topic = "machine-" + std::to_string(m) + "/tribo/controller_status";
    EXPECT_GT(live.per_topic.count(topic) ? live.per_topic.at(topic) : 0u, 0u) << topic;
  }
  if (!HasFailure()) fs::remove_all(dir);
}
