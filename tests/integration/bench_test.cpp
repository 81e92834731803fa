// `tribo bench latency` end to end, briefly: it installs what it needs, runs tribo and the three floors, and
// reports each of them, then tribo again with a live-view client (--live-client). Asserts that every measurement
// produced figures, never what the figures are: timings belong to the bench's output, not to a test on a shared
// machine. What the client received is an invariant: every frame the live view sent, none dropped.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace fs = std::filesystem;
using nlohmann::json;

TEST(LatencyBench, MeasuresTriboAndEveryFloorInOneRunAndPrintsTheRatios) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_bench_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string domain = " --set run.domain_id=" + std::to_string(140 + ::getpid() % 50) +
                             " --set run.foxglove_port=" + std::to_string(30000 + ::getpid() % 5000);
  const std::string cmd = (fs::path(TRIBO_BIN_DIR) / "tribo").string() + " bench latency --duration 4 --live-client --out " +
                          dir.string() + domain + " > " + dir.string() + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "see " << dir.string() << ".log";
  std::ifstream in(dir / "bench.json");
  json b;
  in >> b;
  for (const char* floor : {"cyclictest", "fastdds_pingpong", "ddsperf"}) {
    ASSERT_TRUE(b[floor].is_object()) << floor;
    EXPECT_GT(b[floor]["count"].get<double>(), 100.0) << floor;
    EXPECT_GT(b[floor]["p50"].get<double>(), 0.0) << floor;
    EXPECT_GE(b[floor]["max"].get<double>(), b[floor]["p99"].get<double>()) << floor;
  }
  const json& t = b["tribo"]["timing_us"];
  for (const char* m : {"controller_wake_latency", "sensor_to_actuator", "compute", "plant_wake_latency"}) {
    ASSERT_TRUE(t[m].is_object()) << m;
    EXPECT_LE(t[m]["p50"].get<double>(), t[m]["p99"].get<double>()) << m;
  }
  EXPECT_TRUE(b["tribo"]["resources"]["controller"].is_object());
  const std::string table = b["table"].get<std::string>();
  EXPECT_NE(table.find("ratio: controller wake-up / cyclictest"), std::string::npos);
  EXPECT_NE(table.find("ratio: sensor to actuator / Fast DDS ping-pong"), std::string::npos);
  // The live client's run: timed like the others, and the client saw every frame the live view sent.
  ASSERT_EQ(b["live_client_rounds"].size(), 1u);
  const json& live = b["live_client_rounds"][0];
  EXPECT_TRUE(live["with"]["timing_us"]["sensor_to_actuator"].is_object());
  const json& client = live["client"];
  ASSERT_TRUE(client["connected"].get<bool>()) << client.dump();
  EXPECT_EQ(client["protocol"], "foxglove.websocket.v1");
  EXPECT_EQ(client["channels"], 5) << "state, command, status, profiles, configuration";
  EXPECT_GT(client["per_topic"].value("tribo/controller_status", 0), 0) << client.dump();
  EXPECT_EQ(client["malformed"], 0);
  const json& served = live["with"]["live_view"];
  EXPECT_EQ(served["frames_dropped"], 0);
  EXPECT_EQ(client["messages"], served["frames_sent"]) << "the client received every frame the live view sent";
  EXPECT_NE(table.find("ratio: sensor to actuator, with a live client / without"), std::string::npos);
  if (!HasFailure()) fs::remove_all(dir);
}
