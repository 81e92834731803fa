// Another vendor's DDS reads tribo's topics (issue 18, item 3): during a live run, tribo-test-cyclone (Cyclone DDS,
// types from its own idlc) reads the plant's state and the controller's status; what it read must be what the
// monitor recorded for the same sequence numbers: the position of each state, the c^ of each tick. This shows the
// topics are plain, standard DDS (RTPS, CDR, the IDL's type names).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {
// A live run read by tribo-test-cyclone: `network` is tribo's run.network, `cyclone_env` Cyclone DDS's
// configuration (empty: its defaults).
void read_by_cyclone(const std::string& network, const std::string& cyclone_env) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_cyclone_" + network + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string domain = std::to_string(185 + ::getpid() % 10);
  const pid_t up = spawn({std::string(TRIBO_BIN_DIR) + "/tribo", "up", "--duration", "8", "--out", (dir / "run").string(),
                          "--set", "run.domain_id=" + domain, "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied",
                          "--set", "run.network=" + network},
                         (dir / "up.log").string());
  std::this_thread::sleep_for(std::chrono::seconds(1));
  std::vector<std::string> reader_args{std::string(TRIBO_TEST_BIN_DIR) + "/tribo-test-cyclone", domain, "5"};
  if (!cyclone_env.empty()) reader_args.insert(reader_args.begin(), {"/usr/bin/env", "CYCLONEDDS_URI=" + cyclone_env});
  const pid_t reader = spawn(reader_args, (dir / "cyclone.log").string());
  EXPECT_EQ(wait_for(reader), 0) << "see " << dir / "cyclone.log";
  ASSERT_EQ(wait_for(up), 0) << "see " << dir / "up.log";

  const auto rows = tribo::monitor::read_record((dir / "run" / "record.csv").string());
  std::map<std::uint64_t, double> position_by_state, c_hat_by_tick;
  for (const auto& r : rows) {
    if (r.axis != 0) continue;
    position_by_state[r.state_seq] = r.position_m;
    c_hat_by_tick[r.seq] = r.c_hat;
  }
  std::ifstream log(dir / "cyclone.log");
  std::string kind, line;
  int states = 0, ticks = 0, mismatches = 0;
  while (std::getline(log, line)) {
    std::istringstream in(line);
    in >> kind;
    if (kind == "state") {
      std::uint64_t seq = 0;
      double x = 0.0;
      in >> seq >> x;
      const auto it = position_by_state.find(seq);
      if (it == position_by_state.end()) continue;  // a state the controller did not answer (before it drove)
      ++states;
      if (std::fabs(it->second - x) > 1e-9) ++mismatches;
    } else if (kind == "status") {
      std::uint64_t seq = 0;
      unsigned axis = 0;
      double c_hat = 0.0;
      in >> seq >> axis >> c_hat;
      const auto it = c_hat_by_tick.find(seq);
      if (axis != 0 || it == c_hat_by_tick.end()) continue;
      ++ticks;
      if (std::fabs(it->second - c_hat) > 1e-9 * std::max(1.0, std::fabs(c_hat))) ++mismatches;
    }
  }
  std::cout << "[figure] Cyclone DDS read " << states << " plant states and " << ticks
            << " controller ticks of the recorded run, " << mismatches << " values differing\n";
  EXPECT_GT(states, 0) << "the plant's states, read by another vendor's DDS";
  EXPECT_GT(ticks, 0);
  EXPECT_EQ(mismatches, 0);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}
}  // namespace

// Both with their defaults: tribo on this host only (run.network = host: its multicast never leaves the host),
// Cyclone DDS with multicast discovery on its own interface, which this host's tribo hears.
TEST(AnotherVendor, CycloneDdsReadsThePlantStateAndTheControllerStatusWithTheValuesRecorded) {
  read_by_cyclone("host", "");
}

TEST(AnotherVendor, OnNetworkSubnetCycloneDdsWithItsDefaultsReadsTheSameValues) { read_by_cyclone("subnet", ""); }

// run.network = host, and Cyclone DDS kept to the loopback (no multicast, unicast discovery at the RTPS ports of
// participant indices 0, 1, ...), as a program configured for "this host only" is: each finds the other there.
TEST(AnotherVendor, OnNetworkHostCycloneDdsOnTheLoopbackReadsTheSameValues) {
  read_by_cyclone("host",
                  "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces><AllowMulticast>false"
                  "</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers>"
                  "<Peer Address=\"127.0.0.1\"/></Peers></Discovery>");
}
