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

#include <iostream>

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
      spawn(with({bin + "/tribo-controller", "--duration", "8.5", "--set", "controller.plant_loss=resume", "--set", "controller.observer_input=applied"}, secure), log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const pid_t plant = spawn(with({bin + "/tribo-plant-sim", "--duration", "8"}, secure), plant_log);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  // The intruders write 300 N every millisecond for 4 s with an ownership strength above any controller's.
  const std::vector<std::string> blind{test_bin + "/tribo-test-commander", "--mode", "blind", "--domain", domain,
                                       "--duration", "4", "--strength", "1000"};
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
  // The plant runs 8 s; the monitor records it from the handshake on (about a second with security on this VM).
  Table states((keys.dir / "run" / "plant_state.csv").string());
  ASSERT_GT(states.rows(), 0u);
  std::set<double> sources;
  for (double id : states["command_source"]) {
    if (id != 0.0) sources.insert(id);
  }
  EXPECT_EQ(sources.size(), 1u) << "one writer drove the plant: the controller";
  // The legitimate stream in full.
  std::ifstream in(keys.dir / "run" / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["record"]["samples_lost"].get<int>(), 0);
  EXPECT_GT(summary["record"]["samples_recorded"].get<int>(), 0);
  // The eavesdropper read nothing.
  for (const char* f : {"plant_state.csv", "record.csv"}) {
    const fs::path p = keys.dir / "eavesdropper" / f;
    EXPECT_TRUE(!fs::exists(p) || Table(p.string()).rows() == 0u) << p;
  }
  // Rejections in the logs: the writer without a grant; at the plant, the participants without security (the
  // intruder and the eavesdropper: tribo says so, Fast DDS drops them silently), the other CA's certificate and
  // the forged permissions.
  EXPECT_TRUE(log_has((keys.dir / "no-grant.log").string(), "cannot create a writer on tribo/machine_command"));
  EXPECT_TRUE(log_has(plant_log, "refused participant 'tribo-commander'")) << "see " << plant_log;
  EXPECT_TRUE(log_has(plant_log, "refused participant 'tribo-monitor'")) << "see " << plant_log;
  // The other CA's certificate and the forged permissions are found in the handshake. Which side validates the
  // other's certificate first depends on the participants' GUIDs (one CI run: the other-CA intruder refused the
  // tribo participants' certificates and no tribo process reached the intruder's), and a busy process may not reach
  // the handshake before the intruder leaves (one run: the plant missed the forged permissions). So the refusal
  // must be logged by a secure tribo process or, for the other CA, by the intruder itself; that the plant applied
  // none of their commands is asserted above.
  EXPECT_TRUE(log_has(plant_log, "Invalidation error of certificate") ||
              log_has(log, "Invalidation error of certificate") ||
              log_has((keys.dir / "other-ca.log").string(), "Invalidation error of certificate"))
      << "see " << plant_log << ", " << log << " and other-ca.log";
  EXPECT_TRUE(log_has(plant_log, "Failed verification of the permissions file") ||
              log_has(log, "Failed verification of the permissions file"))
      << "see " << plant_log << " and " << log;
}

TEST(Security, AProcessWithWrongArtefactsRefusesToStartAndSaysWhy) {
  const Keys keys("startup");
  const std::string plant = std::string(TRIBO_BIN_DIR) + "/tribo-plant-sim";
  // A copy of the good key directory with one file replaced, started as the plant: it must exit non-zero
  // and log `reason`.
  auto refused = [&](const std::string& name, const fs::path& from, const std::string& replaced, const std::string& reason) {
    const fs::path dir = keys.dir / name;
    fs::copy(keys.a, dir);
    fs::copy_file(from, dir / replaced, fs::copy_options::overwrite_existing);
    const std::string log = (keys.dir / (name + ".log")).string();
    EXPECT_NE(exit_code(wait_for(spawn({plant, "--duration", "1", "--secure", dir.string()}, log))), 0) << name;
    EXPECT_TRUE(log_has(log, reason)) << name << ": see " << log;
  };
  // Missing.
  const std::string missing_log = (keys.dir / "missing.log").string();
  EXPECT_NE(exit_code(wait_for(spawn({plant, "--duration", "1", "--secure", (keys.dir / "nowhere").string()},
                                     missing_log))), 0);
  EXPECT_TRUE(log_has(missing_log, "ca.pem is missing"));
  // The identity signed by another CA.
  refused("mis-signed", keys.b / "plant.pem", "plant.pem", "plant.pem is not valid under");
  // An expired identity (same subject, same CA), made beside the good directory.
  const std::string e = (keys.dir / "expired-identity").string();
  fs::create_directories(e);
  const std::string a = keys.a.string();
  ASSERT_EQ(std::system(("openssl req -new -key " + a + "/plant_key.pem -out " + e + "/plant.csr -subj '/O=tribo/CN=plant'"
                         " 2>/dev/null && openssl x509 -req -in " + e + "/plant.csr -CA " + a + "/ca.pem -CAkey " + a +
                         "/ca_key.pem -CAserial " + e + "/ca.srl -CAcreateserial -days -1 -out " + e +
                         "/plant.pem 2>/dev/null").c_str()),
            0);
  refused("expired", fs::path(e) / "plant.pem", "plant.pem", "certificate has expired");
  // Permissions that grant another subject.
  refused("other-subject", keys.a / "permissions_monitor.p7s", "permissions_plant.p7s",
          "grants no permission to CN=plant,O=tribo");
  // A document signed by another CA.
  refused("doc-mis-signed", keys.b / "governance.p7s", "governance.p7s", "governance.p7s is not signed by");
}

namespace {
// A governance with less than encryption (tribo keys init --protection sign | auth): the loop runs through it, and a
// participant without keys (the stranger of issue 14, writing at ownership strength 1000) is still refused.
void lighter_governance_drives_the_plant_and_refuses_a_keyless_writer(const std::string& protection) {
  const fs::path dir = fs::temp_directory_path() / ("tribo_security_" + protection + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string tribo = std::string(TRIBO_BIN_DIR) + "/tribo";
  const std::string init = tribo + " keys init " + (dir / "keys").string() + " --protection " + protection + " > /dev/null";
  ASSERT_EQ(std::system(init.c_str()), 0);
  const std::string domain = std::to_string(200 + ::getpid() % 10);
  const std::string log = (dir / "up.log").string();
  const pid_t up = spawn({tribo, "up", "--secure", (dir / "keys").string(), "--duration", "6", "--raw-topics", "--out",
                          (dir / "run").string(), "--set", "run.domain_id=" + domain, "--set",
                          "controller.plant_loss=resume", "--set", "controller.observer_input=applied"}, log);
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  const pid_t intruder = spawn({std::string(TRIBO_TEST_BIN_DIR) + "/tribo-test-commander", "--mode", "blind",
                                "--domain", domain, "--duration", "2", "--strength", "1000", "--out",
                                (dir / "intruder.csv").string()},
                               (dir / "intruder.log").string());
  EXPECT_EQ(exit_code(wait_for(intruder)), 0);
  ASSERT_EQ(exit_code(wait_for(up)), 0) << "see " << log;

  // The controller's commands reached the plant (the plant's state says a fresh command was applied), and only
  // the controller's.
  const Table s((dir / "run" / "plant_state.csv").string());
  ASSERT_GT(s.rows(), 0u);
  std::size_t fresh = 0;
  std::set<double> sources;
  for (std::size_t k = 0; k < s.rows(); ++k) {
    fresh += (static_cast<std::uint32_t>(s["fault_flags"][k]) & 1u) == 0 ? 1 : 0;
    if (s["command_source"][k] != 0.0) sources.insert(s["command_source"][k]);
  }
  // How many periods had a fresh command is this host's figure (a stall makes periods without one); that the
  // controller's commands came through at all is the invariant.
  std::cout << "[figure] " << fresh << " of " << s.rows() << " plant periods with a fresh command\n";
  EXPECT_GT(fresh, 0u) << "see " << log;
  EXPECT_EQ(sources.size(), 1u);
  EXPECT_TRUE(log_has(log, "refused participant 'tribo-commander'")) << "see " << log;
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}
}  // namespace

TEST(Security, ASignOnlyGovernanceDrivesThePlantAndStillKeepsOutAParticipantWithoutKeys) {
  lighter_governance_drives_the_plant_and_refuses_a_keyless_writer("sign");
}

TEST(Security, AnAuthenticationOnlyGovernanceDrivesThePlantAndStillKeepsOutAParticipantWithoutKeys) {
  lighter_governance_drives_the_plant_and_refuses_a_keyless_writer("auth");
}
