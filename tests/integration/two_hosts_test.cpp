// Two hosts (issue 4, item 6): the plant in one network namespace, controller and monitor in another, joined by
// a veth pair, over the same UDP transport and QoS as on one host, as on two machines (run.network = subnet, the
// default); and with run.network = host, the two stay apart (issue 29). Needs root (network namespaces);
// skipped, saying why, without it.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "harness.hpp"
#include "tribo/monitor/record.hpp"

namespace fs = std::filesystem;
using tribo::ControllerState;

namespace {
int sh(const std::string& cmd) { return std::system(cmd.c_str()); }

// Two namespaces joined by a veth pair, removed again when the test ends.
class Hosts {
 public:
  explicit Hosts(const std::string& tag) : a_("tribo_a" + tag), b_("tribo_b" + tag), va_("tva" + tag), vb_("tvb" + tag) {
    const std::string q = " > /dev/null 2>&1";
    ok_ = sh("ip netns add " + a_ + q) == 0 && sh("ip netns add " + b_ + q) == 0 &&
          sh("ip link add " + va_ + " type veth peer name " + vb_ + q) == 0 &&
          sh("ip link set " + va_ + " netns " + a_ + q) == 0 && sh("ip link set " + vb_ + " netns " + b_ + q) == 0 &&
          sh("ip -n " + a_ + " addr add 10.77.0.1/24 dev " + va_ + q) == 0 &&
          sh("ip -n " + b_ + " addr add 10.77.0.2/24 dev " + vb_ + q) == 0 &&
          sh("ip -n " + a_ + " link set lo up" + q) == 0 && sh("ip -n " + b_ + " link set lo up" + q) == 0 &&
          sh("ip -n " + a_ + " link set " + va_ + " up" + q) == 0 &&
          sh("ip -n " + b_ + " link set " + vb_ + " up" + q) == 0 &&
          // SPDP discovery is multicast: route it over the veth.
          sh("ip -n " + a_ + " route add 224.0.0.0/4 dev " + va_ + q) == 0 &&
          sh("ip -n " + b_ + " route add 224.0.0.0/4 dev " + vb_ + q) == 0;
  }
  ~Hosts() {
    sh("ip netns del " + a_ + " > /dev/null 2>&1");
    sh("ip netns del " + b_ + " > /dev/null 2>&1");
  }
  bool ok() const { return ok_; }
  std::vector<std::string> in_a(std::vector<std::string> args) const { return in(a_, std::move(args)); }
  std::vector<std::string> in_b(std::vector<std::string> args) const { return in(b_, std::move(args)); }

 private:
  static std::vector<std::string> in(const std::string& ns, std::vector<std::string> args) {
    args.insert(args.begin(), {"/usr/sbin/ip", "netns", "exec", ns});
    return args;
  }
  std::string a_, b_, va_, vb_;
  bool ok_ = false;
};

// A fresh run directory for a test's records and its processes' log.
fs::path fresh_dir(const std::string& tag) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_hosts_" + tag);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// The arguments with the parameters every process of a test gets appended.
std::vector<std::string> with(std::vector<std::string> args, const std::vector<std::string>& common) {
  args.insert(args.end(), common.begin(), common.end());
  return args;
}
}  // namespace

TEST(TwoHosts, PlantAndControllerInTwoNetworkNamespacesOverAVethPairRunTheLoop) {
  if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  const std::string tag = std::to_string(::getpid() % 100000);
  Hosts hosts(tag);
  if (!hosts.ok()) GTEST_SKIP() << "cannot create network namespaces and a veth pair here (ip netns, ip link)";
  const fs::path dir = fresh_dir(tag);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(::getpid() % 50 + 180), "--set",
                                        "controller.plant_loss=resume", "--set", "controller.observer_input=applied",
                                        "--set", "run.network=subnet"};
  using tribo::test::spawn;
  using tribo::test::wait_for;
  const pid_t monitor =
      spawn(hosts.in_b(with({bin + "/tribo-monitor", "--duration", "9", "--out", (dir / "run").string()}, common)), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller = spawn(hosts.in_b(with({bin + "/tribo-controller", "--duration", "8"}, common)), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const pid_t plant = spawn(hosts.in_a(with({bin + "/tribo-plant-sim", "--duration", "6"}, common)), log);
  EXPECT_EQ(wait_for(plant), 0) << "see " << log;
  EXPECT_EQ(wait_for(controller), 0) << "see " << log;
  EXPECT_EQ(wait_for(monitor), 0) << "see " << log;

  const auto rows = tribo::monitor::read_record((dir / "run" / "record.csv").string());
  ASSERT_FALSE(rows.empty()) << "the loop did not run across the namespaces; see " << log;
  std::size_t active = 0;
  for (const auto& r : rows) active += r.state == ControllerState::active;
  EXPECT_GT(active, 0u) << "the controller drove the plant in the other namespace";
  std::ifstream in(dir / "run" / "summary.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_EQ(s["record"]["samples_lost"], 0);
  const auto& run = s["runs"][0];
  EXPECT_LT(run["friction_error_moving_n"]["mean"].get<double>(), 5.0) << "the observer converged as on one host";
  const auto& s2a = s["timing_us"]["sensor_to_actuator"];
  std::cout << "[figure] two namespaces over veth: sensor-to-actuator p50 " << s2a["p50"] << " us, p99 " << s2a["p99"]
            << " us; friction error while moving " << run["friction_error_moving_n"]["mean"] << " N\n";
  if (!HasFailure()) fs::remove_all(dir);
}

// By default (run.network = host): the same three processes, the same domain, the same two "hosts" of one subnet,
// and neither side sees the other's participants: the controller never matches a plant, the plant never applies a
// command, the monitor records nothing driven, and no process logs a participant of another host. (What the
// processes say of the network is in their log: "on this host only".)
TEST(TwoHosts, ByDefaultTheLoopStaysOnItsHostAndTwoHostsOnOneDomainDoNotMeet) {
  if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  const std::string tag = std::to_string(::getpid() % 100000) + "h";
  Hosts hosts(tag);
  if (!hosts.ok()) GTEST_SKIP() << "cannot create network namespaces and a veth pair here (ip netns, ip link)";
  const fs::path dir = fresh_dir(tag);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(::getpid() % 50 + 130), "--set",
                                        "controller.plant_loss=resume"};
  using tribo::test::spawn;
  using tribo::test::wait_for;
  const pid_t monitor =
      spawn(hosts.in_b(with({bin + "/tribo-monitor", "--duration", "7", "--out", (dir / "run").string()}, common)), log);
  const pid_t controller = spawn(hosts.in_b(with({bin + "/tribo-controller", "--duration", "6"}, common)), log);
  const pid_t plant = spawn(hosts.in_a(with({bin + "/tribo-plant-sim", "--duration", "5"}, common)), log);
  EXPECT_EQ(wait_for(plant), 0) << "see " << log;
  EXPECT_EQ(wait_for(controller), 0) << "see " << log;
  const int monitor_status = wait_for(monitor);
  EXPECT_TRUE(WIFEXITED(monitor_status) && WEXITSTATUS(monitor_status) == 2)
      << "the monitor records nothing (its exit 2): no cycle without a plant; see " << log;

  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("on this host only (run.network = host)"), std::string::npos) << "see " << log;
  EXPECT_EQ(text.find("matched a plant"), std::string::npos) << "the controller met the other host's plant; see " << log;
  EXPECT_EQ(text.find("applying the commands of"), std::string::npos) << "the plant obeyed the other host; see " << log;
  EXPECT_EQ(text.find("of another host"), std::string::npos) << "a participant of the other host was seen; see " << log;
  std::size_t driven = 0;
  if (fs::exists(dir / "run" / "record.csv")) {
    for (const auto& r : tribo::monitor::read_record((dir / "run" / "record.csv").string())) {
      driven += r.state == ControllerState::active && r.in_control;
    }
  }
  EXPECT_EQ(driven, 0u) << "the monitor recorded a loop across the two hosts; see " << log;
  if (!HasFailure()) fs::remove_all(dir);
}

// A process of another host on `subnet` announces itself to a plant on `host` (its multicast crosses the subnet,
// the plant's does not): the plant logs it, and the commands of its controller are a stranger's, never applied.
TEST(TwoHosts, APlantOnItsHostRefusesTheControllerOfAnotherHostOnSubnet) {
  if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  const std::string tag = std::to_string(::getpid() % 100000) + "m";
  Hosts hosts(tag);
  if (!hosts.ok()) GTEST_SKIP() << "cannot create network namespaces and a veth pair here (ip netns, ip link)";
  const fs::path dir = fresh_dir(tag);
  const std::string bin = TRIBO_BIN_DIR;
  const std::string log = (dir / "processes.log").string(), plant_log = (dir / "plant.log").string();
  const std::vector<std::string> common{"--set", "run.domain_id=" + std::to_string(::getpid() % 50 + 130)};
  using tribo::test::spawn;
  using tribo::test::wait_for;
  const pid_t controller = spawn(
      hosts.in_b(with({bin + "/tribo-controller", "--duration", "4", "--set", "run.network=subnet"}, common)), log);
  const pid_t plant = spawn(hosts.in_a(with({bin + "/tribo-plant-sim", "--duration", "3"}, common)), plant_log);
  EXPECT_EQ(wait_for(plant), 0) << "see " << plant_log;
  EXPECT_EQ(wait_for(controller), 0) << "see " << log;
  EXPECT_TRUE(tribo::test::log_has(plant_log, "of another host")) << "see " << plant_log;
  EXPECT_TRUE(tribo::test::log_has(plant_log, "STRANGER")) << "see " << plant_log;
  EXPECT_FALSE(tribo::test::log_has(plant_log, "applying the commands of")) << "see " << plant_log;
  if (!HasFailure()) fs::remove_all(dir);
}
