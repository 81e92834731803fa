// DDS-Security (issue 7), with real processes: a secure loop (plant, controller, monitor from one key directory)
// runs while intruders try to get in: a participant without security, one with a certificate from another CA,
// one with a valid certificate but no grant to publish commands, one with permissions forged under another CA,
// and an eavesdropper without keys. None gets a command to the plant or reads its state; the legitimate stream
// is recorded in full meanwhile. And a process whose artefacts are wrong refuses to start, saying why.
#include <chrono>
#include <cstdlib>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "harness.hpp"

namespace fs = std::filesystem;
using namespace tribo::test;

namespace {
int exit_code(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }

struct Keys {
  fs::path dir;
  fs::path a, b, forged;
  explicit Keys(const std::string& name) {
    dir = fs::temp_directory_path() / ("tribo_security_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    a = dir / "keys-a";
    b = dir / "keys-b";
    forged = dir / "keys-forged";
    const std::string tribo = std::string(TRIBO_BIN_DIR) + "/tribo";
    if (std::system((tribo + " keys init " + a.string() + " > /dev/null").c_str()) != 0 ||
        std::system((tribo + " keys init " + b.string() + " > /dev/null").c_str()) != 0) {
      throw std::runtime_error("tribo keys init failed");
    }
    // The monitor's genuine identity with permissions that grant it the controller's topics, signed by B's CA.
    fs::create_directories(forged);
    for (const char* f : {"ca.pem", "monitor.pem", "monitor_key.pem"}) fs::copy_file(a / f, forged / f);
    fs::copy_file(b / "governance.p7s", forged / "governance.p7s");
    const std::string sh =
        "sed 's/CN=controller,O=tribo/CN=monitor,O=tribo/; s/grant name=\"controller\"/grant name=\"monitor\"/' " +
        (a / "permissions_controller.xml").string() + " > " + (forged / "permissions_monitor.xml").string() +
        " && openssl smime -sign -text -in " + (forged / "permissions_monitor.xml").string() + " -out " +
        (forged / "permissions_monitor.p7s").string() + " -signer " + (b / "ca.pem").string() + " -inkey " +
        (b / "ca_key.pem").string();
    if (std::system(sh.c_str()) != 0) throw std::runtime_error("forging the permissions failed");
  }
};
}  // namespace

TEST(Security, NoIntruderReachesThePlantOrReadsItsStateWhileTheLoopRunsInFull) {
  const Keys keys("attack");
  const std::string bin = TRIBO_BIN_DIR, test_bin = TRIBO_TEST_BIN_DIR;
  const std::string domain = std::to_string(180 + ::getpid() % 10);
  const std::string log = (keys.dir / "secure.log").string(), plant_log = (keys.dir / "plant.log").string();
  const std::vector<std::string> secure{"--set", "run.domain_id=" + domain, "--secure", keys.a.string()};
  auto with = [](std::vector<std::string> args, const std::vector<std::string>& more) {
    args.insert(args.end(), more.begin(), more.end());
    return args;
  };
  const pid_t monitor = spawn(with({bin + "/tribo-monitor", "--raw-topics", "--duration", "9", "--out",
                                    (keys.dir / "run").string()}, secure), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t controller =
      spawn(with({bin + "/tribo-controller", "--duration", "8.5", "--set", "controller.plant_loss=resume"}, secure), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "8"}, secure), plant_log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  // The intruders write 300 N every millisecond for 3 s with an ownership strength above any controller's.
  const std::vector<std::string> blind{test_bin + "/tribo-test-commander", "--mode", "blind", "--domain", domain,
                                       "--duration", "3", "--strength", "1000"};
  auto intruder = [&](const std::string& name, std::vector<std::string> more) {
    more.insert(more.end(), {"--out", (keys.dir / (name + ".csv")).string()});
    return spawn(with(blind, more), (keys.dir / (name + ".log")).string());
  };
  const pid_t no_security = intruder("no-security", {});
  const pid_t other_ca = intruder("other-ca", {"--secure", keys.b.string(), "--role", "controller"});
  const pid_t no_grant = intruder("no-grant", {"--secure", keys.a.string(), "--role", "monitor"});
  const pid_t forged = intruder("forged", {"--secure", keys.forged.string(), "--role", "monitor", "--permissions-ca",
                                           (keys.b / "ca.pem").string()});
  const pid_t eavesdropper = spawn({bin + "/tribo-monitor", "--raw-topics", "--no-report", "--duration", "4", "--set",
                                    "run.domain_id=" + domain, "--out", (keys.dir / "eavesdropper").string()},
                                   (keys.dir / "eavesdropper.log").string());
  EXPECT_EQ(exit_code(wait_for(no_security)), 0);
  EXPECT_EQ(exit_code(wait_for(other_ca)), 0);
  EXPECT_EQ(exit_code(wait_for(no_grant)), 3) << "its writer must be refused at once";
  EXPECT_EQ(exit_code(wait_for(forged)), 0);
  EXPECT_EQ(exit_code(wait_for(eavesdropper)), 2) << "a monitor that recorded nothing says so with status 2";
  EXPECT_EQ(wait_for(plant), 0) << "see " << plant_log;
  EXPECT_EQ(wait_for(controller), 0) << "see " << log;
  EXPECT_EQ(wait_for(monitor), 0) << "see " << log;

  // Only the controller's commands were ever applied, and the plant never applied more than it could ask for.
  Table states((keys.dir / "run" / "plant_state.csv").string());
  ASSERT_GT(states.rows(), 7000u);
  std::set<double> sources;
  for (double id : states["command_source"]) {
    if (id != 0.0) sources.insert(id);
  }
  EXPECT_EQ(sources.size(), 1u) << "one writer drove the plant: the controller";
  // The legitimate stream in full.
  std::ifstream in(keys.dir / "run" / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["record"]["samples_lost"].get<int>(), 0);
  EXPECT_GT(summary["record"]["samples_recorded"].get<int>(), 7000);
  // The eavesdropper read nothing.
  for (const char* f : {"plant_state.csv", "record.csv"}) {
    const fs::path p = keys.dir / "eavesdropper" / f;
    EXPECT_TRUE(!fs::exists(p) || Table(p.string()).rows() == 0u) << p;
  }
  // Rejections in the logs: the writer without a grant, the other CA's certificate and the forged permissions at
  // the plant (Fast DDS drops a participant without security silently).
  EXPECT_TRUE(log_has((keys.dir / "no-grant.log").string(), "cannot create a writer on tribo/actuator_command"));
  EXPECT_TRUE(log_has(plant_log, "Invalidation error of certificate")) << "see " << plant_log;
  EXPECT_TRUE(log_has(plant_log, "Failed verification of the permissions file")) << "see " << plant_log;
}

TEST(Security, AProcessWithWrongArtefactsRefusesToStartAndSaysWhy) {
  const Keys keys("startup");
  const std::string plant = std::string(TRIBO_BIN_DIR) + "/tribo-plant-sim";
  auto start = [&](const fs::path& dir, const std::string& name) {
    const std::string log = (keys.dir / (name + ".log")).string();
    const int code = exit_code(wait_for(spawn({plant, "--duration", "1", "--secure", dir.string()}, log)));
    return std::make_pair(code, log);
  };
  // Missing.
  auto [missing, missing_log] = start(keys.dir / "nowhere", "missing");
  EXPECT_NE(missing, 0);
  EXPECT_TRUE(log_has(missing_log, "ca.pem is missing"));
  // The identity signed by another CA.
  const fs::path mis = keys.dir / "mis-signed";
  fs::copy(keys.a, mis);
  fs::copy_file(keys.b / "plant.pem", mis / "plant.pem", fs::copy_options::overwrite_existing);
  auto [mis_code, mis_log] = start(mis, "mis-signed");
  EXPECT_NE(mis_code, 0);
  EXPECT_TRUE(log_has(mis_log, "plant.pem is not valid under")) << "see " << mis_log;
  // An expired identity (same subject, same CA).
  const fs::path expired = keys.dir / "expired";
  fs::copy(keys.a, expired);
  const std::string e = expired.string();
  ASSERT_EQ(std::system(("openssl req -new -key " + e + "/plant_key.pem -out " + e + "/plant.csr -subj '/O=tribo/CN=plant'"
                         " 2>/dev/null && openssl x509 -req -in " + e + "/plant.csr -CA " + e + "/ca.pem -CAkey " + e +
                         "/ca_key.pem -CAcreateserial -days -1 -out " + e + "/plant.pem 2>/dev/null").c_str()),
            0);
  auto [expired_code, expired_log] = start(expired, "expired");
  EXPECT_NE(expired_code, 0);
  EXPECT_TRUE(log_has(expired_log, "certificate has expired")) << "see " << expired_log;
  // Permissions that grant another subject.
  const fs::path other = keys.dir / "other-subject";
  fs::copy(keys.a, other);
  fs::copy_file(keys.a / "permissions_monitor.p7s", other / "permissions_plant.p7s", fs::copy_options::overwrite_existing);
  auto [other_code, other_log] = start(other, "other-subject");
  EXPECT_NE(other_code, 0);
  EXPECT_TRUE(log_has(other_log, "grants no permission to CN=plant,O=tribo")) << "see " << other_log;
  // A document signed by another CA.
  const fs::path doc = keys.dir / "doc-mis-signed";
  fs::copy(keys.a, doc);
  fs::copy_file(keys.b / "governance.p7s", doc / "governance.p7s", fs::copy_options::overwrite_existing);
  auto [doc_code, doc_log] = start(doc, "doc-mis-signed");
  EXPECT_NE(doc_code, 0);
  EXPECT_TRUE(log_has(doc_log, "governance.p7s is not signed by")) << "see " << doc_log;
}
